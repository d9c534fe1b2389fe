"""Sparse factorisation backends behind one interface, chosen here and nowhere else.

    P A P^T = L L^T or L D L^T (PARDISO, CHOLMOD),   P_r A P_c = L U (SuperLU),   x = A^{-1} b

:func:`factorize` returns a :class:`Factor` with ``solve(b)`` for ``b`` of shape ``(n,)`` or
``(n, k)``; a block of right-hand sides is solved in one call (one pass over the factor), which is
what makes block eigensolvers cheap. Backends, probed once at import:

``"pardiso"``
    MKL PARDISO through ctypes on the ``libmkl_rt`` of the ``mkl`` wheel (``pip install
    epa-reduction[fast]``): matrix type 2 (real SPD, Cholesky of the upper triangle) or -2
    (symmetric indefinite, Bunch-Kaufman), METIS ordering (of the node graph where the DOFs
    come in node runs), no iterative refinement.
``"cholmod"``
    scikit-sparse's CHOLMOD, if it imports.
``"superlu"``
    scipy's SuperLU with a symmetric ordering (minimum degree on ``A^T + A``) and diagonal
    pivoting, so that the fill is that of a symmetric factorisation. Always available.

``"auto"`` takes the first available in the order pardiso, cholmod, superlu; the environment
variable ``EPA_FACTOR`` (``superlu``, ``pardiso``, ``cholmod``, ``auto``) overrides ``"auto"``.
:func:`spmm` multiplies a sparse matrix by a dense block through MKL's sparse BLAS where MKL is
loaded (``EPA_SPMM=scipy`` keeps scipy's product), for the same reason the factorisations live
here: this module alone knows what is installed.
Threads: :func:`blas_threads` keeps OpenBLAS to one thread beside MKL's (measured: two OpenBLAS
threads made a 1e5-DOF block Lanczos 3x slower here); see :class:`PardisoFactor` for MKL's.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import sys
import threading
import time
import weakref
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.blas import dgemm as _dgemm

from fe.assemble import absolute  # noqa: F401  (reduction's modules take it from here)
from fe.resources import memory_limit, physical_memory  # noqa: F401  (likewise)

BACKENDS = ("pardiso", "cholmod", "superlu")
# PARDISO orders the node graph (:func:`dof_groups`) from this size: below it its own analysis
# takes milliseconds and the orderings of the two differ only in round-off
ORDER_GROUPS_FROM = 20_000
FAST_EXTRA = "pip install epa-reduction[fast]"


class BackendUnavailableError(ImportError, ValueError):
    """A backend was requested that cannot be loaded here (a ``ValueError`` too: the request,
    not the program, is what is wrong, and the command line reports it as bad input)."""


class FactorizationError(RuntimeError):
    """The backend failed to factorise the matrix (e.g. not positive definite for ``spd=True``)."""


# -- probing ---------------------------------------------------------------------------------------
def _mkl_rt_candidates() -> list[Path]:
    """Paths where the ``mkl`` wheel (or a conda MKL) may have put ``libmkl_rt``."""
    names = ("libmkl_rt.so*", "libmkl_rt*.dylib", "mkl_rt*.dll")
    found: list[Path] = []
    if os.environ.get("EPA_MKL_RT"):
        found.append(Path(os.environ["EPA_MKL_RT"]))
    try:  # the wheel's own file list is the most reliable place
        from importlib import metadata

        for f in metadata.files("mkl") or []:
            if "mkl_rt" in f.name:
                found.append(Path(f.locate()).resolve())
    except Exception:  # noqa: BLE001 - no mkl distribution, or an unusual installer
        pass
    dirs = {Path(sys.prefix) / "lib", Path(sys.prefix) / "Library" / "bin",
            Path(sys.base_prefix) / "lib", Path(sys.exec_prefix) / "lib"}
    for d in dirs:
        for pat in names:
            found.extend(sorted(d.glob(pat), reverse=True))
    return [p for p in dict.fromkeys(found) if p.is_file()]


def _load_mkl():
    for path in _mkl_rt_candidates():
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:
            continue
        if hasattr(lib, "pardiso_64"):
            return lib, path
    return None, None


def _probe_cholmod():
    try:
        from sksparse import cholmod  # noqa: F401
    except Exception:  # noqa: BLE001 - any failure to import means "not available"
        return None
    return cholmod


def _mkl_year(lib) -> int:
    """The release year of the loaded MKL (``2026`` for 2026.2), 0 if it does not say."""
    buf = ctypes.create_string_buffer(256)
    try:
        lib.mkl_get_version_string(buf, len(buf))
    except AttributeError:
        return 0
    found = re.search(rb"Version (\d{4})", buf.value)
    return int(found.group(1)) if found else 0


_MKL, MKL_PATH = _load_mkl()
MKL_YEAR = _mkl_year(_MKL) if _MKL is not None else 0
# PARDISO's iparm[1] = 10 L + 2 (METIS, from oneMKL 2026): data-structure optimisations of
# aggressiveness L for the factorisation and the solves. On the 1e6-DOF benchmark shell L = 5
# made the factor 5% larger (339 against 324 million entries) and its numerical factorisation
# faster: 12.9, 10.8, 13.5, 12.4, 10.8 s against 12.3, 16.9, 17.1, 15.1, 13.4 s (alternated);
# L = 10 gave the same factor. Earlier releases read only the ordering (K) there.
PARDISO_OPTIMISATION = 5 if MKL_YEAR >= 2026 else 0
_CHOLMOD = _probe_cholmod()
HAVE_PARDISO = _MKL is not None
HAVE_CHOLMOD = _CHOLMOD is not None
HAVE_SUPERLU = True


def available() -> list[str]:
    """Names of the backends that can be used here, fastest first."""
    have = {"pardiso": HAVE_PARDISO, "cholmod": HAVE_CHOLMOD, "superlu": HAVE_SUPERLU}
    return [b for b in BACKENDS if have[b]]


def _requested(backend: str, variable: str) -> tuple[str, str]:
    """``(name, origin)``: ``backend`` lower-cased, or for ``"auto"`` the environment
    ``variable``'s value if set; ``origin`` begins an error about it (``"EPA_FACTOR=x: "``)."""
    name = (backend or "auto").lower()
    if name != "auto":
        return name, ""
    value = os.environ.get(variable, "").strip().lower()
    return (value, f"{variable}={value}: ") if value else ("auto", "")


