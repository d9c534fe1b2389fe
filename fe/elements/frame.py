"""3D frame (beam) elements, two nodes, six DOFs a node, vectorised over elements.

Local frame (like Nastran CBAR): local ``x`` runs from node 1 to node 2; the orientation vector
``v`` lies in the local ``x``-``y`` plane, so ``z = x cross v / |x cross v|`` and ``y = z cross x``.
``Iy`` is the second moment of area about local ``y`` (bending in the local ``x``-``z`` plane, DOFs
``w, theta_y`` with ``theta_y = -dw/dx``), ``Iz`` about local ``z`` (bending in ``x``-``y``, DOFs
``v, theta_z`` with ``theta_z = dv/dx``), ``J`` the torsion constant (``G J`` the torsional
stiffness). DOFs per element, node 1 then node 2, each ``(ux, uy, uz, rx, ry, rz)``.

Bending is the shear-flexible (Timoshenko) beam of Przemieniecki, whose interdependent cubic
shape functions (Friedman & Kosmatka 1993) solve the static beam equations exactly, with

    Phi_y = 12 E Iz / (G Ay L^2),    Phi_z = 12 E Iy / (G Az L^2),

``Ay``, ``Az`` the shear areas (default ``5/6 A``, the rectangle's value); Euler-Bernoulli is
``Phi = 0``. Axial and torsional parts are linear. Element matrices go to the global frame as
``K = T^T K_loc T`` with ``T = blockdiag(Lambda, Lambda, Lambda, Lambda)``, rows of ``Lambda`` the
local axes.
"""

from __future__ import annotations

import numpy as np

from ..assemble import element_dofs
from ..component import ComponentBuilder, ModelError

SHEAR_FACTOR = 5.0 / 6.0  # default shear area / A (a rectangular section)
PARALLEL_TOL = 1e-6  # |x cross v| / |v| below this: the orientation vector is parallel
THEORIES = {"timoshenko": True, "euler-bernoulli": False, "euler_bernoulli": False, "eb": False}
MASSES = ("consistent", "lumped")

# local DOF indices of the four uncoupled parts of the 12 x 12 element matrix
_AXIAL = np.array([0, 6])
_TORSION = np.array([3, 9])
_BEND_XY = np.array([1, 5, 7, 11])  # v1, theta_z1, v2, theta_z2  (theta_z = +dv/dx)
_BEND_XZ = np.array([2, 4, 8, 10])  # w1, theta_y1, w2, theta_y2  (theta_y = -dw/dx)
_SIGN_XZ = np.array([1.0, -1.0, 1.0, -1.0])  # maps (w, -dw/dx) onto the planar (v, dv/dx) form


def near_vertical(d) -> np.ndarray:
    """Element directions ``d`` (E, 3) within about 2.6 deg of global z (``|x . e_z| >
    0.999``): those whose default orientation vector is global y, not z (:func:`local_axes`)."""
    d = np.atleast_2d(np.asarray(d, float))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(d[:, 2]) > 0.999 * np.linalg.norm(d, axis=1)


def local_axes(X1, X2, orientation=None) -> tuple[np.ndarray, np.ndarray]:
    """Element frames ``Lambda`` (E, 3, 3) (rows: local x, y, z in global axes) and lengths (E,).

    ``x = (X2 - X1) / L``; ``z = x cross v / |x cross v|``; ``y = z cross x``. Default ``v``:
    global z, or global y for an element within about 2.6 deg of z (``|x . e_z| > 0.999``).

    Raises
    ------
    ModelError
        A zero-length element, a zero orientation vector or one parallel to an element.
    """
    X1 = np.atleast_2d(np.asarray(X1, float))
    X2 = np.atleast_2d(np.asarray(X2, float))
    d = X2 - X1
    L = np.linalg.norm(d, axis=1)
    if np.any(~(L > 0)):
        e = int(np.flatnonzero(~(L > 0))[0])
        raise ModelError(f"element {e} has zero length (both nodes at {X1[e].tolist()})")
    x = d / L[:, None]
    if orientation is None:
        v = np.where(near_vertical(x)[:, None], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    else:
        v = np.broadcast_to(np.asarray(orientation, float), x.shape)
    vn = np.linalg.norm(v, axis=1)
    z = np.cross(x, v)
    zn = np.linalg.norm(z, axis=1)
    bad = ~(zn > PARALLEL_TOL * vn)
    if np.any(bad):
        e = int(np.flatnonzero(bad)[0])
        raise ModelError(f"orientation vector {v[e].tolist()} is zero or parallel to element {e} "
                         f"(axis {x[e].round(6).tolist()}): give a vector off the element axis")
    z = z / zn[:, None]
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1), L


def planar_bending_stiffness(L, EI, Phi) -> np.ndarray:
    """Timoshenko bending stiffness (E, 4, 4) on ``(v1, theta1, v2, theta2)``, ``theta = dv/dx``.

        K = EI / ((1 + Phi) L^3) [[ 12,  6L,          -12,  6L         ],
                                  [ 6L,  (4+Phi)L^2,  -6L,  (2-Phi)L^2 ],
                                  [-12, -6L,           12, -6L         ],
                                  [ 6L,  (2-Phi)L^2,  -6L,  (4+Phi)L^2 ]]
    """
    L, EI, Phi = (np.asarray(a, float) for a in (L, EI, Phi))
    a, b = (4.0 + Phi) * L**2, (2.0 - Phi) * L**2
    s = 6.0 * L
    t = np.full_like(L, 12.0)
    K = np.stack([
        np.stack([t, s, -t, s], -1),
        np.stack([s, a, -s, b], -1),
        np.stack([-t, -s, t, -s], -1),
        np.stack([s, b, -s, a], -1),
    ], -2)
    return K * (EI / ((1.0 + Phi) * L**3))[:, None, None]


