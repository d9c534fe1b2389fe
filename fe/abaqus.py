"""Components from an Abaqus input file: the mesh through meshio, the properties from the deck.

A component file may say ``abaqus = "model.inp"`` instead of ``mesh`` and element blocks::

    name = "frame"
    abaqus = "frame.inp"          # relative to this file
    [[connection]]                # the node-based blocks of any component; nodes by label
    name = "root"
    grid = 1                      # the Abaqus node label

and ``epa modes frame.inp`` reads such a deck directly. The mesh (nodes, elements, ``*NSET``,
``*ELSET``) is read by meshio (``fe.io.read_mesh``); meshio has no properties and the maintained
Abaqus readers we know of (pyNastran's converter: only RECT and PIPE beams, asserts on the rest)
do not cover the sections below, so this module reads these keywords itself:

``*MATERIAL, NAME=`` with ``*ELASTIC`` (``TYPE=LAMINA``: ``E1, E2, nu12, G12, G13, G23``, or
``TYPE=ENGINEERING CONSTANTS``, for shell plies; ``TYPE=ISOTROPIC``: ``E, nu``; a blank nu is 0, the
beams' G then ``E / (2 (1 + nu))``; for solids ``ENGINEERING CONSTANTS``, ``ORTHOTROPIC`` and
``ANISOTROPIC``, in the ``*SOLID SECTION``'s ``ORIENTATION``) and ``*DENSITY`` (``rho``).

``*SOLID SECTION, ELSET=, MATERIAL=``: solid elements (C3D4, C3D10, C3D8, C3D20, C3D6, C3D15).

``*SHELL SECTION, ELSET=, MATERIAL=`` (first data value: the thickness) and ``*SHELL GENERAL
SECTION`` (the same for a homogeneous section): S3, S4, S4R (S3 as a Kirchhoff triangle, with a
warning: Abaqus's is shear-flexible). ``OFFSET`` (SPOS, SNEG or a fraction of the thickness:
the nodes lie ``OFFSET t`` along the normal from the mid-surface) joins the mid-surface to the
nodes by rigid links; ``COMPOSITE``: a ply a data line (``thickness, points, material,
angle``, bottom to top; ``SYMMETRIC``: the bottom half, mirrored about the mid-surface), the angle from Abaqus's default local 1-direction (global x projected
on the shell, or the 1-axis of the section's ``ORIENTATION``, a rectangular ``*ORIENTATION``
by coordinates, turned by its additional rotation about the normal), classical lamination
theory as for a Nastran PCOMP.

``*BEAM SECTION, ELSET=, MATERIAL=, SECTION=`` (2-node beams: B31, B31H): first data line the
dimensions, second (optional) the first section axis ``n1`` (default ``(0, 0, -1)``, as
Abaqus). With the local 1-2 axes of the section (``n1``, ``n2 = t x n1``), this component's
local ``y = n1``, ``z = n2``, ``Iy = I11 = int x2^2 dA``, ``Iz = I22``:

- ``RECT``: ``a`` (along 1), ``b`` (along 2): ``A = ab``, ``I11 = a b^3/12``, ``I22 = b a^3/12``,
  ``J = p q^3 [1/3 - (64/pi^5)(q/p) sum_{n odd} tanh(n pi p / 2q) / n^5]``, ``p >= q`` the sides.
- ``CIRC``: ``r``: ``A = pi r^2``, ``I11 = I22 = pi r^4/4``, ``J = pi r^4/2``.
- ``PIPE``, ``THICK PIPE``: ``r`` (outside radius), ``t``: the exact annulus, ``J = I11 + I22``.
- ``BOX``: ``a, b, t1, t2, t3, t4`` (outside width along 1, height along 2; walls counter-
  clockwise from the +1 side): exact rectangle differences for ``A``, ``I11``, ``I22``; Bredt's
  ``J = 4 A_m^2 / sum(l_i / t_i)`` on the mid-line.
- ``I``: ``l, h, b1, b2, t1, t2, t3`` (``l`` from the node to the bottom, height ``h``, bottom and
  top flange widths and thicknesses, web thickness): exact rectangle sums,
  ``J = (b1 t1^3 + b2 t2^3 + (h - t1 - t2) t3^3)/3``; ``l`` must put the node at the centroid.

A section whose centroid is not at the beam node (an unsymmetric box, an I with ``l`` off the
centroid) is an error: these beams carry no offsets.

The beams' mass follows ``LUMPED=`` (``YES``, Abaqus/Standard's default for B31 in a frequency
extraction: half the element's ``rho A L`` on each node's translations and the section's own
rotary inertia ``rho I L / 2``, as ``mass = "lumped"``; Abaqus's own lumped rotary terms are not
checked against Abaqus; ``NO``: the consistent mass).

``*BEAM GENERAL SECTION, ELSET=, SECTION=GENERAL, DENSITY=``: data ``A, I11, I12, I22, J``,
then ``n1``, then ``E, G``; ``I12`` must be 0 or blank (give the principal axes). With ``SECTION=`` one
of the library sections above, the dimensions replace the first line.

``*BOUNDARY`` lines ``node or nset, first DOF[, last DOF[, 0]]`` or ``node or nset, ENCASTRE |
PINNED`` become supports (a nonzero prescribed value is an error) if the first ``*FREQUENCY``
step sees them: the model data's, those of the general steps before it and its own, ``OP=NEW``
removing those before it (:func:`frequency_boundaries`); those of perturbation steps before it
and of every step after it are left out, with a warning.
``*PART``/``*INSTANCE`` assemblies and ``*INCLUDE`` are errors: write the input file flat.
Set names are case-insensitive, as Abaqus's (``Part1`` and ``PART1`` are one set).

Data-line fields keep their positions: a blank field is Abaqus's blank, 0 (a dimension, an
``I12``, a direction cosine, ``nu``), and a blank that must be a value (``E``, the density, a
shell's thickness) is an error. A keyword line ending in a comma goes on on the next line.
Element lines meshio misreads are errors: B32, B33 (meshio takes B33 for a 3-node line), a B31
orientation node (give ``n1`` on the section's second line) and nodal normals after ``x, y, z``.

Every other keyword is one of :data:`NO_EFFECT_KEYWORDS` (steps, loads, output: ignored), one of
:data:`CHANGING_KEYWORDS` (``*EQUATION``, ``*MPC``, ``*TRANSFORM``, ``*RIGID BODY``, ``*MASS``,
...: an error, never silently dropped) or a warning naming it. ``*NODE, SYSTEM=C`` (or ``S``)
is an error: the coordinates are read as x, y, z.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from . import sections
from .checks import model_size, oversize
from .component import Component, ModelError, is_file

ABAQUS_KEYS = ("abaqus",)
LIBRARY = ("RECT", "CIRC", "PIPE", "THICK PIPE", "BOX", "I")
READ_KEYWORDS = {
    "HEADING", "NODE", "ELEMENT", "NSET", "ELSET", "MATERIAL", "ELASTIC", "DENSITY",
    "SOLID SECTION", "SHELL SECTION", "SHELL GENERAL SECTION", "BEAM SECTION",
    "BEAM GENERAL SECTION", "BOUNDARY"}
# keywords with no part in the stiffness or mass of a modal model (steps, loads, output, the
# material data of other analyses)
NO_EFFECT_KEYWORDS = {
    "STEP", "END STEP", "FREQUENCY", "STATIC", "BUCKLE", "STEADY STATE DYNAMICS", "MODAL DYNAMIC",
    "OUTPUT", "NODE OUTPUT", "ELEMENT OUTPUT", "ENERGY OUTPUT", "NODE PRINT", "EL PRINT",
    "NODE FILE", "EL FILE", "ENERGY PRINT", "FILE FORMAT", "RESTART", "PREPRINT", "MONITOR",
    "CLOAD", "DLOAD", "DSLOAD", "AMPLITUDE", "SURFACE", "INITIAL CONDITIONS", "TEMPERATURE",
    "EXPANSION", "DAMPING", "MODAL DAMPING", "PLASTIC", "CONDUCTIVITY", "SPECIFIC HEAT",
    "PHYSICAL CONSTANTS", "ORIENTATION"}  # ORIENTATION: material axes, nothing for isotropy
# keywords that change the stiffness, the mass or the DOFs, and that this reader does not read:
# dropping them silently gave a different model with exit 0
CHANGING_KEYWORDS = {
    "EQUATION", "MPC", "TRANSFORM", "KINEMATIC COUPLING", "COUPLING", "KINEMATIC",
    "DISTRIBUTING", "DISTRIBUTING COUPLING", "RIGID BODY", "TIE", "NONSTRUCTURAL MASS", "MASS",
    "ROTARY INERTIA", "SPRING", "CONNECTOR SECTION", "CONNECTOR BEHAVIOR", "CONNECTOR ELASTICITY",
    "SYSTEM", "NODAL THICKNESS", "TRANSVERSE SHEAR STIFFNESS", "BEAM ADDED INERTIA", "NORMAL",
    "SECTION CONTROLS", "CONTACT PAIR", "CONTACT", "SURFACE INTERACTION", "GAP",
    "MATRIX INPUT", "MATRIX ASSEMBLE", "SUBSTRUCTURE", "USER ELEMENT", "UEL PROPERTY",
    "HYPERELASTIC", "VISCOELASTIC", "FLUID PROPERTY", "MEMBRANE SECTION", "TRUSS SECTION",
    "SURFACE SECTION", "GASKET SECTION", "COHESIVE SECTION", "ELEMENT PROPERTIES",
    "CENTROID", "PRE-TENSION SECTION"}


# -- entry points ----------------------------------------------------------------------------------
def abaqus_component(spec: dict, base_dir, source: str = "<code>") -> Component:
    """Build the :class:`fe.Component` of a spec with ``abaqus = "model.inp"`` (module text)."""
    from .io import _Build, read_mesh

    name_file = spec.get("abaqus")
    if not isinstance(name_file, str) or not name_file:
        raise ModelError(f"{source}: abaqus must name an .inp file, got {name_file!r}")
    for kind in ("mesh", "matrices", "rigid", "nastran"):
        if kind in spec:
            raise ModelError(f"{source}: give abaqus = \"file.inp\" or {kind!r}, not both")
    path = Path(base_dir) / name_file
    if not is_file(path):
        raise ModelError(f"{source}: abaqus file {name_file!r} not found (looked for "
                         f"{path.resolve()})")
    deck = read_deck(path)
    mesh = read_mesh(name_file, base_dir, source)
    where = str(path)
    warnings = check_keywords(deck, where)
    blocks = deck_blocks(deck, mesh, where)
    warnings += blocks.pop("warnings")
    labels = blocks.pop("labels")
    full = {k: v for k, v in spec.items() if k != "abaqus"}
    full.setdefault("name", path.stem)
    full["materials"] = {**blocks["materials"], **full.get("materials", {})}
    for kind in ("beam", "shell", "solid", "support"):
        mine = full.get(kind, [])
        full[kind] = blocks[kind] + (mine if isinstance(mine, list) else [mine])
        if not full[kind]:
            del full[kind]
    if not any(k in full for k in ("beam", "shell", "solid")):
        raise ModelError(f"{where}: no *BEAM SECTION, *BEAM GENERAL SECTION, *SHELL SECTION "
                         "or *SOLID SECTION: the deck gives its elements no properties")
    name = str(full["name"])
    build = _Build(full, mesh, name, source)
    build.labels = {k: [v if source == where else f"{v[:-1]} of {name_file})" for v in names]
                    for k, names in labels.items()}
    ids, _ = read_inp_nodes(path, deck)  # (the deck read above: not parsed again)
    if len(ids) == len(build.b.nodes):
        build.b.node_ids = ids  # node labels: grid = label, "component.grid:label"
    comp = build.run()
    comp.notes.setdefault("warnings", []).extend(warnings)
    return comp


def check_keywords(deck, path) -> list[str]:
    """Every keyword is read, has no part in a modal model, or changes the model and is an
    error; any other keyword is a warning naming it (it is not read). Returns the warnings."""
    unknown: dict[str, Keyword] = {}
    for kw in deck:
        if kw.name in CHANGING_KEYWORDS:
            raise ModelError(f"{kw.label(path)}: *{kw.name} is not read, and it changes the "
                             "stiffness, the mass or the DOFs of the model (the keywords read "
                             "are listed in fe/abaqus.py and the README)")
        t = kw.params.get("TYPE", "").upper()
        if kw.name == "ELEMENT" and _PLANAR_ELEMENT.fullmatch(t):
            raise ModelError(f"{kw.label(path)}: TYPE={t} is a planar, axisymmetric or special "
                             "element (membrane, rigid, continuum shell, heat transfer), not "
                             "read (3-D beams B31, shells S3/S4/S4R and solids C3D* are)")
        if kw.name == "NODE" and kw.params.get("SYSTEM", "R").upper() != "R":
            # cylindrical or spherical coordinates were read as x, y, z
            raise ModelError(f"{kw.label(path)}: SYSTEM={kw.params['SYSTEM']}: only rectangular "
                             "node coordinates (SYSTEM=R) are read")
        if kw.name == "ELEMENT" and t in ("B32", "B32H"):  # (meshio reads them as line3)
            raise ModelError(f"{kw.label(path)}: TYPE={t} (a 3-node quadratic beam) is not read: "
                             "the beams read are the 2-node B31, B31H")
        if kw.name not in READ_KEYWORDS | NO_EFFECT_KEYWORDS:
            unknown.setdefault(kw.name, kw)
    return [f"{kw.label(path)}: *{name} is not read (if it changes the stiffness or the mass, "
            "the model here differs)" for name, kw in unknown.items()] + \
        _solid_variant_warnings(deck, path) + _triangle_warnings(deck, path) + \
        _shell_variant_warnings(deck, path) + _unread_parameters(deck, path)


# the parameters read of each section keyword (the others are warned of: FOO=1 or ROTARY
# INERTIA=ISOTROPIC were taken without a word, fuzz round 17)
SECTION_PARAMETERS = {
    "SOLID SECTION": {"ELSET", "MATERIAL", "ORIENTATION"},
    "SHELL SECTION": {"ELSET", "MATERIAL", "COMPOSITE", "SYMMETRIC", "ORIENTATION", "OFFSET"},
    "SHELL GENERAL SECTION": {"ELSET", "MATERIAL", "COMPOSITE", "SYMMETRIC", "ORIENTATION",
                              "OFFSET"},
    "BEAM SECTION": {"ELSET", "MATERIAL", "SECTION", "LUMPED"},
    "BEAM GENERAL SECTION": {"ELSET", "SECTION", "DENSITY", "LUMPED"},
}


def _unread_parameters(deck, path) -> list[str]:
    """A warning for each parameter of a section keyword that is not read."""
    out = []
    for kw in deck:
        known = SECTION_PARAMETERS.get(kw.name)
        extra = [k for k in kw.params if known is not None and k not in known]
        if extra:
            shown = ", ".join(f"{k}={kw.params[k]}" if kw.params[k] else k for k in extra)
            out.append(f"{kw.label(path)}: {shown}: not read (the section is built from the "
                       f"parameters {', '.join(sorted(known))} and its data lines)")
    return out


# shells read as another element: what the letters change that the element read has not
_SHELL_VARIANTS = {"S4R5": "S4R (Abaqus's S4R5 is a thin shell with 5 DOFs at its nodes)",
                   "S4RS": "S4R (Abaqus's S4RS is its small-strain variant)",
                   "S3RS": "S3R, a Kirchhoff triangle (Abaqus's S3RS is its small-strain "
                           "variant)",
                   "S4T": "S4 (without temperature DOFs)"}


def _shell_variant_warnings(deck, path) -> list[str]:
    """Shell types read as a nearby one (S3RS, S4R5, S4RS, S4T), each with a warning."""
    out = []
    for kw in deck:
        t = kw.params.get("TYPE", "").upper() if kw.name == "ELEMENT" else ""
        if t in _SHELL_VARIANTS:
            out.append(f"{kw.label(path)}: TYPE={t} is read as {_SHELL_VARIANTS[t]}")
    return out


def _triangle_warnings(deck, path) -> list[str]:
    """S3/S3R are read as this project's Kirchhoff triangle (DKT bending: no transverse shear
    flexibility), where Abaqus's are shear-flexible: a thick plate's frequencies come out higher
    (3% at t/a = 0.1, 0.03% at 0.01); S4/S4R (MITC4) are shear-flexible as Abaqus's."""
    for kw in deck:
        t = kw.params.get("TYPE", "").upper() if kw.name == "ELEMENT" else ""
        if t in ("S3", "S3R"):
            return [f"{kw.label(path)}: TYPE={t} is read as a Kirchhoff triangle (DKT: no "
                    "transverse shear flexibility; Abaqus's S3 has it): a thick shell's "
                    "frequencies come out higher (about 3% at thickness/span 0.1, 0.03% at "
                    "0.01); S4/S4R quads are shear-flexible"]
    return []


