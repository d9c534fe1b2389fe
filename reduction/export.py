"""Reduced models for multibody codes and control design: ``.npz`` components and state space.

A reduced component file holds ``M``, ``K`` (r x r), one ``conn_<name>`` (6 x r) per connection
(that node's six DOFs in reduced coordinates, component frame), one ``dof_<where>_<dof>`` row per
DOF an input or output acts on, and ``dof_keys`` / ``dof_rows`` to reload them exactly.

The reduced system at an angle, with modal damping ``zeta`` on every flexible mode, is written in
modal state-space form, ``x = [q; q']``:

    A = [[0, I], [-Omega^2, -2 zeta Omega]],   B = [[0], [Z^T G]],   C = [[H Z, 0]],   D = 0
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

from .reassembly import ReducedComponent, dof_label


def _atomic_savez(path: Path, **arrays) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def save_component(rc: ReducedComponent, path) -> None:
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
    _atomic_savez(Path(path), **arrays)


def load_component(path) -> ReducedComponent:
    """Read a reduced component written by :func:`save_component`."""
    z = np.load(path, allow_pickle=False)
    conn = {k[5:]: z[k] for k in z.files if k.startswith("conn_")}
    rows = {tuple(int(v) for v in k): z["dof_rows"][i] for i, k in enumerate(z["dof_keys"])}
    names = {int(n): str(s) for (n, _), s in zip(z["connection_nodes"], z["connection_names"],
                                                 strict=True)}
    return ReducedComponent(str(z["name"]), z["M"], z["K"], conn, rows, None, names)


def state_space(rs, damping: float = 0.0025, rigid_tol: float | None = None):
    """Modal state-space model of a reduced system (:class:`ReducedSystem`): ``scipy.signal`` object.

    Modes with ``omega^2 < rigid_tol * max omega^2`` are rigid (``omega = 0``); by default the
    dense eigensolver's round-off, ``rigid_tol = 10 k eps``: the rigid-body modes come out at that
    level, and a fixed fraction of ``max omega^2`` would also zero the lowest flexible modes of a
    stiff reduced model (the one-angle projection's: ``max omega^2`` 1e8-1e9 above them).
    Returns ``(StateSpace, arrays)`` with the arrays ``A, B, C, D`` and the modal frequencies.
    """
    w, Z = sla.eigh(rs.K, rs.M)
    if rigid_tol is None:
        rigid_tol = 10 * len(w) * np.finfo(float).eps
    w = np.where(w < rigid_tol * max(w.max(), 1.0), 0.0, w)
    Om = np.sqrt(w)
    k = len(w)
    A = np.block([[np.zeros((k, k)), np.eye(k)], [-np.diag(w), -np.diag(2 * damping * Om)]])
    B = np.vstack([np.zeros((k, rs.G.shape[1])), Z.T @ rs.G])
    C = np.hstack([rs.H @ Z, np.zeros((rs.H.shape[0], k))])
    D = np.zeros((rs.H.shape[0], rs.G.shape[1]))
    return sig.StateSpace(A, B, C, D), {"A": A, "B": B, "C": C, "D": D, "omega": Om}


def export_method(directory, reduced: dict[str, ReducedComponent], systems: dict,
                  damping: float = 0.0025) -> list[str]:
    """Write every reduced component and the state-space model at each configuration.

    ``systems`` maps a configuration label (e.g. ``"clock=60"``) to a :class:`ReducedSystem`.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    files = []
    for name, rc in reduced.items():
        save_component(rc, d / f"{name}.npz")
        files.append(str(d / f"{name}.npz"))
    for label, rs in systems.items():
        _, arr = state_space(rs, damping)
        _atomic_savez(d / f"statespace_{label}.npz", **arr)
        files.append(str(d / f"statespace_{label}.npz"))
    return files