def resolve_backend(backend: str = "auto") -> str:
    """The backend that ``backend`` means here (``EPA_FACTOR`` overrides ``"auto"``)."""
    name, origin = _requested(backend, "EPA_FACTOR")
    if name == "auto":
        return available()[0]
    if name not in BACKENDS:
        raise ValueError(f"{origin}unknown factorisation backend {name!r}: expected one of "
                         f"auto, {', '.join(BACKENDS)}")
    if name not in available():
        hint = (f"install it with `{FAST_EXTRA}` (MKL from the package index)" if name == "pardiso"
                else "install scikit-sparse (needs SuiteSparse headers)")
        raise BackendUnavailableError(f"{origin}factorisation backend {name!r} is not available "
                                      f"here: {hint}; available: {', '.join(available())}")
    return name


# -- threads ---------------------------------------------------------------------------------------
def _openblas_handles():
    """ctypes handles of every OpenBLAS loaded in this process (numpy's and scipy's own).

    Each wheel renames its OpenBLAS's symbols: ``scipy_openblas_get_num_threads`` (scipy, and
    numpy 2's ``scipy_openblas64_``, with a suffix ``64_``), ``openblas_get_num_threads64_``
    (numpy 1.x's ``libopenblas64_``), plain ``openblas_get_num_threads`` (a system OpenBLAS).
    Missing numpy 1.x's left its products on every core inside :func:`pinned_threads` (two
    sweep streams, each calling a two-thread GEMM, spun on ``sched_yield``).
    """
    handles = []
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        return handles
    names = [(f"{prefix}_get_num_threads{suffix}", f"{prefix}_set_num_threads{suffix}")
             for prefix in ("scipy_openblas", "openblas") for suffix in ("64_", "_64_", "")]
    for path in sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", maps))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, put_name in names:
            get, put = getattr(lib, get_name, None), getattr(lib, put_name, None)
            if get is not None and put is not None:
                handles.append((get, put))
                break
    return handles


_THREAD_LIMIT: int | None = None  # set by pinned_threads()


def cpu_count() -> int:
    """Cores this process may run on (at most the :func:`pinned_threads` count inside one)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:
        n = os.cpu_count() or 1
    return n if _THREAD_LIMIT is None else max(1, min(n, _THREAD_LIMIT))


def set_mkl_threads(n: int | None = None) -> None:
    """Set MKL's thread count (default: ``MKL_NUM_THREADS`` or every core this process has)."""
    if _MKL is None:
        return
    if n is None:
        n = int(os.environ.get("MKL_NUM_THREADS", "").strip() or cpu_count())
    if _THREAD_LIMIT is not None:
        n = min(int(n), _THREAD_LIMIT)
    _MKL.MKL_Set_Num_Threads(ctypes.c_int(max(1, int(n))))


@contextlib.contextmanager
def pinned_threads(n: int | None):
    """Run the block with ``n`` MKL threads, ``n`` OpenBLAS threads and at most ``n`` concurrent
    component solves (:func:`cpu_count`); restore them after. ``None`` changes nothing.

    Floating-point results depend on the thread counts (a reduction split over two threads sums
    in another order): a distributed sweep pins them on every worker, and a serial run pinned to
    the same counts gives the same bits.
    """
    global _THREAD_LIMIT
    if n is None:
        yield
        return
    n = max(1, int(n))
    old_limit, old_mkl = _THREAD_LIMIT, (_MKL.MKL_Get_Max_Threads() if _MKL is not None else None)
    _THREAD_LIMIT = n
    set_mkl_threads(n)
    try:
        with blas_threads(n):
            yield
    finally:
        _THREAD_LIMIT = old_limit
        if old_mkl is not None:
            set_mkl_threads(old_mkl)


def threads_pinned() -> bool:
    """Whether the caller runs inside :func:`pinned_threads` (whose counts it must keep)."""
    return _THREAD_LIMIT is not None


_BESIDE = threading.local()  # .on: this thread's solves run beside other threads' solves


@contextlib.contextmanager
def mkl_local_threads(n: int):
    """MKL's thread count for this thread only inside the block (``mkl_set_num_threads_local``:
    it takes precedence over the process's count, which other threads may change meanwhile)."""
    if _MKL is None:
        yield
        return
    prev = _MKL.MKL_Set_Num_Threads_Local(ctypes.c_int(max(1, int(n))))
    try:
        yield
    finally:
        _MKL.MKL_Set_Num_Threads_Local(ctypes.c_int(prev))


@contextlib.contextmanager
def solves_beside_others():
    """Inside the block this thread's solves run beside other threads' (the components' solves
    of :meth:`reduction.coupled.ComponentFactors.map`): a :class:`PardisoFactor` without a set
    thread count then solves on one thread, as each streams its own factor."""
    old = getattr(_BESIDE, "on", False)
    _BESIDE.on = True
    try:
        yield
    finally:
        _BESIDE.on = old


@contextlib.contextmanager
def blas_threads(n: int = 1):
    """Limit OpenBLAS to ``n`` threads inside the block, then restore.

    Inside an eigensolver the factor's solves (MKL, multithreaded) alternate with small BLAS
    kernels of the Krylov method: OpenBLAS threads spinning beside MKL's slow both down.
    """
    handles = _openblas_handles()
    old = [get() for get, _ in handles]
    try:
        for _, put in handles:
            put(ctypes.c_int(n))
        yield
    finally:
        for (_, put), k in zip(handles, old, strict=True):
            put(ctypes.c_int(k))


