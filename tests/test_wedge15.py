"""The 15-node wedge (``wedge15``, Nastran CPENTA15, Abaqus C3D15): its shape functions, its DOFs
on scikit-fem's edges, exact fields, mass, bending against beam theory and the 20-node brick,
and the same mesh read from a Nastran deck, an Abaqus input file and a VTU file."""

import textwrap

import meshio
import numpy as np
import pytest
import scipy.linalg as sla
import skfem
from test_solid import box_mesh

import fe
from fe.component import ModelError
from fe.elements.solid import _WEDGE15_EDGES, _basis_and_slots, add_solids
from fe.elements.wedge15 import ElementWedgeS2, wedge15_shape
from fe.io import read_component
from reduction.eigen import modes

E, NU, RHO = 7.0e10, 0.3, 2700.0
# Nastran CPENTA15 G7..G15 on 12, 23, 31, 14, 25, 36, 45, 56, 64; VTK: 12, 23, 31, 45, 56, 64, 14,
# 25, 36 (the permutation is its own inverse)
NASTRAN = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 13, 14, 9, 10, 11]


def component(pts, cells, lumped=False, **kw):
    b = fe.ComponentBuilder("w", pts)
    add_solids(b, None, cells, "wedge15", E=kw.pop("E", E), nu=kw.pop("nu", NU),
               rho=kw.pop("rho", RHO), lumped=lumped, **kw)
    return b.build()


def field_vector(c, u):
    """The component's DOF vector of the nodal displacements ``u`` (N, 3)."""
    x = np.zeros(c.n)
    x[c.dofs[:, :3]] = u
    return x


# -- the element on its reference cell ----------------------------------------------------------
def test_shape_functions_are_nodal_complete_quadratics_with_exact_gradients():
    rng = np.random.default_rng(1)
    P = rng.random((3, 200))
    P[:2] *= 0.5  # inside the triangle x + y <= 1
    nodes = ElementWedgeS2.doflocs.T
    V = np.array([wedge15_shape(nodes, i)[0] for i in range(15)])
    np.testing.assert_array_equal(V, np.eye(15))  # N_i(x_j) = delta_ij
    phi = np.array([wedge15_shape(P, i)[0] for i in range(15)])
    x, y, z = P
    X, Y, Z = nodes
    # every quadratic of (x, y, z) is its own interpolant: sum_i p(x_i) N_i = p
    for p in (lambda x, y, z: 1 + 0 * x, lambda x, y, z: x, lambda x, y, z: z,
              lambda x, y, z: x * x, lambda x, y, z: x * y, lambda x, y, z: y * z,
              lambda x, y, z: z * z, lambda x, y, z: 3 - x * z + 2 * y * y):
        assert np.abs(p(X, Y, Z) @ phi - p(x, y, z)).max() < 1e-14
    h = 1e-6
    for i in range(15):
        dphi = wedge15_shape(P, i)[1]
        for k in range(3):
            d = np.zeros((3, 1))
            d[k] = h
            fd = (wedge15_shape(P + d, i)[0] - wedge15_shape(P - d, i)[0]) / (2 * h)
            assert np.abs(fd - dphi[k]).max() < 1e-8


def test_edge_dofs_sit_on_the_midpoints_of_scikit_fems_edges():
    """scikit-fem gives edge DOF k of a cell to its edge t2e[k]: the element's edge functions
    must be numbered as MeshWedge1's local edges (RefWedge.edges), which a cell's DOF locations
    (the mapped reference nodes) show."""
    pts, cells = box_mesh("wedge", size=(2.0, 1.0, 0.5), n=(2, 2, 2), distort=0.2)
    mesh = skfem.MeshWedge1(pts.T.copy(), cells.T.copy())
    basis = skfem.Basis(mesh, ElementWedgeS2())
    edge_mid = mesh.p[:, mesh.edges].mean(axis=1)
    np.testing.assert_allclose(basis.doflocs[:, basis.edge_dofs[0]], edge_mid, atol=1e-14)
    np.testing.assert_allclose(basis.doflocs[:, basis.nodal_dofs[0]], mesh.p, atol=1e-14)


