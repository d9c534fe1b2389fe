"""Concentrated masses, springs/bushings and rigid bodies."""

from __future__ import annotations

import numpy as np

from ..component import Component, ComponentBuilder, Connection, ModelError, skew


def inertia_tensor(inertia) -> np.ndarray:
    """3x3 tensor from ``[Ixx, Iyy, Izz, Ixy, Iyz, Ixz]`` (products as tensor entries) or a 3x3."""
    a = np.asarray(inertia, float)
    if a.shape == (3, 3):
        return 0.5 * (a + a.T)
    if a.shape != (6,):
        raise ModelError(f"inertia must have 6 entries [Ixx, Iyy, Izz, Ixy, Iyz, Ixz], got {a.tolist()}")
    Ixx, Iyy, Izz, Ixy, Iyz, Ixz = a
    return np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])


def rigid_mass_matrix(mass: float, inertia, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """6x6 mass matrix, about a reference node, of a rigid body with centre at ``offset`` from it.

    ``M = [[m I, -m [r]x], [m [r]x, J_c - m [r]x [r]x]]`` with ``J_c`` the inertia about the centre.
    """
    if not np.isfinite(mass) or mass < 0:
        raise ModelError(f"mass must be finite and >= 0, got {mass}")
    J = inertia_tensor(inertia)
    if not np.all(np.isfinite(J)):  # eigvalsh raised an unnamed 'Eigenvalues did not converge'
        raise ModelError(f"inertia must be finite numbers, got {J.tolist()}")
    if not np.all(np.isfinite(offset)):
        raise ModelError(f"offset must be finite numbers, got {np.asarray(offset).tolist()}")
    if np.any(np.linalg.eigvalsh(J) < -1e-12 * max(1.0, np.abs(J).max())):
        raise ModelError(f"inertia tensor is not positive semidefinite: {J.tolist()}")
    r = skew(offset)
    M = np.zeros((6, 6))
    with np.errstate(over="ignore", invalid="ignore"):  # checked below, with a clear message
        M[:3, :3] = mass * np.eye(3)
        M[:3, 3:] = -mass * r
        M[3:, :3] = mass * r
        M[3:, 3:] = J - mass * r @ r
    if not np.all(np.isfinite(M)):
        raise ModelError(f"the mass matrix of mass {mass:g} at offset "
                         f"{np.asarray(offset, float).tolist()} with inertia {J.tolist()} is not "
                         "finite (a value too large)")
    return M


def add_mass(builder: ComponentBuilder, node: int, mass: float, inertia=(0, 0, 0, 0, 0, 0),
             offset=(0.0, 0.0, 0.0)) -> None:
    """A concentrated mass (with inertia, centre offset from the node) on a 6-DOF node."""
    M = rigid_mass_matrix(mass, inertia, offset)
    builder.add_elements(6 * node + np.arange(6), None, M[None])


def add_spring(builder: ComponentBuilder, node_a: int, node_b: int | None, k6) -> None:
    """A 6x6 bushing between two nodes (``k`` diagonal of 6 or a full 6x6), or to ground."""
    k = np.asarray(k6, float)
    k = np.diag(k) if k.shape == (6,) else k
    if k.shape != (6, 6) or not np.allclose(k, k.T) or np.any(np.linalg.eigvalsh(k) < 0):
        raise ModelError(f"spring stiffness must be 6 values or a symmetric PSD 6x6, got {k.tolist()}")
    if node_b is None:
        builder.add_elements(6 * node_a + np.arange(6), k[None], None)
        return
    Ke = np.block([[k, -k], [-k, k]])
    dofs = np.concatenate([6 * node_a + np.arange(6), 6 * node_b + np.arange(6)])
    builder.add_elements(dofs, Ke[None], None)


def rigid_component(name: str, mass: float, inertia, center, connections: dict,
                    source: str = "<code>") -> Component:
    """A rigid body: one 6-DOF reference node at its first connection, ``K = 0``, 6x6 ``M``.

    Further connections are tied rigidly to the reference node. ``inertia`` is about ``center``.
    """
    if not connections:
        raise ModelError(f"{source}: rigid component {name!r} needs at least one [[connection]]")
    if not mass > 0:
        raise ModelError(f"{source}: rigid component {name!r}: mass must be > 0, got {mass}")
    names = list(connections)
    pts = np.array([connections[n] for n in names], float).reshape(-1, 3)
    b = ComponentBuilder(name, pts, source=source)
    c = np.asarray(center, float)
    try:
        add_mass(b, 0, mass, inertia, offset=c - pts[0])
    except ModelError as e:
        raise ModelError(f"{source}: rigid component {name!r}: {e}") from None
    b.add_elements(np.arange(6), np.zeros((1, 6, 6)), None)
    b.connections[names[0]] = Connection(names[0], 0, pts[0].copy())
    for i, n in enumerate(names[1:], start=1):
        # a connection node of a rigid body carries all six slots, each following the reference
        b.tie(0, [i], what=f"connection {n!r}", all_slots=True)
        b.connections[n] = Connection(n, i, pts[i].copy())
    comp = b.build()
    comp.rigid = True
    return comp
