"""Component files: a TOML description of properties, masses, supports and connections over a
mesh file that meshio reads (Abaqus ``.inp``, Gmsh ``.msh``, Nastran ``.bdf``/``.nas``, VTK, ...).

Code and files share one path: :func:`read_component` parses the TOML, reads the mesh and calls
:func:`build_component`, which a script may call directly with a dict and a ``meshio.Mesh``.

Schema
------
Top level::

    name = "rotor"           # optional; default: the file name without extension
    mesh = "rotor.inp"       # relative to this file; any format meshio reads
    bodies = 1               # optional: how many separate bodies the model is meant to be
                             # (6 rigid-body modes each when free); a mesh with more
                             # disconnected parts than this is reported by `epa modes`
    unused_cells = "error"   # optional: "error" (default) or "ignore": what to do with mesh
                             # cells (lines, faces, volumes) that no element block claims and
                             # that no block uses as a node set: an error names their cell sets,
                             # types and counts (a set given no properties loses its mass and
                             # stiffness without a word otherwise); vertex cells are never
                             # counted

``[materials.NAME]``: ``E`` (> 0), ``nu`` (Poisson's ratio, -1 < nu < 0.5), ``rho`` (>= 0; > 0
for solids), optional ``G`` (beams: the shear modulus, instead of or consistent with ``nu``). Every
key a block uses must be present. ``E / rho`` (a wave speed squared) must lie within 1e-6..1e20,
which holds every real material in any consistent units (aluminium: 2.6e7 m^2/s^2, 2.6e13
mm^2/s^2): outside it the eigenproblem is meaningless (``E = 1e-300``).

``[[beam]]`` (line cells, 2-node frame elements, six DOFs a node)::

    cells = "booms"          # a cell set of the mesh (see "Sets" below)
    material = "al"
    A = 1e-3                 # area; Iy, Iz second moments about local y, z; J torsion constant
    Iy = 2e-7
    Iz = 2e-7
    J = 4e-7
    orientation = [0, 0, 1]  # optional: a vector in the local x-y plane (default: global z,
                             # or global y for elements along z)
    theory = "timoshenko"    # optional: "timoshenko" (default) or "euler-bernoulli"
    Ay = 8.3e-4              # optional shear areas (default 5/6 A)
    Az = 8.3e-4
    mass = "consistent"      # optional: "consistent" (default) or "lumped"

``[[shell]]`` (triangle or quad cells, flat-facet shells, six DOFs a node)::

    cells = "dish"
    material = "al"
    thickness = 0.002        # > 0
    drilling = 1e-4          # optional drilling penalty / G
    offset = 0.001           # optional: the mid-surface's distance from the nodes along the
                             # element normal (rigid links; Abaqus OFFSET x -thickness)

``[[solid]]`` (tetra, tetra10, hexahedron, hexahedron20, wedge, wedge15 cells; three DOFs a node:
joints, concentrated masses with inertia and springs with rotational stiffness reach solids
through a spider)::

    cells = "hub"
    material = "al"
    hexahedron = "incompatible"   # optional: the bricks with Wilson's incompatible modes (no
                                  # bending lock; Nastran's CHEXA, Abaqus's C3D8I); default
                                  # "trilinear"

``[[mass]]`` (a concentrated mass)::

    point = [0, 0, 5]        # the mesh node at this point; or node = 17 (a mesh node);
                             # or nodes = "set": a new node at `center` (default: the set's
                             # centroid) tied to the set by a rigid spider carries the mass
    mass = 40.0              # > 0
    inertia = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]  # optional, about the centre of mass:
                             # Ixx Iyy Izz Ixy Iyz Ixz (tensor products of inertia); the
                             # principal moments must be >= 0 and obey the triangle
                             # inequality I1 + I2 >= I3 (true of every real body)
    center = [0, 0, 5.1]     # optional: centre of mass (default: at the node)

``[[spring]]`` (a 6-DOF bushing, diagonal in the global axes)::

    a = 17                   # a mesh node, or a point [x, y, z] (the mesh node there)
    b = 18                   # optional, a node at the same point as a (across a gap a diagonal
                             # spring would resist rigid rotation); without b: to ground
    k = [1e6, 1e6, 1e6, 1e3, 1e3, 1e3]  # kx ky kz krx kry krz, >= 0

``[[spider]]`` (a rigid RBE2 spider, e.g. to carry loads or a later joint)::

    point = [0, 0, 0]        # a new master node here; or node = 17 (a mesh node as master)
    nodes = "flange"         # the node set it ties

``[[support]]``::

    nodes = "root"           # a node set; or node = 17; or point = [x, y, z]
    dofs = "123456"          # Nastran-style DOF digits (1-3 translations, 4-6 rotations);
                             # default "123456"; rotations of solid nodes are ignored

``[[connection]]`` (a 6-DOF connection point that joints attach to)::

    name = "sba"
    point = [0, 0, 0]
    nodes = "sba_ring"       # optional: a new node at `point` tied rigidly to these nodes;
                             # without it, the beam or shell node at `point`

A rigid component has no mesh and no element blocks::

    name = "platform"
    [rigid]
    mass = 120.0
    inertia = [10, 12, 8, 0, 0, 0]   # about `center`, order as for [[mass]]; principal
                                     # moments > 0 (a positive definite 6x6 mass)
    center = [0, 0, 0.4]
    [[connection]]                   # the first is the reference node
    name = "mount"
    point = [0, 0, 0]

Matrices from another FE code
-----------------------------
Instead of a mesh, ``[matrices]`` names a stiffness and a mass exported by any FE code, with
the node table and the (node, DOF) of each row; the node-based blocks below then name nodes by
ID (``grid = 11``)::

    [matrices]
    stiffness = "panel_K.mtx"    # file, relative to this file
    mass = "panel_M.mtx"
    format = "matrix-market"     # or "abaqus", "op4", "dmig"; default from the suffix
                                 # (.mtx: Matrix Market if it starts %%MatrixMarket, else
                                 # Abaqus *MATRIX OUTPUT; .op4; .pch/.bdf/.dat/.nas/.blk: DMIG)
    nodes = "nodes.csv"          # id, x, y, z per line (or a deck's GRIDs, an .inp's *NODE);
                                 # optional for DMIG files with GRID cards
    dofs = "dofs.csv"            # node, dof (1..6) per matrix row: for Matrix Market, OP4 and
                                 # Abaqus FORMAT=COORDINATE (Abaqus MATRIX INPUT and DMIG
                                 # label their own rows)
    stiffness_name = "KAAX"      # OP4 / DMIG: the matrix in the file (default: the only one,
    mass_name = "MAAX"           # else the only one starting with K, resp. M)
    check = "full"               # "full": also factorise to prove M > 0, K >= 0; or "basic"
    supported = false            # true: exported with supports applied (no rigid-body modes)

A node has the DOFs its rows list (the other slots are inactive); a ``[[connection]]`` with
``grid`` needs all six. Abaqus's 1e36 diagonal (a ``*BOUNDARY``-held DOF) becomes a support.
Every matrix must be square, finite and symmetric (to 1e-8 of ``sqrt(A_ii A_jj)``), with
``K_ii >= 0``, ``M_ii > 0``; ``check = "full"`` proves ``M`` and ``K + s M``
(``s = 2e-9 max K_ii/M_ii``) positive definite by the inertia of a sparse LDL^T. The details,
and the writers back (``fe.matrices.write_matrices``), are in :mod:`fe.matrices`.

Abaqus input files with their sections
--------------------------------------
``abaqus = "model.inp"`` instead of ``mesh`` takes the properties from the deck: ``*MATERIAL``
(``*ELASTIC`` E, nu; ``*DENSITY``), ``*SOLID SECTION``, ``*SHELL SECTION`` / ``*SHELL GENERAL
SECTION`` (thickness), ``*BEAM SECTION`` (``SECTION=RECT``, ``CIRC``, ``PIPE``, ``THICK PIPE``,
``BOX``, ``I``; ``n1`` on the second data line) and ``*BEAM GENERAL SECTION`` (``SECTION=GENERAL``:
A, I11, I12 = 0, I22, J; then n1; then E, G; ``DENSITY=``), on its ``*ELSET`` sets; ``*BOUNDARY``
becomes supports. The other blocks (masses, springs, spiders, connections, more supports) may
follow and name nodes by their Abaqus labels (``grid = label``). ``epa modes model.inp`` reads
such a deck directly. The keywords, formulas and limits are in :mod:`fe.abaqus`.

Sets
----
Wherever a block takes ``nodes``, a list of mesh node indices (``nodes = [4, 8, 12]``) works too.
Cell sets are read from the mesh: meshio ``cell_sets`` (Abaqus ``*ELSET``, Gmsh 4 and others),
Gmsh physical groups (``gmsh:physical`` tags, named through ``field_data``, an unnamed group by
its number, e.g. ``cells = "3"``) and Nastran property ids (``cells = "PID3"``). A node set is a
meshio ``point_sets`` entry (Abaqus ``*NSET``) or else the nodes of the cell set of that name.

Nodes
-----
Wherever a block takes ``node``, it also takes ``grid = ID``, and beside ``nodes``,
``grids = [ID, ...]``: external node IDs (Nastran GRID IDs, the node table of a matrix
component), for the models that have them; a spring end is then ``a = { grid = ID }``. A
connection with ``grid`` is that node itself. ``node = 17`` is the meshio point index, 0-based. meshio numbers the nodes of Abaqus and Nastran
files 0, 1, ... in the order of the file's node lines (for a file numbered 1..N without gaps,
``node = id - 1``). 2D meshes are padded to z = 0. A mesh node no element uses is ignored (its
DOFs are inactive). A point is matched to the nearest node that an element uses, within 1e-6 of
the size of the nodes the elements use.

Errors
------
Every problem raises :class:`fe.ModelError` naming the file, the item (``[[shell]] #2
cells="dish"``) and what is wrong, with the offending value and what would be valid.
"""

from __future__ import annotations

import contextlib
import difflib
import io
import math
import os
import re
import tempfile
import tomllib
import warnings
from pathlib import Path

import meshio
import numpy as np

from .checks import K6ROT_LIMIT, model_size
from .component import (
    COORDINATE_LIMIT,
    Component,
    ComponentBuilder,
    ModelError,
    dof_digits,
    finite_number,
    is_file,
)
from .elements.lumped import add_mass, add_spring, inertia_tensor, rigid_component
from .elements.solid import SOLID_TYPES, add_solids

# meshio 5.3 counts wedge15's nodes but has no topological dimension for it: every reader that
# meets one (Abaqus C3D15, VTK type 26, Gmsh prism 18, Nastran CPENTA15) and meshio.Mesh itself
# raise KeyError 'wedge15' (nschloe/meshio#1247, #1505; the fix #1334 is unmerged)
meshio._mesh.topological_dimension.setdefault("wedge15", 3)

TOP_KEYS = ("name", "mesh", "bodies", "materials", "beam", "shell", "solid", "mass", "spring",
            "spider", "support", "connection", "rigid", "matrices", "abaqus", "nastran",
            "unused_cells")
NASTRAN_KEYS = ("file", "mass", "spc", "mpc")
BLOCK_KEYS = {
    "beam": ("cells", "material", "A", "Iy", "Iz", "J", "orientation", "theory", "Ay", "Az",
             "mass"),
    "shell": ("cells", "material", "thickness", "drilling", "offset", "layup", "axis"),
    "solid": ("cells", "material", "hexahedron", "axes"),
    "mass": ("node", "grid", "point", "nodes", "grids", "mass", "inertia", "center"),
    "spring": ("a", "b", "k"),
    "spider": ("node", "grid", "point", "nodes", "grids"),
    "support": ("node", "grid", "point", "nodes", "grids", "dofs"),
    "connection": ("name", "point", "grid", "nodes", "grids"),
}
# the keys that name one node, and those that name a set of nodes
ONE_NODE, NODE_SETS = ("node", "grid", "point"), ("nodes", "grids")
MATERIAL_KEYS = ("E", "nu", "rho", "G", "E1", "E2", "nu12", "G12", "G13", "G23", "E3", "nu13",
                 "nu23", "C")
ORTHOTROPIC_KEYS = ("E1", "E2", "E3", "nu12", "nu13", "nu23", "G12", "G13", "G23")
LAMINA_KEYS = ("E1", "E2", "nu12", "G12", "G13", "G23")
PLY_KEYS = ("material", "thickness", "angle")
DRILLING_MAX = 1e-6 * K6ROT_LIMIT
"""The largest drilling penalty (over G) a shell block takes: a deck's largest K6ROT (Nastran's
penalty is 1e-6 K6ROT G)."""
RIGID_KEYS = ("mass", "inertia", "center")
CELL_TYPES = {"beam": ("line",), "shell": ("triangle", "quad"), "solid": tuple(SOLID_TYPES)}
_CELL_DIM = {"vertex": 0, "line": 1, "line3": 1, "triangle": 2, "triangle6": 2, "quad": 2,
             "quad8": 2, "quad9": 2, "tetra": 3, "tetra10": 3, "hexahedron": 3,
             "hexahedron20": 3, "hexahedron27": 3, "wedge": 3, "wedge15": 3, "pyramid": 3,
             "pyramid13": 3}


