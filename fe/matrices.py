"""Components from stiffness and mass matrices exported by any FE code, and writers back.

A ``[matrices]`` table in a component file replaces the mesh and the element blocks::

    name = "panel"
    [matrices]
    stiffness = "panel_K.mtx"    # files relative to the component file
    mass = "panel_M.mtx"
    format = "matrix-market"     # optional: "matrix-market", "abaqus", "op4" or "dmig";
                                 # default from the suffix (see below)
    nodes = "nodes.csv"          # the node table: id, x, y, z per line
    dofs = "dofs.csv"            # node, dof (1..6) per matrix row, for formats without labels
    stiffness_name = "KAAX"      # op4 / dmig: the matrix's name in the file
    mass_name = "MAAX"
    check = "full"               # "full" (default) or "basic": see Checks
    supported = false            # true: exported with supports applied (Nastran's KAA after
                                 # SPCs, held DOFs left out): no rigid-body modes to expect
    [[connection]]               # the node-based blocks of any component, by node ID
    name = "root"
    grid = 11

Formats
-------
``"matrix-market"`` (``.mtx`` starting ``%%MatrixMarket``, ``.mm``)
    ``coordinate`` or ``array``, ``general`` or ``symmetric`` storage (``skew-symmetric`` is
    refused: no stiffness or mass is one),
    read by ``scipy.io.mmread`` once its text is checked (``_read_matrix_market``). Rows
    follow the ``dofs`` table.
``"abaqus"`` (any other ``.mtx``)
    The text written by ``*MATRIX GENERATE, STIFFNESS, MASS`` with ``*MATRIX OUTPUT, STIFFNESS,
    MASS, FORMAT=MATRIX INPUT`` (the default; ``job_STIF2.mtx`` and ``job_MASS2.mtx``): one
    entry a line, ``row node, row dof, column node, column dof, value``, so the file labels its
    own rows and ``dofs`` is not used. With ``FORMAT=COORDINATE`` a line is ``row column value``
    (1-based equation numbers) and ``dofs`` gives the (node, dof) of each equation. Abaqus writes
    one triangle of a symmetric matrix: a file whose off-diagonal entries all lie in one triangle
    is mirrored; one with both triangles must be symmetric. A DOF whose stiffness diagonal is at
    least ``1e30`` (Abaqus puts ``1e36`` on a DOF held by ``*BOUNDARY``) is fixed, as a
    ``[[support]]`` would fix it. Negative node labels (Abaqus's internal nodes: Lagrange
    multipliers, generated reference nodes) are an error.
``"op4"`` (``.op4``)
    Nastran OP4 through ``pyNastran.op4`` (ASCII or binary, dense or sparse); ``stiffness`` and
    ``mass`` may name the same file, with ``stiffness_name`` / ``mass_name`` (default: the file's
    only matrix, else its only one whose name starts with K, resp. M). Rows follow ``dofs``.
``"dmig"`` (``.pch``, ``.bdf``, ``.dat``, ``.nas``, ``.blk``, ``.dmig``)
    ``DMIG`` cards read by ``pyNastran.bdf`` (a punch file or a whole deck); each entry names
    its (grid, component), so ``dofs`` is not used; ``IFO = 6`` (symmetric) gives one triangle.
    ``GRID`` cards in the same file (in the basic frame, or ``CP`` systems the file defines)
    give the node table when ``nodes`` is left out.

The node table (``nodes``): a ``.csv``/``.txt`` file of ``id, x, y, z`` lines (commas or
blanks; a header line and ``#`` comments are skipped), a Nastran deck (its ``GRID`` cards) or an
Abaqus ``.inp`` (its ``*NODE`` lines). The DOF table (``dofs``): ``node, dof`` lines in matrix
row order, ``dof`` 1..6 (ux, uy, uz, rx, ry, rz; names are accepted too). A node has the DOFs the
rows list; its other slots are inactive. A ``[[connection]]`` on a node (``grid = ID``) needs all
six of its DOFs; a node with fewer joins through a spider (``point`` with ``grids = [...]``).

Checks
------
Every matrix must be square, finite and symmetric: ``|A_ij - A_ji| <= 1e-8 sqrt(d_i d_j)``,
``d`` the diagonal magnitudes (the entry's scale). ``K_ii >= 0`` and ``M_ii > 0`` on every DOF
(the eigensolver needs ``M`` positive definite). With ``check = "full"`` (the default) the pencil
is then certified by one sparse symmetric LDL^T (SuperLU, symmetric ordering, no pivoting:
Sylvester's law of inertia counts negative pivots as negative eigenvalues):

    M  positive definite,     K + s M  positive definite,   s = 2e-9 max_i K_ii / M_ii

that is, no eigenvalue of ``(K, M)`` below ``-s`` (the eigensolver's own shift: round-off in
the rigid-body modes stays far above it, a negative stiffness does not). ``check = "basic"``
skips the factorisations (the first eigensolve then meets an indefinite ``K`` instead; below
600 DOFs, on its dense path, an indefinite ``M`` too). Their
cost, measured on the Galileo rotor: 0.2 s at 7,230 DOFs, 10 s at 72,114 (SuperLU); give
``"basic"`` for models of several 1e5 DOFs.

A free component's stiffness given to fewer digits than a double has its rigid-body null
space restored where the rounding alone breaks it (:mod:`fe.rounding`, with a warning).

Writers
-------
:func:`write_matrices` writes a :class:`fe.Component` (its ``K``, ``M`` over the independent
DOFs, its node table and a component file with its connections) or plain ``(K, M)`` in any of
the formats; :func:`write_op4`, :func:`write_dmig`, :func:`write_abaqus_matrix` and
:func:`write_matrix_market` take plain arrays, names and DOF labels (``(id, component)``;
component 0 is a Nastran scalar point, as for a reduced model's generalised coordinates).
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .component import (
    COORDINATE_LIMIT,
    DOF_NAMES,
    Component,
    ComponentBuilder,
    ModelError,
    is_file,
)

FORMATS = ("matrix-market", "abaqus", "op4", "dmig")
MATRICES_KEYS = ("stiffness", "mass", "format", "nodes", "dofs", "stiffness_name", "mass_name",
                 "check", "supported")
SUFFIXES = {".mm": "matrix-market", ".op4": "op4", ".pch": "dmig", ".bdf": "dmig",
            ".dat": "dmig", ".nas": "dmig", ".blk": "dmig", ".dmig": "dmig"}
SYM_RTOL = 1e-8
"""Largest accepted ``|A_ij - A_ji| / sqrt(|A_ii A_jj|)``: text exports carry 10-17 digits."""
PSD_SHIFT = 2e-9
"""``s = PSD_SHIFT max K_ii / M_ii``: the eigensolver's default shift (``reduction.eigen``)."""
RESTORED = "<restored>"  # (a marker among a MatrixData's notes: the null space restored)
ABAQUS_HELD = 1e30
"""A stiffness diagonal at least this large marks a held DOF, in every format: Abaqus puts 1e36
on a DOF held by ``*BOUNDARY``, other exports such a penalty (a warning names them)."""


# -- the component --------------------------------------------------------------------------------
def matrix_component(spec: dict, base_dir, source: str = "<code>") -> Component:
    """Build the :class:`fe.Component` of a spec with a ``[matrices]`` table (module text).

    One :meth:`ComponentBuilder.add_matrix` over the raw DOFs ``6 node + (dof - 1)`` of the
    rows, then the spec's node-based blocks (:func:`fe.io.finish_component`).
    """
    from .io import check_keys, finish_component

    table = spec.get("matrices")
    check_keys(table, MATRICES_KEYS, source, "[matrices]")
    for kind in ("mesh", "beam", "shell", "solid", "rigid", "abaqus", "nastran"):
        if kind in spec:
            raise ModelError(f"{source}: a [matrices] component takes no {kind!r}: its "
                             "stiffness and mass come from the matrix files")
    name = str(spec.get("name", Path(source).stem if source != "<code>" else "component"))
    data = read_matrices(table, base_dir, source)
    b = ComponentBuilder(name, data.xyz, source=source, node_ids=data.ids)
    node = data.node_index
    b.add_matrix(6 * node + data.labels[:, 1] - 1, data.K, data.M)
    if getattr(data, "held_mass", None) is not None:  # (on the fixed slots: mass properties)
        every, Mh = data.held_mass
        b.add_matrix(6 * _index_of(data.ids, every[:, 0]) + every[:, 1] - 1, None, Mh)
    if len(data.held):
        hn = _index_of(data.ids, data.held[:, 0])
        for slot in range(6):
            sel = data.held[:, 1] - 1 == slot
            if sel.any():
                b.fix(hn[sel], [slot])
    _turned_supports(b, data, source)
    count = np.bincount(node, minlength=len(data.ids))
    held = np.bincount(_index_of(data.ids, data.held[:, 0]), minlength=len(data.ids)) \
        if len(data.held) else np.zeros(len(data.ids), np.int64)
    used, six = count > 0, count + held == 6
    _check_connections(spec, data, six, source)
    supported = table.get("supported", False)
    if not isinstance(supported, bool):
        raise ModelError(f"{source}: [matrices]: supported must be true or false, got "
                         f"{supported!r}")
    slots = np.zeros((len(data.ids), 6), bool)
    slots[node, data.labels[:, 1] - 1] = True
    if len(data.held):
        slots[_index_of(data.ids, data.held[:, 0]), data.held[:, 1] - 1] = True
    comp = finish_component(spec, b, used | (held > 0), six, {}, source, slots=slots)
    comp.supported = comp.supported or supported
    if RESTORED in data.notes:  # (the ground check's rows: the restoration's round-off)
        data.notes.remove(RESTORED)
        comp.notes["null_space_restored"] = True
    if data.notes:
        comp.notes.setdefault("warnings", []).extend(data.notes)
    return comp


