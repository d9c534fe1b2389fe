"""Malformed Nastran decks and Abaqus input files found by mutating valid ones: each is
``epa: error: FILE: ITEM: what is wrong`` with exit 2, never a traceback, an error naming
neither the file nor the card, or exit 0 with a card silently dropped or a value that makes the
physics wrong (a negative stiffness or mass, a constraint that constrains nothing)."""

import json
import re
import textwrap

import numpy as np
import pytest

from fe.io import read_component
from reduction.cli import main

HEAD = "SOL 103\nCEND\nSPC = 1\nBEGIN BULK\n"
MAT = "MAT1,1,7.e10,,0.3,2700."
FRAME = [MAT, "PBAR,1,1,1.e-4,2.e-9,3.e-9,4.e-9", "SPC1,1,123456,1",
         *[f"GRID,{i + 1},,{0.25 * i},0.,0." for i in range(5)],
         *[f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1." for i in range(4)]]
PLATE = [MAT, "PSHELL,1,1,0.01,1,,1", "SPC1,1,123456,1,2,3",
         *[f"GRID,{3 * j + i + 1},,{0.5 * i},{0.5 * j},0." for j in range(3) for i in range(3)],
         "CQUAD4,1,1,1,2,5,4", "CQUAD4,2,1,2,3,6,5", "CTRIA3,3,1,4,5,8", "CTRIA3,4,1,4,8,7",
         "CQUAD4,5,1,5,6,9,8"]
G8 = "GRID,8,,1.,1.,0."


def edit(lines, old, new):
    assert any(old in ln for ln in lines), old
    return [ln.replace(old, new) for ln in lines]


def run(capsys, path):
    code = main(["modes", str(path), "--count", "4", "--json"])
    out, err = capsys.readouterr()
    return code, out, err


def assert_bad(result, path, item):
    """Exit 2, nothing on stdout, one line ``epa: error: PATH: ...`` matching ``item``."""
    code, out, err = result
    assert code == 2, err
    assert out == "", out
    assert err.startswith(f"epa: error: {path}: ") and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert re.search(item, err), err


# -- Nastran -----------------------------------------------------------------------------------
NASTRAN = [
    # pyNastran's own messages, which named no card
    ("cbar-x-zero", edit(FRAME, "CBAR,1,1,1,2,0.,0.,1.", "CBAR,1,1,1,2,0.,0.,0."),
     r"CBAR 1: pyNastran cannot read the card: .*G0 vector"),
    ("cord2r-degenerate", FRAME + ["CORD2R,5,,0.,0.,0.,0.,0.,0.", ",0.,0.,0."],
     r"CORD2R 5: pyNastran cannot read the card"),
    # coordinate systems pyNastran's resolution failed on ('RecursionError', 'norm(v)=0.0')
    ("cord1r-collinear", FRAME + ["CORD1R,5,1,2,3", "GRID,9,5,1.,0.,0."],
     r"CORD1R 5: its points GRIDs 1, 2 and 3 .* do not span a plane"),
    ("cord2r-rid-cycle", FRAME + ["CORD2R,5,6,0.,0.,0.,0.,0.,1.", ",1.,0.,0.",
                                  "CORD2R,6,5,0.,0.,0.,0.,0.,1.", ",1.,0.,0.",
                                  "GRID,9,5,1.,0.,0."],
     r"CORD2R 5: its RID chain 5 -> 6 -> 5 is a cycle"),
    # a CORD1R/C defined by GRIDs placed in it (or in a system resting on it): RecursionError
    ("cord1r-own-grid", FRAME + ["CORD1R,5,9,2,3", "GRID,9,5,1.,1.,0."],
     r"CORD1R 5: GRID 9 that defines it has CP = 5: the system depends on itself"),
    ("cord1c-through-cord2r", FRAME + ["CORD1C,5,9,2,3", "GRID,9,6,1.,1.,0.",
                                       "CORD2R,6,5,0.,0.,0.,0.,0.,1.", ",1.,0.,0."],
     r"CORD1C 5: GRID 9 that defines it has CP = 6 \(through 6 -> 5\): the system depends on "
     r"itself"),
    ("mat1-nu-minus-1", edit(FRAME, ",0.3,", ",-1.,"), r"MAT1 1: pyNastran cannot read the card"),
    # bars and beams
    ("pbar-j-negative", edit(FRAME, "4.e-9", "-4.e-9"), r"PBAR 1: J must be >= 0"),
    ("pbar-k1-negative", edit(FRAME, "4.e-9", "4.e-9\n,,,,,,,,\n,-1.,0.5"),
     r"PBAR 1: K1 must be >= 0"),
    ("pbar-nsm-negative", edit(FRAME, "4.e-9", "4.e-9,-5."),
     r"CBAR 1: mass per length .* must be >= 0"),
    ("pbeam-k-negative", FRAME + ["PBEAM,9,1,1.e-4,2.e-9,3.e-9,,4.e-9", ",,,,,,,,", ",-1.,-1.",
                                  "CBEAM,60,9,4,5,0.,0.,1."], r"PBEAM 9: K1 must be >= 0"),
    ("pbarl-nsm-negative", FRAME + ["PBARL,9,1,,ROD", ",0.01,-50.", "CBAR,60,9,4,5,0.,0.,1."],
     r"CBAR 60: mass per length"),
    ("pbarl-box-walls-too-thick", FRAME + ["PBARL,9,1,,BOX", ",0.1,0.2,0.01,0.06",
                                           "CBAR,60,9,4,5,0.,0.,1."],
     r"PBARL 9: BOX dimensions .*: DIM1 must exceed 2 DIM4"),
    ("pbarl-angle", FRAME + ["PBARL,9,1,,L", ",0.1,0.1,0.01,0.01", "CBAR,60,9,4,5,0.,0.,1."],
     r"PBARL 9: section type L is not supported .* product of inertia"),
    ("pbeaml-tee-off-centre", FRAME + ["PBEAML,9,1,,T", ",0.2,0.3,0.02,0.01",
                                       "CBEAM,60,9,4,5,0.,0.,1."],
     r"PBEAML 9: a T section .* off the shear centre"),
    ("cmass2-negative", FRAME + ["CMASS2,70,-3.,5,2"], r"CMASS2 70: the mass M must be a finite"),
    ("cmass1-no-pmass", FRAME + ["CMASS1,70,8,5,2"], r"CMASS1 70: PMASS 8: no such property"),
    ("cmass2-component-9", FRAME + ["CMASS2,70,3.,5,9"], r"CMASS2 70: component C1 = 9 must be 1..6"),
    ("celas2-same-point", FRAME + ["CELAS2,70,1.e4,5,2,5,2"],
     r"CELAS2 70: \(G1, C1\) and \(G2, C2\) are the same point \(5, 2\)"),
    ("rbar-one-grid", FRAME + ["RBAR,70,5,5,123456"], r"RBAR 70: GA and GB are the same GRID"),
    ("rbar-five-independent", FRAME + ["GRID,9,,1.,1.,0.", "RBAR,70,5,9,12345"],
     r"RBAR 70: CNA = 12345 and CNB = blank must name six"),
    ("pin-flag-7", FRAME + ["CBAR,60,1,4,5,0.,0.,1.", ",7"], r"CBAR 60: pin flags PA = 7"),
    ("pin-flag-negative", FRAME + ["CBAR,60,1,4,5,0.,0.,1.", ",-1"],
     r"CBAR 60: pin flags PA = -1"),
    ("offt-bad", FRAME + ["CBAR,60,1,4,5,0.,0.,1.,XYZ"], r"CBAR 60: OFFT = 'XYZ'"),
    ("offset-nan", FRAME + ["CBAR,60,1,4,5,0.,0.,1.", ",,,nan,0.,0."],
     r"CBAR 60: offsets .* must be finite"),
    # rods
    ("prod-j-negative", FRAME + ["PROD,9,1,1.e-4,-1.e-9", "CROD,60,9,4,5"],
     r"CROD 60: torsion constant J must be >= 0"),
    ("conrod-j-negative", FRAME + ["CONROD,60,4,5,1,1.e-4,-1.e-9"], r"CONROD 60: torsion"),
    ("ptube-nsm-negative", FRAME + ["PTUBE,9,1,0.02,0.001,-50.", "CTUBE,60,9,4,5"],
     r"CTUBE 60: mass per length"),
    ("crod-zero-length", FRAME + ["GRID,6,,1.,0.,0.", "PROD,9,1,1.e-4", "CROD,60,9,5,6"],
     r"CROD 60: the element has zero length"),
    # shells
    ("pshell-no-mid", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,,0.01"),
     r"PSHELL 1: neither MID1 .* nor MID2"),
    ("pshell-12i-negative", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,1,0.01,1,-1.,1"),
     r"PSHELL 1: 12I/T\*\*3 must be > 0"),
    ("pshell-ts-negative", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,1,0.01,1,,1,-0.8"),
     r"PSHELL 1: TS/T must be > 0"),
    ("pshell-nsm-negative", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,1,0.01,1,,1,,-50."),
     r"CQUAD4 1: mass per area"),
    ("corner-thickness-zero", edit(PLATE, "CTRIA3,3,1,4,5,8", "CTRIA3,3,1,4,5,8\n,,,0.,0.,0."),
     r"CTRIA3 3: corner thicknesses"),
    ("quad-degenerate-names-eid", PLATE + ["CQUAD4,9,1,1,1,5,4"],
     r"CQUAD4 9: the element is degenerate"),
    # springs and masses
    ("celas2-negative", FRAME + ["CELAS2,30,-1.e6,5,1"], r"CELAS2 30: K must be .* >= 0"),
    ("pelas-negative", FRAME + ["PELAS,8,-1.e5", "CELAS1,30,8,5,1"], r"PELAS 8: K must be"),
    ("pbush-negative", FRAME + ["PBUSH,9,K,-1.e6,1.e6,1.e6,1.e6,1.e6,1.e6",
                                "CBUSH,70,9,5,,,,,0"], r"PBUSH 9: K1\.\.K6 must be"),
    ("cbush-s-outside", FRAME + ["PBUSH,9,K,1.e6,1.e6,1.e6", "CBUSH,70,9,4,5,0.,0.,1.,,",
                                 ",5."], r"CBUSH 70: S = 5"),
    ("conm1-negative", FRAME + ["CONM1,20,5,,-1.,,-1.,,,-1."],
     r"CONM1 20: the mass matrix .* positive semidefinite"),
    ("conm2-inertia-nan", FRAME + ["CONM2,20,5,,1.", ",nan"], r"CONM2 20: inertia must be finite"),
    # constraints
    ("spc1-component-0", edit(FRAME, "SPC1,1,123456,1", "SPC1,1,0,1"),
     r"SPC1 1: components '0' of GRID 1"),
    ("spc-component-blank", FRAME + ["SPC,1,5,,0."], r"SPC 1: components '0' of GRID 5"),
    ("rbe2-cm-blank", FRAME + [G8, "RBE2,40,5,,8", "CONM2,41,8,,5."],
     r"RBE2 40: components blank of GRID 8"),
    ("rbe2-shared-dependent", FRAME + [G8, "RBE2,40,5,123456,8", "RBE2,41,4,123456,8"],
     r"RBE2 41: component 1 of GRID 8 is dependent here and dependent in RBE2 40"),
    ("spc-on-rbe2-dependent", FRAME + [G8, "RBE2,40,5,123456,8", "SPC1,1,1,8"],
     r"SPC1 1: component 1 of GRID 8 is fixed here and dependent in RBE2 40"),
    ("rbe2-loop", FRAME + [G8, "RBE2,40,5,123456,8", "RBE2,41,8,123456,5"],
     r"the constraints through DOF .* \(RBE2 4[01]\) form a closed loop"),
    ("rbe3-weight-nan", PLATE + ["GRID,20,,0.5,0.5,1.", "RBE3,50,,20,123456,nan,123,1,3,",
                                 ",7,9"], r"RBE3 50: weight WT = nan"),
    # an isotropic shell or solid ignores its material axes; Nastran stops on the reference
    ("cquad4-mcid-missing", edit(PLATE, "CQUAD4,1,1,1,2,5,4", "CQUAD4,1,1,1,2,5,4,7"),
     r"CQUAD4 1: MCID = 7: no such coordinate system"),
    ("psolid-cordm-missing", [MAT, "PSOLID,1,1,7", "SPC1,1,123456,1,2,3,4",
                              *[f"GRID,{i + 1},,{i % 2}.,{i // 2 % 2}.,{i // 4}." for i in range(8)],
                              "CHEXA,1,1,1,2,4,3,5,6,+", "+,8,7"],
     r"PSOLID 1: CORDM = 7: no such coordinate system"),
    # ENDDATA before the elements: 'no elements: give at least one [[beam]], ...' (a
    # component file's words)
    ("grid-id-3e9", FRAME + ["GRID,3000000000,,2.,0.,0.", "CBAR,9,1,5,3000000000,0.,0.,1."],
     r"GRID 3000000000: the ID is outside Nastran's range 1..99999999"),
    ("enddata-midway", FRAME[:3] + ["ENDDATA"] + FRAME[3:],
     r"bulk data: the deck has no elements, masses or direct input matrices \(cards after "
     r"ENDDATA on line 8 are not read\)"),
    ("autospc-no-idle-grid", FRAME + ["PARAM,AUTOSPC,NO", "GRID,30,,5.,5.,0."],
     r"GRID 30: no element touches it: with PARAM,AUTOSPC,NO its six DOFs have neither"),
    ("rbe3-refgrid-independent", PLATE + ["RBE3,50,,5,123456,1.,123,1,3,", ",5,7,9"],
     r"RBE3 50: the reference GRID 5 is also an independent GRID \(weight 1.0, components 123\)"),
    # (a negative weight is MSC's to take as given: only a fit that no weight determines is
    # refused)
    ("rbe3-weights-zero", PLATE + ["GRID,20,,0.5,0.5,1.", "RBE3,50,,20,123456,0.,123,1,3,",
                                   ",7,9"],
     r"RBE3 50: the independent GRIDs and components do not determine"),
    ("grdset-cp-missing", FRAME + ["GRDSET,,7"], r"GRID 1: CP = 7: no such coordinate system"),
    ("param-autospc", FRAME + ["PARAM,AUTOSPC,MAYBE"], r"PARAM AUTOSPC: must be YES or NO"),
    # numpy's overflow warnings, then 'non-finite element stiffness'; 'the mass M's largest
    # entry is 0'; zero frequencies with exit 0 (rod rotations without stiffness or mass)
    ("pbar-shear-without-g", edit(edit(FRAME, ",0.3,", ",,"), "4.e-9", "4.e-9\n,,,,,,,,\n,0.8,0.8"),
     r"MAT1 1: G = 0 \(G and NU blank or 0\), but PBAR 1 has shear flexibility \(K1 = 0.8, "
     r"K2 = 0.8: shear areas K1 A, K2 A\), which needs the shear modulus: give G or NU"),
    ("pbeam-shear-without-g", FRAME + ["MAT1,2,7.e10,,,2700.", "PBEAM,9,2,1.e-4,2.e-9,3.e-9,,0.",
                                       "CBEAM,60,9,4,5,0.,0.,1."],
     r"MAT1 2: G = 0 .*PBEAM 9 has shear flexibility \(K1 = 1, K2 = 1"),
    ("mat1-without-rho", edit(FRAME, ",0.3,2700.", ",0.3"),
     r"MAT1 1: RHO is blank or 0 \(its elements have no mass\) and no CONM1, CONM2, CMASS or NSM"),
    ("autospc-no-rod-rotations", [MAT, "PROD,1,1,1.e-4", "SPC1,1,123456,1,3", "GRID,1,,0.,0.,0.",
                                  "GRID,2,,1.,0.,0.", "GRID,3,,2.,0.,0.", "CROD,1,1,1,2",
                                  "CROD,2,1,2,3", "PARAM,AUTOSPC,NO"],
     r"PARAM AUTOSPC NO: 3 DOFs have neither stiffness nor mass \(GRID 2: rx, ry, rz\)"),
    # pyNastran keeps a free-field line's first ten fields (the tenth its continuation) and
    # drops the rest: an SPC1 of twelve GRIDs on one line fixed six, exit 0
    ("free-field-too-many", edit(PLATE, "SPC1,1,123456,1,2,3", "SPC1,1,123456,1,2,3,4,5,6,,7,8"),
     r"SPC1 1: its first line has 12 free fields; a line holds 10 \(the last one its "
     r"continuation field\) and 7, 8 would be dropped"),
    ("free-field-too-many-continued", FRAME + ["PBAR,2,1,1.e-4,2.e-9,3.e-9,4.e-9",
                                               ",1.,2.,3.,4.,5.,6.,7.,8.,,0.5"],
     r"PBAR 2: continuation line 1 has 11 free fields; a line holds 10 .* and 0.5 would be"),
    # pyNastran's message for a blank required field failed to print a card with a value of
    # more than 8 characters: 'field=... is not 8 characters long'
    ("mat8-e2-blank", FRAME + ["MAT8,9,140000000000.0,,0.3,5000000000.0,,,1600.0"],
     r"MAT8 9: E22 \(field 3\) is blank: it must be a real number"),
    ("dmig-no-header", FRAME + ["DMIG,KX,5,2,,5,2,20000.0"],
     r"DMIG KX: no header card \(DMIG, NAME, 0, IFO, TIN, ...\) for its columns"),
    # the laminate path skipped the RHO T + NSM >= 0 check (exit 0, modes at 1e8 Hz)
    ("pcomp-negative-nsm", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1,,-100.\n,1,0.01,0."),
     r"CQUAD4 1: mass per area \(the plies' RHO T and NSM\) -73 must be >= 0"),
    # pyNastran reads a BEGIN SUPER section into a model of its own: its elements were left
    # out (a 1 m cantilever's second half: 35.5 Hz for 9), exit 0
    ("begin-super", FRAME + ["BEGIN SUPER=1", "GRID,5,,1.0,0.,0.", "GRID,6,,1.25,0.,0.",
                             "CBAR,9,1,5,6,0.,0.,1."],
     r"BEGIN SUPER=1: part superelements are not supported"),
    ("grid-seid", edit(FRAME, "GRID,3,,0.5,0.,0.", "GRID,3,,0.5,0.,0.,,,1"),
     r"GRID 3: SEID = 1: superelements are not supported"),
    # 'RuntimeError: bdf_filename=... is already active'
    ("include-self", FRAME + ["INCLUDE 'deck.bdf'"],
     r"INCLUDE 'deck.bdf': the file includes itself"),
    ("free-field-large-too-many", FRAME + ["GRID*,9,,1.,2.,,3."],
     r"GRID 9: its first line has 7 free fields; a line holds 6 .* and 3. would be dropped"),
    # a reversed THRU range was read as its first ID alone: the cantilever clamped at GRID 3
    # (45.75 Hz for 12.39), exit 0
    ("spc1-thru-reversed", edit(FRAME, "SPC1,1,123456,1", "SPC1,1,123456,3,THRU,1"),
     r"SPC1 1: 3 THRU 1: a THRU range must run from the lower ID to the higher"),
    ("spc1-thru-reversed-small-field",
     edit(FRAME, "SPC1,1,123456,1", "SPC1           1  123456       3    THRU       1"),
     r"SPC1 1: 3 THRU 1: a THRU range must run from the lower ID to the higher"),
    # sizes and offsets beyond 1000 times the component's size: 0 Hz modes of a clamped model,
    # or AUTOSPC removing real DOFs, with exit 0
    ("pshell-t-huge", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,1,1.e5,1,,1"),
     r"PSHELL 1: T = 100000 is more than 1000 times the component's size 1: check its units"),
    ("zoffs-huge", edit(PLATE, "CQUAD4,1,1,1,2,5,4", "CQUAD4,1,1,1,2,5,4,,1.e4"),
     r"CQUAD4 1: ZOFFS = 10000 is more than 1000 times the component's size 1"),
    # (a failure theory is not used here, but Nastran stops on one it does not know)
    ("pcomp-ft-unknown", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1,,,,XYZ\n,1,0.01,0."),
     r"PCOMP 1: FT = XYZ: not a failure theory \(HILL, HOFF, .* or blank\)"),
    ("pcomp-z0-huge", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1,1.e4\n,1,0.01,0."),
     r"PCOMP 1: Z0 = 10000 is more than 1000 times the component's size 1"),
    ("pcomp-plies-huge", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1\n,1,2000.,0."),
     r"PCOMP 1: the ply stack's thickness .* = 2000 is more than 1000 times the component's "
     r"size 1"),
    ("cbar-offset-huge", FRAME + ["CBAR,60,1,4,5,0.,0.,1.", ",,,0.,0.,1.e5"],
     r"CBAR 60: offset WA = \[0.0, 0.0, 100000.0\]: its length = 100000 is more than 1000 "
     r"times the component's size 1"),
    ("cbeam-offset-huge", FRAME + ["PBEAM,9,1,1.e-4,2.e-9,3.e-9,,4.e-9",
                                   "CBEAM,60,9,4,5,0.,0.,1.", ",,,,,,1.e5,0.,0."],
     r"CBEAM 60: offset WB = \[100000.0, 0.0, 0.0\]: its length = 100000 is more than 1000"),
    ("conm2-offset-huge", FRAME + ["CONM2,20,5,,1.,1.e5,0.,0."],
     r"CONM2 20: offset X = \[100000.0, 0.0, 0.0\]: its length = 100000 is more than 1000"),
    ("pbar-i-huge", edit(FRAME, "1.e-4,2.e-9,3.e-9,4.e-9", "1.e-4,2.e5,3.e5,4.e5"),
     r"PBAR 1: I1 = 200000 with A = 0.0001 is a radius of gyration sqrt\(I1 / A\) = 4.47e\+04, "
     r"more than 1000 times the component's size 1"),
    ("pbar-a-huge", edit(FRAME, "1.e-4,2.e-9", "1.e7,2.e-9"),
     r"PBAR 1: A = 1e\+07 is a section 3.16e\+03 across, more than 1000 times the "
     r"component's size 1"),
    ("pbarl-rod-huge", FRAME + ["PBARL,9,1,,ROD", ",1.e4", "CBAR,60,9,4,5,0.,0.,1."],
     r"PBARL 9: A = 3.14159e\+08 is a section 1.77e\+04 across"),
    ("k6rot-huge", PLATE + ["PARAM,K6ROT,1.e30"],
     r"PARAM K6ROT: 1e\+30 is above 1e\+08 \(MSC's default is 100"),
    # pyNastran reads nan and inf as numbers: 'Singular matrix' and 'non-finite element
    # stiffness', naming no card
    ("pcomp-ply-angle-nan", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1\n,1,0.01,nan"),
     r"PCOMP 1: field 12 \(counting the card name as field 1\) is nan: not a finite number"),
    ("pbar-a-inf", edit(FRAME, "1.e-4,2.e-9", "inf,2.e-9"),
     r"PBAR 1: field 4 \(counting the card name as field 1\) is inf: not a finite number"),
    ("mat1-e-inf", [MAT.replace("7.e10", "inf") if "7.e10" in MAT else MAT + "X"] + FRAME[1:],
     r"MAT1 1: field 3 \(counting the card name as field 1\) is inf: not a finite number"),
    # two CONM2s of one ID were 'massses 20'
    ("eid-two-conm2", FRAME + ["CONM2,20,5,,1.", "CONM2,20,4,,2."],
     r"CONM2 20: duplicate ID \(two different CONM2 cards with this ID\)"),
    # pyNastran keeps the last GRDSET, silently; Nastran allows one
    ("grdset-twice", FRAME + ["GRDSET,,,,,,,3", "GRDSET,,,,,,,4"],
     r"GRDSET: given 2 times: only one GRDSET card may appear in the bulk data"),
    # a nan passed the nonzero-enforced-value warning without a word
    ("spc-enforced-nan", FRAME + ["SPC,1,5,3,nan"],
     r"SPC 1: enforced value D = nan must be a finite number"),
    # GN among the GMi was accepted (MSC refuses it: GN would depend on itself)
    ("rbe2-gn-in-gm", FRAME + ["RBE2,9,5,123456,4,5"],
     r"RBE2 9: its independent GRID GN = 5 is also among its dependent GRIDs GMi"),
    # 'no CONM1, CONM2, CMASS or NSM gives any' beside a CONM2 on a GRID AUTOSPC removed
    ("conm2-on-a-free-grid", ["GRID,1,,0.,0.,0.", "GRID,2,,1.,0.,0.", "CELAS2,1,1000.,2,1",
                              "CONM2,2,1,,2.", "SPC1,1,2,2"],
     r"CONM2 2: the model has no mass left: every DOF these masses act on has no stiffness"),
    ("spcadd-thru-reversed", edit(FRAME, "SPC1,1,123456,1", "SPCADD,1,9,THRU,2\nSPC1,2,123456,1"),
     r"SPCADD 1: 9 THRU 2: a THRU range must run from the lower ID to the higher"),
    # fuzz round 12: an internal error (int(None)), exit 3
    ("pcomp-first-mid-blank", edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PCOMP,1\n,,0.01,0."),
     r"PCOMP 1: ply 1: MID is blank \(the first ply must give one"),
    # nan read as blank, the PSHELL's T (exit 0); inf an unnamed 'non-finite element stiffness'
    ("corner-thickness-nan", edit(PLATE, "CQUAD4,5,1,5,6,9,8", "CQUAD4,5,1,5,6,9,8\n"
                                  ",,,nan,nan,nan,nan"),
     r"CQUAD4 5: corner thicknesses T1..T4 = \[nan, nan, nan, nan\]: each must be a finite"),
    ("corner-thickness-inf", edit(PLATE, "CTRIA3,3,1,4,5,8", "CTRIA3,3,1,4,5,8\n"
                                  ",,,inf,0.01,0.01"),
     r"CTRIA3 3: corner thicknesses T1..T3 = \[inf, 0.01, 0.01\]: each must be a finite"),
    # read as TFLAG = 0 (exit 0); Nastran's are 0, 1 or blank
    ("tflag-2", edit(PLATE, "CQUAD4,5,1,5,6,9,8", "CQUAD4,5,1,5,6,9,8\n,,2,0.02,0.02,0.02,0.02"),
     r"CQUAD4 5: TFLAG = 2: must be 0, 1 or blank"),
    # a fluid PSOLID read as a structural solid (exit 0)
    ("psolid-pfluid", [MAT, "PSOLID,1,1,,,,,PFLUID",
                       *[f"GRID,{i + 1},,{x},{y},{z}" for i, (x, y, z) in enumerate(
                           [(0., 0., 0.), (1., 0., 0.), (1., 1., 0.), (0., 1., 0.),
                            (0., 0., 1.), (1., 0., 1.), (1., 1., 1.), (0., 1., 1.)])],
                       "CHEXA,1,1,1,2,3,4,5,6,", ",7,8", "SPC1,1,123456,1,2,3,4"],
     r"PSOLID 1: FCTN = PFLUID: only structural solids"),
    # inf became nan through the frame, with numpy's warning; an MPC's inf read as a ratio
    ("conm2-offset-inf", FRAME + ["CONM2,20,5,,1.,inf,0.,0."],
     r"CONM2 20: offset X = \[inf, 0.0, 0.0\] must be finite numbers"),
    # 'orientation vector ... parallel to element 0', no file, no card
    ("cbush-x-along-its-axis", FRAME + ["PBUSH,9,K,1.e6,2.e6,1.e6,1.e6,1.e6,1.e6",
                                        "CBUSH,70,9,4,5,1.,0.,0."],
     r"CBUSH 70: orientation vector \[1.0, 0.0, 0.0\] is zero or parallel to the element axis"),
]


@pytest.mark.parametrize(("lines", "item"), [c[1:] for c in NASTRAN], ids=[c[0] for c in NASTRAN])
def test_malformed_nastran_deck_is_an_error_naming_the_deck_and_card(tmp_path, capsys, lines,
                                                                     item):
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(lines) + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, item)


@pytest.mark.parametrize("lines, pair", [
    (["CMASS2,4,1.,5,2"], "CBAR 4 and CMASS2 4"), (["CONM2,4,5,,1."], "CBAR 4 and CONM2 4"),
    ([G8, "RBE2,1,5,123456,8"], "CBAR 1 and RBE2 1")])
def test_an_element_id_shared_across_kinds_is_warned_naming_both(tmp_path, capsys, lines, pair):
    """Nastran asks element IDs unique over all elements, masses and rigid elements: a CBAR and
    a CMASS2, CONM2 or RBE2 of one ID were accepted without a word (both are read)."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(FRAME + lines) + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert f"element {pair.split()[1]}: duplicate ID ({pair}): Nastran's Quick Reference " \
        "Guide asks element IDs" in err


@pytest.mark.parametrize("command", ["SPC = 1", "MPC=2", "METHOD = 1"])
def test_a_case_control_command_before_cend_is_an_error(tmp_path, capsys, command):
    """'SPC = 1' in the executive control was kept there by pyNastran: the SPC set was 'not
    selected' and the frame solved free, exit 0; Nastran stops on it."""
    path = tmp_path / "deck.bdf"
    path.write_text(f"SOL 103\n{command}\nCEND\nSPC = 1\nBEGIN BULK\n" + "\n".join(FRAME)
                    + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, re.escape(f"'{command}' is a case control command in "
                                                  "the executive control (before CEND)"))


@pytest.mark.parametrize("cord", ["CORD2C", "CORD2S"])
def test_a_grid_on_the_axis_of_its_cylindrical_or_spherical_cd_is_warned(tmp_path, capsys, cord):
    """The system's z axis along the frame: GRID 5 on it has no radial direction (MSC: 'an
    ambiguity results'); it was taken at theta = 0 without a word. GRID 4, off the axis of the
    same system, is not named."""
    lines = edit(FRAME, "GRID,5,,1.0,0.,0.", "GRID,5,,1.0,0.,0.,7")
    lines = edit(lines, "GRID,4,,0.75,0.,0.", "GRID,4,,0.75,0.,0.2,7")
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(lines + [f"{cord},7,,0.,0.,0.,1.,0.,0.", ",0.,0.,1."])
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    angle = "theta" if cord == "CORD2C" else "phi"
    assert (f"GRID 5: on the axis of its displacement system CD = 7 "
            f"({'cylindrical' if cord == 'CORD2C' else 'spherical'}), where {angle} is "
            "undefined") in err, err
    assert "GRID 4" not in err


def test_a_latin1_comment_reads_and_a_binary_include_is_named(tmp_path, capsys):
    """A comment with an accented letter in Latin-1 made the deck unreadable
    (UnicodeDecodeError); an INCLUDE of a binary file was pyNastran's 'Invalid Encoding: ...
    Fix it by:', naming no file."""
    path = tmp_path / "deck.bdf"
    text = HEAD + "\n".join(FRAME) + "\nENDDATA\n"
    path.write_text(text)
    code, out, _ = run(capsys, path)
    assert code == 0
    path.write_bytes(text.replace("BEGIN BULK\n", "BEGIN BULK\n$ caf\xe9 cr\xe8me\n")
                     .encode("latin-1"))
    assert run(capsys, path)[:2] == (0, out)
    (tmp_path / "blob.dat").write_bytes(bytes(range(256)) * 4)
    path.write_text(text.replace("BEGIN BULK\n", "BEGIN BULK\nINCLUDE 'blob.dat'\n"))
    assert_bad(run(capsys, path), path, r"INCLUDE blob.dat: the file holds binary data")


@pytest.mark.parametrize("mat, wtmass, warned", [
    ("MAT1,1,7.e10,,0.3,2.7e-9", "", True),      # RHO in t/mm^3 with E in Pa and metres
    ("MAT1,1,7.e10,,0.3,2700.", "", False),
    ("MAT1,1,1.e7,,0.3,0.1", "PARAM,WTMASS,0.00259", False)])  # in, lbf, s; RHO in lb/in^3
def test_inconsistent_units_of_a_deck_are_warned_naming_the_material(tmp_path, capsys, mat,
                                                                      wtmass, warned):
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join([mat] + FRAME[1:] + ([wtmass] if wtmass else []))
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert ("MAT1 1: its wave speed over the model's size" in err) == warned, err


def test_a_direct_input_term_making_k_indefinite_is_an_error_saying_so(tmp_path, capsys):
    """A DMIG coupling of -1e8 beside a diagonal of 1e4 (K indefinite, its diagonal positive):
    'the eigensolve failed (LinAlgError: The leading minor of order 4 of B is not ...)', then
    the factorisation's 'K - sigma M is not positive definite'; now named by its DMIG."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", "SPC = 1\nK2GG = KX\n") + "\n".join(
        FRAME + ["DMIG,KX,0,6,1,0", "DMIG,KX,5,2,,5,2,1.e4,", ",4,2,-1.e8"]) + "\nENDDATA\n")
    assert_bad(run(capsys, path), path,
               r"K2GG KX: the stiffness matrix with it is indefinite: -9\.99\d*e\+07 on the DOFs "
               r"it touches .* \(\|K_ij\| <= sqrt\(K_ii K_jj\)\)\?")


def test_a_param_given_twice_with_different_values_is_warned_naming_both(tmp_path, capsys):
    """PARAM,WTMASS,0.5 then PARAM,WTMASS,1.0: the last one was used without a word."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(FRAME + ["PARAM,WTMASS,0.5", "PARAM,WTMASS,1.0",
                                              "PARAM,K6ROT,100.", "PARAM,K6ROT,100."])
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert (f"{path}: PARAM WTMASS is given twice in the bulk data with different values "
            "(0.5, 1.0): the last one, 1.0, is used") in err
    assert "K6ROT" not in err  # the same value twice: nothing to say


