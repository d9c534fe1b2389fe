"""Reduced models on disk, for this package and for the tools engineers take them into.

A method's folder (``DIR/reduced/<method>/`` of ``epa reduce --out DIR``) holds

* ``model.json``: the model's :class:`~reduction.model.Topology` (joints, inputs, outputs with
  their DOF rows), damping, rigid-body reference, component bases' sizes and the provenance
  (system, file hashes, method, settings, version);
* ``<component>.npz`` per component: ``M``, ``K`` (r x r), ``conn_<name>`` (6 x r: that
  connection node's six DOFs in reduced coordinates, component frame), one ``dof_<where>_<dof>``
  row per DOF an input or output acts on, ``dof_keys`` / ``dof_rows`` to reload them exactly,
  ``rigid`` (r x 6, the component's rigid-body motions, when its basis holds them; r x k,
  k < 6, of a supported component: the motions its supports allow) and
  ``provenance`` (JSON text);
* ``basis_<component>.npy``: the basis ``V_c`` (n_c x r), to recover full-order shapes;
* ``statespace_<configuration>.npz`` per configuration of the study: ``A, B, C, D`` of the modal
  state space with the model's damping, ``omega``, ``input_names``, ``output_names``,
  ``config`` and ``damping`` (JSON text), ``provenance``.

:func:`open_reduced` reads them back (no full-order model needed); :func:`write_mat` writes a
state space MATLAB loads as ``ss(A, B, C, D)`` with its signal names; :func:`write_op4` the
reduced component matrices for Nastran; :func:`write_vtu` mode shapes for ParaView.

The modal state space, ``x = [q; q']``, ``c_i`` the modal damping coefficients:

    A = [[0, I], [-Omega^2, -diag(c)]],   B = [[0], [Z^T G]],   C = [[H Z, 0]],   D = 0
"""

from __future__ import annotations

import gc
import json
import os
import re
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla

from fe import ModelError, finite_number
from fe.matrices import fixed_width

from .damping import parse as parse_damping
from .jsonsafe import json_ready
from .model import (
    ComponentInfo,
    ReducedModel,
    ReducedSystem,
    Topology,
    file_hashes,
    missing_basis,
    sha256_of,
)
from .reassembly import ReducedComponent, dof_label, unit_columns, unit_rows
from .settings import METHODS
from .system import Joint, Signal, Term, safe_name

if TYPE_CHECKING:
    from .statespace import NamedStateSpace

FORMAT, FORMAT_VERSION = "epa-reduced-model", 1


def _atomic(path: Path, write) -> str:
    """Write through a temporary file in the same folder, renamed into place.

    The file gets the permissions a plain ``open`` would give it (``0666`` less the umask:
    ``mkstemp``'s ``0600`` left every result unreadable to the user's group); a symbolic link
    is written through, to its target (a rename replaced the link itself); an error names
    ``path``, not the temporary file."""
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    if target.is_dir():  # (the rename's IsADirectoryError named the temporary file)
        raise OSError(f"{path}: is a folder; give the file to write")
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as e:
        raise OSError(f"{path}: cannot write here: {e.strerror or e}") from None
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        write(tmp)
        os.replace(tmp, target)
    except OSError as e:  # (a full disk: '[Errno 27] File too large', naming no file)
        raise OSError(f"{path}: cannot write it: {e.strerror or e}") from None
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return str(path)


