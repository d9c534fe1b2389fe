"""Craig-Bampton component bases: fixed-interface normal modes and static constraint modes.

A component's interface is the six DOFs of every connection node, addressed through the rows of
its ``T`` (``u_node = T_node x``), so that a connection on a dependent node (a spider slave) is
held through the independent DOFs it moves with. Stacked, the rows are ``C`` (b x n); keeping
``r = rank C`` independent rows and ``r`` pivot DOFs ``p`` with ``C_p = C[:, p]`` nonsingular, the
rest ``i`` interior,

    x = E u + N x_i,   E = [C_p^-1; 0],   N = [-C_p^-1 C_i; I]    (rows p; i),   C x = u.

(With every connection node independent, a mesh node or a spider master, ``C`` selects DOFs:
``p`` are those DOFs, ``E`` and ``N`` selections, and ``K_ii`` the interior block of ``K``.)
The fixed-interface problem (``u = 0``) and the constraint modes (unit interface displacements,
no interior load) are

    K_ii phi = omega^2 M_ii phi,   K_ii = N^T K N,  M_ii = N^T M N,
    Psi = E - N K_ii^-1 N^T K E    (C Psi = I,  N^T K Psi = 0)

and the Craig-Bampton basis (Craig & Bampton, AIAA J. 6(7), 1968) is ``[Psi, N Phi_ik]``, with
``Phi_ik`` the lowest fixed-interface modes (``cb_modes``: a count, or every mode in a band), then
M-orthonormalised like every other basis (:func:`reduction.projection.orthonormalize`) so that
reassembly (:mod:`reduction.reassembly`) is the same.

One sparse factorisation per component: ``K_ii - sigma M_ii`` (``sigma < 0``) for the
eigensolve (:func:`reduction.eigen.modes`), reused for the constraint modes by deflated,
shifted PCG (:func:`reduction.statics.elastic_response`: the computed modes deflated, the
preconditioned condition number is ``1 + |sigma| / omega_(k+1)^2``). With no fixed-interface
modes (Guyan reduction) or a dense eigensolve, ``K_ii`` itself is factorised. A sweep's
factorisation of the whole component's ``A = K - sigma M`` serves instead where there is one
(:class:`InteriorFactor`: no factorisation of CB's own):

    [A  C^T; C  0] [x; lam] = [g; 0],   x = z - W S^-1 C z,   z = A^-1 g,  W = A^-1 C^T,  S = C W,

with ``g`` the interior load ``f`` on the interior DOFs and zero on the pivots (``N^T g = f``):
``C x = 0`` makes ``x = N y`` with ``y`` its interior rows, and ``N^T A N y = N^T g = f``
(``C N = 0``), so ``y = (K_ii - sigma M_ii)^-1 f`` for ``r`` solves once (``W``) and one a
block.

Why the basis holds the component's rigid-body motions: for ``K R = 0`` the interior part of
``R`` solves ``N^T K (E u_R + N R_i) = 0`` with ``u_R = C R``, so ``R = Psi u_R`` exactly (to the
solve's accuracy, checked: :attr:`CBBasis.rigid_span_error`). This is why all six DOFs of every
connection node are the interface (choice): the fixed-interface problem is then nonsingular for
any component a connection holds, and the constraint modes of a node span its rigid motions;
holding only the DOFs a joint locks would leave a component on a free bearing singular.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from fe import DOF_NAMES, Component, ModelError

from . import eigen, statics
from .factor import Factor, FactorizationError, factorize, spmm, tall
from .projection import Basis, input_loads, keeps_whole, orthonormalize

RANK_RTOL = 1e-10  # of the interface rows' largest pivot: smaller ones are dependent rows
START_TOL = 1e-9  # the started fixed-interface modes' tolerance (a sweep's warm start's)


@dataclass
class Interface:
    """A component's interface (module text): ``C x = u`` with ``x = E u + N x_i``.

    ``C`` (r x n, full row rank), ``labels`` (r: ``connection.dof``), ``pivots`` (r DOFs),
    ``interior`` (n - r DOFs, ascending), ``E`` (n x r) and ``N`` (n x (n - r)), both sparse;
    ``coupled``: whether ``C`` reaches interior DOFs (``C_i != 0``).
    """

    C: sp.csr_matrix
    labels: list[str]
    pivots: np.ndarray
    interior: np.ndarray
    E: sp.csr_matrix
    N: sp.csr_matrix
    coupled: bool

    @property
    def r(self) -> int:
        return self.C.shape[0]

    def interior_matrix(self, A) -> sp.csr_matrix:
        """``N^T A N`` (the interior block of ``A`` when ``C`` does not reach the interior)."""
        if not self.coupled:
            i = self.interior
            return sp.csr_matrix(A[i][:, i])
        B = (self.N.T @ sp.csr_matrix(A) @ self.N).tocsr()
        return 0.5 * (B + B.T)


def interface(comp: Component) -> Interface:
    """The interface of ``comp``: all six DOFs of every connection node (module text).

    Dependent rows (two connections on one node, or on two nodes one spider ties rigidly
    together) are dropped by a pivoted QR of the small dense block of ``C``; a second pivoted QR
    picks the pivot DOFs ``p`` that make ``C_p`` best conditioned.
    """
    if not comp.connections:
        raise ModelError(f"{comp.source}: component {comp.name!r} has no connection: "
                         "Craig-Bampton needs interface DOFs to hold")
    rows = sp.vstack([comp.dof_rows(c.node) for c in comp.connections.values()]).tocsr()
    labels = [f"{cn}.{DOF_NAMES[k]}" for cn in comp.connections for k in range(6)]
    cols = np.unique(rows.indices)
    D = rows[:, cols].toarray()  # b x q, q small: the DOFs the connection nodes move with
    # independent rows: pivoted QR of D^T picks them one after the other
    _, R, piv = sla.qr(D.T, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    r = int(np.sum(d > RANK_RTOL * max(d[0], 1e-300))) if len(d) else 0
    keep = np.sort(piv[:r])
    D, rows = D[keep], rows[keep]
    labels = [labels[k] for k in keep]
    # pivot DOFs: pivoted QR of D (r x q)
    _, _, cp = sla.qr(D, mode="economic", pivoting=True)
    p_local = cp[:r]
    pivots = cols[p_local]
    Cp_inv = np.linalg.inv(D[:, p_local])
    n = comp.n
    is_p = np.zeros(n, bool)
    is_p[pivots] = True
    interior = np.flatnonzero(~is_p)
    # E: C_p^-1 on the pivot rows; N: identity on the interior rows, -C_p^-1 C_i on the pivots
    Sp = sp.csr_matrix((np.ones(r), (pivots, np.arange(r))), shape=(n, r))
    E = (Sp @ sp.csr_matrix(Cp_inv)).tocsr()
    Ci = rows[:, interior]
    Ci.eliminate_zeros()
    Si = sp.csr_matrix((np.ones(len(interior)), (interior, np.arange(len(interior)))),
                       shape=(n, len(interior)))
    N = (Si - Sp @ (sp.csr_matrix(Cp_inv) @ Ci)).tocsr() if Ci.nnz else Si
    return Interface(rows, labels, pivots, interior, E, N, bool(Ci.nnz))


@dataclass
class CBBasis:
    """One component's Craig-Bampton vectors on its DOFs, before orthonormalisation.

    ``Psi`` (n x r) constraint modes, ``Phi`` (n x k) fixed-interface modes (``N Phi_ik``),
    ``omega2`` (k,) their eigenvalues, ``rigid_span_error``: ``max |R - Psi C R|`` over the
    component's rigid motions ``R`` relative to ``max |R|`` (``None`` for a supported component),
    ``timings_s``: ``interface``, ``eigensolve``, ``constraint_modes``; ``interior``: how the
    interior was solved ("shared factorisation": a factorisation of the whole component's, an
    :class:`InteriorFactor`; "own factorisation"); ``method``: the fixed-interface eigensolve's
    (:attr:`reduction.eigen.Modes.method`: "subspace" from a sweep's synthesis, "lanczos",
    "dense"; "none" without fixed-interface modes).
    """

    interface: Interface
    Psi: np.ndarray
    Phi: np.ndarray
    omega2: np.ndarray
    rigid_span_error: float | None
    timings_s: dict = field(default_factory=dict)
    interior: str = "own factorisation"
    method: str = "none"
    # (n x l) the interior's static response to the loads on its DOFs without mass
    # (cb_vectors' ``loads``): no fixed-interface mode carries them
    Static: np.ndarray | None = None

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2 * np.pi)


class InteriorFactor(Factor):
    """``(N^T A N)^-1`` through a factorisation ``factor`` of a whole component's
    ``A = K - sigma M`` (module text): the interior solves of Craig-Bampton with no
    factorisation of their own. ``sigma``: the factor's shift (its ``sigma`` attribute)."""

    backend = "interior"

    def __init__(self, factor: Factor, itf: Interface):
        super().__init__(len(itf.interior), spd=True)
        self.factor, self.itf, self.sigma = factor, itf, float(factor.sigma)
        self.nnz_factor = factor.nnz_factor
        self.W = factor.solve(itf.C.T.toarray())
        S = np.asarray(itf.C @ self.W)
        self._S = sla.cho_factor(0.5 * (S + S.T))

    def _solve(self, b: np.ndarray) -> np.ndarray:
        g = np.zeros((self.factor.n, b.shape[1]))
        g[self.itf.interior] = b
        x = self.factor.solve(g)
        x -= self.W @ sla.cho_solve(self._S, np.asarray(self.itf.C @ x))
        return x[self.itf.interior]

    def free(self) -> None:
        """Nothing to release: the component's factorisation is its owner's (a sweep's)."""


