"""Rounded exports of components whose nodes have fewer than six DOFs (a solid's grids, a
beam on a solid, a node of two DOFs): the rigid-body null space the rounding broke is
restored exactly, within the node pairs K couples, by a change at the rounding's level."""

import json

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

import fe
from fe import rounding
from fe.elements.frame import add_beams
from fe.elements.solid import add_solids
from fe.matrices import component_labels, read_matrices, write_matrices
from reduction.cli import main
from reduction.eigen import modes

STEEL = dict(E=210e9, nu=0.3, rho=7850.0)
BEAM = dict(E=70e9, nu=0.3, rho=2700.0, A=1e-4, Iy=2e-9, Iz=3e-9, J=4e-9)


def _box(n=(4, 2, 2), size=(0.4, 0.1, 0.1), seed=0):
    """A brick of hexahedra, its inner nodes moved at random (no symmetry helps the rounding)."""
    axes = [np.linspace(0.0, s, k + 1) for s, k in zip(size, n, strict=True)]
    P = np.column_stack([a.ravel(order="F") for a in np.meshgrid(*axes, indexing="ij")])
    nx, ny, nz = n

    def at(i, j, k):
        return i + (nx + 1) * (j + (ny + 1) * k)

    I, J, K = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz),
                                              indexing="ij"))
    H = np.column_stack([at(I, J, K), at(I + 1, J, K), at(I + 1, J + 1, K), at(I, J + 1, K),
                         at(I, J, K + 1), at(I + 1, J, K + 1), at(I + 1, J + 1, K + 1),
                         at(I, J + 1, K + 1)])
    h = np.array(size) / np.array(n)
    inner = np.all((P > 1e-12) & (P < np.array(size) - 1e-12), axis=1)
    P[inner] += 0.2 * h * np.random.default_rng(seed).uniform(-1, 1, (int(inner.sum()), 3))
    return P, H


def solid_bar():
    P, H = _box()
    b = fe.ComponentBuilder("bar", P)
    add_solids(b, None, H, "hexahedron", **STEEL)
    return b.build()


def beam_on_solid():
    """The bar with a mast of beams on a tripod of beams to three of its top grids: the
    beams' nodes (and those three grids) have six DOFs, the other grids three."""
    P, H = _box()
    feet = [int(np.argmin(np.linalg.norm(P - q, axis=1)))
            for q in ([0.1, 0.0, 0.1], [0.3, 0.0, 0.1], [0.2, 0.1, 0.1])]
    hub = P[feet].mean(axis=0) + [0.0, 0.0, 0.05]
    mast = hub + np.linspace(0.0, 0.3, 4)[:, None] * [0.3, 0.2, 1.0]
    b = fe.ComponentBuilder("tower", np.vstack([P, mast]))
    add_solids(b, None, H, "hexahedron", **STEEL)
    chain = len(P) + np.arange(4)
    conn = np.r_[np.column_stack([np.full(3, chain[0]), feet]),
                 np.column_stack([chain[:-1], chain[1:]])]
    add_beams(b, conn, orientation=[0.0, 1.0, 0.0], **BEAM)
    return b.build()


def _rounded(comp, tmp_path, digits, K=None):
    out = write_matrices(comp, tmp_path, "matrix-market", stem="c")
    scipy.io.mmwrite(str(out["stiffness"]), sp.csr_matrix(comp.K if K is None else K),
                     symmetry="symmetric", precision=digits)
    return out


