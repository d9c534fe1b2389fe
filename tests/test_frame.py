"""3D frame elements against beam, rod and ring theory and the NAFEMS FV2 benchmark."""

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import brentq

import fe
from fe.elements.frame import (
    add_beams,
    frame_matrices,
    local_axes,
    planar_bending_mass,
    planar_bending_stiffness,
)
from fe.meshes import beam_arc, beam_line, merge

STEEL = {"E": 200e9, "nu": 0.3, "rho": 8000.0}


def _frame(x, v):
    """Local axes by the documented convention: z = x cross v normalised, y = z cross x."""
    x = np.asarray(x, float) / np.linalg.norm(x)
    z = np.cross(x, v)
    z /= np.linalg.norm(z)
    return x, np.cross(z, x), z


def _random_line(seed, L):
    """A beam axis and an orientation vector in a random direction, from a random start point."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return rng.standard_normal(3), L * Q[:, 0], Q[:, 1] + 0.3 * Q[:, 0]


def _beam(p0, p1, n, orientation=None, fix_root=False, **section):
    m = beam_line(p0, p1, n)
    b = fe.ComponentBuilder("beam", m.points, source="test_frame")
    add_beams(b, m.cells[0].data, orientation=orientation, **section)
    if fix_root:
        b.fix(m.point_sets["start"], range(6))
    return b.build(), b


def _eig(comp):
    """Dense eigenpairs (small models only): omega (>= 0), raw-slot mode shapes (N, 6, k)."""
    w, V = sla.eigh(comp.K.toarray(), comp.M.toarray())
    U = (comp.T @ V).reshape(len(comp.nodes), 6, -1)
    return np.sqrt(np.clip(w, 0.0, None)), U


def _plane_fraction(U, direction):
    """Share of each mode's translational amplitude along ``direction``: (k,)."""
    t = U[:, :3, :]
    along = np.sum(np.einsum("i,nik->nk", direction, t) ** 2, axis=0)
    return along / np.sum(t**2, axis=(0, 1))


def _roots(f, guesses):
    return np.array([brentq(f, g - 0.3, g + 0.3) for g in guesses])


FREE_BETA = _roots(lambda x: np.cos(x) * np.cosh(x) - 1.0, [4.73, 7.853, 10.996])
CANTILEVER_BETA = _roots(lambda x: np.cos(x) * np.cosh(x) + 1.0, [1.875, 4.694, 7.855])


def _slender_section(L):
    """A slender section (r / L = 1e-3 and 1.4e-3) with Iz = 2 Iy: two separate bending series."""
    A = 1e-4
    Iy = A * (1e-3 * L) ** 2
    return {"A": A, "Iy": Iy, "Iz": 2 * Iy, "J": 2 * Iy, **STEEL}


def _check_bending(omega, U, beta, sec, L, y, z, rtol):
    """Lowest len(beta)*2 modes: frequencies of both planes, each mode in its own plane."""
    E, rho, A = sec["E"], sec["rho"], sec["A"]
    w_y = beta**2 * np.sqrt(E * sec["Iy"] / (rho * A * L**4))  # x-z plane: along local z
    w_z = beta**2 * np.sqrt(E * sec["Iz"] / (rho * A * L**4))  # x-y plane: along local y
    expected = np.concatenate([w_y, w_z])
    along = np.concatenate([np.tile(z, (len(beta), 1)), np.tile(y, (len(beta), 1))])
    order = np.argsort(expected)
    k = len(expected)
    np.testing.assert_allclose(omega[:k], expected[order], rtol=rtol)
    for j, d in enumerate(along[order]):
        assert _plane_fraction(U[:, :, j:j + 1], d)[0] > 0.999


@pytest.mark.parametrize("seed", [1, 2])
def test_free_free_euler_bernoulli_beam_matches_beta_L_in_both_planes(seed):
    L = 2.0
    p0, d, v = _random_line(seed, L)
    sec = _slender_section(L)
    comp, _ = _beam(p0, p0 + d, 16, orientation=v, theory="euler-bernoulli", **sec)
    omega, U = _eig(comp)
    _, y, z = _frame(d, v)
    _check_bending(omega[6:], U[:, :, 6:], FREE_BETA, sec, L, y, z, rtol=5e-3)
    np.testing.assert_allclose(FREE_BETA, [4.7300, 7.8532, 10.9956], atol=5e-5)


