"""Element arrays -> one COO -> CSR.

All element groups of a component are concatenated into a single COO triplet list and converted
once, so assembly cost is one sort over all entries (no Python loop over elements).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def assemble_coo(groups, n: int):
    """Assemble ``[(dofs (E,k), Ke (E,k,k) | None, Me (E,k,k) | None), ...]`` into CSR ``K``, ``M``.

    A group ``("coo", dofs, (rows, cols, vals) | None, (rows, cols, vals) | None)`` adds global
    sparse blocks already mapped to raw indices.

    Returns ``K``, ``M`` (n x n CSR) and the sorted array of DOFs touched by any element.
    """
    parts = {"K": ([], [], []), "M": ([], [], [])}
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
        k = dofs.shape[1]
        r = np.repeat(dofs, k, axis=1).ravel()  # row index of entry (i, j) is dofs[i]
        c = np.tile(dofs, (1, k)).ravel()
        touched.append(dofs.ravel())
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
        if rr:
            A = sp.coo_matrix((np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))),
                              shape=(n, n)).tocsr()
        else:
            A = sp.csr_matrix((n, n))
        out.append(A)
    touched = np.unique(np.concatenate(touched)) if touched else np.zeros(0, np.int64)
    return out[0], out[1], touched


def element_dofs(conn, slots=range(6)) -> np.ndarray:
    """Raw DOF indices (E, nnode*len(slots)) of elements with node connectivity ``conn`` (E, nnode)."""
    conn = np.asarray(conn, dtype=np.int64)
    slots = np.asarray(list(slots), dtype=np.int64)
    return (6 * conn[:, :, None] + slots[None, None, :]).reshape(len(conn), -1)
