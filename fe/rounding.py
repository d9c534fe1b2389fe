"""The rounding of matrices read from text, and the rigid-body null space it breaks.

A stiffness matrix exported as text carries the digits of its format: Nastran's punch of a
DMIG in large field keeps 10 significant digits (11 for a positive entry), a single-precision
export 7 or 8. Each entry is then off by up to ``delta_ij = 5 10^-d |K_ij|`` (``d`` its digits),
and the rigid-body motions ``r`` of a free component, an exact null space of the model's
``K``, are one of the file's ``K`` only to that rounding:

    |(K r)_i| <= sum_j delta_ij |r_j|    (the rounding bound)

That residual gives each rigid-body mode an ``omega^2`` of about ``delta |r|^T |K| |r| / m``:
the free 4-element beam of fuzz round 20, punched by Nastran's layout, had its six rigid
modes at 0.0025-0.019 Hz ("0 rigid-body modes where 6 were expected"), with 7 digits at an
``omega^2`` of -0.56 ("not positive semidefinite"), and a system of it was refused.

:func:`null_motions` tells such a residual from a real restraint: every row's ``|K r|``
within the rounding's reach (its bound, and six standard deviations of its noise), each
entry's uncertainty ``w_ij`` (:func:`entry_uncertainty`) the rounding of its digits, half the
difference from its transpose where the file gives both, and the exporter's own round-off.
A motion ``K`` resists beyond that (a spring to ground, a support) is left alone.

:func:`restore_null_space` then makes the rigid-body motions an exact null space again, by
a change of ``K`` node block by node block (each node's symmetric residual on its own
diagonal block, the skew rest carried along the couplings by one sparse Laplacian solve on
the node graph): a change at the rounding's level that no coupling outside ``K``'s node
pattern receives. A model whose nodes have fewer than six DOFs (a solid's grids, a beam on
a solid) is restored by the same balance with the couplings' blocks found by conjugate
gradients on the node graph (:func:`_solid_edges`, :func:`_general_edges`). The file's
flexible modes are then what they were, its rigid-body modes exact, as those of the model it
was exported from.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from .component import rigid_motion

FULL_DIGITS = 13
"""Entries that need more digits than this are taken as exact doubles (their rounding,
``5e-14``, is below anything the checks resolve; the digit count is exact only to ~13)."""
MIN_DIGITS = 6
"""The fewest digits that mark entries as rounded reals (module text, :func:`entry_uncertainty`)."""
BOUND_MARGIN = 2.0
"""A rigid-body motion is a null vector of ``K`` to its rounding when every row's ``|K r|`` is
within this factor of its rounding limit (:func:`null_motions`; a CD frame's rotation mixes
entries, so their rounding is not quite the basic entries')."""


def entry_digits(values) -> np.ndarray:
    """The fewest significant decimal digits (1..``FULL_DIGITS``) that give each value exactly,
    ``FULL_DIGITS + 1`` where none does (a double in full)."""
    x = np.abs(np.asarray(values, float))
    out = np.full(x.shape, FULL_DIGITS + 1, np.int64)
    nz = x > 0
    out[~nz] = 1
    e = np.floor(np.log10(x[nz]))
    m = x[nz] / 10.0**e  # the mantissa in [1, 10) (to an ulp)
    todo = np.ones(len(m), bool)
    found = np.full(len(m), FULL_DIGITS + 1, np.int64)
    for d in range(1, FULL_DIGITS + 1):
        s = m[todo] * 10.0 ** (d - 1)
        hit = np.abs(s - np.round(s)) <= 1e-15 * 10.0**d * 8  # a few ulps of s
        idx = np.flatnonzero(todo)[hit]
        found[idx] = d
        todo[idx] = False
        if not todo.any():
            break
    out[nz] = found
    return out


def entry_uncertainty(K, raw=None) -> tuple[sp.csr_matrix, float]:
    """``(W, rounding)``: ``w_ij``, the uncertainty of each entry of symmetric CSR ``K`` (same
    pattern), and the file's own relative rounding (0 for doubles given in full, symmetric).

    ``w_ij`` is the largest of

    * the rounding ``5 10^-D |K_ij|`` of the format's digits ``D``: the most any entry of that
      sign needs (a fixed-width field gives a negative number one digit fewer, and a trailing
      zero is not printed), where some entry needs at least :data:`MIN_DIGITS` (else the
      entries are short decimals, taken as exact: ``[[1100, -100], [-100, 100]]`` is a spring
      to ground, not a rounded free pair); ``2^-24 |K_ij|`` where every entry is a
      single-precision number;
    * half the difference from its transpose in ``raw`` (the matrix as read, before it was
      made symmetric);
    * the exporter's own round-off ``16 eps sqrt(|K_ii K_jj|)``: a "zero" its assembly left
      by cancellation is +-1e-8 beside diagonals of 1e8 and 5e9 (the Galileo rotor), and the
      rounding relative to itself says nothing of that.
    """
    K = sp.csr_matrix(K)
    v = K.data
    d = entry_digits(v)
    rel = np.zeros(len(v))
    if len(v) and MIN_DIGITS <= int(d.max()) <= FULL_DIGITS and _rounded_reals(v, d):
        top = {s: int(d[m].max()) if m.any() else 0 for s, m in ((1, v > 0), (-1, v < 0))}
        rel[v > 0] = 5.0 * 10.0 ** -max(top[1], top[-1])
        rel[v < 0] = 5.0 * 10.0 ** -max(top[-1], top[1] - 1)
    if len(v) and d.max() > 8 and np.array_equal(v.astype(np.float32).astype(float), v):
        rel = np.maximum(rel, 2.0**-24)
    Kc = K.tocoo()  # (in the CSR order of K.data)
    dg = np.abs(K.diagonal())
    scale = np.sqrt(dg[Kc.row] * dg[Kc.col])
    w = np.maximum(rel * np.abs(v), 16 * np.finfo(float).eps * scale)
    rounding = float(rel.max(initial=0.0))
    if raw is not None:
        raw = sp.csr_matrix(raw)
        E = (0.5 * abs(raw - raw.T)).tocsr()
        asym = np.asarray(E[Kc.row, Kc.col]).ravel()
        w = np.maximum(w, asym)
        rounding = max(rounding, float(np.max(asym / np.where(scale > 0, scale, 1.0),
                                               initial=0.0)))
    return sp.csr_matrix((w, K.indices, K.indptr), shape=K.shape), rounding


def _rounded_reals(v, d) -> bool:
    """Entries that read as reals rounded to their digits, not as exact numbers: not every
    one an integer (``1234567`` beside ``1.0``, a hand-written spring to ground, is exact: its
    spring had been "restored" away, fuzz round 21), and at least half of them at the most
    digits any needs, or one fewer (a rounded export fills its digits; ``100``, ``200`` and
    one ``100.0001`` are short decimals)."""
    if np.all(v == np.round(v)) and np.abs(v).max() < 2.0**53:
        return False
    top = int(d.max())
    return bool(np.mean(d >= top - 1) >= 0.5)


def rigid_columns(labels, node_xyz, node_index, K) -> tuple[np.ndarray, np.ndarray]:
    """The six rigid-body motions of each connected part of ``K``'s graph on the rows
    ``labels`` (node ID, dof 1..6), about each part's centroid: ``(R, part)``, ``R`` (n, 6p)
    with a part's columns zero off its rows."""
    xyz = np.asarray(node_xyz, float)
    node = np.asarray(node_index)
    raw = 6 * node + np.asarray(labels)[:, 1] - 1
    # parts by nodes: a beam's DOFs alone fall into four graphs (axial, torsion, two bendings)
    Kc = sp.csr_matrix(K).tocoo()
    G = sp.csr_matrix((np.ones(Kc.nnz), (node[Kc.row], node[Kc.col])), shape=(len(xyz),) * 2)
    n_parts, node_part = csgraph.connected_components(G, directed=False)
    used_parts = np.unique(node_part[node])
    cols = []
    for p in used_parts:
        rows = np.flatnonzero(node_part[node] == p)
        used = np.unique(node[rows])
        R = rigid_motion(xyz, xyz[used].mean(axis=0))[raw[rows]]
        full = np.zeros((len(raw), 6))
        full[rows] = R
        cols.append(full)
    return np.hstack(cols), np.repeat(np.arange(len(used_parts)), 6)


def _residual_limits(K, W, R) -> tuple[np.ndarray, np.ndarray]:
    """``(F, limit)``, both ``(n, k)``: the residuals ``K R`` of the motions ``R`` and what the
    rounding ``W`` of ``K``'s entries can make of them, row by row: ``BOUND_MARGIN`` times the
    smaller of the rounding's bound ``sum_j w_ij |r_j|`` and six of its standard deviations
    ``sqrt(sum_j w_ij^2 r_j^2 / 3)`` (errors uniform within ``w_ij``), and the product's own
    round-off."""
    F = np.asarray(K @ R)
    Wa = abs(W)
    bound = Wa @ np.abs(R)
    sigma = np.sqrt((Wa.multiply(Wa)) @ (R * R) / 3.0)
    floor = 8 * np.finfo(float).eps * (abs(K) @ np.abs(R))
    return F, BOUND_MARGIN * np.minimum(bound, 6.0 * sigma) + floor


def null_motions(K, W, R) -> tuple[np.ndarray, float]:
    """Which columns of ``R`` are null vectors of ``K`` to its rounding, and the largest ratio
    of a residual to its limit (over those).

    Row ``i``'s residual ``|(K r)_i|`` must lie within its limit (:func:`_residual_limits`):
    a spring to ground that the noise of a row's rounding could not have made is a spring.
    """
    F, limit = _residual_limits(K, W, R)
    F = np.abs(F)
    ratio = np.where(F > 0, F / np.maximum(limit, 1e-300), 0.0)
    worst = ratio.max(axis=0) if len(R) else np.zeros(R.shape[1])
    keep = worst <= 1.0
    return keep, float(worst[keep].max(initial=0.0))


def motion_split(K, W, R) -> tuple[np.ndarray | None, np.ndarray]:
    """Where some of a part's six rigid-body motions ``R`` (n x 6) are restrained (a spring to
    ground): ``(free, restrained)``, the combinations of them that are not restrained, each a
    null vector of ``K`` to its rounding (:func:`null_motions`; ``None`` where none is), and
    the others, both orthonormal ``(6, r)``. The residuals over each row's rounding limit (the
    largest of the six motions' in that row), ``A = (K R) / limit``, have ``|A v|^2 <= 1`` on
    the free combinations ``v``: the eigenvectors of ``A^T A`` at most 1. (Row by row with
    each combination's own limits the test is stricter than for a motion alone: a combination
    moves some rows less than any of its motions.)"""
    F, limit = _residual_limits(K, W, R)
    lim = limit.max(axis=1)
    rows = lim > 0
    A = F[rows] / lim[rows, None]
    g, U = np.linalg.eigh(A.T @ A)
    free = U[:, g <= 1.0]
    return (free if free.shape[1] else None), U[:, g > 1.0]


def _node_blocks(shape, blocks) -> sp.csr_matrix:
    """The symmetric sparse matrix of ``shape`` with each ``(rows, S)`` of ``blocks`` a dense
    block ``S`` on ``rows`` x ``rows``."""
    blocks = list(blocks)
    I = [np.repeat(rows, len(rows)) for rows, _ in blocks]
    J = [np.tile(rows, len(rows)) for rows, _ in blocks]
    V = [S.ravel() for _, S in blocks]
    return sp.csr_matrix((np.concatenate(V), (np.concatenate(I), np.concatenate(J))),
                         shape=shape)


def ground_springs(K, W, R, node_index, restrained=None):
    """The springs to ground of ``K``, node by node, where its rigid motions ``R`` are
    restrained beyond the rounding (:func:`null_motions`): on the rows of each node whose
    residuals exceed their rounding limits, the symmetric block ``K_g = sym(F_p R_p^+)`` that
    gives those residuals ``F_p = (K R)_p`` (a spring to ground acts on its node's DOFs
    alone); a sparse ``n x n`` matrix, or ``None`` where no row exceeds.

    ``K - K_g`` then has the six motions as a null space to its rounding, and restoring that
    and adding ``K_g`` back changes ``K`` by the restoration alone, the spring as the file
    gives it. (Restoring only the combinations a spring leaves free took them from the
    residuals, which know them to the rounding's share of the restrained rows: a spring of
    7e-6 of a beam's axial stiffness at 8 digits had its mode 4.6e-3 off and the flexible ones
    10 times the file's own error, fuzz round 22.)"""
    F, lim = _residual_limits(K, W, R)
    over = np.flatnonzero((np.abs(F) > lim).any(axis=1))
    if not len(over):
        return None
    node = np.asarray(node_index)
    # (the node's rows beyond the rounding only: a block over all six smeared its least
    # squares' round-off onto the rotation rows, whose limits are 0 for a translation)
    rows_of = [over[node[over] == p] for p in np.unique(node[over])]
    if restrained is not None and restrained.shape[1]:
        # the restrained combinations' residuals alone (:func:`motion_split`): the free
        # ones' are the rounding's, left for the restoration (a spring on a translation and
        # a rotation of one node, or on all six, had been left to the rounding or restored
        # as the noisy residuals gave its free motions: fuzz round 23)
        FU, RU, lim_u = F @ restrained, R @ restrained, lim.max(axis=1)
        return _node_blocks(K.shape, (
            (rows, _symmetric_fit(FU[rows], RU[rows], lim_u[rows],
                                  np.asarray(K[rows][:, rows].toarray() != 0)))
            for rows in rows_of))

    def block(rows):
        Kg = F[rows] @ np.linalg.pinv(R[rows])
        # its directions beyond the rounding's reach only (the rest is the rounding's, and a
        # negative "spring" there made the restored K indefinite)
        lam, E = np.linalg.eigh(0.5 * (Kg + Kg.T))
        big = lam > lim[rows].max()
        return (E[:, big] * lam[big]) @ E[:, big].T

    return _node_blocks(K.shape, ((rows, block(rows)) for rows in rows_of))


def _symmetric_fit(FU, RU, lim, pattern) -> np.ndarray:
    """The symmetric ``S`` (k x k) on ``K``'s own ``pattern`` of those rows nearest ``S RU =
    FU``, each row weighed by its rounding limit ``lim`` (a translation's row and a rotation's
    differ by orders: a plain fit made symmetric had put a translation's noise on a rotation's
    row, 30 times its limit; an entry K does not have had put a residual where the rounding
    allows none)."""
    k = RU.shape[0]
    iu = tuple(a[pattern[np.triu_indices(k)]] for a in np.triu_indices(k))
    w = 1.0 / np.maximum(lim, 1e-12 * max(float(lim.max()), 1e-300))
    A = np.zeros((k * RU.shape[1], len(iu[0])))
    for c, (a, b) in enumerate(zip(*iu, strict=True)):
        E = np.zeros((k, k))
        E[a, b] = E[b, a] = 1.0
        A[:, c] = (w[:, None] * (E @ RU)).ravel()
    x = np.linalg.lstsq(A, (w[:, None] * FU).ravel(), rcond=None)[0]
    S = np.zeros((k, k))
    S[iu] = x
    return S + np.triu(S, 1).T


def restore_null_space(K, labels, node_index, node_xyz, motions=None):
    """``K + dK`` with the six rigid-body motions of every part an exact null space, and
    ``max |dK_ij| / sqrt(K_ii K_jj)``; ``(None, reason)`` where that cannot be done.

    ``dK`` is symmetric and lies within the blocks of the node pairs ``K`` couples. Where
    every node has six DOFs, :func:`_restore_six_dof` (one Laplacian solve on the node
    graph); where every node has T1, T2, T3 alone (a solid's grids), :func:`_restore_solid`
    (two conjugate-gradient solves on the node graph); any other mix of nodes (shells or
    beams on solids, a node of one or two DOFs), :func:`_restore_general`. All three solve,
    node by node, ``sum_q dK_pq R_q = -F_p`` (``F = K R``, ``R_p`` the rows of node ``p`` of
    the rigid motions) with the node's own symmetric residual on its diagonal block
    (:func:`_diagonal_blocks`) and the rest, the skew part ``skew(R_p^T F_p)`` that sums to
    ``skew(R^T K R) = 0`` over a part, carried along the couplings.
    """
    K = sp.csr_matrix(K)
    node = np.asarray(node_index)
    slot = np.asarray(labels)[:, 1] - 1
    used, local = np.unique(node, return_inverse=True)
    count = np.bincount(local, minlength=len(used))
    if np.all(count == 6):
        return _restore_six_dof(K, node, slot, used, local, node_xyz, motions)
    if motions is not None:
        return None, "some rigid-body motion is restrained, and the others are restored " \
            "only where every node has six DOFs"
    dg = K.diagonal()
    rows = np.diff(K.indptr) > 0
    idle = dg <= 0
    if np.any(idle & (abs(K) @ np.ones(K.shape[0]) > 0)):
        return None, "a DOF with a zero diagonal that is coupled to others"
    live = np.flatnonzero(~idle & rows)
    if not len(live):
        return None, "no DOF with stiffness"
    Ka = K[live][:, live].tocsr()
    nodes = _NodeBlocks(Ka, node[live], slot[live], node_xyz)
    solid = np.all(nodes.count == 3) and np.all(nodes.slot < 3)
    dK = sp.csr_matrix(Ka.shape)
    blocks = nodes
    for _ in range(2):  # a second pass takes up what the iterations' tolerance left
        off = _solid_edges(blocks) if solid else _general_edges(blocks)
        if off is None:
            return None, "the solve along the couplings did not converge"
        dK = dK + off + _diagonal_blocks(blocks, off)
        Kc = sp.csr_matrix(Ka + dK)
        off_by = nodes.residual(Kc)
        if off_by <= 2e-15:
            break
        blocks = _NodeBlocks(Kc, node[live], slot[live], node_xyz)
    if off_by > 1e-14:
        return None, f"|K r| is left at {off_by:.2g} of |K| |r| (not round-off)"
    full = sp.csr_matrix((np.ones(len(live)), (live, np.arange(len(live)))),
                         shape=(K.shape[0], len(live)))
    dK = sp.csr_matrix(full @ dK @ full.T)
    dK = 0.5 * (dK + dK.T)
    dc = dK.tocoo()
    scale = np.sqrt(np.abs(dg[dc.row] * dg[dc.col]))
    change = float(np.max(np.abs(dc.data) / np.where(scale > 0, scale, 1.0), initial=0.0))
    return sp.csr_matrix(K + dK), change


def _restore_six_dof(K, node, slot, used, local, node_xyz, motions=None):
    """Every node with six DOFs (``R_p`` the 6 x 6 rigid motions at node ``p``, invertible):
    the condition ``sum_q dK_pq R_q = -F_p``, ``F = K R``, is ``sum_q Y_pq = -H_p`` in
    ``Y_pq = R_p^T dK_pq R_q``, ``H_p = R_p^T F_p``; ``dK`` symmetric is ``Y_pp`` symmetric and
    ``Y_qp = Y_pq^T``. So the node's symmetric part is its own diagonal block's,
    ``Y_pp = -sym H_p``, and its skew part (15 numbers) flows to the others along the
    couplings: ``Y_pq = c_pq (phi_p - phi_q)`` (skew, ``c_pq = ||K_pq||``, so that a flow
    goes where the stiffness is) with the weighted graph Laplacian

        sum_q c_pq (phi_p - phi_q) = -skew H_p,

    solvable because ``sum_p skew H_p = skew(R^T K R) = 0``: one sparse factorisation of a
    node-sized matrix, one node of each part held. ``dK`` fills each coupled node pair's
    6 x 6 block and nothing else.

    ``motions`` (6 x r, orthonormal combinations of the six about the nodes' centroid): only
    those are restored, a restrained one (a spring to ground) left as it is. In the motions
    ``R U``, ``U = [motions, rest]``, the target ``G_p`` of ``sum_q Y_pq`` is ``-H_p`` on the
    restored columns, its mirror on their rows beside the others (so that their skew parts
    cancel node by node) and 0 elsewhere: ``sum_p skew G_p`` is again 0, and the restrained
    motions' residual changes by the rounding only.
    """
    nn = len(used)
    perm = np.empty(6 * nn, np.int64)
    perm[6 * local + slot] = np.arange(len(node))  # node-block order: row 6p + slot
    Kb = K[perm][:, perm].tocsr()
    xyz = np.asarray(node_xyz, float)[used]
    R = rigid_motion(xyz, xyz.mean(axis=0)).reshape(nn, 6, 6)  # R_p: (slot, motion)
    if motions is not None:
        U = np.linalg.svd(np.asarray(motions, float), full_matrices=True)[0]
        r = np.asarray(motions).shape[1]
        R = R @ U  # (the restored combinations first)
    F = (Kb @ R.reshape(6 * nn, 6)).reshape(nn, 6, 6)
    H = np.einsum("psa,psb->pab", R, F)
    if motions is not None:  # the target G = -H_effective (module text): H on the restored
        G = np.zeros_like(H)  # columns, mirrored on their rows, 0 between the others
        G[:, :, :r] = H[:, :, :r]
        G[:, :r, r:] = H[:, r:, :r].transpose(0, 2, 1)
        H = G
    Rinv = np.linalg.inv(R)
    # the couplings' weights and the Laplacian
    C = Kb.tocoo()
    p_, q_ = C.row // 6, C.col // 6
    off = p_ != q_
    Cw = sp.csr_matrix((C.data[off] ** 2, (p_[off], q_[off])), shape=(nn, nn))
    Cw.data = np.sqrt(Cw.data)
    Cw = 0.5 * (Cw + Cw.T)
    Lg = sp.diags(np.asarray(Cw.sum(axis=1)).ravel()) - Cw
    _, part = csgraph.connected_components(Cw, directed=False)
    held = np.unique(part, return_index=True)[1]  # one node a part
    free = np.ones(nn, bool)
    free[held] = False
    D = sp.diags(free.astype(float))
    Lh = (D @ Lg @ D + sp.diags((~free).astype(float))).tocsc()
    S = 0.5 * (H - H.transpose(0, 2, 1))
    rhs = -S.reshape(nn, 36) * free[:, None]
    phi = spla.splu(Lh).solve(rhs).reshape(nn, 6, 6)
    phi = 0.5 * (phi - phi.transpose(0, 2, 1))
    Ce = Cw.tocoo()
    Z = Ce.data[:, None, None] * (phi[Ce.row] - phi[Ce.col])
    Y = -0.5 * (H + H.transpose(0, 2, 1))
    B_edge = np.einsum("pia,pab,pbj->pij", Rinv[Ce.row].transpose(0, 2, 1), Z, Rinv[Ce.col])
    B_node = np.einsum("pia,pab,pbj->pij", Rinv.transpose(0, 2, 1), Y, Rinv)
    ii, jj = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    rows = np.concatenate([(6 * Ce.row[:, None, None] + ii).ravel(),
                           (6 * np.arange(nn)[:, None, None] + ii).ravel()])
    cols = np.concatenate([(6 * Ce.col[:, None, None] + jj).ravel(),
                           (6 * np.arange(nn)[:, None, None] + jj).ravel()])
    dK = sp.csr_matrix((np.concatenate([B_edge.ravel(), B_node.ravel()]), (rows, cols)),
                       shape=Kb.shape)
    dK = 0.5 * (dK + dK.T)
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(perm))
    dK = dK[inv][:, inv].tocsr()
    dg = np.abs(K.diagonal())
    dc = dK.tocoo()
    scale = np.sqrt(dg[dc.row] * dg[dc.col])
    change = float(np.max(np.abs(dc.data) / np.where(scale > 0, scale, 1.0), initial=0.0))
    return sp.csr_matrix(K + dK), change


