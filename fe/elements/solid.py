"""Linear elastic solids assembled by scikit-fem on the sub-mesh of the solid cells.

For each group of cells scikit-fem builds, over ``ElementVector`` of the cell's element,

    K = int_V  eps(v) : C eps(u) dV,    C eps = 2 mu eps + lambda tr(eps) I,
    M = int_V  rho  u . v dV,

with ``lambda = E nu / ((1 + nu)(1 - 2 nu))`` and ``mu = E / (2 (1 + nu))``. The matrices are mapped
to the builder's translational slots ``6 node + (0, 1, 2)``: solid nodes have three DOFs, their
rotations stay inactive, and joints attach to solids through rigid spiders.

Supported meshio cell types (VTK node order, as meshio gives every format):

=================  ======================  ==========================================================
meshio type        scikit-fem element      geometry
=================  ======================  ==========================================================
``tetra``          ``ElementTetP1``        affine
``tetra10``        ``ElementTetP2``        isoparametric (curved mid-side nodes honoured)
``hexahedron``     ``ElementHex1``         trilinear
``hexahedron20``   ``ElementHexS2``        trilinear: mid-side nodes must lie on the edge midpoints
``wedge``          ``ElementWedge1``       linear x linear
``wedge15``        ``ElementWedgeS2``      isoparametric (curved mid-side nodes honoured,
                                           :mod:`fe.elements.wedge15`)
=================  ======================  ==========================================================

An element is degenerate when the scaled Jacobian ``det[a b c] / (|a||b||c|)`` of the edges at one
of its corners is below ``1e-8`` in magnitude, or changes sign between corners (a twisted or
mis-numbered element). A uniformly inverted element (mirrored node order) is accepted: scikit-fem
integrates with ``|det J|``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import skfem
from skfem.helpers import dot, sym_grad
from skfem.models.elasticity import lame_parameters, linear_elasticity

from ..component import ComponentBuilder, ModelError
from .wedge15 import ElementWedgeS2, MeshWedgeS2

# meshio (VTK) hexahedron -> scikit-fem MeshHex1 local order; the permutation skfem.io.meshio uses
_HEX_TO_SKFEM = np.array([0, 4, 3, 1, 7, 5, 2, 6])

_HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
              (0, 4), (1, 5), (2, 6), (3, 7)]
_TET_EDGES = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]
# VTK's quadratic wedge (meshio's wedge15, Abaqus's C3D15): mid-side nodes 6..14 on these edges
_WEDGE15_EDGES = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5)]


@dataclass(frozen=True)
class _SolidType:
    """How one meshio cell type maps onto scikit-fem."""

    nnodes: int
    nvert: int
    mesh: type
    element: type
    to_skfem: np.ndarray  # meshio vertex order -> skfem vertex order
    corners: tuple  # per corner: (i, j, k, l) with edges i->j, i->k, i->l right-handed
    edges: tuple = ()  # mid-side nodes nvert.. lie on these meshio vertex pairs
    isoparametric: bool = False


_HEX_CORNERS = ((0, 1, 3, 4), (1, 2, 0, 5), (2, 3, 1, 6), (3, 0, 2, 7),
                (4, 7, 5, 0), (5, 4, 6, 1), (6, 5, 7, 2), (7, 6, 4, 3))
_TET_CORNERS = ((0, 1, 2, 3),)
_WEDGE_CORNERS = ((0, 1, 2, 3), (1, 2, 0, 4), (2, 0, 1, 5),
                  (3, 5, 4, 0), (4, 3, 5, 1), (5, 4, 3, 2))

SOLID_TYPES = {
    "tetra": _SolidType(4, 4, skfem.MeshTet1, skfem.ElementTetP1, np.arange(4), _TET_CORNERS),
    "tetra10": _SolidType(10, 4, skfem.MeshTet1, skfem.ElementTetP2, np.arange(4), _TET_CORNERS,
                          tuple(_TET_EDGES), isoparametric=True),
    "hexahedron": _SolidType(8, 8, skfem.MeshHex1, skfem.ElementHex1, _HEX_TO_SKFEM,
                             _HEX_CORNERS),
    "hexahedron20": _SolidType(20, 8, skfem.MeshHex1, skfem.ElementHexS2, _HEX_TO_SKFEM,
                               _HEX_CORNERS, tuple(_HEX_EDGES)),
    "wedge": _SolidType(6, 6, skfem.MeshWedge1, skfem.ElementWedge1, np.arange(6),
                        _WEDGE_CORNERS),
    "wedge15": _SolidType(15, 6, skfem.MeshWedge1, ElementWedgeS2, np.arange(6),
                          _WEDGE_CORNERS, tuple(_WEDGE15_EDGES)),
}


def add_solids(builder: ComponentBuilder, points_index, cells, cell_type: str, *, E: float,
               nu: float, rho: float, what: str = "solid", lumped: bool = False,
               massless_ok: bool = False, stiffness_quadrature=None,
               incompatible: bool = False, lumping: str = "hrz", cell_ids=None,
               C=None) -> None:
    """Add linear elastic solid cells (stiffness and consistent mass) to ``builder``.

    Parameters
    ----------
    builder : ComponentBuilder
    points_index : array of int or None
        Builder node of each point number used in ``cells`` (``node = points_index[cells]``);
        ``None`` when ``cells`` already hold builder node indices.
    cells : (E, nnodes) int
        Connectivity in meshio (VTK) order.
    cell_type : str
        A key of :data:`SOLID_TYPES`.
    E, nu, rho : float
        Young's modulus, Poisson's ratio (``-1 < nu < 0.5``), density.
    C : (6, 6) array, optional
        An anisotropic elasticity in the basic axes on engineering strains ``(xx, yy, zz, xy,
        yz, xz)`` (a Nastran MAT9's ``G_ij``), symmetric positive definite; ``E`` and ``nu`` are
        then not used (``sigma = C eps`` at every point, in every element formulation).
    what : str
        Names the item in error messages (e.g. ``'[[solid]] #1 cells="hub"'``).
    lumped : bool
        A diagonal mass: the row sums of the consistent mass for linear cells; for quadratic
        cells (whose corner row sums are negative) its diagonal scaled to the same total mass
        per direction (HRZ, over the block).
    massless_ok : bool
        Accept ``rho = 0`` (a Nastran MAT1 without RHO).
    stiffness_quadrature : (points, weights) on the reference cell, optional
        The rule for ``K`` instead of scikit-fem's (e.g. :data:`TET_DEGREE3`, Nastran's for
        the 10-node CTETRA); ``M`` keeps scikit-fem's.
    incompatible : bool or ``"nastran"``
        ``hexahedron`` cells: the stiffness of :func:`hex8_incompatible_stiffness` (Wilson's
        incompatible modes) instead of the trilinear brick's; ``"nastran"``: MSC's CHEXA
        (:func:`hex8_nastran_stiffness`). ``M`` the same.
    cell_ids : array of int, optional
        Names of the cells in error messages (e.g. Nastran EIDs); default their 0-based index.
    lumping : ``"hrz"`` or ``"midside"``
        The lumped mass of quadratic cells: HRZ (above), or for ``tetra10`` and
        ``hexahedron20`` Nastran's (:func:`_midside_lump`: the corners none, the mid-side nodes
        equal shares of the cell, a sixth and a twelfth).
    """
    where = f"{builder.source}: {what}"
    spec = _solid_type(cell_type, where)
    if C is None:
        _check_material(E, nu, rho, where, massless_ok)
    else:
        C = _check_elasticity(C, rho, where, massless_ok)
    conn = np.asarray(cells, dtype=np.int64)
    if points_index is not None:
        conn = np.asarray(points_index, dtype=np.int64)[conn]
    if conn.ndim != 2 or conn.shape[1] != spec.nnodes:
        raise ModelError(f"{where}: {cell_type} cells need {spec.nnodes} nodes each, "
                         f"got an array of shape {conn.shape}")
    if len(conn) == 0:
        raise ModelError(f"{where}: no {cell_type} cells")
    if conn.min() < 0 or conn.max() >= len(builder.nodes):
        raise ModelError(f"{where}: cells name nodes outside 0..{len(builder.nodes) - 1}")
    X = builder.nodes
    _check_jacobians(X[conn[:, : spec.nvert]], spec, where, cell_ids=cell_ids)
    if cell_type == "tetra10":
        _check_tet10_jacobians(X[conn], where, cell_ids)
    basis, raw = _basis_and_slots(X, conn, spec, where, cell_ids)
    if incompatible and cell_type != "hexahedron":
        raise ModelError(f"{where}: incompatible modes are for hexahedron cells, not {cell_type}")
    if lumping not in ("hrz", "midside") or (lumping == "midside" and
                                              cell_type not in ("tetra10", "hexahedron20")):
        raise ModelError(f"{where}: lumping {lumping!r}: 'hrz', or 'midside' for tetra10 and "
                         "hexahedron20 cells")
    if incompatible:
        K = None
        Ke = hex8_nastran_stiffness(X[conn], E, nu, C=C) if incompatible == "nastran" else \
            hex8_incompatible_stiffness(X[conn], E, nu, C=C)
        builder.add_elements((6 * conn[:, :, None] + np.arange(3)).reshape(len(conn), 24), Ke)
    else:
        kbasis = basis if stiffness_quadrature is None else skfem.Basis(
            basis.mesh, basis.elem, quadrature=stiffness_quadrature)
        form = linear_elasticity(*lame_parameters(E, nu)) if C is None else \
            anisotropic_elasticity(C)
        K = skfem.asm(form, kbasis)
        if stiffness_quadrature is not None and np.any(stiffness_quadrature[1] < 0):
            _check_definite(form, kbasis, X, conn, spec, where, cell_ids)
    if lumped and lumping == "midside":
        M = _midside_lump(_mass_form(rho), basis)
    elif lumped and spec.nnodes != spec.nvert:
        M = _hrz(_mass_form(rho), basis)
    else:
        M = skfem.asm(_mass_form(rho), basis)
        if lumped:
            M = _lump(M)
    builder.add_matrix(raw, K, M)


def _check_definite(form, basis, X, conn, spec, where, cell_ids) -> None:
    """A ModelError naming the cells whose stiffness a rule with negative weights (the degree-3
    rule's centre) has made indefinite: curved 10-node tetrahedra whose mid-side nodes lie far
    off their edges (one node moved 17% of its edge inwards is enough). Only cells with a
    mid-side node off its edge's midpoint by more than 1% of the edge are examined (the rule is
    exact on straight edges)."""
    pairs = np.array(spec.edges)
    a, b, m = X[conn[:, pairs[:, 0]]], X[conn[:, pairs[:, 1]]], X[conn[:, spec.nvert:]]
    off = np.linalg.norm(m - 0.5 * (a + b), axis=2) / np.linalg.norm(b - a, axis=2)
    curved = np.flatnonzero(off.max(axis=1) > 1e-2)
    if len(curved) == 0:
        return
    Ke = np.moveaxis(_cell_matrices(form, basis), 2, 0)[curved]
    lam = np.linalg.eigvalsh(0.5 * (Ke + np.swapaxes(Ke, 1, 2)))
    bad = curved[lam[:, 0] < -1e-9 * np.abs(lam).max(axis=1)]
    if len(bad):
        ids = bad if cell_ids is None else np.asarray(cell_ids)[bad]
        shown = ", ".join(str(int(i)) for i in ids[:10]) + (" ..." if len(ids) > 10 else "")
        raise ModelError(f"{where}: the stiffness of {len(bad)} cell(s) ({shown}) is not positive "
                         "semidefinite under the 5-point rule (Nastran's CTETRA10): their "
                         f"mid-side nodes lie up to {100 * off[bad].max():.0f}% of an edge off "
                         "the edge; straighten the edges or refine the mesh")


TET_DEGREE3 = (np.array([[0.25, 0.5, 1 / 6, 1 / 6, 1 / 6],
                         [0.25, 1 / 6, 0.5, 1 / 6, 1 / 6],
                         [0.25, 1 / 6, 1 / 6, 0.5, 1 / 6]]),
               np.array([-4 / 5, 9 / 20, 9 / 20, 9 / 20, 9 / 20]) / 6)
"""The 5-point rule of degree 3 on the reference tetrahedron (centre weight negative; weights
sum to its volume 1/6). MSC Nastran integrates the 10-node CTETRA's stiffness with it: on the
curved CTETRA10 pair of pyNastran's models/complex/tet10 it reproduces the f06's static
response to 1e-7, where the exact integral of scikit-fem is 1e-2 off (on straight-edged
elements every rule of degree >= 2 gives the same K)."""


# -- 8-node bricks that do not lock in bending: Wilson's, and Nastran's CHEXA --------------------
_HEX_XI = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                    [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)  # meshio order
_HEX_GAUSS = _HEX_XI / np.sqrt(3.0)  # 2 x 2 x 2, weight 1 each
_VOIGT_PAIRS = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2)]  # xx yy zz xy yz xz


def _hex8_gradients(g, X):
    """Trilinear shape-function derivatives ``dN`` (3, 8) by ``xi`` at ``g`` and the Jacobians
    ``J`` (E, 3, 3), ``J[d, k] = dx_k / dxi_d``, of the bricks ``X`` (E, 8, 3)."""
    f = 1.0 + _HEX_XI * g
    dN = np.stack([_HEX_XI[:, 0] * f[:, 1] * f[:, 2], f[:, 0] * _HEX_XI[:, 1] * f[:, 2],
                   f[:, 0] * f[:, 1] * _HEX_XI[:, 2]]) / 8.0
    return dN, np.einsum("da,eak->edk", dN, X)


def isotropic_voigt(E: float, nu: float) -> np.ndarray:
    """The isotropic elasticity (6, 6) on engineering strains ``(xx, yy, zz, xy, yz, xz)``."""
    lam, mu = lame_parameters(E, nu)
    C = np.zeros((6, 6))
    C[:3, :3] = lam
    C[np.arange(3), np.arange(3)] += 2 * mu
    C[np.arange(3, 6), np.arange(3, 6)] = mu
    return C


def anisotropic_elasticity(C):
    """scikit-fem's bilinear form ``int eps(v)^T C eps(u) dV`` of a constant (6, 6) ``C`` on
    engineering strains ``(xx, yy, zz, xy, yz, xz)``."""
    C = np.asarray(C, float)

    def voigt(u):
        e = sym_grad(u)
        return [e[0, 0], e[1, 1], e[2, 2], 2 * e[0, 1], 2 * e[1, 2], 2 * e[0, 2]]

    @skfem.BilinearForm
    def form(u, v, w):
        eu, ev = voigt(u), voigt(v)
        return sum(C[i, j] * eu[j] * ev[i] for i in range(6) for j in range(6) if C[i, j])

    return form


def _check_elasticity(C, rho, where: str, massless_ok: bool) -> np.ndarray:
    """A (6, 6) elasticity: finite, symmetric, positive definite; ``rho`` as for E, nu."""
    C = np.asarray(C, float)
    if C.shape != (6, 6) or not np.isfinite(C).all():
        raise ModelError(f"{where}: the elasticity must be a finite 6 x 6 matrix")
    scale = np.abs(C).max()
    if np.abs(C - C.T).max() > 1e-12 * scale:
        raise ModelError(f"{where}: the elasticity is not symmetric")
    lam = np.linalg.eigvalsh(C)
    if not lam[0] > 1e-12 * lam[-1]:
        raise ModelError(f"{where}: the elasticity is not positive definite (its eigenvalues "
                         f"run from {lam[0]:.4g} to {lam[-1]:.4g}): no strain may cost zero "
                         "or negative energy")
    if not (np.isfinite(rho) and (rho > 0 or massless_ok and rho == 0)):
        raise ModelError(f"{where}: rho must be {'>= 0' if massless_ok else '> 0'}, got {rho}")
    return C


def _strain_rows(B, dNx, cols):
    """Fill the engineering strains ``(exx, eyy, ezz, gxy, gyz, gxz)`` (E, 6, .) of a field
    whose component ``c`` at the columns ``cols[c]`` has the gradients ``dNx`` (E, 3, k)."""
    cx, cy, cz = cols
    B[:, 0, cx], B[:, 1, cy], B[:, 2, cz] = dNx[:, 0], dNx[:, 1], dNx[:, 2]
    B[:, 3, cx], B[:, 3, cy] = dNx[:, 1], dNx[:, 0]
    B[:, 4, cy], B[:, 4, cz] = dNx[:, 2], dNx[:, 1]
    B[:, 5, cx], B[:, 5, cz] = dNx[:, 2], dNx[:, 0]


def hex8_incompatible_stiffness(X, E: float, nu: float, C=None) -> np.ndarray:
    """Stiffness (E, 24, 24) of 8-node hexahedra with Wilson's incompatible modes, condensed.

    The trilinear field plus ``(1 - xi^2, 1 - eta^2, 1 - zeta^2)`` on each displacement
    component (9 internal DOFs, Wilson, Taylor & Beresford 1976), their gradients taken with
    the centre's Jacobian ``J0`` and scaled by ``det J0 / det J`` (Taylor's correction, so that
    ``int B_a dV = 0`` and the patch test is passed on distorted cells); 2 x 2 x 2 Gauss;
    ``K = K_uu - K_ua K_aa^-1 K_au``. A rectangular brick is then exact in pure bending, where
    the trilinear brick locks (a cantilever one brick thick: +24% in its first frequency).
    (Nastran's CHEXA is :func:`hex8_nastran_stiffness`: 2% softer than this on a plate.)

    ``X`` (E, 8, 3) corner coordinates in meshio (VTK) order; DOFs ``(ux, uy, uz)`` per node.
    """
    from .shell import _solve_spd_stack

    X = np.asarray(X, float)
    n = len(X)
    C = isotropic_voigt(E, nu) if C is None else np.asarray(C, float)  # (or a MAT9's)
    _, J0 = _hex8_gradients(np.zeros(3), X)
    det0, inv0 = np.linalg.det(J0), np.linalg.inv(J0)
    cols = [np.arange(8) * 3 + c for c in range(3)]
    bubble = [24 + 3 * c + np.arange(3) for c in range(3)]  # a_c,xi  a_c,eta  a_c,zeta
    K = np.zeros((n, 33, 33))
    for g in _HEX_GAUSS:
        dN, J = _hex8_gradients(g, X)
        det, inv = np.linalg.det(J), np.linalg.inv(J)
        B = np.zeros((n, 6, 33))
        _strain_rows(B, inv @ dN, cols)  # d/dx = J^-1 d/dxi
        dP = np.diag(-2.0 * g)  # d(1 - xi_i^2)/dxi_d
        _strain_rows(B, (inv0 @ dP) * (det0 / det)[:, None, None], bubble)
        # (|det J|: a mirrored node order is accepted, as scikit-fem's bricks)
        K += np.abs(det)[:, None, None] * np.swapaxes(B, 1, 2) @ (C @ B)
    Kua = K[:, :24, 24:]
    return K[:, :24, :24] - Kua @ _solve_spd_stack(K[:, 24:, 24:], np.swapaxes(Kua, 1, 2))


def _voigt_transforms(A) -> np.ndarray:
    """(E, 6, 6): engineering Voigt strains ``(xx, yy, zz, xy, yz, xz)`` of ``A e A^T`` from
    those of ``e``, for (E, 3, 3) ``A``."""
    T = np.zeros((len(A), 6, 6))
    for q, (a, b) in enumerate(_VOIGT_PAIRS):
        e = np.zeros((3, 3))
        e[a, b] = e[b, a] = 1.0 if a == b else 0.5
        eps = A @ e @ np.swapaxes(A, 1, 2)
        for r, (i, j) in enumerate(_VOIGT_PAIRS):
            T[:, r, q] = eps[:, i, j] * (1.0 if i == j else 2.0)
    return T


# the normal-strain bubbles of Nastran's CHEXA: (1 - xi_d^2) on displacement d, and (1 - xi_d^2)
# xi_e (e != d), whose normal strains xi_d xi_e carry a twist mode's (u_d = xi_1 xi_2 xi_3)
# normal strain with E, Poisson's coupling relieved, as MSC's does
_HEX_BUBBLES = [(d, None) for d in range(3)] + [(d, e) for d in range(3) for e in range(3)
                                                  if e != d]


def hex8_nastran_stiffness(X, E: float, nu: float, C=None) -> np.ndarray:
    """Stiffness (E, 24, 24) of 8-node bricks as MSC Nastran's CHEXA ("reduced shear
    integration with bubble functions"): the covariant shear strains sampled on the element's
    lines (``e_12`` on ``xi = eta = 0``, ``e_23`` on ``eta = zeta = 0``, ``e_13`` on ``xi =
    zeta = 0``, linear along them from the two Gauss points), the normal ones at the 2 x 2 x 2
    Gauss points with the nine bubbles that enter them, ``(1 - xi_d^2) a_d g_d`` and ``(1 -
    xi_d^2) xi_e b_de g_d`` for ``e != d`` (``g_d`` the centre's covariant base vectors; only
    their normal strains ``e_dd``, with the centre's Jacobian scaled by ``det J0 / det J``,
    Taylor's correction), condensed; Cartesian strains ``J^-1 e J^-T`` at each Gauss point.
    The six ``xi_d xi_e`` bubbles relieve Poisson's coupling of the twist modes (``u_d = xi_1
    xi_2 xi_3``), whose normal strain MSC's CHEXA carries with ``E``, not ``C_11``: the three
    bubbles alone left them ``C_11 / E`` stiff (1.43 at nu = 0.32; pyNastran's
    mode_solid_shell_bar, MSC's element forces on its three mode shapes: 6-8e-3 off with three,
    within its print, 5e-6, with nine).

    On pyNastran's cantilevered_plate (25 x 5 bricks, one through the thickness) it gives MSC's
    tip deflection within 2e-4 (48.951 against the printed 48.96 mm of a nonlinear run's first
    increment, itself linear to about 5e-4; Wilson's nine bubbles,
    :func:`hex8_incompatible_stiffness`, 47.86, the trilinear brick 0.32). The sampling acts on
    the compatible strains less their mean over the cell, and what it changes is itself made
    of zero mean, so the patch test is passed on bricks of any shape; on parallelepipeds both
    means vanish and it is the plain sampling.
    """
    from .shell import _solve_spd_stack

    X = np.asarray(X, float)
    n = len(X)
    C = isotropic_voigt(E, nu) if C is None else np.asarray(C, float)  # (or a MAT9's)

    def at(g):
        """(J (E, 3, 3), covariant strains (E, 6, 24): e11, e22, e33, 2 e12, 2 e23, 2 e13)."""
        dN, J = _hex8_gradients(g, X)  # rows of J: g_d = dx / dxi_d
        B = np.zeros((n, 6, 8, 3))
        for r, (a, b) in enumerate(_VOIGT_PAIRS):
            B[:, r] = J[:, a, None, :] * dN[b, None, :, None]
            if a != b:
                B[:, r] += J[:, b, None, :] * dN[a, None, :, None]
        return J, B.reshape(n, 6, 24)

    J0, _ = at(np.zeros(3))
    det0 = np.linalg.det(J0)
    T0 = _voigt_transforms(np.linalg.inv(J0))
    gg = np.einsum("edk,edk->ed", J0, J0)  # |g_d|^2 at the centre
    # the mean strain of the compatible field, exact for a linear one: the sampling acts on
    # the rest only, so that a uniform strain is carried exactly whatever the cell's shape
    # (sampled covariant shears of a uniform strain differ from the Gauss points' where the
    # Jacobian varies: 2% of the energy of a uniform strain on bricks distorted by 25%)
    points = [(g, *at(g)) for g in _HEX_GAUSS]
    dets = [np.linalg.det(J) for _, J, _ in points]
    Bbar = sum(d[:, None, None] * (_voigt_transforms(np.linalg.inv(J)) @ Bg)
               for d, (_, J, Bg) in zip(dets, points, strict=True)) / sum(dets)[:, None, None]

    def rest(J, Bg):  # covariant strains less those of the mean strain
        return Bg - _voigt_transforms(J) @ Bbar

    sampled = []
    for g, J, Bg in points:
        e = rest(J, Bg)
        for r, axis in ((3, 2), (4, 0), (5, 1)):  # each shear on its line, along this axis
            line = np.zeros(3)
            line[axis] = g[axis]
            e[:, r] = rest(*at(line))[:, r]
        sampled.append(_voigt_transforms(np.linalg.inv(J)) @ e)
    # less its own mean, so that a uniform stress does no work on it (the interior forces of a
    # patch of bricks under a uniform strain vanish); on parallelepipeds the mean is zero
    mean = sum(d[:, None, None] * S for d, S in zip(dets, sampled, strict=True)) \
        / sum(dets)[:, None, None]
    K = np.zeros((n, 24 + len(_HEX_BUBBLES), 24 + len(_HEX_BUBBLES)))
    for (g, _, _), det, S in zip(points, dets, sampled, strict=True):
        B = np.zeros((n, 6, 24 + len(_HEX_BUBBLES)))
        B[:, :, :24] = Bbar + S - mean
        # the bubbles' normal covariant strains, with J0 (Taylor): e_dd = |g_d|^2 (-2 xi_d) of
        # (1 - xi_d^2) g_d, and e_dd = |g_d|^2 (-2 xi_d xi_e) of (1 - xi_d^2) xi_e g_d
        eb = np.zeros((n, 6, len(_HEX_BUBBLES)))
        for k, (d, e) in enumerate(_HEX_BUBBLES):
            eb[:, d, k] = -2.0 * g[d] * (1.0 if e is None else g[e]) * gg[:, d]
        B[:, :, 24:] = (T0 @ eb) * (det0 / det)[:, None, None]
        # (|det J|: a mirrored node order is accepted, as scikit-fem's bricks)
        K += np.abs(det)[:, None, None] * np.swapaxes(B, 1, 2) @ C @ B
    Kua = K[:, :24, 24:]
    return K[:, :24, :24] - Kua @ _solve_spd_stack(K[:, 24:, 24:], np.swapaxes(Kua, 1, 2))


def _lump(M):
    """Diagonal mass of linear cells: the row sums of the consistent mass (cell by cell or
    assembled, the same sums)."""
    import scipy.sparse as sps

    return sps.diags(np.asarray(M.sum(axis=1)).ravel())


def _hrz(form, basis):
    """Diagonal mass of quadratic cells (whose corner row sums are negative), HRZ cell by cell:
    each cell's consistent diagonal scaled to the cell's own mass,
    ``m_ii = M^e_ii sum_jk M^e_jk / sum_j M^e_jj`` (scaled over a whole block, mass moved
    between cells of different shapes: 0.2-0.4% on a cube beside a frustum)."""
    import scipy.sparse as sps

    Me = _cell_matrices(form, basis)
    d = np.einsum("iie->ie", Me)
    # (a massless material, a Nastran MAT1 without RHO: no mass to share, where 0 / 0 made
    # every entry NaN and the deck was refused, 'non-finite matrix entries')
    total = d.sum(axis=0)
    scale = np.divide(Me.sum(axis=(0, 1)), total, out=np.zeros_like(total), where=total > 0)
    lumped = np.bincount(np.asarray(basis.element_dofs).ravel(), (d * scale).ravel(),
                         minlength=basis.N)
    return sps.diags(lumped)


def _midside_lump(form, basis):
    """Diagonal mass of 10-node tetrahedra and 20-node bricks as MSC Nastran lumps them:
    nothing on the corners, each cell's mass in equal shares on its mid-side nodes (a sixth, a
    twelfth).

    Read from MSC f06s: pyNastran's models/complex/tet10 (two CTETRA10: with the stiffness
    verified by the static response, a diagonal mass fitted to its ten eigenvalues has no mass
    on the corners, and the straight-edged cell's mid-side shares (m/6 each) with the curved
    one's give its mass to 5e-6; the curved cell splits its mass unevenly, 0.3 to 1.3 sixths,
    by a rule not found, and equal sixths are used for every cell) and MYSTRAN_Validation's
    nas_s30_gravity (a unit-cube CHEXA20 under GRAV: MSC's load vector, its lumped mass times
    g, is 0 on the corners and m g / 12 on each mid-side node; HRZ had 18.5% of it on the
    corners, the displacements 19.8% off)."""
    import scipy.sparse as sps

    m = _cell_matrices(form, basis).sum(axis=(0, 1)) / 3.0  # each cell's mass
    dofs = np.asarray(basis.element_dofs)  # (nb, nt)
    mid = np.isin(dofs, np.asarray(basis.edge_dofs).ravel())
    share = m / (mid.sum(axis=0) / 3.0)  # (the cell's mid-side nodes: 6 or 12)
    lumped = np.bincount(dofs[mid], np.broadcast_to(share, dofs.shape)[mid],
                         minlength=basis.N)
    return sps.diags(lumped)


def _cell_matrices(form, basis) -> np.ndarray:
    """The cells' matrices of ``form`` (Nbfun, Nbfun, cells), before scikit-fem sums them."""
    _, data, _, _ = form._assemble(basis)
    return np.asarray(data).reshape(basis.Nbfun, basis.Nbfun, basis.nelems)


