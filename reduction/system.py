"""Articulated systems: components, joints, inputs and outputs, and the sparse assembly at an angle.

Convention. Every component keeps its own frame: the common frame of its mesh at articulation
angle zero. A joint ties connection point ``i`` of component ``a`` to ``j`` of component ``b``. At
angle ``alpha`` of the joint's articulation parameter, ``b`` is turned by ``+alpha`` (right-hand
rule) about the joint axis (given in ``a``'s frame, through ``a``'s connection point) before it joins
``a``; so, for every DOF the joint does not release, ``a``'s connection DOFs equal ``R(alpha)`` times
``b``'s:

    S Q6^T (u_a - R6(alpha) u_b) = 0,    R6 = blkdiag(R, R),  Q6 = blkdiag(Q, Q)

with ``Q = [e1 e2 axis]`` the joint frame and ``S`` selecting the locked joint-frame DOFs (a free
bearing releases ``rz``: the rotation about the axis). Only the third axis of the joint frame is
given: ``e1`` and ``e2`` are arbitrary directions perpendicular to it (:func:`joint_frame`), so a
release means something only about the axis (``uz``, ``rz``) or for both perpendicular
directions together (``ux`` and ``uy``, ``rx`` and ``ry``); the system reader rejects a lone
``ux``, ``uy``, ``rx`` or ``ry``. Loads and sensors act on DOFs in the frame of the component that
carries them.

The constraints are enforced by elimination, never by a dense null-space: for each joint, as many
DOFs of one side's connection node as there are locked rows become slaves, chosen by a pivoted QR
of the small ``l x 6`` block. This gives the sparse ``P(alpha)`` of ``x_c = P_c(alpha) x_n``:

    M_nn = sum_c P_c^T M_c P_c,   K_nn = sum_c P_c^T K_c P_c,
    G_na = sum_c P_c^T G_c,       H_mn = [H_c P_c]_c
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401 - sp.linalg.norm

from fe import DOF_NAMES, Component, ModelError, dof_index, finite_number

from .factor import absolute


@dataclass
class Joint:
    """A joint between connection ``a = (component, connection)`` and ``b``; see the module text."""

    name: str
    a: tuple[str, str]
    b: tuple[str, str]
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    articulation: str | None = None
    release: tuple[int, ...] = ()
    angle0: float = 0.0  # degrees added to the articulation parameter


@dataclass
class Term:
    """One DOF of one component with a coefficient: a load of an input or a sensor of an output."""

    component: str
    node: int
    slot: int
    value: float = 1.0


@dataclass
class Signal:
    """An input (loads) or an output (sensor), a weighted sum of component DOFs."""

    name: str
    terms: list[Term]


@dataclass
class System:
    """An articulated system: ordered components, joints, inputs, outputs, configurations."""

    name: str
    components: dict[str, Component]
    joints: list[Joint]
    inputs: list[Signal]
    outputs: list[Signal]
    configurations: dict[str, list[float]] = field(default_factory=dict)
    evaluate: dict[str, list[float]] = field(default_factory=dict)
    response: dict = field(default_factory=dict)
    reduction: dict = field(default_factory=dict)
    source: str = "<code>"
    grid: bool = False  # configurations: the cross product of the lists, not the lists zipped
    files: list = field(default_factory=list)  # the files it was read from (provenance)

    def __post_init__(self):
        check_system(self)

    # -- bookkeeping -----------------------------------------------------------------------
    @property
    def offsets(self) -> dict[str, int]:
        """Start of each component's DOFs in the stacked vector ``[x_A; x_B; ...]``."""
        out, k = {}, 0
        for name, c in self.components.items():
            out[name] = k
            k += c.n
        return out

    @property
    def p(self) -> int:
        return sum(c.n for c in self.components.values())

    @property
    def parameters(self) -> list[str]:
        return sorted({j.articulation for j in self.joints if j.articulation})

    def design_configurations(self) -> list[dict[str, float]]:
        """Design configurations: the lists of values of the parameters zipped (the i-th values
        together; all lists of one length) or, with ``grid``, their cross product (the last
        parameter varying fastest)."""
        return configurations(self.configurations, self.grid, self.source, "[configurations]")

    def evaluate_configurations(self) -> list[dict[str, float]]:
        """Configurations to check a reduced model at, built like the design ones."""
        return configurations(self.evaluate, self.grid, self.source,
                              "[configurations] evaluate")

    def expected_rigid(self) -> int | None:
        """``6 * bodies - sum over joints of locked DOFs``; None when a component is supported."""
        if any(c.supported for c in self.components.values()):
            return None
        bodies = sum(c.bodies for c in self.components.values())
        return 6 * bodies - sum(6 - len(j.release) for j in self.joints)

    def angles(self, config: dict | None) -> dict[str, float]:
        """Joint angles (deg) for a configuration (see :func:`joint_angles`)."""
        return joint_angles(self.joints, config, self.source)

    # -- signals ---------------------------------------------------------------------------
    def signal_matrix(self, signals: list[Signal]) -> sp.csr_matrix:
        """Rows ``sum value * T_row`` over the stacked component DOFs, (len(signals), p)."""
        off = self.offsets
        rows = []
        for s in signals:
            row = sp.csr_matrix((1, self.p))
            for t in s.terms:
                c = self.components[t.component]
                r = c.dof_rows(t.node, [t.slot])
                r = sp.csr_matrix((r.data * t.value, r.indices + off[t.component], r.indptr),
                                  shape=(1, self.p))
                row = row + r
            rows.append(row)
        return sp.vstack(rows).tocsr() if rows else sp.csr_matrix((0, self.p))

    def G(self) -> sp.csr_matrix:
        """Stacked input distribution ``G`` (p x a)."""
        return self.signal_matrix(self.inputs).T.tocsr()

    def H(self) -> sp.csr_matrix:
        """Stacked output distribution ``H`` (m x p)."""
        return self.signal_matrix(self.outputs)


def joint_angles(joints: list[Joint], config: dict | None, src: str = "<code>") -> dict:
    """Each joint's angle (deg): its articulation parameter's value plus its ``angle0``.

    Unknown parameter names and values that are not finite numbers are errors; a parameter the
    configuration leaves out is taken as 0 here (the public entry points require every one:
    :func:`reduction.settings.complete_configuration`).
    """
    config = dict(config or {})
    params = sorted({j.articulation for j in joints if j.articulation})
    for k, v in config.items():
        if k not in params:
            raise ModelError(f"{src}: configuration parameter {k!r} is not an articulation of "
                             f"any joint (have: {', '.join(params) or 'none'})")
        if not finite_number(v):
            raise ModelError(f"{src}: configuration {k} = {v!r} is not a number")
    return {j.name: float(config.get(j.articulation, 0.0)) + j.angle0 if j.articulation
            else j.angle0 for j in joints}


