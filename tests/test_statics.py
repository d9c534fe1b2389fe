"""Inertia relief, pseudo-flexibility and static gains against dense modal sums.

The models are 3D truss towers (translations only, consistent bar mass): a free tower has the six
rigid-body modes of a body; two towers joined by two shared nodes form a hinge, a mechanism with a
seventh rigid-body mode, which a support of six DOFs on one node cannot restrain.
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import fe
from fe.assemble import element_dofs
from reduction import statics
from reduction.factor import FactorizationError, factorize


# -- models ------------------------------------------------------------------------------------
def truss_matrices(nodes, bars, EA=1e7, rhoA=10.0):
    """Bar stiffness ``EA/L [[ee^T, -ee^T], [-ee^T, ee^T]]`` and consistent mass, (E, 6, 6)."""
    d = nodes[bars[:, 1]] - nodes[bars[:, 0]]
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    ee = np.einsum("ei,ej->eij", e, e) * (EA / L)[:, None, None]
    Ke = np.block([[ee, -ee], [-ee, ee]])
    m = (rhoA * L / 6.0)[:, None, None] * np.eye(3)
    Me = np.block([[2 * m, m], [m, 2 * m]])
    return Ke, Me


def tower_nodes_bars(bays, z0=0.0, first=0, shared=None):
    """A square truss tower of ``bays`` unit cubes, braced to be rigid; node indices from ``first``.

    ``shared`` maps a local bottom corner (0..3) to an existing global node index.
    """
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    xyz = np.array([[x, y, z0 + k] for k in range(bays + 1) for x, y in corners])
    ids = np.arange(len(xyz)).reshape(bays + 1, 4)
    shared = shared or {}
    glob = -np.ones(ids.size, dtype=np.int64)
    nxt = first
    new = []
    for i in range(ids.size):
        if i < 4 and i in shared:
            glob[i] = shared[i]
        else:
            glob[i] = nxt
            nxt += 1
            new.append(i)
    bars = []
    for k in range(bays + 1):
        L = ids[k]
        bars += [(L[i], L[(i + 1) % 4]) for i in range(4)] + [(L[0], L[2])]
        if k < bays:
            U = ids[k + 1]
            bars += [(L[i], U[i]) for i in range(4)] + [(L[i], U[(i + 1) % 4]) for i in range(4)]
    return xyz[new], glob[np.array(bars)]


def truss_component(parts):
    nodes = np.vstack([p[0] for p in parts])
    bars = np.vstack([p[1] for p in parts])
    b = fe.ComponentBuilder("truss", nodes)
    Ke, Me = truss_matrices(nodes, bars)
    b.add_elements(element_dofs(bars, range(3)), Ke, Me)
    return b.build()


def free_tower(bays=6):
    return truss_component([tower_nodes_bars(bays)])


def hinged_towers(bays=4):
    """Tower A below, tower B above, sharing only A's top corners 0 and 1: a hinge along x."""
    a = tower_nodes_bars(bays)
    top = 4 * bays
    b = tower_nodes_bars(bays, z0=float(bays), first=len(a[0]), shared={0: top, 1: top + 1})
    return truss_component([a, b])


def null_basis(K):
    w, V = np.linalg.eigh(K.toarray())
    return V[:, w < 1e-9 * w.max()]


def all_modes(comp):
    w, V = sla.eigh(comp.K.toarray(), comp.M.toarray())
    nr = int(np.sum(w < 1e-8 * w.max()))
    return w, V, nr


def dense_elastic_flexibility(comp):
    w, V, nr = all_modes(comp)
    return V[:, nr:] @ np.diag(1 / w[nr:]) @ V[:, nr:].T


# -- support sets ------------------------------------------------------------------------------
def test_free_tower_has_six_rigid_modes_and_determinate_support_makes_K_ww_definite():
    comp = free_tower()
    Phi_r = comp.rigid_body_vectors()
    assert null_basis(comp.K).shape[1] == 6
    np.testing.assert_allclose(comp.K @ Phi_r, 0.0, atol=1e-6)
    c = statics.determinate_support(Phi_r)
    assert len(c) == 6
    w = np.setdiff1d(np.arange(comp.n), c)
    ev = np.linalg.eigvalsh(comp.K[w][:, w].toarray())
    assert ev.min() > 1e-6 * ev.max()