def _mass_form(rho: float):
    @skfem.BilinearForm
    def mass(u, v, w):
        return rho * dot(u, v)

    return mass


def _solid_type(cell_type: str, where: str) -> _SolidType:
    try:
        return SOLID_TYPES[cell_type]
    except KeyError:
        raise ModelError(f"{where}: cell type {cell_type!r} is not a supported solid "
                         f"(supported: {', '.join(SOLID_TYPES)})") from None


def _check_material(E, nu, rho, where: str, massless_ok: bool = False) -> None:
    if not (np.isfinite(E) and E > 0):
        raise ModelError(f"{where}: E must be > 0, got {E}")
    if not (np.isfinite(nu) and -1.0 < nu < 0.5):
        raise ModelError(f"{where}: nu must be in (-1, 0.5) for a solid, got {nu}")
    if not (np.isfinite(rho) and (rho > 0 or (massless_ok and rho == 0))):
        raise ModelError(f"{where}: rho must be > 0, got {rho}")


def scaled_jacobians(xyz: np.ndarray, cell_type: str) -> np.ndarray:
    """Scaled corner Jacobians ``det[a b c] / (|a| |b| |c|)``, (E, corners), of solid cells.

    ``a, b, c`` are the edges from a corner to its three neighbours, ordered so that a well
    numbered (VTK order) element has all values in ``(0, 1]``.
    """
    idx = np.asarray(SOLID_TYPES[cell_type].corners)  # (C, 4)
    P = np.asarray(xyz, float)
    a, b, c = (P[:, idx[:, j]] - P[:, idx[:, 0]] for j in (1, 2, 3))  # (E, C, 3)
    det = np.einsum("eci,eci->ec", np.cross(a, b), c)
    scale = np.linalg.norm(a, axis=2) * np.linalg.norm(b, axis=2) * np.linalg.norm(c, axis=2)
    return np.divide(det, scale, out=np.zeros_like(det), where=scale > 0)


