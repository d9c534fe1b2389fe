"""Model checks: connected parts, ground check, mass properties, rigid-body count.

A free component of ``p`` separate parts has ``6 p`` rigid-body modes. A mesh whose parts were
meant to be one body (nodes not merged at an interface, a set given no properties) silently gains
rigid-body modes; these checks make that visible instead of accepted.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components

from .assemble import absolute
from .component import Component

SIZE_LIMIT = 1e3
"""A length (a shell thickness, a ply stack, an offset) or a beam section (``sqrt(A)``,
``I^(1/4)``) more than this many times the component's size is an error: no consistent units give
one (``A = 1e200`` was 'rigid-body motions carry no mass'; a PSHELL T of 1e5 on a 2 m plate, a
ZOFFS or bar offset of 1e4, four 0 Hz modes of a clamped model with exit 0)."""

FREQUENCY_SCALE = (1e-2, 1e8)
"""The range of a material's wave speed over the model's size, ``sqrt(E / rho) / L``, in Hz
whatever the units (2.5e3 for aluminium over 2 m, 8e7 for silicon over 0.1 mm): outside it E,
rho and the lengths are in inconsistent units (a warning)."""


def units_fault(E: float, rho: float, size: float, formula: str = "sqrt(E / rho) / L",
                over: str = "its size") -> str | None:
    """``"its wave speed over its size, sqrt(E / rho) / L = 5.09e+09 Hz, is outside ..."``
    where :data:`FREQUENCY_SCALE` does not hold it, else None (``rho`` or ``size`` 0: None)."""
    if not (rho > 0 and size > 0):
        return None
    scale = math.sqrt(E / rho) / size
    lo, hi = FREQUENCY_SCALE
    if lo <= scale <= hi:
        return None
    return (f"its wave speed over {over}, {formula} = {scale:.3g} Hz, is outside {lo:g}..{hi:g} "
            "(aluminium over 2 m: 2.5e3)")


K6ROT_LIMIT = 1e8
"""PARAM K6ROT above this is an error (MSC's default is 100, models use up to about 1e4; 1e30
made AUTOSPC remove every out-of-plane DOF)."""


def model_size(X) -> float:
    """The component's size: the largest extent of its nodes' bounding box (0 without nodes)."""
    X = np.asarray(X, float)
    return float(np.ptp(X, axis=0).max()) if X.ndim == 2 and len(X) else 0.0


def oversize(name: str, value, size: float, power: int = 1) -> str | None:
    """What is wrong with ``name = value`` against the component's ``size``, or None.

    ``power`` 1: a length (``|value|``); 2: an area, 4: a second moment (its ``power``-th root
    is the section's width, as the component files' beam-section check measures it). A size
    of 0 (one point) or a non-finite value (checked elsewhere) passes."""
    value = float(value)
    if not size > 0 or not np.isfinite(value):
        return None
    across = abs(value) ** (1.0 / power)
    if across <= SIZE_LIMIT * size:
        return None
    if power == 1:
        return (f"{name} = {value:.6g} is more than {SIZE_LIMIT:g} times the component's size "
                f"{size:.6g}: check its units")
    return (f"{name} = {value:.6g} is a section {across:.3g} across, more than {SIZE_LIMIT:g} "
            f"times the component's size {size:.6g}: check its units")


THIN_LIMIT = 1e-8
"""A shell thickness (a layup's total) below this fraction of the component's size is an error:
its bending stiffness, ``(t / L)^2`` of its membrane stiffness, is below round-off (a 1e-30
thickness on a 1.8 m dish ended in 'the stiffness is indefinite', naming no block). Thin films
pass: 7.6 um of Kapton on a 10 m array is 7.6e-7."""


THIN_MESH = 1e-4
"""A shell thickness below this fraction of its largest element's size is warned of: its
bending stiffness is ``(t / h)^2 < 1e-8`` of its shear and membrane stiffness, its bending
modes' energy ratios are a few hundredths of that (2e-14 for a cantilever plate at
``t / h = 5e-5``, fuzz round 11) and their frequencies carry about ``eps / ratio`` of relative
error (``fe.io``)."""


THIN_MESH_ERROR = 1e-5
"""Below this fraction of its largest element's size a shell thickness is an error: the bending
modes' energy ratios are at round-off (a free plate of triangles at t/L = 1e-8 gave a first
mode 30-78 times too high, changing with the number of modes asked for; clamped plates at
t/h = 1.6e-6 and 8e-6 lost three and two bending modes as 0 Hz: fuzz round 11)."""

THICK_SHELL = 0.2
"""A shell thickness above this fraction of the component's size is warned of (``fe.io``):
shell theory assumes the thickness much smaller than the spans."""

THICK_TRIANGLE = 0.1 * THICK_SHELL
"""A component file's triangles (DKT: a Kirchhoff plate, no transverse shear) thicker than this
fraction of the size are warned of: stiffer in bending than a thick plate is (+31% at t/L = 0.2
against a Mindlin plate). A deck's CTRIA3 is MSC's TRIA3, with MID3's shear flexibility: not
warned of."""


def undersize(name: str, value, size: float) -> str | None:
    """What is wrong with a shell thickness ``name = value`` below :data:`THIN_LIMIT` times
    the component's ``size``, or None (size 0, a value <= 0 or a non-finite one, each checked
    elsewhere: None)."""
    value = float(value)
    if not size > 0 or not np.isfinite(value) or not value > 0 or value >= THIN_LIMIT * size:
        return None
    return (f"{name} = {value:.6g} is less than {THIN_LIMIT:g} times the component's size "
            f"{size:.6g}: its bending stiffness would be lost in round-off; check its units")


def section_oversize(areas: dict, inertias: dict, size: float) -> str | None:
    """What is wrong with a beam section against the component's ``size``, or None: an area
    (``sqrt``) or a second moment (fourth root) wider than :data:`SIZE_LIMIT` times the size,
    or a radius of gyration ``sqrt(I / A)`` beyond it (the material that far from the axis:
    ``I1 = 2e5`` for ``A = 1e-4`` on a 1 m bar removed every axial DOF, exit 0). ``areas``
    first item is the section's area ``A``."""
    for name, v in areas.items():
        msg = oversize(name, v, size, 2)
        if msg:
            return msg
    for name, v in inertias.items():
        msg = oversize(name, v, size, 4)
        if msg:
            return msg
    A = float(next(iter(areas.values()), 0.0))
    if not (size > 0 and np.isfinite(A) and A > 0):
        return None
    for name, v in inertias.items():
        r = math.sqrt(abs(float(v)) / A) if np.isfinite(float(v)) else 0.0
        if r > SIZE_LIMIT * size:
            return (f"{name} = {float(v):.6g} with A = {A:.6g} is a radius of gyration "
                    f"sqrt({name} / A) = {r:.3g}, more than {SIZE_LIMIT:g} times the "
                    f"component's size {size:.6g}: check its units")
    return None


