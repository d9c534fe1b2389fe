"""Nastran decks as components: every card against an independent model, every Nastran
convention by a test that fails if the convention changes, bad input named."""

import json
import re
import textwrap

import numpy as np
import pytest
from models import deck_mass

import fe
from fe.assemble import element_dofs
from fe.elements.frame import add_beams, frame_matrices
from fe.elements.lumped import add_spring
from fe.elements.shell import add_shells, laminate_matrices, plane_stress
from fe.elements.solid import add_solids
from fe.io import read_component
from fe.nastran import library_section
from reduction.cli import main
from reduction.eigen import modes

E, NU, RHO = 7.0e10, 0.3, 2700.0
G = E / (2 * (1 + NU))


def deck(tmp_path, bulk, case="SPC = 1\n", name="m.bdf", exec_case=True, files=None):
    """Write a deck (executive and case control unless ``exec_case`` is False)."""
    head = f"SOL 103\nCEND\n{case}BEGIN BULK\n" if exec_case else ""
    p = tmp_path / name
    p.write_text(head + textwrap.dedent(bulk).strip() + "\nENDDATA\n")
    for fname, text in (files or {}).items():
        (tmp_path / fname).write_text(textwrap.dedent(text).strip() + "\n")
    return p


def freqs(comp, count):
    return modes(comp.K, comp.M, count).frequencies_hz


def freqs_km(K, M, count):
    return modes(K, M, count).frequencies_hz


def cantilever(n=10, L=1.0, prop="PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9", card="CBAR",
               extra="", x_fields="0.,0.,1."):
    lines = [f"MAT1,1,{E},,{NU},{RHO}", prop, "SPC1,1,123456,1", extra]
    lines += [f"GRID,{i + 1},,{L * i / n},0.,0." for i in range(n + 1)]
    lines += [f"{card},{i + 1},1,{i + 1},{i + 2},{x_fields}" for i in range(n)]
    return "\n".join(ln for ln in lines if ln)


def hand_bar(n, L, A, Iy, Iz, J, mass, Ay=None, Az=None, theory="euler-bernoulli",
             torsion_lump=False):
    """The same cantilever through the builder: frame elements with ``v`` = basic z."""
    X = np.column_stack([np.linspace(0, L, n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    b = fe.ComponentBuilder("hand", X)
    conn = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    if mass == "consistent":
        add_beams(b, conn, E=E, rho=RHO, G=G, A=A, Iy=Iy, Iz=Iz, J=J, orientation=[0, 0, 1],
                  theory=theory, Ay=Ay, Az=Az)
    elif mass in ("translational", "coupled"):
        # the cubic consistent mass of a section without rotary inertia (Nastran's coupled
        # CBAR); "coupled" adds the consistent polar term rho (Iy + Iz) (a coupled CBEAM)
        Ke, _ = frame_matrices(X[conn[:, 0]], X[conn[:, 1]], E=E, G=G, rho=RHO, A=A, Iy=Iy,
                               Iz=Iz, J=J, orientation=[0, 0, 1], theory=theory, Ay=Ay, Az=Az)
        _, Me = frame_matrices(X[conn[:, 0]], X[conn[:, 1]], E=E, G=G, rho=RHO, A=A, Iy=1e-300,
                               Iz=1e-300, J=1e-300, orientation=[0, 0, 1],
                               theory="euler-bernoulli")
        if mass == "coupled":  # (the bar runs along basic x: its axis is DOF 3 of each end)
            polar = RHO * (Iy + Iz) * (L / n) / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
            Me[:, np.array([3, 9])[:, None], np.array([3, 9])] += polar
        b.add_elements(element_dofs(conn), Ke, Me)
    else:  # Nastran's lumping built by hand: rho A L / 2 on the translations of each end
        Ke, _ = frame_matrices(X[conn[:, 0]], X[conn[:, 1]], E=E, G=G, rho=RHO, A=A, Iy=Iy,
                               Iz=Iz, J=J, orientation=[0, 0, 1], theory=theory, Ay=Ay, Az=Az)
        b.add_elements(element_dofs(conn), Ke, None)
        h = L / n
        lump = np.zeros((n + 1, 6))
        lump[:, :3] = RHO * A * h * np.r_[0.5, np.ones(n - 1), 0.5][:, None]
        if torsion_lump:
            lump[:, 3] = RHO * (Iy + Iz) * h * np.r_[0.5, np.ones(n - 1), 0.5]
        b.add_elements(element_dofs(np.arange(n + 1)[:, None]), None,
                       lump[:, :, None] * np.eye(6))
    b.fix([0], range(6))
    return b.build()


# -- bars and beams -------------------------------------------------------------------------------
def test_cbar_deck_matches_hand_built_lumped_euler_bernoulli_model(tmp_path):
    comp = read_component(deck(tmp_path, cantilever()))
    # v = [0, 0, 1]: local y = basic z, local z = -basic y; I1 = Izz_local = 2e-9, I2 = 3e-9
    ref = hand_bar(10, 1.0, 1e-4, Iy=3e-9, Iz=2e-9, J=4e-9, mass="lumped")
    assert comp.notes["nastran"]["mass"] == "lumped"
    np.testing.assert_allclose(freqs(comp, 8), freqs(ref, 8), rtol=1e-9)


def test_coupmass_gives_the_consistent_mass_and_mass_key_overrides_it(tmp_path):
    """PARAM,COUPMASS,1: a CBAR's consistent mass without rotary inertia, as MSC's CBAR coupled
    mass (test_cbar_coupled_mass_is_msc_s_on_its_pt145_stick_model); a CBEAM's the same with
    its polar term (test_coupled_cbeam_mass_is_nx_s_on_a_shear_flexible_cantilever)."""
    p = deck(tmp_path, cantilever(extra="PARAM,COUPMASS,1"))
    ref = hand_bar(10, 1.0, 1e-4, Iy=3e-9, Iz=2e-9, J=4e-9, mass="translational")
    # (the root's rotations and the torsion carry no mass: count the modes below the massless)
    np.testing.assert_allclose(freqs(read_component(p), 8), freqs(ref, 8), rtol=1e-9)
    beam = deck(tmp_path, cantilever(prop="PBEAM,1,1,1.e-4,2.e-9,3.e-9,,4.e-9\n,,,,,,,,\n,0.,0.",
                                     card="CBEAM", extra="PARAM,COUPMASS,1"), name="beam.bdf")
    ref = hand_bar(10, 1.0, 1e-4, Iy=3e-9, Iz=2e-9, J=4e-9, mass="coupled")
    np.testing.assert_allclose(freqs(read_component(beam), 8), freqs(ref, 8), rtol=1e-9)
    toml = tmp_path / "c.toml"
    toml.write_text('nastran = "m.bdf"\nmass = "lumped"\n')
    lumped = hand_bar(10, 1.0, 1e-4, Iy=3e-9, Iz=2e-9, J=4e-9, mass="lumped")
    np.testing.assert_allclose(freqs(read_component(toml), 8), freqs(lumped, 8), rtol=1e-9)


# NX 12's f06 of a ten-CBEAM cantilever with PARAM,COUPMASS,1 (CoFE's verification decks):
# PBEAM K1 = K2 = 1 (shear-flexible), only bending in the x-y plane free (GRDSET PS 1345)
NX_COUPLED_CBEAM_HZ = [349.2018, 2113.786, 5631.811, 10373.48, 16050.24, 22424.80, 29276.72,
                       36251.47, 42621.21, 47126.61]


def test_coupled_cbeam_mass_is_nx_s_on_a_shear_flexible_cantilever(tmp_path):
    """Nastran's coupled CBEAM mass is the cubic (Euler-Bernoulli) consistent mass without the
    section's rotary inertia, whatever the shear flexibility of the stiffness: NX's ten modes to
    its f06's 7 digits (with the Timoshenko shapes and rotary inertia they were 0.2-7% off). The
    lumped deck's modes are NX's too, so the stiffness is the same in both."""
    lines = ["PARAM,COUPMASS,1", "SPC,1,1,123456,0.", "PBEAM,1,1,0.1,0.01,0.01,0.0,0.001,0.",
             "MAT1,1,2.9E+7,1.1E+7,0.32,7.357E-4", "GRDSET,,,,,,,1345"]
    lines += [f"GRID,{i + 1},0,{float(i)},0.,0.,0" for i in range(11)]
    lines += [f"CBEAM,{i + 1},1,{i + 1},{i + 2},0.,1.,0." for i in range(10)]
    comp = read_component(deck(tmp_path, "\n".join(lines)))
    assert comp.notes["nastran"]["mass"] == "consistent"
    np.testing.assert_allclose(freqs(comp, 10), NX_COUPLED_CBEAM_HZ, rtol=2e-6)


# MSC 2019's f06 of the ten-bar truss (CoFE's verification decks): CROD + CMASS1, COUPMASS
TEN_BAR = textwrap.dedent("""\
    PARAM,AUTOSPC,NO
    PARAM,COUPMASS,1
    GRID,5,,0.0,0.0,0.0
    GRID,3,,360.0,0.0,0.0
    GRID,1,,720.0,0.0,0.0
    GRID,6,,0.0,0.0,-360.0
    GRID,4,,360.0,0.0,-360.0
    GRID,2,,720.0,0.0,-360.0
    CROD,1,101,5,3
    CROD,2,101,3,1
    CROD,3,101,6,4
    CROD,4,101,4,2
    CROD,5,101,3,4
    CROD,6,101,1,2
    CROD,7,101,5,4
    CROD,8,101,6,3
    CROD,9,101,3,2
    CROD,10,101,4,1
    PROD,101,501,9.5318,25000.,0.0
    PMASS,110,2.588
    MAT1,501,1.E7,,.33,2.59E-4
    SPC1,1,123456,5,6
    SPC1,1,2456,1,2,3,4
""")
MSC_TEN_BAR_HZ = [8.949501, 26.95656, 27.25022, 49.93071, 56.88473, 62.99655, 65.08352,
                  77.12846]


def test_coupled_rod_mass_is_msc_s_on_the_ten_bar_truss(tmp_path):
    """MSC's coupled CROD mass: along the axis the mean of the consistent and the lumped,
    ``m/12 [[5, 1], [1, 5]]``, across it the lumped ``m/2`` a end. The ten-bar truss' eight
    modes match the f06's 7 digits (1.3-9.3% high with the consistent mass on every translation,
    0.06-4.8% with it along the axis only), and its GPWG inertia about the centre of mass too
    (16.7-21.9% low before). One CONROD fixed at an end: ``omega^2 = 12 EA / (5 m L)``."""
    masses = [f"CMASS1,{10 + 3 * (g - 1) + c},110,{g},{c}" for g in (1, 2, 3, 4)
              for c in (1, 2, 3)]
    comp = read_component(deck(tmp_path, TEN_BAR + "\n".join(masses)))
    np.testing.assert_allclose(freqs(comp, 8), MSC_TEN_BAR_HZ, rtol=1.5e-6)
    mp = comp.mass_properties()
    assert mp["mass"] == pytest.approx(20.71197, rel=1e-6)
    np.testing.assert_allclose(np.diag(mp["inertia"]), [6.710679e5, 1.783055e6, 1.111987e6],
                               rtol=1e-6)
    rod = deck(tmp_path, "PARAM,COUPMASS,1\nMAT1,1,1.e7,,0.3,0.5\nCONROD,1,1,2,1,2.,1.\n"
                         "GRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nSPC1,1,123456,1\nSPC1,1,23456,2",
               name="rod.bdf")
    w = modes(read_component(rod).K, read_component(rod).M, 1).omega2
    assert w[0] == pytest.approx(12 * 1e7 * 2.0 / (5 * 0.5 * 2.0 * 1.0), rel=1e-12)


def msc_cylinder_bulk(nc=16, nz=20):
    """The free-free CQUAD4 cylinder of Dakota's MSC 70.7 example (``examples/script_interfaces/
    Nastran/cylinder/modal.bdf``): R = 1, L = 10, t = 0.2, 16 x 20 quads, an RBE2 ring at
    each end to a centre grid, 1000 on the lower one (CONM2), COUPMASS, WTMASS .00259."""
    lines = ["PARAM,COUPMASS,1", "PARAM,WTMASS,.00259", "PSHELL,101,101,.2,101,,101",
             "MAT1,101,1.+7,,.35,.1", "CONM2,501,900001,,1000.,0.,0.,0.",
             "GRID,900001,,0.,0.,-.5", "GRID,900002,,0.,0.,10."]
    gid = lambda k, i: 1 + k * nc + (i % nc)  # noqa: E731
    for k in range(nz + 1):
        for i in range(nc):
            th = 2 * np.pi * i / nc
            lines.append(f"GRID,{gid(k, i)},,{np.cos(th)!r},{np.sin(th)!r},{10.0 * k / nz!r}")
    lines += [f"CQUAD4,{1 + k * nc + i},101,{gid(k, i)},{gid(k, i + 1)},{gid(k + 1, i + 1)},"
              f"{gid(k + 1, i)}" for k in range(nz) for i in range(nc)]
    for eid, centre, k in ((503, 900001, 0), (502, 900002, nz)):
        ring = [str(gid(k, i)) for i in range(nc)]
        card = [f"RBE2,{eid},{centre},123456," + ",".join(ring[:5])]
        card += ["," + ",".join(ring[j:j + 8]) for j in range(5, nc, 8)]
        lines += card
    return "\n".join(lines)


# MSC 70.7's f06 of that deck: GPWG I(S) zz (weight units) and modes 7-20 (Hz)
MSC_CYLINDER_IZZ = 1.216898
MSC_CYLINDER_HZ = [2687.641, 2687.641, 4926.661, 5564.107, 5564.109, 5977.247, 6716.664,
                   6716.664, 7054.778, 7054.779, 8881.048, 8881.052, 11792.98, 11792.99]


def test_coupled_shell_mass_has_no_rotary_inertia_as_msc_s_on_a_cylinder(tmp_path):
    """Nastran's shell mass, coupled too, is translational: MSC's GPWG I(S) zz of a faceted
    cylinder is its facets' translational inertia to the f06's 7 digits, and its torsion mode
    (12) is within 3.5e-5 of epa's (1.7e-3 low, and Izz 0.34% high, with ``rho t^3 / 12`` on the
    rotations: Nastran reference round 11). With MacNeal's QUAD4 plate every flexible mode is
    within 7e-4 of MSC's, the lobed modes 10/11, 13/14, 17/18 included (MITC4: 2.0-2.6% high on
    this coarse faceted mesh of thick facets, t = 0.5 of their width)."""
    comp = read_component(deck(tmp_path, msc_cylinder_bulk(), case=""))
    izz = comp.mass_properties()["inertia"][2, 2] / 0.00259
    assert izz == pytest.approx(MSC_CYLINDER_IZZ, rel=2e-6)
    f = freqs(comp, 20)
    assert np.all(f[:6] < 1e-2 * f[6])
    assert f[11] == pytest.approx(MSC_CYLINDER_HZ[5], rel=1e-4)  # torsion
    np.testing.assert_allclose(f[6:], MSC_CYLINDER_HZ, rtol=1e-3)
    # a rotation that only shells touch carries no mass
    flat = comp.dofs.ravel()
    rot = flat[np.tile(np.arange(6), len(comp.dofs)) >= 3]
    assert np.count_nonzero(comp.M.diagonal()[rot[rot >= 0]]) <= 12  # the two ring centres'


# MSC's cropped wing (the deck echoed in the f06 of ZAERO's flutter case 2, stored in pyNastran:
# pyNastran/bdf/cards/aero/examples/flutter/case2/crop.f06): nine thin trapezoidal CQUAD4s
# (PSHELL MID3 blank), a root CBAR to ground, COUPMASS, WTMASS, ASET1 (T3 of the plate's GRIDs,
# 10404's in its CD 111), and the f06's five modes (Hz)
MSC_CROP = """\
PARAM,COUPMASS,1
PARAM,WTMASS,.00259
ASET1,2,10404
ASET1,3,10101,THRU,10104
ASET1,3,10201,THRU,10204
ASET1,3,10301,THRU,10304
ASET1,3,10401,THRU,10403
CBAR,1010,1010,10102,20000,10101
CORD2R,111,,0.,0.,0.,0.,3.28,0.
,1.,0.,0.
CQUAD4,1001,1000,10101,10102,10202,10201
CQUAD4,1002,1000,10102,10103,10203,10202
CQUAD4,1003,1000,10103,10104,10204,10203
CQUAD4,1004,1000,10201,10202,10302,10301
CQUAD4,1005,1000,10202,10203,10303,10302
CQUAD4,1006,1000,10203,10204,10304,10303
CQUAD4,1007,1000,10301,10302,10402,10401
CQUAD4,1008,1000,10302,10303,10403,10402
CQUAD4,1009,1000,10303,10304,10404,10403
GRID,10101,,30.,0.,0.
GRID,10102,,30.,33.333,0.
GRID,10103,,30.,66.667,0.
GRID,10104,,30.,100.,0.
GRID,10201,,53.333,16.667,0.
GRID,10202,,53.333,44.444,0.
GRID,10203,,53.333,72.222,0.
GRID,10204,,53.333,100.,0.
GRID,10301,,76.667,33.333,0.
GRID,10302,,76.667,55.555,0.
GRID,10303,,76.667,77.778,0.
GRID,10304,,76.667,100.,0.
GRID,10401,,100.,50.,0.
GRID,10402,,100.,66.667,0.
GRID,10403,,100.,83.333,0.
GRID,10404,,100.,100.,0.,111
GRID,20000,,0.,33.333,0.
MAT1,1100,1.e7,,.3,.1
PBAR,1010,1100,100.,1000.,1000.,500.
PSHELL,1000,1100,1.5,1100
SPC1,10,15,10404
SPC1,10,16,10101,THRU,10104
SPC1,10,16,10201,THRU,10204
SPC1,10,16,10301,THRU,10304
SPC1,10,16,10401,THRU,10403
SPC1,10,123456,20000"""
MSC_CROP_HZ = [4.612711, 11.69717, 33.06583, 43.12386, 71.32120]


def test_cquad4_bends_as_mscs_quad4_on_the_cropped_wing(tmp_path):
    """Nine coarse trapezoidal CQUAD4s in bending (t/L = 0.05, MID3 blank): MacNeal's QUAD4
    plate gives MSC's five modes within 1.3e-3 (MITC4: 4.1-6.5% high; the QUAD4 with its shear
    sampled as the Cartesian strain at the points instead of from the sides: up to 18% high;
    with incompatible-mode (QM6) bending instead of the selective integration: up to 10%
    off)."""
    comp = read_component(deck(tmp_path, MSC_CROP, case="SPC = 10\n"))
    assert comp.n == 16  # the a-set
    np.testing.assert_allclose(freqs(comp, 5), MSC_CROP_HZ, rtol=1.3e-3)


@pytest.mark.parametrize("mid3", ["", "1"])
def test_one_cquad4_cantilever_strip_is_exact_for_a_tip_load(tmp_path, mid3):
    """MacNeal's residual bending flexibility is the bending energy a bilinear element lacks
    under a moment varying along it: one CQUAD4 strip (1 x 0.1, nu = 0) clamped at one end
    deflects under a tip load exactly as the beam, ``P L^3 / 3 E I`` (and ``+ P L / (5/6 G A)``
    with MID3's shear flexibility), where a plain bilinear element (MITC4) gives 3/4 of it."""
    L, b, t = 1.0, 0.1, 0.01
    bulk = "\n".join([f"MAT1,1,{E},,0.,{RHO}", f"PSHELL,1,1,{t},1,,{mid3}",
                      "GRID,1,,0.,0.,0.", f"GRID,2,,{L},0.,0.", f"GRID,3,,{L},{b},0.",
                      f"GRID,4,,0.,{b},0.", "CQUAD4,1,1,1,2,3,4", "SPC1,1,123456,1,4"])
    comp = read_component(deck(tmp_path, bulk))
    F = np.zeros(6 * len(comp.nodes))
    F[6 * comp.node_of_id(2) + 2] = F[6 * comp.node_of_id(3) + 2] = 0.5
    u = (comp.T @ np.linalg.solve(comp.K.toarray(), comp.T.T @ F)).reshape(-1, 6)
    beam = L**3 / (3 * E * b * t**3 / 12) + (L / (5 / 6 * E / 2 * b * t) if mid3 else 0.0)
    assert u[comp.node_of_id(2), 2] == pytest.approx(beam, rel=1e-9)
    assert u[comp.node_of_id(3), 2] == pytest.approx(beam, rel=1e-9)


@pytest.mark.parametrize("pshell", ["PSHELL,1,1,.01,1,,1", "PSHELL,1,1,.01,1"])
def test_cquad4_patch_is_exact_for_constant_strain_and_curvature_in_a_tilted_plane(
        tmp_path, pshell):
    """MacNeal and Harder's patch of five distorted CQUAD4s (0.24 x 0.12) in a tilted plane, its
    boundary GRIDs moved as a linear membrane field (theta_z its rotation) plus constant
    curvatures (w quadratic, Kirchhoff rotations): the four interior GRIDs follow exactly (the
    sides' tangential shear of a Kirchhoff field is zero, a bilinear rotation field takes
    constant curvature); and a free element, tapered and warped, has exactly six rigid-body
    modes."""
    P = np.array([[0, 0], [0.24, 0], [0.24, 0.12], [0, 0.12],
                  [0.04, 0.02], [0.18, 0.03], [0.16, 0.08], [0.08, 0.08]])
    quads = [(1, 2, 6, 5), (2, 3, 7, 6), (3, 4, 8, 7), (4, 1, 5, 8), (5, 6, 7, 8)]
    Q = np.linalg.qr(np.random.default_rng(5).standard_normal((3, 3)))[0]
    X = np.column_stack([P, np.zeros(len(P))]) @ Q.T
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", pshell]
    bulk += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(X)]
    bulk += [f"CQUAD4,{e + 1},1,{a},{b},{c},{d}" for e, (a, b, c, d) in enumerate(quads)]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    x, y = P[:, 0], P[:, 1]
    a = np.array([1.0, 0.5, 0.3, -1.0]) * 1e-3  # u = a0 x + a1 y, v = a2 x + a3 y
    k = np.array([2.0, -1.0, 0.7]) * 1e-3  # w = (k0 x^2 + k1 y^2) / 2 + k2 x y
    u = np.column_stack([a[0] * x + a[1] * y, a[2] * x + a[3] * y,
                         0.5 * (k[0] * x**2 + k[1] * y**2) + k[2] * x * y])
    th = np.column_stack([k[1] * y + k[2] * x, -(k[0] * x + k[2] * y),
                          np.full(len(x), 0.5 * (a[2] - a[1]))])
    exact = np.zeros(6 * len(P))
    for g in range(len(P)):
        n = comp.node_of_id(g + 1)
        exact[6 * n:6 * n + 6] = np.r_[u[g] @ Q.T, th[g] @ Q.T]
    q = comp.T.T @ exact  # (the full DOFs: nothing is removed in a tilted plane)
    np.testing.assert_allclose(comp.T @ q, exact, atol=1e-15)
    inner = np.concatenate([comp.dofs[comp.node_of_id(g)] for g in (5, 6, 7, 8)])
    outer = np.setdiff1d(np.arange(comp.n), inner)
    K = comp.K.toarray()
    got = np.linalg.solve(K[np.ix_(inner, inner)], -K[np.ix_(inner, outer)] @ q[outer])
    np.testing.assert_allclose(got, q[inner], rtol=0, atol=1e-10 * np.abs(q).max())
    # one free element, tapered (T4 = 0.3 T) and warped: six rigid-body modes, exactly
    X1 = X[[0, 1, 5, 4]] + 0.004 * np.array([1, -1, 1, -1])[:, None] * (np.eye(3)[2] @ Q.T)
    one = ["\n".join(bulk[:2])] + [f"GRID,{i + 1},,{x!r},{y!r},{z!r}"
                                    for i, (x, y, z) in enumerate(X1)]
    one += ["CQUAD4,1,1,1,2,3,4\n,,,.01,.01,.01,.003"]
    K1 = read_component(deck(tmp_path, "\n".join(one), case="", name="one.bdf")).K.toarray()
    w = np.linalg.eigvalsh(K1)
    assert np.all(np.abs(w[:6]) < 1e-12 * w[-1]) and w[6] > 1e-9 * w[-1]


def test_pbar_shear_factors_give_shear_areas_and_blank_means_none(tmp_path):
    prop = "PBAR,1,1,1.e-2,2.e-5,3.e-5,4.e-5\n,,,,,,,,\n,0.8,0.7"
    comp = read_component(deck(tmp_path, cantilever(n=6, prop=prop)))
    ref = hand_bar(6, 1.0, 1e-2, Iy=3e-5, Iz=2e-5, J=4e-5, mass="lumped", Ay=0.8e-2,
                   Az=0.7e-2, theory="timoshenko")
    eb = hand_bar(6, 1.0, 1e-2, Iy=3e-5, Iz=2e-5, J=4e-5, mass="lumped")
    np.testing.assert_allclose(freqs(comp, 6), freqs(ref, 6), rtol=1e-9)
    assert freqs(eb, 1)[0] > 1.01 * freqs(comp, 1)[0]  # stubby: shear matters


def test_cbeam_lumps_torsional_inertia_and_cbar_none(tmp_path):
    bar = read_component(deck(tmp_path, cantilever(), name="bar.bdf"))
    beam = read_component(deck(tmp_path, cantilever(prop="PBEAM,1,1,1.e-4,2.e-9,3.e-9,,4.e-9\n"
                                                         ",,,,,,,,\n,0.,0.", card="CBEAM"),
                               name="beam.bdf"))
    # inertia about the bar axis: CBAR none, CBEAM rho (I1 + I2) L (AUTOSPC'd root included)
    assert bar.mass_properties()["inertia"][0, 0] == pytest.approx(0.0, abs=1e-18)
    assert beam.mass_properties()["inertia"][0, 0] == pytest.approx(RHO * 5e-9 * 1.0, rel=1e-12)
    ref = hand_bar(10, 1.0, 1e-4, Iy=3e-9, Iz=2e-9, J=4e-9, mass="lumped", torsion_lump=True)
    np.testing.assert_allclose(freqs(beam, 8), freqs(ref, 8), rtol=1e-9)


def tapered_cantilever(n, A, I, tapered=True, extra="", k=""):
    """A unit cantilever along x whose A and I1 = I2 = J / 2 run linearly from ``A[0], I[0]`` at
    the root to ``A[1], I[1]`` at the tip: one PBEAM a CBEAM, its stations at the element's ends
    (``tapered``), or the uniform section of the element's midpoint (a stepped beam)."""
    lines = [f"MAT1,1,{E},,{NU},{RHO}", "SPC1,1,123456,1", extra]
    at = lambda v, s: v[0] + (v[1] - v[0]) * s  # noqa: E731
    for i in range(n):
        a, b = i / n, (i + 1) / n
        if tapered:
            sa = f"{at(A, a)!r},{at(I, a)!r},{at(I, a)!r},,{2 * at(I, a)!r}"
            sb = f"{at(A, b)!r},{at(I, b)!r},{at(I, b)!r},,{2 * at(I, b)!r}"
            lines.append(f"PBEAM,{i + 1},1,{sa}\n,,,,,,,,\n,NO,1.,{sb}" + (f"\n{k}" if k else ""))
        else:
            m = 0.5 * (a + b)
            lines.append(f"PBEAM,{i + 1},1,{at(A, m)!r},{at(I, m)!r},{at(I, m)!r},,"
                         f"{2 * at(I, m)!r}")
    lines += [f"GRID,{i + 1},,{i / n!r},0.,0." for i in range(n + 1)]
    lines += [f"CBEAM,{i + 1},{i + 1},{i + 1},{i + 2},0.,0.,1." for i in range(n)]
    return "\n".join(ln for ln in lines if ln)


def test_tapered_beam_flexibility_is_exact_for_linear_sections():
    from fe.elements.frame import station_quadrature, tapered_bending_stiffness
    # EI = EI0 (1 + c xi), G As = GA0 (1 + d xi): the tip flexibility of the clamped beam,
    # int (L - x)^2 / EI + 1 / G As dx, int (L - x) / EI, int 1 / EI in closed form
    L, EI0, c, GA0, d = 2.0, 3.0, 3.0, 40.0, 1.5
    xi, w = station_quadrature([0.0, 0.4, 1.0], [np.array([1.0, 1 + 0.4 * c, 1 + c]),
                                                 np.array([1.0, 1 + 0.4 * d, 1 + d])])
    K = tapered_bending_stiffness(np.array([L]), w, xi, EI0 * (1 + c * xi)[None],
                                  GA0 * (1 + d * xi)[None])[0]
    lg = np.log1p(c)
    F11 = (L**3 / EI0 * ((c + 1) ** 2 * lg - 2 * (c + 1) * c + ((1 + c) ** 2 - 1) / 2) / c**3
           + L / GA0 * np.log1p(d) / d)
    F12 = L**2 / EI0 * ((1 + c) * lg - c) / c**2
    F22 = L / (EI0 * c) * lg
    np.testing.assert_allclose(np.linalg.inv(K[2:, 2:]), [[F11, F12], [F12, F22]], rtol=1e-13)
    # a section ratio of 1e6 cut geometrically: a few hundred points, not millions
    xi, w = station_quadrature([0.0, 1.0], [np.array([1.0, 1e6])])
    assert len(xi) < 500 and w.sum() == pytest.approx(1.0, rel=1e-14)
    f = w / (1.0 + (1e6 - 1.0) * xi)  # int_0^1 dxi / (1 + c xi) = ln(1 + c) / c
    assert f.sum() == pytest.approx(np.log(1e6) / (1e6 - 1.0), rel=1e-13)
    # rigid motions (translation, rotation v = x) cost nothing
    np.testing.assert_allclose(K @ [1.0, 0.0, 1.0, 0.0], 0.0, atol=1e-12 * np.abs(K).max())
    np.testing.assert_allclose(K @ [0.0, 1.0, L, 1.0], 0.0, atol=1e-12 * np.abs(K).max())


def test_tapered_pbeam_tip_deflection_mass_and_modes(tmp_path):
    import scipy.sparse.linalg as spla

    A, I = (1e-2, 2.5e-3), (2e-5, 2e-6)
    comp = read_component(deck(tmp_path, tapered_cantilever(4, A, I, k=",0.8,0.8"),
                               name="t.bdf"))
    # a tip force along y: the exact flexibility of the whole beam, whatever the element count
    tip = comp.dofs[4]
    f = np.zeros(comp.K.shape[0])
    f[tip[1]] = 1.0
    u = spla.spsolve(comp.K.tocsc(), f)
    c, dA = I[1] / I[0] - 1, A[1] / A[0] - 1
    lg = np.log1p(c)
    F11 = ((c + 1) ** 2 * lg - 2 * (c + 1) * c + ((1 + c) ** 2 - 1) / 2) / c**3 / (E * I[0])
    F11 += np.log1p(dA) / dA / (G * 0.8 * A[0])
    F12 = ((1 + c) * lg - c) / c**2 / (E * I[0])
    assert u[tip[1]] == pytest.approx(F11, rel=1e-10)
    assert u[tip[5]] == pytest.approx(F12, rel=1e-10)
    # Nastran's lumping keeps the mass and its centre: int rho A dx, int x A dx / int A dx
    mp = comp.mass_properties()
    assert mp["mass"] == pytest.approx(RHO * 0.5 * (A[0] + A[1]), rel=1e-12)
    cx = (A[0] / 2 + (A[1] - A[0]) / 3) / (0.5 * (A[0] + A[1]))
    assert mp["center"][0] == pytest.approx(cx, rel=1e-12)
    # consistent mass: 16 tapered elements are 10x closer to the continuum than 16 stepped ones
    cm = "PARAM,COUPMASS,1"
    ref = freqs(read_component(deck(tmp_path, tapered_cantilever(1024, A, I, False, cm),
                                    name="ref.bdf")), 4)
    tap = freqs(read_component(deck(tmp_path, tapered_cantilever(16, A, I, True, cm),
                                    name="t16.bdf")), 4)
    step = freqs(read_component(deck(tmp_path, tapered_cantilever(16, A, I, False, cm),
                                     name="s16.bdf")), 4)
    assert np.abs(tap / ref - 1).max() < 3e-4
    assert np.abs(tap / ref - 1).max() < 0.15 * np.abs(step / ref - 1).max()


def test_tapered_pbeam_mass_of_a_varying_nsm_and_torsion_of_a_vanishing_j(tmp_path):
    # NSM from 0 to 50 on a uniform section: a taper of the mass, its centre int x m / int m
    prop = "PBEAM,1,1,1.e-4,2.e-9,2.e-9,,4.e-9,0.\n,,,,,,,,\n,NO,1.,1.e-4,2.e-9,2.e-9,,4.e-9,50."
    comp = read_component(deck(tmp_path, cantilever(n=1, prop=prop, card="CBEAM"), name="n.bdf"))
    mu0, dmu = RHO * 1e-4, 50.0
    assert comp.mass_properties()["center"][0] == pytest.approx(
        (mu0 / 2 + dmu / 3) / (mu0 + dmu / 2), rel=1e-12)
    # J linear to 0 at end B: int dx / (G J) diverges, the tip twists freely (AUTOSPC)
    prop = "PBEAM,1,1,1.e-4,2.e-9,2.e-9,,4.e-9\n,,,,,,,,\n,NO,1.,5.e-5,1.e-9,1.e-9,,0."
    comp = read_component(deck(tmp_path, cantilever(n=1, prop=prop, card="CBEAM"), name="j.bdf"))
    assert comp.notes["nastran"]["autospc_removed"]["2"] == ["rx"]
    # a negative mass per length at a station names the PBEAM
    prop = "PBEAM,1,1,1.e-4,2.e-9,2.e-9,,4.e-9,.5\n,,,,,,,,\n,NO,1.,1.e-4,2.e-9,2.e-9,,4.e-9,-.3"
    with pytest.raises(fe.ModelError, match=r"b\.bdf: PBEAM 1: the mass per length RHO A \+ NSM "
                                            r"must be >= 0 at every station"):
        read_component(deck(tmp_path, cantilever(n=1, prop=prop, card="CBEAM"), name="b.bdf"))


def test_a_bad_tapered_cbeam_is_named_by_its_own_eid(tmp_path):
    """A tapered CBEAM of zero length after a uniform one: its error names it (the tapered bars
    are built in a group of their own, whose index is mapped back to the block's)."""
    bulk = "\n".join([f"MAT1,1,{E},,{NU},{RHO}", "SPC1,1,123456,1",
                      "PBEAM,1,1,1.e-4,2.e-9,2.e-9,,4.e-9",
                      "PBEAM,2,1,1.e-4,2.e-9,2.e-9,,4.e-9\n,,,,,,,,\n,NO,1.,5.e-5,1.e-9,1.e-9,,2.e-9",
                      "GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "GRID,3,,1.,0.,0.",
                      "CBEAM,1,1,1,2,0.,0.,1.", "CBEAM,2,2,2,3,0.,0.,1."])
    with pytest.raises(fe.ModelError, match=r"z\.bdf: CBEAM 2: "):
        read_component(deck(tmp_path, bulk, name="z.bdf"))


def test_tapered_pbeam_with_a_product_of_inertia_or_a_zero_section_is_an_error(tmp_path):
    bad = "PBEAM,1,1,1.e-2,2.e-5,2.e-5,1.e-6,4.e-5\n,,,,,,,,\n,YES,1.,5.e-3,1.e-5,1.e-5,,2.e-5"
    with pytest.raises(fe.ModelError, match=r"PBEAM 1: a tapered beam with a product of inertia"):
        read_component(deck(tmp_path, cantilever(n=2, prop=bad, card="CBEAM"), name="a.bdf"))
    # (stations out of order are a table pyNastran sorts; an intermediate section of area 0
    # made 1 / EA infinite)
    bad = ("PBEAM,1,1,1.e-2,2.e-5,2.e-5,,4.e-5\n,,,,,,,,\n,NO,0.7,0.,1.e-5,1.e-5,,2.e-5\n"
           ",YES,1.,5.e-3,1.e-5,1.e-5,,2.e-5")
    with pytest.raises(fe.ModelError, match=r"PBEAM 1: A must be > 0 at every station, got "
                                            r"\[0.01, 0.0, 0.005\]"):
        read_component(deck(tmp_path, cantilever(n=2, prop=bad, card="CBEAM"), name="b.bdf"))


def test_pbarl_rod_is_converted_like_nastran_with_shear_factor_0_9(tmp_path):
    s = library_section("ROD", [0.05], "PBARL 1")
    r = 0.05
    assert s["A"] == pytest.approx(np.pi * r**2)
    assert s["I1"] == s["I2"] == pytest.approx(np.pi * r**4 / 4)
    assert s["J"] == pytest.approx(np.pi * r**4 / 2)
    assert s["K1"] == s["K2"] == 0.9
    A, I = np.pi * r**2, np.pi * r**4 / 4
    pbarl = read_component(deck(tmp_path, cantilever(n=4, prop="PBARL,1,1,,ROD\n,0.05"),
                                name="l.bdf"))
    pbar = read_component(deck(tmp_path, cantilever(
        n=4, prop=f"PBAR,1,1,{A!r},{I!r},{I!r},{2 * I!r}\n,,,,,,,,\n,0.9,0.9"), name="b.bdf"))
    np.testing.assert_allclose(freqs(pbarl, 6), freqs(pbar, 6), rtol=1e-12)
    beaml = read_component(deck(tmp_path, cantilever(n=4, prop="PBEAML,1,1,,ROD\n,0.05",
                                                     card="CBEAM"), name="bl.bdf"))
    beam = read_component(deck(tmp_path, cantilever(
        n=4, prop=f"PBEAM,1,1,{A!r},{I!r},{I!r},,{2 * I!r}\n,,,,,,,,\n,0.9,0.9", card="CBEAM"),
        name="be.bdf"))
    np.testing.assert_allclose(freqs(beaml, 6), freqs(beam, 6), rtol=1e-12)


def _polygon(outline):
    """Area, first and second moments ``(A, int y, int z, int y^2, int z^2, int yz)`` of a
    counter-clockwise polygon ``[(y, z), ...]`` by Green's theorem: a computation independent
    of the rectangles."""
    y, z = np.array(outline, float).T
    y1, z1 = np.roll(y, -1), np.roll(z, -1)
    c = y * z1 - y1 * z
    return np.array([c.sum() / 2, ((y + y1) * c).sum() / 6, ((z + z1) * c).sum() / 6,
                     ((y**2 + y * y1 + y1**2) * c).sum() / 12,
                     ((z**2 + z * z1 + z1**2) * c).sum() / 12,
                     ((y * z1 + 2 * y * z + 2 * y1 * z1 + y1 * z) * c).sum() / 24])


def _outline(kind, d):
    """Outlines of Nastran's PBARL figures (y up, z across): one polygon, or outer and hole."""
    if kind == "I":
        h, wb, wt, tw, tb, tt = d
        return [(0, -wb / 2), (0, wb / 2), (tb, wb / 2), (tb, tw / 2), (h - tt, tw / 2),
                (h - tt, wt / 2), (h, wt / 2), (h, -wt / 2), (h - tt, -wt / 2),
                (h - tt, -tw / 2), (tb, -tw / 2), (tb, -wb / 2)][::-1], None
    if kind == "T":
        b, h, tf, tw = d
        return [(0, -tw / 2), (0, tw / 2), (h - tf, tw / 2), (h - tf, b / 2), (h, b / 2),
                (h, -b / 2), (h - tf, -b / 2), (h - tf, -tw / 2)][::-1], None
    if kind == "CHAN":
        b, h, tw, tf = d
        return [(0, 0), (0, b), (tf, b), (tf, tw), (h - tf, tw), (h - tf, b), (h, b),
                (h, 0)][::-1], None
    if kind == "H":
        gap, t2, hf, tw = d
        z1, z2, y1 = gap / 2, gap / 2 + t2 / 2, tw / 2
        half = [(-hf / 2, z1), (-hf / 2, z2), (hf / 2, z2), (hf / 2, z1), (y1, z1), (y1, -z1),
                (hf / 2, -z1), (hf / 2, -z2), (-hf / 2, -z2), (-hf / 2, -z1), (-y1, -z1),
                (-y1, z1)]
        return half[::-1], None
    if kind == "CROSS":
        arms, tv, hv, th = d
        z1, z2, y1, y2 = tv / 2, tv / 2 + arms / 2, th / 2, hv / 2
        return [(-y2, -z1), (-y2, z1), (-y1, z1), (-y1, z2), (y1, z2), (y1, z1), (y2, z1),
                (y2, -z1), (y1, -z1), (y1, -z2), (-y1, -z2), (-y1, -z1)][::-1], None
    if kind == "BOX1":
        w, h, tt, tb, tl, tr = d
        outer = [(0, 0), (0, w), (h, w), (h, 0)][::-1]
        hole = [(tb, tl), (tb, w - tr), (h - tt, w - tr), (h - tt, tl)][::-1]
        return outer, hole
    raise AssertionError(kind)


WALLED_CASES = [("I", [0.3, 0.12, 0.2, 0.01, 0.015, 0.025]), ("T", [0.2, 0.3, 0.02, 0.01]),
                ("CHAN", [0.1, 0.3, 0.012, 0.02]), ("H", [0.2, 0.02, 0.3, 0.01]),
                ("CROSS", [0.2, 0.02, 0.3, 0.01]), ("BOX1", [0.1, 0.2, 0.01, 0.015, 0.02, 0.02])]


@pytest.mark.parametrize("kind, d", WALLED_CASES)
def test_pbarl_walled_sections_match_their_outlines_integrated_by_greens_theorem(kind, d):
    s = library_section(kind, d, "PBARL 1")
    outer, hole = _outline(kind, d)
    m = _polygon(outer) - (0 if hole is None else _polygon(hole))
    A, yc, zc = m[0], m[1] / m[0], m[2] / m[0]
    I1, I2, I12 = m[3] - A * yc**2, m[4] - A * zc**2, m[5] - A * yc * zc
    assert s["A"] == pytest.approx(A, rel=1e-12)
    assert s["I1"] == pytest.approx(I1, rel=1e-10)
    assert s["I2"] == pytest.approx(I2, rel=1e-10)
    assert I12 == pytest.approx(0.0, abs=1e-12 * I1)
    assert 0 < s["K1"] < 1 and 0 < s["K2"] < 1 and s["J"] > 0


def test_pbarl_box_and_i_torsion_constants_are_bredts_and_the_open_wall_sum():
    b, h, t1, t2 = 0.1, 0.2, 0.01, 0.02
    box = library_section("BOX", [b, h, t1, t2], "PBARL 1")
    # thin-walled closed section with walls t1 (top, bottom) and t2 (sides), NX's equation
    bredt = 2 * t1 * t2 * (b - t2) ** 2 * (h - t1) ** 2 / (b * t2 + h * t1 - t2**2 - t1**2)
    assert box["J"] == pytest.approx(bredt, rel=1e-12)
    assert box["A"] == pytest.approx(b * h - (b - 2 * t2) * (h - 2 * t1), rel=1e-12)
    assert box["K1"] == pytest.approx(2 * t2 * (h - 2 * t1) / box["A"], rel=1e-12)
    i = library_section("I", [0.3, 0.15, 0.15, 0.01, 0.02, 0.02], "PBARL 1")
    assert i["J"] == pytest.approx((2 * 0.15 * 0.02**3 + (0.3 - 0.02) * 0.01**3) / 3, rel=1e-12)
    assert i["K1"] == pytest.approx(0.01 * 0.26 / i["A"], rel=1e-12)  # the web carries y shear
    with pytest.raises(fe.ModelError, match=r"PBARL 1: BOX1 .* product of inertia I12 = "):
        library_section("BOX1", [0.1, 0.2, 0.01, 0.015, 0.02, 0.03], "PBARL 1")


def test_pbarl_i_beam_is_the_pbar_of_its_properties_and_bends_about_the_web_first(tmp_path):
    """A PBARL I cantilever equals the PBAR of its A, I1, I2, J, K1, K2; the web is along the
    element y axis (= basic z for v = basic z), so the weak axis bends in basic y first."""
    dims = [0.3, 0.15, 0.15, 0.01, 0.02, 0.02]
    s = library_section("I", dims, "PBARL 1")
    dim_fields = ",".join(repr(x) for x in dims)
    pbarl = read_component(deck(tmp_path, cantilever(n=12, L=6.0, prop=f"PBARL,1,1,,I\n,"
                                                     f"{dim_fields}"), name="l.bdf"))
    pbar = read_component(deck(tmp_path, cantilever(
        n=12, L=6.0, prop=f"PBAR,1,1,{s['A']!r},{s['I1']!r},{s['I2']!r},{s['J']!r}\n,,,,,,,,\n"
                          f",{s['K1']!r},{s['K2']!r}"), name="b.bdf"))
    assert any("PBARL 1: J = " in w and "not checked against Nastran" in w
               for w in pbarl.notes["warnings"])
    np.testing.assert_allclose(freqs(pbarl, 6), freqs(pbar, 6), rtol=1e-12)
    first = modes(pbarl.K, pbarl.M, 1).Phi[:, 0].reshape(-1, 6)
    assert np.abs(first[:, 1]).max() > 1e3 * np.abs(first[:, 2]).max()  # basic y: weak axis
    # slender (L / h = 20): both bending frequencies near Euler-Bernoulli's 1.875^2 sqrt(EI/m)
    f_eb = [1.8751**2 / (2 * np.pi * 6.0**2) * np.sqrt(E * Ii / (RHO * s["A"]))
            for Ii in (s["I2"], s["I1"])]
    f = freqs(pbarl, 4)
    assert f[0] == pytest.approx(f_eb[0], rel=5e-3)
    assert min(abs(f - f_eb[1])) < 2e-2 * f_eb[1]  # shear flexibility: the stiff axis is 1% low


def test_pbeaml_off_centre_section_is_an_error_and_symmetric_one_a_pbeam(tmp_path):
    with pytest.raises(fe.ModelError, match=r"PBEAML 1: a T section .* centroid off the shear "
                                            r"centre"):
        read_component(deck(tmp_path, cantilever(n=4, prop="PBEAML,1,1,,T\n,0.2,0.3,0.02,0.01",
                                                 card="CBEAM"), name="t.bdf"))
    s = library_section("BOX", [0.1, 0.2, 0.01, 0.02], "PBEAML 1")
    beaml = read_component(deck(tmp_path, cantilever(
        n=4, prop="PBEAML,1,1,,BOX\n,0.1,0.2,0.01,0.02", card="CBEAM"), name="bl.bdf"))
    beam = read_component(deck(tmp_path, cantilever(
        n=4, prop=f"PBEAM,1,1,{s['A']!r},{s['I1']!r},{s['I2']!r},,{s['J']!r}\n,,,,,,,,\n"
                  f",{s['K1']!r},{s['K2']!r}", card="CBEAM"), name="be.bdf"))
    np.testing.assert_allclose(freqs(beaml, 6), freqs(beam, 6), rtol=1e-12)


def test_cbar_pin_flag_releases_end_moment(tmp_path):
    """Clamped-clamped with PA = 56 on the first bar == pinned (rotations free) at that end."""
    pinned = cantilever(n=6, extra="SPC1,1,123456,7").replace(
        "CBAR,1,1,1,2,0.,0.,1.", "CBAR,1,1,1,2,0.,0.,1.\n,56")
    free = cantilever(n=6, extra="SPC1,1,123456,7").replace("SPC1,1,123456,1", "SPC1,1,1234,1")
    a = read_component(deck(tmp_path, pinned, name="a.bdf"))
    b = read_component(deck(tmp_path, free, name="b.bdf"))
    np.testing.assert_allclose(freqs(a, 6), freqs(b, 6), rtol=1e-9)


def test_cbar_offsets_are_rigid_links_to_the_element_ends(tmp_path):
    w = 0.05
    offset = cantilever(n=4).replace("SPC1,1,123456,1", "SPC1,1,123456,1\nPARAM,COUPMASS,1")
    offset = "\n".join(ln + (f",GGG\n,,,0.,0.,{w},0.,0.,{w}" if ln.startswith("CBAR") else "")
                       for ln in offset.splitlines())
    linked = [f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9", "PARAM,COUPMASS,1",
              "SPC1,1,123456,1"]
    linked += [f"GRID,{i + 1},,{0.25 * i},0.,0." for i in range(5)]
    linked += [f"GRID,{i + 101},,{0.25 * i},0.,{w}" for i in range(5)]
    linked += [f"CBAR,{i + 1},1,{i + 101},{i + 102},0.,0.,1." for i in range(4)]
    linked += [f"RBE2,{i + 201},{i + 1},123456,{i + 101}" for i in range(5)]
    a = read_component(deck(tmp_path, offset, name="a.bdf"))
    b = read_component(deck(tmp_path, "\n".join(linked), name="b.bdf"))
    np.testing.assert_allclose(freqs(a, 8), freqs(b, 8), rtol=1e-9)


def test_crod_conrod_ctube_are_axial_and_torsion_only(tmp_path):
    A, J = np.pi * (0.02**2 - 0.015**2), np.pi / 2 * (0.02**4 - 0.015**4)
    cases = {"PROD,1,1,{A},{J}": "CROD,{e},1,{a},{b}", "": "CONROD,{e},{a},{b},1,{A},{J}",
             "PTUBE,1,1,0.04,0.005": "CTUBE,{e},1,{a},{b}"}
    out = []
    for k, (prop, card) in enumerate(cases.items()):
        lines = [f"MAT1,1,{E},,{NU},{RHO}", prop.format(A=A, J=J), "SPC1,1,123456,1",
                 "PARAM,COUPMASS,1"]
        lines += [f"GRID,{i + 1},,{0.5 * i},0.,0.,,2356" for i in range(3)]
        lines += [card.format(e=i + 1, a=i + 1, b=i + 2, A=A, J=J) for i in range(2)]
        lines += ["CONM2,9,3,,1.5\n,0.2"]  # torsion needs inertia at the tip
        out.append(freqs(read_component(deck(tmp_path, "\n".join(ln for ln in lines if ln),
                                             name=f"r{k}.bdf")), 2))
    np.testing.assert_allclose(out[0], out[1], rtol=1e-12)
    np.testing.assert_allclose(out[0], out[2], rtol=1e-12)
    # the axial mode of two rods with a tip mass: the exact 2-DOF answer with MSC's coupled
    # axial mass m/12 [[5, 1], [1, 5]] (test_coupled_rod_mass_is_msc_s_on_the_ten_bar_truss)
    k, m = E * A / 0.5, RHO * A * 0.5 / 12
    Kd = k * np.array([[2, -1], [-1, 1]])
    Md = m * np.array([[10, 1], [1, 5]]) + np.diag([0, 1.5])
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(Md, Kd)).real)
    assert np.sqrt(w2[0]) / (2 * np.pi) in [pytest.approx(f, rel=1e-9) for f in out[0]]


