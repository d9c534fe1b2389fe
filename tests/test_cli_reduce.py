"""`epa reduce` and `epa galileo` end to end through the files a user sees."""

import json
import re

import numpy as np
import pytest

from reduction.cli import main
from reduction.export import load_component
from reduction.io import read_system
from reduction.reassembly import reassemble


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    """The paper-size Galileo model written as files, cut to two design angles and one between."""
    d = tmp_path_factory.mktemp("galileo-paper")
    assert main(["galileo", "--size", "paper", "--write-model", str(d)]) == 0
    text = (d / "system.toml").read_text()
    text = re.sub(r"clock = \[[^\]]*\]", "clock = [0.0, 120.0]", text, count=1)
    text = re.sub(r"evaluate = \[[^\]]*\]", "evaluate = [60.0]", text, count=1)
    (d / "system.toml").write_text(text)
    return d


@pytest.fixture(scope="module")
def reduced_run(model_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    code = main(["reduce", str(model_dir / "system.toml"), "--out", str(out), "--no-plots"])
    assert code == 0
    return out, json.loads((out / "summary.json").read_text())


def test_summary_has_the_documented_schema(reduced_run):
    out, s = reduced_run
    assert [r["at"] for r in s["results"]] == [{"clock": 0.0}, {"clock": 120.0}, {"clock": 60.0}]
    assert [r["design"] for r in s["results"]] == [True, True, False]
    for r in s["results"]:
        full = r["full"]
        assert {"dofs", "rigid_body_modes", "frequencies_hz", "pseudo_static_gain"} <= set(full)
        assert full["rigid_body_modes"] == 8
        # (the written model lists cb too: its `epa reduce` is the job's first study)
        assert set(r["methods"]) == {"pa", "epa-system", "epa-component", "cb"}
        for me in r["methods"].values():
            assert {"dofs", "rigid_body_modes", "frequencies_hz", "kept", "extraneous_hz",
                    "pseudo_static_gain", "pseudo_static_gain_rel_error"} <= set(me)
            assert all(set(k) == {"full_hz", "reduced_hz", "rel_error", "mac"} for k in me["kept"])
            assert me["rigid_body_modes"] == 8
    assert "timings_s" in s and (out / "report.md").is_file()


def test_design_angles_kept_modes_exact_and_epa_gains_exact_pa_not(reduced_run):
    _, s = reduced_run
    for r in s["results"]:
        if not r["design"]:
            continue
        for name, me in r["methods"].items():
            if name == "cb":  # (projects no mode of the system: exact nowhere; test_craig_bampton)
                continue
            assert me["kept_max_rel_error"] < 1e-8, (name, r["at"])
            assert me["kept_min_mac"] > 0.99999, (name, r["at"])
            err = me["pseudo_static_gain_rel_error"]["gyro_z"]["bearing_torque"]
            if name == "pa":
                assert err > 1e-5, (name, r["at"], err)  # P&A does not preserve the gain
            else:
                assert err < 1e-6, (name, r["at"], err)
    # the component-level model is statically complete at an angle it never saw
    between = s["results"][2]["methods"]["epa-component"]
    assert between["pseudo_static_gain_rel_error"]["gyro_z"]["bearing_torque"] < 1e-6


def test_exported_models_reassemble_to_the_same_frequencies(reduced_run, model_dir):
    out, s = reduced_run
    system = read_system(model_dir / "system.toml")
    for method in ("pa", "epa-system", "epa-component"):
        reduced = {n: load_component(out / "reduced" / method / f"{n}.npz")
                   for n in system.components}
        rs = reassemble(system, reduced, {"clock": 120.0})
        w = np.linalg.eigvalsh(np.linalg.solve(np.linalg.cholesky(rs.M),
                                               np.linalg.solve(np.linalg.cholesky(rs.M), rs.K).T))
        f = np.sqrt(np.clip(np.sort(w), 0, None)) / (2 * np.pi)
        ref = np.array(s["results"][1]["methods"][method]["frequencies_hz"])
        flex = ref > 1e-3
        np.testing.assert_allclose(f[flex], ref[flex], rtol=1e-9)
        z = np.load(out / "reduced" / method / "statespace_clock=120.npz")
        assert z["A"].shape[0] == 2 * rs.n and z["B"].shape == (2 * rs.n, 1)


def test_unknown_method_is_exit_2_and_writes_nothing(model_dir, tmp_path, capsys):
    out = tmp_path / "bad"
    code = main(["reduce", str(model_dir / "system.toml"), "--out", str(out),
                 "--methods", "pa,epa-sytem"])
    err = capsys.readouterr().err
    assert code == 2 and "epa-sytem" in err and "valid methods" in err
    assert not (out / "summary.json").exists()


def test_a_sweep_stream_count_not_a_number_is_exit_2_and_writes_nothing(model_dir, tmp_path,
                                                                          capsys, monkeypatch):
    monkeypatch.setenv("EPA_SWEEP_STREAMS", "two")
    out = tmp_path / "bad"
    code = main(["reduce", str(model_dir / "system.toml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "EPA_SWEEP_STREAMS='two'" in err and "whole number" in err
    assert not out.exists()


def test_projection_not_a_design_angle_is_exit_2(model_dir, tmp_path, capsys):
    code = main(["reduce", str(model_dir / "system.toml"), "--out", str(tmp_path / "x"),
                 "--projection", "clock=45"])
    assert code == 2 and "clock=45" in capsys.readouterr().err


def test_joint_to_a_missing_connection_is_exit_2(model_dir, tmp_path, capsys):
    d = tmp_path / "m"
    d.mkdir()
    for f in model_dir.iterdir():
        (d / f.name).write_bytes(f.read_bytes())
    text = (d / "system.toml").read_text().replace('"platform.mount"', '"platform.mont"', 1)
    (d / "system.toml").write_text(text)
    code = main(["modes", str(d / "system.toml"), "--count", "10"])
    err = capsys.readouterr().err
    assert code == 2 and "mont" in err and "mount" in err


def test_zeros_are_reported_with_their_kind(reduced_run):
    out, s = reduced_run
    for r in s["results"]:
        for model in [r["full"], *r["methods"].values()]:
            typed = model["zeros"]["gyro_z"]["bearing_torque"]
            assert all(z["kind"] in ("imaginary", "real", "complex") for z in typed)
            # zeros_hz lists the anti-resonances: the imaginary-axis zeros only
            hz = [z["hz"] for z in typed if z["kind"] == "imaginary"]
            np.testing.assert_allclose(model["zeros_hz"]["gyro_z"]["bearing_torque"], hz)
            for z in typed:
                if z["kind"] == "real":
                    assert z["omega_rad_s"] == 0.0 and z["sigma_rad_s"] > 0
    assert "## Transmission zeros" in (out / "report.md").read_text()


def test_an_input_without_elastic_response_has_its_gain_error_on_the_largest_pairs_scale(
        tmp_path):
    """Loads that cancel across a locked joint DOF (G's column is zero at full order): the
    pair's Cauchy-Schwarz bound is 0, and its error is measured on the largest pair's scale
    (it was round-off over 1e-300: 1e277 in the summary and the report)."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=6)
    text = path.read_text().replace("[[output]]", """[[input]]
name = "locked_pair"
loads = [{ at = "link1.tip", dof = "uz", value = 1.0 },
         { at = "link2.root", dof = "uz", value = -1.0 }]
[[output]]""", 1)
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods",
                 "pa,epa-system"]) == 0
    s = json.loads((out / "summary.json").read_text())
    for r in s["results"]:
        for o in ("tip_y", "bus_rz"):
            assert r["full"]["pseudo_static_gain"][o]["locked_pair"] == 0.0
            for m in ("pa", "epa-system"):
                me = r["methods"][m]
                assert me["pseudo_static_gain_rel_error"][o]["locked_pair"] < 1e-6
                assert me["frf_band_rel_rms"][o]["locked_pair"] < 1e-3
            # the pair that responds keeps its own scale (EP&A: exact gains at the designs)
            assert not r["design"] or r["methods"]["epa-system"]["pseudo_static_gain_rel_error"][o][
                "elbow_torque"] < 1e-6


def test_per_mode_damping_on_a_model_that_leaves_out_modes_is_a_warning(tmp_path, capsys):
    """``damping = { modes = [...] }`` damps each model's own flexible modes in ascending order:
    the arm's P&A model with ``count = 1`` in 0-200 Hz leaves out the two modes no signal sees,
    and its first flexible mode (81 Hz) is the full order's third: damped 0.001, not 0.004,
    its resonance 4x too high, and nothing said."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=8)
    text = path.read_text().replace("band_hz = [0.0, 40.0]", "band_hz = [0.0, 200.0]")
    text = text.replace("damping = { rayleigh = [0.01, 2e-5] }",
                        "damping = { modes = [0.001, 0.002, 0.004, 0.008, 0.016] }")
    path.write_text(text.replace("count = 3", "count = 1"))
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "pa,cb"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"epa: warning: .*damps each model's own flexible modes in ascending "
                     r"order: at shoulder = 0, elbow = 0 the pa model's flexible mode 1 "
                     r"\([0-9.]+ Hz\) is the full order's mode 3, damped 0.001 instead of "
                     r"0.004", err), err
    assert "the cb model" not in err  # Craig-Bampton keeps every mode: the same ratios


@pytest.mark.parametrize("dofs", ["123", "12", "6", "123456"])
def test_component_level_epa_of_a_partly_supported_component_is_exact_at_the_designs(tmp_path,
                                                                                    dofs):
    """A support that leaves rigid motions (a pin: the three rotations about it) was taken as
    holding the component fast: its attachment flexibility inverted a singular K (13x the
    gain, exit 0) or stopped at a zero pivot (an internal error). Clamped, the bus's rotation
    sees only the shoulder's mechanism: its gains are round-off (errors of 1e5 were reported,
    and zeros compared)."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=8)
    link1 = path.parent / "link1.toml"
    link1.write_text(link1.read_text() + f'[[support]]\npoint = [0, 0, 0]\ndofs = "{dofs}"\n')
    out = tmp_path / "out"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods",
                 "epa-component"]) == 0
    s = json.loads((out / "summary.json").read_text())
    for r in s["results"]:
        me = r["methods"]["epa-component"]
        assert me["rigid_body_modes"] == r["full"]["rigid_body_modes"]
        if r["design"]:
            assert me["pseudo_static_gain_rel_error"]["tip_y"]["elbow_torque"] < 1e-9
        assert me["pseudo_static_gain_rel_error"]["bus_rz"]["elbow_torque"] < 1e-6
        if dofs == "123456":
            assert me["zeros_max_rel_mismatch"]["bus_rz"]["elbow_torque"] is None


def test_component_level_epa_of_a_two_body_component_has_both_bodies_rigid_modes(tmp_path):
    """``bodies = 2`` (link1 in two unjoined halves): its attachment flexibility took one
    body's six rigid modes and stopped at a zero pivot (an internal error)."""
    import meshio
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=8)
    x = np.linspace(0.0, 2.0, 9)
    pts = np.vstack([np.column_stack([x, 0 * x, 0 * x]), [[1.0, 0.0, 0.0]]])
    lines = np.column_stack([np.arange(8), np.arange(1, 9)])
    lines[4, 0] = 9  # the element from x = 1 starts at a node of its own: two parts
    mesh = meshio.Mesh(pts, [("line", lines)])
    mesh.cell_sets = {"tube": [np.arange(8)]}
    mesh.write(path.parent / "link1.inp")
    link1 = path.parent / "link1.toml"
    link1.write_text(link1.read_text().replace('name = "link1"', 'name = "link1"\nbodies = 2'))
    path.write_text(path.read_text().replace("band_hz = [0.0, 40.0]", "band_hz = [0.0, 500.0]"))
    out = tmp_path / "out"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods",
                 "epa-component"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["results"][0]["full"]["rigid_body_modes"] == 14
    for r in s["results"]:
        assert r["methods"]["epa-component"]["rigid_body_modes"] == 14
        if r["design"]:
            assert r["methods"]["epa-component"]["pseudo_static_gain_rel_error"]["tip_y"][
                "elbow_torque"] < 1e-8


def test_a_reduced_model_with_another_rigid_count_than_the_full_order_is_a_warning(
        tmp_path, capsys, monkeypatch):
    """link2 as a Nastran CBAR deck with lumped mass: its torsion carries no mass, and its
    mass-orthonormal P&A basis dropped it: the P&A model had 7 rigid-body modes for the full
    order's 8 and a 0.023 Hz mode, its gains 1e4 off, with exit 0 and nothing said. The basis
    keeps the massless direction now (fuzz round 21): 8 rigid-body modes everywhere, no
    warning; and where a basis still lacks one (the massless directions left out here), the
    count's mismatch is a warning."""
    from reduction import projection

    path = _arm_with_a_deck_link2(tmp_path, [])
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "pa,epa-component"]) == 0
    err = capsys.readouterr().err
    assert "rigid-body modes where the full order has" not in err, err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert all(r["methods"][m]["rigid_body_modes"] == 8 for r in s["results"]
               for m in ("pa", "epa-component"))
    monkeypatch.setattr(projection, "MASSLESS_RTOL", np.inf)
    monkeypatch.setattr(projection.MasslessSplit, "of", classmethod(lambda cls, *a, **k: None))
    assert main(["reduce", str(path), "--out", str(tmp_path / "o2"), "--no-plots", "--methods",
                 "pa,epa-component"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"epa: warning: .*at shoulder = 0, elbow = 0 the pa model has 7 "
                     r"rigid-body modes where the full order has 8", err), err
    assert "the epa-component model has" not in err  # its bases add the rigid-body modes


def test_a_loop_of_joints_with_a_mechanism_is_an_error_naming_the_closing_joint(tmp_path,
                                                                               capsys):
    """link2's tip hinged back to the bus: three collinear hinges leave a mechanism, and
    `epa reduce` stopped with an internal error (RigidBodyCountError); `epa modes` blamed the
    releases without a word of the loop. A loop is an error when the system is read."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=6)
    bus = path.parent / "bus.toml"
    bus.write_text(bus.read_text() + '[[connection]]\nname = "mount2"\npoint = [3.5, 0, 0]\n')
    path.write_text(path.read_text().replace("[[input]]", '''[[joint]]
name = "close"
a = "bus.mount2"
b = "link2.tip"
axis = [0, 0, 1]
release = ["rz"]
[[input]]''', 1))
    loop = (r"system.toml: \[\[joint\]\] 'close': joins 'bus' and 'link2', already joined "
            r"through the other joints: the joints close a loop, and closed loops are not "
            r"supported")
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    assert re.search(r"epa: error: .*" + loop, capsys.readouterr().err)
    assert not (tmp_path / "o").exists()
    # at any angle, whatever the count comes to (a loop at clock = 60 had given a
    # free-floating craft 4 rigid-body modes, exit 0)
    for at in ("shoulder=0,elbow=0", "shoulder=30,elbow=60"):
        assert main(["modes", str(path), "--at", at]) == 2
        assert re.search(loop, capsys.readouterr().err)


def _bar_deck(path, first: int, x0: float, n: int = 40) -> None:
    """A straight free CBAR line along x with Nastran's lumped mass (no rotary inertia)."""
    lines = ["BEGIN BULK", "MAT1,1,70.E9,,0.33,2700.", "PBAR,10,1,1.E-4,1.E-9,1.E-9,2.E-9"]
    lines += [f"GRID,{first + i},,{x0 + 0.05 * i},0.,0." for i in range(n + 1)]
    lines += [f"CBAR,{first + i},10,{first + i},{first + i + 1},0.,1.,0." for i in range(n)]
    path.write_text("\n".join(lines + ["ENDDATA"]) + "\n")


def test_component_epa_with_a_massless_rigid_rotation_is_an_error_naming_the_component(
        tmp_path, capsys):
    """A free CBAR line with lumped mass: its turning about its own axis carries no mass, the
    attachment flexibility's support left it free and PARDISO stopped at a zero pivot (an
    internal error, exit 3); the other methods run."""
    _bar_deck(tmp_path / "upper.bdf", 1, 0.0)
    _bar_deck(tmp_path / "fore.bdf", 41, 2.0)
    (tmp_path / "upper.toml").write_text(
        'name = "upper"\nnastran = "upper.bdf"\n[[connection]]\nname = "elbow"\ngrid = 41\n'
        "[[mass]]\ngrid = 20\nmass = 1.5\n")
    (tmp_path / "fore.toml").write_text(
        'name = "fore"\nnastran = "fore.bdf"\n[[connection]]\nname = "elbow"\ngrid = 41\n')
    path = tmp_path / "system.toml"
    path.write_text('''name = "two_link_arm"
components = { upper = "upper.toml", fore = "fore.toml" }
[[joint]]
a = "upper.elbow"
b = "fore.elbow"
axis = [0, 0, 1]
articulation = "elbow"
release = ["rz"]
[[input]]
name = "elbow_torque"
loads = [{ at = "upper.elbow", dof = "rz", value = 1.0 }, { at = "fore.elbow", dof = "rz", value = -1.0 }]
[[output]]
name = "tip"
at = "fore.grid:80"
dof = "uy"
[configurations]
elbow = [30, 90]
''')
    code = main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "epa-component"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert re.search(r"epa: error: .*upper.bdf: component 'upper': its stiffness held on a "
                     r"determinate support of its 5 rigid-body modes with mass is singular .*"
                     r"a rigid-body motion without mass \(1 of them here", err), err


def test_vtu_export_finds_the_system_from_any_folder_and_of_a_galileo_run(tmp_path,
                                                                          monkeypatch, capsys):
    """The system file was looked up as it was typed at the reduction (relative to the folder
    epa ran in then): from another folder 'system file not found'; a Galileo run's system
    ('<galileo paper>') could not be found at all."""
    from arm import write_arm

    monkeypatch.chdir(tmp_path)
    write_arm(tmp_path / "m", nel=4)
    assert main(["reduce", "m/system.toml", "--out", "o", "--no-plots", "--methods", "pa"]) == 0
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path / "sub")
    assert main(["export", "../o", "--at", "shoulder=30,elbow=30", "--method", "pa",
                 "--format", "vtu", "--out", "x.vtu"]) == 0
    assert (tmp_path / "sub" / "x.vtu").is_file()
    monkeypatch.chdir(tmp_path)
    assert main(["galileo", "--size", "paper", "--out", "g", "--no-plots",
                 "--no-paper-variant"]) == 0
    assert main(["export", "g/own", "--at", "clock=75", "--method", "cb", "--format", "vtu",
                 "--out", "g.vtu"]) == 0
    side = json.loads((tmp_path / "g.vtu.json").read_text())
    assert len(side["full_frequencies_hz"]) and len(side["reduced_frequencies_hz"])
    capsys.readouterr()
    # the job's folder itself: the study folders it holds are named
    assert main(["export", "g", "--at", "clock=75", "--method", "cb", "--format", "vtu",
                 "--out", "h.vtu"]) == 2
    assert "an `epa galileo --out` folder holds one per study: give g/own (own)" in \
        capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--write-model", "wm", "--out", "gx"], r"--out: --write-model writes the model's files "
                                             r"and runs no study"),
    (["--write-model", "wm", "--evaluate-step", "30", "--no-plots"],
     r"--evaluate-step and --no-plots: --write-model"),
    (["--evaluate-step", "60"], r"--evaluate-step 60: every angle of that step is one of the "
                                r"design angles"),
    (["--evaluate-step", "120"], r"--evaluate-step 120: every angle"),
])
def test_galileo_options_it_would_not_read_are_errors(tmp_path, monkeypatch, capsys, argv,
                                                      message):
    monkeypatch.chdir(tmp_path)
    assert main(["galileo", "--size", "paper", *argv]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not any(tmp_path.iterdir())


def test_evaluate_at_without_a_parameter_names_the_folder_and_option(tmp_path, capsys):
    """'pa model of 'arm': at({'shoulder': 30.0}): ...' named no file."""
    from arm import write_arm

    path = write_arm(tmp_path / "m", nel=4)
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods", "pa"]) == 0
    capsys.readouterr()
    for cmd in (["evaluate", str(out), "--at", "shoulder=30"],
                ["export", str(out), "--at", "shoulder=30", "--method", "pa", "--format", "mat",
                 "--out", str(tmp_path / "x.mat")]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"epa: error: {out}: --at shoulder=30: configuration "
                              "{'shoulder': 30.0} gives no value for ['elbow']"), err


def test_projection_names_a_design_configuration_modulo_360_and_every_parameter(tmp_path,
                                                                                capsys):
    """``--projection shoulder=360,elbow=90`` is the design shoulder=0, elbow=90 (it was refused
    as not a design configuration); ``shoulder=0`` alone names the missing parameter."""
    from arm import write_arm

    path = write_arm(tmp_path / "m", nel=4)
    runs = {}
    for name, p in (("plain", "shoulder=0,elbow=90"), ("wrapped", "shoulder=360,elbow=450")):
        out = tmp_path / name
        assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods", "pa",
                     "--projection", p]) == 0
        runs[name] = json.loads((out / "summary.json").read_text())["results"]
    assert [r["methods"] for r in runs["plain"]] == [r["methods"] for r in runs["wrapped"]]
    capsys.readouterr()
    assert main(["reduce", str(path), "--out", str(tmp_path / "x"), "--no-plots",
                 "--projection", "shoulder=0"]) == 2
    assert "[reduction] projection shoulder=0: configuration {'shoulder': 0.0} gives no value " \
           "for ['elbow']" in capsys.readouterr().err


