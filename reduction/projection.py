"""Component bases for P&A and EP&A (METHOD.md sections 4, 6, 7).

P&A: the kept system modes of each configuration projected onto each component,
``Psi_c = P_c(alpha_j) Phi_nk(alpha_j)``, stacked over configurations, orthonormalised.
EP&A system level: the same with ``[Phi_nk, Phi_na]``. EP&A component level: the P&A basis, the
component's rigid-body modes and its residual inertia-relief attachment modes.

Orthonormalisation is in the component's mass metric: with ``Psi^T M_c Psi = W S^2 W^T`` the basis
is ``V_c = Psi W_r S_r^-1`` over singular values ``S_r > svd_rtol * S_max``. This is the SVD of
``M_c^(1/2) Psi``: it does not depend on units (metres against radians) and gives ``V^T M_c V = I``.
The span is what makes captured modes exact; the metric only decides which directions count as
dependent.
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.linalg.blas as blas
import scipy.sparse as sp

from fe import Component, ModelError

from .factor import spmm


@dataclass
class Basis:
    """A component basis ``V`` (n_c x r, ``V^T M_c V = I``, or ``diag(I, 0)`` with massless
    directions: :func:`orthonormalize`) and how it was made."""

    name: str
    V: np.ndarray
    projected: int
    dropped: int
    parts: dict = field(default_factory=dict)  # how many vectors came from what

    @property
    def r(self) -> int:
        return self.V.shape[1]


MASSLESS_RTOL = 1e-6
"""A massless direction of a basis (:func:`orthonormalize`) is kept when its share of its
vectors (in the stiffness-diagonal norm) is above this: far above the noise of eigenvectors
accurate to about 1e-9."""


def orthonormalize(Psi: np.ndarray, M, rtol: float = 1e-8, name: str = "", *, K=None,
                   massless: bool = False, loads=None, motions=None, split=None) -> tuple:
    """``V`` with ``V^T M V = I`` spanning ``Psi`` up to ``rtol``; returns ``(V, dropped)``.

    ``massless``: the directions of ``Psi`` on DOFs without mass (``M_ii = 0``: a bar's twist
    without torsional inertia, a lumped model's rotations) that the mass-orthonormal part does
    not span are kept too, after it: ``V = [V_m, V_0]``, ``V^T M V = diag(I, 0)``, ``V_0`` on
    those DOFs only, orthonormal in the norm of ``K``'s diagonal there (:data:`MASSLESS_RTOL`).
    A component's massless rigid motion (a straight CBAR line's twist, which the system's
    rigid-body rotation about that line needs) had been left out of every basis: P&A and
    Craig-Bampton lost a rigid-body mode of the system, with gains off by 17x to 24,000x.

    ``loads`` (n x a, the component's attachment loads, :func:`attachment_loads`) and
    ``motions`` (its geometric rigid motions) with ``massless``: the massless part is split as
    the physics has it (:class:`MasslessSplit`). A vector whose only loads are at the
    attachment DOFs (a projected mode, a static response) is, on the massless DOFs ``Z``,
    the static condensation of its mass rows plus a response to loads at ``Z``:

        x_Z = -K_ZZ^+ K_Zm x_m + K_ZZ^+ F_Z a + N b,    N: the massless rigid motions

    so ``V_m``'s rows on ``Z`` are the condensation of its own mass rows and ``V_0`` spans
    ``[K_ZZ^+ F_Z, N]``: ``V_m`` cannot carry a massless part divided by the tiny mass norm of
    two nearly dependent vectors' difference (``V^T K V`` of 5e17 on a lumped arm, kept modes
    8e12 off, 36 rigid-body modes for 2), and no threshold has to tell a direction from the
    noise of the vectors' remainders. What ``Psi`` holds on ``Z`` beyond both (a load
    elsewhere) is still kept by the rule above. ``split``: the :class:`MasslessSplit` of
    ``(M, K)``, made already (:func:`massless_split`; ``motions`` is then not read).

    The SVD of ``M^(1/2) Psi`` without ``M^(1/2)`` and without the Gram matrix
    ``Psi^T M Psi``: an M-orthonormal QR by classical Gram-Schmidt twice (CGS2),
    ``Psi = Q R``, then ``R = U S W^T`` and ``V = Q U_r`` over ``S_r > rtol S_max``. The Gram
    matrix resolves singular values only down to ``sqrt(eps) ~ 1e-8`` of the largest: below that
    its "directions" are rounding noise, and ``Psi W / s`` turns them into rough, very stiff
    basis vectors (extraneous modes up to the mesh's highest frequency, which then cost the kept
    modes their accuracy). CGS2 is backward stable, so ``S`` is accurate to ``eps S_max``.
    """
    Psi = np.asarray(Psi, float)
    if Psi.shape[1] == 0:
        raise ModelError(f"component {name!r}: the projected basis is empty")
    every = Psi
    # scale columns first so tiny and large vectors compete fairly
    norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", Psi, spmm(M, Psi)), 0.0))
    ok = norms > 0
    if not np.any(norms > 1e-300):
        raise ModelError(f"component {name!r}: every projected vector is zero")
    if not ok.all():
        Psi, norms = Psi[:, ok], norms[ok]
    Q, R = _m_qr(Psi, M, norms)  # (scaled block by block: no n x k copy)
    U, s, _ = sla.svd(R)
    keep = s > rtol * s[0]
    V = Q @ U[:, keep]
    # one re-orthonormalisation pass (cheap at r columns; V^T M V = I to round-off already)
    G2 = V.T @ spmm(M, V)
    L = np.linalg.cholesky(0.5 * (G2 + G2.T))
    V = sla.solve_triangular(L, V.T, lower=True).T
    kept = V.shape[1]
    if not massless or loads is None:
        split = None
    elif split is None:
        split = MasslessSplit.of(M, K, motions)
    if split is not None:
        Q = split.Q  # (the nodes' turned frames, where a massless direction is no DOF)
        Vy, Ey = (V, every) if Q is None else (np.asarray(Q.T @ V), np.asarray(Q.T @ every))
        My, Ky = (M, K) if Q is None else (split.My, split.Ky)
        Vy[split.Z] = split.condensed(Vy)
        V0 = split.directions(loads if Q is None else Q.T @ sp.csr_matrix(loads))
        E = Ey[split.Z] - split.condensed(Ey)  # what the condensation leaves on Z
        E -= V0[split.Z] @ (V0[split.Z].T @ (split.w2[:, None] * E))
        extra = _massless_directions(Ey, Vy, My, Ky, leftover=E)
        out = np.hstack([Vy, _w_orthonormal(split, V0, extra)])
        return (out if Q is None else np.asarray(Q @ out)), int(every.shape[1] - kept)
    if massless:
        V0 = _massless_directions(every, V, M, K)
        if V0.shape[1]:
            # V_m's rows on the massless DOFs along V0 taken out (twice, in the norm of K's
            # diagonal, in which V0 is orthonormal): the span and V^T M V stay (M V0 = 0). The
            # M-orthonormal QR sees the masses only, and nearly dependent vectors had their
            # rotations divided by a tiny mass norm, 1e10 and more: V^T K V of 1e23 with a
            # negative eigenvalue, kept modes 1e-4 off at the design angles and a lost
            # mechanism elsewhere, as 1e-16 in the coordinates decided (fuzz round 22)
            Z, w = _massless_norm(M, K, len(V))
            w2 = (w * w)[Z]
            for _ in range(2):
                V[Z] -= V0[Z] @ (V0[Z].T @ (w2[:, None] * V[Z]))
        V = np.hstack([V, V0])
    return V, int(every.shape[1] - kept)


def _massless_norm(M, K, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(Z, w)``: the DOFs without mass (``M_ii = 0``) and the weights ``sqrt|K_ii|`` (1 where
    0, or without ``K``) of the norm the massless directions are orthonormal in."""
    diag = M.diagonal() if sp.issparse(M) else np.diag(M)
    d = np.abs(K.diagonal() if sp.issparse(K) else np.diag(K)) if K is not None else np.ones(n)
    return np.flatnonzero(~(diag > 0)), np.sqrt(np.where(d > 0, d, 1.0))


