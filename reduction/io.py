"""System files (TOML): components, joints, inputs, outputs, configurations, settings.

    name = "galileo"
    components = { rotor = "rotor.toml", stator = "stator.toml", platform = "platform.toml" }
    [[joint]]
    name = "spin_bearing"
    a = "rotor.sba"                 # component.connection
    b = "stator.sba"
    axis = [0, 0, 1]                # in a's frame, through a's connection point
    articulation = "clock"          # this joint turns by the configuration parameter 'clock'
    release = ["rz"]                # DOFs left free about the axis (joint frame, z = axis)
    [[joint]]
    a = "stator.scan_mount"
    b = "platform.mount"
    [[input]]
    name = "bearing_torque"
    loads = [{ at = "rotor.sba", dof = "rz", value = 1.0 },
             { at = "stator.sba", dof = "rz", value = -1.0 }]
    [[output]]
    name = "gyro_z"
    at = "platform.mount"           # or sensors = [{ at, dof, value }, ...] for a combination
    dof = "rz"
    [configurations]
    clock = [0, 60, 120, 180, 240, 300]  # degrees
    evaluate = [30, 90, 150]             # extra angles to check a reduced model at (optional)
    [response]
    band_hz = [0.0, 10.0]
    damping = 0.0025
    [reduction]
    count = 6                            # flexible modes kept per design configuration (by MIC)
    methods = ["pa", "epa-system", "epa-component"]
    projection = "own"                   # or "clock=300": the paper's variant
    svd_rtol = 1e-8

``at`` may also name a node, ``"rotor.node:17"``. With several articulation parameters,
``evaluate`` is a table ``{ clock = [...], scan = [...] }``; with one, a plain list.

Checked before any work: the type of every value (a joint ``name`` is a string, ``axis`` three
numbers, ``release`` a list of DOF names or digits 1..6, never booleans, ``loads`` a list of
tables), unknown keys (with the nearest valid key suggested), names unique among joints, among
inputs and among outputs, and every ``component.connection`` reference. A joint releases
rotations or translations *about the axis* (``rz``, ``uz``) or both of a perpendicular pair
(``rx`` and ``ry``): the joint frame's x and y are arbitrary directions perpendicular to the
axis (:func:`reduction.system.joint_frame`), so releasing only one of them is an error.
"""

from __future__ import annotations

import difflib
import os
import warnings
from pathlib import Path

import numpy as np

from fe import DOF_NAMES, Component, ModelError, dof_index, finite_number, is_file
from fe.component import name_fault
from fe.io import check_keys

from .settings import check_tables
from .system import Joint, Signal, System, closing_joint, signal_terms, split_ref

_TOP_KEYS = {"name", "components", "joint", "input", "output", "configurations", "response",
             "reduction"}
JOINT_KEYS = ("name", "a", "b", "axis", "articulation", "release", "angle0")
SIGNAL_KEYS = {"input": ("name", "loads", "at", "dof", "value"),
               "output": ("name", "sensors", "at", "dof", "value")}
TERM_KEYS = ("at", "dof", "value")
# pairs of joint-frame DOFs that mean something only together (x, y arbitrary about the axis)
_PAIRS = (({0, 1}, "ux", "uy", "uz"), ({3, 4}, "rx", "ry", "rz"))