def test_a_pair_without_response_takes_no_part_in_the_mode_scores(tmp_path):
    """At shoulder 90, elbow 0 the arm's bus rotation does not respond to the elbow torque
    (its largest MIC 2e-19 against 3e-7): normalised by its own largest MIC, its round-off
    scored modes no signal sees up to 1.0, and threshold 0.5 kept 255 Hz (a real score of
    2.7e-26) and 301 Hz (0.079) beside 81 and 159 Hz."""
    from arm import write_arm

    path = write_arm(tmp_path / "m")
    text = path.read_text().replace("band_hz = [0.0, 40.0]", "band_hz = [0.0, 200.0]")
    text = text.replace("count = 3\n", "count = 0\nthreshold = 0.5\n"
                                       "selection_band_hz = [50.0, 400.0]\nresponses = false\n")
    path.write_text(text)
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods", "pa"]) == 0
    s = json.loads((out / "summary.json").read_text())
    at = {tuple(r["at"].values()): r["full"]["selected_hz"] for r in s["results"]}
    assert np.allclose(at[(90.0, 0.0)], [81.04, 159.0], rtol=1e-3)


def test_the_band_error_of_a_pair_vanishing_by_symmetry_is_on_the_responding_pairs_scale(
        tmp_path):
    """At shoulder 90, elbow 0 the arm's bus rotation does not respond to the elbow torque
    (its FRF 1e-18): its band error was the reduced FRF's round-off (1e-10) over a floor from
    the static bound, 2.2e2 for EP&A with exact kept modes."""
    from arm import write_arm

    path = write_arm(tmp_path / "m")
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    for r in s["results"]:
        for m, me in r["methods"].items():
            assert me["frf_band_rel_rms"]["bus_rz"]["elbow_torque"] < 1e-3, (r["at"], m)


