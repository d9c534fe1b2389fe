"""Loads on DOFs without mass (fuzz round 22): a stick arm of two Nastran CBAR lines with
Nastran's default lumped mass (no rotary or twist inertia), hinged at the elbow about z; the
forearm's masses are CONM2s alone. A twist at the forearm's tip (rx, massless) has the static
flexibility ``L / GJ`` of the forearm (and the upper arm's, where it is not clamped).

Component-level EP&A had dropped the massless directions of its bases (its tip twist's gain
1.2e-30 for 0.012, others 25% off, exit 0), and Craig-Bampton's fixed-interface modes do not
span them (the twist's gain 5-13 times too small)."""

import json
import re

import numpy as np
import pytest

from reduction.cli import main

N = 6


def _deck(first, x0, rho="2700.", conm=(), spc=None, fmt="{}"):
    lines = ["SOL 103", "CEND", *(["SPC = 1"] if spc else []), "BEGIN BULK",
             f"MAT1,1,70.E9,,0.33,{rho}", "PBAR,10,1,1.E-4,1.E-9,2.E-9,2.E-9"]
    # (``fmt``: the coordinates as Python prints them, 2.4000000000000004 among them, fuzz
    # round 22's files, or "{:.6f}": the two differ by 1e-16)
    lines += [f"GRID,{first + i},,{fmt.format(x0 + 0.4 * i)},0.,0." for i in range(N + 1)]
    lines += [f"CBAR,{first + i},10,{first + i},{first + i + 1},0.,1.,0." for i in range(N)]
    lines += [f"CONM2,{900 + k},{g},,{m}" for k, (g, m) in enumerate(conm)]
    lines += [f"SPC1,1,123456,{g}" for g in (spc or [])]
    return "\n".join(lines + ["ENDDATA"]) + "\n"


def stick(tmp_path, held_tip: bool, fmt="{}"):
    """The arm (upper clamped at GRID 1); ``held_tip``: the forearm clamped at its tip too and
    its signals at GRID 105 (no component free: component-level EP&A runs)."""
    tip = 105 if held_tip else 107
    (tmp_path / "upper.bdf").write_text(_deck(1, 0.0, spc=[1], fmt=fmt))
    (tmp_path / "fore.bdf").write_text(_deck(101, 2.4, rho="", conm=[(103, 2.0), (105, 1.0),
                                                                     (107, 3.0)],
                                             spc=[107] if held_tip else None, fmt=fmt))
    (tmp_path / "upper.toml").write_text('name = "upper"\nnastran = "upper.bdf"\n'
                                         '[[connection]]\nname = "elbow"\ngrid = 7\n')
    (tmp_path / "fore.toml").write_text('name = "fore"\nnastran = "fore.bdf"\n'
                                        '[[connection]]\nname = "elbow"\ngrid = 101\n')
    (tmp_path / "system.toml").write_text(f'''name = "stick"
components = {{ upper = "upper.toml", fore = "fore.toml" }}
[[joint]]
name = "elbow"
a = "upper.elbow"
b = "fore.elbow"
axis = [0, 0, 1]
articulation = "elbow"
release = ["rz"]
[[input]]
name = "torque"
loads = [{{ at = "upper.elbow", dof = "rz", value = 1.0 }},
         {{ at = "fore.elbow", dof = "rz", value = -1.0 }}]
[[input]]
name = "tip_twist"
loads = [{{ at = "fore.grid:{tip}", dof = "rx", value = 1.0 }}]
[[input]]
name = "tip_fz"
loads = [{{ at = "fore.grid:{tip}", dof = "uz", value = 1.0 }}]
[[output]]
name = "tip_y"
at = "fore.grid:{tip}"
dof = "uy"
[[output]]
name = "tip_rx"
at = "fore.grid:{tip}"
dof = "rx"
[[output]]
name = "tip_z"
at = "fore.grid:{tip}"
dof = "uz"
[configurations]
elbow = [0, 60, 120]
evaluate = [30]
[response]
band_hz = [0.0, 50.0]
[reduction]
count = 3
''')
    return tmp_path / "system.toml"