def planar_bending_mass(L, rhoA, rhoI, Phi) -> np.ndarray:
    """Consistent Timoshenko bending mass (E, 4, 4) on ``(v1, theta1, v2, theta2)``.

    ``M = rho A int N_v^T N_v dx + rho I int N_theta^T N_theta dx`` with the exact static shape
    functions (Przemieniecki; Friedman & Kosmatka 1993). With ``d = (1 + Phi)^2``, translation

        rho A L / d [[m1, m2 L, m3, -m4 L], [., m5 L^2, m4 L, -m6 L^2], [., ., m1, -m2 L],
                     [., ., ., m5 L^2]]
        m1 = 13/35 + 7/10 Phi + 1/3 Phi^2,   m2 = 11/210 + 11/120 Phi + 1/24 Phi^2,
        m3 = 9/70 + 3/10 Phi + 1/6 Phi^2,    m4 = 13/420 + 3/40 Phi + 1/24 Phi^2,
        m5 = 1/105 + 1/60 Phi + 1/120 Phi^2, m6 = 1/140 + 1/60 Phi + 1/120 Phi^2,

    rotary inertia

        rho I / (d L) [[6/5, r1 L, -6/5, r1 L], [., r2 L^2, -r1 L, r3 L^2], [., ., 6/5, -r1 L],
                       [., ., ., r2 L^2]]
        r1 = 1/10 - 1/2 Phi,  r2 = 2/15 + 1/6 Phi + 1/3 Phi^2,  r3 = -1/30 - 1/6 Phi + 1/6 Phi^2.
    """
    L, rhoA, rhoI, P = (np.asarray(a, float) for a in (L, rhoA, rhoI, Phi))
    m1 = 13 / 35 + 7 / 10 * P + P**2 / 3
    m2 = (11 / 210 + 11 / 120 * P + P**2 / 24) * L
    m3 = 9 / 70 + 3 / 10 * P + P**2 / 6
    m4 = (13 / 420 + 3 / 40 * P + P**2 / 24) * L
    m5 = (1 / 105 + P / 60 + P**2 / 120) * L**2
    m6 = (1 / 140 + P / 60 + P**2 / 120) * L**2
    Mt = np.stack([
        np.stack([m1, m2, m3, -m4], -1),
        np.stack([m2, m5, m4, -m6], -1),
        np.stack([m3, m4, m1, -m2], -1),
        np.stack([-m4, -m6, -m2, m5], -1),
    ], -2)
    c = np.full_like(L, 6 / 5)
    r1 = (1 / 10 - P / 2) * L
    r2 = (2 / 15 + P / 6 + P**2 / 3) * L**2
    r3 = (-1 / 30 - P / 6 + P**2 / 6) * L**2
    Mr = np.stack([
        np.stack([c, r1, -c, r1], -1),
        np.stack([r1, r2, -r1, r3], -1),
        np.stack([-c, -r1, c, -r1], -1),
        np.stack([r1, r3, -r1, r2], -1),
    ], -2)
    d = (1.0 + P) ** 2
    return (Mt * (rhoA * L / d)[:, None, None] + Mr * (rhoI / (d * L))[:, None, None])


def _two_node(k) -> np.ndarray:
    """``k [[1, -1], [-1, 1]]`` (E, 2, 2)."""
    return np.asarray(k, float)[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]])


def _scatter(axial, torsion, bend_xy, bend_xz) -> np.ndarray:
    """The 12 x 12 local matrix from its four uncoupled parts."""
    out = np.zeros((len(axial), 12, 12))
    out[:, _AXIAL[:, None], _AXIAL] = axial
    out[:, _TORSION[:, None], _TORSION] = torsion
    out[:, _BEND_XY[:, None], _BEND_XY] = bend_xy
    out[:, _BEND_XZ[:, None], _BEND_XZ] = bend_xz * np.outer(_SIGN_XZ, _SIGN_XZ)
    return out


def _lumped_local(L, rho, A, Iy, Iz) -> np.ndarray:
    """Diagonal local lumped mass (E, 12, 12): half the element to each node.

    Translations ``rho A L / 2``; rotations the section's own rotary inertia about each local
    axis, ``rho (Iy + Iz) L / 2`` (x), ``rho Iy L / 2`` (y), ``rho Iz L / 2`` (z).
    """
    half = 0.5 * rho * L
    node = np.stack([A, A, A, Iy + Iz, Iy, Iz], -1) * half[:, None]
    diag = np.concatenate([node, node], axis=1)
    return diag[:, :, None] * np.eye(12)


def _to_global(A_loc, Lam) -> np.ndarray:
    """``T^T A_loc T`` with ``T = blockdiag(Lambda x 4)``, batched: (E, 12, 12)."""
    E = len(A_loc)
    A4 = A_loc.reshape(E, 4, 3, 4, 3)
    out = np.einsum("epi,eapbq,eqj->eaibj", Lam, A4, Lam, optimize=True)
    return out.reshape(E, 12, 12)


