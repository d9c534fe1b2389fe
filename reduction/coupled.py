"""One factorisation per component, reused at every configuration of a sweep.

The system operator at a configuration is ``A_nn(alpha) = P(alpha)^T A P(alpha)`` with the
block-diagonal ``A = diag(K_c - sigma M_c)`` of the components, which does not depend on the
angles: only ``P(alpha)`` does, through the joints, which touch a few connection DOFs. So the
components are factorised once, and a solve at any configuration is a saddle-point solve on the
stacked component DOFs ``u`` with the joint constraints ``C(alpha) u = 0`` (``l`` rows):

    [[A, C^T], [C, 0]] [u; lambda] = [f~; 0],   f~[masters] = f,  f~[slaves] = 0,

    w = A^-1 f~,   S lambda = C w,   S = C A^-1 C^T = C Z,   u = w - Z lambda,   x = u[masters].

Then ``C u = 0``, so ``u = P x`` (``P`` is the identity on the masters), and
``P^T A P x = P^T (f~ - C^T lambda) = f`` because ``C P = 0`` and ``P^T f~ = f``. ``Z = A^-1 C^T``
is ``A^-1`` on the few columns ``J`` that ``C`` touches, which are the same at every angle and
cached, times ``C[:, J]^T``: a configuration costs no factorisation and no solve of its own.
A solve costs one solve per component (the largest dominates) plus ``O(p l)`` work.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.linalg.blas as blas
import scipy.sparse as sp

from .factor import Factor, FactorizationError, cpu_count, factorize, solves_beside_others, tall
from .system import Assembled, System

_THREADED_FROM = 20_000  # DOFs: smaller components' solves are not worth a thread


class ComponentFactors:
    """Factorisations of every component's ``K_c - sigma M_c`` at one negative shift ``sigma``.

    Parameters
    ----------
    system : System
    sigma : float
        Negative shift; ``K_c - sigma M_c`` is then positive definite for any component whose mass
        matrix is positive definite on the null space of its stiffness (every free-free component
        with mass on all its DOFs).
    backend : str
        Factorisation backend (:func:`reduction.factor.factorize`).

    Raises
    ------
    FactorizationError
        A component's ``K_c - sigma M_c`` is not positive definite (a DOF with neither stiffness
        nor mass that only the joints hold): use the assembled system's own factorisation.
    """

    def __init__(self, system: System, sigma: float, backend: str = "auto"):
        if not sigma < 0:
            raise ValueError(f"sigma={sigma:.6g}: the shift must be negative")
        self.sigma = float(sigma)
        self.blocks, self.factors, self._pool = [], [], None
        off = system.offsets
        for name, c in system.components.items():
            try:
                f = factorize((c.K - sigma * c.M).tocsr(), backend=backend, spd=True)
            except FactorizationError as e:
                self.free()
                raise FactorizationError(f"component {name!r}: K - sigma M is not positive "
                                         f"definite at sigma = {sigma:.6g} ({e})") from e
            f.sigma = self.sigma  # (a factor handed on, e.g. to Craig-Bampton, carries it)
            self.blocks.append(slice(off[name], off[name] + c.n))
            self.factors.append(f)
        self.p = system.p
        self._columns: dict[int, np.ndarray] = {}  # stacked DOF j -> A^-1 e_j
        self._blocks: dict[tuple, np.ndarray] = {}  # a J solved as one block -> A^-1 E_J
        self._joint: dict[tuple, np.ndarray] = {}  # (c, its joint DOFs) -> A_c^-1 E, c's rows

    def map(self, fn, b: np.ndarray) -> list:
        """``[fn(c, b) for c in components]``, the large ones on concurrent threads.

        Each solve runs on one thread and streams its factor (memory bound): two components'
        solves side by side use both cores, where one solve on two threads gains little.
        """
        big = [c for c, f in enumerate(self.factors) if f.n >= _THREADED_FROM]
        if len(big) < 2 or cpu_count() < 2:
            return [fn(c, b) for c in range(len(self.factors))]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=min(len(big), cpu_count()))

        def beside(c, b):  # one thread a solve: the others' solves run meanwhile
            with solves_beside_others():
                return fn(c, b)

        futures = {c: self._pool.submit(beside, c, b) for c in big}
        out = [None if c in futures else beside(c, b) for c in range(len(self.factors))]
        for c, fut in futures.items():
            out[c] = fut.result()
        return out

    def solve(self, B: np.ndarray) -> np.ndarray:
        """``A^-1 B`` on the stacked component DOFs (one block solve per component)."""
        B = np.asarray(B, dtype=float)
        X = np.empty_like(B)
        parts = self.map(lambda c, b: self.factors[c].solve(b[self.blocks[c]]), B)
        for s, x in zip(self.blocks, parts, strict=True):
            X[s] = x
        return X

    def columns(self, J: np.ndarray) -> np.ndarray:
        """``A^-1 E_J`` (p x len(J), read-only), the columns not seen before solved as one
        block; a ``J`` solved as one block before is that block (the joints' columns, asked for
        at every configuration: no copy of them each time)."""
        key = tuple(int(j) for j in J)
        if key in self._blocks:
            return self._blocks[key]
        new = [j for j in dict.fromkeys(key) if j not in self._columns]
        if new:
            E = np.zeros((self.p, len(new)))
            E[new, np.arange(len(new))] = 1.0
            Y = self.solve(E)
            Y.flags.writeable = False
            for k, j in enumerate(new):
                self._columns[j] = Y[:, k]
            if tuple(new) == key:
                self._blocks[key] = Y
                return Y
        out = np.column_stack([self._columns[j] for j in key]) if key else np.zeros((self.p, 0))
        out.flags.writeable = False
        return out

    def joint_columns(self, c: int, local: np.ndarray) -> np.ndarray:
        """``A_c^-1 E`` (component ``c``'s rows, contiguous) on its DOFs ``local`` that the
        joints touch: :meth:`columns` cut to the component, kept (the same at every angle)."""
        key = (c, tuple(int(j) for j in local))
        Z = self._joint.get(key)
        if Z is None:
            s = self.blocks[c]
            Z = self._joint[key] = np.ascontiguousarray(self.columns(s.start + local)[s])
        return Z

    def at(self, asm: Assembled) -> CoupledFactor:
        """The factorisation of ``P^T A P`` at ``asm``'s configuration."""
        return CoupledFactor(self, asm)

    def free(self) -> None:
        for f in self.factors:
            if hasattr(f, "free"):
                f.free()
        self.factors = []
        self._columns = {}
        self._blocks = {}
        self._joint = {}
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class CoupledFactor(Factor):
    """``(P^T A P)^-1`` at one configuration from the components' factors (module docstring)."""

    backend = "components"

    def __init__(self, parts: ComponentFactors, asm: Assembled):
        super().__init__(asm.n, spd=True)
        self.parts = parts
        self.sigma = parts.sigma
        masters = np.asarray(asm.masters)
        C = asm.C.tocsc()
        J = np.flatnonzero(np.diff(C.indptr))  # stacked DOFs the joints touch
        self.C = C[:, J].tocsr()
        Z = tall(parts.columns(J), self.C.T.toarray())  # A^-1 C^T, p x l
        S = np.asarray(self.C @ Z[J])
        S = 0.5 * (S + S.T)
        # S is positive definite when C has full row rank; a redundant constraint row makes it
        # singular, and then any lambda that solves S lambda = C w gives the same u
        w, Q = np.linalg.eigh(S)
        keep = w > 1e-12 * max(float(w.max(initial=0.0)), 1e-300)
        self._Sinv = (Q[:, keep] / w[keep]) @ Q[:, keep].T
        self._Zm = Z.T[:, masters].T  # (its masters' rows, F-ordered as the solves are)
        # masters are sorted: those of component c are the contiguous x[a:e], and its few slave
        # rows split them into runs; slices of Fortran arrays keep the copies streaming
        self._maps = []
        for s in parts.blocks:
            a, e = np.searchsorted(masters, [s.start, s.stop])
            local = masters[a:e] - s.start
            cut = np.flatnonzero(np.diff(local) != 1) + 1
            runs = [(int(r[0]), int(r[-1]) + 1, a + int(i0))
                    for r, i0 in zip(np.split(local, cut), np.r_[0, cut], strict=True) if len(r)]
            self._maps.append((a, e, runs, len(local) == s.stop - s.start))
        comp = np.searchsorted([s.stop for s in parts.blocks], J, side="right")
        self._J = [(c, J[comp == c] - parts.blocks[c].start, np.flatnonzero(comp == c))
                   for c in np.unique(comp)]
        # where each joint DOF's entry of f~ comes from: its row of x (a master), or none
        at = np.minimum(np.searchsorted(masters, J), len(masters) - 1)
        self._from = np.where(masters[at] == J, at, -1)
        self.nnz_factor = sum(f.nnz_factor or 0 for f in parts.factors) or None
        # one step of iterative refinement on the assembled operator after each solve, where
        # the coupling lost digits: a stiff block (1e10) hinged to a soft arm, the joint's
        # Schur complement of its rigid motions ~1/|sigma| cancelling, left solves 100 times
        # above their round-off floor and the Lanczos residuals at 1e-5 (fuzz round 9); a
        # sweep turns it on for a configuration whose modes miss their tolerance
        self.refine = False
        self._K, self._M = asm.K, asm.M

    def _rhs(self, c: int, b: np.ndarray) -> np.ndarray:
        """Component ``c``'s part of ``f~`` (its slave rows zero)."""
        a, e, runs, full = self._maps[c]
        if full:
            return b[a:e]
        F = np.zeros((self.parts.factors[c].n, b.shape[1]), order="F")
        for lo, hi, x0 in runs:
            F[lo:hi] = b[x0:x0 + hi - lo]
        return F

    def _component(self, c: int, b: np.ndarray) -> np.ndarray:
        """``A_c^-1`` of the component's part of ``f~``."""
        return self.parts.factors[c].solve(self._rhs(c, b))

    def _solve(self, b):
        b = np.asfortranarray(b, dtype=float)
        x = self._couple(self.parts.map(self._component, b), b.shape[1])
        if self.refine:
            r = self._residual(b, x)
            x = np.asfortranarray(x + self._couple(self.parts.map(self._component, r),
                                                   b.shape[1]))
        return x

    def _residual(self, b: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``b - (K - sigma M) x`` on the assembled system."""
        return np.asfortranarray(b - (self._K @ x - self.sigma * (self._M @ x)))

    def _couple(self, W: list, k: int) -> np.ndarray:
        """``x = (w - Z lambda)[masters]`` from the components' solves ``W`` (module text)."""
        CW = np.zeros((self.C.shape[1], k))
        for c, local, cols in self._J:
            CW[cols] = W[c][local]
        lam = self._Sinv @ (self.C @ CW)
        x = np.empty((self.n, k), order="F")
        for c, (a, e, runs, full) in enumerate(self._maps):
            if full:
                x[a:e] = W[c]
            for lo, hi, x0 in runs if not full else ():
                x[x0:x0 + hi - lo] = W[c][lo:hi]
        if not lam.size:  # (no joint)
            return x
        return blas.dgemm(-1.0, self._Zm, lam, 1.0, x, overwrite_c=True)  # x - Z lambda

    def solve_given(self, b: np.ndarray, G: list, W: list,
                    T: np.ndarray | None = None) -> np.ndarray:
        """``A(alpha)^-1 b`` from known component solves: no solve of its own.

        ``b = P^T g`` for a load ``g`` of the stacked DOFs (``g = M_s u`` for a ``u = P x``,
        say), ``G[c]`` its rows of component ``c``'s joint DOFs (:meth:`joint_rows`) and
        ``W[c] = A_c^-1 g_c``. ``f~`` (module text) differs from ``g`` on the joints' DOFs
        only (``P^T`` folds a slave's entry onto the masters its constraint names, and ``f~``
        is zero at the slaves), so ``A^-1 f~ = W + A^-1 E_J (f~ - g)[J]``, from the joint
        columns every solve uses; then :meth:`_couple`. With ``T``, of ``b T`` (``G`` and
        ``W`` of ``g T`` then; ``b``'s joint rows only are multiplied). Exact as the solves
        ``W`` are: a synthesis whose components' ``A_c^-1 M_c V_c`` were solved once has its
        shift-inverted block at every configuration without a pass over the factors
        (:meth:`reduction.warmstart.ComponentModeStart.inverted`), and a sweep the first
        Krylov block of its statics (:meth:`reduction.sweep.Sweep.signal_solves`).
        """
        b = np.asarray(b, dtype=float)
        k = b.shape[1] if T is None else T.shape[1]
        W = list(W)
        for (c, local, cols), g in zip(self._J, G, strict=True):
            src = self._from[cols]
            f = np.zeros((len(cols), k))
            f[src >= 0] = b[src[src >= 0]] if T is None else b[src[src >= 0]] @ T
            W[c] = W[c] + self.parts.joint_columns(c, local) @ (f - g)
        return self._couple(W, k)

    def joint_rows(self) -> list[tuple[int, np.ndarray]]:
        """``[(c, local rows)]``: the components the joints touch at this configuration and
        their own DOFs that they touch (:meth:`solve_given`'s ``G``, in this order)."""
        return [(c, local) for c, local, _ in self._J]

    def free(self) -> None:
        """Nothing to release here: the component factors serve the other configurations."""


def solve_together(factors: list[CoupledFactor], B: list[np.ndarray]) -> list[np.ndarray]:
    """``[f.solve(b) for f, b in zip(factors, B)]`` with one block solve per component for all.

    The configurations of a sweep share the components' factors (``factors[i].parts``): their
    right-hand sides are solved side by side, one pass over each factor for every column. A
    solve of a few columns streams the whole factor from memory for little arithmetic (at 1e6
    DOFs two columns took 1.0 s, sixteen 2.3-3.9 s), so several configurations' Krylov steps
    (two columns each for one input and one output) cost about one.
    """
    parts = factors[0].parts
    if any(f.parts is not parts for f in factors):
        raise ValueError("solve_together: the factors do not share their components' factors")
    B = [np.asfortranarray(np.asarray(b, dtype=float).reshape(f.n, -1)) for f, b in
         zip(factors, B, strict=True)]
    widths = np.cumsum([0] + [b.shape[1] for b in B])

    def component(c, _):
        F = np.hstack([f._rhs(c, b) for f, b in zip(factors, B, strict=True)])
        return parts.factors[c].solve(np.asfortranarray(F))

    W = parts.map(component, None)
    X = [f._couple([w[:, widths[i]:widths[i + 1]] for w in W], B[i].shape[1])
         for i, f in enumerate(factors)]
    # (the refinement of CoupledFactor._solve, for the factors that ask for it: together too)
    again = [i for i, f in enumerate(factors) if f.refine]
    if again:
        plain = [factors[i] for i in again]
        for f in plain:  # (the corrections' own solves unrefined: one step)
            f.refine = False
        try:
            dX = solve_together(plain, [factors[i]._residual(B[i], X[i]) for i in again])
        finally:
            for f in plain:
                f.refine = True
        for i, dx in zip(again, dX, strict=True):
            X[i] = np.asfortranarray(X[i] + dx)
    return X


def joint_dofs(system: System) -> np.ndarray:
    """The stacked DOFs that the joints' constraints touch at any configuration: the nonzero
    columns of ``C`` at a generic one (where no entry of a rotation vanishes by chance, as the
    sines do at zero)."""
    from .system import _FullRows, constraint_matrix

    generic = {p: 37.0 + 13.0 * i for i, p in enumerate(system.parameters)}
    C, _, _ = constraint_matrix(system, generic, _FullRows(system))
    C = sp.csc_matrix(C)
    C.eliminate_zeros()
    return np.flatnonzero(np.diff(C.indptr))


def component_factors(system: System, sigma: float, backend: str = "auto"):
    """:class:`ComponentFactors`, or ``None`` when a component cannot be factorised on its own.

    The columns ``A^-1 E_J`` of every DOF any joint touches (:func:`joint_dofs`) are solved at
    once, in one block: so every configuration's :class:`CoupledFactor` finds them computed the
    same way, whichever configuration came first (a block solve's columns may differ in the last
    bits with the block's width).
    """
    try:
        parts = ComponentFactors(system, sigma, backend)
    except FactorizationError:
        return None
    parts.columns(joint_dofs(system))
    return parts