def _cells_named(bad: np.ndarray, cell_ids) -> str:
    """``cell 3 of the block`` (0-based) where the cells have no names of their own, else
    ``element 9`` (``elements 8, 24``: up to 5, with ``...``)."""
    idx = np.flatnonzero(bad)
    if cell_ids is None:
        return f"first is cell {int(idx[0])} of the block"
    ids = [str(int(cell_ids[i])) for i in idx[:5]]
    return ("element " if len(idx) == 1 else "elements ") + ", ".join(ids) + \
        (" ..." if len(idx) > 5 else "")


def _check_jacobians(xyz: np.ndarray, spec: _SolidType, where: str, tol: float = 1e-8,
                     cell_ids=None) -> None:
    cell_type = _name(spec)
    J = scaled_jacobians(xyz, cell_type)
    lo, hi = J.min(axis=1), J.max(axis=1)
    bad = (np.abs(J).min(axis=1) < tol) | ((lo < 0) & (hi > 0))
    if np.any(bad):
        e = int(np.flatnonzero(bad)[0])
        raise ModelError(f"{where}: {int(bad.sum())} degenerate or mis-numbered {cell_type} "
                         f"cell(s), {_cells_named(bad, cell_ids)} (scaled corner Jacobians "
                         f"{np.round(J[e], 6).tolist()}; a valid cell has them all of one sign "
                         f"and away from 0)")