def test_zeros_are_not_solved_for_a_vanishing_pair_and_a_failure_is_a_warning(tmp_path,
                                                                              capsys):
    """The 776-DOF arm at shoulder 90, elbow 0: the bus rotation's pair vanishes, its bordered
    pencil had no usable shift, and every pair's zeros of the configuration were lost with
    nothing said (summary.json's zeros_error only)."""
    from arm import write_arm

    path = write_arm(tmp_path / "m", nel=64)
    text = path.read_text().replace("band_hz = [0.0, 40.0]", "band_hz = [0.0, 100.0]")
    text = text.replace("damping = { rayleigh = [0.01, 2e-5] }", "damping = 0.01")
    path.write_text(text.replace("count = 3\n", 'count = 2\nmethods = ["pa"]\nlockstep = 1\n'))
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots"]) == 0
    assert "transmission zeros failed" not in capsys.readouterr().err
    s = json.loads((out / "summary.json").read_text())
    r = next(r for r in s["results"] if r["at"] == {"shoulder": 90.0, "elbow": 0.0})
    assert r["full"].get("zeros_error") is None
    assert len(r["full"]["zeros_hz"]["tip_y"]["elbow_torque"]) > 0


def test_modes_short_of_the_selection_band_is_a_warning_once(tmp_path, capsys):
    """[reduction] modes = 9 on the arm reaches 7.5 Hz of a 0-40 Hz band: the band's other
    modes were no candidates, and the report said the band held fewer than asked for."""
    from arm import write_arm

    path = write_arm(tmp_path / "m")
    path.write_text(path.read_text().replace("count = 3\n", "count = 3\nmodes = 9\n"))
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "pa"]) == 0
    err = capsys.readouterr().err
    assert err.count("[reduction] modes = 9: at") == 1, err
    assert re.search(r"the computed modes reach [0-9.]+ Hz, below the selection band's top 40 "
                     r"Hz", err)


