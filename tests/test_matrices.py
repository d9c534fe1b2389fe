"""Matrix components (``[matrices]``): every format round trip, the checks on bad input, and the
writers a reduced model is exported with."""

import dataclasses
import json
import math
import re

import numpy as np
import pytest
import scipy.io
import scipy.linalg as sla
import scipy.sparse as sp
from models import beam_component, spacecraft

from fe.io import read_component
from fe.matrices import FORMATS, write_dmig, write_matrices, write_matrix_market, write_op4
from reduction.cli import main
from reduction.eigen import modes
from reduction.report import write_outputs
from reduction.study import run_study
from reduction.system import signal_terms

LAYOUTS = [(f, "matrix-input") for f in FORMATS] + [("abaqus", "coordinate")]


@pytest.fixture(scope="module")
def system():
    return spacecraft(nel=2, clock=(0.0, 120.0), evaluate=[60.0])


@pytest.fixture(scope="module")
def original_run(system, tmp_path_factory):
    return _summary(system, tmp_path_factory.mktemp("orig"))


def _summary(system, out) -> dict:
    """`epa reduce`'s summary.json for ``system``."""
    write_outputs(run_study(system), out, plots=False, force=True)
    return json.loads((out / "summary.json").read_text())


def _written(system, d, fmt, layout):
    comps = {}
    for name, c in system.components.items():
        out = write_matrices(c, d, fmt, abaqus_layout=layout)
        comps[name] = read_component(out["component"])
        comps[name].name = name
    return dataclasses.replace(system, components=comps)


