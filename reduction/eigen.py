"""Lowest modes of a sparse pencil ``(K, M)``, safe for a singular ``K`` (free-free structures).

    K Phi = M Phi Lambda,   Phi^T M Phi = I,   Lambda = diag(omega_i^2)

Shift-invert with a negative shift ``sigma``: ``A = K - sigma M`` is positive definite even when
``K`` has rigid-body modes, and the modes are those of the ``M``-self-adjoint operator

    OP = A^{-1} M,   OP phi = theta phi,   theta = 1 / (omega^2 - sigma),

whose largest ``theta`` are the lowest ``omega^2``. Methods:

``"lanczos"`` (default)
    Block Lanczos in the ``M`` inner product with full reorthogonalisation and thick restarts:
    each step is one block solve with ``A``'s factor (one pass over the factor for ``p``
    right-hand sides), and a block of ``p >= 6`` captures the six-fold rigid-body eigenvalue
    ``theta = 1/|sigma|`` and the double modes of axisymmetric shells at once.
``"arpack"``
    scipy's ``eigsh`` (implicitly restarted Lanczos) with ``OPinv`` from the same factor.
``"dense"``
    ``scipy.linalg.eigh`` for tiny models.
``"lobpcg"``
    For models too large to factorise: LOBPCG preconditioned by pyamg smoothed aggregation with
    the rigid-body near-null space. It converges slowly on thin shells; its residuals are reported
    and checked like every other method's.

``"dense"`` is shift-invert too (``eigh(M, K - sigma M)``, largest ``theta``): a light mass or a
stiff spring makes ``omega^2_max`` huge, and a direct ``eigh(K, M)`` then has an absolute
eigenvalue error ``eps omega^2_max`` that can exceed the lowest flexible ``omega^2``.

Every method ends the same way (:func:`_finish`): one inverse iteration with the factor on the
whole block makes the rigid block span the null space of ``K`` to round-off and removes
high-frequency error from the flexible modes; a Rayleigh-Ritz step on the whole block follows,
and every residual is measured and checked.

Rigid-body modes are told from flexible ones by a test that no scaling of the DOFs (units,
rotations beside translations, a light mass on a stiff spring) can fool, the *strain-energy
ratio*

    rho_i = |phi_i^T K phi_i| / (|phi_i|^T |K| |phi_i|)

(``|.|`` elementwise). It is invariant under ``K -> D K D``, ``phi -> D^-1 phi`` for any diagonal
``D``, and it is the relative size of the cancellation that makes the strain energy small: the
rounding of ``K`` (assembly) and of the product perturb ``phi^T K phi`` by about
``eps |phi|^T |K| |phi|``, so the computed ``omega^2`` of a mode has a relative error of about
``eps / rho``. A rigid-body motion has ``rho`` at that round-off level (1e-17..1e-16 measured on
the Galileo models), the flexible modes of real structures far above it (5e-6 at 300 DOFs, 7e-9 at
9e4 DOFs: it falls with the square of the mesh size). A mode is rigid when ``rho <= rigid_tol``
(default 1e-12, where ``omega^2`` would carry fewer than four correct digits); a mode with
``rho`` within a factor of 100 of ``rigid_tol`` is reported as an uncertain split
(:class:`RigidBodyWarning`), and an expected count, where the caller knows one, is checked
(:class:`RigidBodyCountError`). Before any of this :func:`check_scale` rejects a pencil whose
magnitudes make it meaningless in floating point (``E = 1e-300``).
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.csgraph  # noqa: F401 - sp.csgraph
import scipy.sparse.linalg as spla

from fe import ModelError

from .factor import Factor, absolute, factorize, memory_limit, spmm, tall, tall_update

# Block Lanczos' default tolerance: about the round-off floor of the shift-inverted residual as
# a solve measures it. On the 100k-DOF benchmark cylinder the returned (refined) modes'
# shift-inverted residuals were at most 1.1e-9 whether it stopped at 1e-9 or at 1e-10, their
# K-residuals the same (1.3e-9); the step on to 1e-10 (16 more solves at 1e5 and at 1e6 DOFs)
# changed no frequency by more than 1.2e-11 (relative, 1e6 DOFs).
LANCZOS_TOL = 1e-9


class RigidBodyCountError(RuntimeError):
    """The number of rigid-body modes found differs from the number expected.

    ``found`` and ``expected`` are the two counts, ``modes`` the result (every mode computed).
    """

    def __init__(self, message: str, found: int = -1, expected: int = -1,
                 modes: Modes | None = None):
        super().__init__(message)
        self.found, self.expected, self.modes = found, expected, modes


class RigidBodyWarning(RuntimeWarning):
    """The rigid/flexible split is uncertain, or fewer modes were asked for than are rigid."""


class ModeMemoryError(ModelError, MemoryError):
    """The requested modes' dense arrays cannot fit in this machine's memory (checked before
    any work: :func:`_check_memory`). A :class:`fe.ModelError` too: a request of the model
    file's (``[reduction] modes``) or the command line's, and the command line says so."""


class ScaleError(ValueError):
    """``K`` and ``M`` whose magnitudes make the eigenproblem meaningless (:func:`check_scale`)."""


class ScaleWarning(RuntimeWarning):
    """A stiffness-to-mass scale that no structure in consistent units has (:func:`check_scale`)."""


class ModeAccuracyError(RuntimeError):
    """Modes whose residuals exceed the tolerance; ``.modes`` holds the (partial) result."""

    def __init__(self, message: str, modes: Modes | None = None):
        super().__init__(message)
        self.modes = modes


class ModeAccuracyWarning(RuntimeWarning):
    """Modes whose residuals exceed the tolerance (``on_residual="warn"``)."""


@dataclass
class Modes:
    """Mass-normalised modes, ascending: ``omega2`` (k,), ``Phi`` (n, k), ``n_rigid`` first ones rigid.

    Attributes
    ----------
    residuals : ndarray (k,)
        Flexible: ``||K phi - omega^2 M phi|| / ||K phi||``; rigid: ``||K phi|| / (||K|| ||phi||)``
        with ``||K||`` the largest absolute row sum.
    energy_ratio : ndarray (k,)
        ``rho = |phi^T K phi| / (|phi|^T |K| |phi|)``, the rigid-body test (module docstring);
        ``eps / rho`` is about the relative accuracy of ``omega^2``. Exact where it is within
        100 times the rigid-body limit; above, its lower bound ``|phi^T K phi| / (|| |K|
        ||_inf ||phi||^2)`` (:func:`energy_ratio`'s ``above``); 0 for exact (deflated)
        rigid-body modes.
    timings_s : dict
        Seconds per stage: ``factorisation`` (absent when a factor was passed in), ``eigensolve``,
        ``refine`` (refinement, Rayleigh-Ritz and residuals), ``total``.
    sigma : float or None
        The shift of the factor (``None`` for the dense and LOBPCG paths).
    factor : Factor or None
        The factorisation of ``K - sigma M``: pass it on to static solves to reuse it.
    method : str
    info : dict
        Solver counters: ``solves`` (right-hand sides), ``block_solves``, ``solve_s`` (time in
        them), ``basis``, ``restarts``, ``converged`` (Lanczos); ``iterations`` (LOBPCG);
        ``finish_solves`` (right-hand sides of the refinement).
    """

    omega2: np.ndarray
    Phi: np.ndarray = field(repr=False)
    n_rigid: int
    residuals: np.ndarray
    timings_s: dict = field(default_factory=dict)
    sigma: float | None = None
    factor: Factor | None = field(default=None, repr=False)
    method: str = ""
    info: dict = field(default_factory=dict)
    energy_ratio: np.ndarray | None = field(default=None, repr=False)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``sqrt(max(omega^2, 0)) / 2 pi``, rigid-body modes exactly zero."""
        f = np.sqrt(np.clip(self.omega2, 0.0, None)) / (2 * np.pi)
        f[: self.n_rigid] = 0.0
        return f

    @property
    def flexible(self) -> slice:
        return slice(self.n_rigid, None)


# -- shifts ------------------------------------------------------------------------------------------
def max_eigenvalue_bound(K, M) -> float:
    """Upper-bound-like estimate of ``omega^2_max``: the largest ``K_ii / M_ii``, times 2.

    For any pencil ``omega^2_max >= max_i K_ii / M_ii`` (Rayleigh quotient of a unit vector), and
    for element matrices it is within a small factor of it.
    """
    kd = np.abs(K.diagonal())
    md = np.abs(M.diagonal())
    ok = md > 0
    return 2.0 * float(np.max(kd[ok] / md[ok])) if np.any(ok) else 1.0


def mass_rank(M, small: int = 96) -> int:
    """The rank of ``M`` where it can be had cheaply: the DOFs with mass, less the rank that the
    small connected blocks of ``M``'s graph lack (a point mass off its node: six DOFs with a
    diagonal entry, rank 3, and 12 modes asked of two such nodes failed in the eigensolve).
    Blocks of more than ``small`` DOFs (element masses) count as of full rank."""
    M = sp.csr_matrix(M)
    massive = np.flatnonzero(np.asarray(abs(M).sum(axis=1)).ravel())
    if not len(massive):
        return 0
    A = M[massive][:, massive]
    A.eliminate_zeros()  # (a stored 0 would tie two blocks in A.data, not in the graph)
    A = A.tocoo()
    count, label = sp.csgraph.connected_components(A != 0, directed=False)
    sizes = np.bincount(label, minlength=count)
    # each DOF's place in its block, and the blocks of one size stacked (a lumped 1e6-DOF
    # model has 1.7e5 blocks of 6: one batched eigvalsh, not a loop)
    order = np.argsort(label, kind="stable")
    pos = np.empty_like(order)
    pos[order] = np.arange(len(order)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    b = label[A.row]
    rank = len(massive)
    for k in np.unique(sizes[sizes <= small]):
        blocks = np.flatnonzero(sizes == k)
        which = np.full(count, -1)
        which[blocks] = np.arange(len(blocks))
        e = which[b] >= 0
        D = np.zeros((len(blocks), k, k))
        np.add.at(D, (which[b[e]], pos[A.row[e]], pos[A.col[e]]), A.data[e])
        w = np.abs(np.linalg.eigvalsh(0.5 * (D + D.transpose(0, 2, 1))))
        rank -= int(np.sum(w <= 1e-12 * w.max(axis=1, keepdims=True)))
    return rank


def default_shift(K, M) -> float:
    """A negative shift ``sigma = -1e-9 * omega^2_max`` (estimate :func:`max_eigenvalue_bound`).

    ``K - sigma M`` then has a condition number near ``1e9`` whatever the mesh. Without a
    factorisation the lowest flexible eigenvalue is unknown; erring small is the safe side: a
    shift far above the wanted eigenvalues bunches their ``theta = 1/(omega^2 - sigma)`` together
    and convergence slows, while one far below them costs accuracy (round-off ``eps/|sigma|`` in
    the rigid-body cluster), which locking and the final inverse iteration recover: residuals
    stay near 1e-7 even at ``omega_1^2 / |sigma| = 5e6``, and near 1e-10 when ``|sigma|`` is
    within a few decades of ``omega_1^2``. This default lands about one decade below the first
    flexible mode of the benchmark shell cylinders and five below that of a chunky solid tube;
    pass ``frequency=`` (or ``sigma=``) when the first flexible frequency is known.

    The estimate is capped at ``1e4`` times the median ``2 K_ii / M_ii``: a few DOFs of a light
    mass on a stiff spring (a sensor, a Nastran CONM2 of grams on a CBUSH) would otherwise lift
    ``|sigma|`` decades above the lowest flexible mode, and the Krylov methods stall (a 1e-6 kg
    mass on a 1e8 N/m spring at the tip of a free beam: ``max / median = 1e10``). On the
    Galileo models the ratio is 20-4,000, below the cap.
    """
    return -1e-9 * min(max_eigenvalue_bound(K, M), 1e4 * _median_ratio(K, M))


def _median_ratio(K, M) -> float:
    """``2 median(K_ii / M_ii)`` over the DOFs with mass and stiffness (``inf`` if none)."""
    kd = np.abs(K.diagonal())
    md = np.abs(M.diagonal())
    ok = (md > 0) & (kd > 0)
    return 2.0 * float(np.median(kd[ok] / md[ok])) if np.any(ok) else np.inf


# -- plausibility of the pencil ---------------------------------------------------------------------
SCALE_LIMITS = (1e-150, 1e150)
"""Magnitudes of the entries of ``K`` and ``M`` outside which their squares under- or overflow."""
FREQUENCY_LIMITS_HZ = (1e-3, 1e12)
"""A model's highest natural frequency (estimate ``sqrt(max_eigenvalue_bound) / 2 pi``) outside
this range is implausible for a structure in consistent units: a warning."""


def check_entries(K, M) -> None:
    """:func:`check_scale`'s hard part: :class:`ScaleError` when ``K`` or ``M`` has a NaN or an
    infinite entry, or its largest entry outside :data:`SCALE_LIMITS` (``K = 0`` passes)."""
    for name, A in (("stiffness K", K), ("mass M", M)):
        data = np.asarray(A.data if sp.issparse(A) else A, dtype=float)
        # (max and min propagate a NaN and show an infinity: no n-sized temporaries, where
        # isfinite and abs wrote two of 0.4 GB for a 1e6-DOF shell's K)
        hi_lo = (float(data.max()), float(data.min())) if data.size else (0.0, 0.0)
        if not np.all(np.isfinite(hi_lo)):
            raise ScaleError(f"the {name} has {int(np.sum(~np.isfinite(data)))} NaN or infinite "
                             "entries")
        top = max(hi_lo[0], -hi_lo[1])
        if top == 0.0 and name.startswith("stiffness"):
            continue
        lo, hi = SCALE_LIMITS
        if not lo <= top <= hi:
            raise ScaleError(
                f"the {name}'s largest entry is {top:.3g}, outside [{lo:g}, {hi:g}]: its squares "
                "under- or overflow in floating point and the eigenproblem is meaningless (an "
                "absurd Young's modulus, thickness, area or density, or wrong units?)")


def check_scale(K, M) -> list[str]:
    """Cheap plausibility of the pencil's magnitudes, before any factorisation.

    Raises :class:`ScaleError` when ``K`` or ``M`` has a NaN or an infinite entry, or when the
    largest entry of either lies outside :data:`SCALE_LIMITS` (``E = 1e-300`` gives a stiffness of
    1e-300: every norm and Rayleigh quotient then underflows and each mode would come out
    "rigid", without a word). Returns warnings (also issued as :class:`ScaleWarning`) when the
    highest-frequency estimate ``f_max = sqrt(2 max_i K_ii / M_ii) / 2 pi`` lies outside
    :data:`FREQUENCY_LIMITS_HZ`: no element of a real structure in consistent units vibrates
    slower than 1 mHz or faster than 1 THz (wrong units, E, thickness, areas or densities).
    ``K = 0`` (a rigid component) passes.
    """
    out = []
    check_entries(K, M)
    if not (sp.issparse(K) and sp.issparse(M)):
        return out
    out += _check_dof_scale(K, M)
    bound = max_eigenvalue_bound(K, M)
    if bound > 0:
        f_max = np.sqrt(bound) / (2 * np.pi)
        lo, hi = FREQUENCY_LIMITS_HZ
        if not lo <= f_max <= hi:
            msg = (f"the stiffest DOF's K_ii / M_ii puts the model's highest natural frequency "
                   f"near {f_max:.3g} Hz, outside the {lo:g}-{hi:g} Hz of any structure in "
                   "consistent units: check Young's moduli, thicknesses, areas, densities and "
                   "units")
            warnings.warn(msg, ScaleWarning, stacklevel=3)
            out.append(msg)
    return out


def _check_dof_scale(K, M, warn_below: float = 1e-24, error_below: float = 1e-100) -> list[str]:
    """DOFs whose ``K_ii / M_ii`` is a vanishing fraction of the median: a part given an absurd
    Young's modulus or section (``E = 1e-300`` on one shell set) is numerically a mechanism,
    whose "rigid-body modes" would be reported as such. Below ``error_below`` times the median
    (the ratio's square root, a frequency, below 1e-50 of the model's) it is a
    :class:`ScaleError`, below ``warn_below`` (frequencies 1e-12 of the model's) a warning."""
    kd, md = np.abs(K.diagonal()), np.abs(M.diagonal())
    ok = (kd > 0) & (md > 0)
    if not np.any(ok):
        return []
    r = np.full(len(kd), np.inf)
    r[ok] = kd[ok] / md[ok]
    med = float(np.median(r[ok]))
    low = np.flatnonzero(r < warn_below * med)
    if not len(low):
        return []
    worst = int(low[np.argmin(r[low])])
    msg = (f"{len(low)} DOF(s) have a stiffness-to-mass ratio K_ii / M_ii below {warn_below:g} "
           f"times the model's median {med:.3g} (DOF {worst}: {r[worst]:.3g}): that part has "
           "numerically no stiffness and its modes would come out as rigid-body modes (an "
           "absurdly small Young's modulus, thickness, area or spring?)")
    if r[worst] < error_below * med:
        raise ScaleError(msg)
    warnings.warn(msg, ScaleWarning, stacklevel=4)
    return [msg]


SHIFT_REACH = 1e8
"""A shift ``-(2 pi f)^2`` more than this many times above the top ``omega^2`` it found: the
modes below it are lost in round-off (``K - sigma M`` is ``|sigma| M`` to 1e-16 relative)."""


def _check_frequency(K, M, frequency: float) -> None:
    """A ``frequency=`` that is a positive number whose shift has a square, and does not lie
    above the model's highest natural frequency (:func:`max_eigenvalue_bound`): there every
    mode's ``omega^2 - sigma`` is ``|sigma|`` to round-off (``--frequency 1e10`` on a beam gave
    four 'rigid-body modes' of six and its flexible modes 50% off, without a word)."""
    if not (np.isfinite(frequency) and 1e-150 < 2 * np.pi * frequency < 1e150):
        raise ScaleError(f"shift frequency {frequency:g} Hz: expected a frequency > 0 Hz that a "
                         "structure can have")
    if not (sp.issparse(K) and sp.issparse(M)):
        return
    bound = max_eigenvalue_bound(K, M)
    top = np.sqrt(max(bound, 0.0)) / (2 * np.pi)
    if bound > 0 and frequency > 10.0 * top:
        raise ScaleError(f"the shift frequency {frequency:g} Hz lies above the model's highest "
                         f"natural frequency (at most {top:.3g} Hz, from its stiffest DOF's "
                         "K_ii / M_ii): "
                         "the shift would lose every mode below it in round-off; give a "
                         "frequency near the modes wanted (e.g. the lowest flexible one), or none")


def _check_shift_reach(omega2, sigma: float, frequency: float) -> None:
    """The flexible modes found (``omega2``) reach within :data:`SHIFT_REACH` of the shift of
    ``frequency=`` (none found: nothing to check; rigid-body modes only were asked for)."""
    if not len(omega2):
        return
    top = float(np.max(omega2))
    if abs(sigma) > SHIFT_REACH * max(top, 0.0):
        found = np.sqrt(max(top, 0.0)) / (2 * np.pi)
        raise ScaleError(f"the shift frequency {frequency:g} Hz lies more than "
                         f"{np.sqrt(SHIFT_REACH):g} times above the highest mode found "
                         f"({found:.4g} Hz): those modes are "
                         "lost in the shift's round-off; give a frequency near the modes wanted "
                         "(e.g. the lowest flexible one), or none")


def shift_for_frequency(frequency_hz: float) -> float:
    """``sigma = -(2 pi f)^2`` for a frequency of interest ``f`` (e.g. the lowest flexible mode)."""
    return -float(2 * np.pi * frequency_hz) ** 2


# -- small helpers -------------------------------------------------------------------------------------
def _log(verbose: bool, msg: str) -> None:
    if verbose:
        print(f"[eigen] {msg}", file=sys.stderr, flush=True)


def _m_orthonormalize(X, M, drop_tol: float = 1e-12, rng=None, basis=None, passes: int = 2,
                      MX=None, with_mx: bool = False, out=None, work=None):
    """``M``-orthonormalise the columns of ``X`` (SVQB, ``passes`` times): ``X = Q R``,
    ``Q^T M Q = I``. The second pass is not skipped even when the carried ``M X`` says the block
    is orthonormal already: that test sees the carried product, not ``M`` itself, and skipping
    it cost the modes about 1e-8 of accuracy (captured-mode exactness tests caught it).

    ``MX`` (``M X``, if known) is carried along, so no product with ``M`` is needed; with
    ``with_mx`` the result is ``(Q, R, M Q)``. Columns that are (numerically) dependent are
    replaced by random vectors made ``M``-orthogonal to ``basis`` and ``Q`` (their row of ``R``
    is zero): a block Krylov space that has found an invariant subspace goes on in a fresh
    direction.

    ``out`` (``Q``, ``M Q``) and ``work`` (two more) are F-ordered buffers of ``X``'s shape for
    the products, where the passes would otherwise write into fresh memory: faulting its pages
    in made the 1e6 x 16 products 4-10x slower inside the Lanczos run (0.1-0.25 s against
    0.025 s, 6 s of the 1e6 benchmark).
    """
    p = X.shape[1]
    R = np.eye(p)
    if MX is None:
        MX = spmm(M, X)
    if p == 0:
        return (X, R, MX) if with_mx else (X, R)
    for k in range(passes):
        G = X.T @ MX
        G = 0.5 * (G + G.T)
        d = np.sqrt(np.maximum(np.diag(G), 1e-300))
        w, V = np.linalg.eigh(G / np.outer(d, d))
        bad = w <= drop_tol * max(w.max(), 1e-300)
        w = np.where(bad, 1.0, w)
        # X D^-1 V w^-1/2 is M-orthonormal; R = w^1/2 V^T D
        S = (V / np.sqrt(w)) / d[:, None]
        Rk = (np.sqrt(w)[:, None] * V.T) * d[None, :]
        Rk[bad] = 0.0
        bufs = (None, None)
        if k == passes - 1 and out is not None:
            bufs = out
        elif k == 0 and work is not None:  # (a first pass that is not the last)
            bufs = work
        X = tall(X, S, out=bufs[0])
        MX = tall(MX, S, out=bufs[1])
        R = Rk @ R
        if np.any(bad):
            rng = rng or np.random.default_rng(12345)
            Z = rng.standard_normal((X.shape[0], int(bad.sum())))
            for B in (basis, X[:, ~bad]):
                if B is not None and B.shape[1]:
                    Z -= B @ (B.T @ spmm(M, Z))
            X[:, bad] = _m_orthonormalize(Z, M, drop_tol, rng, passes=2)[0]
            MX[:, bad] = spmm(M, X[:, bad])
    return (X, R, MX) if with_mx else (X, R)


def _column_norms(X: np.ndarray) -> np.ndarray:
    """``||x_j||_2`` of each column: one pass over ``X`` (``np.linalg.norm(X, axis=0)`` squares
    it into a temporary first: 30 against 11 ms for 1e6 x 16)."""
    return np.sqrt(np.einsum("ij,ij->j", X, X))


def _start_block(n: int, p: int, seed: int = 0) -> np.ndarray:
    """A fixed (seeded) random start block: results are reproducible run to run."""
    return np.random.default_rng(seed).standard_normal((n, p))


# -- block Lanczos ------------------------------------------------------------------------------------
def _solve_into(factor, B: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``factor.solve(B)``, into ``out`` where the factor takes one (:class:`Factor`; a
    sweep's coupled factor writes its own)."""
    return factor.solve(B, out=out) if isinstance(factor, Factor) else factor.solve(B)


def _block_lanczos(factor: Factor, M, count: int, *, block: int, tol: float, max_basis: int,
                   max_restarts: int, verbose: bool, seed: int = 0, start=None, locked=None,
                   theta_locked=None):
    """Largest ``count`` eigenpairs of ``OP = A^{-1} M`` by thick-restart block Lanczos.

    With ``Q^T M Q = I`` and ``W_j = OP Q_j`` the coefficients ``H = Q^T M W`` are kept in full,
    so ``OP Q_m = Q_m T + Q_{m+1} E^T`` with ``T = H[:m, :m]``. A Ritz pair ``(theta, Q s)`` has
    residual ``||OP y - theta y||_M = ||E^T s||`` and is converged when that is below
    ``tol * theta``. Each step removes the two latest blocks (the three-term recurrence), then
    reorthogonalises against the whole basis (again if the block lost more than half its norm:
    DGKS). ``M Q_j`` is carried along, so a step costs one block solve and two products with
    ``M``.

    A restart keeps the wanted Ritz vectors (and ``block`` more) and the residual block, and
    *locks* the converged ones: they stay in the basis (new blocks are orthogonalised against
    them) but leave the projected problem. Locking the rigid-body cluster matters: its
    ``theta = 1/|sigma|`` dwarfs the flexible ones when ``|sigma|`` is small, and its round-off
    ``eps/|sigma|`` in ``T`` would otherwise cap the flexible modes' accuracy.
    """
    n = factor.n
    p = block
    max_basis = int(min(max_basis, n - p))
    if max_basis < count + p:
        raise ValueError(f"a Lanczos basis of {max_basis} columns cannot hold {count} modes "
                         f"and a block of {p}: use a larger max_basis or the dense method")
    # (np.empty: numpy asks for huge pages where np.zeros takes calloc's 4 KiB ones, 5x slower
    # to first touch, 0.5 s a GiB; only the columns written so far are ever read)
    Q = np.empty((n, max_basis + p), order="F")
    H = np.zeros((max_basis + p, max_basis + p))
    rng = np.random.default_rng(seed + 1)
    L = 0 if locked is None else locked.shape[1]  # locked columns at the front of Q
    if L:
        Q[:, :L] = locked
    X0 = factor.solve(spmm(M, _start_block(n, p, seed) if start is None else start))
    if L:  # one solve: start in the range of OP, M-orthogonal to the locked vectors
        X0 -= locked @ (locked.T @ spmm(M, X0))
    # M Q_j of the last three blocks and the orthonormalisation's scratch: buffers written in
    # place, step after step (fresh n x p products faulted their pages in each time)
    ring = [np.empty((n, p), order="F") for _ in range(3)]
    work = (np.empty((n, p), order="F"), np.empty((n, p), order="F"))
    Wbuf, MWbuf = np.empty((n, p), order="F"), np.empty((n, p), order="F")
    _, _, MQj = _m_orthonormalize(X0, M, rng=rng, with_mx=True, basis=Q[:, :L] if L else None,
                                  out=(Q[:, L:L + p], ring[0]), work=work)
    MQprev = None
    theta_locked = np.zeros(0) if theta_locked is None else np.asarray(theta_locked, float)
    m = L           # columns of Q whose OP image is in H
    restarts = 0
    solves, block_solves = p, 1
    t_solve = 0.0
    while True:
        t = time.perf_counter()
        W = _solve_into(factor, MQj, Wbuf)
        t_solve += time.perf_counter() - t
        solves += p
        block_solves += 1
        lo = max(0, m - p) if MQprev is not None else m
        Ql = Q[:, lo:m + p]
        coef = np.zeros((m + p, p))
        # the three-term recurrence: h = Q_l^T M W = (M Q_l)^T W from the carried M Q_l, and
        # M W once, after it (one product with M and two n x p updates fewer a step)
        h = MQj.T @ W if MQprev is None else np.vstack([MQprev.T @ W, MQj.T @ W])
        tall_update(W, Ql, h)
        MW = spmm(M, W, out=MWbuf)
        coef[lo:] = h
        basis = Q[:, :m + p]
        for _ in range(2):  # full reorthogonalisation, repeated only if it removed much
            before = _column_norms(W)
            h = basis.T @ MW
            tall_update(W, basis, h)
            coef += h
            MW = spmm(M, W, out=MWbuf)
            if np.all(_column_norms(W) > 0.5 * before):
                break
        free = next(b for b in ring if b is not MQj and b is not MQprev)
        _, R, MWq = _m_orthonormalize(W, M, rng=rng, basis=basis, MX=MW, with_mx=True,
                                      out=(Q[:, m + p:m + 2 * p], free), work=work)
        coef[:L] = 0.0  # locked vectors are out of the projected problem
        H[:m + p, m:m + p] = coef
        H[m + p:m + 2 * p, m:m + p] = R
        MQprev, MQj = MQj, MWq
        m += p
        if m < count + p and m + p <= max_basis:
            continue
        want = count - L
        T = H[L:m, L:m]
        theta, S = np.linalg.eigh(0.5 * (T + T.T))
        theta, S = theta[::-1], S[:, ::-1]  # reversed: tall() copies it for BLAS
        res = np.linalg.norm(H[m:m + p, L:m] @ S[:, :want], axis=0)
        ok = res <= tol * np.abs(theta[:want])
        _log(verbose, f"basis {m}: {L + int(ok.sum())}/{count} converged ({L} locked, worst "
                      f"residual {np.max(res / np.abs(theta[:want])):.2e}), {solves} solves")
        stats = dict(solves=solves, block_solves=block_solves, basis=m, restarts=restarts,
                     converged=L + int(ok.sum()), solve_s=t_solve)
        if ok.all() or (m + p > max_basis and restarts >= max_restarts):
            X = np.empty((n, L + want), order="F")
            X[:, :L] = Q[:, :L]
            tall(Q[:, L:m], S[:, :want], out=X[:, L:])
            return np.concatenate([theta_locked, theta[:want]]), X, stats
        if m + p <= max_basis:
            continue
        # thick restart: lock the converged wanted Ritz vectors, keep the others and a few more
        n_keep = min(m - L, want + min(p, max(0, max_basis - count - 2 * p)))
        lock = np.flatnonzero(ok)
        rest = np.setdiff1d(np.arange(n_keep), lock)
        Sk = S[:, np.concatenate([lock, rest])]
        Y = tall(Q[:, L:m], Sk)
        E = H[m:m + p, L:m] @ S[:, rest]
        Qnext = Q[:, m:m + p].copy()
        Q[:, L:L + n_keep] = Y
        Q[:, L + n_keep:L + n_keep + p] = Qnext
        theta_locked = np.concatenate([theta_locked, theta[lock]])
        L += len(lock)
        m = L + len(rest)
        H[:] = 0.0
        H[L:m, L:m] = np.diag(theta[rest])
        H[m:m + p, L:m] = E
        MQprev = None  # the next block couples to every kept vector: no short recurrence
        restarts += 1


def _subspace(factor: Factor, M, start: np.ndarray, count: int, *, sigma: float, tol: float,
              max_iter: int, deflate: np.ndarray | None = None, start_m: np.ndarray | None = None,
              start_op=None, verbose: bool = False):
    """Block shift-invert iterations from a close start: the largest ``count`` of ``OP = A^-1 M``.

    With ``X`` ``M``-orthonormal Ritz vectors and their ``theta`` (start: ``start``), a step is
    one block solve ``Y = OP X`` and a Rayleigh-Ritz step of ``(K, M)`` on ``span Y``, whose
    ``K Y = M X + sigma M Y`` (``A Y = M X``) needs no product with ``K``. The residual of the
    previous pairs comes with it: ``||OP x - theta x||_M = ||y - theta x||_M``; they have
    converged when it is below ``tol theta`` (the Lanczos criterion) for the wanted ``count``,
    and the Ritz vectors of that last ``Y`` are returned (one inverse iteration better). The
    columns beyond ``count`` are guards: a component of the mode ``h`` in the wanted ``phi_i``
    shrinks by ``(omega_i^2 - sigma) / (omega_h^2 - sigma)`` a step, ``h`` beyond the block.

    ``deflate`` (n, r): exact ``M``-orthonormal vectors of ``OP``'s top eigenvalue ``1/|sigma|``
    (the rigid-body modes), kept out of the iteration and put first in the result.

    The first block solve measures the start too: the Ritz pairs of ``OP`` on ``span X``
    (``H = X^T M Y``, ``M``-symmetric, ``H s = theta s``) have the residual
    ``||Y s - theta X s||_M`` with no further solve, so a start that is converged already (a
    close component-mode synthesis) costs that one solve, and the Ritz vectors of ``span Y``
    are returned.

    ``start_m`` (``M start``, if known: a synthesis has it from the components' ``M_c V_c``)
    saves the product with ``M`` a start otherwise costs. ``start_op`` (``T -> OP start T``,
    where a synthesis has it from the components' ``A_c^-1 M_c V_c``,
    :meth:`reduction.warmstart.ComponentModeStart.inverted`) gives the first block solve's
    result: the start's orthonormalisation is ``X = start R^-1``, so ``OP X = start_op(R^-1)``
    (its part along the deflated modes is removed as a solve's is), and the first step solves
    nothing; the pairs it returns are checked by their true residuals all the same
    (:func:`_finish`). (A function, not a block: the caller holds no ``n x b`` block more than a
    solve would make.)

    Returns ``theta``, ``X``, ``M X`` (the block's own product with ``M``, rotated: a true
    product, not a recurrence) and the counters (``solves``, ``block_solves``, ``iterations``,
    ``converged``); ``converged`` is ``False`` when ``max_iter`` steps did not reach ``tol``.
    """
    r = 0 if deflate is None else deflate.shape[1]
    if r:  # (F-ordered as the blocks are: their updates below keep one layout)
        deflate = np.asfortranarray(deflate, dtype=float)
    MD = None if not r else spmm(M, deflate)
    X = np.array(start, dtype=float, order="F")
    MX = None if start_m is None else np.array(start_m, dtype=float, order="F")
    if r:
        # (OP D = D / |sigma| for exact rigid-body modes: start_op's part along them goes with
        # the deflation of every block solve below)
        c = MD.T @ X
        tall_update(X, deflate, c)
        if MX is not None:
            tall_update(MX, MD, c)
    # one pass: the start is a close (and, from a synthesis, M-orthonormal) block already
    X, R, MX = _m_orthonormalize(X, M, with_mx=True, basis=deflate, passes=1, MX=MX)
    # (a dependent column replaced by a random one has a zero row of R: solved instead)
    known = start_op if start_op is not None and np.all(np.any(R != 0.0, axis=1)) else None
    solved_start = False
    b = X.shape[1]
    want = count - r
    theta, res = None, np.full(want, np.inf)
    solves = t_solve = 0.0
    it = 0
    for it in range(1, max_iter + 1):
        t = time.perf_counter()
        if known is not None:
            Y = np.asarray(known(np.linalg.inv(R)), dtype=float)
            known, solved_start = None, True
        else:
            Y = factor.solve(MX)
            solves += Y.shape[1]
        t_solve += time.perf_counter() - t
        if r:
            tall_update(Y, deflate, MD.T @ Y)
        MY = spmm(M, Y)
        # X^T M OP X = (M X)^T Y; and Y^T K Y = Y^T (M X + sigma M Y) (K = A + sigma M, and
        # A Y = M X), from it and the Gram matrix below: no n x b sum K Y = M X + sigma M Y
        H = MX.T @ Y
        if theta is not None:  # the residual of the pairs this block came from
            R, MR = Y[:, :want] - X[:, :want] * theta[:want], MY[:, :want] - MX[:, :want] * theta[:want]
            res = np.sqrt(np.abs(np.einsum("ij,ij->j", R, MR))) / np.abs(theta[:want])
        elif want <= b:  # the start's own Ritz pairs of OP (docstring): H = X^T M OP X
            th, U = np.linalg.eigh(0.5 * (H + H.T))
            th, U = th[::-1][:want], U[:, ::-1][:, :want]
            # R = Y U - X U diag(th) (and M R likewise), each one product and one update in
            # place
            Ut = np.asfortranarray(U * th)
            R, MR = tall(Y, U), tall(MY, U)
            tall_update(R, X, Ut)
            tall_update(MR, MX, Ut)
            res = np.sqrt(np.abs(np.einsum("ij,ij->j", R, MR))) / np.abs(th)
            del R, MR
        # M-orthonormal basis of the span (SVQB, dependent columns dropped); K, M along
        G = Y.T @ MY
        d = np.sqrt(np.maximum(np.diag(G), 1e-300))
        w, V = np.linalg.eigh(0.5 * (G + G.T) / np.outer(d, d))
        keep = w > 1e-14 * w.max()
        S = (V[:, keep] / np.sqrt(w[keep])) / d[:, None]
        Kp = S.T @ (H.T + sigma * G) @ S
        w, U = np.linalg.eigh(0.5 * (Kp + Kp.T))
        S = (S @ U)[:, :b]
        X, MX = tall(Y, S), tall(MY, S)
        w = w[:b]
        theta = 1.0 / (w - sigma)
        _log(verbose, f"subspace step {it}: worst residual {np.max(res, initial=0):.2e}, "
                      f"{int(solves)} solves")
        if np.all(res <= tol) or X.shape[1] < want:
            break
    info = dict(solves=int(solves), block_solves=it, iterations=it, solve_s=t_solve,
                converged=bool(np.all(res <= tol)) and X.shape[1] >= want,
                start_solved=solved_start)
    if r:
        return (np.concatenate([np.full(r, 1.0 / abs(sigma)), theta[:want]]),
                np.hstack([deflate, X[:, :want]]), np.hstack([MD, MX[:, :want]]), info)
    return theta[:want], X[:, :want], MX[:, :want], info


def _arpack(factor: Factor, K, M, count: int, sigma: float, tol: float, seed: int = 0):
    """scipy ``eigsh`` in shift-invert mode with ``OPinv`` from ``factor``."""
    n = factor.n
    v0 = _start_block(n, 1, seed)[:, 0]
    calls = [0]

    def solve(b):
        calls[0] += 1
        return factor.solve(b)

    op = spla.LinearOperator((n, n), matvec=solve, dtype=float)
    w, V = spla.eigsh(K, k=count, M=M, sigma=sigma, OPinv=op, v0=v0, tol=tol, which="LM")
    return 1.0 / (w - sigma), V, {"solves": calls[0]}


# -- the end every method shares -----------------------------------------------------------------------
def _rayleigh_ritz(K, M, X, MX=None):
    """``X`` rotated to the eigenvectors of the projected pencil ``(X^T K X, X^T M X)``.

    Returns ``omega2``, ``X S``, ``K X S``, ``M X S``: the products serve the residuals too.
    ``MX`` (``M X``, if known from a true product) saves one.
    """
    KX = spmm(K, X)
    MX = spmm(M, X) if MX is None else MX
    Kp = X.T @ KX
    Mp = X.T @ MX
    try:
        w, S = sla.eigh(0.5 * (Kp + Kp.T), 0.5 * (Mp + Mp.T))
    except np.linalg.LinAlgError:  # dependent columns (an unconverged solve): orthonormalise
        X = _m_orthonormalize(X, M, MX=MX)[0]
        return _rayleigh_ritz(K, M, X)
    return w, tall(X, S), tall(KX, S), tall(MX, S)


def abs_row_norm(K, chunk: int = 1 << 17) -> float:
    """``|| |K| ||_inf``, the largest row sum of ``|K|``, from ``K``'s values in one pass (no
    copy of the matrix); 0 for ``K = 0``.

    The rows are taken ``chunk`` stored entries at a time (whole rows), their ``|values|`` into
    one buffer that stays in cache: the same sums in the same order as on the whole array, where
    ``np.abs(K.data)`` wrote and read again a copy of all of them (at 93k DOFs, 4.8 million
    entries, a sweep took it at every configuration)."""
    K = sp.csr_matrix(K)
    if not K.nnz:
        return 0.0
    ip, data, n = K.indptr, K.data, K.shape[0]
    buf = np.empty(min(K.nnz, chunk + int(np.diff(ip).max())))
    best, r = 0.0, 0
    while r < n:
        e = min(max(int(np.searchsorted(ip, ip[r] + chunk, side="right")) - 1, r + 1), n)
        a, b = int(ip[r]), int(ip[e])
        if b > a:
            seg = np.abs(data[a:b], out=buf[:b - a])
            starts = ip[r:e][np.diff(ip[r:e + 1]) > 0] - a
            best = max(best, float(np.add.reduceat(seg, starts).max()))
        r = e
    return best


def energy_ratio(K, X, KX=None, Kabs=None, k_norm=None, above=None) -> np.ndarray:
    """``rho_i = |x_i^T K x_i| / (|x_i|^T |K| |x_i|)`` for the columns of ``X`` (module docstring).

    Invariant under a diagonal scaling of the DOFs; about ``eps`` for a rigid-body motion, and
    ``eps / rho`` is the relative accuracy of a computed ``omega^2``. ``K = 0``: all zeros.

    ``above``: a ratio above which the exact value is not needed: a column whose lower bound
    ``|x^T K x| / (|| |K| ||_inf ||x||^2)`` (``|x|^T |K| |x| <= || |K| ||_2 ||x||^2`` and the
    2-norm of a symmetric ``|K|`` is at most its row sums') exceeds it gets that bound, and
    ``|K| |x|`` is formed for the others only (for none, where every mode is clearly flexible:
    no copy of ``|K|`` and no product with it at every configuration of a sweep).
    """
    K = sp.csr_matrix(K)
    KX = spmm(K, X) if KX is None else KX
    num = np.abs(np.einsum("ij,ij->j", X, KX))
    xx = np.einsum("ij,ij->j", X, X)
    if k_norm is None:  # (||K||_inf, from the caller where it has it)
        k_norm = abs_row_norm(K)
    rho = np.zeros(X.shape[1])
    exact = np.ones(X.shape[1], bool)
    if above is not None and k_norm > 0:
        bound = num / np.maximum(k_norm * xx, 1e-300)
        exact = ~(bound > above)
        rho[~exact] = bound[~exact]
        if not exact.any():
            return rho
    if Kabs is None:
        Kabs = absolute(K)
    Xa = np.abs(X[:, exact] if not exact.all() else X)  # (once: 450 MB for 56 modes at 1e6)
    den = np.einsum("ij,ij->j", Xa, spmm(Kabs, Xa))
    del Xa
    # a motion whose |x|^T |K| |x| is round-off of ||K|| ||x||^2 strains nothing: 0/0 for a
    # rigid component swinging on its hinge alone (its DOFs have no stiffness), where the
    # eigenvector's round-off elsewhere made the ratio O(1), a "flexible" 0 Hz mode, and the
    # statics then factorised the singular K (fuzz round 9)
    unstrained = den <= 16 * np.finfo(float).eps * k_norm * xx[exact]
    rho[exact] = np.where((den > 0) & ~unstrained, num[exact] / np.where(den > 0, den, 1.0),
                          0.0)
    return rho


def _finish(K, M, omega2, X, *, rigid_tol: float, factor, refine_steps: int, MX=None,
            deflate=None, rigid_count=None):
    """Sort, refine, Rayleigh-Ritz, split rigid/flexible by the energy ratio.

    ``factor="exact"``: ``X`` are the dense path's eigenvectors (:func:`_dense_shift_invert`),
    used as they are. Else ``refine_steps`` inverse iterations ``X <- A^{-1} M X`` on the whole block (one block solve
    each, when a factor is at hand): a component ``phi_h`` of a high mode shrinks by
    ``(omega_i^2 - sigma) / (omega_h^2 - sigma)`` relative to the wanted ``phi_i``, which removes
    the high-frequency error a Krylov method leaves in its Ritz vectors, and makes the rigid block
    span the null space of ``K`` to round-off. A Rayleigh-Ritz step on the whole block makes it
    ``M``-orthonormal and ``K``-orthogonal; modes with :func:`energy_ratio` ``<= rigid_tol`` are
    rigid (``omega^2 = 0``), listed first.

    ``MX``: ``M X`` from a true product (the subspace iteration's), used when no refinement
    step changes ``X``. The residuals always take a product with ``K`` of their own.

    ``deflate`` (n, r): exact rigid-body modes, ``X``'s first ``r`` columns. They stay as they
    are (rigid, ``omega^2 = 0``): a solve's round-off (``eps cond(A)``, 1e-11 on a test stand)
    would blur them, and a Rayleigh-Ritz step would then mix them with a soft mode beside
    them; the refinement and the Rayleigh-Ritz step act on the other columns, kept
    ``M``-orthogonal to them.

    ``rigid_count``: the number of rigid-body and mechanism modes where it is known exactly
    (:func:`_known_rigid`).

    Returns ``omega2``, ``Phi``, ``n_rigid``, the residuals (see :class:`Modes`), their round-off
    floor and the energy ratios.
    """
    r = 0 if deflate is None or factor == "exact" else deflate.shape[1]
    if r:  # (M D: the solver's own product, where it has one)
        D, MD = deflate, spmm(M, deflate) if MX is None else MX[:, :r]
        omega2, X, MX = omega2[r:], X[:, r:], None if MX is None else MX[:, r:]
    order = np.argsort(omega2)
    if not _identity(order):  # (a copy of n x k blocks each: only when the order changes)
        X = X[:, order]
        MX = None if MX is None else MX[:, order]
    if factor == "exact":  # dense eigenvectors: M-orthonormal, K-orthogonal already
        w, KX, MX = omega2[order], spmm(K, X), spmm(M, X)
    else:
        steps = refine_steps if factor is not None else 0
        for _ in range(steps):
            X = factor.solve(spmm(M, X))
            if r:
                X -= tall(D, MD.T @ X)
        w, X, KX, MX = _rayleigh_ritz(K, M, X, MX if not steps else None)
    k_norm = max(abs_row_norm(K), 1e-300)
    # the exact ratio where it decides or warns (within check_split's margin of rigid_tol),
    # a lower bound elsewhere; the deflated exact rigid-body modes strain nothing: 0
    parts = [(X, KX, MX, w, 100.0 * rigid_tol)]
    if r:  # (the measures block by block: no copies of K X and M X)
        parts.insert(0, (D, spmm(K, D), MD, np.zeros(r), None))
        w, X = np.concatenate([np.zeros(r), w]), np.hstack([D, X])
    rho, kx_raw, xn, rw = (np.concatenate(v) for v in zip(
        *[_column_measures(K, *part, k_norm=k_norm) for part in parts], strict=True))
    rigid = rho <= rigid_tol
    rigid[:r] = True
    if rigid_count is not None:
        rigid = _known_rigid(rigid, rho, rigid_count, r)
    order = np.argsort(~rigid, kind="stable")  # rigid first, each group ascending
    if not _identity(order):
        w, X, rho, kx_raw, xn, rw = (w[order], X[:, order], rho[order], kx_raw[order],
                                     xn[order], rw[order])
    n_rigid = int(rigid.sum())
    w[:n_rigid] = 0.0
    # flexible: ||K x - w M x|| / ||K x||; rigid: ||K x|| / (||K|| ||x||)
    kx = np.maximum(kx_raw, 1e-300)
    res = rw / kx
    res[:n_rigid] = kx_raw[:n_rigid] / np.maximum(k_norm * xn[:n_rigid], 1e-300)
    # round-off floor of the flexible measure: eps ||K|| ||x|| / ||K x||
    floor = np.finfo(float).eps * k_norm * xn / kx
    floor[:n_rigid] = 0.0
    return w, X, n_rigid, res, floor, rho


ROUND_OFF_RATIO = 64 * np.finfo(float).eps
"""An energy ratio this small is round-off: the strain energy of a motion that strains
nothing (:func:`_known_rigid`)."""


def _known_rigid(rigid: np.ndarray, rho: np.ndarray, count: int, r: int = 0) -> np.ndarray:
    """The rigid/flexible split when the supports' and joints' kinematics say that exactly
    ``count`` motions strain nothing: beyond the ``count`` of smallest energy ratio (the ``r``
    deflated exact ones first), a mode is rigid only where its ratio is round-off
    (:data:`ROUND_OFF_RATIO`), however far below ``rigid_tol`` it is.

    A stiff penalty spring (``k`` a million times the elements' stiffness, to make a link
    rigid) puts its ``|K|`` into every ratio's denominator, ``|phi|^T |K| |phi|``, while it
    strains nothing itself: a clamped beam's bending modes came out at 4e-13, below the 1e-12
    limit, and were listed as 0 Hz rigid-body modes (fuzz round 10), their frequencies lost
    and a system's gains 34-190x too small.
    """
    cand = np.flatnonzero(rigid)
    if len(cand) <= count:
        return rigid
    first = np.arange(min(r, count))
    rest = np.setdiff1d(cand, first)
    keep = np.concatenate([first, rest[np.argsort(rho[rest], kind="stable")][:count - len(first)]])
    out = np.zeros_like(rigid)
    out[keep] = True
    extra = np.setdiff1d(cand, keep)
    out[extra] = rho[extra] <= ROUND_OFF_RATIO
    return out


def _column_measures(K, X, KX, MX, w, above, k_norm=None) -> tuple:
    """Per column of ``X``: the energy ratio (``above`` as :func:`energy_ratio`'s; ``None``
    for exact rigid-body modes: 0), ``||K x||``, ``||x||`` and ``||K x - w M x||`` (one n x k
    temporary: 400 MB for 50 modes at 1e6 DOFs, where ``np.linalg.norm`` and the difference
    wrote four)."""
    R = MX * w
    np.subtract(KX, R, out=R)
    rho = np.zeros(X.shape[1]) if above is None else \
        energy_ratio(K, X, KX, k_norm=k_norm, above=above)
    return rho, _column_norms(KX), _column_norms(X), _column_norms(R)


def _identity(order: np.ndarray) -> bool:
    return bool(np.array_equal(order, np.arange(len(order))))


def _null_stiffness_modes(M, count: int):
    """``K = 0`` (a rigid component): every mode is rigid, ``Phi = L^-T E`` with ``M = L L^T``
    and ``E`` the first ``count`` unit vectors (any ``M``-orthonormal set spans them)."""
    Md = M.toarray()
    try:
        L = np.linalg.cholesky(0.5 * (Md + Md.T))
    except np.linalg.LinAlgError:
        raise ScaleError("the mass matrix of a model without stiffness is not positive "
                         "definite") from None
    Phi = sla.solve_triangular(L.T, np.eye(len(Md))[:, :count], lower=False)
    return np.zeros(count), Phi


def _dense_shift_invert(K, M, count: int, sigma: float):
    """The lowest ``count`` modes on the dense path: the ``count`` largest ``theta`` of
    ``M x = theta (K - sigma M) x`` by dense ``eigh``, ``omega^2 = sigma + 1 / theta``.

    Its absolute error in ``theta`` is ``eps / |sigma|``, so the lowest modes come out accurate
    however large ``omega^2_max`` is (a light mass on a stiff spring), but a mode far above
    ``|sigma|`` keeps only ``eps (omega^2 - sigma) / |sigma|`` of relative accuracy. Where the
    request reaches that far and ``M`` is definite, the modes above :func:`_split` are the
    direct pencil's ``eigh(K, M)``, made ``M``-orthogonal to the shift-inverted ones below.
    """
    Kd, Md = K.toarray(), M.toarray()
    Kd, Md = 0.5 * (Kd + Kd.T), 0.5 * (Md + Md.T)
    _check_mass_semidefinite(Md)
    A = Kd - sigma * Md
    n = len(A)
    try:
        theta, X = sla.eigh(Md, A, subset_by_index=[n - count, n - 1])
    except np.linalg.LinAlgError:  # K - sigma M not numerically definite: a spread beyond
        try:
            w, X = sla.eigh(Kd, Md, subset_by_index=[0, count - 1])
        except np.linalg.LinAlgError:
            # neither pencil definite: a motion with neither stiffness nor mass (LAPACK's
            # 'leading minor of order 4 of B', naming nothing, fuzz round 24)
            raise np.linalg.LinAlgError(
                "K - sigma M is not positive definite and M is singular: a motion that has no "
                "mass and no stiffness (a part held by springs along some directions only, or "
                "a mechanism without mass); give that motion stiffness or mass (consistent "
                "mass, PARAM,COUPMASS,1, or a [[mass]] with inertia)") from None
        return w, X  # double precision; the direct solve (M-orthonormal), checked as usual
    theta, X = theta[::-1], X[:, ::-1]
    if not np.all(theta > 0):  # massless DOFs of a lumped-mass model: infinitely high modes
        raise np.linalg.LinAlgError(f"{int(np.sum(theta <= 0))} of the {count} requested modes "
                                    "have no mass (more modes requested than DOFs with mass)")
    # X^T (K - sigma M) X = I and X^T M X = Theta: X Theta^-1/2 is M-orthonormal
    w, X = sigma + 1.0 / theta, X / np.sqrt(theta)
    if w[-1] < 1e6 * abs(sigma):
        return w, X
    try:
        wd, Xd = sla.eigh(Kd, Md)
    except np.linalg.LinAlgError:  # M singular: the shift-inverted modes are all there is
        return w, X
    k = _split(w, sigma, float(wd[-1]))
    wd, Xd = wd[:count], Xd[:, :count]
    hi = Xd[:, k:] - X[:, :k] @ (X[:, :k].T @ (Md @ Xd[:, k:]))
    hi = hi / np.sqrt(np.einsum("ij,ij->j", hi, Md @ hi))
    return np.concatenate([w[:k], wd[k:]]), np.hstack([X[:, :k], hi])


def _check_mass_semidefinite(Md) -> None:
    """``M`` positive semidefinite on the dense path: the lowest eigenvalue of
    ``D^-1/2 M D^-1/2`` (``D`` its diagonal, 1 where it is zero: the test is the same in any
    units) at least ``-1e-10`` of its largest, far beyond the round-off of ``eigvalsh``
    (``n eps``). An indefinite ``M`` under ``check = "basic"`` gave modes and exit 0: the
    shift-inverted ``theta`` of its negative-mass direction was -1.2e-9 of the largest, and
    not among those computed (fuzz round 20)."""
    d = np.abs(np.diag(Md))
    s = 1.0 / np.sqrt(np.where(d > 0, d, 1.0))
    lam = np.linalg.eigvalsh(s[:, None] * Md * s[None, :])
    if lam[0] < -1e-10 * max(lam[-1], 1.0):
        raise ScaleError(f"the mass matrix is not positive semidefinite: scaled by its diagonal, "
                         f"its lowest eigenvalue is {lam[0]:.3g} (the largest {lam[-1]:.3g}): a "
                         "direction of negative mass")


def _split(w, sigma: float, w_max: float) -> int:
    """Where the direct pencil becomes the more accurate: its relative error in ``omega_i^2`` is
    about ``eps omega_max^2 / omega_i^2``, the shift-inverted one's ``eps omega_i^2 / |sigma|``,
    so from ``omega^2 = sqrt(|sigma| omega_max^2)`` up; moved down to a gap (relative 1e-6) in
    the spectrum so that no cluster is split."""
    k = int(np.searchsorted(w, np.sqrt(abs(sigma) * w_max)))
    while 0 < k < len(w) and abs(w[k] - w[k - 1]) <= 1e-6 * max(abs(w[k]), 1e-300):
        k -= 1
    return k


def _worst(r: dict, tol: float, rigid_tol: float) -> float:
    """The largest residual of a solve relative to its limit (as :func:`_check_residuals`)."""
    limit = np.maximum(np.full(len(r["res"]), tol), 100.0 * r["floor"])
    limit[: r["n_rigid"]] = rigid_tol
    return float(np.max(r["res"] / limit)) if len(limit) else 0.0


def _reshift(r: dict, method: str, tol: float, rigid_tol: float) -> float | None:
    """A better default shift when the first was far above the lowest flexible mode, or ``None``.

    The default shift comes from the largest ``K_ii / M_ii``, which a light mass or a stiff
    spring inflates: ``|sigma|`` may then lie decades above the lowest flexible ``omega_f^2``, the
    ``theta = 1 / (omega^2 - sigma)`` of the rigid-body and the low modes bunch together, the
    Krylov methods stall and the dense path loses digits. With the computed ``omega_f^2`` (even a
    rough one) the solve is repeated at ``sigma = -omega_f^2 / 10``: always on the (cheap) dense
    path when ``|sigma| > 1e3 omega_f^2``, on the Krylov paths when residuals failed and
    ``|sigma| > 10 omega_f^2``.
    """
    flex = r["omega2"][r["n_rigid"]:]
    flex = flex[flex > 0]
    if not len(flex) or method == "lobpcg":
        return None
    w_f, s = float(flex.min()), abs(r["sigma"])
    if method == "dense" and s > 1e3 * w_f:
        return -0.1 * w_f
    if method in ("lanczos", "arpack") and s > 10 * w_f and _worst(r, tol, rigid_tol) > 1:
        return -0.1 * w_f
    return None


def _solve_at(K, M, sigma, factor, *, count, method, backend, rigid_tol, tol, residual_tol, block,
              max_basis, max_restarts, refine_steps, near_null, maxiter, seed, verbose,
              user_shift, start=None, deflate=None, start_m=None, start_op=None,
              rigid_count=None) -> dict:
    """One eigensolve at shift ``sigma`` and its :func:`_finish` (see :func:`modes`)."""
    n = K.shape[0]
    timings: dict[str, float] = {}
    info: dict = {}
    failed = None
    MX = None  # M X from the solver's own product, where it has one
    # exact rigid-body modes to lock (the iterative paths: the dense one finds them exactly)
    locked = deflate if deflate is not None and 0 < deflate.shape[1] < count else None
    # numpy's products run on every core here (also beside a factor solving on several: with
    # idle threads that sleep, reduction.IDLE_THREADS, one BLAS thread gained nothing: the 1e6
    # benchmark took 70.3 and 59.6 s with numpy's threads, 90.7 and 61.5 s with one)
    if method == "subspace":  # a close start: a few block iterations, Lanczos if they fail
        t = time.perf_counter()
        theta, X, MX, info = _subspace(factor, M, start, count, sigma=sigma, tol=tol,
                                       max_iter=max_restarts, deflate=deflate,
                                       start_m=start_m, start_op=start_op, verbose=verbose)
        timings["eigensolve"] = time.perf_counter() - t
        if not info["converged"]:
            _log(verbose, f"subspace iteration did not converge in {info['iterations']} "
                          "steps: block Lanczos")
            method, refine_steps, failed, MX = "lanczos", 1, info, None
    if method in ("lanczos", "arpack"):
        if factor is None:
            _log(verbose, f"factorising K - sigma M, n = {n}, sigma = {sigma:.6g}")
            t = time.perf_counter()
            factor = factorize(K - sigma * M, backend=backend, spd=True)
            factor.sigma = sigma
            timings["factorisation"] = time.perf_counter() - t
            _log(verbose, f"{factor.backend}: {timings['factorisation']:.2f} s, "
                          f"{factor.nnz_factor} factor entries")
        t = time.perf_counter()
        if method == "lanczos":
            p = _block_size(count, block)
            mb = max_basis or 2 * count + 8 * p
            # exact rigid-body modes are locked from the start: out of the projected problem,
            # each new block M-orthogonal to them (theta = 1 / |sigma|: omega^2 = 0)
            theta, X, info = _block_lanczos(
                factor, M, count, block=p, tol=tol, max_basis=mb, max_restarts=max_restarts,
                verbose=verbose, seed=seed, locked=locked,
                theta_locked=None if locked is None else np.full(locked.shape[1], 1.0 / -sigma))
        else:
            theta, X, info = _arpack(factor, K, M, count, sigma, tol=tol * 1e-2, seed=seed)
        timings["eigensolve"] = time.perf_counter() - t
        if failed is not None:
            info["subspace"] = failed
        omega2 = sigma + 1.0 / theta
    elif method == "subspace":
        omega2 = sigma + 1.0 / theta
        refine_steps = 0  # its last step was an inverse iteration of the whole block
    elif method == "dense":
        t = time.perf_counter()
        omega2, X = _dense_shift_invert(K, M, count, sigma)
        timings["eigensolve"] = time.perf_counter() - t
    else:
        t = time.perf_counter()
        if not user_shift:  # the factorisation's default is far too small a shift here
            sigma = -1e-5 * max_eigenvalue_bound(K, M)
        omega2, X, info = _lobpcg(K, M, count, sigma, near_null, maxiter,
                                  0.1 * residual_tol, seed, verbose)
        timings["eigensolve"] = time.perf_counter() - t
    t = time.perf_counter()
    refine_with = factor if method != "dense" else "exact"
    omega2, X, n_rigid, res, floor, rho = _finish(
        K, M, omega2, X, rigid_tol=rigid_tol, factor=refine_with, refine_steps=refine_steps,
        MX=MX, deflate=locked if method in ("subspace", "lanczos") else None,
        rigid_count=rigid_count)
    timings["refine"] = time.perf_counter() - t
    if factor is not None:
        info["finish_solves"] = refine_steps * count
    return dict(omega2=omega2, X=X, n_rigid=n_rigid, res=res, floor=floor, rho=rho, sigma=sigma,
                factor=factor, info=info, timings=timings, method=method)


def modes(K, M, count: int, *, sigma: float | None = None, frequency: float | None = None,
          expected_rigid: int | None = None, factor: Factor | None = None, backend: str = "auto",
          method: str = "auto", rigid_tol: float = 1e-12, tol: float | None = None,
          residual_tol: float = 1e-6, rigid_residual_tol: float = 1e-9,
          on_residual: str = "raise", block: int | None = None, max_basis: int | None = None,
          max_restarts: int = 20, refine_steps: int = 1, dense_below: int = 600,
          near_null: np.ndarray | None = None, maxiter: int = 200, seed: int = 0,
          start: np.ndarray | None = None, deflate: np.ndarray | None = None,
          start_m: np.ndarray | None = None, start_op=None, scale_check: bool = True,
          split_check: bool = True, rigid_count: int | None = None,
          verbose: bool = False) -> Modes:
    """The ``count`` lowest modes of ``(K, M)``, rigid-body modes included.

    Solves ``K phi = omega^2 M phi`` with ``Phi^T M Phi = I`` by shift-invert on
    ``A = K - sigma M`` (see the module docstring), then refines and checks every mode.

    Parameters
    ----------
    K, M : sparse (n, n)
        Symmetric; ``M`` positive definite, ``K`` positive semidefinite.
    count : int
        Number of modes (rigid ones included).
    sigma : float, optional
        Shift (negative). Default: ``-(2 pi frequency)^2`` if ``frequency`` is given, else
        :func:`default_shift`. Ignored when ``factor`` is given with its own ``sigma`` attribute.
    frequency : float, optional
        A frequency of interest in Hz (e.g. near the lowest flexible mode) to place the shift.
    expected_rigid : int, optional
        Raise :class:`RigidBodyCountError` if the count of rigid-body modes differs (unless all
        ``count`` modes are rigid and ``count < expected_rigid``: a :class:`RigidBodyWarning`).
    factor : Factor, optional
        A factorisation of ``K - sigma M`` to reuse (``sigma`` must then be given, or be the
        factor's ``sigma`` attribute).
    backend : str
        Factorisation backend (:func:`reduction.factor.factorize`).
    method : {"auto", "lanczos", "arpack", "subspace", "dense", "lobpcg"}
        ``"auto"``: dense below ``dense_below`` DOFs, block Lanczos above, ``"subspace"`` when a
        ``start`` and a ``factor`` are given. ``"subspace"``: block shift-invert iterations from
        ``start`` (:func:`_subspace`), block Lanczos when they do not converge in
        ``max_restarts`` steps.
    rigid_tol : float
        A mode is rigid if its strain-energy ratio ``|phi^T K phi| / (|phi|^T |K| |phi|)`` is
        at most ``rigid_tol`` (module docstring); ``K = 0`` makes every mode rigid.
    tol : float, optional
        Convergence of the shift-inverted problem: ``||OP y - theta y||_M <= tol theta``.
        Default :data:`LANCZOS_TOL` for block Lanczos (a refinement step follows it), 1e-10
        for the subspace iteration and ARPACK (their last step is the result; ARPACK is given
        ``tol / 100``).
    residual_tol, rigid_residual_tol : float
        Largest accepted residual (see :class:`Modes`) of flexible and of rigid modes.
    on_residual : {"raise", "warn", "ignore"}
        What to do when a residual exceeds its tolerance (:class:`ModeAccuracyError` carries the
        result).
    block : int, optional
        Block size of the Lanczos method (default 8, 16 from 40 modes: a block solve of 16
        right-hand sides costs about 5 single solves at 1e6 DOFs).
    max_basis : int, optional
        Largest Lanczos basis before a thick restart (default ``2 count + 8 block``).
    refine_steps : int
        Inverse-iteration steps with the factor on the whole block (one block solve each) before
        the final Rayleigh-Ritz.
    near_null : ndarray (n, r), optional
        Rigid-body vectors for the LOBPCG path's smoothed aggregation.
    maxiter : int
        LOBPCG iterations.
    seed : int
        Seed of the fixed start block.
    start : ndarray (n, b), optional
        ``"subspace"``: approximate modes (``b > count - r``: the columns beyond are guards),
        e.g. of a component-mode synthesis (:class:`reduction.warmstart.ComponentModeStart`).
    deflate : ndarray (n, r), optional
        ``"subspace"`` and ``"lanczos"``: the exact ``M``-orthonormal rigid-body (and mechanism)
        modes, kept out of the iteration and returned first (:func:`reduction.system.rigid_modes`).
    start_m : ndarray (n, b), optional
        ``"subspace"``: ``M @ start``, when the caller has it (saves a product with ``M``).
    start_op : callable, optional
        ``"subspace"``: ``T -> (K - sigma M)^-1 M start T`` (``T`` b x b), where the caller has
        it without a solve of ``factor``'s (a synthesis from its components' own solves): the
        first block solve.
    scale_check : bool
        :func:`check_scale` first (a sweep checks its first configuration only: the joints
        change no entry's magnitude).
    split_check : bool
        :func:`check_split` on the result (a sweep that may double the count checks the modes
        it keeps, not a solve it redoes).
    rigid_count : int, optional
        The number of rigid-body and mechanism modes where the supports' and joints'
        kinematics know it (default: ``deflate``'s columns, when given): beyond it a mode is
        rigid only where its energy ratio is round-off (:func:`_known_rigid`: a stiff penalty
        spring's ``|K|`` put flexible modes below ``rigid_tol``).
    verbose : bool
        Progress on stderr.

    Returns
    -------
    Modes
    """
    t0 = time.perf_counter()
    if not (hasattr(K, "shape") and hasattr(M, "shape")):  # (a list: an AttributeError)
        raise TypeError(f"K and M must be scipy sparse matrices or 2-D numpy arrays, got "
                        f"{type(K).__name__} and {type(M).__name__}")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)):
        raise TypeError(f"count must be a whole number of modes, got {count!r}")
    if sigma is not None and not np.isfinite(sigma):  # (NaN passed the sign check)
        raise ValueError(f"sigma={sigma!r}: the shift must be a finite negative number")
    n = K.shape[0]
    if K.shape != (n, n) or M.shape != (n, n):
        raise ValueError(f"K of shape {K.shape} and M of shape {M.shape}: both must be square "
                         "and of the same size")
    if scale_check:
        check_scale(sp.csr_matrix(K), sp.csr_matrix(M))
    if count < 1 or count > n:
        raise ValueError(f"count={count} modes requested from a model of {n} DOFs (1..{n})")
    if tol is not None and not (np.isfinite(tol) and 0 < tol < 1):
        # (ARPACK hung on NaN; the Lanczos method took 0, -1 and NaN as 'never converged')
        raise ValueError(f"tol={tol!r}: expected a number between 0 and 1 (the shift-inverted "
                         "residual, relative)")
    for name, value in (("residual_tol", residual_tol), ("rigid_residual_tol", rigid_residual_tol)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name}={value!r}: expected a positive number (on_residual="
                             "'ignore' skips the check)")
    if on_residual not in ("raise", "warn", "ignore"):
        raise ValueError(f"on_residual={on_residual!r}: expected 'raise', 'warn' or 'ignore'")
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    if K.nnz == 0 or not np.any(K.data):
        return _rigid_only(K, M, count, expected_rigid, t0)
    if factor is not None and sigma is None:
        sigma = getattr(factor, "sigma", None)
        if sigma is None:
            raise ValueError("a factor was given without its shift: pass sigma= too")
    user_shift = sigma is not None or frequency is not None
    if sigma is None and frequency is not None:
        _check_frequency(K, M, frequency)
    if sigma is None:
        sigma = shift_for_frequency(frequency) if frequency is not None else default_shift(K, M)
    if sigma >= 0:
        raise ValueError(f"sigma={sigma:.6g}: the shift must be negative so that K - sigma M is "
                         "positive definite")
    if method == "auto":
        method = "dense" if n <= dense_below or count >= n - 1 else \
            "subspace" if start is not None and factor is not None else "lanczos"
    if method not in ("lanczos", "arpack", "subspace", "dense", "lobpcg"):
        raise ValueError(f"method={method!r}: expected auto, lanczos, arpack, subspace, dense or "
                         "lobpcg")
    if method == "subspace" and (start is None or factor is None):
        raise ValueError("method='subspace' needs a start block and a factor")
    if tol is None:
        tol = LANCZOS_TOL if method == "lanczos" else 1e-10
    _check_memory(n, count, method, block)
    given_factor = factor
    run = dict(count=count, method=method, backend=backend, rigid_tol=rigid_tol, tol=tol,
               residual_tol=residual_tol, block=block, max_basis=max_basis,
               max_restarts=max_restarts, refine_steps=refine_steps, near_null=near_null,
               maxiter=maxiter, seed=seed, verbose=verbose, user_shift=user_shift)
    if rigid_count is None and deflate is not None:
        rigid_count = deflate.shape[1]
    run["rigid_count"] = rigid_count
    r = _solve_at(K, M, sigma, factor, **run, start=start, deflate=deflate, start_m=start_m,
                  start_op=start_op)
    method = r["method"]
    retry = None if user_shift or given_factor is not None else _reshift(r, method, residual_tol,
                                                                        rigid_residual_tol)
    if retry is not None:
        _log(verbose, f"shift {r['sigma']:.6g} far above the lowest flexible mode "
                      f"(omega^2 ~ {-10 * retry:.6g}): again at sigma = {retry:.6g}")
        r2 = _solve_at(K, M, retry, None, **run)
        if _worst(r2, residual_tol, rigid_residual_tol) <= _worst(r, residual_tol,
                                                                  rigid_residual_tol):
            r2["info"]["first_shift"] = r["sigma"]
            r = r2
    omega2, X, n_rigid, res, floor, rho = (r[k] for k in ("omega2", "X", "n_rigid", "res",
                                                          "floor", "rho"))
    sigma, factor, info, timings = r["sigma"], r["factor"], r["info"], r["timings"]
    timings["total"] = time.perf_counter() - t0
    out = Modes(omega2, X, n_rigid, res, timings,
                sigma=None if factor is None else float(sigma), factor=factor, method=method,
                info=info, energy_ratio=rho)
    _log(verbose, f"{method}: {count} modes ({n_rigid} rigid) in {timings['total']:.2f} s")
    if frequency is not None:
        _check_shift_reach(omega2[n_rigid:], sigma, frequency)
    if split_check:
        check_split(out, rigid_tol)
    _check_negative(out)
    _check_rigid_count(out, expected_rigid, rigid_tol)
    _check_residuals(out, residual_tol, rigid_residual_tol, floor, on_residual)
    return out


def _block_size(count: int, block: int | None) -> int:
    """Block Lanczos' block: ``block``, else 8, or 16 from 40 modes (:func:`modes`)."""
    return block or (8 if count < 40 else 16)


def _check_memory(n: int, count: int, method: str, block: int | None) -> None:
    """:class:`ModeMemoryError` when the dense arrays of the request cannot fit in this
    machine's memory: about eight ``n x n`` arrays on the dense path (every mode of a
    21k-DOF component asked for 3.3 GiB at a time and ended in numpy's ``MemoryError``), the
    Krylov basis and its products (``n x 2 (2 count + 8 block)``) on block Lanczos; against
    :func:`reduction.factor.memory_limit` (a container's limit and ``ulimit -v`` too)."""
    if method == "dense":
        need = 8.0 * 8 * n * n
    elif method == "lanczos":
        need = 8.0 * n * 2 * (2 * count + 9 * _block_size(count, block))
    else:
        return
    have, limit = memory_limit()
    if have is not None and need > have:  # (None: the system does not say, no check)
        what = "the dense eigensolver's, for every mode" if method == "dense" else \
            "the Krylov basis'"
        raise ModeMemoryError(
            f"{count} modes of a {n}-DOF model need about {need / 2**30:.0f} GiB of dense "
            f"arrays ({what}); {limit} {have / 2**30:.0f} GiB: ask for fewer modes")


def _check_negative(md: Modes, rtol: float = 1e-6) -> None:
    """A flexible mode with ``omega^2`` below ``-rtol`` of the largest is a negative stiffness:
    :class:`ScaleError` (it was listed as a 0 Hz mode, exit 0, under ``check = "basic"``)."""
    w = np.asarray(md.omega2[md.n_rigid:], float)
    if not len(w):
        return
    bad = np.flatnonzero(w < -rtol * max(float(np.abs(w).max()), 1e-300))
    if len(bad):
        k = int(bad[0])
        raise ScaleError(f"the stiffness is not positive semidefinite: flexible mode {k + 1} has "
                         f"omega^2 = {w[k]:.4g} (a negative spring or element stiffness, K and "
                         "M of different models, or matrices written with too few digits for "
                         "their rigid-body modes: a rounded export)")


def _rigid_only(K, M, count, expected_rigid, t0) -> Modes:
    """``K = 0``: ``count`` rigid-body modes (:func:`_null_stiffness_modes`)."""
    omega2, Phi = _null_stiffness_modes(M, count)
    md = Modes(omega2, Phi, count, np.zeros(count), {"total": time.perf_counter() - t0},
               method="rigid", energy_ratio=np.zeros(count))
    _check_rigid_count(md, expected_rigid, 0.0)
    return md


def _ratios(rho, idx) -> str:
    return ", ".join(f"mode {i + 1}: {rho[i]:.1e}" for i in idx[:6]) + (" ..." if len(idx) > 6
                                                                          else "")


def check_split(md: Modes, rigid_tol: float = 1e-12, margin: float = 100.0) -> None:
    """Warn when a mode's energy ratio lies within ``margin`` of ``rigid_tol`` on either side: a
    near-mechanism whose frequency has few correct digits, or a rigid-body mode polluted."""
    rho = md.energy_ratio
    near = np.flatnonzero((rho > rigid_tol / margin) & (rho < rigid_tol * margin))
    if len(near):
        warnings.warn(
            f"the rigid/flexible split is uncertain: {len(near)} mode(s) have a strain-energy "
            f"ratio |phi^T K phi| / (|phi|^T |K| |phi|) near the rigid-body limit {rigid_tol:g} "
            f"({_ratios(rho, near)}); their frequencies carry about eps / ratio relative error "
            "(a near-mechanism: a very soft spring or release, or stiffness absurdly small for "
            "its mass?)", RigidBodyWarning, stacklevel=3)


def _check_rigid_count(md: Modes, expected: int | None, rigid_tol: float) -> None:
    """Compare the rigid-body count with ``expected``; all ``count`` modes rigid and fewer than
    expected is not a mismatch (the count is incomplete): a warning."""
    if expected is None or md.n_rigid == expected:
        return
    count = len(md.omega2)
    if md.n_rigid == count and count < expected:
        warnings.warn(f"all {count} modes asked for are rigid-body modes; {expected} are "
                      "expected: ask for more modes to reach the flexible ones",
                      RigidBodyWarning, stacklevel=3)
        return
    rho = md.energy_ratio
    k = min(len(rho), max(md.n_rigid, expected) + 1)
    raise RigidBodyCountError(
        f"found {md.n_rigid} rigid-body modes, expected {expected} (a mode is rigid when its "
        f"strain-energy ratio is <= {rigid_tol:g}; lowest modes: "
        + ", ".join(f"{f:.4g} Hz ({r:.1e})" for f, r in zip(md.frequencies_hz[:k], rho[:k],
                                                            strict=True))
        + ")", md.n_rigid, expected, md)


def _check_residuals(md: Modes, tol: float, rigid_tol: float, floor, action: str) -> None:
    """Raise or warn when a residual exceeds its tolerance (or 100x its round-off floor)."""
    limit = np.maximum(np.full(len(md.residuals), tol), 100.0 * floor)
    limit[: md.n_rigid] = rigid_tol
    bad = np.flatnonzero(~(md.residuals <= limit))
    if not len(bad) or action == "ignore":
        return
    worst = bad[np.argmax(md.residuals[bad] / limit[bad])]
    msg = (f"{len(bad)} of {len(md.residuals)} modes ({md.method}) have residuals above the "
           f"tolerance ({tol:g} flexible, {rigid_tol:g} rigid): worst mode {worst} "
           f"({md.frequencies_hz[worst]:.6g} Hz) with {md.residuals[worst]:.3g}; modes "
           f"{bad.tolist()[:10]}{'...' if len(bad) > 10 else ''}")
    if action == "raise":
        raise ModeAccuracyError(msg, md)
    warnings.warn(msg, ModeAccuracyWarning, stacklevel=3)


def _lobpcg(K, M, count, sigma, near_null, maxiter, target, seed, verbose, chunk: int = 25):
    """LOBPCG on ``(K, M)`` preconditioned by a smoothed-aggregation V-cycle on ``K - sigma M``.

    ``sigma`` should be of the order of the wanted eigenvalues: the preconditioner amplifies the
    rigid-body directions by ``1/|sigma|``, and a tiny shift makes LOBPCG's Gram matrices singular.

    scipy's ``lobpcg`` stops on absolute residual norms, which mean nothing for a pencil scaled
    like a stiffness matrix; it is run in chunks of ``chunk`` iterations instead, each restarted
    from the last block, until every mode has ``||K x - w M x|| <= target * s`` with
    ``s = max(||K x||, 1e-8 ||K|| ||x||)`` (the second for rigid-body modes) or ``maxiter`` is
    spent. The block carries a few guard vectors (they converge last and are dropped).
    """
    import pyamg

    A = (K - sigma * M).tocsr()
    B = None if near_null is None else np.asarray(near_null, float)
    _log(verbose, "lobpcg: building the smoothed-aggregation hierarchy"
                  + ("" if B is not None else " (no near_null: constant vectors only)"))
    ml = pyamg.smoothed_aggregation_solver(A, B=B, symmetry="hermitian", max_coarse=500)
    prec = ml.aspreconditioner(cycle="V")
    k_norm = float(abs(K).sum(axis=1).max())
    guard = min(max(4, count // 5), K.shape[0] - count)
    X = _start_block(K.shape[0], count + guard, seed)
    done = 0
    rel = np.full(count, np.inf)
    while done < maxiter:
        it = min(chunk, maxiter - done)
        with warnings.catch_warnings():  # it "fails" to reach tol=0 by design: we judge below
            warnings.simplefilter("ignore", UserWarning)
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            try:
                w, X = spla.lobpcg(K, X, B=M, M=prec, largest=False, tol=1e-300, maxiter=it)
            except (ValueError, np.linalg.LinAlgError) as exc:
                # its Gram matrices turn singular once the block has converged to round-off
                if done == 0:
                    raise
                _log(verbose, f"lobpcg stopped after {done} iterations: {exc}")
                break
        done += it
        KX, MX = spmm(K, X[:, :count]), spmm(M, X[:, :count])
        xn = np.linalg.norm(X[:, :count], axis=0)
        scale = np.maximum(np.linalg.norm(KX, axis=0), 1e-8 * k_norm * xn)
        rel = np.linalg.norm(KX - MX * w[:count], axis=0) / scale
        _log(verbose, f"lobpcg: {done} iterations, worst relative residual {rel.max():.2e}")
        if rel.max() <= target:
            break
    return np.asarray(w[:count]), X[:, :count], {"iterations": done, "amg_levels": len(ml.levels),
                                                   "worst_residual": float(rel.max())}