def _arm_with_a_deck_link2(tmp_path, cards, n=8):
    """The arm with link2 a Nastran CBAR line (GRIDs 1..n + 1, a 5 kg tip mass) and ``cards``."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=8)
    x = np.linspace(2.0, 3.5, n + 1)
    lines = ["SOL 103", "CEND", "BEGIN BULK"]
    lines += [f"GRID,{i + 1},,{v:.6f},0.,0." for i, v in enumerate(x)]
    lines += [f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1." for i in range(n)]
    lines += ["PBAR,1,1,9.42e-4,1.1e-6,1.1e-6,2.2e-6", "MAT1,1,70e9,,0.33,2700.",
              f"CONM2,9100,{n + 1},0,5.0,0.,0.,0.", *cards, "ENDDATA"]
    (path.parent / "link2.bdf").write_text("\n".join(lines) + "\n")
    (path.parent / "link2.toml").write_text('name = "link2"\nnastran = "link2.bdf"\n'
                                            '[[connection]]\nname = "root"\ngrid = 1\n'
                                            f'[[connection]]\nname = "tip"\ngrid = {n + 1}\n')
    return path


def test_a_part_held_only_by_springs_to_ground_is_an_error_naming_the_system(tmp_path, capsys):
    """A 0.5 kg mass on link2's tip by a CBUSH1D along y, held in x and z by springs to ground:
    link2 moves with the arm while the mass stays, a zero-energy motion that is none of the
    system's rigid-body motions (the statics' factorisation failed on a panel: an internal error
    after every eigensolve; on this beam, models with rigid-body counts of their own)."""
    path = _arm_with_a_deck_link2(tmp_path, [
        "GRID,20,,3.5,0.1,0.", "CONM2,101,20,,0.5", "CBUSH1D,102,103,9,20", "PBUSH1D,103,1.e5",
        "CELAS2,104,1.e4,20,1", "CELAS2,105,1.e4,20,3"])
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert re.search(r"epa: error: .*link2.bdf: component 'link2' has no supports, but its "
                     r"stiffness resists a rigid translation", err), err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("n", [8, 400])
def test_a_spring_between_grids_apart_is_warned_where_it_costs_the_gains_exactness(tmp_path,
                                                                                 capsys, n):
    """CELAS2 between link2's tip and a mass 0.1 m off it resists a rigid rotation (as in
    Nastran): EP&A's gains were 6e-3 off at the design angles instead of 1e-9, nothing said; on
    400 bars (the sparse path) the system's rigid-body motions, locked out of the eigensolve
    though no modes, failed every residual: an internal error (exit 3)."""
    t = n + 1
    path = _arm_with_a_deck_link2(tmp_path, [
        "GRID,9000,,3.5,0.1,0.", "CONM2,9101,9000,,0.5", f"CBUSH1D,9102,9103,{t},9000",
        "PBUSH1D,9103,1.e5", f"CELAS2,9104,3.e5,9000,3,{t},3",
        f"CELAS2,9105,1.e4,9000,1,{t},1"], n=n)
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots",
                 "--methods", "epa-system"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"epa: warning: .*link2.bdf: component 'link2': its stiffness resists a "
                     r"rigid rotation .*not rotation-invariant", err), err


def test_a_system_of_rigid_bodies_only_has_nothing_to_reduce(tmp_path, capsys):
    """Two [rigid] bodies on a hinge: 7 rigid-body and mechanism modes, no flexible one.
    `epa reduce` said the stiffness had 'a zero-energy motion that is none of its rigid-body
    motions or joint mechanisms' (fuzz round 9); `epa modes` lists the modes."""
    body = ('name = "{n}"\n[rigid]\nmass = {m}\ninertia = [{i}, {j}, {k}, 0.0, 0.0, 0.0]\n'
            'center = [{c}, 0.0, 0.0]\n[[connection]]\nname = "j"\npoint = [1.0, 0.0, 0.0]\n')
    (tmp_path / "a.toml").write_text(body.format(n="a", m=10.0, i=1.0, j=2.0, k=3.0, c=0.0))
    (tmp_path / "b.toml").write_text(body.format(n="b", m=2.0, i=0.1, j=0.2, k=0.3, c=1.5))
    system = tmp_path / "system.toml"
    system.write_text(
        'name = "rr"\ncomponents = { a = "a.toml", b = "b.toml" }\n[[joint]]\na = "a.j"\n'
        'b = "b.j"\naxis = [0, 0, 1]\narticulation = "q"\nrelease = ["rz"]\n[[input]]\n'
        'name = "t"\nloads = [{ at = "a.j", dof = "rz", value = 1.0 }, { at = "b.j", dof = '
        '"rz", value = -1.0 }]\n[[output]]\nname = "w"\nat = "b.j"\ndof = "rz"\n'
        '[configurations]\nq = [0, 90]\n[response]\nband_hz = [0.0, 10.0]\n')
    assert main(["reduce", str(system), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert f"epa: error: {system}: every component is rigid ([rigid]): the system has " \
           "rigid-body and mechanism modes only" in err, err
    assert not (tmp_path / "o").exists()
    assert main(["modes", str(system), "--at", "q=30", "--count", "7"]) == 0
    assert "rigid-body modes: 7" in capsys.readouterr().out


def test_a_coupled_mass_cbar_deck_with_an_aset_reduces_in_a_system(tmp_path, capsys):
    """link2 as a CBAR deck with PARAM,COUPMASS,1 (Nastran's CBAR coupled mass: no torsional
    inertia) and an ASET1 (condensed onto GRIDs 3, 5, 7 and its connections): the system was
    refused ('5 DOF(s) have no mass'), as a lumped deck's is not. Its component-level EP&A model
    has the full order's 8 rigid-body modes; evaluate and the VTU export read it back."""
    path = _arm_with_a_deck_link2(tmp_path, ["PARAM,COUPMASS,1", "ASET1,123456,3,5,7"])
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots"]) == 0, \
        capsys.readouterr().err
    results = json.loads((out / "summary.json").read_text())["results"]
    assert all(r["methods"]["epa-component"]["rigid_body_modes"] == 8 for r in results)
    assert all(r["methods"]["epa-component"]["kept_max_rel_error"] < 1e-8 for r in results
               if r["design"])
    assert main(["evaluate", str(out), "--at", "shoulder=10,elbow=20"]) == 0
    assert main(["export", str(out), "--at", "shoulder=10,elbow=20", "--method",
                 "epa-component", "--format", "vtu", "--out", str(tmp_path / "m.vtu")]) == 0


def test_two_connections_at_one_node_are_refused_before_any_work(tmp_path, capsys):
    """A reduced component keeps one connection name a node: with a second connection at
    link1's root node, `epa reduce` wrote a model `epa evaluate` could not read back (its
    connection_names), the input at 'mount' saved under the other name (fuzz round 13)."""
    from arm import write_arm

    path = write_arm(tmp_path / "arm", nel=6)
    link = path.parent / "link1.toml"
    text = link.read_text()
    point = re.search(r'name = "root"\npoint = (\[[^\]]*\])', text).group(1)
    link.write_text(text + f'[[connection]]\nname = "root2"\npoint = {point}\n')
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots"]) == 2
    assert re.search(r"link1.toml: connections 'root' and 'root2' of component 'link1' are "
                     r"one node", capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_a_system_without_articulations_is_evaluated_and_exported_without_at(tmp_path,
                                                                              capsys):
    """A one-component system has no articulation parameter: `epa evaluate` and `epa export`
    had required --at and refused every value, so its saved models could be read through the
    Python API only (fuzz round 13). A model with parameters still needs them all."""
    from arm import write_arm

    from reduction import open_reduced

    path = write_arm(tmp_path / "arm", nel=6)
    single = path.parent / "single.toml"
    single.write_text('name = "single"\n[components]\nlink = "link1.toml"\n'
                      '[[input]]\nname = "f"\nat = "link.tip"\ndof = "uy"\n'
                      '[[output]]\nname = "y"\nat = "link.tip"\ndof = "uy"\n'
                      '[response]\nband_hz = [0.0, 5000.0]\n[reduction]\ncount = 3\n')
    out = tmp_path / "o"
    assert main(["reduce", str(single), "--out", str(out), "--no-plots", "--methods", "pa"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(out), "--json"]) == 0
    said = json.loads(capsys.readouterr().out)["methods"]["pa"]
    api = open_reduced(out)["pa"].at()
    np.testing.assert_allclose(said["frequencies_hz"], api.frequencies_hz, rtol=1e-12)
    assert main(["export", str(out), "--method", "pa", "--format", "npz", "--out",
                 str(tmp_path / "x.npz")]) == 0
    assert (tmp_path / "x.npz").exists()
    capsys.readouterr()
    arm_out = tmp_path / "arm_out"
    assert main(["reduce", str(path), "--out", str(arm_out), "--no-plots", "--methods",
                 "pa"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(arm_out)]) == 2
    assert "--at is required: give every articulation parameter of the model (elbow, " \
           "shoulder), e.g. --at elbow=0,shoulder=0" in capsys.readouterr().err
