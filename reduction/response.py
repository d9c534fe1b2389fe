"""Frequency responses and transmission zeros of ``M x'' + K x = G u, y = H x``.

Everything here takes plain matrices: sparse ``K``, ``M`` of a full-order model or dense ones of a
reduced model, ``G`` (n x a) and ``H`` (m x n) sparse or dense.

    H(j w) = H (K - w^2 M + j w C)^-1 G                            (direct)
           = sum_i h_i g_i^T / (omega_i^2 - w^2 + 2 j zeta_i omega_i w) + H R G   (modal)

with ``g_i = phi_i^T G``, ``h_i = H phi_i`` and ``R`` the residual flexibility of the modes left
out (:func:`static_residual`), so that truncation does not bias the band. The zeros of a SISO pair
``(g, h)`` are the finite eigenvalues ``lambda = w^2`` of the bordered pencil

    [[K, g], [h, 0]] [x; mu] = lambda [[M, 0], [0, 0]] [x; mu]

since ``det([[K - lambda M, g], [h, 0]]) = -det(K - lambda M) h (K - lambda M)^-1 g``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .factor import FactorizationError, factorize
from .statics import _at, _dense, elastic_flexibility_apply

TWO_PI = 2.0 * np.pi


# -- modal and direct frequency responses ------------------------------------------------------
def _rigid_count(omega2: np.ndarray, n_rigid: int | None) -> int:
    if n_rigid is not None:
        return int(n_rigid)
    top = float(np.max(np.abs(omega2))) if len(omega2) else 0.0
    return int(np.sum(omega2 <= 1e-10 * top))


def modal_frf(freqs_hz, omega2, Phi, G, H, damping=0.0025, n_rigid: int | None = None,
              residual=None) -> np.ndarray:
    """Modal frequency response ``(nf, m, a)``, complex:

        H(j w) = sum_i h_i g_i^T / (omega_i^2 - w^2 + 2 j zeta_i omega_i w) + H R G

    ``g_i = phi_i^T G``, ``h_i = H phi_i``; rigid-body modes (the first ``n_rigid``, default: those
    with ``omega^2 <= 1e-10 max omega^2``) contribute ``h_i g_i^T / (-w^2)``.

    Parameters
    ----------
    freqs_hz : (nf,) frequencies, Hz (not 0 if there are rigid-body modes).
    omega2 : (k,) eigenvalues; ``Phi`` : (n, k) M-orthonormal modes.
    G : (n, a); H : (m, n), sparse or dense.
    damping : modal damping ratio ``zeta``, a scalar or one per mode.
    residual : (m, a) ``H R G``, the static contribution of the modes left out, or (p, m, a)
        terms ``R_q`` of ``sum_q w^(2q) R_q`` (:func:`static_residual`); ``None`` for none.
    """
    w = TWO_PI * np.asarray(freqs_hz, dtype=float)
    omega2 = np.asarray(omega2, dtype=float)
    nr = _rigid_count(omega2, n_rigid)
    om = np.sqrt(np.clip(omega2, 0.0, None))
    om[:nr] = 0.0
    zeta = np.broadcast_to(np.asarray(damping, dtype=float), om.shape)
    Phi = np.asarray(Phi)
    g = _at(Phi, G).reshape(len(om), -1)
    h = np.asarray(H @ Phi).reshape(-1, len(om))
    denom = om**2 - w[:, None] ** 2 + 2j * zeta * om * w[:, None]
    out = np.einsum("mk,fk,ka->fma", h, 1.0 / denom, g)
    if residual is not None:
        R = np.asarray(residual)
        R = R[None] if R.ndim == 2 else R
        out = out + np.einsum("fq,qma->fma", (w[:, None] ** 2) ** np.arange(len(R)), R)
    return out


def static_residual(K, M, G, H, Phi_r, Phi_kf, omega2_kf, order: int = 0, support=None,
                    factor=None) -> np.ndarray:
    """The response of the modes not kept, for :func:`modal_frf`, by static solves only.

        R_q = H ((F_e M)^q F_e G - Phi_kf Lambda_kf^-(q+1) Phi_kf^T G),   q = 0..order

    ``R_0 = H R G`` is the residual flexibility (METHOD.md 5, 6: ``F_e = P^T S P``). The truncated
    modes' response is ``sum_t h_t g_t^T / (omega_t^2 - w^2) = sum_q w^(2q) R_q + O(w^(2 order + 2))``
    because ``(F_e M)^q F_e = Phi_f Lambda_f^-(q+1) Phi_f^T``: each order costs one more solve and
    divides the truncation error by about ``(omega_t / w)^2``.

    ``Phi_r``: rigid-body modes; ``Phi_kf``, ``omega2_kf``: the kept flexible modes.

    Returns
    -------
    (m, a) for ``order=0``, else (order + 1, m, a).
    """
    if factor is None:
        from .statics import InertiaRelief, determinate_support, pseudo_flexibility

        c = (determinate_support(InertiaRelief.of(M, Phi_r).Phi_r) if support is None
             else support)
        factor = pseudo_flexibility(K, c)
    Phi_kf = np.asarray(Phi_kf, dtype=float)
    omega2_kf = np.asarray(omega2_kf, dtype=float)
    g = _at(Phi_kf, G).reshape(Phi_kf.shape[1], -1)
    X = _dense(G)
    terms = []
    for q in range(order + 1):
        X = elastic_flexibility_apply(K, M, Phi_r, X if q == 0 else M @ X, factor=factor)
        X = X.reshape(X.shape[0], -1)
        kept = Phi_kf @ (g / omega2_kf[:, None] ** (q + 1))
        terms.append(np.asarray(H @ (X - kept)))
    return terms[0] if order == 0 else np.array(terms)


def _damping_parts(K, M, w: float, damping_model):
    """Imaginary part ``A_i`` of ``K - w^2 M + j A_i`` for the damping model, or ``None``."""
    if damping_model is None:
        return None
    if np.isscalar(damping_model):
        return float(damping_model) * K  # structural: K (1 + j eta)
    if isinstance(damping_model, tuple) and len(damping_model) == 2:
        alpha, beta = damping_model  # Rayleigh viscous: C = alpha M + beta K
        return w * (alpha * M + beta * K)
    return w * sp.csr_matrix(damping_model)  # a viscous damping matrix C


def direct_frf(freqs_hz, K, M, G, H, damping_model=None, backend: str = "auto") -> np.ndarray:
    """Frequency response by a sparse solve at every frequency, ``(nf, m, a)`` complex:

        H(j w) = H (K - w^2 M + j A_i(w))^-1 G

    ``damping_model``: ``None`` (undamped, ``A_i = 0``), a float ``eta`` (structural,
    ``A_i = eta K``), a tuple ``(alpha, beta)`` (Rayleigh, ``A_i = w (alpha M + beta K)``) or a
    matrix ``C`` (viscous, ``A_i = w C``). The complex symmetric system is solved through its real
    symmetric (indefinite) form of twice the size,

        [[A_r, -A_i], [-A_i, -A_r]] [x_r; x_i] = [b_r; -b_i]

    so that every factorisation goes through :mod:`reduction.factor`. An undamped solve at a
    natural frequency is singular.
    """
    K = sp.csr_matrix(K, dtype=float)
    M = sp.csr_matrix(M, dtype=float)
    n = K.shape[0]
    B = _dense(G).reshape(n, -1)
    out = []
    for f in np.asarray(freqs_hz, dtype=float).ravel():
        w = TWO_PI * f
        Ar = (K - w**2 * M).tocsr()
        Ai = _damping_parts(K, M, w, damping_model)
        if Ai is None:
            X = factorize(Ar, backend=backend, spd=False).solve(B)
        else:
            A2 = sp.bmat([[Ar, -Ai], [-Ai, -Ar]], format="csr")
            Y = factorize(A2, backend=backend, spd=False).solve(np.vstack([B, np.zeros_like(B)]))
            X = Y[:n] + 1j * Y[n:]
        out.append(np.asarray(H @ X))
    return np.array(out, dtype=complex).reshape(len(out), -1, B.shape[1])


def bode(frf) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude ``20 log10 |H|`` (dB) and phase ``angle(H)`` (degrees, unwrapped along axis 0)."""
    frf = np.asarray(frf)
    with np.errstate(divide="ignore"):
        mag = 20.0 * np.log10(np.abs(frf))
    return mag, np.degrees(np.unwrap(np.angle(frf), axis=0))


