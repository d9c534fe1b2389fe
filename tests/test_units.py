"""One system in two unit systems (m-kg-s and um-kg-s, ANSYS's uMKS): every result of the
full order and of the reduced models is the same physics, so the same numbers once converted
(fuzz round 9: in um-kg-s two flexible modes of every reduced model were counted rigid, and
`epa evaluate` refused the folder `epa reduce` had just written)."""

import json

import meshio
import numpy as np
import pytest

from fe.meshes import beam_line, plate
from reduction.cli import main


def _write(d, s):
    """A rigid hub, a hinge about y, a shell plate, a fixed joint turned 30 deg about
    (1, 1, 1) and a beam boom with a tip mass; lengths times ``s`` (E and rho converted)."""
    d.mkdir()
    E, rho = 7e10 / s, 2700.0 / s**3
    meshio.write(d / "plate.inp", plate(s, 0.6 * s, 6, 4, name="p"))
    axis = np.array([0, 1, 0.2]) / np.linalg.norm([0, 1, 0.2])
    tip = np.array([s, 0.6 * s, 0]) + 1.5 * s * axis
    meshio.write(d / "boom.inp", beam_line([s, 0.6 * s, 0], tip, 10, name="b"))
    mat = f"[materials.al]\nE = {E}\nnu = 0.33\nrho = {rho}\n"
    (d / "plate.toml").write_text(
        f'name = "plate"\nmesh = "plate.inp"\n{mat}[[shell]]\ncells = "p"\nmaterial = "al"\n'
        f'thickness = {0.004 * s}\n[[connection]]\nname = "root"\npoint = [0, {0.3 * s}, 0]\n'
        f'nodes = "xmin"\n[[connection]]\nname = "corner"\npoint = [{s}, {0.6 * s}, 0]\n')
    (d / "boom.toml").write_text(
        f'name = "boom"\nmesh = "boom.inp"\n{mat}[[beam]]\ncells = "b"\nmaterial = "al"\n'
        f"A = {2e-4 * s**2}\nIy = {3e-9 * s**4}\nIz = {6e-9 * s**4}\nJ = {5e-9 * s**4}\n"
        f"[[mass]]\nnode = 10\nmass = 2.0\ninertia = "
        f"{[v * s * s for v in (0.01, 0.02, 0.015, 0.001, 0.0, 0.002)]}\n"
        f'[[connection]]\nname = "root"\npoint = [{s}, {0.6 * s}, 0]\n'
        f'[[connection]]\nname = "tip"\npoint = {tip.tolist()}\n')
    (d / "hub.toml").write_text(
        f'name = "hub"\n[rigid]\nmass = 50.0\ninertia = '
        f"{[v * s * s for v in (4, 5, 6, 0.3, -0.2, 0.1)]}\ncenter = "
        f"{[-0.3 * s, 0.3 * s, 0.05 * s]}\n[[connection]]\nname = \"mount\"\n"
        f"point = [0, {0.3 * s}, 0]\n")
    (d / "system.toml").write_text(
        'name = "sat"\ncomponents = { hub = "hub.toml", plate = "plate.toml", boom = '
        '"boom.toml" }\n[[joint]]\nname = "hinge"\na = "hub.mount"\nb = "plate.root"\n'
        'axis = [0, 1, 0]\narticulation = "q"\nrelease = ["rz"]\n[[joint]]\nname = "fix"\n'
        'a = "plate.corner"\nb = "boom.root"\naxis = [1, 1, 1]\nangle0 = 30\n'
        '[[input]]\nname = "torque"\nloads = [{ at = "hub.mount", dof = "ry", value = 1.0 }, '
        '{ at = "plate.root", dof = "ry", value = -1.0 }]\n[[input]]\nname = "push"\n'
        'loads = [{ at = "boom.tip", dof = "uz", value = 1.0 }]\n[[output]]\nname = "tip_y"\n'
        'at = "boom.tip"\ndof = "uy"\n[configurations]\nq = [0, 90]\nevaluate = [45]\n'
        '[response]\nband_hz = [0.0, 30.0]\ndamping = 0.01\n[reduction]\ncount = 4\n'
        'methods = ["pa", "epa-system", "epa-component", "cb"]\n')
    return d / "system.toml"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = {}
    for name, s in (("m", 1.0), ("um", 1e6)):
        d = tmp_path_factory.mktemp(name)
        system = _write(d / "model", s)
        assert main(["reduce", str(system), "--out", str(d / "out"), "--no-plots"]) == 0
        out[name] = d / "out"
    return out