def test_free_beam_has_six_rigid_body_modes_in_the_stiffness_null_space():
    p0, d, v = _random_line(3, 1.5)
    comp, _ = _beam(p0, p0 + d, 10, orientation=v, **_slender_section(1.5))
    R = comp.rigid_body_vectors(origin=p0)
    KR = comp.K @ R
    assert np.abs(KR).max() < 1e-12 * abs(comp.K).max() * np.abs(R).max()
    omega, _ = _eig(comp)
    assert omega[5] ** 2 < 1e-8 * omega[6] ** 2
    assert np.linalg.matrix_rank(R.T @ (comp.M @ R)) == 6


def test_cantilever_matches_beta_L_in_both_planes():
    L = 3.0
    p0, d, v = _random_line(4, L)
    sec = _slender_section(L)
    comp, _ = _beam(p0, p0 + d, 16, orientation=v, fix_root=True, theory="euler-bernoulli", **sec)
    omega, U = _eig(comp)
    _, y, z = _frame(d, v)
    _check_bending(omega, U, CANTILEVER_BETA, sec, L, y, z, rtol=5e-3)
    np.testing.assert_allclose(CANTILEVER_BETA, [1.8751, 4.6941, 7.8548], atol=5e-5)


def _rod_discrete(kind, n, c, L, k):
    """Exact frequencies of a free-free rod of n equal linear elements, modes 1..k.

    Consistent mass: omega^2 = (c/h)^2 6 (1 - cos t) / (2 + cos t); lumped: 2 (c/h)^2 (1 - cos t),
    t = j pi / n (nodal shapes cos(j pi x / L) satisfy every equation exactly).
    """
    t = np.arange(1, k + 1) * np.pi / n
    h = L / n
    if kind == "consistent":
        return c / h * np.sqrt(6 * (1 - np.cos(t)) / (2 + np.cos(t)))
    return c / h * np.sqrt(2 * (1 - np.cos(t)))


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_free_free_axial_and_torsional_frequencies_match_rod_theory(mass):
    L, n = 2.0, 20
    sec = {"A": 4e-4, "Iy": 2e-8, "Iz": 3e-8, "J": 4e-8, **STEEL}
    comp, b = _beam([0, 0, 0], [L, 0, 0], n, mass=mass, **sec)
    b.fix(np.arange(n + 1), [1, 2, 4, 5])  # bending slots: only axial (ux) and torsion (rx) left
    omega, U = _eig(b.build())
    E, rho = sec["E"], sec["rho"]
    G = E / (2 * (1 + sec["nu"]))
    c_axial = np.sqrt(E / rho)
    c_torsion = np.sqrt(G * sec["J"] / (rho * (sec["Iy"] + sec["Iz"])))
    assert omega[1] ** 2 < 1e-8 * omega[2] ** 2  # the free rod translates and spins
    axial = omega[2:][np.sum(U[:, 0, 2:] ** 2, 0) > np.sum(U[:, 3, 2:] ** 2, 0)][:3]
    torsion = omega[2:][np.sum(U[:, 0, 2:] ** 2, 0) < np.sum(U[:, 3, 2:] ** 2, 0)][:3]
    np.testing.assert_allclose(axial, _rod_discrete(mass, n, c_axial, L, 3), rtol=1e-9)
    np.testing.assert_allclose(torsion, _rod_discrete(mass, n, c_torsion, L, 3), rtol=1e-9)
    j = np.arange(1, 4)
    np.testing.assert_allclose(axial[:2], j[:2] * np.pi * c_axial / L, rtol=5e-3)
    np.testing.assert_allclose(torsion[:2], j[:2] * np.pi * c_torsion / L, rtol=5e-3)


@pytest.mark.parametrize("theory, mass", [("timoshenko", "consistent"),
                                          ("euler-bernoulli", "consistent"),
                                          ("timoshenko", "lumped")])
def test_mass_properties_of_a_rod_in_arbitrary_orientation_are_exact(theory, mass):
    L, n = 2.5, 7
    p0, d, v = _random_line(5, L)
    sec = {"A": 3e-3, "Iy": 2e-6, "Iz": 5e-6, "J": 4e-6, "E": 70e9, "nu": 0.33, "rho": 2700.0}
    comp, _ = _beam(p0, p0 + d, n, orientation=v, theory=theory, mass=mass, **sec)
    mp = comp.mass_properties()
    rho, A = sec["rho"], sec["A"]
    rod = rho * A * L**3 / 12 * (1.0 if mass == "consistent" else 1 + 2 / n**2)  # trapezoid rule
    x, y, z = _frame(d, v)
    Lam = np.array([x, y, z])
    J_local = np.diag([rho * (sec["Iy"] + sec["Iz"]) * L,
                       rod + rho * sec["Iy"] * L, rod + rho * sec["Iz"] * L])
    assert mp["mass"] == pytest.approx(rho * A * L, rel=1e-12)
    np.testing.assert_allclose(mp["center"], p0 + d / 2, rtol=0, atol=1e-12 * L)
    np.testing.assert_allclose(mp["inertia"], Lam.T @ J_local @ Lam, rtol=0,
                               atol=1e-10 * rod)