def test_a_deck_named_by_a_component_file_reports_the_deck(tmp_path, capsys):
    (tmp_path / "arm.bdf").write_text(HEAD + "\n".join(FRAME + ["CELAS2,30,-1.e6,5,1"]) +
                                      "\nENDDATA\n")
    (tmp_path / "arm.toml").write_text('name = "arm"\nnastran = "arm.bdf"\n')
    assert_bad(run(capsys, tmp_path / "arm.toml"), tmp_path / "arm.bdf", r"CELAS2 30: K must")


@pytest.mark.parametrize("text", ['nastran = "arm.bdf"\nmass = "coupled"\n',
                                  'nastran = { file = "arm.bdf", mass = 3 }\n'])
def test_a_bad_mass_key_over_a_deck_names_the_component_file(tmp_path, capsys, text):
    """It named the deck, which has no such key."""
    (tmp_path / "arm.bdf").write_text(HEAD + "\n".join(FRAME) + "\nENDDATA\n")
    (tmp_path / "arm.toml").write_text('name = "arm"\n' + text)
    assert_bad(run(capsys, tmp_path / "arm.toml"), tmp_path / "arm.toml",
               r'mass must be "deck", "lumped" or "consistent" for a component over a Nastran '
               r"deck, got ('coupled'|3)")