def frame_matrices(X1, X2, *, E, G, rho, A, Iy, Iz, J, orientation=None, theory="timoshenko",
                   Ay=None, Az=None, mass="consistent") -> tuple[np.ndarray, np.ndarray]:
    """Global-frame stiffness and mass (E, 12, 12) of 3D two-node frame elements.

    Parameters
    ----------
    X1, X2 : (E, 3) node coordinates; local x runs from node 1 to node 2.
    E, G, rho, A, Iy, Iz, J : scalars or (E,) arrays. Young's and shear moduli, density, area,
        second moments about local y and local z, torsion constant.
    orientation : (3,) or (E, 3), optional
        Vector ``v`` in the local x-y plane: ``z = x cross v`` normalised, ``y = z cross x``.
        Default global z (global y for elements nearly parallel to z). For a section with
        ``Iy != Iz`` give it explicitly: the default switches frame near vertical.
    theory : ``"timoshenko"`` (default) or ``"euler-bernoulli"`` (``Phi = 0``).
    Ay, Az : shear areas for shear along local y and z; default ``5/6 A``.
    mass : ``"consistent"`` or ``"lumped"``.

    Returns
    -------
    Ke, Me : (E, 12, 12), DOFs ``(ux, uy, uz, rx, ry, rz)`` of node 1 then node 2.

    Notes
    -----
    Local stiffness: axial ``EA/L [[1,-1],[-1,1]]``, torsion ``GJ/L [[1,-1],[-1,1]]``, bending
    :func:`planar_bending_stiffness` with ``(EIz, Phi_y)`` on ``(v, theta_z)`` and ``(EIy, Phi_z)``
    on ``(w, -theta_y)``, ``Phi_y = 12 E Iz / (G Ay L^2)``, ``Phi_z = 12 E Iy / (G Az L^2)``.

    Consistent mass: axial ``rho A L / 6 [[2,1],[1,2]]``, torsion ``rho Ip L / 6 [[2,1],[1,2]]``
    with the polar moment ``Ip = Iy + Iz`` (the section's mass moment about the axis), bending
    :func:`planar_bending_mass` (translation and rotary inertia ``rho Iz``, ``rho Iy``). Rigid-body
    motions are in the shape functions, so the mass properties are exact.

    Lumped mass: diagonal in the local frame, half the element at each node; translations
    ``rho A L / 2`` (so diagonal in the global frame too), rotations the section's own rotary
    inertia ``rho L / 2 (Iy + Iz, Iy, Iz)`` about local (x, y, z). No ``rho A L^3`` rotary term
    is added: the rotational block is small and, unless ``Iy = Iz``, a full 3 x 3 per node.
    """
    Lam, L = local_axes(X1, X2, orientation)
    n = len(L)
    Ev, Gv, rhov, Av, Iyv, Izv, Jv = (np.broadcast_to(np.asarray(a, float), (n,))
                                      for a in (E, G, rho, A, Iy, Iz, J))
    key = str(theory).lower()
    if key not in THEORIES:
        raise ModelError(f"unknown beam theory {theory!r}: expected 'timoshenko' or 'euler-bernoulli'")
    if mass not in MASSES:
        raise ModelError(f"unknown beam mass {mass!r}: expected one of {', '.join(MASSES)}")
    if THEORIES[key]:
        Ays = SHEAR_FACTOR * Av if Ay is None else np.broadcast_to(np.asarray(Ay, float), (n,))
        Azs = SHEAR_FACTOR * Av if Az is None else np.broadcast_to(np.asarray(Az, float), (n,))
        Phi_y = 12.0 * Ev * Izv / (Gv * Ays * L**2)
        Phi_z = 12.0 * Ev * Iyv / (Gv * Azs * L**2)
    else:
        Phi_y = Phi_z = np.zeros(n)
    K = _scatter(_two_node(Ev * Av / L), _two_node(Gv * Jv / L),
                 planar_bending_stiffness(L, Ev * Izv, Phi_y),
                 planar_bending_stiffness(L, Ev * Iyv, Phi_z))
    if mass == "consistent":
        rod = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
        M = _scatter((rhov * Av * L)[:, None, None] * rod,
                     (rhov * (Iyv + Izv) * L)[:, None, None] * rod,
                     planar_bending_mass(L, rhov * Av, rhov * Izv, Phi_y),
                     planar_bending_mass(L, rhov * Av, rhov * Iyv, Phi_z))
    else:
        M = _lumped_local(L, rhov, Av, Iyv, Izv)
    return _to_global(K, Lam), _to_global(M, Lam)


def _fail(builder: ComponentBuilder, what: str, message: str) -> ModelError:
    return ModelError(f"{builder.source}: component {builder.name!r}: {what}: {message}")


def _check_positive(builder, what, name, value, n, zero: bool = False) -> np.ndarray:
    """``value`` as (n,) floats, every entry finite and > 0 (``zero``: >= 0); else a
    ModelError quoting it."""
    try:
        arr = np.broadcast_to(np.asarray(value, float), (n,))
    except (TypeError, ValueError):
        shape = np.shape(value)
        raise _fail(builder, what, f"{name} must be a number or one value per element ({n}), "
                    f"got {value!r} (shape {shape})") from None
    bad = ~(np.isfinite(arr) & ((arr >= 0) if zero else (arr > 0)))
    if np.any(bad):
        e = int(np.flatnonzero(bad)[0])
        where = "" if np.ndim(value) == 0 else f" (element {e})"
        raise _fail(builder, what, f"{name} must be finite and {'>=' if zero else '>'} 0, got "
                    f"{float(arr[e])}{where}")
    return arr