MAX_CONFIGURATIONS = 100_000
"""The most configurations one table of a system file gives (a design study's sweep on Dask
reaches thousands; each design configuration is a full-order eigensolve)."""


def configurations(values: dict, grid: bool = False, src: str = "<code>",
                   item: str = "[configurations]") -> list[dict[str, float]]:
    """Configurations from lists of parameter values: zipped, or their cross product (``grid``).

    Three shoulder and three elbow angles are three configurations zipped, nine as a grid.
    """
    if not isinstance(grid, (bool, np.bool_)):  # (System(grid="no") was the cross product)
        raise ModelError(f"{src}: {item}: grid must be true or false, got {grid!r}")
    if not values:
        return []
    names = list(values)
    lists = [list(np.atleast_1d(values[k])) for k in names]
    empty = [k for k, v in zip(names, lists, strict=True) if not len(v)]
    if empty:
        raise ModelError(f"{src}: {item}: {empty[0]} = []: give at least one angle")
    for k, v in zip(names, lists, strict=True):  # float('x') below named nothing
        bad = [x for x in v if not finite_number(x)]
        if bad:
            raise ModelError(f"{src}: {item}: {k} value {bad[0]!r} is not a finite angle in "
                             "degrees")
    count = int(np.prod([len(v) for v in lists], dtype=float)) if grid else len(lists[0])
    if count > MAX_CONFIGURATIONS:
        # (a grid of 3000 x 3000 angles ran past minutes before anything was said)
        raise ModelError(f"{src}: {item}: {count} configurations"
                         f"{' (the grid of ' + ' x '.join(str(len(v)) for v in lists) + ')' if grid else ''}"
                         f": more than {MAX_CONFIGURATIONS}; give fewer angles")
    if grid:
        mesh = np.meshgrid(*lists, indexing="ij")
        return [{k: float(m.flat[i]) for k, m in zip(names, mesh, strict=True)}
                for i in range(mesh[0].size)]
    lengths = {k: len(v) for k, v in zip(names, lists, strict=True)}
    if len(set(lengths.values())) != 1:
        raise ModelError(f"{src}: {item}: the lists of {', '.join(names)} differ in length "
                         f"({lengths}) and are zipped (one configuration per position); give "
                         f"{'grid=True' if item == 'over()' else 'grid = true in [configurations]'}"
                         " for their cross product")
    return [{k: float(v[i]) for k, v in zip(names, lists, strict=True)}
            for i in range(len(lists[0]))]


def rotation(axis, angle_deg: float) -> np.ndarray:
    """Rodrigues rotation by ``angle_deg`` about unit ``axis`` (right-hand rule)."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    # the remainder first (exact, and the identity below one turn): deg2rad of 1e20 deg keeps
    # no digit of the angle, and cos came out -0.95 for 1e20 = 280 deg + whole turns, not 0.17
    t = np.deg2rad(np.fmod(angle_deg, 360.0))
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * Kx + (1 - np.cos(t)) * Kx @ Kx


def joint_frame(axis) -> np.ndarray:
    """``Q = [e1 e2 axis]``: an orthonormal frame with its third axis along the joint axis.

    ``e1`` is global x (global y when the axis is within 25 deg of x) made perpendicular to the
    axis, ``e2 = axis x e1``: a convention, not a property of the joint, so that only releases
    about the axis or of both perpendicular directions are meaningful.
    """
    z = np.asarray(axis, float)
    z = z / np.linalg.norm(z)
    ref = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = ref - z * (ref @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def joint_blocks(joint: Joint, angle_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """The ``l x 6`` blocks ``A``, ``B`` with ``A u_a + B u_b = 0`` for the locked DOFs of a joint."""
    Q = joint_frame(joint.axis)
    R = rotation(joint.axis, angle_deg)
    Q6, R6 = np.zeros((6, 6)), np.zeros((6, 6))
    Q6[:3, :3] = Q6[3:, 3:] = Q
    R6[:3, :3] = R6[3:, 3:] = R
    keep = [d for d in range(6) if d not in joint.release]
    A = Q6.T[keep]
    B = -(Q6.T @ R6)[keep]
    return A, B


def safe_name(name: str) -> str:
    """A file-name-safe form of a component, method, signal or configuration name: letters,
    digits and ``._=+-`` kept, anything else (``/``, ``..``, spaces) replaced by ``_``."""
    s = re.sub(r"[^A-Za-z0-9._=+-]", "_", str(name)).strip(".") or "_"
    return s.replace("..", "_")


def check_system(system: System) -> None:
    """Connection names, coincident joined points, axes, signals, and one connected system."""
    src = system.source
    comps = system.components
    if not comps:
        raise ModelError(f"{src}: a system needs at least one component")
    scale = max(max(float(np.ptp(c.nodes, axis=0).max()) if len(c.nodes) else 0.0
                    for c in comps.values()), 1.0)
    for name, c in comps.items():
        _check_mass(c, src, name)
        _check_not_grounded(c, name)
    for kind, names in (("component", list(comps)), ("input", [s.name for s in system.inputs]),
                        ("output", [s.name for s in system.outputs])):
        _check_file_names(src, kind, names)
    for j in system.joints:
        for side in (j.a, j.b):
            if side[0] not in comps:
                raise ModelError(f"{src}: joint {j.name!r} names component {side[0]!r}, which "
                                 f"does not exist (have: {', '.join(comps)})")
            try:
                comps[side[0]].connection(side[1])
            except ModelError as e:
                raise ModelError(f"{src}: joint {j.name!r}: {e}") from None
        if j.a[0] == j.b[0]:
            raise ModelError(f"{src}: joint {j.name!r} joins component {j.a[0]!r} to itself")
        ax = np.asarray(j.axis, float)
        if ax.shape != (3,) or not np.all(np.isfinite(ax)) or np.linalg.norm(ax) == 0:
            raise ModelError(f"{src}: joint {j.name!r}: axis must be 3 finite numbers of nonzero "
                             f"length, got {np.asarray(j.axis).tolist()}")
        pa = comps[j.a[0]].connection(j.a[1]).point
        pb = comps[j.b[0]].connection(j.b[1]).point
        gap = float(np.hypot.reduce(pa - pb))  # no overflow for points at 1e154
        if gap > 1e-6 * scale:
            raise ModelError(f"{src}: joint {j.name!r}: connection points do not coincide at angle "
                             f"zero: {j.a[0]}.{j.a[1]} at {pa.tolist()}, {j.b[0]}.{j.b[1]} at "
                             f"{pb.tolist()} (distance {gap:.4g})")
    for s in system.inputs + system.outputs:
        for t in s.terms:
            if t.component not in comps:
                raise ModelError(f"{src}: signal {s.name!r} names component {t.component!r}, "
                                 "which does not exist")
            # a slot outside 0..5 would silently address the next node's DOFs
            if isinstance(t.slot, bool) or not isinstance(t.slot, (int, np.integer)) \
                    or not 0 <= t.slot < 6:
                raise ModelError(f"{src}: signal {s.name!r}: DOF {t.slot!r} of {t.component}."
                                 f"node {t.node} does not exist (valid: 0..5 for "
                                 f"{', '.join(DOF_NAMES)})")
            try:
                comps[t.component].dof_rows(t.node, [t.slot])
            except ModelError as e:
                raise ModelError(f"{src}: signal {s.name!r}: {e}") from None
    _check_configurations(system)
    # one connected system: union-find over components
    parent = {c: c for c in comps}

    def find(c):
        while parent[c] != c:
            c = parent[c]
        return c

    for j in system.joints:
        parent[find(j.a[0])] = find(j.b[0])
    roots = {find(c) for c in comps}
    if len(roots) > 1:
        groups = {}
        for c in comps:
            groups.setdefault(find(c), []).append(c)
        raise ModelError(f"{src}: the system falls apart into {len(roots)} unconnected parts: "
                         + "; ".join(", ".join(g) for g in groups.values()))


def _check_not_grounded(c: Component, name: str) -> None:
    """A component without supports whose stiffness resists a rigid translation has springs to
    ground (a CELAS or CBUSH with a blank grid): in a system it was taken for free, its exact
    rigid-body modes locked though they load it (an internal error in the statics, or models
    with rigid-body counts of their own): an error. One that resists a rotation only has a
    spring between two grids apart (not rotation-invariant, as in Nastran): a warning, and the
    system's rigid-body motions are then not locked (:func:`rigid_modes`)."""
    from fe.checks import GROUNDED_ROW, TURNED_ROW, rigid_rows

    if c.supported or c.rigid or c.n == 0 or c.K.nnz == 0:
        return
    g, turned = rigid_rows(c)
    if g > GROUNDED_ROW:
        raise ModelError(f"{c.source}: component {name!r} has no supports, but its stiffness "
                         f"resists a rigid translation (a DOF's row of K T is {g:.3g} of its "
                         "row of |K| |T|): springs to ground (a CELAS or CBUSH with a blank "
                         "grid?); in a system a component without supports must be free: give "
                         "its supports, or join the springs to another component")
    g = turned
    c.notes["rotation_ground_check"] = g  # (rigid_modes: not exact where it fails)
    if g > TURNED_ROW:
        # (EP&A's exactness rests on K R = 0: gains 6e-3 off instead of 1e-9, nothing said)
        warnings.warn(f"{c.source}: component {name!r}: its stiffness resists a rigid rotation "
                      f"(a DOF's row of K R is {g:.3g} of its row of |K| |R|): a spring between "
                      "two grids apart (CELAS, or a CBUSH without a common frame) is not "
                      "rotation-invariant; the reduced models' static gains are then not "
                      "exact: join such points by a CBUSH or RBE, or make them coincide",
                      stacklevel=2)