def read_system(path) -> System:
    """Read a system TOML file and the component files it names."""
    from fe.io import read_component, read_toml

    from .eigen import ScaleError, check_entries

    if not isinstance(path, (str, os.PathLike)):  # (None: a bare TypeError from Path())
        raise ModelError(f"read_system(): expected the path of a system TOML file, got "
                         f"{path!r}")
    path = Path(path)
    src = str(path)
    spec = read_toml(path, "system file")
    comps = spec.get("components")
    if not isinstance(comps, dict) or not comps:
        raise ModelError(f"{src}: components: must be a table of name = \"file.toml\", got "
                         f"{comps!r}")
    built = {}
    for name, file in comps.items():
        fault = name_fault(name)
        if fault:
            raise ModelError(f"{src}: components: the name {fault}")
        if not isinstance(file, str) or not file:
            raise ModelError(f"{src}: components.{name}: must be a file name, got {file!r}")
        if not is_file(path.parent / file):
            raise ModelError(f"{src}: components.{name}: component file {file!r} not found "
                             f"(looked for {(path.parent / file).resolve()})")
        try:
            c = read_component(path.parent / file)
        except ModelError as e:
            if "is a system file" in str(e):  # (a system named as its own component)
                raise ModelError(f"{src}: components.{name}: {file!r} is a system file (it has "
                                 "[components]), not a component file") from None
            raise
        # the component file's own warnings (a shell too thin for its mesh, a deck's ignored
        # cards), which a system had dropped: `epa modes` of the component alone gave them
        for msg in c.notes.get("warnings", []):
            warnings.warn(msg, stacklevel=2)
        try:  # (an absurd magnitude named at its component, not at the assembled system)
            check_entries(c.K, c.M)
        except ScaleError as e:
            raise ModelError(f"{c.source}: {e}") from None
        c.name = name
        built[name] = c
    system = build_system(spec, built, src)
    system.files = [src] + [f for c in built.values() for f in c.files]
    from .model import file_hashes

    # the files' SHA-256 as read now, for the provenance and a Dask worker's check (hashed when
    # the results were written, a file edited meanwhile was recorded as the one reduced)
    system.file_sha256 = file_hashes(system.files)
    return system


def _tables(spec: dict, kind: str, src: str) -> list[dict]:
    """The ``[[kind]]`` array of tables (absent: empty)."""
    raw = spec.get(kind, [])
    if isinstance(raw, dict):
        raise ModelError(f"{src}: [{kind}]: write [[{kind}]] (an array of tables, one per "
                         f"{kind}), not [{kind}]")
    if not isinstance(raw, list) or not all(isinstance(b, dict) for b in raw):
        raise ModelError(f"{src}: {kind}: must be an array of tables [[{kind}]], got {raw!r}")
    return raw


def _names(blocks: list[dict], kind: str, src: str) -> list[str]:
    """Each block's ``name`` (default ``kind1``, ``kind2``, ...), a string, unique."""
    out = []
    for i, b in enumerate(blocks):
        name = b.get("name", f"{kind}{i + 1}")
        if not isinstance(name, str) or not name:
            raise ModelError(f"{src}: [[{kind}]] #{i + 1}: name must be a non-empty string, got "
                             f"{name!r}")
        if name in out:
            raise ModelError(f"{src}: [[{kind}]] {name!r}: the name is used twice ([[{kind}]] "
                             f"#{out.index(name) + 1} and #{i + 1}): names must be unique")
        out.append(name)
    return out


SIGNAL_VALUE_MAX = 1e300
"""The largest magnitude of a signal's coefficient (``value``) a system file may give: 1e300
(and 1e-300) give their gains scaled exactly (fuzz round 10); 1e308 had given NaN, exit 0."""


def _number(v, src: str, item: str, key: str) -> float:
    if not finite_number(v):
        raise ModelError(f"{src}: {item}: {key} must be a finite number, got {v!r}")
    return float(v)


def _axis(v, src: str, item: str) -> np.ndarray:
    ok = isinstance(v, list) and len(v) == 3 and all(finite_number(x) for x in v)
    a = np.asarray(v, float) if ok else None
    if a is None or not np.all(np.isfinite(a)) or not np.any(a):
        raise ModelError(f"{src}: {item}: axis must be 3 numbers of nonzero length such as "
                         f"[0, 0, 1], got {v!r}")
    # the unit axis, scaled before its norm: sqrt(a . a) overflowed at 1e160 (an error naming
    # no joint) and underflowed at 1e-160 (the axis off by 5e-6, exit 0; fuzz round 13)
    a = a / np.abs(a).max()
    return a / np.linalg.norm(a)