def thread_state(handles=None) -> tuple:
    """The thread counts :func:`blas_threads` and :func:`pinned_threads` change (every OpenBLAS,
    MKL, the concurrent component solves' limit), for :func:`set_thread_state`. ``handles``:
    the OpenBLAS handles, if already found (finding them reads the process's memory map: 3 ms)."""
    handles = _openblas_handles() if handles is None else handles
    return (handles, tuple(get() for get, _ in handles),
            _MKL.MKL_Get_Max_Threads() if _MKL is not None else None, _THREAD_LIMIT)


def set_thread_state(state: tuple) -> None:
    """Restore what :func:`thread_state` returned."""
    global _THREAD_LIMIT
    handles, blas, mkl, _THREAD_LIMIT = state
    for (_, put), k in zip(handles, blas, strict=True):
        put(ctypes.c_int(k))
    if mkl is not None and _MKL is not None:
        _MKL.MKL_Set_Num_Threads(ctypes.c_int(mkl))


# -- the common interface ----------------------------------------------------------------------------
class Factor:
    """A factorisation of a sparse symmetric ``A`` (n x n): ``solve(b)`` returns ``A^{-1} b``.

    Attributes
    ----------
    backend : str
    n : int
    nnz_factor : int or None
        Entries of the triangular factor(s), where the backend reports it.
    spd : bool
    sigma : float or None
        The shift when this is a factor of ``K - sigma M`` (set by :mod:`reduction.eigen`, so that
        a factor handed on to static solves or to another eigensolve carries its shift).
    """

    backend = "none"
    sigma: float | None = None
    exclusive = False  # a backend whose solves must not overlap (see solve)

    def __init__(self, n: int, spd: bool):
        self.n = int(n)
        self.spd = bool(spd)
        self.nnz_factor: int | None = None
        self._lock = threading.Lock()

    def solve(self, b, out: np.ndarray | None = None) -> np.ndarray:
        """``x = A^{-1} b`` for ``b`` of shape ``(n,)`` or ``(n, k)`` (one block solve).

        ``out``: an F-ordered array of ``b``'s shape to write ``x`` into (and return), where
        a caller solves again and again (a Krylov method: fresh pages for each solve's result
        cost about as much as a tenth of the solve at 1e6 DOFs here); PARDISO solves into it,
        the other backends copy into it.
        """
        b = np.asarray(b, dtype=float)
        if b.shape[0] != self.n or b.ndim > 2:
            raise ValueError(f"right-hand side of shape {b.shape}, should be ({self.n},) or "
                             f"({self.n}, k)")
        if b.ndim == 2 and b.shape[1] == 0:
            return np.zeros_like(b)
        B = b[:, None] if b.ndim == 1 else b
        if out is not None:
            if out.shape != b.shape or out.dtype != np.float64:
                raise ValueError(f"out of shape {out.shape} and type {out.dtype} for a "
                                 f"right-hand side of shape {b.shape}")
            given, out = out, (out[:, None] if out.ndim == 1 else out)
        if self.exclusive:
            # one solve at a time: PARDISO's solve phase works in the handle's own buffers, and
            # two threads solving through one handle at once corrupt each other's columns
            # (measured: 12 of 60 concurrent pairs wrong, by up to O(1)); solves through
            # different factors still run side by side
            with self._lock:
                X = self._solve_into(B, out)
        else:
            X = self._solve_into(B, out)
        if out is not None:
            return given
        return X[:, 0] if b.ndim == 1 else X

    def _solve_into(self, b: np.ndarray, out: np.ndarray | None) -> np.ndarray:
        X = self._solve(b)
        if out is None:
            return X
        out[...] = X
        return out

    def _solve(self, b: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def as_operator(self) -> spla.LinearOperator:
        """``A^{-1}`` as a :class:`scipy.sparse.linalg.LinearOperator` (block solves on matmat)."""
        return spla.LinearOperator((self.n, self.n), matvec=self.solve, matmat=self.solve,
                                   rmatvec=self.solve, dtype=float)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} backend={self.backend} n={self.n} nnz_factor={self.nnz_factor}>"


def upper_triangle(A) -> sp.csr_matrix:
    """The upper triangle (diagonal included) of the square CSR ``A``, canonical (sorted column
    indices, no duplicates): ``sp.triu(A, format="csr")`` without its round trip through COO.

    A row's entries with ``j >= i`` are kept where they are, so the result needs no sort when
    ``A`` is canonical (a copy is made canonical first otherwise). On the 1e6-DOF benchmark
    shell (49 million entries) 0.4 s against scipy's 1.1-1.8 s, bit for bit the same matrix.
    """
    A = sp.csr_matrix(A)
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    n = A.shape[0]
    per_row = np.diff(A.indptr)
    rows = np.repeat(np.arange(n, dtype=A.indices.dtype), per_row)
    kept = np.flatnonzero(A.indices >= rows)
    # a row's start: the kept entries before it (a cumulative sum of the mask took 0.9 s)
    return sp.csr_matrix((A.data[kept], A.indices[kept], np.searchsorted(kept, A.indptr)),
                         shape=A.shape)


def _check_square(A) -> sp.csr_matrix:
    if not sp.issparse(A):
        raise TypeError(f"expected a scipy sparse matrix, got {type(A).__name__}")
    if A.shape[0] != A.shape[1]:
        raise ValueError(f"matrix of shape {A.shape} is not square")
    return A.tocsr()