def test_one_element_gives_the_exact_timoshenko_tip_deflection():
    """Static tip loads on one element: delta = P L^3 / (3 EI) + P L / (G As), theta = P L^2 / (2 EI)."""
    L = 0.7
    p0, d, v = _random_line(6, L)
    x, y, z = _frame(d, v)
    sec = {"A": 1e-2, "Iy": 3e-5, "Iz": 1e-5, "J": 2e-5, "E": 1e9, "G": 4e8, "rho": 1.0}
    As = {"Ay": 6e-3, "Az": 9e-3}
    Ke, _ = frame_matrices(p0[None], (p0 + d)[None], orientation=v, **sec, **As)
    Ktip = Ke[0, 6:, 6:]  # root clamped
    P, T = 1e3, 50.0
    for load, EI, GAs, along, about in ((y, sec["Iz"], As["Ay"], y, z), (z, sec["Iy"], As["Az"], z, -y)):
        u = np.linalg.solve(Ktip, np.concatenate([P * load, np.zeros(3)]))
        E_I = sec["E"] * EI
        delta = P * L**3 / (3 * E_I) + P * L / (sec["G"] * GAs)
        np.testing.assert_allclose(u[:3], delta * along, rtol=1e-10, atol=1e-12 * delta)
        np.testing.assert_allclose(u[3:], P * L**2 / (2 * E_I) * about, rtol=1e-10,
                                   atol=1e-12 * delta / L)
    u = np.linalg.solve(Ktip, np.concatenate([P * x, T * x]))
    np.testing.assert_allclose(u[:3], P * L / (sec["E"] * sec["A"]) * x, rtol=1e-10)
    np.testing.assert_allclose(u[3:], T * L / (sec["G"] * sec["J"]) * x, rtol=1e-10)


def _kosmatka_shapes(xi, L, P):
    """Exact static shape functions of a Timoshenko beam (Friedman & Kosmatka 1993) on
    (v1, theta1, v2, theta2): displacement N_v, rotation N_theta and dN_v/dx, dN_theta/dx."""
    d = 1.0 + P
    Nv = np.array([2 * xi**3 - 3 * xi**2 - P * xi + 1 + P,
                   L * (xi**3 - (2 + P / 2) * xi**2 + (1 + P / 2) * xi),
                   -(2 * xi**3 - 3 * xi**2 - P * xi),
                   L * (xi**3 - (1 - P / 2) * xi**2 - P / 2 * xi)]) / d
    dNv = np.array([6 * xi**2 - 6 * xi - P, L * (3 * xi**2 - (4 + P) * xi + 1 + P / 2),
                    -(6 * xi**2 - 6 * xi - P), L * (3 * xi**2 - (2 - P) * xi - P / 2)]) / (d * L)
    Nt = np.array([6 * (xi**2 - xi) / L, 3 * xi**2 - (4 + P) * xi + 1 + P,
                   -6 * (xi**2 - xi) / L, 3 * xi**2 - (2 - P) * xi]) / d
    dNt = np.array([6 * (2 * xi - 1) / L, 6 * xi - 4 - P, -6 * (2 * xi - 1) / L,
                    6 * xi - 2 + P]) / (d * L)
    return Nv, dNv, Nt, dNt


