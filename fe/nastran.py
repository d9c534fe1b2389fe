"""Nastran bulk-data decks as components, read with pyNastran.

A deck (``.bdf``, ``.dat``, ``.nas``, ``.blk``, ``.bulk``; free, small or large field, INCLUDE
files, with or without executive and case control) is read by pyNastran (never by a card parser
of ours), its cards are turned into the element arrays of a :class:`fe.ComponentBuilder`, and the
node-based blocks of a component file (``[[connection]]``, ``[[support]]``, ``[[mass]]``, ...,
naming nodes by ``grid = ID``) are applied by :func:`fe.io.finish_component` as for every other
component. Every DOF of the built component is in the **basic** frame, whatever the GRIDs' CD.

Supported cards
---------------
GRID (CP, CD, PS), GRDSET, CORD1R/C/S, CORD2R/C/S (nested); CBAR + PBAR/PBARL, CBEAM +
PBEAM/PBEAML (orientation vector or G0, OFFT, offsets WA/WB, pin flags PA/PB); CROD + PROD,
CONROD, CTUBE + PTUBE; CQUAD4, CTRIA3 (ZOFFS) + PSHELL (MID1, MID2 with 12I/T^3, MID3 with
TS/T, NSM; MAT1, MAT2, MAT8) or PCOMP, PCOMPG (MAT1, MAT8 plies; THETA/MCID material axes);
CHEXA (8, 20), CPENTA (6, 15), CTETRA (4, 10) + PSOLID (IN, ISOP, CORDM) of a MAT1 or MAT9; CONM1, CONM2, CMASS1 + PMASS, CMASS2; CELAS1 + PELAS,
CELAS2; CBUSH + PBUSH (K); CBUSH1D + PBUSH1D (K); CDAMP1/2/5, CVISC (dampers: left out, with
a warning); RBE1, RBE2, RBE3, RBAR, RBAR1, RROD; SPC, SPC1, SPCADD, MPC, MPCADD (the sets the case
control selects); DMIG selected by K2GG, M2GG; PARAM CK2, CM2, WTMASS, COUPMASS, K6ROT,
AUTOSPC, GRDPNT; the EIGRL or EIGR the case control's METHOD selects (how many modes ``epa modes``
lists without ``--count``: :func:`eigen_selection`). Cards that do not change the stiffness or
mass of a modal model (loads, output requests, ...) are listed as ignored. Any other card is an error naming the card and its
ID.

Nastran's conventions kept here
-------------------------------
* Mass: without ``PARAM,COUPMASS`` (or with a value <= 0) Nastran lumps: CBAR, CROD, CONROD,
  CTUBE ``(rho A + NSM) L / 2`` on the translations of each end, no rotary inertia; CBEAM also
  ``(rho (I1 + I2) + NSI) L / 2`` about its axis; shells ``(rho t + NSM) int N_a dA`` on the
  translations; solids the row sums of the consistent mass (linear cells), its diagonal scaled
  to the cell mass, cell by cell (CHEXA20, CPENTA15, HRZ), and as MSC's CTETRA10 nothing on the corners
  and a sixth of the cell on each mid-side node. ``PARAM,COUPMASS,1``: Nastran's coupled
  mass: CBAR and CBEAM the cubic consistent mass without the section's rotary inertia (CBEAM
  with its polar term), CROD/CONROD/CTUBE along the axis the mean of the consistent and the
  lumped mass and across it the lumped (:func:`fe.elements.frame.rod_matrices`), shells and
  solids the consistent mass. A PBEAML's NSM at the stations, its mean over the length; a tapered PBEAM (its
  stations' sections or NSM differ): every property linear between stations, the stiffness
  the exact flexibility, the lumped mass ``int mu (1 - x/L)`` at A and ``int mu x/L`` at B.
  ``PARAM,WTMASS`` multiplies every mass term.
* PBAR ``K1``, ``K2`` blank or 0: no transverse shear flexibility; else shear areas ``K1 A``,
  ``K2 A``. PBEAM ``K1``, ``K2`` default 1.0. PBARL/PBEAML sections are converted by the library
  equations (:func:`library_section`): ROD (K = 0.9, as Nastran's converted PBAR shows), TUBE,
  TUBE2, BAR, and the walled BOX, BOX1, I, H, CROSS, T, CHAN, CHAN1 (A, I1, I2 exact, J and K
  by thin-walled equations, with a warning). As Nastran's PBARL, the bar runs through the shear
  centre and a centroid off it is left out (T, CHAN, an I with unequal flanges); Nastran's
  CBEAM takes that offset, so such a PBEAML is an error here.
* CONM2 ``I21, I31, I32`` are entered with the sign opposite to the inertia tensor's products:
  ``J = [[I11, -I21, -I31], [-I21, I22, -I32], [-I31, -I32, I33]]``; ``CID = -1``: ``X`` is the
  centre of gravity in basic.
* ``PARAM,K6ROT`` (default 100): the shells' drilling penalty ``1e-6 K6ROT G``, at each corner
  as Nastran's CQUAD4 (its static response to an f06's digits); forced to 0 where every shell
  is a membrane (PSHELL MID2 blank), as MSC's. CTRIA3's membrane is the constant-strain
  triangle, as Nastran's; its plate MSC's TRIA3 (constant curvatures, the sides' tangential
  shear with MID3's and MacNeal's residual bending flexibility), as the CQUAD4's is MSC's
  QUAD4 (:func:`fe.elements.shell.laminate_matrices`' ``nastran``).
* Solids: the 8-node CHEXA as Nastran's "reduced shear integration with bubble functions"
  (shear strains on the element's lines and normal-strain bubbles), unless the PSOLID asks for
  the standard isoparametric brick (IN = TWO or THREE with ISOP = FULL); the
  10-node CTETRA's stiffness by the 5-point rule of degree 3, as MSC's.
* ``PARAM,AUTOSPC`` (default YES): DOFs without stiffness are removed (a GRID no element touches
  loses all six) and reported. ``NO``: DOFs with neither stiffness nor mass are an error naming
  them (a singular pencil; Nastran stops too).
* A PARAM in the case control applies as a bulk data one; where both are given the case
  control's (the first subcase's, else the global one) wins, with a warning when they differ.
* GRDSET's CP, CD and PS fill only the GRID fields left blank: an explicit 0 (PS = 0: none) on
  the GRID is kept.
* CQUAD4/CTRIA3 corner thicknesses T1..T4 are interpolated over the element, as Nastran does
  (:func:`fe.elements.shell.laminate_matrices`' ``thickness_ratio``).
* CQUAD4/CTRIA3 ZOFFS, and a PCOMP's Z0 other than -T/2 (its mid-plane ``Z0 + T/2`` off the
  reference plane): rigid links from the grids to the offset plane, ``u_p = u + theta x (z n)``,
  on the stiffness and the coupled mass; the lumped mass stays on the grids (a warning).
* PBAR/PBEAM ``I12`` (``int y z dA``) other than 0: the bar turned to its principal axes
  (exact); a PBAR's K1, K2 are then ignored, as Nastran does.
* Viscous dampers (CDAMP1/2/5, CVISC, a PBUSH1D's C) have no part in real modes: left out, with
  a warning.
* A free-field line holds ten fields (large field: six), the last its continuation field;
  pyNastran drops the fields after it, so a line with more is an error naming the card.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import logging
import math
import re
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import sections
from .assemble import element_dofs
from .checks import K6ROT_LIMIT, model_size, oversize, section_oversize, units_fault
from .component import (
    COORDINATE_LIMIT,
    DOF_NAMES,
    Component,
    ComponentBuilder,
    ModelError,
    is_file,
    rigid_motion,
    static_condensation,
)
from .elements.frame import bar_matrices, rod_matrices, station_quadrature
from .elements.laminate import (
    laminate,
    membrane_shear,
    ply_stiffness,
    rotate_plane,
    rotate_shear,
)
from .elements.lumped import rigid_mass_matrix
from .elements.shell import facet_frames, laminate_matrices, plane_stress, shell_geometry_fault
from .elements.solid import TET_DEGREE3, _voigt_transforms, add_solids

DECK_SUFFIXES = (".bdf", ".dat", ".nas", ".blk", ".bulk")

ELEMENT_CARDS = {"CBAR", "CBEAM", "CROD", "CONROD", "CTUBE", "CQUAD4", "CTRIA3", "CHEXA",
                 "CPENTA", "CTETRA", "CELAS1", "CELAS2", "CBUSH", "CBUSH1D"}
# viscous dampers: no part in K or M (Nastran's real modes leave them out too), left out with a
# warning since a direct frequency response would use them
DAMPER_CARDS = {"CDAMP1", "CDAMP2", "CDAMP5", "CVISC"}
DAMPER_PROPERTIES = {"PDAMP", "PDAMP5", "PVISC"}
SUPPORTED_CARDS = ELEMENT_CARDS | DAMPER_CARDS | DAMPER_PROPERTIES | {"PBUSH1D"} | {
    "GRID", "GRDSET", "CORD1R", "CORD1C", "CORD1S", "CORD2R", "CORD2C", "CORD2S", "PBAR", "PBARL",
    "PBEAM", "PBEAML", "PROD", "PTUBE", "PSHELL", "PSOLID", "PELAS", "PBUSH", "MAT1", "CONM1",
    "CONM2", "CMASS1", "CMASS2", "PMASS", "RBE1", "RBE2", "RBE3", "RBAR", "RBAR1", "RROD", "SPC", "SPC1",
    "SPCADD", "MPC", "MPCADD", "PARAM", "ENDDATA", "DMIG", "ASET", "ASET1", "OMIT", "OMIT1"}
# cards with no part in the stiffness or mass of a modal model
NO_EFFECT_CARDS = {
    "EIGRL", "EIGR", "EIGB", "EIGC", "FORCE", "FORCE1", "FORCE2", "MOMENT", "MOMENT1", "MOMENT2",
    "LOAD", "PLOAD", "PLOAD1", "PLOAD2", "PLOAD4", "GRAV", "RFORCE", "TEMP", "TEMPD", "SPCD",
    "DLOAD", "TLOAD1", "TLOAD2", "RLOAD1", "RLOAD2", "DAREA", "TABLED1", "TABLED2", "TABLED3",
    "TABLED4", "TABDMP1", "FREQ", "FREQ1", "FREQ2", "TSTEP", "NLPARM", "USET", "USET1",
    "PLOTEL", "CBARAO", "DELAY", "DPHASE", "DTI", "MAT4", "MAT5", "MDLPRM",
    # LSEQ: static loads for the dynamic load tables (DAREA sets); DMI: matrices only DMAP or
    # the aerodynamics read by name (WKK, W2GJ, FA2J; K2GG and M2GG select DMIG)
    "LSEQ", "DMI",
    # aerodynamics and its splines: no part in the structural K and M
    "AERO", "AEROS", "CAERO1", "CAERO2", "PAERO1", "PAERO2", "SPLINE1", "SPLINE2", "SPLINE4",
    "SPLINE5", "SET1", "SET2", "AEFACT", "AELIST", "AESTAT", "AESURF", "AELINK", "AEPARM", "TRIM",
    "FLUTTER", "FLFACT", "MKAERO1", "MKAERO2", "GUST", "MONPNT1",
    # SOL 103's reference DOFs for the rigid-body modes: the flexible modes are the same
    "SUPORT", "SUPORT1",
    # design optimisation (SOL 200): the analysis model is the bulk data as written
    "DESVAR", "DCONSTR", "DCONADD", "DRESP1", "DRESP2", "DRESP3", "DVPREL1", "DVPREL2",
    "DVCREL1", "DVMREL1", "DVCREL2", "DVMREL2", "DVGRID", "DLINK", "DOPTPRM",
    "DEQATN", "DTABLE", "DSCREEN"}
USED_PARAMS = {"WTMASS", "COUPMASS", "K6ROT", "AUTOSPC", "GRDPNT", "CK1", "CK2", "CM1", "CM2"}
SHEAR_FACTORS = {"ROD": 0.9, "BAR": 5.0 / 6.0, "TUBE": 0.5, "TUBE2": 0.5}
"""K1 = K2 of the converted PBAR/PBEAM per PBARL/PBEAML section type. ROD: 0.9, read from
Nastran's converted PBAR; BAR: 5/6, MSC's (its f06 of a PBARL BAR beam on a CONM2 to 1.5e-6, where
0.85 moves the modes by 1e-4 and no shear flexibility by 1%); TUBE (1/2, thin wall): a textbook
value (a warning says so)."""

# Nastran CHEXA20 midside order (12, 23, 34, 41, 15, 26, 37, 48, 56, 67, 78, 85) -> VTK order
_HEX20_TO_VTK = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 16, 17, 18, 19, 12, 13, 14, 15])
# Nastran CPENTA15 midside order (12, 23, 31, 14, 25, 36, 45, 56, 64: QRG CPENTA, "G1, G10, and
# G4 are on the same edge"; meshio's reader agrees) -> VTK order (12, 23, 31, 45, 56, 64, 14, ...)
_PENTA15_TO_VTK = np.array([0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 13, 14, 9, 10, 11])
_TO_VTK = {("CHEXA", 20): _HEX20_TO_VTK, ("CPENTA", 15): _PENTA15_TO_VTK}
_SOLID_TYPES = {("CHEXA", 8): "hexahedron", ("CHEXA", 20): "hexahedron20",
                ("CPENTA", 6): "wedge", ("CPENTA", 15): "wedge15", ("CTETRA", 4): "tetra",
                ("CTETRA", 10): "tetra10"}


def is_deck(path) -> bool:
    """True for a Nastran deck: by suffix, or by its first lines (``SOL``, ``CEND``, ``BEGIN
    BULK``, ``GRID``)."""
    path = Path(path)
    if path.suffix.lower() in DECK_SUFFIXES:
        return True
    if path.suffix.lower() == ".toml" or not is_file(path):
        return False
    try:
        with path.open(errors="replace") as f:
            head = [next(f, "") for _ in range(200)]
    except OSError:
        return False
    words = ("SOL ", "CEND", "BEGIN BULK", "GRID", "ID ")
    return any(ln.upper().lstrip().startswith(words) for ln in head if not ln.startswith("$"))


# -- reading ---------------------------------------------------------------------------------------
def _quiet_log() -> logging.Logger:
    log = logging.getLogger("epa.pyNastran")
    if not log.handlers:
        log.addHandler(logging.NullHandler())
    log.propagate = False
    log.setLevel(logging.CRITICAL)
    return log


def _sections(path: Path) -> tuple[bool, bool]:
    """Whether the main file has ``CEND`` and ``BEGIN BULK`` lines (comments stripped)."""
    cend = bulk = False
    with path.open(errors="replace") as f:
        for line in f:
            word = line.split("$", 1)[0].strip().upper()
            cend |= word == "CEND"
            bulk |= word.startswith("BEGIN") and "BULK" in word
            if cend and bulk:
                break
    return cend, bulk


def _binary_include(path: Path) -> str | None:
    """The first file an ``INCLUDE`` line of the deck names that holds a NUL byte (binary), or
    None (pyNastran's 'Invalid Encoding' names no file)."""
    text = path.read_text(encoding="latin-1")
    for m in re.finditer(r"(?im)^\s*INCLUDE\s+'?([^'\r\n]+?)'?\s*$", text):
        f = (path.parent / m.group(1).strip()).resolve()
        try:
            if f.is_file() and b"\0" in f.read_bytes()[:65536]:
                return m.group(1).strip()
        except OSError:
            continue
    return None


def _mentions_pynastran(path, encoding) -> bool:
    """A comment before the executive control that mentions pyNastran without being one of its
    ``$ pyNastran: key=value`` markers."""
    try:
        text = Path(path).read_text(encoding=encoding or "utf-8", errors="replace")
    except (OSError, TypeError):
        return False
    return any(ln.lstrip().startswith("$") and "pynastran" in ln.lower()
               and not re.match(r"\s*\$\s*pynastran\s*:", ln, re.IGNORECASE)
               for ln in text.splitlines()[:200])


def read_deck(path, source: str | None = None, encoding: str | None = None):
    """pyNastran's ``BDF`` of the deck at ``path``, read without cross-referencing.

    A deck (or an INCLUDE file) that is not UTF-8 (an accented letter of a comment written in
    Latin-1, common in decks) is read again as Latin-1, where every byte is a character.

    pyNastran's log goes to a silent logger and what it prints is swallowed; it writes no crash
    file. A deck without executive and case control is read as a punch file (a lone ``BEGIN
    BULK`` line is dropped). Every failure is a :class:`ModelError` naming the file.
    """
    from pyNastran.bdf.bdf import BDF
    from pyNastran.bdf.bdf_interface import pybdf

    path = Path(path)
    src = source or str(path)
    if not is_file(path):
        kind = "is a folder" if path.is_dir() else "is not a regular file (a device, pipe or " \
            "socket)" if path.exists() else f"not found (looked for {path.resolve()})"
        raise ModelError(f"{src}: Nastran deck {kind}")
    cend, bulk = _sections(path)
    punch = not cend
    original = pybdf.BDFInputPy.get_main_lines

    def main_lines(self, bdf_filename):
        lines = original(self, bdf_filename)
        if punch and bulk:  # bulk data only, behind a BEGIN BULK line
            lines = [ln for ln in lines if not ln.split("$", 1)[0].strip().upper()
                     .startswith("BEGIN")]
        return lines

    get_lines = pybdf.BDFInputPy.get_lines
    model_indented: list = []

    def lines_by_deck(self, *args, **kwargs):
        out = get_lines(self, *args, **kwargs)
        model_indented.extend(_drop_indented_cards(out[3], out[4]))
        return out

    from unittest import mock  # (35 ms at import: only where a deck is read)

    from pyNastran.bdf.case_control_deck import CaseControlDeck

    model = BDF(debug=None, log=_quiet_log())
    # what pyNastran reads and then drops: which GRID fields were blank, every case control
    # PARAM (each subcase keeps its last one only)
    model.epa_grid_blanks, model.epa_case_params = {}, []
    model.epa_mat8_blanks = {}
    parser = getattr(model, "_card_parser", {})
    # (GRID: else apply_grdset warns where a 0 may have been blank; MAT8: else a blank G1Z or
    # G2Z is pyNastran's 1e8, a real modulus)
    for name, blanks, key, fields in (("GRID", model.epa_grid_blanks, "nid", (2, 6, 7)),
                                      ("MAT8", model.epa_mat8_blanks, "mid", (6, 7))):
        if name in parser:
            card_class, add = parser[name]
            parser[name] = (_BlankRecording(card_class, blanks, key, fields), add)
    # every bulk data PARAM (pyNastran keeps the last of each name, with a log warning only)
    # (the card parser's PARAM entry is rebuilt as the deck is read: the method is patched)
    model.epa_bulk_params = []
    from pyNastran.bdf.bdf_interface.add_methods import AddMethods

    add_param = AddMethods._add_param_object

    def record_param(self, param, *args, **kwargs):
        if self.model is model:
            model.epa_bulk_params.append((param.key, list(param.values)))
        return add_param(self, param, *args, **kwargs)
    model.epa_eigrl = {}  # SID -> an EIGRL that met an EIGR of its SID (it takes precedence)

    def method_adder(add):
        def record_method(method, *args, **kwargs):
            old = model.methods.get(method.sid)
            if old is not None and {old.type, method.type} == {"EIGR", "EIGRL"}:
                # (pyNastran's 'AssertionError: sid=10'; MSC: the EIGRL takes precedence)
                model.epa_eigrl[method.sid] = old if old.type == "EIGRL" else method
                return None
            return add(method, *args, **kwargs)
        return record_method

    for name in ("EIGR", "EIGRL"):  # (the parser holds bound adders: wrapped, not patched)
        if name in parser:
            card_class, add = parser[name]
            parser[name] = (card_class, method_adder(add))
    from pyNastran.bdf.cards.params import PARAM

    add_card = PARAM.add_card
    model.epa_param_faults = []

    def lenient_param(cls, card, comment=""):
        # pyNastran checks some PARAMs' values against its own lists (EXTOUT's lacks MSC's
        # MATRIXPCH): a PARAM this reader does not use is kept as written, with a warning,
        # where the deck stopped (Nastran runs it)
        try:
            return add_card(card, comment=comment)
        except (AssertionError, SyntaxError, ValueError, TypeError) as e:
            key = str(card.field(1) or "").strip().upper()
            if not key or key in USED_PARAMS:
                raise
            model.epa_param_faults.append((key, str(e).splitlines()[0] if str(e) else ""))
            return PARAM(key, [card.field(i) for i in range(2, max(len(card), 3))])
    add_entry = CaseControlDeck._add_parameter_to_subcase

    model.epa_case_selectors = []  # (subcase, command, value) of the set selections

    def case_entry(self, key, value, options, param_type, isubcase):
        if key == "PARAM":
            model.epa_case_params.append((isubcase, str(value).strip().upper(), options))
        elif key in CASE_SELECTORS:
            model.epa_case_selectors.append((isubcase, key, value))
        return add_entry(self, key, value, options, param_type, isubcase)

    from pyNastran.bdf import bdf as bdf_module

    split = bdf_module.to_fields

    def to_fields(card_lines, card_name):
        _check_free_field_lines(card_lines, card_name)
        return split(card_lines, card_name)

    from pyNastran.bdf.cards import constraints as constraints_module

    expand = constraints_module.expand_thru

    model.epa_thru = []  # (IDs, THRU ranges) of each SPC1, SPCADD or MPCADD list with THRU

    def expand_thru(fields, *args, **kwargs):
        ranges = _check_thru(fields)
        out = expand(fields, *args, **kwargs)
        if ranges:  # (the IDs it expands to, with its ranges: _Deck._thru_grids)
            model.epa_thru.append((frozenset(out), ranges))
        return out

    header = BDF._parse_primary_file_header

    def parse_header(self, bdf_filename):
        try:
            if encoding is None:
                return header(self, bdf_filename)
            # (pyNastran opens the file for its '$ pyNastran:' lines in the locale's encoding,
            # whatever encoding it is given: the text decoded here instead)
            return header(self, io.StringIO(Path(bdf_filename).read_text(encoding=encoding)))
        except (SyntaxError, ValueError):
            if not _mentions_pynastran(bdf_filename, encoding):
                raise
            # a header comment that merely mentions pyNastran ('$ written by pyNastran') was
            # taken for one of its '$ pyNastran: key=value' markers and stopped the deck,
            # which Nastran reads as the comment it is (f06 round 17): the header read
            # without such comments
            text = Path(bdf_filename).read_text(encoding=encoding or "utf-8",
                                                errors="replace")
            kept = [ln for ln in text.splitlines(keepends=True)
                    if not (ln.lstrip().startswith("$") and "pynastran" in ln.lower()
                            and not re.match(r"\s*\$\s*pynastran\s*:", ln, re.IGNORECASE))]
            return header(self, io.StringIO("".join(kept)))

    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), warnings.catch_warnings(), \
                mock.patch.object(BDF, "_parse_primary_file_header", parse_header), \
                mock.patch.object(bdf_module, "to_fields", to_fields), \
                mock.patch.object(constraints_module, "expand_thru", expand_thru), \
                mock.patch.object(AddMethods, "_add_param_object", record_param), \
                mock.patch.object(PARAM, "add_card", classmethod(lenient_param)), \
                mock.patch.object(pybdf.BDFInputPy, "_dump_file", lambda *a, **k: None), \
                mock.patch.object(pybdf.BDFInputPy, "get_main_lines", main_lines), \
                mock.patch.object(pybdf.BDFInputPy, "get_lines", lines_by_deck), \
                mock.patch.object(CaseControlDeck, "_add_parameter_to_subcase", case_entry):
            # (pyNastran's card printer warns 'bad fields' while it builds an error message)
            warnings.filterwarnings("ignore", message="bad fields")
            model.read_bdf(str(path), xref=False, punch=punch, validate=False,
                           encoding=encoding)
    except UnicodeDecodeError:
        if encoding is None:
            return read_deck(path, source, encoding="latin-1")
        raise ModelError(f"{src}: pyNastran cannot read the deck as text") from None
    except ModelError as e:
        raise ModelError(f"{src}: {e}") from None
    except _IndentedLineError as e:
        files = getattr(model, "active_filenames", None) or [src]
        where = src if e.ifile == 0 or e.ifile >= len(files) else \
            f"{src}: INCLUDE {Path(files[e.ifile]).name}"
        raise ModelError(f"{where}: line {e.line}: {e.text!r}: {e.why}") from None
    except _ThruError as e:
        raise ModelError(f"{src}: {_failing_card(e) or 'THRU'}: {e}") from None
    except Exception as e:  # pyNastran raises many types: a bad deck, never our bug
        if "Invalid Encoding" in str(e):  # (an INCLUDE file that is not UTF-8)
            binary = _binary_include(path)
            if binary:
                raise ModelError(f"{src}: INCLUDE {binary}: the file holds binary data, not "
                                 "the text of a deck") from None
            if encoding is None:
                return read_deck(path, source, encoding="latin-1")
            raise ModelError(f"{src}: a file of the deck (an INCLUDE file?) is not text: "
                             f"{str(e).splitlines()[0]}") from None
        raise ModelError(f"{src}: {_pynastran_message(e)}") from None
    model.epa_indented = model_indented
    model.epa_after_enddata = _after_enddata(path)
    model.epa_include_enddata = _enddata_in_includes(model)
    # (the deck's own name: a component file's, 'fore.toml', had named the file the line is
    # not in; fuzz round 22)
    _check_executive(model, str(path))
    return model


CASE_SELECTORS = ("SPC", "MPC", "METHOD", "K2GG", "M2GG")
"""Case control commands that select what the modes see (one each a subcase)."""

# case control commands that select what the modes see: before CEND Nastran stops on them
_CASE_SELECTORS = re.compile(r"^\s*(SPC|MPC|METHOD|K2GG|M2GG|K2PP|M2PP|SUBCASE|SUPORT1)\b"
                             r"\s*(=|\s\d)", re.IGNORECASE)


def _check_executive(model, src: str) -> None:
    """A case control command that selects a set (``SPC = 1``, ``MPC``, ``METHOD``, ``K2GG``,
    ...) in the executive control, before CEND, is an error: pyNastran keeps it as an
    executive line, so the set was reported 'not selected' and the model solved without it;
    Nastran stops there with a fatal message."""
    for line in getattr(model, "executive_control_lines", None) or []:
        text = line.split("$", 1)[0]
        if _CASE_SELECTORS.match(text):
            raise ModelError(f"{src}: {text.strip()!r} is a case control command in the "
                             "executive control (before CEND): move it after CEND")


# a bulk data line whose card name does not start in column 1 (blanks before it, within the
# first field): no card Nastran reads
_INDENTED_CARD = re.compile(r"^ {1,7}([A-Za-z][A-Za-z0-9]*)\s*([,*\s]|$)")
# a continuation line indented by blanks ('  +C1,...')
_INDENTED_CONTINUATION = re.compile(r"^ {1,7}[+*]")