class _NodeBlocks:
    """A stiffness matrix seen node by node, for :func:`restore_null_space`: each DOF's node
    ``p`` (0..nn-1) and slot, the coupled node pairs and their weights ``c_pq`` (the RMS entry
    of ``D^-1/2 K D^-1/2`` in the pair's block, ``D = diag K``), the parts of the node graph,
    and the rigid motions ``R`` (one row a DOF) about each part's centroid in the
    coordinates ``(t, L theta)``, ``L`` the part's RMS radius, so that every column is of
    order one; ``F = K R``."""

    def __init__(self, K, node, slot, node_xyz):
        self.K = K
        self.used, self.p = np.unique(node, return_inverse=True)
        self.s = np.asarray(slot)
        self.nn, self.m = len(self.used), len(self.p)
        self.count = np.bincount(self.p, minlength=self.nn)
        self.slot = self.s
        dg = K.diagonal()
        self.d = np.sqrt(dg)
        self.delta = np.sqrt(np.bincount(self.p, dg, self.nn) / self.count)
        C = K.tocoo()
        pr, qc = self.p[C.row], self.p[C.col]
        off = pr != qc
        rel = (C.data[off] / (self.d[C.row[off]] * self.d[C.col[off]])) ** 2
        Cw = sp.csr_matrix((rel, (pr[off], qc[off])), shape=(self.nn,) * 2)
        Cw.data = np.sqrt(Cw.data / (self.count[Cw.tocoo().row] * self.count[Cw.indices]))
        Cw = sp.csr_matrix(0.5 * (Cw + Cw.T))
        Cw.eliminate_zeros()
        self.Cw = Cw
        self.n_parts, self.part = csgraph.connected_components(Cw, directed=False)
        xyz = np.asarray(node_xyz, float)[self.used]
        size = np.bincount(self.part, minlength=self.n_parts)
        centre = np.stack([np.bincount(self.part, xyz[:, k], self.n_parts) for k in range(3)],
                          axis=1) / size[:, None]
        rms = np.bincount(self.part, ((xyz - centre[self.part]) ** 2).sum(axis=1),
                          self.n_parts) / size
        self.L = np.sqrt(np.where(rms > 0, rms, 1.0))[self.part]  # a node's part's length
        self.X = (xyz - centre[self.part]) / self.L[:, None]
        R = rigid_motion(self.X).reshape(self.nn, 6, 6)[self.p, self.s]
        R[self.s >= 3] /= self.L[self.p[self.s >= 3], None]
        self.R = R
        self.F = K @ R
        U = sp.triu(Cw, 1).tocoo()
        self.ea, self.eb, self.ce = U.row, U.col, U.data
        ne = len(self.ea)
        e = np.arange(ne)
        self.Bi = sp.csr_matrix((np.r_[np.ones(ne), -np.ones(ne)], (np.r_[e, e],
                                 np.r_[self.ea, self.eb])), shape=(ne, self.nn))
        self.BiT = sp.csr_matrix(self.Bi.T)
        self.Ai = sp.csr_matrix(abs(self.BiT))
        scale = (abs(K) @ np.abs(R)).max(axis=0)
        self.rho = float(np.max(np.abs(self.F).max(axis=0) / np.where(scale > 0, scale, 1.0)))

    def tolerance(self) -> float:
        """The relative residual a solve needs to leave ``|K R|`` at ~1e-17 of ``|K| |R|``."""
        return float(np.clip(1e-17 / max(self.rho, 1e-300), 1e-14, 1e-6))

    def residual(self, Knew) -> float:
        """``max |Knew r| / max |Knew| |r|`` over the rigid motions ``r``."""
        scale = (abs(Knew) @ np.abs(self.R)).max(axis=0)
        return float(np.max(np.abs(Knew @ self.R).max(axis=0) /
                            np.where(scale > 0, scale, 1.0)))

    def laplacian(self, weight):
        """The factorised graph Laplacian of edge weights ``weight``, one node of each part
        held (a preconditioner: ``solve(r)`` is zero on the held nodes)."""
        nn = self.nn
        W = sp.csr_matrix((np.r_[weight, weight], (np.r_[self.ea, self.eb],
                           np.r_[self.eb, self.ea])), shape=(nn, nn))
        Lg = sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W
        free = np.ones(nn, bool)
        free[np.unique(self.part, return_index=True)[1]] = False
        D = sp.diags(free.astype(float))
        lu = spla.splu(sp.csc_matrix(D @ Lg @ D + sp.diags((~free).astype(float))),
                       permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        return lambda r: lu.solve(r * free[:, None]) * free[:, None]

    def part_projector(self, Z):
        """``v -> v - Z c`` with ``c`` per part the least-squares coefficients: the projection
        off the span of ``Z`` (nn, k, f), node-wise basis vectors of each part's null space."""
        nz = Z.shape[1]
        ZZ = np.zeros((self.n_parts, nz, nz))
        np.add.at(ZZ, self.part, Z @ Z.transpose(0, 2, 1))
        Zi = np.linalg.pinv(ZZ)

        def project(v):
            c = np.zeros((self.n_parts, nz))
            np.add.at(c, self.part, np.einsum("pkf,pf->pk", Z, v))
            c = np.einsum("qkl,ql->qk", Zi, c)
            return v - np.einsum("pk,pkf->pf", c[self.part], Z)

        return project


def _pcg(apply, precond, b, rtol, maxiter=2000, stall=25):
    """Preconditioned conjugate gradients on arrays of any shape; the best iterate, its
    relative residual and the iterations (it stops at ``rtol``, or when ``stall``
    iterations bring no new best: the floor of the round-off of ``b``)."""
    x = np.zeros_like(b)
    bn = np.linalg.norm(b)
    if bn == 0:
        return x, 0.0, 0
    r = b.copy()
    z = precond(r)
    pv = z.copy()
    rz = np.vdot(r, z)
    best, best_x, best_it = np.inf, x, 0
    for it in range(maxiter):
        q = apply(pv)
        pq = np.vdot(pv, q)
        if not pq > 0:
            break
        a = rz / pq
        x = x + a * pv
        r = r - a * q
        rn = np.linalg.norm(r) / bn
        if rn < best:
            best, best_x, best_it = rn, x, it
        if rn <= rtol or it - best_it > stall:
            break
        z = precond(r)
        rz2 = np.vdot(r, z)
        pv = z + (rz2 / rz) * pv
        rz = rz2
    return best_x, float(best), it + 1


def _cross(v):
    """``[v]x`` (..., 3, 3): ``[v]x u = v x u``."""
    Z = np.zeros(v.shape[:-1] + (3, 3))
    Z[..., 0, 1], Z[..., 0, 2] = -v[..., 2], v[..., 1]
    Z[..., 1, 0], Z[..., 1, 2] = v[..., 2], -v[..., 0]
    Z[..., 2, 0], Z[..., 2, 1] = -v[..., 1], v[..., 0]
    return Z


def _axial(M):
    """``v`` with ``skew M = [v]x``."""
    return 0.5 * np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                           M[..., 1, 0] - M[..., 0, 1]], axis=-1)