def test_timoshenko_matrices_are_the_energies_of_the_exact_static_shapes():
    """K = int EI N_t'^T N_t' + G As (N_v' - N_t)^T (N_v' - N_t) dx, M = int rho A N_v^T N_v +
    rho I N_t^T N_t dx, by 5-point Gauss quadrature (exact for these polynomials)."""
    L, EI, GAs, rhoA, rhoI = np.array([0.3, 1.7]), 2.0, 5.0, 3.0, 0.4
    Phi = 12 * EI / (GAs * L**2)
    g, wg = np.polynomial.legendre.leggauss(5)
    xi, wg = (g + 1) / 2, wg / 2
    for e in range(2):
        Nv, dNv, Nt, dNt = _kosmatka_shapes(xi, L[e], Phi[e])
        assert np.allclose(dNv - Nt, (dNv - Nt)[:, :1])  # constant shear strain per element
        K = L[e] * np.einsum("q,iq,jq->ij", wg, dNt, dNt) * EI + L[e] * GAs * np.einsum(
            "q,iq,jq->ij", wg, dNv - Nt, dNv - Nt)
        M = L[e] * (rhoA * np.einsum("q,iq,jq->ij", wg, Nv, Nv)
                    + rhoI * np.einsum("q,iq,jq->ij", wg, Nt, Nt))
        np.testing.assert_allclose(planar_bending_stiffness(L, EI, Phi)[e], K, rtol=1e-12,
                                   atol=1e-12 * np.abs(K).max())
        np.testing.assert_allclose(planar_bending_mass(L, rhoA, rhoI, Phi)[e], M, rtol=1e-12,
                                   atol=1e-12 * np.abs(M).max())


def _timoshenko_ss(n_modes, L, E, G, rho, A, I, As):
    """Simply supported Timoshenko beam, w = sin(k x), psi = cos(k x), k = j pi / L: lower root of

    (G As k^2 - rho A w^2) (E I k^2 + G As - rho I w^2) - (G As k)^2 = 0.
    """
    k = np.arange(1, n_modes + 1) * np.pi / L
    a = rho * A * rho * I
    b = -(rho * A * (E * I * k**2 + G * As) + rho * I * G * As * k**2)
    c = G * As * k**2 * E * I * k**2
    return np.sqrt((-b - np.sqrt(b**2 - 4 * a * c)) / (2 * a))


def _rayleigh_ss(n_modes, L, E, rho, A, I):
    """Simply supported Euler-Bernoulli beam with rotary inertia: w^2 = E I k^4 / (rho (A + I k^2))."""
    k = np.arange(1, n_modes + 1) * np.pi / L
    return np.sqrt(E * I * k**4 / (rho * (A + I * k**2)))


def _ss_beam(L, n, sec, theory):
    """Along global x, local y = global y; pinned ends; axial and torsion held (uncoupled)."""
    comp, b = _beam([0, 0, 0], [L, 0, 0], n, orientation=[0, 1, 0], theory=theory, **sec)
    b.fix([0, n], [1, 2])
    b.fix(np.arange(n + 1), [0, 3])
    return _eig(b.build())


def _plane_modes(omega, U, slot, count):
    """The lowest ``count`` modes whose translation is along global ``slot`` (1: y, 2: z)."""
    sel = np.sum(U[:, slot] ** 2, 0) > 0.999 * np.sum(U[:, :3] ** 2, axis=(0, 1))
    return omega[sel][:count]


def test_thick_simply_supported_beam_matches_timoshenko_frequency_equation():
    """L / h = 5 and 10 (shear lowers the fundamentals by 4.7 % and 1.3 %), both planes, own shear areas.

    Refined, every element becomes shear-dominated (Phi ~ 1 / L_e^2), the interpolation tends to
    linear w and theta with constant shear strain, and the frequency error falls as h^2.
    """
    b_, h_, L = 0.1, 0.2, 1.0
    sec = {"A": b_ * h_, "Iy": h_ * b_**3 / 12, "Iz": b_ * h_**3 / 12, "J": 1e-5,
           "Ay": 0.80 * b_ * h_, "Az": 0.85 * b_ * h_, **STEEL}
    G = sec["E"] / (2 * (1 + sec["nu"]))
    ns = np.array([10, 20, 40])
    errors = []
    for n in ns:
        omega, U = _ss_beam(L, n, sec, "timoshenko")
        for slot, I, As in ((1, sec["Iz"], sec["Ay"]), (2, sec["Iy"], sec["Az"])):
            exact = _timoshenko_ss(3, L, sec["E"], G, sec["rho"], sec["A"], I, As)
            w = _plane_modes(omega, U, slot, 3)
            if n == ns[-1]:
                np.testing.assert_allclose(w, exact, rtol=2e-3)
                eb = _rayleigh_ss(1, L, sec["E"], sec["rho"], sec["A"], I)
                assert exact[0] < 0.99 * eb[0]  # the comparison would notice a missing shear term
            if slot == 1:
                errors.append(abs(w[0] - exact[0]) / exact[0])
    slope = np.polyfit(np.log(1.0 / ns), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.1)


