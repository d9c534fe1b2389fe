"""Abaqus input files as components: sections, materials and supports from the deck, checked
against the same mesh given its properties by hand, against textbook section constants and an
analytic cantilever frequency."""

import json
import math

import meshio
import numpy as np
import pytest

from fe import ModelError
from fe.abaqus import rect_torsion, section_properties
from fe.io import build_component, read_component
from reduction.cli import main
from reduction.eigen import modes

E, NU, RHO = 70e9, 0.33, 2700.0


def _frame_deck(sections: str) -> str:
    """Two members, labels from 101: 'BARS' along x and 'ARM' along y, with the given sections."""
    return f"""*HEADING
two members
*NODE
101, 0.0, 0.0, 0.0
102, 0.5, 0.0, 0.0
103, 1.0, 0.0, 0.0
104, 1.0, 0.5, 0.0
105, 1.0, 1.0, 0.0
*ELEMENT, TYPE=B31, ELSET=BARS
1, 101, 102
2, 102, 103
*ELEMENT, TYPE=B31, ELSET=Arm
3, 103, 104
4, 104, 105
*NSET, NSET=ROOT
101
** material
*MATERIAL, NAME=AL
*ELASTIC
{E}, {NU}
*DENSITY
{RHO}
{sections}
"""


def _same(a, b):
    assert a.n == b.n
    assert abs(a.K - b.K).max() <= 1e-12 * abs(b.K).max()
    assert abs(a.M - b.M).max() <= 1e-12 * abs(b.M).max()


@pytest.mark.parametrize(("section", "dims", "props"), [
    ("RECT", "0.02, 0.01", dict(A=2e-4, Iy=0.02 * 0.01**3 / 12, Iz=0.01 * 0.02**3 / 12,
                                 J=0.229 * 0.02 * 0.01**3)),   # Roark: beta(2) = 0.229
    ("CIRC", "0.01", dict(A=math.pi * 1e-4, Iy=math.pi * 1e-8 / 4, Iz=math.pi * 1e-8 / 4,
                          J=math.pi * 1e-8 / 2)),
    ("PIPE", "0.02, 0.002", dict(A=math.pi * (0.02**2 - 0.018**2),
                                 Iy=math.pi * (0.02**4 - 0.018**4) / 4,
                                 Iz=math.pi * (0.02**4 - 0.018**4) / 4,
                                 J=math.pi * (0.02**4 - 0.018**4) / 2)),
    # a 40 x 20 box, 2 mm walls: outer minus inner rectangle; Bredt on the mid-line 38 x 18
    ("BOX", "0.04, 0.02, 0.002, 0.002, 0.002, 0.002",
     dict(A=0.04 * 0.02 - 0.036 * 0.016, Iy=(0.04 * 0.02**3 - 0.036 * 0.016**3) / 12,
          Iz=(0.02 * 0.04**3 - 0.016 * 0.036**3) / 12,
          J=4 * (0.038 * 0.018) ** 2 / (2 * 0.038 / 0.002 + 2 * 0.018 / 0.002))),
    # a symmetric I: 100 high, flanges 60 x 8, web 5; node at mid-height
    ("I", "0.05, 0.1, 0.06, 0.06, 0.008, 0.008, 0.005",
     dict(A=2 * 0.06 * 0.008 + 0.084 * 0.005,
          Iy=(0.06 * 0.1**3 - (0.06 - 0.005) * 0.084**3) / 12,
          Iz=(2 * 0.008 * 0.06**3 + 0.084 * 0.005**3) / 12,
          J=(2 * 0.06 * 0.008**3 + 0.084 * 0.005**3) / 3)),
])
def test_library_sections_match_textbook_constants(section, dims, props):
    got = section_properties(section, [float(x) for x in dims.split(",")], "test")
    for k, v in props.items():
        tol = 2e-3 if (section, k) == ("RECT", "J") else 1e-12  # Roark's table: 3 digits
        assert math.isclose(got[k], v, rel_tol=tol), (section, k, got[k], v)


def test_rect_torsion_of_a_square_and_of_a_thin_strip():
    assert math.isclose(rect_torsion(1.0, 1.0), 0.1406, rel_tol=5e-4)  # Timoshenko: 0.1406
    assert math.isclose(rect_torsion(1.0, 0.01), 0.01**3 / 3 * (1 - 0.63 * 0.01), rel_tol=1e-4)