def _modes_json(path, capsys, count=14):
    code = main(["modes", str(path), "--count", str(count), "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    return json.loads(cap.out), cap.err


def _read_back(tmp_path):
    table = {"stiffness": "c_K.mtx", "mass": "c_M.mtx", "nodes": "c_nodes.csv",
             "dofs": "c_dofs.csv"}
    return read_matrices(table, tmp_path)


def _null_to_round_off(K, labels, node_index, xyz):
    """``|K r| <= 1e-14 |K| |r|`` column by column, for the six rigid motions of each part."""
    R, _ = rounding.rigid_columns(labels, xyz, node_index, K)
    return (abs(K @ R).max(axis=0) <= 1e-14 * (abs(K) @ abs(R)).max(axis=0)).all()


@pytest.mark.parametrize("digits", [7, 10])
@pytest.mark.parametrize("build", [solid_bar, beam_on_solid], ids=["solid", "beam-on-solid"])
def test_a_rounded_solid_export_has_six_exact_rigid_modes_and_the_exact_flexible_ones(
        tmp_path, capsys, build, digits):
    """A DMIG or text export of a solid (every grid T1-T3) had been left with its rigid-body
    modes near 0 Hz ('a node with fewer than six DOFs'); now the null space is restored:
    six rigid-body modes, the flexible ones those of the exact matrices to 1e-6."""
    comp = build()
    out = _rounded(comp, tmp_path, digits)
    r, err = _modes_json(out["component"], capsys)
    assert r["rigid_body_modes"] == 6
    assert "restored by a change of K within each coupled node pair" in err
    exact = modes(comp.K, comp.M, 14)
    assert exact.n_rigid == 6
    np.testing.assert_allclose(r["frequencies_hz"][6:], exact.frequencies_hz[6:], rtol=1e-6)
    data = _read_back(tmp_path)
    assert _null_to_round_off(data.K, data.labels, data.node_index, data.xyz)


@pytest.mark.parametrize("build", [solid_bar, beam_on_solid], ids=["solid", "beam-on-solid"])
def test_the_change_is_symmetric_within_the_coupled_node_pairs_and_at_the_rounding(build):
    """``dK`` is symmetric, couples no nodes ``K`` does not, and is at most a small multiple
    of the rounding ``5e-D`` of ``sqrt(K_ii K_jj)`` (measured: 1.2-1.5 times it)."""
    comp = build()
    ids, labels = component_labels(comp)
    node_index = np.searchsorted(ids, labels[:, 0])
    for digits in (7, 10):
        K = _round(comp.K, digits)
        Knew, change = rounding.restore_null_space(K, labels, node_index, comp.nodes)
        assert Knew is not None, change
        dK = sp.csr_matrix(Knew - K)
        assert abs(dK - dK.T).max() <= 1e-15 * abs(K).max()
        A = sp.csr_matrix((np.ones(len(labels)), (np.arange(len(labels)), node_index)))
        pairs = (A.T @ abs(K) @ A) > 0
        moved = (A.T @ abs(dK) @ A) > 0
        assert (moved > pairs).nnz == 0  # no node pair K does not couple
        assert change <= 4 * 5 * 10.0 ** -digits
        d = np.sqrt(K.diagonal())
        assert np.max(abs(sp.diags(1 / d) @ dK @ sp.diags(1 / d))) == pytest.approx(change)
        assert _null_to_round_off(Knew, labels, node_index, comp.nodes)


def _round(K, digits):
    """``K`` to ``digits`` significant digits (as a text export writes it), symmetric."""
    K = sp.csr_matrix(K, copy=True)
    nz = K.data != 0
    q = 10.0 ** (np.floor(np.log10(np.abs(K.data[nz]))) - digits + 1)
    K.data[nz] = np.round(K.data[nz] / q) * q
    return sp.csr_matrix(0.5 * (K + K.T))


def test_a_node_of_two_dofs_on_a_solid_is_restored_too():
    """A grid with T1 and T2 alone (springs to a coincident solid grid, as CELAS2 pairs) and
    one with T3 alone: the general path (15 unknowns a node) restores the null space."""
    comp = solid_bar()
    ids, labels = component_labels(comp)
    node_index = np.searchsorted(ids, labels[:, 0])
    K = sp.lil_matrix((comp.n + 3,) * 2)
    K[:comp.n, :comp.n] = comp.K
    k = 1e-3 * comp.K.diagonal().max()
    host = [5, 17]  # solid grids the springs are on (node indices)
    extra = [(0, 0), (0, 1), (1, 2)]  # (which new node, its slot)
    for row, (which, slot) in enumerate(extra):
        i, j = comp.n + row, comp.dofs[host[which], slot]
        K[i, i] += k
        K[j, j] += k
        K[i, j] -= k
        K[j, i] -= k
    nodes = np.vstack([comp.nodes, comp.nodes[host]])
    labels = np.vstack([labels, [[len(ids) + 1 + w, s + 1] for w, s in extra]])
    node_index = np.r_[node_index, len(ids) + np.array([w for w, _ in extra])]
    K = _round(K.tocsr(), 8)
    assert not _null_to_round_off(K, labels, node_index, nodes)
    Knew, change = rounding.restore_null_space(K, labels, node_index, nodes)
    assert Knew is not None, change
    assert change <= 4 * 5e-8
    assert _null_to_round_off(Knew, labels, node_index, nodes)


def test_a_soft_spring_to_ground_on_a_rounded_solid_is_kept(tmp_path, capsys):
    """A spring to ground at 1e-5 of a grid's stiffness is a restraint beyond the rounding of
    10 digits: it is taken out (its node's block of the residual, :func:`fe.rounding.
    ground_springs`), the six motions restored on the rest and the spring put back as the file
    gives it (K had been left as given, its five free motions the rounding's, 0-0.17 Hz: only
    6-DOF nodes restored them, fuzz round 22). Five exact rigid-body modes, the spring's mode
    and the flexible ones to the rounding."""
    comp = solid_bar()
    K = comp.K.tolil()
    K[0, 0] += 1e-5 * K[0, 0]
    K = K.tocsr()
    out = _rounded(comp, tmp_path, 10, K=K)
    r, err = _modes_json(out["component"], capsys)
    assert "1 of the six restrained beyond it (a spring to ground, kept as it is)" in err
    assert "restored by a change of K" in err
    exact = modes(K, comp.M, 14, split_check=False)
    assert exact.n_rigid == 5 and r["rigid_body_modes"] == 5
    assert r["frequencies_hz"][5] == pytest.approx(exact.frequencies_hz[5], rel=1e-5)
    np.testing.assert_allclose(r["frequencies_hz"][6:], exact.frequencies_hz[6:14], rtol=1e-7)