def _check_mass(c: Component, src: str, name: str) -> None:
    """Every independent DOF carries mass: a zero diagonal of ``M`` makes ``M`` singular.

    A DOF with stiffness and no mass has an infinite natural frequency. The shift-inverted
    eigensolvers accept a singular ``M`` (``K - sigma M`` stays definite), so a component whose
    reader lumps mass the way its source program does (a Nastran deck without
    ``PARAM,COUPMASS``: bar rotations carry no mass) says so in ``notes["massless_dofs"]``, and
    only DOFs with neither mass nor stiffness are errors there. Elsewhere a massless DOF is a
    modelling slip (a spring end without a mass) and an error naming it.
    """
    massless = ~(c.M.diagonal() > 0)
    lumped = bool(c.notes.get("massless_dofs"))
    bad = np.flatnonzero(massless & ~(np.abs(c.K.diagonal()) > 0) if lumped else massless)
    if not len(bad):
        return
    node, slot = np.nonzero(np.isin(c.dofs, bad))
    where = ", ".join(f"{c.node_label(n)} {DOF_NAMES[k]}"
                      for n, k in list(zip(node, slot, strict=True))[:6])
    more = " ..." if len(bad) > 6 else ""
    if lumped:
        raise ModelError(f"{src}: component {name!r}: {len(bad)} DOF(s) have neither mass nor "
                         f"stiffness: {where}{more}. Give them mass or stiffness, or support them")
    raise ModelError(f"{src}: component {name!r}: {len(bad)} DOF(s) have no mass (zero diagonal "
                     f"of M, so M is singular): {where}{more}. Give "
                     "them mass (a mass, inertia or consistent-mass element) or no stiffness")


def _check_configurations(system: System) -> None:
    """Configuration and evaluate tables: articulation parameters with lists of numbers."""
    params = system.parameters
    for table, values in (("configurations", system.configurations),
                          ("evaluate", system.evaluate)):
        for k, v in values.items():
            if k not in params:
                raise ModelError(f"{system.source}: {table}: {k!r} is not the articulation of "
                                 f"any joint (have: {', '.join(params) or 'none'})")
            for x in np.atleast_1d(np.asarray(v, dtype=object)):
                if not finite_number(x):
                    raise ModelError(f"{system.source}: {table}: {k} value {x!r} is not a "
                                     "number (angles in degrees)")
        missing = [p for p in params if p not in values]
        if values and missing:
            raise ModelError(f"{system.source}: {table}: no values for the articulation "
                             f"parameter(s) {missing}: every parameter ({', '.join(params)}) "
                             "needs its list (a missing one is never taken as 0)")
    for table, configs in (("[configurations]", system.design_configurations()),
                           ("[configurations] evaluate", system.evaluate_configurations())):
        _check_distinct(configs, f"{system.source}: {table}")