def _assert_same_numbers(a, b, path="summary"):
    """Every number of two summaries agrees to 1e-10 relative (run times and paths aside)."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            if k not in ("timings_s", "files"):  # run times; the output paths
                _assert_same_numbers(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same_numbers(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and not isinstance(a, bool):
        assert math.isclose(a, b, rel_tol=1e-10, abs_tol=1e-300) or a == b, (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize(("fmt", "layout"), LAYOUTS)
def test_components_written_in_each_format_reduce_to_the_same_results(
        system, original_run, fmt, layout, tmp_path):
    """Rotor, stator and the rigid platform written as K, M (+ node and DOF tables) and read
    back: the same matrices, the same component modes and the same `epa reduce` summary."""
    back = _written(system, tmp_path / "m", fmt, layout)
    for name, c in system.components.items():
        c2 = back.components[name]
        assert c2.n == c.n and abs(c2.K - c.K).max() <= 1e-15 * abs(c.K).max()
        assert abs(c2.M - c.M).max() <= 1e-15 * abs(c.M).max()
        assert {k: v.node for k, v in c2.connections.items()} == \
            {k: v.node for k, v in c.connections.items()}
        np.testing.assert_allclose(c2.mass_properties()["Mrr"], c.mass_properties()["Mrr"],
                                   rtol=1e-12, atol=1e-12)
        if c.n > 6:
            f0 = modes(c.K, c.M, 12).frequencies_hz
            np.testing.assert_allclose(modes(c2.K, c2.M, 12).frequencies_hz[6:], f0[6:],
                                       rtol=1e-10)
    (tmp_path / "out").mkdir()
    _assert_same_numbers(original_run, _summary(back, tmp_path / "out"))


def test_a_test_stand_written_as_matrices_reduces_to_the_same_results(tmp_path):
    """A supported component (the stator held at an arm's end): its fixed DOFs are left out of
    the written matrices and `supported = true` keeps the rigid-body count the system expects."""
    stand = spacecraft(nel=2, clock=(0.0, 120.0), fixed_base=True)
    assert stand.components["stator"].supported
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    back = _written(stand, tmp_path / "m", "dmig", "matrix-input")
    assert back.components["stator"].supported and not back.components["rotor"].supported
    _assert_same_numbers(_summary(stand, tmp_path / "a"), _summary(back, tmp_path / "b"))


def test_epa_modes_of_a_matrix_component_matches_the_original(system, tmp_path, capsys):
    rotor = system.components["rotor"]
    out = write_matrices(rotor, tmp_path, "op4")
    assert main(["modes", str(out["component"]), "--count", "14", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    ref = modes(rotor.K, rotor.M, 14)
    assert r["dofs"] == rotor.n and r["rigid_body_modes"] == 6
    np.testing.assert_allclose(r["frequencies_hz"][6:], ref.frequencies_hz[6:], rtol=1e-10)
    assert math.isclose(r["mass"], rotor.mass_properties()["mass"], rel_tol=1e-12)


def test_a_clamped_matrix_component_not_flagged_supported_is_named_in_epa_modes(tmp_path,
                                                                               capsys):
    """A clamped beam's matrices (the held DOFs left out) without ``supported = true``: its
    stiffness restrains rigid motion. ``epa modes`` lists the clamped beam's modes (exit 0) with
    a warning that says so, that matrices exported after SPCs need ``supported = true`` and
    that a system refuses them; flagged, the same matrices give no warning."""
    segs = [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])]
    clamped = beam_component("beam", segs, 4, fixed=[[0.0, 0.0, 0.0]])
    out = write_matrices(clamped, tmp_path, "matrix-market")
    toml = out["component"].read_text()
    assert "supported = true" in toml
    out["component"].write_text(toml.replace("supported = true\n", ""))
    assert main(["modes", str(out["component"]), "--count", "4", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    ref = modes(clamped.K, clamped.M, 4)
    np.testing.assert_allclose(r["frequencies_hz"], ref.frequencies_hz, rtol=1e-10)
    said = [w for w in r["warnings"] if "restrains rigid-body motion" in w]
    assert said and "supported = true" in said[0] and "A system refuses" in said[0], r["warnings"]
    out["component"].write_text(toml)
    assert main(["modes", str(out["component"]), "--count", "4", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert not [w for w in r["warnings"] if "restrains" in w], r["warnings"]


def test_abaqus_held_dofs_are_supports(tmp_path):
    """Abaqus writes 1e36 on the diagonal of a DOF held by *BOUNDARY: read as a support, the
    component equals the clamped one built directly."""
    segs = [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])]
    free = beam_component("beam", segs, 4)
    clamped = beam_component("beam", segs, 4, fixed=[[0.0, 0.0, 0.0]])
    out = write_matrices(free, tmp_path, "abaqus")
    text = out["stiffness"].read_text().splitlines()
    held = [f"1,{d}, 1,{d}, 1.0e+36" for d in range(1, 7)]
    lines = [ln for ln in text if not (ln.startswith("1,") and ln.split(",")[2].strip() == "1"
                                       and ln.split(",")[0] == ln.split(",")[2].strip()
                                       and ln.split(",")[1] == ln.split(",")[3].strip())]
    out["stiffness"].write_text("\n".join(held + lines) + "\n")
    back = read_component(out["component"])
    assert back.supported and back.n == clamped.n == free.n - 6
    assert abs(back.K - clamped.K).max() <= 1e-15 * abs(clamped.K).max()
    assert abs(back.M - clamped.M).max() == 0.0
    # the held node's mass stays in the mass properties, as a support's does (it had been
    # left out: the mass, centre and inertia of the rest alone; fuzz round 20)
    ours, theirs = back.mass_properties(), clamped.mass_properties()
    assert ours["mass"] == pytest.approx(theirs["mass"], rel=1e-12)
    np.testing.assert_allclose(ours["center"], theirs["center"], atol=1e-12)
    np.testing.assert_allclose(ours["inertia"], theirs["inertia"], rtol=1e-12, atol=1e-12)


def test_connection_by_grid_and_signal_by_grid_on_a_matrix_component(tmp_path):
    """Node IDs name the nodes: a connection and a mass by `grid`, as for a Nastran deck."""
    segs = [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])]
    beam = beam_component("beam", segs, 4)
    out = write_matrices(beam, tmp_path, "matrix-market", stem="b")
    text = out["component"].read_text() + "\n[[mass]]\ngrid = 5\nmass = 3.0\n"
    out["component"].write_text(text + '\n[[connection]]\nname = "tip"\ngrid = 5\n')
    c = read_component(out["component"])
    assert c.connection("tip").node == 4 and c.node_of_id(5) == 4
    term = signal_terms({"beam": c}, "beam.grid:5", "rz", 1.0, "system.toml", "[[output]]")
    assert (term.node, term.slot) == (4, 5)
    assert math.isclose(c.mass_properties()["mass"] - beam.mass_properties()["mass"], 3.0,
                        rel_tol=1e-12)


def test_a_reduced_model_exported_as_op4_and_dmig_reads_into_pynastran(tmp_path):
    from pyNastran.bdf.bdf import read_bdf
    from pyNastran.op4.op4 import read_op4

    rng = np.random.default_rng(3)
    r = 9
    X = rng.standard_normal((r, r))
    K, M = X @ X.T, np.eye(r) + 0.1 * (X + X.T) @ (X + X.T).T / r
    conn = rng.standard_normal((6, r))
    write_op4(tmp_path / "red.op4", {"KAAX": K, "MAAX": M, "TSBA": conn})
    got = read_op4(str(tmp_path / "red.op4"))
    for name, A in (("KAAX", K), ("MAAX", M), ("TSBA", conn)):
        np.testing.assert_array_equal(np.asarray(got[name].data), A)
    q = np.column_stack([1001 + np.arange(r), np.zeros(r, int)])  # scalar points
    rows = np.column_stack([np.full(6, 7), np.arange(1, 7)])
    write_dmig(tmp_path / "red.pch", {"KAAX": K, "MAAX": M, "TSBA": conn}, q,
               row_labels={"TSBA": rows}, grids=([7], [[0.0, 0.0, 1.0]]))
    model = read_bdf(str(tmp_path / "red.pch"), punch=True, xref=False, debug=None)
    assert set(model.dmig) == {"KAAX", "MAAX", "TSBA"} and 7 in model.nodes
    assert model.dmig["KAAX"].matrix_form == 6 and model.dmig["TSBA"].matrix_form == 2
    for name, A in (("KAAX", K), ("MAAX", M)):
        B, rmap, _ = model.dmig[name].get_matrix(is_sparse=False)  # rmap: index -> (id, c)
        where = {tuple(int(x) for x in lab): i for i, lab in rmap.items()}
        order = [where[(int(g), 0)] for g in q[:, 0]]
        np.testing.assert_array_equal(B[np.ix_(order, order)], A)
    d = model.dmig["TSBA"]
    T = np.zeros((6, r))
    for (gj, _), (_, ci), v in zip(d.GCj, d.GCi, d.Real, strict=True):
        T[ci - 1, gj - 1001] = v
    np.testing.assert_array_equal(T, conn)


# -- bad input: `epa: error: FILE: ITEM: what is wrong`, exit 2, nothing written -----------------
@pytest.fixture()
def beam_files(tmp_path):
    beam = beam_component("beam", [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])], 3,
                          connections={"root": [0.0, 0.0, 0.0]})
    return beam, write_matrices(beam, tmp_path, "matrix-market", stem="b")


def _fails(path, capsys, *needles):
    code = main(["modes", str(path), "--count", "4", "--json"])
    cap = capsys.readouterr()
    assert code == 2 and cap.out == "", cap
    assert cap.err.startswith("epa: error: "), cap.err
    for n in needles:
        assert n in cap.err, (n, cap.err)
    return cap.err


def test_a_matrix_that_is_not_square_is_exit_2(beam_files, capsys):
    _, out = beam_files
    scipy.io.mmwrite(str(out["stiffness"]), sp.random(24, 23, 0.2, random_state=1))
    _fails(out["component"], capsys, "b_K.mtx", "stiffness", "not square: 24 x 23")


def test_a_matrix_that_is_not_symmetric_is_exit_2(beam_files, capsys):
    beam, out = beam_files
    K = beam.K.tolil()
    K[3, 7] = K[3, 7] + 1e-3 * abs(K).max()
    scipy.io.mmwrite(str(out["stiffness"]), K.tocoo(), symmetry="general")
    _fails(out["component"], capsys, "b_K.mtx", "stiffness", "not symmetric", "(node 1, dof 4)")


def test_a_stiffness_that_is_not_positive_semidefinite_is_exit_2(beam_files, capsys):
    """A negative eigenvalue with every diagonal entry positive: only the inertia count of the
    factorisation sees it."""
    beam, out = beam_files
    K = beam.K.toarray()
    w, V = np.linalg.eigh(K)  # w[:6] ~ 0: the rigid-body motions
    K2 = K - 1.1 * w[6] * np.outer(V[:, 6], V[:, 6])  # the softest deformation: -0.1 w[6]
    assert np.all(np.diag(K2) > 0) and np.sum(np.linalg.eigvalsh(K2) < -0.05 * w[6]) == 1
    write_matrix_market(out["stiffness"], K2)
    _fails(out["component"], capsys, "b_K.mtx", "stiffness", "not positive semidefinite",
           "1 eigenvalue")


def test_a_penalty_diagonal_in_any_format_holds_its_dof(beam_files, capsys):
    """1e36 on one stiffness diagonal of a Matrix Market file (a penalty holding the DOF, as
    Abaqus's *BOUNDARY writes it): every mode had been 0 Hz, the rest of K round-off beside it
    (exit 0). It is read as a support, with a warning naming the DOF: the modes are those of the
    matrices without that row and column."""
    beam, out = beam_files
    i = 7  # node 2, dof 2
    K = beam.K.tolil()
    K[i, i] = 1e36
    write_matrix_market(out["stiffness"], K.tocsr())
    assert main(["modes", str(out["component"]), "--count", "8", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    keep = np.setdiff1d(np.arange(beam.n), [i])
    ref = modes(beam.K[keep][:, keep], beam.M[keep][:, keep], 8)
    assert r["dofs"] == beam.n - 1 and r["supported"]
    assert r["rigid_body_modes"] == ref.n_rigid == 5
    np.testing.assert_allclose(r["frequencies_hz"][5:], ref.frequencies_hz[5:], rtol=1e-9)
    assert any("1 diagonal entry is at least 1e+30 (node 2 dof 2): a penalty that holds the "
               "DOF, read as a support" in w for w in r["warnings"]), r["warnings"]


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_non_finite_stiffness_diagonal_is_exit_2_not_a_penalty(beam_files, capsys, value):
    """A NaN diagonal was not below the penalty limit, so it was read as a support: the modes
    of another model, exit 0 (fuzz round 13)."""
    beam, out = beam_files
    K = beam.K.tolil()
    K[7, 7] = value
    scipy.io.mmwrite(str(out["stiffness"]), K.tocoo(), symmetry="general")
    _fails(out["component"], capsys, "b_K.mtx", "stiffness: non-finite entries (NaN or inf)")


def test_a_stiffness_of_penalties_only_is_exit_2(beam_files, capsys):
    """K times 1e100: every diagonal a penalty (numpy's 'zero-size array to reduction
    operation maximum', naming nothing)."""
    beam, out = beam_files
    write_matrix_market(out["stiffness"], beam.K * 1e100)
    _fails(out["component"], capsys, "b_K.mtx", "every diagonal entry is at least 1e+30")


def test_a_mass_with_a_zero_diagonal_is_exit_2(beam_files, capsys):
    beam, out = beam_files
    M = beam.M.tolil()
    M[5, :] = 0
    M[:, 5] = 0
    write_matrix_market(out["mass"], M.tocsr())
    _fails(out["component"], capsys, "b_M.mtx", "mass", "(node 1, dof 6)", "> 0")


def test_a_dof_table_that_does_not_match_the_matrix_is_exit_2(beam_files, capsys):
    _, out = beam_files
    lines = out["dofs"].read_text().splitlines()
    out["dofs"].write_text("\n".join(lines[:-1]) + "\n")
    _fails(out["component"], capsys, "b_K.mtx", "stiffness", "b_dofs.csv", "23 DOFs")


@pytest.mark.parametrize("fmt, layout", [("matrix-market", None), ("abaqus", "matrix-input"),
                                         ("abaqus", "coordinate"), ("dmig", None)])
def test_a_matrix_entry_given_twice_is_exit_2(tmp_path, capsys, fmt, layout):
    """A repeated entry (a file concatenated twice, an edited line copied) was summed: a doubled
    diagonal, five rigid-body modes instead of six, exit 0."""
    beam = beam_component("beam", [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])], 3,
                          connections={"root": [0.0, 0.0, 0.0]})
    out = write_matrices(beam, tmp_path, fmt, stem="b",
                         **({"abaqus_layout": layout} if layout else {}))
    path = out["stiffness"]
    lines = path.read_text().splitlines(keepends=True)
    if fmt == "dmig":  # one entry a card here: the first entry card again
        first = next(i for i, ln in enumerate(lines) if ln.startswith("DMIG,KAAX,1,"))
    elif fmt == "matrix-market":  # the first entry again, and the size line counting it
        size = next(i for i, ln in enumerate(lines) if not ln.startswith("%"))
        r, c, n = lines[size].split()
        lines[size] = f"{r} {c} {int(n) + 1}\n"
        first = size + 1
    else:
        first = next(i for i, ln in enumerate(lines) if ln[:1].isdigit())
    lines.insert(first + 1, lines[first])
    path.write_text("".join(lines))
    _fails(out["component"], capsys, path.name, "stiffness", "is given 2 times",
           "a matrix file lists each entry once")


def test_more_matrix_market_entries_than_the_size_line_gives_is_exit_2(beam_files, capsys):
    """scipy read the declared count and dropped the rest without a word."""
    _, out = beam_files
    path = out["stiffness"]
    path.write_text(path.read_text() + "24 24 1.0e+12\n")
    _fails(out["component"], capsys, path.name, "stiffness", "gives 60 entries, the file has 61")


def test_an_entry_and_its_transpose_in_a_symmetric_matrix_market_file_is_exit_2(beam_files,
                                                                                 capsys):
    _, out = beam_files
    path = out["stiffness"]
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    head = [i for i, ln in enumerate(lines) if not ln.startswith("%")][0]
    r, c, n = lines[head].split()
    entry = next(ln for ln in lines[head + 1:] if ln.split()[0] != ln.split()[1])
    i, j, v = entry.split()
    lines[head] = f"{r} {c} {int(n) + 1}\n"
    lines.append(f"{j} {i} {v}\n")
    path.write_text("".join(lines))
    assert "symmetric" in lines[0]
    _fails(out["component"], capsys, path.name, "or an entry and its transpose in a symmetric "
           "file")


def test_a_duplicate_node_id_is_exit_2(beam_files, capsys):
    _, out = beam_files
    text = out["nodes"].read_text().replace("\n2,", "\n1,", 1)
    out["nodes"].write_text(text)
    _fails(out["component"], capsys, "b_nodes.csv", "node 1", "duplicate node ID",
           "lines 2 and 3")


def test_a_dof_row_naming_an_unknown_node_is_exit_2(beam_files, capsys):
    _, out = beam_files
    text = out["dofs"].read_text().replace("\n4, 6", "\n99, 6")
    out["dofs"].write_text(text)
    _fails(out["component"], capsys, "b_dofs.csv", "node 99", "not in the node table")


def test_a_missing_matrix_file_is_exit_2(beam_files, capsys):
    _, out = beam_files
    out["mass"].unlink()
    _fails(out["component"], capsys, "b.toml", "[matrices] mass", "'b_M.mtx' not found")


def test_a_connection_on_a_node_without_all_six_dofs_is_exit_2(beam_files, capsys):
    beam, out = beam_files
    keep = [k for k, (n, d) in enumerate(np.loadtxt(out["dofs"], delimiter=",", skiprows=1,
                                                    dtype=int)) if not (n == 1 and d == 6)]
    write_matrix_market(out["stiffness"], beam.K[keep][:, keep])
    write_matrix_market(out["mass"], beam.M[keep][:, keep])
    lines = out["dofs"].read_text().splitlines()
    out["dofs"].write_text("\n".join(lines[:1] + [lines[1 + k] for k in keep]) + "\n")
    _fails(out["component"], capsys, "b.toml", '[[connection]] #1 name="root"', "grid 1",
           "DOFs 12345", "needs all six")


def test_an_unknown_matrices_key_is_exit_2_with_a_hint(beam_files, capsys):
    _, out = beam_files
    text = out["component"].read_text().replace("stiffness =", "stifness =")
    out["component"].write_text(text)
    _fails(out["component"], capsys, "[matrices]", "'stifness'", "did you mean 'stiffness'")


@pytest.mark.parametrize("fmt", ["abaqus", "matrix-market", "dmig", "op4"])
def test_writing_a_matrix_that_is_no_stiffness_is_an_error(tmp_path, fmt):
    """The abaqus writer kept a non-symmetric K's lower triangle (another matrix, silently);
    K and M of two sizes and a NaN K were written."""
    K = sp.csr_matrix(np.array([[2.0, 1e6], [-1.0, 2.0]]))
    M = sp.identity(2, format="csr")
    labels = [(1, 1), (1, 2)]
    with pytest.raises(ValueError, match="K is not symmetric"):
        write_matrices((K, M), tmp_path, fmt, labels=labels)
    with pytest.raises(ValueError, match="square and of one size"):
        write_matrices((sp.identity(3, format="csr"), M), tmp_path, fmt, labels=labels)
    with pytest.raises(ValueError, match="NaN or infinite"):
        write_matrices((sp.csr_matrix(np.full((2, 2), np.nan)), M), tmp_path, fmt,
                       labels=labels)
    with pytest.raises(ValueError, match="1 labels for a matrix of 2 rows"):
        write_matrices((M, M), tmp_path, fmt, labels=[(1, 1)])
    assert not any(tmp_path.iterdir())


def test_entries_a_two_digit_exponent_cannot_write_are_round_off_set_to_zero_else_an_error(
        tmp_path):
    """OP4's E23.16 and Nastran's large field hold a two-digit exponent: pyNastran wrote
    -1e-100 as 24 characters into a 23-character field (read back as -1e-10 when last in its
    column) and refused it in a large-field DMIG card."""
    from pyNastran.bdf.bdf import BDF
    from pyNastran.op4.op4 import read_op4

    B = np.array([[1.0, -1e-100, 2.0], [3.0, 4.0, -1e-120]])
    write_op4(tmp_path / "b.op4", {"B": B})
    back = read_op4(str(tmp_path / "b.op4"))["B"].data
    back = back.toarray() if hasattr(back, "toarray") else np.asarray(back)
    assert np.array_equal(back, np.where(np.abs(B) < 1e-99, 0.0, B))
    S = np.array([[2.0, -1e-101], [-1e-101, 3.0]])
    write_dmig(tmp_path / "s.dmig", {"KAAX": S}, [(1, 1), (1, 2)], precision="nastran")
    deck = BDF(debug=None)
    deck.read_bdf(str(tmp_path / "s.dmig"), punch=True)
    assert np.allclose(deck.dmig["KAAX"].get_matrix(is_sparse=False)[0], np.diag([2.0, 3.0]),
                       rtol=1e-10, atol=0)
    for bad, what in ((np.array([[1e-100, 0.0], [0.0, 2e-100]]), "not round-off"),
                      (np.array([[1e100]]), "holds |x| < 1e100")):
        with pytest.raises(ValueError, match=re.escape(what)):
            write_op4(tmp_path / "c.op4", {"C": bad})


@pytest.mark.parametrize("cord", ["CORD2R,7,,0.,0.,0.,0.,0.,1.,\n,1.,1.,0.",
                                  "CORD2C,7,,0.,0.3,0.,1.,0.3,0.,\n,0.,1.3,0."])
def test_dmig_terms_are_on_the_grids_cd_components_as_nastran_writes_them(tmp_path, capsys, cord):
    """A punch of the beam's K and M with GRID 3's rows turned into its CD frame (a rectangular
    system at 45 deg about z, or a cylindrical one about an axis along x 0.3 off the beam) is
    the same structure: the same frequencies and mass. They were read as basic (a turned CD
    moved the first flexible mode by 15%, exit 0). A turned GRID with one translation of three
    is an error naming it."""
    from fe.matrices import component_labels
    from fe.nastran import coord_axes

    beam = beam_component("beam", [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])], 3)
    out = write_matrices(beam, tmp_path / "basic", "dmig", stem="b")
    labels = component_labels(beam)[1]
    # (the trace of M: each GRID's 3 x 3 blocks keep theirs when turned, the sum would not)
    ref = [modes(beam.K, beam.M, 10).frequencies_hz, beam.M.diagonal().sum()]
    text = out["stiffness"].read_text()
    from pyNastran.bdf.bdf import BDF

    deck = BDF(debug=None)
    deck.read_bdf(out["stiffness"], punch=True, xref=False)
    deck.add_card(cord.replace("\n", "").split(","), cord[:6])
    deck.cross_reference()
    X3 = np.array(deck.nodes[3].get_position())
    lam = coord_axes(deck.coords[7], X3)[0]  # rows: the CD axes in basic at GRID 3
    T = sp.identity(len(labels), format="lil")
    for triad in ((1, 2, 3), (4, 5, 6)):
        idx = [int(np.flatnonzero((labels[:, 0] == 3) & (labels[:, 1] == c))[0]) for c in triad]
        T[np.ix_(idx, idx)] = lam
    T = T.tocsr()
    K, M = (sp.csr_matrix(A) for A in (beam.K, beam.M))
    turned = tmp_path / "turned"
    turned.mkdir()
    write_dmig(turned / "b.pch", {"KAAX": T @ K @ T.T, "MAAX": T @ M @ T.T}, labels)
    grids = [ln for ln in text.splitlines() if ln.startswith("GRID")]
    grids = [ln + ",7" if ln.startswith("GRID,3,") else ln for ln in grids]
    with open(turned / "b.pch", "a") as f:
        f.write("\n".join(grids + cord.splitlines()) + "\n")
    (turned / "b.toml").write_text(out["component"].read_text())
    comp = read_component(turned / "b.toml")
    np.testing.assert_allclose(modes(comp.K, comp.M, 10).frequencies_hz[6:], ref[0][6:],
                               rtol=1e-9)
    assert math.isclose(comp.M.diagonal().sum(), ref[1], rel_tol=1e-12)
    assert not np.allclose((T @ M @ T.T).toarray(), M.toarray())  # (the punch is turned)
    # one translation of GRID 3 alone cannot be turned to basic
    keep = ~((labels[:, 0] == 3) & (labels[:, 1] == 2))
    write_dmig(turned / "b.pch", {"KAAX": (T @ K @ T.T)[keep][:, keep],
                                  "MAAX": (T @ M @ T.T)[keep][:, keep]}, labels[keep])
    with open(turned / "b.pch", "a") as f:
        f.write("\n".join(grids + cord.splitlines()) + "\n")
    _fails(turned / "b.toml", capsys, "b.pch: GRID 3: its CD frame is turned from basic and "
           "the matrices give components [1, 3] of [1, 2, 3] only")