def test_a_missing_set_a_component_file_selects_names_the_component_file(tmp_path, capsys):
    """It named the deck, as though the deck's case control had selected set 42."""
    (tmp_path / "arm.bdf").write_text(HEAD + "\n".join(FRAME) + "\nENDDATA\n")
    (tmp_path / "arm.toml").write_text('name = "arm"\nnastran = { file = "arm.bdf", spc = 42 }\n')
    assert_bad(run(capsys, tmp_path / "arm.toml"), tmp_path / "arm.toml",
               rf"nastran.spc = 42: the deck {re.escape(str(tmp_path / 'arm.bdf'))} has no SPC, "
               "SPC1 or SPCADD 42")


def test_grdset_cp_moves_the_grids_and_pshell_mid2_only_is_read(tmp_path):
    """GRDSET's CP was silently ignored (pyNastran keeps it only as a cross-reference); a
    bending-only PSHELL was 'Singular matrix'."""
    path = tmp_path / "g.bdf"
    path.write_text(HEAD + "\n".join(FRAME + ["GRDSET,,9", "CORD2R,9,,10.,0.,0.,10.,0.,1.",
                                              ",11.,0.,0."]) + "\nENDDATA\n")
    np.testing.assert_allclose(read_component(path).nodes[:5, 0], 10 + 0.25 * np.arange(5))
    plate = tmp_path / "p.bdf"
    plate.write_text(HEAD + "\n".join(edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,,0.01,1"))
                     + "\nENDDATA\n")
    comp = read_component(plate)
    assert comp.n == 18  # w, rx, ry of the six free GRIDs: no membrane, in-plane DOFs removed


# -- Abaqus ------------------------------------------------------------------------------------
BEAM = textwrap.dedent("""\
    *HEADING
    frame
    *NODE
    1, 0.0, 0.0, 0.0
    2, 0.5, 0.0, 0.0
    3, 1.0, 0.0, 0.0
    *ELEMENT, TYPE=B31, ELSET=BARS
    1, 1, 2
    2, 2, 3
    *NSET, NSET=ROOT
    1
    *MATERIAL, NAME=AL
    *ELASTIC
    70e9, 0.33
    *DENSITY
    2700.
    *BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=RECT
    0.02, 0.01
    0., 0., -1.
    *BOUNDARY
    ROOT, ENCASTRE
    """)
GENERAL = ("*BEAM GENERAL SECTION, ELSET=BARS, SECTION=GENERAL, DENSITY=abc\n"
           "1e-4, 2e-9, 0., 3e-9, 4e-9\n0., 0., -1.\n70e9, 26e9")
SHELL = textwrap.dedent("""\
    *NODE
    1, 0., 0., 0.
    2, 1., 0., 0.
    3, 1., 1., 0.
    4, 0., 1., 0.
    *ELEMENT, TYPE=S4, ELSET=PLATE
    1, 1, 2, 3, 4
    *MATERIAL, NAME=AL
    *ELASTIC
    70e9, 0.33
    *DENSITY
    2700.
    *SHELL SECTION, ELSET=PLATE, MATERIAL=AL
    0.01
    *NSET, NSET=ROOT
    1, 2
    *BOUNDARY
    ROOT, ENCASTRE
    """)
ABAQUS = [
    # 'could not convert string to float', no line; a NaN node named by its 0-based index
    ("node-text", BEAM.replace("2, 0.5, 0.0, 0.0", "2, abc, 0.0, 0.0"),
     r"could not convert string to float: ' abc' \(line 5: '2, abc, 0.0, 0.0'\)"),
    ("node-nan", BEAM.replace("3, 1.0, 0.0, 0.0", "3, nan, 0.0, 0.0"),
     r"mesh file 'frame.inp': node 3 has non-finite coordinates"),
    ("equation", BEAM + "*EQUATION\n2\n3, 1, 1., 2, 1, -1.\n", r"\*EQUATION \(line 22\): .*not read"),
    ("mpc", BEAM + "*MPC\nBEAM, 3, 2\n", r"\*MPC \(line 22\)"),
    ("transform", BEAM + "*TRANSFORM, NSET=ROOT, TYPE=C\n0,0,0,0,0,1\n", r"\*TRANSFORM"),
    ("kinematic-coupling", BEAM + "*KINEMATIC COUPLING, REF NODE=3\nROOT, 1, 6\n",
     r"\*KINEMATIC COUPLING"),
    ("rigid-body", BEAM + "*RIGID BODY, REF NODE=3, ELSET=BARS\n", r"\*RIGID BODY"),
    ("nonstructural-mass", BEAM + "*NONSTRUCTURAL MASS, ELSET=BARS, UNITS=MASS PER LENGTH\n5.\n",
     r"\*NONSTRUCTURAL MASS"),
    ("node-cylindrical", BEAM.replace("*NODE\n", "*NODE, SYSTEM=C\n"),
     r"\*NODE \(line 3\): SYSTEM=C"),
    # a second *ELASTIC or *DENSITY replaced the first without a word (f1 24 -> 41 Hz)
    ("elastic-twice", BEAM.replace("*DENSITY", "*ELASTIC\n200e9, 0.3\n*DENSITY"),
     r"\*ELASTIC \(line 15\): material AL already has \*ELASTIC \(line 13\)"),
    ("density-twice", BEAM.replace("2700.\n", "2700.\n*DENSITY\n7800.\n"),
     r"\*DENSITY \(line 17\): material AL already has \*DENSITY \(line 15\)"),
    ("density-two-lines", BEAM.replace("2700.\n", "2700., 20.\n2600., 100.\n"),
     r"\*DENSITY \(line 15\): one line"),
    ("general-density-text",
     BEAM.replace("*BEAM SECTION, ELSET=BARS, MATERIAL=AL, SECTION=RECT\n0.02, 0.01\n"
                  "0., 0., -1.", GENERAL), r"\*BEAM GENERAL SECTION .*DENSITY='abc'"),
    ("nset-missing-node", BEAM.replace("*NSET, NSET=ROOT\n1\n", "*NSET, NSET=ROOT\n1, 77\n"),
     r"a \*NSET names node 77"),
    ("generate-step-0", BEAM.replace("*NSET, NSET=ROOT\n1\n", "*NSET, NSET=ROOT, GENERATE\n"
                                     "1, 3, 0\n"), r"GENERATE line needs .* step >= 1"),
    # a dimension too many was dropped: CIRC 0.01, 0.5 read as a rod where a pipe was meant
    ("circ-two-dimensions", BEAM.replace("SECTION=RECT\n0.02, 0.01", "SECTION=CIRC\n0.01, 0.5"),
     r"\*BEAM SECTION \(line 17\): SECTION=CIRC takes 1 dimension, got 2 \(0.01, 0.5\)"),
    ("rect-three-dimensions", BEAM.replace("0.02, 0.01", "0.02, 0.01, 0.003"),
     r"SECTION=RECT takes 2 dimensions, got 3"),
    # meshio put the first block's elements on the last block's nodes (exit 0, a third of the
    # mass); a planar B21 was a 3-D frame with out-of-plane modes
    ("two-node-blocks", BEAM.replace("3, 1.0, 0.0, 0.0\n", "3, 1.0, 0.0, 0.0\n*NODE\n"
                                     "4, 2.0, 0.0, 0.0\n"),
     r"2 \*NODE blocks \(lines 3, 7\): meshio, which reads the mesh, places the elements"),
    ("planar-beam", BEAM.replace("TYPE=B31", "TYPE=B21"),
     r"\*ELEMENT \(line 7\): TYPE=B21 is a planar, axisymmetric or special element"),
    # a shell 1e5 thick, or offset by 1e4, on a 1 m plate: four 0 Hz modes, ENCASTRE, exit 0
    ("shell-thickness-huge", SHELL.replace("0.01\n", "1.e5\n"),
     r"\*SHELL SECTION \(line 13\): the thickness = 100000 is more than 1000 times the "
     r"component's size 1: check its units"),
    ("shell-offset-huge", SHELL.replace("MATERIAL=AL\n", "MATERIAL=AL, OFFSET=1E6\n"),
     r"\*SHELL SECTION \(line 13\): OFFSET=1E6 times the thickness 0.01 = 10000 is more "
     r"than 1000 times the component's size 1"),
    ("composite-huge", SHELL.replace("MATERIAL=AL\n0.01\n", "COMPOSITE\n2000., 3, AL, 0.\n"),
     r"\*SHELL SECTION \(line 13\): the ply stack's thickness = 2000 is more than 1000"),
]


@pytest.mark.parametrize(("text", "item"), [c[1:] for c in ABAQUS], ids=[c[0] for c in ABAQUS])
def test_malformed_abaqus_deck_is_an_error_naming_the_file_and_keyword(tmp_path, capsys, text,
                                                                       item):
    path = tmp_path / "frame.inp"
    path.write_text(text)
    assert_bad(run(capsys, path), path, item)


def test_an_unknown_abaqus_keyword_is_a_warning_naming_it(tmp_path, capsys):
    path = tmp_path / "frame.inp"
    path.write_text(BEAM + "*STEP\n*FREQUENCY\n4\n*END STEP\n*SOMETHING NEW\n1.\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "*SOMETHING NEW (line 26): *SOMETHING NEW is not read" in err
    assert "STEP" not in err and "FREQUENCY" not in err


BLOCK = textwrap.dedent("""\
    *NODE
    1, 0., 0., 0.
    2, 1., 0., 0.
    3, 1., 1., 0.
    4, 0., 1., 0.
    5, 0., 0., 1.
    6, 1., 0., 1.
    7, 1., 1., 1.
    8, 0., 1., 1.
    *ELEMENT, TYPE=C3D8, ELSET=CUBE
    1, 1, 2, 3, 4, 5, 6, 7, 8
    *MATERIAL, NAME=AL
    *ELASTIC
    70e9, 0.33
    *DENSITY
    2700.
    *SOLID SECTION, ELSET=CUBE, MATERIAL=AL
    """)


@pytest.mark.parametrize(("kind", "what"), [("C3D8", None),
                                            ("C3D8R", "reduced integration with hourglass")])
def test_a_reduced_solid_is_read_as_c3d8_with_a_warning(tmp_path, capsys, kind, what):
    """meshio reads C3D8R as C3D8: the same matrices, so the frequencies are those of the fully
    integrated element, and the warning says so."""
    path = tmp_path / "cube.inp"
    path.write_text(BLOCK.replace("TYPE=C3D8,", f"TYPE={kind},"))
    code, out, err = run(capsys, path)
    assert code == 0, err
    if what is None:
        assert "is read as" not in err
        return
    assert f"{path}: *ELEMENT (line 10): TYPE={kind} is read as C3D8" in err
    assert what in err
    plain = tmp_path / "plain.inp"
    plain.write_text(BLOCK)
    assert read_component(path).K.toarray().tolist() == read_component(plain).K.toarray().tolist()


def test_c3d8i_bricks_take_incompatible_modes_unless_mixed_with_other_bricks(tmp_path, capsys):
    import fe
    from fe.elements.solid import add_solids

    path = tmp_path / "cube.inp"
    path.write_text(BLOCK.replace("TYPE=C3D8,", "TYPE=C3D8I,"))
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "TYPE=C3D8I is read as the brick with Wilson's 9 incompatible modes" in err
    X = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1],
                  [0, 1, 1]], float)
    b = fe.ComponentBuilder("hand", X)
    add_solids(b, None, np.arange(8)[None], "hexahedron", E=70e9, nu=0.33, rho=2700.0,
               incompatible=True)
    np.testing.assert_allclose(read_component(path).K.toarray(), b.build().K.toarray(),
                               rtol=1e-12, atol=1e-3)
    # beside a C3D8 the bricks stay trilinear, and both are warned
    mixed = tmp_path / "mixed.inp"
    nodes = "9, 2., 0., 0.\n10, 2., 1., 0.\n11, 2., 0., 1.\n12, 2., 1., 1.\n*ELEMENT"
    brick = "*ELEMENT, TYPE=C3D8, ELSET=CUBE\n2, 2, 9, 10, 3, 6, 11, 12, 7\n*MATERIAL"
    mixed.write_text(BLOCK.replace("TYPE=C3D8,", "TYPE=C3D8I,").replace("*ELEMENT", nodes, 1)
                     .replace("*MATERIAL", brick))
    code, out, err = run(capsys, mixed)
    assert code == 0, err
    assert "TYPE=C3D8I is read as C3D8 (fully integrated, without incompatible modes" in err