def _massless_directions(Psi, V, M, K, leftover=None) -> np.ndarray:
    """The part of ``Psi`` on the massless DOFs that the mass-orthonormal ``V`` leaves out,
    orthonormal there in the norm of ``K``'s diagonal, each column of ``Psi`` weighed by its
    whole norm in it (``(n, r0)``, zero off those DOFs). ``leftover``: that part, given (its
    rows on the massless DOFs)."""
    Z, w = _massless_norm(M, K, len(Psi))
    if not len(Z):
        return np.zeros((len(Psi), 0))
    E = Psi[Z] - V[Z] @ (V.T @ spmm(M, Psi)) if leftover is None else leftover
    ref = np.linalg.norm(w[:, None] * Psi, axis=0)
    good = ref > 0
    if not good.any():
        return np.zeros((len(Psi), 0))
    U, s, _ = sla.svd(w[Z, None] * E[:, good] / ref[good], full_matrices=False)
    U = U[:, s > MASSLESS_RTOL]
    V0 = np.zeros((len(Psi), U.shape[1]))
    V0[Z] = U / w[Z, None]
    return V0


SPLIT_RTOL = 1e-10
"""Of the largest: a smaller singular value of the massless directions ``[K_ZZ^+ F_Z, N]``
(:class:`MasslessSplit`, orthonormal in the stiffness-diagonal norm) is a dependent
combination (two loads with one response on ``Z``), not a direction."""


