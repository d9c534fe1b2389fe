"""Component factorisations reused across configurations (``reduction.coupled``).

The reference is the assembled system's own factorisation of ``P^T (K - sigma M) P`` at each
angle: the Schur-complement solve from the components' factors must give the same solution, the
same modes and the same full-order results, at angles the factors were never built for.
"""

import numpy as np
import pytest
from models import RZ, random_system, spacecraft

from reduction import coupled, eigen
from reduction import factor as fac
from reduction.compare import typed_zeros
from reduction.factor import factorize
from reduction.settings import settings_of
from reduction.sweep import Sweep
from reduction.system import assemble


@pytest.fixture(scope="module")
def craft():
    return spacecraft(30)  # 1,302 DOFs: above the dense eigensolver's threshold


def _sigma(system):
    asm = assemble(system, system.design_configurations()[0])
    return eigen.default_shift(asm.K, asm.M)


@pytest.mark.parametrize("make", [lambda: spacecraft(30), lambda: spacecraft(20, fixed_base=True),
                                  lambda: random_system(3, nel=6, slide=True)],
                         ids=["free", "stand", "slide"])
def test_solve_equals_the_assembled_factorisation_at_any_angle(make):
    system = make()
    sigma = _sigma(system)
    parts = coupled.ComponentFactors(system, sigma)
    rng = np.random.default_rng(0)
    for clock in (0.0, 37.5, 211.0, 300.0):
        asm = assemble(system, {"clock": clock})
        A = (asm.K - sigma * asm.M).tocsr()
        b = rng.standard_normal((asm.n, 3))
        x = parts.at(asm).solve(b)
        ref = factorize(A).solve(b)
        # K - sigma M has a condition number near 1e9 at the default shift: the two solutions
        # agree to ~kappa eps, and the sharp test is the backward error, which must be that of
        # the direct factorisation
        assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()
        scale = abs(A).sum(axis=1).max() * np.linalg.norm(x)
        assert np.linalg.norm(A @ x - b) <= 1e-13 * scale + 10 * np.linalg.norm(A @ ref - b)
        # one right-hand side and a block give the same columns
        assert np.allclose(parts.at(asm).solve(b[:, 1]), x[:, 1], rtol=0, atol=1e-12 * abs(x).max())
    parts.free()


@pytest.mark.parametrize("make", [lambda: spacecraft(30), lambda: spacecraft(20, fixed_base=True),
                                  lambda: random_system(3, nel=6, slide=True)],
                         ids=["free", "stand", "slide"])
def test_a_solve_from_the_components_own_solves_equals_the_coupled_one(make):
    """``b = P^T g``: ``A(alpha)^-1 b`` from ``A_c^-1 g_c`` and the joint columns alone is the
    coupled solve of ``b`` at every angle (``f~`` and ``g`` differ on the joints' DOFs only)."""
    system = make()
    parts = coupled.component_factors(system, _sigma(system))
    rng = np.random.default_rng(1)
    for clock in (0.0, 37.5, 211.0):
        asm = assemble(system, {"clock": clock})
        f = parts.at(asm)
        g = rng.standard_normal((system.p, 3))
        b = asm.P.T @ g
        W = [parts.factors[c].solve(g[s]) for c, s in enumerate(parts.blocks)]
        G = [g[parts.blocks[c]][local] for c, local in f.joint_rows()]
        x, ref = f.solve_given(b, G, W), f.solve(b)
        assert f.joint_rows() and np.abs(x - ref).max() <= 1e-10 * np.abs(ref).max()
        # a load that is not P^T g for the g given is not solved: the check is the caller's
        assert np.abs(f.solve_given(b + 1.0, G, W) - ref).max() > 1e-3 * np.abs(ref).max()
    parts.free()


def test_modes_from_component_factors_equal_the_assembled_ones(craft):
    sigma = _sigma(craft)
    parts = coupled.ComponentFactors(craft, sigma)
    asm = assemble(craft, {"clock": 151.0})  # not a design angle
    own = eigen.modes(asm.K, asm.M, 20, expected_rigid=8, sigma=sigma)
    md = eigen.modes(asm.K, asm.M, 20, expected_rigid=8, factor=parts.at(asm))
    assert md.n_rigid == own.n_rigid == 8
    f, g = md.omega2[8:], own.omega2[8:]
    assert np.abs(f - g).max() <= 1e-10 * g.max()
    assert md.residuals[8:].max() < 1e-8


