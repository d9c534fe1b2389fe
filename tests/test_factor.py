"""Factorisation backends: exact solves, block solves, indefinite matrices, selection and errors."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import fe
from fe.elements.shell import add_shells
from fe.meshes import cylinder
from reduction import factor as fac
from reduction.factor import BackendUnavailableError, FactorizationError, factorize

BACKENDS = [pytest.param(b, marks=pytest.mark.skipif(b not in fac.available(),
                                                     reason=f"{b} not installed"))
            for b in fac.BACKENDS]


@pytest.fixture(scope="module")
def shell_cylinder():
    """A free-free aluminium shell cylinder component, 1080 DOFs."""
    mesh = cylinder(0.5, 1.0, 20, 8)
    b = fe.ComponentBuilder("cyl", mesh.points)
    add_shells(b, mesh.cells[0].data, E=70e9, nu=0.33, rho=2700.0, thickness=0.005)
    return b.build()


@pytest.fixture(scope="module")
def pencil(shell_cylinder):
    """Its pencil: singular K, SPD M."""
    return shell_cylinder.K, shell_cylinder.M


@pytest.fixture(scope="module")
def inside(pencil):
    """A shift in the first wide gap above the 10th eigenvalue, and the eigenvalues below it."""
    K, M = pencil
    w = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[0, 30])
    i = 10 + int(np.argmax(w[11:] > 1.2 * w[10:-1]))  # w[i + 1] > 1.2 w[i]: well inside a gap
    return float(np.sqrt(w[i] * w[i + 1])), i + 1


def shifted(K, M, sigma):
    return (K - sigma * M).tocsr()


@pytest.mark.parametrize("backend", BACKENDS)
def test_solve_reproduces_a_known_solution(pencil, backend):
    """A x = b with x chosen: the backend returns x to round-off (the matrix is SPD, cond ~1e9)."""
    K, M = pencil
    A = shifted(K, M, -1e4)
    x = np.random.default_rng(3).standard_normal(A.shape[0])
    F = factorize(A, backend=backend)
    assert F.backend == backend and F.n == A.shape[0]
    y = F.solve(A @ x)
    assert y.shape == x.shape
    # backward error of a stable factorisation: ||A y - b|| <~ eps ||A|| ||y||
    Anorm = abs(A).sum(axis=1).max()
    assert np.linalg.norm(A @ y - A @ x) <= 1e-12 * Anorm * np.linalg.norm(y)
    dense = np.linalg.solve(A.toarray(), A @ x)
    assert np.linalg.norm(y - dense) <= 1e-8 * np.linalg.norm(dense)


@pytest.mark.parametrize("backend", BACKENDS)
def test_block_solve_equals_column_by_column(pencil, backend):
    """One call with 9 right-hand sides gives what 9 single solves give."""
    K, M = pencil
    F = factorize(shifted(K, M, -1e4), backend=backend)
    B = np.random.default_rng(4).standard_normal((K.shape[0], 9))
    X = F.solve(B)
    cols = np.column_stack([F.solve(B[:, j]) for j in range(9)])
    assert X.shape == B.shape
    assert np.allclose(X, cols, rtol=0, atol=1e-13 * np.abs(cols).max())
    # a C-ordered or a sliced block is read correctly too
    assert np.allclose(F.solve(np.ascontiguousarray(B[:, ::2])), cols[:, ::2], rtol=0,
                       atol=1e-13 * np.abs(cols).max())
    assert F.solve(B[:, :0]).shape == (K.shape[0], 0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_indefinite_matrix_with_spd_false(pencil, inside, backend):
    """K - sigma M with sigma inside the spectrum (indefinite): spd=False solves it exactly."""
    K, M = pencil
    A = shifted(K, M, inside[0])
    x = np.random.default_rng(5).standard_normal(A.shape[0])
    F = factorize(A, backend=backend, spd=False)
    y = F.solve(A @ x)
    dense = np.linalg.solve(A.toarray(), A @ x)
    assert np.linalg.norm(y - dense) <= 1e-7 * np.linalg.norm(dense)


@pytest.mark.parametrize("backend", [b for b in BACKENDS if b.values[0] != "cholmod"])
def test_unstored_zero_diagonal_of_an_indefinite_matrix(backend):
    """A saddle-point matrix whose zero diagonal entries are not stored is solved exactly
    (pivoting backends; CHOLMOD's LDL^T does not pivot)."""
    A = sp.csr_matrix(np.array([[4.0, 1.0, 0.0, 2.0], [1.0, 0.0, 1.0, 0.0],
                                [0.0, 1.0, 3.0, 0.0], [2.0, 0.0, 0.0, 0.0]]))
    A.eliminate_zeros()
    x = np.array([1.0, -2.0, 0.5, 3.0])
    assert np.allclose(factorize(A, backend=backend, spd=False).solve(A @ x), x, atol=1e-12)


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
def test_pardiso_spd_refuses_an_indefinite_matrix(pencil, inside):
    """Cholesky (matrix type 2) of an indefinite matrix fails loudly instead of returning garbage."""
    K, M = pencil
    with pytest.raises(FactorizationError, match="not positive definite"):
        factorize(shifted(K, M, inside[0]), backend="pardiso", spd=True)


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
def test_pardiso_reports_inertia_of_indefinite_matrix(pencil, inside):
    """Sylvester: the negative eigenvalues of K - sigma M are the modes below sigma (dense count)."""
    K, M = pencil
    sigma, below = inside
    F = factorize(shifted(K, M, sigma), backend="pardiso", spd=False)
    assert F.inertia == (K.shape[0] - below, below)
    F.free()
    F.free()  # idempotent


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
def test_pardiso_solves_on_every_core_alone_and_on_one_beside_other_solves(pencil, monkeypatch):
    """The solve's thread count (PardisoFactor's docstring); every count solves to round-off."""
    K, M = pencil
    monkeypatch.delenv("EPA_SOLVE_THREADS", raising=False)
    A = shifted(K, M, -1.0)
    F = factorize(A, backend="pardiso", spd=True)
    b = np.random.default_rng(3).standard_normal((A.shape[0], 5))
    assert F.solve_threads == fac.cpu_count()
    alone = F.solve(b)
    with fac.solves_beside_others():
        assert F.solve_threads == 1
        beside = F.solve(b)
    with fac.pinned_threads(1):
        assert F.solve_threads == 1
    assert F.solve_threads == fac.cpu_count()
    scale = np.abs(alone).max()
    assert np.abs(beside - alone).max() <= 1e-12 * scale
    norm_A = abs(A).sum(axis=1).max()  # a backward error of round-off
    assert np.abs(A @ alone - b).max() <= 1e-12 * norm_A * scale
    F.solve_threads = 2  # a count set is kept, beside others too
    with fac.solves_beside_others():
        assert F.solve_threads == 2
    monkeypatch.setenv("EPA_SOLVE_THREADS", "1")
    assert factorize(A, backend="pardiso", spd=True).solve_threads == 1


def test_superlu_symmetric_ordering_fills_less_than_default(pencil):
    """Minimum degree on A^T + A with diagonal pivots fills less than scipy's default COLAMD."""
    K, M = pencil
    A = shifted(K, M, -1e4)
    F = factorize(A, backend="superlu")
    lu = spla.splu(A.tocsc())
    assert F.nnz_factor < 0.8 * (lu.L.nnz + lu.U.nnz - A.shape[0])


def test_as_operator_applies_the_inverse(pencil):
    K, M = pencil
    A = shifted(K, M, -1e4)
    op = factorize(A, backend="superlu").as_operator()
    B = np.random.default_rng(6).standard_normal((A.shape[0], 3))
    assert np.allclose(A @ (op @ B), B, atol=1e-8 * np.abs(B).max())


def test_environment_variable_overrides_auto(monkeypatch):
    monkeypatch.setenv("EPA_FACTOR", "superlu")
    assert fac.resolve_backend("auto") == "superlu"
    monkeypatch.delenv("EPA_FACTOR")
    assert fac.resolve_backend("auto") == fac.available()[0]


def test_auto_prefers_pardiso_when_available(monkeypatch):
    monkeypatch.delenv("EPA_FACTOR", raising=False)
    expected = "pardiso" if fac.HAVE_PARDISO else ("cholmod" if fac.HAVE_CHOLMOD else "superlu")
    assert fac.resolve_backend() == expected


def test_missing_backend_names_the_extra(monkeypatch):
    monkeypatch.setattr(fac, "HAVE_PARDISO", False)
    with pytest.raises(BackendUnavailableError, match=r"epa-reduction\[fast\]"):
        factorize(sp.identity(3, format="csr"), backend="pardiso")
    monkeypatch.setenv("EPA_FACTOR", "pardiso")
    with pytest.raises(BackendUnavailableError, match="pardiso"):
        fac.resolve_backend("auto")


def test_unknown_backend_and_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match="unknown factorisation backend 'umfpack'"):
        factorize(sp.identity(3, format="csr"), backend="umfpack")
    with pytest.raises(ValueError, match=r"not square"):
        factorize(sp.csr_matrix(np.ones((2, 3))), backend="superlu")
    F = factorize(sp.identity(3, format="csr") * 2.0, backend="superlu")
    with pytest.raises(ValueError, match=r"should be \(3,\)"):
        F.solve(np.ones(4))