def _release(v, src: str, item: str) -> tuple[int, ...]:
    """Released joint-frame DOFs: a list of names (``"rz"``) or digits 1..6; a lone ``rx`` or
    ``ry`` (``ux``, ``uy``) is an error (module docstring)."""
    if not isinstance(v, list):
        raise ModelError(f"{src}: {item}: release must be a list of DOF names such as [\"rz\"], "
                         f"got {v!r}")
    slots = []
    for d in v:
        if isinstance(d, bool) or not isinstance(d, (str, int)):
            raise ModelError(f"{src}: {item}: release: {d!r} is not a DOF (one of "
                             f"{', '.join(DOF_NAMES)} or 1..6)")
        try:
            slots.append(dof_index(d))
        except ModelError as e:
            raise ModelError(f"{src}: {item}: release: {e}") from None
    if len(set(slots)) != len(slots):
        raise ModelError(f"{src}: {item}: release lists a DOF twice: {v!r}")
    if len(slots) == 6:  # (the solves ran, then 'the mode selection keeps no flexible mode')
        raise ModelError(f"{src}: {item}: release = {v!r} frees all six DOFs: the joint holds "
                         "nothing, and its components are not connected through it; remove "
                         "the joint or keep a DOF")
    for pair, x, y, z in _PAIRS:
        one = pair & set(slots)
        if len(one) == 1:
            given = DOF_NAMES[one.pop()]
            raise ModelError(
                f"{src}: {item}: release = {v!r}: {given!r} alone is not a direction of the "
                f"joint: the joint frame's x and y are arbitrary directions perpendicular to the "
                f"axis, so release {z!r} (about the axis), both {x!r} and {y!r}, or make the "
                f"direction you mean the joint's axis and release {z!r}")
    return tuple(sorted(slots))


def _joint(js: dict, name: str, components, src: str) -> Joint:
    item = f"[[joint]] {name!r}"
    check_keys(js, JOINT_KEYS, src, item)
    for key in ("a", "b"):
        if key not in js:
            raise ModelError(f"{src}: {item}: missing {key!r} (a 'component.connection')")
    a = _conn(js["a"], components, src, item)
    b = _conn(js["b"], components, src, item)
    axis = _axis(js.get("axis", [0.0, 0.0, 1.0]), src, item)
    release = _release(js.get("release", []), src, item)
    art = js.get("articulation")
    if art is not None and (not isinstance(art, str) or not art):
        raise ModelError(f"{src}: {item}: articulation must be a parameter name such as "
                         f"\"clock\", got {art!r}")
    angle0 = _number(js.get("angle0", 0.0), src, item, "angle0")
    return Joint(name, a, b, axis, art, release, angle0)


def _float_list(v, src, item):
    if not isinstance(v, (list, tuple)):
        v = [v]
    out = []
    for x in v:
        if not finite_number(x):
            raise ModelError(f"{src}: {item}: configuration value {x!r} is not a number")
        out.append(float(x))
    return out


def _conn(ref, comps, src, item):
    comp, conn = split_ref(ref, comps, src, item)
    names = list(getattr(comps[comp], "connections", {}))
    try:
        comps[comp].connection(conn)
    except ModelError:
        close = difflib.get_close_matches(conn, names, n=1)
        hint = f" (did you mean {comp}.{close[0]}?)" if close else ""
        raise ModelError(f"{src}: {item}: {ref!r}: component {comp!r} has no connection "
                         f"{conn!r}{hint} (connections: {', '.join(names) or 'none'})") from None
    return comp, conn