# what an Abaqus solid's letters after C3Dn change, which the element read here has not
SOLID_LETTERS = {"R": "reduced integration with hourglass control",
                 "I": "incompatible modes (softer in bending)", "H": "the hybrid formulation",
                 "M": "the modified formulation", "T": "temperature DOFs"}


def incompatible_bricks(deck) -> bool:
    """Every 8-node brick of the input a C3D8I (and at least one): the [[solid]] blocks then
    take the bricks with incompatible modes (a mix of C3D8 and C3D8I stays trilinear, warned)."""
    types = {kw.params.get("TYPE", "").upper() for kw in deck if kw.name == "ELEMENT"}
    bricks = {t for t in types if re.fullmatch(r"C3D8[A-Z]*", t)}
    return bool(bricks) and bricks == {"C3D8I"}


def _solid_variant_warnings(deck, path) -> list[str]:
    """A warning for each solid element type that meshio reads as its plain, fully integrated
    ``C3Dn`` (C3D8R, and C3D8I beside other bricks, as C3D8): the stiffness, so the
    frequencies, differ from Abaqus's, most for coarse meshes in bending. C3D8I alone: read as
    the brick with Wilson's incompatible modes, said in a note."""
    seen: dict[str, tuple] = {}  # type -> (its first *ELEMENT, plain type, letters)
    for kw in deck:
        t = kw.params.get("TYPE", "").upper() if kw.name == "ELEMENT" else ""
        m = re.fullmatch(r"(C3D(?:4|6|8|10|15|20))([A-Z]+)", t)
        if m and t not in seen:
            seen[t] = (kw, *m.groups())
    out = []
    if incompatible_bricks(deck):
        kw = seen.pop("C3D8I")[0]
        out.append(f"{kw.label(path)}: TYPE=C3D8I is read as the brick with Wilson's 9 "
                   "incompatible modes (Taylor's correction): exact in pure bending as Abaqus's, "
                   "which adds enhanced-strain modes; the frequencies of distorted or coarse "
                   "meshes differ slightly")
    for t, (kw, base, letters) in seen.items():
        what = ", ".join(SOLID_LETTERS.get(c, f"'{c}'") for c in letters)
        out.append(f"{kw.label(path)}: TYPE={t} is read as {base} (fully integrated, without "
                   f"{what}): its stiffness and frequencies differ from Abaqus's {t}")
    return out


