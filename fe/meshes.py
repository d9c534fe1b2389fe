"""Mesh generators for the shapes a spacecraft needs, at any refinement.

Each returns a :class:`meshio.Mesh` whose ``cell_sets`` name the parts (so a generated mesh can be
written to a file and read back through a component TOML unchanged) and whose ``point_sets`` name
useful node sets (ends, edges, rings).
"""

from __future__ import annotations

import meshio
import numpy as np


def _mesh(points, cells, cell_set: str, point_sets=None) -> meshio.Mesh:
    cell_type, conn = cells
    m = meshio.Mesh(np.asarray(points, float), [(cell_type, np.asarray(conn, dtype=np.int64))])
    m.cell_sets = {cell_set: [np.arange(len(conn))]}
    m.point_sets = {k: np.asarray(v, dtype=np.int64) for k, v in (point_sets or {}).items()}
    return m


def beam_line(p0, p1, n: int, name: str = "beam") -> meshio.Mesh:
    """A straight beam from ``p0`` to ``p1`` in ``n`` 2-node elements; point sets ``start``, ``end``."""
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    pts = (1 - t) * np.asarray(p0, float) + t * np.asarray(p1, float)
    conn = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return _mesh(pts, ("line", conn), name, {"start": [0], "end": [n]})


def beam_arc(center, radius: float, angle0: float, angle1: float, n: int,
             normal=(0.0, 0.0, 1.0), name: str = "beam") -> meshio.Mesh:
    """A circular-arc beam (angles in radians, about ``normal`` through ``center``) in ``n`` elements."""
    nrm = np.asarray(normal, float)
    nrm = nrm / np.linalg.norm(nrm)
    e1 = np.cross(nrm, [1.0, 0, 0]) if abs(nrm[0]) < 0.9 else np.cross(nrm, [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(nrm, e1)
    th = np.linspace(angle0, angle1, n + 1)[:, None]
    pts = np.asarray(center, float) + radius * (np.cos(th) * e1 + np.sin(th) * e2)
    conn = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    return _mesh(pts, ("line", conn), name, {"start": [0], "end": [n]})


def merge(*meshes: meshio.Mesh, tol: float = 1e-9) -> meshio.Mesh:
    """Merge meshes into one, fusing coincident points, keeping every cell set and point set.

    Beams and shells share nodes this way: a beam ending on a shell node becomes one node.
    """
    pts = np.vstack([m.points[:, :3] if m.points.shape[1] >= 3 else
                     np.column_stack([m.points, np.zeros(len(m.points))]) for m in meshes])
    scale = max(float(np.ptp(pts, axis=0).max()), 1.0)
    key = np.round(pts / (tol * scale)).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first)  # keep points in first-seen order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new_index = rank[inverse]
    new_pts = pts[first[order]]
    cells, cell_sets, point_sets = [], {}, {}
    offset = 0
    block0 = 0
    for m in meshes:
        nb = len(m.cells)
        for blk in m.cells:
            cells.append((blk.type, new_index[offset + blk.data]))
        for name, per_block in m.cell_sets.items():
            entry = cell_sets.setdefault(name, None)
            if entry is None:
                cell_sets[name] = [np.zeros(0, dtype=np.int64) for _ in range(block0)]
            cell_sets[name].extend(np.asarray(a, dtype=np.int64) for a in per_block)
        for name in cell_sets:
            while len(cell_sets[name]) < block0 + nb:
                cell_sets[name].append(np.zeros(0, dtype=np.int64))
        for name, idx in m.point_sets.items():
            prev = point_sets.get(name, np.zeros(0, dtype=np.int64))
            point_sets[name] = np.union1d(prev, new_index[offset + np.asarray(idx, dtype=np.int64)])
        offset += len(m.points)
        block0 += nb
    out = meshio.Mesh(new_pts, cells)
    out.cell_sets = cell_sets
    out.point_sets = point_sets
    return out