def _gains(tmp_path, path, methods, *extra):
    out = tmp_path / f"out-{methods.replace(',', '-')}"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods", methods,
                 *extra]) == 0
    return json.loads((out / "summary.json").read_text())["results"]


def test_component_level_epa_is_statically_exact_with_massless_dofs(tmp_path):
    """Both lines held: every non-zero gain of component-level EP&A within 1e-9 of the full
    order's at every angle, the design ones and 30 deg; the twist's at GRID 105 (at 0 deg
    the 0.8 m to the forearm's clamp in parallel with the 1.6 m to the elbow and the upper
    arm's 2.4 m: 1 / (GJ (1/0.8 + 1/4)), 1.267e-2) included."""
    results = _gains(tmp_path, stick(tmp_path, held_tip=True), "epa-component")
    GJ = 70e9 / 2.66 * 2e-9
    for r in results:
        full, red = r["full"]["pseudo_static_gain"], r["methods"]["epa-component"]
        for o, row in full.items():
            for i, g in row.items():
                if g != 0.0:
                    assert red["pseudo_static_gain"][o][i] == pytest.approx(g, rel=1e-9), \
                        (r["at"], o, i)
        if r["at"]["elbow"] == 0.0:
            assert full["tip_rx"]["tip_twist"] == pytest.approx(
                1.0 / (GJ * (1 / 0.8 + 1 / 4.0)), rel=1e-9)


@pytest.mark.parametrize("cb_modes", [None, "1000"])
def test_craig_bampton_carries_a_load_on_a_massless_interior_dof(tmp_path, capsys, cb_modes):
    """The free forearm's tip twist: its fixed-interface modes span the interior's DOFs with
    mass only, so the twist reached the model through the constraint modes alone (0.0456 for
    L / GJ = 0.0912 at 0 deg); its static response is in the basis now: the gains within 1e-7
    at every angle, with the default modes and with all of them (whose warning had said the
    basis 'spans the whole component')."""
    extra = ["--cb-modes", cb_modes] if cb_modes else []
    results = _gains(tmp_path, stick(tmp_path, held_tip=False), "cb", *extra)
    err = capsys.readouterr().err
    assert "spans the whole component" not in err
    if cb_modes:
        assert "its DOFs without mass follow them statically" in err
    GJ = 70e9 / 2.66 * 2e-9
    for r in results:
        full, red = r["full"]["pseudo_static_gain"], r["methods"]["cb"]["pseudo_static_gain"]
        for o, row in full.items():
            for i, g in row.items():
                if g != 0.0:
                    assert red[o][i] == pytest.approx(g, rel=1e-7), (r["at"], o, i)
    at0 = next(r for r in results if r["at"]["elbow"] == 0.0)
    assert at0["full"]["pseudo_static_gain"]["tip_rx"]["tip_twist"] == \
        pytest.approx(2 * 2.4 / GJ, rel=1e-9)
    assert np.isfinite(at0["methods"]["cb"]["kept_max_rel_error"])


def test_velocity_outputs_with_mass_are_exported_and_a_static_path_is_refused(tmp_path):
    """D0 (the massless directions' instantaneous path) is 1e-12 of the gains on outputs with
    mass, and `np.any` had refused every velocity and acceleration output of such a model; the
    tip's translations (3 kg) export as velocities now, with D = 0, and the twist, which the
    tip twist reaches at once (a true static path), is refused."""
    from reduction.export import load_model

    path = stick(tmp_path, held_tip=False)
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "pa,epa-system,cb"]) == 0
    for method in ("pa", "epa-system", "cb"):
        rs = load_model(tmp_path / "o" / "reduced" / method).at({"elbow": 45.0})
        ss = rs.state_space_arrays(outputs={"tip_z": "velocity", "tip_y": "velocity",
                                            "tip_rx": "displacement"})
        assert np.all(ss.D[:2] == 0.0)
        if method == "pa":  # (P&A's basis at 45 deg has no massless direction: no D0)
            continue
        assert ss.D[2, ss.input_names.index("tip_twist")] > 1e-3
        with pytest.raises(Exception, match="tip_rx as velocity: an input reaches it"):
            rs.state_space_arrays(outputs={"tip_rx": "velocity"})