# -- entry points -------------------------------------------------------------------------------
def read_toml(path, what: str = "file") -> dict:
    """Parse a TOML file; a missing file, a syntax error or binary content is a ModelError."""
    path = Path(path)
    if not is_file(path):
        try:  # (a folder and /dev/null were 'file not found')
            kind = "is a folder" if path.is_dir() else \
                "is not a regular file (a device, pipe or socket)" if path.exists() else None
        except OSError:
            kind = None
        raise ModelError(f"{path}: {what} {kind}" if kind else f"{path}: {what} not found")
    data = path.read_bytes()
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ModelError(f"{path}: the file is UTF-16 text: TOML is UTF-8 (save it as UTF-8)")
    try:
        # utf-8-sig: a byte-order mark (Windows editors write one) was 'Invalid statement (at
        # line 1, column 1)'
        return tomllib.loads(data.decode("utf-8-sig"))
    except tomllib.TOMLDecodeError as e:
        raise ModelError(f"{path}: TOML syntax error: {e}") from None
    except UnicodeDecodeError as e:
        raise ModelError(f"{path}: not a text file: {e}") from None


def read_component(path) -> Component:
    """Read a component file into a :class:`fe.Component`: a TOML file over a mesh or a Nastran
    deck (``nastran = "deck.bdf"``), or a Nastran deck itself (:func:`fe.nastran.is_deck`)."""
    from .nastran import is_deck, read_deck_component

    path = Path(path)
    src = str(path)
    if path.suffix.lower() == ".inp" and is_file(path):  # an Abaqus deck with its sections
        return build_component({"name": path.stem, "abaqus": path.name}, None, src, path.parent)
    if path.suffix.lower() not in (".toml", ".inp") and is_deck(path):
        comp = read_deck_component(path, {"name": path.stem}, src)
        comp.files = [str(path)]
        return comp
    spec = read_toml(path, "component file")
    spec.setdefault("name", path.stem)
    if "nastran" in spec:
        comp = _deck_component(spec, path.parent, src)
        comp.files = [str(path)]
        return comp
    if "matrices" in spec or "abaqus" in spec:
        return build_component(spec, None, src, path.parent)
    mesh = read_mesh(spec["mesh"], path.parent, src) \
        if isinstance(spec.get("mesh"), str) and spec["mesh"] and "rigid" not in spec else None
    comp = build_component(spec, mesh, src)
    comp.files = [str(path)] + ([str(path.parent / spec["mesh"])] if mesh is not None else [])
    return comp


def _deck_component(spec: dict, base_dir, src: str) -> Component:
    """``nastran = "deck.bdf"`` (or ``nastran = { file, mass, spc, mpc }``) with ``mass = "deck" |
    "lumped" | "consistent"``: the deck's elements, then this file's node-based blocks."""
    from .nastran import read_deck_component

    nas = spec.pop("nastran")
    if isinstance(nas, str):
        nas = {"file": nas}
    check_keys(nas, NASTRAN_KEYS, src, "nastran")
    if not isinstance(nas.get("file"), str):
        raise ModelError(f"{src}: nastran: give the deck as nastran = \"deck.bdf\" or "
                         "nastran = { file = \"deck.bdf\" }")
    for kind in ("mesh", "materials", "beam", "shell", "solid", "rigid"):
        if kind in spec:
            raise ModelError(f"{src}: {kind!r}: a component over a Nastran deck takes its "
                             "elements, properties and materials from the deck")
    if isinstance(spec.get("mass"), str):
        if "mass" in nas and nas["mass"] != spec["mass"]:
            # (the nastran table's won silently: a consistent mass asked for, a lumped one used)
            raise ModelError(f"{src}: mass = {spec['mass']!r} and nastran.mass = "
                             f"{nas['mass']!r} differ: give the mass formulation once")
        nas.setdefault("mass", spec.pop("mass"))
    opts = {}
    for key in ("spc", "mpc"):
        if key in nas:
            v = nas[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ModelError(f"{src}: nastran.{key} must be a set ID >= 1, got {v!r}")
            opts[key] = v
    if "mass" in nas:
        if nas["mass"] not in ("deck", "lumped", "consistent"):  # (this file's key: named here)
            raise ModelError(f"{src}: mass must be \"deck\", \"lumped\" or \"consistent\" for "
                             f"a component over a Nastran deck, got {nas['mass']!r}")
        opts["mass"] = nas["mass"]
    path = Path(base_dir) / nas["file"]
    if not is_file(path):
        raise ModelError(f"{src}: nastran: deck {nas['file']!r} not found (looked for "
                         f"{path.resolve()})")
    return read_deck_component(path, spec, src, options=opts)


def read_mesh(name: str, base_dir, source: str = "<code>") -> meshio.Mesh:
    """``meshio.read`` of ``base_dir / name``, with a :class:`ModelError` for a missing, empty,
    unreadable or pointless file (meshio's own ``sys.exit`` and printed messages included)."""
    path = Path(base_dir) / name
    if not is_file(path):
        raise ModelError(f"{source}: mesh file {name!r} not found (looked for {path.resolve()})")
    what = f"{source}: mesh file {name!r}"
    if path.stat().st_size == 0:
        raise ModelError(f"{what} is empty")
    inp = path.read_text(errors="replace") if path.suffix.lower() == ".inp" else None
    joined = None
    if inp is not None:
        joined = _abaqus_defaults(_join_keyword_lines(inp))
        _check_inp_layout(joined, what)
    said = io.StringIO()
    try:
        # meshio prints some of its errors (to stdout and stderr) before it exits; numpy's
        # warnings on a broken file (a GENERATE step of 0: 'divide by zero') come before the
        # error that names it, and say nothing more
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said), \
                np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if joined is not None and joined != inp:
                # meshio reads a keyword line only up to its end: a continued
                # '*ELEMENT, TYPE=B31,' lost ELSET= and read the next line as an element
                mesh = _read_inp_text(joined)
            else:
                mesh = meshio.read(path)
        if inp is not None:
            _abaqus_sets(joined, mesh)
    except SystemExit:  # meshio calls sys.exit(1) on some unreadable files
        told = re.sub(r"\S*epa-\w+\.inp", path.name, _said(said))  # (not the temporary copy)
        raise ModelError(f"{what}: meshio cannot read it{_as_format(path)}: "
                         f"{told or 'no reason given'}") from None
    except Exception as e:  # meshio raises many types (ReadError, ValueError, IndexError, ...)
        if isinstance(e, KeyError) and e.args and path.suffix.lower() == ".inp":
            # meshio's Abaqus reader looks an element's node label up: 'KeyError: 999'
            # (or a *NSET line: meshio looks those up in read_buffer, the elements' in
            # _read_cells)
            tb, frames = e.__traceback__, []
            while tb is not None:
                frames.append(tb.tb_frame.f_code.co_name)
                tb = tb.tb_next
            where = "a *NSET" if "read_buffer" in frames and "_read_cells" not in frames \
                else "an element"
            raise ModelError(f"{source}: cannot read mesh file {name!r}: {where} names node "
                             f"{e.args[0]!r}, which no *NODE line defines") from None
        if isinstance(e, KeyError) and e.args and path.suffix.lower() in (".bdf", ".nas",
                                                                          ".dat", ".fem"):
            # (meshio's Nastran reader looks an element's GRID up: 'KeyError: 7')
            raise ModelError(f"{source}: cannot read mesh file {name!r}: an element names GRID "
                             f"{e.args[0]!r}, which no GRID line defines") from None
        if path.suffix.lower() == ".inp" and "Maximum allowed size exceeded" in str(e):
            # meshio's np.arange of a GENERATE line 'start, end, 0'
            raise ModelError(f"{source}: cannot read mesh file {name!r}: a *NSET or *ELSET, "
                             "GENERATE line needs start <= end and a step >= 1") from None
        text = re.sub(r"\S*epa-\w+\.inp", path.name, str(e))  # (not the temporary copy)
        raise ModelError(f"{source}: cannot read mesh file {name!r}: {type(e).__name__}: {text}"
                         f"{_where_in_text(path, e)}{_binary_hint(path)}") from None
    if path.suffix.lower() in (".bdf", ".nas", ".dat", ".fem", ".blk", ".bulk"):
        _check_bdf_frames(path, what)
    mesh.epa_file = name
    if np.size(mesh.points) == 0:
        raise ModelError(f"{what} has no points: not a mesh meshio can read"
                         f"{_as_format(path)}{_binary_hint(path)}")
    _check_tags(mesh, what)
    return mesh


TAG_DATA = ("gmsh:physical", "nastran:ref")
"""The cell data that name cell sets (:func:`cell_sets`): one integer tag per cell."""


def _check_tags(mesh: meshio.Mesh, what: str) -> None:
    """Each block of the cell data :func:`cell_sets` reads is one whole-number tag per cell: a
    two-column array was an IndexError (exit 3), a NaN 'cannot convert float NaN to integer'
    naming nothing, and 1.5 read as the group "1" (fuzz round 14)."""
    for key in TAG_DATA:
        for k, tags in enumerate((mesh.cell_data or {}).get(key, [])[: len(mesh.cells)]):
            a = np.asarray(tags)
            n = len(mesh.cells[k].data)
            if a.shape != (n,) or a.dtype.kind not in "iuf" or not np.all(np.isfinite(a)) \
                    or np.any(a != np.round(a)):
                shown = a.ravel()[:4].tolist() if a.dtype.kind in "iuf" else a.dtype
                raise ModelError(f"{what}: cell data {key!r} of its {mesh.cells[k].type} "
                                 f"block must be one whole-number tag per cell ({n}), got an "
                                 f"array of shape {a.shape} ({shown} ...)")


def _check_bdf_frames(path: Path, what: str) -> None:
    """A Nastran deck read as a mesh: meshio takes every GRID's numbers as basic coordinates,
    so a GRID placed in a coordinate system (CP, or GRDSET's) is an error; its positions are
    known to the deck reader, ``nastran = "..."`` (a cylindrical panel became a flat plate,
    mass +15%, exit 0: fuzz round 9). A deck pyNastran cannot read is left to meshio."""
    from .nastran import read_deck

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = read_deck(path)
    except ModelError:
        return
    grdset = getattr(getattr(model, "grdset", None), "cp", 0) or 0
    for nid, node in sorted(model.nodes.items()):
        cp = node.cp if node.cp not in (None, 0) else grdset
        if cp:
            raise ModelError(f"{what}: GRID {nid} is placed in coordinate system CP = {cp}, "
                             "which meshio, which reads the mesh, ignores (it takes the numbers "
                             f"as basic): read the deck as a Nastran component, nastran = "
                             f"\"{path.name}\", or give the GRIDs in basic")


def _where_in_text(path: Path, e: Exception) -> str:
    """``" (line 5: '2, abc, 0.0, 0.0')"``: the first line of a text mesh holding the field a
    reader could not convert; ``" (the file ends early ...)"`` for an index past its end."""
    m = re.search(r"(?:could not convert string to float|invalid literal for \w+\(\) with "
                  r"base \d+): '([^']*)'", str(e))
    if isinstance(e, IndexError) or "out of range" in str(e):
        return " (the file ends early, a section is cut short, or an element names a node the " \
            "file does not define)"
    if not m or not m.group(1).strip():
        return ""
    token = m.group(1).strip()
    try:
        with open(path, errors="replace") as f:
            for k, line in enumerate(f, start=1):
                if token in [t.strip() for t in re.split(r"[,\s]+", line)]:
                    return f" (line {k}: {line.strip()[:80]!r})"
    except OSError:
        pass
    return ""


def _said(buf: io.StringIO) -> str:
    return " ".join(buf.getvalue().split())[:300]


def _as_format(path: Path) -> str:
    return f" as a {path.suffix} file" if path.suffix else ""


def _binary_hint(path: Path) -> str:
    """``" (the file is binary ...)"`` when a text format's file holds NUL bytes."""
    text_formats = {".inp", ".bdf", ".nas", ".dat", ".fem", ".obj", ".off", ".stl", ".vtk"}
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return ""
    if path.suffix.lower() in text_formats and b"\0" in head:
        return f" (the file holds binary data, not the text a {path.suffix} file is)"
    return ""


def _read_inp_text(text: str) -> meshio.Mesh:
    """meshio's reading of an Abaqus input given as text (meshio's public reader takes a path:
    a temporary copy; *INCLUDE is refused before, :func:`_check_inp_layout`)."""
    fd, tmp = tempfile.mkstemp(suffix=".inp", prefix="epa-")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        return meshio.read(tmp, file_format="abaqus")
    finally:
        os.unlink(tmp)