def test_a_point_mass_on_a_node_with_one_translation_acts_on_that_one(tmp_path, capsys):
    """A supported 2-DOF chain along x (nodes 1, 2, DOF 1 each): a [[mass]] on node 2 took
    its three translations, two without stiffness: two 0 Hz modes of a supported component,
    exit 0. It acts on DOF 1 (with a warning naming 2 and 3), so the frequencies are those of
    the chain with the mass added, and a node the matrices give no translation is an error."""
    import scipy.linalg as sla

    (tmp_path / "nodes.csv").write_text("1,0,0,0\n2,1,0,0\n")
    (tmp_path / "dofs.csv").write_text("1,1\n2,1\n")
    K = np.array([[2.0, -1.0], [-1.0, 1.0]])
    write_matrix_market(tmp_path / "K.mtx", sp.csr_matrix(K))
    write_matrix_market(tmp_path / "M.mtx", sp.identity(2, format="csr"))
    spec = ('name = "chain"\n[matrices]\nstiffness = "K.mtx"\nmass = "M.mtx"\nnodes = '
            '"nodes.csv"\ndofs = "dofs.csv"\nsupported = true\n[[mass]]\ngrid = {}\nmass = 1.0\n')
    (tmp_path / "chain.toml").write_text(spec.format(2))
    code = main(["modes", str(tmp_path / "chain.toml"), "--count", "2", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    w = sla.eigh(K, np.diag([1.0, 2.0]), eigvals_only=True)
    np.testing.assert_allclose(json.loads(cap.out)["frequencies_hz"], np.sqrt(w) / (2 * np.pi),
                               rtol=1e-9)
    assert ("[[mass]] #1: the matrices give node 2 DOF(s) [1] of the translations only: the "
            "mass acts on those, not on DOF(s) [2, 3]") in cap.err
    (tmp_path / "dofs.csv").write_text("1,1\n2,4\n")
    _fails(tmp_path / "chain.toml", capsys, "[[mass]] #1: node 2: the matrices give it no "
           "translation")


def test_a_dof_table_by_name_starts_with_a_row_not_a_header(tmp_path, capsys):
    """'1, ux' on the first line was taken for a header ('ux' is not a number) and dropped:
    the table was a row short and the component refused. It is a row; a real header still
    goes, and both give the chain's frequencies."""
    import scipy.linalg as sla

    (tmp_path / "nodes.csv").write_text("1,0,0,0\n2,1,0,0\n")
    K = np.array([[2.0, -1.0], [-1.0, 1.0]])
    write_matrix_market(tmp_path / "K.mtx", sp.csr_matrix(K))
    write_matrix_market(tmp_path / "M.mtx", sp.identity(2, format="csr"))
    (tmp_path / "chain.toml").write_text(
        'name = "chain"\n[matrices]\nstiffness = "K.mtx"\nmass = "M.mtx"\nnodes = '
        '"nodes.csv"\ndofs = "dofs.csv"\nsupported = true\n')
    w = np.sqrt(sla.eigh(K, eigvals_only=True)) / (2 * np.pi)
    for table in ("1, ux\n2, ux\n", "node, dof\n1, ux\n2, ux\n"):
        (tmp_path / "dofs.csv").write_text(table)
        code = main(["modes", str(tmp_path / "chain.toml"), "--count", "2", "--json"])
        cap = capsys.readouterr()
        assert code == 0, cap.err
        np.testing.assert_allclose(json.loads(cap.out)["frequencies_hz"], w, rtol=1e-9)


def test_a_skew_symmetric_matrix_market_file_is_refused_at_its_header(beam_files, capsys):
    """It passed the header check, was mirrored with its sign and then failed as 'not
    symmetric ... relative difference 2e+300'."""
    _, out = beam_files
    text = out["stiffness"].read_text().splitlines()
    text[0] = "%%MatrixMarket matrix coordinate real skew-symmetric"
    out["stiffness"].write_text("\n".join(text) + "\n")
    _fails(out["component"], capsys, "b_K.mtx: stiffness: line 1: a skew-symmetric matrix")


def test_an_indefinite_mass_under_the_basic_check_is_refused_by_the_eigensolve(tmp_path,
                                                                              capsys):
    """check = "basic" skips the LDL^T certificate; a mass with positive diagonal and a
    negative eigenvalue then gave modes and exit 0 (the shift-inverted solve never meets the
    negative-mass direction). The dense eigensolve tests M itself, in a scaling of its
    diagonal, so a positive definite M of any units passes."""
    (tmp_path / "nodes.csv").write_text("1,0,0,0\n2,1,0,0\n3,2,0,0\n")
    (tmp_path / "dofs.csv").write_text("1,1\n2,1\n3,1\n")
    K = sp.csr_matrix(np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]))
    write_matrix_market(tmp_path / "K.mtx", 1e9 * K)
    for name, M in (("bad", [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                    ("good", [[1e-6, 0.0, 0.0], [0.0, 1.0, 0.3], [0.0, 0.3, 1e3]])):
        write_matrix_market(tmp_path / f"M_{name}.mtx", sp.csr_matrix(np.array(M)))
        (tmp_path / f"{name}.toml").write_text(
            f'name = "chain"\n[matrices]\nstiffness = "K.mtx"\nmass = "M_{name}.mtx"\n'
            'nodes = "nodes.csv"\ndofs = "dofs.csv"\nsupported = true\ncheck = "basic"\n')
    _fails(tmp_path / "bad.toml", capsys, "bad.toml: the mass matrix is not positive "
           "semidefinite: scaled by its diagonal, its lowest eigenvalue is -1 ")
    assert main(["modes", str(tmp_path / "good.toml"), "--count", "3"]) == 0


# -- rounded exports: the rigid-body null space (fe.rounding) -------------------------------------
def _frame():
    """A free L-shaped frame of 6-DOF beams (every rigid motion strains something once K is
    rounded)."""
    return beam_component("frame", [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0]),
                                    ([2.0, 0.0, 0.0], [2.0, 1.5, 0.4])], 6)