def test_timoshenko_tends_to_euler_bernoulli_without_shear_locking():
    """Relative shear correction ~ (h / L)^2; four elements already lock-free at L / h = 1000."""
    gaps = []
    slender = np.array([10.0, 100.0, 1000.0])
    for s in slender:
        h = 1.0 / s
        sec = {"A": h * h, "Iy": h**4 / 12, "Iz": h**4 / 3, "J": 0.14 * h**4, **STEEL}
        G = sec["E"] / (2 * (1 + sec["nu"]))
        wt = _plane_modes(*_ss_beam(1.0, 4, sec, "timoshenko"), 2, 2)
        we = _plane_modes(*_ss_beam(1.0, 4, sec, "euler-bernoulli"), 2, 2)
        exact = _timoshenko_ss(2, 1.0, sec["E"], G, sec["rho"], sec["A"], sec["Iy"], 5 / 6 * h * h)
        np.testing.assert_allclose(wt[0], exact[0], rtol=1e-3)
        gaps.append((we[0] - wt[0]) / we[0])
    slope = np.polyfit(np.log(1 / slender), np.log(gaps), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.05)
    assert gaps[-1] < 1e-5


def test_euler_bernoulli_frequency_error_converges_at_fourth_order():
    sec = {"A": 1e-2, "Iy": 1e-6, "Iz": 4e-6, "J": 1e-6, **STEEL}
    ns = np.array([4, 8, 16, 32])
    errors = []
    for n in ns:
        w = _plane_modes(*_ss_beam(1.0, n, sec, "euler-bernoulli"), 2, 3)
        exact = _rayleigh_ss(3, 1.0, sec["E"], sec["rho"], sec["A"], sec["Iy"])
        errors.append(abs(w[2] - exact[2]) / exact[2])
    slope = np.polyfit(np.log(1.0 / ns), np.log(errors), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.2)


def test_free_ring_matches_in_plane_flexural_frequencies():
    R, n = 1.0, 64
    ring = merge(beam_arc([0, 0, 0], R, 0.0, 2 * np.pi, n))  # merge closes the ring
    assert len(ring.points) == n
    A = 1e-4
    Iy = A * (2e-3 * R) ** 2  # in-plane bending: local y = global z (default orientation)
    b = fe.ComponentBuilder("ring", ring.points, source="test_frame")
    add_beams(b, ring.cells[0].data, A=A, Iy=Iy, Iz=3 * Iy, J=2 * Iy, theory="euler-bernoulli",
              **STEEL)
    b.fix(np.arange(n), [2, 3, 4])  # out-of-plane motion held
    omega, _ = _eig(b.build())
    assert omega[2] ** 2 < 1e-8 * omega[3] ** 2  # in-plane rigid motions
    m = np.arange(2, 6)
    exact = np.sqrt(STEEL["E"] * Iy / (STEEL["rho"] * A * R**4)) * m * (m**2 - 1) / np.sqrt(m**2 + 1)
    np.testing.assert_allclose(omega[3:11], np.repeat(exact, 2), rtol=5e-3)


def _double_cross(theory):
    """NAFEMS FV2: 8 arms of 5 m at 45 deg, pinned ends, in-plane only, 4 elements an arm."""
    arms = [beam_line([0, 0, 0], 5.0 * np.array([np.cos(a), np.sin(a), 0.0]), 4)
            for a in np.arange(8) * np.pi / 4]
    mesh = merge(*arms)
    b = fe.ComponentBuilder("fv2", mesh.points, source="NAFEMS FV2")
    s = 0.125
    add_beams(b, np.vstack([c.data for c in mesh.cells]), A=s * s, Iy=s**4 / 12, Iz=s**4 / 12,
              J=0.141 * s**4, theory=theory, what="arms", **STEEL)
    b.fix(mesh.point_sets["end"], [0, 1])
    b.fix(np.arange(len(mesh.points)), [2, 3, 4])
    omega, _ = _eig(b.build())
    return omega[:16] / (2 * np.pi)


FV2_REFERENCE = np.array([11.336] + [17.709] * 7 + [45.345] + [57.390] * 7)


@pytest.mark.parametrize("theory", ["euler-bernoulli", "timoshenko"])
def test_nafems_fv2_pin_ended_double_cross(theory):
    np.testing.assert_allclose(_double_cross(theory), FV2_REFERENCE, rtol=1e-2)