def _continues(line: str) -> bool:
    """A continuation line of a card: ``+``/``*``/``,`` first (after up to 7 blanks), or a
    blank first field."""
    text = line.split("$", 1)[0].rstrip()
    return bool(text) and (text.lstrip(" ")[:1] in ("+", "*", ",", "\t")
                           or not text[:8].strip())


def _filler(line: str) -> bool:
    """A blank or comment-only line (between a card and its continuation lines)."""
    return not line.split("$", 1)[0].strip()


def _drop_indented_cards(lines: list, ilines) -> list[tuple[int, int, str]]:
    """Turn each bulk data card whose name follows blanks (``  PARAM, POST,-1``, as Mecway
    writes it), and its continuation lines, into comments in place, and return ``(file, line,
    text)`` of each: MSC does not read such a card (its UWM 9994 passes the line on and its
    sorted bulk data echo lacks it) and runs the deck, where pyNastran stopped on the whole
    deck ("No spaces allowed in card name"). ``file`` is the index of the deck's file (0 the
    main one, then its INCLUDE files in the order read), ``line`` 1-based."""
    dropped, skipping = [], False
    for k, line in enumerate(lines):
        text = line.split("$", 1)[0]
        where = (0, k + 1) if ilines is None or k >= len(ilines) else \
            (int(ilines[k][0]), int(ilines[k][1]) + 1)
        if skipping and _filler(line):  # (a comment or blank line does not end the card)
            continue
        if skipping and _continues(line):
            lines[k] = "$ " + line
            continue
        skipping = False
        if _INDENTED_CARD.match(text):
            if text.strip().upper().startswith("INCLUDE"):
                raise _IndentedLineError(*where, line.strip(), "an INCLUDE statement indented by "
                                    "blanks: start it in column 1")
            dropped.append((*where, line.strip()))
            lines[k] = "$ " + line
            skipping = True
        elif _INDENTED_CONTINUATION.match(text):
            raise _IndentedLineError(*where, line.strip(), "a continuation line indented by blanks "
                                "after a card that is read: its '+' or '*' goes in column 1")
    return dropped


class _IndentedLineError(ValueError):
    """A bulk data line indented by blanks that cannot be left out as a whole card."""

    def __init__(self, ifile: int, line: int, text: str, why: str):
        super().__init__(why)
        self.ifile, self.line, self.text, self.why = ifile, line, text, why


def _after_enddata(path: Path) -> int | None:
    """The line of the main file's first ENDDATA when cards follow it (Nastran, and pyNastran,
    read nothing after it), else None."""
    data = path.read_bytes()
    m = re.search(rb"(?im)^[ \t]*ENDDATA[^\n]*(?:\n|$)", data)
    if m is None:
        return None
    rest = [ln for ln in data[m.end():].splitlines() if ln.split(b"$", 1)[0].strip()]
    return data.count(b"\n", 0, m.start()) + 1 if rest else None


def _enddata_in_includes(model) -> list[str]:
    """Warnings for an INCLUDE file that holds ENDDATA with cards after it (in that file, or
    after its INCLUDE statement in the file that includes it): pyNastran, as Nastran, reads
    nothing after it, and a CONM2 after the INCLUDE was dropped without a word (fuzz round
    12)."""
    files = [Path(f) for f in getattr(model, "active_filenames", [])]
    out = []
    for f in files[1:]:
        try:
            data = f.read_bytes()
        except OSError:
            continue
        m = re.search(rb"(?im)^[ \t]*ENDDATA[^\n]*(?:\n|$)", data)
        if m is None:
            continue
        line = data.count(b"\n", 0, m.start()) + 1
        later = [ln for ln in data[m.end():].splitlines() if ln.split(b"$", 1)[0].strip()]
        for parent in files:
            if parent == f or later:
                continue
            text = parent.read_bytes()
            inc = re.search(rb"(?im)^[ \t]*INCLUDE[^\n]*[\s'\"/\\]" + re.escape(f.name.encode())
                            + rb"['\"]?[ \t]*(?:\n|$)", text)
            if inc is not None:
                later = [ln for ln in text[inc.end():].splitlines()
                         if ln.split(b"$", 1)[0].strip()
                         and not ln.strip().upper().startswith(b"ENDDATA")]
        if later:
            out.append(f"INCLUDE {f.name} holds ENDDATA (its line {line}): nothing after "
                       "it is read (as Nastran reads nothing after ENDDATA), neither the rest "
                       "of that file nor the cards after the INCLUDE statement")
    return out


def _check_free_field_lines(card_lines, card_name) -> None:
    """A free-field line holds ten fields (large field: six), the last its continuation field:
    pyNastran drops any field after it without a word (an ``SPC1`` listing 30 GRIDs on one line
    constrained six of them). Such a line is an error naming the card."""
    for k, line in enumerate(card_lines):
        if "," not in line:
            continue
        fields = line.split(",")
        # (the continuation field may carry a marker; what follows it is lost)
        limit = 6 if "*" in fields[0] else 10
        lost = [f.strip() for f in fields[limit:] if f.strip()]
        if lost:
            head = card_lines[0].split(",")
            ident = head[1].strip() if len(head) > 1 else ""
            where = "its first line" if k == 0 else f"continuation line {k}"
            raise ModelError(f"{card_name} {ident}".strip() + f": {where} has {len(fields)} "
                             f"free fields; a line holds {limit} (the last one its "
                             f"continuation field) and {', '.join(lost[:3])}"
                             f"{' ...' if len(lost) > 3 else ''} would be dropped: continue "
                             "the card on a new line")


# PCOMP's FT field (pyNastran's PCOMP.validate list); the failure theory is not used here
FAILURE_THEORIES = ("", "HILL", "HOFF", "TSAI", "STRN", "HFAI", "HFAB", "HTAP")


class _ThruError(ValueError):
    """A ``THRU`` range running from a higher ID to a lower one."""


def _check_thru(fields) -> list[tuple[int, int]]:
    """Nastran requires ``ID1 THRU ID2`` with ID1 < ID2; pyNastran's ``expand_thru`` (SPC1,
    SPCADD, MPCADD) turned ``3 THRU 1`` into the single ID 3 (a cantilever clamped at the wrong
    GRID, exit 0). Such a range is an error naming the card (:func:`read_deck` adds which).
    Returns the ranges ``(ID1, ID2)``."""
    if isinstance(fields, (int, np.integer)) or fields is None:
        return []
    fields = list(fields)
    ranges = []
    for i, f in enumerate(fields):
        if isinstance(f, str) and f.strip().upper() == "THRU" and 0 < i < len(fields) - 1:
            try:
                lo, hi = int(fields[i - 1]), int(fields[i + 1])
            except (TypeError, ValueError):
                continue  # pyNastran names the field
            if lo > hi:
                raise _ThruError(f"{lo} THRU {hi}: a THRU range must run from the lower ID to "
                                 "the higher (Nastran requires ID1 < ID2)")
            ranges.append((lo, hi))
    return ranges


class _BlankRecording:
    """A pyNastran card class that records which of the fields ``fields`` each card leaves
    blank (``blanks[card.key] = (...)``, True where blank).

    pyNastran fills some blanks with values a card could hold: a GRID's blank CP or CD is 0,
    but Nastran's GRDSET fills only the blank fields (an explicit 0 is the basic system); a
    MAT8's blank G1Z, G2Z is 1e8. The card object pyNastran hands over still has the fields as
    written (``None`` where blank).
    """

    def __init__(self, card_class, blanks: dict, key: str, fields: tuple):
        self.card_class, self.blanks, self.key, self.fields = card_class, blanks, key, fields

    def add_card(self, card, comment=""):
        obj = self.card_class.add_card(card, comment=comment)
        self.blanks[getattr(obj, self.key)] = tuple(card.field(i) in (None, "")
                                                    for i in self.fields)
        return obj


def _pynastran_message(e: Exception) -> str:
    text = str(e)
    m = re.search(r"No such bdf_filename: '([^']*)'", text)
    if m:
        return f"INCLUDE file {m.group(1)!r} not found"
    m = re.search(r"bdf_filename=(.*?) is already active", text)
    if m:
        return (f"INCLUDE {Path(m.group(1).strip(chr(39))).name!r}: the file includes itself "
                "(directly or through another INCLUDE)")
    for key, card in (("nid", "GRID"), ("eid", "element"), ("pid", "property"),
                      ("mid", "material"), ("cid", "coordinate system")):
        m = re.match(rf"{key}=(\d+)\s*\n\s*old_\w+=", text)
        if m:
            return f"{card} {m.group(1)}: duplicate ID (two different cards with this ID)"
    m = re.search(r"IDs are not unique=\[([^\]]*)\]", text)
    if m:
        kind = re.search(r"self\.(\w+) IDs are not unique", text)
        names = {"elements": "element", "properties": "property", "materials": "material",
                 "nodes": "GRID", "coords": "coordinate system", "masses": "mass",
                 "massses": "mass", "rigid_elements": "rigid element"}  # (pyNastran's typo)
        what = names.get(kind.group(1), kind.group(1)) if kind else "card"
        ident = m.group(1).split()[0].rstrip(",")
        # the two cards pyNastran prints after 'old_...=' and 'new_...=': name them
        cards = [c.rstrip("*").upper() for c in
                 re.findall(r"(?:old|new)_\w+=\s*\n\s*([A-Za-z][A-Za-z0-9]*\*?)", text)]
        if cards and len(set(cards)) == 1:
            return (f"{cards[0]} {ident}: duplicate ID (two different {cards[0]} cards with "
                    "this ID)")
        if cards:
            return (f"{what} {ident}: duplicate ID ("
                    f"{' and '.join(f'{c} {ident}' for c in dict.fromkeys(cards))})")
        return f"{what} {ident}: duplicate ID (two different cards with this ID)"
    frames = list(_traceback_frames(e.__traceback__))
    m = re.search(r"(.*?); line:\s*\n\s*'([^\n]*)'", text)
    if m and any("case_control" in f.co_filename for f in frames):
        # (pyNastran's case control message, its line cut off: 'MPC = abc')
        command = m.group(2).strip()
        key = command.split("=")[0].strip().upper()
        why = m.group(1).strip()
        if key in ("SPC", "MPC", "METHOD", "SUPORT1", "DLOAD", "LOAD", "FREQUENCY"):
            why += " (a set ID must be an integer >= 1)"
        return f"case control {command!r}: {why}"
    if any(f.co_name == "parse_entry" and "case_control" in f.co_filename for f in frames):
        # (a case control line pyNastran could not read, its message naming no command:
        # 'K2GG = abc*KX' was 'could not convert string to float')
        return (f"case control: pyNastran cannot read a command: {type(e).__name__}: "
                f"{text.splitlines()[0] if text else ''} (a set ID must be an integer >= 1, a "
                "matrix term NAME or FACTOR*NAME)")
    if isinstance(e, KeyError) and any(f.co_name == "fill_dmigs" for f in frames):
        # (pyNastran's 'KeyError: KX': DMIG columns whose header card, column 0, is missing)
        return (f"DMIG {e.args[0]}: no header card (DMIG, NAME, 0, IFO, TIN, ...) for its "
                "columns")
    first = next((ln for ln in text.splitlines() if ln.strip()), type(e).__name__)
    first = first.replace(" on card ", " ")
    card = _failing_card(e)
    field = _failing_field(e)
    if field and card:  # (pyNastran's own message failed: 'field=... is not 8 characters long')
        return f"{card}: {field}"
    if card:  # 'G0 vector defining plane 1 is not defined' names no card: say which one
        return f"{card}: pyNastran cannot read the card: {type(e).__name__}: {first}"
    return f"pyNastran cannot read the deck: {type(e).__name__}: {first}"


def _failing_field(e: Exception) -> str | None:
    """What pyNastran's field reader (``double``, ``integer``, ...) was refusing when its own
    error message failed to print the card (a free-field value longer than 8 characters), or
    None where it did not fail that way."""
    if "is not 8 characters long" not in str(e) and "is not 16 characters long" not in str(e):
        return None
    found = None
    tb = e.__traceback__
    while tb is not None:
        f = tb.tb_frame
        if f.f_code.co_filename.endswith("assign_type.py") and "fieldname" in f.f_locals:
            found = f.f_code.co_name, f.f_locals
        tb = tb.tb_next
    if found is None:
        return None
    kind, loc = found
    want = {"double": "a real number", "integer": "an integer", "string": "a string"}
    what = next((v for k, v in want.items() if k in kind), "another value")
    value = loc.get("svalue")
    shown = "blank" if value in (None, "") else repr(value)
    return f"{loc['fieldname']} (field {loc.get('ifield', '?')}) is {shown}: it must be {what}"


def _traceback_frames(tb):
    while tb is not None:
        yield tb.tb_frame.f_code
        tb = tb.tb_next


def _failing_card(e: Exception) -> str | None:
    """``NAME ID`` of the card pyNastran was reading when it raised ``e``, or None.

    Many of pyNastran's messages name neither the card nor its ID (``v=[0. 0. 0.]
    norm(v)=0.0`` for a degenerate CORD2R, ``float division by zero`` for a MAT1 with NU = -1);
    the card being added is the ``card_obj`` of the innermost frame that has one.
    """
    found = None
    tb = e.__traceback__
    while tb is not None:
        obj = tb.tb_frame.f_locals.get("card_obj")
        if obj is not None and hasattr(obj, "field"):
            found = obj
        tb = tb.tb_next
    if found is None:
        return None
    try:
        name, ident = found.field(0), found.field(1)
    except Exception:  # a card too short to have an ID
        return None
    name = str(name or "").strip().rstrip("*").upper()
    if not name:
        return None
    return f"{name} {str(ident).strip()}" if ident not in (None, "") else name


def _eid_of(err: Exception, items) -> int:
    """The EID of the element an element routine's error names by its index in the block
    (``element 3``), ``items`` being the block's ``(eid, card)`` pairs; the first one's if none."""
    m = re.search(r"element (\d+)", str(err))
    return items[int(m.group(1))][0] if m else items[0][0]


# -- the component ----------------------------------------------------------------------------------
_TRIDIAGONAL = ("AHOU", "HOU", "MHOU", "GIV", "MGIV", "AGIV")


def _eigr_as_eigrl(card, suport_dofs: int = 0) -> tuple:
    """An EIGR's request as EIGRL's ``(v1, v2, nd)`` (MSC's EIGR table and remarks): LAN and
    INV as an EIGRL's F1, F2, ND; the tridiagonal methods (AHOU, HOU, MHOU, GIV, MGIV, AGIV) the
    lowest ND where ND > 0, F1 and F2 ignored, else every mode in [F1, F2], and where F1, F2
    and ND are all blank (or zero) one more mode than the SUPORT DOFs; SINV the modes in
    [F1, F2], at most ND (blank: pyNastran's 600, MSC's limit), and one mode above F1 where F2
    is blank (remark 18)."""
    method = str(card.method).upper()
    f1, f2 = (None if f is None or (f == 0.0 and method in _TRIDIAGONAL) else float(f)
              for f in (card.f1, card.f2))
    nd = None if card.nd is None else int(card.nd)
    if method in _TRIDIAGONAL:
        if nd is not None and nd > 0:
            return None, None, nd
        if f1 is None and f2 is None:
            return None, None, 1 + suport_dofs
        return f1, f2, None
    if method == "SINV" and f2 is None:
        return f1, None, 1
    return f1, f2, nd if nd is None or nd > 0 else None


def eigen_selection(request: dict, frequencies_hz) -> tuple[np.ndarray, bool]:
    """The modes an EIGRL (or EIGR) asks for among ``frequencies_hz`` (ascending, the lowest
    modes of the model), and whether they are enough to tell: ``(indices, complete)``.

    Nastran's table (MSC's EIGRL remarks): the roots in ``[V1, V2]`` (a blank ``V1`` is
    ``-inf``, a blank ``V2`` ``+inf``), the lowest ``ND`` of them where ``ND`` is given, all of
    them where it is blank and ``V2`` is given, the lowest one where both are blank. A rigid-body
    mode (0 Hz) is inside where ``V1 <= 0`` or blank. ``complete`` is ``False`` while more modes
    could belong: fewer than ``ND`` found and the highest computed below ``V2``.
    """
    f = np.asarray(frequencies_hz, dtype=float)
    lo = -np.inf if request.get("v1") is None else request["v1"]
    hi = np.inf if request.get("v2") is None else request["v2"]
    nd = request.get("nd")
    if nd is None and request.get("v2") is None:
        nd = 1
    inside = np.flatnonzero((f >= lo) & (f <= hi))
    chosen = inside if nd is None else inside[:nd]
    top = float(f[-1]) if len(f) else -np.inf
    complete = top > hi or (nd is not None and len(chosen) >= nd)
    return chosen, bool(complete)


def read_deck_component(path, spec: dict | None = None, source: str | None = None,
                        name: str | None = None, options: dict | None = None) -> Component:
    """A :class:`fe.Component` from the Nastran deck at ``path`` and the component ``spec`` (the
    node-based blocks of a component file), or from the deck alone.

    ``options``: ``mass`` (``"deck"``, the default: lumped unless ``PARAM,COUPMASS`` > 0;
    ``"lumped"``; ``"consistent"``), ``spc`` and ``mpc`` (set IDs overriding the case control).

    The component's ``notes["nastran"]`` holds what the reader did: cards read and ignored, the
    mass formulation, WTMASS, K6ROT, the SPC set, AUTOSPC removals, GRIDs no element touches.
    """
    from .io import finish_component

    spec = dict(spec or {})
    path = Path(path)
    src = source or str(path)
    model = read_deck(path, src)
    deck = _Deck(model, str(path), dict(options or {}), name or spec.get("name") or path.stem,
                 spec_source=src if src != str(path) else None)
    try:
        builder = deck.build()
        spec.setdefault("bodies", 1)
        comp = finish_component(spec, builder, deck.used, deck.six, deck.node_sets(), src,
                                autospc=deck.autospc)
        deck.check_mass(comp)
        deck.check_direct_definite(comp)
        deck.check_singular(comp)
        deck.report_autospc(comp, builder)
        comp = deck.analysis_set(comp, builder)
    except ModelError as e:
        # (the lines left out for their indentation: a GRID among them made 'GRID 99 does not
        # exist', and its warning was never printed: fuzz round 18)
        left = getattr(model, "epa_indented", [])
        if not left:
            raise
        shown = "; ".join(f"line {line} {text!r}" for _, line, text in left[:3])
        raise ModelError(f"{e} (left out as indented, their names not in column 1: {shown}"
                         f"{' ...' if len(left) > 3 else ''})") from None
    deck.eigen_request()
    comp.notes["nastran"] = deck.report
    # Nastran's mass leaves DOFs without mass, by design: its lumping every bar rotation, its
    # coupled mass a CBAR's and a CROD's torsion (a system of a COUPMASS CBAR deck was refused:
    # "5 DOF(s) have no mass")
    comp.notes["massless_dofs"] = "Nastran lumped mass" if not deck.consistent else \
        "Nastran coupled mass (no torsional inertia on CBAR, CROD, CONROD, CTUBE, no rotary " \
        "inertia on shells)"
    # (each once: a MAT1's was given once per element that uses it, 42 times in one deck)
    comp.notes.setdefault("warnings", []).extend(dict.fromkeys(deck.warnings))
    if deck.grdpnt is not None:
        comp.notes["grdpnt"] = deck.grdpnt
    return comp


