"""Statics of free and articulated structures: inertia relief, pseudo-flexibility, static gains.

A free-free (or articulated) model ``M x'' + K x = G u`` has a singular ``K`` whose null space is
spanned by the ``r`` rigid-body modes ``Phi_r`` (mechanism modes of released joints included). Its
static response is defined only for self-equilibrated loads. With ``Phi_r^T M Phi_r = I``:

    P = I - M Phi_r Phi_r^T                      (removes the rigid-body inertia loads)
    S = [[K_ww^-1, 0], [0, 0]]                   (flexibility with a determinate support c)
    F_e = P^T S P = sum_{flexible i} phi_i phi_i^T / omega_i^2

``F_e`` (the inertia-relief or elastic flexibility) is independent of the support set ``c`` and is
computed with one sparse factorisation, never with the modes. METHOD.md sections 5-7 build on it:
the pseudo-static gain ``E = H F_e G``, the truncation residual ``F_e G - Phi_kf Lambda_kf^-1
Phi_kf^T G`` (system-level EP&A) and residual attachment modes (component-level EP&A).

Every function works on plain sparse (full order) or dense (reduced) matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from fe import ModelError

from .factor import FactorizationError, factorize, spmm


class SupportError(ModelError):
    """A support set that is not statically determinate for the given rigid-body modes."""


class ConvergenceError(RuntimeError):
    """The iterative solve did not converge; ``x`` holds the last iterate."""

    def __init__(self, message: str, x: np.ndarray):
        super().__init__(message)
        self.x = x


# -- small helpers -----------------------------------------------------------------------------
def _dense(F) -> np.ndarray:
    """A dense float array of ``F`` (sparse or dense), 1-D inputs kept 1-D."""
    return np.asarray(F.toarray() if sp.issparse(F) else F, dtype=float)


def _csr(A) -> sp.csr_matrix:
    return sp.csr_matrix(A, dtype=float)


def _at(Phi: np.ndarray, F) -> np.ndarray:
    """``Phi^T F`` for a dense ``Phi`` (n, k) and a sparse or dense ``F`` (n, a)."""
    if sp.issparse(F):
        return spmm(F.T, Phi).T
    return Phi.T @ F


def mass_orthonormal(M, Phi_r) -> np.ndarray:
    """The rigid-body basis made M-orthonormal: ``Phi_r L^-T`` with ``L L^T = Phi_r^T M Phi_r``.

    Geometric rigid-body vectors (``Component.rigid_body_vectors()``) and eigensolver output are
    both accepted; the span is unchanged.
    """
    Phi_r = np.asarray(Phi_r, dtype=float).reshape(np.shape(Phi_r)[0], -1)
    if Phi_r.shape[1] == 0:
        return Phi_r
    Mrr = Phi_r.T @ (M @ Phi_r)
    L = np.linalg.cholesky(0.5 * (Mrr + Mrr.T))
    return sla.solve_triangular(L, Phi_r.T, lower=True).T


def _orthonormal_rows_basis(Phi_r: np.ndarray) -> np.ndarray:
    """An orthonormal basis ``Q`` of ``span(Phi_r)``: row norms of ``Q`` do not depend on the basis."""
    Q, _ = np.linalg.qr(Phi_r)
    return Q


# -- support sets ------------------------------------------------------------------------------
def determinacy(Phi_r, c) -> float:
    """How far the support ``c`` is from letting a rigid motion through, in ``[0, 1]``.

        d(c) = sigma_min(Q[c]) / max_i ||Q[i, :]||,    Q = orth(Phi_r)

    ``min ||Q[c] y|| / ||Q y||`` is the smallest fraction of a rigid motion that ``c`` sees, so
    ``d = 0`` exactly when some rigid motion vanishes on ``c``; the scaling by the largest row norm
    makes ``d`` independent of the model size. It does not depend on the basis of ``Phi_r``.
    """
    Phi_r = np.asarray(Phi_r, dtype=float)
    if Phi_r.shape[1] == 0:
        return 1.0
    Q = _orthonormal_rows_basis(Phi_r)
    s = np.linalg.svd(Q[np.asarray(c, dtype=np.int64)], compute_uv=False)
    return float(s.min() / np.linalg.norm(Q, axis=1).max())


def check_support(Phi_r, c, tol: float = 1e-8, labels=None) -> np.ndarray:
    """Raise :class:`SupportError` unless ``c`` is a statically determinate support for ``Phi_r``.

    ``c`` is determinate when it has as many DOFs as there are rigid-body modes and ``Phi_r[c]`` is
    nonsingular (no rigid motion vanishes on ``c``), measured by :func:`determinacy` ``>= tol``.

    Parameters
    ----------
    Phi_r : (n, r) rigid-body modes.
    c : DOF indices of the support.
    tol : smallest accepted :func:`determinacy`.
    labels : optional sequence (n,) of DOF names used in the error messages.

    Returns
    -------
    c as a sorted int array.
    """
    Phi_r = np.asarray(Phi_r, dtype=float)
    n, r = Phi_r.shape
    c = np.asarray(c, dtype=np.int64).ravel()

    def name(i):
        return str(labels[i]) if labels is not None else str(int(i))

    if np.any((c < 0) | (c >= n)):
        bad = [int(i) for i in c if not 0 <= i < n]
        raise SupportError(f"support DOFs {bad} do not exist (valid: 0..{n - 1})")
    if len(np.unique(c)) != len(c):
        raise SupportError(f"support DOFs [{', '.join(name(i) for i in c)}] repeat a DOF")
    if len(c) != r:
        raise SupportError(f"support DOFs [{', '.join(name(i) for i in c)}] are {len(c)} DOFs, "
                           f"but the model has {r} rigid-body modes: a statically determinate "
                           f"support holds exactly {r}")
    if r == 0:
        return c
    d = determinacy(Phi_r, c)
    if d < tol:
        # the rigid motion the support lets through, to tell the user which way it is free
        _, _, Vt = np.linalg.svd(Phi_r[c])
        q = Phi_r @ Vt[-1]
        moving = np.argsort(-np.abs(q))[:6]
        raise SupportError(f"support DOFs [{', '.join(name(i) for i in c)}] are not statically "
                           f"determinate: a rigid-body motion vanishes on them (determinacy "
                           f"{d:.3g} < {tol:g}); it moves DOFs "
                           f"[{', '.join(name(i) for i in moving)}] most. Choose DOFs that "
                           "restrain every rigid-body and mechanism mode, e.g. with "
                           "determinate_support()")
    return np.sort(c)


def determinate_support(Phi_r, exclude=None, tol: float = 1e-8) -> np.ndarray:
    """A statically determinate support set ``c`` (``r`` DOFs) chosen from the rigid-body modes.

    Pivoted QR of ``Q^T`` (``Q = orth(Phi_r)``, ``Q^T Pi = U R``) picks, one after the other, the
    DOF along which the rigid motions not yet restrained move most: the first ``r`` pivots make
    ``Q[c]`` nonsingular and well conditioned. This holds for any null space: a free body (the six
    DOFs it picks need not be on one node), several bodies joined by released joints (each
    mechanism mode gets a DOF on the part it moves), or a partly supported model.

    Why ``K_ww`` (``w`` = all DOFs but ``c``) is then nonsingular: let ``K`` be symmetric positive
    semidefinite with ``null(K) = span(Phi_r)``, and ``K_ww x_w = 0``. For ``x = [x_w; 0]`` (zero on
    ``c``), ``x^T K x = x_w^T K_ww x_w = 0``, so ``K x = 0`` (``K`` is semidefinite), so
    ``x = Phi_r q``: a rigid motion that vanishes on ``c``, ``Phi_r[c] q = 0``. ``Phi_r[c]`` is
    nonsingular, hence ``q = 0`` and ``x_w = 0``. Conversely a singular ``Phi_r[c]`` gives a rigid
    motion vanishing on ``c``, i.e. a null vector of ``K_ww``.

    Parameters
    ----------
    Phi_r : (n, r) rigid-body (and mechanism) modes, any basis.
    exclude : DOF indices not to use (e.g. interface DOFs); they are still loaded and solved for.
    tol : smallest accepted :func:`determinacy`.

    Returns
    -------
    c : sorted int array (r,).
    """
    Phi_r = np.asarray(Phi_r, dtype=float)
    n, r = Phi_r.shape
    if r == 0:
        return np.zeros(0, dtype=np.int64)
    allowed = np.ones(n, bool)
    if exclude is not None:
        allowed[np.asarray(exclude, dtype=np.int64)] = False
    cand = np.flatnonzero(allowed)
    if len(cand) < r:
        raise SupportError(f"only {len(cand)} DOFs are left to support {r} rigid-body modes")
    Q = _orthonormal_rows_basis(Phi_r)
    _, piv = sla.qr(Q[cand].T, mode="r", pivoting=True)
    return check_support(Phi_r, cand[piv[:r]], tol=tol)


# -- pseudo-flexibility ------------------------------------------------------------------------
@dataclass
class PseudoFlexibility:
    """``S = [[K_ww^-1, 0], [0, 0]]``: the flexibility of ``K`` held on the support ``c``.

    ``S F`` solves ``K_ww x_w = F_w`` with one sparse factorisation and sets ``x_c = 0``. For a
    self-equilibrated load (``Phi_r^T F = 0``) the support reactions vanish and ``K S F = F``.
    """

    n: int
    c: np.ndarray
    w: np.ndarray
    factor: object | None

    def solve(self, F) -> np.ndarray:
        """``x = S F`` for ``F`` of shape (n,) or (n, k), sparse or dense."""
        F = _dense(F)
        x = np.zeros(F.shape)
        if self.factor is not None and len(self.w):
            x[self.w] = self.factor.solve(F[self.w])
        return x

    __call__ = solve

    def __matmul__(self, F):
        return self.solve(F)


def pseudo_flexibility(K, c, backend: str = "auto") -> PseudoFlexibility:
    """Factorise ``K_ww`` (``w`` = every DOF not in the support ``c``) once: returns ``S``.

        S = [[K_ww^-1, 0], [0, 0]]   (rows/columns of ``w`` and ``c``)

    ``K_ww`` is positive definite when ``c`` is statically determinate (see
    :func:`determinate_support`), so a Cholesky-type factorisation is used.
    """
    n = K.shape[0]
    c = np.asarray(c, dtype=np.int64)
    w = np.setdiff1d(np.arange(n), c)
    if not len(w):
        fac = None
    elif sp.issparse(K):
        fac = factorize(_csr(K)[w][:, w], backend=backend, spd=True)
    else:  # a reduced model's dense K: a sparse solver's setup would cost more than the solve
        fac = DenseCholesky(np.asarray(K, dtype=float)[np.ix_(w, w)])
    return PseudoFlexibility(n, np.sort(c), w, fac)


class DenseCholesky:
    """``A = L L^T`` of a dense symmetric positive definite ``A`` (LAPACK): ``solve(b)``.

    Raises :class:`reduction.factor.FactorizationError` when ``A`` is not positive definite, as
    the sparse backends do.
    """

    backend = "lapack"

    def __init__(self, A: np.ndarray):
        try:
            self._cf = sla.cho_factor(A, lower=True, check_finite=False)
        except np.linalg.LinAlgError as e:
            raise FactorizationError(f"the matrix is not positive definite ({e})") from None
        self.n = A.shape[0]

    def solve(self, b) -> np.ndarray:
        """``x = A^{-1} b`` for ``b`` of shape ``(n,)`` or ``(n, k)``."""
        return sla.cho_solve(self._cf, np.asarray(b, dtype=float), check_finite=False)


# -- inertia relief ----------------------------------------------------------------------------
@dataclass
class InertiaRelief:
    """The projector ``P = I - M Phi_r Phi_r^T`` of METHOD.md 5 and its transpose.

    ``P F`` subtracts the rigid-body inertia loads from ``F`` (``Phi_r^T P F = 0``: the result is
    self-equilibrated); ``P^T x = x - Phi_r Phi_r^T M x`` removes the rigid part of a displacement
    (``Phi_r^T M P^T x = 0``).
    """

    Phi_r: np.ndarray
    MPhi_r: np.ndarray
    M: object

    @classmethod
    def of(cls, M, Phi_r) -> InertiaRelief:
        Phi_r = mass_orthonormal(M, Phi_r)
        return cls(Phi_r, np.asarray(M @ Phi_r).reshape(Phi_r.shape), M)

    def loads(self, F) -> np.ndarray:
        """``P F``."""
        F = _dense(F)
        return F - self.MPhi_r @ _at(self.Phi_r, F)

    def displacements(self, x) -> np.ndarray:
        """``P^T x``."""
        x = _dense(x)
        return x - self.Phi_r @ _at(self.MPhi_r, x)


def elastic_flexibility_apply(K, M, Phi_r, F, support=None, factor=None, *, method="support",
                              sigma=None, refine: int = 1, tol=1e-13, maxiter=2000,
                              backend="auto") -> np.ndarray:
    """``X = F_e F``, the elastic (inertia-relief) flexibility applied to loads ``F`` (n, k).

        F_e F = P^T S P F = sum_{flexible i} phi_i phi_i^T F / omega_i^2,   P = I - M Phi_r Phi_r^T

    i.e. the static deformation under ``F`` balanced by rigid-body inertia, with no rigid part
    (``Phi_r^T M X = 0``), computed without the modes. Two independent ways:

    ``method="support"``
        one sparse factorisation of ``K_ww`` on a determinate support (``factor``: a
        :class:`PseudoFlexibility` to reuse; ``support``: the DOFs ``c``; default
        :func:`determinate_support`), then ``refine`` steps of iterative refinement
        ``X += P^T S P (F - K X)``. The supported solution ``S P F`` carries a rigid-body part
        that can be much larger than ``X`` (a load far from the support, a mechanism), and
        ``P^T`` removes it by cancellation: the factorisation's error, relative to ``S P F``,
        is then amplified by ``||S P F|| / ||X||``. The residual of the elastic part ``X``
        carries no such rigid part, so one step restores full accuracy.
    ``method="shifted"``
        preconditioned conjugate gradients for ``K X = P F`` on the M-orthogonal complement of the
        rigid modes (``Phi_r^T M X = 0``), preconditioned by ``P^T (K - sigma M)^-1 P``
        (``factor``: the factorisation of ``K - sigma M`` from the eigensolve, ``sigma < 0``). The
        preconditioned operator has eigenvalues ``omega_i^2 / (omega_i^2 - sigma)`` on the flexible
        modes, so its condition number is ``1 + |sigma| / omega_1^2`` and few iterations are needed.

    Parameters
    ----------
    K, M : (n, n) sparse or dense; ``K`` positive semidefinite with ``null(K) = span(Phi_r)``.
    Phi_r : (n, r) rigid-body modes (made M-orthonormal here).
    F : (n,) or (n, k) loads, sparse or dense.
    refine : iterative-refinement steps of ``method="support"``.
    tol, maxiter : relative residual (in the preconditioner's norm) at which CG stops, and its
        iteration limit (``method="shifted"``).
    """
    relief = InertiaRelief.of(M, Phi_r)
    PF = relief.loads(F)
    if method == "support":
        if factor is None:
            c = (determinate_support(relief.Phi_r) if support is None
                 else check_support(relief.Phi_r, support))
            factor = pseudo_flexibility(K, c, backend=backend)
        X = relief.displacements(factor.solve(PF))
        for _ in range(refine):
            X = X + relief.displacements(factor.solve(relief.loads(PF - spmm(K, X))))
        return X
    if method == "shifted":
        if sigma is None:
            from .eigen import default_shift
            sigma = default_shift(K, M)
        if factor is None:
            factor = factorize(_csr(K - sigma * M), backend=backend, spd=sigma < 0)
        X = _pcg(lambda p: spmm(K, p),
                 lambda r: relief.displacements(factor.solve(relief.loads(r))),
                 PF, tol=tol, maxiter=maxiter)
        return relief.displacements(X)
    raise ValueError(f"method={method!r}: expected 'support' or 'shifted'")


def _pcg(apply_A, apply_B, b: np.ndarray, tol: float, maxiter: int) -> np.ndarray:
    """Preconditioned CG on every column of ``b`` at once (each column its own step lengths).

    Stops when ``sqrt(r^T B r) <= tol sqrt(b^T B b)`` column by column.
    """
    vec = b.ndim == 1
    b2 = b[:, None] if vec else b
    x = np.zeros_like(b2)
    r = b2.copy()
    z = apply_B(r)
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    target = tol * np.sqrt(np.abs(rz))
    for _ in range(maxiter):
        active = np.sqrt(np.abs(rz)) > target
        if not active.any():
            return x[:, 0] if vec else x
        q = apply_A(p)
        pq = np.einsum("ij,ij->j", p, q)
        alpha = np.where(active, rz / np.where(active, pq, 1.0), 0.0)
        x += alpha * p
        r -= alpha * q
        z = apply_B(r)
        rz_new = np.einsum("ij,ij->j", r, z)
        beta = np.where(active, rz_new / np.where(active, rz, 1.0), 0.0)
        p = z + beta * p
        rz = np.where(active, rz_new, rz)
    worst = float(np.max(np.sqrt(np.abs(rz)) / np.maximum(target / tol, 1e-300)))
    raise ConvergenceError(f"preconditioned CG did not reach {tol:g} in {maxiter} iterations "
                           f"(relative residual {worst:.3g})", x[:, 0] if vec else x)


def elastic_response(K, M, modes, G, Phi_r=None) -> np.ndarray:
    """``F_e G`` (n, a), reusing an eigensolve's factorisation of ``K - sigma M`` when it has one.

    With all computed modes ``Phi`` deflated (``modes``: a :class:`reduction.eigen.Modes`),

        F_e G = Phi_f Lambda_f^-1 Phi_f^T G + Y,   K Y = (I - M Phi Phi^T) G,  Phi^T M Y = 0

    and ``Y`` by :func:`elastic_flexibility_apply` ``method="shifted"``: preconditioned by
    ``(K - sigma M)^-1`` on the complement of the computed modes its condition number is
    ``1 + |sigma| / omega_(k+1)^2`` instead of ``1 + |sigma| / omega_1^2``, so a few solves do.
    Without a factorisation (or if CG does not converge) the support method's own factorisation
    is used, with the rigid-body modes ``Phi_r`` (default: the modes' rigid ones).
    """
    n = K.shape[0]
    Phi_r = modes.Phi[:, : modes.n_rigid] if Phi_r is None else Phi_r
    factor, sigma = getattr(modes, "factor", None), getattr(modes, "sigma", None)
    if factor is not None and sigma is not None and sigma < 0:
        try:
            Y = elastic_flexibility_apply(K, M, modes.Phi, G, factor=factor, method="shifted",
                                          sigma=sigma)
            Pf = modes.Phi[:, modes.n_rigid:]
            g = _at(Pf, G).reshape(Pf.shape[1], -1)
            return Pf @ (g / modes.omega2[modes.n_rigid:][:, None]) + Y.reshape(n, -1)
        except ConvergenceError:
            pass  # the support method below
    return elastic_flexibility_apply(K, M, Phi_r, G).reshape(n, -1)


# -- gains and residual vectors ----------------------------------------------------------------
def pseudo_static_gain(K, M, G, H, Phi_r, support=None, factor=None, *, method="support",
                       sigma=None, refine: int = 1, backend="auto") -> np.ndarray:
    """Pseudo-static gain ``E = H F_e G`` (m x a) by one sparse solve (METHOD.md 5).

        E = H P^T S P G = H Phi_f Lambda_f^-1 Phi_f^T G

    the flexible modes' static contribution (``H K^-1 G`` when there are no rigid-body modes).
    ``G`` (n, a) and ``H`` (m, n) may be sparse; other arguments as
    :func:`elastic_flexibility_apply`.
    """
    X = elastic_flexibility_apply(K, M, Phi_r, G, support=support, factor=factor, method=method,
                                  sigma=sigma, refine=refine, backend=backend)
    X = X.reshape(X.shape[0], -1)
    return np.asarray(H @ X)


def modal_gain(omega2, Phi, G, H, n_rigid: int) -> np.ndarray:
    """Pseudo-static gain from modes: ``E = H Phi_f Lambda_f^-1 Phi_f^T G`` (m x a).

    ``Phi`` (n, k) M-orthonormal, ``omega2`` (k,), the first ``n_rigid`` rigid (left out).
    """
    omega2 = np.asarray(omega2, dtype=float)[n_rigid:]
    Phi_f = np.asarray(Phi)[:, n_rigid:]
    m, a = H.shape[0], G.shape[1] if G.ndim == 2 else 1
    if not len(omega2):  # no flexible mode: no flexible contribution (reshape(0, -1) failed)
        return np.zeros((m, a))
    g = _at(Phi_f, G).reshape(len(omega2), -1)
    h = np.asarray(H @ Phi_f).reshape(-1, len(omega2))
    return h @ (g / omega2[:, None])


def truncation_residual(F_e_G, Phi_kf, omega2_kf, G) -> np.ndarray:
    """Static contribution of the truncated modes, without them (METHOD.md 6):

        Phi_na = F_e G - Phi_kf Lambda_kf^-1 Phi_kf^T G   (= Phi_nt Lambda_tt^-1 Phi_nt^T G)

    ``F_e_G`` from :func:`elastic_flexibility_apply`; ``Phi_kf`` (n, kf) the kept flexible modes.
    """
    F_e_G = _dense(F_e_G)
    F_e_G = F_e_G.reshape(F_e_G.shape[0], -1)
    Phi_kf = np.asarray(Phi_kf, dtype=float)
    if Phi_kf.shape[1] == 0:  # (no kept flexible mode: numpy's "cannot reshape array of size
        # 0 into shape (0,newaxis)", named as bad input, fuzz round 23)
        return F_e_G.copy()
    g = _at(Phi_kf, G).reshape(Phi_kf.shape[1], -1)
    return F_e_G - Phi_kf @ (g / np.asarray(omega2_kf, dtype=float)[:, None])


def unit_loads(n: int, dofs) -> sp.csr_matrix:
    """``F_a`` (n x a): a unit load on each DOF of ``dofs`` (METHOD.md 7: ``[0_wa; I_aa; 0_ca]``)."""
    dofs = np.asarray(dofs, dtype=np.int64).ravel()
    return sp.csr_matrix((np.ones(len(dofs)), (dofs, np.arange(len(dofs)))), shape=(n, len(dofs)))


def residual_attachment_modes(K, M, Theta_r, Theta_f, omega2_f, a_dofs=None, support=None, *,
                              factor=None, backend="auto", F_a=None, F_e_F_a=None) -> np.ndarray:
    """Residual inertia-relief attachment modes of a component (METHOD.md 7), (n, a):

        Psi_res = (P^T S P - Theta_f Lambda_f^-1 Theta_f^T) F_a,   P = I - M Theta_r Theta_r^T

    ``F_a`` puts a unit load on each DOF of ``a_dofs`` (or is given: e.g. rows of ``T`` for a
    connection on a dependent node). ``Theta_r`` spans the component's rigid-body modes;
    ``Theta_f`` (M-orthonormal, ``Theta_f^T K Theta_f = Lambda_f``) are the component's kept
    flexible modes (exact eigenvectors or Ritz vectors of a projection). The support ``c``
    defaults to :func:`determinate_support` avoiding the ``a`` set. ``F_e_F_a``, the elastic
    flexibility applied to ``F_a`` computed before (it depends on the component and its loads
    only), saves the solve.

    Properties (used by the tests): ``Theta_r^T M Psi_res = 0`` and ``Theta_f^T K Psi_res = 0``
    always; ``Theta_f^T M Psi_res = 0`` too when ``Theta_f`` are exact eigenvectors of ``(K, M)``;
    ``K Psi_res = P F_a - K Theta_f Lambda_f^-1 Theta_f^T F_a``.
    """
    n = K.shape[0]
    if F_a is None:
        F_a = unit_loads(n, a_dofs)
    if F_e_F_a is None:
        F_e_F_a = attachment_flexibility(K, M, Theta_r, F_a, support, factor=factor,
                                         backend=backend, a_dofs=a_dofs)
    return truncation_residual(F_e_F_a, Theta_f, omega2_f, F_a)


def attachment_flexibility(K, M, Theta_r, F_a, support=None, *, factor=None, backend="auto",
                           a_dofs=None) -> np.ndarray:
    """``P^T S P F_a``: the elastic flexibility applied to a component's attachment loads.

    Without rigid-body modes (a supported component) ``K^-1 F_a``. The support defaults to a
    determinate set avoiding ``a_dofs`` (the loaded DOFs) where there is one.
    """
    if Theta_r.shape[1] and factor is None and support is None and a_dofs is not None:
        Phi_r = mass_orthonormal(M, Theta_r)
        try:
            support = determinate_support(Phi_r, exclude=a_dofs)
        except SupportError:  # the a set covers what must be held: any determinate set will do
            support = determinate_support(Phi_r)
    return elastic_flexibility_apply(K, M, Theta_r, F_a, support=support, factor=factor,
                                     backend=backend)