GROUND_TOL = 1e-8
"""Largest ``|K R| / (|K| |R|)`` (Frobenius) of a free component: round-off, not a restraint."""


def dof_owner(component: Component) -> np.ndarray:
    """Node owning each independent DOF, (n,)."""
    mask = component.dofs >= 0
    owner = np.empty(component.n, dtype=np.int64)
    owner[component.dofs[mask]] = np.nonzero(mask)[0]
    return owner


def connected_parts(component: Component) -> tuple[int, np.ndarray]:
    """Parts of a component: connected components of the node graph of ``K`` and ``M``.

    Two nodes are joined when a nonzero of ``K`` or ``M`` couples an independent DOF of one to an
    independent DOF of the other (a spider's slaves act through its master). Returns the number
    of parts and a part label per node, ``-1`` for nodes without independent DOFs. Supports
    remove DOFs, so a node clamped in all six splits the structure at it.
    """
    owner = dof_owner(component)
    N = len(component.nodes)
    rows, cols = [], []
    for A in (sp.csr_matrix(component.K), sp.csr_matrix(component.M)):  # stored nonzeros
        nz = A.data != 0
        rows.append(np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))[nz])
        cols.append(A.indices[nz])
    nodes = np.unique(owner)
    local = -np.ones(N, dtype=np.int64)
    local[nodes] = np.arange(len(nodes))
    r, c = local[owner[np.concatenate(rows)]], local[owner[np.concatenate(cols)]]
    graph = sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(len(nodes), len(nodes)))
    count, lab = connected_components(graph, directed=False)
    labels = -np.ones(N, dtype=np.int64)
    labels[nodes] = lab
    return int(count), labels