def test_mid_side_nodes_reach_their_own_edges_in_the_assembled_slots():
    """The builder node each edge DOF is given lies at that DOF's location (a mid-side node
    mapped by topology, not by its position in the cell)."""
    pts, cells = box_mesh("wedge15", size=(2.0, 1.0, 0.5), n=(2, 2, 1), distort=0.2)
    from fe.elements.solid import SOLID_TYPES

    basis, raw = _basis_and_slots(pts, cells, SOLID_TYPES["wedge15"], "test")
    for c in range(3):
        for dofs in (basis.nodal_dofs[c], basis.edge_dofs[c]):
            assert np.all(raw[dofs] % 6 == c)
            np.testing.assert_allclose(pts[raw[dofs] // 6].T, basis.doflocs[:, dofs],
                                       atol=1e-14)


def test_renumbered_cells_give_the_same_matrices():
    """A cell's node list turned about its axis, or mirrored top to bottom (its mid-side nodes
    permuted to match), describes the same cell."""
    pts, cells = box_mesh("wedge15", size=(1.0, 0.6, 0.4), n=(2, 1, 1), distort=0.0)
    ref = component(pts, cells)
    turn = [1, 2, 0, 4, 5, 3, 7, 8, 6, 10, 11, 9, 13, 14, 12]
    mirror = [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8, 12, 13, 14]
    for perm in (turn, mirror):
        c = component(pts, cells[:, perm])
        assert abs(c.K - ref.K).max() < 1e-12 * abs(ref.K).max()
        assert abs(c.M - ref.M).max() < 1e-12 * abs(ref.M).max()


# -- physics: rigid motions, exact fields, mass --------------------------------------------------
def test_free_distorted_mesh_has_exactly_six_rigid_body_modes():
    pts, cells = box_mesh("wedge15", size=(2.0, 1.0, 1.0), n=(2, 2, 2), distort=0.25)
    c = component(pts, cells)
    w = sla.eigh(c.K.toarray(), c.M.toarray(), eigvals_only=True)
    assert np.all(np.abs(w[:6]) < 1e-10 * w[6]) and w[6] > 1e-3 * w[-1] / len(w)
    R = c.rigid_body_vectors(origin=(0.3, -0.2, 0.1))
    assert np.abs(c.K @ R).max() < 1e-12 * abs(c.K).max()


def test_pure_bending_quadratic_field_is_exact():
    """Saint-Venant's pure bending, ``u = kappa (x z, -nu y z, -x^2/2 + nu (y^2 - z^2)/2)``
    about the centroid: a quadratic field with ``sigma_xx = E kappa z`` only. The wedges carry
    it exactly, so the strain energy is ``E I kappa^2 L / 2`` and ``K u`` vanishes everywhere
    but on the loaded ends (the consistent forces of the end tractions: moments ``E I kappa``)."""
    L, b, h, kappa = 2.0, 0.3, 0.5, 1e-3
    pts, cells = box_mesh("wedge15", size=(L, b, h), n=(4, 2, 3), origin=(0.0, -b / 2, -h / 2))
    c = component(pts, cells)
    x, y, z = pts.T
    u = kappa * np.column_stack([x * z, -NU * y * z, -x**2 / 2 + NU * (y**2 - z**2) / 2])
    v = field_vector(c, u)
    inertia = b * h**3 / 12
    assert 0.5 * v @ (c.K @ v) == pytest.approx(0.5 * E * inertia * kappa**2 * L, rel=1e-12)
    f = (c.K @ v)[c.dofs[:, :3]]
    ends = (x < 1e-9) | (x > L - 1e-9)
    assert np.abs(f[~ends]).max() < 1e-11 * np.abs(f).max()
    assert f[x > L - 1e-9, 0] @ z[x > L - 1e-9] == pytest.approx(E * inertia * kappa, rel=1e-12)


def test_a_quadratic_field_is_interpolated_exactly_on_affine_cells():
    """On a sheared box (affine cells) the interpolant of any quadratic field equals the field
    at every quadrature point of every cell (the serendipity wedge holds all of P2)."""
    A = np.array([[1.0, 0.3, 0.2], [0.1, 0.8, -0.2], [0.0, 0.25, 1.1]])
    pts, cells = box_mesh("wedge15", size=(1.0, 1.0, 1.0), n=(2, 2, 2))
    pts = pts @ A.T
    from fe.elements.solid import SOLID_TYPES

    def quad(p):
        x, y, z = p
        return np.stack([1 + x * y - 2 * z * z, x * x - y * z + 0.5 * x, 3 * x * z + y * y - z])

    basis, raw = _basis_and_slots(pts, cells, SOLID_TYPES["wedge15"], "test")
    node, comp = raw // 6, raw % 6
    coef = quad(pts[node].T)[comp, np.arange(len(raw))]
    values = np.asarray(basis.interpolate(coef))  # (3, cells, points)
    exact = quad(basis.mapping.F(basis.X))
    assert np.abs(values - exact).max() < 1e-13


@pytest.mark.parametrize("lumped", [False, True])
def test_mass_totals_rho_volume_and_hrz_keeps_it_on_every_cell(lumped):
    size = (1.3, 0.7, 0.5)
    pts, cells = box_mesh("wedge15", size=size, n=(3, 2, 2), distort=0.25)
    c = component(pts, cells, lumped=lumped)
    ones = field_vector(c, np.tile([1.0, 0.0, 0.0], (len(pts), 1)))
    assert ones @ (c.M @ ones) == pytest.approx(RHO * np.prod(size), rel=1e-12)
    if lumped:
        d = c.M.diagonal()
        assert abs(c.M - np.diag(d)).max() == 0.0 and d.min() > 0
        # HRZ cell by cell: one cell alone weighs rho times its own volume
        one = component(pts, cells[:1], lumped=True).M.diagonal().sum() / 3
        full = component(pts, cells[:1]).M
        e = field_vector(component(pts, cells[:1]), np.tile([1.0, 0, 0], (len(pts), 1)))
        assert one == pytest.approx(e @ (full @ e), rel=1e-12)


# -- convergence in bending ----------------------------------------------------------------------
def _cantilever(cell_type, n, L=1.0, h=0.05):
    pts, cells = box_mesh(cell_type, size=(L, h, h), n=n)
    b = fe.ComponentBuilder("c", pts)
    add_solids(b, None, cells, cell_type, E=E, nu=NU, rho=RHO)
    b.fix(np.flatnonzero(pts[:, 0] < 1e-12), range(3))
    c = b.build()
    return modes(c.K, c.M, 3).frequencies_hz[:2]


def test_cantilever_of_wedges_bends_as_beam_theory_and_the_20_node_brick():
    """A clamped square bar, L/h = 20, of 10 or 20 bricks each split into two wedges: the two
    first bending frequencies within 1.2% and 0.6% of Euler-Bernoulli's (above it, the clamped
    face's lateral contraction held), within 0.1% of the 20-node bricks on the same nodes, and
    falling with the mesh (conforming, consistent mass: bounded from above)."""
    L, h = 1.0, 0.05
    f_eb = 1.875104069**2 / (2 * np.pi * L**2) * np.sqrt(E * h**2 / 12 / RHO)
    coarse = _cantilever("wedge15", (10, 1, 1))
    fine = _cantilever("wedge15", (20, 1, 1))
    brick = _cantilever("hexahedron20", (20, 1, 1))
    assert np.all(np.abs(coarse / f_eb - 1) < 0.012) and np.all(np.abs(fine / f_eb - 1) < 0.006)
    assert np.all(fine < coarse)
    np.testing.assert_allclose(fine, brick, rtol=1e-3)


# -- the same mesh three ways --------------------------------------------------------------------
def _decks(tmp_path, pts, cells):
    """The mesh as a Nastran deck (CPENTA, 15 grids), an Abaqus input file (C3D15) and a VTU
    file with its component file; IDs and labels from 1."""
    grids = [f"GRID,{i + 1},,{x!r},{y!r},{z!r}" for i, (x, y, z) in enumerate(pts)]
    cards = []
    for e, cell in enumerate(cells[:, NASTRAN] + 1):
        g = [str(v) for v in cell]
        cards.append(f"CPENTA,{e + 1},1,{','.join(g[:6])}\n,{','.join(g[6:14])}\n,{g[14]}")
    bdf = tmp_path / "w.bdf"
    bdf.write_text("SOL 103\nCEND\nBEGIN BULK\nPARAM,COUPMASS,1\n" + f"MAT1,1,{E},,{NU},{RHO}\n"
                   "PSOLID,1,1\n" + "\n".join(grids + cards) + "\nENDDATA\n")
    inp = tmp_path / "w.inp"
    inp.write_text("\n".join(
        ["*NODE"] + [f"{i + 1}, {x!r}, {y!r}, {z!r}" for i, (x, y, z) in enumerate(pts)]
        + ["*ELEMENT, TYPE=C3D15, ELSET=BODY"]
        + [", ".join(map(str, [e + 1, *(cell + 1)])) for e, cell in enumerate(cells)]
        + ["*MATERIAL, NAME=AL", "*ELASTIC", f"{E}, {NU}", "*DENSITY", f"{RHO}",
           "*SOLID SECTION, ELSET=BODY, MATERIAL=AL", ","]) + "\n")
    meshio.write(tmp_path / "w.vtu", meshio.Mesh(
        pts, [("wedge15", cells)], cell_data={"gmsh:physical": [np.ones(len(cells), int)]}))
    toml = tmp_path / "w.toml"
    toml.write_text(textwrap.dedent(f"""\
        name = "w"
        mesh = "w.vtu"
        [materials.al]
        E = {E}
        nu = {NU}
        rho = {RHO}
        [[solid]]
        cells = "1"
        material = "al"
        """))
    return bdf, inp, toml


def _by_point(c, pts):
    """K and M of ``c`` with its DOFs in the order ``3 point + direction`` of ``pts``."""
    order = [int(np.argmin(np.linalg.norm(c.nodes - p, axis=1))) for p in pts]
    assert np.abs(c.nodes[order] - pts).max() < 1e-12 and c.n == 3 * len(pts)
    idx = c.dofs[order, :3].ravel()
    return c.K[idx][:, idx].toarray(), c.M[idx][:, idx].toarray()


def test_nastran_abaqus_and_vtu_give_the_same_matrices(tmp_path):
    pts, cells = box_mesh("wedge15", size=(1.0, 0.8, 0.6), n=(2, 2, 2), distort=0.2)
    bdf, inp, toml = _decks(tmp_path, pts, cells)
    K0, M0 = _by_point(component(pts, cells), pts)
    for path in (bdf, inp, toml):
        K, M = _by_point(read_component(path), pts)
        assert np.abs(K - K0).max() < 1e-12 * np.abs(K0).max(), path.name
        assert np.abs(M - M0).max() < 1e-12 * np.abs(M0).max(), path.name


def test_nastran_lumped_cpenta15_is_hrz(tmp_path):
    pts, cells = box_mesh("wedge15", size=(1.0, 0.8, 0.6), n=(2, 1, 1), distort=0.0)
    bdf, _, _ = _decks(tmp_path, pts, cells)
    bdf.write_text(bdf.read_text().replace("PARAM,COUPMASS,1\n", ""))
    _, M = _by_point(read_component(bdf), pts)
    _, M0 = _by_point(component(pts, cells, lumped=True), pts)
    assert np.abs(M - M0).max() < 1e-12 * np.abs(M0).max()


# -- errors -------------------------------------------------------------------------------------
def test_a_blank_mid_side_grid_is_an_error_naming_the_cpenta(tmp_path):
    pts, cells = box_mesh("wedge15", size=(1.0, 0.8, 0.6), n=(1, 1, 1))
    bdf, _, _ = _decks(tmp_path, pts, cells)
    lines = bdf.read_text().splitlines()
    i = next(k for k, s in enumerate(lines) if s.startswith("CPENTA,2,"))
    fields = lines[i + 1].split(",")
    fields[2] = ""  # G8 of CPENTA 2
    lines[i + 1] = ",".join(fields)
    bdf.write_text("\n".join(lines) + "\n")
    with pytest.raises(ModelError, match="CPENTA 2.*midside nodes"):
        read_component(bdf)


def test_a_curved_wedge15_is_isoparametric_exact_in_volume_patch_and_rigid_motion():
    """15-node wedges with curved edges were refused ('must have straight edges'), where MSC
    solves them (MYSTRAN_Validation's nas_s30_penta, f06 round 18: its curved CPENTA15 pair
    reproduces MSC 2024.2's patch displacements to their print, 1e-7): now isoparametric. A
    box of them whose top is the parabola ``z = h + c x (L - x) / L^2`` (every node follows
    ``z -> z (1 + c x (L - x) / (L^2 h))``, held exactly by the map) has its exact volume, a
    uniform strain gives zero forces inside and the exact energy, rigid motions cost nothing;
    a mid-side node pulled past its edge's end is an error naming the fold."""
    L, W, h, c0 = 2.0, 1.0, 1.5, 0.3
    pts, cells = box_mesh("wedge15", size=(L, W, h), n=(3, 2, 2))
    x = pts[:, 0]
    pts = pts.copy()
    pts[:, 2] *= 1.0 + c0 * x * (L - x) / (L**2 * h)
    volume = L * W * (h + c0 / 6.0)
    comp = component(pts, cells, E=7.0, nu=0.3, rho=2.0)
    assert comp.mass_properties()["mass"] == pytest.approx(2.0 * volume, rel=1e-12)
    G = np.array([[1.0, 0.3, -0.2], [0.3, -0.5, 0.4], [-0.2, 0.4, 0.7]]) * 1e-3
    u = field_vector(comp, pts @ G.T)
    lam, mu = 7.0 * 0.3 / (1.3 * 0.4), 7.0 / 2.6
    assert 0.5 * u @ (comp.K @ u) == pytest.approx(
        0.5 * volume * (2 * mu * np.sum(G * G) + lam * np.trace(G) ** 2), rel=1e-10)
    f = (comp.K @ u)[comp.dofs[:, :3]]
    top = h * (1.0 + c0 * x * (L - x) / (L**2 * h))
    inner = np.all((pts[:, :2] > 1e-9) & (pts[:, :2] < [L - 1e-9, W - 1e-9]), axis=1) & \
        (pts[:, 2] > 1e-9) & (pts[:, 2] < top - 1e-9)
    assert inner.sum() > 0
    assert np.abs(f[inner]).max() < 1e-11 * np.abs(f).max()
    R = comp.rigid_body_vectors(origin=(0.3, -0.2, 0.1))
    assert np.abs(comp.K @ R).max() < 1e-12 * abs(comp.K).max()
    bad = pts.copy()
    bad[cells[0, 6]] = pts[cells[0, 0]] - 0.3 * (pts[cells[0, 1]] - pts[cells[0, 0]])
    with pytest.raises(ModelError, match=r"curved wedge15 cell\(s\) fold or degenerate"):
        component(bad, cells)


def test_checked_vtk_order_edges():
    """The mid-side node table is VTK's (vtkQuadraticWedge): (0,1), (1,2), (2,0), (3,4), (4,5),
    (5,3), (0,3), (1,4), (2,5); Abaqus's C3D15 is the same, Nastran's is NASTRAN above."""
    assert _WEDGE15_EDGES == [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4),
                              (2, 5)]
    nastran_edges = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 4), (2, 5), (3, 4), (4, 5), (5, 3)]
    assert [nastran_edges[NASTRAN[6 + k] - 6] for k in range(9)] == _WEDGE15_EDGES


def test_flattened_or_twisted_wedge15_is_an_error_naming_it():
    pts, cells = box_mesh("wedge15", size=(1.0, 0.8, 0.6), n=(1, 1, 1))
    flat = pts.copy()
    flat[cells[0, 3:6], 2] = 0.0  # the first cell's top face on its bottom one
    twisted = cells.copy()
    twisted[0, [4, 5]] = twisted[0, [5, 4]]
    for p, c in ((flat, cells), (pts, twisted)):
        with pytest.raises(ModelError, match="degenerate or mis-numbered wedge15 cell"):
            component(p, c)