# planar and axisymmetric Abaqus elements: meshio reads them as lines, triangles and quads, which
# this reader would build as 3-D beams, shells or nothing (a B21 cantilever gained its
# out-of-plane bending modes). (A mesh file, mesh = "x.inp", takes only the cells: meshio's
# own writer calls every quad CAX4P.)
_PLANAR_ELEMENT = re.compile(r"(B2[123]H?|PIPE2[12]H?|FRAME2D|T2D[23]\w*|CPS\w+|CPE\w+|CPEG\w+|"
                             r"CAX\w*|CGAX\w*|SAX\w+|MAX\w+|M2D\w+|M3D\w+|R2D\w+|R3D\w+|"
                             r"STRI65?|SC\w+|DC\w+)")


class Keyword:
    """One keyword of an input file: its name (upper case), parameters and data lines."""

    def __init__(self, name, params, data, line):
        self.name, self.params, self.data, self.line = name, params, data, line

    def label(self, path) -> str:
        return f"{path}: *{self.name} (line {self.line})"


def read_deck(path) -> list[Keyword]:
    """Keywords of an input file, comments (``**``) dropped; parameters upper-cased keys.

    A keyword line ending in a comma continues on the next line (Abaqus's rule): the parameters
    of ``*BEAM SECTION, ELSET=BEAM,`` + ``MATERIAL=STEEL`` were read as a data line."""
    from .io import _abaqus_keyword

    path = Path(path)
    out: list[Keyword] = []
    head = None  # (line number, text) of a keyword line still being continued
    for i, ln in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        s = ln.strip()
        if not s or s.startswith("**"):
            continue
        if head is not None:
            if s.startswith("*"):
                raise ModelError(f"{path}: line {head[0]}: the keyword line {head[1]!r} ends in "
                                 f"a comma (a continuation) but line {i} is another keyword")
            head = (head[0], head[1] + " " + s)
        elif s.startswith("*"):
            head = (i, s)
        else:
            if out:
                out[-1].data.append((i, s))
            continue
        if head[1].endswith(","):
            continue
        line, text = head
        head = None
        name, params = _abaqus_keyword(text)
        out.append(Keyword(name, params, [], line))
        if name in ("PART", "INSTANCE", "INCLUDE"):
            raise ModelError(f"{path}: *{name} (line {line}): parts, instances and includes "
                             "are not read: write the input file flat (no *PART/*ASSEMBLY)")
    if head is not None:
        raise ModelError(f"{path}: line {head[0]}: the keyword line {head[1]!r} ends in a comma "
                         "(a continuation) but the file ends")
    return out