def _signals(blocks: list, kind: str, key: str, components, src: str) -> list[Signal]:
    """``[[input]]`` (``loads``) or ``[[output]]`` (``sensors``) blocks; a single ``at``/``dof``
    stands for a list of one term."""
    out = []
    for s, name in zip(blocks, _names(blocks, kind, src), strict=True):
        item = f"[[{kind}]] {name!r}"
        check_keys(s, SIGNAL_KEYS[kind], src, item)
        terms = s.get(key)
        if terms is not None and any(k in s for k in TERM_KEYS):
            raise ModelError(f"{src}: {item}: give either {key!r} or 'at' and 'dof', not both")
        if terms is None and "at" in s:
            terms = [{k: s[k] for k in TERM_KEYS if k in s}]
        if terms is None:
            raise ModelError(f"{src}: {item}: needs '{key}' (or 'at' and 'dof')")
        if not isinstance(terms, list) or not terms or not all(isinstance(t, dict)
                                                                for t in terms):
            raise ModelError(f"{src}: {item}: {key} must be a non-empty list of tables "
                             f"{{ at = \"component.connection\", dof = \"rz\", value = 1.0 }}, "
                             f"got {terms!r}")
        parsed = []
        for i, t in enumerate(terms, start=1):
            where = f"{item} {key}[{i}]" if key in s else item
            check_keys(t, TERM_KEYS, src, where)
            for k in ("at", "dof"):
                if k not in t:
                    raise ModelError(f"{src}: {where}: missing {k!r}")
            dof = t["dof"]
            if isinstance(dof, bool) or not isinstance(dof, (str, int)):
                raise ModelError(f"{src}: {where}: dof {dof!r} is not a DOF (one of "
                                 f"{', '.join(DOF_NAMES)} or 1..6)")
            value = _number(t.get("value", 1.0), src, where, "value")
            if abs(value) > SIGNAL_VALUE_MAX:
                # (1e308: every gain of that input NaN, with exit 0: their squares overflow)
                raise ModelError(f"{src}: {where}: value = {value!r}: a signal's coefficient "
                                 f"beyond {SIGNAL_VALUE_MAX:g} in magnitude (its gains' squares "
                                 "overflow a double); scale the signal (a unit, 1.0, is usual)")
            parsed.append(signal_terms(components, t["at"], dof, value, src, where))
        if all(float(t.get("value", 1.0)) == 0.0 for t in terms):
            # (found only after every full-order solve, naming no file: 'an input g or output
            # h is zero'; epa modes gave zero gains with exit 0)
            raise ModelError(f"{src}: {item}: every {key[:-1]} value is 0: its response would "
                             "be 0 at every frequency")
        net: dict = {}
        for t in parsed:  # (values on one DOF add: +1 and -1 on link1.tip rz gave zero gains)
            key_t = (t.component, t.node, t.slot)
            net[key_t] = net.get(key_t, 0.0) + t.value
        if not any(net.values()):
            raise ModelError(f"{src}: {item}: its {key} cancel on every DOF they act on (values "
                             "on one DOF add up): its response would be 0 at every frequency")
        _check_held(parsed, terms, key, s, item, components, src)
        out.append(Signal(name, parsed))
    return out


def _check_held(parsed, terms, key: str, block: dict, item: str, components, src: str) -> None:
    """A term on a DOF its component holds (a support, an SPC, AUTOSPC) or does not have (a
    solid node's rotation) acts on nothing: a warning naming it, an error where every term of
    the signal does (its gains were all exactly 0 with exit 0, and a warning said that its
    terms cancel through the joints; fuzz round 16)."""
    dead = []
    for i, (t, spec) in enumerate(zip(parsed, terms, strict=True), start=1):
        c = components[t.component]
        if c.dof_rows(t.node, [t.slot]).nnz == 0:
            where = f"{item} {key}[{i}]" if key in block else item
            dead.append(f"{where}: {spec['at']} {DOF_NAMES[t.slot]} ({c.node_label(t.node)} of "
                        f"component {t.component!r}) is held by a support, an SPC or AUTOSPC, "
                        "or is no DOF of its node (a solid node's rotation)")
    if dead and len(dead) == len(parsed):
        raise ModelError(f"{src}: {dead[0]}: the {key[:-1]} acts on nothing, and its response "
                         "would be 0 at every frequency" + (f" (so do its other {len(dead) - 1}"
                                                            f" {key})" if len(dead) > 1 else ""))
    for d in dead:
        warnings.warn(f"{src}: {d}: that {key[:-1]} acts on nothing", stacklevel=3)