def _abaqus_sets(text: str, mesh: meshio.Mesh) -> None:
    """Re-read the ``*ELSET``/``*NSET`` (and ``*ELEMENT, ELSET=``) sets of an Abaqus input.

    Abaqus sets are cumulative: a name defined twice holds both lists (meshio's own writer
    repeats a set once per element type). meshio 5.3 keeps only the last definition, so the sets
    are rebuilt here from the text; files with ``*INCLUDE`` or several ``*NODE`` blocks keep
    meshio's sets.
    """
    lines = text.splitlines()
    heads = [i for i, ln in enumerate(lines) if ln.startswith("*") and not ln.startswith("**")]
    keywords = [_abaqus_keyword(lines[i]) for i in heads]
    kinds = [k for k, _ in keywords]
    if "INCLUDE" in kinds or kinds.count("NODE") != 1 or kinds.count("ELEMENT") != len(mesh.cells):
        return
    bounds = heads[1:] + [len(lines)]
    elem_ids, node_ids = [], None
    # Abaqus set names are case-insensitive: 'Part1' and 'PART1' are one set (meshio kept two,
    # and a section on one left the other's elements without properties); upper-case keys,
    # the first spelling as the set's name
    defs = {"ELSET": {}, "NSET": {}}
    spelling = {"ELSET": {}, "NSET": {}}
    from_elsets: dict[str, list[str]] = {}  # *NSET, ELSET=: node set -> element set names
    for (kw, params), a, b in zip(keywords, heads, bounds, strict=True):
        body = [ln for ln in lines[a + 1 : b] if ln.strip() and not ln.startswith("**")]
        kind = "ELSET" if kw == "ELEMENT" else kw
        name = params.get(kind) if kind in defs else None
        if name:
            spelling[kind].setdefault(name.upper(), name)
        if kw == "NODE":
            node_ids = np.array([int(ln.split(",")[0]) for ln in body], dtype=np.int64)
            mesh.epa_node_labels = node_ids  # (messages name the file's labels)
        elif kw == "ELEMENT":
            width = mesh.cells[len(elem_ids)].data.shape[1] + 1
            ids = _ints(body).reshape(-1, width)[:, 0]
            elem_ids.append(ids)
            if name:
                defs["ELSET"].setdefault(name.upper(), []).append(ids)
        elif kw == "NSET" and name and "ELSET" in params:
            # the nodes of element sets: ELSET=NAME, or bare ELSET with their names as data
            # (the parameter was ignored: an empty set, or the sets' nodes silently dropped)
            named = [params["ELSET"]] if params["ELSET"] else \
                [t.strip() for t in ",".join(body).split(",") if t.strip()]
            from_elsets.setdefault(name.upper(), []).extend(named)
        elif name:
            defs[kw].setdefault(name.upper(), []).extend(_set_entries(body, "GENERATE" in params))
    if node_ids is None or len(node_ids) != len(mesh.points):
        return
    all_ids = np.concatenate(elem_ids) if elem_ids else np.zeros(0, np.int64)
    for ids, what in ((node_ids, "*NODE: node label"), (all_ids, "*ELEMENT: element id")):
        u, counts = np.unique(ids, return_counts=True)
        if np.any(counts > 1):  # meshio kept one of them without a word: which one, it says not
            raise ValueError(f"{what} {int(u[counts > 1][0])} is defined {int(counts.max())} "
                             f"times ({int(np.sum(counts > 1))} such)")
    block = np.repeat(np.arange(len(elem_ids)), [len(e) for e in elem_ids])
    local = np.concatenate([np.arange(len(e)) for e in elem_ids]) if elem_ids else all_ids
    mesh.cell_sets = {}
    for key, name in spelling["ELSET"].items():
        pos = _lookup(all_ids, _resolve(defs["ELSET"], key), f"*ELSET {name}", "element")
        mesh.cell_sets[name] = [local[pos[block[pos] == k]] for k in range(len(elem_ids))]
    mesh.point_sets = {name: np.unique(_lookup(node_ids, _resolve(defs["NSET"], key),
                                               f"*NSET {name}", "node"))
                       for key, name in spelling["NSET"].items()}
    upper = {k.upper(): k for k in mesh.cell_sets}
    for key, names in from_elsets.items():
        nodes = [mesh.point_sets[spelling["NSET"][key]]]
        for e in names:
            if e.upper() not in upper:
                raise ValueError(f"*NSET {spelling['NSET'][key]}, ELSET={e}: no element set "
                                 f"{e!r}")
            nodes += [mesh.cells[k].data[idx].ravel()
                      for k, idx in enumerate(mesh.cell_sets[upper[e.upper()]]) if len(idx)]
        mesh.point_sets[spelling["NSET"][key]] = np.unique(np.concatenate(nodes))


def _join_keyword_lines(text: str) -> str:
    """``text`` with each keyword line that ends in a comma joined to the lines that continue
    it (Abaqus's rule), the continuation lines left blank so that line numbers stay."""
    rows = text.splitlines()
    i = 0
    while i < len(rows):
        head = rows[i].strip()
        j = i
        if head.startswith("*") and not head.startswith("**"):
            while head.endswith(",") and j + 1 < len(rows):
                nxt = rows[j + 1].strip()
                if nxt.startswith("*") and not nxt.startswith("**"):
                    break  # a keyword: no continuation (fe.abaqus.read_deck says so)
                j += 1
                # (a comment is dropped: meshio ends an element block there)
                head, rows[j] = head if nxt.startswith("**") or not nxt else f"{head} {nxt}", ""
            rows[i] = head if j > i else rows[i]
        i = j + 1
    return "\n".join(rows) + "\n"


_TYPE_VALUE = re.compile(r"(?i)(\bTYPE\s*=\s*)([^,\s]+)")


def _abaqus_defaults(text: str) -> str:
    """``text`` as Abaqus reads it, written out where meshio would not (line numbers kept): an
    element ``TYPE`` in upper case (Abaqus takes ``c3d8``; meshio knows only ``C3D8``), a
    ``*NODE`` line's omitted coordinates as 0 (meshio's points became ragged), a ``GENERATE``
    line's omitted increment as 1 (meshio's 'Couldn't read file')."""
    rows = text.split("\n")
    kw, params = "", {}
    for i, ln in enumerate(rows):
        s = ln.strip()
        if s.startswith("**") or not s:
            continue
        if s.startswith("*"):
            kw, params = _abaqus_keyword(s)
            if kw == "ELEMENT":
                rows[i] = _TYPE_VALUE.sub(lambda m: m.group(1) + m.group(2).upper(), ln)
            continue
        if kw != "NODE" and not (kw in ("NSET", "ELSET") and "GENERATE" in params):
            continue  # (an element line, the most of a mesh: nothing to write out)
        f = [x.strip() for x in s.split(",")]
        while f and not f[-1]:
            f.pop()
        if kw == "NODE" and 1 <= len(f) < 4:
            rows[i] = ", ".join(f + ["0.0"] * (4 - len(f)))
        elif kw != "NODE" and len(f) == 2:
            rows[i] = ", ".join(f + ["1"])
    return "\n".join(rows)


def _check_inp_layout(text: str, what: str) -> None:
    """What meshio would read wrongly without a word: several ``*NODE`` blocks (it keeps the
    last one's points, and the elements of the others land on them: a deck of two cantilevers
    read as one of three nodes), and the element and node data of :func:`_check_inp_data`."""
    rows = text.splitlines()
    lines = [(i, ln) for i, ln in enumerate(rows, start=1)
             if ln.lstrip().startswith("*") and not ln.lstrip().startswith("**")]
    nodes = [i for i, ln in lines if _abaqus_keyword(ln.strip())[0] == "NODE"]
    if len(nodes) > 1:
        raise ModelError(f"{what}: {len(nodes)} *NODE blocks (lines "
                         f"{', '.join(str(i) for i in nodes[:6])}): meshio, which reads the mesh, "
                         "places the elements of all but the last on the wrong nodes; give every "
                         "node in one *NODE block")
    for i, ln in lines:
        kw, params = _abaqus_keyword(ln.strip())
        # meshio reads node coordinates as rectangular, in the part's own axes: a cylindrical
        # panel (SYSTEM=C) became a flat plate and an instance kept its part's place (a
        # connection there was a 5.3 m rigid spider), exit 0 (fuzz round 9)
        if kw == "NODE" and params.get("SYSTEM", "R").upper() not in ("R", ""):
            raise ModelError(f"{what}: *NODE (line {i}): SYSTEM={params['SYSTEM']}: only "
                             "rectangular node coordinates (SYSTEM=R) are read (meshio, which "
                             "reads the mesh, would take these as rectangular)")
        if kw in ("PART", "INSTANCE", "ASSEMBLY"):
            raise ModelError(f"{what}: *{kw} (line {i}): meshio, which reads the mesh, ignores "
                             "the instances' placement (each part stays in its own coordinates)"
                             ": write the input file flat (no *PART/*ASSEMBLY)")
        _check_inp_data(rows, i, kw, params, what)


# beams meshio reads as something else: B33 (2 nodes, cubic) as a 3-node line, which took the
# next element's label for a node ("15 'line3' cells" from 20 elements)
_UNREAD_BEAMS = {"B33": "a 2-node cubic beam", "B33H": "a 2-node cubic beam"}


def _check_inp_data(rows: list[str], head: int, kw: str, params: dict, what: str) -> None:
    """Data of the keyword on line ``head`` (1-based) that meshio misreads: node normals after
    x, y, z (meshio made 6-D points), an orientation node on a 2-node beam (meshio's 'Expected
    number of data items') and the beam types of :data:`_UNREAD_BEAMS`."""
    etype = params.get("TYPE", "").upper()
    label = f"{what}: *{kw}" + (f", TYPE={etype}" if kw == "ELEMENT" else "") + f" (line {head})"
    if kw == "ELEMENT" and etype in _UNREAD_BEAMS:
        raise ModelError(f"{label}: {etype} ({_UNREAD_BEAMS[etype]}) is not read: the beams "
                         "read are the 2-node B31, B31H (give the elements as B31)")
    if kw not in ("NODE", "ELEMENT") or (kw == "ELEMENT" and etype not in ("B31", "B31H")):
        return
    for j in range(head, len(rows)):
        s = rows[j].strip()
        if s.startswith("*") and not s.startswith("**"):
            return
        f = [x.strip() for x in s.split(",")] if s and not s.startswith("**") else []
        while f and not f[-1]:
            f.pop()
        if kw == "NODE" and len(f) > 4:
            raise ModelError(f"{label}: line {j + 1}: node {f[0]} gives a normal "
                             f"({', '.join(f[4:])}) after x, y, z: nodal normals are not read "
                             "(for a beam they set the section axis n2); give the beam's n1 on "
                             "the second data line of its *BEAM SECTION instead")
        if kw == "ELEMENT" and len(f) == 4:
            raise ModelError(f"{label}: line {j + 1}: element {f[0]} has a third node {f[3]} "
                             "(an orientation node, which sets n1): not read; give n1 on the "
                             "second data line of the *BEAM SECTION instead")


def _abaqus_keyword(line: str) -> tuple[str, dict]:
    words = line[1:].split(",")
    params = {}
    for w in words[1:]:
        key, _, value = w.partition("=")
        value = value.strip()
        if len(value) > 1 and value[0] == value[-1] == '"':  # ELSET="WING 1": Abaqus's quotes
            value = value[1:-1]
        params[key.strip().upper()] = value
    return words[0].strip().upper(), params


def _ints(body: list[str]) -> np.ndarray:
    return np.array(",".join(body).replace(",", " ").split(), dtype=np.int64)


def _set_entries(body: list[str], generate: bool) -> list:
    """Ids (int arrays) and names of other sets (str) of a set definition."""
    tokens = [t.strip() for t in ",".join(body).split(",") if t.strip()]
    names = [t for t in tokens if not t.lstrip("-").isdigit()]
    ids = np.array([int(t) for t in tokens if t.lstrip("-").isdigit()], dtype=np.int64)
    if generate:
        if len(ids) % 3:
            raise ValueError(f"a GENERATE set needs start, end, step triples, got {ids.tolist()}")
        triples = ids.reshape(-1, 3)
        if np.any(triples[:, 2] < 1) or np.any(triples[:, 1] < triples[:, 0]):
            # a step of 0 was numpy's 'Maximum allowed size exceeded'
            bad = triples[(triples[:, 2] < 1) | (triples[:, 1] < triples[:, 0])][0].tolist()
            raise ValueError(f"a GENERATE set needs start <= end and step >= 1, got {bad}")
        ids = np.concatenate([np.arange(a, b + 1, c) for a, b, c in triples]) \
            if len(ids) else ids
    return [ids, *names]


def _resolve(defs: dict, name: str, seen=()) -> np.ndarray:
    """All ids of set ``name``, following references to other sets of the same kind."""
    if name in seen:
        raise ValueError(f"set {name!r} refers to itself")
    out = []
    for entry in defs.get(name, []):  # (names as upper-case keys: Abaqus's are case-insensitive)
        out.append(_resolve(defs, entry.upper(), (*seen, name)) if isinstance(entry, str)
                   else entry)
    return np.concatenate(out) if out else np.zeros(0, np.int64)