def interior_start(itf: Interface, basis, count: int, sigma: float):
    """``(omega2, Y, M_ii Y)``: the lowest ``count`` Ritz pairs of ``(K, M)`` on the part of a
    component basis ``V`` that holds the interface, ``{V a : C V a = 0}``, on the interior DOFs.

    ``basis``: ``(V, M V, V^T K V, V^T M V)``, e.g. a sweep's component-mode synthesis
    (:meth:`reduction.warmstart.ComponentModeStart.component`: free-interface modes and the
    residual flexibility at the joints, the classical route to fixed-interface modes). With
    ``Z`` a basis of the null space of ``C V``, ``x = V Z w`` has ``C x = 0``, so ``x = N y``
    with ``y`` its interior rows and ``M_ii y = N^T M x``; the small pencil is solved
    shift-inverted, as the sweep's own (:meth:`~reduction.warmstart.ComponentModeStart.ritz`).
    """
    V, MV, Kv, Mv = basis
    Z = sla.null_space(np.asarray(itf.C @ V), rcond=1e-12)
    Kz, Mz = Z.T @ Kv @ Z, Z.T @ Mv @ Z
    Kz, Mz = 0.5 * (Kz + Kz.T), 0.5 * (Mz + Mz.T)
    m = len(Kz)
    count = min(count, m)
    theta, W = sla.eigh(Mz, Kz - sigma * Mz, subset_by_index=[m - count, m - 1])
    theta, W = theta[::-1], W[:, ::-1]
    W = Z @ (W / np.sqrt(theta))
    return sigma + 1.0 / theta, tall(V, W)[itf.interior], np.asarray(itf.N.T @ tall(MV, W))