def test_more_modes_than_dofs_with_mass_are_clamped_with_a_warning(tmp_path, capsys):
    """The bending-only plate lumps mass on its six free w DOFs only (Nastran's lumped shell
    mass has no rotary inertia): six finite frequencies. --count 8 gave two ~1e9 Hz modes with
    residual warnings and exit 0; now the six, and a warning saying why."""
    import json

    from scipy.linalg import eigh

    plate = tmp_path / "p.bdf"
    plate.write_text(HEAD + "\n".join(edit(PLATE, "PSHELL,1,1,0.01,1,,1", "PSHELL,1,,0.01,1"))
                     + "\nENDDATA\n")
    comp = read_component(plate)
    massive = np.flatnonzero(abs(comp.M).sum(axis=1))
    assert len(massive) == 6
    code = main(["modes", str(plate), "--count", "8", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    f = np.array(json.loads(out)["frequencies_hz"])
    assert "--count 8 is more than the 6 DOFs that carry mass" in err
    assert "residual" not in err
    # the finite spectrum by static condensation of the massless DOFs, dense
    K, M = comp.K.toarray(), comp.M.toarray()
    o = np.setdiff1d(np.arange(comp.n), massive)
    Kc = K[np.ix_(massive, massive)] - K[np.ix_(massive, o)] @ np.linalg.solve(
        K[np.ix_(o, o)], K[np.ix_(o, massive)])
    w = eigh(Kc, M[np.ix_(massive, massive)], eigvals_only=True)
    np.testing.assert_allclose(f, np.sqrt(np.clip(w, 0, None)) / (2 * np.pi), rtol=1e-8)
    # the same through a system file of that one component
    system = tmp_path / "system.toml"
    system.write_text('name = "plate"\ncomponents = { plate = "p.bdf" }\n')
    code = main(["modes", str(system), "--count", "8", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    r = json.loads(out)
    assert r["dofs_with_mass"] == 6 and len(r["frequencies_hz"]) == 6
    assert "--count 8 is more than the 6 DOFs that carry mass" in err
    assert "residual" not in err
    np.testing.assert_allclose(r["frequencies_hz"], f, rtol=1e-8)


def test_a_deck_whose_every_dof_is_fixed_is_an_error_saying_so(tmp_path, capsys):
    """GRDSET PS = 123456 fixes every GRID: it ended in 'the mass M's largest entry is 0'."""
    path = tmp_path / "fixed.bdf"
    path.write_text(HEAD + "\n".join(FRAME + ["GRDSET,,,,,,,123456"]) + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, r"every DOF of the model is fixed")


def test_an_abaqus_deck_whose_every_node_is_encastre_is_an_error_saying_so(tmp_path, capsys):
    path = tmp_path / "frame.inp"
    path.write_text(BEAM.replace("*NSET, NSET=ROOT\n1\n", "*NSET, NSET=ROOT\n1, 2, 3\n"))
    assert_bad(run(capsys, path), path, r"every DOF of the model is fixed")


def test_an_s3_triangle_is_read_as_kirchhoff_with_a_warning(tmp_path, capsys):
    """Abaqus's S3 is shear-flexible, ours (DKT) is not: a thick plate's frequencies differ."""
    deck = textwrap.dedent("""\
        *NODE
        1, 0., 0., 0.
        2, 1., 0., 0.
        3, 1., 1., 0.
        4, 0., 1., 0.
        *ELEMENT, TYPE=S3, ELSET=PLATE
        1, 1, 2, 3
        2, 1, 3, 4
        *MATERIAL, NAME=AL
        *ELASTIC
        70e9, 0.33
        *DENSITY
        2700.
        *SHELL SECTION, ELSET=PLATE, MATERIAL=AL
        0.01
        """)
    path = tmp_path / "plate.inp"
    path.write_text(deck)
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "TYPE=S3 is read as a Kirchhoff triangle" in err


@pytest.mark.parametrize("nset", ["*NSET, NSET=ROOT, ELSET=FIRST\n",
                                  "*NSET, NSET=ROOT, ELSET\nFIRST\n"])
def test_an_abaqus_node_set_of_an_element_sets_nodes_is_read(tmp_path, capsys, nset):
    """*NSET, ELSET=: the nodes of the element set (ELSET=NAME, or its names as data lines).
    The parameter was ignored: an empty set ('no element uses any node of set'), or the nodes
    silently dropped. The same frame with ROOT = nodes 1, 2 given by label."""
    freqs = []
    for text in (BEAM.replace("*NSET, NSET=ROOT\n1\n", "*NSET, NSET=ROOT\n1, 2\n"),
                 BEAM.replace("*NSET, NSET=ROOT\n1\n", "*ELSET, ELSET=FIRST\n1\n" + nset)):
        path = tmp_path / "frame.inp"
        path.write_text(text)
        code, out, err = run(capsys, path)
        assert code == 0, err
        freqs.append(json.loads(out)["frequencies_hz"])
    assert freqs[0] == freqs[1]


def test_a_dmig_mass_coupling_that_makes_m_indefinite_is_an_error(tmp_path, capsys):
    """An M2GG term of 10 between two diagonal terms of 1 (every diagonal positive, M
    indefinite): a spurious 1.06 Hz mode and a lost negative eigenvalue, exit 0 (fuzz round
    12); the same coupling within the bound (|M_ij| <= sqrt(M_ii M_jj)) reads."""
    dmig = ["DMIG,MX,0,6,1,2", "DMIG,MX,5,2,,5,2,1.", "DMIG,MX,5,2,,4,2,{c}",
            "DMIG,MX,4,2,,4,2,1."]
    path = tmp_path / "deck.bdf"
    head = HEAD.replace("SPC = 1\n", "SPC = 1\nM2GG = MX\n")
    path.write_text(head + "\n".join(FRAME + [d.format(c="10.") for d in dmig]) + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, r"M2GG MX: the mass matrix with it is indefinite: "
                                        r"-8\.9\d* on the DOFs it touches .* of GRID [45]")
    path.write_text(head + "\n".join(FRAME + [d.format(c="0.5") for d in dmig]) + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err


@pytest.mark.parametrize(("coefficient", "bad"), [("1.e-8", True), ("1.e-5", True),
                                                   ("1.e-3", False)])
def test_an_mpc_whose_dependent_coefficient_is_tiny_is_an_error(tmp_path, capsys, coefficient,
                                                                 bad):
    """``u5z = 1e8 u4z``: the stiffness through GRID 5 grows by 1e16 and a clamped beam's modes
    were lost, six listed as rigid-body modes, exit 0 (fuzz round 12); at 1e-3 the modes are
    those of the constraint (u4z about 0: the beam with GRID 4 held in z)."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", "SPC = 1\nMPC = 2\n") + "\n".join(
        FRAME + [f"MPC,2,5,3,{coefficient},4,3,-1."]) + "\nENDDATA\n")
    if bad:
        assert_bad(run(capsys, path), path, r"MPC 2: the dependent \(first\) coefficient .* of "
                                            r"component 3 of GRID 5 is .* make the term of the "
                                            r"largest coefficient the first")
        return
    code, out, err = run(capsys, path)
    assert code == 0, err
    held = tmp_path / "held.bdf"
    held.write_text(HEAD + "\n".join(FRAME + ["SPC1,1,3,4"]) + "\nENDDATA\n")
    assert main(["modes", str(held), "--count", "4", "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)["frequencies_hz"]
    np.testing.assert_allclose(json.loads(out)["frequencies_hz"], ref, rtol=2e-3)


def test_an_spc1_thru_range_over_missing_grids_leaves_them_out_as_nastran(tmp_path, capsys):
    """MSC's SPC1: in the THRU form the GRIDs of the range need not all exist (gaps in the
    numbering are common); those that do not are left out with a warning (the deck had been
    refused: 'GRID 2 does not exist'). A missing GRID listed on its own is still an error."""
    odd = [ln.replace("GRID,2,", "GRID,12,").replace(",2,3,0.,0.,1.", ",12,3,0.,0.,1.")
           .replace("CBAR,1,1,1,2,", "CBAR,1,1,1,12,") for ln in FRAME]
    ref = tmp_path / "ref.bdf"
    ref.write_text(HEAD + "\n".join(odd) + "\nENDDATA\n")
    assert main(["modes", str(ref), "--count", "4", "--json"]) == 0
    clamped = json.loads(capsys.readouterr().out)["frequencies_hz"]
    path = tmp_path / "thru.bdf"
    path.write_text(HEAD + "\n".join(edit(odd, "SPC1,1,123456,1", "SPC1,1,123456,1,THRU,3"))
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "SPC1 1: GRIDs 2 of its THRU range do not exist: left out" in err, err
    # grid 3 is in the range and exists: held too (the beam clamped at 1, its GRID 3 held)
    held = tmp_path / "held.bdf"
    held.write_text(HEAD + "\n".join(odd + ["SPC1,1,123456,3"]) + "\nENDDATA\n")
    assert main(["modes", str(held), "--count", "4", "--json"]) == 0
    np.testing.assert_allclose(json.loads(out)["frequencies_hz"],
                               json.loads(capsys.readouterr().out)["frequencies_hz"], rtol=1e-12)
    assert clamped[0] < json.loads(out)["frequencies_hz"][0]
    path.write_text(HEAD + "\n".join(edit(odd, "SPC1,1,123456,1", "SPC1,1,123456,1,2"))
                    + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, r"SPC1 1: GRID 2 does not exist")


def test_enddata_in_an_include_file_with_cards_after_it_is_warned(tmp_path, capsys):
    """pyNastran, as Nastran, reads nothing after ENDDATA, in an INCLUDE file too: a CONM2
    after the INCLUDE statement was dropped without a word (fuzz round 12)."""
    (tmp_path / "end.bdf").write_text("ENDDATA\n")
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(FRAME + ["INCLUDE 'end.bdf'", "CONM2,20,5,,1."])
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "INCLUDE end.bdf holds ENDDATA (its line 1): nothing after it is read" in err, err
    path.write_text(HEAD + "\n".join(FRAME + ["CONM2,20,5,,1.", "INCLUDE 'end.bdf'"]) + "\n")
    code, out, err = run(capsys, path)
    assert code == 0 and "holds ENDDATA" not in err, err


@pytest.mark.parametrize(("command", "said"), [
    ("MPC = abc", r"case control 'MPC = abc': 'ABC' is not an integer \(a set ID must be an "
                  r"integer >= 1\)"),
    ("K2GG = abc*KX", r"case control: pyNastran cannot read a command: ValueError: .*'ABC'")])
def test_a_case_control_value_pynastran_cannot_read_names_the_command(tmp_path, capsys, command,
                                                                      said):
    """pyNastran's message had its line cut off ('... is not an integer; line:')."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", f"SPC = 1\n{command}\n") + "\n".join(FRAME)
                    + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, said)


def test_the_first_subcases_spc_set_is_used_and_a_later_ones_is_warned_of(tmp_path, capsys):
    """A first subcase without SPC (and none above the subcases) has none, whatever a later
    subcase selects: SUBCASE 2's SPC had clamped the model silently (fuzz round 12). A free
    line of lumped bars has five rigid-body modes (no inertia about its axis), said so."""
    path = tmp_path / "deck.bdf"
    path.write_text("SOL 103\nCEND\nSUBCASE 1\n  METHOD = 1\nSUBCASE 2\n  SPC = 1\nBEGIN BULK\n"
                    + "\n".join(FRAME) + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "the subcases select different SPC sets (none, 1); the first subcase's, none, is " \
           "used" in err, err
    report = json.loads(out)
    assert report["rigid_body_modes"] == report["expected_rigid_body_modes"] == 5
    assert "1 rigid-body motion(s) of the free component carry no mass" in err, err
    assert "mechanism" not in err, err
    np.testing.assert_array_equal(report["frequencies_hz"][:5], 0.0)


def test_an_infinite_mpc_coefficient_is_named(tmp_path, capsys):
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", "SPC = 1\nMPC = 2\n") + "\n".join(
        FRAME + ["MPC,2,5,3,1.,4,3,inf"]) + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, r"MPC 2: coefficient inf of component 3 of GRID 4 must "
                                        r"be a finite number")


def test_two_mass_keys_of_a_component_file_over_a_deck_that_differ_are_an_error(tmp_path,
                                                                                capsys):
    """``mass = "consistent"`` beside ``nastran = { mass = "lumped" }``: the table's won,
    silently (fuzz round 12); the same value twice reads."""
    (tmp_path / "beam.bdf").write_text(HEAD + "\n".join(FRAME) + "\nENDDATA\n")
    toml = tmp_path / "c.toml"
    toml.write_text('nastran = { file = "beam.bdf", mass = "lumped" }\nmass = "consistent"\n')
    assert_bad(run(capsys, toml), toml, r"mass = 'consistent' and nastran.mass = 'lumped' "
                                        r"differ: give the mass formulation once")
    toml.write_text('nastran = { file = "beam.bdf", mass = "lumped" }\nmass = "lumped"\n')
    assert run(capsys, toml)[0] == 0


def test_a_set_selected_twice_in_one_section_is_warned_naming_both(tmp_path, capsys):
    """pyNastran keeps the last of two SPC commands in one section, silently (fuzz round 12):
    a warning names both and the one used."""
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", "SPC = 1\nSPC = 2\n") + "\n".join(
        FRAME + ["SPC1,2,123456,2"]) + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err
    assert "the case control gives SPC twice above the subcases (1, then 2): the last, 2, is " \
           "used" in err, err


def test_review_a_thru_range_of_another_card_and_an_include_named_alike(tmp_path, capsys):
    """(Review of fuzz round 12's fixes.) Another card's THRU range (an SPC1 of a set never
    selected) excused a GRID listed on its own; an INCLUDE of 'legend.bdf' was taken for one of
    'end.bdf', and its ENDDATA warned of while every card was read."""
    odd = [ln for ln in FRAME if not ln.startswith(("GRID,3,", "CBAR,2,", "CBAR,3,"))]
    odd += ["CBAR,2,1,2,4,0.,0.,1.", "CBAR,3,1,4,5,0.,0.,1."]  # (no GRID 3)
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD + "\n".join(odd + ["SPC1,1,123456,1,3", "SPC1,2,3,1,THRU,5"])
                    + "\nENDDATA\n")
    assert_bad(run(capsys, path), path, r"SPC1 1: GRID 3 does not exist")
    (tmp_path / "legend.bdf").write_text("CONM2,20,5,,1.\n")
    (tmp_path / "end.bdf").write_text("CONM2,21,4,,1.\nENDDATA\n")
    path.write_text(HEAD + "\n".join(FRAME + ["INCLUDE 'legend.bdf'", "CONM2,22,3,,1.",
                                              "INCLUDE 'end.bdf'"]) + "\n")
    code, out, err = run(capsys, path)
    assert code == 0 and "holds ENDDATA" not in err, err
    assert json.loads(out)["mass"] == pytest.approx(0.27 + 3.0, rel=1e-9)