@dataclass
class MasslessSplit:
    """A component's massless DOFs ``Z`` (``M_ii = 0``) and the solves its bases need there.

    ``K_ZZ`` is singular where a rigid motion of the component has no mass (a straight lumped
    line's twist): ``N`` (``|Z| x r0``, orthonormal in the ``w2`` norm) spans those motions,
    the solves are held on ``r0`` DOFs of ``Z`` that determine them (pivoted QR of ``N^T``)
    and their ``N`` part is taken out (in the ``w2`` norm: the same for a mirror image).
    ``w2``: ``|K_ii|`` on ``Z`` (1 where 0), the norm the massless directions are orthonormal
    in (:func:`_massless_norm`).
    """

    Z: np.ndarray
    m: np.ndarray
    w2: np.ndarray
    K_Zm: sp.csr_matrix
    N: np.ndarray
    free: np.ndarray  # positions in Z of the DOFs not held (K_ZZ's factorised rows)
    factor: object | None
    # (the nodes' frames where a mass direction is no DOF, _mass_frames: Z, K_Zm and the
    # solves are in the turned coordinates y = Q^T x, whose matrices are My, Ky)
    Q: sp.csr_matrix | None = None
    My: sp.csr_matrix | None = None
    Ky: sp.csr_matrix | None = None

    @classmethod
    def of(cls, M, K, motions=None):
        """The split of a component with massless DOFs, or ``None`` (none; no ``K``; or
        ``K_ZZ`` singular beyond its massless rigid motions: a mechanism without mass)."""
        from .factor import FactorizationError, factorize

        if K is None or not sp.issparse(K):
            return None
        diag = M.diagonal() if sp.issparse(M) else np.diag(M)
        Z, m = np.flatnonzero(~(diag > 0)), np.flatnonzero(diag > 0)
        if not len(Z) or not len(m):
            return None
        w2 = np.abs(K.diagonal()[Z])
        w2 = np.where(w2 > 0, w2, 1.0)
        N = np.zeros((len(Z), 0))
        if motions is not None and motions.shape[1]:
            R = np.asarray(motions, dtype=float)
            # the combinations of the (geometric) rigid motions that move no DOF with mass
            _, s, Wt = sla.svd(R[m], full_matrices=True)
            rank = int(np.sum(s > 1e-10 * max(float(np.abs(R).max()), 1e-300)))
            if rank < R.shape[1]:
                N = R[Z] @ Wt[rank:].T
                N = _w_orth(N, w2)
        held = np.zeros(0, dtype=np.int64)
        if N.shape[1]:
            _, _, piv = sla.qr((N * np.sqrt(w2)[:, None]).T, pivoting=True, mode="economic")
            held = np.sort(piv[:N.shape[1]])
        free = np.setdiff1d(np.arange(len(Z)), held)
        Kc = sp.csr_matrix(K)
        KZ = Kc[Z]
        Kzz = KZ[:, Z]
        try:
            factor = factorize(sp.csr_matrix(Kzz[free][:, free]), spd=True) if len(free) \
                else None
        except FactorizationError:
            return None
        split = cls(Z, m, w2, KZ[:, m].tocsr(), N, free, factor)
        if factor is not None and not split._solves_exactly(Kzz):
            return None
        return split

    def _solves_exactly(self, Kzz) -> bool:
        """``K_ZZ x = b`` holds for a load that works on none of the massless motions (a test
        vector): where it does not, ``K_ZZ`` is singular beyond ``N``."""
        rng = np.random.default_rng(0)
        b = rng.standard_normal(len(self.Z)) * np.sqrt(self.w2)
        b -= self.w2 * (self.N @ (self.N.T @ b)) if self.N.shape[1] else 0.0
        x = self.solve(b[:, None])[:, 0]
        return bool(np.linalg.norm(Kzz @ x - b) <= 1e-8 * np.linalg.norm(b))

    def solve(self, B: np.ndarray) -> np.ndarray:
        """``X`` (|Z| x k) with ``K_ZZ X = B`` on the DOFs not held, its ``N`` part taken out."""
        X = np.zeros((len(self.Z), B.shape[1]))
        if self.factor is not None:
            X[self.free] = self.factor.solve(np.ascontiguousarray(B[self.free]))
        if self.N.shape[1]:
            X -= self.N @ (self.N.T @ (self.w2[:, None] * X))
        return X

    def condensed(self, V: np.ndarray) -> np.ndarray:
        """``-K_ZZ^+ K_Zm V_m``: the rows on ``Z`` of the static condensation of ``V``'s mass
        rows (|Z| x k)."""
        return self.solve(-np.asarray(self.K_Zm @ V[self.m]))

    def directions(self, loads) -> np.ndarray:
        """``[K_ZZ^+ F_Z, N]`` (n x j, zero off ``Z``): the loads' responses on ``Z`` and the
        massless rigid motions, orthonormal in the ``w2`` norm."""
        F = sp.csr_matrix(loads)[self.Z]
        cols = F.getnnz(axis=0) > 0
        D = self.solve(F[:, cols].toarray()) if cols.any() else np.zeros((len(self.Z), 0))
        Dz = _w_orth(np.hstack([self.N, D]), self.w2, SPLIT_RTOL)
        V0 = np.zeros((len(self.Z) + len(self.m), Dz.shape[1]))
        V0[self.Z] = Dz
        return V0