def test_reduced_models_count_the_same_rigid_modes_in_any_length_unit(runs):
    m, um = (json.loads((runs[k] / "summary.json").read_text())["results"] for k in ("m", "um"))
    for a, b in zip(m, um, strict=True):
        np.testing.assert_allclose(b["full"]["frequencies_hz"], a["full"]["frequencies_hz"],
                                   rtol=1e-7)
        assert a["full"]["rigid_body_modes"] == b["full"]["rigid_body_modes"] == 7
        for method, ra in a["methods"].items():
            rb = b["methods"][method]
            assert ra["rigid_body_modes"] == rb["rigid_body_modes"] == 7, method
            if method != "cb" and a["design"]:  # (kept modes exact, as the eigensolver)
                # (in um-kg-s a test of the rigid motions in lengths took a basis that held
                # them to 1e-2 um for exact, and EP&A-system's kept modes came out 1.8e-7 low)
                assert max(ra["kept_max_rel_error"], rb["kept_max_rel_error"]) < 1e-8, method


def test_a_folder_in_um_kg_s_reads_back_and_evaluates_as_in_m_kg_s(runs, capsys):
    got = {}
    for k, d in runs.items():
        capsys.readouterr()
        assert main(["evaluate", str(d), "--at", "q=45", "--method", "epa-system",
                     "--json"]) == 0, capsys.readouterr().err
        got[k] = json.loads(capsys.readouterr().out)
    fa, fb = (np.asarray(got[k]["methods"]["epa-system"]["frequencies_hz"]) for k in ("m", "um"))
    np.testing.assert_allclose(fb[:12], fa[:12], rtol=1e-6, atol=1e-9)