def _sym(M):
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def _edge_blocks(b, E, index):
    """The symmetric ``m x m`` matrix with block ``E_e`` at (node ``ea``, node ``eb``) of each
    edge and its transpose at (``eb``, ``ea``); ``index[p, k]`` the DOF of node ``p``'s
    ``k``-th row of ``E``."""
    na, nb = E.shape[1], E.shape[2]
    ia = index[b.ea][:, :, None].repeat(nb, axis=2)
    ib = index[b.eb][:, None, :].repeat(na, axis=1)
    ok = (ia >= 0) & (ib >= 0)
    v = E[ok]
    return sp.csr_matrix((np.r_[v, v], (np.r_[ia[ok], ib[ok]], np.r_[ib[ok], ia[ok]])),
                         shape=(b.m, b.m))


def _solid_edges(b):
    """The node pairs' blocks ``dK_pq`` (p != q) where every node has T1, T2, T3 alone.

    In the frame of node ``p`` (``d_pq = x_q - x_p``, ``R_q = [I, -[d_pq]x]``) the condition
    ``sum_q dK_pq R_q = -F_p`` is, its diagonal block aside (:func:`_diagonal_blocks`),

        skew sum_{q != p} E_pq = -skew F^t_p,    sum_{q != p} E_pq [d_pq]x = G_p,

    ``E_pq = dK_pq``, ``G_p = F^t_p [x_p]x + F^r_p``. Each block splits into its skew part
    ``[psi_pq]x`` and its symmetric part ``S_pq``; ``[psi]x [d]x = d psi^T - (psi . d) I`` and
    ``tr S [d]x = 0``. So

    1. ``psi`` alone meets the skew sums and the traces: ``sum_q psi_pq = alpha_p`` (a flow:
       ``psi_qp = -psi_pq``) and ``sum_q psi_pq . d_pq = beta_p`` (a source: the same at both
       ends); minimum norm, ``psi_pq = w_pq (lam_p - lam_q + (mu_p + mu_q) d_pq)``, conjugate
       gradients on (lam, mu) preconditioned by the graph Laplacian for lam;
    2. ``S`` meets the traceless rest, ``sum_q S_pq [d_pq]x = G_p - sum_q [psi_pq]x [d_pq]x``
       (a flow: ``S_qp [d_qp]x = -S_pq [d_pq]x``); minimum norm,
       ``S_pq = -w_pq sym((M_p - M_q) [d_pq]x)``, conjugate gradients on ``M``
       preconditioned by the graph Laplacian of weights ``w_pq |d_pq|^2``.

    Each is solvable where the whole is (the dependences of step 2 are those of the whole
    less step 1's), each a node-graph problem with 4 and 9 unknowns a node; the weights
    ``w_pq = c_pq delta_p^2 delta_q^2`` (``delta_p^2`` the node's mean diagonal) put the
    change where the stiffness is. ``None`` if a solve does not converge.
    """
    nn = b.nn
    index = np.full((nn, 3), -1)
    index[b.p, b.s] = np.arange(b.m)
    F = b.F[index]  # (nn, 3, 6)
    Ft, Fr = F[:, :, :3], F[:, :, 3:]
    G = Ft @ _cross(b.X) + Fr
    alpha = -_axial(Ft)
    beta = -0.5 * np.trace(G, axis1=1, axis2=2)
    ea, eb = b.ea, b.eb
    de = b.X[eb] - b.X[ea]
    om = b.ce * b.delta[ea] ** 2 * b.delta[eb] ** 2
    w = 0.5 * om
    tol = b.tolerance()
    # step 1
    def psi_of(z):
        return w[:, None] * (b.Bi @ z[:, :3] + (b.Ai.T @ z[:, 3])[:, None] * de)

    def n1(z):
        psi = psi_of(z)
        return np.column_stack([b.BiT @ psi, b.Ai @ np.einsum("ek,ek->e", psi, de)])

    Z1 = np.zeros((nn, 4, 4))
    Z1[:, 0, 0] = Z1[:, 1, 1] = Z1[:, 2, 2] = 1.0
    Z1[:, 3, :3], Z1[:, 3, 3] = 2 * b.X, 1.0  # lam = 2 x, mu = 1: psi = 0
    proj1 = b.part_projector(Z1)
    lap1 = b.laplacian(w)
    dmu = b.Ai @ (w * (de * de).sum(axis=1))
    dmu = np.where(dmu > 0, dmu, 1.0)

    def pre1(r):
        r = proj1(r)
        return proj1(np.column_stack([lap1(r[:, :3]), r[:, 3] / dmu]))

    z, res1, _ = _pcg(n1, pre1, proj1(np.column_stack([alpha, beta])), tol)
    psi = psi_of(z)
    # step 2
    Dx = _cross(de)
    G2 = G - (b.Ai @ (_cross(psi) @ Dx).reshape(-1, 9)).reshape(nn, 3, 3)
    eye = np.eye(3).ravel()

    def traceless(M):
        return M - (M[:, [0, 4, 8]].sum(axis=1) / 3)[:, None] * eye

    Z2 = np.zeros((nn, 12, 9))
    Z2[:, np.arange(9), np.arange(9)] = 1.0
    for k in range(3):
        Z2[:, 9 + k, 3 * k:3 * k + 3] = b.X  # M = e_k x^T: S = 0
    Z2 = np.stack([traceless(Z2[:, k]) for k in range(12)], axis=1)
    proj2 = b.part_projector(Z2)

    def s_of(M):
        return -om[:, None, None] * _sym((b.Bi @ M).reshape(-1, 3, 3) @ Dx)

    def n2(M):
        return b.BiT @ (s_of(M) @ Dx).reshape(-1, 9)

    lap2 = b.laplacian(om * (de * de).sum(axis=1))

    def pre2(r):
        return proj2(traceless(lap2(proj2(r))))

    M, res2, _ = _pcg(n2, pre2, proj2(traceless(G2.reshape(nn, 9))), tol)
    if not (res1 <= 1e3 * tol and res2 <= 1e3 * tol):
        return None
    return _edge_blocks(b, _cross(psi) + s_of(M), index)