# barycentric points where a 10-node tetrahedron's Jacobian is sampled: the corners, the
# edge midpoints, the face centroids and the centre
_TET10_SAMPLES = np.vstack([np.eye(4), [0.5 * (np.eye(4)[a] + np.eye(4)[b]) for a, b in _TET_EDGES],
                            (1 - np.eye(4)) / 3, np.full((1, 4), 0.25)])


def tet10_jacobians(xyz: np.ndarray) -> np.ndarray:
    """``det J`` (E, 15) of 10-node tetrahedra (meshio order) at :data:`_TET10_SAMPLES`, over
    the straight-sided tetrahedron's own (so 1 everywhere on one; a sign change or a value
    near 0 is a folded cell: its mid-side nodes too far off their edges' middles)."""
    P = np.asarray(xyz, float)  # (E, 10, 3)
    L = _TET10_SAMPLES  # (S, 4)
    # dN/dL_k for N_i = L_i (2 L_i - 1) (corners), N_m = 4 L_a L_b (edges); with L0 = 1 - xi -
    # eta - zeta, d/dxi_j = d/dL_j - d/dL_0
    dNdL = np.zeros((len(L), 10, 4))
    for i in range(4):
        dNdL[:, i, i] = 4 * L[:, i] - 1
    for m, (a, b) in enumerate(_TET_EDGES):
        dNdL[:, 4 + m, a] = 4 * L[:, b]
        dNdL[:, 4 + m, b] = 4 * L[:, a]
    dN = dNdL[:, :, 1:] - dNdL[:, :, :1]  # (S, 10, 3)
    J = np.einsum("enx,snj->esxj", P, dN)  # (E, S, 3, 3)
    det = np.linalg.det(J)
    corner = P[:, :4]
    vol = np.einsum("ei,ei->e", np.cross(corner[:, 1] - corner[:, 0],
                                         corner[:, 2] - corner[:, 0]), corner[:, 3] - corner[:, 0])
    return det / np.where(vol != 0, vol, 1.0)[:, None]