def _lookup(ids: np.ndarray, wanted: np.ndarray, what: str = "a set", kind: str = "id") \
        -> np.ndarray:
    """Positions in ``ids`` of the ``wanted`` ids; an id that does not exist is an error (a set
    that silently loses members loses their properties, supports or loads)."""
    if len(wanted) == 0:
        return np.zeros(0, np.int64)
    order = np.argsort(ids)
    pos = np.searchsorted(ids, wanted, sorter=order)
    pos = np.clip(pos, 0, max(len(ids) - 1, 0))
    ok = (ids[order[pos]] == wanted) if len(ids) else np.zeros(len(wanted), bool)
    if not ok.all():
        bad = np.unique(wanted[~ok])
        raise ValueError(f"{what} names {len(bad)} {kind} id(s) that the file does not define "
                         f"(first: {bad[:5].tolist()})")
    return np.unique(order[pos[ok]])


def build_component(spec: dict, mesh: meshio.Mesh | None, source: str = "<code>",
                    base_dir=None) -> Component:
    """Build a :class:`fe.Component` from a parsed component ``spec`` (the TOML schema above).

    ``mesh`` is the mesh the blocks refer to; when it is ``None`` and ``spec["mesh"]`` names a
    file, that file is read relative to ``base_dir`` (default: the current directory).
    """
    if "components" in spec and isinstance(spec["components"], dict):
        # (was "unknown key 'components'", a key the system files do have)
        raise ModelError(f"{source}: is a system file (it has [components]), not a component "
                         "file: a component is a mesh, a Nastran or Abaqus deck, or matrices")
    check_keys(spec, TOP_KEYS, source, "the top level")
    for key in ("name", "mesh"):
        if key in spec and (not isinstance(spec[key], str) or not spec[key]):
            raise ModelError(f"{source}: {key} must be a non-empty string, got {spec[key]!r}")
    if spec.get("unused_cells", "error") not in ("error", "ignore"):
        raise ModelError(f"{source}: unused_cells must be \"error\" or \"ignore\", got "
                         f"{spec['unused_cells']!r}")
    name = str(spec.get("name", Path(source).stem if source != "<code>" else "component"))
    if "rigid" in spec:
        return _build_rigid(spec, name, source, mesh)
    if "matrices" in spec:
        from .matrices import matrix_component

        return matrix_component(spec, base_dir or ".", source)
    if "abaqus" in spec:
        from .abaqus import abaqus_component

        return abaqus_component(spec, base_dir or ".", source)
    if mesh is None and isinstance(spec.get("mesh"), str):
        mesh = read_mesh(spec["mesh"], base_dir or ".", source)
    if mesh is None:
        raise ModelError(f"{source}: a component needs mesh = \"file\" (or a [rigid] table)")
    return _Build(spec, mesh, name, source).run()