START_GUARDS = 16  # start columns beyond the wanted modes (its start takes 2-3 block
# solves to converge, where a sweep's synthesis takes one: reduction.sweep.WARM_GUARDS, 8)


def with_interface_flexibility(comp: Component, basis, op: InteriorFactor,
                               levels: int = 3) -> tuple:
    """``basis`` (:func:`interior_start`) grown by the interface's attachment flexibility
    ``W = A^-1 C^T`` (``op``'s) and ``levels`` Krylov steps of it, ``(A^-1 M)^j W``, each
    block ``M``-orthogonalised against what the basis holds before it is normalised (so that
    its new part is not lost to round-off: the synthesis' own deflated levels,
    :mod:`reduction.warmstart`); columns the basis holds already are dropped.

    A sweep's synthesis has the flexibility at the DOFs its joints lock; the interface holds
    all six DOFs of each connection node (a bearing's free spin among them). Without the rest
    the rotor's fixed-interface Ritz frequencies at `medium` were up to 1e-3 off and the
    iterations took 7 block solves; with them within 1e-10, and 3 block solves (the stator 2).
    """
    from .warmstart import _m_basis

    V, MV, Kv, Mv = basis
    M = comp.M
    parts, mparts = [V], [MV]
    Z = op.W
    for level in range(levels + 1):
        if level:
            Z = op.factor.solve(spmm(M, Z))
        size = np.sqrt(np.abs(np.einsum("ij,ij->j", Z, spmm(M, Z))))
        for _ in range(2):  # twice is enough (Kahan)
            for B, MB in zip(parts, mparts, strict=True):
                Z = Z - tall(B, MB.T @ Z)
        MZ = spmm(M, Z)
        new = np.sqrt(np.abs(np.einsum("ij,ij->j", Z, MZ))) > NEW_PART * size
        if not new.any():
            break
        Z, MZ = _m_basis(Z[:, new], M, with_mv=True, MV=MZ[:, new])
        parts.append(Z)
        mparts.append(MZ)
    if len(parts) == 1:
        return basis
    Vn, MVn = np.hstack(parts[1:]), np.hstack(mparts[1:])
    KVn = spmm(comp.K, Vn)
    Kx = V.T @ KVn
    Kv2 = np.block([[Kv, Kx], [Kx.T, Vn.T @ KVn]])
    Mx = MV.T @ Vn
    Mv2 = np.block([[Mv, Mx], [Mx.T, Vn.T @ MVn]])
    return np.hstack([V, Vn]), np.hstack([MV, MVn]), 0.5 * (Kv2 + Kv2.T), 0.5 * (Mv2 + Mv2.T)