# -- SuperLU -----------------------------------------------------------------------------------------
class SuperLUFactor(Factor):
    """scipy SuperLU with a symmetric ordering: ``P^T A P = L U`` with diagonal pivots.

    ``permc_spec="MMD_AT_PLUS_A"`` orders by minimum degree on the pattern of ``A^T + A`` and
    ``SymmetricMode`` with ``diag_pivot_thresh=0`` keeps the pivots on the diagonal, so the fill is
    that of a Cholesky factorisation with a minimum-degree ordering (the default COLAMD orders
    for an unsymmetric matrix and fills several times more).
    """

    backend = "superlu"
    exclusive = True

    def __init__(self, A, spd: bool = True):
        A = _check_square(A)
        super().__init__(A.shape[0], spd)
        # an indefinite matrix needs real pivoting; keep it mostly on the diagonal
        thresh = 0.0 if spd else 0.01
        try:
            self._lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=thresh,
                                 options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise FactorizationError(f"SuperLU could not factorise the {self.n} x {self.n} "
                                     f"matrix: {exc}") from exc
        self.nnz_factor = int(self._lu.L.nnz + self._lu.U.nnz - self.n)

    def _solve(self, b):
        return self._lu.solve(np.asfortranarray(b))


# -- CHOLMOD -----------------------------------------------------------------------------------------
class CholmodFactor(Factor):
    """scikit-sparse CHOLMOD: supernodal ``P A P^T = L L^T`` (``spd=False``: ``L D L^T``)."""

    backend = "cholmod"
    exclusive = True

    def __init__(self, A, spd: bool = True):
        A = _check_square(A)
        super().__init__(A.shape[0], spd)
        try:
            self._f = _CHOLMOD.cholesky(A.tocsc(), mode="supernodal" if spd else "simplicial")
        except Exception as exc:  # noqa: BLE001 - CholmodNotPositiveDefiniteError and friends
            raise FactorizationError(f"CHOLMOD could not factorise the {self.n} x {self.n} "
                                     f"matrix: {exc}") from exc
        with contextlib.suppress(Exception):
            self.nnz_factor = int(self._f.L().nnz)

    def _solve(self, b):
        return np.asarray(self._f(np.asfortranarray(b)))


# -- PARDISO -----------------------------------------------------------------------------------------
_I64P = ctypes.POINTER(ctypes.c_int64)
_F64P = ctypes.POINTER(ctypes.c_double)
if _MKL is not None:
    _MKL.pardiso_64.restype = None
    _MKL.pardiso_64.argtypes = [ctypes.c_void_p] + [_I64P] * 5 + [ctypes.c_void_p, _I64P, _I64P,
                                                                   _I64P, _I64P, _I64P, _I64P,
                                                                   ctypes.c_void_p, ctypes.c_void_p,
                                                                   _I64P]

_PARDISO_ERRORS = {
    -1: "input inconsistent", -2: "not enough memory", -3: "reordering problem",
    -4: "zero pivot, numerical factorisation or iterative refinement problem",
    -5: "unclassified (internal) error", -6: "reordering failed", -7: "diagonal matrix is singular",
    -8: "32-bit integer overflow problem", -9: "not enough memory for out-of-core",
    -10: "error opening out-of-core files", -11: "read/write error with out-of-core files",
    -12: "wrong pardiso_64 call", -13: "interrupted by the mkl_progress function",
    -15: "internal error at the reordering step",
}


def _ptr(a: np.ndarray, kind=_I64P):
    return a.ctypes.data_as(kind)


def _pardiso_call(pt, mtype, phase, n, a, ia, ja, iparm, nrhs=0, b=None, x=None,
                  perm=None) -> int:
    one = np.ones(1, np.int64)
    err = np.zeros(1, np.int64)
    perm = np.zeros(1, np.int64) if perm is None else perm
    scalars = [np.array([v], np.int64) for v in (mtype, phase, n, nrhs)]
    msglvl = np.zeros(1, np.int64)
    dummy = np.zeros(1)
    _MKL.pardiso_64(pt.ctypes.data, _ptr(one), _ptr(one), _ptr(scalars[0]), _ptr(scalars[1]),
                    _ptr(scalars[2]), (dummy if a is None else a).ctypes.data,
                    _ptr(one if ia is None else ia), _ptr(one if ja is None else ja), _ptr(perm),
                    _ptr(scalars[3]), _ptr(iparm), _ptr(msglvl),
                    (dummy if b is None else b).ctypes.data,
                    (dummy if x is None else x).ctypes.data, _ptr(err))
    return int(err[0])


def dof_groups(A, largest: int = 6) -> np.ndarray:
    """Group index of each row of the symmetric ``A``: runs of consecutive rows that look like the
    DOFs of one node.

    Rows ``i`` and ``i + 1`` join one group when their patterns span nearly the same columns
    (first and last stored columns less than 3 apart), up to ``largest`` rows a group: the DOFs
    of one node, numbered node-major (as every reader here numbers them), couple to the same
    neighbour nodes, though not always to all of their DOFs (an entry that is zero in one
    orientation is not stored, so neither the exact pattern nor the coupling of the node's own
    DOFs can tell). The next node's rows start at least 3 columns on (a node of solids has 3
    DOFs), so they begin a new group. A wrong guess costs fill, never accuracy: the groups only
    coarsen the graph the ordering is computed on.
    """
    A = sp.csr_matrix(A)
    n = A.shape[0]
    if n < 2:
        return np.zeros(n, np.int64)
    full = np.diff(A.indptr) > 0
    starts = np.minimum(A.indptr[:-1], max(A.nnz - 1, 0))
    first = np.where(full, np.minimum.reduceat(A.indices, starts) if A.nnz else 0, -1)
    last = np.where(full, np.maximum.reduceat(A.indices, starts) if A.nnz else 0, -2)
    near = (np.abs(first[:-1] - first[1:]) < 3) & (np.abs(last[:-1] - last[1:]) < 3)
    join = full[:-1] & full[1:] & near
    new = np.concatenate([[True], ~join])
    run = np.cumsum(new) - 1                       # run index of each row
    pos = np.arange(n) - np.flatnonzero(new)[run]  # position of the row in its run
    new |= pos % largest == 0                      # a run longer than ``largest`` is split
    return np.cumsum(new) - 1