def _shear_modulus(builder, what, E, nu, G, n) -> np.ndarray:
    """``G`` given, or ``E / (2 (1 + nu))`` with ``-1 < nu < 0.5`` (as a material's, a solid's
    and a shell's: the range of an isotropic material, auxetic ones and ``nu = 0`` included);
    both given must agree."""
    if G is None and nu is None:
        raise _fail(builder, what, "give the shear modulus G or Poisson's ratio nu")
    if nu is not None:
        nuv = np.broadcast_to(np.asarray(nu, float), (n,))
        bad = ~((nuv > -1) & (nuv < 0.5))
        if np.any(bad):
            raise _fail(builder, what, f"nu must satisfy -1 < nu < 0.5, got "
                        f"{float(nuv[int(np.flatnonzero(bad)[0])])}")
        G_nu = E / (2.0 * (1.0 + nuv))
    if G is None:
        return G_nu
    Gv = _check_positive(builder, what, "G", G, n)
    if nu is not None and not np.allclose(Gv, G_nu, rtol=1e-6, atol=0.0):
        raise _fail(builder, what, f"G = {float(Gv[0])} disagrees with E / (2 (1 + nu)) = "
                    f"{float(G_nu[0])}: give one of them")
    return Gv


def _check_conn(builder, what, conn) -> np.ndarray:
    conn = np.asarray(conn)
    if conn.ndim != 2 or conn.shape[1] != 2 or len(conn) == 0:
        raise _fail(builder, what, f"connectivity must be (E, 2) node indices with E >= 1, got "
                    f"shape {conn.shape}")
    if not np.issubdtype(conn.dtype, np.integer):
        raise _fail(builder, what, f"connectivity must be integer node indices, got {conn.dtype}")
    N = len(builder.nodes)
    bad = (conn < 0) | (conn >= N)
    if np.any(bad):
        e = int(np.flatnonzero(bad.any(axis=1))[0])
        raise _fail(builder, what, f"element {e} names node(s) {conn[e].tolist()}, valid 0..{N - 1}")
    return conn.astype(np.int64)


def _check_geometry(builder, what, X1, X2, orientation) -> None:
    L = np.linalg.norm(X2 - X1, axis=1)
    if np.any(~(L > 0)):
        e = int(np.flatnonzero(~(L > 0))[0])
        raise _fail(builder, what, f"element {e} has zero length (both nodes at {X1[e].tolist()})")
    if orientation is None:
        return
    v = np.asarray(orientation, float)
    if v.shape not in {(3,), (len(L), 3)} or not np.all(np.isfinite(v)):
        raise _fail(builder, what, f"orientation must be 3 finite numbers or one vector per element "
                    f"({len(L)}, 3), got {v.tolist()}")
    try:
        local_axes(X1, X2, v)
    except ModelError as err:
        raise _fail(builder, what, str(err)) from None


def add_beams(builder: ComponentBuilder, conn, *, E, rho, A, Iy, Iz, J, nu=None, G=None,
              orientation=None, theory="timoshenko", Ay=None, Az=None, mass="consistent",
              what="beam") -> None:
    """Add frame elements on node pairs ``conn`` (E, 2) of ``builder`` (see :func:`frame_matrices`).

    ``G`` or ``nu`` gives the shear modulus (``G = E / (2 (1 + nu))``). Every input is checked
    before any element is added: E, rho, A, Iy, Iz, J (and Ay, Az if given) finite and > 0,
    ``-1 < nu < 0.5``, node indices valid, no zero-length element, ``orientation`` off every
    element axis. A failure raises :class:`fe.ModelError` naming ``builder.source``, ``what`` (the
    item, e.g. ``"[[beam]] cells='booms'"``), the parameter and its value.
    """
    conn = _check_conn(builder, what, conn)
    n = len(conn)
    if str(theory).lower() not in THEORIES:
        raise _fail(builder, what, f"theory must be 'timoshenko' or 'euler-bernoulli', got {theory!r}")
    if mass not in MASSES:
        raise _fail(builder, what, f"mass must be 'consistent' or 'lumped', got {mass!r}")
    # (rho = 0: a massless link, as the material table allows: "rho >= 0; > 0 for solids")
    vals = {name: _check_positive(builder, what, name, v, n, zero=name == "rho")
            for name, v in (("E", E), ("rho", rho), ("A", A), ("Iy", Iy), ("Iz", Iz), ("J", J))}
    shear = {name: None if v is None else _check_positive(builder, what, name, v, n)
             for name, v in (("Ay", Ay), ("Az", Az))}
    Gv = _shear_modulus(builder, what, vals["E"], nu, G, n)
    X1, X2 = builder.nodes[conn[:, 0]], builder.nodes[conn[:, 1]]
    _check_geometry(builder, what, X1, X2, orientation)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # checked just below
        Ke, Me = frame_matrices(X1, X2, G=Gv, orientation=orientation, theory=theory, mass=mass,
                                **vals, **shear)
    _check_finite(builder, what, Ke, Me, {**vals, "G": Gv})
    builder.add_elements(element_dofs(conn), Ke, Me)