def read_inp_nodes(path, deck: list[Keyword] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Node labels (N,) and coordinates (N, 3) of the ``*NODE`` lines, in file order
    (``deck``: the file's :func:`read_deck`, if read already)."""
    ids, xyz = [], []
    for kw in read_deck(path) if deck is None else deck:
        if kw.name != "NODE":
            continue
        for line, s in kw.data:
            f = _split(s)  # a blank coordinate is 0 (it shifted the next one into its place)
            try:
                ids.append(int(f[0]))
                p = [float(x) if x else 0.0 for x in f[1:4]]
            except (ValueError, IndexError):
                raise ModelError(f"{path}: line {line}: a *NODE line is 'label, x, y[, z]', "
                                 f"got {s!r}") from None
            xyz.append(p + [0.0] * (3 - len(p)))
    if not ids:
        raise ModelError(f"{path}: no *NODE lines")
    return np.array(ids, np.int64), np.array(xyz, float)


# -- keywords -> component blocks --------------------------------------------------------------------
def _split(s: str) -> list[str]:
    """The fields of a data line, stripped, in their positions (a blank field is ``""``: it was
    dropped, and the next value moved into its slot); trailing blank fields dropped."""
    f = [x.strip() for x in s.split(",")]
    while f and not f[-1]:
        f.pop()
    return f


def _fields(kw: Keyword, path, k: int, what: str) -> list[float | None]:
    """The fields of data line ``k`` as numbers, ``None`` where a field is blank (what a blank
    means, 0, a default or a missing value, is the keyword's to say)."""
    if k >= len(kw.data):
        raise ModelError(f"{kw.label(path)}: missing data line {k + 1} ({what})")
    line, s = kw.data[k]
    try:
        return [float(x) if x else None for x in _split(s)]
    except ValueError:
        raise ModelError(f"{path}: line {line}: *{kw.name}: {what} must be numbers, got "
                         f"{s!r}") from None


def _numbers(kw: Keyword, path, k: int, what: str) -> list[float]:
    """The numbers of data line ``k``, a blank field read as 0 (Abaqus's meaning of a blank
    dimension, direction cosine or section constant)."""
    return [0.0 if x is None else x for x in _fields(kw, path, k, what)]


def _required(kw: Keyword, path, k: int, what: str) -> list[float | None]:
    """The fields of data line ``k`` whose first field, ``what``, must be given (Abaqus reads a
    blank as 0, which these values cannot be)."""
    v = _fields(kw, path, k, what)
    if not v or v[0] is None:
        line, s = kw.data[k]
        raise ModelError(f"{path}: line {line}: *{kw.name}: {what} is blank (Abaqus reads a "
                         f"blank field as 0; it must be > 0), got {s!r}")
    return v


def _materials(deck, path) -> dict:
    mats, current = {}, None
    given: dict = {}  # (material, option) -> the keyword that gave it
    for kw in deck:
        if kw.name in ("ELASTIC", "DENSITY") and current is not None:
            prev = given.get((current, kw.name))
            if prev is not None:  # (the second silently replaced the first: f1 24 -> 41 Hz)
                raise ModelError(f"{kw.label(path)}: material {current} already has "
                                 f"*{kw.name} (line {prev.line}): an "
                                 "option is given once in a material")
            given[(current, kw.name)] = kw
        if kw.name == "MATERIAL":
            current = kw.params.get("NAME", "").upper()
            if not current:
                raise ModelError(f"{kw.label(path)}: NAME= is required")
            if current in mats:  # the second silently replaced the first
                raise ModelError(f"{kw.label(path)}: material {current} is defined twice "
                                 "(names are case-insensitive)")
            mats[current] = {}
        elif kw.name in ("ELASTIC", "DENSITY") and current is not None:
            if kw.name == "ELASTIC":
                kind = kw.params.get("TYPE", "ISOTROPIC").upper()
                if kind in ("LAMINA", "ENGINEERING CONSTANTS"):
                    mats[current].update(_lamina(kw, path, kind))
                    continue
                if kind in ("ORTHOTROPIC", "ANISOTROPIC"):
                    mats[current].update(C=_elasticity(kw, path, kind))
                    continue
                if kind != "ISOTROPIC":
                    raise ModelError(f"{kw.label(path)}: TYPE={kind}: isotropic (E, nu), "
                                     "LAMINA, ENGINEERING CONSTANTS, ORTHOTROPIC or ANISOTROPIC "
                                     "elasticity is read")
                # 'E, nu, temperature': a blank (or absent) nu is 0, as Abaqus reads it
                v = _required(kw, path, 0, "Young's modulus E (first field)")
                if len(kw.data) > 1:
                    raise ModelError(f"{kw.label(path)}: one line 'E, nu' (no temperature "
                                     "dependence) is read")
                nu = v[1] if len(v) > 1 and v[1] is not None else 0.0
                mats[current].update(E=v[0], nu=nu)
            else:
                v = _required(kw, path, 0, "the density (first field)")
                if len(kw.data) > 1:  # the second line (another temperature) was ignored
                    raise ModelError(f"{kw.label(path)}: one line 'rho' (no temperature "
                                     "dependence) is read")
                mats[current]["rho"] = v[0]
        elif kw.name not in ("ELASTIC", "DENSITY", "EXPANSION", "DAMPING", "PLASTIC",
                             "CONDUCTIVITY", "SPECIFIC HEAT"):
            current = None
    return mats


def _lamina(kw, path, kind) -> dict:
    """``*ELASTIC, TYPE=LAMINA`` (``E1, E2, nu12, G12, G13, G23``) or ``TYPE=ENGINEERING
    CONSTANTS`` (``E1, E2, E3, nu12, nu13, nu23, G12, G13`` / ``G23``): the plane-stress
    constants of a shell ply (G13, G23 blank: left out, the reader takes G12)."""
    if kind == "LAMINA":
        if len(kw.data) > 1:
            raise ModelError(f"{kw.label(path)}: one line 'E1, E2, nu12, G12, G13, G23' (no "
                             "temperature dependence) is read")
        v = _fields(kw, path, 0, "E1, E2, nu12, G12, G13, G23") + [None] * 6
        names = ("E1", "E2", "nu12", "G12", "G13", "G23")
        vals = v[:6]
    else:
        if len(kw.data) != 2:
            raise ModelError(f"{kw.label(path)}: two lines 'E1, E2, E3, nu12, nu13, nu23, G12, "
                             "G13' and 'G23' (no temperature dependence) are read")
        v = (_fields(kw, path, 0, "E1, E2, E3, nu12, nu13, nu23, G12, G13") + [None] * 8)[:8]
        v += (_fields(kw, path, 1, "G23") + [None])[:1]
        names = ("E1", "E2", "nu12", "G12", "G13", "G23", "E3", "nu13", "nu23")
        vals = [v[0], v[1], v[3], v[6], v[7], v[8], v[2], v[4], v[5]]
    out = {}
    for k, x in zip(names, vals, strict=True):
        if x is None and k in ("E1", "E2", "G12"):
            raise ModelError(f"{kw.label(path)}: {k} is blank (it must be > 0)")
        if x is not None:
            # (named the TOML table '[materials.M]' the values were handed to: fuzz round 22)
            if not np.isfinite(x):
                raise ModelError(f"{kw.label(path)}: {k} must be a finite number, got {x}")
            if k[0] in "EG" and not x > 0:
                raise ModelError(f"{kw.label(path)}: {k} must be > 0, got {x}")
            out[k] = x
    out.setdefault("nu12", 0.0)  # (a blank is 0, as Abaqus reads it)
    return out


# Abaqus's engineering strains (11, 22, 33, 12, 13, 23) in this code's (11, 22, 33, 12, 23, 13)
_ABAQUS_VOIGT = [0, 1, 2, 3, 5, 4]


def _elasticity(kw, path, kind) -> list:
    """``*ELASTIC, TYPE=ORTHOTROPIC`` (``D1111, D1122, D2222, D1133, D2233, D3333, D1212,
    D1313`` / ``D2323``) or ``TYPE=ANISOTROPIC`` (the 21 ``D`` of the upper triangle column by
    column in Abaqus's order 11, 22, 33, 12, 13, 23: three lines, 8, 8, 5), as the 6 x 6
    elasticity on this code's engineering strains (11, 22, 33, 12, 23, 13)."""
    count = 9 if kind == "ORTHOTROPIC" else 21
    values = []
    for i in range(len(kw.data)):
        values += [x for x in _fields(kw, path, i, "D1111, D1122, ...")]
    values = [0.0 if x is None else x for x in values]
    if not np.all(np.isfinite(values)):
        raise ModelError(f"{kw.label(path)}: TYPE={kind}: the values must be finite numbers, "
                         f"got {values[:count]}")
    if len(values) < count or any(values[count:]):
        raise ModelError(f"{kw.label(path)}: TYPE={kind}: {count} values on "
                         f"{2 if count == 9 else 3} lines are read (no temperature "
                         f"dependence), got {len(values)}")
    D = np.zeros((6, 6))
    if kind == "ORTHOTROPIC":
        for (i, j), x in zip([(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2), (3, 3), (4, 4),
                              (5, 5)], values, strict=False):
            D[i, j] = D[j, i] = x
    else:
        k = 0
        for j in range(6):
            for i in range(j + 1):
                D[i, j] = D[j, i] = values[k]
                k += 1
    return D[np.ix_(_ABAQUS_VOIGT, _ABAQUS_VOIGT)].tolist()


def _elset(kw, path, sets: dict) -> str:
    name = kw.params.get("ELSET", "")
    hit = sets.get(name.upper())
    if hit is None:
        valid = ", ".join(sorted(sets.values())) or "none"
        raise ModelError(f"{kw.label(path)}: ELSET={name!r} is not an element set of the mesh "
                         f"(element sets: {valid})")
    return hit


def _material(kw, path, mats, used) -> str:
    name = kw.params.get("MATERIAL", "").upper()
    if "MATERIAL" not in kw.params:  # ('MATERIAL=None is not defined')
        direct = " (a *SHELL GENERAL SECTION given by its stiffness matrices instead is not " \
            "read)" if kw.name == "SHELL GENERAL SECTION" else ""
        raise ModelError(f"{kw.label(path)}: no MATERIAL= parameter{direct}: name the "
                         f"material (materials: {', '.join(sorted(mats)) or 'none'})")
    if name not in mats:
        raise ModelError(f"{kw.label(path)}: MATERIAL={kw.params.get('MATERIAL')!r} is not "
                         f"defined (materials: {', '.join(sorted(mats)) or 'none'})")
    lamina = "E1" in mats[name]
    solid3d = "C" in mats[name] or "E3" in mats[name]
    shells = kw.name in ("SHELL SECTION", "SHELL GENERAL SECTION")
    if lamina and not shells and not (solid3d and kw.name == "SOLID SECTION"):
        raise ModelError(f"{kw.label(path)}: material {name} is a lamina (*ELASTIC, "
                         "TYPE=LAMINA): only shells take it here (solids take ENGINEERING "
                         "CONSTANTS, ORTHOTROPIC or ANISOTROPIC)")
    if "C" in mats[name] and kw.name != "SOLID SECTION":
        raise ModelError(f"{kw.label(path)}: material {name} is given by its elasticity "
                         "(*ELASTIC, TYPE=ORTHOTROPIC or ANISOTROPIC): only solids take it here")
    for key in ("rho",) if lamina or solid3d else ("E", "nu", "rho"):
        if key not in mats[name]:
            raise ModelError(f"{kw.label(path)}: material {name}: no "
                             f"{'*DENSITY' if key == 'rho' else '*ELASTIC'}")
    used.add(name)
    return name


def _orientation(deck, path, name: str, label: str) -> tuple[list, tuple]:
    """The ``*ORIENTATION, NAME=name`` a shell section refers to: the direction projected on
    each element as the material 1-axis, and ``(k, (e1, e2, e3), given, where)``: the
    rotation's axis ``e_k`` must be the one nearest each element's normal
    (:func:`_check_rotation_axis`).

    ``SYSTEM=RECTANGULAR``, ``DEFINITION=COORDINATES`` only: data line ``a, b[, c]`` gives the
    local axes ``e1`` along ``a - c``, ``e2`` in the plane of ``b``, ``e3 = e1 x e2``; the
    second line ``k, angle`` (default ``1, 0``) turns them about ``e_k`` by ``angle`` and, as
    Abaqus does for shells (``e_k`` the one nearest the normal), the next axis in cyclic order
    ``e_(k+1)`` is the one projected on the shell (``3, angle``: ``e1`` turned about ``e3``).
    """
    hit = [k for k in deck if k.name == "ORIENTATION"
           and k.params.get("NAME", "").upper() == name.upper()]
    if not hit:
        raise ModelError(f"{label}: ORIENTATION={name}: no *ORIENTATION, NAME={name}")
    o = hit[0]
    where = o.label(path)
    if len(hit) > 1:  # (the first had been taken without a word: fuzz round 22)
        raise ModelError(f"{hit[1].label(path)}: *ORIENTATION, NAME={name} is defined twice "
                         f"(first at {where}): names must be unique")
    system = o.params.get("SYSTEM", "RECTANGULAR").upper()
    definition = o.params.get("DEFINITION", "COORDINATES").upper()
    if system != "RECTANGULAR" or definition != "COORDINATES":
        raise ModelError(f"{where}: SYSTEM={system}, DEFINITION={definition}: only a "
                         "rectangular system given by coordinates is read")
    v = _numbers(o, path, 0, "the points a, b (and the origin c)")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"{where}: the first data line's coordinates must be finite numbers, "
                         f"got {v}")
    if len(v) not in (6, 9):
        raise ModelError(f"{where}: the first data line is 'a1, a2, a3, b1, b2, b3[, c1, c2, "
                         f"c3]', got {len(v)} numbers")
    a, b = np.array(v[:3]), np.array(v[3:6])
    c = np.array(v[6:9]) if len(v) == 9 else np.zeros(3)
    e1 = a - c
    if not np.linalg.norm(e1) > 0:
        raise ModelError(f"{where}: the point a is the origin: no 1-axis")
    e1 = e1 / np.linalg.norm(e1)
    e2 = (b - c) - ((b - c) @ e1) * e1
    if not np.linalg.norm(e2) > 1e-9 * max(np.linalg.norm(b - c), 1e-300):
        raise ModelError(f"{where}: the point b lies on the 1-axis: no 1-2 plane")
    e2 = e2 / np.linalg.norm(e2)
    axes = [e1, e2, np.cross(e1, e2)]
    k, angle = 1, 0.0
    if len(o.data) > 1:
        r = _numbers(o, path, 1, "the additional rotation 'axis, angle'") + [0.0, 0.0]
        if r[0] not in (0.0, 1.0, 2.0, 3.0):
            raise ModelError(f"{where}: the additional rotation's axis must be 1, 2 or 3, got "
                             f"{r[0]:g}")
        if not np.isfinite(r[1]):  # (blamed on the *SOLID SECTION's axes: fuzz round 22)
            raise ModelError(f"{where}: the additional rotation's angle must be a finite "
                             f"number (degrees), got {r[1]}")
        k, angle = int(r[0]) or 1, float(r[1])
    i, j = k % 3, (k + 1) % 3  # the axes after e_k, in cyclic order
    t = np.radians(angle)
    projected = np.cos(t) * axes[i] + np.sin(t) * axes[j]
    return projected.tolist(), (k, axes, len(o.data) > 1, where)


def _solid_axes(deck, path, name, k, axes) -> list:
    """A solid's material axes from its ``*ORIENTATION``: ``e1, e2, e3`` turned about ``e_k``
    by the second line's angle (Abaqus's additional rotation), as ``[e1, e2]`` rows."""
    o = next(x for x in deck if x.name == "ORIENTATION"
             and x.params.get("NAME", "").upper() == name.upper())
    angle = 0.0
    if len(o.data) > 1:
        angle = float((_numbers(o, path, 1, "the additional rotation 'axis, angle'")
                       + [0.0, 0.0])[1])
    i, j = k % 3, (k + 1) % 3
    t = np.radians(angle)
    e = [np.asarray(a, float) for a in axes]
    e[i], e[j] = np.cos(t) * e[i] + np.sin(t) * e[j], -np.sin(t) * e[i] + np.cos(t) * e[j]
    return [e[0].tolist(), e[1].tolist()]


def _check_rotation_axis(about, pieces, points, label: str) -> None:
    """The ``*ORIENTATION``'s rotation axis ``e_k`` (its second data line, default 1) is the one
    Abaqus takes as nearest a shell's normal, the next in cyclic order projected on the shell:
    where another local axis is nearer an element's normal, that element gets a direction
    Abaqus would not give it (a missing line, ``1``, with ``e_1`` along x on a plate in x-y
    turned the fibres 90 deg, silently: fuzz round 17), an error naming the line."""
    k, axes, given, where = about
    normals = []
    for _, conn in pieces:
        X = points[np.asarray(conn)]
        a, b = (X[:, 2] - X[:, 0], X[:, 3] - X[:, 1]) if X.shape[1] >= 4 else \
            (X[:, 1] - X[:, 0], X[:, 2] - X[:, 0])
        nrm = np.cross(a, b)
        normals.append(nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300))
    if not normals:
        return
    cos = np.abs(np.concatenate(normals) @ np.array(axes, float).T)  # (elements, 3)
    nearest = cos.argmax(axis=1)
    bad = cos.max(axis=1) > cos[:, k - 1] + 1e-6
    if bad.any():
        e = int(np.flatnonzero(bad)[0])
        line = f"its second data line gives axis {k}" if given else \
            "its second data line is missing (axis 1 by default)"
        raise ModelError(f"{where}: {line}, but e{nearest[e] + 1} is nearer the normal of "
                         f"{int(bad.sum())} of the {len(cos)} elements of {label}: Abaqus takes "
                         "the rotation axis as the local axis nearest the shell normal and "
                         "projects the next one on the shell; give the line 'k, angle' with the "
                         f"axis nearest the normal ('{nearest[e] + 1}, 0.' here)")


