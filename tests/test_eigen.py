"""Full-order modes: agreement with dense eigh, rigid-body handling, determinism, reuse, honesty."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import fe
from fe.elements.solid import add_solids
from reduction import eigen
from reduction import factor as fac
from reduction.eigen import ModeAccuracyError, Modes, RigidBodyCountError, modes

BACKENDS = [pytest.param(b, marks=pytest.mark.skipif(b not in fac.available(),
                                                     reason=f"{b} not installed"))
            for b in fac.BACKENDS]
COUNT = 26  # 6 rigid + 20 flexible, with several double (axisymmetric) pairs


def hexes_of_grid(shape, periodic_j=False):
    """VTK-ordered hexahedra of a structured (ni, nj, nk) node grid (C order)."""
    ni, nj, nk = shape
    idx = np.arange(ni * nj * nk).reshape(shape)
    i, j, k = (a.ravel() for a in np.meshgrid(range(ni - 1), range(nj if periodic_j else nj - 1),
                                              range(nk - 1), indexing="ij"))
    jn = (j + 1) % nj
    return np.column_stack([idx[i, j, k], idx[i + 1, j, k], idx[i + 1, jn, k], idx[i, jn, k],
                            idx[i, j, k + 1], idx[i + 1, j, k + 1], idx[i + 1, jn, k + 1],
                            idx[i, jn, k + 1]])


def solid(X, hexes, name="solid", fixed=None):
    b = fe.ComponentBuilder(name, X)
    add_solids(b, None, hexes, "hexahedron", E=70e9, nu=0.33, rho=2700.0)
    if fixed is not None:
        b.fix(fixed, [0, 1, 2])
    return b.build()


@pytest.fixture(scope="module")
def cyl():
    """Free-free aluminium tube (R 0.5 m, wall 0.1 m, L 1 m), two hex layers: 864 DOFs.

    Axisymmetric, so most flexible modes come in exactly double pairs; chunky enough that dense
    ``eigh`` is accurate to about 1e-13 (a thin shell's condition number would spoil the dense
    reference at the 1e-8 level).
    """
    n_circ, n_len = 16, 5
    r = np.linspace(0.45, 0.55, 3)
    th = np.arange(n_circ) * 2 * np.pi / n_circ
    rr, tt, zz = np.meshgrid(r, th, np.linspace(0.0, 1.0, n_len + 1), indexing="ij")
    X = np.column_stack([(rr * np.cos(tt)).ravel(), (rr * np.sin(tt)).ravel(), zz.ravel()])
    return solid(X, hexes_of_grid(rr.shape, periodic_j=True), "tube")


@pytest.fixture(scope="module")
def reference(cyl):
    """Dense generalized eigh: the independent result every sparse path must reproduce."""
    w, V = sla.eigh(cyl.K.toarray(), cyl.M.toarray(), subset_by_index=[0, COUNT + 5])
    return w, V


def clusters(w, rtol=1e-6):
    """Index groups of (numerically) repeated eigenvalues; the rigid ones form one group."""
    scale = max(abs(w[-1]), 1e-300)
    groups, start = [], 0
    for i in range(1, len(w) + 1):
        if i == len(w) or abs(w[i] - w[i - 1]) > rtol * max(abs(w[i]), 1e-6 * scale):
            groups.append(np.arange(start, i))
            start = i
    return groups


def subspace_mac(M, Phi_ref, Phi):
    """Generalised MAC of each computed mode with the reference eigenspace it belongs to.

    ``|| Phi_ref^T M phi ||^2 / (phi^T M phi)`` with ``Phi_ref`` M-orthonormal: 1 when ``phi`` lies
    in the reference eigenspace (the ordinary MAC for a simple eigenvalue).
    """
    P = Phi_ref.T @ (M @ Phi)
    return np.sum(P**2, axis=0) / np.einsum("ij,ij->j", Phi, M @ Phi)


def assert_matches_reference(md: Modes, M, reference, count=COUNT):
    w_ref, V_ref = reference
    assert md.n_rigid == 6
    f_ref = np.sqrt(np.clip(w_ref[:count], 0, None)) / (2 * np.pi)
    f = md.frequencies_hz
    assert np.allclose(f[6:], f_ref[6:count], rtol=1e-8, atol=0)
    # the reference clusters are taken over all computed reference modes, so that a pair split
    # by the cut at ``count`` is compared with its whole eigenspace
    for g in clusters(w_ref):
        g_in = g[g < count]
        if len(g_in):
            assert subspace_mac(M, V_ref[:, g], md.Phi[:, g_in]).min() > 0.9999


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["lanczos", "arpack"])
def test_sparse_modes_match_dense_eigh(cyl, reference, backend, method):
    """Frequencies to 1e-8 relative and MAC > 0.9999 (per eigenspace) against dense eigh."""
    md = modes(cyl.K, cyl.M, COUNT, method=method, backend=backend, expected_rigid=6)
    assert md.method == method and md.factor.backend == backend
    assert_matches_reference(md, cyl.M, reference)
    assert md.residuals[6:].max() < 1e-6


def test_dense_path_matches_and_is_chosen_for_tiny_models(cyl, reference):
    md = modes(cyl.K, cyl.M, COUNT, dense_below=10_000)
    assert md.method == "dense"
    assert_matches_reference(md, cyl.M, reference)


@pytest.mark.parametrize("backend", BACKENDS)
def test_modes_are_mass_orthonormal_and_stiffness_diagonal(cyl, backend):
    """Phi^T M Phi = I and Phi^T K Phi = diag(omega^2), rigid block included."""
    md = modes(cyl.K, cyl.M, COUNT, method="lanczos", backend=backend)
    P = md.Phi
    assert np.abs(P.T @ (cyl.M @ P) - np.eye(COUNT)).max() < 1e-10
    Kp = P.T @ (cyl.K @ P)
    scale = md.omega2.max()
    assert np.abs(Kp - np.diag(md.omega2)).max() < 1e-9 * scale


@pytest.mark.parametrize("backend", BACKENDS)
def test_rigid_block_spans_the_geometric_rigid_body_motions(cyl, backend):
    """Free-free: exactly 6 zero modes whose span holds the six rigid motions to round-off.

    With ``R`` the geometric rigid-body vectors, ``R - Phi_r Phi_r^T M R`` vanishes, and
    ``K Phi_r`` is at the round-off of ``||K|| ||phi||``.
    """
    md = modes(cyl.K, cyl.M, COUNT, method="lanczos", backend=backend, expected_rigid=6)
    assert md.n_rigid == 6
    assert np.all(md.omega2[:6] == 0.0) and np.all(md.frequencies_hz[:6] == 0.0)
    R = cyl.rigid_body_vectors(origin=cyl.nodes.mean(axis=0))
    Pr = md.Phi[:, :6]
    E = R - Pr @ (Pr.T @ (cyl.M @ R))
    assert np.linalg.norm(E, axis=0).max() < 1e-9 * np.linalg.norm(R, axis=0).min()
    assert md.residuals[:6].max() < 1e-13
    # the first flexible mode is far from the rigid cluster
    assert md.omega2[6] > 1e6 * abs(md.omega2[:6]).max() + 1.0


def test_wrong_expected_rigid_count_raises_with_the_counts(cyl):
    with pytest.raises(RigidBodyCountError, match=r"found 6 rigid-body modes, expected 5"):
        modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu", expected_rigid=5)


def test_supported_model_has_no_rigid_modes():
    """A clamped solid bar: no rigid-body modes; the count check passes with 0 expected."""
    X = np.stack(np.meshgrid(np.linspace(0, 1.0, 9), np.linspace(0, 0.1, 3),
                             np.linspace(0, 0.1, 3), indexing="ij"), axis=-1)
    c = solid(X.reshape(-1, 3), hexes_of_grid(X.shape[:3]), "bar",
              fixed=np.flatnonzero(X.reshape(-1, 3)[:, 0] == 0.0))
    md = modes(c.K, c.M, 10, method="lanczos", backend="superlu", expected_rigid=0)
    w = sla.eigh(c.K.toarray(), c.M.toarray(), eigvals_only=True, subset_by_index=[0, 9])
    assert md.n_rigid == 0
    assert np.allclose(md.omega2, w, rtol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["lanczos", "arpack"])
def test_two_runs_are_identical(cyl, backend, method):
    """A fixed start block: the same model gives bit-identical modes twice."""
    a = modes(cyl.K, cyl.M, COUNT, method=method, backend=backend)
    b = modes(cyl.K, cyl.M, COUNT, method=method, backend=backend)
    assert np.array_equal(a.omega2, b.omega2)
    assert np.array_equal(a.Phi, b.Phi)


def test_returned_factor_is_that_of_the_shifted_pencil_and_is_reused(cyl):
    """Modes.factor solves (K - sigma M) x = b; passing it back skips the factorisation."""
    md = modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu")
    A = (cyl.K - md.sigma * cyl.M).tocsr()
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    x = md.factor.solve(b)
    # backward error of a stable factorisation: ||A x - b|| <~ eps ||A|| ||x||
    assert np.linalg.norm(A @ x - b) < 1e-12 * abs(A).sum(axis=1).max() * np.linalg.norm(x)
    again = modes(cyl.K, cyl.M, COUNT, factor=md.factor)
    assert "factorisation" not in again.timings_s and again.sigma == md.sigma
    assert np.array_equal(again.omega2, md.omega2)


def test_shift_follows_a_frequency_of_interest(cyl, reference):
    """frequency=f puts the shift at -(2 pi f)^2 and the modes do not depend on it."""
    md = modes(cyl.K, cyl.M, COUNT, frequency=20.0, method="lanczos", backend="superlu")
    assert md.sigma == pytest.approx(-(2 * np.pi * 20.0) ** 2, rel=1e-15)
    assert_matches_reference(md, cyl.M, reference)


def test_default_shift_scales_with_the_pencil(cyl):
    """sigma = -1e-9 omega^2_max: scaling K by s scales sigma by s; cond(K - sigma M) ~ 1e9."""
    s0 = eigen.default_shift(cyl.K, cyl.M)
    assert s0 < 0
    assert eigen.default_shift(7.0 * cyl.K, cyl.M) == pytest.approx(7.0 * s0, rel=1e-12)
    w_max = sla.eigh(cyl.K.toarray(), cyl.M.toarray(), eigvals_only=True)[-1]
    assert 1e-10 * w_max < -s0 < 1e-8 * w_max


def test_a_poor_shift_still_gives_accurate_modes(cyl, reference):
    """ANCHORS: sigma = -1 (rad/s)^2 (here cond(K - sigma M) ~ 1e13) once cost residuals of 1e-4
    on a thin wall; rigid refinement and reorthogonalisation keep the modes exact."""
    md = modes(cyl.K, cyl.M, COUNT, sigma=-1.0, method="lanczos", backend="superlu")
    assert_matches_reference(md, cyl.M, reference)
    assert md.residuals[6:].max() < 1e-6


def test_unconverged_run_raises_with_the_numbers(cyl):
    """No restarts and a tiny basis: the result is not returned silently."""
    with pytest.raises(ModeAccuracyError, match=r"residuals above the tolerance.*worst mode") as e:
        modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu", max_basis=COUNT + 8,
              max_restarts=0)
    assert isinstance(e.value.modes, Modes) and e.value.modes.residuals.max() > 1e-6
    with pytest.warns(eigen.ModeAccuracyWarning):
        modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu", max_basis=COUNT + 8,
              max_restarts=0, on_residual="warn")


def test_lobpcg_with_rigid_near_null_space_on_a_chunky_solid():
    """LOBPCG + smoothed aggregation converges on a compact solid (not on thin shells, ANCHORS)."""
    X = np.stack(np.meshgrid(*[np.linspace(0, 1.0, 7)] * 3, indexing="ij"), axis=-1)
    c = solid(X.reshape(-1, 3), hexes_of_grid(X.shape[:3]), "cube")  # 1029 DOFs
    w_ref = sla.eigh(c.K.toarray(), c.M.toarray(), eigvals_only=True, subset_by_index=[0, 11])
    md = modes(c.K, c.M, 12, method="lobpcg", near_null=c.rigid_body_vectors(), maxiter=300,
               expected_rigid=6)
    assert md.method == "lobpcg" and md.factor is None and md.info["amg_levels"] > 1
    assert np.allclose(md.omega2[6:], w_ref[6:], rtol=1e-8)
    # honest about failure: a few iterations are not enough, and it says so
    with pytest.raises(ModeAccuracyError, match="lobpcg"):
        modes(c.K, c.M, 12, method="lobpcg", near_null=c.rigid_body_vectors(), maxiter=5)


def test_bad_arguments_are_rejected(cyl):
    with pytest.raises(ValueError, match="must be negative"):
        modes(cyl.K, cyl.M, 5, sigma=10.0)
    with pytest.raises(ValueError, match=r"count=0 modes"):
        modes(cyl.K, cyl.M, 0)
    with pytest.raises(ValueError, match="method='qr'"):
        modes(cyl.K, cyl.M, 5, method="qr")
    # (ARPACK hung on tol=NaN; Lanczos ran 0, -1 and NaN as 'never converged', fuzz round 8)
    for method in ("lanczos", "arpack"):
        for tol in (0.0, -1.0, float("nan"), float("inf"), 1.0):
            with pytest.raises(ValueError, match=r"tol=.*expected a number between 0 and 1"):
                modes(cyl.K, cyl.M, 5, method=method, tol=tol)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"residual_tol=.*expected a positive number"):
            modes(cyl.K, cyl.M, 5, residual_tol=bad)
        with pytest.raises(ValueError, match=r"rigid_residual_tol=.*expected a positive"):
            modes(cyl.K, cyl.M, 5, rigid_residual_tol=bad)


def test_verbose_reports_progress_on_stderr_only(cyl, capsys):
    modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu", verbose=True)
    out, err = capsys.readouterr()
    assert out == "" and "converged" in err
    modes(cyl.K, cyl.M, COUNT, method="lanczos", backend="superlu")
    assert capsys.readouterr() == ("", "")


def test_split_check_warns_of_a_near_mechanism_and_can_wait_for_the_final_solve():
    """Two stiff spring chains joined by a spring 1e-12 of theirs: the soft mode's energy
    ratio (about 1e-12 too) lies at the rigid-body limit, and :func:`eigen.modes` warns; with
    ``split_check=False`` it does not (a sweep checks only the modes it keeps, with
    :func:`eigen.check_split`)."""
    import warnings

    n, k, soft = 40, 1e6, 1e-6
    springs = np.full(n - 1, k)
    springs[n // 2 - 1] = soft  # between DOF n/2 - 1 and n/2
    main = np.r_[springs, 0.0] + np.r_[0.0, springs]
    K = sp.diags([main, -springs, -springs], [0, 1, -1], format="csr")
    M = sp.identity(n, format="csr")
    with pytest.warns(eigen.RigidBodyWarning, match="split is uncertain"):
        md = eigen.modes(K, M, 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = eigen.modes(K, M, 4, split_check=False)
    np.testing.assert_array_equal(quiet.energy_ratio, md.energy_ratio)
    with pytest.warns(eigen.RigidBodyWarning, match="split is uncertain"):
        eigen.check_split(quiet)


def test_modes_arguments_that_are_no_count_shift_or_matrix_are_errors_naming_them():
    """count=10.0 was a TypeError about slice indices deep inside, sigma=nan passed the sign
    check to fail in scipy, a list as M an AttributeError."""
    import scipy.sparse as _sp

    K = _sp.diags(np.arange(1.0, 31.0), format="csr")
    M = _sp.identity(30, format="csr")
    with pytest.raises(TypeError, match="count must be a whole number of modes, got 10.0"):
        modes(K, M, 10.0)
    with pytest.raises(ValueError, match="sigma=nan: the shift must be a finite negative"):
        modes(K, M, 4, sigma=float("nan"))
    with pytest.raises(TypeError, match="K and M must be scipy sparse matrices or 2-D numpy"):
        modes(K, [[1.0]], 4)
    assert len(modes(K, M, np.int64(4)).omega2) == 4


def test_a_negative_stiffness_is_an_error_not_a_zero_frequency():
    """An indefinite K (a spring of -5e9 on a DOF with mass) gave omega^2 = -4.6e9, listed as a
    0 Hz flexible mode with exit 0 where the factorisation check was skipped."""
    import scipy.sparse as sp

    from reduction.eigen import ScaleError, modes

    n = 12
    K = sp.diags([2.0] * n) - sp.diags([1.0] * (n - 1), 1) - sp.diags([1.0] * (n - 1), -1)
    K = (1e4 * K).tolil()
    K[5, 5] -= 5e9
    with pytest.raises(ScaleError, match=r"not positive semidefinite: flexible mode 1 has "
                                         r"omega\^2 = -"):
        modes(K.tocsr(), sp.identity(n, format="csr"), 4, on_residual="ignore")


def _split_cantilever(k: float | None):
    """A clamped aluminium cantilever of 12 beam elements, split at its middle into two
    coincident nodes joined by a 6-DOF spring of stiffness ``k`` (None: not split)."""
    from fe.elements.frame import add_beams
    from fe.elements.lumped import add_spring

    x = np.linspace(0.0, 1.0, 13)
    X = np.column_stack([x, np.zeros(13), np.zeros(13)])
    if k is not None:
        X = np.vstack([X, X[6]])  # node 13: the second half's end of the split
    b = fe.ComponentBuilder("split", X)
    conn = np.column_stack([np.arange(12), np.arange(1, 13)])
    if k is not None:
        conn[6, 0] = 13
        add_spring(b, 6, 13, [k] * 6)
    add_beams(b, conn, E=7e10, nu=0.3, rho=2700.0, A=1e-4, Iy=8.3e-10, Iz=3.3e-9, J=1.25e-9,
              orientation=[0, 1, 0])
    b.fix([0], range(6))
    return b.build()


@pytest.mark.parametrize("k", [1e14, 1e15])
def test_a_stiff_penalty_spring_leaves_the_modes_flexible_when_the_rigid_count_is_known(k):
    """A spring 1e6-1e7 times the beam's axial stiffness (a 'make it rigid' link)
    puts its ``|K|`` into every energy ratio's denominator while it strains nothing itself: the
    clamped beam's first bending modes fell below the 1e-12 rigid limit and came out as 0 Hz
    rigid-body modes (fuzz round 10). With the kinematics' count (none: it is clamped) they are
    flexible, at the unsplit beam's frequencies to their round-off ``eps / rho``; a motion that
    strains nothing at all stays rigid whatever the count said."""
    ref = modes(_split_cantilever(None).K, _split_cantilever(None).M, 6)
    comp = _split_cantilever(k)
    md = modes(comp.K, comp.M, 6, rigid_count=0, on_residual="ignore")
    assert md.n_rigid == 0
    rho = md.energy_ratio
    assert rho.min() < 1e-12  # (the case: below the plain split's limit)
    err = np.abs(md.frequencies_hz / ref.frequencies_hz - 1)
    assert np.all(err <= np.maximum(1e-6, 100 * np.finfo(float).eps / rho)), err
    # the count says what is known, not what must be: a free beam's six stay rigid, and a
    # count of 0 on it keeps them (their ratios are round-off)
    free = fe.ComponentBuilder("free", comp.nodes)
    from fe.elements.frame import add_beams

    add_beams(free, np.column_stack([np.arange(12), np.arange(1, 13)]), E=7e10, nu=0.3,
              rho=2700.0, A=1e-4, Iy=8.3e-10, Iz=3.3e-9, J=1.25e-9, orientation=[0, 1, 0])
    fb = free.build()
    assert modes(fb.K, fb.M, 8, rigid_count=0).n_rigid == 6


@pytest.mark.parametrize("chunk", [1, 5, 64, 1 << 17])
def test_abs_row_norm_is_the_largest_row_sum_of_abs_k_in_chunks_of_rows(chunk):
    """``|| |K| ||_inf`` taken a few rows at a time (a buffer in cache, not a copy of every
    value) is bit for bit the sum over the whole array's rows, empty rows included."""
    from reduction.eigen import abs_row_norm

    rng = np.random.default_rng(3)
    n = 400
    rows = np.repeat(np.arange(n), rng.integers(0, 9, n))
    cols = rng.integers(0, n, len(rows))
    K = sp.csr_matrix((rng.standard_normal(len(rows)), (rows, cols)), shape=(n, n))
    expect = float(np.max(np.abs(K).sum(axis=1)))
    starts = K.indptr[:-1][np.diff(K.indptr) > 0]
    exact = float(np.add.reduceat(np.abs(K.data), starts).max())
    assert abs_row_norm(K, chunk) == exact
    assert abs_row_norm(K, chunk) == pytest.approx(expect, rel=1e-14)
    assert abs_row_norm(sp.csr_matrix((n, n)), chunk) == 0.0