@pytest.mark.parametrize("unit", [1.0, 1e-3])
def test_review_the_mpc_ratio_of_a_rotation_on_translations_is_unit_free(tmp_path, capsys,
                                                                          unit):
    """A rotation tied to the slope between two GRIDs 25 um apart, ry5 = (u5z - u4z) / d:
    refused in metres (1 / d = 4e4 over the 1e4 limit, times a size floored at 1), read in
    millimetres: the limit is over the model's size for such a ratio."""
    d = 25e-6 / unit
    lines = ["MAT1,1,1.7e11,,0.22,2330.", f"PBAR,1,1,{4e-10 / unit**2},{1e-20 / unit**4},"
             f"{1e-20 / unit**4},{2e-20 / unit**4}", "SPC1,1,123456,1",
             *[f"GRID,{i + 1},,{i * d!r},0.,0." for i in range(5)],
             *[f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1." for i in range(4)],
             f"MPC,2,5,5,1.,5,3,{1 / d!r}", f",,4,3,{-1 / d!r}"]
    path = tmp_path / "deck.bdf"
    path.write_text(HEAD.replace("SPC = 1\n", "SPC = 1\nMPC = 2\n") + "\n".join(lines)
                    + "\nENDDATA\n")
    code, out, err = run(capsys, path)
    assert code == 0, err


@pytest.mark.parametrize("cell", ["CHEXA20", "CPENTA15"])
def test_a_quadratic_solid_without_rho_carries_no_mass_not_nan(tmp_path, cell):
    """A MAT1 without RHO (every Mecway solid deck; MSC runs them) under a CHEXA20 or a
    CPENTA15: their HRZ lumping divided 0 by 0 and the deck was refused, 'non-finite matrix
    entries' (f06 round 15). The solid is massless; a CONM2 of 1 on a corner then vibrates at
    the frequencies of the stiffness condensed onto that corner."""
    if cell == "CHEXA20":
        X = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1),
             (0, 1, 1)]
        edges = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (1, 5), (2, 6), (3, 7), (4, 5),
                 (5, 6), (6, 7), (7, 4)]
        base = [1, 2, 3, 4, 9, 10, 11, 12]
    else:
        X = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1)]
        edges = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 4), (2, 5), (3, 4), (4, 5), (5, 3)]
        base = [1, 2, 3, 7, 8, 9]
    X = np.array(X, float)
    top = len(X)  # (the last corner, on the top face: the CONM2's GRID)
    X = np.vstack([X, [(X[a] + X[b]) / 2 for a, b in edges]])
    ids = list(range(1, len(X) + 1))
    card = f"{cell.rstrip('0123456789')},1,1," + ",".join(map(str, ids[:6])) + "".join(
        "\n," + ",".join(map(str, ids[k:k + 8])) for k in range(6, len(ids), 8))
    bulk = [*(f"GRID,{i},,{x},{y},{z}" for i, (x, y, z) in zip(ids, X, strict=True)),
            "MAT1,1,100.,,0.3", "PSOLID,1,1", card,
            *(f"SPC1,1,123,{g}" for g in base), f"CONM2,100,{top},,1.0"]
    p = tmp_path / "s.bdf"
    p.write_text(HEAD + "\n".join(bulk) + "\nENDDATA\n")
    c = read_component(p)
    assert np.all(np.isfinite(c.M.data)) and c.mass_properties()["mass"] == pytest.approx(1.0)
    K = c.K.toarray()
    m = [c.dof(top - 1, d) for d in ("ux", "uy", "uz")]
    o = [i for i in range(c.n) if i not in m]
    Kc = K[np.ix_(m, m)] - K[np.ix_(m, o)] @ np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, m)])
    expected = np.sqrt(np.sort(np.linalg.eigvalsh(Kc))) / (2 * np.pi)
    from reduction.eigen import modes

    np.testing.assert_allclose(modes(c.K, c.M, 3).frequencies_hz, expected, rtol=1e-8)


