"""One Krylov space of the remainder for the statics and the zeros; warm-started eigensolves.

References: the inertia-relief flexibility by the support method (one sparse factorisation of
``K_ww``, no modes), the zeros each from their own Krylov basis, and the modes from block Lanczos
and from ARPACK on a random start.
"""

import numpy as np
import pytest
from models import spacecraft

from reduction import coupled, eigen, statics
from reduction.compare import typed_zeros
from reduction.remainder import RemainderBasis, error_estimate
from reduction.response import pair_zeros
from reduction.settings import settings_of
from reduction.sweep import Sweep
from reduction.system import assemble, rigid_modes
from reduction.warmstart import ComponentModeStart


def _same_frequencies(a, b, rel: float = 1e-10) -> bool:
    """The flexible ``omega^2`` of two solves agree to ``rel``, or to a mode's own round-off
    floor ``eps / rho`` where that is larger: ``rho`` is the energy ratio
    (:func:`reduction.eigen.energy_ratio`), and the first flexible mode of this craft, a wobble
    on its stiff joints, has ``eps / rho = 3.4e-9`` (two exact solves differed by 1.06e-10
    there when the BLAS changed)."""
    floor = np.finfo(float).eps / np.minimum(a.energy_ratio[8:], b.energy_ratio[8:])
    return bool(np.all(np.abs(a.omega2[8:] / b.omega2[8:] - 1) <= np.maximum(rel, floor)))


@pytest.fixture(scope="module")
def craft():
    return spacecraft(30)  # rotor 726 DOFs: its synthesis basis is modes + attachments


@pytest.fixture(scope="module")
def at37(craft):
    asm = assemble(craft, {"clock": 37.0})
    md = eigen.modes(asm.K, asm.M, 28, expected_rigid=8)
    return asm, md


def test_krylov_statics_equal_the_support_method(craft, at37):
    asm, md = at37
    G, Ht = asm.G.toarray(), asm.H.T.toarray()
    basis = RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, np.hstack([G, Ht]),
                           max_vectors=80)
    F_e, info = basis.elastic_response([0, 1], md.n_rigid)
    ref = statics.elastic_flexibility_apply(asm.K, asm.M, rigid_modes(craft, asm),
                                            np.hstack([G, Ht]))
    assert info["converged"] and info["blocks"] < 12
    assert np.abs(F_e - ref).max() <= 1e-9 * np.abs(ref).max()
    gain = asm.H @ F_e[:, :1]
    assert np.allclose(gain, asm.H @ ref[:, :1], rtol=1e-9, atol=0)


@pytest.mark.parametrize("tol", [1e-4, 1e-6, 1e-8])
def test_krylov_statics_stop_when_their_error_is_below_tol(craft, at37, tol):
    """The estimated error the statics stop on (the last change times ``rho / (1 - rho)``)
    against the true one, in the energy norm of the whole response: below ``tol``, and at most
    one block past the depth where the true error first fell below it (the change to the next
    depth tells, if the estimate has not told before). (Against the support method the error levels off at 1.8e-10 from
    four blocks on, the modes' own accuracy: ``tol`` above it.)"""
    asm, md = at37
    B = np.hstack([asm.G.toarray(), asm.H.T.toarray()])
    ref = statics.elastic_flexibility_apply(asm.K, asm.M, rigid_modes(craft, asm), B)
    whole = np.sqrt(np.einsum("ij,ij->j", B, ref))  # ||F_e F||_K, each column

    def error(F_e):
        d = F_e - ref
        return np.max(np.sqrt(np.abs(np.einsum("ij,ij->j", d, asm.K @ d))) / whole)

    basis = RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, B, max_vectors=80)
    F_e, info = basis.elastic_response([0, 1], md.n_rigid, tol=tol)
    assert info["converged"] and info["error"] <= tol
    assert error(F_e) <= tol
    errors = []  # the true error at every depth, from a basis grown one block at a time
    step = RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, B, max_vectors=80)
    for blocks in range(1, info["blocks"] + 1):
        errors.append(error(step.elastic_response([0, 1], md.n_rigid, tol=0.0,
                                                  min_blocks=blocks, max_blocks=blocks)[0]))
    first = next(q for q, e in enumerate(errors, 1) if e <= tol)
    assert info["blocks"] <= first + 1


def test_error_estimate_of_a_geometric_decrease():
    assert error_estimate([1e-2, 1e-4]) == np.inf  # two changes: one ratio, not enough
    assert error_estimate([1e-2, 1e-4, 1e-6]) == pytest.approx(1e-6 * 0.01 / 0.99)
    # the larger of the last two ratios; none extrapolated from a slow or a growing one
    assert error_estimate([1.0, 1e-1, 1e-3]) == pytest.approx(1e-3 * 0.1 / 0.9)
    assert error_estimate([1.0, 0.6, 0.3]) == np.inf
    assert error_estimate([1e-3, 1e-2, 1e-4]) == np.inf