def _pardiso_order(A, groups: np.ndarray) -> np.ndarray | None:
    """A fill-reducing ordering of ``A`` from METIS on its quotient graph over ``groups``.

    PARDISO's own METIS orders the graph of every DOF; for shells (six DOFs a node) the node
    graph has 36 times fewer edges. Measured on a 1e6-DOF shell cylinder, side by side: 1.5 s to
    order the node graph and 2.8 s of analysis with that ordering, against 17.4 s of analysis on
    the DOF graph, and an 8% smaller factor (324 against 353 million entries). The DOFs of a
    group stay together in group order. The ordering phase reads the pattern only, so it runs
    as matrix type 2 whatever the factorisation's type. Returns ``perm`` as PARDISO takes it (``perm[k]``: the row put ``k``-th), or
    ``None`` where grouping would not shrink the graph (or the ordering call fails).
    """
    ng = int(groups.max()) + 1 if len(groups) else 0
    if ng == 0 or ng > 0.75 * len(groups):
        return None
    G = _quotient_graph(A, groups, ng)
    pt = np.zeros(64, np.int64)
    iparm = PardisoFactor._default_iparm(True)
    iparm[4] = 2  # return the ordering it computes
    order = np.zeros(ng, np.int64)
    err = _pardiso_call(pt, 2, 11, ng, np.ascontiguousarray(G.data),
                        G.indptr.astype(np.int64), G.indices.astype(np.int64), iparm,
                        perm=order)
    _pardiso_release(pt, 2, iparm)
    if err:
        return None
    rank = np.empty(ng, np.int64)
    rank[order] = np.arange(ng)
    return np.argsort(rank[groups], kind="stable").astype(np.int64)


def _quotient_graph(U, groups: np.ndarray, ng: int) -> sp.csr_matrix:
    """The upper triangle of the group graph of the canonical upper-triangular ``U``: an entry
    ``(g_i, g_j)`` (value 1) for every stored ``(i, j)``, and the diagonal.

    ``groups`` never decreases along the rows, so a row's sorted columns fall into groups in
    runs; only the first entry of each run is kept before the entries are summed into CSR (on
    the 1e6-DOF shell 5 of 25 million: 0.5 s against 1.6-3.0 s for the COO of every entry).
    """
    gc = groups[U.indices]
    first = np.ones(U.nnz, bool)
    np.not_equal(gc[1:], gc[:-1], out=first[1:])
    first[U.indptr[:-1][np.diff(U.indptr) > 0]] = True  # a run never spans two rows
    gr = np.repeat(groups, np.diff(U.indptr))[first]
    gc = gc[first]
    diag = np.arange(ng)
    G = sp.csr_matrix((np.ones(len(gr) + ng), (np.concatenate([np.minimum(gr, gc), diag]),
                                               np.concatenate([np.maximum(gr, gc), diag]))),
                      shape=(ng, ng))
    G.sum_duplicates()
    G.data[:] = 1.0  # the ordering phase reads the pattern only
    return G


def _pardiso_release(pt, mtype, iparm) -> None:
    if _MKL is not None and np.any(pt):
        _pardiso_call(pt, mtype, -1, 0, None, None, None, iparm)
        pt[:] = 0