# -- masses ------------------------------------------------------------------------------------------
def test_conm2_products_of_inertia_have_nastran_sign_and_wtmass_scales_every_mass(tmp_path):
    bulk = f"""\
    PARAM,WTMASS,0.25
    MAT1,1,{E},,{NU},{RHO}
    PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9
    GRID,1,,0.,0.,0.
    GRID,2,,1.,0.,0.
    CBAR,1,1,1,2,0.,0.,1.
    CONM2,5,2,,10.,0.1,0.2,0.3
    ,1.,0.1,2.,0.2,0.3,3.
    """
    comp = read_component(deck(tmp_path, bulk, case=""))
    mp = comp.mass_properties()
    m_bar = RHO * 1e-4
    assert mp["mass"] == pytest.approx(0.25 * (10.0 + m_bar))
    J = mp["inertia"]
    # I21 = 0.1, I31 = 0.2, I32 = 0.3 on the card: tensor entries -0.1, -0.2, -0.3 (plus the
    # parallel-axis terms of the offset centre and the bar, which add to xy, xz, yz)
    c = np.array([1.1, 0.2, 0.3])
    X = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    mb = 0.25 * m_bar / 2
    Jpa = sum(mb * (np.dot(x - mp["center"], x - mp["center"]) * np.eye(3)
                    - np.outer(x - mp["center"], x - mp["center"])) for x in X)
    d = c - mp["center"]
    Jpa += 0.25 * 10 * (d @ d * np.eye(3) - np.outer(d, d))
    Jcard = 0.25 * np.array([[1.0, -0.1, -0.2], [-0.1, 2.0, -0.3], [-0.2, -0.3, 3.0]])
    np.testing.assert_allclose(J, Jcard + Jpa, atol=1e-12)