def _turned_supports(b, data, source) -> None:
    """The penalties on turned CD components (:func:`_turned_penalties`) as supports along
    their axes: per node and triad, the held axes ``A`` (k x 3) give ``A u = 0``; the ``k``
    slots of the best-conditioned k x k block of ``A`` are dependent on the others (all three:
    the triad fixed)."""
    groups: dict[tuple, list] = {}
    for g, c, axis in getattr(data, "turned_held", []):
        groups.setdefault((g, (c - 1) // 3), []).append(axis)
    for (g, t), axes in groups.items():
        n = int(_index_of(data.ids, np.array([g]))[0])
        slots = 6 * n + 3 * t + np.arange(3)
        A = np.array(axes, float)
        if len(A) == 3:
            b.fix([n], list(range(3 * t, 3 * t + 3)))
            continue
        import itertools

        dep = max(itertools.combinations(range(3), len(A)),
                  key=lambda c: abs(np.linalg.det(A[:, list(c)])))
        ind = [k for k in range(3) if k not in dep]
        coefs = -np.linalg.solve(A[:, list(dep)], A[:, ind])  # u_dep = coefs u_ind
        b.constrain(slots[list(dep)], np.tile(slots[ind], (len(dep), 1)), coefs,
                    what=f"GRID {g}: a penalty on a component of its turned CD frame",
                    support=True)


def _check_connections(spec, data, six, source) -> None:
    """A connection on a grid needs all six of its DOFs in the matrices."""
    from .io import _blocks

    for label, block in _blocks(spec, "connection", source):
        gid = block.get("grid")
        if not isinstance(gid, int) or isinstance(gid, bool) or gid not in set(data.ids.tolist()):
            continue  # finish_component names a bad or unknown ID
        n = int(_index_of(data.ids, np.array([gid]))[0])
        if not six[n]:
            have = sorted(data.labels[data.node_index == n, 1].tolist())
            raise ModelError(f"{source}: {label}: grid {gid} has DOFs "
                             f"{''.join(map(str, have)) or 'none'} in the matrices; a connection "
                             "needs all six (123456): tie it to nodes through a spider instead "
                             "(point = [x, y, z] with grids = [...])")


class MatrixData:
    """Matrices over labelled DOF rows and the node table they refer to.

    ``K``, ``M`` (n, n) CSR over the rows ``labels`` (n, 2) = (node ID, dof 1..6); ``ids``,
    ``xyz`` the node table; ``node_index`` (n,) the table row of each DOF row; ``held`` (h, 2)
    the labels of DOFs the file marks as held (removed from ``K``, ``M``).
    """

    def __init__(self, K, M, labels, ids, xyz, held, notes=()):
        self.K, self.M, self.labels = K, M, labels
        self.ids, self.xyz, self.held = ids, xyz, held
        self.notes = list(notes)  # warnings for the component
        self.node_index = _index_of(ids, labels[:, 0])


def read_matrices(table: dict, base_dir, source: str = "<code>") -> MatrixData:
    """Read and check the files a ``[matrices]`` table names (module text: formats, checks)."""
    base = Path(base_dir)
    paths = {}
    for key in ("stiffness", "mass"):
        v = table.get(key)
        if not isinstance(v, str) or not v:
            raise ModelError(f"{source}: [matrices]: {key} must name a file, got {v!r}")
        paths[key] = _existing(base / v, source, f"[matrices] {key}")
    fmt = table.get("format") or _format_of(paths["stiffness"], source)
    if fmt not in FORMATS:
        raise ModelError(f"{source}: [matrices]: format {fmt!r} is not one of "
                         f"{', '.join(FORMATS)}")
    check = table.get("check", "full")
    if check not in ("full", "basic"):
        raise ModelError(f"{source}: [matrices]: check must be \"full\" or \"basic\", got "
                         f"{check!r}")
    names = {"stiffness": table.get("stiffness_name"), "mass": table.get("mass_name")}
    if fmt not in ("op4", "dmig"):
        for key, v in names.items():
            if v is not None:
                raise ModelError(f"{source}: [matrices]: {key}_name applies to op4 and dmig "
                                 f"files, not to format {fmt!r}")
    dofs = None  # (path, labels) of the DOF table, once read
    if fmt == "matrix-market" and "dofs" in table:  # the size line checked before any reading:
        # a size line of 3e9 x 3e9 would allocate the sparse matrix's row pointers first
        dofs = _dof_table(base, table, source)
    rows = None if dofs is None else (len(dofs[1]), dofs[0].name)
    raw = {key: _read_one(fmt, paths[key], names[key], key, rows) for key in paths}
    # (a stiffness of zeros is a rigid body's: a test stand's platform given by its mass)
    M = raw["mass"].A
    if not np.any(M.data if sp.issparse(M) else M):
        raise ModelError(f"{paths['mass']}: mass: every entry is 0")
    labelled = [r.labels is not None for r in raw.values()]
    grids = raw["stiffness"].grids or raw["mass"].grids
    if any(labelled) and not all(labelled):
        raise ModelError(f"{paths['stiffness']}: stiffness and {paths['mass']}: mass: one "
                         "labels its rows and the other does not (give both in one layout)")
    if all(labelled):
        if "dofs" in table:
            raise ModelError(f"{source}: [matrices]: dofs is not used: {paths['stiffness'].name}"
                             " labels its own rows (node, dof)")
        labels, K, M = _union(raw["stiffness"], raw["mass"])
    else:
        if "dofs" not in table:
            raise ModelError(f"{source}: [matrices]: {fmt} files do not label their rows: give "
                             "dofs = \"dofs.csv\" (node, dof per matrix row)")
        dpath, labels = dofs or _dof_table(base, table, source)
        K, M = raw["stiffness"].A, raw["mass"].A
        for key, A in (("stiffness", K), ("mass", M)):
            if A.shape[0] != A.shape[1]:
                raise ModelError(f"{paths[key]}: {key}: not square: {A.shape[0]} x "
                                 f"{A.shape[1]}")
            if A.shape != (len(labels), len(labels)):
                raise ModelError(f"{paths[key]}: {key}: the matrix is {A.shape[0]} x "
                                 f"{A.shape[1]} but {dpath.name} lists {len(labels)} DOFs "
                                 "(one row per matrix row)")
    if "nodes" in table:
        npath = _existing(base / str(table["nodes"]), source, "[matrices] nodes")
        ids, xyz, lam = read_node_table(npath, frames=True)
        where, frame_file = npath.name, npath
    elif grids is not None:
        ids, xyz, lam = grids
        where, frame_file = f"the GRID cards of {paths['stiffness'].name}", paths["stiffness"]
    else:
        # (a punch file cut short loses its GRID cards, which come after the matrices)
        why = f" ({', '.join(sorted({p.name for p in paths.values()}))} holds no GRID cards)" \
            if fmt == "dmig" else ""
        raise ModelError(f"{source}: [matrices]: give nodes = \"nodes.csv\" (id, x, y, z per "
                         f"line): the node table{why}")
    _check_labels(labels, ids, where, paths["stiffness"] if all(labelled) else dpath)
    turned_held, uncertainty = [], None
    if lam is not None:  # the rows are on the GRIDs' CD components: turned to basic
        from . import rounding

        K, turned_held = _turned_penalties(sp.csr_matrix(K), labels, ids, lam)
        T = _cd_turn(labels, ids, lam, frame_file)
        # the entries' rounding is the file's, on the CD components: turned, they are full
        # doubles (a 10-digit punch in a turned CORD2R was never restored: fuzz round 21)
        W, rel = rounding.entry_uncertainty(0.5 * (K + K.T), K)
        uncertainty = ((abs(T).T @ W @ abs(T)).tocsr(), rel)
        K, M = (T.T @ K @ T).tocsr(), (T.T @ sp.csr_matrix(M) @ T).tocsr()
    # a penalty diagonal holds its DOF (Abaqus's 1e36 on a *BOUNDARY DOF; the same penalty in
    # another format's export had every mode at 0 Hz, the rest of K round-off beside it: fuzz
    # round 11), in every format
    for A, what in ((K, "stiffness"), (M, "mass")):  # (before: a NaN diagonal read as held)
        _check_finite(A, paths[what], what)
    keep = np.asarray(K.diagonal()) < ABAQUS_HELD
    held = labels[~keep]
    notes = []
    if not keep.any():  # (every DOF a penalty: 'zero-size array to reduction operation')
        raise ModelError(f"{paths['stiffness']}: stiffness: every diagonal entry is at least "
                         f"{ABAQUS_HELD:g}: each is a penalty that holds its DOF, so no DOF is "
                         "left to move (a matrix scaled by a wrong factor?)")
    held_mass = None
    if not keep.all() and table.get("supported", False) is not True:
        # the free motions of a model held by penalties, restored before the held DOFs go: the
        # held DOFs' own diagonals from their rows' equilibrium (the penalty's rounding has
        # swallowed them), the six motions restored on that free K, then the DOFs held (the
        # five free motions had been left to the rounding: 0-2 Hz "flexible" modes and no
        # rigid one, exit 0; fuzz round 23)
        K = _restored_under_penalties(K, keep, labels, ids, xyz, paths["stiffness"], notes,
                                      uncertainty)
    if not keep.all():
        sel = np.flatnonzero(keep)
        # the held DOFs' own mass, for the mass properties (as a [[support]]'s fixed slots
        # keep theirs): an Abaqus *BOUNDARY node's mass had been left out of them (fuzz 20)
        Mc = sp.csr_matrix(M).tocoo()
        out = ~(keep[Mc.row] & keep[Mc.col])
        held_mass = (labels, sp.csr_matrix((Mc.data[out], (Mc.row[out], Mc.col[out])),
                                           shape=Mc.shape))
        labels, K, M = labels[sel], K[sel][:, sel], M[sel][:, sel]
        if uncertainty is not None:
            uncertainty = (uncertainty[0][sel][:, sel], uncertainty[1])
        if fmt != "abaqus":
            shown = ", ".join(f"node {int(n)} dof {int(d)}" for n, d in held[:6])
            notes.append(f"{paths['stiffness']}: stiffness: {len(held)} diagonal entr"
                         f"{'y is' if len(held) == 1 else 'ies are'} at least {ABAQUS_HELD:g} "
                         f"({shown}{' ...' if len(held) > 6 else ''}): a penalty that holds "
                         "the DOF, read as a support (as Abaqus's 1e36 on a *BOUNDARY DOF)")
    read_K = K
    K = check_matrix(K, labels, paths["stiffness"], "stiffness")
    M = check_matrix(M, labels, paths["mass"], "mass")
    if not len(held) and table.get("supported", False) is not True:
        K = _rigid_null_space(K, read_K, labels, ids, xyz, paths["stiffness"], notes,
                              uncertainty)
    if check == "full":
        check_pencil(K, M, labels, paths)
    if turned_held:
        shown = ", ".join(f"GRID {g} component {c}" for g, c, _ in turned_held[:6])
        notes.append(f"{paths['stiffness']}: stiffness: {len(turned_held)} diagonal entr"
                     f"{'y is' if len(turned_held) == 1 else 'ies are'} at least "
                     f"{ABAQUS_HELD:g} on components of turned CD frames ({shown}"
                     f"{' ...' if len(turned_held) > 6 else ''}): a penalty that holds that "
                     "direction, read as a support along it")
    data = MatrixData(K, M, labels, ids, xyz, held, notes)
    data.held_mass = held_mass
    data.turned_held = turned_held
    return data


def _turned_penalties(K, labels, ids, lam):
    """``K`` (CD components) without the penalty rows of DOFs on turned CD frames, and those
    DOFs as ``(GRID, component, axis)``, ``axis`` the component's direction in basic: each a
    support along it (``axis . u = 0``). Found after the turn to basic, a penalty on one
    component of a turned GRID was spread over its triad and held all three basic slots
    (three zero modes where five were right: fuzz round 21)."""
    d = K.diagonal()
    node = _index_of(ids, labels[:, 0])
    turned = np.any(lam[node] != np.eye(3), axis=(1, 2))
    rows = np.flatnonzero((d >= ABAQUS_HELD) & turned)
    if not len(rows):
        return K, []
    keep = np.ones(len(labels))
    keep[rows] = 0.0
    D = sp.diags(keep)
    K = (D @ K @ D).tocsr()  # (the held DOF's couplings say nothing once it is held)
    K.eliminate_zeros()
    out = [(int(labels[i, 0]), int(labels[i, 1]), lam[node[i]][(labels[i, 1] - 1) % 3].copy())
           for i in rows]
    return K, out


def _restored_under_penalties(K, keep, labels, ids, xyz, file, notes, uncertainty):
    """``K`` with the rigid-body null space of its free DOFs restored where penalties hold the
    others (:func:`_rigid_null_space` on ``K`` with each held DOF's diagonal its equilibrium
    value ``-sum_(j != d) K_dj R_j / R_d`` over the rigid motions, the penalty taken out); the
    held DOFs' rows are dropped after, so their values do not matter. ``K`` as given where
    that does not apply."""
    from . import rounding

    K = sp.csr_matrix(K)
    node_index = _index_of(ids, labels[:, 0])
    R, _ = rounding.rigid_columns(labels, xyz, node_index, K)
    held = np.flatnonzero(~keep)
    Kf = K.tolil()
    for d in held:
        Kf[d, d] = 0.0
    Kf = sp.csr_matrix(Kf)
    rest = np.asarray(Kf[held] @ R)  # the held rows' off-diagonal part on the motions
    Rd = R[held]
    diag = -np.einsum("ij,ij->i", rest, Rd) / np.maximum(np.einsum("ij,ij->i", Rd, Rd),
                                                        1e-300)
    if not np.all(np.isfinite(diag)) or np.any(diag < 0):
        return K
    Kf = Kf + sp.csr_matrix((diag, (held, held)), shape=K.shape)
    # (the entries' rounding as the file gives them: a held diagonal's is its penalty's, so
    # that row's equilibrium is not asked of more digits than the file has)
    W = uncertainty or rounding.entry_uncertainty(K, K)
    before = len(notes)
    fixed = _rigid_null_space(Kf, Kf, labels, ids, xyz, file, notes, W)
    if fixed is Kf or len(notes) == before:
        del notes[before:]
        return K
    fixed = sp.csr_matrix(fixed).tolil()
    for d in held:  # (the penalties back: the DOFs they hold go next)
        fixed[d, d] = K[d, d]
    return sp.csr_matrix(fixed)


def _rigid_null_space(K, read_K, labels, ids, xyz, file, notes, uncertainty=None):
    """A free component's ``K`` with the rigid-body null space its file's rounding broke put
    back (:mod:`fe.rounding`), and a note saying so; ``K`` itself where the file gives
    doubles in full, or where a motion is restrained beyond the rounding (a support, a
    spring to ground). (Nastran's punch layout, 10 digits, had given a free beam's rigid-body
    modes 0.0025-0.019 Hz, and a system of it was refused: fuzz round 20.)"""
    from . import rounding

    W, rel = uncertainty or rounding.entry_uncertainty(K, read_K)
    if rel < 1e-13:  # exact doubles: their round-off is not the file's to restore
        return K
    node_index = _index_of(ids, labels[:, 0])
    R, _ = rounding.rigid_columns(labels, xyz, node_index, K)
    keep, _ = rounding.null_motions(K, W, R)
    motions, springs, restrained = None, None, 0
    if not keep.all():  # a motion restrained (a spring to ground)
        # the springs to ground taken out, the six motions restored on the rest, the springs
        # put back as the file gives them (rounding.ground_springs: the restrained
        # combinations' residuals, where every node has six DOFs, else the rows' own);
        # else the free combinations restored
        motions, held = rounding.motion_split(K, W, R) if R.shape[1] == 6 else (None, None)
        for Ur in ([held, None] if held is not None else [None]):
            springs = rounding.ground_springs(K, W, R, node_index, Ur)
            if springs is not None and rounding.null_motions(K - springs, W, R)[0].all():
                break
            springs = None
        if springs is not None:
            SR = np.asarray(springs @ R)
            restrained = int(np.linalg.matrix_rank(SR, tol=1e-8 * max(np.abs(SR).max(),
                                                                      1e-300)))
            K = sp.csr_matrix(K - springs)
            motions = None
        else:
            if motions is None:
                return K
            restrained = 6 - motions.shape[1]
            R = R @ motions
    scale = (abs(K) @ np.abs(R)).max(axis=0)
    off = float(np.max(np.abs(K @ R).max(axis=0) / np.where(scale > 0, scale, 1.0)))
    if off <= 64 * np.finfo(float).eps:  # exact to round-off: nothing to restore
        return K if springs is None else sp.csr_matrix(K + springs)
    what = (f"{file}: stiffness: its rigid-body motions are a null space of K only to the "
            f"rounding of its entries (up to {rel:.2g} of an entry; |K r| up to {off:.2g} of "
            "|K| |r|)")
    if restrained:
        what += (f"; {restrained} of the six restrained beyond it (a spring to ground, kept as "
                 "it is)")
    fixed, change = rounding.restore_null_space(K, labels, node_index, xyz,
                                                None if springs is not None else motions)
    if springs is not None:
        K = sp.csr_matrix(K + springs)
        fixed = None if fixed is None else sp.csr_matrix(fixed + springs)
    if fixed is None:
        notes.append(f"{what}: not restored ({change}): its rigid-body modes come out near "
                     "0 Hz, and may be counted as flexible")
        return K
    notes.append(RESTORED)
    notes.append(f"{what}: restored by a change of K within each coupled node pair (at most "
                 f"{change:.2g} of sqrt(K_ii K_jj)), so that the rigid-body modes are exact")
    return fixed


def _dof_table(base: Path, table: dict, source) -> tuple[Path, np.ndarray]:
    """The ``dofs`` file of a ``[matrices]`` table and its (node, dof) rows."""
    dpath = _existing(base / str(table["dofs"]), source, "[matrices] dofs")
    return dpath, read_dof_table(dpath)


def _existing(path: Path, source, item) -> Path:
    if not is_file(path):
        raise ModelError(f"{source}: {item}: file {path.name!r} not found (looked for "
                         f"{path.resolve()})")
    return path


def _format_of(path: Path, source) -> str:
    suffix = path.suffix.lower()
    if suffix == ".mtx":
        with open(path, "rb") as f:
            head = f.read(64).lstrip()
        return "matrix-market" if head.startswith(b"%%MatrixMarket") else "abaqus"
    if suffix in SUFFIXES:
        return SUFFIXES[suffix]
    raise ModelError(f"{source}: [matrices]: cannot tell the format of {path.name!r} from its "
                     f"suffix: give format = one of {', '.join(FORMATS)}")


# -- readers -------------------------------------------------------------------------------------
class _Raw:
    """One matrix as read: ``A`` (sparse), ``labels`` (n, 2) or None, the file's GRIDs."""

    def __init__(self, A, labels=None, grids=None):
        self.A, self.labels, self.grids = A, labels, grids


def _read_one(fmt, path: Path, name, key, rows: tuple | None = None) -> _Raw:
    try:
        if fmt == "matrix-market":
            return _Raw(_read_matrix_market(path, key, rows))
        if fmt == "abaqus":
            return _read_abaqus(path, key)
        if fmt == "op4":
            return _Raw(_read_op4(path, name, key))
        return _read_dmig(path, name, key)
    except ModelError:
        raise
    except Exception as e:  # the readers raise many types on a broken file
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
        text = f"{type(e).__name__}: {lines[0] if lines else ''}"
        card = next((ln for ln in lines[1:] if ln.startswith("card=")), None)
        if card:  # pyNastran's message names the card on a line of its own
            text += f" ({card})"
        if fmt == "op4":  # (pyNastran's own words: what they mean in the file)
            if "exceeds matrix dimension" in text:
                text += " (an entry's row or column lies beyond the size the matrix header gives)"
            elif "invalid literal" in text or "could not convert" in text:
                text += (" (a field that is not a number where the header's format expects "
                         "one: a NaN or a truncated line)")
        elif fmt == "dmig" and "to be complex" in text:  # (pyNastran: 'tin=2 and must 0, 3
            # or 4 to be complex', naming the TOUT field as tin)
            text += (" (a DMIG header's TIN and TOUT, fields 5 and 6: a complex matrix (TIN or "
                     "TOUT 3 or 4) beside a real form; real matrices only: TIN = TOUT = 1 or 2)")
        elif fmt == "dmig" and "must be between [0, 6]" in text:
            text += " (a DMIG entry's component: 0 for a scalar point, 1..6 for a GRID)"
        raise ModelError(f"{path}: {key}: cannot read it as {fmt}: {text}") from None


MM_SYMMETRY = ("general", "symmetric", "skew-symmetric")

# what a Matrix Market entry line may hold (a real or integer value; inf and nan are read, and
# the component's checks reject them with their position)
_MM_NUMBER = rb"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?i:inf|infinity|nan)"
_MM_INTEGER = rb"[+-]?\d+"
_MM_LINES = {  # every line after the size line: entries or blank lines, nothing else
    (coordinate, integer): re.compile(
        rb"(?:[ \t]*(?:" + (rb"\d+[ \t]+\d+[ \t]+" if coordinate else b"") + rb"(?:"
        + (_MM_INTEGER if integer else _MM_NUMBER) + rb")[ \t]*)?\r?\n)*+")
    for coordinate in (True, False) for integer in (True, False)}
_MM_SKIP = re.compile(rb"(?:[ \t]*(?:%[^\n]*)?\r?\n)*+")  # comments and blank lines


def _read_matrix_market(path: Path, key: str = "matrix",
                        rows: tuple | None = None) -> sp.csr_matrix:
    """``scipy.io.mmread`` of a real Matrix Market file (``coordinate`` or ``array``; ``real``
    or ``integer``; ``general`` or ``symmetric``), its text checked first.

    scipy's reader (fast_matrix_market) takes ``1e+`` for 1.0 and ``3.5.1`` for 3.5, reads a
    line with a number missing or one too many without a word (taking the next line's numbers),
    and crashes the interpreter on a NUL byte or on a number cut off at the end of the file:
    :func:`_checked_matrix_market` lets none of these through. The reading is scipy's.
    ``rows``: ``(count, file)`` of the DOF table, whose count of rows the size line must
    give (checked before reading).
    """
    import scipy.io

    data = _checked_matrix_market(path, key, rows)
    try:
        A = scipy.io.mmread(io.BytesIO(data))
    except ValueError as e:  # an index out of range, the entry count (line numbers are its own)
        raise ModelError(f"{path}: {key}: {e}") from None
    if sp.issparse(A):  # (coordinate: scipy's COO keeps the file's entries, mirrored)
        A = sp.coo_matrix(A)
        _check_once(A.row, A.col, path, key, " (or an entry and its transpose in a symmetric "
                    "file, which stores one triangle)")
    return sp.csr_matrix(A, dtype=float)


def _check_once(r, c, path: Path, key: str, also: str = "") -> None:
    """Every (row, column) given once: a matrix file written twice into one, or an entry
    repeated, was summed without a word (a doubled diagonal: a wrong stiffness)."""
    r, c = np.asarray(r, np.int64), np.asarray(c, np.int64)
    if not len(r):
        return
    code = r * (int(max(r.max(), c.max())) + 1) + c
    order = np.argsort(code, kind="stable")
    same = np.flatnonzero(np.diff(code[order]) == 0)
    if len(same):
        i = int(order[same[0]])
        raise ModelError(f"{path}: {key}: the entry at row {int(r[i]) + 1}, column "
                         f"{int(c[i]) + 1} is given {int(np.sum(code == code[i]))} times{also}: "
                         f"a matrix file lists each entry once ({len(same)} repeated)")


def _checked_matrix_market(path: Path, key: str, rows: tuple | None = None) -> bytes:
    """The file's bytes (with a final newline) once header, size line and every entry line are
    well formed: a :class:`ModelError` naming the first line that is not."""
    data = path.read_bytes()
    nul = data.find(b"\x00")
    if nul >= 0:
        raise ModelError(f"{path}: {key}: binary data (a NUL byte at offset {nul}): not a "
                         "Matrix Market text file")
    if not data.endswith(b"\n"):
        data += b"\n"
    eol = data.index(b"\n")
    first = data[:eol].decode("latin-1")
    head = first.lower().split()
    if len(head) != 5 or head[:2] != ["%%matrixmarket", "matrix"] or head[2] not in (
            "coordinate", "array") or head[3] not in ("real", "integer") \
            or head[4] not in MM_SYMMETRY:
        raise ModelError(f"{path}: {key}: line 1: expected '%%MatrixMarket matrix coordinate|"
                         f"array real|integer general|symmetric|skew-symmetric', got "
                         f"{first[:80]!r}")
    if head[4] == "skew-symmetric":  # (it was mirrored with its sign, then 'not symmetric')
        raise ModelError(f"{path}: {key}: line 1: a skew-symmetric matrix (A^T = -A) is not a "
                         "stiffness or a mass: give it 'general' or 'symmetric'")
    coordinate = head[2] == "coordinate"
    at = _MM_SKIP.match(data, eol + 1).end()
    size_end = data.find(b"\n", at) + 1
    size = data[at:size_end].decode("latin-1").strip()
    if not size_end or not re.fullmatch(r"\d+\s+\d+" + (r"\s+\d+" if coordinate else ""), size):
        raise ModelError(f"{path}: {key}: line {_line_number(data, at)}: expected the size "
                         f"'rows columns{' entries' if coordinate else ''}' as integers, got "
                         f"{size[:60]!r}")
    r, c = (int(x) for x in size.split()[:2])
    if rows is not None and r != c:  # (read_matrices' own checks, before the reading)
        raise ModelError(f"{path}: {key}: not square: {r} x {c}")
    if rows is not None and r != rows[0]:
        raise ModelError(f"{path}: {key}: the matrix is {r} x {c} but {rows[1]} lists {rows[0]} "
                         "DOFs (one row per matrix row)")
    integer = head[3] == "integer"
    ok = _MM_LINES[coordinate, integer].match(data, size_end).end()
    if ok < len(data):
        text = data[ok:data.find(b"\n", ok)].decode("latin-1").strip()
        if integer and _MM_LINES[coordinate, False].match(data, ok).end() > ok:
            # scipy would truncate it (1.8e-3 read as 0): a real matrix under a wrong header
            raise ModelError(f"{path}: {key}: line {_line_number(data, ok)}: {text[:60]!r}: "
                             "the header says integer, and this value is not one: write "
                             "'real' in the header")
        width = 3 if coordinate else 1
        raise ModelError(f"{path}: {key}: line {_line_number(data, ok)}: {text[:60]!r}: "
                         f"expected {width} number(s) a line"
                         f"{' (row, column, value)' if coordinate else ''}")
    # as many entries as the size line says (scipy read the first ones and dropped the rest)
    if coordinate:
        want = int(size.split()[2])
    else:
        want = {"general": r * c, "symmetric": r * (r + 1) // 2,
                "skew-symmetric": r * (r - 1) // 2}[head[4]]
    given = data.count(b"\n", size_end)  # (every line is an entry or blank: checked above)
    if given != want:  # blank lines between the entries: counted one by one
        given = sum(1 for ln in data[size_end:].split(b"\n") if ln.strip())
    if given != want:
        raise ModelError(f"{path}: {key}: the size line {size!r} gives {want} entries, the file "
                         f"has {given}")
    return data


def _line_number(data: bytes, offset: int) -> int:
    return data.count(b"\n", 0, offset) + 1


def _read_abaqus(path: Path, key) -> _Raw:
    """``*MATRIX OUTPUT`` text: ``FORMAT=MATRIX INPUT`` (labelled) or ``COORDINATE``."""
    numbered = [(k, ln) for k, ln in enumerate(path.read_text(errors="replace").splitlines(), 1)
                if ln.strip() and not ln.lstrip().startswith("*")]
    lines = [ln for _, ln in numbered]
    at = [k for k, _ in numbered]  # the file's line number of each entry line
    if not lines:
        raise ModelError(f"{path}: {key}: no matrix entries")
    width = len(lines[0].split(","))
    if width == 5:
        rows = _numbers(lines, path, key, 5, ",", at)
        lab = rows[:, :4]
        if np.any(lab != np.round(lab)):
            i = int(np.flatnonzero(np.any(lab != np.round(lab), axis=1))[0])
            raise ModelError(f"{path}: {key}: line {at[i]}: node and DOF labels must be "
                             f"integers, got {lines[i].strip()!r}")
        # DOFs 1..6 before the rows are merged by node * 8 + dof (a DOF 99999999 ran past the
        # matrix: an unnamed IndexError), node labels as integers
        dof = lab[:, [1, 3]]
        bad = np.any((dof < 1) | (dof > 6), axis=1) | np.any(np.abs(lab) >= 2**53, axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ModelError(f"{path}: {key}: line {at[i]}: DOFs must be 1..6 and node labels "
                             f"integers below 2**53, got {lines[i].strip()!r}")
        lab = lab.astype(np.int64)
        if np.any(lab[:, [0, 2]] <= 0):
            i = int(np.flatnonzero(np.any(lab[:, [0, 2]] <= 0, axis=1))[0])
            raise ModelError(f"{path}: {key}: line {at[i]}: node label "
                             f"{int(min(lab[i, 0], lab[i, 2]))} is an Abaqus internal node "
                             "(Lagrange multiplier or generated node): export the matrices "
                             "without them (e.g. no hybrid elements or *EQUATION-type "
                             "constraints needing multipliers)")
        labels, inv = np.unique(np.vstack([lab[:, :2], lab[:, 2:]]), axis=0, return_inverse=True)
        inv = inv.ravel()
        n = len(rows)
        A = _one_triangle(inv[:n], inv[n:], rows[:, 4], len(labels), path, key, labels)
        return _Raw(A, labels)
    rows = _numbers(lines, path, key, 3, None, at)
    ij = rows[:, :2]
    if np.any(ij != np.round(ij)) or np.any(ij < 1):
        i = int(np.flatnonzero(np.any((ij != np.round(ij)) | (ij < 1), axis=1))[0])
        raise ModelError(f"{path}: {key}: line {at[i]}: equation numbers must be integers >= 1, "
                         f"got {lines[i].strip()!r}")
    ij = ij.astype(np.int64) - 1
    n = int(ij.max()) + 1
    return _Raw(_one_triangle(ij[:, 0], ij[:, 1], rows[:, 2], n, path, key))


def _numbers(lines, path, key, width, delimiter, at) -> np.ndarray:
    """The entry ``lines`` as an array of ``width`` columns (``at``: their line numbers)."""
    text = "\n".join(lines)
    if delimiter is None:
        text = text.replace(",", " ")
    try:
        a = np.loadtxt(io.StringIO(text), delimiter=delimiter, ndmin=2)
    except ValueError as e:  # (numpy's message counts rows of its own, not the file's lines)
        for k, ln in enumerate(lines):
            f = ln.replace(",", " ").split() if delimiter is None else ln.split(delimiter)
            try:
                ok = len(f) == width and bool([float(x) for x in f])
            except ValueError:
                ok = False
            if not ok:
                raise ModelError(f"{path}: {key}: line {at[k]}: expected {width} numbers, got "
                                 f"{ln.strip()[:60]!r}") from None
        raise ModelError(f"{path}: {key}: expected {width} numbers a line: {e}") from None
    if a.shape[1] != width:
        raise ModelError(f"{path}: {key}: expected {width} numbers a line, got {a.shape[1]}")
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])
        raise ModelError(f"{path}: {key}: line {at[i]}: non-finite value {lines[i].strip()!r}")
    return a


def _one_triangle(r, c, v, n, path: Path, key: str, labels=None) -> sp.csr_matrix:
    """COO entries of a symmetric matrix stored as one triangle (mirrored) or in full, each
    given once."""
    _check_once(r, c, path, key)
    off = r != c
    if off.any() and (np.all(r[off] > c[off]) or np.all(r[off] < c[off])):
        r, c, v = np.concatenate([r, c[off]]), np.concatenate([c, r[off]]), \
            np.concatenate([v, v[off]])
    elif off.any():
        # both triangles: full storage has every pair twice; one triangle with a few entries
        # given on both sides was read as full storage, and the message named a missing
        # transpose of another entry
        lo, hi = np.minimum(r[off], c[off]), np.maximum(r[off], c[off])
        _, first, twice = np.unique(lo * n + hi, return_index=True, return_counts=True)
        if (twice == 1).any() and (twice == 2).any():
            k = int(first[np.flatnonzero(twice == 2)[0]])
            i, j = int(lo[k]), int(hi[k])
            name = (lambda x: f"(node {labels[x][0]}, dof {labels[x][1]})") \
                if labels is not None else (lambda x: str(x + 1))
            raise ModelError(f"{path}: {key}: entry {name(i)}, {name(j)} and its transpose are "
                             f"both given in a file of one triangle ({int((twice == 1).sum())} "
                             "entries are given on one side only): give one triangle only, or "
                             "the whole matrix")
    return sp.csr_matrix((v, (r, c)), shape=(n, n))


def _pick(names: list[str], wanted, path: Path, key: str, what: str) -> str:
    if wanted is not None:
        if wanted not in names:
            raise ModelError(f"{path}: {key}: no matrix {wanted!r} in the file (has: "
                             f"{', '.join(names) or 'none'})")
        return wanted
    if len(names) == 1:
        return names[0]
    first = "K" if key == "stiffness" else "M"
    hits = [n for n in names if n.upper().startswith(first)]
    if len(hits) == 1:
        return hits[0]
    raise ModelError(f"{path}: {key}: the file holds {', '.join(names) or 'no matrices'}: give "
                     f"[matrices] {key}_name = the {what} matrix's name")


def _read_op4(path: Path, name, key) -> sp.csr_matrix:
    from pyNastran.op4.op4 import read_op4

    mats = read_op4(str(path), debug=False)
    pick = _pick(list(mats), name, path, key, key)
    m = mats[pick]
    A = m.data
    if np.iscomplexobj(A.data if sp.issparse(A) else A):
        raise ModelError(f"{path}: {key}: matrix {pick!r} is complex; real matrices only")
    A = sp.csr_matrix(A)
    if getattr(m, "form", None) == 6 and A.shape[0] == A.shape[1]:
        c = A.tocoo()
        A = _one_triangle(c.row, c.col, c.data, A.shape[0], path, key)
    return A


def _quiet_bdf():
    """A pyNastran ``BDF`` whose log goes nowhere (its ERROR lines went to stdout, beside a
    ``--json`` document)."""
    from pyNastran.bdf.bdf import BDF

    from .nastran import _quiet_log

    return BDF(debug=None, log=_quiet_log())


def _read_dmig(path: Path, name, key) -> _Raw:
    text = path.read_text(errors="replace")
    model = _quiet_bdf()
    punch = "BEGIN BULK" not in text.upper()
    model.read_bdf(str(path), xref=False, punch=punch, validate=False)
    pick = _pick(sorted(model.dmig), name, path, key, key)
    labels, A = dmig_matrix(model.dmig[pick], path, f"{key}: DMIG {pick!r}")
    return _Raw(A, labels, _grid_table(model, path) if model.nodes else None)


def dmig_matrix(d, path, item: str) -> tuple[np.ndarray, sp.csr_matrix]:
    """The square matrix of a pyNastran ``DMIG`` (IFO = 1 square, 6 symmetric: one triangle,
    mirrored) on its sorted ``(grid, component)`` labels; a :class:`ModelError` ``path: item:
    ...`` for a complex one, another form, an entry given twice."""
    where = f"{path}: {item}"
    if d.is_complex:
        raise ModelError(f"{where} is complex; real matrices only")
    gj, gi = np.asarray(d.GCj, np.int64).reshape(-1, 2), np.asarray(d.GCi, np.int64).reshape(-1, 2)
    v = np.asarray(d.Real, float)
    labels, inv = np.unique(np.vstack([gi, gj]), axis=0, return_inverse=True)
    inv = inv.ravel()
    r, c = inv[: len(v)], inv[len(v):]
    _check_once(r, c, path, item)
    form = int(d.matrix_form)
    if form not in (1, 6):
        raise ModelError(f"{where} has IFO = {form}; a stiffness or mass is square (IFO = 1) "
                         "or symmetric (IFO = 6)")
    if form == 6:
        off = r != c
        pair = np.minimum(r, c)[off] * len(labels) + np.maximum(r, c)[off]
        if len(np.unique(pair)) < len(pair):
            raise ModelError(f"{where} (IFO = 6, symmetric) gives an entry and its transpose: "
                             "give one triangle only")
        r, c, v = np.concatenate([r, c[off]]), np.concatenate([c, r[off]]), \
            np.concatenate([v, v[off]])
    return labels, sp.csr_matrix((v, (r, c)), shape=(len(labels),) * 2)


def _grid_table(model, path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """IDs, basic-frame positions and displacement frames of a deck's GRIDs: ``CP`` frames
    cross-referenced, and ``Lam`` (n, 3, 3), the rows the ``CD`` frame's axes in basic at each
    GRID (``None`` where every CD is the basic frame). Nastran's g-set matrices (a DMIG punch,
    EXTSEOUT's) are on the components of those frames."""
    from .nastran import coord_axes

    gids = np.array(sorted(model.nodes), np.int64)
    cds = np.array([int(model.nodes[g].cd or 0) for g in gids], np.int64)
    turned = cds > 0
    if any(model.nodes[g].cp not in (0, None) for g in gids) or turned.any():
        missing = sorted(set(cds[turned].tolist()) - set(model.coords))
        if missing:
            g = int(gids[np.flatnonzero(cds == missing[0])[0]])
            raise ModelError(f"{path}: GRID {g}: CD = {missing[0]}: no such coordinate system")
        try:
            model.cross_reference()
        except Exception as e:  # pyNastran raises many types
            raise ModelError(f"{path}: cannot resolve the GRIDs' coordinate systems: "
                             f"{type(e).__name__}: {e}") from None
        xyz = [model.nodes[g].get_position() for g in gids]
    else:
        xyz = [model.nodes[g].xyz for g in gids]
    xyz = np.array(xyz, float).reshape(-1, 3)
    if not turned.any():
        return gids, xyz, None
    lam = np.tile(np.eye(3), (len(gids), 1, 1))
    for cd in np.unique(cds[turned]):
        sel = np.flatnonzero(cds == cd)
        lam[sel] = coord_axes(model.coords[int(cd)], xyz[sel])
    return gids, xyz, lam


def _cd_turn(labels, ids, lam, path) -> sp.csr_matrix:
    """``T`` with ``u_cd = T u_basic`` on the (node, dof) ``labels`` (``Lam`` on each turned
    GRID's translation and rotation triads): matrices on the GRIDs' CD components, as
    Nastran's g-set matrices are, turn to basic as ``T^T A T`` on the same labels. A turned
    GRID must give its triads whole: one CD component alone mixes three basic ones."""
    T = sp.identity(len(labels), format="lil")
    row = {(int(g), int(c)): i for i, (g, c) in enumerate(labels)}
    node = _index_of(ids, labels[:, 0])
    turned = np.unique(labels[np.any(lam[node] != np.eye(3), axis=(1, 2)), 0])
    for g in turned.tolist():
        L = lam[_index_of(ids, np.array([g]))[0]]
        for triad in ((1, 2, 3), (4, 5, 6)):
            present = [c for c in triad if (g, c) in row]
            if not present:
                continue
            if len(present) < 3:
                raise ModelError(
                    f"{path}: GRID {g}: its CD frame is turned from basic and the matrices give "
                    f"components {present} of {list(triad)} only: a turned GRID needs its three "
                    "translations (rotations) together, each a mix of the basic ones")
            idx = [row[(g, c)] for c in triad]
            T[np.ix_(idx, idx)] = L
    return T.tocsr()


def _union(kr: _Raw, mr: _Raw):
    """Stiffness and mass of labelled files on the union of their rows (sorted labels)."""
    labels = np.unique(np.vstack([kr.labels, mr.labels]), axis=0)

    def spread(raw):
        pos = _row_of(labels, raw.labels)
        c = raw.A.tocoo()
        return sp.csr_matrix((c.data, (pos[c.row], pos[c.col])), shape=(len(labels),) * 2)

    return labels, spread(kr), spread(mr)


def _row_of(labels, wanted) -> np.ndarray:
    key = labels[:, 0] * 8 + labels[:, 1]
    return np.searchsorted(key, wanted[:, 0] * 8 + wanted[:, 1])


def _index_of(ids, wanted) -> np.ndarray:
    order = np.argsort(ids, kind="stable")
    return order[np.searchsorted(ids, wanted, sorter=order)]


# -- tables --------------------------------------------------------------------------------------
def _table_lines(path: Path, is_row=None) -> tuple[list[str], list[int]]:
    """Data lines of a small text table (``#`` comments, blank lines and one header skipped;
    ``is_row``: a first line it accepts is data, not a header)."""
    out, numbers = [], []
    for i, ln in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        s = ln.split("#", 1)[0].strip()
        if s:
            out.append(s.replace(",", " "))
            numbers.append(i)
    if out and not _all_float(out[0].split()) and not (is_row is not None and is_row(out[0])):
        # a header line such as "id, x, y, z" (a line "1, nan, 0, 0" is data: its nan is then
        # named; it was taken for a header and dropped, and its node reported missing)
        out, numbers = out[1:], numbers[1:]
    return out, numbers


def read_node_table(path, frames: bool = False) -> tuple:
    """Node IDs (N,) and coordinates (N, 3): a CSV table, a Nastran deck's GRIDs or an Abaqus
    ``.inp``'s ``*NODE`` lines. IDs must be unique integers > 0. ``frames``: also the GRIDs'
    CD frames (:func:`_grid_table`; ``None`` for the other tables and where every CD is 0)."""
    path = Path(path)
    suffix = path.suffix.lower()
    lam = None
    if suffix in (".bdf", ".dat", ".nas", ".pch", ".blk"):
        ids, xyz, lam = _nastran_grids(path)
        lines = None
    elif suffix == ".inp":
        from .abaqus import read_inp_nodes

        ids, xyz = read_inp_nodes(path)
        lines = None
    else:
        data, lines = _table_lines(path)
        rows = [d.split() for d in data]
        bad = [k for k, r in enumerate(rows) if len(r) != 4]
        if bad:
            k = bad[0]
            raise ModelError(f"{path}: line {lines[k]}: expected id, x, y, z, got "
                             f"{data[k]!r}")
        try:
            a = np.array(rows, float).reshape(-1, 4)
        except ValueError:
            k = next(k for k, r in enumerate(rows) if not _all_float(r))
            raise ModelError(f"{path}: line {lines[k]}: not numbers: {data[k]!r}") from None
        if not len(a):
            raise ModelError(f"{path}: the node table is empty (id, x, y, z per line)")
        bad = np.flatnonzero((a[:, 0] != np.round(a[:, 0])) | (a[:, 0] < 1)
                             | ~np.all(np.abs(a[:, 1:]) <= COORDINATE_LIMIT, axis=1))
        if len(bad):
            k = int(bad[0])
            raise ModelError(f"{path}: line {lines[k]}: a node ID must be an integer >= 1 with "
                             f"finite coordinates of at most {COORDINATE_LIMIT:g}, got "
                             f"{data[k]!r}")
        ids, xyz = a[:, 0].astype(np.int64), a[:, 1:]
    u, first, counts = np.unique(ids, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = int(u[counts > 1][0])
        at = np.flatnonzero(ids == dup)
        where = f"lines {lines[at[0]]} and {lines[at[1]]}" if lines else "twice"
        raise ModelError(f"{path}: node {dup}: duplicate node ID ({where})")
    return (ids, xyz, lam) if frames else (ids, xyz)


def _all_float(r) -> bool:
    try:
        [float(x) for x in r]
        return True
    except ValueError:
        return False


def _nastran_grids(path: Path):
    model = _quiet_bdf()
    text = path.read_text(errors="replace")
    try:
        model.read_bdf(str(path), xref=False, punch="BEGIN BULK" not in text.upper(),
                       validate=False)
    except Exception as e:  # pyNastran raises many types
        raise ModelError(f"{path}: cannot read the GRID cards: {type(e).__name__}: {e}") \
            from None
    if not model.nodes:
        raise ModelError(f"{path}: no GRID cards for the node table")
    return _grid_table(model, path)


def read_dof_table(path) -> np.ndarray:
    """``(node ID, dof 1..6)`` per matrix row, (n, 2): each pair once."""
    path = Path(path)

    def named(line):  # ('10, ux' is a row, not a header: it had been dropped, fuzz round 20)
        f = line.split()
        return len(f) == 2 and f[0].isdigit() and f[1].lower() in DOF_NAMES

    data, lines = _table_lines(path, named)
    out = np.zeros((len(data), 2), np.int64)
    for k, d in enumerate(data):  # a short loop over lines of text: the table's own parse
        f = d.split()
        if len(f) != 2 or not f[0].isdigit():
            raise ModelError(f"{path}: line {lines[k]}: expected node, dof (dof 1..6 or "
                             f"{', '.join(DOF_NAMES)}), got {d!r}")
        dof = f[1].lower()
        if dof in DOF_NAMES:
            out[k] = int(f[0]), DOF_NAMES.index(dof) + 1
        elif dof.isdigit() and 1 <= int(dof) <= 6:
            out[k] = int(f[0]), int(dof)
        else:
            raise ModelError(f"{path}: line {lines[k]}: DOF {f[1]!r} of node {f[0]} is not one "
                             f"of 1..6 ({', '.join(DOF_NAMES)})")
    if not len(out):
        raise ModelError(f"{path}: the DOF table is empty (node, dof per matrix row)")
    u, first, counts = np.unique(out, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = u[counts > 1][0]
        at = np.flatnonzero(np.all(out == dup, axis=1))
        raise ModelError(f"{path}: line {lines[at[1]]}: node {dup[0]} dof {dup[1]} is listed "
                         f"twice (first on line {lines[at[0]]})")
    return out


def _check_labels(labels, ids, where, file) -> None:
    bad = labels[(labels[:, 1] < 1) | (labels[:, 1] > 6)]
    if len(bad):
        raise ModelError(f"{file}: node {bad[0, 0]} dof {bad[0, 1]}: only DOFs 1..6 (3 "
                         "translations, 3 rotations) are structural DOFs here")
    known = np.isin(labels[:, 0], ids)
    if not known.all():
        n = int(labels[~known][0, 0])
        raise ModelError(f"{file}: node {n}: not in the node table ({where}); "
                         f"{int((~known).sum())} DOF rows name unknown nodes")


# -- checks ----------------------------------------------------------------------------------------
def _label(labels, i) -> str:
    return f"(node {labels[i, 0]}, dof {labels[i, 1]})"


def _check_finite(A, file, item: str) -> None:
    if not np.all(np.isfinite(sp.csr_matrix(A).data)):
        raise ModelError(f"{file}: {item}: non-finite entries (NaN or inf)")


def check_matrix(A, labels, file, item: str) -> sp.csr_matrix:
    """Square, finite, symmetric within :data:`SYM_RTOL`; returns ``(A + A^T) / 2``.

    The diagonal must be ``>= 0`` (stiffness) or ``> 0`` (mass) on every row.
    """
    A = sp.csr_matrix(A, dtype=float)
    if A.shape[0] != A.shape[1]:
        raise ModelError(f"{file}: {item}: not square: {A.shape[0]} x {A.shape[1]}")
    _check_finite(A, file, item)
    d = np.abs(A.diagonal())
    scale = np.sqrt(np.maximum(d, 1e-300 + 1e-14 * (d.max() if len(d) else 0.0)))
    E = (A - A.T).tocoo()
    if E.nnz:
        rel = np.abs(E.data) / (scale[E.row] * scale[E.col])
        k = int(np.argmax(rel))
        if rel[k] > SYM_RTOL:
            i, j = int(E.row[k]), int(E.col[k])
            raise ModelError(f"{file}: {item}: not symmetric: entry {_label(labels, i)}, "
                             f"{_label(labels, j)} is {A[i, j]:.10g} but its transpose is "
                             f"{A[j, i]:.10g} (relative difference {rel[k]:.2g} > {SYM_RTOL:g})")
    A = (0.5 * (A + A.T)).tocsr()
    diag = A.diagonal()
    bad = np.flatnonzero(diag <= 0) if item == "mass" else np.flatnonzero(diag < 0)
    if len(bad):
        i = int(bad[0])
        need = "> 0 on every DOF (give every DOF mass, or condense massless DOFs out before " \
               "exporting)" if item == "mass" else ">= 0"
        raise ModelError(f"{file}: {item}: diagonal entry at {_label(labels, i)} is "
                         f"{diag[i]:.6g}; it must be {need} ({len(bad)} such DOFs)")
    return A


def negative_pivots(A) -> int:
    """Negative eigenvalues of symmetric ``A`` by Sylvester's law of inertia.

    SuperLU in symmetric mode (minimum degree on ``A^T + A``, no pivoting) gives
    ``P A P^T = L U``, ``U = D L^T``: the signs of ``diag(U)`` are those of the eigenvalues.
    A zero pivot counts as one (the matrix is singular).
    """
    try:
        lu = spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:  # "Factor is exactly singular"
        return 1
    if not np.array_equal(lu.perm_r, lu.perm_c):  # pivoting happened: no inertia reading
        raise ModelError("the symmetric factorisation pivoted off the diagonal")
    return int(np.sum(lu.U.diagonal() <= 0))


def check_pencil(K, M, labels, paths) -> None:
    """``M`` positive definite and ``K + s M`` positive definite, ``s`` as in the module text."""
    diagonal = M.nnz == np.count_nonzero(M.diagonal())  # lumped: M_ii > 0 already proves it
    if not diagonal and negative_pivots(M):
        raise ModelError(f"{paths['mass']}: mass: not positive definite (a symmetric "
                         "factorisation meets a non-positive pivot)")
    s = PSD_SHIFT * float(np.max(K.diagonal() / M.diagonal()))
    s = s if s > 0 else PSD_SHIFT
    neg = negative_pivots(K + s * M)
    if neg:
        raise ModelError(f"{paths['stiffness']}: stiffness: not positive semidefinite: "
                         f"{neg} eigenvalue(s) of (K, M) below -{s:.3g} (K + {s:.3g} M has "
                         f"{neg} negative pivot(s)); a stiffness must have no negative "
                         "eigenvalue beyond round-off (a rounded export of a free model can "
                         "have them where its rigid-body motions are restrained beyond what "
                         "the rounding restoration reaches: write more digits)")


# -- writers ---------------------------------------------------------------------------------------
def component_labels(comp: Component) -> tuple[np.ndarray, np.ndarray]:
    """Node IDs for every node of ``comp`` (its own, new ones after the largest for nodes
    without) and the (node ID, dof) label of each independent DOF, in DOF order."""
    N = len(comp.nodes)
    ids = np.arange(1, N + 1, dtype=np.int64) if comp.node_ids is None else comp.node_ids.copy()
    free = ids < 0
    if free.any():
        ids[free] = ids.max(initial=0) + 1 + np.arange(int(free.sum()))
    mask = comp.dofs >= 0
    node, slot = np.nonzero(mask)
    labels = np.zeros((comp.n, 2), np.int64)
    labels[comp.dofs[mask]] = np.column_stack([ids[node], slot + 1])
    return ids, labels


def _check_to_write(K, M, labels) -> None:
    """``K`` and ``M`` square, of one size, finite and symmetric (the one-triangle formats,
    Abaqus's and DMIG IFO=6, wrote a non-symmetric ``K`` as another matrix), and one label a
    row (fewer were an IndexError or a DOF table that did not match)."""
    shapes = [np.shape(A) for A in (K, M)]
    if len(shapes[0]) != 2 or shapes[0][0] != shapes[0][1] or shapes[0] != shapes[1]:
        raise ValueError(f"K and M must be square and of one size, got {shapes[0]} and "
                         f"{shapes[1]}")
    for name, A in (("K", K), ("M", M)):
        A = sp.csr_matrix(A)
        if not np.all(np.isfinite(A.data)):
            raise ValueError(f"{name} has NaN or infinite entries")
        asym = abs(A - A.T).max() if A.nnz else 0.0
        if asym > 1e-12 * max(abs(A).max() if A.nnz else 0.0, 1e-300):
            raise ValueError(f"{name} is not symmetric (largest |A - A^T| {asym:.3g}): a "
                             "stiffness or mass matrix is")
    if labels is not None and len(labels) != shapes[0][0]:
        raise ValueError(f"{len(labels)} labels for a matrix of {shapes[0][0]} rows (one a row)")


def write_matrices(obj, directory, format: str = "matrix-market", *, stem: str | None = None,
                   labels=None, node_ids=None, nodes=None, names=("KAAX", "MAAX"),
                   abaqus_layout: str = "matrix-input") -> dict[str, Path]:
    """Write stiffness and mass in ``format`` (and their tables) into ``directory``.

    Parameters
    ----------
    obj : Component or (K, M)
        A component: its ``K``, ``M`` over the independent DOFs (spiders and supports already
        eliminated), its node table (every node, in node order, so node indices are kept) and
        ``<stem>.toml``, a component file with ``[matrices]`` (``supported`` too when the
        component has supports: their DOFs are left out), ``bodies`` and one
        ``[[connection]] grid = ID`` per connection, that reads back into the same component.
        Plain ``(K, M)`` (e.g. a reduced model, dense r x r) need ``labels`` for the labelled
        formats (``abaqus``, ``dmig``); ``node_ids``/``nodes`` add a node table.
    format : {"matrix-market", "abaqus", "op4", "dmig"}
    labels : (n, 2) int, optional
        (ID, component) of each row; component 0 is a scalar point.
    names : (str, str)
        OP4 / DMIG matrix names (Nastran's ``EXTSEOUT`` names by default).
    abaqus_layout : {"matrix-input", "coordinate"}
        The Abaqus ``*MATRIX OUTPUT`` layout to write.

    Returns
    -------
    dict of str -> Path: ``stiffness``, ``mass`` and, as written, ``nodes``, ``dofs``,
    ``component``.
    """
    if format not in FORMATS:
        raise ValueError(f"format {format!r} is not one of {', '.join(FORMATS)}")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    comp = obj if isinstance(obj, Component) else None
    if comp is not None:
        stem = stem or comp.name
        node_ids, lab = component_labels(comp)
        nodes = comp.nodes
        labels = lab if labels is None else labels
        K, M = comp.K, comp.M
    else:
        K, M = obj
        stem = stem or "model"
    labels = None if labels is None else np.asarray(labels, np.int64).reshape(-1, 2)
    _check_to_write(K, M, labels)
    out: dict[str, Path] = {}
    if format == "matrix-market":
        out["stiffness"], out["mass"] = d / f"{stem}_K.mtx", d / f"{stem}_M.mtx"
        write_matrix_market(out["stiffness"], K)
        write_matrix_market(out["mass"], M)
    elif format == "abaqus":
        out["stiffness"], out["mass"] = d / f"{stem}_STIF1.mtx", d / f"{stem}_MASS1.mtx"
        if labels is None:
            raise ValueError("the abaqus format needs labels (node, dof) for its rows")
        for key, A in (("stiffness", K), ("mass", M)):
            write_abaqus_matrix(out[key], A, labels, layout=abaqus_layout)
    elif format == "op4":
        out["stiffness"] = out["mass"] = d / f"{stem}.op4"
        write_op4(out["stiffness"], {names[0]: K, names[1]: M})
    else:
        out["stiffness"] = out["mass"] = d / f"{stem}.pch"
        if labels is None:
            raise ValueError("the dmig format needs labels (grid, component) for its rows")
        grids = None if nodes is None else (np.asarray(node_ids), np.asarray(nodes))
        write_dmig(out["stiffness"], {names[0]: K, names[1]: M}, labels, grids=grids)
    unlabelled = format in ("matrix-market", "op4") or abaqus_layout == "coordinate"
    if labels is not None and unlabelled:
        out["dofs"] = d / f"{stem}_dofs.csv"
        write_dof_table(out["dofs"], labels)
    if nodes is not None and format != "dmig":
        out["nodes"] = d / f"{stem}_nodes.csv"
        write_node_table(out["nodes"], node_ids, nodes)
    if comp is not None:
        out["component"] = d / f"{stem}.toml"
        out["component"].write_text(_component_toml(comp, node_ids, out, format, names,
                                                    unlabelled))
    return out


def _component_toml(comp, node_ids, out, format, names, unlabelled) -> str:
    lines = [f'name = "{comp.name}"', f"bodies = {int(comp.bodies)}", "", "[matrices]",
             f'format = "{format}"', f'stiffness = "{out["stiffness"].name}"',
             f'mass = "{out["mass"].name}"']
    if comp.supported:  # the fixed DOFs are left out of K and M
        lines.append("supported = true")
    if format in ("op4", "dmig"):
        lines += [f'stiffness_name = "{names[0]}"', f'mass_name = "{names[1]}"']
    if "nodes" in out:
        lines.append(f'nodes = "{out["nodes"].name}"')
    if unlabelled:
        lines.append(f'dofs = "{out["dofs"].name}"')
    for c in comp.connections.values():
        lines += ["", "[[connection]]", f'name = "{c.name}"', f"grid = {int(node_ids[c.node])}"]
    return "\n".join(lines) + "\n"


def write_matrix_market(path, A) -> None:
    """``scipy.io.mmwrite`` with 17 significant digits (exact doubles), symmetric storage when
    ``A`` is symmetric."""
    import scipy.io

    A = sp.coo_matrix(A)
    sym = "symmetric" if A.shape[0] == A.shape[1] and abs(A - A.T).max() == 0 else "general"
    scipy.io.mmwrite(str(path), A, symmetry=sym, precision=17)


def write_abaqus_matrix(path, A, labels, layout: str = "matrix-input") -> None:
    """Abaqus ``*MATRIX OUTPUT`` text: the lower triangle, ``node,dof, node,dof, value`` lines
    (``layout="matrix-input"``) or ``row column value`` (``"coordinate"``); every diagonal entry
    is written (zero too), so that each row's label appears."""
    A = sp.csr_matrix(A)
    n = A.shape[0]
    L = sp.tril(A, -1).tocoo()
    r = np.concatenate([np.arange(n), L.row])
    c = np.concatenate([np.arange(n), L.col])
    v = np.concatenate([A.diagonal(), L.data])
    order = np.lexsort((r, c))  # column by column, as Abaqus writes
    r, c, v = r[order], c[order], v[order]
    if layout == "coordinate":
        body = "\n".join(f"{i + 1} {j + 1} {x:.17e}" for i, j, x in zip(r, c, v, strict=True))
    elif layout == "matrix-input":
        lab = np.asarray(labels, np.int64)
        body = "\n".join(f"{lab[i, 0]},{lab[i, 1]}, {lab[j, 0]},{lab[j, 1]}, {x:.17e}"
                         for i, j, x in zip(r, c, v, strict=True))
    else:
        raise ValueError(f"layout {layout!r}: expected 'matrix-input' or 'coordinate'")
    Path(path).write_text(body + "\n")


def fixed_width(A, what: str):
    """``A`` (dense or sparse) with its entries that a two-digit exponent cannot write
    (``0 < |x| < 1e-99``) set to 0, where they are below the matrix's round-off (``eps`` times
    its largest entry); else, and for ``|x| >= 1e100``, a ``ValueError`` naming ``what``.

    OP4's ``E23.16`` and Nastran's 16-character fields hold a two-digit exponent: pyNastran
    wrote ``-1.0E-100`` as 24 characters into a 23-character field (read back as -1e-10, or
    not at all) and refused it in a large-field card."""
    data = A.data if sp.issparse(A) else np.asarray(A, float)
    mag = np.abs(data)
    top = float(mag.max(initial=0.0))
    if top >= 1e100:
        raise ValueError(f"{what}: an entry of {top:.3g}: a fixed-width Nastran field holds "
                         "|x| < 1e100 (rescale the model's units)")
    tiny = (mag > 0) & (mag < 1e-99)
    if not tiny.any():
        return A
    if float(mag[tiny].max()) > np.finfo(float).eps * top:
        raise ValueError(f"{what}: entries below 1e-99 ({float(mag[tiny].max()):.3g}) that are "
                         "not round-off of its largest entry: a fixed-width Nastran field "
                         "holds |x| >= 1e-99 (rescale the model's units)")
    A = A.copy()
    (A.data if sp.issparse(A) else A)[tiny] = 0.0
    return A


def write_op4(path, matrices: dict, precision: str = "double") -> None:
    """ASCII OP4 through ``pyNastran.op4`` (its binary writer is incomplete in 1.4): square
    symmetric matrices as form 6, other square ones form 1, rectangular form 2; sparse inputs
    are written sparse."""
    from pyNastran.op4.op4 import OP4

    mats = {}
    for name, A in matrices.items():
        if len(name) > 8:
            raise ValueError(f"OP4 matrix name {name!r} is longer than 8 characters")
        dense = not sp.issparse(A) or A.nnz == 0  # pyNastran writes no empty sparse matrix
        B = (A.toarray() if sp.issparse(A) else np.asarray(A, float)) if dense else \
            sp.coo_matrix(A, dtype=float)
        B = fixed_width(B, f"{path}: OP4 matrix {name}")
        square = B.shape[0] == B.shape[1]
        sym = square and (np.array_equal(B, B.T) if dense else abs(B - B.T).max() == 0)
        mats[name] = (6 if sym else 1 if square else 2, B)
    OP4(debug=False).write_op4(str(path), mats, name_order=list(matrices), precision=precision,
                               is_binary=False)


def write_dmig(path, matrices: dict, labels, *, row_labels: dict | None = None,
               grids=None, precision: str = "full") -> None:
    """``DMIG`` cards (TIN = TOUT = 2, real double) that ``pyNastran.bdf`` reads back.

    ``matrices`` maps a name to a square matrix over ``labels`` (``(grid, component)``; 0: a
    scalar point), written IFO = 6 (its lower triangle, every diagonal entry) when symmetric,
    else IFO = 1, or to a rectangular one whose rows are ``row_labels[name]`` (IFO = 2, columns
    over ``labels``). ``grids = (ids, xyz)`` adds ``GRID`` cards (basic frame); scalar points
    get an ``SPOINT`` card.

    ``precision="full"`` writes free-field cards with 17 significant digits: exact doubles
    through pyNastran (Nastran itself rounds a free-field real to its field width).
    ``precision="nastran"`` writes pyNastran's large-field double-precision cards, the layout
    Nastran punches: 10-11 significant digits (frequencies then agree to about 1e-7).
    """
    from pyNastran.bdf.bdf import BDF

    if precision not in ("full", "nastran"):
        raise ValueError(f"precision {precision!r}: expected 'full' or 'nastran'")
    labels = np.asarray(labels, np.int64).reshape(-1, 2)
    model = BDF(debug=None)
    chunks = []
    for name, A in matrices.items():
        A = sp.coo_matrix(A, dtype=float)
        rows = labels if row_labels is None or name not in row_labels else \
            np.asarray(row_labels[name], np.int64).reshape(-1, 2)
        square = A.shape[0] == A.shape[1] and rows is labels
        sym = square and abs(A - A.T).max() == 0
        if sym:  # lower triangle and every diagonal entry, column by column
            n = A.shape[0]
            L = sp.tril(A, -1).tocoo()
            r = np.concatenate([np.arange(n), L.row])
            c = np.concatenate([np.arange(n), L.col])
            v = np.concatenate([sp.csr_matrix(A).diagonal(), L.data])
        else:
            r, c, v = A.row, A.col, A.data
        order = np.lexsort((r, c))
        r, c, v = r[order], c[order], v[order]
        ifo = 6 if sym else 1 if square else 2
        if precision == "nastran":
            v = fixed_width(v, f"{path}: DMIG {name}")
            d = model.add_dmig(name, ifo, 2, 2, 0, None, [tuple(x) for x in labels[c]],
                               [tuple(x) for x in rows[r]], v.tolist())
            chunks.append(d.write_card(size=16, is_double=True))
            continue
        # the fields of pyNastran's DMIG.write_card, one entry a card, comma-separated
        lines = [f"$ DMIG matrix {name}", f"DMIG,{name},0,{ifo},2,2,0,,"]
        gj, gi = labels[c], rows[r]
        lines += [f"DMIG,{name},{a},{b},,{e},{f},{x:.16E}" for (a, b), (e, f), x
                  in zip(gj.tolist(), gi.tolist(), v.tolist(), strict=True)]
        chunks.append("\n".join(lines) + "\n")
    if grids is not None:
        for gid, p in zip(*grids, strict=True):
            g = model.add_grid(int(gid), [float(x) for x in p])
            if precision == "nastran":
                chunks.append(g.write_card(size=16))
            else:
                chunks.append(f"GRID,{int(gid)},,{p[0]:.16E},{p[1]:.16E},{p[2]:.16E}\n")
    spoints = sorted({int(g) for g, comp in labels if comp == 0})
    if spoints:
        chunks.append(model.add_spoint(spoints).write_card(size=8))
    Path(path).write_text("".join(chunks))


def write_node_table(path, ids, xyz) -> None:
    """``id, x, y, z`` lines with 17 significant digits."""
    xyz = np.asarray(xyz, float).reshape(-1, 3)
    ids = np.asarray(ids, np.int64)
    lines = ["id, x, y, z"] + [f"{i}, {p[0]:.17g}, {p[1]:.17g}, {p[2]:.17g}"
                               for i, p in zip(ids, xyz, strict=True)]
    Path(path).write_text("\n".join(lines) + "\n")


def write_dof_table(path, labels) -> None:
    """``node, dof`` lines, one per matrix row."""
    labels = np.asarray(labels, np.int64).reshape(-1, 2)
    Path(path).write_text("\n".join(["node, dof"] + [f"{a}, {b}" for a, b in labels]) + "\n")
