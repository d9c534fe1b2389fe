"""The computed modes and a block Krylov basis of the rest: one space for the statics and the zeros.

With the lowest ``k`` modes ``Phi`` (``Phi^T M Phi = I``) of an eigensolve and its factorisation of
``A = K - sigma M`` (``sigma < 0``), the loads ``B = [G, H^T]`` (every input and output) start

    W_0 = A^-1 B,   W_(j+1) = A^-1 M W_j,   V = [Phi, W],

each block made ``M``-orthogonal to ``Phi`` and to the earlier blocks, with
``Kr = V^T K V``, ``Mr = V^T M V`` and ``Br = V^T B`` carried along (:class:`RemainderBasis`).
One block solve (``a + m`` right-hand sides) and one product with ``K`` a step.

**Statics.** The inertia-relief flexibility applied to a load is its modal part plus the rest,

    F_e F = Phi_f Lambda_f^-1 Phi_f^T F + Y,   K Y = (I - M Phi Phi^T) F,   Phi^T M Y = 0,

and :meth:`RemainderBasis.elastic_response` takes ``Y = W (W^T K W)^-1 W^T F``: the Galerkin
solution on ``span W``. That is the space that conjugate gradients preconditioned by
``(K - sigma M)^-1`` on the complement of the modes builds (:func:`reduction.statics.
elastic_response`): there ``K = A + sigma M``, so the preconditioned operator is
``I + sigma A^-1 M``, whose Krylov spaces are those of ``A^-1 M``, started from ``A^-1 F`` less
its modal part; and CG's iterate is the ``K``-energy-optimal one in that space, i.e. the Galerkin
solution. Its error falls by about ``(sqrt(kappa) - 1) / (sqrt(kappa) + 1)``, ``kappa = 1 +
|sigma| / omega_(k+1)^2``, a block.

**Zeros.** :func:`reduction.response._projection_zeros` projects the bordered pencil of every
output/input pair on the same ``V`` (a pair's ``g`` and ``h`` are columns of ``B``).

So a configuration's statics and zeros share one Krylov sequence of block solves, where separate
CG solves and Krylov bases made a pass over the factor for each column and each.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .factor import spmm, tall

# a first pass whose coefficients along the modes are below _CLEAN (unit columns) and that
# leaves at least _KEPT of every column's M-norm needs no second pass against the modes
_CLEAN, _KEPT = 1e-6, 1e-2


def error_estimate(changes, fastest: float = 0.5) -> float:
    """The error after the last of ``changes`` (``c_q``, a geometric decrease's successive
    changes): ``c_q rho / (1 - rho)``, ``rho`` the larger of the last two ratios
    ``c_q / c_(q-1)``; ``inf`` with fewer than three changes, or where a ratio is not below
    ``fastest`` (no decrease fast enough to extrapolate)."""
    if len(changes) < 3 or not all(np.isfinite(changes[-3:])) or changes[-2] <= 0 or \
            changes[-3] <= 0:
        return np.inf
    rho = max(changes[-1] / changes[-2], changes[-2] / changes[-3])
    return float(changes[-1] * rho / (1.0 - rho)) if rho < fastest else np.inf


class RemainderBasis:
    """``V = [Phi, W]``: the modes and an ``M``-orthonormal block Krylov basis ``W`` of the rest.

    Parameters
    ----------
    K, M : sparse (n, n)
    factor : Factor
        Of ``K - sigma M``.
    omega2, Phi : the computed modes (lowest ``k``, ``M``-orthonormal).
    B : ndarray (n, c)
        The start loads (columns that are dependent are dropped from the first block).
    max_vectors : int
        Room for Krylov vectors.
    drop_tol : float
        A Krylov column whose ``M``-norm falls below this fraction of its own is dropped.
    first : ndarray (n, c), optional
        ``A^-1 B``, where the caller has it without a solve of ``factor``'s (a sweep's, from
        its components' solves of the stacked loads, :meth:`reduction.sweep.Sweep.
        signal_solves`): the first block.

    Attributes
    ----------
    Kr, Mr : ``V^T K V``, ``V^T M V``; ``Br`` : ``V^T B``; ``blocks``, ``solves``, ``m``
    (Krylov vectors), ``sizes`` (``k + m`` after each block: the reduced matrices of a shallower
    depth are the leading blocks of these), ``exhausted`` (the Krylov space is invariant or the
    whole complement: the projection is exact), ``full`` (no room for another vector),
    ``modal_passes`` (blocks whose second orthogonalisation pass went against ``Phi`` too; with
    eigenvectors for ``Phi`` only the first block's does).
    """

    def __init__(self, K, M, factor, omega2, Phi, B, max_vectors: int, drop_tol: float = 1e-8,
                 first: np.ndarray | None = None):
        self.K, self.M, self.factor, self.drop_tol = K, M, factor, drop_tol
        self._first = first
        self.Phi = Phi
        self.omega2 = np.asarray(omega2, dtype=float)
        n, k = Phi.shape
        self.B = np.asarray(B, dtype=float).reshape(n, -1)
        self.W = np.empty((n, max(min(max_vectors, n - k), 0)), order="F")
        self.m = 0  # Krylov vectors so far
        self.rest = n - k  # the dimension of the complement of the modes
        self.Kr = np.diag(self.omega2)
        PMP = np.empty((k, k))
        for c in range(0, k, 64):  # Phi^T M Phi (~ I) in slices of columns
            PMP[:, c:c + 64] = Phi.T @ spmm(M, Phi[:, c:c + 64])
        self.Mr = 0.5 * (PMP + PMP.T)
        self.Br = Phi.T @ self.B
        self.next = self.B
        self.blocks = self.solves = self.modal_passes = 0
        self.sizes: list[int] = []  # len(V) after each block appended (a nested sequence)
        self.exhausted = self.rest <= 0
        self.full = self.W.shape[1] == 0

    @property
    def k(self) -> int:
        return self.Phi.shape[1]

    def _svqb(self, X, MX):
        """``M``-orthonormalise a block of columns of M-norm <= 1, dropping those below
        ``drop_tol``."""
        G = X.T @ MX
        w, U = np.linalg.eigh(0.5 * (G + G.T))
        keep = w > self.drop_tol**2
        S = U[:, keep] / np.sqrt(w[keep])
        return tall(X, S), tall(MX, S)

    def step(self) -> None:
        """One block ``A^-1 M W_j``, orthogonalised and appended; the reduced matrices grown."""
        if self.exhausted or self.full:
            return
        if self._first is not None:  # (A^-1 B known: no solve)
            X, self._first = np.asarray(self._first, dtype=float), None
        else:
            X = np.asarray(self.factor.solve(self.next)).reshape(self.B.shape[0], -1)
            self.solves += X.shape[1]
        self.blocks += 1
        Phi, W = self.Phi, self.W[:, :self.m]
        MX = spmm(self.M, X)
        d = np.sqrt(np.abs(np.einsum("ij,ij->j", X, MX)))
        d = np.where(d > 0, d, 1.0)
        X, MX = X / d, MX / d  # unit M-norm: "dependent" is relative to each column
        modal = True
        for it in range(2):  # CGS2 in the M inner product
            if modal:
                c = Phi.T @ MX
                X = X - tall(Phi, c) - tall(W, W.T @ MX)
            else:
                X = X - tall(W, W.T @ MX)
            MX = spmm(self.M, X)
            if it == 0:
                # A^-1 M W_j has only the modes' residuals' and round-off's part along Phi
                # (W_j is orthogonal to it): a pass that removes so little and leaves most of
                # each column leaves it orthogonal to Phi to round-off (an error of eps times
                # the cancellation), and the second pass skips Phi, the largest block read
                left = np.sqrt(np.abs(np.einsum("ij,ij->j", X, MX)))
                modal = not (np.abs(c).max(initial=0.0) <= _CLEAN
                             and left.min(initial=1.0) >= _KEPT)
                self.modal_passes += modal
            X, MX = self._svqb(X, MX)
            if X.shape[1] == 0:
                break
        p = min(X.shape[1], self.W.shape[1] - self.m)
        X, MX = X[:, :p], MX[:, :p]
        if X.shape[1] == 0:  # an invariant subspace: the remainder is represented exactly
            self.exhausted = True
            return
        KX = spmm(self.K, X)
        # V^T [K X, M X]: one pass over Phi and W for both (at 1e6 DOFs a pass over the modes
        # costs about what the solve of a narrow block does)
        KM = np.hstack([KX, MX])
        C = np.vstack([V.T @ KM for V in (Phi, W, X)])
        Kc, Mc = C[:, :p], C[:, p:]
        self.Kr = self._grow(self.Kr, Kc)
        self.Mr = self._grow(self.Mr, Mc)
        self.Br = np.vstack([self.Br, X.T @ self.B])
        self.W[:, self.m:self.m + p] = X
        self.m += p
        self.sizes.append(self.k + self.m)
        self.next = MX
        self.exhausted = self.m >= self.rest
        self.full = self.m >= self.W.shape[1]

    @staticmethod
    def _grow(S, C):
        """``[[S, C_top], [C_top^T, C_bottom]]`` for the new columns ``C`` of a symmetric matrix."""
        N, p = S.shape[0], C.shape[1]
        out = np.empty((N + p, N + p))
        out[:N, :N] = S
        out[:, N:] = C
        out[N:, :N] = C[:N].T
        out[N:, N:] = 0.5 * (C[N:] + C[N:].T)
        return out

    def lift(self, Y) -> np.ndarray:
        """``V Y`` (real products only)."""
        if np.iscomplexobj(Y):
            return self.lift(Y.real) + 1j * self.lift(Y.imag)
        k = self.k
        return tall(self.Phi, Y[:k]) + tall(self.W[:, :self.m], Y[k:])

    def elastic_response(self, columns, n_rigid: int, *, tol: float = 1e-10,
                         min_blocks: int = 2, max_blocks: int = 40) -> tuple[np.ndarray, dict]:
        """``F_e F`` (n x len(columns)) for the loads ``F = B[:, columns]`` (module text).

        Krylov blocks are added until the error of the Galerkin solution ``Y`` is below ``tol``
        of the whole response's energy norm (``||F_e F||_K^2 = F^T F_e F``, each column: the
        measure of the gains' accuracy), or the space is exhausted, full or ``max_blocks``
        deep. The error is measured by the change ``c_q = ||Y_q - Y_(q-1)||_K`` between two
        depths: the error after depth ``q`` is about ``c_q rho / (1 - rho)`` for a geometric
        decrease at the rate ``rho`` (module text), taken as the larger of the last two ratios
        ``c_q / c_(q-1)`` (:func:`error_estimate`; a change below ``tol`` ends it as well).
        (The change alone below ``tol`` took a block more: on the Galileo model the changes run
        3e-6, 5e-8, 4e-10, 6e-12 from the third block on, rates of 1e-2, so the error after
        the fifth, 5e-12, was already far below ``tol = 1e-10``.) Returns ``(F_e F, info)``
        with ``blocks``, ``change`` (the last relative change), ``error`` (its estimate) and
        ``converged``.
        """
        columns = np.asarray(columns, dtype=int)
        k = self.k
        prev, change, changes, error = None, np.inf, [], np.inf
        fl = slice(n_rigid, k)
        modal = np.sum(self.Br[fl][:, columns] ** 2 / self.omega2[fl][:, None], axis=0)
        while self.blocks < min_blocks and not (self.exhausted or self.full):
            self.step()
        while True:
            c = self._remainder_coefficients(columns)
            if prev is not None and len(c):
                d = c.copy()
                d[:len(prev)] -= prev
                Kw = self.Kr[k:, k:]
                num = np.sqrt(np.abs(np.einsum("ij,ik,kj->j", d, Kw, d)))
                whole = modal + np.abs(np.einsum("ij,ik,kj->j", c, Kw, c))
                change = float(np.max(num / np.maximum(np.sqrt(whole), 1e-300)))
                changes.append(change)
                error = min(change, error_estimate(changes))
            if error <= tol or self.exhausted or self.full or self.blocks >= max_blocks:
                break
            prev = c
            self.step()
        g = self.Br[fl][:, columns] / self.omega2[fl][:, None]
        X = self.Phi[:, fl] @ g
        if self.m:
            X += self.W[:, :self.m] @ c
        return X, {"blocks": self.blocks, "change": change, "error": error,
                   "converged": bool(error <= tol or self.exhausted)}

    def _remainder_coefficients(self, columns) -> np.ndarray:
        """``(W^T K W)^-1 W^T F``: the Galerkin solution's coordinates in ``W``."""
        k = self.k
        if self.m == 0:
            return np.zeros((0, len(columns)))
        Kw = self.Kr[k:, k:]
        return sla.cho_solve(sla.cho_factor(0.5 * (Kw + Kw.T)), self.Br[k:][:, columns])