def _check_distinct(configs: list[dict], where: str) -> None:
    """No configuration twice (the joints turn by the angles modulo 360 degrees): a design one
    listed twice was solved and projected twice, every result in the reports twice."""
    seen = {}
    for c in configs:
        key = configuration_key(c)
        if key in seen and seen[key] == c:
            raise ModelError(f"{where}: the configuration {describe_configuration(c)} is listed "
                             "twice")
        if key in seen:
            raise ModelError(f"{where}: {describe_configuration(seen[key])} and "
                             f"{describe_configuration(c)} are the same "
                             "configuration (the joints turn by the angles modulo 360 degrees)")
        seen[key] = c


def _check_file_names(src, kind: str, names: list) -> None:
    """Names that give one file name (:func:`safe_name`: ``a/b`` and ``a_b``) are an error: the
    second's files took the place of the first's."""
    seen = {}
    for n in names:
        f = safe_name(n)
        if f in seen and seen[f] != n:
            raise ModelError(f"{src}: {kind}s {seen[f]!r} and {n!r} have the same file name "
                             f"{f!r} (letters, digits and ._=+- are kept, anything else is _): "
                             "rename one")
        seen.setdefault(f, n)


def configuration_key(config: dict) -> tuple:
    """What makes two configurations the same: the angles modulo 360 degrees, to 1e-9 degree."""
    return tuple((k, round(float(np.fmod(v, 360.0)) % 360.0, 9) % 360.0)
                 for k, v in sorted(config.items()))


def loop_joint(system: System):
    """The first joint that closes a loop of joints (its two components already joined through
    the others), or ``None`` for a tree."""
    return closing_joint(system.joints, system.components)


def closing_joint(joints, names):
    """The first of ``joints`` whose two components (of ``names``) the joints before it join
    already, or ``None`` for a tree (a joint to its own component is no loop: it is an error
    of its own, :func:`check_system`'s)."""
    root = {name: name for name in names}

    def find(a):
        while root[a] != a:
            root[a] = root[root[a]]
            a = root[a]
        return a

    for j in joints:
        if j.a[0] == j.b[0]:
            continue
        a, b = find(j.a[0]), find(j.b[0])
        if a == b:
            return j
        root[a] = b
    return None


def rigid_count_error(system: System, config: dict | None, found: int,
                      expected: int) -> ModelError:
    """The error for a configuration whose rigid-body count is not ``6 x bodies - locked joint
    DOFs`` (``epa modes SYSTEM``, a sweep), naming a loop of joints where there is one."""
    bodies = sum(c.bodies for c in system.components.values())
    locked = sum(6 - len(j.release) for j in system.joints)
    j = loop_joint(system)
    why = ("a joint releases more than it should, a component is a mechanism, or a release is "
           "missing")
    from fe.checks import TURNED_ROW

    grounded = [n for n, c in system.components.items()
                if c.notes.get("rotation_ground_check", 0.0) > TURNED_ROW]
    if grounded:
        why = (f"component {grounded[0]!r}'s stiffness resists a rigid rotation (a spring "
               "between grids apart: see its warning), so one rigid-body motion is no mode; or "
               + why)
    from fe.checks import connected_parts

    # (the count's error path only: a graph search of each component's K and M)
    split = [(n, connected_parts(c)[0], c.bodies) for n, c in system.components.items()
             if not c.rigid]
    split = [s for s in split if s[1] != s[2]]
    if split:
        n, parts, declared = split[0]
        why = (f"component {n!r} ({system.components[n].source}) is {parts} parts not connected "
               f"to each other, where its bodies = {declared}; or " + why)
    if j is not None:
        why = (f"the joints close a loop (joint {j.name!r} joins {j.a[0]!r} and {j.b[0]!r}, "
               "already joined through the others): the count assumes a tree of joints, and a "
               "loop's constraints can be redundant (collinear hinges leave a mechanism); "
               "closed loops are not supported: cut the loop at a joint, or else " + why)
    at = ", ".join(f"{k}={v:g}" for k, v in (config or {}).items()) or "all angles zero"
    return ModelError(f"{system.source}: at {at}: found {found} rigid-body modes, expected "
                      f"{expected} (6 x bodies - locked joint DOFs = 6 x {bodies} - {locked}): "
                      f"{why}")


def describe_configuration(config: dict) -> str:
    """``clock = 60`` (``(none)`` for no parameters): a configuration in a message."""
    return ", ".join(f"{k} = {v:g}" for k, v in config.items()) or "(none)"


@dataclass
class Assembled:
    """A system assembled at one configuration (full order, sparse)."""

    config: dict
    K: sp.csr_matrix
    M: sp.csr_matrix
    G: sp.csr_matrix  # n x a
    H: sp.csr_matrix  # m x n
    P: sp.csr_matrix  # p x n, x_stacked = P x_n
    C: sp.csr_matrix  # l x p, C x_stacked = 0
    blocks: dict  # component -> slice of the stacked vector
    expected_rigid: int | None
    masters: np.ndarray | None = None  # stacked DOFs that are the minimal coordinates x_n

    @property
    def n(self) -> int:
        return self.P.shape[1]

    def P_c(self, name: str) -> sp.csr_matrix:
        """``P_c(alpha)``: component DOFs from system DOFs."""
        return self.P[self.blocks[name]]

    @cached_property
    def PT(self) -> sp.csr_matrix:
        """``P^T`` in CSR (n x p), made once: ``P.T`` is CSC, and MKL's product with a
        transposed CSR streams it one thread at a time (68 ms against 4 ms for 93k x 44 at
        ``medium``, :func:`reduction.warmstart.ComponentModeStart.lift` at every
        configuration)."""
        return self.P.T.tocsr()


def constraint_matrix(system: System, config: dict | None, conn_rows, dense: bool = False) -> tuple:
    """Stack every joint's ``A_j U_a + B_j U_b`` (l x p), ``U`` the connection rows (6 x n_c).

    ``conn_rows(component, connection)`` returns the 6 x n_c rows of a connection node, so the same
    function serves full-order components (rows of ``T``) and reduced ones (``T_conn V_c``).
    Returns ``C`` (sparse; a dense array with ``dense=True``, for reduced components, whose rows
    are dense and few) and, per joint, the row range and the two sides' column offsets.
    """
    angles = system.angles(config)
    names = list(system.components)
    sizes = {name: conn_rows.size(name) for name in names}
    off, k = {}, 0
    for name in names:
        off[name] = k
        k += sizes[name]
    AB = [joint_blocks(j, angles[j.name]) for j in system.joints]
    C = np.zeros((sum(len(A) for A, _ in AB), k)) if dense else None
    rows, info = [], []
    r0 = 0
    for j, (A, B) in zip(system.joints, AB, strict=True):
        r = slice(r0, r0 + len(A))
        (a, ca), (b, cb) = j.a, j.b
        if dense:
            C[r, off[a]: off[a] + sizes[a]] += A @ conn_rows(a, ca)
            C[r, off[b]: off[b] + sizes[b]] += B @ conn_rows(b, cb)
        else:
            blk = [sp.csr_matrix((len(A), s)) for s in sizes.values()]
            blk[names.index(a)] = sp.csr_matrix(A) @ sp.csr_matrix(conn_rows(a, ca))
            blk[names.index(b)] = sp.csr_matrix(B) @ sp.csr_matrix(conn_rows(b, cb))
            rows.append(sp.hstack(blk))
        info.append((j, r, A, B))
        r0 += len(A)
    if not dense:
        C = sp.vstack(rows).tocsr() if rows else sp.csr_matrix((0, k))
    return C, info, off