@pytest.mark.parametrize("fmt", ["{}", "{:.6f}"])
def test_system_level_epa_is_exact_whatever_the_last_bits_of_the_coordinates(tmp_path, fmt):
    """The GRIDs written as Python prints them (2.4000000000000004) or with six decimals: the
    M-orthonormal QR sees the masses only, and nearly dependent vectors had their rotations
    divided by a tiny mass norm (1e10 and more in the basis: V^T K V of 1e23, with a negative
    eigenvalue); with six decimals the kept modes were 1e-4 off at the design angles, the
    reduced frequency below the full order's, and at 30 deg the elbow's mechanism was lost,
    the gains 10x off (fuzz round 22; helper-84's diagnosis). Every kept mode within 1e-8,
    every non-zero gain within 1e-6, the mechanism at every angle."""
    results = _gains(tmp_path, stick(tmp_path, held_tip=False, fmt=fmt), "epa-system")
    for r in results:
        v, full = r["methods"]["epa-system"], r["full"]["pseudo_static_gain"]
        assert v["rigid_body_modes"] == r["full"]["rigid_body_modes"] == 1
        if r["design"]:
            assert v["kept_max_rel_error"] <= 1e-8, r["at"]
        for o, row in full.items():
            for i, g in row.items():
                if g != 0.0:
                    assert v["pseudo_static_gain"][o][i] == pytest.approx(g, rel=1e-6), \
                        (r["at"], o, i)


def test_a_reduced_models_zeros_are_not_its_unseen_poles(tmp_path):
    """An out-of-plane pair (the upper arm's ry under the tip's z force) does not see the arm's
    in-plane modes; with massless directions (singular M) the bordered pencil's vectors of those
    poles passed as zeros (EP&A: 0.58, 3.76, 11.77, 13.34 and 27.9 Hz where the full order has
    13.21 Hz alone; P&A the same). The reduced zeros are those of the massless directions'
    Guyan condensation, a zero at a pole the pair does not see flagged decoupled: one zero,
    within 1.1% of the full order's, for every method at every angle."""
    path = stick(tmp_path, held_tip=False)
    text = path.read_text().replace('[[output]]\nname = "tip_z"', '[[output]]\nname = "mid_ry"'
                                    '\nat = "upper.grid:4"\ndof = "ry"\n[[output]]\n'
                                    'name = "tip_z"')
    path.write_text(text)
    results = _gains(tmp_path, path, "pa,epa-system,cb")
    for r in results:
        full = r["full"]["zeros_hz"]["mid_ry"]["tip_fz"]
        assert len(full) == 1
        for m, v in r["methods"].items():
            z = v["zeros_hz"]["mid_ry"]["tip_fz"]
            assert len(z) == 1 and z[0] == pytest.approx(full[0], rel=0.011), (r["at"], m, z)


def test_a_vtu_of_a_supported_system_has_the_modes_asked_for(tmp_path, capsys):
    """The upper arm is clamped (no rigid-body count from the joints): the VTU took 0 rigid
    modes, solved 12, one of them the elbow's mechanism, and wrote 11 full-order modes, saying
    the full order had 11 (fuzz round 22)."""
    path = stick(tmp_path, held_tip=False)
    assert main(["reduce", str(path), "--out", str(tmp_path / "o"), "--no-plots", "--methods",
                 "pa"]) == 0
    capsys.readouterr()
    assert main(["export", str(tmp_path / "o"), "--at", "elbow=45", "--method", "pa",
                 "--format", "vtu", "--out", str(tmp_path / "v.vtu"), "--modes", "5"]) == 0
    err = capsys.readouterr().err
    side = json.loads((tmp_path / "v.vtu.json").read_text())
    assert len(side["full_frequencies_hz"]) == 5 and min(side["full_frequencies_hz"]) > 0.1
    assert "the full order has" not in err