def _composite(kw, path, mats, used) -> list[dict]:
    """The plies of a ``*SHELL SECTION, COMPOSITE``: a data line each, ``thickness, integration
    points, material, orientation angle`` (degrees from the local 1-direction; an
    ``*ORIENTATION`` name is not read), bottom to top."""
    plies = []
    for line, text in kw.data:
        f = _split(text)
        if len(f) < 3 or not f[2]:
            raise ModelError(f"{path}: line {line}: *{kw.name}, COMPOSITE: a ply line is "
                             f"'thickness, points, material, angle', got {text!r}")
        try:
            t = float(f[0])
        except ValueError:
            raise ModelError(f"{path}: line {line}: *{kw.name}: the ply thickness must be a "
                             f"number, got {f[0]!r}") from None
        try:
            angle = float(f[3]) if len(f) > 3 and f[3] else 0.0
        except ValueError:
            raise ModelError(f"{path}: line {line}: *{kw.name}: the ply orientation {f[3]!r} "
                             "names an *ORIENTATION, which is not read: give the angle in "
                             "degrees") from None
        name = f[2].upper()
        if name not in mats:
            raise ModelError(f"{path}: line {line}: *{kw.name}: material {f[2]!r} is not "
                             f"defined (materials: {', '.join(sorted(mats)) or 'none'})")
        probe = type(kw)(kw.name, {"MATERIAL": name}, [], line)
        _material(probe, path, mats, used)
        plies.append({"material": name, "thickness": t, "angle": angle})
    if not plies:
        raise ModelError(f"{kw.label(path)}: COMPOSITE with no ply lines")
    return plies