def test_support_for_hinge_mechanism_restrains_the_mechanism_mode():
    comp = hinged_towers()
    Phi_r = null_basis(comp.K)
    assert Phi_r.shape[1] == 7  # six rigid-body modes + the hinge rotation
    c = statics.determinate_support(Phi_r)
    assert len(c) == 7
    w = np.setdiff1d(np.arange(comp.n), c)
    ev = np.linalg.eigvalsh(comp.K[w][:, w].toarray())
    assert ev.min() > 1e-6 * ev.max()
    # the DOFs of tower B that are not on the hinge: at least one of c must be there
    zb = comp.nodes[:, 2] > 4.0 + 0.5
    b_dofs = comp.dofs[zb].ravel()
    assert np.isin(c, b_dofs).any()


def test_check_support_names_dofs_of_a_support_that_lets_the_hinge_turn():
    comp = hinged_towers()
    Phi_r = null_basis(comp.K)
    # 3-2-1 on tower A's base plus one more DOF of tower A: a rigid body's support, not a mechanism's
    d = comp.dofs
    bad = [d[0, 0], d[0, 1], d[0, 2], d[1, 1], d[1, 2], d[3, 2], d[2, 0]]
    with pytest.raises(statics.SupportError, match=r"not statically determinate") as err:
        statics.check_support(Phi_r, bad)
    assert str(d[0, 0]) in str(err.value)
    with pytest.raises(statics.SupportError, match=r"6 DOFs, but the model has 7 rigid-body"):
        statics.check_support(Phi_r, bad[:6])


def test_determinate_support_avoids_excluded_dofs():
    comp = free_tower()
    Phi_r = comp.rigid_body_vectors()
    c0 = statics.determinate_support(Phi_r)
    c1 = statics.determinate_support(Phi_r, exclude=c0)
    assert not np.isin(c1, c0).any()


# -- elastic flexibility -----------------------------------------------------------------------
def test_elastic_flexibility_support_and_shifted_equal_dense_modal_sum_for_a_mechanism():
    comp = hinged_towers()
    K, M = comp.K, comp.M
    Phi_r = null_basis(K)
    F = np.random.default_rng(1).standard_normal((comp.n, 3))
    exact = dense_elastic_flexibility(comp) @ F
    X_sup = statics.elastic_flexibility_apply(K, M, Phi_r, F)
    sigma = -0.1 * all_modes(comp)[0][7]
    shifted = factorize((K - sigma * M).tocsr(), spd=True)
    X_shift = statics.elastic_flexibility_apply(K, M, Phi_r, F, factor=shifted, method="shifted",
                                                sigma=sigma)
    scale = np.abs(exact).max()
    assert np.abs(X_sup - exact).max() < 1e-10 * scale
    assert np.abs(X_shift - exact).max() < 1e-10 * scale
    assert np.abs(X_sup - X_shift).max() < 1e-10 * scale


def test_elastic_flexibility_does_not_depend_on_the_support_set():
    comp = free_tower()
    Phi_r = comp.rigid_body_vectors()
    F = np.random.default_rng(2).standard_normal(comp.n)
    c0 = statics.determinate_support(Phi_r)
    c1 = statics.determinate_support(Phi_r, exclude=c0)
    x0 = statics.elastic_flexibility_apply(comp.K, comp.M, Phi_r, F, support=c0)
    x1 = statics.elastic_flexibility_apply(comp.K, comp.M, Phi_r, F, support=c1)
    assert np.abs(x0 - x1).max() < 1e-10 * np.abs(x0).max()
    # inertia relief: no rigid-body part, and K x is the self-equilibrated load
    relief = statics.InertiaRelief.of(comp.M, Phi_r)
    assert np.abs(relief.Phi_r.T @ (comp.M @ x0)).max() < 1e-10 * np.abs(x0).max()
    np.testing.assert_allclose(comp.K @ x0, relief.loads(F), atol=1e-9 * np.abs(F).max())