def _check_tet10_jacobians(xyz: np.ndarray, where: str, cell_ids=None, tol: float = 1e-6) -> None:
    """A 10-node tetrahedron whose Jacobian changes sign or nears 0 inside it is an error naming
    it: one mid-node beyond its edge's end folded the cell (its mass 491 for 450, exit 0), two
    swapped gave scikit-fem's 'Zero Jacobian determinant', an internal error (fuzz round 14).
    A curved cell whose Jacobian keeps its sign is valid."""
    r = tet10_jacobians(xyz)
    bad = np.flatnonzero(r.min(axis=1) < tol)
    if len(bad):
        e = int(bad[0])
        which = e if cell_ids is None else int(np.asarray(cell_ids)[e])
        raise ModelError(f"{where}: {len(bad)} tetra10 cell(s) fold inside (their Jacobian "
                         f"changes sign or nears 0: mid-side nodes far off their edges' middles "
                         f"or numbered out of order), first is element {which} (its Jacobian from "
                         f"{r[e].min():.3g} to {r[e].max():.3g} of the straight cell's)")


def _basis_and_slots(X: np.ndarray, conn: np.ndarray, spec: _SolidType, where: str,
                     cell_ids=None):
    """scikit-fem basis on the sub-mesh of ``conn`` and the raw slot of each of its DOFs."""
    corners = conn[:, : spec.nvert]
    verts, t_local = np.unique(corners, return_inverse=True)
    t_local = t_local.reshape(corners.shape)
    t = np.ascontiguousarray(t_local[:, spec.to_skfem].T)
    mesh = spec.mesh(np.ascontiguousarray(X[verts].T), t)
    mid = _mid_nodes(mesh, conn, t_local, spec, where) if spec.edges else None
    if mid is not None and spec.isoparametric:
        mesh = skfem.MeshTet2(np.hstack([X[verts].T, X[mid].T]), t)
    elif mid is not None and _edge_offsets(X, mesh, verts, mid).max() > STRAIGHT_TOL:
        if spec.element is skfem.ElementHexS2:
            mesh = _curved_hex20(mesh, X[verts].T, X[mid].T)
        else:  # (MSC's curved CPENTA15 had been refused: nas_s30_penta, its patch exact)
            mesh = MeshWedgeS2(np.hstack([X[verts].T, X[mid].T]), mesh.t)
        _check_curved_jacobians(mesh, where, cell_ids, _name(spec))
    quadrature = _WEDGE_RULES[spec.element]() if spec.element in _WEDGE_RULES else None
    basis = skfem.Basis(mesh, skfem.ElementVector(spec.element()), quadrature=quadrature)
    raw = np.full(basis.N, -1, dtype=np.int64)
    for c in range(3):
        raw[basis.nodal_dofs[c]] = 6 * verts + c
        if mid is not None:
            raw[basis.edge_dofs[c]] = 6 * mid + c
    if np.any(raw < 0):  # an element type with facet/interior DOFs slipped in
        raise ModelError(f"{where}: internal error, unmapped scikit-fem DOFs")
    return basis, raw