def test_conm2_offset_and_inertia_in_a_rotated_cid(tmp_path):
    bulk = f"""\
    CORD2R,3,,0.,0.,0.,0.,0.,1.
    ,0.,1.,0.
    MAT1,1,{E},,{NU},{0.0}
    PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9
    GRID,1,,0.,0.,0.
    GRID,2,,1.,0.,0.
    CBAR,1,1,1,2,0.,0.,1.
    CONM2,5,2,3,10.,0.5,0.,0.
    ,1.,,2.,,,3.
    """
    mp = read_component(deck(tmp_path, bulk, case="")).mass_properties()
    # CID 3: x3 = basic y, y3 = -basic x: the offset 0.5 along x3 puts the centre at (1, 0.5, 0)
    np.testing.assert_allclose(mp["center"], [1.0, 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.diag(mp["inertia"]), [2.0, 1.0, 3.0], atol=1e-12)


# -- coordinate systems and constraints ---------------------------------------------------------------
def test_grid_cp_nested_cylindrical_gives_basic_positions(tmp_path):
    bulk = f"""\
    CORD2R,1,,1.,2.,3.,1.,2.,4.
    ,2.,2.,3.
    CORD2C,2,1,0.,0.,0.,0.,0.,1.
    ,1.,0.,0.
    MAT1,1,{E},,{NU},{RHO}
    PROD,1,1,1.e-4
    GRID,1,2,2.,90.,0.5
    GRID,2,,0.,0.,0.
    CROD,1,1,1,2
    """
    comp = read_component(deck(tmp_path, bulk, case=""))
    i = comp.node_of_id(1)
    # r = 2 at 90 deg in CORD2C 2 (axes of CORD2R 1 = basic, origin (1, 2, 3)): (1, 4, 3.5)
    np.testing.assert_allclose(comp.nodes[i], [1.0, 4.0, 3.5], atol=1e-12)


def test_spc_in_a_rotated_cd_frame_constrains_the_rotated_direction(tmp_path):
    """CD of the tip grid = basic rotated 90 deg about z: SPC 1 (CD x) fixes basic y."""
    base = cantilever(n=4, x_fields="0.,0.,1.")
    rotated = base.replace("GRID,5,,1.0,0.,0.", "GRID,5,,1.0,0.,0.,9\nCORD2R,9,,0.,0.,0.,0.,0.,1.\n"
                           ",0.,1.,0.") + "\nSPC1,1,1,5"
    plain = base + "\nSPC1,1,2,5"
    a = read_component(deck(tmp_path, rotated, name="a.bdf"))
    b = read_component(deck(tmp_path, plain, name="b.bdf"))
    np.testing.assert_allclose(freqs(a, 6), freqs(b, 6), rtol=1e-9)
    # a partial SPC in a frame at 30 deg: one combination of ux, uy is fixed
    th = np.radians(30)
    tilted = base.replace("GRID,5,,1.0,0.,0.", f"GRID,5,,1.0,0.,0.,9\nCORD2R,9,,0.,0.,0.,0.,0.,1."
                          f"\n,{np.cos(th)!r},{np.sin(th)!r},0.") + "\nSPC1,1,1,5"
    c = read_component(deck(tmp_path, tilted, name="c.bdf"))
    rows = c.dof_rows(c.node_of_id(5), [0, 1]).toarray()
    np.testing.assert_allclose(np.cos(th) * rows[0] + np.sin(th) * rows[1], 0.0, atol=1e-12)


def test_autospc_removes_a_grid_no_element_touches_and_says_so(tmp_path, capsys):
    p = deck(tmp_path, cantilever(n=3) + "\nGRID,99,,5.,5.,5.")
    code = main(["modes", str(p), "--count", "3", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    r = json.loads(out)
    assert r["nastran"]["grids_without_elements"] == [99]
    assert "GRID 99" in err and r["dofs"] == 3 * 6
    assert set(r["mass_properties"]) >= {"mass", "center_of_mass", "inertia"}


def test_autospc_removing_a_mass_says_so_and_the_modes_are_those_without_it(tmp_path, capsys):
    """A CONM2 on a GRID no element touches: AUTOSPC removes it and its mass (as Nastran does,
    whose GPWG still counts it); the mass properties counted it without a word."""
    bare = read_component(deck(tmp_path, cantilever(n=4), name="bare.bdf"))
    p = deck(tmp_path, cantilever(n=4) + "\nGRID,50,,9.,9.,9.\nCONM2,9,50,,1.\n,0.1,,0.1,,,0.1")
    code = main(["modes", str(p), "--count", "4", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    r = json.loads(out)
    assert "AUTOSPC removes DOFs that carry mass but no stiffness, or less than 1e-8 of their " \
           "GRID's stiffest direction (Nastran's singularity ratio) (GRID 50: ux, uy, uz, rx, " \
           "ry, rz)" in err, err
    assert any("GRID 50" in w and "carry mass" in w for w in r["warnings"])
    np.testing.assert_allclose(r["frequencies_hz"], freqs(bare, 4), rtol=1e-10)
    assert r["mass"] == pytest.approx(RHO * 1.e-4 * 1.0 + 1.0)  # counted, as Nastran's GPWG


def test_autospc_removes_stiffness_free_rotations_of_a_truss(tmp_path):
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PROD,1,1,1.e-4", "SPC1,1,123,1,2"]
    bulk += ["GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "GRID,3,,0.5,0.5,0.,,3"]
    bulk += ["CROD,1,1,1,3", "CROD,2,1,2,3", "CONM2,9,3,,2.\n,1.,,1.,,,1."]
    comp = read_component(deck(tmp_path, "\n".join(bulk)))
    assert comp.n == 2  # grid 3 ux, uy; its rotations (CONM2 inertia, no stiffness) removed
    assert comp.notes["nastran"]["autospc_removed"]["3"] == ["rx", "ry", "rz"]
    no = "PARAM,AUTOSPC,NO\n" + "\n".join(bulk)
    # GRIDs 1 and 2 rotations: no stiffness and no mass, a singular pencil (Nastran: fatal)
    with pytest.raises(fe.ModelError, match=r"PARAM AUTOSPC NO: 6 DOFs have neither stiffness "
                       r"nor mass \(GRID 1: rx, ry, rz; GRID 2: rx, ry, rz\): K - lambda M is "
                       r"singular"):
        read_component(deck(tmp_path, no, name="n.bdf"))
    fixed = read_component(deck(tmp_path, no.replace("SPC1,1,123,1,2", "SPC1,1,123456,1,2"),
                                name="f.bdf"))
    assert fixed.n == 5  # GRID 3 (PS = 3): its rotations stay, CONM2 inertia without stiffness


def test_rbe2_chain_equals_one_rbe2_and_rbe3_follows_the_weighted_mean(tmp_path):
    base = cantilever(n=2)
    chain = base + "\nGRID,10,,1.,0.,0.5\nGRID,11,,1.,0.,1.\nRBE2,20,3,123456,10\n" \
        "RBE2,21,10,123456,11\nCONM2,30,11,,5.\n,1.,,1.,,,1."
    one = base + "\nGRID,10,,1.,0.,0.5\nGRID,11,,1.,0.,1.\nRBE2,20,3,123456,10,11\n" \
        "CONM2,30,11,,5.\n,1.,,1.,,,1."
    a = read_component(deck(tmp_path, chain, name="a.bdf"))
    b = read_component(deck(tmp_path, one, name="b.bdf"))
    np.testing.assert_allclose(freqs(a, 6), freqs(b, 6), rtol=1e-10)
    # RBE3: reference grid 50 at the centre of four corner grids (translations, unit weights)
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PSHELL,1,1,0.01,1"]
    bulk += [f"GRID,{i + 1},,{float(x)},{float(y)},0." for i, (x, y) in
             enumerate([(0, 0), (1, 0), (1, 1), (0, 1)])]
    bulk += ["CQUAD4,1,1,1,2,3,4", "GRID,50,,0.5,0.5,0.", "RBE3,60,,50,123456,1.,123,1,2\n,3,4"]
    c = read_component(deck(tmp_path, "\n".join(bulk), case="", name="r.bdf"))
    ref = c.dof_rows(c.node_of_id(50)).toarray()  # (6, n): reference motion from the DOFs
    R = c.rigid_body_vectors(origin=(0.3, -0.2, 0.1))
    np.testing.assert_allclose(ref @ R, fe.component.rigid_motion(
        np.array([[0.2, 0.7, -0.1]])), atol=1e-12)  # rigid motions carried exactly
    x = np.zeros(c.n)
    x[[c.dof(c.node_of_id(g), "uz") for g in (1, 2)]] = 1.0  # one edge up: mean uz = 1/2
    assert (ref @ x)[2] == pytest.approx(0.5)
    # negative weights are taken as given, as MSC does: the weighted least-squares fit
    # u_ref = (S^T W S)^-1 S^T W q of the corners' translations, W = (2, -0.5, 1, 1)
    bulk[-1] = "RBE3,60,,50,123456,2.,123,1,-0.5\n,123,2,1.,123,3,4"
    c = read_component(deck(tmp_path, "\n".join(bulk), case="", name="w.bdf"))
    ref = c.dof_rows(c.node_of_id(50)).toarray()
    corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], float) - 0.5
    S = np.vstack([fe.component.rigid_motion(np.array([[x, y, 0.0]]))[:3] for x, y in corners])
    W = np.repeat([2.0, -0.5, 1.0, 1.0], 3)
    q = np.random.default_rng(3).normal(size=12)
    x = np.zeros(c.n)
    for k, g in enumerate((1, 2, 3, 4)):
        x[[c.dof(c.node_of_id(g), d) for d in ("ux", "uy", "uz")]] = q[3 * k:3 * k + 3]
    fit = np.linalg.solve(S.T @ (W[:, None] * S), S.T @ (W * q))
    np.testing.assert_allclose(ref @ x, fit, rtol=1e-10, atol=1e-12)


# -- shells and solids -------------------------------------------------------------------------------
def plate_bulk(n=4, t=0.01, extra="", pshell="PSHELL,1,1,{t},1,,1"):
    lines = [f"MAT1,1,{E},,{NU},{RHO}", pshell.format(t=t), extra, "SPC1,1,123456,1,THRU,"
             f"{n + 1}"]
    ids = np.arange((n + 1) ** 2).reshape(n + 1, n + 1) + 1  # ids[j, i]: x = i, y = j
    for j in range(n + 1):
        lines += [f"GRID,{ids[j, i]},,{i / n},{j / n},0." for i in range(n + 1)]
    k = 1
    for j in range(n):
        for i in range(n):
            lines.append(f"CQUAD4,{k},1,{ids[j, i]},{ids[j, i + 1]},{ids[j + 1, i + 1]},"
                         f"{ids[j + 1, i]}")
            k += 1
    return "\n".join(ln for ln in lines if ln), ids


def test_shells_too_thin_for_their_mesh_are_warned_of_naming_them(tmp_path):
    """A PSHELL of t = 2e-6 on 0.5 m quads (t/h = 4e-6): a warning naming the CQUAD4s (the
    bending modes' strain-energy ratios near round-off), as for a component file's shells; at
    t = 0.01 none."""
    thin = read_component(deck(tmp_path, plate_bulk(n=2, t=2e-6)[0], name="thin.bdf"))
    said = [w for w in thin.notes["warnings"] if "of the element's size (below 0.0001)" in w]
    assert said and "CQUAD4 1, 2, 3, 4: thickness down to 4e-06" in said[0], thin.notes
    plate = read_component(deck(tmp_path, plate_bulk(n=2)[0], name="plate.bdf"))
    assert not [w for w in plate.notes.get("warnings", []) if "element's size" in w]


def test_cquad4_pshell_deck_matches_the_builder_shells(tmp_path):
    """The deck's PSHELL (MID1 = MID2 = MID3, T, K6ROT) is ``laminate_matrices(nastran=True)``
    of its resultants (Nastran's CQUAD4 plate, translational mass); the builder's MITC4
    shells are stiffer in bending on this coarse mesh (on one mass: the deck's has no rotary
    inertia, the builder's has)."""
    bulk, ids = plate_bulk(extra="PARAM,COUPMASS,1\nPARAM,K6ROT,100.")
    comp = read_component(deck(tmp_path, bulk))
    n, t = 4, 0.01
    X = np.array([[i / n, j / n, 0.0] for j in range(n + 1) for i in range(n + 1)])
    conn = np.array([[ids[j, i] - 1, ids[j, i + 1] - 1, ids[j + 1, i + 1] - 1, ids[j + 1, i] - 1]
                     for j in range(n) for i in range(n)])
    C = plane_stress(E, NU)
    Ke, Me = laminate_matrices(X[conn], Cm=t * C, Db=t**3 / 12 * C, Gs=5 / 6 * G * t,
                               gamma_t=1e-4 * G * t, mass_area=RHO * t, rotary_area=0.0,
                               nastran=True)
    b = fe.ComponentBuilder("hand", X)
    b.add_elements(element_dofs(conn), Ke, Me)
    b.fix(np.arange(n + 1), range(6))
    ours = b.build()
    np.testing.assert_allclose(freqs(comp, 8), freqs(ours, 8), rtol=1e-8)
    # a component file's shells (MITC4) bend stiffer on this 4 x 4 mesh: 1.3% on mode 1
    mitc = fe.ComponentBuilder("mitc4", X)
    add_shells(mitc, conn, E=E, nu=NU, rho=RHO, thickness=t, drilling=1e-4)
    mitc.fix(np.arange(n + 1), range(6))
    mitc = mitc.build()
    assert freqs_km(mitc.K, deck_mass(mitc, comp), 1)[0] > 1.005 * freqs(comp, 1)[0]


def tria_membrane(n=4, k6rot="", pshell="PSHELL,1,1,0.01"):
    """A unit square of CTRIA3 pairs (all diagonals one way: its nodes 3-coloured), free."""
    lines = [f"MAT1,1,{E},,{NU},{RHO}", pshell, k6rot]
    gid = lambda i, j: 1 + i + (n + 1) * j  # noqa: E731
    lines += [f"GRID,{gid(i, j)},,{i / n},{j / n},0." for j in range(n + 1) for i in range(n + 1)]
    e = 1
    for j in range(n):
        for i in range(n):
            lines += [f"CTRIA3,{e},1,{gid(i, j)},{gid(i + 1, j)},{gid(i + 1, j + 1)}",
                      f"CTRIA3,{e + 1},1,{gid(i, j)},{gid(i + 1, j + 1)},{gid(i, j + 1)}"]
            e += 2
    return "\n".join(ln for ln in lines if ln)


def test_ctria3_membrane_is_the_constant_strain_triangle(tmp_path):
    # one triangle, K6ROT = 0: its in-plane stiffness is t A B^T C B of the CST, and the
    # drilling rotations have none (AUTOSPC removes them, as Nastran's)
    bulk = (f"MAT1,1,{E},,{NU},{RHO}\nPSHELL,1,1,0.01\nPARAM,K6ROT,0.\n"
            "GRID,1,,0.,0.,0.\nGRID,2,,0.7,0.1,0.\nGRID,3,,0.2,0.5,0.\nCTRIA3,1,1,1,2,3")
    comp = read_component(deck(tmp_path, bulk, case=""))
    xy = np.array([[0.0, 0.0], [0.7, 0.1], [0.2, 0.5]])
    b = np.array([xy[1, 1] - xy[2, 1], xy[2, 1] - xy[0, 1], xy[0, 1] - xy[1, 1]])
    c = np.array([xy[2, 0] - xy[1, 0], xy[0, 0] - xy[2, 0], xy[1, 0] - xy[0, 0]])
    A = 0.5 * (b[0] * c[1] - b[1] * c[0])
    B = np.zeros((3, 6))
    B[0, 0::2], B[1, 1::2], B[2, 0::2], B[2, 1::2] = b, c, c, b
    B /= 2 * A
    C = E / (1 - NU**2) * np.array([[1, NU, 0], [NU, 1, 0], [0, 0, (1 - NU) / 2]])
    uv = [comp.dof(comp.node_of_id(g), d) for g in (1, 2, 3) for d in ("ux", "uy")]
    np.testing.assert_allclose(comp.K.toarray()[np.ix_(uv, uv)], 0.01 * A * B.T @ C @ B,
                               rtol=1e-12, atol=1e-9 * np.abs(C).max())
    assert comp.notes["nastran"]["autospc_removed"]["1"] == ["uz", "rx", "ry", "rz"]
    # a membrane plate of them: the three in-plane rigid motions and no other zero mode (a
    # drilling penalty on each triangle's mean rotation left two: theta patterns of zero mean)
    plate = read_component(deck(tmp_path, tria_membrane(k6rot="PARAM,K6ROT,0."), case="",
                                name="p.bdf"))
    f = freqs(plate, 5)
    assert np.all(f[:3] == 0.0) and f[3] > 100.0
    bending = read_component(deck(tmp_path, tria_membrane(pshell="PSHELL,1,1,0.01,1"),
                                  case="", name="b.bdf"))
    assert np.sum(freqs(bending, 8) == 0.0) == 6


def tria_strip(n, t, pshell, L=1.0, b=0.25, diag="/"):
    """A cantilever strip of ``n`` squares-or-rectangles of CTRIA3 pairs (x = 0 clamped, nu = 0),
    GRIDs ``2 i + 1`` along y = 0 and ``2 i + 2`` along y = b."""
    lines = [f"MAT1,1,{E},,0.,{RHO}", pshell.format(t=t), "SPC1,1,123456,1,2"]
    for i in range(n + 1):
        lines += [f"GRID,{2 * i + 1},,{L * i / n},0.,0.", f"GRID,{2 * i + 2},,{L * i / n},{b},0."]
    for i in range(n):
        p, q, r, s = 2 * i + 1, 2 * i + 3, 2 * i + 4, 2 * i + 2
        tris = [(p, q, r), (p, r, s)] if diag == "/" else [(p, q, s), (q, r, s)]
        lines += [f"CTRIA3,{2 * i + k + 1},1,{a},{c},{d}" for k, (a, c, d) in enumerate(tris)]
    return "\n".join(lines)


@pytest.mark.parametrize("diag", ["/", "\\"])
def test_a_thick_ctria3_strip_takes_mid3s_shear_flexibility_as_nastrans(tmp_path, diag):
    """A deck's CTRIA3 is MSC's TRIA3, with MID3's transverse shear flexibility (it was DKT, a
    Kirchhoff plate, stiffer than Nastran's in bending and warned of above t/L = 0.02): a
    cantilever strip of 4 x 2 CTRIA3s (t/L = 0.2) deflects under a tip load as Timoshenko's
    beam, ``P L^3 / 3 E I + P L / (5/6 G A)``, within 8.2e-4 (DKT: 2.2% stiff), and as
    Euler-Bernoulli's where MID3 is blank, within 3.7e-4; no warning."""
    L, b, t = 1.0, 0.25, 0.2
    beam = L**3 / (3 * E * b * t**3 / 12)
    for pshell, exact in (("PSHELL,1,1,{t},1,,1", beam + L / (5 / 6 * E / 2 * b * t)),
                          ("PSHELL,1,1,{t},1", beam)):
        comp = read_component(deck(tmp_path, tria_strip(4, t, pshell, L, b, diag)))
        assert not any("Kirchhoff" in w for w in comp.notes.get("warnings", []))
        F = np.zeros(6 * len(comp.nodes))
        F[6 * comp.node_of_id(9) + 2] = F[6 * comp.node_of_id(10) + 2] = 0.5
        u = (comp.T @ np.linalg.solve(comp.K.toarray(), comp.T.T @ F)).reshape(-1, 6)
        tip = 0.5 * (u[comp.node_of_id(9), 2] + u[comp.node_of_id(10), 2])
        assert tip == pytest.approx(exact, rel=1e-3 if "1,,1" in pshell else 4e-4)


# MSC Nastran 2026.1's own element stiffness (DMIG KAAX exports of single CTRIA3s in the public
# MEF-solver repository, cases ctria3_04_mid2_only and ctria3_07_mid2_mid3): GRIDs (0, 0),
# (200, 0), (40, 120), PSHELL T = 10 with MID1 blank, MID2 a MAT1 of E = 140000 (nu = 0.25, read
# from the matrix), MID3 blank or a MAT1 of E = 28000 (G = 11666.67: nu = 0.2), TS/T blank,
# K6ROT = 0; the plate block's lower triangle over (T3, R1, R2) of GRIDs 1, 2, 3 as printed
MSC_TRIA3_DMIG = {"": [
    [9.679012346e+03],
    [4.254582789e+05, 2.840119609e+07],
    [-4.006235293e+05, -1.850472694e+07, 2.575975405e+07],
    [-6.913580247e+02, 1.845131161e-12, 6.913580247e+04, 1.382716049e+03],
    [1.138009803e+05, 5.422596945e+06, -2.940092230e+06, 4.148148148e+04, 5.968424838e+06],
    [-1.070694626e+05, -9.433347843e+05, 5.301018398e+06, 1.244444444e+05, 3.541389252e+06,
     1.541212951e+07],
    [-8.987654321e+03, -4.254582789e+05, 3.314877269e+05, -6.913580247e+02, -1.552824618e+05,
     -1.737498186e+04, 9.679012346e+03],
    [5.392592593e+05, 1.723120044e+07, -1.833370806e+07, 4.148148148e+04, 7.242873635e+06,
     -5.130566438e+05, -5.807407407e+05, 4.521481481e+07],
    [9.915214141e+03, 2.429730565e+06, -3.974102883e+06, 5.530864198e+04, 1.483700802e+06,
     3.480741708e+06, -6.522385612e+04, 3.913431367e+06, 8.946135325e+06]], "3": [
    [8.605765258e+03],
    [3.771793253e+05, 2.614207975e+07],
    [-3.576707588e+05, -1.668898669e+07, 2.388546400e+07],
    [-6.630671592e+02, -1.281776940e-11, 6.630671592e+04, 1.326134318e+03],
    [9.938256065e+04, 4.784976060e+06, -2.348411441e+06, 3.978402955e+04, 5.639093426e+06],
    [-9.943423614e+04, -7.307944893e+05, 4.820882813e+06, 1.193520887e+05, 3.481421196e+06,
     1.492288328e+07],
    [-7.942698099e+03, -3.771793253e+05, 2.913640428e+05, -6.630671592e+02, -1.391665902e+05,
     -1.991785252e+04, 8.605765258e+03],
    [4.765618859e+05, 1.433446322e+07, -1.592628701e+07, 3.978402955e+04, 6.275921338e+06,
     -3.604844042e+05, -5.163459155e+05, 4.135112530e+07],
    [6.783639099e+03, 2.332608163e+06, -3.790441915e+06, 5.304537274e+04, 1.257132547e+06,
     3.329937536e+06, -5.982901184e+04, 3.589740710e+06, 8.676418453e+06]]}


@pytest.mark.parametrize("mid3", ["", "3"])
def test_ctria3_plate_is_mscs_tria3_element_stiffness(tmp_path, mid3):
    """One CTRIA3's plate stiffness term by term against MSC's own (MSC_TRIA3_DMIG): constant
    curvatures plus the sides' tangential shear with MID3's flexibility and MacNeal's residual
    bending flexibility, to the DMIG's 10 digits (DKT: 43-47% off; MID3 blank: the residual
    flexibility alone). MSC's TS/T default is 5/6 here, not pyNastran's 0.833333 (3e-8)."""
    bulk = ["MAT1,2,140000.,,0.25,1.", "MAT1,3,28000.,,0.2", f"PSHELL,10,,10.,2,,{mid3}",
            "PARAM,K6ROT,0.", "GRID,1,,0.,0.,0.", "GRID,2,,200.,0.,0.", "GRID,3,,40.,120.,0.",
            "CTRIA3,100,10,1,2,3"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    plate = [comp.dof(comp.node_of_id(g), d) for g in (1, 2, 3) for d in ("uz", "rx", "ry")]
    K = comp.K.toarray()[np.ix_(plate, plate)]
    msc = np.zeros((9, 9))
    for i, row in enumerate(MSC_TRIA3_DMIG[mid3]):
        msc[i, :i + 1] = row
    msc = msc + np.tril(msc, -1).T
    np.testing.assert_allclose(K, msc, rtol=0, atol=2e-10 * np.abs(msc).max())


def test_ctria3_guided_cantilever_is_mscs_whichever_way_the_diagonal_runs(tmp_path):
    """MYSTRAN_Validation's nas_s30_shell_force_per_length_components_tri3, blocks 5 and 6 (MSC
    2024.2's f06): a 2 x 2 square of two CTRIA3s (t = 0.01, nu = 0, MID3), clamped on one side,
    the opposite side's bending rotation held, 1.5e-3 across the plate at its two free GRIDs;
    block 6 the same turned 90 degrees, so that the diagonal runs the other way. MSC's
    deflections differ by 40% between the two free corners; ours, GRID by GRID, to the f06's
    seven digits (DKT: w 15%, the rotations 44% off, one of opposite sign)."""
    bulk = ["MAT1,1,2.0E11,1.0E11,0.0,1.", "PSHELL,1,1,0.01,1,,1,,0.0",
            "GRID,17,0,16.,0.,0.", "GRID,18,0,18.,0.,0.", "GRID,19,0,18.,2.,0.",
            "GRID,20,0,16.,2.,0.", "GRID,21,0,20.,0.,0.", "GRID,22,0,22.,0.,0.",
            "GRID,23,0,22.,2.,0.", "GRID,24,0,20.,2.,0.",
            "CTRIA3,5,1,17,19,20,-45.", "CTRIA3,11,1,17,18,19", "CTRIA3,6,1,21,23,24,-45.",
            "CTRIA3,12,1,21,22,23", "SPC1,1,123456,17,18,21,24", "SPC1,1,4,19,20",
            "SPC1,1,5,22,23"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), name="fpl.bdf"))
    f = np.zeros(comp.n)
    for g in (19, 20, 22, 23):
        f[comp.dof(comp.node_of_id(g), "uz")] = 1.5e-3
    u = np.linalg.solve(comp.K.toarray(), f)
    msc = {(19, "uz"): 4.655746e-08, (19, "ry"): 1.288233e-08, (20, "uz"): 6.500842e-08,
           (20, "ry"): 4.057346e-08, (22, "uz"): 6.500842e-08, (22, "rx"): -4.057346e-08,
           (23, "uz"): 4.655746e-08, (23, "rx"): -1.288233e-08}
    for (g, d), v in msc.items():
        assert u[comp.dof(comp.node_of_id(g), d)] == pytest.approx(v, rel=1e-6), (g, d)


def test_ctria3_patch_is_exact_for_constant_curvature_and_one_has_six_rigid_modes(tmp_path):
    """MacNeal and Harder's patch (0.24 x 0.12, five distorted quadrilaterals) cut into ten
    CTRIA3s in a tilted plane, its boundary GRIDs moved as a linear membrane field and constant
    curvatures (w quadratic, Kirchhoff rotations): the four interior GRIDs follow exactly
    (constant curvatures strain no side); a free one, tapered (T1..T3), has six rigid-body
    modes exactly."""
    P = np.array([[0, 0], [0.24, 0], [0.24, 0.12], [0, 0.12],
                  [0.04, 0.02], [0.18, 0.03], [0.16, 0.08], [0.08, 0.08]])
    quads = [(1, 2, 6, 5), (2, 3, 7, 6), (3, 4, 8, 7), (4, 1, 5, 8), (5, 6, 7, 8)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    Q = np.linalg.qr(np.random.default_rng(7).standard_normal((3, 3)))[0]
    X = np.column_stack([P, np.zeros(len(P))]) @ Q.T
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PSHELL,1,1,.01,1,,1"]
    bulk += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(X)]
    bulk += [f"CTRIA3,{e + 1},1,{a},{b},{c}" for e, (a, b, c) in enumerate(tris)]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    x, y = P[:, 0], P[:, 1]
    a = np.array([1.0, 0.5, 0.3, -1.0]) * 1e-3
    k = np.array([2.0, -1.0, 0.7]) * 1e-3
    u = np.column_stack([a[0] * x + a[1] * y, a[2] * x + a[3] * y,
                         0.5 * (k[0] * x**2 + k[1] * y**2) + k[2] * x * y])
    th = np.column_stack([k[1] * y + k[2] * x, -(k[0] * x + k[2] * y),
                          np.full(len(x), 0.5 * (a[2] - a[1]))])
    exact = np.zeros(6 * len(P))
    for g in range(len(P)):
        n = comp.node_of_id(g + 1)
        exact[6 * n:6 * n + 6] = np.r_[u[g] @ Q.T, th[g] @ Q.T]
    q = comp.T.T @ exact
    np.testing.assert_allclose(comp.T @ q, exact, atol=1e-15)
    inner = np.concatenate([comp.dofs[comp.node_of_id(g)] for g in (5, 6, 7, 8)])
    outer = np.setdiff1d(np.arange(comp.n), inner)
    K = comp.K.toarray()
    got = np.linalg.solve(K[np.ix_(inner, inner)], -K[np.ix_(inner, outer)] @ q[outer])
    np.testing.assert_allclose(got, q[inner], rtol=0, atol=1e-10 * np.abs(q).max())
    one = bulk[:2] + [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in
                      enumerate(X[[0, 1, 6]])] + ["CTRIA3,1,1,1,2,3\n,,,.01,.006,.003"]
    K1 = read_component(deck(tmp_path, "\n".join(one), case="", name="one.bdf")).K.toarray()
    w = np.linalg.eigvalsh(K1)
    assert np.all(np.abs(w[:6]) < 1e-12 * w[-1]) and w[6] > 1e-9 * w[-1]


def ss_tria_plate(tmp_path, n, t, diag):
    """The centre deflection of a simply supported unit square (w and the edges' tangential
    rotation held) of n x n CTRIA3 pairs under a unit pressure (consistent nodal loads)."""
    gid = lambda i, j: 1 + i + (n + 1) * j  # noqa: E731
    lines = [f"MAT1,1,{E},,{NU},{RHO}", f"PSHELL,1,1,{t},1,,1"]
    lines += [f"GRID,{gid(i, j)},,{i / n},{j / n},0." for j in range(n + 1) for i in range(n + 1)]
    e = 1
    for j in range(n):
        for i in range(n):
            p, q, r, s = gid(i, j), gid(i + 1, j), gid(i + 1, j + 1), gid(i, j + 1)
            for tri in ([(p, q, r), (p, r, s)] if diag == "/" else [(p, q, s), (q, r, s)]):
                lines.append("CTRIA3,{},1,{},{},{}".format(e, *tri))
                e += 1
    for j in range(n + 1):
        for i in range(n + 1):
            held = ("34" if i in (0, n) else "") + ("35" if j in (0, n) else "")
            if held:
                lines.append(f"SPC1,1,{''.join(sorted(set(held)))},{gid(i, j)}")
    comp = read_component(deck(tmp_path, "\n".join(lines), name=f"ss{n}.bdf"))
    f = np.zeros(comp.n)
    for j in range(n + 1):
        for i in range(n + 1):
            share = (1 + (0 < i < n)) * (1 + (0 < j < n)) * 6 / 4  # triangles at the grid
            if (i, j) in ((0, 0), (n, n)) and diag == "/" or (i, j) in ((n, 0), (0, n)) \
                    and diag == "\\":
                share = 2
            elif (i, j) in ((0, 0), (n, n), (n, 0), (0, n)):
                share = 1
            k = comp.dofs[comp.node_of_id(gid(i, j))][2]
            if k >= 0:
                f[k] = share / (6 * n * n)
    u = np.linalg.solve(comp.K.toarray(), f)
    return u[comp.dof(comp.node_of_id(gid(n // 2, n // 2)), "uz")]


@pytest.mark.parametrize("diag", ["/", "\\"])
def test_ctria3_plate_converges_to_kirchhoffs_and_mindlins_without_locking(tmp_path, diag):
    """A simply supported square of CTRIA3s under pressure: the centre deflection converges from
    below at second order to the Navier series of Mindlin's plate (k = 5/6) at t/L = 1e-4 (no
    shear locking) and 0.1 (DKT stalls 5% low there, a Kirchhoff plate): 0.6% off at 16 x 16."""
    D0 = E / (12 * (1 - NU**2))
    for t in (1e-4, 0.1):
        m = np.arange(1, 200, 2)[:, None]
        nn = np.arange(1, 200, 2)[None, :]
        lam2 = np.pi**2 * (m**2 + nn**2)
        w = (16 / (np.pi**2 * m * nn) * (1 / (D0 * t**3 * lam2**2) + 1 / (5 / 6 * G * t * lam2))
             * np.sin(m * np.pi / 2) * np.sin(nn * np.pi / 2)).sum()
        err = [ss_tria_plate(tmp_path, n, t, diag) / w - 1 for n in (8, 16)]
        assert -7e-3 < err[1] < 0 and 3.6 < err[0] / err[1] < 4.4, (t, err)


# MYSTRAN_Validation's nas_s30_shell_orthotropic (Mecway's deck, MSC 2024.2's f06), its CTRIA3
# block: a unit square of 32 CTRIA3s, PSHELL T = 0.3 with a MAT8 (E1 = 1.2e11, E2 = 2e11, nu12 =
# 0.27, G12 = 1e11, G1Z = 1.9e11, G2Z = 1.5e11) as MID1, MID2 and MID3, its axis 1 along x
# through each element's THETA; y = 0 clamped (T2, T3, R1), y = 1 pulled and loaded across
ORTHO_GRIDS = {26: (0.0, 0.0), 27: (1.0, 0.0), 28: (1.0, 1.0), 29: (0.0, 1.0), 30: (0.5, 0.0),
               31: (1.0, 0.43631437421), 32: (0.43631440401, 1.0), 33: (0.0, 0.44541230798),
               34: (0.37717780471, 0.57278347015), 35: (0.17279392481, 0.4838258028),
               36: (0.40674610436, 0.78639173508), 37: (0.21815720201, 1.0),
               38: (0.0, 0.72270615399), 39: (0.20337305218, 0.75454894453), 40: (0.25, 0.0),
               41: (0.43858890235, 0.28639173508), 42: (0.0, 0.22270615399),
               43: (0.17822740972, 0.23559488356), 44: (0.75, 0.2181571871),
               45: (0.66647589207, 0.58036506176), 46: (1.0, 0.7181571871),
               47: (0.71815720201, 1.0), 48: (0.70337305218, 0.75227446109), 49: (0.75, 0.0),
               50: (1.0, 0.2181571871)}
ORTHO_TRIAS = [(6, 42, 43, 35, -4.1362129677), (7, 34, 45, 48, -1.5011982935),
               (8, 45, 31, 46, 23.359751149), (9, 48, 46, 28, 6.5611829402),
               (13, 36, 48, 47, 6.5611829402), (14, 33, 35, 39, -12.533498312),
               (15, 39, 35, 34, 96.444444532), (16, 39, 36, 32, -8.8987406964),
               (21, 36, 47, 32, -34.447651714), (22, 44, 30, 49, 138.89111411),
               (23, 49, 27, 50, 0.0), (24, 44, 50, 31, 0.0), (25, 44, 49, 50, 90.0),
               (26, 33, 39, 38, -56.660109397), (27, 39, 34, 36, 46.282558389),
               (28, 39, 32, 37, -46.497912397), (29, 38, 37, 29, -51.806577104),
               (30, 26, 43, 42, -52.892513128), (31, 40, 41, 43, -56.635103838),
               (32, 35, 41, 34, 36.605181456), (33, 42, 35, 33, -56.505706925),
               (34, 30, 44, 41, -41.10888589), (35, 44, 31, 45, -41.10888589),
               (36, 41, 45, 34, -52.217295162), (37, 41, 44, 45, 12.358991963),
               (38, 34, 48, 36, -28.822067057), (39, 45, 46, 48, -22.447473893),
               (40, 48, 28, 47, -39.866665288), (42, 38, 39, 37, -8.8987406964),
               (43, 26, 40, 43, 0.0), (44, 40, 30, 41, 0.0), (45, 35, 43, 41, 88.74606254)]
ORTHO_FORCES = {32: 2.5e6, 37: 2.1815720201e6, 29: 1.09078601e6, 28: 1.40921399e6,
                47: 2.8184279799e6}  # (FY; FZ a tenth of it)
ORTHO_MSC_T3 = {28: 7.016709e-04, 29: 6.940357e-04, 31: 1.617722e-04, 32: 7.203487e-04,
                33: 1.636326e-04, 34: 2.932567e-04, 35: 2.116468e-04, 36: 4.962530e-04,
                37: 7.127286e-04, 38: 4.050169e-04, 39: 4.560716e-04, 41: 8.886401e-05,
                42: 3.791392e-05, 43: 5.856333e-05, 44: 5.407925e-05, 45: 3.004376e-04,
                46: 4.055664e-04, 47: 7.178560e-04, 48: 4.604842e-04, 50: 3.951992e-05}


def test_orthotropic_ctria3_plate_deflects_as_mscs(tmp_path):
    """MSC's orthotropic CTRIA3 plate (ORTHO_*: thick, t/L = 0.3 of the square, a MAT8 with
    G1Z != G2Z at 32 orientations): every free GRID's deflection within 1.3e-3 of the largest
    (DKT: 5.1%); the membrane T2 exact. The bending stiffness along each side in the residual
    flexibility (isotropic data cannot tell it apart: the nearest of the variants tried)."""
    bulk = ["MAT8,1,1.2E11,2.0E11,0.27,1.0E11,1.9E11,1.5E11,1.", "PSHELL,2,1,0.3,1,,1,,0.0",
            "SPC1,1,12346,26", "SPC1,1,2346,27,30,40,49"]
    bulk += [f"GRID,{g},0,{x!r},{y!r},0.0" for g, (x, y) in ORTHO_GRIDS.items()]
    bulk += [f"CTRIA3,{e},2,{a},{b},{c},{th!r},0.0" for e, a, b, c, th in ORTHO_TRIAS]
    comp = read_component(deck(tmp_path, "\n".join(bulk), name="ortho.bdf"))
    f = np.zeros(comp.n)
    for g, fy in ORTHO_FORCES.items():
        f[comp.dof(comp.node_of_id(g), "uy")] = fy
        f[comp.dof(comp.node_of_id(g), "uz")] = 0.1 * fy
    u = np.linalg.solve(comp.K.toarray(), f)
    w = np.array([u[comp.dof(comp.node_of_id(g), "uz")] for g in ORTHO_MSC_T3])
    msc = np.array(list(ORTHO_MSC_T3.values()))
    assert np.abs(w - msc).max() < 1.3e-3 * msc.max()
    assert u[comp.dof(comp.node_of_id(28), "uy")] == pytest.approx(1.666667e-04, rel=1e-6)


def test_k6rot_is_forced_to_0_where_every_shell_is_a_membrane(tmp_path):
    """MSC's K6ROT: "forced to 0 when only membrane elements exist" (a membrane-only wing box
    in an MSC f06 has every rotation of its free GRIDs singular)."""
    comp = read_component(deck(tmp_path, tria_membrane(), case="", name="m.bdf"))
    assert comp.notes["nastran"]["k6rot"] == 0.0
    assert "K6ROT forced to 0" in comp.notes["nastran"]["k6rot_note"]
    removed = comp.notes["nastran"]["autospc_removed"]
    assert all("rz" in dofs for dofs in removed.values()) and len(removed) == 25
    ref = read_component(deck(tmp_path, tria_membrane(k6rot="PARAM,K6ROT,0."), case="",
                              name="r.bdf"))
    assert abs(comp.K - ref.K).max() == 0
    # one shell with bending: K6ROT stays
    mixed = tria_membrane() + "\nPSHELL,2,1,0.01,1\nCTRIA3,99,2,1,2,7"
    comp = read_component(deck(tmp_path, mixed, case="", name="x.bdf"))
    assert comp.notes["nastran"]["k6rot"] == 100.0 and "k6rot_note" not in comp.notes["nastran"]


# MSC Nastran 2012's SOL 101 f06 of pyNastran's models/plate (5 x 5 CQUAD4 squares of 2, T =
# 0.3, E = 7e7, nu = 0.3, x = 0 clamped, 100 along x at each grid of x = 10): (T1, T2, R3)
PLATE_F06 = {2: (6.224124e-06, 2.957988e-06, 6.779606e-07),
             3: (1.174299e-05, 3.450045e-06, 2.195634e-07),
             6: (3.683496e-05, 9.305489e-06, 3.944540e-06),
             9: (1.111987e-05, 1.855458e-06, 2.179831e-07),
             15: (1.041354e-05, 5.132184e-07, 1.004301e-07),
             18: (2.542402e-05, 1.712162e-06, 3.506638e-07),
             36: (3.683496e-05, -9.305489e-06, -3.944540e-06)}


def test_cquad4_drilling_is_nastrans_k6rot_at_the_corners(tmp_path):
    """The membrane (QM6) and K6ROT's drilling ties at the corners give MSC's static response
    to its printed digits, the drilling rotations R3 included (48% off them with the
    Hughes-Brezzi penalty at the Gauss points)."""
    import scipy.sparse.linalg as spla

    grids = [f"GRID,{6 * j + i + 1},,{2.0 * i},{2.0 * j},0." for j in range(6) for i in range(6)]
    quads = [f"CQUAD4,{5 * j + i + 1},1,{6 * j + i + 1},{6 * j + i + 2},{6 * j + i + 8},"
             f"{6 * j + i + 7}" for j in range(5) for i in range(5)]
    bulk = "\n".join(["PSHELL,1,1,.3,1,,1", "MAT1,1,7.+7,,.3,1.", *grids, *quads,
                      "SPC1,1,123456,1,7,13,19,25,31"])
    comp = read_component(deck(tmp_path, bulk))
    F = np.zeros(6 * len(comp.nodes))
    for g in (6, 12, 18, 24, 30, 36):
        F[6 * comp.node_of_id(g)] = 100.0
    u = (comp.T @ spla.spsolve(comp.K.tocsc(), comp.T.T @ F)).reshape(-1, 6)
    for g, ref in PLATE_F06.items():
        np.testing.assert_allclose(u[comp.node_of_id(g)][[0, 1, 5]], ref, rtol=2e-6, atol=1e-12)


def test_shell_errors_name_the_first_bad_element_in_card_order(tmp_path):
    """A negative corner thickness on CQUAD4 1 is named before CQUAD4 2's missing GRID and
    missing property (the GRIDs and PIDs of every element were checked first)."""
    bulk, _ = plate_bulk(n=2)
    bad = bulk.replace("CQUAD4,1,1,1,2,5,4", "CQUAD4,1,1,1,2,5,4\n,,,.01,-.01,.01,.01")
    assert bad != bulk
    # (a degenerate CQUAD4 1 is named before CQUAD4 2's zero corner too)
    flat = bulk.replace("CQUAD4,1,1,1,2,5,4", "CQUAD4,1,1,1,2,2,4").replace(
        "CQUAD4,2,1,2,3,6,5", "CQUAD4,2,1,2,3,6,5\n,,,.01,0.,.01,.01")
    with pytest.raises(fe.ModelError, match=r"CQUAD4 1: the element is degenerate"):
        read_component(deck(tmp_path, flat, name="f.bdf"))
    for later in ("CQUAD4,2,1,2,3,6,99", "CQUAD4,2,77,2,3,6,5"):
        text = bad.replace("CQUAD4,2,1,2,3,6,5", later)
        assert text != bad
        with pytest.raises(fe.ModelError, match=r"CQUAD4 1: corner thicknesses T1..T4"):
            read_component(deck(tmp_path, text, name="e.bdf"))


def test_corner_thicknesses_carry_the_mass_where_the_pshells_own_is_negative(tmp_path):
    """T = 0.001 with NSM = -5 is a negative mass per area, but the corners' 0.003 carry
    rho 0.003 - 5 > 0: the mass is the corners' (it was named a negative mass of a GRID)."""
    bulk, _ = plate_bulk(n=1, pshell="PSHELL,1,1,{t},1,,1,,-5.")
    bulk = bulk.replace("CQUAD4,1,1,1,2,4,3", "CQUAD4,1,1,1,2,4,3\n,,,.003,.003,.003,.003")
    comp = read_component(deck(tmp_path, bulk.format(t=0.001) if "{t}" in bulk else bulk,
                               case=""))
    assert comp.mass_properties()["mass"] == pytest.approx(RHO * 0.003 - 5.0, rel=1e-12)


def test_pshell_lumped_mass_has_no_rotary_inertia_and_12i_t3_scales_bending(tmp_path):
    bulk, _ = plate_bulk(t=0.002)
    comp = read_component(deck(tmp_path, bulk, case=""))
    mp = comp.mass_properties()
    assert mp["mass"] == pytest.approx(RHO * 0.002)
    w = np.r_[0.5, 1, 1, 1, 0.5] / 4  # lumped area shares along x and along y
    x = np.linspace(-0.5, 0.5, 5)
    Jzz = RHO * 0.002 * 2 * np.sum(w * x**2)  # point masses at the nodes, about the centre
    assert mp["inertia"][2, 2] == pytest.approx(Jzz, rel=1e-12)
    rot = [comp.dof(comp.node_of_id(7), d) for d in ("rx", "ry", "rz")]
    assert np.all(comp.M.diagonal()[rot] == 0.0)
    stiff, _ = plate_bulk(t=0.002, pshell="PSHELL,1,1,{t},1,2.,1")
    a = freqs(read_component(deck(tmp_path, bulk, name="a.bdf")), 2)
    b = freqs(read_component(deck(tmp_path, stiff, name="b.bdf")), 2)
    np.testing.assert_allclose(b / a, np.sqrt(2.0), rtol=2e-3)  # thin: shear negligible


def test_solid_deck_matches_the_builder_solids_and_lumps_row_sums(tmp_path):
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PSOLID,1,1", "PARAM,COUPMASS,1", "SPC1,1,123,1,THRU,4"]
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                  [0, 1, 1], [0.5, 0.5, 2.0]], float)
    bulk += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(P)]
    bulk += ["CHEXA,1,1,1,2,3,4,5,6\n,7,8", "CTETRA,2,1,5,6,7,9", "CTETRA,3,1,5,7,8,9"]
    comp = read_component(deck(tmp_path, "\n".join(bulk)))
    hand = {}
    for bubbles in (True, False):  # bubble functions unless IN = TWO, ISOP = FULL
        b = fe.ComponentBuilder("hand", P)
        add_solids(b, None, np.array([[0, 1, 2, 3, 4, 5, 6, 7]]), "hexahedron", E=E, nu=NU,
                   rho=RHO, incompatible="nastran" if bubbles else False)
        add_solids(b, None, np.array([[4, 5, 6, 8], [4, 6, 7, 8]]), "tetra", E=E, nu=NU, rho=RHO)
        b.fix([0, 1, 2, 3], range(3))
        hand[bubbles] = freqs(b.build(), 6)
    np.testing.assert_allclose(freqs(comp, 6), hand[True], rtol=1e-9)
    iso = read_component(deck(tmp_path, "\n".join(bulk).replace("PSOLID,1,1",
                                                                "PSOLID,1,1,,TWO,,FULL"),
                              name="iso.bdf"))
    np.testing.assert_allclose(freqs(iso, 6), hand[False], rtol=1e-9)
    assert hand[False][0] > 1.01 * hand[True][0]
    lumped = read_component(deck(tmp_path, "\n".join(bulk).replace("PARAM,COUPMASS,1", ""),
                                 name="l.bdf"))
    assert abs(lumped.M - sp_diag(lumped.M)).sum() == 0.0
    assert lumped.mass_properties()["mass"] == pytest.approx(RHO * (1 + 2 / 6))


def test_chexa_cantilever_plate_deflects_as_mscs(tmp_path):
    """pyNastran's models/bugs/cantilevered_plate: 25 x 5 CHEXA of 200 x 200 x 10 mm, one
    through the thickness, E = 210000, clamped at x = 0, 3.5 N down at each of the six tip
    grids of its lower face: MSC SOL 400's first increment (linear to 0.05%) prints a largest
    deflection of 4.896E+01 mm there (Wilson's nine bubbles gave 47.86, -2.25%; the trilinear
    brick 0.32)."""
    import scipy.sparse.linalg as spla

    gid = lambda i, j, k: 1 + i + 26 * j + 156 * k  # noqa: E731
    lines = ["MAT1,1,210000.,80769.234,.3,7.85e-9", "PSOLID,2,1,0"]
    lines += [f"GRID,{gid(i, j, k)},,{200.0 * i},{200.0 * j},{-10.0 * k}"
              for k in range(2) for j in range(6) for i in range(26)]
    lines += [f"CHEXA,{1 + i + 25 * j},2,{gid(i, j, 0)},{gid(i + 1, j, 0)},{gid(i + 1, j + 1, 0)},"
              f"{gid(i, j + 1, 0)},{gid(i, j, 1)},{gid(i + 1, j, 1)}\n,{gid(i + 1, j + 1, 1)},"
              f"{gid(i, j + 1, 1)}" for j in range(5) for i in range(25)]
    lines += [f"SPC1,1,123456,{gid(0, j, k)}" for k in range(2) for j in range(6)]
    comp = read_component(deck(tmp_path, "\n".join(lines)))
    F = np.zeros(6 * len(comp.nodes))
    for j in range(6):
        F[6 * comp.node_of_id(gid(25, j, 0)) + 2] = -3.5
    u = (comp.T @ spla.spsolve(comp.K.tocsc(), comp.T.T @ F)).reshape(-1, 6)
    # 48.963: 6e-5 above the print (the increment's own nonlinearity is about 5e-4; 48.951
    # before the twist modes' six bubbles)
    assert np.abs(u[:, 2]).max() == pytest.approx(48.96, rel=5e-4)


@pytest.mark.parametrize("psolid, bubbles, warned", [
    ("PSOLID,1,1", True, None), ("PSOLID,1,1,,BUBBLE,,REDUCED", True, None),
    ("PSOLID,1,1,,TWO,,FULL", False, None), ("PSOLID,1,1,,3,,1", False, None),
    ("PSOLID,1,1,,TWO", True, "IN = TWO .* not reproduced"),
    ("PSOLID,1,1,,THREE", False, "IN = THREE .* not reproduced: the trilinear brick"),
    ("PSOLID,1,1,,,,FULL", True, "IN = BUBBLE with ISOP = FULL is not a combination")])
def test_chexa_integration_follows_mscs_psolid_table(tmp_path, psolid, bubbles, warned):
    """MSC QRG PSOLID remark 6: bubble functions by default, the standard isoparametric brick
    with ISOP = FULL and IN = TWO or THREE, the default for a combination outside the table."""
    P = [(0, 0, 0), (2, 0, 0), (2, 1, 0), (0, 1, 0), (0, 0, 1), (2, 0, 1), (2, 1, 1), (0, 1, 1)]
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", psolid]
    bulk += [f"GRID,{i + 1},,{x}.,{y}.,{z}." for i, (x, y, z) in enumerate(P)]
    bulk += ["CHEXA,1,1,1,2,3,4,5,6\n,7,8"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    b = fe.ComponentBuilder("hand", np.array(P, float))
    add_solids(b, None, np.arange(8)[None], "hexahedron", E=E, nu=NU, rho=RHO,
               incompatible="nastran" if bubbles else False)
    np.testing.assert_allclose(comp.K.toarray(), b.build().K.toarray(), rtol=0, atol=1e-9 * E)
    notes = " ".join(comp.notes["warnings"])
    assert (re.search(warned, notes) is not None) if warned else "PSOLID 1" not in notes


def test_ctetra10_too_curved_for_the_5_point_rule_is_an_error_naming_it(tmp_path):
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
    mid = np.array([(V[i] + V[j]) / 2 for i, j in edges])
    mid[1] -= 0.3 / np.sqrt(3.0)  # the 1-2 edge's node moved inwards: det J stays > 0
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PSOLID,1,1", "PARAM,COUPMASS,1"]
    bulk += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(np.vstack([V, mid]))]
    bulk += ["CTETRA,7,1,1,2,3,4,5,6\n,7,8,9,10"]
    with pytest.raises(fe.ModelError, match=r"m\.bdf: CTETRA \(PSOLID 1\): .*stiffness of 1 "
                                            r"cell\(s\) \(7\) is not positive semidefinite "
                                            r"under the 5-point rule"):
        read_component(deck(tmp_path, "\n".join(bulk), case=""))


def test_ctetra10_stiffness_is_integrated_by_the_degree_3_rule_as_nastran_does():
    """MSC's 10-node CTETRA: its stiffness by the 5-point rule of degree 3 (it reproduces an MSC
    f06's static response of a curved pair to 1e-7, the exact integral is 1e-2 off)."""
    import math

    from fe.elements.solid import TET_DEGREE3

    pts, w = TET_DEGREE3
    for a in range(4):
        for b in range(4 - a):
            for c in range(4 - a - b):  # int x^a y^b z^c over the unit tetrahedron
                exact = math.factorial(a) * math.factorial(b) * math.factorial(c) / \
                    math.factorial(a + b + c + 3)
                assert np.sum(w * pts[0] ** a * pts[1] ** b * pts[2] ** c) == pytest.approx(
                    exact, rel=1e-13)


@pytest.mark.parametrize("curved", [False, True])
def test_ctetra10_deck_uses_the_degree_3_rule_on_curved_edges(tmp_path, curved):
    from fe.elements.solid import TET_DEGREE3

    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
    mid = np.array([(V[i] + V[j]) / 2 for i, j in edges])
    if curved:
        mid[1] += [0.06, 0.06, 0.0]  # the 1-2 edge bowed out
    P = np.vstack([V, mid])
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", "PSOLID,1,1"]
    bulk += [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(P)]
    bulk += ["CTETRA,1,1,1,2,3,4,5,6\n,7,8,9,10"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    K = {}
    for rule in (None, TET_DEGREE3):
        b = fe.ComponentBuilder("hand", P)
        add_solids(b, None, np.arange(10)[None], "tetra10", E=E, nu=NU, rho=RHO,
                   stiffness_quadrature=rule)
        K[rule is None] = b.build().K
    np.testing.assert_allclose(comp.K.toarray(), K[False].toarray(), rtol=0, atol=1e-12 * E)
    gap = abs(K[True] - K[False]).max() / abs(K[True]).max()
    assert (gap > 1e-3) if curved else (gap < 1e-13)
    # Nastran's lumped mass: none on the corners, a sixth of the cell on each mid-side node
    m = comp.mass_properties()["mass"]
    d = comp.M.diagonal()
    assert np.all(d[comp.dofs[:4, :3]] == 0.0)
    np.testing.assert_allclose(d[comp.dofs[4:, :3]], m / 6, rtol=1e-12)
    if not curved:
        assert m == pytest.approx(RHO / 6, rel=1e-12)


def sp_diag(A):
    import scipy.sparse as sp

    return sp.diags(A.diagonal())


# -- springs --------------------------------------------------------------------------------------------
def test_celas_and_cbush_give_the_spring_mass_frequencies(tmp_path):
    k, m = 4.0e4, 2.5
    bulk = f"""\
    GRID,1,,0.,0.,0.
    GRID,2,,0.,0.,0.
    CONM2,5,2,,{m}
    ,1.,,1.,,,1.
    CELAS2,10,{k},2,3
    PELAS,11,{2 * k}
    CELAS1,12,11,2,1,1,1
    CBUSH,13,14,2,1,,,,0
    PBUSH,14,K,0.,{3 * k},0.,{k},{k},{k}
    SPC1,1,123456,1
    """
    comp = read_component(deck(tmp_path, bulk))
    f = np.sort(freqs(comp, 6))
    # ux 2k (CELAS1), uy 3k (CBUSH), uz k (CELAS2) on m; rotations k (CBUSH) on inertia 1
    want = np.sort(np.sqrt(np.array([2 * k / m, 3 * k / m, k / m, k, k, k])) / (2 * np.pi))
    np.testing.assert_allclose(f, want, rtol=1e-9)
    b = fe.ComponentBuilder("hand", np.zeros((1, 3)))
    add_spring(b, 0, None, [2 * k, 3 * k, k, k, k, k])
    b.add_elements(np.arange(6), None, np.diag([m] * 3 + [1.0] * 3)[None])
    np.testing.assert_allclose(f, np.sort(freqs(b.build(), 6)), rtol=1e-9)


CHAIN_K, CHAIN_M1, CHAIN_M2, COS30, SIN30 = 1.0e4, 2.0, 0.5, np.cos(np.pi / 6), np.sin(np.pi / 6)


def _chain(*extra):
    """ground -k- m1 -k- m2 along x: CMASS2 m1 on GRID 1, CMASS1 + PMASS m2 on GRID 2, whose
    CD frame is turned 30 deg about z (component 1 along the turned x), and its frequencies."""
    k = CHAIN_K
    bulk = f"""\
    CORD2R,7,,0.,0.,0.,0.,0.,1.
    ,{COS30!r},{SIN30!r},0.
    GRID,1,,0.,0.,0.
    GRID,2,,1.,0.,0.,7
    CELAS2,10,{k},1,1
    CELAS2,11,{k},1,1,2,1
    CMASS2,20,{CHAIN_M1},1,1
    CMASS1,21,5,2,1
    PMASS,5,{CHAIN_M2}"""
    bulk = "\n".join([textwrap.dedent(bulk), *extra])
    K = np.array([[2 * k, -k], [-k, k]])
    return bulk, np.sqrt(_gen_eig(K, np.diag([CHAIN_M1, CHAIN_M2]))) / (2 * np.pi)


def test_cmass_scalar_masses_give_the_two_mass_chain_and_follow_cd_and_wtmass(tmp_path):
    """The chain with GRID 2's component 2 on a massless spring: the two-DOF frequencies, the
    mass by direction, WTMASS."""
    bulk, want = _chain(f"CELAS2,12,{CHAIN_K},2,2")
    comp = read_component(deck(tmp_path, bulk, case=""))
    np.testing.assert_allclose(np.sort(freqs(comp, 2)), want, rtol=1e-10)
    mp = comp.mass_properties()  # m2 along (cos 30, sin 30, 0): the mass differs by direction
    assert not mp["isotropic"]
    e = np.array([COS30, SIN30, 0.0])
    T = CHAIN_M1 * np.diag([1.0, 0.0, 0.0]) + CHAIN_M2 * np.outer(e, e)
    np.testing.assert_allclose(np.sort(mp["mass_xyz"]), np.linalg.eigvalsh(T), atol=1e-12)
    Q = mp["mass_axes"]  # rows: the principal axes, T diagonal in them
    np.testing.assert_allclose(Q @ T @ Q.T, np.diag(mp["mass_xyz"]), atol=1e-12)
    heavy = read_component(deck(tmp_path, _chain(f"CELAS2,12,{CHAIN_K},2,2", "PARAM,WTMASS,0.25")[0],
                                case="", name="w.bdf"))
    np.testing.assert_allclose(np.sort(freqs(heavy, 2)), 2 * want, rtol=1e-10)


def test_scalar_elements_grounded_at_g1_and_a_blank_mass_warned(tmp_path):
    """G1 blank, G2 given: grounded at G1 (Nastran allows either end blank); a CMASS2 whose M
    is blank (pyNastran: 0) is said, not silently nothing."""
    k, m = 1.0e4, 10.0
    bulk = f"GRID,1,,0.,0.,0.\nCELAS2,1,{k},,,1,1\nCMASS2,2,{m},,,1,1\nCMASS2,3,,1,1"
    comp = read_component(deck(tmp_path, bulk, case=""))
    np.testing.assert_allclose(freqs(comp, 1), [np.sqrt(k / m) / (2 * np.pi)], rtol=1e-10)
    assert any("CMASS2 3: the mass M is 0 or blank" in w for w in comp.notes["warnings"])


def test_autospc_removes_a_direction_without_stiffness_that_no_basic_axis_matches(tmp_path):
    """The chain alone: in its frame turned 30 deg, GRID 2 has stiffness along e1' only; e2'
    (no basic axis) has none, and AUTOSPC removes it as Nastran's grid point singularity check
    does: no spurious zero mode."""
    bulk, want = _chain()
    comp = read_component(deck(tmp_path, bulk, case=""))
    assert comp.n == 2
    np.testing.assert_allclose(np.sort(freqs(comp, 2)), want, rtol=1e-10)
    removed = comp.notes["nastran"]["autospc_removed"]["2"]
    assert "uz" in removed and any(r.startswith("uy (along 0.5774, -1, 0") for r in removed)
    assert not any("AUTOSPC removes DOFs that carry mass" in w for w in comp.notes["warnings"])
    # the removed direction is e2': the constraint holds u2 . e2' = 0 in every mode
    Phi = comp.T @ modes(comp.K, comp.M, 2).Phi
    np.testing.assert_allclose(Phi[6:9].T @ np.array([-SIN30, COS30, 0.0]), 0.0, atol=1e-12)


def _gen_eig(K, M):
    import scipy.linalg as sla

    return np.sort(sla.eigh(K, M, eigvals_only=True))


def test_rrod_is_rigid_in_extension_only(tmp_path):
    """A mass on springs at the end of a skew arm from the cantilever's tip: an RROD (CMB 1 or
    2) gives the model of a stiff CROD there (a penalty: 1e-6 of the frequencies), and an RROD
    along x with CMB = 1 the RBE2 with CM = 1."""
    skew = ["GRID,20,,1.3,0.4,0.1", "CONM2,21,20,,0.2", "CELAS2,22,50.,20,2", "CELAS2,23,50.,20,3",
            "CELAS2,24,50.,20,1"]

    def f(cards, name):
        comp = read_component(deck(tmp_path, cantilever(n=6) + "\n" + "\n".join(skew + cards),
                                   name=name))
        return freqs(comp, 6)

    # a massless CROD 1e7 times the springs (stiffer, and Nastran's AUTOSPC ratio test, ours,
    # would take the springs' directions for singular)
    stiff = f(["CROD,30,31,7,20", "PROD,31,9,1.e-4", "MAT1,9,2.5e12,,0.3"], "crod.bdf")
    np.testing.assert_allclose(f(["RROD,30,7,20,,1"], "rrod.bdf"), stiff, rtol=1e-5)
    np.testing.assert_allclose(f(["RROD,30,7,20,,2"], "rrod2.bdf"), stiff, rtol=1e-5)
    with pytest.raises(fe.ModelError, match=r"RROD 30: CMA = 1, CMB = 2: give one"):
        f(["RROD,30,7,20,1,2"], "bad.bdf")
    along = ["GRID,40,,1.5,0.,0.", "CONM2,41,40,,0.3", "CELAS2,42,50.,40,2", "CELAS2,43,50.,40,3"]
    skew[:] = along
    np.testing.assert_allclose(f(["RROD,30,7,40,,1"], "x.bdf"), f(["RBE2,30,7,1,40"], "r.bdf"),
                               rtol=1e-9)


def test_mass_by_direction_is_given_along_the_principal_mass_axes(tmp_path):
    """A CONM1 of masses 10, 20, 30 along the axes of a system turned 45 deg about z, at
    (3, 4, 5): the GPWG's principal masses along those axes, each at (3, 4, 5)."""
    bulk = """\
    CORD2R,5,,0.,0.,0.,0.,0.,1.
    ,1.,1.,0.
    GRID,1,,3.,4.,5.
    CELAS2,1,1000.0,1,1
    CELAS2,3,1000.0,1,2
    CELAS2,4,1000.0,1,3
    CONM1,2,1,5,10.,,20.
    ,30."""
    mp = read_component(deck(tmp_path, bulk, case="")).mass_properties()
    assert not mp["isotropic"]
    np.testing.assert_allclose(mp["mass_xyz"], [10.0, 20.0, 30.0], rtol=1e-12)
    r = np.sqrt(0.5)
    np.testing.assert_allclose(mp["mass_axes"], [[r, r, 0], [-r, r, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(mp["center"], [3.0, 4.0, 5.0], rtol=1e-12)
    c = mp["center_xyz"]  # row d: the centre of the mass along axis d, in the principal axes
    np.testing.assert_allclose(c[0, 1:], [r, 5.0], rtol=1e-12)
    np.testing.assert_allclose(c[1, [0, 2]], [7 * r, 5.0], rtol=1e-12)
    assert np.isnan(c[np.arange(3), np.arange(3)]).all()


# two cantilevered bars (1-2-3, and 4-5 with GRID 6 beyond), to be joined by a rigid element
TWO_CANTILEVERS = [
    f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9", "SPC1,1,123456,1",
    "GRID,1,,0.,0.,0.", "GRID,2,,0.5,0.,0.", "GRID,3,,1.,0.,0.", "GRID,4,,1.,0.3,0.",
    "GRID,5,,1.5,0.3,0.", "GRID,6,,2.,0.3,0.1", "CBAR,1,1,1,2,0.,0.,1.", "CBAR,2,1,2,3,0.,0.,1.",
    "CBAR,3,1,4,5,0.,0.,1."]


def with_card(tmp_path, lines):
    """The first 8 frequencies of the deck ``lines`` with one more card, written as ``name``."""
    return lambda card, name: freqs(read_component(deck(tmp_path, "\n".join(lines + [card]),
                                                        name=name)), 8)


def test_rbar_is_one_rigid_constraint_whichever_six_components_are_independent(tmp_path):
    """Two cantilevered beams joined by a rigid bar 3 -> 4 (offset in y): RBAR with GA's six
    independent, with three at each end (CNA 123, CNB 456), RBAR1 and RBE2 give one model; CMB
    = 123 (rotations of GB free) is RBE2 CM = 123, a ball joint."""
    lines = [*TWO_CANTILEVERS, "CBAR,4,1,5,6,0.,0.,1."]
    f = with_card(tmp_path, lines)

    ref = f("RBE2,9,3,123456,4", "rbe2.bdf")
    np.testing.assert_allclose(f("RBAR,9,3,4,123456,,,123456", "a.bdf"), ref, rtol=1e-9)
    np.testing.assert_allclose(f("RBAR,9,3,4,123,456,456,123", "b.bdf"), ref, rtol=1e-9)
    np.testing.assert_allclose(f("RBAR,9,4,3,123456", "c.bdf"), ref, rtol=1e-9)  # CM blank
    np.testing.assert_allclose(f("RBAR1,9,3,4,123456", "d.bdf"), ref, rtol=1e-9)
    ball = f("RBE2,9,3,123,4", "ball.bdf")
    assert ball[0] < 0.999 * ref[0]
    np.testing.assert_allclose(f("RBAR,9,3,4,123456,,,123", "e.bdf"), ball, rtol=1e-9)
    # both ends in turned CD frames, each triple split between independent and dependent
    # components (1246 at GA, 35 at GB): the two ends' rows refer to each other
    lines[:] = [ln.replace("GRID,3,,1.,0.,0.", "GRID,3,,1.,0.,0.,7").replace(
        "GRID,4,,1.,0.3,0.", "GRID,4,,1.,0.3,0.,8") for ln in lines]
    lines += ["CORD2R,7,,0.,0.,0.,0.3,0.4,0.87", ",1.,0.2,0.", "CORD2R,8,,0.,0.,0.,0.,0.,1.",
              ",0.6,0.8,0."]
    turned = f("RBE2,9,3,123456,4", "rbe2t.bdf")
    np.testing.assert_allclose(f("RBAR,9,3,4,1246,35", "split.bdf"), turned, rtol=1e-9)
    np.testing.assert_allclose(f("RBAR,9,3,4,12345,6", "split2.bdf"), turned, rtol=1e-9)
    with pytest.raises(fe.ModelError, match=r"RBAR 9: CNA = 123 and CNB = blank must name six"):
        f("RBAR,9,3,4,123,,,123", "g.bdf")
    with pytest.raises(fe.ModelError, match=r"RBAR 9: the independent components .* do not "
                                            r"determine"):
        f("RBAR,9,3,4,456,456,123,123", "h.bdf")


def test_rbe1_is_the_rigid_body_its_six_independent_components_fix(tmp_path):
    """RBE1 over the same two cantilevers: GA's six independent is the RBE2; split between the
    GRIDs (123 at 3, 456 at 4) it is RBAR's split; a third GRID (6, the far tip) made dependent
    too is RBE2 3 -> 4, 6. Bad components are errors naming it."""
    lines = [*TWO_CANTILEVERS, "CONM2,7,6,,0.2"]
    f = with_card(tmp_path, lines)

    ref = f("RBE2,9,3,123456,4", "rbe2.bdf")
    np.testing.assert_allclose(f("RBE1,9,3,123456\n,UM,4,123456", "a.bdf"), ref, rtol=1e-9)
    np.testing.assert_allclose(f("RBE1,9,3,123,4,456\n,UM,3,456,4,123", "b.bdf"), ref, rtol=1e-9)
    np.testing.assert_allclose(f("RBE1,9,3,123456\n,UM,4,123456,6,123456", "c.bdf"),
                               f("RBE2,9,3,123456,4,6", "rbe2c.bdf"), rtol=1e-9)
    with pytest.raises(fe.ModelError, match=r"RBE1 9: the independent components 123 must be "
                                            r"six together"):
        f("RBE1,9,3,123\n,UM,4,123456", "d.bdf")
    with pytest.raises(fe.ModelError, match=r"RBE1 9: component 4 of GRID 3 is both "
                                            r"independent and dependent"):
        f("RBE1,9,3,123456\n,UM,3,4,4,123456", "e.bdf")


def test_rbe1_of_many_dependent_grids_with_one_component_each_is_rbe2s(tmp_path):
    """20 dependent GRIDs each with CM = 1: the slots chosen group by group (3^20 choices were
    tried together, hours), the same model as the RBE2 of CM = 1."""
    lines = [f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9", "SPC1,1,123456,1",
             "GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "CBAR,1,1,1,2,0.,0.,1."]
    for i in range(20):
        lines += [f"GRID,{10 + i},,1.,{0.1 * (i + 1)},0.", f"CONM2,{100 + i},{10 + i},,0.1"]
    pairs = [f"{10 + i},1" for i in range(20)]  # three (GM, CM) pairs a line
    um = ["," + ("UM" if j == 0 else "") + "," + ",".join(pairs[j:j + 3])
          for j in range(0, 20, 3)]
    rbe1 = read_component(deck(tmp_path, "\n".join(lines + ["RBE1,9,2,123456", *um]),
                               name="a.bdf"))
    gm = [str(10 + i) for i in range(20)]  # five on the first line, eight on the others
    rbe2 = ["RBE2,9,2,1," + ",".join(gm[:5])] + ["," + ",".join(gm[j:j + 8])
                                                 for j in range(5, 20, 8)]
    rbe2 = read_component(deck(tmp_path, "\n".join(lines + rbe2), name="b.bdf"))
    assert rbe1.K.shape == rbe2.K.shape
    assert abs(rbe1.K - rbe2.K).max() <= 1e-12 * abs(rbe2.K).max()
    assert abs(rbe1.M - rbe2.M).max() <= 1e-12 * abs(rbe2.M).max()


def test_rbe1_slots_of_grids_that_share_triples_are_chosen_together(tmp_path):
    """GRIDs 1-3 each with independent and dependent components in one turned triple: their
    rows reach each other's slots. With two more dependent GRIDs of CM = 12 (243 choices, made
    group by group) the slots must still be chosen with each other's rows in view (judged
    alone, the blocks picked a singular whole: 'cannot be solved for'). The mass of GRIDs 6, 7
    along their free z makes the two models differ only there."""
    rng = np.random.default_rng(0)
    for _ in range(34):  # (the frames of a case that once failed)
        a, b, a2, b2 = (rng.normal(size=3) for _ in range(4))
    f = lambda v: ",".join(f"{x:.3f}" for x in v)  # noqa: E731
    lines = [f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9",
             f"CORD2R,5,,0.,0.,0.,{f(a)}\n,{f(b)}", f"CORD2R,6,,0.,0.,0.,{f(a2)}\n,{f(b2)}",
             "GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.,5", "GRID,3,,0.,1.,0.3,6",
             "GRID,4,,1.,1.,0.", "GRID,5,,2.,1.,1.", "GRID,6,,0.,2.,1.", "GRID,7,,2.,0.,-1.",
             "GRID,8,,3.,3.,3.", "CBAR,1,1,8,1,0.,0.,1.", "SPC1,1,123456,8"]
    lines += [f"CONM2,{100 + g},{g},,1.0" for g in range(1, 8)]
    rbe1 = ["RBE1,9,1,2456,2,1,3,1", ",UM,1,13,2,23,3,23"]
    few = read_component(deck(tmp_path, "\n".join(lines + rbe1 + [",,4,123,5,123",
                                                                  "CONM2,200,6,,1.",
                                                                  "CONM2,201,7,,1."]),
                              name="few.bdf"))
    many = read_component(deck(tmp_path, "\n".join(lines + rbe1 + [",,4,123,5,123,6,12",
                                                                   ",,7,12"]), name="many.bdf"))
    f_few, f_many = freqs(few, 3), freqs(many, 3)
    assert np.all(np.isfinite(f_many)) and np.all(f_many > 0) and np.all(f_few > 0)


def _dmig(name, entries, ifo=6):
    """A DMIG in free field: header and one column card per (grid, comp, row grid, comp, v)."""
    lines = [f"DMIG,{name},0,{ifo},1,0"]
    lines += [f"DMIG,{name},{gj},{cj},,{gi},{ci},{v!r}" for gj, cj, gi, ci, v in entries]
    return "\n".join(lines)


def test_k2gg_and_m2gg_add_dmig_matrices_as_nastran(tmp_path):
    """A cantilever with a tip spring and tip mass given as CELAS2 + CONM2, or as DMIGs picked
    by K2GG (factors, two names) and M2GG: one model. The tip GRID's CD frame is turned, the
    DMIG components are in it (as the CELAS2's); M2GG is not scaled by WTMASS, CM2 scales it."""
    k, m = 2.0e3, 0.05
    turned = "CORD2R,7,,0.,0.,0.,0.,0.,1.\n,0.,1.,0."  # x' = basic y
    base = cantilever(n=6).replace("GRID,7,,1.0,0.,0.", "GRID,7,,1.0,0.,0.,7") + "\n" + turned
    ref = deck(tmp_path, base + f"\nCELAS2,90,{k},7,1\nCONM2,91,7,,{m / 0.5}\nPARAM,WTMASS,0.5",
               name="ref.bdf")
    dmigs = "\n".join([_dmig("KA", [(7, 1, 7, 1, 2 * k)]), _dmig("KB", [(7, 1, 7, 1, 0.5 * k)]),
                        _dmig("MT", [(7, c, 7, c, m / 2) for c in (1, 2, 3)])])
    case = "SPC = 1\nK2GG = 0.25*KA, KB\nM2GG = MT\n"
    via = deck(tmp_path, base + "\n" + dmigs + "\nPARAM,WTMASS,0.5\nPARAM,CM2,2.", case=case,
               name="dmig.bdf")
    f_ref, f_via = freqs(read_component(ref), 8), freqs(read_component(via), 8)
    np.testing.assert_allclose(f_via, f_ref, rtol=1e-9)
    assert f_ref[0] < 0.99 * freqs(read_component(deck(tmp_path, base, name="bare.bdf")), 1)[0]


@pytest.mark.parametrize("bulk, case, match", [
    (_dmig("KA", [(7, 1, 7, 1, 1.0)]), "K2GG = KZ\n", r"K2GG KZ: no DMIG named KZ \(DMIGs: KA\)"),
    (_dmig("KA", [(7, 1, 7, 1, 1.0)], ifo=1), "K2GG = KA\n", r"DMIG KA: IFO = 1: K2GG takes a "
                                                                r"symmetric matrix"),
    (_dmig("KA", [(7, 0, 7, 0, 1.0)]), "K2GG = KA\n", r"DMIG KA: GRID 7 component 0"),
    (_dmig("KA", [(99, 1, 99, 1, 1.0)]), "K2GG = KA\n", r"DMIG KA: .*99"),
    (_dmig("KA", [(7, 1, 7, 1, 1.0)]) + "\nPARAM,CK1,2.", "K2GG = KA\n",
     r"PARAM CK1: a scale factor on the structure's matrix"),
    (_dmig("KA", [(7, 1, 7, 1, 1.0)]), "K2GG = KA + KB\n", r"case control K2GG: 'KA \+ KB'"),
    # an indefinite stiffness or mass: AUTOSPC took a negative DOF for one without stiffness,
    # the eigensolve dropped the negative eigenvalue of a negative mass (both exit 0)
    (_dmig("KA", [(7, 2, 7, 2, -2.e9)]), "K2GG = KA\n",
     r"the stiffness of DOF uy of grid 7 is negative \(-.*\): the stiffness matrix is indefinite"),
    (_dmig("KA", [(7, 1, 7, 1, 1.e3), (7, 1, 7, 2, 1.e9)]), "K2GG = KA\n",
     r"the stiffness of grid 7's translations is negative along"),
    (_dmig("MA", [(7, 2, 7, 2, -5.)]), "M2GG = MA\n",
     r"the mass of DOF uy of grid 7 is negative \(-.*\): the mass matrix is indefinite"),
])
def test_bad_direct_input_matrices_are_errors_naming_them(tmp_path, bulk, case, match):
    with pytest.raises(fe.ModelError, match=match):
        read_component(deck(tmp_path, cantilever(n=6) + "\n" + bulk, case="SPC = 1\n" + case))


def test_a_dmig_no_k2gg_selects_is_left_out_with_a_warning(tmp_path):
    comp = read_component(deck(tmp_path, cantilever(n=6) + "\n" + _dmig("KA", [(7, 1, 7, 1, 1e9)])))
    bare = read_component(deck(tmp_path, cantilever(n=6), name="b.bdf"))
    np.testing.assert_allclose(freqs(comp, 4), freqs(bare, 4), rtol=1e-12)
    assert any("DMIG KA: no K2GG or M2GG selects it" in w for w in comp.notes["warnings"])


def test_mat1_fills_the_third_constant_from_any_two(tmp_path):
    # E and G given: torsion uses G, bending E: the same model as E and NU
    a = read_component(deck(tmp_path, cantilever(n=3).replace(f"MAT1,1,{E},,{NU}",
                                                             f"MAT1,1,{E},{G!r},"), name="a.bdf"))
    b = read_component(deck(tmp_path, cantilever(n=3), name="b.bdf"))
    np.testing.assert_allclose(freqs(a, 6), freqs(b, 6), rtol=1e-9)


# -- files: free/small/large field, INCLUDE, bulk only ----------------------------------------------------
def test_large_field_include_and_bulk_only_decks_read_the_same(tmp_path):
    small = deck(tmp_path, cantilever(n=4), name="s.bdf")
    grids = "\n".join(f"GRID*   {i + 1:>16d}{'':16s}{i / 4:16.8e}{0.0:16.8e}\n*       {0.0:16.8e}"
                      for i in range(5))
    rest = "\n".join(ln for ln in cantilever(n=4).splitlines() if not ln.startswith("GRID"))
    inc = deck(tmp_path, f"INCLUDE 'grids.inc'\n{rest}", name="i.dat", files={"grids.inc": grids})
    deck(tmp_path, cantilever(n=4), name="b.blk", exec_case=False)
    (tmp_path / "h.nas").write_text("BEGIN BULK\n" + (tmp_path / "b.blk").read_text())
    f = freqs(read_component(small), 6)
    np.testing.assert_allclose(freqs(read_component(inc), 6), f, rtol=1e-12)
    for name in ("b.blk", "h.nas"):  # bulk data only, with or without a BEGIN BULK line
        toml = tmp_path / "b.toml"
        toml.write_text(f'nastran = {{ file = "{name}", spc = 1 }}\n')
        np.testing.assert_allclose(freqs(read_component(toml), 6), f, rtol=1e-12)


# -- a deck as a component of a system -----------------------------------------------------------------------
def test_component_file_over_a_deck_names_nodes_by_grid_and_joins_a_system(tmp_path, capsys):
    for k, arm in enumerate(("a", "b")):
        bulk = cantilever(n=4).replace("SPC1,1,123456,1", "")
        bulk = "\n".join(f"GRID,{i + 1},,{k + i / 4},0.,0." if ln.startswith("GRID") else ln
                         for i, ln in enumerate(ln for ln in bulk.splitlines()))
        grids = [ln for ln in bulk.splitlines() if ln.startswith("GRID")]
        other = [ln for ln in bulk.splitlines() if not ln.startswith("GRID")]
        bulk = "\n".join(other + [f"GRID,{i + 1},,{k + i / 4},0.,0." for i in range(len(grids))])
        deck(tmp_path, bulk, name=f"{arm}.bdf", case="")
        (tmp_path / f"{arm}.toml").write_text(textwrap.dedent(f"""\
            nastran = "{arm}.bdf"
            [[connection]]
            name = "root"
            grid = 1
            [[connection]]
            name = "tip"
            grid = 5
            [[mass]]
            grid = 3
            mass = 0.5
            """))
    (tmp_path / "system.toml").write_text(textwrap.dedent("""\
        name = "two_arms"
        components = { a = "a.toml", b = "b.toml" }
        [[joint]]
        a = "a.tip"
        b = "b.root"
        axis = [0, 0, 1]
        articulation = "elbow"
        release = ["rz"]
        [[input]]
        name = "torque"
        loads = [{ at = "a.tip", dof = "rz", value = 1.0 }, { at = "b.root", dof = "rz", value = -1.0 }]
        [[output]]
        name = "tip_y"
        at = "b.grid:5"
        dof = "uy"
        """))
    comp = read_component(tmp_path / "b.toml")
    assert comp.nodes[comp.connection("root").node].tolist() == [1.0, 0.0, 0.0]
    assert comp.mass_properties()["mass"] == pytest.approx(RHO * 1e-4 + 0.5)
    code = main(["modes", str(tmp_path / "system.toml"), "--at", "elbow=30", "--count", "10",
                 "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["rigid_body_modes"] == 7  # 6 free + the released elbow


# -- bad input -------------------------------------------------------------------------------------------------
BAD = {
    "unsupported card": ("CQUAD8,7,1,1,2,3,4", "CQUAD8 7"),
    "card pyNastran does not know": ("CFOO,5,1,2", "CFOO 5: card CFOO is not supported"),
    "unsupported property": ("PSHEAR,9,1,0.1\nCQUAD4,8,9,1,2,3,4", "CQUAD4 8: property 9 is "
                             "a PSHEAR"),
    "missing property": ("CBAR,7,42,1,2,0.,0.,1.", "CBAR 7: property 42 does not exist"),
    "missing material": ("PBAR,3,77,1.e-4,1.e-9,1.e-9,1.e-9\nCBAR,7,3,1,2,0.,0.,1.",
                         "material 77 does not exist"),
    "missing coordinate system": ("GRID,50,8,0.,0.,0.\nCONM2,9,50,,1.", "GRID 50: CP = 8"),
    "missing include": ("INCLUDE 'nothere.inc'", "INCLUDE file"),
    "duplicate ID": ("GRID,2,,9.,9.,9.", "GRID 2: duplicate ID"),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_deck_exits_2_naming_file_and_item_and_writes_nothing(tmp_path, capsys, case):
    card, expect = BAD[case]
    p = deck(tmp_path, cantilever(n=3) + "\n" + card)
    before = sorted(tmp_path.iterdir())
    code = main(["modes", str(p), "--count", "3", "--json"])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith(f"epa: error: {p}: ") and expect in err, err
    assert "Traceback" not in err and len(err.splitlines()) == 1
    assert sorted(tmp_path.iterdir()) == before


def test_rigid_plate_on_springs_carries_nastran_lumped_shell_mass(tmp_path):
    """A plate tied by one RBE2 to a GRID with a plunge and a pitch spring: two modes, fixed by
    the plate's point masses (the lumped shell mass), not by its continuous inertia."""
    t, k = 0.01, 1.0e5
    bulk = [f"MAT1,1,{E},,{NU},{RHO}", f"PSHELL,1,1,{t},1,,1", "SPC1,1,1246,100",
            "GRID,100,,0.,0.,0.", f"CELAS2,1,{k},100,3", f"CELAS2,2,{k},100,5"]
    xs, ys = [0.0, 0.5, 1.0], [0.0, 1.0, 2.0]
    ids = {(i, j): 1 + i + 3 * j for i in range(3) for j in range(3)}
    bulk += [f"GRID,{ids[i, j]},,{xs[i]},{ys[j]},0." for (i, j) in ids]
    bulk += [f"CQUAD4,{10 + i + 2 * j},1,{ids[i, j]},{ids[i + 1, j]},{ids[i + 1, j + 1]},"
             f"{ids[i, j + 1]}" for i in range(2) for j in range(2)]
    bulk += ["RBE2,50,100,123456,1,2,3,4,5\n,6,7,8,9"]
    comp = read_component(deck(tmp_path, "\n".join(bulk)))
    w = np.outer([0.25, 0.5, 0.25], [0.5, 1.0, 0.5]) * RHO * t  # node shares: (x, y)
    x = np.array(xs)[:, None] * np.ones((1, 3))
    m, S, J = w.sum(), (w * x).sum(), (w * x**2).sum()
    Md = np.array([[m, -S], [-S, J]])  # uz and ry of GRID 100: uz = -theta_y x
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(Md, k * np.eye(2))).real)
    np.testing.assert_allclose(freqs(comp, 2), np.sqrt(w2) / (2 * np.pi), rtol=1e-9)


def test_grdpnt_gives_the_rigid_body_mass_matrix_about_that_grid(tmp_path, capsys):
    bulk = cantilever(n=4, extra="PARAM,GRDPNT,3\nCONM2,9,5,,2.,0.,0.1,0.2\n,0.3,,0.4,,,0.5")
    p = deck(tmp_path, bulk, case="")
    assert main(["modes", str(p), "--count", "8", "--json"]) == 0
    r = json.loads(capsys.readouterr()[0])
    comp = read_component(p)
    R = comp.rigid_body_vectors(origin=comp.nodes[comp.node_of_id(3)])
    assert r["mass_properties"]["reference_grid"] == 3
    np.testing.assert_allclose(r["mass_properties"]["MO"], R.T @ comp.M @ R, atol=1e-12)
    # PARAM,WTMASS scales the analysis mass, not the GPWG's figures (Nastran prints weights)
    p = deck(tmp_path, bulk + "\nPARAM,WTMASS,0.5", case="")
    assert main(["modes", str(p), "--count", "8", "--json"]) == 0
    w = json.loads(capsys.readouterr()[0])
    assert w["mass"] == pytest.approx(0.5 * r["mass"], rel=1e-12)
    assert w["mass_properties"]["wtmass"] == 0.5 and "wtmass" not in r["mass_properties"]
    for key in ("mass", "MO", "inertia", "center_of_mass"):
        np.testing.assert_allclose(w["mass_properties"][key], r["mass_properties"][key],
                                   rtol=1e-12, atol=1e-14)


def test_conm1_is_its_lower_triangle_made_symmetric(tmp_path):
    """CONM1 gives M11, M21, M22, ..., M66: pyNastran holds that triangle only, and its
    couplings arrived at half value (a 2 kg mass 0.5 m above its GRID had two spurious modes)."""
    base = "PBUSH,1,K,1.e5,1.e5,1.e5,1.e3,1.e3,1.e3\nGRID,1,,0.,0.,0.\nCBUSH,1,1,1,,,,,0\n"
    one = read_component(deck(tmp_path, base + "CONM1,2,1,0,2.0,0.0,2.0,0.0,0.0,\n"
                                               ",2.0,0.0,-1.0,0.0,0.5,1.0,0.0,0.0,\n"
                                               ",0.0,0.5,0.0,0.0,0.0,0.0,0.0,0.0",
                              case="", name="c1.bdf"))
    two = read_component(deck(tmp_path, base + "CONM2,2,1,0,2.0,0.0,0.0,0.5", case="",
                              name="c2.bdf"))
    np.testing.assert_allclose(one.M.toarray(), two.M.toarray(), atol=1e-15)
    np.testing.assert_allclose(freqs(one, 3), freqs(two, 3), rtol=1e-12)


def _hex20(offset, corners):
    """A CHEXA20's GRIDs (corners, then the midsides of edges 1-2, 2-3, 3-4, 4-1, 1-5, ..., 8-5)
    and its card."""
    c = np.asarray(corners, float)
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6),
             (6, 7), (7, 4)]
    X = np.vstack([c, [(c[a] + c[b]) / 2 for a, b in edges]])
    grids = [f"GRID,{offset + i + 1},,{x:.6f},{y:.6f},{z:.6f}" for i, (x, y, z) in enumerate(X)]
    ids = [str(offset + i + 1) for i in range(20)]
    card = (f"CHEXA,{offset + 1},1,{','.join(ids[:6])},\n,{','.join(ids[6:14])},\n"
            f",{','.join(ids[14:])}")
    return grids, card


def test_quadratic_solid_lumped_mass_is_cell_by_cell(tmp_path):
    """HRZ was scaled over the whole PSOLID block: a cube and a frustum in one block exchanged
    mass (+0.20% and -0.38% of their own). Each cell keeps its own mass, nothing on its corners
    and equal twelfths on its mid-side GRIDs, as MSC's CHEXA20."""
    cube = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1),
            (0, 1, 1)]
    frustum = [(3, 0, 0), (4, 0, 0), (4, 1, 0), (3, 1, 0), (3.3, 0.3, 1), (3.7, 0.3, 1),
               (3.7, 0.7, 1), (3.3, 0.7, 1)]
    g1, c1 = _hex20(0, cube)
    g2, c2 = _hex20(100, frustum)
    bulk = "\n".join([*g1, *g2, c1, c2, "PSOLID,1,1", "MAT1,1,7.e10,,0.3,1000."])
    comp = read_component(deck(tmp_path, bulk, case=""))
    ids = list(comp.node_ids)
    d = comp.M.diagonal()
    for offset, volume in ((0, 1.0), (100, (1 + 0.16 + 0.4) / 3)):
        cell = [d[comp.dofs[ids.index(offset + i + 1), 0]] for i in range(20)]
        assert sum(cell) == pytest.approx(1000.0 * volume, rel=1e-12)
        np.testing.assert_allclose(cell[:8], 0.0, atol=1e-12)
        np.testing.assert_allclose(cell[8:], 1000.0 * volume / 12.0, rtol=1e-12)


def test_pbeam_end_b_nsm_and_an_explicit_zero_nsi_count(tmp_path):
    """NSM(B) was ignored (end A's alone) and NSI(B) = 0.0 taken for blank (NSI(A) instead)."""
    bulk = ["MAT1,1,7.e10,,0.3,2700.", "GRID,1,,0.,0.,0.", "GRID,2,,2.,0.,0.",
            "CBEAM,1,1,1,2,0.,1.,0.",
            "PBEAM,1,1,.001,2.e-7,5.e-7,,3.e-7,.5\n,,,,,,,,\n,YES,1.,.001,2.e-7,5.e-7,,3.e-7,1.5"
            "\n,0.,0.,,,,,,\n,,,,,.02,0.0"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case=""))
    d = comp.M.diagonal()
    ux = d[comp.dofs[:, 0]].sum()
    rx = d[comp.dofs[:, 3]].sum()
    assert ux == pytest.approx((2700.0 * 0.001 + 1.0) * 2.0, rel=1e-12)  # mean NSM 1.0 kg/m
    assert rx == pytest.approx((2700.0 * 7.e-7 + 0.01) * 2.0, rel=1e-12)  # mean NSI 0.01


def test_a_grounded_cbush_without_cid_and_unequal_k_says_which_frame(tmp_path, capsys):
    """Nastran asks for a CID when GA and GB coincide or GB is blank; ours takes the basic
    axes, now with a warning where the K terms differ (the frame then matters)."""
    bulk = "PBUSH,1,K,1.e5,2.e5,1.e5,1.e3,1.e3,1.e3\nGRID,1,,0.,0.,0.\nCBUSH,1,1,1\n" \
           "CONM2,2,1,,2.0"
    code = main(["modes", str(deck(tmp_path, bulk, case="")), "--count", "3", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "CBUSH 1: GA and GB coincide (or GB is blank) and CID is blank" in err
    f = json.loads(out)["frequencies_hz"]
    np.testing.assert_allclose(f, np.sqrt(np.array([1e5, 1e5, 2e5]) / 2.0) / (2 * np.pi),
                               rtol=1e-12)
    iso = "PBUSH,1,K,1.e5,1.e5,1.e5,1.e3,1.e3,1.e3\nGRID,1,,0.,0.,0.\nCBUSH,1,1,1\nCONM2,2,1,,2.0"
    assert main(["modes", str(deck(tmp_path, iso, case="", name="i.bdf")), "--count", "3"]) == 0
    assert "CBUSH" not in capsys.readouterr().err


# -- GRDSET, case control PARAMs, AUTOSPC NO, corner thicknesses ------------------------------------
def test_grdset_fills_only_blank_grid_fields_and_an_explicit_0_is_kept(tmp_path):
    """Nastran: GRDSET's CP, CD and PS fill the GRID fields left blank; an explicit 0 is the
    basic system, PS = 0 no permanent constraint. pyNastran reads a blank CP/CD as 0: an
    explicit 0 took GRDSET's frame (exit 0, the wrong modes), and PS = 0 was an error."""
    base = cantilever(n=4)
    shift = "CORD2R,9,,0.5,0.,0.,0.5,0.,1.\n,1.5,0.,0."  # basic moved by 0.5 along x
    cp0 = re.sub(r"GRID,([1-4]),,", r"GRID,\1,0,", base) + "\nGRDSET,,9\n" + shift
    cp_ref = base.replace("GRID,5,,", "GRID,5,9,") + "\n" + shift
    a = read_component(deck(tmp_path, cp0, name="cp0.bdf"))
    np.testing.assert_allclose(a.nodes[:5, 0], [0.0, 0.25, 0.5, 0.75, 1.5])
    np.testing.assert_allclose(freqs(a, 6), freqs(read_component(
        deck(tmp_path, cp_ref, name="cp_ref.bdf")), 6), rtol=1e-10)
    # CD: frame 9's axis 2 is basic z; the tip's SPC on component 2 is basic y in CD 0
    turn = "CORD2R,9,,0.,0.,0.,1.,0.,0.\n,0.,1.,0.\nSPC1,1,2,5"
    cd0 = re.sub(r"(GRID,\d,,[\d.]+,0\.,0\.)", r"\1,0", base) + "\nGRDSET,,,,,,9\n" + turn
    cd_ref = base + "\n" + turn
    np.testing.assert_allclose(freqs(read_component(deck(tmp_path, cd0, name="cd0.bdf")), 6),
                               freqs(read_component(deck(tmp_path, cd_ref, name="cd.bdf")), 6),
                               rtol=1e-10)
    # PS = 0 on GRID 5 drops GRDSET's 3456 there
    ps0 = base.replace("GRID,5,,1.0,0.,0.", "GRID,5,,1.0,0.,0.,,0") + "\nGRDSET,,,,,,,3456"
    ps_ref = re.sub(r"(GRID,[1-4],,[\d.]+,0\.,0\.)", r"\1,,3456", base)
    c = read_component(deck(tmp_path, ps0, name="ps0.bdf"))
    assert c.n == 3 * 2 + 6  # GRIDs 2-4: ux, uy (GRID 1 clamped); GRID 5: all six
    np.testing.assert_allclose(freqs(c, 6), freqs(read_component(
        deck(tmp_path, ps_ref, name="ps.bdf")), 6), rtol=1e-10)


def test_case_control_params_apply_as_bulk_ones_and_override_them_with_a_warning(tmp_path):
    """A PARAM above BEGIN BULK was ignored (COUPMASS: lumped; WTMASS: unscaled, exit 0)."""
    bulk = cantilever()
    coup = read_component(deck(tmp_path, bulk, case="SPC = 1\nPARAM,COUPMASS,1\n",
                               name="cc.bdf"))
    ref = read_component(deck(tmp_path, bulk + "\nPARAM,COUPMASS,1", name="bulk.bdf"))
    assert coup.notes["nastran"]["mass"] == "consistent"
    np.testing.assert_allclose(freqs(coup, 6), freqs(ref, 6), rtol=1e-12)
    # the subcase's PARAM over the global case control one over the bulk data one
    case = "PARAM,WTMASS,0.25\nPARAM,FOO,3\nSUBCASE 1\n  SPC = 1\n  PARAM,WTMASS,0.5\n"
    w = read_component(deck(tmp_path, bulk + "\nPARAM,COUPMASS,1\nPARAM,WTMASS,2.",
                            case=case, name="w.bdf"))
    assert w.notes["nastran"]["wtmass"] == 0.5
    np.testing.assert_allclose(freqs(w, 6), np.sqrt(2.0) * freqs(ref, 6), rtol=1e-12)
    assert f"{tmp_path / 'w.bdf'}: PARAM WTMASS is 0.5 in the case control and 2.0 in the bulk " \
        "data: the case control's is used (as Nastran does for the subcase)" in \
        w.notes["warnings"]
    assert w.notes["nastran"]["ignored_params"] == ["FOO"]


def test_autospc_no_with_dofs_without_stiffness_or_mass_is_an_error_naming_them(tmp_path):
    """PARAM,AUTOSPC,NO and K6ROT = 0: the drilling rotations have no stiffness (and no mass
    in Nastran's shells): zero frequencies, max residual 1.0, exit 0. With K6ROT > 0 the same
    plate reads, its modes those of AUTOSPC YES."""
    bulk, _ = plate_bulk(n=2, extra="PARAM,COUPMASS,1\nPARAM,AUTOSPC,NO")
    with pytest.raises(fe.ModelError, match=r"PARAM AUTOSPC NO: 6 DOFs have neither stiffness "
                       r"nor mass \(GRID 4: rz; GRID 5: rz; GRID 6: rz; GRID 7: rz; GRID 8: rz; "
                       r"GRID 9: rz\): K - lambda M is singular"):
        read_component(deck(tmp_path, bulk + "\nPARAM,K6ROT,0.", name="k0.bdf"))
    yes, _ = plate_bulk(n=2, extra="PARAM,COUPMASS,1")
    np.testing.assert_allclose(freqs(read_component(deck(tmp_path, bulk, name="no.bdf")), 6),
                               freqs(read_component(deck(tmp_path, yes, name="yes.bdf")), 6),
                               rtol=1e-10)


def test_equal_corner_thicknesses_are_the_pshell_of_that_thickness(tmp_path):
    """T1 = ... = T4 = 0.02 over a PSHELL of 0.01 with NSM: the PSHELL of 0.02, the NSM
    unscaled (the matrices to round-off)."""
    bulk, _ = plate_bulk(n=2, extra="PARAM,COUPMASS,1", pshell="PSHELL,1,1,{t},1,,1,,3.")
    quads = [f"CQUAD4,{k},1" for k in range(1, 5)]
    corner = bulk
    for q in quads:
        line = next(ln for ln in bulk.splitlines() if ln.startswith(q + ","))
        corner = corner.replace(line, line + ",,\n,,,0.02,0.02,0.02,0.02")
    a = read_component(deck(tmp_path, corner, name="a.bdf"))
    b = read_component(deck(tmp_path, plate_bulk(n=2, t=0.02, extra="PARAM,COUPMASS,1",
                                                 pshell="PSHELL,1,1,{t},1,,1,,3.")[0],
                            name="b.bdf"))
    for A, B in ((a.K, b.K), (a.M, b.M)):
        assert abs(A - B).max() <= 1e-12 * abs(B).max()
    # T blank on the PSHELL, as Nastran allows where every element gives its corners
    blank = read_component(deck(tmp_path, corner.replace("PSHELL,1,1,0.01,1", "PSHELL,1,1,,1"),
                                name="c.bdf"))
    for A, B in ((blank.K, b.K), (blank.M, b.M)):
        assert abs(A - B).max() <= 1e-12 * abs(B).max()
    # (CQUAD4 4, the last card, without its corners)
    missing = corner.replace("PSHELL,1,1,0.01,1", "PSHELL,1,1,,1").rsplit(
        ",,\n,,,0.02,0.02,0.02,0.02", 1)[0]
    with pytest.raises(fe.ModelError, match=r"CQUAD4 4: PSHELL 1 has T blank: the element must "
                                            r"give every corner thickness T1..T4"):
        read_component(deck(tmp_path, missing, name="d.bdf"))


def tapered_strip(tmp_path, nx, name, lumped=False):
    """A cantilever strip 0.5 x 0.05 m whose thickness falls linearly from 10 to 4 mm along x,
    nx x 2 CQUAD4s with their corner thicknesses (NSM 2 kg/m^2)."""
    L, b, ny = 0.5, 0.05, 2
    lines = [f"MAT1,1,{E},,{NU},{RHO}", "PSHELL,1,1,0.01,1,,1,,2.", "SPC1,1,123456,1,THRU,"
             f"{ny + 1}"] + ([] if lumped else ["PARAM,COUPMASS,1"])
    gid = lambda i, j: i * (ny + 1) + j + 1  # noqa: E731
    th = lambda i: 0.010 - 0.006 * i / nx  # noqa: E731
    lines += [f"GRID,{gid(i, j)},,{L * i / nx!r},{b * j / ny!r},0." for i in range(nx + 1)
              for j in range(ny + 1)]
    e = 1
    for i in range(nx):
        for j in range(ny):
            lines.append(f"CQUAD4,{e},1,{gid(i, j)},{gid(i + 1, j)},{gid(i + 1, j + 1)},"
                         f"{gid(i, j + 1)},,\n,,,{th(i)!r},{th(i + 1)!r},{th(i + 1)!r},{th(i)!r}")
            e += 1
    return read_component(deck(tmp_path, "\n".join(lines), name=name))


def test_corner_thicknesses_are_interpolated_over_the_element(tmp_path):
    """Nastran interpolates T1..T4 (the mean, constant over each element, was used): the mass
    is rho int t dA + NSM A exactly (lumped and consistent); the tapered strip's first mode is
    within 5e-3 of the 64-element mesh's on 8 elements and 1e-3 on 16 (its bending at second
    order or better: the QUAD4's residual flexibility takes the centre's t^3), and its in-plane
    mode converges at second order."""
    for lumped in (False, True):
        c = tapered_strip(tmp_path, 4, f"m{lumped}.bdf", lumped)
        want = RHO * 0.007 * 0.5 * 0.05 + 2.0 * 0.5 * 0.05
        assert c.mass_properties()["mass"] == pytest.approx(want, rel=1e-12)
    ref = freqs(tapered_strip(tmp_path, 64, "ref.bdf"), 3)
    err = [np.abs(freqs(tapered_strip(tmp_path, n, f"s{n}.bdf"), 3) / ref - 1) for n in (8, 16)]
    assert err[0][0] < 5e-3 and err[1][0] < 1e-3  # bending: t^3 at the Gauss points
    assert err[0][0] / err[1][0] > 3.0
    assert err[0][1] / err[1][1] > 3.0  # the in-plane mode, 2 elements across: O(h^2)


def test_cbush1d_is_an_axial_spring_along_its_grids_or_its_cid(tmp_path):
    """A mass on a skew CBUSH1D from the clamped GRID 1 is the mass on a massless CROD of the
    same axial stiffness (J = 0); a grounded CBUSH1D along CID 5's x axis (turned 30 deg about
    z) gives sqrt(k / m) along that axis and AUTOSPC takes the other two directions."""
    k, m = 3.0e4, 1.5
    grids = f"GRID,1,,0.,0.,0.\nGRID,2,,0.4,0.3,1.2\nCONM2,5,2,,{m}\nSPC1,1,123456,1\n"
    L = np.sqrt(0.4**2 + 0.3**2 + 1.2**2)
    bush = read_component(deck(tmp_path, grids + f"CBUSH1D,7,8,1,2\nPBUSH1D,8,{k!r}",
                               name="b.bdf"))
    rod = read_component(deck(tmp_path, grids + f"CROD,7,8,1,2\nPROD,8,9,{k * L / E!r}\n"
                              f"MAT1,9,{E},,{NU}", name="r.bdf"))
    assert bush.n == rod.n == 1
    np.testing.assert_allclose(bush.K.toarray(), rod.K.toarray(), rtol=1e-12)
    np.testing.assert_allclose(freqs(bush, 1), np.sqrt(k / m) / (2 * np.pi), rtol=1e-10)
    turned = (f"CORD2R,5,,0.,0.,0.,0.,0.,1.\n,{COS30},{SIN30},0.\nGRID,1,,0.,0.,0.\n"
              f"CONM2,2,1,,{m}\nCBUSH1D,7,8,1,,5\nPBUSH1D,8,{k},20.\n")
    comp = read_component(deck(tmp_path, turned, case="", name="t.bdf"))
    assert comp.n == 1
    np.testing.assert_allclose(freqs(comp, 1), np.sqrt(k / m) / (2 * np.pi), rtol=1e-10)
    Phi = comp.T @ modes(comp.K, comp.M, 1).Phi
    np.testing.assert_allclose(np.abs(Phi[:3, 0]) / np.linalg.norm(Phi[:3, 0]),
                               [COS30, SIN30, 0.0], atol=1e-12)
    assert any("PBUSH1D C of CBUSH1D 7 left out" in w for w in comp.notes["warnings"])


@pytest.mark.parametrize(("cards", "match"), [
    ("CBUSH1D,7,8,1,2\nPBUSH1D,8,1.e4,,2.", r"PBUSH1D 8: M = 2.0: a bushing mass"),
    ("CBUSH1D,7,8,1,2\nPBUSH1D,8,-1.e4", r"PBUSH1D 8: K must be a finite number >= 0"),
    ("CBUSH1D,7,8,1,3\nPBUSH1D,8,1.e4", r"CBUSH1D 7: GA and GB coincide .* give a CID"),
    ("CBUSH1D,7,8,1,2,0\nPBUSH1D,8,1.e4", r"CBUSH1D 7: CID = 0: its x axis is not along GA-GB"),
    ("CBUSH1D,7,9,1,2\nPBUSH1D,8,1.e4", r"CBUSH1D 7: property 9 does not exist"),
])
def test_bad_cbush1d_is_an_error_naming_it(tmp_path, cards, match):
    bulk = "GRID,1,,0.,0.,0.\nGRID,2,,0.,1.,0.\nGRID,3,,0.,0.,0.\nCONM2,5,2,,1.\n" + cards
    with pytest.raises(fe.ModelError, match=match):
        read_component(deck(tmp_path, bulk, case=""))


def test_viscous_dampers_are_left_out_of_k_and_m_with_a_warning(tmp_path):
    base = cantilever(n=4)
    plain = read_component(deck(tmp_path, base, name="p.bdf"))
    damped = read_component(deck(tmp_path, base + "\nCDAMP2,50,3.,5,3\nCVISC,51,52,2,5\n"
                                 "PVISC,52,1.,2.\nCDAMP1,53,54,5,1,0\nPDAMP,54,4.", name="d.bdf"))
    assert abs(damped.K - plain.K).max() == 0 and abs(damped.M - plain.M).max() == 0
    warned = [w for w in damped.notes["warnings"] if "dampers left out" in w]
    assert len(warned) == 1 and all(s in warned[0] for s in ("CDAMP1 53", "CDAMP2 50", "CVISC 51"))
    assert damped.notes["nastran"]["dampers_left_out"] == {"CDAMP1": [53], "CDAMP2": [50],
                                                           "CVISC": [51]}


@pytest.mark.parametrize("card", ["CBAR", "CBEAM"])
def test_a_product_of_inertia_turns_the_bar_to_its_principal_axes(tmp_path, card):
    """A 60 x 20 mm rectangle whose long side is turned 25 deg from the element y axis towards
    z: its I1 = int y^2, I2 = int z^2, I12 = int y z by Green's theorem in the element axes give
    the bar of the rectangle's own I's with v turned 25 deg (v = basic z: element y = basic z,
    z = basic -y)."""
    b, h, phi = 0.06, 0.02, np.radians(25.0)
    c, s = np.cos(phi), np.sin(phi)
    corners = [(-b / 2, -h / 2), (b / 2, -h / 2), (b / 2, h / 2), (-b / 2, h / 2)]
    A, _, _, I1, I2, I12 = _polygon([(c * y - s * z, s * y + c * z) for y, z in corners])
    assert I12 > 0
    J = 1e-8
    prop = "PBAR" if card == "CBAR" else "PBEAM"
    # (PBAR: I12 after K1, K2 on the third line)
    tilted = f"{prop},1,1,{A!r},{I1!r},{I2!r}," + (f"{J!r}\n,,,,,,,,\n,,,{I12!r}"
                                                   if card == "CBAR" else f"{I12!r},{J!r}")
    own = f"{prop},1,1,{A!r},{b**3 * h / 12!r},{b * h**3 / 12!r}," + (
        f"{J!r}" if card == "CBAR" else f"0.,{J!r}")
    v = f"0.,{-s!r},{c!r}"  # y' = c y + s z = c basic z - s basic y
    ours = read_component(deck(tmp_path, cantilever(n=8, prop=tilted, card=card), name="t.bdf"))
    ref = read_component(deck(tmp_path, cantilever(n=8, prop=own, card=card, x_fields=v),
                              name="r.bdf"))
    np.testing.assert_allclose(ours.K.toarray(), ref.K.toarray(), rtol=1e-10,
                               atol=1e-10 * abs(ref.K).max())
    np.testing.assert_allclose(freqs(ours, 6), freqs(ref, 6), rtol=1e-10)
    # the weak axis z' = -s y + c z (basic -c y - s z) bends first
    first = modes(ours.K, ours.M, 1).Phi[:, 0].reshape(-1, 6)[:, 1:3]
    tip = first[-1] / np.linalg.norm(first[-1])
    assert abs(tip @ [-c, -s]) == pytest.approx(1.0, abs=1e-8)


@pytest.mark.parametrize(("prop", "match"), [
    ("PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9\n,,,,,,,,\n,,,3.e-9",
     r"CBAR 1: its property has I1 I2 = .* <= I12"),
    # (Nastran ignores a PBAR's K1, K2 where I12 != 0; a PBEAM keeps them)
    ("PBEAM,1,1,1.e-4,2.e-9,3.e-9,1.e-9,4.e-9\n,,,,,,,,\n,0.8,0.5",
     r"CBEAM 1: I12 != 0 with different shear areas"),
])
def test_a_bad_product_of_inertia_is_an_error(tmp_path, prop, match):
    card = "CBEAM" if prop.startswith("PBEAM") else "CBAR"
    with pytest.raises(fe.ModelError, match=match):
        read_component(deck(tmp_path, cantilever(n=2, prop=prop, card=card)))


def test_pbar_k1_k2_are_ignored_where_i12_is_given_as_nastran_does(tmp_path):
    shear = "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9\n,,,,,,,,\n,0.8,0.5,1.e-9"
    none = "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9\n,,,,,,,,\n,,,1.e-9"
    a = read_component(deck(tmp_path, cantilever(n=4, prop=shear), name="a.bdf"))
    b = read_component(deck(tmp_path, cantilever(n=4, prop=none), name="b.bdf"))
    assert abs(a.K - b.K).max() == 0.0


def test_rrod_makes_the_component_it_names_dependent(tmp_path):
    """RROD CMB = 1 with an SPC on component 2 of its GRID (the best-conditioned slot was taken
    as dependent: a false 'dependent and fixed' error), and two RRODs naming components 1 and
    2 of one GRID (a false 'already dependent'): each the model of stiff massless CRODs."""
    tip = ["GRID,20,,1.3,0.4,0.1", "CONM2,21,20,,0.2", "CELAS2,22,50.,20,1", "CELAS2,23,50.,20,3",
           "GRID,30,,1.0,-0.3,0.2", "CELAS2,24,50.,30,2", "CELAS2,25,50.,30,3"]

    def f(cards, name):
        comp = read_component(deck(tmp_path, cantilever(n=6) + "\n" + "\n".join(tip + cards),
                                   name=name))
        return freqs(comp, 6)

    def rigid(rods, name):
        """The stiff rods' frequencies at E and 10 E extrapolated to a rigid rod (the penalty
        error falls as 1 / E)."""
        f1, f2 = (f([*rods, "PROD,31,9,1.e-4", f"MAT1,9,{e},,0.3"], f"{name}{e}.bdf")
                  for e in (2.5e11, 2.5e12))
        return f2 + (f2 - f1) / 9.0

    crod = rigid(["CROD,40,31,7,20", "SPC1,1,2,20"], "c1")
    np.testing.assert_allclose(f(["RROD,40,7,20,,1", "SPC1,1,2,20"], "r1.bdf"), crod, rtol=1e-7)
    two = rigid(["CROD,40,31,7,20", "CROD,41,31,4,20"], "c2")
    np.testing.assert_allclose(f(["RROD,40,7,20,,1", "RROD,41,4,20,,2"], "r2.bdf"), two,
                               rtol=1e-7)


def test_round_off_on_a_node_without_rotational_stiffness_is_autospc_not_an_error(tmp_path):
    """A rod through GRID 1 on an RBE2 arm along its own line: GRID 1's rotations carry no
    stiffness, only round-off of either sign (-1.1e-10 beside 7e7): AUTOSPC removes them (it
    was taken for a negative stiffness, or left a 7e-6 Hz mode); the mass on springs is 1 kg +
    half the rod's (lumped, through the arm) on 1e5 N/m."""
    bulk = """\
    GRID,1,,0.,0.,0.
    GRID,2,,0.13,-0.41,0.29
    GRID,3,,0.2301,-0.7257,0.5133
    RBE2,9,1,123456,2
    CROD,5,5,2,3
    PROD,5,1,0.0001
    MAT1,1,70000000000.,,0.3,2700.
    CONM2,7,1,,1.
    SPC1,1,123456,3
    CELAS2,11,100000.,1,1
    CELAS2,12,100000.,1,2
    CELAS2,13,100000.,1,3
    """
    comp = read_component(deck(tmp_path, bulk))
    L = np.linalg.norm([0.1001, -0.3157, 0.2233])
    m = 1.0 + 0.5 * 2700.0 * 1e-4 * L
    f = freqs(comp, 3)
    np.testing.assert_allclose(f[:2], np.sqrt(1e5 / m) / (2 * np.pi), rtol=1e-9)
    np.testing.assert_allclose(f[2], np.sqrt((1e5 + 7e10 * 1e-4 / L) / m) / (2 * np.pi),
                               rtol=1e-9)


def test_i12_with_a_pin_flag_on_one_transverse_direction_is_an_error(tmp_path):
    # (the release is in the element's y-z axes, the turned bar's are its principal ones)
    prop = "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9\n,,,,,,,,\n,,,1.e-9"
    text = cantilever(n=3, prop=prop).replace("CBAR,2,1,2,3,0.,0.,1.", "CBAR,2,1,2,3,0.,0.,1.\n,2")
    with pytest.raises(fe.ModelError, match=r"CBAR 2: I12 != 0 with pin flags PA releasing 2 or "
                                            r"3 alone"):
        read_component(deck(tmp_path, text))


@pytest.mark.parametrize(("card", "match"), [
    ("CDAMP2,50,3.,99,3", r"CDAMP2 50: .*99"),
    ("CDAMP1,50,54,5,1,0", r"CDAMP1 50: property 54 does not exist"),
    ("CVISC,51,52,2,5\nPDAMP,52,4.", r"CVISC 51: property 52 is a PDAMP"),
])
def test_a_damper_left_out_still_names_what_exists(tmp_path, card, match):
    with pytest.raises(fe.ModelError, match=match):
        read_component(deck(tmp_path, cantilever(n=4) + "\n" + card))


def test_a_soft_hinge_beside_stiff_translations_is_kept(tmp_path):
    """A CBUSH of 1e12 N/m and 1e-2 N m/rad to ground under a CONM2 (1 kg, 1e-4 kg m^2): the
    hinge's rotations are no round-off (1e-14 of the translations) and keep their modes,
    sqrt(1e-2 / 1e-4) / 2 pi, as Nastran's AUTOSPC (a ratio within the 3x3 block) keeps them."""
    bulk = """\
    GRID,1,,0.,0.,0.
    CONM2,2,1,,1.
    ,1.e-4,,1.e-4,,,1.e-4
    CBUSH,3,4,1,,,,,0
    PBUSH,4,K,1.e12,1.e12,1.e12,1.e-2,1.e-2,1.e-2
    """
    comp = read_component(deck(tmp_path, bulk, case=""))
    assert comp.n == 6
    np.testing.assert_allclose(freqs(comp, 3), np.sqrt(1e-2 / 1e-4) / (2 * np.pi), rtol=1e-9)


@pytest.mark.parametrize("card", ["SUPORT,7,123456", "SUPORT1,1,7,123456",
                                  "DESVAR,1,T,0.1,0.01,1.0", "LSEQ,1,2,3\nFORCE,3,2,0,1.,1.",
                                  "DMI,WKK,0,2,1,0,,2,2\nDMI,WKK,1,1,1.0,2.0"])
def test_cards_without_a_part_in_k_and_m_are_listed_as_ignored(tmp_path, card):
    """SUPORT (SOL 103's rigid-body reference DOFs) and design-optimisation cards were errors."""
    plain = read_component(deck(tmp_path, cantilever(n=6), name="p.bdf"))
    comp = read_component(deck(tmp_path, cantilever(n=6) + "\n" + card, name="c.bdf"))
    assert abs(comp.K - plain.K).max() == 0 and abs(comp.M - plain.M).max() == 0
    assert card.split(",")[0] in comp.notes["nastran"]["ignored_cards"]


def test_a_pshell_without_mid3_has_no_physical_shear_flexibility_as_nastrans(tmp_path):
    """MID3 blank is Nastran's 'no transverse shear flexibility': a thick plate (t/L = 0.1)
    bends as with a MID3 a million times stiffer in shear (the QUAD4's residual bending
    flexibility only), and stiffer than with MID3 = MID2."""
    blank = read_component(deck(tmp_path, plate_bulk(t=0.1, pshell="PSHELL,1,1,{t},1")[0],
                                name="b.bdf"))
    stiff = read_component(deck(tmp_path, plate_bulk(t=0.1, pshell="PSHELL,1,1,{t},1,,2")[0]
                                + f"\nMAT1,2,{E * 1e6},,{NU}", name="s.bdf"))
    mid2 = read_component(deck(tmp_path, plate_bulk(t=0.1)[0], name="m.bdf"))
    assert not any("MID3" in w for w in blank.notes.get("warnings", []))
    np.testing.assert_allclose(freqs(blank, 4), freqs(stiff, 4), rtol=1e-5)
    assert np.all(freqs(mid2, 3) < (1 - 5e-3) * freqs(blank, 3))  # (mode 4: in-plane)


@pytest.mark.parametrize("scale", [1.0, 1e6])
def test_autospc_keeps_genuine_rotations_whatever_the_units(tmp_path, scale):
    """A 40 nm silicon wire 5 um long in metres: its rotations' stiffness is 1e-15 of its
    translations' (a length squared), and a node-level round-off test removed them (29.6 MHz
    for 1.9 MHz); judged against the size of the terms each diagonal sums, it is no round-off.
    The same wire in micrometres (kg, s) gives the same frequencies."""
    d, L, n = 40e-9 * scale, 5e-6 * scale, 10
    A, I = np.pi * d**2 / 4, np.pi * d**4 / 64
    Es, rho = 1.7e11 / scale, 2330.0 / scale**3  # (N/um^2 and kg/um^3 in micrometres)
    lines = [f"MAT1,1,{Es!r},,0.28,{rho!r}", f"PBAR,1,1,{A!r},{I!r},{I!r},{2 * I!r}",
             "SPC1,1,123456,1", "PARAM,COUPMASS,1"]
    lines += [f"GRID,{i + 1},,{L * i / n!r},0.,0." for i in range(n + 1)]
    lines += [f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1." for i in range(n)]
    comp = read_component(deck(tmp_path, "\n".join(lines)))
    assert comp.n == 6 * n
    f = freqs(comp, 2)  # (consistent units: kg, s and metres or micrometres)
    f_eb = 1.8751**2 / (2 * np.pi * 5e-6**2) * np.sqrt(1.7e11 * np.pi * 40e-9**4 / 64
                                                        / (2330.0 * np.pi * 40e-9**2 / 4))
    assert f[0] == pytest.approx(f_eb, rel=1e-3)


@pytest.mark.parametrize("d", [10.0, 20000.0])
def test_round_off_of_a_rigid_arm_in_millimetres_is_autospc(tmp_path, d):
    """A CROD on a skew line, its far GRID the RBE2 arm of a mass d mm further along it (mm, N,
    t): the mass's rotations carry only round-off (eps k d^2, either sign): AUTOSPC's (it was
    'the stiffness of DOF ry of grid 3 is negative (-3.4e-11)'), the mass's axial mode left."""
    e = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)
    x2, x3 = 1000.0 * e, (1000.0 + d) * e
    bulk = f"""\
    GRID,1,,0.,0.,0.
    GRID,2,,{x2[0]!r},{x2[1]!r},{x2[2]!r}
    GRID,3,,{x3[0]!r},{x3[1]!r},{x3[2]!r}
    CROD,1,1,1,2
    PROD,1,1,100.,0.
    MAT1,1,2.1e5,,0.3,0.
    RBE2,2,3,123456,2
    CONM2,3,3,,0.001
    SPC1,1,123456,1
    """
    comp = read_component(deck(tmp_path, bulk))
    assert comp.n == 1
    np.testing.assert_allclose(freqs(comp, 1), np.sqrt(2.1e5 * 100.0 / 1000.0 / 0.001)
                               / (2 * np.pi), rtol=1e-9)


def test_a_plate_on_soft_springs_to_ground_is_said_to_be_grounded(tmp_path, capsys):
    """A free plate hung on 50 N/m springs at its corners: the springs are 1e-6 of their rows
    and 1e-9 of the whole K, which the norm check took for round-off ('found 0 rigid-body
    modes where 6 were expected: a mechanism, a degenerate part, ...'); each row's check sees
    them. The suspension modes are the lowest six."""
    bulk, ids = plate_bulk(n=4, t=0.005)
    bulk = bulk.replace("SPC1,1,123456,1,THRU,5\n", "")
    springs = [f"CELAS2,{900 + 3 * k + c},50.,{g},{c + 1}"
               for k, g in enumerate((ids[0, 0], ids[0, -1], ids[-1, 0], ids[-1, -1]))
               for c in range(3)]
    path = deck(tmp_path, bulk + "\n" + "\n".join(springs), case="")
    code = main(["modes", str(path), "--count", "8"])
    err = capsys.readouterr().err
    assert code == 0
    assert "the stiffness restrains rigid-body motion" in err and "springs to ground" in err
    assert "where 6 were expected" not in err


# -- MSC's conventions found against its f06 files (f06 reference round 9) ------------------------
# MSC's test problem PT145 (a 15-degree swept wing as a stick: 10 CBARs in a turned CORD2R,
# GRID PS = 126 in it, CMASS2 on the pitch rotation, PARAM,COUPMASS,1, PBAR I2 blank, every
# CBAR with the old F flag 1 in field 9); its SOL 145 f06 (MSC 2020) prints these real modes
PT145_F06_HZ = [39.96147, 236.4137, 250.4423, 701.4011, 703.4198, 1153.105]
PT145 = """
GRID    1       1       .0      0.000   .0      1       126
GRID    2       1       .0      0.572   .0      1       126
GRID    3       1       .0      1.144   .0      1       126
GRID    4       1       .0      1.716   .0      1       126
GRID    5       1       .0      2.288   .0      1       126
GRID    6       1       .0      2.860   .0      1       126
GRID    7       1       .0      3.432   .0      1       126
GRID    8       1       .0      4.004   .0      1       126
GRID    9       1       .0      4.576   .0      1       126
GRID    10      1       .0      5.148   .0      1       126
GRID    11      1       .0      5.720   .0      1       126
CORD2R  1               .0      .0      .0      .0      .0      1.      +C1
+C1     .96593  -.25882 .0
SPC1    1       345     1
PBAR    1       1       7.175-2 9.83-6          36.8-6
MAT1    1       10.4+6  3.9+6           2.61-4
PARAM   COUPMASS1
"""


def pt145(mass_at_tip=1.4e-6):
    cbars = [f"CBAR    {i:<8d}1       {i:<8d}{i + 1:<8d}.0      .0      1.0     1"
             for i in range(1, 11)]
    cmass = [f"CMASS2  {i + 10:<8d}{2.8e-6 if i < 11 else mass_at_tip:<8.2g}{i:<8d}5"
             for i in range(2, 12)]
    return PT145 + "\n".join(cbars + cmass)


def test_cbar_coupled_mass_is_msc_s_on_its_pt145_stick_model(tmp_path, capsys):
    """MSC's CBAR coupled mass has no rotary inertia, bending or polar: with it PT145's modes
    were 1e-5 to 2.6e-4 off the f06; the old F flag in field 9 was an internal error (exit 3);
    I2 blank (0) refused, where MSC runs the bar without bending in that plane (PS holds it)."""
    p = deck(tmp_path, pt145())
    code = main(["modes", str(p), "--count", "6", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    got = json.loads(out)
    # (the f06's seven digits)
    np.testing.assert_allclose(got["frequencies_hz"], PT145_F06_HZ, rtol=6e-7)
    assert got["rigid_body_modes"] == 0
    # a turned CD frame's PS and SPC1 hold the wing: supported, no ground-check warning
    assert "restrains rigid-body motion" not in err, err
    assert got["supported"] is True


def test_field_9_of_a_cbar_takes_the_old_orientation_flag_as_msc_does(tmp_path, capsys):
    """F = 1 (X1-X3 a vector) and 2 (X1 a GRID) in the OFFT field mean OFFT = GGG; any other
    number is an error naming the CBAR."""
    base = cantilever(n=4)
    ref = freqs(read_component(deck(tmp_path, base, name="a.bdf")), 6)
    flagged = base.replace(",0.,0.,1.\n", ",0.,0.,1.,1\n").replace(",0.,0.,1.", ",0.,0.,1.,1")
    np.testing.assert_array_equal(freqs(read_component(deck(tmp_path, flagged, name="b.bdf")), 6),
                                  ref)
    bad = deck(tmp_path, base.replace(",0.,0.,1.", ",0.,0.,1.,7"), name="c.bdf")
    assert main(["modes", str(bad)]) == 2
    assert "CBAR 1: field 9 = 7: expected OFFT (GGG, BGG, ...) or the old orientation flag 1 " \
           "or 2" in capsys.readouterr().err


def test_a_pbar_without_bending_stiffness_in_one_plane_leaves_that_plane_to_the_supports(
        tmp_path):
    """I2 = 0: the bar bends in plane 1 only; with plane 2 held (PS) its modes are those of the
    bar with any I2 (the held DOFs never see it). A negative I is still an error."""
    held = "PARAM,AUTOSPC,YES\n"
    text = cantilever(n=6, prop="PBAR,1,1,1.e-4,2.e-9,0.,4.e-9")
    ps = "\n".join(f"GRID,{i + 1},,{i / 6},0.,0.,,26" for i in range(7))  # plane 2 held
    text = re.sub(r"GRID,[^\n]*", "", text).strip() + "\n" + ps + "\n" + held
    some = text.replace("PBAR,1,1,1.e-4,2.e-9,0.,4.e-9", "PBAR,1,1,1.e-4,2.e-9,7.e-9,4.e-9")
    np.testing.assert_allclose(freqs(read_component(deck(tmp_path, text, name="a.bdf")), 4),
                               freqs(read_component(deck(tmp_path, some, name="b.bdf")), 4),
                               rtol=1e-10)
    neg = text.replace("PBAR,1,1,1.e-4,2.e-9,0.,4.e-9", "PBAR,1,1,1.e-4,2.e-9,-1.e-9,4.e-9")
    with pytest.raises(fe.ModelError, match=r"CBAR 1: its property has I2 = -1e-09, must be >= 0"):
        read_component(deck(tmp_path, neg, name="c.bdf"))


def test_the_case_control_autospc_command_is_read(tmp_path):
    """``AUTOSPC = NO`` (MSC's case control command, beside PARAM,AUTOSPC): a GRID with a mass
    and no element keeps its DOFs and its 0 Hz mode (MSC's actuator deck: 0, 0.0795775,
    0.275664 Hz); the command was ignored and AUTOSPC removed them."""
    bulk = """
    GRID,1,,1.,0.,0.,,23456
    GRID,2,,2.,0.,0.,,23456
    GRID,3,,3.,0.,0.,,23456
    CELAS2,21,1.,1,1
    CELAS2,22,1.,1,1,2,1
    CONM2,31,1,,1.
    CONM2,32,2,,0.5
    CONM2,33,3,,0.4
    """
    f = freqs(read_component(deck(tmp_path, bulk, case="AUTOSPC = NO\n")), 3)
    k = np.array([[2.0, -1.0], [-1.0, 1.0]])
    s = np.diag(np.array([1.0, 0.5]) ** -0.5)
    w2 = np.linalg.eigvalsh(s @ k @ s)
    np.testing.assert_allclose(f[1:], np.sqrt(w2) / (2 * np.pi), rtol=1e-9)
    assert abs(f[0]) < 1e-6
    assert read_component(deck(tmp_path, bulk, case="AUTOSPC(PRINT) = YES\n",
                               name="y.bdf")).n == 2  # GRID 3 removed
    with pytest.raises(fe.ModelError, match=r"AUTOSPC \(case control\): must be YES or NO"):
        read_component(deck(tmp_path, bulk, case="AUTOSPC = MAYBE\n", name="z.bdf"))


def test_constraints_of_one_grid_in_a_turned_frame_are_their_union(tmp_path):
    """PS and SPC1 cards, or two SPC1s, on one GRID whose CD frame is turned: Nastran's s-set
    is their union (MSC's sbuckl2a: a spherical GRDSET CD with PS and SPC1s). Each card made
    its own equations and the two collided ('dependent' errors). The union of 1 and 3 in a
    frame turned about y is the plane y = 0 held, whatever the cards."""
    common = "\n".join(["CORD2R,5,,0.,0.,0.,0.7071068,0.,0.7071068", ",1.,0.,0.",
                         f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9",
                         "GRID,2,,1.,0.,0.", "GRID,3,,2.,0.,0.", "CBAR,1,1,1,2,0.,0.,1.",
                         "CBAR,2,1,2,3,0.,0.,1.", ""])
    one = freqs(read_component(deck(tmp_path, common + "GRID,1,,0.,0.,0.,5\nSPC1,1,13456,1",
                                    name="a.bdf")), 5)
    split = read_component(deck(tmp_path, common + "GRID,1,,0.,0.,0.,5,3\nSPC1,1,1456,1\n"
                                "SPC1,1,3,1", name="b.bdf"))
    np.testing.assert_allclose(freqs(split, 5), one, rtol=1e-10)
    assert split.supported
    basic = freqs(read_component(deck(tmp_path, common + "GRID,1,,0.,0.,0.\nSPC1,1,13456,1",
                                      name="c.bdf")), 5)
    np.testing.assert_allclose(one, basic, rtol=1e-10)


def test_an_undefined_mpc_set_of_the_case_control_is_a_warning_as_in_msc(tmp_path):
    """MSC runs a deck whose case control selects an MPC set it lacks (UWM 2047: none
    applied; a Patran export); a component file's ``mpc = ID`` is still an error."""
    text = cantilever(n=4)
    ref = freqs(read_component(deck(tmp_path, text, name="a.bdf")), 4)
    comp = read_component(deck(tmp_path, text, case="SPC = 1\nMPC = 77\n", name="b.bdf"))
    np.testing.assert_array_equal(freqs(comp, 4), ref)
    assert any("MPC = 77 (case control): the deck has no MPC or MPCADD of that ID" in w
               for w in comp.notes["warnings"])
    toml = tmp_path / "c.toml"
    toml.write_text('nastran = { file = "a.bdf", mpc = 77 }\n')
    with pytest.raises(fe.ModelError, match=r"nastran.mpc = 77"):
        read_component(toml)


def test_corner_thicknesses_of_zero_taper_a_plate_as_msc_s_do(tmp_path):
    """Ti = 0 at some corners (a wing plate tapered to its edges): Nastran's Ti >= 0, the
    thickness bilinear over the element (MSC's HA145E: its GPWG mass is that of t = 0 there).
    The mass of a square with T = 0, 0, t, t is rho t A / 2; all corners 0 is an error."""
    t = 0.01
    bulk = "\n".join([f"MAT1,1,{E},,{NU},{RHO}", f"PSHELL,1,1,{t},1,,1", "GRID,1,,0.,0.,0.",
                      "GRID,2,,1.,0.,0.", "GRID,3,,1.,1.,0.", "GRID,4,,0.,1.,0.",
                      "CQUAD4,1,1,1,2,3,4,,", f",,,0.,0.,{t},{t}"])
    comp = read_component(deck(tmp_path, bulk, case=""))
    assert comp.mass_properties()["mass"] == pytest.approx(RHO * t / 2, rel=1e-12)
    with pytest.raises(fe.ModelError, match=r"corner thicknesses T1..T4 = \[0.0, 0.0, 0.0, "
                                            r"0.0\] must be >= 0, not all 0"):
        read_component(deck(tmp_path, bulk.replace(f",,,0.,0.,{t},{t}", ",,,0.,0.,0.,0."),
                            case="", name="z.bdf"))


def test_a_fluid_grid_is_named_as_one(tmp_path):
    with pytest.raises(fe.ModelError, match=r"GRID 2: CD = -1: a fluid GRID"):
        read_component(deck(tmp_path, cantilever(n=2).replace("GRID,2,,0.5,0.,0.",
                                                              "GRID,2,,0.5,0.,0.,-1")))


# -- the analysis set: ASET/ASET1, OMIT/OMIT1 (Guyan reduction, as Nastran's) ------------------
def _guyan(K, M, a):
    """Dense static condensation onto the DOFs ``a``: the reference."""
    K, M = K.toarray(), M.toarray()
    o = np.setdiff1d(np.arange(len(K)), a)
    G = np.zeros((len(K), len(a)))
    G[a, np.arange(len(a))] = 1.0
    G[o] = -np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, a)])
    return G.T @ K @ G, G.T @ M @ G


def test_aset_reduces_the_deck_to_its_analysis_set_as_nastran_does(tmp_path, capsys):
    """With ASET1 Nastran's modes are those of the model condensed statically onto the a-set
    (Guyan): the same here as a dense condensation of the full model's K and M (MSC's HA145E
    plate wing: its 15 modes on 37 DOFs identical to a hand reduction); OMIT1 of the rest gives
    the same; mass properties and rigid-body motions are kept exactly (a free beam)."""
    import scipy.linalg as sla

    free = cantilever(n=8, extra="PARAM,COUPMASS,1", card="CBEAM",
                      prop="PBEAM,1,1,1.e-4,2.e-9,3.e-9,,4.e-9\n,,,,,,,,\n,0.,0.").replace(
        "SPC1,1,123456,1\n", "")
    full = read_component(deck(tmp_path, free, case="", name="full.bdf"))
    grids = [1, 3, 5, 7, 9]
    a = np.sort(np.concatenate([full.dofs[full.node_of_id(g)] for g in grids]))
    Kr, Mr = _guyan(full.K, full.M, a)
    sigma = -1e3  # (shift-inverted: K is singular, free-free)
    theta = sla.eigh(Mr, Kr - sigma * Mr, eigvals_only=True)[::-1]
    w2 = sigma + 1.0 / theta[theta > 1e-12 * theta.max()]
    ref = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    reduced = read_component(deck(tmp_path, free + "\nASET1,123456,1,3,5,7,9", case="",
                                  name="aset.bdf"))
    assert reduced.n == len(a) == 30
    assert reduced.notes["nastran"]["analysis_set"]["o_set_dofs"] == full.n - 30
    got = modes(reduced.K, reduced.M, 16)
    assert got.n_rigid == 6
    np.testing.assert_allclose(got.frequencies_hz[6:], ref[6:16], rtol=1e-9)
    for k in ("mass", "center"):
        np.testing.assert_allclose(reduced.mass_properties()[k], full.mass_properties()[k],
                                   rtol=1e-12)
    np.testing.assert_allclose(reduced.mass_properties()["inertia"],
                               full.mass_properties()["inertia"], rtol=1e-10, atol=1e-14)
    omit = read_component(deck(tmp_path, free + "\nOMIT1,123456,2,4,6,8", case="",
                               name="omit.bdf"))
    np.testing.assert_allclose(modes(omit.K, omit.M, 16).frequencies_hz[6:],
                               got.frequencies_hz[6:], rtol=1e-10)
    # a mode shape at an omitted GRID is the static response to the kept ones (T = T G)
    u = (reduced.T @ got.Phi[:, 6]).reshape(-1, 6)
    assert np.abs(u[reduced.node_of_id(2)]).max() > 0
    code = main(["modes", str(tmp_path / "aset.bdf"), "--count", "8", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["dofs"] == 30 and out["nastran"]["analysis_set"]["a_set_dofs"] == 30


def test_analysis_set_errors_name_the_card(tmp_path):
    """A fixed DOF in the a-set, a DOF in both sets, an omitted mechanism: errors as
    Nastran's, naming the card and GRID."""
    clamped = cantilever(n=4)
    with pytest.raises(fe.ModelError, match=r"ASET1 \(GRID 1\): component 1 of GRID 1 is fixed"):
        read_component(deck(tmp_path, clamped + "\nASET1,1,1,3", name="a.bdf"))
    with pytest.raises(fe.ModelError, match=r"OMIT1 \(GRID 3\): a DOF of ASET1 \(GRID 3\) is "
                                            r"omitted here too"):
        read_component(deck(tmp_path, clamped + "\nASET1,3,3,5\nOMIT1,3,3", name="b.bdf"))
    free = clamped.replace("SPC1,1,123456,1\n", "")
    with pytest.raises(fe.ModelError, match=r"ASET1: the stiffness of the DOFs left out of the "
                                            r"analysis set .* is singular"):
        read_component(deck(tmp_path, free + "\nASET1,3,3,5", case="", name="c.bdf"))
    with pytest.raises(fe.ModelError, match=r"OMIT1: the analysis set is empty"):
        read_component(deck(tmp_path, clamped + "\nOMIT1,123456,2,THRU,5", name="d.bdf"))
    import os

    sysconf = os.sysconf  # (a machine of 4 KiB: the dense condensation cannot fit)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "sysconf", lambda name: 1 if name == "SC_PHYS_PAGES"
                   else 4096 if name == "SC_PAGE_SIZE" else sysconf(name))
        with pytest.raises(fe.ModelError, match=r"ASET1: the condensation onto 12 a-set DOFs "
                                                r"of a \d+-DOF model needs about"):
            read_component(deck(tmp_path, clamped + "\nASET1,123456,3,5", name="f.bdf"))
    # a GRID no element touches is not in the model (AUTOSPC's): its DOFs are no part of a set
    idle = read_component(deck(tmp_path, clamped + "\nGRID,9,,5.,0.,0.\nASET1,123456,9\n"
                                                   "ASET1,3,5", name="e.bdf"))
    assert idle.n == 1


def test_a_single_aset_component_of_a_grid_whose_cd_axes_lie_along_basic_ones(tmp_path):
    """ASET1 component 1 of the tip GRID whose CD frame has x along basic y (z along z) is the
    basic component 2 (an exit 2 had refused it: Dakota's MSC cropped-wing deck, Nastran
    reference round 11); in a frame turned 30 deg a single component is still an error."""
    clamped = cantilever(n=4)
    basic = read_component(deck(tmp_path, clamped + "\nASET1,123456,3\nASET1,2,5", name="b.bdf"))
    frame = "CORD2R,7,,0.,0.,0.,0.,0.,1.\n,0.,1.,0."
    turned = clamped.replace("GRID,5,,1.0,0.,0.", "GRID,5,,1.0,0.,0.,7")
    assert turned != clamped
    cd = read_component(deck(tmp_path, turned + f"\n{frame}\nASET1,123456,3\nASET1,1,5",
                             name="c.bdf"))
    assert cd.n == basic.n == 7
    np.testing.assert_allclose(freqs(cd, 4), freqs(basic, 4), rtol=1e-10)
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    skew = f"CORD2R,7,,0.,0.,0.,0.,0.,1.\n,{c!r},{s!r},0."
    with pytest.raises(fe.ModelError, match=r"ASET1 \(GRID 5\): components 1 of a GRID whose "
                                            r"CD frame is turned: .*single ones of a frame whose "
                                            r"axes lie along the basic ones"):
        read_component(deck(tmp_path, turned + f"\n{skew}\nASET1,123456,3\nASET1,1,5",
                            name="s.bdf"))


def test_a_connection_of_a_component_with_an_aset_stays_in_its_analysis_set(tmp_path):
    """A superelement's exterior DOFs are in its a-set: a component file's connection GRID
    keeps its six DOFs (so a joint ties them, not their static interpolation)."""
    free = cantilever(n=4).replace("SPC1,1,123456,1\n", "") + "\nASET1,123456,1,3"
    deck(tmp_path, free, case="", name="arm.bdf")
    toml = tmp_path / "arm.toml"
    toml.write_text('nastran = "arm.bdf"\n[[connection]]\nname = "tip"\ngrid = 5\n')
    comp = read_component(toml)
    assert comp.n == 18 and comp.notes["nastran"]["analysis_set"]["connection_dofs_added"] == 6
    assert np.all(comp.dofs[comp.node_of_id(5)] >= 0)


# MSC 2013's SOL 103 f06 of a Patran export (zhaowei0566/ExportNastranKM, test_1/test_case):
# four CBARs of a PBARL BAR 0.1 x 0.1 along y, a CONM2 with I11 at the middle, GRDSET PS 1256,
# COUPMASS 1; its case control selects SPC = 2, which the deck lacks (UWM 2053: none applied),
# and its PARAM EXTOUT MATRIXPCH is a value pyNastran's list lacks. Flexible modes (Hz):
MSC_PBARL_BAR_HZ = [21.14057, 21.35569, 128.7332, 129.7476, 437.1801, 438.2013, 1258.988,
                    1259.566]
MSC_PBARL_BAR_DECK = """\
SOL 103
CEND
SUBCASE 1
   METHOD = 113
   SPC = 2
BEGIN BULK
PARAM,EXTOUT,matrixpch
GRDSET,,,,,,,1256
PARAM    POST    0
PARAM   COUPMASS 1
EIGR     113    GIV                             20
         MASS
PBARL    1       1               BAR
        .1      .1       0.
CBAR     1       1       1       2       0.      0.     1.
CBAR     2       1       2       3       0.      0.     1.
CBAR     3       1       3       4       0.      0.     1.
CBAR     4       1       4       5       0.      0.     1.
CONM2    6       3       0      1080.    0.      0.      0.
        1728.    0.      0.      0.      0.      0.
MAT1*    1              7.+10           2.69231+10      .3
*       2700.
GRID     1               0.     -2.      0.
GRID     2               0.     -1.      0.
GRID     3               0.      0.      0.
GRID     4               0.     1.       0.
GRID     5               0.     2.       0.
SUPORT,3,34
ENDDATA
"""


def test_pbarl_bar_shear_undefined_spc_set_and_a_param_pynastran_refuses_as_mscs(tmp_path,
                                                                                  capsys):
    """MSC's f06 of a PBARL BAR beam: its modes to 1.5e-6 (2 rigid, those GRDSET's PS leaves),
    with K1 = K2 = 5/6 (0.85 moved them by 1e-4, none by 1%) and no warning of it; the case
    control's undefined SPC set is a warning and no SPC, as MSC's UWM 2053; PARAM EXTOUT's
    MSC value, which pyNastran's list lacks, a warning (it had stopped the deck)."""
    path = tmp_path / "test_case.bdf"
    path.write_text(MSC_PBARL_BAR_DECK)
    assert main(["modes", str(path), "--count", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["rigid_body_modes"] == 2
    np.testing.assert_allclose(out["frequencies_hz"][2:], MSC_PBARL_BAR_HZ, rtol=2e-6)
    said = "\n".join(out["warnings"])
    assert "SPC = 2 (case control): the deck has no SPC, SPC1 or SPCADD of that ID" in said
    assert "PARAM EXTOUT: pyNastran does not take its value" in said
    assert "shear factor" not in said and "mechanism" not in said, said
    assert "the supports leave 2 rigid-body motion(s) free" in said
    # a component file's spc = 2 asks for it by name: still an error
    (tmp_path / "c.toml").write_text('nastran = { file = "test_case.bdf", spc = 2 }\n')
    with pytest.raises(fe.ModelError, match=r"nastran.spc = 2: the deck .* has no SPC"):
        read_component(tmp_path / "c.toml")


def test_a_mat1_of_e_and_g_whose_implied_nu_is_out_of_range_reads_under_bars(tmp_path):
    """MSC runs a MAT1 of E and G only whose implied NU = E / 2G - 1 is 1.66 under CBARs (its
    mAEWing1 model: 30 modes within 5e-7 of its f06 once read); bars use E and G, so the
    deck gives the same matrices as with any NU beside that G. Under a shell it is an error."""
    E_, G_ = 6.66e6, 1.252e6
    bar = cantilever(n=4).replace(f"MAT1,1,{E},,{NU},{RHO}", f"MAT1,1,{E_},{G_},,{RHO}")
    comp = read_component(deck(tmp_path, bar, name="eg.bdf"))
    ref = read_component(deck(tmp_path, bar.replace(f"{G_},,", f"{G_},0.3,"), name="r.bdf"))
    assert abs(comp.K - ref.K).max() <= 1e-12 * abs(ref.K).max()
    assert abs(comp.M - ref.M).max() == 0.0
    plate = plate_bulk(n=2)[0].replace(f"MAT1,1,{E},,{NU},{RHO}", f"MAT1,1,{E_},{G_},,{RHO}")
    with pytest.raises(fe.ModelError, match=r"MAT1 1: NU must lie in \(-1, 0.5\), got 1.6"):
        read_component(deck(tmp_path, plate, name="p.bdf"))


def _listed(capsys, path, *extra):
    assert main(["modes", str(path), "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_modes_of_a_deck_without_count_are_the_ones_its_eigrl_asks_for(tmp_path, capsys):
    """Without --count, ``epa modes DECK`` lists what the EIGRL the case control's METHOD
    selects asks for, as Nastran's f06 does (MSC's EIGRL table): the lowest ND, all in
    [V1, V2] where ND is blank, none below V1 (a free lumped beam's five rigid-body modes
    are out for V1 = 1 Hz); the frequencies are the same as those of a --count run."""
    n = 12
    lines = [f"MAT1,1,{E},,{NU},{RHO}", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9",
             "EIGRL,10,,,7", "EIGRL,11,1.,,4", "EIGRL,12,1.,1500.", "EIGR,13,LAN,,,,3"]
    lines += [f"GRID,{i + 1},,{i / n},0.,0." for i in range(n + 1)]
    lines += [f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1." for i in range(n)]
    bulk = "\n".join(lines)
    ref = np.array(_listed(capsys, deck(tmp_path, bulk, case="", name="ref.bdf"),
                           "--count", "40")["frequencies_hz"])
    assert np.all(ref[:5] == 0.0) and ref[5] > 1.0
    r = _listed(capsys, deck(tmp_path, bulk, case="METHOD = 10\n", name="nd.bdf"))
    assert r["modes_selected_by"] == "EIGRL 10 (ND = 7)"
    assert r["rigid_body_modes"] == 5 and np.allclose(r["frequencies_hz"], ref[:7], rtol=1e-9)
    r = _listed(capsys, deck(tmp_path, bulk, case="METHOD = 11\n", name="v1.bdf"))
    assert r["rigid_body_modes"] == 0 and np.allclose(r["frequencies_hz"], ref[5:9], rtol=1e-9)
    assert r["rigid_body_modes_of_model"] == 5  # (the model's, whatever the range lists)
    r = _listed(capsys, deck(tmp_path, bulk, case="METHOD = 12\n", name="range.bdf"))
    inside = ref[(ref >= 1.0) & (ref <= 1500.0)]
    assert len(inside) > 4 and np.allclose(r["frequencies_hz"], inside, rtol=1e-9)
    r = _listed(capsys, deck(tmp_path, bulk, case="METHOD = 13\n", name="eigr.bdf"))
    assert r["modes_selected_by"] == "EIGR 13 (LAN, ND = 3)" and len(r["frequencies_hz"]) == 3
    # --count overrides the deck; no METHOD: the default 20
    r = _listed(capsys, deck(tmp_path, bulk, case="METHOD = 10\n", name="c.bdf"), "--count", "8")
    assert len(r["frequencies_hz"]) == 8 and "modes_selected_by" not in r
    assert len(_listed(capsys, deck(tmp_path, bulk, case="", name="d.bdf"))["frequencies_hz"]) \
        == 20


def test_a_method_without_its_eigrl_is_a_warning_and_a_bad_eigrl_an_error(tmp_path, capsys):
    bulk = cantilever() + "\nEIGRL,10,5.,1.,3"
    r = _listed(capsys, deck(tmp_path, bulk, case="SPC = 1\nMETHOD = 7\n", name="w.bdf"))
    assert any("METHOD = 7 selects no EIGRL or EIGR 7" in w for w in r["warnings"])
    assert len(r["frequencies_hz"]) == 20
    code = main(["modes", str(deck(tmp_path, bulk, case="SPC = 1\nMETHOD = 10\n",
                                   name="e.bdf"))])
    err = capsys.readouterr().err
    assert code == 2 and "EIGRL 10" in err and "V1 < V2" in err


def test_a_card_whose_name_does_not_start_in_column_one_is_left_out_with_a_warning(tmp_path):
    """``  PARAM, POST,-1`` (as Mecway writes it) stopped the whole deck in pyNastran; MSC
    leaves such a card out (UWM 9994, its sorted bulk data lacks it) and runs: so here, with its
    continuation lines, in the main file and in an INCLUDE file, each named in a warning."""
    bulk = cantilever(n=2) + "\n  PARAM, POST,-1\nINCLUDE 'more.bdf'"
    more = "CONM2,30,3,,5.\n  CONM2,31,3,,7.,,,,,+C1\n+C1,1.,,1.,,,1."
    comp = read_component(deck(tmp_path, bulk, files={"more.bdf": more}))
    ref = read_component(deck(tmp_path, cantilever(n=2) + "\nCONM2,30,3,,5.", name="ref.bdf"))
    assert comp.mass_properties()["mass"] == pytest.approx(ref.mass_properties()["mass"])
    np.testing.assert_allclose(freqs(comp, 4), freqs(ref, 4), rtol=1e-12)
    said = [w for w in comp.notes["warnings"] if "does not start in column 1" in w]
    assert len(said) == 2, comp.notes["warnings"]
    assert any("m.bdf: line" in w and "'PARAM, POST,-1'" in w for w in said)
    assert any("INCLUDE more.bdf: line 2: 'CONM2,31" in w for w in said)


# MYSTRAN_Validation's nas_b30_tri3_nonuniform_stress (Mecway's deck, MSC 2024.2's f06, SUBCASE
# 1): 32 CTRIA3 membranes on a 1 x 1 square, t = 0.1, clamped along x = -0.5, pulled at x = 0.5
TRI3_GRIDS = [(-0.5, 0.0), (0.5, 0.0), (0.5, 1.0), (-0.5, 1.0), (0.0, 0.0), (0.5, 0.5), (0.0, 1.0),
              (-0.5, 0.5), (0.0, 0.5), (-0.25, 0.5), (0.0, 0.75), (-0.25, 1.0), (-0.5, 0.75),
              (-0.25, 0.75), (-0.25, 0.0), (0.0, 0.25), (-0.5, 0.25), (-0.25, 0.25), (0.25, 0.0),
              (0.5, 0.25), (0.25, 0.5), (0.25, 0.25), (0.25, 1.0), (0.5, 0.75), (0.25, 0.75)]
TRI3_CELLS = [(6, 25, 24), (21, 11, 25), (25, 7, 23), (24, 23, 3), (8, 14, 13), (10, 11, 14),
              (14, 7, 12), (13, 12, 4), (1, 18, 17), (15, 16, 18), (18, 9, 10), (17, 10, 8),
              (5, 22, 16), (19, 20, 22), (22, 6, 21), (16, 21, 9), (6, 21, 25), (21, 9, 11),
              (25, 11, 7), (24, 25, 23), (8, 10, 14), (10, 9, 11), (14, 11, 7), (13, 14, 12),
              (1, 15, 18), (15, 5, 16), (18, 16, 9), (17, 18, 10), (5, 19, 22), (19, 2, 20),
              (22, 20, 6), (16, 22, 21)]
TRI3_FORCES = {2: -26.041666667, 20: -93.75, 6: -156.25, 24: -218.75, 3: -130.20833333}
# the f06's displacements T1, T2, R3 of every free GRID
TRI3_MSC = {2: (-1.098624e-08, 2.0802e-08, 3.7376e-08), 3: (-5.168004e-08, 2.078975e-08, 3.818033e-08),
            5: (-5.362933e-09, 5.28961e-09, 2.297996e-08), 6: (-3.119434e-08, 2.01023e-08, 3.600241e-08),
            7: (-2.590472e-08, 4.546e-09, 2.052009e-08), 9: (-1.561189e-08, 5.335556e-09, 1.901553e-08),
            10: (-7.837478e-09, 1.306423e-09, 1.043916e-08), 11: (-2.078486e-08, 4.971225e-09, 2.054816e-08),
            12: (-1.287485e-08, 1.156627e-09, 7.113465e-09), 14: (-1.041896e-08, 1.212426e-09, 9.944282e-09),
            15: (-2.650411e-09, 1.352957e-09, 1.299287e-08), 16: (-1.046943e-08, 5.270717e-09, 2.048303e-08),
            18: (-5.230927e-09, 1.338542e-09, 1.048004e-08), 19: (-8.103271e-09, 1.173674e-08, 3.275917e-08),
            20: (-2.060898e-08, 2.052333e-08, 3.643762e-08), 21: (-2.339529e-08, 1.149104e-08, 2.792205e-08),
            22: (-1.564467e-08, 1.160249e-08, 3.061317e-08), 23: (-3.89307e-08, 1.151609e-08, 3.372936e-08),
            24: (-4.186354e-08, 2.05184e-08, 3.707601e-08), 25: (-3.119306e-08, 1.14599e-08, 3.117853e-08)}


def test_ctria3_drilling_is_mscs_twice_the_area_at_each_corner(tmp_path):
    """A CTRIA3's K6ROT penalty at each corner weighs twice the element's area (the corner's
    parallelogram, as a CQUAD4 corner's 4 det J): MSC's static response of these 32 membranes,
    drilling rotations R3 included, to its printed digits; with the area alone the R3
    reactions were half MSC's and the rotations 2.4e-5 off."""
    # (RHO 1 where the deck has none: a static test, and a model without mass is refused)
    bulk = ["MAT1,1,2.0E11,1.0E11,0.0,1.,0.,0.", "SPC1,1,123456,1,4,8,13,17",
            "PSHELL,1,1,0.1,1,,1,,0.0"]
    bulk += [f"GRID,{i},0,{x},{y},0.0" for i, (x, y) in enumerate(TRI3_GRIDS, start=1)]
    bulk += [f"CTRIA3,{e},1,{a},{b},{c}" for e, (a, b, c) in enumerate(TRI3_CELLS, start=1)]
    comp = read_component(deck(tmp_path, "\n".join(bulk), name="tri3.bdf"))
    f = np.zeros(comp.n)
    for g, fx in TRI3_FORCES.items():
        f[comp.dof(comp.node_of_id(g), "ux")] = fx
    u = np.linalg.solve(comp.K.toarray(), f)
    for g, msc in TRI3_MSC.items():
        n = comp.node_of_id(g)
        ours = [u[comp.dof(n, d)] for d in ("ux", "uy", "rz")]
        np.testing.assert_allclose(ours[:2], msc[:2], rtol=0, atol=2e-7 * 5.17e-8)
        np.testing.assert_allclose(ours[2], msc[2], rtol=0, atol=3e-7 * 3.82e-8)


def test_k6rot_takes_the_membranes_shear_stiffness_in_the_element_axes(tmp_path):
    """MSC's K6ROT penalty is 1e-6 K6ROT times the membrane's in-plane shear stiffness in the
    element's axes: for a MAT8 turned by THETA its rotated Q66, which the direction average
    (A11 + A22 - 2 A12 + 4 A66) / 8 missed (MYSTRAN_Validation's rotated orthotropic membrane
    and laminate decks: 5.5e-6 and 1e-5 off MSC's displacements and drilling rotations, to the
    f06's digits with this). A unit square's corner drilling then stiffens R3 there by
    1e-6 K6ROT Q66 t 4 det J = 1e-6 K6ROT Q66 t."""
    E1, E2, nu12, G12, t, theta = 100.0e9, 10.0e9, 0.3, 5.0e9, 0.01, 30.0
    bulk = [f"MAT8,1,{E1},{E2},{nu12},{G12},,,1000.", f"PSHELL,1,1,{t},1",
            "GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "GRID,3,,1.,1.,0.", "GRID,4,,0.,1.,0.",
            f"CQUAD4,1,1,1,2,3,4,{theta}", "PARAM,K6ROT,100."]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case="", name="q.bdf"))
    d = 1.0 - nu12**2 * E2 / E1
    Q11, Q22, Q12, Q66 = E1 / d, E2 / d, nu12 * E2 / d, G12
    c, s = np.cos(np.radians(theta)), np.sin(np.radians(theta))
    q66 = (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s**2 * c**2 + Q66 * (s**4 + c**4)
    k = comp.K[comp.dof(comp.node_of_id(1), "rz"), comp.dof(comp.node_of_id(1), "rz")]
    assert k == pytest.approx(1e-6 * 100.0 * q66 * t, rel=1e-12)


def test_chexa20_lumped_mass_is_mscs_nothing_on_the_corners(tmp_path):
    """MSC lumps a 20-node CHEXA as a 10-node CTETRA: nothing on the corners, the cell's mass
    in equal twelfths on its mid-side GRIDs (MYSTRAN_Validation's nas_s30_gravity: MSC's GRAV
    load vector on a unit cube is 0 at the corners and m g / 12 at each mid-side GRID, where
    HRZ had put 18.5% of it on the corners and the displacements were 19.8% off)."""
    X = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6),
             (6, 7), (7, 4)]  # Nastran's order: G9-G12, G13-G16, G17-G20
    X = np.array(X, float)
    X = np.vstack([X, [(X[a] + X[b]) / 2 for a, b in edges]])
    bulk = [f"GRID,{i},,{x},{y},{z}" for i, (x, y, z) in enumerate(X, start=1)]
    bulk += [f"MAT1,1,{E},,{NU},{RHO}", "PSOLID,1,1",
             "CHEXA,1,1,1,2,3,4,5,6\n,7,8,9,10,11,12,13,14\n,15,16,17,18,19,20"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), case="", name="h.bdf"))
    d = comp.M.diagonal()
    assert comp.M.nnz == np.count_nonzero(d)  # (diagonal)
    on = [d[comp.dof(comp.node_of_id(g), "ux")] for g in range(1, 21)]
    np.testing.assert_allclose(on[:8], 0.0, atol=1e-12 * RHO)
    np.testing.assert_allclose(on[8:], RHO / 12.0, rtol=1e-12)


@pytest.mark.parametrize("card, listed", [
    ("EIGR,10,GIV,100.,1000.,,3", slice(0, 3)),  # ND given: F1, F2 ignored
    ("EIGR,10,MHOU,100.,1000.,,3", slice(0, 3)),
    ("EIGR,10,AHOU,200.,900.", "range"),  # ND blank: every mode in [F1, F2]
    ("EIGR,10,GIV", slice(0, 1)),  # all blank: one mode (no SUPORT)
    ("EIGR,10,SINV,100.", "one above"),  # F2 blank: the one mode above F1 (remark 18)
    ("EIGRL,10,,,4\nEIGR,10,LAN,,,,6", slice(0, 4)),  # the EIGRL takes precedence
])
def test_an_eigr_lists_the_modes_mscs_table_gives(tmp_path, capsys, card, listed):
    """MSC's EIGR: for the tridiagonal methods ND > 0 is the lowest ND whatever F1 and F2,
    ND blank or 0 every mode in [F1, F2], all blank one mode more than the SUPORT DOFs; SINV
    with F2 blank one mode above F1; an EIGRL of the same SID takes precedence (pyNastran had
    stopped on it). They had been read as EIGRL's fields (fuzz round 18)."""
    base = cantilever(n=12)
    ref = np.array(_listed(capsys, deck(tmp_path, base, name="ref.bdf"),
                           "--count", "30")["frequencies_hz"])
    r = _listed(capsys, deck(tmp_path, base + "\n" + card, case="SPC = 1\nMETHOD = 10\n",
                             name="e.bdf"))
    f = np.array(r["frequencies_hz"])
    if listed == "range":
        expected = ref[(ref >= 200.0) & (ref <= 900.0)]
    elif listed == "one above":
        expected = ref[ref >= 100.0][:1]
    else:
        expected = ref[listed]
    assert len(expected) and np.allclose(f, expected, rtol=1e-9), (f, expected)


def test_indented_lines_are_left_out_whole_or_named(tmp_path):
    """A comment or a blank line between an indented (left out) card and its continuation
    handed the continuation to the card before it (a CONM2's inertias on another CONM2, exit
    0: fuzz round 18); an indented INCLUDE or continuation of a card that is read is an error
    naming its line; an error about what the left-out lines held names them."""
    base = cantilever(n=2)
    ref = read_component(deck(tmp_path, base + "\nCONM2,31,3,,2.", name="ref.bdf"))
    for filler in ("$ a comment", ""):
        comp = read_component(deck(tmp_path, base + f"\nCONM2,31,3,,2.\n  CONM2,30,2,,5.,,,,,+C1"
                                   f"\n{filler}\n+C1,1.,,1.,,,1.", name="c.bdf"))
        np.testing.assert_allclose(comp.M.toarray(), ref.M.toarray(), atol=0)
    with pytest.raises(fe.ModelError, match=r"line \d+: '\+C1,1.,,1.,,,1.': a continuation line "
                                            r"indented by blanks"):
        read_component(deck(tmp_path, base + "\nCONM2,31,3,,2.,,,,,+C1\n  +C1,1.,,1.,,,1.",
                            name="n.bdf"))
    with pytest.raises(fe.ModelError, match=r"an INCLUDE statement indented by blanks"):
        read_component(deck(tmp_path, base + "\n  INCLUDE 'x.bdf'", name="i.bdf",
                            files={"x.bdf": "CONM2,31,3,,2."}))
    with pytest.raises(fe.ModelError, match=r"GRID 99 does not exist \(left out as indented, "
                                            r"their names not in column 1: line \d+ 'GRID,99"):
        read_component(deck(tmp_path, base + "\n  GRID,99,,5.,0.,0.\nCONM2,30,99,,5.",
                            name="g.bdf"))


def test_pbarl_bar_torsion_is_saint_venants_as_msc_2024s():
    """PBARL BAR's J was Roark's approximate formula, 3.4e-3 below MSC 2024.2's on
    MYSTRAN_Validation's section-shapes deck (0.2 x 0.15: the tip twist under a unit torque
    gives MSC's J = 1.21900e-4); Saint-Venant's series (a finite-difference Prandtl solve
    gives 1.21809e-4) is within 7.5e-4 of it, and the thin strip's limit b^3 a / 3 holds."""
    J = library_section("BAR", [0.2, 0.15], "PBARL 1")["J"]
    assert J == pytest.approx(1.21809e-4, rel=2e-4)
    assert J == pytest.approx(1.21900e-4, rel=8e-4)
    thin = library_section("BAR", [1.0, 1e-3], "PBARL 2")["J"]
    assert thin == pytest.approx(1.0 * 1e-9 / 3 * (1 - 0.630 * 1e-3), rel=1e-6)


# -- MAT9: anisotropic solids ------------------------------------------------------------------
def _block_deck(mat, psolid="PSOLID,1,1", kind="CHEXA", nx=6):
    """A bar of nx x 1 x 1 bricks (or each brick as 5 CTETRAs), 0.6 x 0.1 x 0.1 m, clamped at
    x = 0, with the given material card(s)."""
    gid = lambda i, j, k: 1 + i + (nx + 1) * (j + 2 * k)  # noqa: E731
    lines = [mat, psolid]
    lines += [f"GRID,{gid(i, j, k)},,{0.1 * i},{0.1 * j},{0.1 * k}"
              for k in range(2) for j in range(2) for i in range(nx + 1)]
    eid = 1
    for i in range(nx):
        c = [gid(i, 0, 0), gid(i + 1, 0, 0), gid(i + 1, 1, 0), gid(i, 1, 0),
             gid(i, 0, 1), gid(i + 1, 0, 1), gid(i + 1, 1, 1), gid(i, 1, 1)]
        if kind == "CHEXA":
            lines.append(f"CHEXA,{eid},1,{','.join(map(str, c[:6]))}\n,{c[6]},{c[7]}")
            eid += 1
        else:  # five tetrahedra a brick
            for t in ((0, 1, 3, 4), (1, 2, 3, 6), (1, 4, 5, 6), (3, 4, 6, 7), (1, 3, 4, 6)):
                lines.append(f"CTETRA,{eid},1,{','.join(str(c[v]) for v in t)}")
                eid += 1
    lines += [f"SPC1,1,123,{gid(0, j, k)}" for k in range(2) for j in range(2)]
    return "\n".join(lines)


def _mat9(mid, C, rho):
    """A MAT9 card (free field) of the (6, 6) ``C``: G11..G16, G22..G26, ..., G66, RHO."""
    g = [C[i, j] for i in range(6) for j in range(i, 6)]
    f = [repr(float(v)) for v in g]
    return (f"MAT9,{mid},{','.join(f[:7])}\n,{','.join(f[7:15])}\n,{','.join(f[15:21])},"
            f"{float(rho)!r}")


@pytest.mark.parametrize("kind", ["CHEXA", "CTETRA"])
def test_a_mat9_of_isotropic_moduli_is_its_mat1(tmp_path, kind):
    """MAT9 G_ij on (xx, yy, zz, xy, yz, zx) equal to a MAT1's: the same stiffness, in both
    the bubble CHEXA and the scikit-fem CTETRA."""
    from fe.elements.solid import isotropic_voigt

    C = isotropic_voigt(E, NU)
    a = read_component(deck(tmp_path, _block_deck(f"MAT1,1,{E},,{NU},{RHO}", kind=kind),
                            name="a.bdf"))
    b = read_component(deck(tmp_path, _block_deck(_mat9(1, C, RHO), kind=kind), name="b.bdf"))
    assert abs(a.K - b.K).max() <= 1e-12 * abs(a.K).max()
    assert abs(a.M - b.M).max() <= 1e-15 * abs(a.M).max()


def test_a_mat9_in_turned_material_axes_is_the_rotated_elasticity(tmp_path):
    """An orthotropic MAT9 whose material x axis is the basic y (CORDM a CORD2R turned 90 deg
    about z) is the MAT9 with its 1 and 2 axes swapped in basic; and the bar's first axial
    mode follows its E_x = 1 / S_11 (S = C^-1), not C_11."""
    Ex, Ey, Ez, nxy, nyz, nxz = 150e9, 10e9, 10e9, 0.3, 0.4, 0.3
    Gxy, Gyz, Gxz = 5e9, 3.5e9, 5e9
    S = np.zeros((6, 6))
    S[:3, :3] = [[1 / Ex, -nxy / Ex, -nxz / Ex], [-nxy / Ex, 1 / Ey, -nyz / Ey],
                 [-nxz / Ex, -nyz / Ey, 1 / Ez]]
    S[3, 3], S[4, 4], S[5, 5] = 1 / Gxy, 1 / Gyz, 1 / Gxz
    C = np.linalg.inv(S)
    C = 0.5 * (C + C.T)
    swap = [1, 0, 2, 3, 5, 4]  # x <-> y: (xx, yy, zz, xy, yz, zx) -> (yy, xx, zz, xy, zx, yz)
    Cs = C[np.ix_(swap, swap)]
    rho = 1600.0
    turned = read_component(deck(tmp_path, _block_deck(
        _mat9(1, Cs, rho) + "\nCORD2R,5,,0.,0.,0.,0.,0.,1.\n,0.,1.,0.", "PSOLID,1,1,5"),
        name="t.bdf"))
    plain = read_component(deck(tmp_path, _block_deck(_mat9(1, C, rho)), name="p.bdf"))
    assert abs(turned.K - plain.K).max() <= 1e-9 * abs(plain.K).max()
    # the first axial mode of the clamped-free bar, L = 1.2 m in 12 bricks: sqrt(E_x / rho) / 4L
    # (with C_11 it would be 1.0% higher): 2016 Hz against 2017
    bar = read_component(deck(tmp_path, _block_deck(_mat9(1, C, rho), nx=12), name="b.bdf"))
    md = modes(bar.K, bar.M, 30)
    Phi = (bar.T @ md.Phi).reshape(len(bar.nodes), 6, -1)
    axial = np.abs(Phi[:, 0]).sum(axis=0) / np.abs(Phi[:, :3]).sum(axis=(0, 1))
    assert axial.max() > 0.9
    f = md.frequencies_hz[int(np.argmax(axial > 0.9))]
    assert f == pytest.approx(np.sqrt(Ex / rho) / (4 * 1.2), rel=2e-3)


@pytest.mark.parametrize("card, cordm, item", [
    ("MAT9,1,1e9,,,,,,1e9\n,,,,,1e9,,,\n,1e9,,1e9,,1e9,1000.", "",
     r"MAT9 1: G is not positive definite"),
    (None, "-1", r"PSOLID 1: CORDM = -1 \(each element's own axes\): a MAT9's axes are taken "
                 r"in basic or in a rectangular system only here"),
    (None, "5", r"PSOLID 1: CORDM = 5, a cylindrical system: a MAT9's axes"),
])
def test_a_mat9_that_cannot_be_read_is_named(tmp_path, card, cordm, item):
    from fe import ModelError
    from fe.elements.solid import isotropic_voigt

    card = card or _mat9(1, isotropic_voigt(E, NU), RHO)
    bulk = _block_deck(card + "\nCORD2C,5,,0.,0.,0.,0.,0.,1.\n,1.,0.,0.", f"PSOLID,1,1,{cordm}")
    with pytest.raises(ModelError, match=item):
        read_component(deck(tmp_path, bulk))


# MYSTRAN_Validation's nas_s30_penta (Mecway's deck, MSC 2024.2's f06): its curved CPENTA15 pair
# (GRIDs 9-30; the mid-side GRID 18 at x = 2.1718, off its edge's midpoint 2.1 by 0.07 of the
# edge), a uniaxial stress patch
_PENTA15 = {9: (2, 0, 0), 10: (3, 0, 0), 11: (3, 0, 1), 12: (2.2, 0, 1), 13: (2, -1, 0),
            14: (3, -1, 0), 15: (3, -1, 1), 16: (2.2, -1, 1), 17: (2.6, 0, 1),
            18: (2.1718010902, 0, .5), 19: (2.5, 0, .5), 20: (3, -.5, 1), 21: (2.2, -.5, 1),
            22: (2, -.5, 0), 23: (2.6, -1, 1), 24: (2.1718010902, -1, .5), 25: (2.5, -1, .5),
            26: (2.5, 0, 0), 27: (3, 0, .5), 28: (3, -.5, 0), 29: (2.5, -1, 0), 30: (3, -1, .5)}


def test_a_curved_cpenta15_pair_is_mscs_patch(tmp_path):
    """The curved CPENTA15 pair of nas_s30_penta was refused ('wedge15 cells must have straight
    edges'); MSC solves it, and its f06 prints the uniaxial stress patch's strains (-1.369759E-07,
    3.424398E-07, -1.369759E-07) at every corner: ours, isoparametric, gives that linear field
    at all 22 GRIDs to the f06's seven digits."""
    bulk = [f"GRID,{g},0,{float(x)!r},{float(y)!r},{float(z)!r}"
            for g, (x, y, z) in _PENTA15.items()]
    bulk += ["MAT1,1,5.0+10,1.7857142857+10,0.4,1.", "PSOLID,2,1,0,3,,FULL",
             "CPENTA,2,2,11,12,9,15,16,13,+P2", "+P2,17,18,19,20,21,22,23,24,+Q2", "+Q2,25",
             "CPENTA,4,2,9,10,11,13,14,15,+P4", "+P4,26,27,19,22,28,20,29,30,+Q4", "+Q4,25",
             "SPC1,1,123,13", "SPC1,1,23,14", "SPC1,1,2,15,16,23,24", "SPC1,1,2,25,29,30"]
    comp = read_component(deck(tmp_path, "\n".join(bulk), name="penta15.bdf"))
    f = np.zeros(comp.n)
    for g, fy in ((9, -8.1958511482e1), (10, -6.7282587679e-07), (11, 4.0979255568e1),
                  (12, 4.0979255282e1), (17, 2.1190152091e3), (18, 1.9550981831e3),
                  (19, 4.8087634763e3), (26, 2.8536652905e3), (27, 2.8536652862e3)):
        f[comp.dof(comp.node_of_id(g), "uy")] = fy
    u = np.linalg.solve(comp.K.toarray(), f)
    ex, ey = -1.369759e-07, 3.424398e-07
    for g, (x, y, z) in _PENTA15.items():
        n = comp.node_of_id(g)
        for d, v in (("ux", ex * (x - 2)), ("uy", ey * (y + 1)), ("uz", ex * z)):
            if comp.dofs[n]["xyz".index(d[1])] >= 0:
                assert u[comp.dof(n, d)] == pytest.approx(v, rel=1e-6, abs=1e-13), (g, d)


def test_cpentas_nastran_computes_otherwise_are_named_in_warnings(tmp_path):
    """f06 round 18: MSC's default 6-node CPENTA (bubble functions) is 1.28-1.36 times softer
    than the linear wedge here on its own mode shapes, and its CPENTA15 lumped mass is not HRZ;
    both had been silent. ISOP = FULL (Nastran's linear wedge) and COUPMASS say nothing."""
    pts = {1: (0, 0, 0), 2: (1, 0, 0), 3: (0, 1, 0), 4: (0, 0, 1), 5: (1, 0, 1), 6: (0, 1, 1)}
    grids = [f"GRID,{g},,{x}.,{y}.,{z}." for g, (x, y, z) in pts.items()]
    mids = {7: (.5, 0, 0), 8: (.5, .5, 0), 9: (0, .5, 0), 10: (0, 0, .5), 11: (1, 0, .5),
            12: (0, 1, .5), 13: (.5, 0, 1), 14: (.5, .5, 1), 15: (0, .5, 1)}
    grids15 = grids + [f"GRID,{g},,{float(x)},{float(y)},{float(z)}" for g, (x, y, z) in mids.items()]
    mat = f"MAT1,1,{E},,{NU},{RHO}"
    cases = {"default": (grids + [mat, "PSOLID,1,1", "CPENTA,1,1,1,2,3,4,5,6"], "", 1),
             "full": (grids + [mat, "PSOLID,1,1,0,2,,FULL", "CPENTA,1,1,1,2,3,4,5,6"], "", 0),
             "p15": (grids15 + [mat, "PSOLID,1,1,0,3,,FULL",
                                "CPENTA,1,1,1,2,3,4,5,6\n,7,8,9,10,11,12,13,14\n,15"], "", 1),
             "p15c": (grids15 + [mat, "PSOLID,1,1,0,3,,FULL", "PARAM,COUPMASS,1",
                                 "CPENTA,1,1,1,2,3,4,5,6\n,7,8,9,10,11,12,13,14\n,15"], "", 0)}
    for name, (bulk, case, count) in cases.items():
        comp = read_component(deck(tmp_path, "\n".join(bulk), case=case, name=f"{name}.bdf"))
        said = [w for w in comp.notes.get("warnings", []) if "is not reproduced" in w]
        assert len(said) == count, (name, said)
        if count:
            assert f"{name}.bdf: PSOLID 1: 1 CPENTA (" in said[0]