def test_a_huge_signal_value_is_an_error_naming_it(tmp_path, capsys):
    """value = 1e308 gave every gain of that input NaN, exit 0."""
    path = stick(tmp_path, held_tip=False)
    path.write_text(path.read_text().replace('dof = "rz", value = 1.0', 'dof = "rz", value = 1e308'))
    assert main(["modes", str(path), "--at", "elbow=0"]) == 2
    err = capsys.readouterr().err
    assert "[[input]] 'torque' loads[1]: value = 1e+308: a signal's coefficient beyond 1e+300" \
        in err, err


def test_a_rigid_motion_without_mass_is_named_as_such(tmp_path, capsys):
    """Both lines free, the upper one's masses CONM2s on its axis without inertia: at elbow = 0
    the system's rotation about the common line moves no mass. The error said 'masses or
    inertias of wildly different scales' and named no configuration (fuzz round 22)."""
    path = stick(tmp_path, held_tip=False)
    (tmp_path / "upper.bdf").write_text(_deck(1, 0.0, rho="", conm=[(3, 2.0), (5, 1.0)]))
    assert main(["modes", str(path), "--at", "elbow=0"]) == 2
    err = capsys.readouterr().err
    assert "component 'upper': at elbow = 0 one of the system's rigid-body motions moves it " \
        "with no mass at all" in err, err
    assert "wildly different scales" not in err


def test_the_bases_keep_the_arms_plane_of_symmetry(tmp_path):
    """The arm lies in the x-y plane and bends about z at the elbow: every mode is in-plane or
    out-of-plane, and so is every reduced basis' span (the reflection z -> -z maps it onto
    itself). A residual attachment mode that the kept modes already hold is round-off, and
    scaled to unit size it had entered the held forearm's component-level basis as noise of no
    symmetry: reflection residual 0.19 (fuzz round 22). Now below 1e-5 for every method."""
    path = stick(tmp_path, held_tip=True)
    out = tmp_path / "o"
    assert main(["reduce", str(path), "--out", str(out), "--no-plots", "--methods",
                 "pa,epa-system,epa-component,cb"]) == 0
    from reduction.io import read_system

    system = read_system(path)
    for method in ("pa", "epa-system", "epa-component", "cb"):
        for name, comp in system.components.items():
            V = np.load(out / "reduced" / method / f"basis_{name}.npy")
            node, slot = np.nonzero(comp.dofs >= 0)
            slots = np.full(comp.n, -1)
            slots[comp.dofs[comp.dofs >= 0]] = slot
            sign = np.where(np.isin(slots, [2, 3, 4]), -1.0, 1.0)  # uz, rx, ry
            w = np.sqrt(np.abs(comp.K.diagonal()))
            A, B = w[:, None] * V, (w * sign)[:, None] * V
            X = np.linalg.lstsq(A, B, rcond=None)[0]
            res = np.linalg.norm(B - A @ X, axis=0) / np.linalg.norm(B, axis=0)
            assert res.max() < 1e-5, (method, name, res.max())


def _lumped_study(tmp_path, data: str, methods: str, capsys):
    """``epa reduce`` of ``tests/data/<data>`` (copied): ``(summary, stderr)``."""
    import shutil
    from pathlib import Path

    src = Path(__file__).parent / "data" / data
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    assert main(["reduce", str(tmp_path / "system.toml"), "--out", str(tmp_path / "o"),
                 "--no-plots", "--methods", methods]) == 0
    return json.loads((tmp_path / "o" / "summary.json").read_text()), capsys.readouterr().err


def _worst_gain(s: dict, method: str) -> float:
    """The largest relative error of ``method``'s gains above 1e-6 of the largest, over every
    configuration."""
    worst = 0.0
    for r in s["results"]:
        full = r["full"]["pseudo_static_gain"]
        top = max(abs(g) for row in full.values() for g in row.values())
        red = r["methods"][method]["pseudo_static_gain"]
        worst = max([worst] + [abs(red[o][i] - g) / abs(g) for o, row in full.items()
                               for i, g in row.items() if abs(g) > 1e-6 * top])
    return worst