# -- transmission zeros ------------------------------------------------------------------------
@dataclass
class Zeros:
    """Zeros of one SISO pair inside a band, ascending in ``|omega2|``.

    Attributes
    ----------
    omega2 : ndarray
        ``lambda = w^2`` (real for ``h = g``; complex in general: a negative real ``lambda`` is a
        real pair ``s = +-sqrt(-lambda)``, a complex one a quartet).
    decoupled : ndarray of bool
        The zero is a mode that ``h`` does not see (its bordered eigenvector has ``mu = 0``): a zero
        cancelling a pole, absent from the FRF. For ``h = g`` these are exactly the modes ``g``
        does not excite; for ``h != g`` modes not excited by ``g`` are not flagged.
    method : "sparse" or "dense"
    """

    omega2: np.ndarray
    decoupled: np.ndarray
    method: str

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``sqrt(|omega2|) / 2 pi``."""
        return np.sqrt(np.abs(self.omega2)) / TWO_PI

    @property
    def transmission(self) -> np.ndarray:
        """The zeros that do not cancel a pole (``~decoupled``)."""
        return self.omega2[~self.decoupled]


def _band_lambda(band_hz) -> tuple[float, float]:
    lo, hi = (float(b) for b in band_hz)
    if not 0.0 <= lo < hi:
        raise ValueError(f"band_hz={band_hz!r}: expected (f_lo, f_hi) with 0 <= f_lo < f_hi")
    return (TWO_PI * lo) ** 2, (TWO_PI * hi) ** 2


def _vector(v, n: int, what: str) -> np.ndarray:
    v = _dense(v).ravel()
    if v.shape != (n,):
        raise ValueError(f"{what} has {v.size} entries, should have {n} (one per DOF)")
    return v


def _decoupled(K, M, g, lam, X, mu, lam_ref: float, tol=1e-8, cluster_rtol=1e-8) -> np.ndarray:
    """``|mu| ||g|| <= tol (||K x|| + (|lambda| + lambda_ref) ||M x||)``: the eigenvector is a mode.

    ``mu g = (lambda M - K) x`` is the force the input must apply to hold the zero's shape ``x``;
    when it is negligible beside the inertia forces at the band's top ``lambda_ref``, ``x`` is a
    mode that ``h`` does not see. A multiple zero (a symmetric structure: a double bending pair,
    rigid-body modes that the pair does not see) has an eigenspace in which the eigensolver's
    vectors are arbitrary: the vectors of each cluster of equal ``lambda`` are first rotated so that
    ``mu`` is carried by one of them only, so that the others are tested as the modes they are.
    """
    X = np.array(X, dtype=complex if np.iscomplexobj(X) or np.iscomplexobj(lam) else float)
    mu = np.array(mu, dtype=X.dtype)
    done = np.zeros(len(lam), bool)
    for i in range(len(lam)):
        if done[i]:
            continue
        c = np.flatnonzero(~done & (np.abs(lam - lam[i]) <= cluster_rtol * abs(lam[i])))
        done[c] = True
        if len(c) > 1:
            _, _, vh = np.linalg.svd(mu[c][None, :])
            Q = vh.conj().T
            X[:, c] = X[:, c] @ Q
            mu[c] = mu[c] @ Q
    KX = np.asarray(K @ X).reshape(X.shape)
    MX = np.asarray(M @ X).reshape(X.shape)
    scale = np.linalg.norm(KX, axis=0) + (np.abs(lam) + lam_ref) * np.linalg.norm(MX, axis=0)
    return np.abs(mu) * np.linalg.norm(g) <= tol * scale


def _finish(K, M, g, lam, X, mu, band, method, symmetric, zero_tol) -> Zeros:
    """Keep the zeros in the band, snap the ones at ``w = 0`` to 0, flag, sort."""
    lo, hi = band
    lam = np.asarray(lam)
    if symmetric:
        lam = lam.real
    mag = np.abs(lam)
    keep = np.isfinite(mag) & (mag <= hi * (1 + 1e-10)) & (mag >= lo * (1 - 1e-10))
    lam, X, mu = lam[keep], X[:, keep], mu[keep]
    # rigid-body modes that the pair does not see: zeros at w = 0 up to round-off
    lam = np.where(np.abs(lam) <= zero_tol * hi, 0.0 * lam, lam)
    dec = _decoupled(K, M, g, lam, X, mu, lam_ref=hi)
    order = np.argsort(np.abs(lam), kind="stable")
    return Zeros(lam[order], dec[order], method)


def _dense_zeros(K, M, g, h, band, symmetric, zero_tol) -> Zeros:
    """Finite eigenvalues of the bordered pencil by QZ (``scipy.linalg.eig``)."""
    Kd = _dense(K)
    Md = _dense(M)
    n = len(g)
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n], A[n, :n] = Kd, g, h
    B = np.zeros((n + 1, n + 1))
    B[:n, :n] = Md
    (alpha, beta), V = sla.eig(A, B, homogeneous_eigvals=True)
    finite = np.abs(beta) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(finite, alpha / np.where(finite, beta, 1.0), np.inf)
    return _finish(Kd, Md, g, lam, V[:n], V[n], band, "dense", symmetric, zero_tol)


def _solve(factor, B):
    """``A^-1 B`` for a real factor and a real or complex ``B``."""
    if np.iscomplexobj(B):
        return factor.solve(B.real) + 1j * factor.solve(B.imag)
    return factor.solve(B)


def _bordered_operator(factor, g, h):
    """``x -> y`` with ``[[K - sigma M, g], [h, 0]] [y; nu] = [x; 0]``, by block elimination:

        y = (I - u h / (h u)) (K - sigma M)^-1 x,    u = (K - sigma M)^-1 g

    With ``OP = this M``, ``OP x = theta x`` exactly when ``lambda = sigma + 1 / theta`` is a zero.
    """
    u = factor.solve(g)
    hu = float(h @ u)

    def apply(x):
        y = factor.solve(np.asarray(x, dtype=float))
        return y - np.outer(u, h @ y).reshape(y.shape) / hu

    return apply, hu, u


def _sparse_zeros(K, M, g, h, band, symmetric, sigma, count, zero_tol, backend,
                  factor=None) -> Zeros:
    """Zeros nearest ``sigma`` by shift-invert Arnoldi/Lanczos on the bordered pencil.

    ``h = g``: the operator is M-self-adjoint and ``eigsh`` is used with ``sigma = -lambda_hi``
    (below the band: ``K - sigma M`` is positive definite even with rigid-body modes); otherwise
    ``eigs`` with a shift inside the band. The count is doubled until the farthest zero found lies
    outside the disc ``|lambda - sigma| <= |sigma| + lambda_hi``, which holds the whole band.
    """
    K = sp.csr_matrix(K, dtype=float)
    M = sp.csr_matrix(M, dtype=float)
    n = K.shape[0]
    lo, hi = band
    if sigma is None:
        sigma = -hi if symmetric else 0.25 * (np.sqrt(lo) + np.sqrt(hi)) ** 2 * (1 + 1 / np.pi**4)
    given = factor
    for attempt in range(4):  # a shift on a pole or on a zero is moved a little
        try:
            if given is None or attempt > 0:
                factor = factorize((K - sigma * M).tocsr(), backend=backend, spd=sigma < 0)
            apply, hu, u = _bordered_operator(factor, g, h)
        except FactorizationError:
            hu, u = 0.0, np.zeros(n)
        if abs(hu) > 1e-12 * np.linalg.norm(h) * np.linalg.norm(u):
            break
        sigma *= 1.0 + 0.01 * 3**attempt
    else:
        raise RuntimeError(f"no usable shift near {sigma:.6g} for the bordered pencil")
    op = spla.LinearOperator((n, n), matvec=apply, dtype=float)
    v0 = np.random.default_rng(0).standard_normal(n)
    v0 -= u * (h @ v0) / hu  # start in the operator's range (h x = 0)
    radius = abs(sigma) + hi
    k = min(count or 16, n - 2)
    while True:
        if symmetric:
            lam, X = spla.eigsh(K, k=k, M=M, sigma=sigma, OPinv=op, v0=v0, tol=0)
        else:
            lam, X = spla.eigs(K, k=k, M=M, sigma=sigma, OPinv=op, v0=v0, tol=0)
        if np.max(np.abs(lam - sigma)) > radius or k >= n - 2:
            break
        k = min(2 * k, n - 2)
    # the border entry from the solves (no cancellation in K x): mu = (lambda - sigma) nu,
    # nu = h (K - sigma M)^-1 M x / (h u)
    mu = (lam - sigma) * (h @ _solve(factor, np.asarray(M @ X))) / hu
    return _finish(K, M, g, lam, X, mu, band, "sparse", symmetric, zero_tol)


def transmission_zeros(K, M, g, h, band_hz, *, method: str = "auto", sigma: float | None = None,
                       count: int | None = None, zero_tol: float = 1e-8, backend: str = "auto",
                       factor=None):
    """Zeros inside ``band_hz`` of ``h (K - w^2 M)^-1 g``, computed for the model itself.

        [[K, g], [h, 0]] [x; mu] = w^2 [[M, 0], [0, 0]] [x; mu]

    Finite eigenvalues only (the pencil has at least two infinite ones). For ``h = g`` (collocated)
    the zeros are real ``w^2 >= 0``: the natural frequencies of the model constrained by
    ``g^T x = 0`` (a clamped DOF for a point force). Rigid-body modes need no special case: the
    shift keeps ``K - sigma M`` nonsingular. With ``r`` rigid-body modes a collocated pair sees one
    combination of them (the pole at ``w = 0`` of the FRF); the other ``r - 1`` are zeros at ``w = 0``
    that cancel rigid-body poles, returned as 0 and flagged ``decoupled``.

    Parameters
    ----------
    K, M : (n, n) sparse (full order) or dense (reduced).
    g : (n,) input vector, or (n, a) for every input; h : (n,) output row, or (m, n).
    band_hz : (f_lo, f_hi); zeros with ``f_lo <= sqrt(|w^2|) / 2 pi <= f_hi`` are returned.
    method : "sparse" (shift-invert ``eigsh``/``eigs`` on the bordered pencil), "dense" (QZ) or
        "auto" (dense below 400 DOFs or for dense ``K``).
    sigma : shift for "sparse" (default: below the band for ``h = g``, inside it otherwise).
    factor : a factorisation of ``K - sigma M`` (with ``sigma`` given) to reuse, e.g. the
        eigensolve's: a negative shift with ``|sigma|`` of the band's order still finds every zero
        in the band, since the search disc ``|lambda - sigma| <= |sigma| + lambda_hi`` holds it.
    count : first guess of the number of zeros nearest ``sigma`` to ask ARPACK for (doubled until
        the band is covered; default 16).
    zero_tol : zeros with ``|w^2| <= zero_tol w_hi^2`` are rigid-body modes the pair does not see:
        reported as exactly 0 (and flagged ``decoupled`` when they are).

    Returns
    -------
    Zeros for a SISO pair, or a list (outputs) of lists (inputs) of Zeros.
    """
    n = K.shape[0]
    band = _band_lambda(band_hz)
    G = _dense(g).reshape(n, -1)
    Hm = _dense(h).reshape(-1, n)
    if method == "auto":
        method = "dense" if (n < 400 or not sp.issparse(K)) else "sparse"
    if method not in ("sparse", "dense"):
        raise ValueError(f"method={method!r}: expected 'auto', 'sparse' or 'dense'")
    out = []
    for i in range(Hm.shape[0]):
        row = []
        for j in range(G.shape[1]):
            gj, hi = _vector(G[:, j], n, "g"), _vector(Hm[i], n, "h")
            symmetric = bool(np.array_equal(gj, hi))
            if method == "dense":
                row.append(_dense_zeros(K, M, gj, hi, band, symmetric, zero_tol))
            else:
                row.append(_sparse_zeros(K, M, gj, hi, band, symmetric, sigma, count, zero_tol,
                                         backend, factor if sigma is not None else None))
        out.append(row)
    if G.shape[1] == 1 and Hm.shape[0] == 1:
        return out[0][0]
    return out