_IU = np.triu_indices(6, 1)


def _skew_matrix(w):
    """The skew 6 x 6 matrices of coordinates ``w`` (..., 15) (an orthonormal basis)."""
    M = np.zeros(w.shape[:-1] + (6, 6))
    M[..., _IU[0], _IU[1]] = w / np.sqrt(2.0)
    M[..., _IU[1], _IU[0]] = -w / np.sqrt(2.0)
    return M


def _skew_coordinates(M):
    """The coordinates (..., 15) of ``skew M``."""
    return (M[..., _IU[0], _IU[1]] - M[..., _IU[1], _IU[0]]) / np.sqrt(2.0)


def _padded(b, rows):
    """(nn, 6, k): each node's rows of ``rows`` (m, k) by slot, zero for a slot it lacks."""
    out = np.zeros((b.nn, 6, rows.shape[1]))
    out[b.p, b.s] = rows
    return out


def _general_edges(b):
    """The node pairs' blocks ``dK_pq`` (p != q) for any mix of nodes, by minimum norm.

    In ``D^-1/2 K D^-1/2`` (``D = diag K``, ``R~ = D^1/2 R``) a block ``E`` of the pair
    (p, q) carries ``skew(R~_p^T E R~_q)`` from ``p`` to ``q``; the node's skew residual
    ``skew(R_p^T F_p)`` must leave it. The minimum of ``sum c_pq^-1 ||E_pq||^2`` is
    ``E_pq = c_pq R~_p (Omega_p - Omega_q) R~_q^T`` (``Omega`` skew 6 x 6 a node), where

        sum_q c_pq skew(G_p (Omega_p - Omega_q) G_q) = -skew(R_p^T F_p),  G_p = R~_p^T R~_p,

    a node-graph system of 15 unknowns a node, solved by conjugate gradients preconditioned
    by its node blocks (apart from the constants of a part, and the ``Omega_p`` a node's
    rows do not see, which carry nothing). ``None`` if it does not converge.
    """
    nn = b.nn
    A = sp.csr_matrix((np.ones(b.m), (np.arange(b.m), b.p)), shape=(b.m, nn))
    AT = sp.csr_matrix(A.T)
    rt = b.d[:, None] * b.R
    G = (AT @ (rt[:, :, None] * rt[:, None, :]).reshape(b.m, 36)).reshape(nn, 6, 6)
    Gh = (b.Cw @ G.reshape(nn, 36)).reshape(nn, 6, 6)
    H = (AT @ (b.R[:, :, None] * b.F[:, None, :]).reshape(b.m, 36)).reshape(nn, 6, 6)
    basis = _skew_matrix(np.eye(15))  # (15, 6, 6)

    def apply(w):
        Om = _skew_matrix(w)
        Z = (b.Cw @ (Om @ G).reshape(nn, 36)).reshape(nn, 6, 6)
        return _skew_coordinates(G @ (Om @ Gh - Z))

    # the Omega_p that node p's rows see (G_p Omega != 0), and the node blocks
    seen = np.einsum("pab,kbc->pkac", G, basis).reshape(nn, 15, 36)
    lam, V = np.linalg.eigh(seen @ seen.transpose(0, 2, 1))
    on = lam > 1e-12 * lam.max(axis=1, keepdims=True)
    Pv = np.einsum("pik,pk,pjk->pij", V, on.astype(float), V)
    Dn = _skew_coordinates(G[:, None] @ basis[None] @ Gh[:, None]).transpose(0, 2, 1)
    lam, V = np.linalg.eigh(_sym(Dn))
    on = lam > 1e-12 * np.abs(lam).max(axis=1, keepdims=True)
    Dinv = np.einsum("pik,pk,pjk->pij", V, np.where(on, 1 / np.where(on, lam, 1), 0.0), V)
    S = np.zeros((b.n_parts, 15, 15))
    np.add.at(S, b.part, Pv)
    Si = np.linalg.pinv(S)

    def to_range(v):  # off the constants, within what each node sees
        c = np.zeros((b.n_parts, 15))
        np.add.at(c, b.part, v)
        c = np.einsum("qkl,ql->qk", Si, c)
        return v - np.einsum("pij,pj->pi", Pv, c[b.part])

    def precond(r):
        return to_range(np.einsum("pij,pj->pi", Dinv, r))

    w, res, _ = _pcg(apply, precond, to_range(-_skew_coordinates(H)), b.tolerance(),
                     maxiter=5000, stall=500)
    if not res <= 1e3 * b.tolerance():
        return None
    Om = _skew_matrix(w)
    index = np.full((nn, 6), -1)
    index[b.p, b.s] = np.arange(b.m)
    Rd = _padded(b, b.d[:, None] ** 2 * b.R)
    E = b.ce[:, None, None] * (Rd[b.ea] @ (Om[b.ea] - Om[b.eb]) @ Rd[b.eb].transpose(0, 2, 1))
    return _edge_blocks(b, E, index)


def _diagonal_blocks(b, off):
    """Each node's diagonal block ``dK_pp``, symmetric, that takes up the rest:
    ``dK_pp R_p = -(F + dK_off R)_p``, i.e. ``dK_pp = -sym(Res_p R_p^+)`` (``R_p`` of full row
    rank: exact where the couplings carried the node's skew part)."""
    Res = b.F + off @ b.R
    Rp, Qp = _padded(b, b.R), _padded(b, Res)
    absent = np.ones((b.nn, 6), bool)
    absent[b.p, b.s] = False
    Mm = Rp @ Rp.transpose(0, 2, 1) + absent[:, :, None] * np.eye(6)
    Y = -_sym(Qp @ Rp.transpose(0, 2, 1) @ np.linalg.inv(Mm))
    index = np.full((b.nn, 6), -1)
    index[b.p, b.s] = np.arange(b.m)
    ia = index[:, :, None].repeat(6, axis=2)
    ib = index[:, None, :].repeat(6, axis=1)
    ok = (ia >= 0) & (ib >= 0)
    return sp.csr_matrix((Y[ok], (ia[ok], ib[ok])), shape=(b.m, b.m))