# -- helpers shared by both kinds ------------------------------------------------------------
def check_keys(block, valid, source: str, item: str) -> None:
    """Unknown keys of a table are errors, with the nearest valid key suggested."""
    if not isinstance(block, dict):
        raise ModelError(f"{source}: {item} must be a table, got {block!r}")
    for key in block:
        if key not in valid:
            close = difflib.get_close_matches(key, valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ModelError(f"{source}: {item}: unknown key {key!r}{hint}; valid keys: "
                             f"{', '.join(valid)}")


def _blocks(spec: dict, kind: str, source: str) -> list[tuple[str, dict]]:
    """The ``[[kind]]`` blocks with their labels (``[[shell]] #2 cells="dish"``), keys checked."""
    raw = spec.get(kind, [])
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise ModelError(f"{source}: {kind} must be an array of tables [[{kind}]], got {raw!r}")
    out = []
    for i, block in enumerate(raw, start=1):
        label = f"[[{kind}]] #{i}"
        if isinstance(block, dict):
            for key in ("cells", "name", "nodes"):
                if isinstance(block.get(key), str):
                    label += f' {key}="{block[key]}"'
                    break
        check_keys(block, BLOCK_KEYS[kind], source, label)
        out.append((label, block))
    return out


def _is_vector(v, n: int) -> bool:
    """``v`` a list of ``n`` finite numbers (not booleans)."""
    return isinstance(v, list) and len(v) == n and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


def _is_matrix(v, n: int) -> bool:
    """``v`` a list of ``n`` rows of ``n`` finite numbers."""
    return isinstance(v, list) and len(v) == n and all(_is_vector(r, n) for r in v)


def _number(block, key, source, label, *, default=None, positive=False, nonneg=False) -> float:
    if key not in block:
        if default is None:
            raise ModelError(f"{source}: {label}: missing key {key!r}")
        return default
    v = block[key]
    if not finite_number(v):
        raise ModelError(f"{source}: {label}: {key} must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise ModelError(f"{source}: {label}: {key} must be > 0, got {float(v)!r}")
    if nonneg and not v >= 0:
        raise ModelError(f"{source}: {label}: {key} must be >= 0, got {float(v)!r}")
    return float(v)


def _vector(v, n, source, label, key) -> np.ndarray:
    ok = isinstance(v, (list, tuple)) and len(v) == n and all(finite_number(x) for x in v)
    a = np.asarray(v, float) if ok else None
    if a is None or not np.all(np.isfinite(a)):
        raise ModelError(f"{source}: {label}: {key} must be a list of {n} numbers, got {v!r}")
    return a


def _moments(ev: np.ndarray, tol: float) -> list[float]:
    """Principal moments as quoted in an error: round-off (within ``tol``) shown as 0, the
    rest to 12 digits (``np.round(ev, 12)`` overflowed for moments of 1e300)."""
    return [0.0 if abs(x) <= tol else float(f"{x:.12g}") for x in ev]


def _inertia(block, source, label, definite: bool = False) -> np.ndarray:
    """``[Ixx, Iyy, Izz, Ixy, Iyz, Ixz]`` of a real body: principal moments ``I1..I3 >= 0``
    (``> 0`` with ``definite``) with ``Ii + Ij >= Ik`` for every permutation (``Ii + Ij - Ik =
    2 sum m z^2 >= 0`` along the third principal axis), up to round-off."""
    if "inertia" not in block:
        if definite:
            raise ModelError(f"{source}: {label}: missing key 'inertia' (a rigid body needs "
                             "its inertia tensor, [Ixx, Iyy, Izz, Ixy, Iyz, Ixz])")
        return np.zeros(6)
    J6 = _vector(block["inertia"], 6, source, label, "inertia [Ixx, Iyy, Izz, Ixy, Iyz, Ixz]")
    J = inertia_tensor(J6)
    ev = np.linalg.eigvalsh(J)
    # (relative to the tensor's own size: an absolute floor of 1e-12 called a 1 mg body's
    # 1e-12 kg m^2 zero, fuzz round 13)
    tol = 1e-12 * float(abs(ev).max())
    if ev.min() < -tol or np.any(J6[:3] < 0):
        raise ModelError(f"{source}: {label}: inertia {J6.tolist()} is not a physical inertia "
                         f"tensor (principal moments {_moments(ev, tol)} must be >= 0)")
    if ev[0] + ev[1] < ev[2] - 1e-9 * max(float(ev[2]), 1e-300):
        raise ModelError(f"{source}: {label}: inertia {J6.tolist()}: principal moments "
                         f"{_moments(ev, tol)} violate the triangle inequality "
                         f"I1 + I2 >= I3 ({ev[0]:.6g} + {ev[1]:.6g} < {ev[2]:.6g}): no body "
                         "has them (check the order Ixx Iyy Izz Ixy Iyz Ixz and the units)")
    if definite and not ev.min() > tol:
        raise ModelError(f"{source}: {label}: inertia {J6.tolist()} has principal moments "
                         f"{_moments(ev, tol)}: a rigid body's must all be > 0, else "
                         "its 6x6 mass matrix is singular")
    return J6


def _rows_in(rows: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Which rows of ``rows`` (sorted node tuples) occur in ``table`` (same width)."""
    if not len(table) or not len(rows):
        return np.zeros(len(rows), bool)
    _, inv = np.unique(np.vstack([table, rows]), axis=0, return_inverse=True)
    inv = inv.ravel()
    return np.isin(inv[len(table):], inv[: len(table)])


def _build_rigid(spec, name, source, mesh) -> Component:
    for kind in ("mesh", "beam", "shell", "solid", "mass", "spring", "spider", "support"):
        if kind in spec:
            raise ModelError(f"{source}: a [rigid] component takes only [[connection]] blocks, "
                             f"not {kind!r}")
    if mesh is not None:
        raise ModelError(f"{source}: a [rigid] component has no mesh")
    rigid = spec["rigid"]
    check_keys(rigid, RIGID_KEYS, source, "[rigid]")
    m = _number(rigid, "mass", source, "[rigid]", positive=True)
    J6 = _inertia(rigid, source, "[rigid]", definite=True)
    center = _vector(rigid.get("center", [0, 0, 0]), 3, source, "[rigid]", "center")
    points = {}
    for label, block in _blocks(spec, "connection", source):
        if "nodes" in block:
            raise ModelError(f"{source}: {label}: a rigid component's connection has no nodes")
        cname = _connection_name(block, source, label, points)
        points[cname] = _vector(block.get("point"), 3, source, label, "point")
    if not points:
        raise ModelError(f"{source}: [rigid] component {name!r} needs at least one [[connection]]")
    return rigid_component(name, m, J6, center, points, source=source)


def _connection_name(block, source, label, taken) -> str:
    cname = block.get("name")
    if not isinstance(cname, str) or not cname:
        raise ModelError(f"{source}: {label}: name must be a non-empty string, got {cname!r}")
    if cname in taken:
        raise ModelError(f"{source}: {label}: connection {cname!r} is defined twice")
    return cname


# -- mesh sets --------------------------------------------------------------------------------
def mesh_points(mesh: meshio.Mesh, source: str = "<code>") -> np.ndarray:
    """Mesh points as (N, 3) floats (2D meshes padded with z = 0); NaN/inf is an error."""
    P = np.asarray(mesh.points, float)
    if P.ndim != 2 or P.shape[1] not in (2, 3):
        raise ModelError(f"{source}: mesh points must be 2D or 3D, got shape {P.shape}")
    if P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(len(P))])
    bad = ~np.all(np.abs(P) <= COORDINATE_LIMIT, axis=1)  # NaN too
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "non-finite coordinates" if not np.all(np.isfinite(P[i])) else \
            f"coordinates beyond {COORDINATE_LIMIT:g} (their squares overflow)"
        labels = getattr(mesh, "epa_node_labels", None)
        node = f"node {int(labels[i])}" if labels is not None and len(labels) == len(P) \
            else f"mesh node {i}"
        file = getattr(mesh, "epa_file", None)
        raise ModelError(f"{source}: {f'mesh file {file!r}: ' if file else ''}{node} has {what} "
                         f"{P[i].tolist()} ({int(bad.sum())} such nodes)")
    return P


_DIM_NAMES = {0: "point", 1: "curve", 2: "surface", 3: "volume"}


def cell_sets(mesh: meshio.Mesh) -> dict[str, list[tuple[str, np.ndarray]]]:
    """Named cell sets of ``mesh``: name -> list of (cell type, connectivity) pieces.

    From ``mesh.cell_sets`` (not meshio's internal ``gmsh:`` ones), Gmsh physical groups
    (``gmsh:physical`` with names from ``field_data``: ``{name: [tag, dim]}``) and Nastran
    property ids (``nastran:ref`` as ``PID<n>``). A cell named twice (meshio's Gmsh 4 reader gives
    both ``cell_sets`` and ``gmsh:physical``) is counted once. An unnamed physical group is its
    tag (``"1"``), or ``"surface:1"``, ``"curve:1"``, ... where unnamed groups of two dimensions
    share the tag.
    """
    found: dict[str, dict[int, list]] = {}

    def add(name, k, idx):
        found.setdefault(str(name), {}).setdefault(k, []).append(np.asarray(idx, np.int64).ravel())

    for name, per_block in (mesh.cell_sets or {}).items():
        if not str(name).startswith("gmsh:"):
            for k, idx in enumerate(per_block[: len(mesh.cells)]):
                if idx is not None:
                    add(name, k, idx)
    data = mesh.cell_data or {}
    names = {(int(v[0]), int(v[1])): str(k) for k, v in (mesh.field_data or {}).items()
             if np.size(v) >= 2}
    physical = data.get("gmsh:physical", [])[: len(mesh.cells)]
    # an unnamed group is named by its tag; Gmsh numbers each dimension's groups on their own,
    # so a tag of unnamed groups in two dimensions names each as "surface:1", "curve:1" (a
    # Physical Surface(1) and a Physical Curve(1) were merged into one set "1": fuzz round 9)
    dims_of: dict[int, set] = {}
    for k, tags in enumerate(physical):
        dim = _CELL_DIM.get(mesh.cells[k].type, -1)
        for tag in np.unique(tags):
            if (int(tag), dim) not in names:
                dims_of.setdefault(int(tag), set()).add(dim)
    for k, tags in enumerate(physical):
        dim = _CELL_DIM.get(mesh.cells[k].type, -1)
        for tag in np.unique(tags):
            name = names.get((int(tag), dim))
            if name is None:
                name = str(int(tag)) if len(dims_of[int(tag)]) == 1 else \
                    f"{_DIM_NAMES.get(dim, f'dim{dim}')}:{int(tag)}"
            add(name, k, np.flatnonzero(tags == tag))
    for k, pids in enumerate(data.get("nastran:ref", [])[: len(mesh.cells)]):
        for pid in np.unique(pids):
            add(f"PID{int(pid)}", k, np.flatnonzero(pids == pid))
    out = {}
    for name, blocks in found.items():
        pieces = [(mesh.cells[k].type, np.asarray(mesh.cells[k].data)[np.unique(np.concatenate(v))])
                  for k, v in sorted(blocks.items())]
        pieces = [(t, c) for t, c in pieces if len(c)]
        if pieces:
            out[name] = pieces
    return out


def node_sets(mesh: meshio.Mesh, cells: dict | None = None) -> dict[str, np.ndarray]:
    """Named node sets: ``mesh.point_sets``, then the nodes of every cell set of another name."""
    out = {str(k): np.unique(np.asarray(v, dtype=np.int64)) for k, v in
           (mesh.point_sets or {}).items() if not str(k).startswith("gmsh:")}
    for name, pieces in (cell_sets(mesh) if cells is None else cells).items():
        if name not in out:
            out[name] = np.unique(np.concatenate([c.ravel() for _, c in pieces]))
    return out


# -- a mesh-based component -------------------------------------------------------------------
def finish_component(spec: dict, builder: ComponentBuilder, used, six, nodesets: dict,
                     source: str = "<code>", autospc: bool = False, slots=None) -> Component:
    """Apply a spec's ``[[mass]]``, ``[[spring]]``, ``[[spider]]``, ``[[connection]]`` and
    ``[[support]]`` blocks (and ``bodies``) to a builder whose elements are in, and build it.

    Every way into a component (a meshio mesh, a Nastran deck, matrices exported from another
    FE code) fills a :class:`ComponentBuilder` with its elements and then comes here, so these
    blocks mean the same everywhere. ``used`` marks the nodes an element uses, ``six`` those with
    rotations (beams, shells), ``nodesets`` the named node sets; ``grid = ID`` / ``grids = [...]``
    name nodes by ``builder.node_ids``. ``autospc`` removes DOFs without stiffness
    (:meth:`ComponentBuilder.build`). ``slots`` (nodes, 6) marks the DOFs a matrix component's
    rows give (else every translation of a used node is taken to have them).
    """
    return _Blocks(spec, builder, used, six, nodesets, source, slots).run(autospc)


class _Blocks:
    """One pass over the node-based blocks of a spec, in the order masses, springs, spiders,
    connections, supports (masses and springs bind to mesh nodes before spiders add nodes)."""

    KINDS = ("mass", "spring", "spider", "connection", "support")

    def __init__(self, spec, builder, used, six, nodesets, source, slots=None):
        self.spec, self.src, self.b = spec, source, builder
        P = builder.nodes
        self.n_mesh = len(P)
        self.used = np.asarray(used, bool).copy()
        self.six = np.asarray(six, bool).copy()  # nodes with rotations (beams, shells)
        self.nodesets = dict(nodesets)
        self.tied = np.zeros(len(P), bool)  # spider slaves
        # (nodes, 6): the DOFs a matrix component's rows give (None: a mesh's)
        self.slots = None if slots is None else np.asarray(slots, bool)
        self.set_tolerance()
        self.unit_warnings: list[str] = []
        # kind -> the names of its first blocks where a reader wrote them (an Abaqus deck's
        # "*SHELL SECTION, ELSET=PLATE (line 40)"), else "[[shell]] #1 ..."
        self.labels: dict[str, list[str]] = {}

    def blocks(self, kind: str) -> list[tuple[str, dict]]:
        """The ``[[kind]]`` blocks of the spec with their labels (:func:`_blocks`)."""
        names = self.labels.get(kind, [])
        return [(names[i] if i < len(names) else label, block)
                for i, (label, block) in enumerate(_blocks(self.spec, kind, self.src))]

    def set_tolerance(self) -> None:
        """Points match nodes within ``1e-6`` of the size of the nodes the elements use: a
        node no element uses (ignored, as the README says) must not widen it (one at 1e6 in
        a 2 m mesh let a point 1e-4 off the tip bind to it)."""
        P = self.b.nodes[:self.n_mesh]
        size = model_size(P[self.used] if self.used.any() else P)
        self.tol = 1e-6 * max(size if size > 0 else 1.0, 1e-300)

    def run(self, autospc: bool = False) -> Component:
        self.set_tolerance()  # (a mesh's elements are in now: its used nodes are known)
        bodies = self.spec.get("bodies", 1)
        if isinstance(bodies, bool) or not isinstance(bodies, int) or bodies < 1:
            raise ModelError(f"{self.src}: bodies must be an integer >= 1, got {bodies!r}")
        self.b.bodies = bodies
        if not self.used.any():
            raise ModelError(f"{self.src}: no elements: give at least one [[beam]], [[shell]] "
                             "or [[solid]] block")
        for kind in self.KINDS:
            for label, block in self.blocks(kind):
                getattr(self, kind)(label, block)
        self.b.node_sets.update({k: v for k, v in self.nodesets.items()})
        comp = self.b.build(autospc=autospc)
        if self.unit_warnings:
            comp.notes.setdefault("warnings", []).extend(self.unit_warnings)
        if comp.n == 0:  # (it ended in the eigensolve: 'the mass M's largest entry is 0')
            raise ModelError(f"{self.src}: every DOF of the model is fixed (its supports: "
                             "[[support]], *BOUNDARY, the SPC set or the PS field of GRID or "
                             "GRDSET; or removed as without stiffness): no DOF is left to move")
        return comp


    # -- nodes ------------------------------------------------------------------------------
    def node_of(self, v, label, key) -> int:
        """A mesh node given as an index, an external ID (``key == "grid"``) or a point, which an
        element uses."""
        if key == "grid":
            n = self.wrap(label, self.b_node_of_id, v)
            if not self.used[n]:
                note = getattr(self.b, "unused_notes", {}).get(n)
                raise ModelError(f"{self.src}: {label}: grid {v}: no element uses it"
                                 + (f" ({note})" if note else ""))
            return n
        if isinstance(v, int) and not isinstance(v, bool):
            if not 0 <= v < self.n_mesh:
                raise ModelError(f"{self.src}: {label}: {key} = {v} is not a mesh node "
                                 f"(0..{self.n_mesh - 1})")
            if not self.used[v]:
                raise ModelError(f"{self.src}: {label}: {key} = {v}: no element uses mesh node {v}")
            return v
        if key != "point" and not isinstance(v, (list, tuple)):
            # ('point must be a list of 3 numbers, got 10.0' where the file gave node = 10.0)
            raise ModelError(f"{self.src}: {label}: {key} must be a mesh node index (an "
                             f"integer) or a point [x, y, z], got {v!r}")
        p = _vector(v, 3, self.src, label, key if key != "node" else "point")
        cand = np.flatnonzero(self.used)
        # hypot, not the sum of squares: a point at 1e154 must not overflow to inf
        d = np.hypot.reduce(self.b.nodes[cand] - p, axis=1)
        i = int(np.argmin(d))
        if d[i] > self.tol:
            raise ModelError(f"{self.src}: {label}: no mesh node within {self.tol:.3g} of "
                             f"{key} {p.tolist()} (nearest is node {int(cand[i])} at "
                             f"{self.b.nodes[cand[i]].tolist()}, distance {d[i]:.4g})")
        return int(cand[i])

    def b_node_of_id(self, node_id) -> int:
        from .component import node_index_of_id

        return node_index_of_id(self.b.node_ids, node_id, f"component {self.b.name!r}")

    def nodes_of(self, block, label, key) -> np.ndarray:
        """The nodes of ``block[key]``: one node (``node``, ``grid``, ``point``), a node set or
        index list (``nodes``) or a list of external IDs (``grids``)."""
        if key in ONE_NODE:
            return np.array([self.node_of(block[key], label, key)])
        if key == "grids":
            ids = block["grids"]
            if not isinstance(ids, list) or not ids:
                raise ModelError(f"{self.src}: {label}: grids must be a non-empty list of node "
                                 f"IDs, got {ids!r}")
            self.no_repeats(ids, label, "grids")
            return np.unique([self.node_of(v, label, "grid") for v in ids])
        return self.node_set(block[key], label)

    def no_repeats(self, values: list, label, key) -> None:
        """A node listed twice (``nodes = [100, 100, 100]``) is an error: a mass spread over
        them, or a spider to them, would not count it twice, as the list suggests."""
        seen: set = set()
        for v in values:
            if v in seen:
                raise ModelError(f"{self.src}: {label}: {key} lists node {v!r} more than once")
            seen.add(v)

    def node_set(self, name, label) -> np.ndarray:
        """The used nodes of a named node set, or of a list of mesh node indices."""
        if isinstance(name, list) and name and all(
                isinstance(v, int) and not isinstance(v, bool) for v in name):
            self.no_repeats(name, label, "nodes")
            return np.unique([self.node_of(v, label, "nodes") for v in name])
        if isinstance(name, list):  # (an empty list or one of non-integers is no set name)
            raise ModelError(f"{self.src}: {label}: nodes must be the name of a node set or a "
                             f"non-empty list of node numbers (integers), got {name!r}")
        if not isinstance(name, str) or name not in self.nodesets:
            valid = ", ".join(sorted(self.nodesets)) or "none"
            raise ModelError(f"{self.src}: {label}: the mesh has no node set {name!r} "
                             f"(node sets: {valid})")
        nodes = self.nodesets[name]
        nodes = nodes[self.used[nodes]]
        if len(nodes) == 0:
            raise ModelError(f"{self.src}: {label}: no element uses any node of set {name!r}")
        return nodes

    def one_of(self, block, label, keys) -> str:
        given = [k for k in keys if k in block]
        if len(given) != 1:
            raise ModelError(f"{self.src}: {label}: give exactly one of {', '.join(keys)}, "
                             f"got {given or 'none'}")
        return given[0]

    def wrap(self, label, fn, *args, **kw):
        """Call an element function; its ModelError gains the file and the item."""
        try:
            return fn(*args, **kw)
        except ModelError as e:
            if str(e).startswith(self.src):
                raise
            raise ModelError(f"{self.src}: {label}: {e}") from None

    # -- blocks -----------------------------------------------------------------------------
    def mass(self, label, block):
        key = self.one_of(block, label, ONE_NODE + NODE_SETS)
        m = _number(block, "mass", self.src, label, positive=True)
        J6 = _inertia(block, self.src, label)
        if key in NODE_SETS:
            nodes = self.nodes_of(block, label, key)
            c = _vector(block["center"], 3, self.src, label, "center") if "center" in block \
                else self.b.nodes[nodes].mean(axis=0)
            master = int(self.b.add_nodes(c)[0])
            self.spider_to(master, nodes, label)
            self.wrap(label, add_mass, self.b, master, m, J6)
            return
        n = self.node_of(block[key], label, key)
        c = _vector(block["center"], 3, self.src, label, "center") if "center" in block \
            else self.b.nodes[n]
        offset = c - self.b.nodes[n]
        if self.six[n]:
            self.wrap(label, add_mass, self.b, n, m, J6, offset)
        elif np.any(J6 != 0) or np.linalg.norm(offset) > self.tol:
            raise ModelError(f"{self.src}: {label}: {self.b.node_label(n)} has translations "
                             f"only ({_TRANSLATIONS_ONLY}): a mass with inertia or an offset "
                             "centre needs nodes = \"<set>\" to reach it through a spider")
        else:
            slots = self.mass_slots(n, label)
            self.b.add_elements(6 * n + slots, None, (m * np.eye(len(slots)))[None])

    def mass_slots(self, n: int, label) -> np.ndarray:
        """The translations of node ``n`` a point mass goes on: all three, or those a matrix
        component's rows give, with a warning naming the others (a mass on a slot without
        stiffness was a zero-frequency mode of a supported chain; Nastran's AUTOSPC removes
        such DOFs, its mass with them)."""
        have = np.arange(3) if self.slots is None else np.flatnonzero(self.slots[n, :3])
        nid = int(self.b.node_ids[n]) if self.b.node_ids is not None else n
        if len(have) == 0:
            raise ModelError(f"{self.src}: {label}: node {nid}: the matrices give it no "
                             "translation: a point mass has nothing to act on")
        if len(have) < 3:
            gone = [d + 1 for d in range(3) if d not in have]
            self.unit_warnings.append(
                f"{self.src}: {label}: the matrices give node {nid} DOF(s) "
                f"{[int(d) + 1 for d in have]} of the translations only: the mass acts on "
                f"those, not on DOF(s) {gone} (no stiffness there, as Nastran's AUTOSPC)")
        return have

    def spring(self, label, block):
        if "a" not in block or "k" not in block:
            raise ModelError(f"{self.src}: {label}: a spring needs a (node or point) and k")
        k = _vector(block["k"], 6, self.src, label, "k [kx, ky, kz, krx, kry, krz]")
        if np.any(k < 0):
            raise ModelError(f"{self.src}: {label}: k must be >= 0, got {k.tolist()}")
        if np.any(k > 1e150):  # (the component's scale check said so, naming no spring)
            raise ModelError(f"{self.src}: {label}: k = {k.tolist()} is beyond 1e150: no "
                             "consistent units give one (a rigid link: a [[spider]])")
        ends = [self.spring_end(block["a"], label, "a")]
        if "b" in block:
            ends.append(self.spring_end(block["b"], label, "b"))
            if ends[0] == ends[1]:
                raise ModelError(f"{self.src}: {label}: a and b are the same node {ends[0]}")
            gap = float(np.linalg.norm(self.b.nodes[ends[1]] - self.b.nodes[ends[0]]))
            if gap > self.tol:
                # a diagonal spring across a gap resists rigid rotation: not a bushing
                raise ModelError(f"{self.src}: {label}: a (node {ends[0]}) and b (node "
                                 f"{ends[1]}) are {gap:.4g} apart; a spring joins two nodes at "
                                 "one point (across a gap it would resist rigid rotation)")
        if all(self.six[ends]):
            self.wrap(label, add_spring, self.b, ends[0], ends[1] if len(ends) > 1 else None, k)
            return
        if np.any(k[3:] != 0):
            raise ModelError(f"{self.src}: {label}: "
                             f"{', '.join(self.b.node_label(int(e)) for e in ends)} have "
                             f"translations only ({_TRANSLATIONS_ONLY}): rotational stiffness "
                             "needs a spider and a 6-DOF node")
        kt = np.diag(k[:3])
        Ke = kt if len(ends) == 1 else np.block([[kt, -kt], [-kt, kt]])
        dofs = np.concatenate([6 * e + np.arange(3) for e in ends])
        self.b.add_elements(dofs, Ke[None], None)

    def spring_end(self, v, label, key) -> int:
        """A spring end: a node index, a point, or ``{ grid = ID }``."""
        if isinstance(v, dict):
            if set(v) != {"grid"}:
                raise ModelError(f"{self.src}: {label}: {key} as a table must be "
                                 f"{{ grid = ID }}, got {v!r}")
            return self.node_of(v["grid"], label, "grid")
        return self.node_of(v, label, key)

    def spider_to(self, master, nodes, label):
        if np.any(self.tied[nodes]):
            n = int(nodes[self.tied[nodes]][0])
            raise ModelError(f"{self.src}: {label}: node {n} is already tied by another spider "
                             "(a node can follow one spider only)")
        self.wrap(label, self.b.tie, master, nodes, what=label)
        self.tied[nodes[nodes != master]] = True

    def spider(self, label, block):
        key = self.one_of(block, label, ONE_NODE)
        sets = self.one_of(block, label, NODE_SETS)
        nodes = self.nodes_of(block, label, sets)
        if key != "point":
            master = self.node_of(block[key], label, key)
            if np.isin(master, nodes):
                # (Nastran refuses an RBE2 whose GN is among its GMi, Abaqus a coupling whose
                # reference node is in its surface: the node would follow itself)
                raise ModelError(f"{self.src}: {label}: the master node {master} is in its own "
                                 f"tied set {block[sets]!r}: a node cannot follow itself; "
                                 "take it out of the set, or tie the set to a new node at a "
                                 "point = [x, y, z]")
        else:
            master = int(self.b.add_nodes(_vector(block["point"], 3, self.src, label, "point"))[0])
        self.spider_to(master, nodes, label)

    def connection(self, label, block):
        cname = _connection_name(block, self.src, label, self.b.connections)
        if "grid" in block:  # the deck's node itself, at its own position
            if any(k in block for k in NODE_SETS):
                raise ModelError(f"{self.src}: {label}: give grid (a node of the model) or "
                                 "point with nodes/grids (a new node tied to them), not both")
            n = self.node_of(block["grid"], label, "grid")
            if "point" in block:
                p = _vector(block["point"], 3, self.src, label, "point")
                if np.linalg.norm(p - self.b.nodes[n]) > self.tol:
                    raise ModelError(f"{self.src}: {label}: point {p.tolist()} is not at grid "
                                     f"{block['grid']} ({self.b.nodes[n].tolist()})")
            return self.connect_at(cname, n, label)
        p = _vector(block.get("point"), 3, self.src, label, "point")
        sets = [k for k in NODE_SETS if k in block]
        if sets:
            nodes = self.nodes_of(block, label, self.one_of(block, label, NODE_SETS))
            if np.any(self.tied[nodes]):
                n = int(nodes[self.tied[nodes]][0])
                raise ModelError(f"{self.src}: {label}: node {n} is already tied by another "
                                 "spider (a node can follow one spider only)")
            self.wrap(label, self.b.add_connection, cname, p, nodes=nodes)
            self.tied[nodes] = True
            return
        self.connect_at(cname, self.node_of(block["point"], label, "point"), label)

    def connect_at(self, cname, n, label):
        """A connection on node ``n`` itself (a beam or shell node, not a spider slave)."""
        p = self.b.nodes[n]
        if self.tied[n]:
            raise ModelError(f"{self.src}: {label}: the node at {p.tolist()} "
                             f"({self.b.node_label(n)}) is tied by a spider: connect to the "
                             "spider's master instead")
        if not self.six[n]:
            raise ModelError(f"{self.src}: {label}: the node at {p.tolist()} "
                             f"({self.b.node_label(n)}) has translations only "
                             f"({_TRANSLATIONS_ONLY}): give nodes = \"<set>\" to tie the "
                             "connection to it with a spider")
        self.wrap(label, self.b.add_connection, cname, p, tol=self.tol)

    def support(self, label, block):
        key = self.one_of(block, label, ONE_NODE + NODE_SETS)
        nodes = self.nodes_of(block, label, key)
        dofs = block.get("dofs", "123456")
        if isinstance(dofs, int) and not isinstance(dofs, bool):
            dofs = str(dofs)
        if not isinstance(dofs, str) or not dofs.isdigit() or not set(dofs) <= set("123456") \
                or len(set(dofs)) != len(dofs):
            # (each digit once, as Nastran's component fields: "1123" was read as "123")
            raise ModelError(f"{self.src}: {label}: dofs must be Nastran DOF digits such as "
                             f"\"123456\" or \"123\", each once, got {dofs!r}")
        if np.any(self.tied[nodes]):
            n = int(nodes[self.tied[nodes]][0])
            raise ModelError(f"{self.src}: {label}: node {n} is tied by a spider, its DOFs "
                             "follow the spider's master: support the master instead")
        self.b.fix(nodes, dof_digits(dofs))


_TRANSLATIONS_ONLY = "a solid's node, or one only rods or translational springs reach"


def _check_cell_nodes(mesh: meshio.Mesh, n_points: int, source: str) -> None:
    """Every cell names existing mesh nodes (``0 .. n - 1``), and every cell set existing cells:
    a VTK file's cell naming node 7 of 3 was an internal IndexError (fuzz round 16)."""
    file = getattr(mesh, "epa_file", None)
    where = f"{source}: {f'mesh file {file!r}: ' if file else ''}"
    for cb in mesh.cells:
        data = np.asarray(cb.data)
        if not data.size:
            continue
        if not np.issubdtype(data.dtype, np.integer):
            raise ModelError(f"{where}{cb.type} cells: node numbers must be integers, got "
                             f"{data.dtype}")
        data = data.reshape(len(data), -1)
        bad = (data < 0) | (data >= n_points)
        if bad.any():
            cell, k = np.argwhere(bad)[0]
            raise ModelError(f"{where}{cb.type} cell {int(cell)} names node {int(data[cell, k])};"
                             f" the mesh has nodes 0..{n_points - 1} ({int(bad.any(axis=1).sum())}"
                             " such cells)")
    for name, per_block in (mesh.cell_sets or {}).items():
        for cb, idx in zip(mesh.cells, per_block, strict=False):
            idx = np.asarray(idx if idx is not None else [], dtype=np.int64).ravel()
            if idx.size and (idx.min() < 0 or idx.max() >= len(cb.data)):
                raise ModelError(f"{where}cell set {name!r}: names {cb.type} cell "
                                 f"{int(idx.max() if idx.max() >= len(cb.data) else idx.min())}"
                                 f"; the mesh has {cb.type} cells 0..{len(cb.data) - 1}")


class _Build(_Blocks):
    """A mesh-based component: element blocks over the mesh's cell sets, then the node blocks."""

    def __init__(self, spec, mesh, name, source):
        P = mesh_points(mesh, source)
        _check_cell_nodes(mesh, len(P), source)
        cells = cell_sets(mesh)
        super().__init__(spec, ComponentBuilder(name, P, source=source), np.zeros(len(P), bool),
                         np.zeros(len(P), bool), node_sets(mesh, cells), source)
        self.mesh, self.cells = mesh, cells
        # the size the element blocks' sections are checked against: the nodes of the mesh's
        # cells (an unused far node would let a 1000x thickness through)
        on_cells = np.unique(np.concatenate(
            [np.asarray(cb.data, np.int64).ravel() for cb in mesh.cells if cb.type != "vertex"]
            + [np.zeros(0, np.int64)]))
        self.cells_size = model_size(P[on_cells] if len(on_cells) else P)
        self.assigned: dict[str, tuple[np.ndarray, list]] = {}
        self.materials = spec.get("materials", {})
        if not isinstance(self.materials, dict):
            raise ModelError(f"{source}: materials must be tables [materials.NAME]")
        for mname, mat in self.materials.items():  # the unused ones too: a typo is no material
            check_keys(mat, MATERIAL_KEYS, source, f"[materials.{mname}]")

    def run(self) -> Component:
        for kind in ("beam", "shell", "solid"):
            for label, block in self.blocks(kind):
                self.element_block(kind, label, block)
        if self.spec.get("unused_cells", "error") == "error":
            self.check_unused_cells()
        comp = super().run()
        if not (comp.M.nnz and np.abs(comp.M.data).max() > 0):
            # (it ended in the eigensolve's scale check, 'the mass M's largest entry is 0 ...
            # an absurd Young's modulus', where a *DENSITY of 0 or a *BEAM GENERAL SECTION
            # without DENSITY= was the cause: fuzz round 17)
            raise ModelError(f"{self.src}: the model has no mass: no element or [[mass]] gives "
                             "any (every material's density is 0 or missing: rho = 0, an Abaqus "
                             "*DENSITY of 0 or none, a *BEAM GENERAL SECTION without DENSITY=); "
                             "give the materials their density")
        return comp

    def check_unused_cells(self) -> None:
        """Cells (not vertices) that no element block claims and no block names as a node set
        are an error naming their sets, types and counts (``unused_cells = "ignore"`` allows
        them): a cell set given no properties would silently lose its mass and stiffness."""
        node_set_names = {b["nodes"] for kind in _Blocks.KINDS
                          for _, b in self.blocks(kind)
                          if isinstance(b.get("nodes"), str)}
        lost = []  # (set or None, cell type, count)
        total = 0  # (a cell in two sets is listed under both, counted once)
        for cb in self.mesh.cells:
            if cb.type == "vertex" or not len(cb.data):
                continue
            rows = np.sort(np.asarray(cb.data, np.int64), axis=1)
            free = ~_rows_in(rows, self.assigned.get(cb.type, (rows[:0], []))[0])
            for name, pieces in self.cells.items():
                if name in node_set_names:
                    for t, conn in pieces:
                        if t == cb.type:
                            free &= ~_rows_in(rows, np.sort(conn, axis=1))
            if not free.any():
                continue
            total += int(free.sum())
            named = np.zeros(len(rows), bool)
            for name, pieces in sorted(self.cells.items()):
                hit = np.zeros(len(rows), bool)
                for t, conn in pieces:
                    if t == cb.type:
                        hit |= _rows_in(rows, np.sort(conn, axis=1))
                if (hit & free).any():
                    lost.append((name, cb.type, int((hit & free).sum())))
                named |= hit
            if (free & ~named).any():
                lost.append((None, cb.type, int((free & ~named).sum())))
        if lost:
            parts = ", ".join(f"{n} {t} cells in set {name!r}" if name else
                              f"{n} {t} cells in no named set" for name, t, n in lost[:8])
            raise ModelError(f"{self.src}: {total} mesh cells have no element block: {parts}"
                             f"{' ...' if len(lost) > 8 else ''}; give them a [[beam]], [[shell]] "
                             "or [[solid]] block, or write unused_cells = \"ignore\" at the top "
                             "level if they are meant to be left out")

    # -- elements ---------------------------------------------------------------------------
    def element_block(self, kind, label, block):
        pieces = self.cell_set(block, label)
        if kind == "shell" and ("layup" in block or self.is_lamina(block.get("material"))):
            mat = self.layup(block, label)
        else:
            mat = self.material(block, label, kind)
        for cell_type in dict.fromkeys(t for t, _ in pieces):
            if cell_type not in CELL_TYPES[kind]:
                n = sum(len(c) for t, c in pieces if t == cell_type)
                raise ModelError(f"{self.src}: {label}: {n} {cell_type!r} cells in the set; "
                                 f"[[{kind}]] takes {', '.join(CELL_TYPES[kind])} cells")
            conn = np.vstack([c for t, c in pieces if t == cell_type]).astype(np.int64)
            self.claim(label, cell_type, conn)
            self.b.cells.append((cell_type, conn))
            try:
                self.add_cells(kind, label, block, mat, cell_type, conn)
            except ModelError as e:
                raise ModelError(self._name_cells(str(e), cell_type, conn)) from None
            self.used[conn.ravel()] = True
            if kind != "solid":
                self.six[conn.ravel()] = True

    def _node_names(self, nodes) -> list[int]:
        """The mesh's own labels of ``nodes`` (an Abaqus input's), else their indices."""
        ids = self.b.node_ids
        return [int(v) for v in (nodes if ids is None else np.asarray(ids)[nodes])]

    def _name_cells(self, msg: str, cell_type: str, conn) -> str:
        """``msg`` with the element routines' "element 3" (0-based within the block's cells,
        a number the user never wrote) as "the line cell of nodes [12, 13]" (the mesh's node
        labels where it has them: an Abaqus input's)."""
        ids = self.b.node_ids

        def cell(m):
            i = int(m.group(1))
            if not 0 <= i < len(conn):
                return m.group(0)
            nodes = conn[i] if ids is None else ids[conn[i]]
            return f"the {cell_type} cell of nodes {[int(v) for v in nodes]}"

        return re.sub(r"\belement (\d+)\b", cell, msg)

    def add_cells(self, kind, label, block, mat, cell_type, conn):
        from .checks import units_fault

        src, b = self.src, self.b
        size = float(np.ptp(b.nodes[np.unique(conn)], axis=0).max()) if conn.size else 0.0
        fault = units_fault(mat["E"], mat["rho"], size)
        if fault:
            msg = (f"{src}: {label}: {fault}: are E, rho and the mesh in one consistent set of "
                   "units?")
            if msg not in self.unit_warnings:
                self.unit_warnings.append(msg)
        if kind == "solid":
            brick = block.get("hexahedron", "trilinear")
            if brick not in ("trilinear", "incompatible"):
                raise ModelError(f"{src}: {label}: hexahedron must be \"trilinear\" or "
                                 f"\"incompatible\", got {brick!r}")
            if "hexahedron" in block and not any(t == "hexahedron" for t, _ in
                                                 self.cell_set(block, label)):
                msg = (f"{src}: {label}: hexahedron = {brick!r} has no effect: the block holds "
                       "no 8-node hexahedra")
                if msg not in self.unit_warnings:
                    self.unit_warnings.append(msg)
            add_solids(b, None, conn, cell_type, E=mat["E"], nu=mat["nu"], rho=mat["rho"],
                       what=label, C=mat.get("C"),
                       incompatible=brick == "incompatible" and cell_type == "hexahedron")
        elif kind == "shell":
            from .elements.shell import add_laminate_shells, add_shells

            drilling = _number(block, "drilling", src, label, positive=True) \
                if "drilling" in block else None
            if drilling is not None and drilling > DRILLING_MAX:
                # (a deck's K6ROT above 1e8, the same penalty: 1e30 gave four 0 Hz modes)
                raise ModelError(f"{src}: {label}: drilling = {drilling:g} is above "
                                 f"{DRILLING_MAX:g} (the default 1e-4 is Nastran's K6ROT = 100)")
            offset = _number(block, "offset", src, label) if "offset" in block else None
            total = block.get("thickness", 0.0) if "plies" not in mat else sum(
                p["t"] for p in mat["plies"])
            self.check_lengths(label, {"offset": offset or 0.0, "thickness": total})
            size = self.cells_size
            if offset is not None and size > 0 and abs(offset) > size:
                # (1e3 on a 0.8 m dish passed the 1000x check, and the modes' rigid/flexible
                # split then changed with --count, fuzz round 14)
                raise ModelError(f"{src}: {label}: offset {offset:g} is {abs(offset) / size:.3g} "
                                 f"times the component's size {size:.6g}: a shell's reference "
                                 "plane lies within its structure (an offset of a few "
                                 "thicknesses; check the units)")
            self.check_thin_for_mesh(label, total, b.nodes[conn])
            self.check_thick(label, total, conn.shape[1] == 3, drilling)
            if "plies" in mat:
                axis = _vector(block["axis"], 3, src, label, "axis") if "axis" in block \
                    else None
                if axis is not None and not np.linalg.norm(axis) > 0:
                    raise ModelError(f"{src}: {label}: axis must not be zero")
                add_laminate_shells(b, conn, plies=mat["plies"], axis=axis, offset=offset,
                                    drilling=drilling, what=label)
                return
            if "axis" in block:
                raise ModelError(f"{src}: {label}: axis orients a layup or a lamina; an "
                                 "isotropic shell has none")
            t = _number(block, "thickness", src, label, positive=True)
            add_shells(b, conn, E=mat["E"], nu=mat["nu"], rho=mat["rho"], thickness=t,
                       drilling=drilling, what=label, offset=offset)
        else:
            from .elements.frame import add_beams

            props = {k: _number(block, k, src, label, positive=True) for k in ("A", "Iy", "Iz", "J")}
            for k in ("Ay", "Az"):
                if k in block:
                    props[k] = _number(block, k, src, label, positive=True)
            if "orientation" in block:
                props["orientation"] = _vector(block["orientation"], 3, src, label, "orientation")
            for k in ("theory", "mass"):
                if k in block:
                    props[k] = str(block[k])
            if props.get("theory") == "euler-bernoulli" and ("Ay" in props or "Az" in props):
                # (accepted and without effect: a Timoshenko beam was perhaps meant)
                msg = (f"{src}: {label}: Ay and Az (shear areas) have no effect with theory = "
                       "\"euler-bernoulli\" (no shear flexibility): leave them out, or use "
                       "\"timoshenko\"")
                if msg not in self.unit_warnings:
                    self.unit_warnings.append(msg)
            self.check_section(label, props)
            if "orientation" not in props:
                self.default_orientation_mix(b, conn, label, props)
            try:
                add_beams(b, conn, E=mat["E"], rho=mat["rho"], nu=mat.get("nu"), G=mat.get("G"),
                          what=label, **props)
            except ModelError as e:  # the element routines' own checks name no file
                if str(e).startswith(src):
                    raise
                raise ModelError(f"{src}: {label}: {e}") from None

    def default_orientation_mix(self, b, conn, label, props) -> None:
        """A warning where a block's default orientation differs between its elements: ``v`` =
        global z, but global y within 2.6 deg of z, so a curved member that passes the
        vertical turns its section by 90 deg there (a ring in the x-z plane: two elements
        turned, its mode pairs split, a frequency 8.9% off, without a word: fuzz round 9).
        Only where the section is not the same both ways (Iy != Iz, or Ay != Az)."""
        conn = np.asarray(conn)
        if conn.ndim != 2 or conn.shape[1] != 2 or not len(conn) or \
                not np.all((conn >= 0) & (conn < len(b.nodes))):
            return  # (add_beams names the fault)
        if props["Iy"] == props["Iz"] and props.get("Ay") == props.get("Az"):
            return
        from .elements.frame import near_vertical

        vertical = near_vertical(b.nodes[conn[:, 1]] - b.nodes[conn[:, 0]])
        if vertical.any() and not vertical.all():
            self.unit_warnings.append(
                f"{self.src}: {label}: without orientation, {int(vertical.sum())} of its "
                f"{len(conn)} elements lie within 2.6 deg of global z and take v = global y, "
                "the others v = global z: a member that turns through the vertical has its "
                "section (Iy != Iz) turned by 90 deg there; give orientation (one vector, or "
                "one per element)")

    def check_lengths(self, label, lengths: dict) -> None:
        """A shell's thickness (a layup's total) or offset more than
        :data:`fe.checks.SIZE_LIMIT` times the component is an error (a thickness of 1e4 on a
        2 m plate gave 0 Hz modes of a supported plate, exit 0), as in a deck; so is a
        thickness below :data:`fe.checks.THIN_LIMIT` times it."""
        from .checks import oversize, undersize

        size = self.cells_size
        for name, v in lengths.items():
            msg = (oversize(name, v, size) or (undersize(name, v, size) if name == "thickness"
                                               else None)) if finite_number(v) else None
            if msg:
                raise ModelError(f"{self.src}: {label}: {msg}")

    def check_thin_for_mesh(self, label, t, X) -> None:
        """A warning where a shell block's thickness is below :data:`fe.checks.THIN_MESH`
        times its largest element's size ``h`` (the square root of its area): its bending
        stiffness is ``(t/h)^2`` of its shear and membrane stiffness, its bending modes' energy
        ratios a few hundredths of that, their frequencies good to about ``eps`` over the ratio,
        and where the ratios reach round-off the lowest of them pass for rigid-body motions (a
        clamped plate at t = 1e-6 m on 1/8 m quads: five of its first six modes 0 Hz, fuzz round
        10; a cantilever plate at t/h = 1.6e-5, two, round 11). A finer mesh raises ``t/h``."""
        from .checks import THIN_MESH, THIN_MESH_ERROR
        from .elements.shell import facet_sizes

        if not (finite_number(t) and t > 0) or len(X) == 0:
            return
        h = float(facet_sizes(X).max())
        if h > 0 and t < THIN_MESH_ERROR * h:
            raise ModelError(
                f"{self.src}: {label}: thickness {t:g} is {t / h:.2g} of its largest element's "
                f"size {h:.3g}, below {THIN_MESH_ERROR:g}: the bending stiffness, (t/h)^2 of "
                "the membrane's, leaves the bending modes' strain-energy ratios at round-off, so "
                "their frequencies cannot be computed and they pass for rigid-body modes; "
                "refine the mesh (or check the thickness's units)")
        if h > 0 and t < THIN_MESH * h:
            r = t / h
            self.unit_warnings.append(
                f"{self.src}: {label}: thickness {t:g} is {r:.2g} of its largest element's size "
                f"{h:.3g}: the bending stiffness is (t/h)^2 = {r * r:.1g} of the shear and "
                "membrane stiffness, so the bending modes' strain-energy ratios are near "
                "round-off: their frequencies lose accuracy, and the lowest can pass for "
                "rigid-body modes; refine the mesh")

    def check_thick(self, label, t, triangles: bool, drilling) -> None:
        """Warnings where a shell block is outside what its elements model well: a thickness
        above :data:`fe.checks.THICK_SHELL` of the component's size (shell theory assumes it
        small; the drilling penalty's modes, at the thickness-shear frequencies ``12 G /
        (rho t^2)``, then come among the bending ones: 225 near-identical modes of a clamped
        plate at t/L = 0.5 and 1 stopped the eigensolver, fuzz round 11); triangles (DKT, no
        transverse shear) thicker than a tenth of that (a Kirchhoff plate: +31% at t/L = 0.2
        against the quads' Mindlin plate); triangles with a drilling penalty above 0.1 (Allman's
        rotations tied to the mean rotation: a cylinder's f1 +12% at 1, +50% at 100)."""
        from .checks import THICK_SHELL, THICK_TRIANGLE

        size = self.cells_size
        if finite_number(t) and size > 0 and t > THICK_SHELL * size:
            self.unit_warnings.append(
                f"{self.src}: {label}: thickness {t:g} is {t / size:.2g} of the component's "
                f"size {size:.6g}: a shell assumes a thickness much smaller than its spans (the "
                "drilling penalty's modes, at the thickness-shear frequencies 12 G / (rho t^2), "
                "come among its bending modes here): model it with solids")
        elif triangles and finite_number(t) and size > 0 and t > THICK_TRIANGLE * size:
            self.unit_warnings.append(
                f"{self.src}: {label}: triangles {t / size:.2g} of the component's size thick: "
                "they are Kirchhoff plates (DKT, no transverse shear), stiffer in bending than "
                "a thick plate is (+31% at t/L = 0.2); use quads (MITC4) for thick shells")
        if triangles and drilling is not None and drilling > 0.1:
            self.unit_warnings.append(
                f"{self.src}: {label}: drilling = {drilling:g} on triangles: a penalty above "
                "0.1 ties Allman's rotations to the mean rotation and stiffens the membrane (a "
                "cylinder's first mode +12% at 1, +50% at 100); the default is 1e-4")

    def check_section(self, label, props) -> None:
        """A beam section wider than :data:`fe.checks.SIZE_LIMIT` times the component
        (``sqrt(A)``, ``I^(1/4)``) is an error."""
        from .checks import section_oversize

        pick = lambda keys: {k: props[k] for k in keys if k in props}  # noqa: E731
        msg = section_oversize(pick(("A", "Ay", "Az")), pick(("Iy", "Iz", "J")),
                               self.cells_size)
        if msg:
            raise ModelError(f"{self.src}: {label}: {msg}")

    def claim(self, label, cell_type, conn):
        """A cell given properties by two blocks, or listed twice in one block's cells, would
        count twice (a mesh whose cell was written twice: its mass 5.4 read as 6.075): an
        error."""
        rows = np.sort(conn, axis=1)
        _, first, counts = np.unique(rows, axis=0, return_index=True, return_counts=True)
        if np.any(counts > 1):
            i = int(first[np.flatnonzero(counts > 1)[0]])
            raise ModelError(f"{self.src}: {label}: {int(np.sum(counts - 1))} {cell_type} "
                             f"cell(s) are listed twice in the mesh (first: nodes "
                             f"{self._node_names(conn[i])}): each cell counts once")
        prev_rows, prev_labels = self.assigned.get(cell_type, (rows[:0], []))
        if len(prev_rows):
            _, inv = np.unique(np.vstack([prev_rows, rows]), axis=0, return_inverse=True)
            inv = inv.ravel()
            hit = np.isin(inv[len(prev_rows):], inv[: len(prev_rows)])
            if hit.any():
                i = int(np.flatnonzero(hit)[0])
                j = int(np.flatnonzero(inv[: len(prev_rows)] == inv[len(prev_rows) + i])[0])
                raise ModelError(f"{self.src}: {label}: {int(hit.sum())} {cell_type} cell(s) "
                                 f"already have properties from {prev_labels[j]} (first: nodes "
                                 f"{self._node_names(conn[i])})")
        self.assigned[cell_type] = (np.vstack([prev_rows, rows]),
                                    prev_labels + [label] * len(rows))

    def cell_set(self, block, label):
        name = block.get("cells")
        if not isinstance(name, str):
            raise ModelError(f"{self.src}: {label}: cells must name a cell set of the mesh, "
                             f"got {name!r}")
        if name not in self.cells:
            valid = ", ".join(sorted(self.cells)) or "none (the mesh has no cell sets)"
            # (the mesh file named: a truncated .inp had been reported as the TOML's fault)
            mesh = self.spec.get("mesh")
            mesh = f"the mesh {mesh}" if isinstance(mesh, str) else "the mesh"
            raise ModelError(f"{self.src}: {label}: {mesh} has no cell set {name!r} "
                             f"(cell sets: {valid})")
        return self.cells[name]

    def is_lamina(self, name) -> bool:
        mat = self.materials.get(name) if isinstance(name, str) else None
        return isinstance(mat, dict) and any(k in mat for k in LAMINA_KEYS)

    def anisotropic(self, block, label, name) -> dict:
        """A [[solid]]'s orthotropic (``E1, E2, E3, nu12, nu13, nu23, G12, G13, G23``) or
        anisotropic (``C``, 6 x 6 on engineering strains ``(11, 22, 33, 12, 23, 13)``) material
        in the block's ``axes`` (rows: the 1-axis, a vector in the 1-2 plane; default the basic
        axes), as the elasticity ``C`` in basic: ``T^T C_m T``, ``T`` the strains' rotation
        into the material axes."""
        from .elements.solid import _voigt_transforms

        mat, item = self.materials[name], f"[materials.{name}]"
        check_keys(mat, MATERIAL_KEYS, self.src, item)
        rho = _number(mat, "rho", self.src, item, nonneg=True) if "rho" in mat else None
        if rho is None:
            raise ModelError(f"{self.src}: {item}: missing 'rho', which {label} needs")
        if "C" in mat:
            extra = [k for k in mat if k not in ("C", "rho")]
            C = np.array(mat["C"], dtype=float) if _is_matrix(mat["C"], 6) else None
            if C is None:
                raise ModelError(f"{self.src}: {item}: C must be a 6 x 6 array of numbers "
                                 f"(rows of the elasticity on engineering strains 11, 22, 33, "
                                 "12, 23, 13)")
        else:
            extra = [k for k in mat if k not in ORTHOTROPIC_KEYS + ("rho",)]
            missing = [k for k in ORTHOTROPIC_KEYS if k not in mat]
            if missing:
                raise ModelError(f"{self.src}: {item}: an orthotropic solid material (E3 given) "
                                 f"needs {', '.join(ORTHOTROPIC_KEYS)}: missing "
                                 f"{', '.join(missing)}")
            v = {k: _number(mat, k, self.src, item, positive=k[0] in "EG")
                 for k in ORTHOTROPIC_KEYS}
            S = np.zeros((6, 6))
            E = [v["E1"], v["E2"], v["E3"]]
            nus = {(0, 1): v["nu12"], (0, 2): v["nu13"], (1, 2): v["nu23"]}
            for i in range(3):
                S[i, i] = 1.0 / E[i]
            for (i, j), n in nus.items():  # nu_ij / E_i = nu_ji / E_j
                S[i, j] = S[j, i] = -n / E[i]
            S[3, 3], S[4, 4], S[5, 5] = 1 / v["G12"], 1 / v["G23"], 1 / v["G13"]
            lam = np.linalg.eigvalsh(S)
            if not lam[0] > 1e-12 * lam[-1]:
                raise ModelError(f"{self.src}: {item}: E1, E2, E3, nu12, nu13, nu23 give no "
                                 "positive definite elasticity (the Poisson's ratios are too "
                                 "large for the moduli: 1 - nu12 nu21 - ... must be > 0)")
            C = np.linalg.inv(S)
            C = 0.5 * (C + C.T)
        if extra:
            raise ModelError(f"{self.src}: {item}: {', '.join(extra)} cannot be given with "
                             f"{'C' if 'C' in mat else 'E3'}: give one description")
        A = self.material_axes(block, label)
        if A is not None:
            T = _voigt_transforms(A[None])[0]
            C = T.T @ C @ T
        return {"C": C, "rho": rho, "E": float(np.max(np.diag(C)[:3])), "nu": 0.0}

    def material_axes(self, block, label):
        """A [[solid]]'s ``axes = [[a1, a2, a3], [b1, b2, b3]]``: rows of the material axes in
        basic (``e1`` along a, ``e2`` in the plane of a and b), or None."""
        if "axes" not in block:
            return None
        a = block["axes"]
        if not (isinstance(a, list) and len(a) == 2 and all(_is_vector(r, 3) for r in a)):
            raise ModelError(f"{self.src}: {label}: axes must be [[a1, a2, a3], [b1, b2, b3]] "
                             f"(the material 1-axis, a vector in the 1-2 plane), got {a!r}")
        a, b = (np.array(r, float) for r in a)
        if not np.linalg.norm(a) > 0:
            raise ModelError(f"{self.src}: {label}: axes: the 1-axis is zero")
        e1 = a / np.linalg.norm(a)
        e2 = b - (b @ e1) * e1
        if not np.linalg.norm(e2) > 1e-9 * np.linalg.norm(b):
            raise ModelError(f"{self.src}: {label}: axes: the second vector lies along the "
                             "1-axis: no 1-2 plane")
        e2 /= np.linalg.norm(e2)
        return np.array([e1, e2, np.cross(e1, e2)])

    def layup(self, block, label) -> dict:
        """A [[shell]]'s plies (``layup = [{ material, thickness, angle }, ...]`` bottom to top,
        or one lamina ``material`` of ``thickness``): ``Q``, ``Gz``, ``rho``, ``t``, ``angle``
        each, and the stiffest modulus and mean density for the units check."""
        if "layup" in block:
            for k in ("material", "thickness"):
                if k in block:
                    raise ModelError(f"{self.src}: {label}: give a layup or a material and a "
                                     f"thickness, not both ({k!r} beside 'layup')")
            layers = block["layup"]
            if not isinstance(layers, list) or not layers:
                raise ModelError(f"{self.src}: {label}: layup must be a non-empty list of "
                                 "tables { material = \"name\", thickness = t, angle = deg }, "
                                 f"got {layers!r}")
        else:
            layers = [{"material": block["material"],
                       "thickness": _number(block, "thickness", self.src, label, positive=True)}]
        plies = []
        for i, ply in enumerate(layers, start=1):
            where = f"{label} layup[{i}]" if "layup" in block else label
            check_keys(ply, PLY_KEYS, self.src, where)
            p = self.ply(ply, where)
            p["t"] = _number(ply, "thickness", self.src, where, positive=True)
            p["angle"] = _number(ply, "angle", self.src, where, default=0.0)
            plies.append(p)
        t = np.array([p["t"] for p in plies])
        return {"plies": plies, "E": max(p["E"] for p in plies),
                "rho": float(np.array([p["rho"] for p in plies]) @ t / t.sum())}

    def ply(self, ply, where) -> dict:
        """A ply's material: isotropic (E, nu) or a lamina (E1, E2, nu12, G12; G13, G23 blank:
        G12, with a warning)."""
        from .elements.laminate import ply_stiffness
        from .elements.shell import plane_stress

        name = ply.get("material")
        if not self.is_lamina(name):
            m = self.material(ply, where, "shell")
            G = m["E"] / (2 * (1 + m["nu"]))
            return {"Q": plane_stress(m["E"], m["nu"]), "Gz": [G, G], "rho": m["rho"],
                    "E": m["E"]}
        mat, item = self.materials[name], f"[materials.{name}]"
        check_keys(mat, MATERIAL_KEYS, self.src, item)
        if any(k in mat for k in ("E", "nu", "G")):
            raise ModelError(f"{self.src}: {item}: give E and nu (isotropic) or E1, E2, nu12, "
                             "G12, G13, G23 (a lamina), not both")
        E1, E2, G12 = (_number(mat, k, self.src, item, positive=True) for k in ("E1", "E2", "G12"))
        nu12 = _number(mat, "nu12", self.src, item)
        rho = _number(mat, "rho", self.src, item, nonneg=True)
        if not 1 - nu12 * nu12 * E2 / E1 > 0:
            raise ModelError(f"{self.src}: {item}: nu12 = {nu12}: 1 - nu12^2 E2 / E1 must be > 0")
        gz = []
        for k in ("G13", "G23"):
            gz.append(_number(mat, k, self.src, item, positive=True) if k in mat else G12)
        missing = [k for k in ("G13", "G23") if k not in mat]
        msg = (f"{self.src}: {item}: {' and '.join(missing)} not given: the transverse shear "
               "takes G12")
        if missing and msg not in self.unit_warnings:
            self.unit_warnings.append(msg)
        return {"Q": ply_stiffness(E1, E2, nu12, G12), "Gz": gz, "rho": rho, "E": E1}

    def material(self, block, label, kind) -> dict:
        name = block.get("material")
        mat = self.materials.get(name) if isinstance(name, str) else None
        if kind == "solid" and isinstance(mat, dict) and ("E3" in mat or "C" in mat):
            return self.anisotropic(block, label, name)
        if isinstance(mat, dict) and "C" in mat:
            raise ModelError(f"{self.src}: {label}: material {name!r} is given by its "
                             "elasticity C: only a [[solid]] takes it")
        if self.is_lamina(name):
            raise ModelError(f"{self.src}: {label}: material {name!r} is a lamina (E1, E2, "
                             "nu12, G12): only a [[shell]] takes it")
        if not isinstance(name, str) or name not in self.materials:
            valid = ", ".join(sorted(self.materials)) or "none defined"
            raise ModelError(f"{self.src}: {label}: unknown material {name!r} "
                             f"(materials: {valid})")
        mat = self.materials[name]
        item = f"[materials.{name}]"
        check_keys(mat, MATERIAL_KEYS, self.src, item)
        need = ("E", "rho") + (("nu",) if kind != "beam" or "G" not in mat else ())
        out = {}
        for k in need:
            if k not in mat:
                raise ModelError(f"{self.src}: {item}: missing {k!r}, which {label} needs")
        out["E"] = _number(mat, "E", self.src, item, positive=True)
        out["rho"] = _number(mat, "rho", self.src, item, nonneg=True)
        if "nu" in mat:
            out["nu"] = _number(mat, "nu", self.src, item)
            if not -1.0 < out["nu"] < 0.5:
                raise ModelError(f"{self.src}: {item}: nu must lie in (-1, 0.5), got "
                                 f"{out['nu']!r} (0.5 makes the material incompressible and "
                                 "its stiffness singular)")
        if out["rho"] > 0 and not 1e-6 <= out["E"] / out["rho"] <= 1e20:
            raise ModelError(f"{self.src}: {item}: E / rho = {out['E'] / out['rho']:.3g} (the "
                             "square of a wave speed) is outside 1e-6..1e20, where every real "
                             "material lies in any consistent units (aluminium: 2.6e7 m^2/s^2): "
                             f"E = {out['E']:.6g} and rho = {out['rho']:.6g} cannot both be "
                             "right")
        if "G" in mat:
            out["G"] = _number(mat, "G", self.src, item, positive=True)
        return out