def _block_and_arm(d):
    """A stiff aluminium block (hexahedra) hinged by a spider on one face to a steel beam arm
    with a tip mass; CB only."""
    d.mkdir()
    n = (9, 7, 5)
    g = np.stack(np.meshgrid(*[np.linspace(0, s, k) for s, k in zip((0.4, 0.3, 0.2), n,
                                                                     strict=True)],
                             indexing="ij"), -1).reshape(-1, 3)
    at = lambda i, j, k: (i * n[1] + j) * n[2] + k  # noqa: E731
    hexes = np.array([[at(i, j, k), at(i + 1, j, k), at(i + 1, j + 1, k), at(i, j + 1, k),
                       at(i, j, k + 1), at(i + 1, j, k + 1), at(i + 1, j + 1, k + 1),
                       at(i, j + 1, k + 1)]
                      for i in range(n[0] - 1) for j in range(n[1] - 1) for k in range(n[2] - 1)])
    meshio.write(d / "block.inp", meshio.Mesh(g, [("hexahedron", hexes)],
                                              cell_sets={"v": [np.arange(len(hexes))]},
                                              point_sets={"face": np.flatnonzero(g[:, 0] > 0.399)}))
    arm = np.array([0.4, 0.15, 0.1]) + np.outer(np.linspace(0, 1.0, 13), [0.0, 1.0, 0.0])
    meshio.write(d / "arm.inp", meshio.Mesh(arm, [("line", np.c_[np.arange(12), np.arange(1, 13)])],
                                            cell_sets={"b": [np.arange(12)]}))
    (d / "block.toml").write_text(
        'name = "block"\nmesh = "block.inp"\n[materials.al]\nE = 7e10\nnu = 0.3\nrho = 2700\n'
        '[[solid]]\ncells = "v"\nmaterial = "al"\n[[connection]]\nname = "j"\n'
        'point = [0.4, 0.15, 0.1]\nnodes = "face"\n')
    (d / "arm.toml").write_text(
        'name = "arm"\nmesh = "arm.inp"\n[materials.st]\nE = 2.1e11\nnu = 0.3\nrho = 7850\n'
        '[[beam]]\ncells = "b"\nmaterial = "st"\nA = 2e-4\nIy = 2e-9\nIz = 6e-9\nJ = 4e-9\n'
        '[[mass]]\nnode = 12\nmass = 1.0\n[[connection]]\nname = "r"\npoint = [0.4, 0.15, 0.1]\n')
    (d / "system.toml").write_text(
        'name = "blk"\ncomponents = { block = "block.toml", arm = "arm.toml" }\n[[joint]]\n'
        'name = "h"\na = "block.j"\nb = "arm.r"\naxis = [0, 0.3, 1]\narticulation = "q"\n'
        'release = ["rz"]\n[[input]]\nname = "g"\nloads = [{ at = "arm.node:12", dof = "uz", '
        'value = 1.0 }]\n[[output]]\nname = "b"\nat = "arm.node:12"\ndof = "uy"\n'
        '[configurations]\nq = [0, 90]\nevaluate = [37]\n[response]\nband_hz = [0.0, 60.0]\n'
        '[reduction]\ncount = 3\nmethods = ["cb"]\n')
    return d / "system.toml"


def test_a_craig_bampton_basis_of_rigid_motions_is_saved_without_round_off_stiffness(
        tmp_path, capsys):
    """A stiff block whose CB basis is its six constraint modes (no fixed-interface mode in
    the band): its reduced K was pure round-off (-4.5e-6 .. 1.6e-6 against entries of 1e10),
    and `epa evaluate` refused the folder `epa reduce` had just written, every method with
    it (fuzz round 9). The round-off is cleared: K = 0, the arm's modes as the full order's."""
    system = _block_and_arm(tmp_path / "model")
    out = tmp_path / "out"
    assert main(["reduce", str(system), "--out", str(out), "--no-plots"]) == 0
    z = np.load(out / "reduced" / "cb" / "block.npz")
    assert z["K"].shape == (6, 6) and not np.any(z["K"])
    capsys.readouterr()
    assert main(["evaluate", str(out), "--at", "q=37", "--json"]) == 0, capsys.readouterr().err


def test_the_coupled_solve_refined_once_reaches_its_round_off_floor(tmp_path):
    """The components' coupled solve of the stiff block hinged to the arm, at a 1 Hz shift:
    its residual ||b - A x|| was 100 times the round-off floor eps || |A| |x| || (the joint's
    Schur complement of the components' rigid motions cancels); one step of iterative
    refinement on the assembled operator brings it to the floor."""
    from reduction.coupled import CoupledFactor, component_factors
    from reduction.io import read_system
    from reduction.system import assemble

    s = read_system(_block_and_arm(tmp_path / "model"))
    system = s[0] if isinstance(s, tuple) else s
    asm = assemble(system, {"q": 0.0})
    sigma = -(2 * np.pi) ** 2
    f = CoupledFactor(component_factors(system, sigma), asm)
    A = (asm.K - sigma * asm.M).tocsr()
    b = asm.M @ np.random.default_rng(0).standard_normal((asm.n, 4))
    ratio = {}
    for refine in (False, True):
        f.refine = refine
        x = f.solve(b)
        floor = np.finfo(float).eps * np.linalg.norm(abs(A) @ np.abs(x))
        ratio[refine] = np.linalg.norm(b - A @ x) / floor
    assert ratio[False] > 10 and ratio[True] < 3, ratio
