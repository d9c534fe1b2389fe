"""Element arrays -> CSR.

Element groups on whole nodes (six slots a node: frames, shells, lumped masses and springs) are
summed as 6 x 6 node blocks (one sort over ``E nn^2`` block keys, BSR -> CSR); any other group
(solids' global blocks, translational-only masses) goes into one COO triplet list converted once.
No Python loop over elements.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def _node_blocked(dofs: np.ndarray) -> bool:
    """True if every row of ``dofs`` is whole nodes, ``6 node + (0..5)`` (frames, shells, masses)."""
    E, k = dofs.shape
    if k % 6 or E == 0:
        return False
    d = dofs.reshape(E, k // 6, 6)
    return bool(np.all(d[:, :, :1] % 6 == 0) and np.all(d - d[:, :, :1] == np.arange(6)))


def _assemble_blocks(items, n_nodes: int):
    """Sum node-blocked element matrices as 6 x 6 node blocks: BSR -> CSR, explicit zeros dropped.

    ``items``: ``[(nodes (E, nn), A (E, 6nn, 6nn)), ...]``. Sorting ``E nn^2`` block keys instead
    of ``36 E nn^2`` scalar triplets is what makes million-DOF assembly fast.
    """
    keys, data = [], []
    for nodes, A in items:
        E, nn = nodes.shape
        a, b = np.meshgrid(np.arange(nn), np.arange(nn), indexing="ij")
        key = (nodes[:, a.ravel()] * n_nodes + nodes[:, b.ravel()]).ravel()  # row node, col node
        order = np.argsort(key, kind="stable")
        e = order // (nn * nn)
        p = order % (nn * nn)
        blocks = A.reshape(E, nn, 6, nn, 6)[e, a.ravel()[p], :, b.ravel()[p], :]  # (P, 6, 6)
        key = key[order]
        start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        keys.append(key[start])
        data.append(np.add.reduceat(blocks, start, axis=0) if len(start) < len(key) else blocks)
    key, blocks = np.concatenate(keys), np.concatenate(data)
    if len(items) > 1:  # merge the groups' blocks
        order = np.argsort(key, kind="stable")
        key, blocks = key[order], blocks[order]
        start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        key, blocks = key[start], np.add.reduceat(blocks, start, axis=0)
    row, col = np.divmod(key, n_nodes)
    indptr = np.searchsorted(row, np.arange(n_nodes + 1))
    A = sp.bsr_matrix((blocks, col, indptr), shape=(6 * n_nodes, 6 * n_nodes)).tocsr()
    A.eliminate_zeros()
    return A


def assemble_coo(groups, n: int):
    """Assemble ``[(dofs (E,k), Ke (E,k,k) | None, Me (E,k,k) | None), ...]`` into CSR ``K``, ``M``.

    A group ``("coo", dofs, (rows, cols, vals) | None, (rows, cols, vals) | None)`` adds global
    sparse blocks already mapped to raw indices. Groups whose DOFs are whole nodes (six slots
    each, the frame, shell and lumped elements) are summed as 6 x 6 node blocks; the others as
    one list of COO triplets; the two parts are added. Exact zeros are not stored.

    Returns ``K``, ``M`` (n x n CSR) and the sorted array of DOFs touched by any element.
    """
    parts = {"K": ([], [], []), "M": ([], [], [])}
    blocked = {"K": [], "M": []}
    touched = []
    for group in groups:
        if isinstance(group[0], str):  # global sparse blocks already in raw numbering
            _, dofs, Kb, Mb = group
            touched.append(dofs)
            for key, blk in (("K", Kb), ("M", Mb)):
                if blk is not None:
                    for lst, arr in zip(parts[key], blk, strict=True):
                        lst.append(arr)
            continue
        dofs, Ke, Me = group
        touched.append(dofs.ravel())
        if n % 6 == 0 and _node_blocked(dofs):
            for key, A in (("K", Ke), ("M", Me)):
                if A is not None:
                    blocked[key].append((dofs[:, ::6] // 6, A))
            continue
        k = dofs.shape[1]
        r = np.repeat(dofs, k, axis=1).ravel()  # row index of entry (i, j) is dofs[i]
        c = np.tile(dofs, (1, k)).ravel()
        for key, A in (("K", Ke), ("M", Me)):
            if A is None:
                continue
            v = A.reshape(len(dofs), k * k).ravel()
            nz = v != 0.0
            parts[key][0].append(r[nz])
            parts[key][1].append(c[nz])
            parts[key][2].append(v[nz])
    out = []
    for key in ("K", "M"):
        rr, cc, vv = parts[key]
        A = None
        if rr:
            A = sp.coo_matrix((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))),
                              shape=(n, n)).tocsr()
            A.sum_duplicates()
        if blocked[key]:
            B = _assemble_blocks(blocked[key], n // 6)
            A = B if A is None else (A + B).tocsr()
        out.append(sp.csr_matrix((n, n)) if A is None else A)
    touched = np.unique(np.concatenate(touched)) if touched else np.zeros(0, np.int64)
    return out[0], out[1], touched


def element_dofs(conn, slots=range(6)) -> np.ndarray:
    """Raw DOF indices (E, nnode*len(slots)) of elements with node connectivity ``conn`` (E, nnode)."""
    conn = np.asarray(conn, dtype=np.int64)
    slots = np.asarray(list(slots), dtype=np.int64)
    return (6 * conn[:, :, None] + slots[None, None, :]).reshape(len(conn), -1)