def _coincident_across(component: Component, part_of) -> str:
    """``"; nodes 4 and 9 are at one point but in different parts"``: the first pair of nodes
    at one point (to 1e-9 of the component's size) in two parts, or ``""``."""
    if part_of is None:
        return ""
    X = np.asarray(component.nodes, float)
    used = np.flatnonzero(part_of >= 0)
    size = model_size(X[used]) if len(used) else 0.0
    if not size > 0:
        return ""
    key = np.round(X[used] / (1e-9 * size)).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    same = np.flatnonzero(np.diff(inv[order]) == 0)
    for k in same:
        a, b = used[order[k]], used[order[k + 1]]
        if part_of[a] != part_of[b]:
            ids = component.node_ids if component.node_ids is not None else np.arange(len(X))
            return (f"; nodes {int(ids[a])} and {int(ids[b])} are at one point but in different "
                    "parts (not merged?)")
    return ""


GROUNDED_ROW = 1e-4
"""A DOF whose row of ``K T`` (``T`` a rigid translation) is this fraction of its row of ``|K|
|T|`` is held to ground (a spring to ground: of order one); round-off, and a direct input
matrix printed to 8 digits, stay below 1e-7."""
TURNED_ROW = 1e-6
"""The same for a rigid rotation: a spring between grids apart (of order its lever over the
model's size); above it a system's rigid-body motions are not locked out of its eigensolves."""


def rigid_rows(component: Component) -> tuple[float, float]:
    """``max_i |K R_k|_i / max_k (|K| |R_k|)_i`` over the rows, for the translations and for
    the rotations ``R_k`` (about the centre, divided by the component's size: each a unit
    displacement): how far one DOF's equation is from leaving the rigid motions unloaded (the
    whole matrix's norm, :func:`ground_check`, hides one spring among stiff elements: 1e-13
    where a row is 0.1 off). The scale takes every motion, so that a row whose couplings to
    one are round-off alone (a shell rotation's to the translations) is measured against its
    own stiffness."""
    c = component
    K = sp.csr_matrix(c.K)
    if c.n == 0 or K.nnz == 0:
        return 0.0, 0.0
    L = max(float(np.ptp(c.nodes, axis=0).max()) if len(c.nodes) else 0.0, 1e-300)
    R = c.rigid_body_vectors(origin=c.nodes.mean(axis=0))
    R = np.hstack([R[:, :3], R[:, 3:] / L])
    KR = np.abs(np.asarray(K @ R))
    scale = np.asarray(absolute(K) @ np.abs(R)).max(axis=1)
    ok = scale > 0
    if not ok.any():
        return 0.0, 0.0
    r = KR[ok] / scale[ok][:, None]
    return float(r[:, :3].max()), float(r[:, 3:].max())


def ground_check(component: Component) -> float:
    """``|K R|_F / (|K|_F |R|_F)`` with ``R`` the rigid-body motions about the centre of mass.

    Near round-off for a component whose stiffness leaves rigid motion free; large when springs
    to ground, supports or a faulty element restrain it.
    """
    if component.n == 0:
        return 0.0
    kn = spla.norm(component.K)
    if kn == 0:
        return 0.0
    center = component.mass_properties()["center"]
    R = component.rigid_body_vectors(origin=center)
    return float(np.linalg.norm(component.K @ R) / (kn * np.linalg.norm(R)))