NEW_PART = 1e-6  # a column whose part new to the basis is below this fraction of it: dropped


def fixed_interface_modes(comp: Component, itf: Interface, Kii, Mii, spec,
                          factor: Factor | None = None, start=None) -> eigen.Modes | None:
    """The lowest modes of ``(K_ii, M_ii)``: ``spec`` of them (at most ``n_i``), or
    ``{"band_hz": [lo, hi]}``: computed (doubling the count) until one lies above ``hi``, every
    one in ``[lo, hi]`` kept. ``None`` when none is asked for (Guyan reduction). ``factor``:
    a factorisation of ``K_ii - sigma M_ii`` with its ``sigma`` (an :class:`InteriorFactor`)
    to solve with instead of one of its own. ``start``: a component basis
    (:func:`interior_start`) whose Ritz vectors start block shift-invert iterations through
    ``factor`` (:func:`reduction.eigen.modes` ``method="subspace"``: one block solve when
    they are converged, block Lanczos if they do not converge); with a band, its Ritz
    frequencies (upper bounds) set the first count."""
    # the modes of finite frequency: one a DOF with mass (a lumped model's massless rotations
    # are static; more were numpy's "6 of the 18 requested modes have no mass", fuzz round 21)
    n_all = Kii.shape[0]
    ni = eigen.mass_rank(Mii)
    band = spec["band_hz"] if isinstance(spec, dict) else None
    count = min(ni, 20) if band is not None else min(int(spec), ni)
    if band is None and int(spec) > ni:  # (all of them were kept without a word)
        massless = f" ({n_all - ni} of its {n_all} without mass)" if ni < n_all else ""
        warnings.warn(f"{comp.source}: component {comp.name!r}: cb_modes = {int(spec)}, but it "
                      f"has {ni} interior DOFs with mass{massless}: all {ni} fixed-interface "
                      "modes are kept (with the constraint modes they span the component's "
                      "motions with mass; its DOFs without mass follow them statically)",
                      stacklevel=2)
    if count == 0:
        return None
    kw = {}
    if start is not None and isinstance(factor, InteriorFactor):
        start = with_interface_flexibility(comp, start, factor)
        w, Y, MY = interior_start(itf, start, min(ni, 4 * count + START_GUARDS), factor.sigma)
        if band is not None:  # the Ritz values in the band and one above it (upper bounds)
            count = min(int(np.sum(w <= (2 * np.pi * band[1]) ** 2)) + 1, ni)
        b = min(count + START_GUARDS, Y.shape[1])
        if b > count:  # (the iterations need a guard column at least)
            kw = {"start": Y[:, :b], "start_m": MY[:, :b], "tol": START_TOL}
    md = _modes(comp, itf, Kii, Mii, count, None, factor, **kw)
    while band is not None and md.frequencies_hz[-1] <= band[1] and count < ni:
        count = min(2 * count, ni)
        md = _modes(comp, itf, Kii, Mii, count, md)
    if band is not None:
        f = md.frequencies_hz
        keep = (f >= band[0]) & (f <= band[1])
        if not keep.any() and not spec.get("default"):  # (silently a Guyan reduction)
            warnings.warn(f"{comp.source}: component {comp.name!r}: cb_modes band "
                          f"{band[0]:g}-{band[1]:g} Hz holds no fixed-interface mode (they run "
                          f"{f[0]:.4g} to {f[-1]:.4g} Hz): its CB basis is Guyan's, constraint "
                          "modes only", stacklevel=2)
        md = eigen.Modes(md.omega2[keep], md.Phi[:, keep], 0, md.residuals[keep], md.timings_s,
                         md.sigma, md.factor, md.method, md.info)
    return md