class PardisoFactor(Factor):
    """MKL PARDISO: ``A = L L^T`` (mtype 2, SPD) or ``A = L D L^T`` (mtype -2, indefinite).

    The upper triangle is passed as 0-based CSR with 64-bit indices (``pardiso_64``);
    ``iparm[1] = 2`` (METIS nested dissection, with :data:`PARDISO_OPTIMISATION`'s data-structure
    optimisations from oneMKL 2026 on; from :data:`ORDER_GROUPS_FROM` DOFs on the graph
    of the nodes, :func:`dof_groups` and :func:`_pardiso_order`, given as ``iparm[4] = 1``),
    ``iparm[7] = 0`` (no iterative refinement: each
    solve is one forward and one backward substitution, so solves are exactly symmetric and a
    block of right-hand sides costs one pass over the factor). Memory is released (phase -1) when
    the object is collected.

    The factorisation runs on ``threads`` MKL threads (default ``MKL_NUM_THREADS`` or every
    core), the solves on ``solve_threads`` (default ``EPA_SOLVE_THREADS``, else every core,
    :func:`cpu_count`, for a solve that runs alone and one thread for a solve beside other
    threads' solves, :func:`solves_beside_others`). With idle threads that sleep
    (:data:`reduction.IDLE_THREADS`) two threads took the 1e6-DOF eigensolve benchmark from
    66.0-69.8 s to 56.0-60.4 s (three alternating pairs); with idle threads spinning, two had
    been slower than one (51 s against 34 s for its 18 block solves). A thread count gives the
    same bits every time; two counts differ by round-off.
    """

    backend = "pardiso"
    exclusive = True

    def __init__(self, A, spd: bool = True, threads: int | None = None,
                 solve_threads: int | None = None):
        A = _check_square(A)
        super().__init__(A.shape[0], spd)
        if threads is not None or not getattr(_BESIDE, "on", False):
            # (beside other threads' work the process's count is theirs: this thread's own,
            # mkl_local_threads, is used)
            set_mkl_threads(threads)
        self.solve_threads = solve_threads or os.environ.get("EPA_SOLVE_THREADS", 0)
        n = self.n
        U = upper_triangle(A)
        first = U.indices[np.minimum(U.indptr[:-1], max(U.nnz - 1, 0))] if U.nnz else U.indptr[:-1]
        if not np.all((U.indptr[1:] > U.indptr[:-1]) & (first == np.arange(n))):
            # PARDISO needs every diagonal entry stored, even a zero one
            U = sp.coo_matrix((np.concatenate([U.data, np.zeros(n)]),
                               (np.concatenate([U.tocoo().row, np.arange(n)]),
                                np.concatenate([U.indices, np.arange(n)]))), shape=(n, n)).tocsr()
            U.sum_duplicates()
        self._a = np.ascontiguousarray(U.data, dtype=np.float64)
        self._ia = np.ascontiguousarray(U.indptr, dtype=np.int64)
        self._ja = np.ascontiguousarray(U.indices, dtype=np.int64)
        self._mtype = 2 if spd else -2
        self._pt = np.zeros(64, np.int64)
        self._iparm = self._default_iparm(spd)
        self.timings_s = {}
        t = time.perf_counter()
        self._perm = _pardiso_order(U, dof_groups(A)) if n >= ORDER_GROUPS_FROM else None
        self.timings_s["ordering"] = time.perf_counter() - t
        if self._perm is not None:
            self._iparm[4] = 1  # the node-graph ordering above
        self._finalizer = weakref.finalize(self, _pardiso_release, self._pt, self._mtype,
                                           self._iparm)
        for phase, what in ((11, "analysis"), (22, "numerical factorisation")):
            t = time.perf_counter()
            err = _pardiso_call(self._pt, self._mtype, phase, n, self._a, self._ia, self._ja,
                                self._iparm, perm=self._perm)
            self.timings_s[what] = time.perf_counter() - t
            if err:
                self._finalizer()
                why = _PARDISO_ERRORS.get(err, "unknown error")
                if spd and err == -4:
                    why += " (the matrix is not positive definite: use spd=False?)"
                raise FactorizationError(f"PARDISO {what} failed on the {n} x {n} matrix: "
                                         f"error {err}, {why}")
        self.nnz_factor = int(self._iparm[17])
        self.peak_memory_kb = int(max(self._iparm[14], self._iparm[15] + self._iparm[16]))
        self.perturbed_pivots = int(self._iparm[13])
        self.inertia = (int(self._iparm[21]), int(self._iparm[22]))

    @property
    def solve_threads(self) -> int:
        """The threads of a solve called now, from this thread (class docstring)."""
        if self._solve_threads > 0:
            return self._solve_threads
        return 1 if getattr(_BESIDE, "on", False) else cpu_count()

    @solve_threads.setter
    def solve_threads(self, n: int | None) -> None:
        self._solve_threads = max(0, int(n or 0))

    @staticmethod
    def _default_iparm(spd: bool) -> np.ndarray:
        iparm = np.zeros(64, np.int64)
        iparm[0] = 1        # use the values below, not the defaults
        iparm[1] = 2 + 10 * PARDISO_OPTIMISATION  # METIS nested dissection (see above)
        iparm[7] = 0        # no iterative refinement (SPD: no perturbed pivots to refine)
        iparm[9] = 13 if spd else 8   # pivot perturbation 1e-13 / 1e-8
        iparm[10] = 0       # no scaling (symmetric)
        iparm[12] = 0       # no weighted matching
        iparm[17] = -1      # report the factor's nonzeros
        iparm[20] = 1       # Bunch-Kaufman 1x1/2x2 pivots (indefinite)
        iparm[26] = 0       # no matrix checker (the CSR is built here, sorted)
        iparm[34] = 1       # 0-based indices
        return iparm

    def _solve_into(self, b, out):
        return self._solve(b, out)

    def _solve(self, b, out=None):
        # (iparm[5] = 0: PARDISO leaves b as it is, so an F-ordered b is passed as it is; a
        # copy of a 1e6 x 16 block into fresh pages was 0.14 s a solve here)
        b = np.asarray(b, dtype=np.float64, order="F")
        # (np.empty: numpy asks for huge pages where np.zeros takes calloc's 4 KiB ones, 5x slower
        # to first touch; PARDISO writes every entry of x)
        x = out if out is not None and out.flags.f_contiguous and not np.shares_memory(out, b) \
            else np.empty_like(b, order="F")
        with mkl_local_threads(self.solve_threads):
            err = _pardiso_call(self._pt, self._mtype, 33, self.n, self._a, self._ia, self._ja,
                                self._iparm, nrhs=b.shape[1], b=b, x=x, perm=self._perm)
        if err:
            raise FactorizationError(f"PARDISO solve failed: error {err}, "
                                     f"{_PARDISO_ERRORS.get(err, 'unknown error')}")
        if out is not None and x is not out:
            out[...] = x
            return out
        return x

    def free(self) -> None:
        """Release PARDISO's memory now (it is released on collection otherwise)."""
        self._finalizer()


_CLASSES = {"superlu": SuperLUFactor, "pardiso": PardisoFactor, "cholmod": CholmodFactor}


# -- sparse times dense block --------------------------------------------------------------------
# MKL's inspector-executor sparse BLAS takes scipy's CSR arrays as they are (no copy) and splits
# the rows over MKL's threads; each row's sum runs in one thread in a fixed order, so the result
# does not depend on the thread count. Below SPMM_FROM stored entries the call costs more than
# scipy's product.
SPMM_FROM = 20_000
_SPARSE_OPERATION_NON_TRANSPOSE, _SPARSE_OPERATION_TRANSPOSE = 10, 11
_SPARSE_MATRIX_TYPE_GENERAL = 20
_SPARSE_LAYOUT_ROW_MAJOR, _SPARSE_LAYOUT_COLUMN_MAJOR = 101, 102


class _MatrixDescr(ctypes.Structure):
    _fields_ = [("type", ctypes.c_int), ("mode", ctypes.c_int), ("diag", ctypes.c_int)]


