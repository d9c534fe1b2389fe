"""A start for every configuration's eigensolve from the components' own modes.

Free-interface component mode synthesis with residual flexibility (MacNeal, Rubin): each
component's basis is its lowest modes up to a cut-off, its shifted attachment flexibility on the
joint DOFs and ``levels`` Krylov steps of it, each deflated of the modes,

    Z_0 = D A_c^-1 E_J,   Z_(j+1) = D A_c^-1 M_c Z_j,   D = I - Phi_c Phi_c^T M_c,
    V_c = orth_M [Phi_c, Z_0, ..., Z_levels],   A_c = K_c - sigma M_c,

built once per sweep from the components' factorisations (:mod:`reduction.coupled`: ``A_c^-1
E_J`` are the columns its Schur complement caches anyway). The deflation matters: without it
``(A_c^-1 M_c)^j`` turns every column towards the lowest modes, the part that is new falls
below round-off of the column and the levels add nothing; deflated, each level is the next term
of the residual flexibility's expansion in ``omega^2 - sigma`` (the inertia of the truncated
modes), and on the Galileo model three of them take the synthesis from 4e-8 to 2e-9 in frequency
and to 5e-10 in the shift-inverted residual that block Lanczos stops at (1e-10). At any configuration the joints'
constraints ``C(alpha) V q = 0`` leave the null space ``N`` of ``C(alpha) V``, and the small
pencil ``(N^T V^T K V N, N^T V^T M V N)`` gives approximate system modes ``x = (V N y)[masters]`` that
satisfy the constraints exactly. Their frequencies are Rayleigh-Ritz upper bounds (to the
rounding of the small pencil, about 1e-8 relative: the attachment columns are stiff), and the
synthesis is good enough that :func:`reduction.eigen.modes` ``method="subspace"`` finds the
start converged at its first block solve and returns that block's Ritz pairs: one block solve
of the wanted modes and their guards, where block Lanczos from a random start needs a dozen
blocks and a refinement. Nor does that block need the factors at each configuration: ``M X =
P^T (M_c V_c q_c)_c``, so ``A(alpha)^-1 M X`` is the coupling of ``(A_c^-1 M_c V_c) q_c``
(:meth:`ComponentModeStart.inverted`), whose ``A_c^-1 M_c V_c`` are solved once, with the
basis (the size of ``V_c`` again in memory). At ``medium`` the eigensolves of 24
configurations took 21.8-23.8 s summed instead of 29.3-33.1 s, the job 43.5-50.6 s instead of
47.7-53.8 s (alternating runs); at 1e6 DOFs 296.1 s summed instead of 367.2 s, the job 534.3 s
(547.0-625.8 s before), its peak 21.1 GiB instead of 19.7 (README: 486.3 s with the sitting's
later steps). The modes are those of the solve to its rounding (the frequencies within 3e-10
of each other and of a block Lanczos to 1e-13), and their residuals are the true products' as
before.

Every configuration starts from the same basis, whatever came before it: a sweep's results do not
depend on the order of its configurations, and a distributed sweep (each worker builds the same
basis from the same factorisations) gives the serial run's bits.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from . import eigen
from .coupled import ComponentFactors
from .factor import spmm, tall
from .system import Assembled, System

COMPONENT_TOL = 1e-8  # the component modes' block Lanczos tolerance (no refinement step)


class ComponentModeStart:
    """Component bases ``V_c`` (module text) and the start they give at any configuration.

    Parameters
    ----------
    system : System
    parts : ComponentFactors
        The components' factorisations of ``K_c - sigma M_c``.
    joint_dofs : ndarray
        The stacked DOFs the joints' constraints touch (the same at every configuration).
    cutoff_hz : float
        Component modes up to this frequency (their count doubled from 40 until the last one
        reaches it, at most ``max_modes``).
    small : int
        Components of at most this many DOFs keep every DOF (``V_c = I``).
    levels : int
        Deflated Krylov steps of the attachment flexibility (module text).
    """

    def __init__(self, system: System, parts: ComponentFactors, joint_dofs: np.ndarray,
                 cutoff_hz: float, small: int = 600, max_modes: int = 480, levels: int = 3):
        t0 = time.perf_counter()
        self.system = system
        self.cutoff_hz = float(cutoff_hz)
        self.blocks, self.sigma = parts.blocks, parts.sigma
        J = np.asarray(joint_dofs, dtype=np.int64)
        Z = parts.columns(J)
        comps = list(system.components.items())

        def basis(c, _):
            name, comp = comps[c]
            blk, f = parts.blocks[c], parts.factors[c]
            if comp.n <= small:
                V = np.eye(comp.n)
                info = {"dofs": comp.n, "modes": comp.n}
            else:
                Phi, top = self._modes(comp, f, parts.sigma, max_modes)
                Zc = Z[blk][:, (J >= blk.start) & (J < blk.stop)]
                V = np.hstack([Phi, *_deflated_krylov(f, comp.M, Phi, Zc, levels)])
                info = {"dofs": comp.n, "modes": Phi.shape[1], "top_hz": top,
                        "attachment": Zc.shape[1], "levels": levels}
            # the pencil takes V^T M V as it is: one pass will do
            V, MV = _m_basis(V, comp.M, with_mv=True)
            return V, MV, V.T @ spmm(comp.K, V), V.T @ MV, info

        # each component's basis is its own: the large ones are built side by side, as their
        # solves run (one thread a solve; the same bits as one after the other on one thread)
        bases, mass_bases, Kr, Mr, info = zip(*parts.map(basis, None), strict=True)
        self.bases = list(bases)
        self.mass_bases = list(mass_bases)  # M_c V_c: the start's M X at any angle (lift)
        self.parts = parts
        # A_c^-1 M_c V_c: the start's A^-1 M X at any angle (inverted)
        self.solved_bases = parts.map(
            lambda c, _: parts.factors[c].solve(self.mass_bases[c]), None)
        self.info = {name: i for (name, _), i in zip(comps, info, strict=True)}
        # each component's V_c^T K_c V_c, V_c^T M_c V_c (component); the pencil's blocks
        self.Kc = [0.5 * (k + k.T) for k in Kr]
        self.Mc = [0.5 * (m + m.T) for m in Mr]
        self.Kr = sla.block_diag(*self.Kc)
        self.Mr = sla.block_diag(*self.Mc)
        self.build_s = time.perf_counter() - t0

    def _modes(self, comp, factor, sigma: float, max_modes: int):
        count = min(40, comp.n - 1)
        while True:
            # the synthesis is a start, checked at every configuration by the first block
            # solve (reduction.eigen._subspace): its component modes need a span good to the
            # start's tolerance, not eigenpairs refined to 1e-10 (measured on `medium`: the
            # same one block solve and accuracy, the build 6.1 s to 4.9 s)
            md = eigen.modes(comp.K, comp.M, count, factor=factor, sigma=sigma,
                             on_residual="ignore", tol=COMPONENT_TOL, refine_steps=0)
            top = float(md.frequencies_hz[-1])
            if top >= self.cutoff_hz or count >= min(max_modes, comp.n - 1):
                return md.Phi, top
            count = min(2 * count, max_modes, comp.n - 1)

    def component(self, name: str) -> tuple:
        """``(V_c, M_c V_c, V_c^T K_c V_c, V_c^T M_c V_c)`` of component ``name``: its basis,
        e.g. for a start of its fixed-interface modes (Craig-Bampton's)."""
        c = list(self.system.components).index(name)
        return self.bases[c], self.mass_bases[c], self.Kc[c], self.Mc[c]

    @property
    def size(self) -> int:
        return sum(V.shape[1] for V in self.bases)

    def start(self, asm: Assembled, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``(omega2, X)``: the lowest ``count`` modes of the synthesis at ``asm``'s
        configuration, ``X`` (n x count) in its minimal coordinates."""
        w, q = self.ritz(asm, count)
        return w, self.lift(asm, q)

    def ritz(self, asm: Assembled, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``(omega2, q)``: the lowest ``count`` modes of the synthesis in its own coordinates
        (small: a sweep counts them before it lifts the few it needs, :meth:`lift`)."""
        D = np.hstack([spmm(asm.C[:, blk], V) for blk, V in zip(self.blocks, self.bases,
                                                                strict=True)])
        N = sla.null_space(D, rcond=1e-12) if D.shape[0] else np.eye(self.size)
        count = min(count, N.shape[1])
        Kn, Mn = N.T @ self.Kr @ N, N.T @ self.Mr @ N
        Kn, Mn = 0.5 * (Kn + Kn.T), 0.5 * (Mn + Mn.T)
        # shift-inverted (Mn y = theta (Kn - sigma Mn) y): the attachment columns' stiffness
        # is decades above the band, and eigh(Kn, Mn) would give the lowest modes an absolute
        # error of eps times it; inverted, the lowest are the largest theta, to eps relative
        m = len(Kn)
        theta, Y = sla.eigh(Mn, Kn - self.sigma * Mn, subset_by_index=[m - count, m - 1])
        theta, Y = theta[::-1], Y[:, ::-1]
        return self.sigma + 1.0 / theta, N @ (Y / np.sqrt(theta))

    def lift(self, asm: Assembled, q: np.ndarray, mass: bool = False):
        """``X = (V q)[masters]`` (n x q's columns): synthesis vectors in full order.

        With ``mass``, ``(X, M X)``: ``V q`` satisfies the joints' constraints, so it is
        ``P X`` and ``M X = P^T M_s P X = P^T (M_c V_c q_c)_c`` (``M_s`` the stacked component
        masses), from the components' ``M_c V_c`` kept since the basis was built, where a
        product with the system's ``M`` would stream all of it.
        """
        # F-ordered, as an eigensolve's blocks are (a C-ordered start was transposed there)
        u = np.zeros((self.system.p, q.shape[1]), order="F")
        mu = np.zeros_like(u) if mass else None
        off = 0
        for blk, V, MV in zip(self.blocks, self.bases, self.mass_bases, strict=True):
            qc = q[off:off + V.shape[1]]
            u[blk] = tall(V, qc)
            if mass:
                mu[blk] = tall(MV, qc)
            off += V.shape[1]
        X = u.T[:, asm.masters].T  # (the masters' rows, F-ordered)
        return X if not mass else (X, spmm(asm.PT, mu))

    def inverts(self, factor) -> bool:
        """Whether :meth:`inverted` solves through ``factor`` (a coupled factor of this
        basis's components)."""
        return getattr(factor, "parts", None) is self.parts

    def inverted(self, factor, q: np.ndarray, MX: np.ndarray, T: np.ndarray | None = None):
        """``A(alpha)^-1 M X T`` for ``X = lift(asm, q)``, its ``MX = M X`` and a ``T`` (default
        ``I``), without a solve: ``M X = P^T (M_c V_c q_c)_c``, and the components'
        ``A_c^-1 M_c V_c`` were solved when the basis was built (one block solve of ``V_c``'s
        width each, once a sweep), so :meth:`reduction.coupled.CoupledFactor.solve_given`
        couples ``(A_c^-1 M_c V_c) q_c T``. The eigensolve's first block solve at every
        configuration (:func:`reduction.eigen.modes` ``start_op``); ``None`` where ``factor``
        is not a coupled factor of this basis's components.
        """
        if not self.inverts(factor):
            return None
        offs = np.cumsum([0] + [V.shape[1] for V in self.bases])
        qT = [q[offs[c]:offs[c + 1]] for c in range(len(self.bases))]
        if T is not None:
            qT = [qc @ T for qc in qT]
        G = [self.mass_bases[c][local] @ qT[c] for c, local in factor.joint_rows()]
        W = [tall(Y, qc) for Y, qc in zip(self.solved_bases, qT, strict=True)]
        return factor.solve_given(MX, G, W, T)


def _deflated_krylov(factor, M, Phi: np.ndarray, Z: np.ndarray, levels: int) -> list:
    """``[Z_0, ..., Z_levels]`` of the module text: each block ``M``-orthogonal to ``Phi`` and
    ``M``-orthonormal in itself (so that the next level's new part is not lost to round-off)."""
    MPhi = spmm(M, Phi)

    def deflate(W):
        for _ in range(2):  # twice is enough (Kahan): the modes' part to round-off
            W = W - tall(Phi, MPhi.T @ W)
        return _m_basis(W, M) if W.shape[1] else W

    out = [deflate(Z)]
    for _ in range(levels):
        if not out[-1].shape[1]:
            break
        out.append(deflate(factor.solve(spmm(M, out[-1]))))
    return out


def _m_basis(V: np.ndarray, M, rtol: float = 1e-10, with_mv: bool = False, MV=None):
    """An ``M``-orthonormal basis of ``span V`` (dependent columns dropped); with ``with_mv``
    also its product with ``M`` (the same rotation of ``M V``). ``MV``: ``M V``, if known."""
    MV = spmm(M, V) if MV is None else MV
    G = V.T @ MV
    d = np.sqrt(np.maximum(np.diag(G), 1e-300))
    w, U = np.linalg.eigh(0.5 * (G + G.T) / np.outer(d, d))
    keep = w > rtol * w.max()
    S = (U[:, keep] / np.sqrt(w[keep])) / d[:, None]
    return (tall(V, S), tall(MV, S)) if with_mv else tall(V, S)