class _FullRows:
    """Connection rows of full-order components (rows of each component's ``T``)."""

    def __init__(self, system: System):
        self.system = system

    def size(self, name):
        return self.system.components[name].n

    def __call__(self, comp, conn):
        c = self.system.components[comp]
        return c.dof_rows(c.connection(conn).node)


def eliminate(C: sp.csr_matrix, candidates: list, src: str = "", slaves_given=None):
    """Sparse null-space basis ``P`` of ``C`` by eliminating slave DOFs joint by joint.

    ``candidates[j]`` lists, for the rows of joint ``j`` (taken in order, ``l_j`` rows each), the
    stacked DOFs allowed to become slaves (one connection node's independent DOFs). The slaves are
    the pivots of a column-pivoted QR of ``C[rows_j, cand]``; then
    ``x_s = -C_ss^-1 C_so x_o`` and substitution resolves chains of joints. ``slaves_given``
    (one array per joint) reuses an earlier choice, so that the minimal coordinates ``x_n`` mean the
    same DOFs at every configuration (the paper's one-angle projection relies on it).
    Returns ``P`` and the slaves used.
    """
    p = C.shape[1]
    C = C.tocsr()
    slaves, exprs = [], []
    is_slave = np.zeros(p, bool)
    for rows_j, cand in candidates:
        Cj = C[rows_j]
        l = Cj.shape[0]
        if l == 0:
            slaves.append(np.zeros(0, dtype=np.int64))
            exprs.append(sp.csr_matrix((0, p)))
            continue
        if slaves_given is not None:
            s = np.asarray(slaves_given[len(slaves)])
        else:
            block = Cj[:, cand].toarray()
            _, R, piv = sla.qr(block, pivoting=True, mode="economic")
            if abs(R[l - 1, l - 1]) < 1e-10 * max(abs(R[0, 0]), 1e-300):
                raise ModelError(f"{src}: joint rows {rows_j} cannot be eliminated: the locked DOFs "
                                 "are not independent on the connection node")
            s = np.asarray(cand)[piv[:l]]
        if np.any(is_slave[s]):
            raise ModelError(f"{src}: a connection DOF is constrained by two joints (closed loops "
                             "are not supported)")
        is_slave[s] = True
        Cs = Cj[:, s].toarray()
        if np.linalg.cond(Cs) > 1e10:
            raise ModelError(f"{src}: joint rows {rows_j}: the slave DOFs chosen at the "
                             "reference configuration cannot be eliminated at this one")
        keep = np.ones(p, bool)
        keep[s] = False
        others = (Cj @ sp.diags(keep.astype(float))).tocsr()
        others.eliminate_zeros()
        cols = np.unique(others.indices)
        # x_s = -C_ss^-1 C_so x_o on the few columns the joint rows touch
        Xc = -np.linalg.solve(Cs, others[:, cols].toarray())
        X = sp.csr_matrix((Xc.ravel(), (np.repeat(np.arange(l), len(cols)), np.tile(cols, l))),
                          shape=(l, p))
        expr = sp.csr_matrix(X)
        slaves.append(s)
        exprs.append(expr)
    masters = np.flatnonzero(~is_slave)
    index = -np.ones(p, dtype=np.int64)
    index[masters] = np.arange(len(masters))
    # E: stacked DOFs in terms of stacked DOFs (identity on masters, expressions on slaves)
    S = sp.csr_matrix((np.ones(len(masters)), (masters, masters)), shape=(p, p))
    for s, expr in zip(slaves, exprs, strict=True):
        rows = sp.csr_matrix((np.ones(len(s)), (s, np.arange(len(s)))), shape=(p, len(s)))
        S = S + rows @ expr
    S = S.tocsr()
    # resolve chains: repeatedly substitute slave columns until none remain
    for _ in range(len(slaves) + 1):
        slave_cols = S[:, is_slave]
        if slave_cols.nnz == 0:
            break
        S = _substitute(S, is_slave)
    else:
        raise ModelError(f"{src}: joint elimination did not resolve (a loop of joints?)")
    P = S[:, masters].tocsr()
    P.eliminate_zeros()
    return P, slaves


def _substitute(S: sp.csr_matrix, is_slave: np.ndarray) -> sp.csr_matrix:
    """One substitution pass ``S <- S_masters + S_slaves S[slaves]`` (resolves one chain level)."""
    p = S.shape[0]
    D = sp.diags(is_slave.astype(float), shape=(p, p))
    Mk = sp.diags((~is_slave).astype(float), shape=(p, p))
    return (S @ Mk + (S @ D) @ S).tocsr()


def slave_candidates(system: System, info, conn_index) -> list:
    """For each joint: its constraint rows and the connection DOFs that may become slaves.

    ``b``'s connection node is preferred (it is the side that turns); if its DOFs are not
    independent (a second connection of a rigid body, say), ``a``'s are used.
    """
    out = []
    for j, rows, _, _ in info:
        cand = conn_index(*j.b)
        if cand is None:
            cand = conn_index(*j.a)
        if cand is None:
            raise ModelError(f"{system.source}: joint {j.name!r}: neither connection node has six "
                             "independent DOFs to eliminate")
        out.append((rows, cand))
    return out


