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


# -- shell surfaces ------------------------------------------------------------------------
def _axis_frame(axis) -> np.ndarray:
    """Rows ``(e1, e2, a)``: a right-handed frame whose third axis is ``axis`` ('x'/'y'/'z'/vector)."""
    if isinstance(axis, str):
        key = axis.strip().lower()
        if key not in ("x", "y", "z"):
            raise ValueError(f"axis must be 'x', 'y', 'z' or a 3-vector, got {axis!r}")
        a = np.eye(3)["xyz".index(key)]
    else:
        a = np.asarray(axis, float)
        if a.shape != (3,) or not np.linalg.norm(a) > 0:
            raise ValueError(f"axis must be 'x', 'y', 'z' or a non-zero 3-vector, got {axis!r}")
        a = a / np.linalg.norm(a)
    # e1: the global axis after a in the cycle x -> y -> z (so axis z gives e1 = x, e2 = y)
    ref = np.roll(np.eye(3), -1, axis=0)[int(np.argmax(np.abs(a)))]
    e1 = ref - (ref @ a) * a
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(a, e1), a])


def _grid_quads(n_u: int, n_v: int, periodic_u: bool = False) -> np.ndarray:
    """Quads of a (n_u [+1]) x (n_v + 1) structured grid, node ``i + n_pu j``, counter-clockwise."""
    n_pu = n_u if periodic_u else n_u + 1
    i, j = np.meshgrid(np.arange(n_u), np.arange(n_v), indexing="ij")
    i, j = i.ravel(), j.ravel()
    i1 = (i + 1) % n_pu
    return np.column_stack([i + n_pu * j, i1 + n_pu * j, i1 + n_pu * (j + 1), i + n_pu * (j + 1)])


def _cells(quads: np.ndarray, cell: str):
    """``("quad", quads)`` or each quad split along its 1-3 diagonal into two triangles."""
    if cell == "quad":
        return "quad", quads
    if cell == "triangle":
        return "triangle", np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    raise ValueError(f"cell must be 'quad' or 'triangle', got {cell!r}")


def _check_counts(**counts) -> None:
    for k, v in counts.items():
        if int(v) != v or v < 1:
            raise ValueError(f"{k} must be a positive integer, got {v!r}")


def plate(a: float, b: float, nx: int, ny: int, origin=(0.0, 0.0, 0.0), name: str = "plate",
          cell: str = "quad") -> meshio.Mesh:
    """A flat ``a x b`` rectangle in the x-y plane from ``origin``, ``nx x ny`` cells.

    Point sets ``xmin``, ``xmax``, ``ymin``, ``ymax`` (edges), ``boundary`` and ``corners``.
    """
    _check_counts(nx=nx, ny=ny)
    x, y = np.meshgrid(np.linspace(0, a, nx + 1), np.linspace(0, b, ny + 1), indexing="xy")
    pts = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]) + np.asarray(origin, float)
    ids = np.arange(x.size).reshape(ny + 1, nx + 1)
    sets = {"xmin": ids[:, 0], "xmax": ids[:, -1], "ymin": ids[0], "ymax": ids[-1],
            "corners": ids[[0, 0, -1, -1], [0, -1, -1, 0]]}
    sets["boundary"] = np.unique(np.concatenate([sets[k] for k in ("xmin", "xmax", "ymin", "ymax")]))
    return _mesh(pts, _cells(_grid_quads(nx, ny), cell), name, sets)


def _revolution(radii, heights, n_circ: int, axis, origin, name: str, cell: str,
                sets_by_ring: dict) -> meshio.Mesh:
    """Surface of revolution through rings ``(radii[j], heights[j])`` with ``n_circ`` nodes each.

    A ring of radius 0 at either end collapses to one node joined by a fan of triangles, so that
    there is never a degenerate quad. ``sets_by_ring`` maps point-set names to ring indices.
    """
    _check_counts(n_circ=n_circ)
    if n_circ < 3:
        raise ValueError(f"n_circ must be >= 3, got {n_circ}")
    radii, heights = np.asarray(radii, float), np.asarray(heights, float)
    F = _axis_frame(axis)
    th = 2 * np.pi * np.arange(n_circ) / n_circ
    apex0, apex1 = radii[0] == 0.0, radii[-1] == 0.0
    inner = slice(1 if apex0 else 0, len(radii) - 1 if apex1 else len(radii))
    r, z = radii[inner], heights[inner]
    local = np.stack([np.outer(r, np.cos(th)), np.outer(r, np.sin(th)),
                      np.repeat(z[:, None], n_circ, axis=1)], axis=-1).reshape(-1, 3)
    n_rings = len(r)
    pts = [local]
    quads = _grid_quads(n_circ, n_rings - 1, periodic_u=True) + (1 if apex0 else 0)
    types, blocks = [], []
    if n_rings > 1:
        ctype, conn = _cells(quads, cell)
        types.append(ctype)
        blocks.append(conn)
    ring_nodes = [(1 if apex0 else 0) + n_circ * k + np.arange(n_circ) for k in range(n_rings)]
    tris = []
    if apex0:
        pts.insert(0, [[0.0, 0.0, heights[0]]])
        ring = ring_nodes[0]
        tris.append(np.column_stack([np.zeros(n_circ, np.int64), np.roll(ring, -1), ring]))
        ring_nodes.insert(0, np.array([0]))
    if apex1:
        tip = (1 if apex0 else 0) + n_circ * n_rings
        pts.append([[0.0, 0.0, heights[-1]]])
        ring = ring_nodes[-1]
        tris.append(np.column_stack([np.full(n_circ, tip), ring, np.roll(ring, -1)]))
        ring_nodes.append(np.array([tip]))
    pts = np.vstack(pts) @ F + np.asarray(origin, float)
    conn_all = blocks + tris
    if cell == "triangle" or not blocks:
        conn_all = [np.vstack(conn_all)]
        types = ["triangle"]
    elif tris:
        types.append("triangle")
        conn_all = [blocks[0], np.vstack(tris)]
    m = meshio.Mesh(pts, list(zip(types, conn_all, strict=True)))
    m.cell_sets = {name: [np.arange(len(c)) for c in conn_all]}
    m.point_sets = {k: np.asarray(ring_nodes[v], np.int64) for k, v in sets_by_ring.items()}
    return m