@pytest.mark.parametrize("change, message", [
    ({"A": -1.0}, "A must be finite and > 0, got -1.0"),
    ({"Iy": np.nan}, "Iy must be finite and > 0, got nan"),
    ({"nu": 0.5}, "nu must satisfy -1 < nu < 0.5, got 0.5"),
    ({"orientation": [1.0, 0.0, 0.0]}, "parallel to element 0"),
    ({"conn": [[0, 1], [1, 1]]}, "element 1 has zero length"),
    ({"conn": [[0, 5]]}, "names node(s) [0, 5], valid 0..2"),
])
def test_bad_beam_input_names_file_item_parameter_and_value(change, message):
    b = fe.ComponentBuilder("boom", [[0, 0, 0], [1, 0, 0], [2, 0, 0]], source="boom.toml")
    args = {"conn": [[0, 1], [1, 2]], "A": 1e-3, "Iy": 1e-8, "Iz": 1e-8, "J": 2e-8, **STEEL}
    args.update(change)
    conn = args.pop("conn")
    with pytest.raises(fe.ModelError) as err:
        add_beams(b, conn, what="[[beam]] cells='booms'", **args)
    text = str(err.value)
    assert text.startswith("boom.toml: component 'boom': [[beam]] cells='booms': ")
    assert message in text


def test_local_axes_follow_the_cbar_convention():
    X1 = np.zeros((3, 3))
    X2 = np.array([[1.0, 0, 0], [0, 0, 2.0], [0, 1.0, 1.0]])
    Lam, L = local_axes(X1, X2)
    np.testing.assert_allclose(L, [1.0, 2.0, np.sqrt(2)])
    np.testing.assert_allclose(Lam[0], [[1, 0, 0], [0, 0, 1], [0, -1, 0]], atol=1e-15)
    np.testing.assert_allclose(Lam[1], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]], atol=1e-15)  # v = y
    np.testing.assert_allclose(np.einsum("eij,ekj->eik", Lam, Lam), np.broadcast_to(np.eye(3), (3, 3, 3)),
                               atol=1e-15)


def test_a_massless_beam_carries_a_tip_mass_at_the_spring_mass_frequency():
    """rho = 0 (a massless link, as the material table allows) was refused ('rho must be
    finite and > 0'); a cantilever of it with a tip mass m vibrates at sqrt(3 E I / L^3 / m)."""
    from fe.elements.lumped import add_mass
    from reduction.eigen import modes

    E, L, I, m = 2.1e11, 1.0, 3e-9, 2.0
    b = fe.ComponentBuilder("link", np.c_[np.linspace(0, L, 5), np.zeros(5), np.zeros(5)])
    add_beams(b, np.c_[np.arange(4), np.arange(1, 5)], E=E, rho=0.0, A=1e-4, Iy=I, Iz=I, J=2e-9,
              nu=0.3, orientation=[0, 0, 1], theory="euler-bernoulli")
    add_mass(b, 4, m, inertia=[1e-6, 1e-6, 1e-6, 0.0, 0.0, 0.0])
    b.fix([0], range(6))
    c = b.build()
    f = modes(c.K, c.M, 2).frequencies_hz
    np.testing.assert_allclose(f[0], np.sqrt(3 * E * I / L**3 / m) / (2 * np.pi), rtol=1e-5)
    with pytest.raises(fe.ModelError, match=r"rho must be finite and >= 0, got -1.0"):
        add_beams(b, np.c_[[0], [1]], E=E, rho=-1.0, A=1e-4, Iy=I, Iz=I, J=2e-9, nu=0.3)


@pytest.mark.parametrize("nu", [-0.3, 0.0])
def test_a_beams_nu_takes_an_isotropic_materials_range(nu):
    """Beams, shells, solids and materials take one range, ``-1 < nu < 0.5`` (auxetic and
    ``nu = 0`` materials included; beams had refused ``nu <= 0`` and shells ``nu < 0``): a beam
    with ``nu`` has the modes of the same beam given ``G = E / (2 (1 + nu))``."""
    from reduction.eigen import modes

    X = np.column_stack([np.linspace(0, 1, 9), np.zeros(9), np.zeros(9)])
    conn = np.column_stack([np.arange(8), np.arange(1, 9)])
    f = []
    for kw in ({"nu": nu}, {"G": 7e10 / (2 * (1 + nu))}):
        b = fe.ComponentBuilder("b", X)
        add_beams(b, conn, E=7e10, rho=2700.0, A=1e-4, Iy=1e-9, Iz=2e-9, J=1e-9,
                  orientation=[0, 0, 1], **kw)
        b.fix([0], range(6))
        c = b.build()
        f.append(modes(c.K, c.M, 6).frequencies_hz)
    np.testing.assert_array_equal(f[0], f[1])