def deck_blocks(deck, mesh, path) -> dict:
    """``materials``, ``beam``, ``shell``, ``solid`` and ``support`` blocks of the component
    spec from the deck's keywords (module text)."""
    from .io import cell_sets, node_sets

    cells = cell_sets(mesh)
    sets = {k.upper(): k for k in cells}
    nsets = {k.upper(): k for k in node_sets(mesh, cells)}
    mats = _materials(deck, path)
    used: set[str] = set()
    out = {"beam": [], "shell": [], "solid": [], "support": [], "materials": {}}
    # each section block's name in messages: its keyword and line (where "[[shell]] #1" named
    # a block the user never wrote)
    out["labels"] = {"beam": [], "shell": [], "solid": []}
    bricks = incompatible_bricks(deck)
    general = {}
    ctx = dict(deck=deck, path=path, sets=sets, cells=cells, mats=mats, used=used,
               bricks=bricks, general=general, size=model_size(mesh.points),
               points=np.asarray(mesh.points, float))
    for kw in deck:
        label = kw.label(path)
        before = {k: len(out[k]) for k in out["labels"]}
        _section_block(kw, label, out, ctx)
        for k, n in before.items():
            elset = f", ELSET={kw.params['ELSET']}" if "ELSET" in kw.params else ""
            out["labels"][k] += [f"*{kw.name}{elset} (line {kw.line})"] * (len(out[k]) - n)
    held, out["warnings"] = frequency_boundaries(deck, path)
    for kw in held:
        out["support"].extend(_supports(kw, path, nsets))
    out["materials"] = {m: dict(mats[m]) for m in used} | general
    for b in out["beam"]:
        for k in ("A", "Iy", "Iz", "J"):
            if not b[k] > 0:
                raise ModelError(f"{path}: beam section of ELSET={b['cells']!r}: {k} = "
                                 f"{b[k]:g} must be > 0")
    return out