def test_a_shallower_depth_is_the_leading_block_of_a_deeper_basis(at37):
    """The Krylov sequence is nested: the zeros projected on a basis four blocks deep are
    those of the leading ``sizes[-2]`` vectors of the same basis five blocks deep (what the
    zeros of a shared basis compare with, instead of a block more), to round-off."""
    from reduction.response import _band_zeros

    asm, md = at37
    B = np.hstack([asm.G.toarray(), asm.H.T.toarray()])
    bases = [RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, B, max_vectors=80)
             for _ in range(2)]
    for basis, depth in zip(bases, (4, 5), strict=True):
        for _ in range(depth):
            basis.step()
    band = [0.0, 10.0]
    shallow = _band_zeros(bases[0], (0, 1), band, True)[0]
    leading = _band_zeros(bases[1], (0, 1), band, True, bases[1].sizes[-2])[0]
    assert bases[1].sizes[-2] == bases[0].Kr.shape[0] and len(shallow) > 2
    assert np.allclose(np.sort(leading), np.sort(shallow), rtol=1e-12, atol=0)


def test_zeros_from_the_shared_basis_equal_those_from_their_own(at37):
    asm, md = at37
    G, Ht = asm.G.toarray(), asm.H.T.toarray()
    band = [0.0, 10.0]  # the 28 modes reach 13.6 Hz
    own = pair_zeros(asm.K, asm.M, G, asm.H, band, md)
    basis = RemainderBasis(asm.K, asm.M, md.factor, md.omega2, md.Phi, np.hstack([G, Ht]),
                           max_vectors=80)
    basis.elastic_response([0, 1], md.n_rigid)  # the statics first, as a sweep does
    shared = pair_zeros(asm.K, asm.M, G, asm.H, band, md, basis)
    for pair, z in own.items():
        s = shared[pair]
        assert s.method == z.method == "projection" and s.info["shared_blocks"] > 0
        assert np.allclose(s.omega2, z.omega2, rtol=1e-8, atol=1e-8 * (2 * np.pi * 10) ** 2)


def test_synthesis_start_is_close_and_the_warm_solve_equals_lanczos_and_arpack(craft):
    asm = assemble(craft, {"clock": 211.0})
    sigma = eigen.default_shift(asm.K, asm.M)
    parts = coupled.component_factors(craft, sigma)
    start = ComponentModeStart(craft, parts, coupled.joint_dofs(craft), cutoff_hz=300.0)
    assert start.info["rotor"]["modes"] > 0 and start.info["platform"]["modes"] == 6
    w, X = start.start(asm, 44)
    f = parts.at(asm)
    ref = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, method="lanczos")
    arp = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, method="arpack")
    # Rayleigh-Ritz: the synthesis frequencies lie above the system's (to the small pencil's
    # rounding, eps times the stiff attachment columns' energy), and close to them
    rel = w[8:28] / ref.omega2[8:] - 1
    assert np.all(rel > -1e-7) and rel.max() < 1e-6
    warm = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, start=X[:, 8:],
                       deflate=rigid_modes(craft, asm), tol=1e-9)
    # the deflated attachment levels make the start converged at the first block solve
    assert warm.method == "subspace" and warm.info["converged"]
    assert warm.info["block_solves"] == 1 < ref.info["block_solves"]
    for other in (ref, arp):
        assert _same_frequencies(warm, other)
    assert warm.residuals[8:].max() < 1e-7
    parts.free()


def test_the_synthesis_lifts_m_x_exactly_and_the_warm_solve_takes_it(craft):
    """``M X = P^T (M_c V_c q_c)``: the system's product to round-off at any angle, and the warm
    solve from it is as accurate as the one that forms ``M X`` itself."""
    asm = assemble(craft, {"clock": 73.0})
    sigma = eigen.default_shift(asm.K, asm.M)
    parts = coupled.component_factors(craft, sigma)
    start = ComponentModeStart(craft, parts, coupled.joint_dofs(craft), cutoff_hz=300.0)
    w, q = start.ritz(asm, 44)
    X, MX = start.lift(asm, q, mass=True)
    assert np.array_equal(X, start.lift(asm, q))
    ref = asm.M @ X
    assert np.abs(MX - ref).max() <= 1e-12 * np.abs(ref).max()
    f = parts.at(asm)
    R = rigid_modes(craft, asm)
    kw = dict(expected_rigid=8, factor=f, deflate=R, tol=1e-9)
    own = eigen.modes(asm.K, asm.M, 28, start=X[:, 8:], **kw)
    lifted = eigen.modes(asm.K, asm.M, 28, start=X[:, 8:], start_m=MX[:, 8:], **kw)
    ref = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, method="lanczos")
    assert lifted.method == "subspace" and lifted.info["block_solves"] == 1
    # both within the warm solve's accuracy of block Lanczos (the previous test's 1e-10)
    for warm in (own, lifted):
        assert _same_frequencies(warm, ref)
    assert lifted.residuals[8:].max() < 1e-7
    # the returned M X is a true product: M-orthonormal modes to round-off
    PMP = lifted.Phi.T @ (asm.M @ lifted.Phi)
    assert np.abs(PMP - np.eye(28)).max() < 1e-10
    parts.free()


