"""``epa modes``: published benchmarks through mesh files, model checks in the output, exit codes."""

import json
import re
import shutil
import subprocess
import textwrap

import meshio
import numpy as np
import pytest
from arm import write_arm
from test_io import BAD_CASES, EXAMPLE_TOML, example_mesh, write_bad_case, write_example, write_gmsh

from reduction.cli import main


def run(capsys, *argv):
    """``epa`` through :func:`main`: (exit code, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def modes_json(capsys, path, count):
    code, out, err = run(capsys, "modes", path, "--count", count, "--json")
    assert code == 0, err
    return json.loads(out), err


# -- published benchmarks -------------------------------------------------------------------------
FV2_HZ = np.array([11.336] + [17.709] * 7 + [45.345] + [57.390] * 7)
FV12_HZ = np.array([1.622, 2.360, 2.922, 4.233, 4.233, 7.416])


def fv2_mesh(per_arm=4) -> meshio.Mesh:
    """NAFEMS FV2 double cross: 8 arms of 5 m at 45 deg from a common centre node."""
    pts, lines = [np.zeros(3)], []
    for k in range(8):
        d = np.array([np.cos(np.pi * k / 4), np.sin(np.pi * k / 4), 0.0])
        prev = 0
        for j in range(1, per_arm + 1):
            pts.append(5.0 * j / per_arm * d)
            lines.append([prev, len(pts) - 1])
            prev = len(pts) - 1
    m = meshio.Mesh(np.array(pts), [("line", np.array(lines))])
    m.cell_sets = {"frame": [np.arange(len(lines))]}
    m.point_sets = {"ends": per_arm * np.arange(1, 9)}
    return m


FV2_TOML = """\
name = "fv2"
mesh = "fv2.inp"
[materials.steel]
E = 200e9
nu = 0.3
rho = 8000
[[beam]]
cells = "frame"
material = "steel"
A = 0.015625                 # 0.125 m square
Iy = 2.0345052083333335e-05  # a^4 / 12
Iz = 2.0345052083333335e-05
J = 3.4332275390625e-05      # 0.1406 a^4 (torsion is held by the supports)
theory = "euler-bernoulli"
[[support]]                  # in-plane problem: out-of-plane motion suppressed everywhere
nodes = "frame"
dofs = "345"
[[support]]                  # pinned arm ends
nodes = "ends"
dofs = "12"
"""


def test_nafems_fv2_pin_ended_double_cross_through_abaqus_file(tmp_path, capsys):
    fv2_mesh().write(tmp_path / "fv2.inp")
    (tmp_path / "fv2.toml").write_text(FV2_TOML)
    r, err = modes_json(capsys, tmp_path / "fv2.toml", 16)
    assert r["rigid_body_modes"] == 0 and r["supported"] and r["warnings"] == [] and err == ""
    assert r["dofs"] == 33 * 3 - 8 * 2  # ux uy rz per node, ends pinned
    np.testing.assert_allclose(r["frequencies_hz"], FV2_HZ, rtol=0.01)
    assert np.isclose(r["mass"], 8000 * 0.015625 * 40.0, rtol=1e-12)


def test_nafems_fv2_through_nastran_file_with_property_id_cells(tmp_path, capsys):
    m = fv2_mesh()
    m.points = np.round(m.points, 9)  # meshio's Nastran writer fails on 17-digit coordinates
    m.cell_data = {"nastran:ref": [np.full(32, 7)]}
    m.cell_sets, m.point_sets = {}, {}
    m.write(tmp_path / "fv2.bdf")
    ends = ", ".join(str(4 * k) for k in range(1, 9))
    toml = FV2_TOML.replace('mesh = "fv2.inp"', 'mesh = "fv2.bdf"').replace(
        'cells = "frame"', 'cells = "PID7"').replace('nodes = "frame"', 'nodes = "PID7"').replace(
        'nodes = "ends"', f"nodes = [{ends}]")
    (tmp_path / "fv2.toml").write_text(toml)
    r, _ = modes_json(capsys, tmp_path / "fv2.toml", 16)
    np.testing.assert_allclose(r["frequencies_hz"], FV2_HZ, rtol=0.01)


FV12_TOML = """\
name = "fv12"
mesh = "fv12.msh"
[materials.steel]
E = 200e9
nu = 0.3
rho = 8000
[[shell]]
cells = "plate"
material = "steel"
thickness = 0.05
"""


def test_nafems_fv12_free_square_plate_through_gmsh_file(tmp_path, capsys):
    n = 16
    x = np.linspace(0.0, 10.0, n + 1)
    X, Y = np.meshgrid(x, x, indexing="ij")
    pts = np.column_stack([X.ravel(order="F"), Y.ravel(order="F"), np.zeros(X.size)])
    i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    k = i + (n + 1) * j
    m = meshio.Mesh(pts, [("quad", np.column_stack([k, k + 1, k + n + 2, k + n + 1]))])
    m.cell_sets = {"plate": [np.arange(n * n)]}
    m.point_sets = {}
    write_gmsh(m, tmp_path / "fv12.msh")
    (tmp_path / "fv12.toml").write_text(FV12_TOML)
    r, _ = modes_json(capsys, tmp_path / "fv12.toml", 12)
    assert r["rigid_body_modes"] == 6 and r["parts"] == 1 and not r["supported"]
    f = np.array(r["frequencies_hz"])
    assert np.all(f[:6] == 0) and np.all(np.diff(f) >= 0)
    np.testing.assert_allclose(f[6:], FV12_HZ, rtol=0.02)


# -- the report around the frequencies ------------------------------------------------------------
def test_free_example_reports_six_rigid_body_modes_and_its_mass_properties(tmp_path, capsys):
    # free (no support, no spring to ground); a 20 mm dish keeps the pencil well conditioned
    path = write_example(tmp_path, "inp", toml=EXAMPLE_TOML.replace(
        '[[support]]\nnodes = "root"\ndofs = "123456"\n', "").replace(
        "[[spring]]\na = [1.4, 0, 0.2]\nk = [1e5, 1e5, 1e5, 10, 10, 10]\n", "").replace(
        "thickness = 0.002", "thickness = 0.02"))
    r, err = modes_json(capsys, path, 10)
    assert err == "" and r["warnings"] == []
    assert r["rigid_body_modes"] == 6 and r["expected_rigid_body_modes"] == 6 and r["parts"] == 1
    f = np.array(r["frequencies_hz"])
    assert len(f) == 10 and np.all(f[:6] == 0) and np.all(f[6:] > 0) and np.all(np.diff(f) >= 0)
    # hub, dish, boom, tip mass, 0.5 kg on node 0: (mass, centre)
    parts = [(2700 * 0.2**3, [0, 0, 0.1]), (2700 * 0.02 * 0.8**2, [0, 0, 0.2]),
             (2700 * 1e-3 * 1.0, [0.9, 0, 0.2]), (40.0, [1.4, 0, 0.2]), (0.5, [-0.1, -0.1, 0])]
    m_total = sum(m for m, _ in parts)
    assert np.isclose(r["mass"], m_total, rtol=1e-9)
    center = sum(m * np.array(c) for m, c in parts) / m_total
    np.testing.assert_allclose(r["center_of_mass"], center, rtol=1e-9, atol=1e-12)
    for key in ("dofs", "inertia", "bodies", "name", "model"):
        assert key in r


def test_supported_example_has_no_rigid_body_modes(tmp_path, capsys):
    r, _ = modes_json(capsys, write_example(tmp_path, "msh"), 5)
    assert r["rigid_body_modes"] == 0 and r["supported"] and r["frequencies_hz"][0] > 0


def test_disconnected_parts_are_reported_not_accepted(tmp_path, capsys):
    # a boom that stops 0.1 m short of the dish: two parts, twelve rigid-body modes free-free
    m = example_mesh()
    boom_nodes = np.unique(m.cells[3].data)
    m.points[boom_nodes[1:], 0] += 0.1
    m.points = np.vstack([m.points, m.points[boom_nodes[0]] + [0.1, 0, 0]])
    m.cells[3].data[0, 0] = len(m.points) - 1
    toml = EXAMPLE_TOML.replace('[[support]]\nnodes = "root"\ndofs = "123456"\n', "").replace(
        "[[spring]]\na = [1.4, 0, 0.2]\nk = [1e5, 1e5, 1e5, 10, 10, 10]\n", "").replace(
        "[1.4, 0, 0.2]", "[1.5, 0, 0.2]")
    path = write_example(tmp_path, "inp", mesh=m, toml=toml)
    r, err = modes_json(capsys, path, 14)
    assert r["parts"] == 2 and r["rigid_body_modes"] == 12
    assert any("2 parts" in w for w in r["warnings"])
    assert "epa: warning:" in err and "2 parts" in err
    code, out, err = run(capsys, "modes", path, "--count", 14)
    assert code == 0 and "2 parts" in out and "epa: warning:" in err


def test_readable_table_lists_every_mode(tmp_path, capsys):
    code, out, _ = run(capsys, "modes", write_example(tmp_path, "inp"), "--count", 4)
    assert code == 0
    rows = [ln.split() for ln in out.splitlines() if ln.strip()[:1].isdigit()]
    assert [int(r[0]) for r in rows] == [1, 2, 3, 4]
    assert "supported" in out and "DOFs" in out


# -- bad input: exit code 2, a message on stderr, nothing on stdout -------------------------------
@pytest.mark.parametrize("case", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_exits_2_with_the_message_on_stderr(tmp_path, capsys, case):
    code, out, err = run(capsys, "modes", write_bad_case(tmp_path, case), "--count", 6)
    assert code == 2 and out == ""
    assert err.startswith("epa: error: ") and "rotor.toml" in err


def test_missing_file_and_bad_count_exit_2(tmp_path, capsys):
    code, out, err = run(capsys, "modes", tmp_path / "none.toml")
    assert code == 2 and out == "" and err.startswith("epa: error: ") and "none.toml" in err
    code, out, err = run(capsys, "modes", write_example(tmp_path), "--count", 0)
    assert code == 2 and out == "" and "--count must be >= 1" in err


@pytest.mark.parametrize("variable, value, message", [
    ("EPA_SPMM", "bogus", "EPA_SPMM=bogus: unknown sparse product backend 'bogus'"),
    ("EPA_FACTOR", "bogus", "EPA_FACTOR=bogus: unknown factorisation backend 'bogus'"),
])
def test_a_bad_backend_variable_exits_2_before_any_work(tmp_path, capsys, monkeypatch, variable,
                                                        value, message):
    """Even on a model too small to reach the products or factorisations that read it: exit 2
    naming the variable, nothing on stdout."""
    path = write_example(tmp_path)
    monkeypatch.setenv(variable, value)
    code, out, err = run(capsys, "modes", path, "--count", 3, "--json")
    assert code == 2 and out == "" and err.startswith(f"epa: error: {message}"), err


def test_an_unavailable_backend_is_bad_input_not_a_bug(tmp_path, capsys, monkeypatch):
    """A backend asked for that is not installed here: exit 2 with the way to install it (it was
    an internal error, exit 3)."""
    from reduction import factor as fac

    monkeypatch.setattr(fac, "HAVE_CHOLMOD", False)
    monkeypatch.setenv("EPA_FACTOR", "cholmod")
    code, out, err = run(capsys, "modes", write_example(tmp_path), "--count", 3)
    assert code == 2 and out == "", err
    assert err.startswith("epa: error: EPA_FACTOR=cholmod: factorisation backend 'cholmod' is not "
                          "available here: install scikit-sparse"), err


def test_system_file_of_one_component_has_the_component_modes(tmp_path, capsys):
    """A TOML with ``components`` is a system file; one free component: the same modes."""
    write_example(tmp_path, "inp")
    sys_path = tmp_path / "system.toml"
    sys_path.write_text('name = "one"\ncomponents = { rotor = "rotor.toml" }\n')
    code, out, err = run(capsys, "modes", sys_path, "--count", 10, "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["kind"] == "system"
    code, out_c, err = run(capsys, "modes", tmp_path / "rotor.toml", "--count", 10, "--json")
    assert code == 0, err
    c = json.loads(out_c)
    assert r["dofs"] == c["dofs"] and r["rigid_body_modes"] == c["rigid_body_modes"]
    fs, fc = np.array(r["frequencies_hz"]), np.array(c["frequencies_hz"])
    flex = fc > 0
    np.testing.assert_allclose(fs[flex], fc[flex], rtol=1e-8)


@pytest.mark.skipif(shutil.which("epa") is None, reason="console script not installed")
def test_console_script_runs_epa_modes(tmp_path):
    good, bad = tmp_path / "good", tmp_path / "bad"
    good.mkdir()
    bad.mkdir()
    ok = subprocess.run(["epa", "modes", str(write_example(good, "inp")), "--count", "3", "--json"],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(ok.stdout)["rigid_body_modes"] == 0
    fail = subprocess.run(["epa", "modes", str(write_bad_case(bad, BAD_CASES[4]))],
                          capture_output=True, text=True, timeout=120)
    assert fail.returncode == 2 and fail.stdout == ""
    assert fail.stderr.startswith("epa: error: ") and "thickness must be > 0" in fail.stderr


SPRING_BAR_TOML = """\
mesh = "bar.inp"
[materials.steel]
E = 200e9
nu = 0.3
rho = 8000
[[beam]]
cells = "bar"
material = "steel"
A = 1e-4
Iy = 1e-9
Iz = 1e-9
J = 2e-9
"""


def _bar(tmp_path, toml):
    import fe.meshes

    fe.meshes.beam_line([0, 0, 0], [1, 0, 0], 4, name="bar").write(tmp_path / "bar.inp")
    (tmp_path / "bar.toml").write_text(SPRING_BAR_TOML + textwrap.dedent(toml))
    return tmp_path / "bar.toml"


def test_spring_to_ground_on_a_free_bar_is_flagged_by_the_ground_check(tmp_path, capsys):
    path = _bar(tmp_path, """\
        [[spring]]
        a = [1, 0, 0]
        k = [1e3, 0, 0, 0, 0, 0]
        """)
    r, err = modes_json(capsys, path, 8)
    assert r["rigid_body_modes"] == 5 and r["expected_rigid_body_modes"] is None
    assert any("ground check" in w for w in r["warnings"]) and "ground check" in err
    # the axial mode on the spring: a rod of mass m = 0.8 kg on k = 1e3, far stiffer in itself
    f_spring = np.sqrt(1e3 / 0.8) / (2 * np.pi)
    assert np.isclose(r["frequencies_hz"][5], f_spring, rtol=1e-3)


def test_supported_model_with_an_unsupported_part_is_flagged(tmp_path, capsys):
    import fe.meshes

    m = fe.meshes.merge(fe.meshes.beam_line([0, 0, 0], [1, 0, 0], 4, name="bar"),
                        fe.meshes.beam_line([0, 1, 0], [1, 1, 0], 4, name="loose"))
    m.write(tmp_path / "bar.inp")
    toml = SPRING_BAR_TOML + textwrap.dedent("""\
        [[beam]]
        cells = "loose"
        material = "steel"
        A = 1e-4
        Iy = 1e-9
        Iz = 1e-9
        J = 2e-9
        [[support]]
        node = 0
        """)
    (tmp_path / "bar.toml").write_text(toml)
    r, err = modes_json(capsys, tmp_path / "bar.toml", 8)
    assert r["parts"] == 2 and r["rigid_body_modes"] == 6
    assert any("supports do not reach" in w for w in r["warnings"]) and "epa: warning:" in err


def test_mass_on_a_spider_and_a_spring_between_coincident_nodes(tmp_path, capsys):
    """Two bars meeting at x = 1 without a shared node, joined by a 6-DOF spring; a 2 kg mass
    carried by a spider on the two far ends: one part, six rigid-body modes, the mass once."""
    import fe.meshes

    a = fe.meshes.beam_line([0, 0, 0], [1, 0, 0], 4, name="bar")
    b = fe.meshes.beam_line([1, 0, 0], [2, 0, 0], 4, name="bar")
    m = meshio.Mesh(np.vstack([a.points, b.points]),
                    [("line", np.vstack([a.cells[0].data, b.cells[0].data + 5]))])
    m.cell_sets = {"bar": [np.arange(8)]}
    m.write(tmp_path / "bar.inp")
    (tmp_path / "bar.toml").write_text(SPRING_BAR_TOML + textwrap.dedent("""\
        [[mass]]
        nodes = [0, 9]
        mass = 2.0
        center = [1.0, 0.0, 0.1]
        [[spring]]
        a = 4
        b = 5
        k = [1e6, 1e6, 1e6, 1e3, 1e3, 1e3]
        """))
    r, _ = modes_json(capsys, tmp_path / "bar.toml", 8)
    assert r["rigid_body_modes"] == 6 and r["parts"] == 1 and r["warnings"] == []
    assert np.isclose(r["mass"], 1.6 + 2.0, rtol=1e-12)
    np.testing.assert_allclose(r["center_of_mass"], [1.0, 0, 2.0 * 0.1 / 3.6], atol=1e-12)
    gap = _bar(tmp_path, "[[spring]]\na = 0\nb = 4\nk = [1, 1, 1, 0, 0, 0]\n")
    code, out, err = run(capsys, "modes", gap, "--count", 3)
    assert code == 2 and out == "" and "1 apart; a spring joins two nodes at one point" in err


@pytest.mark.parametrize("frequency, item", [
    ("1e10", r"the shift frequency 1e\+10 Hz lies above the model's highest natural frequency"),
    ("1e20", r"the shift frequency 1e\+20 Hz lies above"),
    ("1e300", r"shift frequency 1e\+300 Hz: expected a frequency > 0 Hz"),
    ("1e-300", r"shift frequency 1e-300 Hz: expected a frequency > 0 Hz"),
])
def test_a_shift_frequency_beyond_the_model_is_an_error(tmp_path, capsys, frequency, item):
    """--frequency 1e10 on a link gave 4 'rigid-body modes' of 6 and flexible modes 50% off, 1e20
    every mode 0 (exit 0, no warning); 1e300 an internal OverflowError; 1e-300 'sigma=-0'."""
    link = write_arm(tmp_path / "model").parent / "link1.toml"
    code, out, err = run(capsys, "modes", str(link), "--count", "10", "--frequency", frequency)
    assert code == 2 and out == "" and err.startswith(f"epa: error: {link}: "), err
    assert re.search(item, err), err


def test_a_shift_that_leaves_no_modes_is_an_error_on_the_sparse_path(tmp_path, capsys):
    """--frequency 1000 on the small Galileo rotor (7,230 DOFs, modes from 0.69 Hz) bunched
    every shift-inverted eigenvalue at 1/|sigma|: 12 'modes' with residuals of 1.06 and no
    rigid-body mode, exit 0 with warnings (fuzz round 8). Now an error naming the file and
    the shift; a nearer one still gives the modes of no shift at all."""
    model = tmp_path / "model"
    assert main(["galileo", "--size", "small", "--write-model", str(model)]) == 0
    rotor = model / "rotor.toml"
    capsys.readouterr()
    code, out, err = run(capsys, "modes", str(rotor), "--count", "12", "--frequency", "1000")
    assert code == 2 and out == "" and err.startswith(f"epa: error: {rotor}: the eigensolver "
                                                      "did not reach its accuracy"), err
    assert "--frequency places the eigensolver's shift" in err
    base = json.loads(run(capsys, "modes", str(rotor), "--count", "12", "--json")[1])
    near = json.loads(run(capsys, "modes", str(rotor), "--count", "12", "--json",
                          "--frequency", "0.5")[1])
    assert base["rigid_body_modes"] == near["rigid_body_modes"] == 6
    np.testing.assert_allclose(near["frequencies_hz"][6:], base["frequencies_hz"][6:],
                               rtol=1e-9)


def _machine_of_64_kib(monkeypatch):
    """``os.sysconf`` reports 16 pages of 4 KiB of physical memory."""
    import os

    sysconf = os.sysconf
    monkeypatch.setattr(os, "sysconf", lambda name: 16 if name == "SC_PHYS_PAGES"
                        else 4096 if name == "SC_PAGE_SIZE" else sysconf(name))


def test_modes_that_cannot_fit_in_memory_are_an_error_before_any_work(tmp_path, capsys,
                                                                      monkeypatch):
    """Every mode of a 21k-DOF component went to the dense eigensolver and ended in numpy's
    MemoryError (exit 3, 'a bug in epa'): the need is estimated first (here against a
    machine of 64 KiB)."""
    link = write_arm(tmp_path / "model").parent / "link1.toml"
    _machine_of_64_kib(monkeypatch)
    code, out, err = run(capsys, "modes", str(link), "--count", "1000000")
    assert code == 2 and out == "" and err.startswith(f"epa: error: {link}: "), err
    assert re.search(r"modes of a \d+-DOF model need about \d+ GiB of dense arrays \(the "
                     r"dense eigensolver's, for every mode\); this machine has 0 GiB: ask for "
                     r"fewer modes", err), err


def test_a_container_limit_and_ulimit_v_bound_the_memory(tmp_path, monkeypatch):
    """The memory estimates took the machine's physical memory only: under ``ulimit -v`` or in
    a container (cgroup) a request that passed ended in numpy's MemoryError (fuzz round 8).
    The limit is the smallest of the three, the cgroup's from the process's own group or an
    ancestor (v1 and v2 layouts, their "no limit" values ignored)."""
    import resource

    from fe import resources

    v1, v2 = tmp_path / "v1", tmp_path / "v2"
    (v1 / "memory" / "jobs" / "42").mkdir(parents=True)
    (v1 / "memory" / "jobs" / "42" / "memory.limit_in_bytes").write_text("9223372036854771712\n")
    (v1 / "memory" / "jobs" / "memory.limit_in_bytes").write_text(f"{3 * 2**30}\n")
    (v1 / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")
    table = tmp_path / "cgroup"
    table.write_text("5:devices:/\n4:memory:/jobs/42\n0::/\n")
    assert resources._cgroup_limit(v1, table) == 3 * 2**30
    (v2 / "pod" / "c1").mkdir(parents=True)
    (v2 / "pod" / "c1" / "memory.max").write_text("max\n")
    (v2 / "pod" / "memory.max").write_text(f"{2**31}\n")
    table.write_text("0::/pod/c1\n")
    assert resources._cgroup_limit(v2, table) == 2**31
    table.write_text("0::/\n")
    assert resources._cgroup_limit(v2, table) is None
    assert resources._cgroup_limit(v2, tmp_path / "none") is None

    monkeypatch.setattr(resources, "_cgroup_limit", lambda: 2**33)
    monkeypatch.setattr(resource, "getrlimit", lambda which: (2**40, resource.RLIM_INFINITY))
    have, what = resources.memory_limit()
    assert have == min(2**33, resources.physical_memory()) and what
    monkeypatch.setattr(resource, "getrlimit", lambda which: (2**31, resource.RLIM_INFINITY))
    have, what = resources.memory_limit()
    assert have < 2**31 and what == "this process's address-space limit (ulimit -v) leaves"


def test_memory_that_runs_out_all_the_same_is_a_clear_error(tmp_path, capsys, monkeypatch):
    """A MemoryError the estimates did not foresee (another process's memory, a limit met
    inside a solver library) was 'epa: internal error ... a bug in epa', exit 3: it is an
    error saying what could not be allocated and what limits the process, exit 2."""
    from reduction import eigen

    link = write_arm(tmp_path / "model").parent / "link1.toml"

    def no_memory(*args, **kwargs):
        raise MemoryError("Unable to allocate 7.45 GiB for an array with shape (1000000, "
                          "1000) and data type float64")

    monkeypatch.setattr(eigen, "_block_lanczos", no_memory)
    monkeypatch.setattr(eigen, "_dense_shift_invert", no_memory)
    monkeypatch.setattr(eigen, "_null_stiffness_modes", no_memory)
    code, out, err = run(capsys, "modes", str(link), "--count", "10")
    assert code == 2 and out == "", err
    assert err.startswith("epa: error: out of memory: Unable to allocate 7.45 GiB"), err
    assert re.search(r"\(this machine has \d+\.\d GiB\); ask for fewer modes", err), err
    assert "internal error" not in err


def test_a_study_whose_modes_cannot_fit_in_memory_names_the_setting(tmp_path, capsys,
                                                                    monkeypatch):
    """[reduction] modes = 1000000 on the medium model was exit 3, 'a bug in epa' (fuzz round
    8): exit 2 naming the file and the setting (here against a machine of 64 KiB)."""
    system = write_arm(tmp_path / "model", nel=3)
    system.write_text(system.read_text().replace("count = 3\n", "count = 3\nmodes = 100000\n"))
    _machine_of_64_kib(monkeypatch)
    code, out, err = run(capsys, "reduce", str(system), "--out", str(tmp_path / "o"),
                         "--no-plots", "--methods", "pa")
    assert code == 2, err
    assert f"epa: error: {system}: [reduction] modes = 100000: " in err
    assert "of dense arrays" in err and "ask for fewer modes" in err
    assert not (tmp_path / "o").exists()


def test_a_shift_frequency_near_the_modes_gives_the_same_modes_for_a_system_too(tmp_path,
                                                                                 capsys):
    """A system file ignored --frequency (1e20 gave the default modes, exit 0)."""
    system = write_arm(tmp_path / "model")
    link = system.parent / "link1.toml"
    base = json.loads(run(capsys, "modes", str(link), "--count", "10", "--json")[1])
    for f in ("1e-6", "1000"):
        near = json.loads(run(capsys, "modes", str(link), "--count", "10", "--json",
                              "--frequency", f)[1])
        np.testing.assert_allclose(near["frequencies_hz"][6:], base["frequencies_hz"][6:],
                                   rtol=1e-9)
        assert near["rigid_body_modes"] == 6
    # only rigid-body modes asked for: nothing flexible to measure the shift against
    rigid = json.loads(run(capsys, "modes", str(link), "--count", "6", "--json",
                           "--frequency", "100")[1])
    assert rigid["rigid_body_modes"] == 6 and max(rigid["frequencies_hz"]) < 1e-3
    at = ["--at", "shoulder=30,elbow=60", "--count", "12", "--json"]
    sys_base = json.loads(run(capsys, "modes", str(system), *at)[1])
    sys_near = json.loads(run(capsys, "modes", str(system), *at, "--frequency", "20")[1])
    np.testing.assert_allclose(sys_near["frequencies_hz"][8:], sys_base["frequencies_hz"][8:],
                               rtol=1e-9)
    code, _, err = run(capsys, "modes", str(system), *at, "--frequency", "1e20")
    assert code == 2 and "the shift frequency 1e+20 Hz lies above" in err, err


def test_a_count_below_the_rigid_body_modes_lists_them_all_for_a_component(tmp_path, capsys):
    """--count 3 on a free link reported rigid_body_modes = 3 (it has 6), as a system file does
    not: the count is raised to the rigid-body modes, with a warning."""
    link = write_arm(tmp_path / "model").parent / "link1.toml"
    code, out, err = run(capsys, "modes", str(link), "--count", "3", "--json")
    r = json.loads(out)
    assert code == 0 and r["rigid_body_modes"] == 6 == r["expected_rigid_body_modes"]
    assert len(r["frequencies_hz"]) == 6 and max(r["frequencies_hz"]) < 1e-3
    assert "--count 3 is below the component's 6 rigid-body modes" in err, err


def test_count_is_capped_at_the_rank_of_m_not_at_the_dofs_with_a_mass_entry(tmp_path, capsys):
    """A CONM2 off its GRID without inertia puts mass on all six DOFs of the GRID with rank
    3: twelve modes of two such GRIDs failed in the eigensolve ("2 of the 11 requested modes
    have no mass"); the count is the rank of M, with the warning."""
    from reduction.eigen import mass_rank

    deck = tmp_path / "conm.bdf"
    deck.write_text(textwrap.dedent("""\
        SOL 103
        CEND
        BEGIN BULK
        GRID,1,,0.,0.,0.
        GRID,2,,1.,0.,0.
        GRID,3,,1.,1.,0.
        CBAR,1,1,1,2,0.,0.,1.
        CBAR,2,1,2,3,0.,0.,1.
        PBAR,1,1,1.e-4,1.e-8,2.e-8,1.e-8
        MAT1,1,2.e11,,0.3,0.
        CONM2,10,2,,2.0,0.,0.,0.5,,
        ,1.,0.1,2.,0.2,0.3,3.
        CONM2,11,3,-1,3.0,1.,2.,0.
        ENDDATA
        """))
    assert main(["modes", str(deck), "--count", "12", "--json"]) == 0
    cap = capsys.readouterr()
    r = json.loads(cap.out)
    assert "--count 12 is more than the 9 DOFs that carry mass (the rank of M)" in cap.err
    assert len(r["frequencies_hz"]) == 9 and r["rigid_body_modes"] == 6
    # the rank by blocks against a dense rank
    from fe.io import read_component

    M = read_component(deck).M
    assert mass_rank(M) == np.linalg.matrix_rank(M.toarray(), tol=1e-12 * abs(M).max()) == 9
    # more than the DOFs too: one warning, with the count given (the DOFs' clamp said
    # "--count 18", and then the mass's "--count 18 is more than the 9")
    assert main(["modes", str(deck), "--count", "30"]) == 0
    err = capsys.readouterr().err
    assert err.count("--count") == 1 and "--count 30 is more than the 9 DOFs" in err, err


def test_a_component_whose_rotations_carry_no_mass_is_an_error_saying_so(tmp_path, capsys):
    """Beams without RHO and a CONM2 without inertia: the rotations carry neither mass nor
    stiffness (a singular pencil); --count below the six rigid-body modes asked for six of a
    pencil of three and the message asked whether every DOF had mass."""
    deck = tmp_path / "pm.bdf"
    deck.write_text("\n".join(["BEGIN BULK", "MAT1,1,7.e10,,0.3", "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9",
                               "GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "GRID,3,,2.,0.,0.",
                               "GRID,4,,3.,0.,0.", "CBAR,1,1,1,2,0.,0.,1.",
                               "CBAR,2,1,2,3,0.,0.,1.", "CBAR,3,1,3,4,0.,0.,1.",
                               "CONM2,10,2,,5.", "ENDDATA"]) + "\n")
    for count in ("3", "10"):
        assert main(["modes", str(deck), "--count", count]) == 2
        err = capsys.readouterr().err
        assert "3 of the component's 6 rigid-body motions carry no mass" in err, err


def test_a_small_system_lists_all_its_modes(tmp_path, capsys):
    """``epa modes SYSTEM --count`` beyond its DOFs listed n - 1 of them (a component lists n)."""
    path = write_arm(tmp_path / "m", nel=4)
    assert main(["modes", str(path), "--at", "shoulder=0,elbow=0", "--count", "1000",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert len(r["frequencies_hz"]) == r["dofs"] == r["dofs_with_mass"]


def test_a_folder_named_as_a_deck_is_an_error_saying_so(tmp_path, capsys):
    (tmp_path / "wing.bdf").mkdir()
    assert main(["modes", str(tmp_path / "wing.bdf")]) == 2
    assert "wing.bdf: Nastran deck is a folder" in capsys.readouterr().err


HINGED_LINK = """\
name = "{name}"
mesh = "{name}.inp"
{support}
[materials.al]
E = 70e9
nu = 0.3
rho = 2700.0
[[beam]]
cells = "beam"
material = "al"
A = 1e-4
Iy = 8.333e-10
Iz = 3.333e-9
J = 1.25e-9
orientation = [0.0, 1.0, 0.0]
[[connection]]
name = "tip"
point = [{tip}, 0, 0]
{spring}"""


def _hinged_beams(d, k: float | None):
    """Two 1 m beams hinged about z at x = 1, the first clamped at x = 0 and, with ``k``, cut
    at x = 0.5 into two coincident nodes joined by a 6-DOF spring of stiffness ``k``."""
    d.mkdir()
    for name, x0, split in (("a", 0.0, k is not None), ("b", 1.0, False)):
        x = list(np.linspace(x0, x0 + 1.0, 11))
        cells = [[i, i + 1] for i in range(10)]
        if split:  # node 6 is a copy of node 5; element 5 starts at it
            x.insert(6, x[5])
            cells = [[i, i + 1] for i in range(5)] + [[i, i + 1] for i in range(6, 11)]
        pts = np.column_stack([x, np.zeros(len(x)), np.zeros(len(x))])
        mesh = meshio.Mesh(pts, [("line", np.array(cells))])
        mesh.cell_sets = {"beam": [np.arange(len(cells))]}
        mesh.write(d / f"{name}.inp")
        support = 'support = [{ nodes = [0], dofs = "123456" }]' if name == "a" else ""
        spring = f"[[spring]]\na = 5\nb = 6\nk = [{k}, {k}, {k}, {k}, {k}, {k}]\n" if split else ""
        (d / f"{name}.toml").write_text(HINGED_LINK.format(
            name=name, support=support, tip=x0 + 1.0, spring=spring))
    (d / "b.toml").write_text((d / "b.toml").read_text() + "[[connection]]\nname = \"root\"\n"
                              "point = [1.0, 0, 0]\n")
    (d / "system.toml").write_text(textwrap.dedent("""\
        name = "hinged"
        [components]
        a = "a.toml"
        b = "b.toml"
        [[joint]]
        a = "a.tip"
        b = "b.root"
        axis = [0, 0, 1]
        release = ["rz"]
        articulation = "elbow"
        [configurations]
        elbow = [0.0, 45.0]
        """))
    return d / "system.toml"


def test_a_stiff_spring_link_keeps_a_hinged_systems_modes_flexible(capsys, tmp_path):
    """A 'rigid' link made of a 1e14 N/m spring (a million times the beam's axial stiffness):
    the clamped beam's bending modes had energy ratios below the 1e-12 rigid limit, and both
    `epa modes` runs listed them as 0 Hz rigid-body modes (3 rigid on a system with one hinge;
    fuzz round 10). The supports' and joints' kinematics fix the count: one mechanism, and
    the frequencies of the uncut beams to 1e-4 (the spring's round-off, eps / ratio)."""
    cut = _hinged_beams(tmp_path / "cut", 1e14)
    ref = _hinged_beams(tmp_path / "ref", None)
    out = {}
    for name, f in (("cut", cut), ("ref", ref)):
        code, text, _ = run(capsys, "modes", str(f), "--at", "elbow=45", "--count", "6",
                            "--json")
        assert code == 0
        out[name] = json.loads(text)
    assert out["cut"]["rigid_body_modes"] == out["ref"]["rigid_body_modes"] == 1
    np.testing.assert_allclose(out["cut"]["frequencies_hz"][1:], out["ref"]["frequencies_hz"][1:],
                               rtol=1e-4)
    # the clamped half alone, a component: no rigid-body mode
    code, text, _ = run(capsys, "modes", str(tmp_path / "cut" / "a.toml"), "--count", "3",
                        "--json")
    assert code == 0 and json.loads(text)["rigid_body_modes"] == 0


FAULTS_SCRIPT = """
import resource, sys, threading
from fe.resources import keep_freed_memory
large = keep_freed_memory(1e18)  # (bytes: far past any memory, glibc's defaults stay)
kept = keep_freed_memory()
import numpy as np

def work():
    for _ in range(5):
        a = np.ones(3_000_000)  # 24 MB, touched
        del a

t = threading.Thread(target=work)
t.start()
t.join()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
work()
print(kept and not large, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def test_freed_memory_is_kept_for_the_next_blocks(tmp_path):
    """``epa`` keeps the memory it frees (fe.resources.keep_freed_memory): a block a thread
    freed serves the next thread's block without fresh pages. Without it glibc gave the
    thread's heap back and the main thread faulted in 24 MB anew (200-700 page faults here;
    on this virtual machine the kernel zeroes each page at 3-4 s a GiB: 10% of a `medium`
    run's CPU time). Not for work whose memory is large beside the machine's (a heap that
    never shrinks grew a 1e6-DOF run past 24 GiB), and not with ``EPA_KEEP_MEMORY=0``."""
    import os
    import sys
    from pathlib import Path

    def run(**env):
        p = subprocess.run([sys.executable, "-c", FAULTS_SCRIPT], capture_output=True,
                           text=True, env={**os.environ, **env},
                           cwd=Path(__file__).resolve().parents[1], check=True)
        kept, faults = p.stdout.split()
        return kept == "True", int(faults)

    kept, faults = run()
    if not kept:
        pytest.skip("not glibc: the allocator's defaults stay")
    default = run(EPA_KEEP_MEMORY="0")
    assert default[0] is False
    assert faults <= 10 < 100 <= default[1], (faults, default)