def test_dense_K_takes_a_dense_cholesky_with_the_sparse_factorisations_answer():
    # a reduced model's K is dense: LAPACK's Cholesky of K_ww, not a sparse solver's setup
    comp = hinged_towers()
    K, M = comp.K, comp.M
    Phi_r = null_basis(K)
    F = np.random.default_rng(4).standard_normal((comp.n, 2))
    c = statics.determinate_support(Phi_r)
    dense = statics.pseudo_flexibility(K.toarray(), c)
    assert isinstance(dense.factor, statics.DenseCholesky)
    exact = dense_elastic_flexibility(comp) @ F
    X = statics.elastic_flexibility_apply(K.toarray(), M.toarray(), Phi_r, F, factor=dense)
    X_sparse = statics.elastic_flexibility_apply(K, M, Phi_r, F)
    scale = np.abs(exact).max()
    assert np.abs(X - exact).max() < 1e-10 * scale
    assert np.abs(X - X_sparse).max() < 1e-10 * scale
    with pytest.raises(FactorizationError, match="not positive definite"):
        statics.pseudo_flexibility(-K.toarray(), c)  # negative definite K_ww

# -- gains -------------------------------------------------------------------------------------
def test_pseudo_static_gain_by_one_solve_equals_flexible_modal_sum():
    comp = hinged_towers()
    Phi_r = null_basis(comp.K)
    n = comp.n
    G = statics.unit_loads(n, [comp.dof(3, "ux"), comp.dof(20, "uy")])
    H = statics.unit_loads(n, [comp.dof(5, "uz"), comp.dof(30, "ux"), comp.dof(31, "uy")]).T
    E = statics.pseudo_static_gain(comp.K, comp.M, G, H, Phi_r)
    w, V, nr = all_modes(comp)
    E_modal = statics.modal_gain(w, V, G, H, nr)
    assert E.shape == (3, 2)
    assert np.abs(E - E_modal).max() < 1e-8 * np.abs(E_modal).max()


def test_gain_without_rigid_modes_is_H_K_inverse_G():
    comp = free_tower()
    K = comp.K + sp.diags(np.full(comp.n, 1e3))  # grounded by springs: no rigid-body modes
    G = statics.unit_loads(comp.n, [0, 7])
    H = statics.unit_loads(comp.n, [3, 11, 40]).T
    E = statics.pseudo_static_gain(K, comp.M, G, H, np.zeros((comp.n, 0)))
    np.testing.assert_allclose(E, H @ np.linalg.solve(K.toarray(), G.toarray()), rtol=1e-10)


def test_truncation_residual_is_the_static_part_of_the_truncated_modes():
    comp = hinged_towers()
    Phi_r = null_basis(comp.K)
    G = statics.unit_loads(comp.n, [comp.dof(10, "ux"), comp.dof(25, "uz")])
    w, V, nr = all_modes(comp)
    kf = 8
    FeG = statics.elastic_flexibility_apply(comp.K, comp.M, Phi_r, G)
    res = statics.truncation_residual(FeG, V[:, nr:nr + kf], w[nr:nr + kf], G)
    Vt, wt = V[:, nr + kf:], w[nr + kf:]
    expected = Vt @ ((Vt.T @ G.toarray()) / wt[:, None])
    assert np.abs(res - expected).max() < 1e-10 * np.abs(FeG).max()