class _Deck:
    """One deck turned into a :class:`ComponentBuilder`: nodes, elements, masses, constraints."""

    def __init__(self, model, src: str, spec: dict, name: str, spec_source: str | None = None):
        self.m, self.src, self.name = model, src, name
        self.spec_source = spec_source  # the component file that names the deck, if any
        self.warnings: list[str] = []
        # (GRID index, DOF slot) -> (card, fixed): the components constraints take (claim)
        self.taken: dict[tuple, tuple] = {}
        self.no_rho: set[int] = set()  # the MAT1s an element uses that have no RHO
        self.used_mats: dict[int, tuple] = {}  # MAT1 ID -> (E, RHO) of those the elements use
        self.params = self.case_params(model)
        self.wtmass = self._param_float("WTMASS", 1.0)
        self.k6rot = self._param_float("K6ROT", 100.0)
        # a negative WTMASS made every mass negative (exit 0, frequencies of 1e9 Hz); a negative
        # K6ROT the shells' drilling stiffness
        if not self.wtmass > 0:
            raise self.fail("PARAM WTMASS", f"must be > 0, got {self.wtmass}")
        if not self.k6rot >= 0:
            raise self.fail("PARAM K6ROT", f"must be >= 0, got {self.k6rot}")
        if self.k6rot > K6ROT_LIMIT:  # 1e30 made AUTOSPC remove every out-of-plane DOF
            raise self.fail("PARAM K6ROT", f"{self.k6rot:g} is above {K6ROT_LIMIT:g} (MSC's "
                            "default is 100; models use up to about 1e4): the drilling "
                            "penalty would swamp the shells' bending")
        coup = self._param_float("COUPMASS", -1.0)
        auto = str(self.params.get("AUTOSPC", ["YES"])[0]).strip().upper()
        if auto not in ("YES", "Y", "NO", "N", "1", "0"):  # 'MAYBE' was read as YES
            raise self.fail("PARAM AUTOSPC", f"must be YES or NO, got {auto!r}")
        command = self.autospc_command(model)
        if command is not None:
            if "AUTOSPC" in self.params and (auto in ("NO", "N", "0")) != (command == "NO"):
                self.warnings.append(f"{self.src}: the case control's AUTOSPC = {command} and "
                                     f"PARAM AUTOSPC {auto} differ: the command is used")
            auto = command
        self.autospc = auto not in ("NO", "N", "0")
        mass = spec.get("mass", "deck")
        if mass not in ("deck", "lumped", "consistent"):
            raise ModelError(f"{src}: mass must be \"deck\", \"lumped\" or \"consistent\", got "
                             f"{mass!r}")
        self.consistent = coup > 0 if mass == "deck" else mass == "consistent"
        grd = self.params.get("GRDPNT", [-1])[0]
        self.grdpnt_id = int(grd) if grd is not None and int(grd) >= 0 else None
        self.grdpnt = None
        self.spec = spec
        # K2GG / M2GG: the raw slots each touches and the DMIGs (check_direct_definite)
        self.direct_slots: dict[str, set] = {}
        self.direct_names: dict[str, list] = {}
        self.report = {"file": src, "cards": dict(sorted(model.card_count.items())),
                       "mass": "consistent" if self.consistent else "lumped",
                       "mass_source": "COUPMASS" if mass == "deck" else "component file",
                       "wtmass": self.wtmass, "k6rot": self.k6rot, "autospc": self.autospc,
                       "case_control_params": self.case_control_params}

    def case_params(self, model) -> dict:
        """The deck's PARAMs (name -> values): the bulk data's, each overridden by the case
        control's for the subcase (the first subcase's, else the one above the subcases), as
        Nastran applies them; a warning where the two differ, or the subcases do.

        pyNastran keeps only the last PARAM of each subcase; :func:`read_deck` records them all
        (a case control PARAM,COUPMASS or WTMASS was ignored: the wrong mass, exit 0).
        """
        from pyNastran.bdf.bdf_interface.assign_type import interpret_value

        seen: dict[tuple, object] = {}
        for sub, key, value in getattr(model, "epa_case_selectors", []):
            if (sub, key) in seen and seen[sub, key] != value:  # (pyNastran keeps the last)
                where = f"subcase {sub}" if sub > 0 else "above the subcases"
                self.warnings.append(f"{self.src}: the case control gives {key} twice {where} "
                                     f"({seen[sub, key]}, then {value}): the last, {value}, is "
                                     "used")
            seen[sub, key] = value
        for key, why in getattr(model, "epa_param_faults", []):
            self.warnings.append(f"{self.src}: PARAM {key}: pyNastran does not take its value "
                                 f"({why}); it has no part in the modes here: left out")
        params = {k: p.values for k, p in model.params.items()}
        first_given: dict[str, list] = {}
        for key, values in getattr(model, "epa_bulk_params", []):
            old = first_given.setdefault(key, values)
            if key in USED_PARAMS and old != values and old[:1] != values[:1]:
                self.warnings.append(f"{self.src}: PARAM {key} is given twice in the bulk data "
                                     f"with different values ({old[0]!r}, {values[0]!r}): the "
                                     f"last one, {params[key][0]!r}, is used")
        cc = model.case_control_deck
        first = min((s for s in (cc.subcases if cc is not None else ()) if s > 0), default=0)
        given: dict[str, dict] = {}  # name -> {subcase: value}
        for sid, name, raw in getattr(model, "epa_case_params", []):
            text = str(raw).strip()
            try:
                value = interpret_value(text) if text else None
            except Exception:  # not a Nastran number: _param_float names it
                value = text
            given.setdefault(name, {})[sid] = value
        self.case_control_params = {}
        for name, by_sub in sorted(given.items()):
            value = by_sub.get(first, by_sub.get(0))
            if value is None:  # only in a later subcase: not this analysis'
                continue
            others = {v for s, v in by_sub.items() if s > 0 and s != first}
            if name in USED_PARAMS and others - {value}:
                self.warnings.append(f"{self.src}: the subcases give different PARAM {name} "
                                     f"values ({value!r}, {', '.join(map(repr, others))}); the "
                                     f"first subcase's, {value!r}, is used")
            if name in params and params[name][0] != value and name in USED_PARAMS:
                self.warnings.append(f"{self.src}: PARAM {name} is {value!r} in the case "
                                     f"control and {params[name][0]!r} in the bulk data: the "
                                     "case control's is used (as Nastran does for the subcase)")
            params[name] = [value]
            self.case_control_params[name] = value
        return params

    def autospc_command(self, model) -> str | None:
        """The case control's ``AUTOSPC = YES/NO`` command (the first subcase's, else the one
        above the subcases), ``None`` where there is none. It was not read: MSC's actuator
        deck (``AUTOSPC = NO``, a GRID with a CONM2 and no element) lost its 0 Hz mode."""
        cc = model.case_control_deck
        if cc is None:
            return None
        first = min((s for s in cc.subcases if s > 0), default=0)
        for sid in dict.fromkeys((first, 0)):
            sub = cc.subcases.get(sid)
            entry = None if sub is None else sub.params.get("AUTOSPC")
            if entry is not None:
                value = str(entry[0]).strip().upper()
                if value not in ("YES", "NO"):
                    raise self.fail("AUTOSPC (case control)", f"must be YES or NO, got "
                                    f"{entry[0]!r}")
                self.case_control_params["AUTOSPC command"] = value
                return value
        return None

    def _param_float(self, key, default) -> float:
        if key not in self.params:
            return default
        try:
            v = float(self.params[key][0])
        except (TypeError, ValueError):
            raise ModelError(f"{self.src}: PARAM {key}: not a number: "
                             f"{self.params[key][0]!r}") from None
        if not np.isfinite(v):
            raise ModelError(f"{self.src}: PARAM {key}: not a finite number: {v}")
        return v

    def fail(self, item: str, msg: str) -> ModelError:
        return ModelError(f"{self.src}: {item}: {msg}")

    def set_missing(self, key: str, sid: int, origin: str, msg: str) -> ModelError:
        """A selected SPC/MPC set the deck lacks: named where it was selected (a component
        file's ``nastran.spc`` is that file's item, not the deck's)."""
        if origin == "component file" and self.spec_source:
            return ModelError(f"{self.spec_source}: nastran.{key} = {sid}: the deck {self.src} "
                              f"has {msg}")
        return self.fail(f"{key.upper()} = {sid} ({origin})", msg)

    # -- the pipeline ----------------------------------------------------------------------------
    def build(self) -> ComponentBuilder:
        self.warnings.extend(f"{self.src}: {w}" for w in getattr(self.m, "epa_include_enddata",
                                                                   []))
        files = getattr(self.m, "active_filenames", None) or [self.src]
        for ifile, line, text in getattr(self.m, "epa_indented", []):
            where = self.src if ifile == 0 or ifile >= len(files) else \
                f"{self.src}: INCLUDE {Path(files[ifile]).name}"
            self.warnings.append(f"{where}: line {line}: {text!r}: the card's name does not "
                                 "start in column 1, so Nastran does not read it (MSC's UWM "
                                 "9994; its sorted bulk data lacks it): left out")
        after = getattr(self.m, "epa_after_enddata", None)
        if after is not None:
            self.warnings.append(f"{self.src}: cards follow ENDDATA (line {after}): they are not "
                                 "read, as Nastran reads nothing after it")
        if not (self.m.elements or self.m.masses or self.m.rigid_elements or self.m.dmig):
            raise self.fail("bulk data", "the deck has no elements, masses or direct input "
                            "matrices" + (f" (cards after ENDDATA on line {after} are not read)"
                                          if after is not None else ""))
        self.check_cards()
        self.read_nodes()
        self.b = ComponentBuilder(self.name, self.X, source=self.src, node_ids=self.ids)
        self.used = np.zeros(len(self.ids), bool)
        self.six = np.zeros(len(self.ids), bool)
        self.pid_nodes: dict[int, list] = {}
        self.dampers_left_out: list = []
        groups: dict[str, list] = {}
        for eid, e in sorted(self.m.elements.items()):
            groups.setdefault(e.type, []).append((eid, e))
        self.membranes_only()
        for kind, items in groups.items():
            handler = {"CBAR": self.bars, "CBEAM": self.bars, "CROD": self.rods,
                       "CONROD": self.rods, "CTUBE": self.rods, "CQUAD4": self.shells,
                       "CTRIA3": self.shells, "CELAS1": self.springs, "CELAS2": self.springs,
                       "CBUSH": self.bushes, "CBUSH1D": self.rod_bushes}.get(kind)
            if kind in DAMPER_CARDS:
                self.check_dampers(kind, items)
                self.dampers_left_out.append((kind, [eid for eid, _ in items]))
                continue
            if kind in ("CHEXA", "CHEXA8", "CHEXA20", "CPENTA", "CPENTA6", "CPENTA15", "CTETRA",
                        "CTETRA4", "CTETRA10"):
                handler = self.solids
            if handler is None:
                raise self.fail(f"{kind} {items[0][0]}", f"element {kind} is not supported "
                                f"(supported: {', '.join(sorted(ELEMENT_CARDS))})")
            handler(kind, items)
        if self.dampers_left_out:
            what = "; ".join(f"{k} {_first_ids(ids)}" for k, ids in self.dampers_left_out)
            self.warnings.append(f"{self.src}: dampers left out ({what}): they have no "
                                 "part in the stiffness or mass (Nastran's real modes leave them "
                                 "out too); give modal damping for the frequency responses")
            self.report["dampers_left_out"] = {k: ids for k, ids in self.dampers_left_out}
        self.masses()
        self.direct_matrices()
        self.rigid_elements()
        self.constraints()
        self.find_grdpnt()
        self.check_units()
        # a GRID that rigid elements or MPCs make dependent and no element uses is left out of
        # the component: a [[connection]] there is told so (it read 'no element uses it')
        self.b.unused_notes = {
            node: f"it is only a dependent GRID of {what}, which the component leaves out with "
                  "no element on it: connect at the rigid element's independent GRID, or put "
                  "the connection on a GRID an element uses"
            for (node, _), (what, fixed) in self.taken.items()
            if not fixed and not self.used[node]}
        return self.b

    def check_cards(self) -> None:
        """Every card is supported, ignored with a reason, or an error naming it and its ID."""
        m = self.m
        rejected = {}  # cards pyNastran does not know: name -> first ID, from their lines
        for lines in getattr(m, "reject_lines", []) or []:
            text = "".join(ln for ln in lines if ln.strip() and not ln.lstrip().startswith("$"))
            fields = text.replace(",", " ").split()
            if fields:
                rejected.setdefault(fields[0].rstrip("*").upper(),
                                    fields[1] if len(fields) > 1 else "?")
        prop_types = {p.type for p in m.properties.values()}
        mat_types = {p.type for p in m.materials.values()}
        ignored = []
        for name in m.card_count:
            if name in SUPPORTED_CARDS or name in prop_types or name in mat_types:
                continue
            if name in NO_EFFECT_CARDS:
                ignored.append(name)
                continue
            ids = m._type_to_id_map.get(name, [])
            first = ids[0] if ids else rejected.get(name)
            item = f"{name} {first}" if first is not None else name
            raise self.fail(item, f"card {name} is not supported by this reader (the supported "
                            "cards are listed in fe/nastran.py and the README)")
        for name in m.card_count:
            if name in prop_types - {"PBAR", "PBARL", "PBEAM", "PBEAML", "PROD", "PTUBE",
                                     "PSHELL", "PCOMP", "PCOMPG", "PSOLID", "PELAS", "PBUSH",
                                     "PBUSH1D",
                                     *DAMPER_PROPERTIES}:
                self.warnings.append(f"{self.src}: {name} cards are not supported; no element "
                                     "may use them")
        self.unique_element_ids()
        self.finite_fields()
        params = sorted(set(self.params) - USED_PARAMS)
        self.report["ignored_cards"] = sorted(ignored)
        related = sorted(set(ignored) & {"DVPREL1", "DVPREL2", "DVMREL1", "DVMREL2", "DVCREL1",
                                         "DVCREL2", "DVGRID"})
        if related:
            self.warnings.append(f"{self.src}: {', '.join(related)} left out: properties, "
                                 "materials and GRIDs are read as written (SOL 200's initial "
                                 "design computes them from the DESVARs' initial values "
                                 "instead)")
        self.report["ignored_params"] = params
        if m.spoints or getattr(m, "epoints", None):
            raise self.fail("SPOINT", "scalar points are not supported")
        supers = getattr(m, "superelement_models", None) or {}
        if supers:
            # (pyNastran reads each BEGIN SUPER section into a model of its own: the
            # superelements' elements were left out, silently)
            key = next(iter(supers))
            raise self.fail(f"BEGIN {key[0]}={key[1]}", "part superelements are not supported: "
                            "give the structure as one bulk data section")
        seids = sorted({int(getattr(n, "seid", 0) or 0) for n in m.nodes.values()} - {0})
        if seids:
            first = next(g for g, n in sorted(m.nodes.items()) if (getattr(n, "seid", 0) or 0))
            raise self.fail(f"GRID {first}", f"SEID = {seids[0]}: superelements are not "
                            "supported (Nastran would condense their interiors)")

    def finite_fields(self) -> None:
        """Every real field of the properties, materials and coordinate systems is finite:
        pyNastran reads ``nan`` and ``inf`` as numbers (a PCOMP ply angle of nan ended as
        'Singular matrix', naming nothing). (GRIDs, elements, masses and rigid elements are
        checked where their fields are used, by name.)"""
        m = self.m
        for cards in (m.coords, m.properties, m.materials):
            for ident, c in sorted(cards.items()):
                try:
                    fields = c.raw_fields()
                except Exception:  # noqa: BLE001 - a card pyNastran cannot print: read as is
                    continue
                for k, v in enumerate(fields):
                    if isinstance(v, float) and not math.isfinite(v):
                        raise self.fail(f"{c.type} {ident}", f"field {k + 1} (counting the card "
                                        f"name as field 1) is {v}: not a finite number")

    def unique_element_ids(self) -> None:
        """Nastran's element IDs are unique over every element: CONM1/CONM2/CMASS and rigid
        elements too (pyNastran keeps those in dicts of their own, and a CBAR and a CMASS2 or
        an RBE2 of one ID were accepted without a word). Two cards of one ID are a warning naming
        both: each card is read, so no number changes, and whether every Nastran version
        rejects such a deck is not checked here (two elements of one type: pyNastran's error)."""
        m, seen = self.m, {}
        for cards in (m.elements, m.masses, m.rigid_elements):
            for eid, c in sorted(cards.items()):
                if eid in seen:
                    self.warnings.append(
                        f"{self.src}: element {eid}: duplicate ID ({seen[eid]} {eid} and "
                        f"{c.type} {eid}): Nastran's Quick Reference Guide asks element IDs "
                        "to be unique over all elements, mass and rigid elements included (MSC "
                        "runs such decks, as its HA144D demo; both cards are read)")
                    continue
                seen[eid] = c.type

    # -- nodes ------------------------------------------------------------------------------------
    def read_nodes(self) -> None:
        """GRID positions in basic (through nested CP systems) and the CD axes of every GRID."""
        m = self.m
        if not m.nodes:
            raise self.fail("GRID", "the deck has no GRID")
        self.apply_grdset(m)
        for nid, node in m.nodes.items():
            if not 0 < nid <= 99_999_999:  # (3e9 was 'CBAR 4: GRID 3000000000 does not exist')
                raise self.fail(f"GRID {nid}", "the ID is outside Nastran's range 1..99999999")
            if node.cd == -1:  # (was "CD = -1: no such coordinate system")
                raise self.fail(f"GRID {nid}", "CD = -1: a fluid GRID (fluid-structure "
                                "interaction, MAT10, PSOLID FCTN = PFLUID) is not supported")
            for key in ("cp", "cd"):
                c = getattr(node, key)
                if c not in m.coords:
                    raise self.fail(f"GRID {nid}", f"{key.upper()} = {c}: no such coordinate "
                                    "system (CORD1R/C/S, CORD2R/C/S)")
        for cid, coord in m.coords.items():
            rid = getattr(coord, "rid", 0)
            if cid != 0 and rid is not None and rid not in m.coords:
                raise self.fail(f"{coord.type} {cid}", f"RID = {rid}: no such coordinate system")
            for g in (getattr(coord, k, None) for k in ("g1", "g2", "g3")):
                if g is not None and g not in m.nodes:
                    raise self.fail(f"{coord.type} {cid}", f"GRID {g} does not exist")
        self.check_coords(m)
        out = io.StringIO()
        # (pyNastran's cross-reference would put GRDSET's CD on every GRID with CD 0 again)
        grdset, m.grdset = m.grdset, None
        try:
            with contextlib.redirect_stdout(out):
                m.cross_reference(xref=True, xref_nodes=True, xref_elements=False,
                                  xref_properties=False, xref_masses=False, xref_materials=False,
                                  xref_loads=False, xref_constraints=False, xref_aero=False,
                                  xref_sets=False, xref_optimization=False)
                nid_cp_cd, xyz, _, _, _ = m.get_xyz_in_coord_array(cid=0)
        except Exception as e:  # a degenerate or circular coordinate system
            raise self.fail("coordinate systems", f"cannot resolve the GRID positions "
                            f"({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})") \
                from None
        finally:
            m.grdset = grdset
        keep = np.isin(nid_cp_cd[:, 0], list(m.nodes))
        self.ids = nid_cp_cd[keep, 0].astype(np.int64)
        self.X = np.asarray(xyz, float)[keep]
        bad = ~np.all(np.abs(self.X) <= COORDINATE_LIMIT, axis=1)  # NaN too: it was kept
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise self.fail(f"GRID {self.ids[i]}", f"position {self.X[i].tolist()} in basic is "
                            f"not finite or beyond {COORDINATE_LIMIT:g}")
        self.cd = nid_cp_cd[keep, 2].astype(np.int64)
        self.size = model_size(self.X)  # (sizes and offsets beyond 1000 times it: errors)
        self.index = {int(g): i for i, g in enumerate(self.ids)}
        # two GRIDs closer than this are one point (CBUSH, CBUSH1D): relative to the model, not
        # 1e-4 in whatever length unit the deck uses
        self.coincident = 1e-6 * max(float(np.ptp(self.X, axis=0).max()) if len(self.X) else 0.0,
                                     1e-300)
        self.Lam = np.tile(np.eye(3), (len(self.ids), 1, 1))
        for c in np.unique(self.cd):
            if c != 0:
                sel = np.flatnonzero(self.cd == c)
                self.Lam[sel] = self.axes(int(c), self.X[sel])
                self.warn_on_axis(int(c), sel)

    def warn_on_axis(self, cid: int, sel: np.ndarray) -> None:
        """A warning naming the GRIDs whose cylindrical or spherical CD has them on its axis:
        there theta is undefined (MSC's QRG: 'an ambiguity results'); they take theta = 0, the
        system's own x axis as the radial direction (:meth:`axes`)."""
        coord = self.m.coords.get(cid)
        if coord is None or coord.Type == "R":
            return
        x, y, _ = coord_local(coord, self.X[sel]).T
        on = sel[np.hypot(x, y) <= self.coincident]
        if len(on):
            kind, angle, taken = ("cylindrical", "theta", "theta = 0 (the radial one along "
                                  "the system's x axis)") if coord.Type == "C" else \
                ("spherical", "phi", "phi = 0 (in the system's x-z plane)")
            self.warnings.append(
                f"{self.src}: GRID {_first_ids(self.ids[on])}: on the axis of its displacement "
                f"system CD = {cid} ({kind}), where {angle} is undefined: its directions are "
                f"taken at {taken}; give such GRIDs a rectangular CD")

    def apply_grdset(self, m) -> None:
        # (pyNastran keeps the last GRDSET; Nastran's QRG: only one may appear)
        if m.card_count.get("GRDSET", 0) > 1:
            raise self.fail("GRDSET", f"given {m.card_count['GRDSET']} times: only one GRDSET "
                            "card may appear in the bulk data")
        self._apply_grdset(m)

    def _apply_grdset(self, m) -> None:
        """GRDSET's CP, CD and PS in the GRID fields left blank, as Nastran does; an explicit 0
        (or PS = 0) on a GRID is kept: the basic system, no permanent constraint.

        pyNastran keeps GRDSET's CP only as a cross-reference it then overwrites, and its PS
        nowhere (a GRDSET CP or PS was silently ignored); it reads a blank CP or CD as 0, so
        which fields were blank comes from the GRID cards as written (:func:`read_deck`): an
        explicit 0 took GRDSET's frame before, a wrong position or DOF direction with exit 0.
        """
        blanks = getattr(m, "epa_grid_blanks", {})
        g = m.grdset
        guessed = []
        for nid, node in m.nodes.items():
            if str(node.ps or "").strip("0") == "":  # PS = 0: none (and not GRDSET's)
                node.ps = ""
            if g is None:
                continue
            if nid not in blanks:  # no record of the card: a 0 may have been blank
                blanks[nid] = (node.cp == 0, node.cd == 0, node.ps == "")
                if (g.cp and node.cp == 0) or (g.cd and node.cd == 0):
                    guessed.append(nid)
            cp, cd, ps = blanks[nid]
            node.cp = (g.cp or 0) if cp else node.cp
            node.cd = (g.cd or 0) if cd else node.cd
            node.ps = (g.ps or "") if ps else node.ps
        if guessed:
            self.warnings.append(f"{self.src}: GRID {_first_ids(guessed)}: CP or CD is 0 or "
                                 "blank (pyNastran did not say which) and GRDSET gives one: "
                                 "GRDSET's is used, as for a blank field")

    def axes(self, cid: int, X) -> np.ndarray:
        """(n, 3, 3) rows: the unit axes of coordinate system ``cid`` at the basic points ``X``
        (:func:`coord_axes`)."""
        X = np.atleast_2d(X)
        if cid == 0:
            return np.tile(np.eye(3), (len(X), 1, 1))
        return coord_axes(self.m.coords[cid], X)

    def node(self, gid, item: str) -> int:
        try:
            return self.index[int(gid)]
        except (KeyError, TypeError, ValueError):
            raise self.fail(item, f"GRID {gid} does not exist") from None

    def nodes(self, gids, item: str) -> np.ndarray:
        return np.array([self.node(g, item) for g in gids], np.int64)

    def mark(self, conn, rotations: bool, pid=None) -> None:
        conn = np.asarray(conn).ravel()
        self.used[conn] = True
        if rotations:
            self.six[conn] = True
        if pid is not None:
            self.pid_nodes.setdefault(int(pid), []).append(conn)

    def node_sets(self) -> dict:
        return {f"PID{p}": np.unique(np.concatenate(v)) for p, v in self.pid_nodes.items()}

    # -- properties and materials ---------------------------------------------------------------
    def prop(self, pid, item: str, types: tuple):
        p = self.m.properties.get(pid)
        if p is None:
            raise self.fail(item, f"property {pid} does not exist")
        if p.type not in types:
            raise self.fail(item, f"property {pid} is a {p.type}; this element takes "
                            f"{', '.join(types)}")
        return p

    def mat(self, mid, item: str, uses_nu: bool = True) -> dict:
        """MAT1 ``E, G, nu, rho``, completed as Nastran does (any two of E, G, NU; G = NU = 0 if
        only E is given), with Nastran's 1% consistency check when all three are given.

        ``uses_nu`` False (bars, rods: E and G only): NU is not checked, as Nastran runs a
        MAT1 of E and G whose implied NU = E / 2G - 1 is outside (-1, 0.5) under bars (MSC's
        mAEWing1: 1.66; it was refused here)."""
        mat = self.m.materials.get(mid)
        if mat is None:
            raise self.fail(item, f"material {mid} does not exist")
        if mat.type != "MAT1":
            raise self.fail(item, f"material {mid} is a {mat.type}; only MAT1 is supported")
        E, G, nu, rho = (float(v or 0.0) for v in (mat.e, mat.g, mat.nu, mat.rho))
        if not E > 0:
            raise self.fail(f"MAT1 {mid}", f"E must be > 0, got {E}")
        if uses_nu and not -1.0 < nu < 0.5:
            raise self.fail(f"MAT1 {mid}", f"NU must lie in (-1, 0.5), got {nu} (the shells "
                            "and solids that use it need it there)")
        if not rho >= 0:  # a negative density gave a negative mass and exit 0
            raise self.fail(f"MAT1 {mid}", f"RHO must be >= 0, got {rho}")
        if rho == 0:
            self.no_rho.add(int(mid))
        if G > 0 and nu != 0 and abs(E / (2 * (1 + nu) * G) - 1) > 0.01:
            self.warnings.append(f"{self.src}: MAT1 {mid}: E, G and NU are inconsistent "
                                 f"(E / (2 (1 + NU) G) = {E / (2 * (1 + nu) * G):.4g}); bars "
                                 "use G, shells and solids E and NU, as Nastran does")
        self.used_mats[int(mid)] = (E, rho)
        return {"E": E, "G": G, "nu": nu, "rho": rho}

    def check_units(self) -> None:
        """A warning for each MAT1 whose wave speed over the deck's size is outside
        :data:`fe.checks.FREQUENCY_SCALE` (RHO in t/mm^3 with E in Pa and metres: 2.7e-9 for
        2700), as for the component files' materials."""
        for mid, (E, rho) in sorted(self.used_mats.items()):
            fault = units_fault(E, rho * self.wtmass, self.size, "sqrt(E / (RHO WTMASS)) / L",
                                "the model's size")
            if fault:
                card = self.m.materials.get(mid)
                kind = card.type if card is not None else "MAT1"  # (a MAT9 was 'MAT1 9')
                modulus = "E" if kind == "MAT1" else "the moduli"
                self.warnings.append(f"{self.src}: {kind} {mid}: {fault}: are {modulus}, RHO, "
                                     "WTMASS and the GRIDs in one consistent set of units?")

    # -- bars and beams --------------------------------------------------------------------------
    def section(self, p, item: str) -> dict:
        """A, I1, I2, J, NSM, NSI, K1, K2 and MID of a PBAR, PBARL, PBEAM or PBEAML."""
        if p.type == "PBAR":
            # blank K1/K2 is Nastran's infinite shear stiffness, which pyNastran stores as 1e8:
            # a shear area 1e8 A, and with G = 0 (MAT1 with E only) an infinite flexibility
            k1, k2 = (0.0 if k in (None, 1e8) else k for k in (p.k1, p.k2))
            return {"A": p.A, "I1": p.i1, "I2": p.i2, "I12": float(p.i12 or 0.0), "J": p.j,
                    "nsm": p.nsm, "nsi": 0.0, "K1": k1, "K2": k2, "mid": p.mid}
        if p.type == "PBEAM":
            arrs = [np.asarray(getattr(p, k), float) for k in ("A", "i1", "i2", "i12", "j")]
            # (an NSM that varies alone is a taper of the mass: its mean split in halves put the
            # centre of mass off by up to 1/6 of the length)
            tapered = any(np.ptp(a) > 1e-12 * max(abs(a).max(), 1e-300)
                          for a in [*arrs, np.asarray(p.nsm, float).ravel()])
            offs = [getattr(p, k, 0.0) or 0.0 for k in ("m1a", "m2a", "m1b", "m2b", "n1a",
                                                         "n2a", "n1b", "n2b")]
            if any(offs):
                raise self.fail(f"PBEAM {p.pid}", "centre of gravity / neutral axis offsets "
                                "(M1A..N2B) are not supported")
            # NSI(B) blank is NSI(A) (pyNastran fills it in); an explicit 0.0 is 0 (``or``
            # took it for blank); NSM over the stations' x/xb, its mean over the length (end
            # A's alone before: NSM(B) was ignored)
            nsia = p.nsia or 0.0
            nsib = p.nsib if p.nsib is not None else nsia
            nsi = 0.5 * (nsia + nsib)
            mean_nsm = _mean_over_stations(p.nsm, p.xxb)
            out = {"A": arrs[0][0], "I1": arrs[1][0], "I2": arrs[2][0], "I12": arrs[3][0],
                   "J": arrs[4][0], "nsm": mean_nsm, "nsi": nsi,
                   "K1": p.k1 if p.k1 is not None else 1.0,
                   "K2": p.k2 if p.k2 is not None else 1.0, "mid": p.mid}
            if tapered:
                out["stations"] = self.stations(p, arrs, nsia, nsib)
                out["pid"] = p.pid
            return out
        # PBARL / PBEAML: the library equations
        dims = p.dim if p.type == "PBARL" else p.dim[0]
        if p.type == "PBEAML" and any(list(d) != list(dims) for d in p.dim):
            raise self.fail(f"PBEAML {p.pid}", "tapered beams are not supported")
        # (PBEAML: NSM at each station, its mean over the length as for PBEAM)
        nsm = p.nsm if p.type == "PBARL" else _mean_over_stations(p.nsm, p.xxb)
        s = library_section(p.beam_type, [float(d) for d in dims],
                            f"{self.src}: {p.type} {p.pid}")
        centred = s.pop("centred")
        if p.type == "PBEAML" and not centred:
            # Nastran's CBEAM runs through the shear centre with the neutral axis offset (the
            # converted PBEAM's N1, N2): beams here have no such offsets
            raise self.fail(f"PBEAML {p.pid}", f"a {p.beam_type} section with these dimensions "
                            "has its centroid off the shear centre (neutral-axis offsets, not "
                            "supported); give a PBEAM with the section's A, I1, I2, J")
        # (a PBEAML BOX: A, I1, I2, J, K1, K2 are NX Nastran's converted PBEAM to its 7 printed
        # digits in an f06, pyNastran's models/aero/aerobeam: no warning)
        if p.type == "PBEAML" and p.beam_type == "BOX":
            pass
        elif p.beam_type in WALLED:
            self.warnings.append(f"{self.src}: {p.type} {p.pid}: J = {s['J']:.6g} and K1, K2 = "
                                 f"{s['K1']:.4g}, {s['K2']:.4g} of a {p.beam_type} section by "
                                 "thin-walled equations, not checked against Nastran's "
                                 "conversion" + ("" if centred else "; as Nastran's PBARL, the "
                                                 "offset of the centroid from the shear centre "
                                                 "is left out"))
        elif p.beam_type not in ("ROD", "BAR"):
            self.warnings.append(f"{self.src}: {p.type} {p.pid}: shear factor K1 = K2 = "
                                 f"{SHEAR_FACTORS[p.beam_type]:.4g} for a {p.beam_type} section is "
                                 "a textbook value, not checked against Nastran's conversion")
        return {**s, "I12": 0.0, "nsm": float(nsm or 0.0), "nsi": 0.0, "mid": p.mid}

    def membranes_only(self) -> None:
        """MSC's PARAM K6ROT: "forced to 0 when only membrane elements exist": where every
        CQUAD4 and CTRIA3 has a PSHELL without MID2 the shells get no drilling stiffness (an MSC
        f06 of such a wing box, pyNastran's goland_final_test, lists every rotation of every
        free GRID as singular, and AUTOSPC removes them here too); said in the report."""
        shells = [self.m.properties.get(e.pid) for e in self.m.elements.values()
                  if e.type in ("CQUAD4", "CTRIA3")]
        if shells and self.k6rot > 0 and all(p is not None and p.type == "PSHELL"
                                             and not p.mid2 for p in shells):
            self.k6rot = 0.0
            self.report["k6rot"] = 0.0
            self.report["k6rot_note"] = ("every shell is a membrane (PSHELL MID2 blank): K6ROT "
                                         "forced to 0, as Nastran does")

    def stations(self, p, arrs, nsia, nsib) -> dict:
        """A tapered PBEAM's stations: ``x`` (x/XB from 0 to 1) and ``A, I1, I2, J, nsm, nsi``
        there, each linear between stations (pyNastran fills blank intermediate stations by
        that interpolation and a blank end B with end A, as Nastran)."""
        item = f"PBEAM {p.pid}"
        x = np.asarray(p.xxb, float)
        if len(x) < 2 or x[0] != 0.0 or x[-1] != 1.0 or np.any(np.diff(x) <= 0):
            raise self.fail(item, f"tapered: X/XB of the stations must increase from 0 to 1, got "
                            f"{x.tolist()}")
        A, I1, I2, I12, J = arrs
        for k, v in (("A", A), ("I1", I1), ("I2", I2)):
            if not np.all(v > 0):
                raise self.fail(item, f"{k} must be > 0 at every station, got {v.tolist()}")
        if not np.all(J >= 0):
            raise self.fail(item, f"J must be >= 0 at every station, got {J.tolist()}")
        if np.any(I12):
            raise self.fail(item, "a tapered beam with a product of inertia I12 != 0 (principal "
                            "axes turning along the element) is not supported")
        nsm = np.asarray(p.nsm, float)
        return {"x": x, "A": A, "I1": I1, "I2": I2, "J": J,
                "nsm": nsm if len(nsm) == len(x) else np.full(len(x), float(nsm.ravel()[0])),
                "nsi": nsia + (nsib - nsia) * x}

    def taper(self, s, mat, n: int) -> dict:
        """The quadrature of :func:`fe.elements.frame._tapered_local` for the elements of one
        tapered PBEAM: its section at the Gauss points of the spans between stations."""
        st = s["stations"]
        xi, w = station_quadrature(st["x"], [st[k] for k in ("A", "I1", "I2", "J")
                                             if np.all(st[k] > 0)])
        at = {k: np.interp(xi, st["x"], st[k]) for k in ("A", "I1", "I2", "J", "nsm", "nsi")}
        if np.any(st["J"] == 0):  # J linear to 0 at a station: int dx / (G J) diverges there
            at["J"] = np.zeros_like(xi)
        mu = (mat["rho"] * st["A"] + st["nsm"]) * self.wtmass
        if not np.all(mu >= 0):  # (was named as a grid's negative mass)
            raise self.fail(f"PBEAM {s['pid']}", f"the mass per length RHO A + NSM must be >= 0 "
                            f"at every station, got {mu.tolist()}")
        # one row for every element of the PBEAM (views, not copies)
        row = lambda v: np.broadcast_to(v, (n, len(xi)))  # noqa: E731
        t = {"xi": xi, "w": w}
        t.update({k: row(at[k]) for k in ("A", "I1", "I2", "J")})
        t["mu"] = row((mat["rho"] * at["A"] + at["nsm"]) * self.wtmass)
        t["rp"] = row((mat["rho"] * (at["I1"] + at["I2"]) + at["nsi"]) * self.wtmass)
        for key, k in (("As1", "K1"), ("As2", "K2")):
            t[key] = row(at["A"] * s[k] if s[k] > 0 else np.full_like(at["A"], np.inf))
        return t

    def bars(self, kind, items) -> None:
        n = len(items)
        ends = np.zeros((n, 2), np.int64)
        v = np.zeros((n, 3))
        wa, wb = np.zeros((n, 3)), np.zeros((n, 3))
        released = np.zeros((n, 12), bool)
        cols = {k: np.zeros(n) for k in ("E", "G", "A", "I1", "I2", "I12", "J", "mu", "rp",
                                         "As1", "As2")}
        cache = {}
        for i, (eid, e) in enumerate(items):
            item = f"{kind} {eid}"
            ga, gb = e.nodes[:2] if hasattr(e, "nodes") else (e.ga, e.gb)
            a, b = self.node(ga, item), self.node(gb, item)
            ends[i] = a, b
            if e.pid not in cache:
                p = self.prop(e.pid, item, ("PBAR", "PBARL") if kind == "CBAR" else
                              ("PBEAM", "PBEAML"))
                s = self.section(p, item)
                big = {k: np.max(s["stations"][k]) if "stations" in s else s[k]
                       for k in ("A", "I1", "I2", "J")}
                msg = section_oversize({"A": big.pop("A")}, big, self.size)
                if msg:  # (PBAR I1 = 2e5, A = 1e-4 on a 1 m bar: every axial DOF removed)
                    raise self.fail(f"{p.type} {p.pid}", msg)
                # a negative J or K made the torsion or shear stiffness negative (an eigensolve
                # failure naming no card), a negative K1 was read as 'no shear flexibility'
                for k in ("J", "K1", "K2"):
                    if not s[k] >= 0:
                        raise self.fail(f"{p.type} {p.pid}", f"{k} must be >= 0, got {s[k]}")
                for k in ("I1", "I2"):  # (the flexibility of a taper integrates 1 / (E I))
                    if "stations" in s and not np.all(np.asarray(s["stations"][k]) > 0):
                        raise self.fail(f"{p.type} {p.pid}", f"{k} of a tapered beam must be "
                                        f"> 0 at every station, got {s['stations'][k]}")
                mat = self.mat(s["mid"], f"{p.type} {p.pid}", uses_nu=False)
                if (s["K1"] > 0 or s["K2"] > 0) and not mat["G"] > 0:
                    # (shear areas K A without a shear modulus: an infinite shear flexibility,
                    # numpy's overflow warnings, then 'non-finite element stiffness')
                    raise self.fail(f"MAT1 {s['mid']}", f"G = 0 (G and NU blank or 0), but "
                                    f"{p.type} {p.pid} has shear flexibility (K1 = {s['K1']:g}, "
                                    f"K2 = {s['K2']:g}: shear areas K1 A, K2 A), which needs the "
                                    "shear modulus: give G or NU" + (
                                        " (or K1 = K2 = 0: no shear flexibility)"
                                        if p.type in ("PBAR", "PBEAM") else ""))
                cache[e.pid] = (s, mat)
            s, mat = cache[e.pid]
            if s["J"] > 0 and not mat["G"] > 0:
                raise self.fail(item, f"material {s['mid']} has no shear modulus (G = 0) for "
                                "the torsion constant J > 0")
            if kind == "CBEAM" and ((e.sa or 0) or (e.sb or 0)):
                raise self.fail(item, "warping scalar points SA/SB are not supported")
            offt = getattr(e, "offt", None)
            if isinstance(offt, (int, np.integer)):
                # the F flag field 9 held before OFFT (1: X1-X3 a vector, 2: X1 a GRID G0,
                # which the field types already tell): MSC reads it as GGG (its PT145 test
                # deck's every CBAR; an AttributeError, exit 3)
                if offt not in (0, 1, 2):
                    raise self.fail(item, f"field 9 = {offt}: expected OFFT (GGG, BGG, ...) or "
                                    "the old orientation flag 1 or 2")
                offt = "GGG"
            offt = (offt or "GGG").upper()
            if getattr(e, "bit", None) is not None:
                offt = "GGG"
            # OFFT = 'XYZ' was read as GGG without a word
            if len(offt) != 3 or offt[0] not in "GB" or any(c not in "GBO" for c in offt[1:]):
                raise self.fail(item, f"OFFT = {offt!r}: expected G or B, then two of G, B, O "
                                "(GGG, BGG, GGO, BGO, GOG, BOG, GOO, BOO)")
            if e.g0 is not None:
                v[i] = self.X[self.node(e.g0, item)] - self.X[a]
            else:
                x = np.asarray(e.x, float)
                v[i] = x if offt[0] == "B" else self.Lam[a].T @ x
            w = [np.asarray(e.wa, float), np.asarray(e.wb, float)]
            if not np.all(np.isfinite(w)):  # was 'zero length (both nodes at [nan, nan, nan])'
                raise self.fail(item, f"offsets WA = {w[0].tolist()}, WB = {w[1].tolist()} must "
                                "be finite numbers")
            for key, wk in zip(("WA", "WB"), w, strict=True):
                msg = oversize(f"offset {key} = {wk.tolist()}: its length", np.linalg.norm(wk),
                               self.size)
                if msg:  # (1e5 on a 1 m cantilever: two 0 Hz modes, exit 0)
                    raise self.fail(item, msg)
            for k, (node, flag) in enumerate(((a, offt[1]), (b, offt[2]))):
                if not np.any(w[k]):
                    continue
                if flag == "G":
                    w[k] = self.Lam[node].T @ w[k]
                elif flag == "O":
                    from .elements.frame import local_axes

                    lam, _ = local_axes(self.X[a][None], self.X[b][None], v[i][None])
                    w[k] = lam[0].T @ w[k]
                elif flag != "B":
                    raise self.fail(item, f"OFFT = {offt!r}: expected G, B or O characters")
            wa[i], wb[i] = w
            for k, key, flags in ((0, "PA", e.pa), (6, "PB", e.pb)):
                digits = str(flags or "").replace("0", "")
                # PA = 7 released end B's axial DOF; PA = -1 was an unnamed ValueError
                if not set(digits) <= set("123456"):
                    raise self.fail(item, f"pin flags {key} = {flags!r}: digits 1..6 only")
                for d in digits:
                    released[i, k + int(d) - 1] = True
            A, I1, I2, J = s["A"], s["I1"], s["I2"], s["J"]
            cols["E"][i], cols["G"][i] = mat["E"], max(mat["G"], 1e-300)
            cols["A"][i], cols["I1"][i], cols["I2"][i], cols["J"][i] = A, I1, I2, J
            cols["I12"][i] = s["I12"]
            cols["mu"][i] = (mat["rho"] * A + s["nsm"]) * self.wtmass
            if not cols["mu"][i] >= 0:  # a negative NSM gave a negative mass and exit 0
                raise self.fail(item, f"mass per length RHO A + NSM = {mat['rho']} * {A} + "
                                f"{s['nsm']} must be >= 0")
            cols["rp"][i] = (mat["rho"] * (I1 + I2) + s["nsi"]) * self.wtmass
            cols["As1"][i] = s["K1"] * A if s["K1"] > 0 else np.inf
            cols["As2"][i] = s["K2"] * A if s["K2"] > 0 else np.inf
        # (I1 or I2 = 0: no bending stiffness in that plane, as MSC runs it, e.g. PT145's stick
        # model with the plane held by PS; AUTOSPC or the constraints then take the DOFs)
        for k in ("A", "I1", "I2"):
            bad = ~(cols[k] > 0) if k == "A" else ~(cols[k] >= 0)
            if bad.any():
                raise self.fail(f"{kind} {items[int(np.flatnonzero(bad)[0])][0]}",
                                f"its property has {k} = {cols[k][bad][0]}, must be "
                                f"{'> 0' if k == 'A' else '>= 0'}")
        if np.any(cols["I12"]):
            self.principal_axes(kind, items, cols, v, ends, wa, wb, released)
        # (Nastran's CBAR has no rotary inertia, lumped or coupled: MSC's PT145 f06; a coupled
        # CBEAM has the cubic shapes without rotary inertia too: NX's cantilever f06)
        mass = ("translational" if kind == "CBAR" else "coupled") if self.consistent else \
            ("bar" if kind == "CBAR" else "beam")
        args = {"E": cols["E"], "G": cols["G"], "A": cols["A"], "I1": cols["I1"],
                "I2": cols["I2"], "J": cols["J"], "mass_per_length": cols["mu"],
                "rho_polar": cols["rp"], "orientation": v, "shear_area_1": cols["As1"],
                "shear_area_2": cols["As2"], "offset_a": wa, "offset_b": wb,
                "released": released}
        X1, X2 = self.X[ends[:, 0]], self.X[ends[:, 1]]
        # the uniform bars at once, each tapered PBEAM's with its own section along them
        pids = [e.pid for _, e in items]
        tapered = [pid for pid in dict.fromkeys(pids) if "stations" in cache[pid][0]]
        groups = [(np.flatnonzero([pid not in tapered for pid in pids]), None)]
        for pid in tapered:
            idx = np.flatnonzero([q == pid for q in pids])
            groups.append((idx, self.taper(*cache[pid], len(idx))))
        Ke, Me = np.empty((n, 12, 12)), np.empty((n, 12, 12))
        for idx, taper in groups:
            if not len(idx):
                continue
            try:
                Ke[idx], Me[idx] = bar_matrices(X1[idx], X2[idx], mass=mass, taper=taper,
                                                **{k: a[idx] for k, a in args.items()})
            except ModelError as err:  # ('element 3': its index in this group)
                m = re.search(r"element (\d+)", str(err))
                eid = items[idx[int(m.group(1))] if m else idx[0]][0]
                raise self.fail(f"{kind} {eid}", re.sub(r"element \d+", "the element",
                                                        str(err))) from None
            except np.linalg.LinAlgError:
                raise self.fail(f"{kind} {items[idx[0]][0]}", "pin flags release a rigid-body "
                                "motion of the element (PA/PB)") from None
        self.b.add_elements(element_dofs(ends), Ke, Me)
        for i, (_, e) in enumerate(items):
            self.mark(ends[i], True, e.pid)

    # -- rods -------------------------------------------------------------------------------------
    def rods(self, kind, items) -> None:
        n = len(items)
        ends = np.zeros((n, 2), np.int64)
        E, G, A, J, mu = (np.zeros(n) for _ in range(5))
        for i, (eid, e) in enumerate(items):
            item = f"{kind} {eid}"
            ends[i] = self.nodes(e.nodes[:2], item)
            if kind == "CONROD":
                mid, a, j, nsm = e.mid, e.A, e.j, e.nsm
            elif kind == "CROD":
                p = self.prop(e.pid, item, ("PROD",))
                mid, a, j, nsm = p.mid, p.A, p.j, p.nsm
            else:
                p = self.prop(e.pid, item, ("PTUBE",))
                od, t = p.OD1, p.t if p.t else 0.5 * p.OD1
                if p.OD2 is not None and abs(p.OD2 - od) > 1e-12 * od:
                    raise self.fail(f"PTUBE {p.pid}", "tapered tubes (OD2 != OD) are not "
                                    "supported")
                ro, ri = 0.5 * od, 0.5 * od - t
                mid, a, j, nsm = p.mid, np.pi * (ro**2 - ri**2), 0.5 * np.pi * (ro**4 - ri**4), \
                    p.nsm
            mat = self.mat(mid, item, uses_nu=False)
            if not (a or 0) > 0:
                raise self.fail(item, f"area A must be > 0, got {a}")
            # a negative J gave a negative torsion stiffness, a negative NSM a negative mass:
            # both exit 0
            if not (j or 0.0) >= 0:
                raise self.fail(item, f"torsion constant J must be >= 0, got {j}")
            E[i], G[i], A[i], J[i] = mat["E"], mat["G"], a, j or 0.0
            mu[i] = (mat["rho"] * a + (nsm or 0.0)) * self.wtmass
            if not mu[i] >= 0:
                raise self.fail(item, f"mass per length RHO A + NSM = {mat['rho']} * {a} + "
                                f"{nsm} must be >= 0")
        try:
            Ke, Me = rod_matrices(self.X[ends[:, 0]], self.X[ends[:, 1]], E=E, G=G, A=A, J=J,
                                  mass_per_length=mu,
                                  mass="coupled" if self.consistent else "bar")
        except ModelError as err:  # 'element 0 has zero length': the index, not the card
            raise self.fail(f"{kind} {_eid_of(err, items)}",
                            re.sub(r"element \d+", "the element", str(err))) from None
        self.b.add_elements(element_dofs(ends), Ke, Me)
        for i, (_, e) in enumerate(items):
            self.mark(ends[i], bool(J[i] > 0), getattr(e, "pid", None))

    # -- shells -----------------------------------------------------------------------------------
    def shells(self, kind, items) -> None:
        """CQUAD4/CTRIA3 of PSHELL, PCOMP or PCOMPG: the element arrays gathered card by card
        (plain attribute reads), everything else on arrays; a bad element named as the first
        in card order, with the first of its checks that fails."""
        nn = 4 if kind == "CQUAD4" else 3
        n = len(items)
        elems = [e for _, e in items]
        conn, missing = self.connectivity(items)
        cache, failed = {}, {}
        for i, e in enumerate(elems):  # each PID's first element names its errors
            if e.pid in cache or e.pid in failed:
                continue
            try:
                p = self.prop(e.pid, f"{kind} {items[i][0]}", ("PSHELL", "PCOMP", "PCOMPG"))
                # (PCOMPG: a PCOMP whose plies carry global ply IDs, the same laminate)
                cache[e.pid] = self.pshell(p, f"{kind} {items[i][0]}") if p.type == "PSHELL" \
                    else self.pcomp(p)
            except ModelError as err:  # raised below if no element before it fails first
                failed[e.pid] = err
        position = {pid: j for j, pid in enumerate(cache)}
        k = np.array([position.get(e.pid, 0) for e in elems])
        bad_pid = np.array([e.pid in failed for e in elems])

        def reraise(err):
            raise err

        # (the elements' own checks below come after these, element by element, as a card's)
        first_checks = [
            (missing, lambda i: self.nodes(elems[i].nodes, f"{kind} {items[i][0]}")),
            (bad_pid, lambda i: reraise(failed[elems[i].pid]))]
        if not cache:
            self._first_failure(first_checks)
        props = list(cache.values())
        laminate = np.array(["A" in P for P in props])[k]
        # ZOFFS, and a PCOMP's mid-plane off its reference plane (Z0 other than -T/2)
        off = np.array([float(e.zoffset or 0.0) for e in elems]) + \
            np.array([P.get("offset", 0.0) for P in props])[k]
        raw = [[getattr(e, f"T{c}", None) for c in range(1, nn + 1)] for e in elems]
        corner = np.array(raw, dtype=float)  # (None: nan)
        given = np.array([[v is not None for v in row] for row in raw], bool).reshape(n, nn)
        # a corner thickness written as nan or inf (pyNastran reads them as numbers): nan had
        # read as blank, the PSHELL's T (exit 0), inf as an unnamed 'non-finite stiffness'
        first_checks.append(((given & ~np.isfinite(np.where(given, corner, 0.0))).any(axis=1),
                             lambda i: (f"{kind} {items[i][0]}", f"corner thicknesses "
                                        f"T1..T{nn} = {raw[i]}: each must be a finite number "
                                        "(or blank)")))
        corner[given & ~np.isfinite(corner)] = 0.0  # (named above before anything reads it)
        t = np.array([P["t"] for P in props])[k]
        t_blank = np.array([bool(P.get("t_blank")) for P in props])[k]
        tflag = np.array([getattr(e, "tflag", 0) == 1 for e in elems])
        tflag_bad = np.array([getattr(e, "tflag", 0) not in (0, 1, None) for e in elems])
        ts = np.where(given, corner, t[:, None])
        rho = np.array([P.get("rho", 0.0) for P in props])[k]
        nsm = np.array([P.get("nsm", 0.0) for P in props])[k]
        # the mass per area at the corners (T1..T4, else T), linear over the element
        mass_at = (rho[:, None] * ts + nsm[:, None]) * self.wtmass
        plain = ~laminate
        item = lambda i: f"{kind} {items[i][0]}"  # noqa: E731
        # the first element of bad geometry (NaN, zero area, non-convex)
        geometry, fault = np.zeros(n, bool), shell_geometry_fault(self.X[conn])
        if fault is not None:
            geometry[fault[0]] = True
        mcid_missing = np.array([isinstance(e.theta_mcid, (int, np.integer))
                                 and not isinstance(e.theta_mcid, bool)
                                 and e.theta_mcid not in self.m.coords for e in elems])
        lam_mass = np.array([P.get("mass", 0.0) if "A" in P else 0.0 for P in props])[k]
        cor = lambda i: [None if np.isnan(c) else c for c in corner[i]]  # noqa: E731
        self._first_failure(first_checks + [
            (~np.isfinite(off), lambda i: (item(i), f"ZOFFS = {elems[i].zoffset} must be a "
                                                   "finite number")),
            # (ZOFFS = 1e4 on a 1 m plate: three 0 Hz modes of a clamped plate, exit 0)
            (np.array([oversize("ZOFFS", e.zoffset or 0.0, self.size) is not None
                       for e in elems]),
             lambda i: (item(i), oversize("ZOFFS", elems[i].zoffset, self.size))),
            (np.array([oversize("T", c, self.size) is not None for c in np.nanmax(
                np.where(given, corner, 0.0), axis=1)]),
             lambda i: (item(i), oversize(f"corner thickness T1..T{nn} = {cor(i)}: the largest",
                                          np.nanmax(corner[i]), self.size))),
            (t_blank & ~given.all(axis=1), lambda i: (item(i), f"PSHELL {elems[i].pid} has T "
                                                              "blank: the element must give every "
                                                              f"corner thickness T1..T{nn}")),
            (laminate & given.any(axis=1), lambda i: (item(i), "corner thicknesses T1..T4 with "
                                                              "a PCOMP or a MAT2 or MAT8 material "
                                                              "are not supported")),
            (tflag_bad, lambda i: (item(i), f"TFLAG = {elems[i].tflag}: must be 0, 1 or blank "
                                            "(Nastran's)")),
            (plain & tflag & given.any(axis=1), lambda i: (item(i), "TFLAG = 1 (relative corner "
                                                                   "thicknesses) is not "
                                                                   "supported")),
            # T1 = ... = 0 gave a shell without stiffness or mass (exit 0), a negative one an
            # eigensolve failure naming no card; some corners 0 (a wing plate tapered to its
            # edges) is Nastran's Ti >= 0: MSC's HA145E runs it, its GPWG mass that of t = 0 there
            (plain & ((given & ~(corner >= 0)).any(axis=1) | ~(ts > 0).any(axis=1)),
             lambda i: (item(i), f"corner thicknesses T1..T{nn} = {cor(i)} must be >= 0, "
                                 "not all 0 (or blank: the PSHELL's T)")),
            (plain & ~(mass_at >= 0).all(axis=1),  # a negative NSM: a negative mass
             lambda i: (item(i), f"mass per area RHO T + NSM = {rho[i]} * {ts[i].tolist()} + "
                                 f"{nsm[i]} must be >= 0")),
            (geometry, lambda i: (item(i), f"the element {fault[1]}")),
            # (an isotropic shell ignores the material axes, but Nastran stops on the
            # reference all the same)
            (mcid_missing, lambda i: (item(i), f"MCID = {elems[i].theta_mcid}: no such "
                                               "coordinate system")),
            (laminate & (lam_mass < 0),  # a negative NSM: a negative mass (was exit 0)
             lambda i: (item(i), f"mass per area (the plies' RHO T and NSM) "
                                 f"{props[k[i]]['mass']:.6g} must be >= 0")),
        ])
        Cm, Db = np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
        Gs, gt = np.zeros((n, 2, 2)), np.zeros(n)
        tr, mr = np.ones((n, nn)), np.ones((n, nn))  # corner thickness and mass per area ratios
        for j, P in enumerate(props):
            if "A" in P:
                continue
            sel = k == j
            Cm[sel], Db[sel] = P["Cm"], P["Db"]
            Gs[sel], gt[sel] = P["Gs"] * np.eye(2), P["gt"]
        # T1..T4 interpolated over the element, as Nastran does
        tapered = plain & (ts != t[:, None]).any(axis=1)
        tr[tapered] = ts[tapered] / t[tapered, None]
        # the mass per area: its mean over the corners, and each corner's over it (from rho T +
        # NSM at the centre, a negative or zero centre value lost the corners' mass)
        ma = mass_at.mean(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            mr[tapered] = np.where(ma[tapered, None] > 0, mass_at[tapered]
                                   / ma[tapered, None], 1.0)
        idx = np.flatnonzero(laminate)
        if len(idx):
            phi = self.material_angles(kind, conn[idx], [elems[i] for i in idx])
            for j, i in enumerate(idx):
                P = props[k[i]]
                Cm[i], Db[i] = rotate_plane(P["A"], phi[j]), rotate_plane(P["D"], phi[j])
                Gs[i], gt[i] = rotate_shear(P["Ss"], phi[j]), P["gt"]
                ma[i] = P["mass"] * self.wtmass
        if np.any(off) and not self.consistent:
            # (a lumped mass has no rotary inertia to carry the offset's: Nastran's lumped shell
            # mass with offsets not checked here)
            ids = _first_ids(items[i][0] for i in np.flatnonzero(off))
            self.warnings.append(f"{self.src}: {kind} {ids}: the reference plane is offset from "
                                 "the grids (ZOFFS or a PCOMP Z0 other than -T/2); the offset "
                                 "acts on the stiffness "
                                 "through rigid links, the lumped mass stays on the grids "
                                 "(PARAM,COUPMASS,1 carries the mass through the links too)")
        self._warn_thin_for_mesh(kind, items, conn, ts.mean(axis=1))
        # K6ROT's penalty on the in-plane shear stiffness in the element's axes, as MSC's: a MAT8
        # or a laminate turned by THETA gives its Q66 there, not the average over directions
        # (MYSTRAN_Validation's rotated orthotropic membrane and laminate decks: 5.5e-6 off in
        # the displacements, 1e-5 in the drilling rotations; to the f06's digits now)
        drill = gt > 0
        gt[drill] = 1e-6 * self.k6rot * Cm[drill, 2, 2]
        varies = not (np.all(tr == 1.0) and np.all(mr == 1.0))
        Ke, Me = laminate_matrices(self.X[conn], Cm=Cm, Db=Db, Gs=Gs, gamma_t=gt, mass_area=ma,
                                   # (no rotary inertia: Nastran's shell mass, lumped or
                                   # coupled, is translational; MSC's GPWG Izz of a faceted
                                   # cylinder is the facets' translations' to seven digits, and
                                   # rho t^3 / 12 had its torsion mode 1.7e-3 low: Nastran
                                   # reference round 11)
                                   rotary_area=0.0, lumped=not self.consistent, offset=off,
                                   thickness_ratio=tr if varies else None,
                                   mass_ratio=mr if varies else None,
                                   nastran=True)
        self.b.add_elements(element_dofs(conn), Ke, Me)
        order = np.argsort(k, kind="stable")
        parts = np.split(order, np.cumsum(np.bincount(k, minlength=len(cache)))[:-1])
        for pid, part in zip(cache, parts, strict=True):
            self.mark(conn[part], True, pid)

    def connectivity(self, items) -> tuple[np.ndarray, np.ndarray]:
        """(E, nn) node indices of the elements' GRIDs (0 for a GRID that does not exist) and
        the (E,) mask of the elements naming one."""
        index = self.index
        conn = np.array([[index.get(g, -1) if isinstance(g, (int, np.integer)) else -1
                          for g in e.nodes] for _, e in items], np.int64)
        missing = (conn < 0).any(axis=1)
        return np.maximum(conn, 0), missing

    def _first_failure(self, checks) -> None:
        """The first element (in card order) failing any of ``checks`` (``(mask, message(i))``
        in the order they are made, ``message`` giving ``(item, text)`` or raising itself)
        raises the first of its failures."""
        failing = [np.flatnonzero(m) for m, _ in checks]
        firsts = [f[0] for f in failing if len(f)]
        if not firsts:
            return
        i = min(firsts)
        for mask, message in checks:
            if mask[i]:
                raise self.fail(*message(i))

    def material_angles(self, kind, conn, elements) -> np.ndarray:
        """Angle of each element's material x axis from its facet axis ``e1`` (radians, about
        the normal): Nastran's THETA from the G1-G2 side, or MCID's x axis projected on the
        element."""
        Lam = facet_frames(self.X[conn])[0]
        e1, e2, n = Lam[:, 0], Lam[:, 1], Lam[:, 2]
        m = np.zeros_like(e1)
        for j, e in enumerate(elements):
            ref = e.theta_mcid if e.theta_mcid is not None else 0.0
            if isinstance(ref, (int, np.integer)) and not isinstance(ref, bool):
                if ref not in self.m.coords:
                    raise self.fail(f"{kind} {e.eid}", f"MCID = {ref}: no such coordinate "
                                    "system")
                x = self.axes(int(ref), self.X[conn[j]].mean(axis=0)[None])[0][0]
                theta = 0.0
            else:
                x, theta = self.X[conn[j, 1]] - self.X[conn[j, 0]], np.radians(math.fmod(float(ref), 360.0))
            x = x - (x @ n[j]) * n[j]
            if np.linalg.norm(x) < 1e-8 * np.linalg.norm(self.X[conn[j, 1]] - self.X[conn[j, 0]]):
                raise self.fail(f"{kind} {e.eid}", f"MCID = {ref}: its x axis is normal to the "
                                "element: no material axis")
            x /= np.linalg.norm(x)
            m[j] = np.cos(theta) * x + np.sin(theta) * np.cross(n[j], x)
        return np.arctan2(np.einsum("ei,ei->e", m, e2), np.einsum("ei,ei->e", m, e1))

    def pcomp(self, p) -> dict:
        """Stiffness resultants of a PCOMP laminate (:func:`fe.elements.laminate.laminate`) in
        its material axes: ``A``, ``D``, the transverse shear tensor ``Ss`` (Nastran's
        equivalent MID3 is a 2 x 2 too), the drilling penalty (``1e-6 K6ROT`` times the
        direction-averaged in-plane shear stiffness), mass and rotary inertia per area."""
        item = f"{p.type} {p.pid}"
        if p.type == "PCOMPG":
            ids = [int(g) for g in p.global_ply_ids]
            if len(set(ids)) != len(ids):
                dup = sorted({g for g in ids if ids.count(g) > 1})
                raise self.fail(item, f"global ply ID {dup[0]} is given to more than one ply")
        ft = p.ft.strip().upper() if isinstance(p.ft, str) else ""
        if ft not in FAILURE_THEORIES:  # (unused here, but a typo Nastran stops on)
            known = ", ".join(FAILURE_THEORIES[1:])
            raise self.fail(item, f"FT = {p.ft}: not a failure theory ({known} or blank)")
        lam = (p.lam or "").strip().upper()
        if lam not in ("", "SYM"):
            raise self.fail(item, f"LAM = {lam}: only blank (every ply listed) and SYM are "
                            "supported")
        t = np.asarray(p.get_thicknesses(), float)
        if len(t) == 0 or not np.all(t > 0):
            raise self.fail(item, f"ply thicknesses {t.tolist()} must be > 0")
        if not p.mids or p.mids[0] in (None, ""):
            # (pyNastran's int(None) of a blank first MID: an internal error, exit 3)
            raise self.fail(item, "ply 1: MID is blank (the first ply must give one; a later "
                            "blank repeats the ply above)")
        plies = [self.ply(int(mid), item) for mid in p.get_material_ids()]
        Q = np.array([q["Q"] for q in plies])
        Gz = np.array([q["Gz"] for q in plies])
        theta = np.radians(np.fmod(np.asarray(p.get_thetas(), float), 360.0))  # (exact)
        T = float(t.sum())
        z0 = float(p.z0) if p.z0 is not None else -0.5 * T
        if not np.isfinite(z0):
            raise self.fail(item, f"Z0 = {p.z0} must be a finite number")
        for name, value in ((f"the ply stack's thickness (the plies' T summed, {len(t)} "
                             "plies)", T), ("Z0", z0)):
            msg = oversize(name, value, self.size)
            if msg:  # (Z0 = 1e4 on a 1 m plate: four 0 Hz modes of a clamped plate, exit 0)
                raise self.fail(item, msg)
        # about its mid-plane; a Z0 other than -T/2 offsets that plane from the reference
        # plane, as a ZOFFS does (B = offset A, D + offset^2 A: the same rigid link)
        L = laminate(Q, Gz, t, theta, -0.5 * T)
        if np.abs(L["B"]).max() > 1e-9 * np.abs(L["A"]).max() * T:
            raise self.fail(item, "the laminate couples membrane and bending about its "
                            "mid-plane (an unsymmetric layup): not supported")
        rho = np.array([q["rho"] for q in plies])
        return {"t": T, "A": L["A"], "D": L["D"], "Ss": L["Ss"],
                "offset": z0 + 0.5 * T,
                "gt": 1e-6 * self.k6rot * membrane_shear(L["A"]),
                "mass": float(rho @ t) + float(p.nsm or 0.0)}

    def ply(self, mid: int, item: str) -> dict:
        """A ply's ``Q`` (its axes), transverse shear moduli ``Gz`` and density: MAT1 (E, NU;
        G = E / 2 (1 + NU) as the shells use) or MAT8 (E1, E2, NU12, G12, G1Z, G2Z)."""
        mat = self.m.materials.get(mid)
        if mat is not None and mat.type == "MAT8":
            E1, E2, nu, G12 = (float(v or 0.0) for v in (mat.e11, mat.e22, mat.nu12, mat.g12))
            rho = float(mat.rho or 0.0)
            where = f"MAT8 {mid}"
            if not (E1 > 0 and E2 > 0 and G12 > 0):
                raise self.fail(where, f"E1, E2 and G12 must be > 0, got {E1}, {E2}, {G12}")
            if not 1 - nu * nu * E2 / E1 > 0:
                raise self.fail(where, f"NU12 = {nu}: 1 - NU12^2 E2 / E1 must be > 0")
            if not rho >= 0:
                raise self.fail(where, f"RHO must be >= 0, got {rho}")
            gz, blank = [], []
            was_blank = getattr(self.m, "epa_mat8_blanks", {}).get(mid, (False, False))
            for key, v, nothing in (("G1Z", mat.g1z, was_blank[0]),
                                    ("G2Z", mat.g2z, was_blank[1])):
                if v is None or nothing:  # (Nastran: no shear flexibility; thin: the same)
                    blank.append(key)
                    v = G12
                if not float(v) > 0:
                    raise self.fail(where, f"{key} must be > 0, got {v}")
                gz.append(float(v))
            if rho == 0:
                self.no_rho.add(int(mid))
            msg = (f"{self.src}: {where}: {' and '.join(blank)} blank (no transverse shear "
                   "flexibility in Nastran): the plies take G12 (thin laminates: the same)")
            if blank and msg not in self.warnings:
                self.warnings.append(msg)
            return {"Q": ply_stiffness(E1, E2, nu, G12), "Gz": gz, "rho": rho}
        if mat is not None and mat.type == "MAT2":
            return self.mat2(mid, mat, item)
        if mat is not None and mat.type != "MAT1":
            raise self.fail(item, f"material {mid} is a {mat.type}; shells take MAT1, MAT2 or "
                            "MAT8")
        m = self.mat(mid, item)
        G = m["E"] / (2 * (1 + m["nu"]))
        return {"Q": plane_stress(m["E"], m["nu"]), "Gz": [G, G], "rho": m["rho"]}

    def mat2(self, mid, mat, item) -> dict:
        """A MAT2's plane-stress ``Q = [[G11, G12, G13], [G12, G22, G23], [G13, G23, G33]]``
        in the element's material axes (THETA/MCID); as a PSHELL's MID3, ``G11, G12, G22`` are
        the transverse shear matrix (``shear``)."""
        where = f"MAT2 {mid}"
        if "PCOMP" in item:
            raise self.fail(item, f"material {mid} is a MAT2: PCOMP plies here take MAT1 or MAT8")
        if getattr(mat, "mcsid", None) not in (None, -1):
            raise self.fail(where, f"MCSID = {mat.mcsid}: a MAT2's own coordinate system is not "
                            "supported (its axes are the element's THETA/MCID)")
        G = [float(getattr(mat, k) or 0.0) for k in ("G11", "G12", "G13", "G22", "G23", "G33")]
        Q = np.array([[G[0], G[1], G[2]], [G[1], G[3], G[4]], [G[2], G[4], G[5]]])
        shear = np.array([[G[0], G[1]], [G[1], G[3]]])
        rho = float(mat.rho or 0.0)
        if not np.all(np.isfinite(Q)) or not rho >= 0:
            raise self.fail(where, f"G11..G33 {G} and RHO {mat.rho} must be finite, RHO >= 0")
        if rho == 0:
            self.no_rho.add(int(mid))
        return {"Q": Q, "shear": shear, "Gz": [G[0], G[3]], "rho": rho, "mat2": True}

    def pshell(self, p, item) -> dict:
        """Stiffness resultants of a PSHELL (``t`` the reference thickness)."""
        if p.mid4 is not None:
            raise self.fail(f"PSHELL {p.pid}", "MID4 (membrane-bending coupling) is not "
                            "supported")
        t = float(p.t or 0.0)
        blank = p.t is None  # (allowed where every element gives T1..T4: checked per element)
        if blank:
            t = 1.0  # a reference the corner thicknesses scale (laminate_matrices)
        elif not t > 0:
            raise self.fail(f"PSHELL {p.pid}", f"T must be > 0, got {p.t}")
        msg = oversize("T", t, self.size) if not blank else None
        if msg:  # (1e5 on a 2 m plate: 0 Hz modes of a clamped plate, exit 0)
            raise self.fail(f"PSHELL {p.pid}", msg)
        if not p.mid1 and not p.mid2:  # no stiffness at all: was 'Singular matrix'
            raise self.fail(f"PSHELL {p.pid}", "neither MID1 (membrane) nor MID2 (bending) is "
                            "given")
        # 12I/T^3 or TS/T < 0 made the bending or shear stiffness negative: an eigensolve
        # failure naming no card
        for key, v in (("12I/T**3", p.twelveIt3), ("TS/T", p.tst)):
            if v is not None and not v > 0:
                raise self.fail(f"PSHELL {p.pid}", f"{key} must be > 0 (or blank), got {v}")
        out = {"t": t, "Cm": np.zeros((3, 3)), "Db": np.zeros((3, 3)), "Gs": 0.0, "gt": 0.0,
               "nsm": float(p.nsm or 0.0), "rho": 0.0, "t_blank": blank}
        # MAT1 or MAT8 (orthotropic: its axes follow the element's THETA/MCID, as a PCOMP's)
        where = f"PSHELL {p.pid}"
        orthotropic = any(self.m.materials.get(m) is not None
                          and self.m.materials[m].type in ("MAT8", "MAT2")
                          for m in (p.mid1, p.mid2, p.mid3))
        def definite(m, what, A):
            if "mat2" in m and not np.linalg.eigvalsh(A)[0] > 0:
                raise self.fail(f"MAT2 {what}", "its matrix is not positive definite "
                                f"(eigenvalues {np.round(np.linalg.eigvalsh(A), 6).tolist()})")

        if p.mid1:
            m1 = self.ply(p.mid1, where)
            definite(m1, p.mid1, m1["Q"])
            out["Cm"] = t * m1["Q"]
            out["gt"] = 1e-6 * self.k6rot * membrane_shear(m1["Q"]) * t
            out["rho"] = m1["rho"]
        if p.mid2:
            m2 = self.ply(p.mid2, where)
            definite(m2, p.mid2, m2["Q"])
            out["Db"] = (p.twelveIt3 or 1.0) * t**3 / 12.0 * m2["Q"]
            if not p.mid1:
                out["rho"] = m2["rho"]
            # TS/T blank: 5/6 (MSC's single-CTRIA3 DMIGs to their 10 digits; pyNastran fills a
            # blank field with 0.833333, 4e-7 below it: taken as the blank it stands for)
            ts = 5.0 / 6.0 if not p.tst or p.tst == 0.833333 else p.tst
            # MID3 blank: no physical transverse shear flexibility, as Nastran's (the CQUAD4
            # and CTRIA3 keep their residual bending flexibility: fe.elements.shell's
            # _quad_plate_nastran, _tri_plate_nastran)
            S = np.zeros((2, 2))
            if p.mid3:
                m3 = self.ply(p.mid3, where)
                # (MAT8: G1Z, G2Z; MAT2: its G11, G12, G22 as the shear matrix)
                S = m3["shear"] if "shear" in m3 else np.diag(np.asarray(m3["Gz"], float))
                definite(m3, p.mid3, S)
            out["Ss"] = ts * t * S
            out["Gs"] = float(np.trace(out["Ss"])) / 2.0
        if orthotropic:  # resultants in the material axes, turned per element
            out.setdefault("Ss", np.zeros((2, 2)))
            out.update({"A": out["Cm"], "D": out["Db"], "mass": out["rho"] * t + out["nsm"]})
        return out

    # -- solids -----------------------------------------------------------------------------------
    def solids(self, kind, items) -> None:
        blocks: dict[tuple, list] = {}
        for eid, e in items:
            item = f"{e.type} {eid}"
            if any(g is None for g in e.nodes):
                raise self.fail(item, "midside nodes must all be given or all be blank")
            key = (e.type.rstrip("0123456789") if e.type[-1].isdigit() else e.type,
                   len(e.nodes))
            if key not in _SOLID_TYPES:
                raise self.fail(item, f"{key[0]} with {key[1]} nodes is not supported")
            blocks.setdefault((key, e.pid), []).append((eid, self.nodes(e.nodes, item)))
        for ((kname, nn), pid), rows in blocks.items():
            item = f"{kname} {rows[0][0]}"
            p = self.prop(pid, item, ("PSOLID",))
            fctn = str(getattr(p, "fctn", "SMECH") or "SMECH").strip().upper()
            if fctn != "SMECH":  # (PFLUID was read as a structural solid, exit 0)
                raise self.fail(f"PSOLID {pid}", f"FCTN = {fctn}: only structural solids "
                                "(SMECH, the default) are supported; fluid elements "
                                "(fluid-structure interaction) are not")
            cordm = getattr(p, "cordm", 0)
            if cordm not in (None, 0, -1) and cordm not in self.m.coords:
                # (the isotropic solids here ignore the material axes; Nastran stops on it)
                raise self.fail(f"PSOLID {pid}", f"CORDM = {cordm}: no such coordinate system")
            self.integration(p)
            card = self.m.materials.get(p.mid)
            if card is not None and card.type == "MAT9":
                C, rho = self.mat9(p.mid, cordm, f"PSOLID {pid}")
                mat = {"E": 0.0, "nu": 0.0, "rho": rho}  # (unused beside C)
            else:
                C, mat = None, self.mat(p.mid, f"PSOLID {pid}")
            conn = np.array([r for _, r in rows])
            if (kname, nn) in _TO_VTK:
                conn = conn[:, _TO_VTK[(kname, nn)]]
            self._solid_differences(kname, nn, p, len(rows))
            add_solids(self.b, None, conn, _SOLID_TYPES[(kname, nn)], E=mat["E"], nu=mat["nu"],
                       rho=mat["rho"] * self.wtmass, what=f"{kname} (PSOLID {pid})",
                       lumped=not self.consistent, massless_ok=True,
                       stiffness_quadrature=TET_DEGREE3 if (kname, nn) == ("CTETRA", 10)
                       else None, incompatible="nastran" if (kname, nn) == ("CHEXA", 8)
                       and self.bubbles(p) else False,
                       lumping="midside" if (kname, nn) in (("CTETRA", 10), ("CHEXA", 20))
                       else "hrz",
                       cell_ids=[eid for eid, _ in rows], C=C)
            self.mark(conn, False, pid)

    def _solid_differences(self, kname: str, nn: int, p, count: int) -> None:
        """Warnings where MSC computes a solid otherwise than this reader (f06 round 18):

        * a 6-node CPENTA of the default PSOLID (IN blank or BUBBLE, ISOP blank): MSC's
          "reduced shear integration with bubble functions" is not reproduced, the cells are
          the linear wedge (MSC's with ISOP = FULL, to 2e-16 of its f06): stiffer in bending
          and twist, its strain energy on MSC's own mode shapes 1.28-1.36 of MSC's (pyNastran's
          mode_solid_shell_bar, MSC 2005r2: the modes 0.08-0.27% above the f06's);
        * a 15-node CPENTA with the lumped mass (no PARAM,COUPMASS): MSC puts nothing on the
          corners and shares that depend on the cell's metric (a rule not found); HRZ here
          (MYSTRAN_Validation's nas_s30_gravity: the GRAV load 18.5% off at its grids)."""
        item = f"{self.src}: PSOLID {p.pid}: {count} {kname} ({nn} nodes)"
        if (kname, nn) == ("CPENTA", 6):
            inn, isop = self.integration(p)
            if not (isop == "FULL" and inn != "BUBBLE"):
                # (IN blank with ISOP = FULL is outside MSC's table: Nastran takes its default)
                what = {"BUBBLE": "its default, reduced shear integration with bubble "
                                  "functions", "TWO": "reduced shear integration (IN = TWO)",
                        "THREE": "reduced shear integration (IN = THREE)"}[inn]
                self.warnings.append(
                    f"{item}: Nastran's 6-node CPENTA of this PSOLID ({what}) is not "
                    "reproduced; these are the linear wedge, stiffer in bending and twist on "
                    "coarse cells (the default's strain energy on MSC's mode shapes 1.28-1.36 "
                    "of MSC's: modes a few tenths of a percent high on a mixed model); with "
                    "IN = TWO or THREE and ISOP = FULL Nastran's is this wedge")
        elif (kname, nn) == ("CPENTA", 15) and not self.consistent:
            self.warnings.append(
                f"{item}: Nastran's lumped mass of the 15-node CPENTA (nothing on the corners, "
                "mid-side shares set by the cell's shape) is not reproduced; HRZ lumping is "
                "used (the consistent mass, PARAM,COUPMASS,1 in the deck or mass = "
                "\"consistent\" in a component file, is Nastran's)")

    def mat9(self, mid, cordm, item: str) -> tuple[np.ndarray, float]:
        """A MAT9's anisotropic elasticity in basic, ``(C, rho)``: its ``G_ij`` on engineering
        strains ``(xx, yy, zz, xy, yz, zx)`` in the PSOLID's material axes CORDM (blank or 0:
        basic; a rectangular system: ``C = T^T G T``, ``T`` the strains' rotation into its
        axes), checked symmetric positive definite. Cylindrical and spherical CORDM (axes that
        turn from point to point) and CORDM = -1 (each element's own axes) are not supported
        with it."""
        mat = self.m.materials[mid]
        where = f"MAT9 {mid}"
        G = np.asarray(mat.D(), float)
        rho = float(mat.rho or 0.0)
        if not np.isfinite(G).all():
            raise self.fail(where, "its G_ij must be finite")
        lam = np.linalg.eigvalsh(G)
        if not lam[-1] > 0 or not lam[0] > 1e-12 * lam[-1]:
            raise self.fail(where, f"G is not positive definite (its eigenvalues run from "
                            f"{lam[0]:.4g} to {lam[-1]:.4g}): a strain would cost zero or "
                            "negative energy")
        if not (np.isfinite(rho) and rho >= 0):
            raise self.fail(where, f"RHO must be >= 0, got {rho}")
        if rho == 0:
            self.no_rho.add(int(mid))
        if cordm not in (None, 0):
            coord = self.m.coords.get(cordm) if cordm != -1 else None
            if coord is None or coord.Type != "R":
                what = "-1 (each element's own axes)" if cordm == -1 else \
                    f"{cordm}, a {'cylindrical' if coord.Type == 'C' else 'spherical'} system"
                raise self.fail(item, f"CORDM = {what}: a MAT9's axes are taken in basic or in "
                                "a rectangular system only here")
            T = _voigt_transforms(np.array([coord.i, coord.j, coord.k], float)[None])[0]
            G = T.T @ G @ T
        self.used_mats[int(mid)] = (float(np.max(np.diag(G)[:3])), rho)
        return G, rho

    def integration(self, p) -> tuple[str, str]:
        """A PSOLID's IN and ISOP as names (blank: BUBBLE, REDUCED), checked."""
        def norm(v, names):
            t = "" if v is None else str(v).strip().upper()
            return names.get(t, t)

        inn = norm(p.integ, {"0": "BUBBLE", "": "BUBBLE", "2": "TWO", "3": "THREE"})
        isop = norm(p.isop, {"0": "REDUCED", "": "REDUCED", "1": "FULL"})
        if inn not in ("BUBBLE", "TWO", "THREE") or isop not in ("REDUCED", "FULL"):
            raise self.fail(f"PSOLID {p.pid}", f"IN = {p.integ!r}, ISOP = {p.isop!r}: expected IN "
                            "blank, 0, BUBBLE, 2, TWO, 3 or THREE and ISOP blank, 0, REDUCED, 1 or "
                            "FULL")
        return inn, isop

    def bubbles(self, p) -> bool:
        """MSC's 8-node CHEXA integration from the PSOLID's IN and ISOP (QRG PSOLID, remark 6):
        IN blank, 0 or BUBBLE with ISOP blank or REDUCED, the default, is "2x2x2 reduced shear
        with bubble functions", built here as :func:`fe.elements.solid.hex8_nastran_stiffness`
        (shear strains sampled on the element's lines, normal-strain bubbles: MSC's
        cantilevered plate within 2e-4); ISOP FULL or 1 with IN TWO or THREE,
        the standard isoparametric brick (the trilinear one here). IN TWO or THREE with ISOP
        blank (reduced shear only) is not reproduced: the nearer of the two, with a warning; a
        combination outside the table takes the default, with a warning, as Nastran does."""
        inn, isop = self.integration(p)
        if isop == "FULL" and inn != "BUBBLE":
            return False
        item = f"{self.src}: PSOLID {p.pid}"
        if isop == "FULL":
            self.warnings.append(f"{item}: IN = BUBBLE with ISOP = FULL is not a combination of "
                                 "Nastran's table: the default (bubble functions) is taken, as "
                                 "Nastran does")
        elif inn == "TWO":
            self.warnings.append(f"{item}: IN = TWO (2x2x2 reduced shear without bubble "
                                 "functions) is not reproduced: the brick with incompatible "
                                 "modes, which does not lock in bending either")
        elif inn == "THREE":
            self.warnings.append(f"{item}: IN = THREE (3x3x3 reduced shear, which Nastran calls "
                                 "overly stiff) is not reproduced: the trilinear brick")
            return False
        return True

    # -- springs ---------------------------------------------------------------------------------
    def springs(self, kind, items) -> None:
        """CELAS1/CELAS2: ``k (u1 . e1 - u2 . e2)^2`` on components of the GRIDs' CD frames."""
        ks = []
        for eid, e in items:
            item = f"{kind} {eid}"
            k = e.k if kind == "CELAS2" else self.prop(e.pid, item, ("PELAS",)).k
            # a negative spring made K indefinite: exit 0 with wrong modes, or an eigensolve
            # failure naming no card (as for a [[spring]] block, k must be >= 0)
            if not (k is not None and k >= 0 and np.isfinite(k)):
                raise self.fail(item if kind == "CELAS2" else f"PELAS {e.pid}",
                                f"K must be a finite number >= 0, got {k}")
            ks.append(k)
        dofs, Ke = self.scalar_elements(kind, items, ks)
        self.b.add_elements(dofs, Ke, None)

    def scalar_elements(self, kind, items, values):
        """Scalar elements ``v (u1 . e1 - u2 . e2)^2`` between component ``C1`` of ``G1`` and
        ``C2`` of ``G2`` (blank: ground), ``e`` the CD frame's axes: their slots (n, 6) and
        matrices (n, 6, 6)."""
        n = len(items)
        dofs = np.zeros((n, 6), np.int64)
        mats = np.zeros((n, 6, 6))
        for i, ((eid, e), v) in enumerate(zip(items, values, strict=True)):
            item = f"{kind} {eid}"
            b = np.zeros(6)
            slots = []
            ends = list(zip(e.nodes, (e.c1, e.c2), strict=True))
            if not ends[0][0] and ends[1][0]:  # G1 blank, G2 given: grounded at G1 (Nastran)
                ends = ends[::-1]
            if ends[1][0] and (ends[0][0], int(ends[0][1] or 0)) == (ends[1][0],
                                                                   int(ends[1][1] or 0)):
                raise self.fail(item, f"(G1, C1) and (G2, C2) are the same point ({ends[0][0]}, "
                                f"{ends[0][1]}): they must be distinct")
            for j, (g, c) in enumerate(ends):
                if g is None or g == 0:
                    slots.append(np.zeros(3, np.int64) if j else None)
                    continue
                node = self.node(g, item)
                c = int(c or 0)
                if not 1 <= c <= 6:
                    raise self.fail(item, f"component C{j + 1} = {c} must be 1..6")
                blk = 0 if c <= 3 else 3
                slots.append(6 * node + blk + np.arange(3))
                b[3 * j:3 * j + 3] = (1 if j == 0 else -1) * self.Lam[node][(c - 1) % 3]
                self.mark([node], c > 3)
            if slots[0] is None:
                raise self.fail(item, "G1 must be a GRID")
            dofs[i] = np.concatenate([slots[0], slots[1] if slots[1] is not None else slots[0]])
            if len(slots) > 1 and not np.any(slots[1]):
                dofs[i, 3:] = slots[0]
                b[3:] = 0.0
            mats[i] = v * np.outer(b, b)
        return dofs, mats

    def bushes(self, kind, items) -> None:
        """CBUSH + PBUSH: diagonal ``K`` in the element frame at the spring point ``S``."""
        n = len(items)
        K12 = np.zeros((n, 12, 12))
        ends = np.zeros((n, 2), np.int64)
        for i, (eid, e) in enumerate(items):
            item = f"CBUSH {eid}"
            p = self.prop(e.pid, item, ("PBUSH",))
            if getattr(p, "mass", None):
                raise self.fail(f"PBUSH {p.pid}", "a bushing mass is not supported")
            k = np.zeros(6)
            k[:len(p.Ki)] = [float(x or 0.0) for x in p.Ki]
            if not np.all(np.isfinite(k) & (k >= 0)):  # negative: an indefinite K, exit 0
                raise self.fail(f"PBUSH {p.pid}", f"K1..K6 must be finite numbers >= 0, got "
                                f"{k.tolist()}")
            ga, gb = e.nodes[0], e.nodes[1] if len(e.nodes) > 1 else None
            a = self.node(ga, item)
            b = self.node(gb, item) if gb else None
            XA = self.X[a]
            XB = self.X[b] if b is not None else XA
            if e.cid is not None and e.cid >= 0:
                if e.cid not in self.m.coords:
                    raise self.fail(item, f"CID = {e.cid}: no such coordinate system")
                lam = self.axes(int(e.cid), XA[None])[0]
            elif np.linalg.norm(XB - XA) > self.coincident:
                from .elements.frame import local_axes

                if e.g0 is not None:
                    vv = self.X[self.node(e.g0, item)] - XA
                elif e.x is not None and e.x[0] is not None:
                    vv = self.Lam[a].T @ np.asarray(e.x, float)
                else:
                    raise self.fail(item, "non-coincident GA, GB need an orientation (X or "
                                    "G0) or a CID")
                try:
                    lam = local_axes(XA[None], XB[None], vv[None])[0][0]
                except ModelError as err:  # (it named 'element 0' and no file)
                    raise self.fail(item, re.sub(r"element \d+", "the element axis GA-GB",
                                                 str(err))) from None
            else:
                lam = np.eye(3)
                if np.ptp(k[:3]) > 0 or np.ptp(k[3:]) > 0:
                    # (Nastran asks for a CID here; with unequal K the frame matters)
                    self.warnings.append(f"{self.src}: {item}: GA and GB coincide (or GB is "
                                         "blank) and CID is blank: its K1..K6 are taken along "
                                         "the basic axes (Nastran requires a CID here)")
            if getattr(e, "ocid", -1) not in (None, -1) and any(x is not None for x in e.si):
                raise self.fail(item, "spring offsets OCID/S1-S3 are not supported")
            s = 0.5 if e.s is None else float(e.s)
            if not 0.0 <= s <= 1.0:  # S = 5 put the spring point off the element, silently
                raise self.fail(item, f"S = {e.s}: the spring location must lie in [0, 1]")
            P = XA + s * (XB - XA)
            R6 = np.kron(np.eye(2), lam)
            kg = R6.T @ np.diag(k) @ R6
            T = np.zeros((12, 12))
            T[:6, :6] = rigid_motion((P - XA)[None])
            T[6:, 6:] = rigid_motion((P - XB)[None])
            K12[i] = T.T @ np.block([[kg, -kg], [-kg, kg]]) @ T
            ends[i] = a, (b if b is not None else -1)
            self.mark([a] if b is None else [a, b], True)
        self.add_two_node(ends, K12)

    def principal_axes(self, kind, items, cols, v, ends, wa, wb, released) -> None:
        """Bars with a product of inertia ``I12 = int y z dA`` turned to their principal axes:
        ``y' = cos(t) y + sin(t) z``, ``tan 2t = 2 I12 / (I1 - I2)``, ``I1' = c^2 I1 + 2 s c I12
        + s^2 I2``, ``I2' = s^2 I1 - 2 s c I12 + c^2 I2``; the orientation vector becomes ``y'``
        (in place). Exact where nothing else depends on the element's y, z: equal or no shear
        flexibility, pin flags releasing both or neither bending rotation at an end."""
        from .elements.frame import local_axes

        idx = np.flatnonzero(cols["I12"])
        I1, I2, I12 = cols["I1"][idx], cols["I2"][idx], cols["I12"][idx]
        for j, i in enumerate(idx):
            item = f"{kind} {items[i][0]}"
            if not I1[j] * I2[j] > I12[j] ** 2:
                raise self.fail(item, f"its property has I1 I2 = {I1[j] * I2[j]:.6g} <= I12^2 = "
                                f"{I12[j] ** 2:.6g}: not a section (Nastran requires "
                                "I1 I2 > I12^2)")
            if cols["As1"][i] != cols["As2"][i]:
                raise self.fail(item, "I12 != 0 with different shear areas K1 A, K2 A is not "
                                "supported (give K1 = K2, or both blank)")
            for k, key in ((0, "PA"), (6, "PB")):
                # (the element's y, z, not the principal axes': 2, 3, 5, 6 in pairs or not)
                for a, b in ((1, 2), (4, 5)):
                    if released[i, k + a] != released[i, k + b]:
                        raise self.fail(item, f"I12 != 0 with pin flags {key} releasing "
                                        f"{a + 1} or {b + 1} alone (a direction of the element's "
                                        "y-z plane) is not supported")
        t = 0.5 * np.arctan2(2.0 * I12, I1 - I2)
        c, s = np.cos(t), np.sin(t)
        cols["I1"][idx] = c**2 * I1 + 2 * s * c * I12 + s**2 * I2
        cols["I2"][idx] = s**2 * I1 - 2 * s * c * I12 + c**2 * I2
        lam, _ = local_axes(self.X[ends[idx, 0]] + wa[idx], self.X[ends[idx, 1]] + wb[idx],
                            v[idx])
        v[idx] = c[:, None] * lam[:, 1] + s[:, None] * lam[:, 2]

    def add_two_node(self, ends, K12) -> None:
        """Two-node stiffnesses ``K12`` (n, 12, 12) between ``ends`` (n, 2); an end -1 is ground
        (the first six rows and columns only)."""
        grounded = ends[:, 1] < 0
        if grounded.any():
            g = np.flatnonzero(grounded)
            self.b.add_elements(element_dofs(ends[g, :1]), K12[g][:, :6, :6], None)
        if (~grounded).any():
            g = np.flatnonzero(~grounded)
            self.b.add_elements(element_dofs(ends[g]), K12[g], None)

    DAMPER_PROPERTY = {"CDAMP1": ("PDAMP",), "CDAMP5": ("PDAMP5",), "CVISC": ("PVISC",)}

    def check_dampers(self, kind, items) -> None:
        """A damper left out still names GRIDs and a property that exist (a typo in one went
        unnoticed; Nastran stops)."""
        for eid, e in items:
            item = f"{kind} {eid}"
            for g in getattr(e, "nodes", []) or []:
                if g:
                    self.node(g, item)
            if kind in self.DAMPER_PROPERTY:
                self.prop(e.pid, item, self.DAMPER_PROPERTY[kind])

    def rod_bushes(self, kind, items) -> None:
        """CBUSH1D + PBUSH1D, Nastran's rod-type bushing: ``K (e . (u_A - u_B))^2`` with ``e``
        along GA-GB, or the x axis of CID (GB blank: to ground). The damper C has no part in K
        or M (a warning); a mass M and the nonlinear SHOCKA, SPRING, DAMPER, GENER are errors."""
        n = len(items)
        ends = np.zeros((n, 2), np.int64)
        K6 = np.zeros((n, 12, 12))
        damped = []
        for i, (eid, e) in enumerate(items):
            item = f"CBUSH1D {eid}"
            p = self.prop(e.pid, item, ("PBUSH1D",))
            if p.m:
                raise self.fail(f"PBUSH1D {p.pid}", f"M = {p.m}: a bushing mass is not "
                                "supported (give a CONM2 or CMASS)")
            if p.spring_type or p.damper_type or p.shock_type or p.vars:
                raise self.fail(f"PBUSH1D {p.pid}", "nonlinear SHOCKA, SPRING, DAMPER or GENER "
                                "data are not supported (a linear K only)")
            k = p.k
            if not (k is not None and np.isfinite(k) and k >= 0):
                raise self.fail(f"PBUSH1D {p.pid}", f"K must be a finite number >= 0, got {k}")
            if p.c:
                damped.append(eid)
            a = self.node(e.ga, item)
            b = self.node(e.gb, item) if e.gb else None
            d = self.X[b] - self.X[a] if b is not None else np.zeros(3)
            length = np.linalg.norm(d)
            if e.cid is not None and e.cid >= 0:
                if e.cid not in self.m.coords:
                    raise self.fail(item, f"CID = {e.cid}: no such coordinate system")
                x = self.axes(int(e.cid), self.X[a][None])[0][0]
                if length > self.coincident and np.linalg.norm(np.cross(x, d)) > 1e-6 * length:
                    # (a force along x off the GA-GB line would need a moment arm)
                    raise self.fail(item, f"CID = {e.cid}: its x axis is not along GA-GB; the "
                                    "axial spring acts along the line of its grids")
            elif length > self.coincident:
                x = d / length
            else:
                raise self.fail(item, "GA and GB coincide (or GB is blank): give a CID for the "
                                "spring's axis")
            kx = k * np.outer(x, x)
            K6[i, :3, :3] = K6[i, 6:9, 6:9] = kx
            K6[i, :3, 6:9] = K6[i, 6:9, :3] = -kx
            ends[i] = a, (b if b is not None else -1)
            self.mark([a] if b is None else [a, b], False)
        if damped:
            self.warnings.append(f"{self.src}: PBUSH1D C of CBUSH1D {_first_ids(damped)} left "
                                 "out: a damper has no part in the stiffness or mass")
        self.add_two_node(ends, K6)

    # -- masses ----------------------------------------------------------------------------------
    def masses(self) -> None:
        """CONM2 (offset, CID, Nastran's product-of-inertia signs) and CONM1 (6x6 in CID)."""
        rows, mats, scalars = [], [], []
        for eid, c in sorted(self.m.masses.items()):
            item = f"{c.type} {eid}"
            if c.type in ("CMASS1", "CMASS2"):
                scalars.append((eid, c))
                continue
            node = self.node(c.nid, item)
            if c.type == "CONM2":
                I11, I21, I22, I31, I32, I33 = (float(v or 0.0) for v in c.I)
                J = np.array([[I11, -I21, -I31], [-I21, I22, -I32], [-I31, -I32, I33]])
                X = np.asarray(c.X, float)
                if not np.all(np.isfinite(X)):  # (before a frame turns inf into nan)
                    raise self.fail(item, f"offset X = {X.tolist()} must be finite numbers")
                if c.cid == -1:
                    offset = X - self.X[node]
                else:
                    if c.cid not in self.m.coords:
                        raise self.fail(item, f"CID = {c.cid}: no such coordinate system")
                    lam = self.axes(int(c.cid), self.X[node][None])[0]
                    offset, J = lam.T @ X, lam.T @ J @ lam
                msg = oversize(f"offset X = {X.tolist()}: its length", np.linalg.norm(offset),
                               self.size) if np.all(np.isfinite(offset)) else None
                if msg:  # (1e5: a centre of mass 78 km away, exit 0)
                    raise self.fail(item, msg)
                try:
                    M = rigid_mass_matrix(float(c.mass) * self.wtmass, J * self.wtmass, offset)
                except ModelError as err:
                    raise self.fail(item, str(err)) from None
            elif c.type == "CONM1":
                if c.cid not in self.m.coords:
                    raise self.fail(item, f"CID = {c.cid}: no such coordinate system")
                lam = self.axes(int(c.cid), self.X[node][None])[0]
                R6 = np.kron(np.eye(2), lam)
                # pyNastran holds the card's lower triangle M11, M21, M22, ..., M66 only: the
                # symmetric matrix has it on both sides (the couplings arrived at half value)
                low = np.tril(np.asarray(c.mass_matrix, float))
                M6 = low + np.tril(low, -1).T
                # a negative mass on the diagonal was exit 0 ('the component has no mass')
                scale = max(float(np.abs(M6).max()), 1e-300) if np.all(np.isfinite(M6)) else 0
                if not scale or np.linalg.eigvalsh(0.5 * (M6 + M6.T)).min() < -1e-12 * scale:
                    raise self.fail(item, "the mass matrix M11..M66 must be finite and positive "
                                    "semidefinite")
                M = R6.T @ M6 @ R6 * self.wtmass
            else:
                raise self.fail(item, f"{c.type} is not supported (supported: CONM1, CONM2, "
                                "CMASS1, CMASS2)")
            rows.append(node)
            mats.append(M)
            self.mark([node], True)
        if rows:
            self.b.add_elements(element_dofs(np.array(rows)[:, None]), None, np.array(mats))
        for kind in ("CMASS1", "CMASS2"):
            if any(c.type == kind for _, c in scalars):
                self.scalar_masses(kind, [(eid, c) for eid, c in scalars if c.type == kind])

    def scalar_masses(self, kind, items) -> None:
        """CMASS1 (+ PMASS), CMASS2: ``m (u1 . e1 - u2 . e2)^2`` as the springs, in M (times
        WTMASS); a mass on a rotation component is rotary inertia."""
        values = []
        for eid, c in items:
            item = f"{c.type} {eid}"
            if c.type == "CMASS2":
                v = c.mass
            elif c.pid not in self.m.properties_mass:
                raise self.fail(item, f"PMASS {c.pid}: no such property")
            else:
                v = self.m.properties_mass[c.pid].mass
                item = f"PMASS {c.pid}"
            if not (v is not None and np.isfinite(v) and v >= 0):
                raise self.fail(item, f"the mass M must be a finite number >= 0, got {v}")
            if v == 0:  # (pyNastran reads a blank M as 0: Nastran requires it)
                self.warnings.append(f"{self.src}: {item}: the mass M is 0 or blank: no mass")
            values.append(float(v) * self.wtmass)
        dofs, Me = self.scalar_elements(kind, items, values)
        self.b.add_elements(dofs, None, Me)

    # -- direct input matrices ---------------------------------------------------------------------
    def direct_matrices(self) -> None:
        """Case control K2GG and M2GG: DMIG matrices (IFO = 6) on GRID components of the CD
        frames, added to the g-set before constraints, times PARAM CK2 / CM2 (M2GG is not
        scaled by WTMASS, as in Nastran); the structure's CK1 and CM1 must be 1."""
        from .matrices import dmig_matrix

        picked = {key: self.case_matrices(key) for key in ("K2GG", "M2GG")}
        for key in ("K2PP", "M2PP", "B2GG", "B2PP", "K42GG"):
            if self.case_matrices(key):
                raise self.fail(f"case control {key}", "direct input matrices other than K2GG "
                                "and M2GG are not supported")
        named = {n for terms in picked.values() for _, n in terms}
        unused = sorted(set(self.m.dmig) - named)
        if unused:
            self.warnings.append(f"{self.src}: DMIG {', '.join(unused)}: no K2GG or M2GG selects "
                                 f"{'it' if len(unused) == 1 else 'them'}; left out (as Nastran)")
        for key, scale in (("CK1", 1.0), ("CM1", 1.0)):
            if self._param_float(key, 1.0) != scale:
                raise self.fail(f"PARAM {key}", "a scale factor on the structure's matrix is not "
                                "supported (only 1.0)")
        for key, terms in picked.items():
            factor = self._param_float("CK2" if key == "K2GG" else "CM2", 1.0)
            for f, name in terms:
                d = self.m.dmig.get(name)
                item = f"{key} {name}"
                if d is None:
                    raise self.fail(item, f"no DMIG named {name} (DMIGs: "
                                    f"{', '.join(sorted(self.m.dmig)) or 'none'})")
                if int(d.matrix_form) != 6:
                    raise self.fail(f"DMIG {name}", f"IFO = {d.matrix_form}: {key} takes a "
                                    "symmetric matrix (IFO = 6), as Nastran")
                labels, A = dmig_matrix(d, self.src, f"DMIG {name}")
                if np.any((labels[:, 1] < 1) | (labels[:, 1] > 6)):
                    g, c = labels[np.flatnonzero((labels[:, 1] < 1) | (labels[:, 1] > 6))[0]]
                    raise self.fail(f"DMIG {name}", f"GRID {g} component {c}: components 1..6 "
                                    "of GRIDs only (scalar points are not supported)")
                nodes = self.nodes(labels[:, 0], f"DMIG {name}")
                # row (g, c) of the CD frame: Lambda6_g[c] on g's six basic slots
                L6 = np.einsum("ab,nij->naibj", np.eye(2), self.Lam[nodes]).reshape(-1, 6, 6)
                rows = L6[np.arange(len(nodes)), labels[:, 1] - 1]  # (n, 6)
                P = sp.csr_matrix((rows.ravel(), (np.repeat(np.arange(len(nodes)), 6),
                                                  (6 * nodes[:, None] + np.arange(6)).ravel())),
                                  shape=(len(nodes), 6 * len(self.ids)))
                block = (P.T @ (f * factor * A) @ P).tocoo()
                self.direct_slots.setdefault(key, set()).update(block.row.tolist())
                self.direct_names.setdefault(key, []).append(name)
                dofs = np.arange(6 * len(self.ids))
                if key == "K2GG":
                    self.b.add_matrix(dofs, K=block)
                else:
                    self.b.add_matrix(dofs, M=block)
                self.mark(nodes, bool(np.any(labels[:, 1] > 3)))

    def case_matrices(self, key: str) -> list:
        """``(factor, name)`` terms of the case control's ``K2GG`` / ``M2GG`` (``name``,
        ``factor*name``, separated by commas or blanks), the first subcase's, else the one above
        the subcases (pyNastran reads ``1.25*KAAX, 1.5*KBBX`` as one term: the raw lines are
        read here)."""
        lines = getattr(self.m, "case_control_lines", None) or []
        found, sub, text = {}, 0, None
        for raw in lines + ["$"]:
            ln = raw.split("$", 1)[0].rstrip()
            if text is not None:  # a continued K2GG line
                text += " " + ln
                if not ln.endswith(","):
                    found[sub], text = text, None
                continue
            head = ln.strip().upper()
            if head.startswith("SUBCASE"):
                parts = head.split()
                sub = int(parts[1]) if len(parts) > 1 and parts[1].isdigit() else sub
            elif re.match(rf"{key}\s*=", head):
                text = ln.split("=", 1)[1]
                if not ln.endswith(","):
                    found[sub], text = text, None
        if not found:
            return []
        first = min((s for s in found if s > 0), default=0)
        value = found.get(first, found.get(0))
        if value is None:
            return []
        terms = []
        for tok in [t for t in re.split(r"[,\s]+", value.strip()) if t]:
            m = re.fullmatch(r"(?:([-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?)\*)?"
                             r"([A-Za-z][A-Za-z0-9_]*)", tok)
            if m is None:
                raise self.fail(f"case control {key}", f"{value.strip()!r}: expected names or "
                                "factor*name terms separated by commas")
            f = float(m.group(1).upper().replace("D", "E")) if m.group(1) else 1.0
            terms.append((f, m.group(2).upper()))
        return terms

    # -- rigid elements and constraints ----------------------------------------------------------
    def frame_rows(self, node: int, comps: str, F, rhs: np.ndarray, what: str) -> None:
        """Constrain components ``comps`` (Nastran digits, in the GRID's CD frame) of ``node``:
        ``(Lambda6 u_node)[c] = F[c] u[rhs]`` (``F`` (6, m); ``rhs`` raw slots; m = 0: fixed).

        In a rotated frame a partial set of components constrains combinations of the basic
        slots: for each translation/rotation block, the ``k`` constrained rows ``E`` (k, 3) are
        solved for the ``k`` basic slots ``D`` with the best-conditioned ``E_D``:
        ``u_D = E_D^-1 (F u_rhs - E_I u_I)``.
        """
        digits = self.digits(node, comps, what)
        self.claim(node, digits, what, fixed=rhs is None or len(rhs) == 0)
        lam = self.Lam[node]
        F = np.zeros((6, 0)) if F is None else np.asarray(F, float)
        rhs = np.zeros(0, np.int64) if rhs is None else np.asarray(rhs, np.int64)
        for blk in (0, 3):
            ks = [d - blk for d in digits if blk <= d < blk + 3]
            if not ks:
                continue
            E = lam[ks]
            Fb = F[[blk + k for k in ks]]
            base = 6 * node + blk
            if not self.turned(node) or len(ks) == 3:
                coef = np.linalg.solve(E, np.eye(len(ks))) if len(ks) == 3 else np.eye(len(ks))
                dep = base + (np.arange(3) if len(ks) == 3 else np.array(ks))
                if len(rhs) == 0:
                    self.b.fix([node], dep - 6 * node)
                else:
                    self.b.constrain(dep, np.tile(rhs, (len(dep), 1)), coef @ Fb, what)
                continue
            best = max(itertools.combinations(range(3), len(ks)),
                       key=lambda D: abs(np.linalg.det(E[:, list(D)])))
            D = list(best)
            Ii = [j for j in range(3) if j not in D]
            inv = np.linalg.inv(E[:, D])
            coef = np.hstack([inv @ Fb, -inv @ E[:, Ii]]) if len(rhs) else -inv @ E[:, Ii]
            ind = np.concatenate([rhs, base + np.array(Ii)])
            self.b.constrain(base + np.array(D), np.tile(ind, (len(D), 1)), coef, what,
                             support=len(rhs) == 0)

    def turned(self, node: int) -> bool:
        """Whether ``node``'s CD frame is turned from basic (its components are then
        combinations of the basic slots)."""
        return not np.allclose(self.Lam[node], np.eye(3), atol=1e-12)

    def _warn_thin_for_mesh(self, kind, items, conn, t) -> None:
        """A warning naming the shells thinner than :data:`fe.checks.THIN_MESH` times their
        size ``h`` (the square root of the area), as for a component file's shell block
        (``fe.io``): their bending modes' strain-energy ratios are near round-off. (Only a
        warning here: Nastran runs the deck.)"""
        from .checks import THIN_MESH
        from .elements.shell import facet_sizes

        h = facet_sizes(self.X[conn])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(h > 0, t / h, np.inf)
        thin = np.flatnonzero(r < THIN_MESH)
        if len(thin):
            self.warnings.append(
                f"{self.src}: {kind} {_first_ids(items[i][0] for i in thin)}: thickness down to "
                f"{float(r[thin].min()):.2g} of the element's size (below {THIN_MESH:g}): the "
                "bending stiffness is (t/h)^2 of the membrane's, so the bending modes' "
                "strain-energy ratios are near round-off: their frequencies lose accuracy, and "
                "the lowest can pass for rigid-body modes; refine the mesh")

    def basic_digits(self, node: int, digits, comps, what: str) -> list[int]:
        """The basic slots of the CD components ``digits`` of ``node`` where its CD frame is
        the basic one with its axes permuted or reversed (each CD axis along a basic one: the
        component is that slot, up to its sign); else an error, since a single component of
        a turned frame is a combination of the basic slots."""
        P = self.Lam[node]
        perm = np.abs(P).argmax(axis=1)
        if not np.allclose(np.abs(P), np.eye(3)[perm], atol=1e-12):
            raise self.fail(what, f"components {comps} of a GRID whose CD frame is turned: "
                            "only all three translations (123) or rotations (456) of such a "
                            "GRID, or single ones of a frame whose axes lie along the basic "
                            "ones, can be in a set here")
        return sorted(3 * (d // 3) + int(perm[d % 3]) for d in digits)

    def digits(self, node: int, comps, what: str) -> list[int]:
        """The 0-based components of Nastran's digits ``comps`` (an error where none is given)."""
        digits = sorted({int(c) - 1 for c in str(comps) if c in "123456"})
        if not digits or not set(str(comps)) <= set("0123456"):
            # SPC1 C = 0, an SPC or RBE2 with C blank ('None') constrained nothing, silently
            shown = "blank" if str(comps) in ("None", "") else repr(str(comps))
            raise self.fail(what, f"components {shown} of GRID {int(self.ids[node])}: give "
                            "digits 1..6")
        return digits

    def claim(self, node: int, digits, what: str, fixed: bool) -> None:
        """Record the GRID components a rigid element, an MPC or an SPC takes (Nastran's rule:
        a component is dependent in one rigid element or MPC only, and never also fixed).

        The builder checks this on the DOFs that carry stiffness or mass; a GRID no element
        touches (a spider leg's free end) is left out there, so two RBE2s sharing it, or an
        SPC on it, were silently dropped.
        """
        for d in digits:
            key = (int(node), int(d))
            prev = self.taken.get(key)
            if prev is not None and not (fixed and prev[1]):  # two SPCs on one DOF: harmless
                if prev[0] == what:
                    continue  # the same card twice (a GRID repeated in one RBE2)
                raise self.fail(what, f"component {d + 1} of GRID {int(self.ids[node])} is "
                                f"{'fixed' if fixed else 'dependent'} here and "
                                f"{'fixed' if prev[1] else 'dependent'} in {prev[0]}: a "
                                "component is dependent in one rigid element or MPC only, and "
                                "never also fixed")
            self.taken.setdefault(key, (what, fixed))

    def rigid_elements(self) -> None:
        for eid, r in sorted(self.m.rigid_elements.items()):
            item = f"{r.type} {eid}"
            if r.type == "RBE2":
                master = self.node(r.gn, item)
                slaves = self.nodes(r.Gmi, item)
                if np.isin(master, slaves):  # (MSC refuses it: GN would depend on itself)
                    raise self.fail(item, f"its independent GRID GN = {int(r.gn)} is also "
                                    "among its dependent GRIDs GMi")
                cm = str(r.cm)
                identity = np.allclose(self.Lam[slaves], np.eye(3), atol=1e-12)
                if sorted(set(cm)) == list("123456") or (identity and not cm):
                    for s in slaves:
                        self.claim(s, range(6), item, fixed=False)
                    self.b.tie(master, slaves, what=item)
                else:
                    R = rigid_motion(self.X[slaves] - self.X[master]).reshape(len(slaves), 6, 6)
                    for s, Rs in zip(slaves, R, strict=True):
                        L6 = np.kron(np.eye(2), self.Lam[s])
                        self.frame_rows(s, cm, L6 @ Rs, 6 * master + np.arange(6), item)
                self.mark([master], True)
            elif r.type == "RBE3":
                self.rbe3(eid, r, item)
            elif r.type in ("RBAR", "RBAR1"):
                self.rbar(r, item)
            elif r.type == "RBE1":
                self.rbe1(r, item)
            elif r.type == "RROD":
                self.rrod(r, item)
            else:
                raise self.fail(item, f"{r.type} is not supported (supported: RBE1, RBE2, "
                                "RBE3, RBAR, RBAR1, RROD)")

    def rrod(self, r, item) -> None:
        """Nastran's RROD: rigid in extension only, ``e . (u_B - u_A) = 0`` (``e`` along A -> B),
        solved for the one translation ``CMA`` of GA or ``CMB`` of GB (CD frame)."""
        ends = [self.node(g, item) for g in r.nodes]
        if ends[0] == ends[1]:
            raise self.fail(item, "GA and GB are the same GRID")
        d = self.X[ends[1]] - self.X[ends[0]]
        if not np.linalg.norm(d) > 0:
            raise self.fail(item, "GA and GB are at one point: the rod has no direction")
        e = d / np.linalg.norm(d)
        cm = [str(r.cma or "").strip(), str(r.cmb or "").strip()]
        given = [j for j in (0, 1) if cm[j]]
        if len(given) != 1 or cm[given[0]] not in ("1", "2", "3"):
            raise self.fail(item, f"CMA = {cm[0] or 'blank'}, CMB = {cm[1] or 'blank'}: give one "
                            "translation component (1, 2 or 3) at one end")
        j = given[0]
        n, c = ends[j], int(cm[j]) - 1
        lam = self.Lam[n]
        if abs(lam[c] @ e) < 1e-3:
            raise self.fail(item, f"component {c + 1} of GRID {int(self.ids[n])} is normal to "
                            "the rod: it cannot be the dependent one (choose the component "
                            "most nearly along the rod)")
        self.claim(n, [c], item, fixed=False)
        # one row over both ends' translations, solved for a slot of the dependent end (the
        # same constraint whichever of its slots carries it)
        cols = np.r_[6 * ends[0] + np.arange(3), 6 * ends[1] + np.arange(3)]
        self._solve_rows(np.r_[-e, e][None], [(1, 3 * j, _aligned_slots(lam, [c]))], cols, item)
        self.mark(ends, False)

    def rbar(self, r, item) -> None:
        """Nastran's RBAR (RBAR1: ``CNA = 123456``, ``CMB = CB``): GA and GB move as one rigid
        body, fixed by the six independent components ``CNA`` of GA and ``CNB`` of GB; the
        dependent ones ``CMA``, ``CMB`` (both blank: every other component) follow it.

        With ``q`` the rigid motion of GA (basic), the components (CD frames) are ``S_n q``,
        ``S_A = Lambda6_A``, ``S_B = Lambda6_B R(x_B - x_A)``; the independent rows ``S_I q =
        L u_I`` give ``q = S_I^-1 L u_I`` and each dependent row ``(S_n q)_c``.
        """
        ends = [self.node(r.ga, item), self.node(r.gb, item)]
        if ends[0] == ends[1]:
            raise self.fail(item, "GA and GB are the same GRID")
        if r.type == "RBAR1":
            cn, cm = ["123456", ""], ["", str(r.cb or "")]
        else:
            cn = [str(r.cna or ""), str(r.cnb or "")]
            cm = [str(r.cma or ""), str(r.cmb or "")]
        for field, v in zip(("CNA", "CNB", "CMA", "CMB"), cn + cm, strict=True):
            if not set(v) <= set("123456") or len(set(v)) != len(v):
                raise self.fail(item, f"{field} = {v!r}: give distinct digits 1..6")
        if len(cn[0]) + len(cn[1]) != 6:
            raise self.fail(item, f"CNA = {cn[0] or 'blank'} and CNB = {cn[1] or 'blank'} must "
                            "name six independent components together")
        if not cm[0] and not cm[1]:  # Nastran: every component not independent is dependent
            cm = ["".join(c for c in "123456" if c not in cn[j]) for j in (0, 1)]
        for j, end in enumerate(("A", "B")):
            if set(cn[j]) & set(cm[j]):
                raise self.fail(item, f"component {sorted(set(cn[j]) & set(cm[j]))[0]} of G{end}"
                                " is both independent and dependent")
        self._rigid_body(ends, cn, cm, item, f"CNA = {cn[0] or 'blank'}, CNB = "
                         f"{cn[1] or 'blank'}", "the bar's")

    def rbe1(self, r, item) -> None:
        """Nastran's RBE1: the GRIDs move as one rigid body, fixed by the six independent
        components ``CNi`` of the GRIDs ``GNi``; the dependent ones ``CMi`` of ``GMi`` follow
        it (:meth:`_rigid_body`; RBAR is the two-GRID case)."""
        gn = [self.node(g, item) for g in r.Gni]
        gm = [self.node(g, item) for g in r.Gmi]
        cn = [str(c or "") for c in r.Cni]
        cmi = [str(c or "") for c in r.Cmi]
        for field, vals in (("CN", cn), ("CM", cmi)):
            for v in vals:
                if not v or not set(v) <= set("123456") or len(set(v)) != len(v):
                    raise self.fail(item, f"{field} = {v!r}: give distinct digits 1..6")
        nodes = list(dict.fromkeys(gn + gm))
        if len(nodes) < 2:
            raise self.fail(item, "it joins one GRID only")
        def join(grids, comps):  # each node's components, over every field that names it
            return ["".join(sorted({c for g, v in zip(grids, comps, strict=True) if g == m
                                    for c in v})) for m in nodes]

        cn_all, cm_all = join(gn, cn), join(gm, cmi)
        if sum(len(v) for v in cn_all) != 6:
            raise self.fail(item, f"the independent components {' + '.join(cn)} must be six "
                            "together")
        if not any(cm_all):
            raise self.fail(item, "it has no dependent components (GMi, CMi)")
        for n, a, b in zip(nodes, cn_all, cm_all, strict=True):
            if set(a) & set(b):
                raise self.fail(item, f"component {sorted(set(a) & set(b))[0]} of GRID "
                                f"{int(self.ids[n])} is both independent and dependent")
        self._rigid_body(nodes, cn_all, cm_all, item, ", ".join(
            f"{c} of GRID {g}" for g, c in zip(r.Gni, cn, strict=True)), "the element's")

    def _rigid_body(self, nodes, cn, cm, item, independent: str, whose: str) -> None:
        """``nodes`` moving as one rigid body fixed by their independent components ``cn`` (six
        in all), their dependent ones ``cm`` following it.

        With ``q`` the rigid motion of the first node (basic), the components (CD frames) are
        ``S_n q``, ``S_n = Lambda6_n R(x_n - x_0)``; the independent rows ``S_I q = L u_I`` give
        ``q = S_I^-1 L u_I`` and each dependent row ``(S_n q)_c``."""
        L6 = [np.kron(np.eye(2), self.Lam[n]) for n in nodes]
        S = [L6[j] @ rigid_motion((self.X[n] - self.X[nodes[0]])[None])
             for j, n in enumerate(nodes)]
        rows = [(j, int(c) - 1) for j in range(len(nodes)) for c in cn[j]]
        S_I = np.array([S[j][c] for j, c in rows])
        if np.linalg.cond(S_I) > 1e10:
            raise self.fail(item, f"the independent components {independent} do not "
                            f"determine {whose} rigid motion")
        width = 6 * len(nodes)
        L = np.zeros((6, width))
        for i, (j, c) in enumerate(rows):
            L[i, 6 * j:6 * j + 6] = L6[j][c]
        H = np.linalg.solve(S_I, L)
        cols = np.concatenate([6 * n + np.arange(6) for n in nodes])
        # rows  L6_n[c] u_n - (S_n H)[c] u_nodes = 0 for every dependent component: a node's
        # own slots may sit on both sides (independent and dependent components of one triple in
        # a turned CD frame), and the nodes' rows may refer to each other, so all the rows are
        # solved together, each triple's for its best-conditioned slots
        rows, groups = [], []
        for j, n in enumerate(nodes):
            if not cm[j]:
                continue
            self.claim(n, [int(c) - 1 for c in cm[j]], item, fixed=False)
            own = np.zeros((6, width))
            own[:, 6 * j:6 * j + 6] = L6[j]
            R = own - S[j] @ H
            for blk in (0, 3):
                ks = [int(c) - 1 for c in cm[j] if blk <= int(c) - 1 < blk + 3]
                if ks:
                    slots = _aligned_slots(self.Lam[n], [k - blk for k in ks])
                    groups.append((len(ks), 6 * j + blk, slots))
                    rows.extend(R[ks])
        if rows:
            self._solve_rows(np.array(rows), groups, cols, item)
        self.mark(nodes, True)

    def _solve_rows(self, R, groups, cols, item) -> None:
        """Constraints ``R u[cols] = 0`` solved together: each group ``(k, first slot,
        aligned)`` (its rows in order) gives ``k`` of the three slots ``cols[slot:slot + 3]`` (a
        node's translations or rotations) to the dependent set: the slots ``aligned`` with the
        dependent components the card names (offsets from ``first``), unless their ``R_D`` is
        far worse conditioned than the best choice's, which is then taken;
        ``u_D = -R_D^-1 R_rest u_rest``."""
        D = self._dependent_slots(R, groups)
        RD = R[:, D]
        if np.linalg.cond(RD) > 1e12:
            raise self.fail(item, "the dependent components cannot be solved for (they are "
                            "fixed by the independent ones)")
        rest = [c for c in range(R.shape[1]) if c not in D and np.any(R[:, c] != 0.0)]
        coef = -np.linalg.solve(RD, R[:, rest])
        self.b.constrain(cols[D], np.tile(cols[rest], (len(D), 1)), coef, item)

    @staticmethod
    def _dependent_slots(R, groups) -> list:
        """The columns of ``R`` solved for (:meth:`_solve_rows`): the named slots unless their
        block is far (1e-3) worse conditioned than the best choice's. Up to 81 choices (four
        triples) every combination is judged on the whole ``R``; beyond (an RBE1 of many
        dependent GRIDs: 3^n choices took hours at 20), group by group, each with the rows and
        slots chosen before it (a GRID's rows reach another's slots where it has independent
        and dependent components in one turned triple: judged alone, the groups chose a
        singular whole)."""
        def choose(rows, D, groups):
            choices = [itertools.combinations(range(first, first + 3), k)
                       for k, first, _ in groups]
            det = lambda c: abs(np.linalg.det(rows[:, D + list(c)]))  # noqa: E731
            best = max((sum(c, ()) for c in itertools.product(*choices)), key=det)
            # the named components where the frame lets them be slots (an SPC or another rigid
            # element on the node's other components then stays free of this one)
            named = () if any(a is None for _, _, a in groups) else \
                sum((tuple(first + a for a in al) for _, first, al in groups), ())
            return D + list(named if named and det(named) >= 1e-3 * det(best) else best)

        if np.prod([math.comb(3, k) for k, _, _ in groups]) <= 81:
            return choose(R, [], groups)
        D, end = [], 0
        for g in groups:
            end += g[0]
            D = choose(R[:end], D, [g])
        return D

    def rbe3(self, eid, r, item) -> None:
        """Nastran's RBE3: the reference GRID follows the weighted least-squares rigid motion of
        the independent GRIDs.

        With ``S_j`` the rows (components ``C_j``, CD frame of GRID j) of the rigid motion
        ``u_j = S_j u_ref``, weights ``W`` (rotational components weighted by ``Lc^2``, ``Lc``
        the mean distance of the independent GRIDs from the reference), the observed components
        ``q = L u``: ``u_ref = (S^T W S)^-1 S^T W q``. Its REFC components are the dependent DOFs.
        """
        if r.Gmi:
            raise self.fail(item, "UM (user-chosen dependent DOFs) is not supported")
        ref = self.node(r.refgrid, item)
        groups = []
        for wt, comps, gids in zip(r.weights, r.comps, r.Gijs, strict=True):
            # a NaN weight was 'SVD did not converge', naming nothing; a negative one is taken
            # as it is, as MSC does (MYSTRAN_Validation's rbe3_random_123456: 18 of 36 weights
            # negative, MSC 2025.2's displacements to 7.8e-8): the fit is singular only where
            # S^T W S is (checked below)
            if not (wt is not None and np.isfinite(wt)):
                raise self.fail(item, f"weight WT = {wt} must be a finite number")
            if not str(comps).strip("123456") == "" or not str(comps):
                raise self.fail(item, f"components C = {comps!r} of weight {wt}: give digits "
                                "1..6")
            if r.refgrid in gids and set(str(comps)) & set(str(r.refc)):
                # u_ref = mean(..., u_ref, ...): a constraint on the others, not a mean (a
                # plate's first mode 7.9 -> 23 Hz); a DOF is dependent or independent in one
                # rigid element, never both
                raise self.fail(item, f"the reference GRID {r.refgrid} is also an independent "
                                f"GRID (weight {wt}, components {comps}) in the components "
                                f"REFC = {r.refc} it makes dependent")
            for g in gids:
                groups.append((float(wt), str(comps), self.node(g, item)))
        nodes = np.array([g[2] for g in groups])
        d = self.X[nodes] - self.X[ref]
        Lc = float(np.mean(np.linalg.norm(d, axis=1))) if len(d) else 0.0
        S_rows, L_rows, W = [], [], []
        cols = np.concatenate([6 * n + np.arange(6) for n in nodes])
        for j, (wt, comps, n) in enumerate(groups):
            L6 = np.kron(np.eye(2), self.Lam[n])
            Rj = L6 @ rigid_motion(d[j][None])
            for c in sorted({int(c) for c in comps}):
                S_rows.append(Rj[c - 1])
                row = np.zeros(len(cols))
                row[6 * j:6 * j + 6] = L6[c - 1]
                L_rows.append(row)
                W.append(wt * (Lc**2 if c > 3 else 1.0))
        S, L, W = np.array(S_rows), np.array(L_rows), np.array(W)
        A = S.T @ (W[:, None] * S)
        if np.linalg.matrix_rank(A, tol=1e-10 * max(np.abs(A).max(), 1e-300)) < 6:
            raise self.fail(item, "the independent GRIDs and components do not determine the "
                            "reference GRID's six motions (e.g. collinear points with "
                            "translations only)")
        H = np.linalg.solve(A, S.T @ (W[:, None] * L))  # (6, slots)
        L6r = np.kron(np.eye(2), self.Lam[ref])
        self.frame_rows(ref, str(r.refc), L6r @ H, cols, item)
        self.mark([ref], True)

    def _set(self, sid, cards: dict, adds: dict, what: str, seen=()) -> list:
        if sid in seen:
            raise self.fail(f"{what}ADD {sid}", "refers to itself")
        out = list(cards.get(sid, []))
        for add in adds.get(sid, []):
            for s in add.sets:
                if s not in cards and s not in adds:
                    raise self.fail(f"{what}ADD {sid}", f"{what} set {s} does not exist")
                out += self._set(s, cards, adds, what, (*seen, sid))
        return out

    def case_set(self, key: str):
        """The set the case control selects (the first subcase's, else the global one), or the
        component file's ``spc = ID`` / ``mpc = ID``."""
        if key.lower() in self.spec:
            return self._set_id(self.spec[key.lower()], f"nastran {key.lower()}"), \
                "component file"
        cc = self.m.case_control_deck
        if cc is None:
            return None, None
        found = {}
        for sid, sub in sorted(cc.subcases.items()):
            if sub.has_parameter(key)[0]:
                found[sid] = self._set_id(sub.get_parameter(key)[0], f"case control {key}")
        if not found:
            return None, None
        # the first subcase's own, else the one above the subcases (which every subcase
        # without its own inherits); a later subcase's is not the first's (a SUBCASE 2's
        # SPC clamped a model whose first subcase has none, silently)
        subs = sorted(s for s in cc.subcases if s > 0)
        first = subs[0] if subs else 0
        chosen = found.get(first, found.get(0))
        values = {found.get(s, found.get(0)) for s in subs} if subs else {chosen}
        if len(values) > 1:
            shown = ", ".join("none" if v is None else str(v) for v in
                              sorted(values, key=lambda v: -1 if v is None else v))
            self.warnings.append(f"{self.src}: the subcases select different {key} sets "
                                 f"({shown}); the first subcase's, "
                                 f"{'none' if chosen is None else chosen}, is used")
        return chosen, "case control" if chosen is not None else None

    def eigen_request(self) -> None:
        """The EIGRL (or EIGR) the case control's ``METHOD`` selects, into
        ``report["eigen_request"]``: ``card``, ``id`` and, in EIGRL's terms, the range ``v1``,
        ``v2`` [Hz] and count ``nd`` (``None`` where blank), which ``epa modes DECK`` follows
        without a ``--count`` (:func:`eigen_selection`; an EIGR's fields are turned into them
        by :func:`_eigr_as_eigrl`, MSC's EIGR table). An EIGRL takes precedence over an EIGR of
        its SID, as in MSC. A METHOD whose set the deck lacks is a warning: the count is then
        20, the default."""
        sid, _ = self.case_set("METHOD")
        if sid is None:
            return
        card = getattr(self.m, "epa_eigrl", {}).get(sid) or self.m.methods.get(sid)
        if card is None or card.type not in ("EIGRL", "EIGR"):
            what = f"no EIGRL or EIGR {sid}" if card is None else \
                f"the {card.type} {sid}, not an EIGRL or EIGR"
            self.warnings.append(f"{self.src}: the case control's METHOD = {sid} selects {what}:"
                                 " the modes listed are the default 20 (or --count's)")
            return
        if card.type == "EIGRL":
            v1, v2, nd = card.v1, card.v2, card.nd
            names = ("V1", "V2", "ND")
        else:
            v1, v2, nd = _eigr_as_eigrl(card, self.suport_dofs())
            names = ("F1", "F2", "ND")
        bad = [v for v in (v1, v2) if v is not None and not np.isfinite(float(v))]
        if bad or (nd is not None and not int(nd) >= 1) or (
                v1 is not None and v2 is not None and not float(v2) > float(v1)):
            fields = ", ".join(f"{f} = {v}" for f, v in zip(names, (v1, v2, nd), strict=True)
                               if v is not None)
            raise self.fail(f"{card.type} {sid}", f"{fields}: the range must be finite with "
                            f"{names[0]} < {names[1]} and ND an integer >= 1 (or blank)")
        self.report["eigen_request"] = {
            "card": card.type, "id": int(sid),
            "v1": None if v1 is None else float(v1), "v2": None if v2 is None else float(v2),
            "nd": None if nd is None else int(nd)}
        if card.type == "EIGR":
            self.report["eigen_request"]["method"] = str(card.method)

    def suport_dofs(self) -> int:
        """The DOFs the bulk data's SUPORT cards list (an EIGR of blank fields asks for one
        mode more)."""
        return sum(len(str(c)) for card in getattr(self.m, "suport", []) or []
                   for c in getattr(card, "Cs", []) or [])

    def _set_id(self, v, item: str) -> int:
        """A set ID (an integer >= 1; ``1.5``, ``true`` or ``1e999`` are no set, where ``int``
        took 1.5 for 1 and raised an unnamed ValueError on the others)."""
        if isinstance(v, str) and v.strip().isdigit():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise self.fail(item, f"a set ID must be an integer >= 1, got {v!r}")
        return int(v)

    def constraints(self) -> None:
        """SPC/SPC1/SPCADD of the selected set, GRID PS, MPC/MPCADD of the selected set."""
        m = self.m
        # GRID -> (components, cards): Nastran's s-set is the union of a GRID's PS and every
        # SPC of the set, so one GRID's are applied at once (in a turned CD frame two cards'
        # equations each solved for the basic slots they claimed, and collided: MSC's
        # sbuckl2a, a spherical GRDSET CD with PS and SPC1s, was refused)
        held: dict[int, tuple[set, list]] = {}

        def hold(nid, comps, what):
            node = self.node(nid, what)
            digits = self.digits(node, comps, what)
            self.claim(node, digits, what, fixed=True)
            entry = held.setdefault(node, (set(), []))
            entry[0].update(digits)
            if what not in entry[1]:
                entry[1].append(what)

        for nid, node in m.nodes.items():
            if node.ps:
                hold(nid, str(node.ps), f"GRID {nid} PS")
        sid, origin = self.case_set("SPC")
        self.report["spc_set"] = sid
        if sid is None and m.spcs:
            self.warnings.append(f"{self.src}: SPC sets {sorted(m.spcs)} are defined but no "
                                 "case control (or spc = ID in a component file) selects one: "
                                 "none is applied")
        if sid is not None and sid not in m.spcs and sid not in m.spcadds:
            if origin == "component file":  # (asked for by name: a mistake to stop at)
                raise self.set_missing("spc", sid, origin, f"no SPC, SPC1 or SPCADD {sid}")
            # MSC runs such a deck (UWM 2053, undefined single-point constraint set: none
            # applied; the f06 of a Patran export whose modes are those of the free structure)
            self.warnings.append(f"{self.src}: SPC = {sid} ({origin}): the deck has no SPC, "
                                 "SPC1 or SPCADD of that ID: no SPC is applied (as Nastran, "
                                 "which warns of an undefined single-point constraint set; "
                                 "the GRIDs' PS still hold)")
            sid = self.report["spc_set"] = None
        if sid is not None:
            for card in self._set(sid, m.spcs, m.spcadds, "SPC"):
                item = f"{card.type} {sid}"
                if card.type == "SPC1":
                    pairs = [(g, card.components) for g in self._thru_grids(card, item)]
                elif card.type == "SPC":
                    pairs = list(zip(card.nodes, card.components, strict=True))
                    bad = [v for v in card.enforced if not math.isfinite(v or 0.0)]
                    if bad:  # (a nan passed the nonzero test below without a word)
                        raise self.fail(item, f"enforced value D = {bad[0]} must be a finite "
                                        "number")
                    if any(abs(v or 0.0) > 0 for v in card.enforced):
                        self.warnings.append(f"{self.src}: {item}: enforced displacements "
                                             "have no part in the modes; the DOFs are fixed")
                else:
                    raise self.fail(item, f"{card.type} is not supported")
                for g, comps in pairs:
                    hold(g, str(comps), item)
        for node, (digits, cards) in held.items():
            self.frame_rows(node, "".join(str(d + 1) for d in sorted(digits)), None, None,
                            " and ".join(cards))
        mid, origin = self.case_set("MPC")
        self.report["mpc_set"] = mid
        if mid is None and m.mpcs:
            self.warnings.append(f"{self.src}: MPC sets {sorted(m.mpcs)} are defined but not "
                                 "selected: none is applied")
        if mid is not None and mid not in m.mpcs and mid not in m.mpcadds:
            if origin == "component file":  # (asked for by name: a mistake to stop at)
                raise self.set_missing("mpc", mid, origin, f"no MPC or MPCADD {mid}")
            # MSC runs such a deck (UWM 2047, undefined multipoint constraint set: none applied;
            # its modele_petite_zone f06, a Patran export)
            self.warnings.append(f"{self.src}: MPC = {mid} ({origin}): the deck has no MPC or "
                                 "MPCADD of that ID: no MPC is applied (as Nastran, which warns "
                                 "of an undefined multipoint constraint set)")
            mid = self.report["mpc_set"] = None
        if mid is not None:
            for card in self._set(mid, m.mpcs, m.mpcadds, "MPC"):
                self.mpc(card, f"MPC {mid}")

    def _thru_grids(self, card, item: str) -> list:
        """An SPC1's GRIDs, less those of its THRU ranges that do not exist, with a warning
        (MSC's SPC1: in the THRU form the points of the range need not all exist; those that
        do not are ignored, with a warning; gaps in the numbering are common). A GRID listed
        on its own must exist (an error, below)."""
        nodes = frozenset(card.nodes)
        # this card's own THRU ranges (another card's had excused a GRID listed on its own)
        ranges = [r for expanded, rs in getattr(self.m, "epa_thru", []) if expanded == nodes
                  for r in rs]
        gone = {g for g in card.nodes if g not in self.m.nodes
                and any(lo <= g <= hi for lo, hi in ranges)}
        if gone:
            self.warnings.append(f"{self.src}: {item}: GRIDs {_first_ids(sorted(gone))} of its "
                                 "THRU range do not exist: left out (as Nastran's SPC1)")
        return [g for g in card.nodes if g not in gone]

    def mpc(self, card, item) -> None:
        """``sum_j A_j u_j = 0`` (components in the CD frames); the first term is dependent."""
        terms = []
        for g, c, a in zip(card.nodes, card.components, card.coefficients, strict=True):
            n = self.node(g, item)
            c = int(c or 0)
            if not 1 <= c <= 6:
                raise self.fail(item, f"component {c} of GRID {g} must be 1..6")
            if not math.isfinite(float(a)):  # (inf read as a tiny ratio, nan unnamed)
                raise self.fail(item, f"coefficient {a} of component {c} of GRID {g} must be a "
                                "finite number")
            terms.append((n, c, float(a)))
        n0, c0, a0 = terms[0]
        if a0 == 0:
            raise self.fail(item, "the first (dependent) coefficient is 0")
        self._check_mpc_ratio(item, terms)
        F = np.zeros((6, 0))
        rhs = []
        for n, c, a in terms[1:]:
            blk = 0 if c <= 3 else 3
            e = self.Lam[n][(c - 1) % 3]
            col = np.zeros((6, 3))
            col[c0 - 1] = -a / a0 * e
            F = np.hstack([F, col])
            rhs.extend(6 * n + blk + np.arange(3))
            self.mark([n], c > 3)
        self.frame_rows(n0, str(c0), F, np.array(rhs, np.int64), item)

    MPC_RATIO = 1e4
    """The largest ``|A_j / A_1|`` of an MPC (times the model's size where a translation
    follows a rotation, over it the other way round: those ratios carry a length): the
    stiffness through the dependent DOF grows by its square, 1e8, where AUTOSPC's ratio (1e-8
    within a GRID's translations or rotations, as Nastran's) starts to take the GRID's other
    DOFs for ones without stiffness."""

    def _check_mpc_ratio(self, item: str, terms) -> None:
        """An MPC whose dependent coefficient is tiny beside another (``u_1 = -sum A_j u_j /
        A_1``: the dependent DOF moves ``|A_j / A_1|`` times as much) is an error: ``K``'s
        terms through it grow by that ratio squared, and at 1e8 a clamped beam's modes were
        lost to round-off, six listed as rigid-body modes (fuzz round 12)."""
        n0, c0, a0 = terms[0]
        size = self.size if self.size > 0 else 1.0
        for n, c, a in terms[1:]:
            # a / a0 is a length where a translation follows a rotation, an inverse length the
            # other way round: the limit scales with the model's size accordingly
            scale = size if c0 <= 3 < c else 1.0 / size if c <= 3 < c0 else 1.0
            limit = self.MPC_RATIO * scale
            if abs(a / a0) > limit:
                raise self.fail(item, f"the dependent (first) coefficient {a0:g} of component "
                                f"{c0} of GRID {int(self.ids[n0])} is {abs(a0 / a):.2g} of "
                                f"{a:g} on component {c} of GRID {int(self.ids[n])}: the "
                                f"dependent DOF would move {abs(a / a0):.2g} times as much, "
                                "and the stiffness through it leaves the modes to round-off; "
                                "make the term of the largest coefficient the first")

    def check_coords(self, m) -> None:
        """A CORD2's RID chain that comes back to it, and a CORD1/CORD2 whose three points do not
        span a plane (coincident or on one line), as errors naming the card (pyNastran's were
        'RecursionError' and 'v=[0. 0. 0.] norm(v)=0.0'). Points are checked where their frame
        is rectangular (any rigid frame keeps collinearity); the rest is left to the resolution."""
        for cid, coord in m.coords.items():
            chain, rid = [cid], getattr(coord, "rid", 0)
            while rid not in (0, None) and rid in m.coords:
                if rid in chain:
                    raise self.fail(f"{coord.type} {cid}", "its RID chain "
                                    f"{' -> '.join(str(c) for c in [*chain, rid])} is a cycle")
                chain.append(rid)
                rid = getattr(m.coords[rid], "rid", 0)
            if cid == 0:
                continue
            if coord.type.startswith("CORD1"):
                self.cord1_cycle(m, cid)
            if coord.type.startswith("CORD2"):
                frame = m.coords.get(coord.rid or 0)
                rect = coord.rid in (0, None) or (frame is not None and frame.type[-1] == "R")
                pts = [np.asarray(getattr(coord, k), float) for k in ("e1", "e2", "e3")] \
                    if rect else None
                names = "A, B and C"
            else:
                nodes = [m.nodes[g] for g in (coord.g1, coord.g2, coord.g3)]
                pts = [np.asarray(n.xyz, float) for n in nodes] \
                    if all(n.cp in (0, None) for n in nodes) else None
                names = f"GRIDs {coord.g1}, {coord.g2} and {coord.g3}"
            if pts is None:
                continue
            a, b, c = pts
            scale = max(float(np.abs(np.array(pts)).max()), 1e-300)
            if np.linalg.norm(b - a) <= 1e-12 * scale or \
                    np.linalg.norm(np.cross(b - a, c - a)) <= 1e-12 * scale * np.linalg.norm(b - a):
                raise self.fail(f"{coord.type} {cid}", f"its points {names} "
                                f"({', '.join(str(p.tolist()) for p in pts)}) do not span a "
                                "plane: A to B gives the z axis and C the xz plane")

    def cord1_cycle(self, m, cid: int) -> None:
        """A CORD1R/C/S defined by GRIDs placed (CP) in itself, directly or through the systems
        those depend on: an error naming the card (pyNastran's was 'RecursionError')."""
        def deps(c):  # (the systems a system's definition needs, with the GRID that needs it)
            coord = m.coords.get(c)
            if coord is None or c == 0:
                return []
            if coord.type.startswith("CORD1"):
                return [(m.nodes[g].cp, g) for g in (coord.g1, coord.g2, coord.g3)
                        if g in m.nodes and m.nodes[g].cp not in (0, None)]
            return [(coord.rid, None)] if coord.rid not in (0, None) else []

        coord = m.coords[cid]
        stack, seen = [(d, g, [d]) for d, g in deps(cid)], set()
        while stack:
            c, g, path = stack.pop()
            if c == cid:
                first = deps(cid)
                via = next((gg for d, gg in first if d == path[0]), None)
                how = (f"GRID {via} that defines it has CP = {path[0]}" if via is not None
                       else f"it depends on system {path[0]}")
                chain = "" if len(path) == 1 else \
                    f" (through {' -> '.join(str(p) for p in path)})"
                raise self.fail(f"{coord.type} {cid}", f"{how}{chain}: the system depends on "
                                "itself")
            if c in seen:
                continue
            seen.add(c)
            stack.extend((d, gg, [*path, d]) for d, gg in deps(c))

    def find_grdpnt(self) -> None:
        if self.grdpnt_id is not None and self.grdpnt_id > 0:
            n = self.node(self.grdpnt_id, "PARAM GRDPNT")
            self.grdpnt = {"grid": self.grdpnt_id, "point": self.X[n].tolist()}
        elif self.grdpnt_id == 0:
            self.grdpnt = {"grid": 0, "point": [0.0, 0.0, 0.0]}

    def check_mass(self, comp: Component) -> None:
        """A model without any mass is an error naming the MAT1s without RHO (it ended in the
        eigensolve's 'the mass M's largest entry is 0', naming no card)."""
        if comp.M.nnz and np.abs(comp.M.data).max() > 0:
            return
        masses = sorted(i for i, c in self.m.masses.items() if getattr(c, "mass", 1.0))
        if masses:  # (the message said no CONM2 gave any mass beside one AUTOSPC had removed)
            raise self.fail(f"{self.m.masses[masses[0]].type} {_first_ids(masses)}",
                            "the model has no mass left: every DOF these masses act on has no "
                            "stiffness and is removed (AUTOSPC, as Nastran), so no modes; "
                            "connect their GRIDs by an element, an RBE or a selected MPC")
        if not self.no_rho:  # (no material at all: springs only, 'give RHO' for no card)
            raise self.fail("bulk data", "the model has no mass: no CONM1, CONM2, CMASS, DMIG "
                            "mass or element with a density gives any, so no modes; give the "
                            "model its masses")
        kinds = "/".join(sorted({self.m.materials[i].type for i in self.no_rho}))
        mats = f"{kinds} {_first_ids(self.no_rho)}"
        raise self.fail(mats, f"RHO is blank or 0 ({'its' if len(self.no_rho) == 1 else 'their'}"
                        " elements have no mass) and no CONM1, CONM2, CMASS or NSM gives any: the "
                        "model has no mass, so no modes; give RHO")

    DIRECT_CHECK_LIMIT = 3000
    """The most DOFs a direct input matrix may touch for its definiteness check (a dense
    eigenvalue problem of that size, 1-2 s); beyond it the check is left out."""

    def check_direct_definite(self, comp: Component) -> None:
        """``K`` and ``M`` restricted to the DOFs a K2GG / M2GG matrix touches have no negative
        eigenvalue (beyond round-off): a necessary condition for ``K``, ``M`` semi-definite.
        A DMIG term between two GRIDs can make ``M`` indefinite where every diagonal entry is
        positive (fuzz round 12: a 10 kg coupling between two 1 kg terms; the eigensolve's
        M-norm then is none, and it reported a spurious 1.06 Hz mode, exit 0)."""
        if not self.direct_slots:
            return
        T = sp.csr_matrix(comp.T)
        for key, what, A, A_ in (("K2GG", "stiffness", comp.K, "K"),
                                 ("M2GG", "mass", comp.M, "M")):
            slots = np.array(sorted(self.direct_slots.get(key, ())), np.int64)
            if not len(slots):
                continue
            cols = np.unique(T[slots].indices)
            if not 0 < len(cols) <= self.DIRECT_CHECK_LIMIT:
                continue
            B = A[cols][:, cols].toarray()
            B = 0.5 * (B + B.T)
            lam, V = np.linalg.eigh(B)
            scale = max(float(np.abs(lam).max()), 1e-300)
            if lam[0] < -1e-9 * scale:
                i = int(cols[np.argmax(np.abs(V[:, 0]))])
                node, dof = np.argwhere(comp.dofs == i)[0]
                names = ", ".join(self.direct_names[key])
                raise self.fail(f"{key} {names}", f"the {what} matrix with it is indefinite: "
                                f"{lam[0]:.6g} on the DOFs it touches (largest "
                                f"{lam[-1]:.6g}), most on {DOF_NAMES[dof]} of GRID "
                                f"{int(self.ids[node])}: a coupling term larger than its "
                                f"diagonal ones allow (|{A_}_ij| <= sqrt({A_}_ii {A_}_jj))?")

    def check_singular(self, comp: Component) -> None:
        """With ``PARAM,AUTOSPC,NO``, DOFs without stiffness and without mass are an error
        naming them: ``K - lambda M`` is then singular for every ``lambda`` (Nastran stops with
        a fatal message); the eigensolver returned zero frequencies for them, exit 0.

        "Without" as AUTOSPC judges stiffness: a diagonal entry at most
        :attr:`ComponentBuilder.AUTOSPC_RATIO` times the largest of the same GRID's translations
        or rotations (for the mass too).
        """
        if self.autospc or comp.n == 0:
            return
        raw = np.full(comp.n, -1, np.int64)
        flat = comp.dofs.ravel()
        raw[flat[flat >= 0]] = np.flatnonzero(flat >= 0)
        block = raw // 3
        small = []
        for A in (comp.K, comp.M):
            d = np.abs(A.diagonal())
            top = np.zeros(int(block.max()) + 1)
            np.maximum.at(top, block, d)
            small.append(d <= ComponentBuilder.AUTOSPC_RATIO * top[block])
        # (a rotation only shells touch has no mass: Nastran's shells carry no rotary inertia)
        none = small[0] & small[1]
        if not none.any():
            return
        where: dict[str, list] = {}
        for r in raw[none]:
            n = int(r // 6)
            label = f"GRID {int(self.ids[n])}" if n < len(self.ids) else f"node {n}"
            where.setdefault(label, []).append(DOF_NAMES[int(r % 6)])
        shown = "; ".join(f"{g}: {', '.join(d)}" for g, d in list(where.items())[:6])
        more = f"; and {len(where) - 6} more GRIDs" if len(where) > 6 else ""
        raise self.fail("PARAM AUTOSPC NO", f"{int(none.sum())} DOFs have neither stiffness nor "
                        f"mass ({shown}{more}): K - lambda M is singular for every lambda, so "
                        "the modes are undefined (Nastran stops here too); constrain them (SPC, "
                        "GRID PS) or leave AUTOSPC at YES")

    def analysis_set(self, comp: Component, builder: ComponentBuilder) -> Component:
        """Nastran's a-set: the DOFs of ASET/ASET1 (else every free DOF but those of OMIT/
        OMIT1), the rest condensed statically onto them (Guyan, :func:`static_condensation`),
        as Nastran reduces before its eigensolve: its modes are the a-set's. A connection's
        DOFs are kept too (a superelement's exterior DOFs are in its a-set); a DOF AUTOSPC
        removed is left out; a fixed or dependent one is an error, as Nastran's."""
        asets, omits = list(self.m.asets), list(self.m.omits)
        if not asets and not omits:
            return comp
        removed = {int(s) for s in builder.autospc_removed}

        def listed(cards) -> dict:
            out = {}
            for card in cards:
                pairs = [(g, card.components) for g in card.node_ids] if card.type.endswith(
                    "1") else list(zip(card.node_ids, card.components, strict=True))
                for g, comps in pairs:
                    item = f"{card.type} (GRID {g})"
                    node = self.node(g, item)
                    digits = self.digits(node, comps, item)
                    if self.turned(node) and any(0 < sum(blk <= d < blk + 3 for d in digits) < 3
                                      for blk in (0, 3)):
                        digits = self.basic_digits(node, digits, comps, item)
                    for d in digits:
                        i = int(comp.dofs[node, d])
                        taken = self.taken.get((int(node), int(d)))
                        if i >= 0:
                            out.setdefault(i, item)
                        elif taken is not None and 6 * node + d not in removed:
                            raise self.fail(item, f"component {d + 1} of GRID {g} is "
                                            f"{'fixed' if taken[1] else 'dependent'} in "
                                            f"{taken[0]}: it cannot be in the a-set or o-set "
                                            "too")
                        # (else not in the model: AUTOSPC took it, or no element touches it)
            return out

        a, o = listed(asets), listed(omits)
        both = sorted(set(a) & set(o))
        if both:
            raise self.fail(o[both[0]], f"a DOF of {a[both[0]]} is omitted here too")
        keep = set(a) if asets else set(range(comp.n)) - set(o)
        if not keep and not comp.connections:
            raise self.fail(" and ".join(sorted({c.type for c in asets + omits})),
                            "the analysis set is empty: every free DOF is omitted (or no DOF "
                            "of an ASET is in the model)")
        boundary = set()
        for c in comp.connections.values():
            boundary |= {int(i) for i in comp.dofs[c.node] if i >= 0}
        self.report["analysis_set"] = {
            "cards": sorted({c.type for c in asets + omits}), "a_set_dofs": len(keep | boundary),
            "o_set_dofs": comp.n - len(keep | boundary),
            "connection_dofs_added": len(boundary - keep)}
        return static_condensation(comp, np.array(sorted(keep | boundary), np.int64),
                                   " and ".join(self.report["analysis_set"]["cards"]))

    def report_autospc(self, comp: Component, builder: ComponentBuilder) -> None:
        """GRIDs without a DOF in the model, and AUTOSPC's removals, in the report."""
        nodes = len(self.ids)
        dofs = comp.dofs[:nodes]
        dependent = np.zeros(nodes, bool)
        rows = np.flatnonzero(np.diff(comp.T.indptr)[: 6 * nodes]) // 6
        dependent[rows] = True
        idle = np.flatnonzero(np.all(dofs < 0, axis=1) & ~dependent & ~self.used)
        self.report["grids_without_elements"] = [int(self.ids[i]) for i in idle]
        removed, massive = {}, {}
        turned = getattr(builder, "autospc_directions", {})
        # (a turned direction's mass n^T M n is round-off where none moves along n)
        tiny = 1e-12 * float(np.abs(comp.M.diagonal()).max()) if comp.n else 0.0
        for s, m in zip(builder.autospc_removed, builder.autospc_removed_mass, strict=True):
            n = int(s // 6)
            if n < nodes:
                name = DOF_NAMES[int(s % 6)]
                if int(s) in turned:  # a direction without stiffness no basic axis matches
                    v = turned[int(s)]
                    name += " (along " + ", ".join(f"{x:.4g}" for x in v / np.abs(v).max()) + ")"
                removed.setdefault(int(self.ids[n]), []).append(name)
                if m > tiny:
                    massive.setdefault(int(self.ids[n]), []).append(name)
        self.report["autospc_removed"] = {str(k): v for k, v in sorted(removed.items())}
        if massive:
            # (Nastran's AUTOSPC does the same, and its GPWG still counts the mass: warned)
            where = "; ".join(f"GRID {g}: {', '.join(d)}" for g, d in sorted(massive.items())[:6])
            more = f"; and {len(massive) - 6} more GRIDs" if len(massive) > 6 else ""
            self.warnings.append(f"{self.src}: AUTOSPC removes DOFs that carry mass but no "
                                 "stiffness, or less than 1e-8 of their GRID's stiffest "
                                 f"direction (Nastran's singularity ratio) ({where}{more}): the "
                                 "modes do not see that mass, though the mass properties count "
                                 "it (as in Nastran); connect them by an element or an RBE, or "
                                 "soften a penalty spring beside them")
        if len(idle):
            ids = ", ".join(str(int(self.ids[i])) for i in idle[:10])
            more = f" and {len(idle) - 10} more" if len(idle) > 10 else ""
            if not self.autospc:  # (the rule of check_singular: Nastran stops too)
                raise self.fail(f"GRID {ids}{more}", "no element touches "
                                f"{'it' if len(idle) == 1 else 'them'}: with PARAM,AUTOSPC,NO "
                                f"{'its' if len(idle) == 1 else 'their'} six DOFs have neither "
                                "stiffness nor mass (a singular pencil); remove "
                                f"{'it' if len(idle) == 1 else 'them'}, or let AUTOSPC (YES) "
                                "leave them out")
            self.warnings.append(f"{self.src}: GRID {ids}{more}: no element touches "
                                 f"{'it' if len(idle) == 1 else 'them'}; "
                                 f"{'its' if len(idle) == 1 else 'their'} DOFs are left out "
                                 "(as Nastran's AUTOSPC does)")


def _aligned_slots(lam, components) -> tuple | None:
    """The basic slots (0, 1, 2) most nearly along the CD frame axes ``lam[c]`` of the named
    ``components`` (0, 1, 2), or None where two of them share one."""
    slots = tuple(int(np.argmax(np.abs(lam[c]))) for c in components)
    return slots if len(set(slots)) == len(slots) else None


def _first_ids(ids, count: int = 10) -> str:
    """``1, 2, 3`` or ``1, 2, ..., 10 and 5 more`` (IDs in a message)."""
    ids = sorted(int(i) for i in ids)
    more = f" and {len(ids) - count} more" if len(ids) > count else ""
    return ", ".join(str(i) for i in ids[:count]) + more


def _mean_over_stations(values, xxb) -> float:
    """The mean over the element of a PBEAM/PBEAML value given at stations ``x/xb``
    (trapezoidal: linear between them); one value: that one."""
    v = np.asarray(values, float).ravel()
    x = np.asarray(xxb, float).ravel()
    if len(v) > 1 and len(x) == len(v) and x[-1] > x[0]:
        return float(0.5 * np.sum((v[1:] + v[:-1]) * np.diff(x)) / (x[-1] - x[0]))
    return float(v[0]) if len(v) else 0.0


# -- PBARL / PBEAML sections -------------------------------------------------------------------------
def library_section(kind: str, dims: list, item: str) -> dict:
    """A, I1, I2, J, K1, K2 of a PBARL/PBEAML section from its dimensions, and ``centred``: the
    centroid is the shear centre (a doubly symmetric section).

    Element axes as Nastran's section figures: ``y`` up, ``z`` across. ROD (radius r):
    ``A = pi r^2``, ``I1 = I2 = pi r^4 / 4``, ``J = pi r^4 / 2``. TUBE (outer, inner radius) and
    TUBE2 (outer radius, thickness): the annulus. BAR (``DIM1`` along ``z``, ``DIM2`` along
    ``y``): ``I1 = DIM1 DIM2^3 / 12``, ``I2 = DIM2 DIM1^3 / 12``,
    ``J`` Saint-Venant's series (:func:`fe.sections.rect_torsion`).
    The walled sections (:data:`WALLED`) are unions of rectangles, ``A``, ``I1``, ``I2`` exact
    about the centroid (:func:`fe.sections.rectangles`); the closed BOX and BOX1 have Bredt's
    ``J = 4 A_m^2 / oint ds / t`` on the wall mid-lines; the open sections
    ``J = sum l t^3 / 3`` over their walls, a wall's length ``l`` to the mid-line of the wall it
    joins (NX Nastran's published PBARL equations where given: I, T, CHAN); ``K1`` (``K2``) is
    the area of the walls along ``y`` (``z``) between the walls they join over ``A``.
    """
    need = {"ROD": 1, "TUBE": 2, "TUBE2": 2, "BAR": 2, **{k: n for k, (n, _) in WALLED.items()}}
    if kind not in need:
        why = ("; L and Z sections have a product of inertia, which the bars here do not "
               "take" if kind in ("L", "Z") else "")
        raise ModelError(f"{item}: section type {kind} is not supported (supported: "
                         f"{', '.join(need)}{why})")
    if len(dims) < need[kind] or any(not d > 0 for d in dims[:need[kind]]):
        raise ModelError(f"{item}: {kind} needs {need[kind]} dimensions > 0, got {dims}")
    if kind in WALLED:
        return _walled(kind, dims[:need[kind]], item)
    k = SHEAR_FACTORS[kind]
    if kind == "BAR":
        # J the exact Saint-Venant series: MSC 2024.2's PBARL BAR (MYSTRAN_Validation's
        # section-shapes deck, 0.2 x 0.15) is 7.5e-4 above it, 3.4e-3 above Roark's formula
        # that was used here
        b1, b2 = dims[:2]
        J = sections.rect_torsion(b1, b2)
        return {"A": b1 * b2, "I1": b1 * b2**3 / 12, "I2": b2 * b1**3 / 12, "J": J,
                "K1": k, "K2": k, "centred": True}
    ro = dims[0]
    ri = {"ROD": 0.0, "TUBE": dims[1] if len(dims) > 1 else 0.0,
          "TUBE2": ro - (dims[1] if len(dims) > 1 else 0.0)}[kind]
    if not 0 <= ri < ro:
        raise ModelError(f"{item}: {kind}: the inner radius {ri} must lie in [0, {ro})")
    I = np.pi * (ro**4 - ri**4) / 4
    return {"A": np.pi * (ro**2 - ri**2), "I1": I, "I2": I, "J": 2 * I, "K1": k, "K2": k,
            "centred": True}


def _walled(kind: str, d: list, item: str) -> dict:
    """A walled library section (:data:`WALLED`): its rectangles ``(y, z, h, w)``, ``J``, the
    shear areas along ``y`` and ``z``, and whether it is doubly symmetric."""
    for ok, what in WALLED[kind][1](*d):
        if not ok:
            raise ModelError(f"{item}: {kind} dimensions {d}: {what}")
    rects, J, shear_y, shear_z, centred = _WALLS[kind](*d)
    s = sections.rectangles(rects)
    if abs(s["I12"]) > 1e-9 * np.sqrt(s["I1"] * s["I2"]):  # (a box with no axis of symmetry)
        raise ModelError(f"{item}: {kind} dimensions {d}: the product of inertia I12 = "
                         f"{s['I12']:.6g} is not 0, which the bars here do not take")
    return {"A": s["A"], "I1": s["I1"], "I2": s["I2"], "J": J, "K1": shear_y / s["A"],
            "K2": shear_z / s["A"], "centred": centred}


def _box(d1, d2, d3, d4):
    # DIM1 wide (z), DIM2 high (y); DIM3 the top and bottom walls, DIM4 the sides
    return _box1(d1, d2, d3, d3, d4, d4)


def _box1(d1, d2, d3, d4, d5, d6):
    # DIM3 top, DIM4 bottom, DIM5 and DIM6 the two sides
    hs = d2 - d3 - d4
    rects = [(d2 / 2 - d3 / 2, 0.0, d3, d1), (-d2 / 2 + d4 / 2, 0.0, d4, d1),
             ((d4 - d3) / 2, -d1 / 2 + d5 / 2, hs, d5), ((d4 - d3) / 2, d1 / 2 - d6 / 2, hs, d6)]
    bm, hm = d1 - (d5 + d6) / 2, d2 - (d3 + d4) / 2  # the mid-line rectangle
    J = 4 * (bm * hm) ** 2 / (bm / d3 + bm / d4 + hm / d5 + hm / d6)
    return rects, J, (d5 + d6) * hs, (d3 + d4) * (d1 - d5 - d6), d3 == d4 and d5 == d6


def _i(d1, d2, d3, d4, d5, d6):
    # DIM1 high; bottom flange DIM2 wide, DIM5 thick; top flange DIM3 wide, DIM6 thick; web DIM4
    hw = d1 - d5 - d6
    rects = [(d5 / 2, 0.0, d5, d2), (d1 - d6 / 2, 0.0, d6, d3), (d5 + hw / 2, 0.0, hw, d4)]
    J = (d2 * d5**3 + d3 * d6**3 + (d1 - (d5 + d6) / 2) * d4**3) / 3
    return rects, J, d4 * hw, (d2 - d4) * d5 + (d3 - d4) * d6, d2 == d3 and d5 == d6


def _h(d1, d2, d3, d4):
    # two uprights DIM3 high, DIM2 / 2 thick each, DIM1 apart, joined at mid-height by a web
    # DIM4 thick
    t = d2 / 2
    rects = [(0.0, -(d1 + t) / 2, d3, t), (0.0, (d1 + t) / 2, d3, t), (0.0, 0.0, d4, d1)]
    J = (2 * d3 * t**3 + (d1 + t) * d4**3) / 3
    return rects, J, d2 * (d3 - d4), d1 * d4, True


def _cross(d1, d2, d3, d4):
    # an upright DIM3 high, DIM2 thick; two arms DIM1 / 2 long each, DIM4 thick
    a = d1 / 2
    rects = [(0.0, 0.0, d3, d2), (0.0, -(d2 + a) / 2, d4, a), (0.0, (d2 + a) / 2, d4, a)]
    J = (d3 * d2**3 + d1 * d4**3) / 3
    return rects, J, d2 * (d3 - d4), d1 * d4, True


def _t(d1, d2, d3, d4):
    # flange DIM1 wide, DIM3 thick, on a web DIM4 thick; DIM2 the whole height
    hw = d2 - d3
    rects = [(d2 - d3 / 2, 0.0, d3, d1), (hw / 2, 0.0, hw, d4)]
    J = (d1 * d3**3 + (d2 - d3 / 2) * d4**3) / 3
    return rects, J, d4 * hw, (d1 - d4) * d3, False


def _chan(d1, d2, d3, d4):
    # web DIM2 high, DIM3 thick; two flanges DIM4 thick, DIM1 wide with the web
    bf = d1 - d3
    rects = [(0.0, d3 / 2, d2, d3), (d2 / 2 - d4 / 2, d3 + bf / 2, d4, bf),
             (-d2 / 2 + d4 / 2, d3 + bf / 2, d4, bf)]
    J = (2 * (d1 - d3 / 2) * d4**3 + (d2 - d4) * d3**3) / 3
    return rects, J, d3 * (d2 - 2 * d4), 2 * d4 * bf, False


def _chan1(d1, d2, d3, d4):
    # flanges DIM1 beyond the web, web DIM2 thick, DIM3 between the flanges, DIM4 high
    return _chan(d1 + d2, d4, d2, (d4 - d3) / 2)


WALLED = {
    "BOX": (4, lambda d1, d2, d3, d4: [(d1 > 2 * d4, "DIM1 must exceed 2 DIM4"),
                                       (d2 > 2 * d3, "DIM2 must exceed 2 DIM3")]),
    "BOX1": (6, lambda d1, d2, d3, d4, d5, d6: [(d1 > d5 + d6, "DIM1 must exceed DIM5 + DIM6"),
                                                (d2 > d3 + d4, "DIM2 must exceed DIM3 + DIM4")]),
    "I": (6, lambda d1, d2, d3, d4, d5, d6: [(d1 > d5 + d6, "DIM1 must exceed DIM5 + DIM6"),
                                             (min(d2, d3) >= d4,
                                              "the flanges (DIM2, DIM3) must be at least as wide "
                                              "as the web (DIM4)")]),
    "H": (4, lambda d1, d2, d3, d4: [(d3 > d4, "DIM3 must exceed DIM4")]),
    "CROSS": (4, lambda d1, d2, d3, d4: [(d3 > d4, "DIM3 must exceed DIM4")]),
    "T": (4, lambda d1, d2, d3, d4: [(d2 > d3, "DIM2 must exceed DIM3"),
                                     (d1 >= d4, "DIM1 must be at least DIM4")]),
    "CHAN": (4, lambda d1, d2, d3, d4: [(d2 > 2 * d4, "DIM2 must exceed 2 DIM4"),
                                        (d1 > d3, "DIM1 must exceed DIM3")]),
    "CHAN1": (4, lambda d1, d2, d3, d4: [(d4 > d3, "DIM4 must exceed DIM3")]),
}
"""The walled PBARL/PBEAML sections: number of dimensions and the checks on them."""
_WALLS = {"BOX": _box, "BOX1": _box1, "I": _i, "H": _h, "CROSS": _cross, "T": _t,
          "CHAN": _chan, "CHAN1": _chan1}


def coord_axes(coord, X) -> np.ndarray:
    """(n, 3, 3) rows: the unit axes of the (cross-referenced) pyNastran coordinate system
    ``coord`` at the basic points ``X``. Rectangular: the system's axes. Cylindrical
    ``(r, theta, z)`` and spherical ``(r, theta, phi)``: the local unit vectors at each point
    (theta = 0 on the axis). Shared by the deck reader and the DMIG matrix readers
    (:mod:`fe.matrices`)."""
    X = np.atleast_2d(X)
    R = np.array([coord.i, coord.j, coord.k], float)  # rows: axes in basic
    if coord.Type == "R":
        return np.tile(R, (len(X), 1, 1))
    x, y, z = coord_local(coord, X).T
    t = np.arctan2(y, x)
    c, s = np.cos(t), np.sin(t)
    o, one = np.zeros_like(t), np.ones_like(t)
    if coord.Type == "C":
        loc = np.stack([np.stack([c, s, o], -1), np.stack([-s, c, o], -1),
                        np.stack([o, o, one], -1)], 1)
    else:  # spherical: theta from the z axis, phi about it
        th = np.arctan2(np.hypot(x, y), z)
        ct, st = np.cos(th), np.sin(th)
        loc = np.stack([np.stack([st * c, st * s, ct], -1), np.stack([ct * c, ct * s, -st], -1),
                        np.stack([-s, c, o], -1)], 1)
    return loc @ R


def coord_local(coord, X) -> np.ndarray:
    """(n, 3): the basic points ``X`` in the rectangular frame of the (cross-referenced)
    pyNastran coordinate system ``coord``: its origin, its axes."""
    R = np.array([coord.i, coord.j, coord.k], float)  # rows: axes in basic
    return (np.atleast_2d(X) - np.asarray(coord.origin, float)) @ R.T