@pytest.mark.parametrize("data", ["lumped_arm", "lumped_chain"])
def test_epa_on_massless_rotations_is_exact_at_the_design_angles(tmp_path, capsys, data):
    """Fuzz round 23's lumped-mass arms (inputs and outputs on massless rotations; the chain's
    middle line a straight CBAR line whose twist has no mass). The bases' massless rows are
    the static condensation of their mass rows, and the massless directions the responses to
    the attachment loads and the massless rigid motions (projection.MasslessSplit): the
    system-level EP&A bases had nearly dependent vectors' rotations divided by a tiny mass
    norm, kept modes up to 7e-4 (arm) and 8e12 (chain) off at the design angles, and 36
    rigid-body modes for 2. Now the kept modes are exact there, every model has the full order's
    rigid-body count, and the EP&A gains are within 1e-5 (they were 100% off)."""
    s, err = _lumped_study(tmp_path, data, "pa,epa-system,epa-component,cb", capsys)
    assert "kept modes are" not in err and "rigid-body modes where" not in err, err
    for m in ("pa", "epa-system", "epa-component", "cb"):
        for r in s["results"]:
            assert r["methods"][m]["rigid_body_modes"] == r["full"]["rigid_body_modes"], m
    for m in ("epa-system", "epa-component"):
        kept = max(r["methods"][m]["kept_max_rel_error"] for r in s["results"] if r["design"])
        assert kept < 1e-7, (m, kept)
        assert _worst_gain(s, m) < 1e-5, m


def test_an_epa_model_that_misses_its_kept_modes_at_a_design_angle_says_so(tmp_path, capsys,
                                                                           monkeypatch):
    """The bases without the massless split (projection.MasslessSplit: as before it, the
    massless rows kept as the mass-orthonormalisation gives them) on the lumped arm: its kept
    modes came out 1.2e-4 off at the design angles, the reduced frequency below the full
    order's, with nothing said. EP&A makes them exact there by construction: a miss is a
    warning."""
    from reduction import projection

    monkeypatch.setattr(projection.MasslessSplit, "of", classmethod(lambda cls, *a, **k: None))
    s, err = _lumped_study(tmp_path, "lumped_arm", "epa-system", capsys)
    worst = max(r["methods"]["epa-system"]["kept_max_rel_error"] for r in s["results"]
                if r["design"])
    assert worst > 1e-6
    assert "(a design configuration) the epa-system model's kept modes are" in err


def test_a_residual_without_kept_flexible_modes_is_the_static_response():
    """No kept flexible mode (a component whose projected modes are all rigid or condensed):
    numpy's 'cannot reshape array of size 0' had stopped component-level EP&A, named as bad
    input (fuzz round 23)."""
    from reduction.statics import truncation_residual

    F = np.arange(12.0).reshape(6, 2)
    np.testing.assert_array_equal(truncation_residual(F, np.zeros((6, 0)), np.zeros(0),
                                                      np.ones((6, 2))), F)