def _wedge_quadrature(order: int = 2, line_order: int | None = None):
    """Triangle rule (x, y) times Gauss rule (z) on the reference wedge, weights summing to 1/2.

    ``order``: the triangle rule's degree; ``line_order`` (default ``order``) the Gauss rule's
    (degree 2: 2 points, 4 or 5: 3 points). scikit-fem 12's own wedge rule extrudes along the
    wrong axis and sums to 1/4: it gives half the volume of a wedge (its ``MeshWedge1()`` unit
    cube weighs 0.5).
    """
    from skfem.quadrature import get_quadrature
    from skfem.refdom import RefLine, RefTri

    Xt, Wt = get_quadrature(RefTri, order)
    Xl, Wl = get_quadrature(RefLine, order if line_order is None else line_order)
    X = np.vstack([np.repeat(Xt, Xl.shape[1], axis=1), np.tile(Xl, Xt.shape[1])])
    return X, np.outer(Wt, Wl).ravel()


def _wedge15_quadrature():
    """The 15-node wedge's rule: the 7-point triangle rule of degree 5 times 3-point Gauss
    (degree 5) along the extrusion, 21 points.

    On a cell whose map is affine (parallel, congruent triangles) the shape functions are of
    degree 2 in ``(x, y)`` and ``zeta`` each, so ``M = int rho N_i N_j`` (degree 4 in each) and
    ``K = int B^T C B`` (strains of degree 1 + 2) are integrated exactly; on a general
    straight-edged prism ``det J`` adds a degree in ``(x, y)`` (still exact) and two in ``zeta``
    (the mass's ``zeta^6`` terms then carry the rule's only error; its total,
    ``int rho det J``, stays exact).
    """
    return _wedge_quadrature(5, 5)