def _mkl_sparse_api(index: type) -> dict | None:
    """``{"create", "mm", "destroy"}`` of MKL's sparse BLAS for ``index`` (``np.int32``: the
    LP64 names, ``np.int64``: the ``_64`` ones), or ``None`` without them."""
    if _MKL is None:
        return None
    suffix, c_int = ("", ctypes.c_int) if index == np.int32 else ("_64", ctypes.c_int64)
    try:
        create = getattr(_MKL, f"mkl_sparse_d_create_csr{suffix}")
        mm = getattr(_MKL, f"mkl_sparse_d_mm{suffix}")
        destroy = getattr(_MKL, f"mkl_sparse_destroy{suffix}" if suffix else "mkl_sparse_destroy")
    except AttributeError:
        return None
    create.restype = mm.restype = destroy.restype = ctypes.c_int
    create.argtypes = [ctypes.POINTER(ctypes.c_void_p), ctypes.c_int, c_int, c_int] + \
        [ctypes.c_void_p] * 4
    mm.argtypes = [ctypes.c_int, ctypes.c_double, ctypes.c_void_p, _MatrixDescr, ctypes.c_int,
                   ctypes.c_void_p, c_int, c_int, ctypes.c_double, ctypes.c_void_p, c_int]
    destroy.argtypes = [ctypes.c_void_p]
    return {"create": create, "mm": mm, "destroy": destroy}


_SPARSE_API = {t: _mkl_sparse_api(t) for t in (np.int32, np.int64)}
HAVE_MKL_SPMM = all(v is not None for v in _SPARSE_API.values())


def spmm_backend(backend: str = "auto") -> str:
    """``"mkl"`` or ``"scipy"``: what ``backend`` means here (``EPA_SPMM`` overrides ``"auto"``)."""
    name, origin = _requested(backend, "EPA_SPMM")
    if name == "auto":
        return "mkl" if HAVE_MKL_SPMM else "scipy"
    if name not in ("mkl", "scipy"):
        raise ValueError(f"{origin}unknown sparse product backend {name!r}: expected auto, "
                         "mkl, scipy")
    if name == "mkl" and not HAVE_MKL_SPMM:
        raise BackendUnavailableError(f"{origin}MKL's sparse BLAS is not available here: "
                                      f"install it with `{FAST_EXTRA}`")
    return name


def spmm(A, X, backend: str = "auto", out: np.ndarray | None = None) -> np.ndarray:
    """``Y = A X`` for a sparse ``A`` (m, n) and a dense ``X`` (n,) or (n, k), real or complex.

    MKL's ``mkl_sparse_d_mm`` on scipy's own CSR (or CSC, as the transpose of a CSR) arrays where
    MKL is loaded and ``A`` has at least :data:`SPMM_FROM` stored entries (2-5x scipy's
    single-threaded product on 2 cores, measured on the 93k-DOF Galileo system for 4-44
    columns); scipy's ``A @ X`` otherwise, on the rows of ``X`` that ``A`` touches when they are
    few (a sensor's or a joint's: ``A[:, J] X[J]``). A dense ``A``: ``A @ X``. ``Y`` is C-ordered
    for a C-ordered ``X`` and F-ordered for an F-ordered one; a complex ``X`` is one product of
    ``[Re X, Im X]``.

    ``out``: a real array of ``Y``'s shape to write ``Y`` into (and return), for a caller that
    multiplies again and again (MKL writes into it when its order is ``X``'s; else a copy).
    """
    X = np.asarray(X)
    if out is not None:
        Y = spmm(A, X, backend) if not _fits(out, A, X, backend) else _mkl_spmm(A, X, out)
        if Y is not out:
            out[...] = Y
        return out
    if X.dtype == np.complex128 and X.ndim in (1, 2) and _spmm_on_mkl(A, X.real, backend):
        # (row-major complex X is row-major real [Re, Im] pairs: one real product of the same
        # memory, no copy out; the real and imaginary parts never mix in A X. A column-major
        # block is copied to row-major once: at 93k DOFs x 11 columns 42 ms for K against
        # 63 ms for [Re X, Im X] stacked, multiplied and put together again, and MKL's
        # row-major kernel is the faster one)
        Xc = np.ascontiguousarray(X if X.ndim == 2 else X[:, None])
        Y = _mkl_spmm(A, Xc.view(np.float64)).view(np.complex128)
        return Y if X.ndim == 2 else Y[:, 0]
    if np.iscomplexobj(X):
        m = X.shape[-1] if X.ndim == 2 else 1
        Y = spmm(A, np.hstack([X.real, X.imag]) if X.ndim == 2
                 else np.column_stack([X.real, X.imag]), backend)
        Z = Y[:, :m] + 1j * Y[:, m:]
        return Z if X.ndim == 2 else Z[:, 0]
    if not _spmm_on_mkl(A, X, backend):
        if not sp.issparse(A):
            return np.asarray(A @ X)
        if X.ndim == 2 and A.nnz * 8 < X.shape[0]:
            # a few rows of X are all that A touches (an output's DOFs, a joint's): take them,
            # where scipy would copy the whole block to C order (800 MB for 1e6 x 100 modes)
            A = sp.csr_matrix(A)
            J = np.unique(A.indices)
            return np.asarray(A[:, J] @ np.ascontiguousarray(X[J]))
        # scipy's CSR product is 2-3x faster on a C-ordered block
        return np.asarray(A @ (X if X.ndim == 1 else np.ascontiguousarray(X)))
    return _mkl_spmm(A, X)