def _check_tree(joints, components, src: str) -> None:
    """The joints form a tree over the components: a joint between two components already
    joined through the others closes a loop, which is not supported. The rigid-body count
    (``6 x bodies - locked DOFs``) and the elimination of the joints' constraints assume a
    tree; a loop was an error only where the count came out wrong, and at other angles it
    gave 4 rigid-body modes of a free-floating craft, exit 0 (fuzz round 13)."""
    j = closing_joint(joints, components)
    if j is not None:
        raise ModelError(f"{src}: [[joint]] {j.name!r}: joins {j.a[0]!r} and {j.b[0]!r}, "
                         "already joined through the other joints: the joints close a "
                         "loop, and closed loops are not supported (the rigid-body count "
                         "and the joints' elimination assume a tree of joints; a loop's "
                         "constraints can be redundant); cut the loop at a joint")


def build_system(spec: dict, components: dict[str, Component], source: str = "<code>") -> System:
    """Build a :class:`System` from a parsed system spec and already built components."""
    src = source
    check_keys(spec, sorted(_TOP_KEYS), src, "the top level")
    if "name" in spec and (not isinstance(spec["name"], str) or not spec["name"]):
        raise ModelError(f"{src}: name must be a non-empty string, got {spec['name']!r}")
    blocks = _tables(spec, "joint", src)
    joints = [_joint(js, name, components, src)
              for js, name in zip(blocks, _names(blocks, "joint", src), strict=True)]
    pairs: dict = {}
    for j in joints:  # ('a connection DOF is constrained by two joints', naming neither)
        key = frozenset([j.a, j.b])
        if key in pairs:
            raise ModelError(f"{src}: [[joint]] {j.name!r}: joins {'.'.join(j.a)} and "
                             f"{'.'.join(j.b)}, as [[joint]] {pairs[key]!r} does: two joints "
                             "on one pair of connections (give one, with the DOFs it releases)")
        pairs[key] = j.name
    _check_tree(joints, components, src)
    inputs = _signals(_tables(spec, "input", src), "input", "loads", components, src)
    outputs = _signals(_tables(spec, "output", src), "output", "sensors", components, src)
    params = sorted({j.articulation for j in joints if j.articulation})
    conf = spec.get("configurations", {})
    if not isinstance(conf, dict):
        raise ModelError(f"{src}: [configurations] must be a table of parameter = [angles], "
                         f"got {conf!r}")
    conf = dict(conf)
    evaluate = conf.pop("evaluate", {})
    grid = conf.pop("grid", False)
    if not isinstance(grid, bool):
        raise ModelError(f"{src}: [configurations] grid must be true (the cross product of the "
                         f"lists) or false (the lists zipped), got {grid!r}")
    configurations = {}
    for k, v in conf.items():
        if k not in params:
            raise ModelError(f"{src}: [configurations] {k!r} is not the articulation of any joint "
                             f"(have: {', '.join(params) or 'none'})")
        configurations[k] = _float_list(v, src, f"[configurations] {k}")
    if isinstance(evaluate, list):
        if len(params) != 1:
            raise ModelError(f"{src}: [configurations] evaluate as a list needs exactly one "
                             f"articulation parameter (have {params})")
        evaluate = {params[0]: evaluate}
    if not isinstance(evaluate, dict):
        raise ModelError(f"{src}: [configurations] evaluate must be a list of angles or a table "
                         f"of parameter = [angles], got {evaluate!r}")
    evaluate = {k: _float_list(v, src, f"[configurations] evaluate.{k}") for k, v in evaluate.items()}
    response, reduction = spec.get("response", {}), spec.get("reduction", {})
    check_tables(reduction, response, src)  # every setting checked before any work
    return System(spec.get("name", Path(src).stem), components, joints, inputs, outputs,
                  configurations, evaluate, dict(response), dict(reduction), src, grid)