def _check_finite(builder, what, Ke, Me, props: dict) -> None:
    """Finite element matrices, else a ModelError naming the first element and its section (a
    value so large or small that a product overflows, e.g. ``12 E I / (G A L^2)`` for an area
    of 1e-300, passes the positivity checks)."""
    bad = ~(np.isfinite(Ke).all(axis=(1, 2)) & np.isfinite(Me).all(axis=(1, 2)))
    if np.any(bad):
        e = int(np.flatnonzero(bad)[0])
        section = ", ".join(f"{k} = {float(v[e]):g}" for k, v in props.items())
        raise _fail(builder, what, f"the matrices of element {e} are not finite ({section}): a "
                    "value too large or too small for floating point")


# -- tapered beams: sections that vary along the element ------------------------------------------
GAUSS_PER_SPAN = 6
SPAN_RATIO = 1.25
"""A tapered beam's spans between stations are cut where a section property has changed by
this factor (geometrically: about ``log(ratio) / log(1.25)`` pieces, 62 for a ratio of 1e6),
each piece integrated by :data:`GAUSS_PER_SPAN` Gauss points: the flexibility's ``1 / EI`` of
a linear ``EI`` is then integrated to ~1e-15 (on a whole span of ratio 4, 8 points gave only
2e-8)."""


def station_quadrature(x, values=()) -> tuple[np.ndarray, np.ndarray]:
    """Points ``xi`` and weights ``w`` on ``[0, 1]`` for the spans between the stations ``x``
    (S,), increasing from 0 to 1: each span cut where one of ``values`` (arrays (S,) > 0, linear
    between stations) reaches ``lo SPAN_RATIO^k`` from its smaller end ``lo``, so that none
    changes by more than :data:`SPAN_RATIO` over a piece; :data:`GAUSS_PER_SPAN` Gauss points on
    each piece."""
    g, gw = np.polynomial.legendre.leggauss(GAUSS_PER_SPAN)
    x = np.asarray(x, float)
    cuts = [x]
    for v in values:
        v = np.asarray(v, float)
        for a, b, va, vb in zip(x[:-1], x[1:], v[:-1], v[1:], strict=True):
            lo, hi = min(va, vb), max(va, vb)
            if not hi > SPAN_RATIO * lo:
                continue
            levels = lo * SPAN_RATIO ** np.arange(1, np.ceil(np.log(hi / lo)
                                                             / np.log(SPAN_RATIO)))
            cuts.append(a + (b - a) * (levels - va) / (vb - va))
    cuts = np.unique(np.concatenate(cuts))
    a, h = cuts[:-1, None], np.diff(cuts)[:, None]
    return (a + 0.5 * h * (g + 1.0)).ravel(), (0.5 * h * gw).ravel()


def tapered_bending_stiffness(L, w, xi, EI, GAs) -> np.ndarray:
    """Bending stiffness (E, 4, 4) on ``(v1, theta1, v2, theta2)`` of a beam whose ``EI(x)`` and
    shear stiffness ``G As(x)`` vary along it, from its exact flexibility.

    End 1 clamped, a force ``P`` and a moment ``C`` at end 2 give ``M(x) = P (L - x) + C``; the
    flexibility of ``(v2, theta2)`` is

        F = int_0^L [[(L - x)^2 / EI + 1 / (G As), (L - x) / EI], [(L - x) / EI, 1 / EI]] dx

    and ``K = B^T F^-1 B`` with the deformation ``B u = (v2 - v1 - L theta1, theta2 - theta1)``,
    which rigid motions leave zero. Uniform sections give :func:`planar_bending_stiffness`.

    ``EI``, ``GAs``: (E, Q) at the points ``xi`` (Q,) of ``[0, 1]`` with weights ``w``
    (:func:`station_quadrature`); ``GAs = inf`` for no shear flexibility.
    """
    L = np.asarray(L, float)
    s = 1.0 - xi
    f = w / EI
    F11 = L**3 * (f * s**2).sum(1) + L * (w / GAs).sum(1)
    F12 = L**2 * (f * s).sum(1)
    F22 = L * f.sum(1)
    Kbb = np.stack([np.stack([F22, -F12], -1), np.stack([-F12, F11], -1)], -2)
    Kbb /= (F11 * F22 - F12**2)[:, None, None]
    B = np.zeros((len(L), 2, 4))
    B[:, 0, 0], B[:, 0, 1], B[:, 0, 2] = -1.0, -L, 1.0
    B[:, 1, 1], B[:, 1, 3] = -1.0, 1.0
    return np.swapaxes(B, 1, 2) @ Kbb @ B