def test_blas_threads_reaches_every_openblas_and_restores_the_thread_count():
    """numpy's and scipy's wheels each load an OpenBLAS of their own under renamed symbols
    (numpy 1.x: ``openblas_get_num_threads64_``): each one loaded is pinned, not only one."""
    import re
    from pathlib import Path

    import scipy.linalg  # noqa: F401 - loads scipy's OpenBLAS beside numpy's

    loaded = set(re.findall(r"(/\S*openblas\S*\.so\S*)", Path("/proc/self/maps").read_text()))
    handles = fac._openblas_handles()
    assert len(handles) == len(loaded) >= 1
    before = [get() for get, _ in handles]
    with fac.blas_threads(1):
        assert all(get() == 1 for get, _ in handles)
    assert [get() for get, _ in handles] == before


def test_idle_threads_sleep_unless_the_user_says_otherwise():
    """`import reduction` before numpy sets the libraries' idle-thread settings, which they read
    when they load; a value already in the environment is kept."""
    import os
    import subprocess
    import sys

    code = ("import reduction, os, numpy; "
            "print(os.environ['OPENBLAS_THREAD_TIMEOUT'], os.environ['KMP_BLOCKTIME'])")
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_THREAD_TIMEOUT",
                                                            "KMP_BLOCKTIME")}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["4", "0"]
    out = subprocess.run([sys.executable, "-c", code], env={**env, "KMP_BLOCKTIME": "50"},
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == ["4", "50"]


# -- the node-graph ordering -------------------------------------------------------------------------
def _node_of_dof(c):
    """The node of each independent DOF of a component (from its slot table)."""
    node = np.full(c.n, -1)
    rows, slots = np.nonzero(c.dofs >= 0)
    node[c.dofs[rows, slots]] = rows
    return node


@pytest.fixture(scope="module")
def galileo_small():
    from examples.galileo.model import galileo_system

    return galileo_system("small")


def test_dof_groups_are_the_nodes(shell_cylinder, galileo_small):
    """Shells (6 DOFs a node), a mixed rotor (shells, beams, solids, spiders): every group lies in
    one node, and there are hardly more groups than nodes (a node may split, never merge)."""
    comps = [shell_cylinder] + list(galileo_small.components.values())
    for c in comps:
        node = _node_of_dof(c)
        g = fac.dof_groups(c.K + c.M)
        assert g[0] == 0 and np.all(np.diff(g) >= 0)  # consecutive runs
        spans = sp.csr_matrix((np.ones(c.n), (g, node))).getnnz(axis=1)
        assert spans.max() == 1, c.name
        n_nodes = len(np.unique(node))
        assert n_nodes <= g.max() + 1 <= 1.01 * n_nodes + 1, c.name


def test_quotient_graph_is_the_group_graph(shell_cylinder, galileo_small):
    """The node graph the ordering reads: exactly the pattern of ``P^T |U| P + I`` (``P`` the
    DOF-to-group incidence), upper triangle, for shells and for a mixed rotor; also where the
    groups are single DOFs and where one group holds a whole short row run."""
    comps = [shell_cylinder] + list(galileo_small.components.values())
    for c in comps:
        U = fac.upper_triangle(c.K + c.M)
        for g in (fac.dof_groups(c.K + c.M), np.arange(c.n), np.arange(c.n) // 7):
            ng = int(g.max()) + 1
            P = sp.csr_matrix((np.ones(c.n), (np.arange(c.n), g)), shape=(c.n, ng))
            want = sp.triu(P.T @ abs(U) @ P + sp.identity(ng), format="csr")
            want.sum_duplicates()
            want.eliminate_zeros()
            got = fac._quotient_graph(U, g, ng)
            assert got.shape == (ng, ng) and np.all(got.data == 1.0)
            assert np.array_equal(got.indptr, want.indptr), c.name
            assert np.array_equal(got.indices, want.indices), c.name


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
@pytest.mark.parametrize("spd", [True, False])
def test_data_structure_optimisation_changes_round_off_only(pencil, inside, monkeypatch, spd):
    """oneMKL 2026's iparm[1] = 10 L + 2 against L = 0: the same solution to round-off, the same
    inertia, a factor at most 10% larger (on older releases the two runs are the same)."""
    K, M = pencil
    A = shifted(K, M, -1e4 if spd else inside[0])
    runs = {}
    for level in (0, fac.PARDISO_OPTIMISATION):
        monkeypatch.setattr(fac, "PARDISO_OPTIMISATION", level)
        runs[level] = factorize(A, backend="pardiso", spd=spd)
    plain, optimised = runs[0], runs[fac.PARDISO_OPTIMISATION]
    assert optimised.nnz_factor <= 1.1 * plain.nnz_factor
    assert optimised.inertia == plain.inertia
    B = np.random.default_rng(6).standard_normal((A.shape[0], 4))
    X0, X1 = plain.solve(B), optimised.solve(B)
    assert np.linalg.norm(X1 - X0) <= 1e-9 * np.linalg.norm(X0)
    assert np.linalg.norm(A @ X1 - B) <= 1e-9 * np.linalg.norm(B)


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
@pytest.mark.parametrize("spd", [True, False])
def test_node_graph_ordering_solves_exactly_and_fills_no_more(pencil, inside, monkeypatch, spd):
    """PARDISO on the node graph's ordering: the same solution as the DOF graph's METIS (to
    round-off, SPD and indefinite), a factor no more than 10% larger."""
    K, M = pencil
    A = shifted(K, M, -1e4 if spd else inside[0])
    monkeypatch.setattr(fac, "ORDER_GROUPS_FROM", 10**9)
    own = factorize(A, backend="pardiso", spd=spd)
    monkeypatch.setattr(fac, "ORDER_GROUPS_FROM", 0)
    grouped = factorize(A, backend="pardiso", spd=spd)
    assert own._perm is None and grouped._perm is not None
    assert np.array_equal(np.sort(grouped._perm), np.arange(A.shape[0]))
    assert grouped.nnz_factor <= 1.1 * own.nnz_factor
    if not spd:
        assert grouped.inertia == own.inertia
    B = np.random.default_rng(5).standard_normal((A.shape[0], 3))
    X = grouped.solve(B)
    dense = np.linalg.solve(A.toarray(), B)
    assert np.linalg.norm(X - dense) <= 1e-8 * np.linalg.norm(dense)
    assert np.linalg.norm(X - own.solve(B)) <= 1e-8 * np.linalg.norm(dense)


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
def test_scrambled_numbering_falls_back_to_the_dof_graph(pencil, monkeypatch):
    """DOFs numbered at random form no node runs: PARDISO orders the DOF graph itself, exactly."""
    K, M = pencil
    p = np.random.default_rng(8).permutation(K.shape[0])
    A = shifted(K, M, -1e4)[p][:, p].tocsr()
    monkeypatch.setattr(fac, "ORDER_GROUPS_FROM", 0)
    F = factorize(A, backend="pardiso")
    assert F._perm is None
    x = np.random.default_rng(9).standard_normal(A.shape[0])
    assert np.linalg.norm(F.solve(A @ x) - x) <= 1e-6 * np.linalg.norm(x)


# -- sparse times dense block -----------------------------------------------------------------
needs_mkl = pytest.mark.skipif(not fac.HAVE_MKL_SPMM, reason="MKL's sparse BLAS not installed")


@needs_mkl
@pytest.mark.parametrize("fmt", ["csr", "csc"])
@pytest.mark.parametrize("index", [np.int32, np.int64])
def test_mkl_product_equals_scipys(pencil, fmt, index):
    """``A X`` through MKL's sparse BLAS is scipy's product to round-off, for a C- or F-ordered
    block, a vector, a complex block, a strided view and a rectangular matrix (its transpose
    as a CSC matrix takes MKL's transposed product)."""
    K, M = pencil
    A = sp.vstack([K, M[:100]]).asformat(fmt)  # 1180 x 1080: rows and columns differ
    A.indices, A.indptr = A.indices.astype(index), A.indptr.astype(index)
    rng = np.random.default_rng(3)
    X = rng.standard_normal((A.shape[1], 9))
    for Xi in (X, np.asfortranarray(X), X[:, 0], X[:, ::2], X + 1j * X[:, ::-1]):
        ref = A @ Xi
        Y = fac.spmm(A, Xi, "mkl")
        assert Y.shape == ref.shape and Y.dtype == ref.dtype
        np.testing.assert_allclose(Y, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
        np.testing.assert_array_equal(fac.spmm(A, Xi, "scipy"), ref)
    # the transpose of a CSR matrix is CSC: A^T X through MKL's transposed product
    Z = rng.standard_normal((A.shape[0], 4))
    np.testing.assert_allclose(fac.spmm(A.T, Z, "mkl"), A.T @ Z, rtol=0,
                               atol=1e-13 * np.abs(A.T @ Z).max())


@needs_mkl
def test_mkl_product_does_not_depend_on_the_thread_count(pencil):
    """Each row's sum runs in one thread: the bits do not depend on MKL's thread count (what a
    Dask sweep's bit-identity with the serial run needs)."""
    K, _ = pencil
    X = np.random.default_rng(4).standard_normal((K.shape[0], 16))
    with fac.pinned_threads(1):
        one = fac.spmm(K, X, "mkl")
    with fac.pinned_threads(2):
        two = fac.spmm(K, X, "mkl")
    np.testing.assert_array_equal(one, two)


def test_small_and_unsupported_matrices_take_scipys_product(pencil, monkeypatch):
    """Below SPMM_FROM stored entries, for a float32 or COO matrix and a dense matrix, the
    product is scipy's (or numpy's) own; ``EPA_SPMM`` selects the backend."""
    K, _ = pencil
    X = np.random.default_rng(5).standard_normal((K.shape[0], 3))
    small = sp.random(50, K.shape[0], density=0.01, random_state=0, format="csr")
    assert small.nnz < fac.SPMM_FROM
    for A in (small, K.tocoo(), K.astype(np.float32), K.toarray()):
        np.testing.assert_array_equal(fac.spmm(A, X), A @ X)
    monkeypatch.setenv("EPA_SPMM", "scipy")
    assert fac.spmm_backend() == "scipy"
    np.testing.assert_array_equal(fac.spmm(K, X), K @ X)
    monkeypatch.setenv("EPA_SPMM", "nonsense")
    with pytest.raises(ValueError, match="EPA_SPMM=nonsense: unknown sparse product backend 'nonsense'"):
        fac.spmm(K, X)
    monkeypatch.setattr(fac, "HAVE_MKL_SPMM", False)
    monkeypatch.setenv("EPA_SPMM", "auto")
    assert fac.spmm_backend() == "scipy"
    with pytest.raises(BackendUnavailableError, match="epa-reduction\\[fast\\]"):
        fac.spmm_backend("mkl")


@pytest.mark.parametrize("order", ["C", "F"])
def test_tall_product_equals_matmul_for_every_layout(order):
    """``tall(A, S) = A S`` to round-off whatever the layouts: a reversed (negative-stride) ``S``
    as ``eigh`` results are used, a strided column slice, complex ``S``; F-ordered ``A`` gives an
    F-ordered result (the Krylov bases stay F-ordered)."""
    rng = np.random.default_rng(3)
    A = np.asarray(rng.standard_normal((500, 12)), order=order)
    S = np.linalg.eigh(np.cov(rng.standard_normal((12, 40))))[1]
    for Sk in (S, S[:, ::-1], S[:, ::2], S[:, ::-1][:, :5], S + 1j * S[::-1]):
        R = fac.tall(A, Sk)
        ref = np.einsum("ik,kj->ij", A, Sk)
        assert R.shape == ref.shape
        assert np.max(np.abs(R - ref)) <= 1e-13 * np.max(np.abs(ref))
        if order == "F":
            assert R.flags.f_contiguous


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_solve_into_a_buffer_equals_the_solve_and_leaves_the_right_hand_side(pencil, backend):
    """``solve(B, out=X)`` writes ``A^-1 B`` into ``X`` and returns it, bit for bit the
    solve's own result; ``B`` is left as it was (PARDISO is handed an F-ordered ``B`` without
    a copy), for blocks and vectors, and a buffer of the wrong shape is refused."""
    K, M = pencil
    A = (K + 1e3 * M).tocsr()
    f = factorize(A, backend=backend)
    rng = np.random.default_rng(6)
    for B in (np.asfortranarray(rng.standard_normal((A.shape[0], 5))),
              np.ascontiguousarray(rng.standard_normal((A.shape[0], 3))),
              rng.standard_normal(A.shape[0])):
        B0 = B.copy()
        X = f.solve(B)
        out = np.empty(B.shape, order="F")
        assert f.solve(B, out=out) is out
        assert np.array_equal(out, X) and np.array_equal(B, B0)
        assert np.abs(A @ out - B).max() <= 1e-8 * np.abs(B).max()
    with pytest.raises(ValueError, match="out of shape"):
        f.solve(np.ones((A.shape[0], 2)), out=np.empty((A.shape[0], 3), order="F"))


@pytest.mark.parametrize("order", ["C", "F"])
def test_a_product_into_a_buffer_equals_the_product(pencil, order):
    """``spmm(A, X, out=Y)`` is ``A X`` in ``Y`` (MKL writes into a buffer of ``X``'s order,
    any other buffer takes a copy), the same bits as ``spmm(A, X)``."""
    K, _ = pencil
    rng = np.random.default_rng(7)
    X = np.asarray(rng.standard_normal((K.shape[0], 6)), order=order)
    for out_order in ("C", "F"):
        out = np.empty(X.shape, order=out_order)
        assert fac.spmm(K, X, out=out) is out
        assert np.array_equal(out, fac.spmm(K, X))
        assert np.abs(out - K @ X).max() <= 1e-12 * np.abs(K @ X).max()


@pytest.mark.parametrize("order", ["C", "F"])
def test_tall_into_a_buffer_and_in_place_update_equal_matmul(order):
    """``tall(A, S, out=B)`` writes ``A S`` into ``B`` (and returns it); ``tall_update(C, A, S)``
    leaves ``C - A S`` in ``C`` itself: for F-ordered column slices of a Krylov basis (one BLAS
    call with ``beta = 1``), C-ordered blocks and a reversed ``S``."""
    rng = np.random.default_rng(5)
    Q = np.asarray(rng.standard_normal((700, 30)), order=order)
    S = np.linalg.eigh(np.cov(rng.standard_normal((12, 40))))[1]
    for A in (Q[:, 3:15], np.asarray(rng.standard_normal((700, 12)), order=order)):
        for Sk in (S, S[:, ::-1], S[:, :5]):
            ref = np.einsum("ik,kj->ij", A, Sk)
            buf = np.empty(ref.shape, order=order)
            assert fac.tall(A, Sk, out=buf) is buf
            assert np.max(np.abs(buf - ref)) <= 1e-13 * np.max(np.abs(ref))
            C0 = np.asarray(rng.standard_normal(ref.shape), order=order)
            C = C0.copy(order="K")
            assert fac.tall_update(C, A, Sk) is C
            assert np.max(np.abs(C - (C0 - ref))) <= 1e-13 * np.max(np.abs(ref))
    # a block of the basis updated in place, the basis' other columns untouched
    Qc = Q.copy(order="K")
    fac.tall_update(Qc[:, 20:25], Q[:, :12], S[:, :5])
    assert np.array_equal(Qc[:, :20], Q[:, :20]) and np.array_equal(Qc[:, 25:], Q[:, 25:])
    assert np.allclose(Qc[:, 20:25], Q[:, 20:25] - Q[:, :12] @ S[:, :5], rtol=0, atol=1e-12)


@pytest.mark.parametrize("fmt", ["csr", "csc", "coo"])
def test_spmm_of_a_few_touched_rows_equals_the_full_product(fmt):
    """An output's or a joint's matrix touches a few rows of a tall block: ``spmm`` multiplies
    those rows only (no C-ordered copy of the block) and gives the product of the whole, for
    any sparse format, F- or C-ordered blocks, repeated and unsorted columns."""
    rng = np.random.default_rng(4)
    X = np.asfortranarray(rng.standard_normal((4000, 7)))
    H = sp.coo_matrix(([1.0, -2.0, 0.5, 3.0, 1.5], ([0, 0, 1, 2, 2], [3999, 17, 17, 5, 2000])),
                      shape=(3, 4000)).asformat(fmt)
    assert H.nnz * 8 < X.shape[0]  # the few-rows path
    for Xk in (X, np.ascontiguousarray(X)):
        Y = fac.spmm(H, Xk)
        assert Y.shape == (3, 7)
        assert np.max(np.abs(Y - H.toarray() @ Xk)) <= 1e-14 * np.max(np.abs(Xk))
    assert np.array_equal(fac.spmm(sp.csr_matrix((2, 4000)), X), np.zeros((2, 7)))


def _laplacian_3d(m: int) -> sp.csr_matrix:
    """The 7-point Laplacian on an m^3 grid plus a small shift: SPD, m^3 DOFs, a wide factor."""
    T = sp.diags([-np.ones(m - 1), 2.0 * np.ones(m), -np.ones(m - 1)], [-1, 0, 1])
    I = sp.identity(m)
    A = sp.kron(sp.kron(T, I), I) + sp.kron(sp.kron(I, T), I) + sp.kron(sp.kron(I, I), T)
    return (A + 1e-3 * sp.identity(m**3)).tocsr()


@pytest.mark.parametrize("backend", BACKENDS)
def test_solves_from_several_threads_through_one_factor_give_the_serial_bits(backend):
    """Threads solving through one factor at once (a sweep's streams share the components'
    factors) get the bits of one solve after another: without the factor's lock PARDISO's
    concurrent solves through one handle corrupted 12 of 60 pairs at 72k DOFs."""
    from concurrent.futures import ThreadPoolExecutor

    F = factorize(_laplacian_3d(24), backend=backend)
    assert F.exclusive
    rng = np.random.default_rng(5)
    blocks = [rng.standard_normal((F.n, int(k))) for k in rng.integers(1, 12, size=16)]
    with fac.solves_beside_others():  # one thread a solve, as a stream's
        serial = [F.solve(b) for b in blocks]

    def beside(b):
        with fac.solves_beside_others():
            return F.solve(b)

    with ThreadPoolExecutor(4) as pool:
        for _ in range(3):
            for x, y in zip(serial, pool.map(beside, blocks), strict=True):
                assert np.array_equal(x, y)


@pytest.mark.parametrize("case", ["shell", "empty rows", "unsorted duplicates", "empty"])
def test_upper_triangle_is_scipys_triu_bit_for_bit(pencil, case):
    K, M = pencil
    if case == "shell":
        A = shifted(K, M, -1e4)
    elif case == "empty rows":  # rows (and a last row) with nothing stored
        A = sp.random(40, 40, density=0.1, random_state=3, format="csr")
        A = (A + A.T).tolil()
        A[[0, 7, 8, 39], :] = 0
        A = A.tocsr()
        A.eliminate_zeros()
    elif case == "unsorted duplicates":  # row 0 stores (0, 2) before (0, 0); row 1 (1, 2) twice
        A = sp.csr_matrix((np.r_[1.0, 2.0, 3.0, 4.0], np.r_[2, 0, 2, 2], np.r_[0, 2, 4, 4]),
                          shape=(3, 3))
        assert not A.has_canonical_format
    else:
        A = sp.csr_matrix((5, 5))
    U, V = fac.upper_triangle(A), sp.triu(A, format="csr")
    V.sum_duplicates()
    assert U.has_canonical_format
    for a, b in ((U.indptr, V.indptr), (U.indices, V.indices), (U.data, V.data)):
        assert np.array_equal(a, b)