@pytest.mark.parametrize("layout", ["nastran-punch", "mtx-10", "mtx-7"])
def test_a_rounded_export_of_a_free_component_keeps_six_exact_rigid_body_modes(
        tmp_path, capsys, layout):
    """Nastran's punch layout (10-11 digits) gave a free beam's six rigid-body modes at
    0.0025-0.019 Hz ('0 rigid-body modes where 6 were expected'), 7 digits an omega^2 of -0.56
    (exit 2), and a system of it was refused. The null space is restored within the node
    pattern: six exact rigid-body modes, the flexible ones those of the exact matrices to
    the rounding, and a warning saying so."""
    from fe import rounding
    from fe.matrices import component_labels, read_matrices

    frame = _frame()
    out = write_matrices(frame, tmp_path, "matrix-market", stem="f")
    if layout == "nastran-punch":
        ids, labels = component_labels(frame)
        write_dmig(tmp_path / "f.pch", {"KAAX": frame.K, "MAAX": frame.M}, labels,
                   grids=(ids, frame.nodes), precision="nastran")
        out["component"].write_text('name = "frame"\n[matrices]\nstiffness = "f.pch"\n'
                                    'mass = "f.pch"\n')
    else:
        digits = int(layout.split("-")[1])
        scipy.io.mmwrite(str(out["stiffness"]), sp.csr_matrix(frame.K), symmetry="symmetric",
                         precision=digits)
    code = main(["modes", str(out["component"]), "--count", "12", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    r = json.loads(cap.out)
    assert r["rigid_body_modes"] == 6
    assert "rigid-body motions are a null space of K only to the rounding" in cap.err
    exact = modes(frame.K, frame.M, 12)
    rtol = {"nastran-punch": 1e-8, "mtx-10": 1e-8, "mtx-7": 1e-5}[layout]
    np.testing.assert_allclose(r["frequencies_hz"][6:], exact.frequencies_hz[6:], rtol=rtol)
    table = {"stiffness": out["component"].parent / "f.pch", "mass": "f.pch"} \
        if layout == "nastran-punch" else {"stiffness": "f_K.mtx", "mass": "f_M.mtx",
                                           "nodes": "f_nodes.csv", "dofs": "f_dofs.csv"}
    table = {k: str(v) for k, v in table.items()}
    data = read_matrices(table, tmp_path)
    R, _ = rounding.rigid_columns(data.labels, data.xyz, data.node_index, data.K)
    assert (abs(data.K @ R).max(axis=0) <= 1e-14 * (abs(data.K) @ abs(R)).max(axis=0)).all()


def test_a_spring_to_ground_in_a_rounded_export_is_kept(tmp_path, capsys):
    """A motion the file's K resists beyond its rounding is a restraint, not round-off: a
    soft spring (1e-5 of a beam's axial stiffness) at the frame's end keeps its mode (2.5 Hz),
    and only the five free motions are restored (they had been left to the rounding, near
    0 Hz, with negative omega^2 that stopped `--count 6` and not `--count 12`: fuzz round 21)."""
    frame = _frame()
    out = write_matrices(frame, tmp_path, "matrix-market", stem="f")
    K = frame.K.tolil()
    K[0, 0] += 1e-5 * K[0, 0]
    K = K.tocsr()
    scipy.io.mmwrite(str(out["stiffness"]), K, symmetry="symmetric", precision=10)
    lowest = modes(K, frame.M, 12, split_check=False)
    assert lowest.n_rigid == 5 and lowest.frequencies_hz[5] == pytest.approx(2.5417, rel=1e-4)
    for count in (6, 12):
        code = main(["modes", str(out["component"]), "--count", str(count), "--json"])
        cap = capsys.readouterr()
        assert code == 0, cap.err
        assert "1 of the six restrained beyond it (a spring to ground, kept as it is): " \
            "restored" in cap.err
        r = json.loads(cap.out)
        assert r["rigid_body_modes"] == 5
        # (the spring's own mode to its rounding: 5e-6 at 10 digits)
        assert r["frequencies_hz"][5] == pytest.approx(lowest.frequencies_hz[5], rel=1e-4)
        np.testing.assert_allclose(r["frequencies_hz"][6:], lowest.frequencies_hz[6:count],
                                   rtol=1e-6)


def test_an_exact_integer_spring_to_ground_is_not_taken_for_rounding(tmp_path, capsys):
    """Two coincident nodes joined by 1234567 on every DOF and 1.0 to ground: seven digits
    read as a rounded real, and the spring was "restored" away (six rigid-body modes, exit 0).
    Integers are exact: five rigid-body modes and the spring's mode."""
    (tmp_path / "nodes.csv").write_text("1,0,0,0\n2,0,0,0\n")
    (tmp_path / "dofs.csv").write_text("".join(f"{n},{d}\n" for n in (1, 2)
                                               for d in range(1, 7)))
    k = 1234567.0
    K = np.kron(np.array([[1.0, -1.0], [-1.0, 1.0]]), k * np.eye(6))
    K[0, 0] += 1.0
    write_matrix_market(tmp_path / "K.mtx", sp.csr_matrix(K))
    write_matrix_market(tmp_path / "M.mtx", sp.identity(12, format="csr"))
    (tmp_path / "c.toml").write_text('name = "c"\n[matrices]\nstiffness = "K.mtx"\n'
                                     'mass = "M.mtx"\nnodes = "nodes.csv"\ndofs = "dofs.csv"\n')
    code = main(["modes", str(tmp_path / "c.toml"), "--count", "7", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "rounding of its entries" not in cap.err
    r = json.loads(cap.out)
    assert r["rigid_body_modes"] == 5
    exact = modes(sp.csr_matrix(K), sp.identity(12, format="csr"), 7, split_check=False)
    assert r["frequencies_hz"][5] == pytest.approx(exact.frequencies_hz[5], rel=1e-9)


def _cd_punch(path, comp, axes, digits=17, penalty=None):
    """A free-field DMIG of a component's K and M whose first GRID's CD is a CORD2R with the
    columns of ``axes`` as its x, y, z: its rows on that frame's components (``u_cd = axes^T
    u_basic``), written to ``digits`` significant digits; ``penalty = (row, value)`` added."""
    from fe.matrices import component_labels

    ids, labels = component_labels(comp)
    n = len(labels)
    T = np.eye(n)
    for tri in (range(0, 3), range(3, 6)):  # the first GRID's rows come first
        T[np.ix_(list(tri), list(tri))] = axes.T
    A = {"KAAX": T @ comp.K.toarray() @ T.T, "MAAX": T @ comp.M.toarray() @ T.T}
    if penalty is not None:
        A["KAAX"][penalty[0], penalty[0]] += penalty[1]
    o = np.array([0.3, -0.2, 0.1])
    a, b = o + axes[:, 2], o + axes[:, 0]
    lines = ["CORD2R,1,0," + ",".join(repr(float(x)) for x in (*o, *a)),
             "," + ",".join(repr(float(x)) for x in b)]
    lines += [f"GRID,{g},,{p[0]!r},{p[1]!r},{p[2]!r},{1 if k == 0 else 0}"
              for k, (g, p) in enumerate(zip(ids.tolist(), comp.nodes.tolist(), strict=True))]
    for name, X in A.items():
        lines.append(f"DMIG,{name},0,6,2,0,,,")
        lines += [f"DMIG,{name},{labels[j, 0]},{labels[j, 1]},,{labels[i, 0]},{labels[i, 1]},"
                  f"{X[i, j]:.{digits - 1}e}" for j in range(n) for i in range(j + 1)
                  if X[i, j] != 0]
    path.write_text("\n".join(lines) + "\n")
    (path.parent / "p.toml").write_text(f'name = "p"\n[matrices]\nstiffness = "{path.name}"\n'
                                        f'mass = "{path.name}"\nformat = "dmig"\n')
    return path.parent / "p.toml"


def _turned(a=0.7, b=0.4):
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    return np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]) @ np.array(
        [[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])


def test_a_penalty_on_one_component_of_a_turned_grid_holds_that_direction_only(tmp_path,
                                                                                capsys):
    """1e36 on component 3 of a GRID in a turned CD frame was found after the turn to basic,
    spread over the triad, and held all three translations (3 zero modes, 10.18 Hz first,
    exit 0). It holds z' only: 5 zero modes and the frequencies of the frame with
    z' . u = 0 at that node (14.569 Hz first)."""
    import scipy.linalg as sla

    frame = _frame()
    axes = _turned()
    toml = _cd_punch(tmp_path / "p.pch", frame, axes, penalty=(2, 1e36))
    code = main(["modes", str(toml), "--count", "12", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    assert "components of turned CD frames (GRID 1 component 3)" in cap.err
    C = np.zeros((1, frame.n))
    C[0, :3] = axes[:, 2]
    N = sla.null_space(C)
    w = sla.eigh(N.T @ frame.K.toarray() @ N, N.T @ frame.M.toarray() @ N, eigvals_only=True)
    exact = np.sqrt(np.abs(w[5:12])) / (2 * np.pi)
    r = json.loads(cap.out)
    assert r["rigid_body_modes"] == 5
    np.testing.assert_allclose(r["frequencies_hz"][5:], exact, rtol=1e-9)


def test_a_rounded_punch_in_turned_cd_frames_is_restored(tmp_path, capsys):
    """After the turn to basic the entries are full doubles, so a 10-digit punch whose GRID
    has a turned CD frame was never restored (0.012-0.023 Hz rigid-body modes; 8 digits: not
    positive semidefinite, exit 2). The rounding is read on the CD components."""
    frame = _frame()
    for digits, rtol in ((10, 1e-8), (8, 1e-6)):
        toml = _cd_punch(tmp_path / "p.pch", frame, _turned(), digits=digits)
        code = main(["modes", str(toml), "--count", "12", "--json"])
        cap = capsys.readouterr()
        assert code == 0, cap.err
        assert "restored by a change of K" in cap.err
        r = json.loads(cap.out)
        assert r["rigid_body_modes"] == 6
        np.testing.assert_allclose(r["frequencies_hz"][6:],
                                   modes(frame.K, frame.M, 12).frequencies_hz[6:], rtol=rtol)


def _rounded_frame(tmp_path, edit, digits):
    """The free frame written as Matrix Market with its K rounded to ``digits``, ``edit(K)``
    (a lil matrix) applied first: ``(frame, files, K)``."""
    frame = _frame()
    out = write_matrices(frame, tmp_path, "matrix-market", stem="f")
    K = frame.K.tolil()
    edit(K)
    K = K.tocsr()
    scipy.io.mmwrite(str(out["stiffness"]), K, symmetry="symmetric", precision=digits)
    return frame, out, K


def _modes_json(out, capsys, count=12) -> dict:
    """``epa modes COMPONENT --count count --json`` of the written component, exit 0."""
    code = main(["modes", str(out["component"]), "--count", str(count), "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    return json.loads(cap.out)


def test_a_soft_spring_in_an_8_digit_export_is_no_worse_restored(tmp_path, capsys):
    """A spring of 1e-5 of the frame's stiffest entry at 8 digits: the restraint 30-1000 times
    the rounding. The free motions had been restored as the residuals gave them (known to the
    rounding's share of the restrained rows): its mode 4.6e-3 off and the flexible ones 10
    times the file's own error (fuzz round 22). The spring is taken out, the six motions
    restored on the rest and the spring put back: the modes within the file's own error."""
    def spring(K):
        K[0, 0] += 1e-5 * K[0, 0]

    frame, out, K = _rounded_frame(tmp_path, spring, 8)
    exact = modes(K, frame.M, 12, split_check=False)
    as_read = sp.csr_matrix(scipy.io.mmread(str(out["stiffness"])))
    raw = np.sqrt(np.abs(sla.eigh(as_read.toarray(), frame.M.toarray(), eigvals_only=True)))
    raw = raw[:12] / (2 * np.pi)
    r = _modes_json(out, capsys)
    assert r["rigid_body_modes"] == 5
    f, e = np.array(r["frequencies_hz"]), exact.frequencies_hz
    err, err_raw = np.abs(f[5:] - e[5:12]) / e[5:12], np.abs(raw[5:] - e[5:12]) / e[5:12]
    assert np.all(err <= 2 * err_raw + 1e-7), (err, err_raw)


@pytest.mark.parametrize("dofs, digits", [((0, 1, 2, 3), 10), ((0, 1, 2, 3, 4, 5), 8)])
def test_springs_on_translations_and_rotations_of_a_node_are_kept_and_the_rest_restored(
        tmp_path, capsys, dofs, digits):
    """Springs of 1e-3 K_ii on T1-T3 and R1 of one node (or all six) of a rounded export: the
    restrained combinations' residuals, fitted by a symmetric block weighed row by row, are
    the spring; the rest is restored. A plain fit made symmetric had put a translation's noise
    on the rotation's row and the free motions were then restored from the noisy residuals
    (the spring's mode 2.7e-3 off, the flexible ones 2-20 times the file's error), and with
    all six restrained nothing was restored (6% off at 8 digits; fuzz round 23)."""
    def springs(K):
        for d in dofs:
            K[d, d] += 1e-3 * K[d, d]

    frame, out, K = _rounded_frame(tmp_path, springs, digits)
    exact = modes(K, frame.M, 12, split_check=False)
    r = _modes_json(out, capsys)
    assert r["rigid_body_modes"] == exact.n_rigid == 6 - len(dofs)
    f, e = np.array(r["frequencies_hz"]), exact.frequencies_hz
    rel = np.abs(f[exact.n_rigid:] - e[exact.n_rigid:12]) / e[exact.n_rigid:12]
    assert rel.max() < (5e-5 if digits == 8 else 1e-5), rel


@pytest.mark.parametrize("digits", [8, 10])
def test_a_penalty_in_a_rounded_export_leaves_the_free_motions_restored(tmp_path, capsys,
                                                                         digits):
    """A 1e36 penalty on one DOF of a free frame's rounded export: the DOF is held, and the
    five motions it leaves free had been left to the rounding (no rigid-body mode, 'flexible'
    modes of 0.01-0.4 Hz, or refused as a negative spring at 8 digits; fuzz round 23). The
    held DOF's diagonal is taken from its row's equilibrium, the six motions restored, then
    the DOF held: five rigid-body modes, the flexible ones to the rounding."""
    def penalty(K):
        K[0, 0] = 1e36

    frame, out, _ = _rounded_frame(tmp_path, penalty, digits)
    keep = np.arange(1, frame.n)
    exact = modes(frame.K[keep][:, keep], frame.M[keep][:, keep], 12, split_check=False)
    r = _modes_json(out, capsys)
    assert r["rigid_body_modes"] == exact.n_rigid == 5
    f, e = np.array(r["frequencies_hz"])[5:], exact.frequencies_hz[5:12]
    assert np.abs(f - e).max() / e.min() < (1e-5 if digits == 8 else 1e-7)