def test_a_bad_solid_is_named_by_its_own_element_id(tmp_path, capsys):
    """A mis-numbered CHEXA 9 beside a good CHEXA 5 was reported as 'CHEXA 5 (PSOLID 1): ...
    first is cell 1 of the block'; a CHEXA20 whose mid-side grids fold it exactly ended in
    scikit-fem's 'Zero Jacobian determinant', exit 3 (fuzz round 19)."""
    cube = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1),
            (0, 1, 1)]
    grids = [f"GRID,{i + 1},,{x}.,{y}.,{z}." for i, (x, y, z) in enumerate(cube)]
    grids += [f"GRID,{i + 11},,{x + 2}.,{y}.,{z}." for i, (x, y, z) in enumerate(cube)]
    bulk = [MAT, "PSOLID,1,1", *grids, "CHEXA,5,1,1,2,3,4,5,6\n,7,8",
            "CHEXA,9,1,11,12,14,13,15,16\n,17,18", "SPC1,1,123,1,2,3,4"]
    p = tmp_path / "h.bdf"
    p.write_text(HEAD + "\n".join(bulk) + "\nENDDATA\n")
    assert_bad(run(capsys, p), p, r"CHEXA \(PSOLID 1\): 1 degenerate or mis-numbered "
                                  r"hexahedron cell\(s\), element 9 ")
    X = np.array(cube, float)
    edges = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5),
             (2, 6), (3, 7)]  # VTK's mid-side order: the top edges before the vertical ones
    X = np.vstack([X, [(X[a] + X[b]) / 2 for a, b in edges]])
    bulk = [MAT, "PSOLID,1,1", *(f"GRID,{i + 1},,{x},{y},{z}" for i, (x, y, z) in enumerate(X)),
            "CHEXA,3,1,1,2,3,4,5,6\n,7,8,9,10,11,12,13,14\n,15,16,17,18,19,20",
            "SPC1,1,123,1,2,3,4"]
    p = tmp_path / "h20.bdf"
    p.write_text(HEAD + "\n".join(bulk) + "\nENDDATA\n")
    assert_bad(run(capsys, p), p, r"curved hexahedron20 cell\(s\) fold or degenerate inside "
                                  r".*element 3 ")