_WEDGE_RULES = {skfem.ElementWedge1: _wedge_quadrature, ElementWedgeS2: _wedge15_quadrature}


def _name(spec: _SolidType) -> str:
    """The meshio cell type of ``spec``."""
    return next(k for k, v in SOLID_TYPES.items() if v is spec)


def _mid_nodes(mesh, conn, t_local, spec: _SolidType, where: str) -> np.ndarray:
    """Builder node on each scikit-fem edge of ``mesh``, from the cells' mid-side nodes."""
    nv = mesh.p.shape[1]
    edges = np.sort(mesh.edges, axis=0)
    keys = edges[0].astype(np.int64) * nv + edges[1]
    order = np.argsort(keys)
    pairs = np.asarray(spec.edges)  # (k, 2) meshio local vertex pairs
    la, lb = t_local[:, pairs[:, 0]], t_local[:, pairs[:, 1]]  # (E, k)
    ek = np.minimum(la, lb) * nv + np.maximum(la, lb)
    pos = order[np.searchsorted(keys, ek, sorter=order)]
    nodes = conn[:, spec.nvert:]
    mid = np.full(len(keys), -1, dtype=np.int64)
    mid[pos.ravel()] = nodes.ravel()
    if np.any(mid[pos] != nodes):
        raise ModelError(f"{where}: cells sharing an edge have different mid-side nodes "
                         "(a non-conforming quadratic mesh)")
    return mid