def _modes(comp, itf, Kii, Mii, count, previous, factor=None, **start) -> eigen.Modes:
    kw = {"factor": factor, "sigma": factor.sigma, **start} if factor is not None else {}
    if previous is not None and previous.factor is not None:
        kw = {"factor": previous.factor, "sigma": previous.sigma}
    try:
        return eigen.modes(Kii, Mii, count, expected_rigid=0, **kw)
    except eigen.ModeAccuracyError as e:
        return _accurate_modes(comp, e)
    except eigen.RigidBodyCountError as e:
        raise ModelError(f"{comp.source}: component {comp.name!r}: with its connection DOFs "
                         f"({', '.join(comp.connections)}) held it can still move ({e}): "
                         "Craig-Bampton needs an interface that holds every part of it") from None


def _accurate_modes(comp, e: eigen.ModeAccuracyError) -> eigen.Modes:
    """The fixed-interface modes below the first one not accurate, with a warning; an error
    naming the component when none is (``e``: the eigensolve's, with its partial result). A
    tiny inertia on a stiff rotation (a CONM2's 1e-12) gives modes of megahertz that no
    solve resolves to 1e-6: they had stopped the study with an internal error (fuzz round
    24), far above any band of interest."""
    md = e.modes
    good = md.residuals <= ACCURATE_RESIDUAL if md is not None else np.zeros(0, bool)
    k = int(np.argmin(good)) if not good.all() else len(good)
    if k == 0:
        raise ModelError(f"{comp.source}: component {comp.name!r}: its fixed-interface modes "
                         f"cannot be computed accurately ({e})") from None
    f = md.frequencies_hz
    warnings.warn(f"{comp.source}: component {comp.name!r}: its fixed-interface modes from "
                  f"{f[k]:.4g} Hz on are not accurate (residual {md.residuals[k]:.2g}: a light "
                  "inertia on a stiff DOF, or masses of very different scales): Craig-Bampton "
                  f"keeps the {k} below, up to {f[k - 1]:.4g} Hz", stacklevel=3)
    return eigen.Modes(md.omega2[:k], md.Phi[:, :k], 0, md.residuals[:k], md.timings_s,
                       md.sigma, md.factor, md.method, md.info)


ACCURATE_RESIDUAL = 1e-6
"""A fixed-interface mode's relative residual beyond which it is not kept
(:func:`reduction.eigen.modes`' default tolerance for flexible modes)."""


def interior_solve(Kii, Mii, md: eigen.Modes | None, F: np.ndarray, where: str) -> np.ndarray:
    """``K_ii^-1 F``: deflated, shifted PCG with the eigensolve's factorisation when it has one,
    else one factorisation of ``K_ii`` and a step of iterative refinement."""
    if md is not None and md.factor is not None and md.sigma is not None and len(md.omega2):
        return statics.elastic_response(Kii, Mii, md, F, np.zeros((Kii.shape[0], 0)))
    try:
        f = factorize(sp.csr_matrix(Kii), spd=True)
    except FactorizationError as e:
        raise ModelError(f"{where}: the stiffness with the connection DOFs held is singular "
                         f"({e}): Craig-Bampton needs an interface that holds every part of "
                         "the component") from None
    X = f.solve(F)
    return X + f.solve(F - Kii @ X)