def bending_shapes(xi, L, Phi) -> tuple[np.ndarray, np.ndarray]:
    """Timoshenko shape functions (E, Q, 4) of ``v`` and ``theta`` on ``(v1, theta1, v2,
    theta2)`` at the points ``xi`` of ``[0, 1]`` (Friedman & Kosmatka 1993), ``d = 1 + Phi``:

        N_v = [2 xi^3 - 3 xi^2 - Phi xi + d, L (xi^3 - (2 + Phi/2) xi^2 + (1 + Phi/2) xi),
               -2 xi^3 + 3 xi^2 + Phi xi, L (xi^3 - (1 - Phi/2) xi^2 - Phi/2 xi)] / d
        N_t = [6 (xi^2 - xi) / L, 3 xi^2 - (4 + Phi) xi + d, -6 (xi^2 - xi) / L,
               3 xi^2 - (2 - Phi) xi] / d
    """
    x = np.asarray(xi, float)[None, :]
    L, P = np.asarray(L, float)[:, None], np.asarray(Phi, float)[:, None]
    d = 1.0 + P
    Nv = np.stack([2 * x**3 - 3 * x**2 - P * x + d,
                   L * (x**3 - (2 + P / 2) * x**2 + (1 + P / 2) * x),
                   -2 * x**3 + 3 * x**2 + P * x,
                   L * (x**3 - (1 - P / 2) * x**2 - P / 2 * x)], -1)
    Nt = np.stack([6 * (x**2 - x) / L, 3 * x**2 - (4 + P) * x + d, -6 * (x**2 - x) / L,
                   3 * x**2 - (2 - P) * x], -1)
    return Nv / d[..., None], Nt / d[..., None]