def _umask() -> int:
    """The process's umask: from ``/proc/self/status`` on Linux, else by setting it and setting
    it back (a file another thread creates in between would get ``022``)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_savez(path: Path, **arrays) -> str:
    def write(tmp):
        with open(tmp, "wb") as f:
            try:
                np.savez(f, **arrays)
            except OSError as e:
                # numpy's ZipFile, left open by the failed write (a full disk), printed
                # 'Exception ignored ... seek of closed file' with a traceback when collected
                # after the file closed: collected here, quietly, while the file is open
                hook, sys.unraisablehook = sys.unraisablehook, lambda _: None
                try:
                    e.__traceback__ = None  # (its frames hold the ZipFile)
                    gc.collect()
                finally:
                    sys.unraisablehook = hook
                raise
    return _atomic(path, write)


def _save_npy(path, A) -> None:
    with open(path, "wb") as f:
        np.save(f, np.asarray(A))


def atomic_text(path: Path, text: str) -> str:
    return _atomic(path, lambda tmp: Path(tmp).write_text(text))


# -- components ----------------------------------------------------------------------------------
def save_component(rc: ReducedComponent, path, provenance: dict | None = None) -> str:
    """Write one reduced component as ``.npz`` (see the module text for the arrays)."""
    arrays = {"M": rc.M, "K": rc.K, "name": np.array(rc.name)}
    for cn, rows in rc.conn.items():
        arrays[f"conn_{cn}"] = rows
    keys = sorted(rc.dof_rows)
    for k in keys:
        arrays[dof_label(rc, *k)] = rc.dof_rows[k]
    arrays["dof_keys"] = np.array(keys, dtype=np.int64).reshape(-1, 2)
    arrays["dof_rows"] = (np.array([rc.dof_rows[k] for k in keys]).reshape(len(keys), rc.r))
    arrays["connection_nodes"] = np.array([[n, 0] for n in rc.node_names], dtype=np.int64)
    arrays["connection_names"] = np.array(list(rc.node_names.values()))
    if rc.rigid is not None:
        arrays["rigid"] = rc.rigid
    arrays["provenance"] = np.array(json.dumps(provenance or {}))
    return atomic_savez(Path(path), **arrays)


COMPONENT_ARRAYS = ("name", "M", "K", "dof_keys", "dof_rows", "connection_nodes",
                    "connection_names")


def _arrays(path) -> dict:
    """Every array of an ``.npz``, or an error naming the file (a truncated or foreign file)."""
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, EOFError, ValueError, KeyError, AttributeError, zipfile.BadZipFile) as e:
        raise ModelError(f"{path}: not a reduced component written by epa ({type(e).__name__}: "
                         f"{e})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):  # (a TypeError, exit 3)
        raise ModelError(f"{path}: not a reduced component written by epa (a single .npy "
                         "array, not an .npz archive of arrays)")
    if not z.files:  # (read as 'belongs to system None ... from different runs')
        raise ModelError(f"{path}: not a reduced component written by epa (an empty archive: "
                         "no arrays)")
    try:
        with z:
            return {k: z[k] for k in z.files}
    except (OSError, EOFError, ValueError, KeyError, AttributeError, zipfile.BadZipFile) as e:
        raise ModelError(f"{path}: not a reduced component written by epa ({type(e).__name__}: "
                         f"{e})") from None


def _real_array(path, key, a, shape) -> np.ndarray:
    """``a`` as a finite float array of ``shape`` (``None``: any length on that axis)."""
    if a.dtype.kind not in "fiu" or a.ndim != len(shape) or any(
            n is not None and m != n for m, n in zip(a.shape, shape, strict=True)):
        want = " x ".join("k" if n is None else str(n) for n in shape)
        raise ModelError(f"{path}: {key}: expected a real {want} array, got {a.dtype} "
                         f"{' x '.join(map(str, a.shape)) or 'scalar'}")
    a = a.astype(float)
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{path}: {key}: non-finite entries (NaN or inf)")
    return a


def _whole(path, key, a) -> np.ndarray:
    """``a`` of whole numbers (node IDs and DOF slots: 3.5 was read as node 3)."""
    if not np.array_equal(a, np.round(a)):
        bad = a[a != np.round(a)]
        raise ModelError(f"{path}: {key}: expected whole numbers (node IDs and DOF slots), got "
                         f"{bad.ravel()[0]!r}")
    return a


def _check_magnitude(path, M, K) -> None:
    """The largest entry of ``M`` (and of ``K``, unless it is 0: a rigid component) within
    :data:`reduction.eigen.SCALE_LIMITS`: beyond them the eigenproblem under- or overflows (K
    scaled by 1e200 was an internal error, M by 1e200 an error naming no file)."""
    from .eigen import SCALE_LIMITS

    lo, hi = SCALE_LIMITS
    for key, what, A in (("M", "mass", M), ("K", "stiffness", K)):
        top = float(np.abs(A).max(initial=0.0))
        if key == "K" and top == 0.0:
            continue
        if not lo <= top <= hi:
            raise ModelError(f"{path}: {key}: the {what}'s largest entry is {top:.3g}, outside "
                             f"[{lo:g}, {hi:g}]: its squares under- or overflow and no "
                             "frequency of the model would be right")


def _check_pencil(path, M, K) -> None:
    """The reduced ``M`` and ``K`` symmetric positive semidefinite (as ``V^T M V``, ``V^T K V``
    are; ``M`` singular only on a basis's massless directions,
    :func:`reduction.projection.orthonormalize`): else every frequency of the model would be
    wrong."""
    for key, A in (("M", M), ("K", K)):
        if np.abs(A - A.T).max(initial=0.0) > 1e-10 * np.abs(A).max(initial=0.0):
            raise ModelError(f"{path}: {key}: not symmetric")
    m = np.linalg.eigvalsh(M) if len(M) else np.ones(1)
    if not m[-1] > 0 or m[0] < -1e-10 * m[-1]:
        raise ModelError(f"{path}: M: not positive definite, nor semidefinite with massless "
                         f"directions (eigenvalue {m[0]:.3g}, the largest {m[-1]:.3g})")
    w = np.linalg.eigvalsh(K) if len(K) else np.zeros(0)
    if len(w) and w[0] < -1e-8 * max(abs(w[-1]), 1e-300):
        raise ModelError(f"{path}: K: not positive semidefinite (eigenvalue {w[0]:.3g}, the "
                         f"largest {w[-1]:.3g})")


def load_component(path) -> ReducedComponent:
    """Read a reduced component written by :func:`save_component`, every array checked."""
    z = _arrays(path)
    missing = [k for k in COMPONENT_ARRAYS if k not in z]
    if missing:
        raise ModelError(f"{path}: not a reduced component written by epa (no array "
                         f"{', '.join(missing)})")
    if z["name"].dtype.kind != "U" or z["name"].ndim != 0:
        raise ModelError(f"{path}: name: expected a string, got {z['name'].dtype} "
                         f"{z['name'].shape}")
    M = _real_array(path, "M", z["M"], (None, None))
    r = M.shape[0]
    M = _real_array(path, "M", M, (r, r))
    K = _real_array(path, "K", z["K"], (r, r))
    _check_magnitude(path, M, K)
    _check_pencil(path, M, K)
    conn = {k[5:]: _real_array(path, k, z[k], (6, r)) for k in z if k.startswith("conn_")}
    keys = _whole(path, "dof_keys", _real_array(path, "dof_keys", z["dof_keys"], (None, 2)))
    dof_rows = _real_array(path, "dof_rows", z["dof_rows"], (len(keys), r))
    nodes = _whole(path, "connection_nodes",
                   _real_array(path, "connection_nodes", z["connection_nodes"], (None, 2)))
    names = z["connection_names"]
    if names.size == 0 == len(nodes):  # no connections: numpy saved an empty float array
        names = np.zeros(0, dtype=str)
    if names.dtype.kind != "U" or names.shape != (len(nodes),) or set(names) != set(conn):
        raise ModelError(f"{path}: connection_names: expected the {len(conn)} connection "
                         f"names of its conn_ arrays ({', '.join(conn) or 'none'}), got "
                         f"{names.tolist()!r}")
    rows = {(int(n), int(s)): dof_rows[i] for i, (n, s) in enumerate(keys)}
    rigid = _real_array(path, "rigid", z["rigid"], (r, None)) if "rigid" in z else None
    if rigid is not None and rigid.shape[1] > 6:
        raise ModelError(f"{path}: rigid: {rigid.shape[1]} rigid motions (at most 6)")
    rc = ReducedComponent(str(z["name"]), M, K, conn, rows, None,
                          {int(n): str(s) for (n, _), s in zip(nodes, names, strict=True)},
                          rigid)
    _check_other_arrays(path, z, rc)
    return rc


def _check_other_arrays(path, z: dict, rc: ReducedComponent) -> None:
    """The arrays :func:`load_component` does not use (the ``dof_<where>_<dof>`` copies of the
    DOF rows, and any other number array) finite, each DOF row copy equal to its ``dof_rows``
    row: a NaN there was accepted without a word."""
    labels = {dof_label(rc, *k): row for k, row in rc.dof_rows.items()}
    for key, a in z.items():
        if key in ("M", "K", "rigid", "dof_rows") or key.startswith("conn_") \
                or a.dtype.kind not in "fiuc":
            continue
        if not np.all(np.isfinite(a)):
            raise ModelError(f"{path}: {key}: non-finite entries (NaN or inf)")
        if key in labels and (a.shape != labels[key].shape or not np.array_equal(a, labels[key])):
            raise ModelError(f"{path}: {key}: differs from its row of dof_rows (the same DOF row "
                             "is saved in both)")


def _provenance_of(path) -> dict:
    z = _arrays(path)
    try:
        prov = json.loads(str(z["provenance"])) if "provenance" in z else {}
    except RecursionError:
        raise ModelError(f"{path}: provenance: nested too deeply to read") from None
    except ValueError as e:
        raise ModelError(f"{path}: provenance: not JSON ({e})") from None
    if not isinstance(prov, dict):
        raise ModelError(f"{path}: provenance: expected a JSON object, got {prov!r}")
    return prov


# -- topology as JSON ----------------------------------------------------------------------------
def _signal_json(s: Signal) -> dict:
    return {"name": s.name, "terms": [{"component": t.component, "node": int(t.node),
                                       "slot": int(t.slot), "value": float(t.value)}
                                      for t in s.terms]}


def topology_json(t: Topology) -> dict:
    return {"name": t.name, "source": t.source,
            "components": {n: vars(c) for n, c in t.components.items()},
            "joints": [{"name": j.name, "a": list(j.a), "b": list(j.b),
                        "axis": np.asarray(j.axis, float).tolist(),
                        "articulation": j.articulation, "release": list(j.release),
                        "angle0": j.angle0} for j in t.joints],
            "inputs": [_signal_json(s) for s in t.inputs],
            "outputs": [_signal_json(s) for s in t.outputs]}


def topology_from_json(d: dict) -> Topology:
    sig = [[Signal(s["name"], [Term(**t) for t in s["terms"]]) for s in d[k]]
           for k in ("inputs", "outputs")]
    joints = [Joint(j["name"], tuple(j["a"]), tuple(j["b"]), np.asarray(j["axis"], float),
                    j["articulation"], tuple(j["release"]), float(j["angle0"]))
              for j in d["joints"]]
    return Topology(d["name"], {n: ComponentInfo(**c) for n, c in d["components"].items()},
                    joints, sig[0], sig[1], d.get("source", "<file>"))


# -- models --------------------------------------------------------------------------------------
def save_model(model: ReducedModel, directory, systems: dict | None = None,
               bases: bool = True) -> list[str]:
    """Write a model's folder (module text); ``systems`` maps a configuration label to a
    :class:`~reduction.model.ReducedSystem` whose state space is written too."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    prov = {**model.provenance, "method": model.method}
    files = []
    for name, rc in model.components.items():
        files.append(save_component(rc, d / f"{safe_name(name)}.npz", prov))
        if bases and rc.V is not None:
            files.append(_atomic(d / f"basis_{safe_name(name)}.npy",
                                 lambda tmp, V=rc.V: _save_npy(tmp, V)))
    for label, rs in (systems or {}).items():
        files.append(save_state_space(rs.state_space_arrays(),
                                      d / f"statespace_{safe_name(label)}.npz",
                                      prov))
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "method": model.method,
            "components": {n: f"{safe_name(n)}.npz" for n in model.components},
            "topology": topology_json(model.topology), "damping": model.damping.to_dict(),
            "rigid_ref": model.rigid_ref, "bases": model.bases, "provenance": prov,
            "checksums": {Path(f).name: sha256_of(Path(f)) for f in files
                          if not Path(f).name.startswith("statespace_")}}
    body = _json(meta)
    body["digest"] = _digest(body)
    files.append(atomic_text(d / "model.json", json.dumps(body, indent=1)))
    return files