def cb_vectors(comp: Component, spec, factor: Factor | None = None, start=None,
               loads=None) -> CBBasis:
    """Constraint modes and fixed-interface modes of a flexible component (module text).

    ``factor``: a factorisation of the component's ``K - sigma M`` (``sigma < 0``, its
    ``sigma`` attribute) to solve the interior through (:class:`InteriorFactor`), e.g. a
    sweep's; else the interior is factorised here. ``start``: with ``factor``, a component
    basis to start the fixed-interface modes from (:func:`fixed_interface_modes`).

    ``loads`` (n x l, the component's input loads): those on interior DOFs without mass (a
    lumped beam's twist, a rotation without inertia) get their static response
    ``N K_ii^-1 N^T f`` (:attr:`CBBasis.Static`), in the constraint modes' solve. The
    fixed-interface modes span the interior's DOFs with mass only (their ``K``-orthogonal
    complement is ``M_ii``'s null space): without it such a load reached the model through the
    constraint modes alone (a tip twist's flexibility 5-13 times too small, fuzz round 22)."""
    t = {}
    t0 = time.perf_counter()
    itf = interface(comp)
    Kii, Mii = itf.interior_matrix(comp.K), itf.interior_matrix(comp.M)
    interior = None
    if factor is not None and Kii.shape[0] and getattr(factor, "sigma", None) is not None:
        interior = InteriorFactor(factor, itf)
    t["interface"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    md = fixed_interface_modes(comp, itf, Kii, Mii, spec, interior,
                               start if interior is not None else None) \
        if Kii.shape[0] else None
    t["eigensolve"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    KE = comp.K @ itf.E
    F = np.asarray((itf.N.T @ KE).toarray() if sp.issparse(KE) else itf.N.T @ KE)
    F0 = _massless_loads(itf, Mii, loads)
    X = interior_solve(Kii, Mii, md, np.hstack([F, F0]),
                       f"{comp.source}: component {comp.name!r}") \
        if Kii.shape[0] else np.zeros((0, itf.r))
    Psi = itf.E.toarray() - itf.N @ X[:, :itf.r]
    Static = np.asarray(itf.N @ X[:, itf.r:]) if F0.shape[1] else None
    t["constraint_modes"] = time.perf_counter() - t0
    if md is not None:
        Phi, omega2 = np.asarray(itf.N @ md.Phi), md.omega2
        if md.factor is not None and hasattr(md.factor, "free"):
            md.factor.free()
    else:
        Phi, omega2 = np.zeros((comp.n, 0)), np.zeros(0)
    return CBBasis(itf, Psi, Phi, omega2, _rigid_span_error(comp, itf, Psi), t,
                   "shared factorisation" if interior is not None else "own factorisation",
                   md.method if md is not None else "none", Static)


def _massless_loads(itf: Interface, Mii, loads) -> np.ndarray:
    """The interior parts ``N^T f`` of ``loads`` (n x l) that lie on interior DOFs without mass
    (each one's entries all there), as dense columns; (ni, 0) for none."""
    ni = itf.N.shape[1]
    if loads is None or not ni or not loads.shape[1]:
        return np.zeros((ni, 0))
    Fi = np.asarray((itf.N.T @ loads).toarray() if sp.issparse(loads) else itf.N.T @ loads)
    idle = ~(Mii.diagonal() > 0)
    on = np.abs(Fi) > 0
    keep = on.any(axis=0) & ~(on & ~idle[:, None]).any(axis=0)
    return Fi[:, keep]


def _rigid_span_error(comp: Component, itf: Interface, Psi: np.ndarray) -> float | None:
    """``max |R - Psi C R| / max |R|``: how well the constraint modes hold the rigid motions."""
    if comp.supported:
        return None
    R = comp.rigid_body_vectors(comp.nodes.mean(axis=0))
    return float(np.abs(R - Psi @ (itf.C @ R)).max() / max(np.abs(R).max(), 1e-300))


def cb_bases(system, spec, rtol: float = 1e-8, factors=None,
             starts=None) -> tuple[dict[str, Basis], dict[str, CBBasis]]:
    """Craig-Bampton bases of every component: ``[Psi, N Phi_ik]`` M-orthonormalised.

    Rigid components (and components of at most six DOFs) keep their whole space, as in
    :func:`reduction.projection.pa_bases`. ``factors(name)``: a factorisation of that
    component's ``K - sigma M`` with its ``sigma``, or ``None`` (:func:`cb_vectors`; e.g.
    :meth:`reduction.sweep.Sweep.component_factor`); ``starts(name)``: a basis of that
    component to start its fixed-interface modes from, or ``None`` (e.g.
    :meth:`reduction.sweep.Sweep.component_start`). Returns the bases and, for the flexible
    components, the :class:`CBBasis` they came from (frequencies, rigid-span check, timings).
    """
    bases, parts = {}, {}
    for name, comp in system.components.items():
        if keeps_whole(comp):
            bases[name] = Basis(name, np.linalg.inv(np.linalg.cholesky(comp.M.toarray())).T,
                                comp.n, 0, {"full": comp.n})
            continue
        cb = cb_vectors(comp, spec, factors(name) if factors is not None else None,
                        starts(name) if starts is not None else None,
                        loads=input_loads(system, name))
        extra = [] if cb.Static is None else [cb.Static]
        V, dropped = orthonormalize(np.hstack([cb.Psi, cb.Phi, *extra]), comp.M, rtol, name,
                                    K=comp.K, massless=True)
        kinds = {"constraint": cb.Psi.shape[1], "fixed_interface": cb.Phi.shape[1]}
        if extra:
            kinds["massless_loads"] = cb.Static.shape[1]
        bases[name] = Basis(name, V, sum(kinds.values()), dropped, kinds)
        parts[name] = cb
    return bases, parts