def cylinder(radius: float, length: float, n_circ: int, n_len: int, axis="z",
             origin=(0.0, 0.0, 0.0), name: str = "cylinder", cell: str = "quad") -> meshio.Mesh:
    """An open circular cylinder: ``n_circ`` cells round, ``n_len`` along ``axis`` from ``origin``.

    Point sets ``bottom`` (the ring at ``origin``) and ``top`` (at ``origin + length axis``).
    """
    _check_counts(n_len=n_len)
    return cone(radius, radius, length, n_circ, n_len, axis, origin, name, cell)


def cone(r0: float, r1: float, length: float, n_circ: int, n_len: int, axis="z",
         origin=(0.0, 0.0, 0.0), name: str = "cone", cell: str = "quad") -> meshio.Mesh:
    """A conical frustum from radius ``r0`` at ``origin`` to ``r1`` at ``origin + length axis``.

    A zero radius is an apex (one node, a fan of triangles). Point sets ``bottom``, ``top``.
    """
    _check_counts(n_len=n_len)
    if min(r0, r1) < 0 or max(r0, r1) <= 0 or length <= 0:
        raise ValueError(f"cone needs radii >= 0 (not both 0) and length > 0, got r0={r0}, "
                         f"r1={r1}, length={length}")
    s = np.linspace(0.0, 1.0, n_len + 1)
    return _revolution(r0 + (r1 - r0) * s, length * s, n_circ, axis, origin, name, cell,
                       {"bottom": 0, "top": n_len})


def dish(radius: float, n_rings: int, n_circ: int, *, focal_length: float | None = None,
         depth: float | None = None, axis="z", origin=(0.0, 0.0, 0.0), name: str = "dish",
         cell: str = "quad") -> meshio.Mesh:
    """A paraboloid dish ``z = r^2 / (4 f)`` of rim ``radius``, vertex at ``origin``, opening along
    ``axis``. Give ``focal_length`` ``f`` or ``depth`` (``= radius^2 / (4 f)``).

    ``n_rings`` cells from the vertex to the rim (equal radial steps); the vertex is one node joined
    to the first ring by triangles. Point sets ``center`` (the vertex) and ``rim``.
    """
    _check_counts(n_rings=n_rings)
    if (focal_length is None) == (depth is None):
        raise ValueError("dish needs exactly one of focal_length or depth")
    f = focal_length if focal_length is not None else radius**2 / (4.0 * depth)
    if not f > 0 or not radius > 0:
        raise ValueError(f"dish needs radius > 0 and focal length > 0, got {radius}, {f}")
    r = radius * np.linspace(0.0, 1.0, n_rings + 1)
    return _revolution(r, r**2 / (4.0 * f), n_circ, axis, origin, name, cell,
                       {"center": 0, "rim": n_rings})


def box(a: float, b: float, c: float, n, origin=(0.0, 0.0, 0.0), name: str = "box",
        cell: str = "quad") -> meshio.Mesh:
    """The closed surface of an ``a x b x c`` box from ``origin``, quads facing outwards.

    ``n``: cells along the longest side (the others get as many as keep cells near square), or
    three counts ``(na, nb, nc)``. Point sets ``xmin`` .. ``zmax`` (the six faces).
    """
    dims = np.array([a, b, c], float)
    if np.any(dims <= 0):
        raise ValueError(f"box sides must be > 0, got {dims.tolist()}")
    if np.ndim(n) == 0:
        _check_counts(n=n)
        counts = np.maximum(1, np.round(n * dims / dims.max())).astype(int)
    else:
        counts = np.asarray(n, int)
        _check_counts(na=counts[0], nb=counts[1], nc=counts[2])
    o = np.asarray(origin, float)
    faces = []
    for k in range(3):  # faces normal to axis k: the other two axes (i, j) with i x j = +e_k
        i, j = (k + 1) % 3, (k + 2) % 3
        for side in (0, 1):
            u, v = np.meshgrid(np.linspace(0, dims[i], counts[i] + 1),
                               np.linspace(0, dims[j], counts[j] + 1), indexing="ij")
            p = np.zeros((u.size, 3))
            p[:, i], p[:, j], p[:, k] = u.ravel("F"), v.ravel("F"), side * dims[k]
            q = _grid_quads(counts[i], counts[j])
            faces.append((p + o, q if side else q[:, ::-1], f"{'xyz'[k]}{('min', 'max')[side]}"))
    pts = np.vstack([f[0] for f in faces])
    key = np.round((pts - o) / (1e-9 * dims.max())).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new = rank[inv.ravel()]
    offsets = np.cumsum([0] + [len(f[0]) for f in faces])
    quads = np.vstack([new[q + off] for (_, q, _), off in zip(faces, offsets, strict=False)])
    sets = {s: np.unique(new[off + np.arange(len(p))])
            for (p, _, s), off in zip(faces, offsets, strict=False)}
    return _mesh(pts[first[order]], _cells(quads, cell), name, sets)