def _section_block(kw, label, out, ctx: dict) -> None:
    """The block of one section keyword, appended to ``out`` (:func:`deck_blocks`; ``ctx``
    its deck, path, sets, materials and the rest it reads and fills)."""
    deck, path, sets, cells, mats, used, bricks, general, size = (
        ctx[k] for k in ("deck", "path", "sets", "cells", "mats", "used", "bricks", "general",
                         "size"))
    if kw.name == "SOLID SECTION":
        elset = _elset(kw, path, sets)
        # (C3D8I bricks: the key on the sections that hold 8-node hexahedra only, so that a
        # tetrahedra's section is not warned of a key no one wrote)
        hexes = bricks and any(t == "hexahedron" for t, _ in cells[elset])
        name = _material(kw, path, mats, used)
        block = {"cells": elset, "material": name,
                 **({"hexahedron": "incompatible"} if hexes else {})}
        if "ORIENTATION" in kw.params:  # the material axes of an anisotropic solid
            _, (k, axes, _, _) = _orientation(deck, path, kw.params["ORIENTATION"], label)
            if "C" in mats[name] or "E3" in mats[name]:
                block["axes"] = _solid_axes(deck, path, kw.params["ORIENTATION"], k, axes)
        out["solid"].append(block)
    elif kw.name in ("SHELL SECTION", "SHELL GENERAL SECTION"):
        axis = None
        if "COMPOSITE" not in kw.params and "MATERIAL" not in kw.params:
            _material(kw, path, mats, used)  # (before its data lines: an error naming the key)
        if "ORIENTATION" in kw.params:
            axis, about = _orientation(deck, path, kw.params["ORIENTATION"], label)
            _check_rotation_axis(about, cells[_elset(kw, path, sets)], ctx["points"], label)
        composite = "COMPOSITE" in kw.params
        plies = _composite(kw, path, mats, used) if composite else None
        if "SYMMETRIC" in kw.params:
            if not composite:
                raise ModelError(f"{label}: SYMMETRIC without COMPOSITE")
            plies = plies + plies[::-1]  # the plies listed are the bottom half, mirrored
        t = [sum(p["thickness"] for p in plies)] if composite else \
            _required(kw, path, 0, "the thickness (first field)")
        # OFFSET: the nodes' surface off the mid-surface by OFFSET t along the normal
        off = kw.params.get("OFFSET", "0").strip().upper()
        named = {"SPOS": 0.5, "SNEG": -0.5, "MIDSURFACE": 0.0}
        try:
            f = named[off] if off in named else float(off)
        except ValueError:
            raise ModelError(f"{label}: OFFSET={off}: expected SPOS, SNEG or a fraction of "
                             "the thickness") from None
        if not np.isfinite(f):
            raise ModelError(f"{label}: OFFSET={off}: must be a finite fraction")
        # a thickness of 1e5 or an OFFSET of 1e6 thicknesses on a 2 m plate: four 0 Hz
        # modes of an ENCASTRE'd plate, exit 0
        for what, value in (("the ply stack's thickness" if composite else "the thickness",
                             t[0]), (f"OFFSET={off} times the thickness {t[0]:g}",
                                     f * t[0])):
            msg = oversize(what, value, size) if value is not None else None
            if msg:
                raise ModelError(f"{label}: {msg}")
        shell = {"cells": _elset(kw, path, sets), "layup": plies} if composite else \
            {"cells": _elset(kw, path, sets), "material": _material(kw, path, mats, used),
             "thickness": t[0]}
        if f:
            shell["offset"] = -f * t[0]
        lamina = composite or "E1" in mats.get(shell.get("material", ""), {})
        if axis is not None and lamina:  # (an isotropic shell has no material axes)
            shell["axis"] = axis  # (the rotation turns the projected axis: the plies keep theirs)
        out["shell"].append(shell)
    elif kw.name == "BEAM SECTION":
        sec = kw.params.get("SECTION", "").upper()
        props = section_properties(sec, _numbers(kw, path, 0, "the section dimensions"),
                                   label)
        name = _beam_material(_material(kw, path, mats, used), mats, general)
        out["beam"].append({"cells": _elset(kw, path, sets), "material": name, **props,
                            "orientation": _n1(kw, path, 1), "mass": _lumped(kw, path)})
    elif kw.name == "BEAM GENERAL SECTION":
        sec = kw.params.get("SECTION", "GENERAL").upper()
        # a blank I12 (or any constant) is 0, as Abaqus reads it; A, I11, I22, J must
        # then be > 0 (checked below)
        first = _numbers(kw, path, 0, "the section data")
        if sec == "GENERAL":
            A, I11, I12, I22, J = (first + [0.0] * 5)[:5]
            if I12 != 0:
                raise ModelError(f"{label}: I12 = {I12:g}: give the section in its "
                                 "principal axes (I12 = 0, n1 along a principal axis)")
            props = {"A": A, "Iy": I11, "Iz": I22, "J": J}
        else:
            props = section_properties(sec, first, label)
        EG = _numbers(kw, path, 2, "E, G")
        if len(EG) < 2 or not (EG[0] > 0 and EG[1] > 0):
            raise ModelError(f"{label}: the third data line is 'E, G', both > 0 (a blank "
                             f"field is 0), got {kw.data[2][1]!r}")
        try:
            rho = float(kw.params.get("DENSITY", "0"))
        except ValueError:  # was "could not convert string to float: 'abc'", no file
            raise ModelError(f"{label}: DENSITY={kw.params['DENSITY']!r} is not a number") \
                from None
        key = f"{kw.params.get('ELSET', '').upper()}_GENERAL"
        general[key] = {"E": EG[0], "G": EG[1], "rho": rho}
        out["beam"].append({"cells": _elset(kw, path, sets), "material": key, **props,
                            "orientation": _n1(kw, path, 1), "mass": _lumped(kw, path)})


def _beam_material(name: str, mats: dict, extra: dict) -> str:
    """The material of a ``*BEAM SECTION``: the deck's own, or for ``nu <= 0`` (a blank nu is 0)
    a copy in ``extra`` with ``G = E / (2 (1 + nu))`` instead of nu, the shear modulus Abaqus
    derives (the beam elements here once took nu only from (0, 0.5); the same G either way)."""
    mat = mats[name]
    if mat["nu"] > 0:
        return name
    key = f"{name}_BEAM"
    extra[key] = {"E": mat["E"], "rho": mat["rho"], "G": mat["E"] / (2 * (1 + mat["nu"]))}
    return key


# procedures of a linear perturbation step other than *FREQUENCY: their boundary conditions
# hold in that step only (a *STEP, PERTURBATION makes a *STATIC step one too)
PERTURBATION_PROCEDURES = {"BUCKLE", "STEADY STATE DYNAMICS", "MODAL DYNAMIC", "RANDOM RESPONSE",
                           "RESPONSE SPECTRUM", "COMPLEX FREQUENCY", "MATRIX GENERATE"}
PROCEDURES = PERTURBATION_PROCEDURES | {"FREQUENCY", "STATIC", "DYNAMIC", "VISCO",
                                        "HEAT TRANSFER", "COUPLED TEMPERATURE-DISPLACEMENT"}


def frequency_boundaries(deck, path) -> tuple[list[Keyword], list[str]]:
    """The ``*BOUNDARY`` keywords in force in the first ``*FREQUENCY`` step, and warnings for
    those left out.

    In force there: the model data's, then those of each general step before it, and the
    frequency step's own, in file order; ``OP=NEW`` removes every one before it (``OP=MOD``,
    the default, adds). A perturbation step's (``*BUCKLE``, ``*STEP, PERTURBATION``, ...) act in
    that step only, and the steps after the frequency step do not reach it: both are left out
    with a warning (a later step's clamp made a cantilever clamped-clamped). A deck without a
    ``*FREQUENCY`` step is read as if one followed its last step.
    """
    held: list[Keyword] = []
    step: dict | None = None  # the step being read: its *STEP, procedure and own *BOUNDARY
    done = None  # the *STEP of the frequency step, once read
    left: list[tuple[Keyword, str]] = []
    for kw in deck:
        if kw.name == "STEP":
            step = {"kw": kw, "procedure": None, "bcs": []}
        elif kw.name in PROCEDURES and step is not None and step["procedure"] is None:
            step["procedure"] = kw.name
        elif kw.name == "BOUNDARY":
            if done is not None:
                left.append((kw, f"it is in a step after the *FREQUENCY step (*STEP line "
                                 f"{done.line})"))
            elif step is None:
                held = _boundary_op(kw, path, held)
            else:
                step["bcs"].append(kw)
        if kw.name == "END STEP" and step is not None and done is None:
            if step["procedure"] == "FREQUENCY":
                done = step["kw"]
            if _perturbation(step) and step["procedure"] != "FREQUENCY":
                left += [(b, f"its step (*STEP line {step['kw'].line}, *{step['procedure']}) is "
                             "a perturbation step: it acts in that step only") for b in step["bcs"]]
            else:
                for b in step["bcs"]:
                    held = _boundary_op(b, path, held)
            step = None
    if step is not None and done is None:  # a last step without *END STEP
        for b in step["bcs"]:
            held = _boundary_op(b, path, held)
    return held, [f"{kw.label(path)}: not applied to the modes: {why}" for kw, why in left]


def _perturbation(step: dict) -> bool:
    return step["procedure"] in PERTURBATION_PROCEDURES | {"FREQUENCY"} or \
        "PERTURBATION" in step["kw"].params