def test_a_header_comment_mentioning_pynastran_is_a_comment(tmp_path, capsys):
    """'$ pyNastran models/bar3truss ...' before SOL was taken for one of pyNastran's own
    '$ pyNastran: key=value' markers ('unrecognized pyNastran marker'), where Nastran reads a
    comment (f06 round 17)."""
    p = tmp_path / "c.bdf"
    p.write_text("$ pyNastran models/bar3truss/vared_bar3.bdf, filled in\n" + HEAD
                 + "\n".join(FRAME) + "\nENDDATA\n")
    code, out, err = run(capsys, p)
    assert code == 0, err


def test_a_case_control_command_before_cend_names_the_deck_not_its_component_file(tmp_path,
                                                                                   capsys):
    """Read through a component file, the error named 'fore.toml' for a line of fore.bdf."""
    (tmp_path / "deck.bdf").write_text("SOL 103\nSPC = 1\nCEND\nSPC = 1\nBEGIN BULK\n"
                                       + "\n".join(FRAME) + "\nENDDATA\n")
    (tmp_path / "frame.toml").write_text('name = "frame"\nnastran = "deck.bdf"\n')
    code, out, err = run(capsys, tmp_path / "frame.toml")
    assert code == 2 and f"{tmp_path / 'deck.bdf'}: 'SPC = 1' is a case control command" in err, \
        err