def split_blocks(system: System, masters: np.ndarray, slaves: np.ndarray) -> dict:
    """``A_mm, A_ms, A_ss`` of the stacked ``K`` and ``M`` over the masters and slaves.

    The masters and slaves are the same at every angle (:func:`joint_slaves`), so these blocks
    are too; only ``P_s(alpha)`` changes. A sweep keeps them (:class:`AssemblyCache`). Each is
    symmetrised once: the element matrices are symmetric to round-off only.
    """
    out = {}
    for k in ("K", "M"):
        A = sp.block_diag([getattr(c, k) for c in system.components.values()], format="csr")
        Am = A[masters]
        Amm = Am[:, masters]
        Ass = A[slaves][:, slaves].toarray()
        out[k] = (0.5 * (Amm + Amm.T).tocsr(), Am[:, slaves].tocsr(), 0.5 * (Ass + Ass.T))
    return out


@dataclass
class AssemblyCache:
    """What every configuration's assembly shares: the slave choice and the stacked blocks.

    Owned by whoever sweeps the configurations (:class:`reduction.sweep.Sweep`); built once by
    :meth:`of`.
    """

    slaves: list  # one array of stacked DOFs per joint
    masters: np.ndarray
    blocks: dict  # "K", "M" -> (A_mm, A_ms, A_ss)

    @classmethod
    def of(cls, system: System) -> AssemblyCache:
        slaves = joint_slaves(system)
        flat = _flat(slaves)
        masters = np.setdiff1d(np.arange(system.p), flat)
        return cls(slaves, masters, split_blocks(system, masters, flat))


def _flat(slaves) -> np.ndarray:
    return np.concatenate([np.asarray(x, dtype=np.int64) for x in slaves]) if slaves else \
        np.zeros(0, np.int64)


def _conn_index(system: System):
    off = system.offsets

    def conn_index(comp, conn):
        c = system.components[comp]
        d = c.dofs[c.connection(conn).node]
        return None if np.any(d < 0) else d + off[comp]

    return conn_index


def joint_slaves(system: System) -> list:
    """The slave DOFs of every joint, chosen at the reference configuration (every articulation
    parameter zero) by :func:`eliminate`'s pivoted QR.

    The choice is valid at every angle: a joint's locked rows at ``alpha`` are its rows at zero
    mixed by the rotation about the axis, which maps the locked joint-frame DOFs onto themselves
    (both or neither of ``x, y`` are released), so every block keeps its rank. Fixing it at the
    reference makes an assembly independent of which configuration came first.
    """
    C, info, _ = constraint_matrix(system, {}, _FullRows(system))
    _, used = eliminate(C, slave_candidates(system, info, _conn_index(system)), system.source)
    return used


def _project(Amm, Ams, Ass, Ps) -> sp.csr_matrix:
    """``P^T A P`` for ``P`` the identity on the masters and ``P_s`` on the slaves:

        A_nn = A_mm + A_ms P_s + (A_ms P_s)^T + P_s^T A_ss P_s

    (the slaves are a few connection DOFs: every term but ``A_mm`` is tiny, so they are summed
    first and ``A_mm`` takes part in one sparse sum, not three: at 1e6 DOFs each sum copies all
    of it).
    """
    T = (Ams @ Ps).tocsr()
    D = T + T.T + Ps.T @ (sp.csr_matrix(Ass) @ Ps)
    return (Amm + D).tocsr()


def assemble(system: System, config: dict | None = None,
             cache: AssemblyCache | None = None) -> Assembled:
    """Assemble ``K_nn, M_nn, G_na, H_mn`` and the sparse ``P(alpha)`` at a configuration.

    ``cache`` (a sweep's :class:`AssemblyCache`) saves choosing the slaves and splitting the
    stacked blocks again; the result is the same with or without it.
    """
    cache = cache or AssemblyCache.of(system)
    off = system.offsets
    C, info, _ = constraint_matrix(system, config, _FullRows(system))
    P, _ = eliminate(C, slave_candidates(system, info, _conn_index(system)), system.source,
                     cache.slaves)
    Ps = P[_flat(cache.slaves)]
    K, M = (_project(*cache.blocks[k], Ps) for k in ("K", "M"))
    blocks = {name: slice(off[name], off[name] + c.n) for name, c in system.components.items()}
    Gs, Hs = system.G(), system.H()
    G = (P.T @ Gs).tocsr()
    H = (Hs @ P).tocsr()
    _warn_cancelled(system, config, G.T.tocsr(), Gs.T.tocsr(), system.inputs, "input")
    _warn_cancelled(system, config, H, Hs, system.outputs, "output")
    return Assembled(dict(config or {}), K.tocsr(), M.tocsr(), G, H, P, C, blocks,
                     system.expected_rigid(), cache.masters)


def _warn_cancelled(system: System, config, rows, stacked, signals, kind: str) -> None:
    """A warning (once a signal) for a signal whose terms cancel through the joints at
    ``config``: its row of the assembled ``H`` (``G^T``) is zero where the stacked one is not
    (equal and opposite loads on two frames a locked joint joins: every gain exactly 0, the
    study of a zero input written with exit 0). It can be the physics at that configuration,
    so it is a warning, not an error."""
    # (the largest entry of each row, not its 2-norm: the squares of inputs given in units
    # near 1e-300 underflowed to 0 and those near 1e300 overflowed, and both read as cancelled)
    norms, raw = (np.asarray(abs(A).max(axis=1).todense()).ravel() if A.shape[0] and A.shape[1]
                  else np.zeros(A.shape[0]) for A in (sp.csr_matrix(rows), sp.csr_matrix(stacked)))
    for i in np.flatnonzero(norms <= 1e-12 * raw):
        s = signals[i]
        warn_once(system, ("cancelled", kind, s.name),
                  f"{system.source}: [[{kind}]] {s.name!r}: its terms cancel through the "
                  f"joints at {dict(config or {}) or 'all angles zero'} (equal and opposite on "
                  f"DOFs a locked joint joins): the {kind} is zero there, and so is every "
                  "response to it")


def warn_once(system: System, key, message: str) -> None:
    """``message`` as a warning the first time ``key`` comes up for ``system``: a sweep
    assembles it at every configuration, and its settings are read more than once."""
    said = system.__dict__.setdefault("_warned", set())
    if key not in said:
        said.add(key)
        warnings.warn(message, stacklevel=3)