def test_sweep_gives_the_same_full_order_results_as_a_factor_per_angle(craft):
    s = settings_of(craft)
    sweep = Sweep(craft, s, 3)
    for clock in (0.0, 100.0, 250.0):
        with_sweep = sweep.full_order({"clock": clock})
        alone = Sweep(craft, s, 1).full_order({"clock": clock})
        fa, fb = with_sweep.frequencies_hz, alone.frequencies_hz
        assert np.abs(fa - fb).max() <= 1e-9 * fb.max()
        assert np.abs(with_sweep.gain - alone.gain).max() <= 1e-8 * np.abs(alone.gain).max()
        assert list(with_sweep.selected) == list(alone.selected)
        for pair, z in alone.zeros.items():  # the zeros in the band, those at w = 0 left out
            za, zb = ([(x.kind, x.s) for x in typed_zeros(y, s.band_hz)]
                      for y in (with_sweep.zeros[pair], z))
            assert [k for k, _ in za] == [k for k, _ in zb]
            assert np.allclose([v for _, v in za], [v for _, v in zb], rtol=1e-8)
    assert sweep.parts is not None and sweep.factorisation_s > 0
    sweep.free()


def test_component_that_cannot_be_factorised_alone_falls_back_to_the_system_factor():
    # a platform without rotary inertia about x, rigidly mounted (scan joint released nothing):
    # the system is sound, but the platform's own K - sigma M = -sigma M is singular
    system = spacecraft(30, releases=((RZ,), ()))
    p = system.components["platform"]
    p.M = p.M.tolil()
    p.M[3, :] = 0.0
    p.M[:, 3] = 0.0
    p.M = p.M.tocsr()
    system.expected_rigid = lambda: 7  # the scan mechanism is locked
    assert coupled.component_factors(system, _sigma(system)) is None
    s = settings_of(system)
    sweep = Sweep(system, s, 2)
    sweep.full_order({"clock": 0.0})
    fo = sweep.full_order({"clock": 20.0})
    assert sweep.tried and sweep.parts is None
    asm = assemble(system, {"clock": 20.0})
    ref = eigen.modes(asm.K, asm.M, len(fo.frequencies_hz), expected_rigid=7)
    assert np.allclose(fo.frequencies_hz[7:], ref.frequencies_hz[7:], rtol=1e-9)
    # a group whose configurations each factorise on their own does not go in lockstep: each
    # is finished before the next is assembled, so no two factorisations are held at once
    sweep = Sweep(system, s, 3, group=3)
    done, seen = [], []
    head, tail = sweep._head, sweep._tail
    sweep._head = lambda c: (seen.append(len(done)), head(c))[1]
    sweep._tail = lambda *a, **k: (done.append(1), tail(*a, **k))[1]
    fulls = sweep.run([{"clock": c} for c in (0.0, 20.0, 40.0)])
    assert seen == [0, 1, 2] and all("lockstep" not in f.modes.info for f in fulls)
    assert np.array_equal(fulls[1].frequencies_hz, fo.frequencies_hz)


def test_full_order_computes_modes_past_one_and_a_half_times_the_band(craft):
    # a band whose top lies beyond the default count's last mode: the count doubles until the
    # modes reach 1.5 times the top, and every mode in the band is the true one
    s = settings_of(craft, {"responses": False})
    asm = assemble(craft, {"clock": 45.0})
    ref = eigen.modes(asm.K, asm.M, 120, expected_rigid=8)
    default = 8 + max(3 * s.count, 20)
    top = float(ref.frequencies_hz[default - 1])
    fo = Sweep(craft, settings_of(craft, {"responses": False, "band_hz": [0.0, top]}),
               1).full_order({"clock": 45.0})
    f = fo.frequencies_hz
    assert len(f) > default and f[-1] >= 1.5 * top
    inband = ref.frequencies_hz[ref.frequencies_hz <= top]
    assert np.allclose(f[:len(inband)], inband, rtol=1e-9, atol=1e-9)


@pytest.mark.skipif(not fac.HAVE_PARDISO, reason="MKL PARDISO not installed")
def test_components_solved_side_by_side_take_one_thread_each(craft, monkeypatch):
    """Concurrent component solves stream a factor each on one thread; a solve alone takes every
    core (reduction.factor.PardisoFactor), and the two give the same solution to round-off."""
    monkeypatch.delenv("EPA_SOLVE_THREADS", raising=False)
    monkeypatch.setattr(coupled, "_THREADED_FROM", 0)  # thread the small test components too
    parts = coupled.ComponentFactors(craft, _sigma(craft), backend="pardiso")
    try:
        if len(parts.factors) < 2 or fac.cpu_count() < 2:
            pytest.skip("needs two components and two cores")
        seen = parts.map(lambda c, b: parts.factors[c].solve_threads, None)
        assert seen == [1] * len(parts.factors)
        assert [f.solve_threads for f in parts.factors] == [fac.cpu_count()] * len(seen)
        B = np.random.default_rng(5).standard_normal((parts.p, 4))
        side_by_side = parts.solve(B)
        monkeypatch.setattr(coupled, "_THREADED_FROM", 10**9)  # one after the other, alone
        alone = parts.solve(B)
        assert np.abs(side_by_side - alone).max() <= 1e-12 * np.abs(alone).max()
    finally:
        parts.free()