def _digest(meta: dict) -> str:
    """sha256 of ``model.json``'s content (``digest`` left out), keys sorted."""
    import hashlib

    body = {k: v for k, v in meta.items() if k != "digest"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _check_unedited(meta_path: Path, meta: dict, read: list[Path]) -> None:
    """The files read (``read``) and ``model.json`` itself are as `epa reduce` wrote them: a
    hand edit that keeps a file well formed (K doubled, a joint's axis, an input's value) was
    read with exit 0 and changed the numbers. After every other check, so that a file broken
    in a way they name is named so. A model written before the checksums has none to check."""
    sums = meta.get("checksums")
    if sums is not None:
        if not isinstance(sums, dict):
            raise ModelError(f"{meta_path}: checksums: expected a table of file = sha256")
        for path in read:
            if path.name in sums and sums[path.name] != sha256_of(path):
                raise ModelError(f"{path}: changed after `epa reduce` wrote it (its sha256 is "
                                 f"not the one {meta_path} records): reduce again, or restore "
                                 "the file")
    if sums is not None and "digest" not in meta:
        # (a model with checksums was written with its digest: deleting it had switched the
        # check of model.json itself off, and an edited damping was exported, fuzz round 13)
        raise ModelError(f"{meta_path}: its digest is missing, though it records checksums "
                         "(epa reduce writes both): the file was edited; reduce again, or "
                         "restore it")
    if "digest" in meta and meta["digest"] != _digest(meta):
        raise ModelError(f"{meta_path}: changed after `epa reduce` wrote it (its content does "
                         "not match its digest): reduce again, or restore the file")


def _json(obj):
    return json_ready(obj)


def load_model(directory, bases: bool = False) -> ReducedModel:
    """Read a method folder written by :func:`save_model` (``bases``: the ``V_c`` too); every
    file is checked against the others, so that a corrupt one is an error naming it."""
    d = Path(directory)
    meta_path = d / "model.json"
    if not meta_path.is_file():
        raise ModelError(f"{d}: no model.json: not a reduced-model folder written by "
                         "`epa reduce` (a folder from an older version needs a new run)")
    try:
        meta = json.loads(meta_path.read_text(), object_pairs_hook=_unique_keys)
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format') if isinstance(meta, dict) else meta!r}"
                             f", expected {FORMAT!r}")
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"format_version {meta.get('format_version')!r}, this version "
                             f"reads {FORMAT_VERSION}")
        topo = topology_from_json(meta["topology"])
        files = meta["components"]
        if not isinstance(meta["method"], str) or not isinstance(files, dict) or not all(
                isinstance(f, str) and f == Path(f).name for f in files.values()):
            raise ValueError("method must be a string and components a table of name = "
                             "\"file.npz\" in this folder")
    except RecursionError:  # (exit 3)
        raise ModelError(f"{meta_path}: not a reduced model (its JSON is nested too deeply to "
                         "read)") from None
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise ModelError(f"{meta_path}: not a reduced model ({type(e).__name__}: {e})") \
            from None
    if meta["method"] not in METHODS:  # (printed as a method, exit 0)
        raise ModelError(f"{meta_path}: method {meta['method']!r}: not a reduction method of "
                         f"epa ({', '.join(METHODS)})")
    prov = meta.get("provenance", {})
    if not isinstance(prov, dict):
        raise ModelError(f"{meta_path}: provenance: expected a JSON object, got {prov!r}")
    if set(files) != set(topo.components):
        raise ModelError(f"{meta_path}: components {sorted(files)} differ from the topology's "
                         f"{sorted(topo.components)}")
    shared = {f: [n for n in files if files[n] == f] for f in files.values()}
    for f, names in shared.items():
        if len(names) > 1:
            raise ModelError(f"{meta_path}: components: {' and '.join(map(repr, names))} both "
                             f"name {f}: each component has a file of its own")
    comps, read = {}, []
    for name, fname in files.items():
        path = d / fname
        read.append(path)
        if not path.is_file():
            what = "is a folder, not a file" if path.is_dir() else \
                "is a symbolic link to nothing (a loop or a missing target)" \
                if path.is_symlink() else "is missing"
            raise ModelError(f"{meta_path}: component {name!r}: {path} {what}")
        _check_same_model(meta_path, prov, path, _provenance_of(path))
        comps[name] = load_component(path)
        _check_component(meta_path, path, name, topo.components[name], comps[name])
        basis = d / f"basis_{safe_name(name)}.npy"
        if bases and basis.is_file():
            comps[name].V = _load_basis(basis, comps[name].r)
            read.append(basis)
    _check_topology(meta_path, topo, comps)
    rigid_ref = meta.get("rigid_ref")
    if rigid_ref is not None and not (finite_number(rigid_ref) and rigid_ref > 0):
        raise ModelError(f"{meta_path}: rigid_ref must be a number > 0 or null, got "
                         f"{rigid_ref!r}")
    files = prov.get("files")
    if files is not None and not (isinstance(files, dict) and all(
            isinstance(k, str) and isinstance(v, str) for k, v in files.items())):
        raise ModelError(f"{meta_path}: provenance: files must be a table of file = sha256, got "
                         f"{files!r}")
    damping = parse_damping(meta.get("damping"), str(meta_path), "damping")
    _check_unedited(meta_path, meta, read)
    model = ReducedModel(meta["method"], comps, topo, damping, rigid_ref, prov,
                         meta.get("bases", {}))
    model.folder = str(d)
    return model