def _w_orth(D: np.ndarray, w2: np.ndarray, rtol: float = SPLIT_RTOL) -> np.ndarray:
    """An orthonormal basis (in the ``w2`` norm) of the span of ``D``'s columns, down to ``rtol``
    of its largest singular value (each column scaled to unit norm first)."""
    if not D.shape[1]:
        return D
    w = np.sqrt(w2)[:, None]
    size = np.linalg.norm(w * D, axis=0)
    D = D[:, size > 0] / size[size > 0]
    if not D.shape[1]:
        return D
    U, s, _ = sla.svd(w * D, full_matrices=False)
    return U[:, s > rtol * s[0]] / w


def _w_orthonormal(split: MasslessSplit, V0: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """``[V0, extra]`` (both zero off ``Z``), ``extra`` made orthogonal to ``V0`` first in the
    ``w2`` norm."""
    if not extra.shape[1]:
        return V0
    Z = split.Z
    E = extra[Z] - V0[Z] @ (V0[Z].T @ (split.w2[:, None] * extra[Z]))
    E = _w_orth(E, split.w2, MASSLESS_RTOL)
    out = np.zeros((len(V0), E.shape[1]))
    out[Z] = E
    return np.hstack([V0, out])


def _m_qr(Psi: np.ndarray, M, scale=None, dependent: float = 1e-14, block: int = 16) -> tuple:
    """``Psi / scale = Q R`` with ``Q^T M Q = I``: Gram-Schmidt in the M inner product, ``Q`` of
    the independent columns only (``R`` has a row for each).

    The columns of ``Psi / scale`` must have unit M-norm. ``block`` columns at a time, each
    block is first orthogonalised against the columns kept before it in level-3 passes (block
    CGS), a second pass when the first shrank a column by more than ``1/sqrt(2)``
    (Daniel-Gragg-Kaufman-Stewart); then column by column against the block's own kept columns,
    and a column that shrinks there (or still did in the second block pass) is orthogonalised
    against every kept column again while a pass shrinks it so, up to four passes: ``Q`` stays
    orthonormal to round-off. A column with less than ``dependent`` left is numerically in the
    span of the previous ones and is left out of ``Q`` (a zero row of ``R``, dropped by the
    SVD). (A composite set holds the same component modes from every configuration: most of
    its columns are dependent, and column by column against every column before, the dropped
    ones' zeros included, took 0.30-0.47 s for the 78 columns of the medium rotor's set.)
    """
    n, k = Psi.shape
    scale = np.ones(k) if scale is None else np.asarray(scale, dtype=float)
    Q = np.empty((n, k), order="F")  # column-major: Q[:, :q] one block for BLAS
    MQ = np.empty((n, k), order="F")
    R = np.zeros((k, k))
    q = 0
    # one block's room, reused: a fresh n x block array each time cost as much in page faults
    # (first touches of new memory) as the arithmetic on it
    room = np.empty((n, min(block, k)), order="F")
    for c0 in range(0, k, block):
        c1 = min(c0 + block, k)
        X = room[:, :c1 - c0]
        np.divide(Psi[:, c0:c1], scale[c0:c1], out=X)
        nrm, passes, MX = np.ones(c1 - c0), 0, None
        again = np.zeros(c1 - c0, dtype=bool)  # still shrinking after the block passes
        while q and passes < 2:
            H = MQ[:, :q].T @ X
            X = blas.dgemm(-1.0, Q[:, :q], H, 1.0, X, overwrite_c=True)  # X - Q H, in place
            R[:q, c0:c1] += H
            MX = spmm(M, X)
            new = np.sqrt(np.maximum(np.einsum("ij,ij->j", X, MX), 0.0))
            again = (new < nrm / np.sqrt(2.0)) & (new >= dependent)
            nrm, passes = new, passes + 1
            if not again.any():
                break
        if MX is None:
            MX = spmm(M, X)
        q0 = q
        for i in range(c1 - c0):
            v, Mv, p, lo = X[:, i], MX[:, i], passes, 0 if again[i] else q0
            carried = False
            while nrm[i] >= dependent and p < 4 and q > lo:
                h = MQ[:, lo:q].T @ v
                v = v - Q[:, lo:q] @ h
                R[lo:q, c0 + i] += h
                # M v carried, M (v - Q h) = M v - (M Q) h: its error is eps of the column's
                # norm before the pass, and v^T (M v) has it times |v|, so the norm it gives is
                # good to eps / |v| relative: enough to tell a shrinking or a dependent column
                # (|v| < 1e-14) apart. A kept column's M v is a product of its own (below).
                # (A product with M a pass, for the many nearly dependent columns of a
                # composite set, was most of the reductions' time.)
                Mv = Mv - MQ[:, lo:q] @ h
                carried = True
                new = float(np.sqrt(max(v @ Mv, 0.0)))
                shrunk = new < nrm[i] / np.sqrt(2.0)
                nrm[i], p, lo = new, p + 1, 0
                if not shrunk:
                    break
            if nrm[i] >= dependent and carried:
                Mv = spmm(M, v)
                nrm[i] = float(np.sqrt(max(v @ Mv, 0.0)))
            if nrm[i] >= dependent:
                R[q, c0 + i] = nrm[i]
                Q[:, q] = v / nrm[i]
                MQ[:, q] = Mv / nrm[i]
                q += 1
    return Q[:, :q], R[:q]


def project_sets(system, sets, projection_assembled=None) -> dict[str, np.ndarray]:
    """Stack ``P_c Phi`` over the configuration sets ``[(Assembled, Phi_n x k), ...]`` per component.

    With ``projection_assembled`` (the paper's variant) every set is projected with that one
    configuration's ``P_c`` instead of its own.
    """
    out = {name: [] for name in system.components}
    for asm, Phi in sets:
        use = projection_assembled if projection_assembled is not None else asm
        for name in system.components:
            out[name].append(np.asarray(use.P_c(name) @ Phi))
    return {k: np.hstack(v) for k, v in out.items()}


def rigid_modes(comp: Component) -> np.ndarray:
    """The component's rigid-body modes, mass-orthonormal (geometric: exact null space of K):
    every part's six, less what its supports hold
    (:func:`reduction.system.component_rigid_motions`; a pinned or a two-body component's
    were taken as none or as one body's six: a singular K inverted, 13x its gain, or a zero
    pivot)."""
    from .system import component_rigid_motions

    if comp.supported or comp.bodies > 1:
        R = component_rigid_motions(comp)
        if not R.shape[1]:
            return R
    else:
        R = comp.rigid_body_vectors(comp.mass_properties()["center"] if comp.M.nnz
                                    else (0, 0, 0))
    V, _ = orthonormalize(R, comp.M, 1e-10, comp.name)
    return V


def keeps_whole(comp: Component) -> bool:
    """A rigid component, or one of at most six DOFs, keeps its whole space in every method's
    basis (nothing to reduce)."""
    return comp.rigid or comp.n <= 6


def pa_bases(system, Psi: dict, rtol: float = 1e-8, add_rigid: bool = False) -> dict[str, Basis]:
    """Orthonormalised component bases from projected vectors (P&A, or EP&A system level).

    Rigid components keep their full 6-DOF space. ``add_rigid`` puts each free component's own
    rigid-body modes in front (the component-level variant needs them). The massless
    directions of the projected vectors are kept too (:func:`orthonormalize`): ``V^T M V =
    diag(I, 0)`` (without them the component-level variant's basis lost a lumped beam's
    rotations, and with them its static exactness: gains 25% off, a twist's 1e-28 for 0.012,
    fuzz round 22).
    """
    bases = {}
    for name, comp in system.components.items():
        if keeps_whole(comp):
            # (its whole space: comp.n vectors, none dropped, as Craig-Bampton's; the composite
            # set's count here made projected - dropped differ from dofs)
            bases[name] = Basis(name, np.linalg.inv(np.linalg.cholesky(comp.M.toarray())).T,
                                comp.n, 0, {"full": comp.n})
            continue
        X = Psi[name]
        parts = {"projected": X.shape[1]}
        R = rigid_modes(comp) if add_rigid else np.zeros((comp.n, 0))
        if R.shape[1]:
            X = np.hstack([R, X])
            parts["rigid"] = R.shape[1]
        V, dropped = orthonormalize(X, comp.M, rtol, name, K=comp.K, massless=True,
                                    loads=attachment_loads(system, name),
                                    split=massless_split(comp))
        bases[name] = Basis(name, V, Psi[name].shape[1], dropped, parts)
    return bases


def _rigid_motions(comp: Component) -> np.ndarray:
    """The component's geometric rigid motions (:func:`reduction.system.component_rigid_motions`)
    where it has DOFs without mass (else none: nothing needs them)."""
    from .system import component_rigid_motions

    diag = comp.M.diagonal()
    return component_rigid_motions(comp) if np.any(~(diag > 0)) else np.zeros((comp.n, 0))


_SPLITS: dict[int, tuple] = {}  # id(component) -> (weakref to it, its split or None)
_SPLITS_LOCK = threading.Lock()


FRAME_RTOL = 1e-12
"""Of a node's largest mass eigenvalue (and of ``M``'s rows, checked): a smaller one is a
direction without mass (:func:`_mass_frames`)."""


FRAME_ROWS = 1 << 16  # rows of M read at a time by _mass_frames


def _mass_frames(comp: Component):
    """``Q`` (n x n, orthogonal, block-diagonal by node, ``csr``) turning each node's DOFs to
    the eigenvectors of its 6 x 6 block of ``M`` where that block has a direction without mass
    that is no DOF of its own (a CBAR with offsets puts its mass at the offset points, and its
    twist about the offset line has no inertia: a rotation and translations together); other
    nodes keep their DOFs. ``Q.massless``: the turned DOFs without mass. ``None`` where every
    direction without mass is a DOF already (a lumped line's rotations), or where ``M``'s rows
    beyond the node blocks give the turned directions mass (consistent masses coupling nodes
    otherwise than through those directions)."""
    dofs = np.asarray(comp.dofs)
    whole = np.all(dofs >= 0, axis=1)
    if not whole.any() or comp.n < 6:
        return None
    node = np.full(comp.n, -1)
    slot = np.full(comp.n, -1)
    rows, cols = np.nonzero(dofs >= 0)
    node[dofs[rows, cols]], slot[dofs[rows, cols]] = rows, cols
    blocks = np.zeros((len(dofs), 6, 6))
    Mr = sp.csr_matrix(comp.M)
    for r0 in range(0, comp.n, FRAME_ROWS):  # (rows in chunks: a 1e6-DOF M's triplets are GBs)
        Mc = Mr[r0:r0 + FRAME_ROWS].tocoo()
        row = Mc.row + r0
        same = (node[row] == node[Mc.col]) & (node[row] >= 0)
        np.add.at(blocks, (node[row[same]], slot[row[same]], slot[Mc.col[same]]),
                  Mc.data[same])
    blocks = 0.5 * (blocks + np.swapaxes(blocks, 1, 2))
    lam, E = np.linalg.eigh(blocks)
    top = np.abs(lam).max(axis=1, keepdims=True)
    null = (lam <= FRAME_RTOL * np.maximum(top, 1e-300)) & whole[:, None] & (top > 0)
    # a null direction that is a DOF of its own (|e| = 1 on one slot) needs no turn
    aligned = np.isclose(np.abs(E).max(axis=1), 1.0, rtol=0, atol=1e-12)
    turn = np.any(null & ~aligned, axis=1)
    if not turn.any():
        return None
    n = comp.n
    idx = dofs[turn]  # (T, 6): a turned node's column j is its block's eigenvector j
    rows6 = np.broadcast_to(idx[:, :, None], (len(idx), 6, 6))
    cols6 = np.broadcast_to(idx[:, None, :], (len(idx), 6, 6))
    keep = np.setdiff1d(np.arange(n), idx.ravel())
    Q = sp.csr_matrix((np.r_[E[turn].ravel(), np.ones(len(keep))],
                       (np.r_[rows6.ravel(), keep].astype(np.int64),
                        np.r_[cols6.ravel(), keep].astype(np.int64))), shape=(n, n))
    massless = np.sort(idx[null[turn]]).astype(np.int64)
    MQ = (comp.M @ Q[:, massless]).toarray()
    if np.abs(MQ).max(initial=0.0) > FRAME_RTOL * abs(comp.M).max():
        return None
    Q.massless = massless
    return Q


def _without_rows(A: sp.csr_matrix, idx: np.ndarray) -> sp.csr_matrix:
    """``A`` with rows and columns ``idx`` exactly zero."""
    keep = np.ones(A.shape[0])
    keep[idx] = 0.0
    D = sp.diags(keep)
    return sp.csr_matrix(D @ A @ D)


def massless_split(comp: Component) -> MasslessSplit | None:
    """The :class:`MasslessSplit` of a component (``None``: no DOF without mass, or none can
    be made), made once per component object: every method's bases and every study variant
    use the same (a lumped deck's ``K_ZZ`` factorised once, not once a basis)."""
    key = id(comp)
    with _SPLITS_LOCK:
        held = _SPLITS.get(key)
        if held is not None and held[0]() is comp:
            return held[1]
    Q = _mass_frames(comp)
    if Q is not None:
        # (M's massless rows in the turned frames are its round-off: exact zeros there)
        My, Ky = sp.csr_matrix(Q.T @ comp.M @ Q), sp.csr_matrix(Q.T @ comp.K @ Q)
        My = _without_rows(My, Q.massless)
        from .system import component_rigid_motions

        split = MasslessSplit.of(My, Ky, np.asarray(Q.T @ component_rigid_motions(comp)))
        if split is not None:
            split.Q, split.My, split.Ky = Q, My, Ky
    else:  # (none without a DOF of zero mass: _rigid_motions then none either)
        split = MasslessSplit.of(comp.M, comp.K, _rigid_motions(comp))
    with _SPLITS_LOCK:
        _SPLITS[key] = (weakref.ref(comp, lambda _, key=key: _SPLITS.pop(key, None)), split)
    return split


def attachment_loads(system, name: str) -> sp.csr_matrix:
    """``F_a`` of a component: unit loads on every connection DOF and every input DOF (n_c x a).

    Loads are columns of ``T^T`` so that a connection on a dependent node (a second connection of
    a rigid body, a spider slave) still loads the independent DOFs it acts through.
    """
    comp = system.components[name]
    cols = [comp.dof_rows(conn.node).T for conn in comp.connections.values()]
    return sp.hstack([*cols, input_loads(system, name)]).tocsr()


def input_loads(system, name: str) -> sp.csr_matrix:
    """The unit loads of the system's inputs on component ``name`` (n_c x l, a column per
    input term on it; :func:`attachment_loads`' last columns, Craig-Bampton's massless
    loads)."""
    comp = system.components[name]
    cols = [comp.dof_rows(t.node, [t.slot]).T for sig in system.inputs for t in sig.terms
            if t.component == name]
    return sp.hstack(cols).tocsr() if cols else sp.csr_matrix((comp.n, 0))


def attachment_flexibility(system, name: str, F_a) -> np.ndarray:
    """``P^T S P F_a`` of a component by its own sparse solve (a sweep shares one per component:
    :meth:`reduction.sweep.Sweep.attachment_flexibility`)."""
    from .factor import FactorizationError
    from .statics import attachment_flexibility as flex

    comp = system.components[name]
    R = rigid_modes(comp)
    try:
        # (the loaded DOFs: the rows F_a has entries in, not its CSR column indices, which
        # named DOFs 0..a-1: an IndexError on a one-element link)
        return flex(comp.K, comp.M, R, F_a, a_dofs=np.unique(sp.csr_matrix(F_a).nonzero()[0]))
    except FactorizationError as e:  # (an internal error: a zero pivot)
        n_lost = 6 * comp.bodies - R.shape[1] if not comp.supported else 0
        lost = f" ({n_lost} of them here)" if n_lost > 0 else ""
        e = str(e).replace(" (the matrix is not positive definite: use spd=False?)", "")
        # (the backend's hint to its caller, not to a user: fuzz round 21)
        raise ModelError(
            f"{comp.source}: component {name!r}: its stiffness held on a determinate support "
            f"of its {R.shape[1]} rigid-body modes with mass is singular ({e}): a rigid-body "
            f"motion without mass{lost} (a beam with lumped mass and no rotary inertia "
            "turning about its own axis), or a mechanism; "
            "component-level EP&A balances the attachment loads by rigid-body inertia: give "
            "that motion mass (consistent mass, PARAM,COUPMASS,1, or a [[mass]] with inertia), "
            "or use pa, epa-system or cb") from None


def epa_component_bases(system, pa: dict[str, Basis], rtol: float = 1e-8,
                        flexibility=None) -> dict[str, Basis]:
    """EP&A component level: ``[Theta_c, Psi_res]`` orthonormalised, per flexible component.

    ``Theta_c = V_c T_c`` from the projected component eigenproblem (the component's own rigid
    modes are in ``V_c``: :func:`pa_bases` with ``add_rigid``), and
    (:func:`reduction.statics.residual_attachment_modes`)

        Psi_res = (P^T S P - Theta_f Lambda_f^-1 Theta_f^T) F_a,   P = I - M Theta_r Theta_r^T

    ``P^T S P`` is the inertia-relief flexibility: the sum over all flexible modes of the free
    component, so ``Psi_res`` is the static part of the component's truncated modes under unit
    loads at its interface and input DOFs. ``flexibility(name, F_a)`` gives ``P^T S P F_a``
    (default :func:`attachment_flexibility`).

    A basis with massless directions (``V = [V_m, V_0]``, ``V^T M V = diag(I, 0)``) has its
    projected modes with those coordinates condensed statically (``q_0 = -K_00^-1 K_0m q_m``:
    the massless DOFs' own equilibrium, as the full order's modes have it), and the result keeps
    the massless directions of ``[Theta, Psi_res]``.
    """
    from .statics import residual_attachment_modes

    flexibility = flexibility or (lambda n, F: attachment_flexibility(system, n, F))
    out = {}
    for name, comp in system.components.items():
        b = pa[name]
        if keeps_whole(comp):
            out[name] = b
            continue
        V = b.V
        lam, Theta, idle = _projected_modes(V, comp.K, comp.M)
        nr = b.parts.get("rigid", 0)  # (pa_bases put the rigid modes first: add_rigid)
        Fa = attachment_loads(system, name)
        flex = flexibility(name, Fa)
        Psi_res = residual_attachment_modes(comp.K, comp.M, Theta[:, :nr], Theta[:, nr:],
                                            lam[nr:], F_a=Fa, F_e_F_a=flex)
        Psi_res = _without_round_off(Psi_res, flex, comp.K)
        Vn, dropped = orthonormalize(np.hstack([Theta, idle, Psi_res]), comp.M, rtol, name,
                                     K=comp.K, massless=True, loads=Fa,
                                     split=massless_split(comp))
        parts = dict(b.parts)
        parts["residual"] = Psi_res.shape[1]
        out[name] = Basis(name, Vn, b.projected, b.dropped + dropped, parts)
    return out


def _projected_modes(V, K, M) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lambda, Theta = V T, idle)``: the modes of ``(V^T K V, V^T M V)`` for ``V^T M V =
    diag(I, 0)`` (:func:`orthonormalize`), the massless coordinates condensed statically,
    ``q_0 = -K_00^-1 K_0m q_m``; ``Theta^T M Theta = I``, ``Theta^T K Theta = diag(lambda)``.

    ``idle``: the massless directions that strain nothing either (a lumped CBAR line's twist, a
    rigid motion without mass), which no condensation takes: kept beside the modes (as
    round-off "stiffness" inverted, they had cost the system a rigid-body mode)."""
    Kr = V.T @ spmm(K, V)
    Kr = 0.5 * (Kr + Kr.T)
    mass = np.einsum("ij,ij->j", V, spmm(M, V)) > 0.5  # (1 or 0 to round-off)
    if mass.all():
        lam, T = sla.eigh(Kr)
        return lam, V @ T, np.zeros((len(V), 0))
    m, z = np.flatnonzero(mass), np.flatnonzero(~mass)
    mu, E = np.linalg.eigh(Kr[np.ix_(z, z)])
    live = mu > 1e-12 * max(float(np.abs(Kr).max()), 1e-300)
    Z = V[:, z] @ E  # (the massless directions, K-orthogonal)
    Eb = E[:, live]
    G = -(Eb / mu[live]) @ (Eb.T @ Kr[np.ix_(z, m)])
    lam, T = sla.eigh(Kr[np.ix_(m, m)] + Kr[np.ix_(m, z)] @ G)
    return lam, V[:, m] @ T + V[:, z] @ (G @ T), Z[:, ~live]


RESIDUAL_RTOL = 1e-8
"""A residual attachment mode whose strain energy is below this fraction of its static
response's (the modes hold that response already) is round-off (:func:`_without_round_off`)."""


def _without_round_off(Psi_res, flex, K) -> np.ndarray:
    """The columns of ``Psi_res`` that are more than round-off of their static responses
    ``flex`` (``F_e F_a``), in the energy norm: a residual the kept modes already hold is the
    difference of two equal vectors, noise of no symmetry, and ``orthonormalize`` scales every
    column to unit size first: that noise entered a held forearm's basis as three directions
    that mixed its in-plane and out-of-plane motions (a zero pair read 1e-3 of its bound)."""
    if not Psi_res.shape[1]:
        return Psi_res
    e_res = np.abs(np.einsum("ij,ij->j", Psi_res, spmm(K, Psi_res)))
    e_all = np.abs(np.einsum("ij,ij->j", flex, spmm(K, flex)))
    return Psi_res[:, e_res > RESIDUAL_RTOL**2 * e_all]