def test_deck_sections_give_the_component_the_same_mesh_gets_by_hand(tmp_path):
    """RECT on one element set, GENERAL (own E, G, density) on the other, support from
    *BOUNDARY: the same matrices as the TOML blocks with the constants written out."""
    deck = _frame_deck("""*BEAM SECTION, ELSET=bars, MATERIAL=al, SECTION=RECT
0.02, 0.01
0., 0., 1.
*BEAM GENERAL SECTION, ELSET=ARM, SECTION=GENERAL, DENSITY=7800.
1e-4, 2e-9, 0., 3e-9, 4e-9
0., 0., 1.
210e9, 80e9
*BOUNDARY
ROOT, ENCASTRE""")
    (tmp_path / "frame.inp").write_text(deck)
    (tmp_path / "frame.toml").write_text('abaqus = "frame.inp"\n[[connection]]\n'
                                         'name = "tip"\ngrid = 105\n')
    from_deck = read_component(tmp_path / "frame.toml")
    mesh = meshio.read(tmp_path / "frame.inp")
    by_hand = build_component({
        "name": "frame",
        "materials": {"al": {"E": E, "nu": NU, "rho": RHO},
                      "steel": {"E": 210e9, "G": 80e9, "rho": 7800.0}},
        "beam": [{"cells": "BARS", "material": "al", "A": 2e-4, "Iy": 0.02 * 0.01**3 / 12,
                  "Iz": 0.01 * 0.02**3 / 12, "J": rect_torsion(0.02, 0.01),
                  "orientation": [0, 0, 1], "mass": "lumped"},  # (LUMPED=YES: the default)
                 {"cells": "Arm", "material": "steel", "A": 1e-4, "Iy": 2e-9, "Iz": 3e-9,
                  "J": 4e-9, "orientation": [0, 0, 1], "mass": "lumped"}],
        "support": [{"nodes": "ROOT"}],
        "connection": [{"name": "tip", "point": [1.0, 1.0, 0.0]}]}, mesh)
    _same(from_deck, by_hand)
    assert from_deck.supported and from_deck.connection("tip").node == 4
    assert from_deck.node_of_id(103) == 2
    assert math.isclose(from_deck.mass_properties()["mass"], 2e-4 * RHO + 1e-4 * 7800.0,
                        rel_tol=1e-12)