def _tapered_local(L, E, G, taper: dict, mass: str) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness and mass (E, 12, 12) of tapered bars: every section property linear
    between the stations (``taper``: points ``xi``, weights ``w`` and (E, Q) arrays ``A, I1, I2,
    J, mu, rp, As1, As2`` there). Axial and torsion ``1 / int dx / (EA)``,
    ``1 / int dx / (GJ)`` (0 where J reaches 0 at a station); bending
    :func:`tapered_bending_stiffness`. Lumped mass: ``int mu (1 - x/L) dx`` at end A and
    ``int mu x/L dx`` at end B (the mass and its centre exact; ``"beam"`` also ``rp`` so about
    the axis); consistent: ``int mu N^T N dx`` with the shape functions of the uniform beam of
    the same ``int dx / EI`` and ``int dx / (G As)``."""
    xi, w = taper["xi"], taper["w"]
    E, G = E[:, None], G[:, None]
    lin = np.stack([1.0 - xi, xi], -1)  # (Q, 2)
    axial = 1.0 / (L * (w / (E * taper["A"])).sum(1))
    # J = 0 (given as 0 at every point where it reaches 0 at a station: int dx / (G J) then
    # diverges): no torsional stiffness
    stiff = taper["J"].min(axis=1) > 0
    with np.errstate(divide="ignore"):
        flex = L * (w / (G * taper["J"])).sum(1)
    torsion = np.where(stiff, 1.0 / np.where(stiff, flex, 1.0), 0.0)
    bends = [(E * taper[i], G * taper[a]) for i, a in (("I1", "As1"), ("I2", "As2"))]
    K = _scatter(_two_node(axial), _two_node(torsion),
                 *(tapered_bending_stiffness(L, w, xi, EI, GAs) for EI, GAs in bends))
    n, mu, rp = len(L), taper["mu"], taper["rp"]
    if mass in ("bar", "beam"):
        ends = L[:, None] * (w * mu) @ lin  # (E, 2)
        node = np.zeros((n, 2, 6))
        node[:, :, :3] = ends[:, :, None]
        if mass == "beam":
            node[:, :, 3] = L[:, None] * (w * rp) @ lin
        return K, node.reshape(n, 12)[:, :, None] * np.eye(12)
    if mass not in ("consistent", "coupled"):
        raise ModelError(f"unknown bar mass {mass!r}: expected one of {', '.join(LUMPINGS)}")
    rod = lambda m: L[:, None, None] * np.einsum("eq,qa,qb->eab", w * m, lin, lin)  # noqa: E731
    full = mass == "consistent"  # (coupled: Nastran's cubic shapes, no rotary inertia, _bar_mass)
    rho = np.divide(mu, taper["A"], out=np.zeros_like(mu), where=taper["A"] > 0) * full
    blocks = []
    for EI, GAs in bends:
        flex = L * (w / EI).sum(1)  # L / EI_mean
        Phi = 12.0 * L * (w / GAs).sum(1) / (L**2 * flex) if full else np.zeros(n)
        Nv, Nt = bending_shapes(xi, L, Phi)
        rI = rho * EI / E  # rho I at the points
        blocks.append(L[:, None, None] * (
            np.einsum("eq,eqa,eqb->eab", w * mu, Nv, Nv)
            + np.einsum("eq,eqa,eqb->eab", w * rI, Nt, Nt)))
    return K, _scatter(rod(mu), rod(rp), *blocks)


# -- bars and beams of a Nastran deck: offsets, pin flags, per-element shear, Nastran lumping ---
LUMPINGS = ("consistent", "coupled", "translational", "bar", "beam")
"""Mass of :func:`bar_matrices`: consistent (with the section's rotary inertia, bending
``rho I`` and polar ``rho_polar``), Nastran's coupled mass (``PARAM,COUPMASS,1``) of a CBEAM
(``"coupled"``: the cubic, Euler-Bernoulli shapes whatever the shear flexibility, no rotary
inertia of the section, the polar term) or a CBAR (``"translational"``: the same without the
polar term), or Nastran's lumped CBAR/CROD (``"bar"``: translations only) or CBEAM (``"beam"``:
translations and the torsional term)."""


def _release(K, M, released) -> tuple[np.ndarray, np.ndarray]:
    """Static condensation of the ``released`` local DOFs (pin flags), per pattern.

    ``u_r = -K_rr^-1 K_rc u_c``; with ``T = [I; -K_rr^-1 K_rc]`` on the retained DOFs,
    ``K* = T^T K T`` (the condensed stiffness) and ``M* = T^T M T``, written back into 12 x 12
    matrices whose released rows and columns are zero.
    """
    K, M = K.copy(), M.copy()
    patterns, inv = np.unique(released, axis=0, return_inverse=True)
    for p, mask in enumerate(patterns):
        if not mask.any():
            continue
        e = np.flatnonzero(inv.ravel() == p)
        r, c = np.flatnonzero(mask), np.flatnonzero(~mask)
        Ke = K[e]
        X = -np.linalg.solve(Ke[:, r[:, None], r], Ke[:, r[:, None], c])  # (E, r, c)
        T = np.zeros((len(e), 12, len(c)))
        T[:, c, np.arange(len(c))] = 1.0
        T[:, r, :] = X
        Tt = np.swapaxes(T, 1, 2)
        out = np.zeros((len(e), 12, 12))
        out[:, c[:, None], c] = Tt @ Ke @ T
        K[e] = out
        out = np.zeros((len(e), 12, 12))
        out[:, c[:, None], c] = Tt @ M[e] @ T
        M[e] = out
    return K, M


def _offset_links(wa, wb) -> np.ndarray:
    """(E, 12, 12) rigid links ``u_end = u_grid + theta x w`` from the grids to the element ends."""
    E = len(wa)
    T = np.tile(np.eye(12), (E, 1, 1))
    for k, w in ((0, wa), (6, wb)):
        T[:, k:k + 3, k + 3:k + 6] = -_skew_batch(w)
    return T


def _skew_batch(w) -> np.ndarray:
    x, y, z = np.asarray(w, float).T
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1),
                     np.stack([-y, x, o], -1)], 1)


def _bar_mass(L, mu, rp, A, I1, I2, Phi1, Phi2, mass) -> np.ndarray:
    """Local mass (E, 12, 12) of uniform bars (:func:`bar_matrices`' ``mass``)."""
    n = len(L)
    if mass in ("consistent", "coupled", "translational"):
        rod = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
        # (translational: MSC's CBAR coupled mass; its modes of MSC's PT145 stick model within
        # 2.7e-7 of the f06, 2.6e-4 apart with the rotary terms. coupled: NX's CBEAM, whose
        # ten modes of a shear-flexible cantilever match the cubic shapes without rotary inertia
        # to 7 digits, and were 0.2-7% off with the Timoshenko shapes and rotary inertia)
        full = mass == "consistent"
        rho = np.divide(mu, A, out=np.zeros(n), where=A > 0) * full
        if not full:
            Phi1, Phi2 = np.zeros(n), np.zeros(n)
        return _scatter((mu * L)[:, None, None] * rod, (rp * L * (mass != "translational"))[
            :, None, None] * rod, planar_bending_mass(L, mu, rho * I1, Phi1),
            planar_bending_mass(L, mu, rho * I2, Phi2))
    if mass in ("bar", "beam"):
        node = np.zeros((n, 6))
        node[:, :3] = 0.5 * (mu * L)[:, None]
        if mass == "beam":
            node[:, 3] = 0.5 * rp * L
        return np.concatenate([node, node], axis=1)[:, :, None] * np.eye(12)
    raise ModelError(f"unknown bar mass {mass!r}: expected one of {', '.join(LUMPINGS)}")


def bar_matrices(X1, X2, *, E, G, A, I1, I2, J, mass_per_length, rho_polar, orientation,
                 shear_area_1=None, shear_area_2=None, offset_a=None, offset_b=None,
                 released=None, mass="consistent", taper=None) -> tuple[np.ndarray, np.ndarray]:
    """Global stiffness and mass (E, 12, 12) of Nastran CBAR/CBEAM elements.

    Parameters
    ----------
    X1, X2 : (E, 3) grid positions (basic).
    E, G, A, J : (E,) moduli, area, torsion constant.
    I1, I2 : (E,) second moments for bending in plane 1 (local x-y, about local z) and plane 2.
    mass_per_length : (E,) ``rho A + NSM``.
    rho_polar : (E,) mass moment of inertia per length about the axis, ``rho (I1 + I2) + NSI``.
    orientation : (E, 3) the vector ``v`` of the local x-y plane (basic).
    shear_area_1, shear_area_2 : (E,) shear areas ``K1 A``, ``K2 A`` for shear in planes 1
        and 2; ``inf`` (or None) for no shear flexibility (Euler-Bernoulli).
    offset_a, offset_b : (E, 3) offsets ``W`` from the grids to the element ends (basic).
    released : (E, 12) bool, the pin flags: element-frame DOFs released at end A (0-5) and
        end B (6-11).
    mass : ``"consistent"``, ``"coupled"``, ``"translational"``, ``"bar"`` or ``"beam"`` (see
        :data:`LUMPINGS`).
    taper : dict, optional
        Sections that vary along the elements (a tapered PBEAM): the points ``xi`` and weights
        ``w`` of :func:`station_quadrature` and (E, Q) arrays ``A, I1, I2, J, mu, rp, As1,
        As2`` at them, in place of the uniform section (:func:`_tapered_local`).

    Notes
    -----
    The element runs between its ends ``X + W``. Local matrices as in :func:`frame_matrices`;
    ``Phi_1 = 12 E I1 / (G K1 A L^2)``. Lumped ``"bar"``: ``mu L / 2`` on the three translations
    of each end, no rotary inertia (Nastran's CBAR and CROD without ``PARAM,COUPMASS``);
    ``"beam"`` adds ``rho_polar L / 2`` about the element axis at each end (Nastran's CBEAM).
    Pin flags condense the released DOFs (:func:`_release`); offsets act through the rigid links
    ``u_end = u_grid + theta x W``: ``K = T_W^T T_L^T K_loc T_L T_W``.
    """
    X1, X2 = np.atleast_2d(X1).astype(float), np.atleast_2d(X2).astype(float)
    n = len(X1)
    wa = np.zeros((n, 3)) if offset_a is None else np.asarray(offset_a, float)
    wb = np.zeros((n, 3)) if offset_b is None else np.asarray(offset_b, float)
    Lam, L = local_axes(X1 + wa, X2 + wb, orientation)
    b = [np.broadcast_to(np.asarray(a, float), (n,)) for a in
         (E, G, A, I1, I2, J, mass_per_length, rho_polar)]
    Ev, Gv, Av, I1v, I2v, Jv, mu, rp = b
    As1 = np.full(n, np.inf) if shear_area_1 is None else np.broadcast_to(shear_area_1, (n,))
    As2 = np.full(n, np.inf) if shear_area_2 is None else np.broadcast_to(shear_area_2, (n,))
    Phi1 = 12.0 * Ev * I1v / (Gv * As1 * L**2)
    Phi2 = 12.0 * Ev * I2v / (Gv * As2 * L**2)
    if taper is not None:
        K, M = _tapered_local(L, Ev, Gv, taper, mass)
    else:
        K = _scatter(_two_node(Ev * Av / L), _two_node(Gv * Jv / L),
                     planar_bending_stiffness(L, Ev * I1v, Phi1),
                     planar_bending_stiffness(L, Ev * I2v, Phi2))
        M = _bar_mass(L, mu, rp, Av, I1v, I2v, Phi1, Phi2, mass)
    if released is not None and np.any(released):
        K, M = _release(K, M, np.asarray(released, bool))
    K, M = _to_global(K, Lam), _to_global(M, Lam)
    if np.any(wa) or np.any(wb):
        T = _offset_links(wa, wb)
        Tt = np.swapaxes(T, 1, 2)
        K, M = Tt @ K @ T, Tt @ M @ T
    return K, M


def rod_matrices(X1, X2, *, E, G, A, J, mass_per_length, mass="consistent"):
    """Global stiffness and mass (E, 12, 12) of Nastran CROD/CONROD/CTUBE elements.

    Axial ``E A / L`` and torsion ``G J / L`` only. Mass: consistent ``mu L / 6 [[2, 1], [1, 2]]``
    on each translation (``"consistent"``); Nastran's coupled mass (``"coupled"``,
    ``PARAM,COUPMASS,1``): along the axis the mean of the consistent and the lumped,
    ``mu L / 12 [[5, 1], [1, 5]]``, across it the lumped ``mu L / 2`` per end (MSC's ten-bar
    truss: its eight modes to the f06's 7 digits, 1.3-9.3% off with the consistent mass); or
    Nastran's lumped ``mu L / 2`` per end on every translation (``"bar"``). No torsional inertia.
    Each is invariant to the transverse axes, so any ``v`` off the axis serves.
    """
    X1, X2 = np.atleast_2d(X1).astype(float), np.atleast_2d(X2).astype(float)
    n = len(X1)
    d = X2 - X1
    with np.errstate(invalid="ignore", divide="ignore"):  # zero length: local_axes says so
        x = d / np.linalg.norm(d, axis=1, keepdims=True)
    v = np.where(np.abs(x[:, 2:3]) > 0.9, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    Lam, L = local_axes(X1, X2, v)
    Ev, Gv, Av, Jv, mu = (np.broadcast_to(np.asarray(a, float), (n,))
                          for a in (E, G, A, J, mass_per_length))
    zero = np.zeros((n, 4, 4))
    K = _scatter(_two_node(Ev * Av / L), _two_node(Gv * Jv / L), zero, zero)
    if mass == "consistent":
        rod = (mu * L)[:, None, None] * np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
        M = np.zeros((n, 12, 12))
        for k in range(3):
            idx = np.array([k, 6 + k])
            M[:, idx[:, None], idx] = rod
    elif mass == "coupled":  # (in the element frame: axial and transverse terms differ)
        M = np.zeros((n, 12, 12))
        M[:, [0, 6], [0, 6]] = 5.0 / 12.0 * (mu * L)[:, None]
        M[:, [0, 6], [6, 0]] = 1.0 / 12.0 * (mu * L)[:, None]
        for k in (1, 2, 7, 8):
            M[:, k, k] = 0.5 * mu * L
        M = _to_global(M, Lam)
    elif mass == "bar":
        node = np.zeros((n, 6))
        node[:, :3] = 0.5 * (mu * L)[:, None]
        M = np.concatenate([node, node], axis=1)[:, :, None] * np.eye(12)
    else:
        raise ModelError(f"unknown rod mass {mass!r}: expected consistent, coupled or bar")
    return _to_global(K, Lam), M