def rigid_modes(system: System, asm: Assembled) -> np.ndarray | None:
    """The system's rigid-body and mechanism modes, exact: rigid motions of the components that
    their supports and the joints allow.

    With ``R`` the stacked rigid motions each component's supports allow
    (:func:`supported_rigid_motions`: all 6 of a free component), ``X = R null(C R)`` spans
    every motion in which no component deforms; ``x_n = X[masters]``, mass-orthonormalised.
    Exact to round-off (``K X = 0`` by construction), unlike an eigensolver's near-zero cluster,
    whose soft near-mechanisms can blur it (a test stand's joint mechanisms beside a 0.2 Hz
    mode). ``None`` when a component is more than one body (its own mechanisms are not
    geometric rigid motions: use the eigensolver's then) or nothing can move.
    """
    comps = list(system.components.values())
    if any(c.bodies != 1 for c in comps):
        return None
    from fe.checks import TURNED_ROW

    if any(c.notes.get("rotation_ground_check", 0.0) > TURNED_ROW for c in comps):
        # (a spring between grids apart loads a rigid rotation: these motions are then no
        # eigenvectors, and locking them failed every residual, an internal error; the
        # eigensolver's own near-zero modes are counted instead)
        return None
    cache = system.__dict__.setdefault("_allowed_rigid", {})
    blocks = []
    for name, c in system.components.items():
        if cache.get(name, (None,))[0] is not c.K:  # (the supports' test: once per component)
            cache[name] = (c.K, supported_rigid_motions(c))
        blocks.append(sp.csr_matrix(cache[name][1]))
    R = sp.block_diag(blocks, format="csr")
    if R.shape[1] == 0:
        return None
    CR = (asm.C @ R).toarray()
    N = sla.null_space(CR, rcond=1e-10) if CR.shape[0] else np.eye(R.shape[1])
    if N.shape[1] == 0:
        return None
    X = np.asarray(R @ N)[asm.masters]
    Mx = X.T @ (asm.M @ X)
    try:
        L = np.linalg.cholesky(0.5 * (Mx + Mx.T))
    except np.linalg.LinAlgError:  # numpy's "Matrix is not positive definite" named nothing
        _check_rigid_mass(system, cache, asm.config)  # one component's own, named there
        w = np.linalg.eigvalsh(0.5 * (Mx + Mx.T))
        raise ModelError(f"{system.source}: at {asm.config or 'all angles zero'}: the mass of "
                         f"the system's {len(w)} rigid-body motions is numerically singular "
                         f"(eigenvalues {w[0]:.3g} to {w[-1]:.3g}): a mass or a centre of mass "
                         "far from every node, or masses of wildly different scales") from None
    return np.linalg.solve(L, X.T).T


def _check_rigid_mass(system: System, cache: dict, config=None) -> None:
    """A component whose own rigid-body mass ``R_c^T M_c R_c`` is numerically singular is an
    error naming its file (``Iy = 1e30`` on a beam: a rotary inertia 1e33 beside masses of a
    few kilograms), before the system's message, which names no component. One that is 0 to
    round-off is a rigid motion without any mass (a rotation about the line of point masses
    without rotary inertia): said so, at the configuration whose rigid-body motions include it
    (it had been 'masses of wildly different scales', naming no configuration: fuzz round
    22)."""
    for name, c in system.components.items():
        R = np.asarray(cache[name][1].toarray() if sp.issparse(cache[name][1])
                       else cache[name][1])
        if R.shape[1] == 0:
            continue
        Mr = R.T @ (c.M @ R)
        w, V = np.linalg.eigh(0.5 * (Mr + Mr.T))
        if w[0] > 1e-13 * max(abs(w[-1]), 1e-300):
            continue
        at = f"at {describe_configuration(config)} " if config else ""
        # (the weakest motion's mass on |M|, beside the component's own: 0 for a rotation that
        # moves massless DOFs only; inertias of 1e20 beside 5 kg leave a translation of 5 kg
        # that the eigenvalues cannot resolve, the scales' fault)
        u = np.abs(R @ V[:, 0])
        weak = float(u @ (abs(c.M) @ u)) / max(float(u.max()) ** 2, 1e-300)
        if weak <= 1e-12 * max(float(c.mass_properties()["mass"]), 1e-300):
            raise ModelError(
                f"{c.source}: component {name!r}: {at}one of the system's rigid-body motions "
                f"moves it with no mass at all (the mass of its {len(w)} rigid-body motions "
                f"has the eigenvalue {w[0]:.3g} of {w[-1]:.3g}): a rotation about the line "
                "its point masses lie on, which carries no rotary inertia (CONM2s without "
                "I11..I33 on a straight line, a lumped-mass CBAR line's twist); give those "
                "masses inertia (or the bars consistent mass, PARAM,COUPMASS,1), or hold that "
                "rotation")
        raise ModelError(f"{c.source}: component {name!r}: the mass of its {len(w)} "
                         f"rigid-body motions is numerically singular (eigenvalues "
                         f"{w[0]:.3g} to {w[-1]:.3g}): masses or inertias of wildly "
                         "different scales (an absurd area moment, inertia or density?)")


def lockable_rigid_modes(exact: np.ndarray | None, expected: int | None) -> np.ndarray | None:
    """``exact`` (:func:`rigid_modes`) where they are all the rigid-body modes, to lock out of an
    eigensolve: as many as ``expected``, or any number where none is expected (a supported
    system: they are its mechanisms); else ``None``."""
    return exact if exact is not None and expected in (None, exact.shape[1]) else None


SUPPORT_TOL = 1e-8  # relative force of a rigid motion on a support that counts as none


def component_rigid_motions(c: Component) -> np.ndarray:
    """The rigid motions of component ``c`` (n_c x r): each connected part's six
    (:func:`fe.checks.connected_parts`; ``bodies = 2``: two parts, twelve motions), less what its
    supports hold (:func:`supported_rigid_motions`: a pin leaves the three rotations about it).
    Exact null vectors of ``K``; the component-level reductions' rigid-body modes."""
    from fe.checks import connected_parts, dof_owner

    count, label = connected_parts(c) if c.bodies > 1 else (1, None)
    if count <= 1 or count != c.bodies:
        # (parts other than the bodies declared are warned of by the component's checks; a
        # motion per stray part would be n x 6 dense columns each)
        return supported_rigid_motions(c)
    part = label[dof_owner(c)]
    blocks = []
    for p in range(count):
        on = part == p
        centre = c.nodes[label == p].mean(axis=0)
        blocks.append(c.rigid_body_vectors(centre) * on[:, None])
    return supported_rigid_motions(c, np.hstack(blocks))