def _fits(out: np.ndarray, A, X: np.ndarray, backend: str) -> bool:
    """``out`` can take MKL's product ``A X`` as it is (see :func:`spmm`)."""
    return (_spmm_on_mkl(A, X, backend) and X.ndim == 2 and out.shape == (A.shape[0], X.shape[1])
            and out.dtype == np.float64
            and (out.flags.c_contiguous if X.flags.c_contiguous else
                 out.flags.f_contiguous and X.flags.f_contiguous)
            and not np.shares_memory(out, X))


def _spmm_on_mkl(A, X: np.ndarray, backend: str) -> bool:
    return (sp.issparse(A) and A.format in ("csr", "csc") and A.nnz >= SPMM_FROM
            and A.dtype == np.float64 and X.dtype == np.float64 and X.ndim in (1, 2)
            and A.indices.dtype == A.indptr.dtype and A.indices.dtype in (np.int32, np.int64)
            and spmm_backend(backend) == "mkl")


def _mkl_spmm(A, X: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    api = _SPARSE_API[A.indices.dtype.type]
    vector = X.ndim == 1
    X = X[:, None] if vector else X
    if not (X.flags.c_contiguous or X.flags.f_contiguous):
        X = np.ascontiguousarray(X)
    # a CSC matrix's arrays are the CSR arrays of its transpose
    rows, cols = A.shape if A.format == "csr" else A.shape[::-1]
    op = _SPARSE_OPERATION_NON_TRANSPOSE if A.format == "csr" else _SPARSE_OPERATION_TRANSPOSE
    m, k = A.shape[0], X.shape[1]
    if X.shape[0] != A.shape[1]:
        raise ValueError(f"dimension mismatch: {A.shape} times {X.shape}")
    row_major = X.flags.c_contiguous
    Y = np.empty((m, k), order="C" if row_major else "F") if out is None else out
    if m == 0 or k == 0:
        Y[...] = 0.0
        return Y[:, 0] if vector else Y
    ip, ix, data = A.indptr, A.indices, np.ascontiguousarray(A.data)
    handle = ctypes.c_void_p()
    status = api["create"](ctypes.byref(handle), 0, rows, cols, ip.ctypes.data,
                           ip.ctypes.data + ip.itemsize, ix.ctypes.data, data.ctypes.data)
    if status != 0:
        raise FactorizationError(f"mkl_sparse_d_create_csr failed: status {status}")
    try:
        descr = _MatrixDescr(_SPARSE_MATRIX_TYPE_GENERAL, 0, 0)
        if row_major:
            status = api["mm"](op, 1.0, handle, descr, _SPARSE_LAYOUT_ROW_MAJOR, X.ctypes.data,
                               k, k, 0.0, Y.ctypes.data, k)
        else:
            status = api["mm"](op, 1.0, handle, descr, _SPARSE_LAYOUT_COLUMN_MAJOR,
                               X.ctypes.data, k, X.shape[0], 0.0, Y.ctypes.data, m)
    finally:
        api["destroy"](handle)
    if status != 0:
        raise FactorizationError(f"mkl_sparse_d_mm failed: status {status}")
    return Y[:, 0] if vector else Y


def tall(A: np.ndarray, S: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``A S`` for a tall dense ``A`` and a small ``S``, F-ordered when ``A`` is.

    Numpy writes a C-ordered product and takes a slower kernel for an F-ordered ``A`` (the
    factor's solves and the Krylov bases are F-ordered): 1e6 x 240 times 240 x 16 took 0.39 s
    against 0.16 s for ``(S^T A^T)^T``, the same product written F-ordered; 1e6 x 16 times
    16 x 16, 0.13 s against 0.04 s. ``S`` is copied if it is not contiguous: numpy multiplies a
    reversed (negative-stride) operand without BLAS (26 s against 0.7 s for 1e6 x 240 times
    240 x 56).
    """
    S = np.ascontiguousarray(S)
    if out is not None:  # (into a buffer of the caller's: no fresh pages to fault in)
        if A.flags.f_contiguous and out.flags.f_contiguous and not A.flags.c_contiguous:
            np.matmul(S.T, A.T, out=out.T)
        else:
            np.matmul(A, S, out=out)
        return out
    if A.flags.f_contiguous and not A.flags.c_contiguous:
        return (S.T @ A.T).T
    return A @ S


def tall_update(C: np.ndarray, A: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``C -= A S`` in place (``C``, ``A`` tall and F-ordered): one BLAS ``dgemm`` with
    ``beta = 1``, where ``C -= tall(A, S)`` writes the product to fresh memory and then reads it
    again. Other layouts take that way."""
    if (C.flags.f_contiguous and A.flags.f_contiguous and C.dtype == A.dtype == np.float64
            and np.isrealobj(S) and C.shape[1] and A.shape[1]):
        res = _dgemm(-1.0, A, np.asfortranarray(S), 1.0, C, overwrite_c=True)
        if res is C or np.shares_memory(res, C):
            return C
        C[...] = res  # (not expected: f2py copied C)
        return C
    C -= tall(A, S)
    return C


def factorize(A, backend: str = "auto", spd: bool = True) -> Factor:
    """Factorise a sparse symmetric matrix ``A`` for repeated solves ``x = A^{-1} b``.

    Parameters
    ----------
    A : scipy sparse (n, n)
        Symmetric; both triangles stored (only the upper one is read by PARDISO).
    backend : {"auto", "pardiso", "cholmod", "superlu"}
        ``"auto"`` (or ``EPA_FACTOR``) picks the fastest available.
    spd : bool
        ``A`` is positive definite (Cholesky); ``False`` for a symmetric indefinite ``A``.

    Returns
    -------
    Factor
        With ``solve(b)``, ``backend``, ``n``, ``nnz_factor``.

    Raises
    ------
    BackendUnavailableError
        The requested backend cannot be loaded; the message names the extra to install.
    FactorizationError
        The backend failed (e.g. ``A`` is not positive definite and ``spd=True``).
    """
    return _CLASSES[resolve_backend(backend)](A, spd=spd)