# -- residual attachment modes -----------------------------------------------------------------
def test_residual_attachment_modes_with_exact_modes_are_mass_and_stiffness_orthogonal():
    comp = free_tower()
    K, M = comp.K.toarray(), comp.M.toarray()
    w, V, nr = all_modes(comp)
    Tr, Tf, wf = V[:, :nr], V[:, nr:nr + 10], w[nr:nr + 10]
    a = [comp.dof(20, "ux"), comp.dof(21, "uy"), comp.dof(22, "uz")]
    Psi = statics.residual_attachment_modes(comp.K, comp.M, Tr, Tf, wf, a)
    scale = np.abs(Psi).max()
    assert np.abs(Tr.T @ M @ Psi).max() < 1e-10 * scale
    assert np.abs(Tf.T @ M @ Psi).max() < 1e-10 * scale
    assert np.abs(Tf.T @ K @ Psi).max() < 1e-10 * scale * w.max()
    # statics: K Psi = (I - M Tr Tr^T - M Tf Tf^T) F_a, the loads left to the truncated modes
    Fa = statics.unit_loads(comp.n, a).toarray()
    loads = Fa - M @ Tr @ (Tr.T @ Fa) - M @ Tf @ (Tf.T @ Fa)
    np.testing.assert_allclose(K @ Psi, loads, atol=1e-9)
    # with every flexible mode kept nothing is left
    Psi_all = statics.residual_attachment_modes(comp.K, comp.M, Tr, V[:, nr:], w[nr:], a)
    assert np.abs(Psi_all).max() < 1e-10 * scale


def test_residual_attachment_modes_of_ritz_vectors_are_stiffness_orthogonal():
    comp = hinged_towers()
    K, M = comp.K.toarray(), comp.M.toarray()
    Phi_r = null_basis(comp.K)
    # a projected component: its rigid modes plus a random subspace, solved as in METHOD.md 7
    V = np.hstack([Phi_r, np.random.default_rng(3).standard_normal((comp.n, 12))])
    V, _ = np.linalg.qr(V)
    lam, T = sla.eigh(V.T @ K @ V, V.T @ M @ V)
    Theta = V @ T
    nr = Phi_r.shape[1]
    Tr, Tf, wf = Theta[:, :nr], Theta[:, nr:], lam[nr:]
    assert lam[:nr].max() < 1e-8 * lam.max()
    a = [comp.dof(12, "ux"), comp.dof(30, "uz")]
    Psi = statics.residual_attachment_modes(comp.K, comp.M, Tr, Tf, wf, a)
    scale = np.abs(Psi).max()
    assert np.abs(Tr.T @ M @ Psi).max() < 1e-10 * scale
    assert np.abs(Tf.T @ K @ Psi).max() < 1e-10 * scale * np.abs(K).max()
    # Ritz vectors are not eigenvectors: mass orthogonality to Theta_f does not hold
    assert np.abs(Tf.T @ M @ Psi).max() > 1e-3 * scale
    Fa = statics.unit_loads(comp.n, a).toarray()
    Pf = Fa - M @ Tr @ (Tr.T @ Fa)
    np.testing.assert_allclose(K @ Psi, Pf - K @ Tf @ ((Tf.T @ Fa) / wf[:, None]), atol=1e-9)


def test_refinement_recovers_the_digits_the_rigid_part_cancels_on_the_galileo_model():
    # bearing torque to scan-platform gyro through a chain of bodies and released joints: the
    # supported solution S P G carries a large rigid-body part that P^T cancels
    from examples.galileo import galileo_system
    from reduction.eigen import modes
    from reduction.system import assemble

    A = assemble(galileo_system("paper"), {"clock": 120})
    md = modes(A.K, A.M, 12, expected_rigid=A.expected_rigid)
    Phi_r = md.Phi[:, :md.n_rigid]
    E_cg = statics.pseudo_static_gain(A.K, A.M, A.G, A.H, Phi_r, method="shifted",
                                      sigma=-md.omega2[md.n_rigid])
    E_0 = statics.pseudo_static_gain(A.K, A.M, A.G, A.H, Phi_r, refine=0)
    E_1 = statics.pseudo_static_gain(A.K, A.M, A.G, A.H, Phi_r)
    scale = np.abs(E_cg).max()
    err_0, err_1 = np.abs(E_0 - E_cg).max(), np.abs(E_1 - E_cg).max()
    assert err_1 < 1e-10 * scale
    # how many digits the cancellation costs depends on the BLAS kernels' rounding (an AMD EPYC
    # here loses none: 1e-11 without refinement): either the refinement recovers them, or
    # there were none to recover
    assert err_0 > 100 * err_1 or err_0 < 1e-10 * scale