def supported_rigid_motions(c: Component, R: np.ndarray | None = None) -> np.ndarray:
    """The rigid motions of component ``c`` that its supports allow (n_c x r, r <= 6; of ``R``,
    default its six rigid-body vectors, when given).

    A free component: its six rigid-body vectors. A supported one: those combinations
    ``R theta`` that load no DOF, ``K R theta = 0`` (a rotation about a pinned point, say):
    row ``i`` of ``K R`` is ``-K_if R_f theta`` over the fixed slots ``f``, so each row is
    scaled by its own magnitude ``max_j (|K| |R|)_ij`` (a soft support beside stiff parts
    still counts) and the motions are the right singular vectors of ``D K R`` with singular
    values below :data:`SUPPORT_TOL` (geometric motions leave round-off, about ``1e-15``; one
    that moves a support leaves rows of order one). Columns scaled to unit peak first.
    """
    R = c.rigid_body_vectors(c.nodes.mean(axis=0)) if R is None else R
    if not c.supported:
        return R
    peak = np.abs(R).max(axis=0)
    R = R[:, peak > 0] / peak[peak > 0]
    if R.shape[1] == 0:
        return R
    K = sp.csr_matrix(c.K)
    KR = np.asarray(K @ R)
    Kabs = absolute(K)
    scale = np.asarray(Kabs @ np.abs(R)).max(axis=1)
    d = np.divide(1.0, scale, out=np.zeros_like(scale), where=scale > 0)
    # (U thin: n_c x 6 at most; Vt whole, 6 x 6, also for a component of fewer DOFs)
    _, sv, Vt = sla.svd(d[:, None] * KR, full_matrices=KR.shape[0] < KR.shape[1])
    X = R @ Vt[int(np.sum(sv > SUPPORT_TOL)):].T
    if X.shape[1] == 0:
        return X
    # the motions that remain on the independent DOFs (a fixed slot's share is gone)
    U, sx, _ = sla.svd(X, full_matrices=False)
    X = U[:, sx > 1e-8 * sx[0]] if sx[0] > 0 else X[:, :0]
    return _unstrained(K, Kabs, X)


def _unstrained(K, Kabs, X: np.ndarray) -> np.ndarray:
    """The columns of ``X`` (turned to ``K``-orthogonal ones) that strain nothing by the
    eigensolver's own measure: :func:`reduction.eigen.energy_ratio` at most
    :data:`reduction.eigen.ROUND_OFF_RATIO` (round-off, as beyond a known count there; exact
    rigid motions of the test models, warped shells among them, give 1e-17 about a point
    100 m off). A clamped edge of a very thin
    plate leaves a motion that loads its supports only through the bending stiffness (the
    hinge about the edge, the row of elements at it bent): 3e-10 of its rows at t = 1e-5 m on a
    1 m plate, under :data:`SUPPORT_TOL`, but an energy ratio 2e-12 (2e-13 at t = 3e-6 m)
    where a rigid motion's is 1e-17. It was counted as a rigid motion, and the plate's first
    bending mode listed as a 0 Hz rigid-body mode (fuzz rounds 10 and 11)."""
    from .eigen import ROUND_OFF_RATIO, energy_ratio

    if X.shape[1] == 0:
        return X
    KX = np.asarray(K @ X)
    _, V = np.linalg.eigh(X.T @ KX)
    X, KX = X @ V, KX @ V
    return X[:, energy_ratio(K, X, KX=KX, Kabs=Kabs) <= ROUND_OFF_RATIO]


def placements(system: System, config: dict | None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Where each component sits at a configuration: ``x = R x_c + t`` from its own frame.

    The first component stays in place; across a joint, ``b`` is turned by its angle about the
    axis through ``a``'s connection point, in ``a``'s frame (the module's convention), so
    ``R_b = R_a R_j`` and ``t_b = R_a (p - R_j p) + t_a``, ``p`` the connection point.
    """
    angles = system.angles(config)
    names = list(system.components)
    out = {names[0]: (np.eye(3), np.zeros(3))}
    pending = list(system.joints)
    while pending:
        progress = False
        for j in list(pending):
            p = system.components[j.a[0]].connection(j.a[1]).point
            Rj = rotation(j.axis, angles[j.name])
            if j.a[0] in out and j.b[0] not in out:
                Ra, ta = out[j.a[0]]
                out[j.b[0]] = (Ra @ Rj, Ra @ (p - Rj @ p) + ta)
            elif j.b[0] in out and j.a[0] not in out:
                Rb, tb = out[j.b[0]]  # invert b = a o (R_j about p)
                Ra = Rb @ Rj.T
                out[j.a[0]] = (Ra, tb - Ra @ (p - Rj @ p))
            elif j.a[0] not in out:
                continue
            pending.remove(j)
            progress = True
        if not progress:
            break
    return out


def split_ref(ref, components: dict, src: str, item: str, what: str = "reference"):
    """``"component.rest"`` -> ``(component, rest)``, the component checked to exist."""
    if not isinstance(ref, str) or "." not in ref:
        raise ModelError(f"{src}: {item}: {what} must be 'component.connection', got {ref!r}")
    comp, rest = ref.split(".", 1)
    if comp not in components:
        raise ModelError(f"{src}: {item}: component {comp!r} does not exist (have: "
                         f"{', '.join(components)})")
    return comp, rest


def signal_terms(system_components: dict, spec_at: str, dof, value: float, src: str,
                 item: str) -> Term:
    """Parse ``at = "component.connection"`` (or ``"component.node:17"``) into a :class:`Term`."""
    comp, where = split_ref(spec_at, system_components, src, item, "'at'")
    c = system_components[comp]
    if where.startswith(("node:", "grid:")):
        kind, _, num = where.partition(":")
        try:
            node = int(num)
        except ValueError:
            raise ModelError(f"{src}: {item}: {spec_at!r}: {kind} must be an integer, got "
                             f"{num!r}") from None
        if kind == "grid":  # an external node ID: a Nastran GRID, an Abaqus node label
            try:
                node = c.node_of_id(node)
            except ModelError as e:
                raise ModelError(f"{src}: {item}: {e}") from None
        elif not 0 <= node < len(c.nodes):
            raise ModelError(f"{src}: {item}: node {node} does not exist in {comp!r}")
    else:
        try:
            node = c.connection(where).node
        except ModelError:  # the system file's reference is wrong, not the component file
            raise ModelError(f"{src}: {item}: {spec_at!r}: component {comp!r} has no connection "
                             f"{where!r} (connections: {', '.join(c.connections) or 'none'}; or "
                             f"'{comp}.node:N', '{comp}.grid:ID')") from None
    try:
        slot = dof_index(dof)
    except ModelError as e:
        raise ModelError(f"{src}: {item}: {e}") from None
    if not finite_number(value):
        raise ModelError(f"{src}: {item}: value must be a number, got {value!r}")
    return Term(comp, node, slot, float(value))
