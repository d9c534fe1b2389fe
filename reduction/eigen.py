"""Lowest modes of a sparse pencil ``(K, M)`` by shift-invert Lanczos, safe for a singular ``K``.

    K Phi = M Phi Lambda,   Phi^T M Phi = I,   Lambda = diag(omega_i^2)

A negative shift ``sigma`` keeps ``K - sigma M`` positive definite when ``K`` has rigid-body modes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


class RigidBodyCountError(RuntimeError):
    """The number of rigid-body modes found differs from the number expected."""


@dataclass
class Modes:
    """Mass-normalised modes, ascending: ``omega2`` (k,), ``Phi`` (n, k), ``n_rigid`` first ones rigid."""

    omega2: np.ndarray
    Phi: np.ndarray
    n_rigid: int
    residuals: np.ndarray
    timings_s: dict = field(default_factory=dict)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``sqrt(max(omega^2, 0)) / 2 pi``, rigid-body modes exactly zero."""
        f = np.sqrt(np.clip(self.omega2, 0.0, None)) / (2 * np.pi)
        f[: self.n_rigid] = 0.0
        return f

    @property
    def flexible(self) -> slice:
        return slice(self.n_rigid, None)


def default_shift(K, M) -> float:
    """A negative shift scaled to the pencil (about 1e-7 of its mean diagonal ratio).

    Far enough from zero that ``K - sigma M`` is well conditioned, close enough that the lowest
    flexible modes stay well separated after the spectral transformation.
    """
    kd = np.abs(K.diagonal())
    md = np.abs(M.diagonal())
    scale = kd[md > 0].mean() / md[md > 0].mean() if np.any(md > 0) else 1.0
    return -max(1e-7 * scale, 1e-2)


def modes(K, M, count: int, *, sigma: float | None = None, expected_rigid: int | None = None,
          rigid_tol: float = 1e-6, tol: float = 0.0) -> Modes:
    """The ``count`` lowest modes of ``(K, M)`` (rigid-body modes included).

    Parameters
    ----------
    K, M : sparse (n, n), symmetric; M positive definite, K positive semidefinite.
    count : number of modes.
    sigma : shift (negative); default :func:`default_shift`.
    expected_rigid : raise :class:`RigidBodyCountError` if the count of rigid modes differs.
    rigid_tol : a mode is rigid if ``omega^2 < rigid_tol * |sigma|``.
    """
    t0 = time.perf_counter()
    n = K.shape[0]
    K = sp.csc_matrix(K)
    M = sp.csc_matrix(M)
    if sigma is None:
        sigma = default_shift(K, M)
    count = min(count, n)
    timings = {}
    if n <= 400 or count >= n - 1:
        import scipy.linalg as sla

        w, V = sla.eigh(K.toarray(), M.toarray(), subset_by_index=[0, count - 1])
        timings["eigensolve"] = time.perf_counter() - t0
    else:
        lu = spla.splu((K - sigma * M).tocsc())
        timings["factorisation"] = time.perf_counter() - t0
        op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(n)
        w, V = spla.eigsh(K, k=count, M=M, sigma=sigma, OPinv=op, v0=v0, tol=tol)
        timings["eigensolve"] = time.perf_counter() - t0 - timings["factorisation"]
    order = np.argsort(w)
    w, V = w[order], V[:, order]
    n_rigid = int(np.sum(w < rigid_tol * abs(sigma)))
    if expected_rigid is not None and n_rigid != expected_rigid:
        raise RigidBodyCountError(f"found {n_rigid} rigid-body modes, expected {expected_rigid} "
                                  f"(lowest eigenvalues {w[: max(n_rigid, expected_rigid) + 1]})")
    w[:n_rigid] = 0.0
    # M-normalise (eigsh already does up to round-off) and measure residuals
    V = V / np.sqrt(np.einsum("ij,ij->j", V, M @ V))
    KV = K @ V
    res = np.linalg.norm(KV - (M @ V) * w, axis=0) / np.maximum(np.linalg.norm(KV, axis=0), 1e-300)
    timings["total"] = time.perf_counter() - t0
    return Modes(w, V, n_rigid, res, timings)