def _check_component(meta_path, path, name: str, info: ComponentInfo,
                     rc: ReducedComponent) -> None:
    """``rc`` (read from ``path``) is component ``name`` of ``model.json`` as its topology
    describes it: its own name, the flags of the right type, and a ``rigid`` array that agrees
    with them, of full rank, without strain energy and moving every connection node (a zeroed
    connection row tied nothing, and the model still had its rigid-body count)."""
    where = f"{meta_path}: topology: components.{name}"
    if rc.name != name:  # (blamed on an input term of model.json, or used under another name)
        raise ModelError(f"{path}: holds component {rc.name!r}, not {name!r} (the component "
                         f"{meta_path} names this file for)")
    if isinstance(info.bodies, bool) or not isinstance(info.bodies, int) or info.bodies < 1:
        raise ModelError(f"{where}: bodies must be a whole number >= 1, got {info.bodies!r}")
    for key in ("supported", "rigid"):
        if not isinstance(getattr(info, key), bool):
            raise ModelError(f"{where}: {key} must be true or false, got "
                             f"{getattr(info, key)!r}")
    if info.rigid and np.any(rc.K):
        raise ModelError(f"{where}: rigid = true, but {path}: K is not zero (a rigid component "
                         "has no stiffness)")
    y = rc.rigid
    if y is None:
        return
    k = y.shape[1]
    if info.bodies != 1:
        raise ModelError(f"{where}: bodies = {info.bodies}, but {path} holds the rigid motions "
                         "of one body (rigid)")
    if info.supported and k == 6:
        raise ModelError(f"{where}: supported = true, but {path}: rigid holds all six rigid "
                         "motions, as of a free component")
    if not info.supported and k != 6:
        raise ModelError(f"{path}: rigid: expected a real {rc.r} x 6 array (the six rigid "
                         f"motions of a free component), got {rc.r} x {k}")
    if not k:
        return
    Mr = y.T @ rc.M @ y
    # (scaled to a unit diagonal: a translation's mass is kg, a rotation's kg m^2, and in
    # um-kg-s the test refused a folder epa reduce had just written)
    d = np.sqrt(np.maximum(np.abs(np.diag(Mr)), 1e-300))
    w = np.linalg.eigvalsh(0.5 * (Mr + Mr.T) / np.outer(d, d))
    if not w[0] > 1e-10 * w[-1]:
        raise ModelError(f"{path}: rigid: its {k} rigid motions are not independent (their mass "
                         f"y^T M y is singular, eigenvalues {w[0]:.3g} .. {w[-1]:.3g})")
    Kr = y.T @ rc.K @ y
    top = float(np.abs(sla.eigvalsh(rc.K, rc.M)).max(initial=0.0))
    strain = float(np.abs(sla.eigvalsh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))).max())
    if strain > 1e-8 * top:
        raise ModelError(f"{path}: rigid: its motions are not rigid for K (omega^2 up to "
                         f"{strain:.3g}, the component's highest {top:.3g})")
    if k == 6:
        for cn, U in rc.conn.items():
            # (rows and columns to unit norm: a translation's units are not a rotation's)
            sv = np.linalg.svd(unit_rows(U @ unit_columns(y)), compute_uv=False)
            if not sv[-1] > 1e-10 * max(sv[0], 1e-300):
                raise ModelError(f"{path}: conn_{cn}: the connection row does not move with "
                                 "the component's rigid motions (rank "
                                 f"{int(np.sum(sv > 1e-10 * max(sv[0], 1e-300)))} of 6): a "
                                 "joint there would tie nothing")