def test_the_massless_split_condenses_statically_and_keeps_the_stiffness_of_the_modes():
    """The chain's forearm (lumped CBARs and a tip mass without inertia: every rotation
    massless, its twist a rigid motion without mass). The split's rows on the massless DOFs ``Z`` are in static equilibrium there,
    its ``N`` is a null motion of ``K``; and a nearly dependent pair of vectors (mass rows 1e-7
    apart, massless rows apart by the response to a moment at the wrist, as two angles'
    projected modes are) gives a basis that spans both and whose condensed stiffness stays
    within the component's own spectrum. Without the split the pair's difference, divided by
    its mass norm, put 1e7 times that response into the basis: a stiffness decades above the
    component's highest mode."""
    from pathlib import Path

    import scipy.linalg as sla

    from reduction import projection as pj
    from reduction.io import read_system
    from reduction.statics import elastic_flexibility_apply

    system = read_system(Path(__file__).parent / "data" / "lumped_chain" / "system.toml")
    comp = system.components["fore"]
    K, M = comp.K.tocsr(), comp.M.tocsr()
    F = pj.attachment_loads(system, "fore")
    split = pj.MasslessSplit.of(M, K, pj._rigid_motions(comp))
    assert split is not None and split.N.shape[1] == 1
    n0 = np.zeros(comp.n)
    n0[split.Z] = split.N[:, 0]
    assert np.linalg.norm(K @ n0) <= 1e-10 * abs(K).max() * np.linalg.norm(n0)
    V = np.random.default_rng(1).standard_normal((comp.n, 4))
    V[split.Z] = split.condensed(V)
    KV = K @ V
    assert np.linalg.norm(KV[split.Z]) <= 1e-10 * np.linalg.norm(KV)

    X = elastic_flexibility_apply(K, M, pj.rigid_modes(comp), F)
    moment = np.zeros(comp.n)  # the massless response to a unit moment at the wrist (ry)
    moment[split.Z] = split.solve(F[split.Z][:, [4]].toarray())[:, 0]
    pair = np.column_stack([X[:, 0], X[:, 0] + 1e-7 * X[:, 1] + moment])
    Z = split.Z
    m = np.setdiff1d(np.arange(comp.n), Z)

    def condensed_top(A, B):  # the largest finite eigenvalue, massless coordinates condensed
        mass = np.diag(B) > 1e-12 * np.abs(np.diag(B)).max()
        a, z = np.flatnonzero(mass), np.flatnonzero(~mass)
        Kc = A[np.ix_(a, a)] - A[np.ix_(a, z)] @ np.linalg.pinv(A[np.ix_(z, z)]) @ A[np.ix_(z, a)]
        return sla.eigh(0.5 * (Kc + Kc.T), B[np.ix_(a, a)], eigvals_only=True).max()

    Kd, Md = K.toarray(), M.toarray()
    top = condensed_top(Kd, Md)  # the component's highest mode (all massless DOFs condensed)
    assert np.all(np.diag(Md)[Z] == 0) and len(m)
    for loads, ok in ((F, True), (None, False)):
        B, _ = pj.orthonormalize(pair, M, 1e-8, "fore", K=K, massless=True, loads=loads,
                                motions=pj._rigid_motions(comp))
        assert np.linalg.norm(pair - B @ np.linalg.lstsq(B, pair, rcond=None)[0]) \
            <= 1e-8 * np.linalg.norm(pair)
        Kr, Mr = B.T @ Kd @ B, B.T @ Md @ B
        assert (condensed_top(Kr, Mr) <= top * (1 + 1e-8)) == ok


def test_a_pin_flag_inside_a_lumped_line_is_a_mechanism_the_reduced_model_counts(tmp_path,
                                                                                  capsys):
    """A CBAR pin flag (PB = 6) inside the forearm's lumped line: a hinge, a zero-energy mode
    of the component that no joint gives, which the full order counts beside the elbow's
    (2). The system-level EP&A model holds it, and its gain went through a support of the
    joints' one rigid motion: an internal error ('not positive definite', fuzz round 24; the
    bases before the massless split had 17 rigid-body modes for 2 and kept modes 1e10 off).
    Now 2 rigid-body modes, the kept modes exact and the gains within 1e-6."""
    s, err = _lumped_study(tmp_path, "lumped_pin", "pa,epa-system", capsys)
    assert "internal error" not in err
    for r in s["results"]:
        for m in ("pa", "epa-system"):
            assert r["methods"][m]["rigid_body_modes"] == r["full"]["rigid_body_modes"] == 2
    kept = max(r["methods"]["epa-system"]["kept_max_rel_error"] for r in s["results"]
               if r["design"])
    assert kept < 1e-7 and _worst_gain(s, "epa-system") < 1e-6


