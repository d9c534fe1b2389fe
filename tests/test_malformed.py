"""Malformed inputs found by mutating valid models (files cut short, NUL bytes, numbers that are
not numbers, corrupt saved reduced models, command-line values out of range): each one is
``epa: error: FILE: ITEM: what is wrong`` with exit 2, never a crash, an internal error, a silently
wrong number or a half-written result file.
"""

import re

import numpy as np
import pytest
from models import beam_component

from fe.matrices import write_matrices
from reduction.cli import main


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_bad_input(result, file, item):
    """Exit 2, nothing on stdout, one ``epa: error:`` naming ``file`` and matching ``item``."""
    code, out, err = result
    assert code == 2, err
    assert out == "", out
    assert err.startswith("epa: error: ") and "Traceback" not in err, err
    assert str(file) in err, err
    assert re.search(item, err), err


# -- Matrix Market files ------------------------------------------------------------------------
@pytest.fixture
def mm_beam(tmp_path):
    beam = beam_component("beam", [([0.0, 0.0, 0.0], [2.0, 0.0, 0.0])], 3,
                          connections={"root": [0.0, 0.0, 0.0]})
    return write_matrices(beam, tmp_path, "matrix-market", stem="b")


def _line(k, edit):
    """An edit of line ``k`` (0-based) of a text."""
    def apply(text):
        lines = text.split("\n")
        lines[k] = edit(lines[k])
        return "\n".join(lines)
    return apply


# line 3 is the size line, 4 the first entry ('1 1 value'); scipy's reader crashed the
# interpreter on the first two cases (a segmentation fault), read `1e+` as 1.0 and took a
# two-number line for an entry without complaint
MM_CASES = [
    ("number-cut-at-eof", lambda t: t.rstrip("\n")[:-3], r"line 63: '24 24 [0-9.]+e': expected 3 number"),
    ("nul-byte", _line(5, lambda ln: ln[:6] + "\x00\x00" + ln[6:]),
     r"binary data \(a NUL byte at offset \d+\)"),
    ("truncated-exponent", _line(5, lambda ln: ln[:-2]),
     r"line 6: '[^']*e[-+]': expected 3 number"),
    ("two-numbers-a-line", _line(5, lambda ln: ln.split(" ", 1)[1]), r"line 6: '.*': expected 3 number"),
    ("lines-missing", lambda t: "\n".join(t.splitlines()[:-4]) + "\n",
     r"the size line \(line 3\) gives 60 entries, the file holds 56"),
    ("index-out-of-range", _line(5, lambda ln: "99" + ln[ln.index(" "):]),
     r"line 6: row and column must be integers in 1..24"),
    ("not-a-header", _line(0, lambda ln: ln.replace("real", "complex")),
     r"line 1: expected '%%MatrixMarket matrix"),
]


@pytest.mark.parametrize("case", MM_CASES, ids=[c[0] for c in MM_CASES])
@pytest.mark.parametrize("which", ["stiffness", "mass"])
def test_a_broken_matrix_market_file_is_an_error_naming_it(mm_beam, capsys, case, which):
    _, edit, item = case
    path = mm_beam[which]
    text = path.read_text()
    path.write_text(edit(text))
    assert path.read_text() != text
    assert_bad_input(run(capsys, "modes", mm_beam["component"], "--count", 4), path,
                     rf"{which}: {item}")


def test_a_matrix_market_array_file_reads_as_its_coordinate_twin(mm_beam, tmp_path, capsys):
    """The strict reader keeps what scipy read: dense ``array`` storage, lower triangle."""
    import scipy.io

    from fe.matrices import _read_matrix_market

    for which in ("stiffness", "mass"):
        A = _read_matrix_market(mm_beam[which]).toarray()
        dense = tmp_path / f"{which}_array.mtx"
        scipy.io.mmwrite(str(dense), A, symmetry="symmetric")
        assert "array real symmetric" in dense.read_text().splitlines()[0]
        assert np.array_equal(_read_matrix_market(dense).toarray(), A)
