"""Reduced components and their reassembly at any configuration (METHOD.md section 4).

A reduced component is ``M^ = V^T M V``, ``K^ = V^T K V`` with, for every connection, the 6 x r
rows ``U^ = T_conn V`` and, for every DOF an input or output acts on, one row. At a configuration
the joint blocks of :func:`reduction.system.joint_blocks` give

    D(alpha) = [A_j U^_a,  B_j U^_b]_j   (l x j),   D = U [S 0] [P_jl P_js]^T

and the reduced system ``M_ss = P_js^T blkdiag(M^_c) P_js``, ``K_ss``, ``G_sa``, ``H_ms`` alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from fe import DOF_NAMES

from .system import System, constraint_matrix, supported_rigid_motions


@dataclass
class ReducedComponent:
    """A reduced component: ``M``, ``K`` (r x r), connection rows (6 x r), DOF rows (r,)."""

    name: str
    M: np.ndarray
    K: np.ndarray
    conn: dict[str, np.ndarray]
    dof_rows: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    V: np.ndarray | None = None  # n_c x r, kept to recover full-order shapes
    node_names: dict[int, str] = field(default_factory=dict)
    # r x 6: the component's rigid-body motions in reduced coordinates (V^T M R, exact when the
    # basis spans them; r x k, k < 6, of a supported one: the motions its supports allow), None
    # when the basis does not span them or the component is several bodies
    rigid: np.ndarray | None = None

    def __post_init__(self):
        # read-only: a caller's `comp.K *= 2` (or V's, a connection row's) changed every later
        # reassembly of the model without a word
        for a in [self.M, self.K, self.V, self.rigid, *self.conn.values(),
                  *self.dof_rows.values()]:
            if isinstance(a, np.ndarray):
                a.flags.writeable = False

    @property
    def r(self) -> int:
        return self.M.shape[0]


def unit_rows(A: np.ndarray) -> np.ndarray:
    """``A`` with each row scaled to unit norm (a zero row kept): the same null space, and a
    relative rank tolerance that no choice of units changes (a joint's translation rows are in
    lengths, its rotation rows in radians)."""
    return A / np.maximum(np.linalg.norm(A, axis=1), 1e-300)[:, None]


def unit_columns(A: np.ndarray) -> np.ndarray:
    """``A`` with each column scaled to unit norm (a zero column kept): :func:`unit_rows` for
    the columns (a rigid motion's translation in kg^1/2, its rotation in kg^1/2 m)."""
    return A / np.maximum(np.linalg.norm(A, axis=0), 1e-300)


def reduce_component(system: System, name: str, V: np.ndarray) -> ReducedComponent:
    """Project component ``name`` on basis ``V`` and keep the rows joints and signals need."""
    comp = system.components[name]
    KV = comp.K @ V
    MV = comp.M @ V
    Mr = V.T @ MV
    Kr = V.T @ KV
    conn = {cn: np.asarray(comp.dof_rows(c.node) @ V) for cn, c in comp.connections.items()}
    rows = {}
    node_names = {c.node: cn for cn, c in comp.connections.items()}
    for sig in system.inputs + system.outputs:
        for t in sig.terms:
            if t.component == name:
                rows[(t.node, t.slot)] = np.asarray(comp.dof_rows(t.node, [t.slot]) @ V).ravel()
    y, exact = _rigid_coefficients(comp, V, MV)
    return ReducedComponent(name, 0.5 * (Mr + Mr.T),
                            _without_rigid_energy(Kr, y if exact else None), conn, rows, V,
                            node_names, y)


def _without_rigid_energy(Kr: np.ndarray, y: np.ndarray | None) -> np.ndarray:
    """``Kr = V^T K V`` without the round-off strain energy of the rigid motions ``V y = R``
    it holds: ``Kr y = V^T K R = 0`` exactly, so ``Kr`` becomes ``P Kr P`` with ``P`` the
    projector off ``span y`` (``V^T M V = I``: orthogonal in the reduced coordinates), and 0
    where the basis is its rigid motions alone. A stiff block's Craig-Bampton basis of its
    six constraint modes (its rigid motions) had ``Kr`` of pure round-off, -4.5e-6 .. 1.6e-6
    against entries of 1e10, which a saved model's checks rightly refuse (indefinite; rigid
    motions with strain energy: fuzz round 9)."""
    Kr = 0.5 * (Kr + Kr.T)
    if y is None or not y.shape[1]:
        return Kr
    if y.shape[1] >= len(Kr):
        return np.zeros_like(Kr)
    Q = np.linalg.qr(y)[0]
    KQ = Kr @ Q
    Kr = Kr - KQ @ Q.T - Q @ KQ.T + Q @ (Q.T @ KQ) @ Q.T
    return 0.5 * (Kr + Kr.T)


def _rigid_coefficients(comp, V, MV) -> tuple[np.ndarray | None, bool]:
    """``y = V^T M R`` (``V^T M V = I``: the coefficients of the rigid motions ``R``), if ``V``
    holds them: only then are they rigid-body modes of the reduced model; and whether ``V``
    holds them to round-off (``||V y - R||_M <= 1e-10 ||R||_M``, column by column, which no
    choice of units changes), as :func:`_without_rigid_energy` needs: the test on ``y`` is in
    lengths, and in um-kg-s it passed a basis that holds them to 1e-2 um only, whose strain
    energy the projection then took out (kept modes 1.8e-7 low).

    ``R``: the six rigid-body vectors of a free component; of a supported one, the rigid motions
    its supports allow (:func:`reduction.system.supported_rigid_motions`: none when it is held
    fast, the rotations about a pin, ...), orthonormal columns.
    """
    if comp.bodies != 1:
        return None, False
    if comp.supported:
        R = supported_rigid_motions(comp)
        tol = 1e-8 * max(float(np.abs(R).max()), 1e-300) if R.shape[1] else 0.0
    else:
        R = comp.rigid_body_vectors(comp.nodes.mean(axis=0))
        tol = 1e-8 * max(float(np.abs(comp.nodes).max()), 1.0)
    y = MV.T @ R
    if not R.shape[1]:
        return y, True
    E = V @ y - R
    if np.abs(E).max() > tol:
        return None, False
    ME, MR = comp.M @ E, comp.M @ R
    err = np.einsum("ij,ij->j", E, ME)
    size = np.einsum("ij,ij->j", R, MR)
    return y, bool(np.all(np.abs(err) <= 1e-20 * np.maximum(size, 1e-300)))


@dataclass
class Reassembled:
    """The matrices of a reduced system at one configuration (:func:`reassemble`)."""

    config: dict
    M: np.ndarray
    K: np.ndarray
    G: np.ndarray  # s x a
    H: np.ndarray  # m x s
    P: np.ndarray  # j x s, null space of D
    blocks: dict  # component -> slice of the stacked reduced coordinates
    constraint_rank: int
    D: np.ndarray | None = None  # l x j, the joint constraints over the stacked coordinates

    @property
    def n(self) -> int:
        return self.M.shape[0]


class _ReducedRows:
    def __init__(self, reduced: dict[str, ReducedComponent]):
        self.reduced = reduced

    def size(self, name):
        return self.reduced[name].r

    def __call__(self, comp, conn):
        return self.reduced[comp].conn[conn]


def reassemble(system: System, reduced: dict[str, ReducedComponent], config: dict | None,
               rtol: float = 1e-10) -> Reassembled:
    """Reduced system at ``config``: null space of ``D(alpha)`` by dense SVD (small: j columns)."""
    D, _, off = constraint_matrix(system, config, _ReducedRows(reduced), dense=True)
    j = D.shape[1]
    if D.shape[0]:
        # (rows to unit norm, the null space the same: a joint's translation rows are in
        # lengths, its rotation rows in radians, and in um-kg-s the rank decision dropped a
        # constraint's direction: kept modes 1.8e-7 off at the design angles)
        _, s, Vt = sla.svd(unit_rows(D), full_matrices=True)
        rank = int(np.sum(s > rtol * max(s[0], 1e-300)))
        P = Vt[rank:].T
    else:
        rank, P = 0, np.eye(j)
    Mb = sla.block_diag(*[reduced[n].M for n in system.components])
    Kb = sla.block_diag(*[reduced[n].K for n in system.components])
    M = P.T @ Mb @ P
    K = P.T @ Kb @ P
    blocks = {n: slice(off[n], off[n] + reduced[n].r) for n in system.components}
    S_in = signal_matrix(system, reduced, system.inputs, off, j)
    S_out = signal_matrix(system, reduced, system.outputs, off, j)
    G = _without_round_off(P.T @ S_in.T, np.linalg.norm(S_in, axis=1)[None, :])
    H = _without_round_off(S_out @ P, np.linalg.norm(S_out, axis=1)[:, None])
    return Reassembled(dict(config or {}), 0.5 * (M + M.T), 0.5 * (K + K.T), G, H, P, blocks,
                       rank, D)


SIGNAL_ROUND_OFF = 1e-13
"""Of a signal's norm over the stacked coordinates: an entry of ``G = P^T S^T`` (or ``H``)
below it is the null space's round-off (``P`` is orthonormal to ``eps``), and is 0."""


def _without_round_off(A: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """``A`` with the entries at most :data:`SIGNAL_ROUND_OFF` times their signal's norm set to
    0: a reduced model that cannot see an input (an axial load on a basis of bending modes and
    a massless twist) has exactly zero there, as the comparison's test of a blind pair needs
    (1e-19 had given that pair the reduced model's pole as a zero)."""
    A = np.array(A, dtype=float)
    A[np.abs(A) <= SIGNAL_ROUND_OFF * norms] = 0.0
    return A


def signal_matrix(system, reduced, signals, off, j) -> np.ndarray:
    """Rows of the signals over the stacked reduced coordinates (len(signals) x j)."""
    out = np.zeros((len(signals), j))
    for i, s in enumerate(signals):
        for t in s.terms:
            row = reduced[t.component].dof_rows[(t.node, t.slot)]
            out[i, off[t.component]: off[t.component] + len(row)] += t.value * row
    return out


def dof_label(rc: ReducedComponent, node: int, slot: int) -> str:
    """``dof_<connection>_<dof>`` for a connection node, else ``dof_node<N>_<dof>``."""
    where = rc.node_names.get(node, f"node{node}")
    return f"dof_{where}_{DOF_NAMES[slot]}"
