"""One system in two unit systems (m-kg-s and um-kg-s, ANSYS's uMKS): every result of the
full order and of the reduced models is the same physics, so the same numbers once converted
(fuzz round 9: in um-kg-s two flexible modes of every reduced model were counted rigid, and
`epa evaluate` refused the folder `epa reduce` had just written)."""

import json

import meshio
import numpy as np
import pytest

from reduction.cli import main


def _write(d, s):
    """A rigid hub, a hinge about y, a shell plate, a fixed joint turned 30 deg about
    (1, 1, 1) and a beam boom with a tip mass; lengths times ``s`` (E and rho converted)."""
    d.mkdir()
    E, rho = 7e10 / s, 2700.0 / s**3
    x, y = np.meshgrid(np.linspace(0, s, 7), np.linspace(0, 0.6 * s, 5), indexing="ij")
    pts = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    idx = lambda i, j: 5 * i + j  # noqa: E731
    quads = np.array([[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]
                      for i in range(6) for j in range(4)])
    meshio.write(d / "plate.inp", meshio.Mesh(pts, [("quad", quads)],
                                               cell_sets={"p": [np.arange(len(quads))]},
                                               point_sets={"x0": np.flatnonzero(x.ravel() == 0)}))
    axis = np.array([0, 1, 0.2]) / np.linalg.norm([0, 1, 0.2])
    boom = np.array([s, 0.6 * s, 0]) + np.outer(np.linspace(0, 1.5 * s, 11), axis)
    meshio.write(d / "boom.inp", meshio.Mesh(boom, [("line", np.c_[np.arange(10),
                                                                   np.arange(1, 11)])],
                                              cell_sets={"b": [np.arange(10)]}))
    mat = f"[materials.al]\nE = {E}\nnu = 0.33\nrho = {rho}\n"
    (d / "plate.toml").write_text(
        f'name = "plate"\nmesh = "plate.inp"\n{mat}[[shell]]\ncells = "p"\nmaterial = "al"\n'
        f'thickness = {0.004 * s}\n[[connection]]\nname = "root"\npoint = [0, {0.3 * s}, 0]\n'
        f'nodes = "x0"\n[[connection]]\nname = "corner"\npoint = [{s}, {0.6 * s}, 0]\n')
    (d / "boom.toml").write_text(
        f'name = "boom"\nmesh = "boom.inp"\n{mat}[[beam]]\ncells = "b"\nmaterial = "al"\n'
        f"A = {2e-4 * s**2}\nIy = {3e-9 * s**4}\nIz = {6e-9 * s**4}\nJ = {5e-9 * s**4}\n"
        f"[[mass]]\nnode = 10\nmass = 2.0\ninertia = "
        f"{[v * s * s for v in (0.01, 0.02, 0.015, 0.001, 0.0, 0.002)]}\n"
        f'[[connection]]\nname = "root"\npoint = [{s}, {0.6 * s}, 0]\n'
        f'[[connection]]\nname = "tip"\npoint = {boom[-1].tolist()}\n')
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
            if method != "cb":  # (the kept modes exact, to the eigensolver's accuracy)
                assert max(ra["kept_max_rel_error"], rb["kept_max_rel_error"]) < 1e-7, method


def test_a_folder_in_um_kg_s_reads_back_and_evaluates_as_in_m_kg_s(runs, capsys):
    got = {}
    for k, d in runs.items():
        capsys.readouterr()
        assert main(["evaluate", str(d), "--at", "q=45", "--method", "epa-system",
                     "--json"]) == 0, capsys.readouterr().err
        got[k] = json.loads(capsys.readouterr().out)
    fa, fb = (np.asarray(got[k]["methods"]["epa-system"]["frequencies_hz"]) for k in ("m", "um"))
    np.testing.assert_allclose(fb[:12], fa[:12], rtol=1e-6, atol=1e-9)