def test_the_synthesis_is_shift_inverted_from_the_components_solves(craft):
    """``A^-1 M X`` from the components' ``A_c^-1 M_c V_c`` (solved once, with the basis) is
    the coupled solve of ``M X`` at any angle; the warm solve takes it for its first block and
    solves nothing, with the modes of block Lanczos; a wrong one is caught by the residuals."""
    asm = assemble(craft, {"clock": 73.0})
    sigma = eigen.default_shift(asm.K, asm.M)
    parts = coupled.component_factors(craft, sigma)
    start = ComponentModeStart(craft, parts, coupled.joint_dofs(craft), cutoff_hz=300.0)
    for clock in (73.0, 211.0):
        asm = assemble(craft, {"clock": clock})
        w, q = start.ritz(asm, 44)
        X, MX = start.lift(asm, q, mass=True)
        f = parts.at(asm)
        Y, ref = start.inverted(f, q, MX), f.solve(MX)
        assert np.abs(Y - ref).max() <= 1e-10 * np.abs(ref).max()
        kw = dict(expected_rigid=8, factor=f, deflate=rigid_modes(craft, asm), tol=1e-9,
                  start=X[:, 8:], start_m=MX[:, 8:])
        assert start.inverts(f)
        T = np.linalg.qr(np.random.default_rng(4).standard_normal((36, 36)))[0]
        assert np.abs(start.inverted(f, q[:, 8:], MX[:, 8:], T) - Y[:, 8:] @ T).max() <= \
            1e-12 * np.abs(Y).max()
        warm = eigen.modes(asm.K, asm.M, 28, **kw,
                           start_op=lambda T, f=f, q=q, MX=MX: start.inverted(
                               f, q[:, 8:], MX[:, 8:], T))
        lanczos = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, method="lanczos")
        assert warm.method == "subspace" and warm.info["start_solved"]
        assert warm.info["solves"] == 0 and warm.info["block_solves"] == 1
        assert _same_frequencies(warm, lanczos)
        assert warm.residuals[8:].max() < 1e-7
        # a first block that is not A^-1 M X fails the start's own residual test: the
        # iterations solve on and reach the same modes
        rng = np.random.default_rng(5)
        noisy = Y[:, 8:] * (1 + 1e-4 * rng.standard_normal(Y[:, 8:].shape))
        md = eigen.modes(asm.K, asm.M, 28, start_op=lambda T, Y=noisy: Y @ T, **kw)
        assert md.info["solves"] > 0 and md.info["block_solves"] > 1
        assert _same_frequencies(md, lanczos)
    # another sweep's factors: not this basis's components, no first block
    other = coupled.component_factors(craft, sigma)
    assert not start.inverts(other.at(asm)) and start.inverted(other.at(asm), q, MX) is None
    other.free()
    parts.free()


def test_the_first_krylov_block_from_the_components_solves_of_the_loads(craft, monkeypatch):
    """The statics' and zeros' first block ``A^-1 [G, H^T]`` from the sweep's one solve of
    the stacked loads (:meth:`Sweep.signal_solves`) is the coupled solve's at any angle: the
    same gains and zeros as a sweep that solves it, one block solve fewer."""
    s = settings_of(craft, {"eigensolver": "warm"})
    given, solved = Sweep(craft, s, 24), Sweep(craft, s, 24)
    monkeypatch.setattr(solved, "signal_solves", lambda: None)
    for clock in (37.0, 211.0):
        a, b = (sw.full_order({"clock": clock}) for sw in (given, solved))
        assert a.modes.info["statics_blocks"] == b.modes.info["statics_blocks"] >= 2
        assert np.allclose(a.gain, b.gain, rtol=1e-10, atol=0)
        for p, z in b.zeros.items():  # the zeros in the band, those at w = 0 left out
            za, zb = ([(x.kind, x.s) for x in typed_zeros(y, s.band_hz)]
                      for y in (a.zeros[p], z))
            assert za and [k for k, _ in za] == [k for k, _ in zb]
            assert np.allclose([v for _, v in za], [v for _, v in zb], rtol=1e-9)
    Bs, W = given.signal_solves()
    asm = assemble(craft, {"clock": 37.0})
    f = given.parts.at(asm)
    B = np.hstack([asm.G.toarray(), asm.H.T.toarray()])
    rows = [Bs[given.parts.blocks[c]][local] for c, local in f.joint_rows()]
    ref = f.solve(B)
    assert np.abs(f.solve_given(B, rows, W) - ref).max() <= 1e-10 * np.abs(ref).max()
    given.free()
    solved.free()