def check_component(component: Component, modes=None) -> dict:
    """Mass properties, parts and rigid-body count of a component, with warnings.

    Parameters
    ----------
    component : fe.Component
    modes : reduction.eigen.Modes, optional
        Lowest modes; their rigid-body count is compared with the expected one (``6 p`` for a
        free component of ``p`` parts, ``0`` rigid modes wanted for a supported one).

    Returns
    -------
    dict
        ``dofs``, ``mass``, ``center_of_mass`` (3,), ``inertia`` (3x3 about the centre), ``parts``,
        ``bodies``, ``supported``, ``ground_check``, ``expected_rigid_body_modes`` (None when
        unknown), ``rigid_body_modes`` (with ``modes``) and ``warnings`` (list of str).
    """
    mp = component.mass_properties()
    parts, part_of = (1, None) if component.rigid else connected_parts(component)
    g = 0.0 if component.rigid else ground_check(component)
    warnings = []
    if not mp["mass"] > 0 and mp["isotropic"]:
        warnings.append(f"the component has no mass (total {mp['mass']:.6g})")
    if not mp["isotropic"]:
        mx, my, mz = mp["mass_xyz"]
        warnings.append(f"the translational mass differs by direction (x, y, z: {mx:.6g}, "
                        f"{my:.6g}, {mz:.6g}; scalar masses or a CONM1): mass and centre of mass "
                        "are given by direction (mass_xyz, center_of_mass_xyz, as Nastran's GPWG; "
                        "along the principal mass axes mass_axes where these are not the basic "
                        "ones); "
                        "mass is the x direction's, center_of_mass each coordinate from the two "
                        "directions across it")
    expected = None
    # (a stiffness whose rigid-body null space fe.rounding restored: exact as a whole, its
    # small rows keep the large entries' round-off, 1e-7..1e-4 of their scale on slender
    # frames, and the warning was false: fuzz round 21)
    rows_t = 0.0 if component.rigid or component.supported or \
        component.notes.get("null_space_restored") else rigid_rows(component)[0]
    if not component.supported:
        if g > GROUND_TOL or rows_t > GROUND_TOL:  # (a soft suspension: 5e-6 of its rows)
            # (a restored K's rows are not measured: '... of K T 0 of its row' had been said)
            rows = "" if component.notes.get("null_space_restored") else \
                f", a DOF's row of K T {rows_t:.3g} of its row of |K| |T|"
            warnings.append(f"the stiffness restrains rigid-body motion (ground check "
                            f"|K R| / (|K| |R|) = {g:.3g}{rows}): springs to ground or a "
                            "faulty element; "
                            "matrices exported with supports applied (KAA after SPCs) need "
                            "supported = true in [matrices]. A system refuses the component as "
                            "it is")
        else:
            expected = 6 * parts - _massless_rigid_motions(component, parts, warnings)
        if parts > component.bodies:
            warnings.append(f"the model has {parts} parts not connected to each other where "
                            f"{component.bodies} bod{'y was' if component.bodies == 1 else 'ies were'}"
                            f" expected: free-free it has {6 * parts} rigid-body modes, not "
                            f"{6 * component.bodies} (nodes not merged at an interface, or cells "
                            f"given no properties?){_coincident_across(component, part_of)}")
        elif parts < component.bodies:
            warnings.append(f"bodies = {component.bodies}, but the model is {parts} part(s) "
                            f"connected to each other: free-free it has {6 * parts} rigid-body "
                            f"modes, not {6 * component.bodies} (bodies counts the parts that "
                            "move apart)")
    elif parts < component.bodies:  # (a supported component: bodies = 1000 said nothing)
        warnings.append(f"bodies = {component.bodies}, but the model is {parts} part(s) "
                        "connected to each other (bodies counts the parts that move apart; a "
                        "system counts 6 rigid-body modes a body)")
    out = {
        "dofs": int(component.n), "mass": float(mp["mass"]),
        "center_of_mass": [float(x) for x in mp["center"]],
        "inertia": np.asarray(mp["inertia"], float).tolist(), "parts": int(parts),
        "bodies": int(component.bodies), "supported": bool(component.supported),
        "ground_check": g, "expected_rigid_body_modes": expected, "warnings": warnings,
    }
    if not mp["isotropic"]:
        out["mass_xyz"] = [float(x) for x in mp["mass_xyz"]]
        out["center_of_mass_xyz"] = _rows(mp["center_xyz"])
        if not np.allclose(mp["mass_axes"], np.eye(3)):
            out["mass_axes"] = _rows(mp["mass_axes"])
    if modes is not None:
        check_modes(out, component, modes)
    return out