def _unique_keys(pairs) -> dict:
    """A JSON object whose keys are all different (json kept the last of two, silently: a
    ``pa`` folder with a second ``"method": "cb"`` was read as Craig-Bampton)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} is given twice in one object")
        out[k] = v
    return out


def _load_basis(path, r: int) -> np.ndarray:
    try:
        # in memory, not mapped: a basis file edited after opening changed the mode shapes
        # silently, and one truncated killed the process (SIGBUS)
        V = np.load(path, allow_pickle=False)
    except (OSError, EOFError, ValueError) as e:
        raise ModelError(f"{path}: not a basis written by epa ({type(e).__name__}: {e})") \
            from None
    if V.ndim != 2 or V.shape[1] != r or V.dtype.kind != "f":
        raise ModelError(f"{path}: expected a real n x {r} basis (the component's reduced "
                         f"size), got {V.dtype} {' x '.join(map(str, V.shape))}")
    if not np.all(np.isfinite(V)):  # (export --format vtu wrote NaN mode shapes)
        raise ModelError(f"{path}: non-finite entries (NaN or inf)")
    zero = np.flatnonzero(~np.any(V, axis=0))
    if len(zero):  # (a zeroed basis wrote flat mode shapes to a VTU, exit 0)
        raise ModelError(f"{path}: {len(zero)} of its {r} columns are zero (first: column "
                         f"{int(zero[0])}): every reduced DOF has a shape, so the reduced mass "
                         "V^T M V is positive definite; the file is not the one epa wrote")
    return V


def _check_topology(meta_path, topo: Topology, comps: dict) -> None:
    """Every joint and signal of ``model.json`` names a connection or DOF row the components
    hold, with a real axis, releases and coefficients; names unique among the joints, the
    inputs and the outputs (two of one name: the second's numbers under the first's name)."""
    for kind, items in (("joint", topo.joints), ("input", topo.inputs),
                        ("output", topo.outputs)):
        seen = set()
        for i, x in enumerate(items, start=1):
            if not isinstance(x.name, str) or not x.name:
                raise ModelError(f"{meta_path}: topology: {kind} #{i}: name must be a non-empty "
                                 f"string, got {x.name!r}")
            if x.name in seen:
                raise ModelError(f"{meta_path}: topology: {kind} {x.name!r}: the name is used "
                                 f"twice ({kind} #{i} and an earlier one): names must be unique")
            seen.add(x.name)
    for j in topo.joints:
        item = f"joint {j.name!r}"
        for comp, conn in (j.a, j.b):
            if comp not in comps or conn not in comps[comp].conn:
                raise ModelError(f"{meta_path}: {item}: {comp}.{conn} is not a connection of "
                                 "the saved components")
        if tuple(j.a) == tuple(j.b):  # (it tied nothing: a component came loose, exit 0)
            raise ModelError(f"{meta_path}: {item}: a and b are both {'.'.join(j.a)}: a joint "
                             "ties two different connections")
        axis = np.asarray(j.axis)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not np.any(axis):
            raise ModelError(f"{meta_path}: {item}: axis must be 3 finite numbers, not all 0, "
                             f"got {axis.tolist()}")
        if any(isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < 6
               for x in j.release) or len(set(j.release)) != len(j.release):
            raise ModelError(f"{meta_path}: {item}: release must list distinct DOF slots "
                             f"0..5, got {list(j.release)}")
        if not (j.articulation is None or isinstance(j.articulation, str)) \
                or not np.isfinite(j.angle0):
            raise ModelError(f"{meta_path}: {item}: articulation must be a name or null and "
                             f"angle0 a finite number")
    for kind, signals in (("input", topo.inputs), ("output", topo.outputs)):
        for sig in signals:
            if not sig.terms:  # (its gains were 0 without a word)
                raise ModelError(f"{meta_path}: {kind} {sig.name!r}: has no terms (no DOF it "
                                 f"{'loads' if kind == 'input' else 'senses'})")
            for t in sig.terms:
                ok = t.component in comps and (t.node, t.slot) in comps[t.component].dof_rows \
                    and finite_number(t.value)
                if not ok:
                    raise ModelError(f"{meta_path}: {kind} {sig.name!r}: term {vars(t)} names "
                                     "no DOF row of the saved components or has no finite "
                                     "value")


def _check_same_model(meta_path, prov: dict, path, other: dict) -> None:
    for key in ("system", "hash", "method"):
        if other.get(key) != prov.get(key):
            raise ModelError(f"{path}: belongs to {key} {other.get(key)!r}, but {meta_path} is "
                             f"{key} {prov.get(key)!r}: the files come from different runs")
    # two runs of the same files and method differ in their settings or designs (a
    # component of a --projection clock=300 run in a default run's folder was used silently)
    for key in ("settings", "design_configurations"):
        a, b = (json.dumps(x.get(key), sort_keys=True) for x in (other, prov))
        if a != b:
            raise ModelError(f"{path}: its {key.replace('_', ' ')} differ from {meta_path}'s: "
                             "the files come from different runs of the system")


class ReducedModels(dict):
    """``{method: ReducedModel}`` whose missing method is a KeyError naming the methods held."""

    def __missing__(self, method):
        raise KeyError(f"no {method!r} model here (methods: {', '.join(self) or 'none'})")


def open_reduced(directory, bases: bool = False) -> dict[str, ReducedModel]:
    """The reduced models of a folder ``epa reduce --out DIR`` wrote: ``{method: ReducedModel}``.

    ``directory`` may also be one method's folder (``DIR/reduced/epa-component``).
    """
    if not isinstance(directory, (str, os.PathLike)):  # (open_reduced(3): a TypeError)
        raise ModelError(f"open_reduced: expected a folder (a path), got {directory!r}")
    d = Path(directory)
    if (d / "model.json").is_file():
        m = load_model(d, bases)
        return ReducedModels({m.method: m})
    root = d / "reduced"
    found = sorted(p for p in root.glob("*") if (p / "model.json").is_file()) \
        if root.is_dir() else []
    if not found:
        studies = [s.name for s in sorted(d.glob("*")) if (s / "reduced").is_dir()] \
            if d.is_dir() else []
        hint = f"; an `epa galileo --out` folder holds one per study: give {d / studies[0]}" \
            f" ({' or '.join(studies)})" if studies else ""
        raise ModelError(f"{d}: no reduced models here (expected {root}/<method>/model.json, as "
                         f"`epa reduce --out DIR` writes them){hint}")
    out = {}
    for p in found:
        m = load_model(p, bases)
        if m.method in out:  # the dict kept the last one: the other folder, silently unread
            raise ModelError(f"{p / 'model.json'}: method {m.method!r} is also the model of "
                             f"{out[m.method][1] / 'model.json'}: one method a folder")
        out[m.method] = (m, p)
    _check_one_run(d, out)
    return ReducedModels({k: m for k, (m, _) in out.items()})


def _check_one_run(d: Path, found: dict) -> None:
    """The method models of results folder ``d`` (``{method: (model, folder)}``) come from one
    run, the one its ``summary.json`` describes: the same system files (provenance ``hash``),
    settings and design configurations; a method the run reduced whose folder is missing is
    warned of. (Each folder was checked on its own: a ``reduced/pa`` copied from another run was
    evaluated beside the others with exit 0.)"""
    (_, (ref, ref_dir)), *rest = found.items()
    ref_json = ref_dir / "model.json"
    for _, (m, p) in rest:
        for key, what in (("system", "system"), ("hash", "system files"),
                          ("settings", "settings"),
                          ("design_configurations", "design configurations")):
            a, b = (json.dumps(x.provenance.get(key), sort_keys=True) for x in (m, ref))
            if a != b:
                raise ModelError(f"{p / 'model.json'}: from another run than {ref_json} (their "
                                 f"{what} differ): one folder holds the models of one "
                                 "`epa reduce` run")
    summary = d / "summary.json"
    if summary.is_file():
        try:
            s = json.loads(summary.read_text())
        except (OSError, ValueError) as e:
            raise ModelError(f"{summary}: not readable as JSON ({e})") from None
        if not isinstance(s, dict) or s.get("system") != ref.provenance.get("system") or \
                json.dumps(s.get("settings"), sort_keys=True) != \
                json.dumps(ref.provenance.get("settings"), sort_keys=True):
            raise ModelError(f"{summary}: describes another run than {ref_json} (its system or "
                             "settings differ): one folder holds the files of one "
                             "`epa reduce` run")
    methods = (ref.provenance.get("settings") or {}).get("methods")
    if isinstance(methods, list):
        foreign = sorted(set(found) - set(methods))
        if foreign:
            raise ModelError(f"{found[foreign[0]][1] / 'model.json'}: method {foreign[0]!r} is "
                             f"not one the run reduced ({', '.join(methods)})")
        missing = [k for k in methods if k not in found]
        if missing:
            warnings.warn(f"{d / 'reduced'}: no {', '.join(missing)} model "
                          f"({', '.join(str(d / 'reduced' / k / 'model.json') for k in missing)}"
                          f" missing), though the run reduced {', '.join(methods)}: the "
                          "others are read", stacklevel=3)


def saved_files(prov: dict) -> dict[Path, str] | None:
    """``{absolute path: sha256}`` of the files a model was reduced from (its provenance's
    ``files``, named as given then: relative to the ``working_folder`` the reduction ran in; for
    a model saved without it, the folder ``source_path`` less ``source`` gives). ``None`` where
    neither tells that folder."""
    files = prov.get("files") or {}
    base = prov.get("working_folder")
    if not isinstance(base, str):
        base = None
        src, path = prov.get("source"), prov.get("source_path")
        if isinstance(src, str) and isinstance(path, str):
            given, full = Path(src).parts, Path(path).parts
            if Path(src).is_absolute():
                base = "/"
            elif len(full) > len(given) and full[-len(given):] == given:
                base = str(Path(*full[:-len(given)]))
    if base is None:
        return None
    return {Path(os.path.normpath(Path(base) / k)): v for k, v in files.items()}


def _by_place(files: dict, folder: Path) -> dict[str, str]:
    """``files`` keyed by their paths relative to ``folder`` (the system file's): a system
    copied elsewhere whole keeps its keys, and two files of one name in two folders are two."""
    return {os.path.relpath(Path(k).resolve(), folder.resolve()): v for k, v in files.items()}


SYSTEM_FILE = "the system file"
"""The key of the system file itself in :func:`check_belongs`' comparison (its name may
differ)."""


def check_belongs(model: ReducedModel, system) -> None:
    """A clear error unless ``model`` was reduced from ``system`` as its files are now."""
    prov = model.provenance
    if "files" not in prov and system.files:  # (each file was listed as one that differs)
        where = f"{Path(model.folder) / 'model.json'}" if model.folder else \
            f"the {model.method} model"
        raise ModelError(f"{where}: provenance: has no file hashes (files), so it cannot be "
                         f"checked against {system.source}: reduce it again")
    placed = saved_files(prov)
    if placed is not None and isinstance(prov.get("source_path"), str):
        current = _by_place(file_hashes(system.files), Path(system.source).parent)
        saved = _by_place(placed, Path(prov["source_path"]).parent)
        # the system file itself by its content, whatever its name (a byte-identical copy of
        # it was 'files that differ: sys_copy.toml, system.toml': fuzz round 17)
        for files, own in ((current, Path(system.source).name),
                           (saved, Path(prov["source_path"]).name)):
            if own in files:
                files[SYSTEM_FILE] = files.pop(own)
    else:  # (a model that cannot tell its folder: by file name)
        current = {Path(k).name: v for k, v in file_hashes(system.files).items()}
        saved = {Path(k).name: v for k, v in prov.get("files", {}).items()}
    if model.provenance.get("system") != system.name or saved != current:
        changed = sorted(k for k in set(saved) | set(current) if saved.get(k) != current.get(k))
        raise ModelError(f"{system.source}: the {model.method} model was reduced from system "
                         f"{model.provenance.get('system')!r} ({model.provenance.get('source')})"
                         f", not from this one as it is now (files that differ: "
                         f"{', '.join(changed) or 'none'})")


def _check_system_of(model: ReducedModel, rs: ReducedSystem, where: str) -> None:
    """``rs`` is ``model`` at a configuration (write_op4 wrote one model's MRED beside another's
    MC<i> without a word)."""
    if getattr(rs, "model", None) is not model:
        raise ModelError(f"{where}(): the reduced system is not this {model.method} model's "
                         f"(it is {getattr(getattr(rs, 'model', None), 'method', rs)!r}'s): give "
                         "model.at(...) of the same model")


# -- state space and formats for other tools ------------------------------------------------------
def state_space(rs: ReducedSystem, outputs="displacement") -> NamedStateSpace:
    """The modal state space of a reduced system (:meth:`ReducedSystem.state_space`): a
    ``scipy.signal.StateSpace`` with signal names, configuration and damping."""
    return rs.state_space(outputs)


def _named(ss):
    """``ss`` with the attributes a :class:`NamedStateSpace` has (a plain scipy ``StateSpace``:
    inputs ``u0, u1, ...``, outputs ``y0, ...``, no configuration, damping or method)."""
    from types import SimpleNamespace

    if all(hasattr(ss, k) for k in ("input_names", "output_names", "config", "damping",
                                    "omega", "method")):
        return ss
    A, B, C, D = (np.atleast_2d(np.asarray(getattr(ss, k), float)) for k in "ABCD")
    return SimpleNamespace(A=A, B=B, C=C, D=D, input_names=[f"u{i}" for i in range(B.shape[1])],
                           output_names=[f"y{i}" for i in range(C.shape[0])], config={},
                           damping=None, omega=None, method="")


def save_state_space(ss: NamedStateSpace, path, provenance: dict | None = None) -> str:
    ss = _named(ss)
    return atomic_savez(Path(path), A=ss.A, B=ss.B, C=ss.C, D=ss.D,
                        omega=np.asarray(ss.omega if ss.omega is not None else []),
                        method=np.array(str(ss.method)),
                        input_names=np.array(ss.input_names), output_names=np.array(ss.output_names),
                        config=np.array(json.dumps(ss.config)),
                        damping=np.array(json.dumps(ss.damping)),
                        provenance=np.array(json.dumps(_json(provenance or {}))))


def _matlab_field(name: str) -> str:
    """A MATLAB struct field name for ``name``: letters, digits and ``_``, starting with a
    letter (``p_`` put before one that does not: ``2nd`` is ``p_2nd``), at most 63 characters
    (scipy leaves out, with a warning only, a field MATLAB would refuse)."""
    s = re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    return (s if s[:1].isalpha() else "p_" + s)[:63]


def _matlab_struct(config: dict, path) -> dict:
    """``config`` as a struct's fields (:func:`_matlab_field`), two names that would be one
    field an error naming both."""
    out, seen = {}, {}
    for k, v in config.items():
        f = _matlab_field(k)
        if f in seen:
            raise ModelError(f"{path}: the configuration parameters {seen[f]!r} and {k!r} "
                             f"would both be the MATLAB struct field {f!r} (config_json holds "
                             "the names; rename one of them)")
        seen[f], out[f] = k, float(v)
    return out


def write_mat(ss: NamedStateSpace, path, provenance: dict | None = None) -> str:
    """A MATLAB ``.mat`` (scipy.io): ``A, B, C, D``, ``input_names``, ``output_names`` (cell
    arrays of char), ``config`` (a struct: each parameter a field, :func:`_matlab_field`),
    ``config_json`` (the parameters under their own names), ``damping`` and ``provenance``
    (JSON text). In
    MATLAB: ``s = load(f); sys = ss(s.A, s.B, s.C, s.D, 'InputName', s.input_names,
    'OutputName', s.output_names)``."""
    import scipy.io

    ss = _named(ss)

    def cells(names):
        c = np.empty((len(names), 1), dtype=object)
        for i, n in enumerate(names):
            c[i, 0] = str(n)
        return c

    data = {"A": ss.A, "B": ss.B, "C": ss.C, "D": ss.D,
            "input_names": cells(ss.input_names), "output_names": cells(ss.output_names),
            "config": _matlab_struct(ss.config, path) or np.zeros((0, 0)),
            "config_json": json.dumps({str(k): float(v) for k, v in ss.config.items()}),
            "damping": json.dumps(ss.damping), "method": ss.method,
            "provenance": json.dumps(_json(provenance or {}))}
    return _atomic(Path(path), lambda tmp: scipy.io.savemat(tmp, data, do_compression=True,
                                                            oned_as="column"))


def write_op4(model: ReducedModel, rs: ReducedSystem, path) -> str:
    """The reduced matrices for Nastran as an ASCII OP4 (pyNastran): at the configuration,
    ``MRED``, ``KRED`` (s x s), ``GRED`` (s x a), ``HRED`` (m x s); each component's ``MC<i>``,
    ``KC<i>`` (r x r, in the model's component order). A sidecar ``<file>.json`` names the
    matrices, the signals and the configuration, and carries the provenance (OP4 has no text)."""
    from pyNastran.op2.result_objects.matrix import Matrix
    from pyNastran.op4.op4 import write_op4 as op4

    _check_system_of(model, rs, "write_op4")

    def mat(name, A, form):
        m = Matrix(name, form=form)
        m.data = fixed_width(np.asarray(A, float), f"{path}: OP4 matrix {name}")
        return m

    sym, rect = 6, 2  # Nastran matrix forms: symmetric, rectangular
    mats = {"MRED": mat("MRED", rs.M, sym), "KRED": mat("KRED", rs.K, sym),
            "GRED": mat("GRED", rs.G, rect), "HRED": mat("HRED", rs.H, rect)}
    names = {}
    for i, (name, rc) in enumerate(model.components.items(), start=1):
        mats[f"MC{i}"], mats[f"KC{i}"] = mat(f"MC{i}", rc.M, sym), mat(f"KC{i}", rc.K, sym)
        names[name] = [f"MC{i}", f"KC{i}"]
    path = Path(path)
    _atomic(path, lambda tmp: op4(tmp, mats, name_order=list(mats), is_binary=False))
    side = {"matrices": {"MRED": "reduced system mass at the configuration",
                         "KRED": "stiffness", "GRED": "input distribution (s x inputs)",
                         "HRED": "output rows (outputs x s)"},
            "components": names, "inputs": rs.input_names, "outputs": rs.output_names,
            "config": rs.config, "method": model.method, "provenance": model.provenance}
    atomic_text(Path(f"{path}.json"), json.dumps(_json(side), indent=1))
    return str(path)


def _basis_of(model: ReducedModel, name: str, n: int) -> np.ndarray:
    """Component ``name``'s basis ``V_c`` (``n`` x r), or an error saying why it is not at hand."""
    V = model.components[name].V
    where = f"{model.method} model of {model.topology.name!r}: component {name!r}"
    if V is None:
        raise missing_basis(model, name)
    if V.shape[0] != n:
        raise ModelError(f"{where}: its basis has {V.shape[0]} rows, the component {n} DOFs")
    return V


VTU_MODES = 12
"""Modes :func:`write_vtu` writes where none are asked for."""


def write_vtu(model: ReducedModel, rs: ReducedSystem, system, path, modes: int | None = None
              ) -> str:
    """Mode shapes at the configuration on the components' meshes, placed where the
    articulation puts them (:func:`reduction.system.placements`), for ParaView (meshio).

    Point data ``full_mode_<k>`` (the full-order system's flexible mode ``k``, translations in
    the system frame) and ``reduced_mode_<k>`` (the reduced model's, from the saved bases), each
    scaled to a largest translation component of 1 (warp by vector to see them); ``component``
    numbers the components. A sidecar ``<file>.json`` holds ``full_frequencies_hz``,
    ``reduced_frequencies_hz``, the configuration and the provenance (meshio writes no VTU field
    data).
    """
    import meshio

    _check_system_of(model, rs, "write_vtu")
    asked_for = modes is not None
    modes = VTU_MODES if modes is None else modes
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)) or modes < 1:
        raise ModelError(f"write_vtu(): modes must be a whole number >= 1, got {modes!r}")

    from . import eigen
    from .system import assemble, placements, rigid_modes

    asm = assemble(system, rs.config)
    nr = asm.expected_rigid
    if nr is None:  # (a supported component: its joints' mechanisms, 0 had been taken, and a
        # mode short written: "the full order has 11 flexible modes" for 29; fuzz round 22)
        exact = rigid_modes(system, asm)
        nr = 0 if exact is None else exact.shape[1]
    # (at most the pencil's finite modes, all of them where asked: n - 1 left the last out,
    # and the warning then said the model had no more; fuzz round 16)
    md = eigen.modes(asm.K, asm.M, min(nr + modes, eigen.mass_rank(asm.M)),
                     expected_rigid=asm.expected_rigid)
    k_full = md.Phi[:, md.n_rigid:][:, :modes]
    k_red = rs.P @ rs.modes[:, rs.rigid_body_modes:][:, :modes]
    if min(k_full.shape[1], k_red.shape[1]) < modes:
        import warnings

        asked = f"{modes} modes asked for" if asked_for else f"{modes} modes by default"
        warnings.warn(f"{path}: {asked}: the full order has {k_full.shape[1]} flexible modes "
                      f"and the reduced model {k_red.shape[1]}: those are written",
                      stacklevel=2)
    place = placements(system, rs.config)
    points, cells, comp_id, data = [], [], [], {"full": [], "reduced": []}
    offset = 0
    for ci, (name, c) in enumerate(system.components.items()):
        R, t = place[name]
        points.append(c.nodes @ R.T + t)
        for ctype, conn in c.cells or [("vertex", np.arange(len(c.nodes))[:, None])]:
            cells.append(meshio.CellBlock(ctype, np.asarray(conn) + offset))
        comp_id.append(np.full(len(c.nodes), ci))
        x_full = np.asarray(asm.P_c(name) @ k_full)
        x_red = _basis_of(model, name, c.n) @ k_red[rs.blocks[name]]
        for key, x in (("full", x_full), ("reduced", x_red)):
            u = np.asarray(c.T @ x).reshape(len(c.nodes), 6, -1)[:, :3]
            data[key].append(np.einsum("ij,njk->nik", R, u))
        offset += len(c.nodes)
    point_data = {"component": np.concatenate(comp_id).astype(float)}
    for key, blocks in data.items():
        U = np.concatenate(blocks)  # (N, 3, k)
        for k in range(min(modes, U.shape[2])):
            u = U[:, :, k]
            point_data[f"{key}_mode_{k + 1}"] = u / max(np.abs(u).max(), 1e-300)
    mesh = meshio.Mesh(np.vstack(points), cells, point_data=point_data)
    path = Path(path)
    _atomic(path, lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))
    side = {"full_frequencies_hz": md.frequencies_hz[md.n_rigid:][:modes],
            "reduced_frequencies_hz": rs.flexible_hz[:modes], "config": rs.config,
            "components": list(system.components), "method": model.method,
            "provenance": model.provenance}
    atomic_text(Path(f"{path}.json"), json.dumps(_json(side), indent=1))
    return str(path)