def test_a_connection_on_a_grid_only_a_rigid_element_makes_dependent_is_named_so(tmp_path):
    """GRID 99, a dependent GRID of an RBE2 and of no element, is left out of the component
    (a spider leg's free end); a [[connection]] on it read 'no element uses it' (fuzz round
    24), which says nothing of the RBE2. The message now names it and what to do."""
    (tmp_path / "d.bdf").write_text(
        "SOL 103\nCEND\nBEGIN BULK\nMAT1,1,70.E9,,0.33,2700.\nPBAR,10,1,1.E-4,1.E-9,2.E-9,2.E-9\n"
        "GRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,2.,0.,0.\nGRID,99,,-0.5,0.,0.\n"
        "CBAR,1,10,1,2,0.,1.,0.\nCBAR,2,10,2,3,0.,1.,0.\nRBE2,5000,1,123456,99\nENDDATA\n")
    (tmp_path / "d.toml").write_text('name = "d"\nnastran = "d.bdf"\n[[connection]]\n'
                                     'name = "c"\ngrid = 99\n')
    from fe import ModelError

    with pytest.raises(ModelError) as e:
        read_component(tmp_path / "d.toml")
    msg = str(e.value)
    assert "grid 99: no element uses it (it is only a dependent GRID of RBE2 5000" in msg, msg
    assert "connect at the rigid element's independent GRID" in msg