def _boundary_op(kw, path, held: list) -> list:
    """``held`` after ``kw``: ``OP=NEW`` first removes the boundary conditions in force."""
    op = kw.params.get("OP", "MOD").upper()
    if op not in ("MOD", "NEW"):
        raise ModelError(f"{kw.label(path)}: OP={kw.params['OP']}: expected MOD or NEW")
    return [*(held if op == "MOD" else []), kw]


def _n1(kw, path, k) -> list[float]:
    if k >= len(kw.data):
        return [0.0, 0.0, -1.0]  # Abaqus's default first section axis for beams in space
    v = _numbers(kw, path, k, "the n1 direction")
    v = v + [0.0] * (3 - len(v))  # blank (or absent trailing) direction cosines are 0
    if len(v) != 3 or not np.linalg.norm(v) > 0:
        raise ModelError(f"{kw.label(path)}: data line {k + 1}: n1 must be 3 direction "
                         f"cosines, got {v}")
    return v


def _supports(kw, path, nsets) -> list[dict]:
    out = []
    for line, s in kw.data:
        f = [x.strip() for x in s.split(",")]
        f = f + [""] * (4 - len(f))
        where = f[0]
        target = {"grids": [int(where)]} if where.lstrip("-").isdigit() else None
        if target is None:
            if where.upper() not in nsets:
                raise ModelError(f"{path}: line {line}: *BOUNDARY: {where!r} is neither a node "
                                 "label nor a node set")
            target = {"nodes": nsets[where.upper()]}
        kind = f[1].upper()
        if kind in ("ENCASTRE", "PINNED"):
            dofs = "123456" if kind == "ENCASTRE" else "123"
        else:
            try:
                a = int(f[1])
                b = int(f[2]) if f[2] else a
                value = float(f[3]) if f[3] else 0.0
            except ValueError:
                raise ModelError(f"{path}: line {line}: *BOUNDARY: expected 'node, first dof"
                                 f"[, last dof[, value]]' or ENCASTRE/PINNED, got {s!r}") \
                    from None
            if value != 0.0:
                raise ModelError(f"{path}: line {line}: *BOUNDARY: a prescribed value "
                                 f"{value:g} is not a support (modes need zero)")
            if not 1 <= a <= b <= 6:
                raise ModelError(f"{path}: line {line}: *BOUNDARY: DOFs {a}..{b}: 1..6 only")
            dofs = "".join(str(d) for d in range(a, b + 1))
        out.append({**target, "dofs": dofs})
    return out


# -- the beam cross-section library -------------------------------------------------------------------
def _dims(d, n, sec, label):
    if len(d) != n:  # (more was a typo read as this section: CIRC 0.01, 0.5 a rod, not a pipe)
        raise ModelError(f"{label}: SECTION={sec} takes {n} dimension{'s' if n > 1 else ''}, "
                         f"got {len(d)} ({', '.join(f'{x:g}' for x in d)})")
    positive = d[1:] if sec == "I" else d  # an I section's l may be 0 (node at the bottom)
    if not all(x > 0 for x in positive) or d[0] < 0:
        raise ModelError(f"{label}: SECTION={sec}: dimensions must be > 0, got {d}")
    return d


def _lumped(kw: Keyword, path) -> str:
    """The beams' mass: ``LUMPED=YES`` (Abaqus/Standard's default for the linear beams B31 in a
    frequency extraction) a lumped mass, ``LUMPED=NO`` the consistent one (it was consistent
    whatever the parameter said)."""
    v = kw.params.get("LUMPED", "YES").strip().upper()
    if v not in ("YES", "NO"):
        raise ModelError(f"{kw.label(path)}: LUMPED={v}: expected YES or NO")
    return "lumped" if v == "YES" else "consistent"


rect_torsion = sections.rect_torsion  # (Timoshenko & Goodier's series; fe.sections)


def section_properties(sec: str, d: list[float], label: str) -> dict:
    """``A``, ``Iy`` (= I11), ``Iz`` (= I22), ``J`` of a library section (module text)."""
    if sec == "RECT":
        a, b = _dims(d, 2, sec, label)
        return {"A": a * b, "Iy": a * b**3 / 12, "Iz": b * a**3 / 12, "J": rect_torsion(a, b)}
    if sec == "CIRC":
        (r,) = _dims(d, 1, sec, label)
        return {"A": math.pi * r**2, "Iy": math.pi * r**4 / 4, "Iz": math.pi * r**4 / 4,
                "J": math.pi * r**4 / 2}
    if sec in ("PIPE", "THICK PIPE"):
        r, t = _dims(d, 2, sec, label)
        if t >= r:
            raise ModelError(f"{label}: SECTION={sec}: wall t = {t:g} must be below the "
                             f"outside radius r = {r:g}")
        ri = r - t
        inertia = math.pi * (r**4 - ri**4) / 4
        return {"A": math.pi * (r**2 - ri**2), "Iy": inertia, "Iz": inertia, "J": 2 * inertia}
    if sec == "BOX":
        a, b, t1, t2, t3, t4 = _dims(d, 6, sec, label)
        if t1 + t3 >= a or t2 + t4 >= b:
            raise ModelError(f"{label}: SECTION=BOX: walls thicker than the box ({d})")
        # walls as rectangles (width along 1, height along 2, centre)
        rects = [(t1, b - t2 - t4, a / 2 - t1 / 2, (t4 - t2) / 2),
                 (a, t2, 0.0, b / 2 - t2 / 2), (t3, b - t2 - t4, -a / 2 + t3 / 2, (t4 - t2) / 2),
                 (a, t4, 0.0, -b / 2 + t4 / 2)]
        props = _rectangles(rects, sec, label)
        am, bm = a - (t1 + t3) / 2, b - (t2 + t4) / 2
        props["J"] = 4 * (am * bm) ** 2 / (bm / t1 + am / t2 + bm / t3 + am / t4)
        return props
    if sec == "I":
        l, h, b1, b2, t1, t2, t3 = _dims(d, 7, sec, label)
        hw = h - t1 - t2
        if hw <= 0:
            raise ModelError(f"{label}: SECTION=I: flanges t1 + t2 = {t1 + t2:g} fill the "
                             f"height h = {h:g}")
        rects = [(b1, t1, 0.0, t1 / 2 - l), (b2, t2, 0.0, h - t2 / 2 - l),
                 (t3, hw, 0.0, t1 + hw / 2 - l)]
        props = _rectangles(rects, sec, label)
        props["J"] = (b1 * t1**3 + b2 * t2**3 + hw * t3**3) / 3
        return props
    raise ModelError(f"{label}: SECTION={sec or '(none)'} is not read; library sections: "
                     f"{', '.join(LIBRARY)} (or *BEAM GENERAL SECTION, SECTION=GENERAL)")


def _rectangles(rects, sec, label) -> dict:
    """Area and second moments about the node of rectangles ``(w1, w2, c1, c2)``; the centroid
    must be at the node (no offsets)."""
    # axis 2 is the sections module's y, axis 1 its z: I11 = int x2^2 dA is its I1
    s = sections.rectangles([(c2, c1, w2, w1) for w1, w2, c1, c2 in rects])
    size = max(max(abs(c1) + w1, abs(c2) + w2) for w1, w2, c1, c2 in rects)
    if abs(s["zc"]) > 1e-9 * size or abs(s["yc"]) > 1e-9 * size:
        raise ModelError(f"{label}: SECTION={sec}: the centroid is at ({s['zc']:.6g}, "
                         f"{s['yc']:.6g}) from the beam node; these beams have no offsets: put "
                         "the node at the centroid (e.g. l = the centroid height of an I section)")
    return {"A": s["A"], "Iy": s["I1"], "Iz": s["I2"]}