def test_epa_modes_on_a_deck_matches_the_cantilever_frequency(tmp_path, capsys):
    """A slender RECT cantilever (L/h = 100) straight from `epa modes beam.inp`: the first
    bending frequency about each axis against Euler-Bernoulli, 1.8751^2/(2 pi) sqrt(EI/(rho A
    L^4)) (shear and rotary inertia change it by about 1e-4)."""
    n, L, a, b = 40, 1.0, 0.02, 0.01
    nodes = "\n".join(f"{i + 1}, {L * i / n}, 0.0, 0.0" for i in range(n + 1))
    elems = "\n".join(f"{i + 1}, {i + 1}, {i + 2}" for i in range(n))
    (tmp_path / "beam.inp").write_text(f"""*NODE
{nodes}
*ELEMENT, TYPE=B31, ELSET=BEAM
{elems}
*MATERIAL, NAME=AL
*ELASTIC
{E}, {NU}
*DENSITY
{RHO}
*BEAM SECTION, ELSET=BEAM, MATERIAL=AL, SECTION=RECT
{a}, {b}
0., 1., 0.
*BOUNDARY
1, 1, 6
""")
    assert main(["modes", str(tmp_path / "beam.inp"), "--count", "2", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    lam = 1.8751040687
    for f, inertia in zip(r["frequencies_hz"], (a * b**3 / 12, b * a**3 / 12), strict=True):
        ref = lam**2 / (2 * math.pi) * math.sqrt(E * inertia / (RHO * a * b * L**4))
        assert math.isclose(f, ref, rel_tol=1e-3), (f, ref)
    assert r["supported"] and r["rigid_body_modes"] == 0


def test_shell_and_solid_sections_match_the_toml_blocks(tmp_path):
    """A 2 x 2 S4 plate on top of a 2 x 2 x 1 C3D8 block sharing its nodes."""
    pts, idx = [], {}
    for k in range(3):
        for j in range(3):
            for i in range(3):
                idx[i, j, k] = len(pts) + 1
                pts.append((0.5 * i, 0.5 * j, 0.25 * k))
    hexes = [[idx[i, j, k], idx[i + 1, j, k], idx[i + 1, j + 1, k], idx[i, j + 1, k],
              idx[i, j, k + 1], idx[i + 1, j, k + 1], idx[i + 1, j + 1, k + 1],
              idx[i, j + 1, k + 1]] for k in range(2) for j in range(2) for i in range(2)]
    quads = [[idx[i, j, 2], idx[i + 1, j, 2], idx[i + 1, j + 1, 2], idx[i, j + 1, 2]]
             for j in range(2) for i in range(2)]
    lines = ["*NODE"] + [f"{n}, {x}, {y}, {z}" for n, (x, y, z) in enumerate(pts, start=1)]
    lines += ["*ELEMENT, TYPE=C3D8, ELSET=BLOCK"]
    lines += [", ".join(map(str, [e + 1, *h])) for e, h in enumerate(hexes)]
    lines += ["*ELEMENT, TYPE=S4, ELSET=SKIN"]
    lines += [", ".join(map(str, [100 + e, *q])) for e, q in enumerate(quads)]
    lines += ["*MATERIAL, NAME=AL", "*ELASTIC", f"{E}, {NU}", "*DENSITY", f"{RHO}",
              "*MATERIAL, NAME=FOAM", "*ELASTIC", "1e8, 0.2", "*DENSITY", "40.",
              "*SOLID SECTION, ELSET=BLOCK, MATERIAL=FOAM", ",",
              "*SHELL SECTION, ELSET=SKIN, MATERIAL=AL", "0.002, 5"]
    (tmp_path / "sandwich.inp").write_text("\n".join(lines) + "\n")
    from_deck = read_component(tmp_path / "sandwich.inp")
    by_hand = build_component({
        "name": "sandwich",
        "materials": {"al": {"E": E, "nu": NU, "rho": RHO},
                      "foam": {"E": 1e8, "nu": 0.2, "rho": 40.0}},
        "solid": [{"cells": "BLOCK", "material": "foam"}],
        "shell": [{"cells": "SKIN", "material": "al", "thickness": 0.002}]},
        meshio.read(tmp_path / "sandwich.inp"))
    _same(from_deck, by_hand)
    f = modes(from_deck.K, from_deck.M, 8).frequencies_hz
    assert np.all(f[:6] == 0) and f[6] > 0


@pytest.mark.parametrize(("sections", "needles"), [
    ("*BEAM SECTION, ELSET=BARS, MATERIAL=STEEL, SECTION=RECT\n0.02, 0.01\n"
     "*BEAM SECTION, ELSET=ARM, MATERIAL=AL, SECTION=RECT\n0.02, 0.01",
     ["*BEAM SECTION (line", "MATERIAL='STEEL'", "materials: AL"]),
    ("*BEAM SECTION, ELSET=BOOMS, MATERIAL=AL, SECTION=RECT\n0.02, 0.01",
     ["ELSET='BOOMS'", "element sets:"]),
    ("*BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=L\n0.02, 0.01, 0.002, 0.002\n"
     "*BEAM SECTION, ELSET=ARM, MATERIAL=AL, SECTION=RECT\n0.02, 0.01",
     ["SECTION=L is not read", "RECT, CIRC"]),
    ("*BEAM GENERAL SECTION, ELSET=BARS, SECTION=GENERAL\n1e-4, 2e-9, 1e-10, 3e-9, 4e-9\n"
     "0., 0., 1.\n210e9, 80e9", ["I12 = 1e-10", "principal axes"]),
    ("*BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=I\n0.02, 0.1, 0.06, 0.06, 0.008, 0.008, "
     "0.005", ["SECTION=I", "centroid", "no offsets"]),
    ("*BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=RECT\n0.02, 0.01\n*BOUNDARY\n"
     "ROOT, 1, 3, 0.01", ["*BOUNDARY", "prescribed value 0.01"]),
])
def test_bad_decks_are_exit_2_naming_the_keyword(tmp_path, capsys, sections, needles):
    (tmp_path / "frame.inp").write_text(_frame_deck(sections))
    code = main(["modes", str(tmp_path / "frame.inp"), "--count", "4"])
    cap = capsys.readouterr()
    assert code == 2 and cap.out == "" and "frame.inp" in cap.err, cap
    for n in needles:
        assert n in cap.err, (n, cap.err)


@pytest.mark.parametrize("lumped", ["", ", LUMPED=YES", ", LUMPED=NO"])
def test_beam_mass_follows_the_lumped_parameter_as_abaqus(tmp_path, lumped):
    """LUMPED=YES (Abaqus/Standard's default for B31) a lumped mass, LUMPED=NO the consistent
    one: the parameter was ignored and the mass always consistent."""
    deck = _frame_deck(f"""*BEAM SECTION, ELSET=bars, MATERIAL=al, SECTION=RECT{lumped}
0.02, 0.01
0., 0., 1.
*BEAM SECTION, ELSET=arm, MATERIAL=al, SECTION=RECT{lumped}
0.02, 0.01
0., 0., 1.""")
    (tmp_path / "frame.inp").write_text(deck)
    comp = read_component(tmp_path / "frame.inp")
    M = comp.M.toarray()
    off = np.abs(M - np.diag(np.diag(M))).max()
    if lumped.endswith("NO"):
        assert off > 1e-3 * np.abs(M).max()  # consistent: couplings between nodes
    else:
        assert off == 0.0  # lumped: half of each element on each of its nodes
        ux = np.diag(M)[comp.dofs[:, 0]]
        np.testing.assert_allclose(ux, 0.5 * 2e-4 * RHO * np.array([0.5, 1, 1, 1, 0.5]),
                                   rtol=1e-12)


# -- steps, OP=NEW, blank fields, continued keyword lines, set-name case ---------------------------
N_EL, A_SEC, B_SEC = 40, 0.02, 0.01
LAM_CANTILEVER, LAM_CLAMPED = 1.8751040687, 4.7300407449  # Euler-Bernoulli beta L, mode 1
TIP = N_EL + 1


SECTION = f"*BEAM SECTION, ELSET=BEAM, MATERIAL=AL, SECTION=RECT\n{A_SEC}, {B_SEC}\n0., 1., 0."


def _beam_deck(tail: str = "*BOUNDARY\n1, ENCASTRE\n", *, elastic=f"{E}, {NU}",
               head="*ELEMENT, TYPE=B31, ELSET=BEAM",
               section=SECTION) -> str:
    """A 1 m beam along x of N_EL B31 elements (nodes 1..TIP), clamped at node 1 unless
    ``tail`` (the supports and steps) says otherwise."""
    nodes = "\n".join(f"{i + 1}, {i / N_EL}, 0.0, 0.0" for i in range(N_EL + 1))
    elems = "\n".join(f"{i + 1}, {i + 1}, {i + 2}" for i in range(N_EL))
    return (f"*NODE\n{nodes}\n{head}\n{elems}\n*MATERIAL, NAME=AL\n*ELASTIC\n{elastic}\n"
            f"*DENSITY\n{RHO}\n{section}\n{tail}")


def _first_frequency(tmp_path, capsys, text, name="beam.inp"):
    """`epa modes` of the deck: (first frequency, warnings)."""
    (tmp_path / name).write_text(text)
    assert main(["modes", str(tmp_path / name), "--count", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    return r["frequencies_hz"][0], r["warnings"]


def _euler_bernoulli(lam: float) -> float:
    """First bending frequency of the beam about its thin (b) axis."""
    return lam**2 / (2 * math.pi) * math.sqrt(E * A_SEC * B_SEC**3 / 12 / (RHO * A_SEC * B_SEC))


STEP = "*STEP\n*{}\n{}\n*END STEP\n"
FREQ = STEP.format("FREQUENCY", "4")


@pytest.mark.parametrize(("tail", "lam", "ignored"), [
    # a clamp in a later static step reached the modes: a cantilever read as clamped-clamped
    ("*BOUNDARY\n1, ENCASTRE\n" + FREQ + STEP.format("STATIC", f"*BOUNDARY\n{TIP}, 1, 6"),
     LAM_CANTILEVER, "it is in a step after the *FREQUENCY step"),
    # a general step's boundary conditions carry into the frequency step
    (STEP.format("STATIC", "*BOUNDARY\n1, ENCASTRE") + FREQ, LAM_CANTILEVER, None),
    # ... and the frequency step's own hold in it
    ("*BOUNDARY\n1, ENCASTRE\n" + STEP.format("FREQUENCY", f"4\n*BOUNDARY\n{TIP}, ENCASTRE"),
     LAM_CLAMPED, None),
    # a perturbation step's (*BUCKLE) hold in that step only
    ("*BOUNDARY\n1, ENCASTRE\n" + STEP.format("BUCKLE", f"1\n*BOUNDARY\n{TIP}, 1, 6") + FREQ,
     LAM_CANTILEVER, "is a perturbation step: it acts in that step only"),
], ids=["later-step", "earlier-general-step", "in-frequency-step", "earlier-perturbation-step"])
def test_boundaries_are_those_the_frequency_step_sees(tmp_path, capsys, tail, lam, ignored):
    f, warnings = _first_frequency(tmp_path, capsys, _beam_deck(tail))
    assert math.isclose(f, _euler_bernoulli(lam), rel_tol=2e-3), (f, _euler_bernoulli(lam))
    said = [w for w in warnings if "*BOUNDARY" in w]
    if ignored is None:
        assert said == []
    else:
        assert len(said) == 1 and "beam.inp: *BOUNDARY (line" in said[0], said
        assert "not applied to the modes" in said[0] and ignored in said[0], said


@pytest.mark.parametrize(("tail", "lam"), [
    # OP=NEW was ignored: the tip clamp of the model data stayed
    (f"*BOUNDARY\n{TIP}, ENCASTRE\n" + STEP.format("STATIC", "*BOUNDARY, OP=NEW\n1, ENCASTRE")
     + FREQ, LAM_CANTILEVER),
    (f"*BOUNDARY\n{TIP}, ENCASTRE\n" + STEP.format("FREQUENCY", "4\n*BOUNDARY, op=new\n"
                                                   "1, ENCASTRE"), LAM_CANTILEVER),
    # OP=MOD (the default) adds to those in force
    (f"*BOUNDARY\n{TIP}, ENCASTRE\n" + STEP.format("STATIC", "*BOUNDARY, OP=MOD\n1, ENCASTRE")
     + FREQ, LAM_CLAMPED),
], ids=["new-in-static-step", "new-in-frequency-step", "mod"])
def test_boundary_op_new_removes_the_boundary_conditions_before_it(tmp_path, capsys, tail, lam):
    f, warnings = _first_frequency(tmp_path, capsys, _beam_deck(tail))
    assert math.isclose(f, _euler_bernoulli(lam), rel_tol=2e-3), (f, _euler_bernoulli(lam))
    assert not any("*BOUNDARY" in w for w in warnings)


def test_op_new_clears_a_support_to_the_deck_without_it(tmp_path):
    """``OP=NEW`` with no data line: every support gone, the free-free beam of a deck without
    *BOUNDARY (the same matrices, six rigid-body modes)."""
    (tmp_path / "a.inp").write_text(_beam_deck("*BOUNDARY\n1, ENCASTRE\n" +
                                               STEP.format("STATIC", "*BOUNDARY, OP=NEW")))
    (tmp_path / "b.inp").write_text(_beam_deck(""))
    a, b = read_component(tmp_path / "a.inp"), read_component(tmp_path / "b.inp")
    _same(a, b)
    assert not a.supported


def _same_deck(tmp_path, text, plain):
    (tmp_path / "a.inp").write_text(text)
    (tmp_path / "b.inp").write_text(plain)
    a, b = read_component(tmp_path / "a.inp"), read_component(tmp_path / "b.inp")
    _same(a, b)
    return a


def test_a_blank_field_keeps_its_position_and_abaqus_meaning(tmp_path):
    """A blank I12 is 0 (it was dropped: J moved into I22 and the line was one number short);
    blank direction cosines of n1 are 0; a blank field at the end is no field."""
    general = ("*BEAM GENERAL SECTION, ELSET=BEAM, SECTION=GENERAL, DENSITY=2700.\n"
               "{}\n0., 1., 0.\n70e9, 26e9")
    plain = _beam_deck(section=general.format("2e-4, 2e-9, 0., 7e-9, 4e-9"))
    for line in ("2e-4, 2e-9, , 7e-9, 4e-9", "2e-4, 2e-9, , 7e-9, 4e-9, , ",
                 "2e-4, 2e-9, , 7e-9, 4e-9, 0., 0."):
        _same_deck(tmp_path, _beam_deck(section=general.format(line)), plain)
    _same_deck(tmp_path, _beam_deck().replace("\n0., 1., 0.\n", "\n, 1.,\n"), _beam_deck())


def test_a_blank_poisson_ratio_is_zero(tmp_path):
    """``*ELASTIC`` ``E, , 20.``: nu = 0 (a blank) at temperature 20, i.e. the beams' G = E / 2,
    as the same mesh given G by hand; it was read as nu = 20."""
    path = tmp_path / "beam.inp"
    path.write_text(_beam_deck("*NSET, NSET=ROOT\n1\n*BOUNDARY\nROOT, ENCASTRE\n",
                               elastic=f"{E}, , 20."))
    by_hand = build_component({
        "name": "beam", "materials": {"al": {"E": E, "G": E / 2, "rho": RHO}},
        "beam": [{"cells": "BEAM", "material": "al", "A": A_SEC * B_SEC,
                  "Iy": A_SEC * B_SEC**3 / 12, "Iz": B_SEC * A_SEC**3 / 12,
                  "J": rect_torsion(A_SEC, B_SEC), "orientation": [0, 1, 0], "mass": "lumped"}],
        "support": [{"nodes": "ROOT"}]}, meshio.read(path))
    _same(read_component(path), by_hand)


PLATE = ("*NODE\n1, 0., 0., 0.\n2, 1., 0., 0.\n3, 1., 1., 0.\n4, 0., 1., 0.\n"
         "*ELEMENT, TYPE=S4, ELSET=SKIN\n1, 1, 2, 3, 4\n*MATERIAL, NAME=AL\n*ELASTIC\n"
         f"{E}, {NU}\n*DENSITY\n{RHO}\n*SHELL SECTION, ELSET=SKIN, MATERIAL=AL\n0.002, 5\n")


@pytest.mark.parametrize(("text", "message"), [
    # a blank thickness, then the integration points: read as a shell 5 thick
    (PLATE.replace("0.002, 5", ", 5"),
     "line 14: *SHELL SECTION: the thickness (first field) is blank (Abaqus reads a blank "
     "field as 0; it must be > 0), got ', 5'"),
    # a blank density at temperature 20: read as rho = 20
    (_beam_deck().replace(f"\n{RHO}\n", "\n, 20.\n"),
     "line 88: *DENSITY: the density (first field) is blank (Abaqus reads a blank field as 0; "
     "it must be > 0), got ', 20.'"),
    (_beam_deck(elastic=", 0.3"),
     "line 86: *ELASTIC: Young's modulus E (first field) is blank (Abaqus reads a blank field "
     "as 0; it must be > 0), got ', 0.3'"),
    (_beam_deck(section=SECTION.replace("0.02, 0.01", ", 0.01")),
     "*BEAM SECTION (line 89): SECTION=RECT: dimensions must be > 0, got [0.0, 0.01]"),
    (_beam_deck().rstrip() + "\n*STEP,\n",
     "line 94: the keyword line '*STEP,' ends in a comma (a continuation) but the file ends"),
    # meshio read B33 (2 nodes) as a 3-node line: "15 'line3' cells" of 20 elements
    (_beam_deck(head="*ELEMENT, TYPE=B33, ELSET=BEAM"),
     "*ELEMENT, TYPE=B33 (line 43): B33 (a 2-node cubic beam) is not read: the beams read are "
     "the 2-node B31, B31H (give the elements as B31)"),
    # meshio: "Expected number of data items does not match element type"
    (_beam_deck().replace("\n1, 1, 2\n", "\n1, 1, 2, 7\n"),
     "*ELEMENT, TYPE=B31 (line 43): line 44: element 1 has a third node 7 (an orientation "
     "node, which sets n1): not read; give n1 on the second data line of the *BEAM SECTION "
     "instead"),
    # meshio made 6-D points: "mesh points must be 2D or 3D, got shape (41, 6)"
    (_beam_deck().replace("\n2, 0.025, 0.0, 0.0\n", "\n2, 0.025, 0.0, 0.0, 0., 0., 1.\n"),
     "*NODE (line 1): line 3: node 2 gives a normal (0., 0., 1.) after x, y, z: nodal normals "
     "are not read (for a beam they set the section axis n2); give the beam's n1 on the second "
     "data line of its *BEAM SECTION instead"),
], ids=["shell-blank-thickness", "blank-density", "blank-E", "blank-dimension",
"keyword-continued-at-end", "b33", "b31-orientation-node",
        "node-normal"])
def test_what_is_missing_or_not_read_is_an_error_naming_file_and_line(tmp_path, capsys, text,
                                                                      message):
    (tmp_path / "deck.inp").write_text(text)
    code = main(["modes", str(tmp_path / "deck.inp"), "--count", "1"])
    cap = capsys.readouterr()
    assert code == 2 and cap.out == "", cap
    assert cap.err.startswith(f"epa: error: {tmp_path / 'deck.inp'}: "), cap.err
    assert message in cap.err, cap.err


def test_a_continued_keyword_line_is_read_as_one_line(tmp_path):
    """A keyword line ending in a comma goes on on the next line (Abaqus's rule): the
    parameters were read as a data line (by this reader and by meshio's)."""
    deck = _beam_deck("*NSET,\nNSET=ROOT\n1\n*BOUNDARY\nROOT, ENCASTRE\n",
                      head="*ELEMENT, TYPE=B31,\n** the set\n   ELSET=BEAM",
                      section=SECTION.replace("MATERIAL=AL,", "\nMATERIAL=AL,\n"))
    plain = _beam_deck("*NSET, NSET=ROOT\n1\n*BOUNDARY\nROOT, ENCASTRE\n")
    comp = _same_deck(tmp_path, deck, plain)
    assert comp.supported


def test_set_names_differing_in_case_are_one_set(tmp_path, capsys):
    """``Part1`` and ``PART1`` are one Abaqus set (names are case-insensitive): a section on
    ``part1`` gives all 40 elements their properties (half of them 'had no element block')."""
    head = "*ELEMENT, TYPE=B31"
    sets = f"*ELSET, ELSET=Part1, GENERATE\n1, 20, 1\n*ELSET, ELSET=PART1, GENERATE\n21, {N_EL}, 1"
    deck = _beam_deck(head=head, section=sets + "\n" + SECTION.replace("ELSET=BEAM",
                                                                         "ELSET=part1"))
    f, _ = _first_frequency(tmp_path, capsys, deck)
    assert math.isclose(f, _euler_bernoulli(LAM_CANTILEVER), rel_tol=2e-3)
    _same_deck(tmp_path, deck, _beam_deck())


def test_a_keyword_line_continued_onto_a_keyword_is_an_error(tmp_path, capsys):
    (tmp_path / "deck.inp").write_text(_beam_deck("*BOUNDARY,\n*NSET, NSET=X\n1\n"))
    assert main(["modes", str(tmp_path / "deck.inp"), "--count", "1"]) == 2
    assert capsys.readouterr().err == (
        f"epa: error: {tmp_path / 'deck.inp'}: line 92: the keyword line '*BOUNDARY,' ends in a "
        "comma (a continuation) but line 93 is another keyword\n")


def test_what_abaqus_reads_by_default_meshio_is_given_written_out(tmp_path):
    """A lower-case element TYPE, a *NODE line without z, a GENERATE line without its
    increment and a quoted set name read as Abaqus reads them (meshio rejected the first
    three: 'Element type not available', ragged points, 'Couldn't read file')."""
    plain = _beam_deck("*NSET, NSET=ROOT, GENERATE\n1, 2, 1\n*BOUNDARY\nROOT, ENCASTRE\n")
    deck = _beam_deck("*NSET, NSET=ROOT, GENERATE\n1, 2\n*BOUNDARY\nROOT, ENCASTRE\n",
                      head='*Element, type=b31, elset="BEAM"')
    deck = deck.replace("\n2, 0.025, 0.0, 0.0\n", "\n2, 0.025, 0.0\n")
    assert "\n2, 0.025, 0.0\n" in deck
    comp = _same_deck(tmp_path, deck, plain)
    assert comp.supported


def _plate_deck(thickness: float, n: int = 5) -> str:
    """A 1 m square of n x n S4 shells, ELSET=PLATE, steel, ``*SHELL SECTION`` last."""
    ids = {(i, j): 1 + i + (n + 1) * j for j in range(n + 1) for i in range(n + 1)}
    nodes = [f"{k}, {i / n}, {j / n}, 0." for (i, j), k in ids.items()]
    cells = [f"{1 + i + n * j}, {ids[i, j]}, {ids[i + 1, j]}, {ids[i + 1, j + 1]}, "
             f"{ids[i, j + 1]}" for j in range(n) for i in range(n)]
    return "\n".join(["*NODE", *nodes, "*ELEMENT, TYPE=S4, ELSET=PLATE", *cells,
                      "*MATERIAL, NAME=STEEL", "*ELASTIC", "2.1e11, 0.3", "*DENSITY", "7800.",
                      "*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL", f"{thickness}"]) + "\n"


def test_a_deck_sections_faults_name_its_keyword_and_line_not_a_toml_block(tmp_path, capsys):
    """A section block the deck wrote is named by its keyword and line, in the deck and through
    a component file over it (it had been '[[shell]] #1', a block no file holds)."""
    (tmp_path / "thin.inp").write_text(_plate_deck(1e-6))
    (tmp_path / "over.toml").write_text('abaqus = "thin.inp"\n')
    line = _plate_deck(1e-6).splitlines().index("*SHELL SECTION, ELSET=PLATE, MATERIAL=STEEL")
    for path, where in (("thin.inp", f"(line {line + 1})"),
                        ("over.toml", f"(line {line + 1} of thin.inp)")):
        assert main(["modes", str(tmp_path / path), "--count", "8"]) == 2
        err = capsys.readouterr().err
        assert f"{path}: *SHELL SECTION, ELSET=PLATE {where}: thickness 1e-06" in err, err
        assert "[[shell]]" not in err, err


def test_a_cell_set_missing_from_a_truncated_mesh_names_the_mesh(tmp_path, capsys):
    """A component file over a mesh cut short: the cell set it names is missing from that
    mesh, and the message says which file that is."""
    text = _plate_deck(0.01)
    cells = text.splitlines()[text.splitlines().index("*ELEMENT, TYPE=S4, ELSET=PLATE") + 1:]
    (tmp_path / "cut.inp").write_text(text[:text.index("*ELEMENT")] + "*ELEMENT, TYPE=S4\n"
                                      + "\n".join(cells[:3]) + "\n")
    (tmp_path / "c.toml").write_text(
        'mesh = "cut.inp"\nshell = [{ cells = "PLATE", material = "s", thickness = 0.01 }]\n'
        "[materials.s]\nE = 2.1e11\nnu = 0.3\nrho = 7800.0\n")
    assert main(["modes", str(tmp_path / "c.toml"), "--count", "4"]) == 2
    err = capsys.readouterr().err
    assert "the mesh cut.inp has no cell set 'PLATE'" in err, err


def test_a_bad_element_is_named_by_its_node_labels_not_a_block_index(tmp_path, capsys):
    """A zero-length beam of the deck: its nodes' labels (102, 103) name it, where the message
    had said 'element 1', an index within the block the user never wrote."""
    text = _frame_deck("*BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=RECT\n0.02, 0.01\n"
                       "*BEAM SECTION, ELSET=ARM, MATERIAL=AL, SECTION=RECT\n0.02, 0.01")
    (tmp_path / "frame.inp").write_text(text.replace("103, 1.0, 0.0, 0.0", "103, 0.5, 0.0, 0.0"))
    assert main(["modes", str(tmp_path / "frame.inp"), "--count", "4"]) == 2
    err = capsys.readouterr().err
    assert "ELSET=BARS (line 23): the line cell of nodes [102, 103] has zero length" in err, err


def test_a_deck_without_density_and_what_is_not_read_are_named(tmp_path, capsys):
    """A *DENSITY of 0 ended in the eigensolve's scale check ('the mass M's largest entry is
    0 ... an absurd Young's modulus'); a *BEAM SECTION's FOO=1 or ROTARY INERTIA=ISOTROPIC and an
    S4R5 read as S4R went without a word (fuzz round 17)."""
    (tmp_path / "rho0.inp").write_text(_beam_deck().replace(f"*DENSITY\n{RHO}\n",
                                                            "*DENSITY\n0.\n"))
    assert main(["modes", str(tmp_path / "rho0.inp"), "--count", "1"]) == 2
    assert "the model has no mass: no element or [[mass]] gives any" in capsys.readouterr().err
    section = SECTION.replace("SECTION=RECT", "SECTION=RECT, ROTARY INERTIA=ISOTROPIC")
    f, said = _first_frequency(tmp_path, capsys, _beam_deck(section=section), "r.inp")
    assert any("ROTARY INERTIA=ISOTROPIC: not read" in w for w in said), said
    assert f == pytest.approx(_first_frequency(tmp_path, capsys, _beam_deck(), "b.inp")[0])


# -- orthotropic and anisotropic solids ----------------------------------------------------------
CF = {"E1": 150e9, "E2": 10e9, "E3": 10e9, "nu12": 0.3, "nu13": 0.3, "nu23": 0.4,
      "G12": 5e9, "G13": 5e9, "G23": 3.5e9}


def _compliance(c):
    """The orthotropic compliance on (11, 22, 33, 12, 23, 13)."""
    S = np.zeros((6, 6))
    E = [c["E1"], c["E2"], c["E3"]]
    for i in range(3):
        S[i, i] = 1 / E[i]
    for (i, j), k in {(0, 1): "nu12", (0, 2): "nu13", (1, 2): "nu23"}.items():
        S[i, j] = S[j, i] = -c[k] / E[i]
    S[3, 3], S[4, 4], S[5, 5] = 1 / c["G12"], 1 / c["G23"], 1 / c["G13"]
    return S


def _bar_inp(path, material: str, orientation: str = "", nx: int = 12):
    """A clamped-free bar of nx C3D8 bricks, 0.1 m each, 0.1 x 0.1 m across."""
    gid = lambda i, j, k: 1 + i + (nx + 1) * (j + 2 * k)  # noqa: E731
    lines = ["*NODE"] + [f"{gid(i, j, k)}, {0.1 * i}, {0.1 * j}, {0.1 * k}"
                         for k in range(2) for j in range(2) for i in range(nx + 1)]
    lines += ["*ELEMENT, TYPE=C3D8, ELSET=BAR"]
    lines += [f"{i + 1}, {gid(i, 0, 0)}, {gid(i + 1, 0, 0)}, {gid(i + 1, 1, 0)}, {gid(i, 1, 0)}, "
              f"{gid(i, 0, 1)}, {gid(i + 1, 0, 1)}, {gid(i + 1, 1, 1)}, {gid(i, 1, 1)}"
              for i in range(nx)]
    lines += ["*NSET, NSET=ROOT"] + [", ".join(str(gid(0, j, k)) for k in range(2)
                                                for j in range(2))]
    lines += ["*MATERIAL, NAME=CF", material, "*DENSITY", "1600."]
    lines += [orientation] if orientation else []
    lines += [f"*SOLID SECTION, ELSET=BAR, MATERIAL=CF"
              f"{', ORIENTATION=ORI' if orientation else ''}", ",",
              "*BOUNDARY", "ROOT, 1, 3"]
    path.write_text("\n".join(lines) + "\n")
    return path


def _axial_mode(comp) -> float:
    md = modes(comp.K, comp.M, 30)
    Phi = (comp.T @ md.Phi).reshape(len(comp.nodes), 6, -1)
    axial = np.abs(Phi[:, 0]).sum(axis=0) / np.abs(Phi[:, :3]).sum(axis=(0, 1))
    assert axial.max() > 0.9
    return float(md.frequencies_hz[int(np.argmax(axial > 0.9))])


def test_orthotropic_solids_of_abaqus_in_every_form_are_one_material(tmp_path):
    """*ELASTIC TYPE=ENGINEERING CONSTANTS, ORTHOTROPIC (D from the same constants) and
    ANISOTROPIC (all 21 D) give one stiffness; an *ORIENTATION with the 1-axis along basic y
    is the material with its 1 and 2 axes swapped; the bar's first axial mode follows its
    E_x = E1 (sqrt(E1 / rho) / 4L, 12 bricks: within 0.2%), not D1111 (1% higher)."""
    c = CF
    eng = ("*ELASTIC, TYPE=ENGINEERING CONSTANTS\n"
           f"{c['E1']}, {c['E2']}, {c['E3']}, {c['nu12']}, {c['nu13']}, {c['nu23']}, "
           f"{c['G12']}, {c['G13']}\n{c['G23']}")
    C = np.linalg.inv(_compliance(c))
    ab = [0, 1, 2, 3, 5, 4]  # Abaqus's order 11, 22, 33, 12, 13, 23 in ours
    D = C[np.ix_(ab, ab)]
    ortho = ("*ELASTIC, TYPE=ORTHOTROPIC\n" + ", ".join(repr(D[i, j]) for i, j in (
        (0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2), (3, 3), (4, 4))) + f"\n{D[5, 5]!r}")
    upper = [repr(D[i, j]) for j in range(6) for i in range(j + 1)]
    aniso = ("*ELASTIC, TYPE=ANISOTROPIC\n" + ", ".join(upper[:8]) + "\n"
             + ", ".join(upper[8:16]) + "\n" + ", ".join(upper[16:]))
    comps = [read_component(_bar_inp(tmp_path / f"{k}.inp", m))
             for k, m in (("eng", eng), ("ortho", ortho), ("aniso", aniso))]
    for other in comps[1:]:
        assert abs(other.K - comps[0].K).max() <= 1e-12 * abs(comps[0].K).max()
    swapped = {"E1": c["E2"], "E2": c["E1"], "E3": c["E3"], "nu12": c["nu12"] * c["E2"] / c["E1"],
               "nu13": c["nu23"], "nu23": c["nu13"], "G12": c["G12"], "G13": c["G23"],
               "G23": c["G13"]}
    s = swapped
    turned = read_component(_bar_inp(
        tmp_path / "turned.inp",
        "*ELASTIC, TYPE=ENGINEERING CONSTANTS\n"
        f"{s['E1']}, {s['E2']}, {s['E3']}, {s['nu12']!r}, {s['nu13']}, {s['nu23']}, "
        f"{s['G12']}, {s['G13']}\n{s['G23']}",
        "*ORIENTATION, NAME=ORI\n0., 1., 0., -1., 0., 0.\n3, 0."))
    assert abs(turned.K - comps[0].K).max() <= 1e-9 * abs(comps[0].K).max()
    assert _axial_mode(comps[0]) == pytest.approx(np.sqrt(c["E1"] / 1600.0) / 4.8, rel=2e-3)


def test_an_orthotropic_solid_of_a_component_file_is_the_abaqus_one(tmp_path):
    """[materials] with E1..G23 (or the same as C) and [[solid]] axes, read from a component
    file, give the Abaqus input's stiffness."""
    inp = _bar_inp(tmp_path / "bar.inp", "*ELASTIC, TYPE=ENGINEERING CONSTANTS\n"
                   + ", ".join(str(CF[k]) for k in ("E1", "E2", "E3", "nu12", "nu13", "nu23",
                                                     "G12", "G13")) + f"\n{CF['G23']}")
    ref = read_component(inp)
    C = np.linalg.inv(_compliance(CF))
    mesh = meshio.read(inp)
    for mat in ({**CF, "rho": 1600.0}, {"C": (0.5 * (C + C.T)).tolist(), "rho": 1600.0}):
        comp = build_component({"name": "bar", "materials": {"cf": mat},
                                "solid": [{"cells": "BAR", "material": "cf",
                                           "axes": [[1, 0, 0], [0, 1, 0]]}],
                                "support": [{"nodes": "ROOT", "dofs": "123"}]}, mesh)
        assert abs(comp.K - ref.K).max() <= 1e-9 * abs(ref.K).max()


def test_bad_orientations_and_elastic_constants_are_errors_naming_their_lines(tmp_path):
    """Fuzz round 22: two *ORIENTATION, NAME=ORI blocks took the first silently; an angle
    'nan' blamed the *SOLID SECTION's axes; a zero or NaN engineering constant named the TOML
    table the reader hands it to, '[materials.CF]', not the *ELASTIC line."""
    eng = ("*ELASTIC, TYPE=ENGINEERING CONSTANTS\n"
           + ", ".join(str(CF[k]) for k in ("E1", "E2", "E3", "nu12", "nu13", "nu23", "G12",
                                             "G13")) + f"\n{CF['G23']}")
    ori = "*ORIENTATION, NAME=ORI\n0., 1., 0., -1., 0., 0.\n3, 0."
    cases = {
        "dup": (eng, ori + "\n" + ori, r"\*ORIENTATION \(line \d+\): \*ORIENTATION, NAME=ORI "
                                       r"is defined twice \(first at .*line \d+\)"),
        "nan": (eng, ori.replace("3, 0.", "3, nan"),
                r"\*ORIENTATION \(line \d+\): the additional rotation's angle must be a finite"),
        "zero": (eng.replace(f"{CF['E2']}", "0.", 1), None,
                 r"\*ELASTIC \(line \d+\): E2 must be > 0, got 0.0"),
        "nanE": (eng.replace(f"{CF['E2']}", "nan", 1), None,
                 r"\*ELASTIC \(line \d+\): E2 must be a finite number"),
    }
    for name, (mat, orientation, message) in cases.items():
        with pytest.raises(ModelError, match=message):
            read_component(_bar_inp(tmp_path / f"{name}.inp", mat, orientation))