STRAIGHT_TOL = 1e-6
"""A mid-side node within this fraction of its edge's length of the midpoint is on a straight
edge."""


def _edge_offsets(X, mesh, verts, mid) -> np.ndarray:
    """``|x_m - (x_a + x_b) / 2| / |x_b - x_a|`` of each edge's mid-side node."""
    e = mesh.edges
    a, b = X[verts[e[0]]], X[verts[e[1]]]
    return np.linalg.norm(X[mid] - 0.5 * (a + b), axis=1) / np.linalg.norm(b - a, axis=1)


def _curved_hex20(mesh, P, Xmid):
    """The 20-node bricks' own serendipity geometry as scikit-fem's triquadratic ``MeshHex2``:
    its 27 nodes are the serendipity map at the corners, the edge midpoints (the mid-side
    nodes ``Xmid``, (3, edges) in ``mesh.edges`` order), the face centres
    ``-1/4 sum corners + 1/2 sum mid-sides`` and the centre ``-1/4 sum corners + 1/4 sum
    mid-sides``. The serendipity space lies in the triquadratic one, so this is the same map,
    exactly: the cells are isoparametric (MSC's curved CHEXA20, and Abaqus's C3D20)."""
    nv = P.shape[1]
    edges = np.sort(mesh.edges, axis=0)
    keys = edges[0].astype(np.int64) * nv + edges[1]
    order = np.argsort(keys)
    F = mesh.facets  # (4, faces): a face's edges are 4 of the 6 pairs of its corners
    face = -0.25 * P[:, F].sum(axis=1)
    for a, b in itertools.combinations(range(4), 2):
        k = np.minimum(F[a], F[b]).astype(np.int64) * nv + np.maximum(F[a], F[b])
        pos = np.minimum(np.searchsorted(keys, k, sorter=order), len(keys) - 1)
        hit = keys[order[pos]] == k
        face[:, hit] += 0.5 * Xmid[:, order[pos[hit]]]
    centre = -0.25 * P[:, mesh.t].sum(axis=1) + 0.25 * Xmid[:, mesh.t2e].sum(axis=1)
    return skfem.MeshHex2(np.hstack([P, Xmid, face, centre]), mesh.t)


# the reference points where a curved 20-node brick's Jacobian is sampled: the 27 nodes of the
# triquadratic cell and the 2 x 2 x 2 Gauss points (scikit-fem's unit cube); a curved 15-node
# wedge's: its 15 nodes, the triangles' centres at the three heights and its rule's 21 points
_HEX27_SAMPLES = np.hstack([skfem.MeshHex2().doflocs,
                            0.5 + 0.5 / np.sqrt(3.0) * (2 * skfem.MeshHex1().p - 1)])
_WEDGE15_SAMPLES = np.hstack([ElementWedgeS2.doflocs.T,
                              [[1 / 3] * 3, [1 / 3] * 3, [0.0, 0.5, 1.0]],
                              _wedge15_quadrature()[0]])


def _check_curved_jacobians(mesh, where: str, cell_ids=None, cell_type: str = "hexahedron20",
                            tol: float = 1e-6) -> None:
    """A curved 20-node brick or 15-node wedge whose Jacobian changes sign or nears 0 inside
    it, sampled at :data:`_HEX27_SAMPLES` or :data:`_WEDGE15_SAMPLES`, is an error naming it
    (as a 10-node tetrahedron's)."""
    samples = _WEDGE15_SAMPLES if cell_type == "wedge15" else _HEX27_SAMPLES
    J = np.moveaxis(mesh._mapping().DF(samples), (0, 1), (-2, -1))  # (cells, s, 3, 3)
    # (its own determinant: scikit-fem's detDF raises 'Zero Jacobian determinant' on a
    # mid-side node order that folds a cell exactly: fuzz round 19)
    det = np.linalg.det(J)
    scale = np.abs(det).max(axis=1)
    bad = (np.sign(det) != np.sign(det[:, :1])).any(axis=1) | \
        (np.abs(det).min(axis=1) <= tol * scale)
    if bad.any():
        which = int(np.flatnonzero(bad)[0])
        raise ModelError(f"{where}: {int(bad.sum())} curved {cell_type} cell(s) fold or "
                         "degenerate inside (their Jacobian changes sign or nears 0: a mid-side "
                         f"node beyond its edge's ends, or numbered out of order), "
                         f"{_cells_named(bad, cell_ids)} (its Jacobian from "
                         f"{det[which].min():.3g} to {det[which].max():.3g})")