def test_a_motion_without_mass_or_stiffness_is_an_error_naming_the_system(tmp_path, capsys):
    """The forearm's second bar line hung on the first by three translational CELAS2s: its
    twist relative to the first has neither stiffness nor mass. The full order's dense
    eigensolve stopped with LAPACK's 'The leading minor of order 4 of B is not positive
    definite', naming nothing (fuzz round 24); now an input error naming the system, the
    configuration and the motion."""
    import shutil
    from pathlib import Path

    src = Path(__file__).parent / "data" / "massless_mechanism"
    for f in src.iterdir():
        shutil.copy(f, tmp_path / f.name)
    assert main(["reduce", str(tmp_path / "system.toml"), "--out", str(tmp_path / "o"),
                 "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "system.toml: at elbow = 0: K - sigma M is not positive definite" in err
    assert "no mass and no stiffness" in err and "leading minor" not in err
    assert not (tmp_path / "o").exists()


def test_offset_bars_have_their_twist_without_mass_turned_into_a_dof_of_its_own(tmp_path,
                                                                                 capsys,
                                                                                 monkeypatch):
    """The forearm's CBARs with offsets (WA = WB = (0, 0.05, 0.02), coupled mass): the mass is
    at the offset points, and the twist about the offset line has none, a rotation and two
    translations together at each grid, which no DOF is (no zero on M's diagonal). Each such
    node is turned to the eigenvectors of its block of M (projection._mass_frames) and the
    split made there: the component-level EP&A gain of the twist had been 20% off at a design
    angle with no warning (fuzz round 24). Now the P&A and EP&A kept modes are exact at the
    design angles and the EP&A gains within 1e-4 at every angle."""
    from pathlib import Path

    from reduction import projection as pj
    from reduction.io import read_system

    comp = read_system(Path(__file__).parent / "data" / "offset_bars" / "system.toml") \
        .components["fore"]
    Q = pj._mass_frames(comp)
    assert Q is not None and len(Q.massless) == 6  # a twist a grid (the tip's CONM2 moves)
    np.testing.assert_allclose((Q.T @ Q).toarray(), np.eye(comp.n), atol=1e-12)
    assert abs(comp.M @ Q[:, Q.massless]).max() <= 1e-12 * abs(comp.M).max()
    monkeypatch.setattr(pj, "FRAME_ROWS", 5)  # M read 5 rows at a time: the same frames
    Q5 = pj._mass_frames(comp)
    assert np.array_equal(Q5.massless, Q.massless) and abs(Q5 - Q).max() == 0.0
    monkeypatch.undo()
    s, err = _lumped_study(tmp_path, "offset_bars", "pa,epa-system,epa-component", capsys)
    assert "kept modes are" not in err and "rigid-body modes where" not in err, err
    for m in ("pa", "epa-system", "epa-component"):
        kept = max(r["methods"][m]["kept_max_rel_error"] for r in s["results"] if r["design"])
        assert kept < 1e-7, (m, kept)
        assert all(r["methods"][m]["rigid_body_modes"] == r["full"]["rigid_body_modes"]
                   for r in s["results"])
    assert _worst_gain(s, "epa-component") < 1e-4


def test_craig_bampton_keeps_its_accurate_modes_below_a_tiny_inertias(tmp_path, capsys):
    """A CONM2 with an inertia of 1e-12 on the lumped forearm: its fixed-interface modes reach
    megahertz, which no solve resolves to 1e-6, and ModeAccuracyError stopped the study as an
    internal error (fuzz round 24). Now Craig-Bampton keeps the accurate ones below (18, up to
    3.9 kHz), with a warning naming the component, and its model has the full order's
    rigid-body count and its kept modes within 1e-4."""
    s, err = _lumped_study(tmp_path, "tiny_inertia", "cb", capsys)
    assert "internal error" not in err
    assert re.search(r"component 'fore': its fixed-interface modes from \S+ Hz on are not "
                     r"accurate .*Craig-Bampton keeps the \d+ below", err), err
    for r in s["results"]:
        assert r["methods"]["cb"]["rigid_body_modes"] == r["full"]["rigid_body_modes"]
        assert r["methods"]["cb"]["kept_max_rel_error"] < 1e-4