def test_sweep_with_each_eigensolver_gives_the_same_full_order(craft):
    results = {}
    for solver in ("warm", "lanczos", "arpack"):
        sweep = Sweep(craft, settings_of(craft, {"eigensolver": solver}), 2)
        results[solver] = sweep.full_order({"clock": 100.0})
        sweep.free()
    assert results["warm"].modes.method == "subspace"
    assert results["arpack"].modes.method == "arpack"
    for solver in ("lanczos", "arpack"):
        a, b = results["warm"], results[solver]
        assert np.allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-10, atol=1e-12)
        assert np.allclose(a.gain, b.gain, rtol=1e-8, atol=0)
        assert list(a.selected) == list(b.selected)


def test_auto_is_lanczos_for_small_models_and_warm_for_large_sweeps(craft, monkeypatch):
    import reduction.sweep as sweep_module

    s = settings_of(craft)
    assert s.eigensolver == "auto"
    cold = Sweep(craft, s, 24).full_order({"clock": 100.0})  # 1,302 DOFs: below WARM_DOFS
    assert cold.modes.method == "lanczos"
    monkeypatch.setattr(sweep_module, "WARM_DOFS", 1000)
    few = Sweep(craft, s, 2).full_order({"clock": 100.0})  # fewer than WARM_FROM configurations
    assert few.modes.method == "lanczos"
    warm = Sweep(craft, s, 24).full_order({"clock": 100.0})
    assert warm.modes.method == "subspace"
    assert np.allclose(warm.frequencies_hz, cold.frequencies_hz, rtol=1e-10, atol=1e-12)
    assert np.allclose(warm.gain, cold.gain, rtol=1e-8, atol=0)


def test_a_rough_start_iterates_and_a_bad_one_falls_back_to_lanczos(craft):
    asm = assemble(craft, {"clock": 211.0})
    sigma = eigen.default_shift(asm.K, asm.M)
    parts = coupled.component_factors(craft, sigma)
    start = ComponentModeStart(craft, parts, coupled.joint_dofs(craft), cutoff_hz=300.0)
    _, X = start.start(asm, 44)
    f = parts.at(asm)
    ref = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, method="lanczos")
    R = rigid_modes(craft, asm)
    rng = np.random.default_rng(3)
    rough = X[:, 8:] + 1e-3 * np.abs(X).max() * rng.standard_normal(X[:, 8:].shape)
    md = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, start=rough, deflate=R,
                     tol=1e-9)
    assert md.method == "subspace" and md.info["converged"] and md.info["block_solves"] > 1
    assert np.abs(md.frequencies_hz[8:] / ref.frequencies_hz[8:] - 1).max() < 1e-10
    bad = rng.standard_normal(rough.shape)  # no information: 2 steps cannot converge
    md = eigen.modes(asm.K, asm.M, 28, expected_rigid=8, factor=f, start=bad, deflate=R,
                     tol=1e-9, max_restarts=2)
    assert md.method == "lanczos" and not md.info["subspace"]["converged"]
    assert np.abs(md.frequencies_hz[8:] / ref.frequencies_hz[8:] - 1).max() < 1e-10
    parts.free()


def test_the_basis_stays_m_orthonormal_with_one_pass_against_the_modes(craft, at37):
    """With eigenvectors for ``Phi`` a Krylov block ``A^-1 M W_j`` has only round-off along
    them, and one pass suffices: only the first block (``A^-1 B``, far from orthogonal) takes a
    second one against ``Phi``. Whatever ``Phi`` (here also a random M-orthonormal block, not
    modes), ``V = [Phi, W]`` stays M-orthonormal to round-off."""
    asm, md = at37
    B = np.hstack([asm.G.toarray(), asm.H.T.toarray()])
    rng = np.random.default_rng(2)
    R = rng.standard_normal(md.Phi.shape)
    L = np.linalg.cholesky(R.T @ (asm.M @ R))
    rough = np.linalg.solve(L, R.T).T  # M-orthonormal, no eigenvectors
    for Phi, omega2, second in ((md.Phi, md.omega2, 1), (rough, md.omega2, 10)):
        basis = RemainderBasis(asm.K, asm.M, md.factor, omega2, Phi, B, max_vectors=80)
        for _ in range(10):
            basis.step()
        V = np.hstack([Phi, basis.W[:, :basis.m]])
        assert basis.blocks == 10 and basis.m == 20
        assert basis.modal_passes == second
        VMV = V.T @ (asm.M @ V)
        assert np.abs(VMV - np.eye(V.shape[1])).max() <= 1e-12
