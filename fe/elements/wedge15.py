"""The 15-node serendipity wedge (prism) for scikit-fem: ``ElementWedgeS2`` on ``MeshWedge1``.

Reference prism of scikit-fem (``RefWedge``): the triangle ``x, y >= 0, x + y <= 1`` extruded
along ``z`` in ``[0, 1]``. With the triangle's area coordinates ``L_0 = 1 - x - y``, ``L_1 = x``,
``L_2 = y`` and ``zeta = 2 z - 1`` the shape functions are (those of Abaqus's C3D15, Theory
Manual "Triangular, tetrahedral, and wedge elements")

* corner ``a`` of the face ``zeta = s`` (``s = -1`` nodes 0-2, ``s = +1`` nodes 3-5):
  ``N = 1/2 L_a (2 L_a - 1)(1 + s zeta) - 1/2 L_a (1 - zeta^2)``;
* mid-side of the triangle edge ``a-b`` on the face ``zeta = s``:
  ``N = 2 L_a L_b (1 + s zeta)``;
* mid-side of the vertical edge above ``a``: ``N = L_a (1 - zeta^2)``.

They span ``P2(x, y) x P1(zeta)`` plus ``L_a zeta^2``, which holds every quadratic polynomial of
``(x, y, z)``: an affine cell reproduces quadratic fields exactly. A cell whose mid-side nodes
lie off its edges' midpoints is isoparametric (:class:`MeshWedgeS2`: the same 15 functions map
the reference prism onto it), as MSC's curved CPENTA15 and Abaqus's C3D15 are; one with straight
edges keeps ``MeshWedge1``'s linear x linear map, the same map.

DOFs: the six vertices (``RefWedge.p`` order), then one per edge in ``RefWedge.edges`` order,
``(0,1), (1,2), (0,2), (3,4), (4,5), (3,5), (0,3), (1,4), (2,5)`` — scikit-fem numbers a cell's
``t2e`` rows in that order, and each function is symmetric about its edge's midpoint, so the
edge's orientation does not matter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem.element import Element
from skfem.element.element_h1 import ElementH1
from skfem.mesh import MeshWedge1
from skfem.refdom import RefWedge

# gradients (d/dx, d/dy) of the area coordinates L_0 = 1 - x - y, L_1 = x, L_2 = y
_DL = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]])

# per DOF: (kind, triangle vertex a, triangle vertex b, face s); kind 0 corner, 1 triangle
# edge, 2 vertical edge
_TABLE = ([(0, a, a, -1) for a in range(3)] + [(0, a, a, 1) for a in range(3)]
          + [(1, a % 3, b % 3, -1 if a < 3 else 1) for a, b in RefWedge.edges[:6]]
          + [(2, a, a, 0) for a, _ in RefWedge.edges[6:]])


def _area_coordinates(X):
    """``L`` (3, ...) of the reference points ``X`` (3, ...) and ``zeta = 2 z - 1``."""
    x, y, z = X
    return np.stack([1.0 - x - y, x, y]), 2.0 * z - 1.0


def wedge15_shape(X, i):
    """Shape function ``i`` of the 15-node wedge and its reference gradient at ``X`` (3, ...).

    Returns ``phi`` (...) and ``dphi`` (3, ...) by ``(x, y, z)``; ``d/dz = 2 d/dzeta``.
    """
    kind, a, b, s = _TABLE[i]
    L, zeta = _area_coordinates(X)
    La, Lb, bub = L[a], L[b], 1.0 - zeta**2
    if kind == 0:  # corner
        phi = 0.5 * La * (2.0 * La - 1.0) * (1.0 + s * zeta) - 0.5 * La * bub
        dLa = 0.5 * (4.0 * La - 1.0) * (1.0 + s * zeta) - 0.5 * bub
        dxy = _outer(_DL[a], dLa)
        dzeta = 0.5 * s * La * (2.0 * La - 1.0) + La * zeta
    elif kind == 1:  # mid-side of a triangle edge
        phi = 2.0 * La * Lb * (1.0 + s * zeta)
        dxy = _outer(_DL[a], 2.0 * Lb * (1.0 + s * zeta)) + \
            _outer(_DL[b], 2.0 * La * (1.0 + s * zeta))
        dzeta = 2.0 * s * La * Lb
    else:  # mid-side of a vertical edge
        phi = La * bub
        dxy = _outer(_DL[a], bub)
        dzeta = -2.0 * La * zeta
    return phi, np.concatenate([dxy, 2.0 * dzeta[None]])


def _outer(g, f):
    """``g[:, None] * f``: the constant gradient ``g`` (2,) of ``L`` times ``f`` (...)."""
    return g.reshape((2,) + (1,) * np.ndim(f)) * f


class ElementWedgeS2(ElementH1):
    """The 15-node serendipity wedge: a DOF on each vertex and each edge of ``MeshWedge1``.

    ``lbasis`` is :func:`wedge15_shape` (vectorised over the points). Integrate it with
    :func:`fe.elements.solid._wedge_quadrature` (scikit-fem 12's own wedge rule is wrong).
    """

    nodal_dofs = 1
    edge_dofs = 1
    maxdeg = 4
    dofnames = ["u", "u"]
    doflocs = np.vstack([RefWedge.p.T, RefWedge.p.T[np.array(RefWedge.edges)].mean(axis=1)])
    refdom = RefWedge

    def lbasis(self, X, i):
        if not 0 <= i < 15:
            self._index_error()
        return wedge15_shape(X, i)


@dataclass(repr=False)
class MeshWedgeS2(MeshWedge1):
    """Isoparametric 15-node wedges: ``doflocs`` the six vertices, then a node on each edge in
    ``MeshWedge1``'s ``edges`` order (:class:`ElementWedgeS2`'s DOF order), the map
    ``x = sum_i N_i(X) x_i`` (as scikit-fem's ``MeshTet2`` and ``MeshHex2``)."""

    elem: type[Element] = ElementWedgeS2