def _massless_rigid_motions(component: Component, parts: int, warnings: list) -> int:
    """How many rigid-body motions of a free one-part component carry no mass (the rank
    deficiency of its 6 x 6 rigid-body mass matrix): they have no finite frequency, so the
    pencil has that many fewer rigid-body modes. A line of lumped bar masses has no inertia
    about its own axis (Nastran's lumped CBAR mass has no rotary inertia): five rigid-body
    modes, where six had been expected and a mechanism suspected."""
    if parts != 1 or component.rigid:
        return 0
    R = component.rigid_body_vectors(component.nodes.mean(axis=0))
    # the rotations over the model's size, so that the 6 x 6 is one unit (kg): mass and
    # inertia compared raw called a 200 um silicon bar's axial turning massless (fuzz round 14)
    L = model_size(component.nodes)
    L = L if L > 0 else 1.0  # (nodes at one point, a bushing's: R / 1e-300 overflowed)
    R = R * np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    Mrr = R.T @ (component.M @ R)
    lam, V = np.linalg.eigh(0.5 * (Mrr + Mrr.T))
    top = float(lam.max()) if len(lam) else 0.0
    if not top > 0:
        return 0
    k = int(np.sum(lam <= 1e-10 * top))
    if k:
        axes = "; ".join(str(np.round(V[:, i], 3).tolist()) for i in range(k))
        warnings.append(f"{k} rigid-body motion(s) of the free component carry no mass (the "
                        f"rigid-body mass matrix is singular along {axes}, as (ux, uy, uz, rx, "
                        "ry, rz) about the centre of the nodes: a rotation about a line of "
                        "point masses, a lumped bar mass without rotary inertia): "
                        f"{6 - k} rigid-body modes, not 6")
    return k


def check_modes(report: dict, component: Component, modes, free_motions: int | None = None
                ) -> dict:
    """:func:`check_component`'s part on the modes, added to ``report`` (its result without
    them): ``rigid_body_modes`` and a warning when that count is not the expected one.

    ``free_motions``: the rigid motions a supported component's supports leave free, where the
    caller knows them (``reduction.system.supported_rigid_motions``): zero-frequency modes as
    many as those are said to be these motions, not a mechanism."""
    expected, parts = report["expected_rigid_body_modes"], report["parts"]
    report["rigid_body_modes"] = n_rigid = int(modes.n_rigid)
    complete = n_rigid < len(modes.omega2)  # a flexible mode was reached: the count is whole
    if component.supported and 0 < n_rigid == (free_motions or 0) and parts == 1:
        # (PS = 1256 on every GRID of a beam: two free motions had read as "a mechanism")
        report["warnings"].append(f"the supports leave {n_rigid} rigid-body motion(s) free (a "
                                  "support of some components only, a symmetry plane, a pin): "
                                  f"they are the component's {n_rigid} zero-frequency mode(s)")
    elif component.supported and n_rigid > 0:
        hint = _coincident_across(component, connected_parts(component)[1]) \
            if report["parts"] > 1 else ""
        report["warnings"].append(f"the supported component has {n_rigid} zero-frequency "
                                  "mode(s): a mechanism or a part the supports do not reach"
                                  f"{hint}")
    elif expected is not None and (n_rigid > expected or complete and n_rigid != expected):
        # more than expected is a mismatch even when every mode computed is rigid
        report["warnings"].append(
            f"found {n_rigid}{'' if complete else ' or more'} rigid-body modes where "
            f"{expected} were expected ({parts} part(s) free-free): a mechanism, a degenerate "
            "part, or a part whose stiffness is negligible for its mass (a thickness, area or "
            "Young's modulus orders of magnitude too small?)")
    return report


def _rows(a) -> list:
    """A matrix as JSON rows, NaN (undefined) as None."""
    return [[None if not np.isfinite(x) else float(x) + 0.0 for x in row] for row in np.asarray(a)]
