"""Articulated assembly (METHOD.md sections 2 and 5) against independent dense constructions.

The reference for every check is built here without ``reduction.system``'s elimination: the
stacked joint constraints ``C`` from the joint definitions (``a``'s connection DOFs equal ``R``
times ``b``'s in every locked direction, ``R`` from ``scipy.spatial.transform``), a dense null
space ``N = null(C)`` and the dense pencil ``(N^T K N, N^T M N)``.
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from models import RZ, SECTION, UZ, beam_component, random_system, rigid_body, spacecraft
from scipy.spatial.transform import Rotation

import fe
from reduction import eigen, statics
from reduction.eigen import RigidBodyCountError
from reduction.system import (
    Joint,
    Signal,
    System,
    Term,
    _FullRows,
    assemble,
    constraint_matrix,
    joint_slaves,
    rigid_modes,
    supported_rigid_motions,
)


# -- independent references --------------------------------------------------------------------
def locked_rows(axis, release) -> np.ndarray:
    """Rows spanning the locked directions of a joint, (l, 6), frame-free.

    Released ``uz`` / ``rz`` (slots 2 / 5 of the joint frame) free the translation / rotation
    along the axis: the locked rows of that block span the plane normal to the axis.
    """
    e = np.asarray(axis, float) / np.linalg.norm(axis)
    normal = sla.null_space(e[None]).T  # (2, 3)
    blocks = []
    for free, off in ((UZ in release, 0), (RZ in release, 3)):
        rows = normal if free else np.eye(3)
        b = np.zeros((len(rows), 6))
        b[:, off:off + 3] = rows
        blocks.append(b)
    assert set(release) <= {UZ, RZ}, "the reference handles axial releases only"
    return np.vstack(blocks)


def dense_constraints(system, config) -> np.ndarray:
    """``C`` (l x p) of ``u_a - R6(alpha) u_b = 0`` in the locked directions, stacked DOFs."""
    names = list(system.components)
    off = np.cumsum([0] + [system.components[n].n for n in names])
    rows = []
    for j in system.joints:
        angle = (config.get(j.articulation, 0.0) if j.articulation else 0.0) + j.angle0
        e = np.asarray(j.axis, float) / np.linalg.norm(j.axis)
        R = Rotation.from_rotvec(np.deg2rad(angle) * e).as_matrix()
        R6 = np.kron(np.eye(2), R)
        S = locked_rows(j.axis, j.release)
        C = np.zeros((len(S), off[-1]))
        for (comp, conn), W in ((j.a, S), (j.b, -S @ R6)):
            c = system.components[comp]
            i = names.index(comp)
            C[:, off[i]:off[i + 1]] += W @ c.dof_rows(c.connection(conn).node).toarray()
        rows.append(C)
    return np.vstack(rows)


def stacked(system):
    Kb = sp.block_diag([c.K for c in system.components.values()]).toarray()
    Mb = sp.block_diag([c.M for c in system.components.values()]).toarray()
    return Kb, Mb


def dense_system_modes(system, config):
    """All modes of the constrained pencil on a dense null space, as stacked-DOF shapes."""
    N = sla.null_space(dense_constraints(system, config))
    Kb, Mb = stacked(system)
    w, Y = sla.eigh(N.T @ Kb @ N, N.T @ Mb @ N)
    return w, N @ Y, Mb


def rigid_count(w) -> int:
    return int(np.sum(np.abs(w) < 1e-9 * np.abs(w).max()))


def mac(x, y, Mb) -> float:
    return float((x @ Mb @ y) ** 2 / ((x @ Mb @ x) * (y @ Mb @ y)))


def distinct(f, i, gap=1e-4) -> bool:
    """Mode ``i`` is separated from its neighbours (MAC is meaningless inside a cluster)."""
    others = np.delete(f, i)
    return bool(np.min(np.abs(others - f[i])) > gap * f[i])


MODELS = {
    "spacecraft": lambda: (spacecraft(4), {"clock": 37.0}),
    "random_chain": lambda: (random_system(11, nel=2), None),
    "random_slide": lambda: (random_system(5, nel=2, slide=True), None),
}


def model(name):
    system, config = MODELS[name]()
    return system, config or system.design_configurations()[0]


# -- assembly and modes --------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(MODELS))
def test_sparse_assembly_modes_match_dense_null_space_eigh(name):
    system, config = model(name)
    asm = assemble(system, config)
    count = 24
    md = eigen.modes(asm.K, asm.M, count, expected_rigid=system.expected_rigid(),
                     method="lanczos")
    w, X, Mb = dense_system_modes(system, config)
    nr = rigid_count(w)
    assert md.n_rigid == nr == system.expected_rigid()
    f_ref = np.sqrt(w[nr:count]) / (2 * np.pi)
    f = md.frequencies_hz[nr:]
    np.testing.assert_allclose(f, f_ref, rtol=1e-8)
    shapes = np.asarray(asm.P @ md.Phi)
    for i in range(nr, count):
        if distinct(f_ref, i - nr):
            assert mac(shapes[:, i], X[:, i], Mb) > 0.9999
    # rigid-body and mechanism modes: the same subspace
    angles = sla.subspace_angles(shapes[:, :nr], X[:, :nr])
    assert np.max(angles) < 1e-6


@pytest.mark.parametrize("releases, expected", [
    (((), ()), 6),
    (((RZ,), ()), 7),
    (((RZ,), (RZ,)), 8),
    (((UZ, RZ), (RZ,)), 9),
])
def test_rigid_body_count_is_six_plus_released_dofs(releases, expected):
    system = spacecraft(3, releases=releases)
    assert system.expected_rigid() == expected
    config = {"clock": 75.0}
    asm = assemble(system, config)
    md = eigen.modes(asm.K, asm.M, expected + 6, expected_rigid=expected, method="lanczos")
    assert md.n_rigid == expected
    w, _, _ = dense_system_modes(system, config)
    assert rigid_count(w) == expected


def two_body_component(bodies):
    """Two unconnected beams in one component: a component with 12 rigid-body modes."""
    return beam_component("pair", [([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
                                   ([3.0, 0.0, 0.0], [4.0, 0.5, 0.0])], 4,
                          masses=[([1.0, 0.0, 0.0], 5.0, [1.0, 1.0, 1.0, 0, 0, 0], [0, 0, 0])],
                          connections={"left": [0.0, 0.0, 0.0], "right": [4.0, 0.5, 0.0]},
                          bodies=bodies)


def pair_system(bodies):
    """Rotor -- pair.left; pair.right -- platform: the platform and the second beam float."""
    hub = beam_component("hub", [([-1.0, 0.0, 0.0], [0.0, 0.0, 0.0])], 4,
                         connections={"end": [0.0, 0.0, 0.0]})
    plat = rigid_body("platform", 10.0, [1.0, 2.0, 3.0, 0, 0, 0], [4.2, 0.5, 0.0],
                      {"mount": [4.0, 0.5, 0.0]})
    comps = {"hub": hub, "pair": two_body_component(bodies), "platform": plat}
    joints = [Joint("j1", ("hub", "end"), ("pair", "left"), np.array([0.0, 0.0, 1.0])),
              Joint("j2", ("pair", "right"), ("platform", "mount"), np.array([1.0, 0.0, 0.0]))]
    return System("pair", comps, joints, [], [])


def test_component_with_two_bodies_adds_its_own_rigid_modes():
    system = pair_system(bodies=2)
    assert system.expected_rigid() == 6 * 4 - 12
    asm = assemble(system)
    # a block as large as the 12-fold zero eigenvalue (block 8 left flexible residuals ~1e-5)
    md = eigen.modes(asm.K, asm.M, 18, expected_rigid=12, method="lanczos", block=12)
    assert md.n_rigid == 12
    w, _, _ = dense_system_modes(system, {})
    assert rigid_count(w) == 12


def test_unexpected_rigid_body_count_raises_with_both_counts():
    system = pair_system(bodies=1)  # declared one body: 6 rigid-body modes expected
    asm = assemble(system)
    with pytest.raises(RigidBodyCountError, match=r"found 12 rigid-body modes, expected 6"):
        eigen.modes(asm.K, asm.M, 18, expected_rigid=system.expected_rigid(), method="lanczos",
                    block=12)


def test_frequencies_invariant_under_a_rotation_of_the_whole_system():
    R = Rotation.random(random_state=np.random.default_rng(3)).as_matrix()
    config = {"clock": 140.0}
    f = []
    for rot in (None, R):
        system = spacecraft(4, R=rot)
        asm = assemble(system, config)
        md = eigen.modes(asm.K, asm.M, 30, expected_rigid=8, method="lanczos")
        f.append(md.frequencies_hz)
    np.testing.assert_allclose(f[1][8:], f[0][8:], rtol=1e-8)


def test_pseudo_static_gain_sparse_solve_matches_modal_sum_over_all_modes():
    system = spacecraft(4)
    asm = assemble(system, {"clock": 210.0})
    rng = np.random.default_rng(0)
    # the system's torque/gyro pair plus arbitrary (not self-equilibrated) loads and sensors
    G = np.hstack([asm.G.toarray(), rng.standard_normal((asm.n, 2))])
    H = np.vstack([asm.H.toarray(), rng.standard_normal((2, asm.n))])
    md = eigen.modes(asm.K, asm.M, 12, expected_rigid=8, method="lanczos")
    E = statics.pseudo_static_gain(asm.K, asm.M, G, H, md.Phi[:, :md.n_rigid])
    w, Phi = sla.eigh(asm.K.toarray(), asm.M.toarray())
    nr = rigid_count(w)
    assert nr == 8
    E_ref = H @ Phi[:, nr:] @ np.diag(1 / w[nr:]) @ Phi[:, nr:].T @ G
    assert abs(E[0, 0] - E_ref[0, 0]) < 1e-8 * abs(E_ref[0, 0])
    np.testing.assert_allclose(E, E_ref, rtol=1e-8, atol=1e-8 * np.abs(E_ref).max())


# -- the sparse P(alpha) -------------------------------------------------------------------------
def test_P_is_sparse_satisfies_the_constraints_and_keeps_its_slaves_at_every_angle():
    system = spacecraft(6)
    asm0 = assemble(system, {"clock": 0.0})
    slaves = joint_slaves(system)
    for angle in (0.0, 95.0, 250.0):
        asm = assemble(system, {"clock": angle})
        assert np.array_equal(np.sort(np.setdiff1d(np.arange(system.p), asm.masters)),
                              np.sort(np.concatenate(slaves)))
        P = asm.P
        assert sp.issparse(P)
        p, n = P.shape
        l = len(np.concatenate(slaves))
        assert n == p - l
        # identity on the masters, at most a joint's worth of entries in each slave row
        is_slave = np.zeros(p, bool)
        is_slave[np.concatenate(slaves)] = True
        masters = P[~is_slave].toarray()
        np.testing.assert_array_equal(masters, np.eye(n))
        per_row = np.diff(P[is_slave].tocsr().indptr)
        assert per_row.max() <= 12
        assert P.nnz <= n + 12 * l
        # C P = 0, for the code's C and for the independent one
        scale = abs(asm.C).max() * abs(P).max()
        assert abs(asm.C @ P).max() < 1e-12 * scale
        Cd = dense_constraints(system, {"clock": angle})
        assert np.abs(Cd @ P.toarray()).max() < 1e-12 * np.abs(Cd).max() * abs(P).max()
        # the dense stacking (reduced components' rows) is the same C
        Cdense, _, _ = constraint_matrix(system, {"clock": angle}, _FullRows(system), dense=True)
        np.testing.assert_allclose(Cdense, asm.C.toarray(), rtol=0, atol=1e-15)
        # the minimal coordinates span the whole null space of C
        assert n == Cd.shape[1] - np.linalg.matrix_rank(Cd)
    assert asm0.n == asm.n


# -- rigid motions a support allows ---------------------------------------------------------------
def _beam(held=()):
    """A bent beam (two segments of 6 elements) with ``held`` slots of its end at the origin
    fixed."""
    return beam_component("beam", [([0.0, 0, 0], [2.0, 0, 0]), ([2.0, 0, 0], [2.0, 1.5, 0.5])],
                          6, fixed=[[0.0, 0, 0]] if held else (), held=held)


@pytest.mark.parametrize("held, count", [((), 6), (range(6), 0), (range(3), 3), ((0, 1), 4)])
def test_supported_rigid_motions_are_the_rigid_motions_that_load_no_support(held, count):
    """Free: all six; clamped: none; pinned (translations held): the three rotations about the
    pin; two translations held: the third translation and the rotations about the pin."""
    c = _beam(held)
    X = supported_rigid_motions(c)
    assert X.shape == (c.n, count)
    if not count:
        return
    assert np.linalg.matrix_rank(X) == count
    # no force anywhere: K X = 0 to round-off
    assert np.abs(c.K @ X).max() <= 1e-14 * abs(c.K).max() * np.abs(X).max()
    # rigid motions of the beam about the pin that leave the held slots still
    R = c.rigid_body_vectors((0.0, 0.0, 0.0))
    keep = [k for k in range(6) if k not in set(held)]
    np.testing.assert_allclose(R[:, keep] @ np.linalg.lstsq(R[:, keep], X, rcond=None)[0], X,
                               atol=1e-12 * np.abs(X).max())


def test_supported_rigid_motions_of_a_large_component_need_no_square_matrix():
    """60,000 DOFs pinned at one end: three rotations, from thin factors only (a square
    ``U`` of the SVD would be 29 GB)."""
    c = beam_component("long", [([0.0, 0, 0], [10.0, 0, 0])], 9_999, fixed=[[0.0, 0, 0]],
                       held=range(3))
    X = supported_rigid_motions(c)
    assert X.shape == (c.n, 3)
    assert np.abs(c.K @ X).max() <= 1e-14 * abs(c.K).max() * np.abs(X).max()


def test_rigid_modes_of_a_test_stand_are_its_joint_mechanisms():
    """The stator held: the rotor's spin and the platform's scan, nothing of the stator."""
    system = spacecraft(6, fixed_base=True)
    for angle in (0.0, 75.0):
        asm = assemble(system, {"clock": angle})
        X = rigid_modes(system, asm)
        assert X.shape == (asm.n, 2)
        np.testing.assert_allclose(X.T @ (asm.M @ X), np.eye(2), atol=1e-12)
        assert np.abs(asm.K @ X).max() <= 1e-14 * abs(asm.K).max() * np.abs(X).max()
        stator = (asm.P @ X)[asm.blocks["stator"]]
        assert np.abs(stator).max() <= 1e-14 * np.abs(X).max()
        # the dense pencil's two zero-frequency modes span them
        w, Phi, Mb = dense_system_modes(system, {"clock": angle})
        assert w[2] > 1e6 * np.abs(w[:2]).max()
        Y = (asm.P @ X)
        Z = Phi[:, :2]
        # (to the dense eigh's resolution of a zero cluster: eps max|w| / gap)
        tol = 100 * np.finfo(float).eps * np.abs(w).max() / w[2]
        np.testing.assert_allclose(Y @ (Y.T @ Mb @ Z), Z, atol=tol * np.abs(Z).max())


# -- bad input -----------------------------------------------------------------------------------
def joints_of(system, **changes):
    """The spacecraft's joints with fields of the bearing replaced."""
    j0, j1 = system.joints
    fields = {k: getattr(j0, k) for k in ("name", "a", "b", "axis", "articulation", "release")}
    fields.update(changes)
    return [Joint(**fields), j1]


def rebuild(system, joints=None, inputs=None, outputs=None, configurations=None):
    return System(system.name, system.components,
                  system.joints if joints is None else joints,
                  system.inputs if inputs is None else inputs,
                  system.outputs if outputs is None else outputs,
                  system.configurations if configurations is None else configurations)


@pytest.fixture(scope="module")
def small():
    return spacecraft(3)


def test_joined_points_that_do_not_coincide_are_an_error(small):
    with pytest.raises(fe.ModelError, match=r"joint 'bearing'.*do not coincide.*stator\.scan"):
        rebuild(small, joints_of(small, b=("stator", "scan")))


def test_joint_to_a_missing_connection_is_an_error(small):
    with pytest.raises(fe.ModelError, match=r"joint 'bearing'.*no connection 'hub'.*has: sba"):
        rebuild(small, joints_of(small, a=("rotor", "hub")))


def test_joint_axis_of_zero_length_is_an_error(small):
    with pytest.raises(fe.ModelError, match=r"joint 'bearing'.*axis.*nonzero length"):
        rebuild(small, joints_of(small, axis=np.zeros(3)))


@pytest.mark.parametrize("slot", [6, -1, "rw"])
def test_signal_on_a_dof_that_does_not_exist_is_an_error(small, slot):
    node = small.components["platform"].connection("mount").node
    bad = Signal("gyro", [Term("platform", node, slot, 1.0)])
    with pytest.raises(fe.ModelError, match=r"signal 'gyro'.*DOF"):
        rebuild(small, outputs=[bad])
    with pytest.raises(fe.ModelError, match=r"signal 'gyro'.*DOF"):
        rebuild(small, inputs=[bad])


def test_signal_on_a_node_that_does_not_exist_is_an_error(small):
    bad = Signal("gyro", [Term("platform", 99, 5, 1.0)])
    with pytest.raises(fe.ModelError, match=r"signal 'gyro'.*node 99 does not exist"):
        rebuild(small, outputs=[bad])


@pytest.mark.parametrize("values", [[0.0, "sixty"], [0.0, float("nan")], [True]])
def test_configuration_value_that_is_not_a_number_is_an_error(small, values):
    with pytest.raises(fe.ModelError, match=r"configurations: clock value .* is not a number"):
        rebuild(small, configurations={"clock": values})
    with pytest.raises(fe.ModelError, match=r"clock = .* is not a number"):
        small.angles({"clock": values[-1]})


def test_configuration_of_an_unknown_parameter_is_an_error(small):
    with pytest.raises(fe.ModelError, match=r"'cone' is not the articulation of any joint"):
        rebuild(small, configurations={"cone": [0.0]})


def test_system_that_falls_apart_is_an_error(small):
    with pytest.raises(fe.ModelError, match=r"falls apart into 2 unconnected parts.*platform"):
        rebuild(small, joints=small.joints[:1])


def test_dof_with_stiffness_but_no_mass_is_an_error(small):
    b = fe.ComponentBuilder("rotor", [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.5]])
    from fe.elements.frame import add_beams

    add_beams(b, np.array([[0, 1]]), **SECTION)
    fe.add_spring(b, 1, 2, [1e6] * 6)  # node 2: a spring and no mass
    b.add_connection("sba", [0.0, 0.0, 0.0])
    comps = dict(small.components, rotor=b.build())
    with pytest.raises(fe.ModelError, match=r"component 'rotor'.*no mass.*node 2 ux"):
        System("bad", comps, small.joints, [], [])


# -- the same through the system TOML ------------------------------------------------------------
BEAM_TOML = """
mesh = "{mesh}"
[materials.al]
E = 70e9
nu = 0.3
rho = 2700
[[beam]]
cells = "beam"
material = "al"
A = 1e-3
Iy = 2e-7
Iz = 3e-7
J = 4e-7
[[mass]]
point = {tip}
mass = 20.0
inertia = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]
{connections}
"""

SYSTEM_TOML = """
name = "toml_spinner"
components = {{ rotor = "rotor.toml", stator = "stator.toml", platform = "platform.toml" }}
[[joint]]
name = "bearing"
a = "{bearing_a}"
b = "stator.sba"
axis = {axis}
articulation = "clock"
release = ["rz"]
[[joint]]
name = "scan"
a = "stator.scan"
b = "platform.mount"
axis = [1, 0, 0]
release = ["rz"]
[[input]]
name = "torque"
loads = [{{ at = "rotor.sba", dof = "rz", value = 1.0 }},
         {{ at = "stator.sba", dof = "rz", value = -1.0 }}]
[[output]]
name = "gyro"
at = "platform.mount"
dof = "{dof}"
[configurations]
clock = {clock}
"""


def write_beam(path, name, points, tip, connections):
    import meshio

    pts = np.array(points, float)
    cells = np.c_[np.arange(len(pts) - 1), np.arange(1, len(pts))]
    meshio.Mesh(pts, [("line", cells)], cell_sets={"beam": [np.arange(len(cells))]}).write(
        path / f"{name}.inp")
    conns = "\n".join(f'[[connection]]\nname = "{k}"\npoint = {list(v)}'
                      for k, v in connections.items())
    (path / f"{name}.toml").write_text(BEAM_TOML.format(mesh=f"{name}.inp", tip=list(tip),
                                                        connections=conns))


@pytest.fixture
def toml_dir(tmp_path):
    pytest.importorskip("fe.io")
    z = np.linspace(0.0, 1.0, 6)
    write_beam(tmp_path, "rotor", np.c_[0 * z, 0 * z, z], [0.0, 0.0, 1.0],
               {"sba": [0.0, 0.0, 0.0]})
    x = np.linspace(0.0, 1.0, 6)
    write_beam(tmp_path, "stator", np.c_[x, 0 * x, -x], [0.6, 0.0, -0.6],
               {"sba": [0.0, 0.0, 0.0], "scan": [1.0, 0.0, -1.0]})
    (tmp_path / "platform.toml").write_text(
        '[rigid]\nmass = 10.0\ninertia = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0]\n'
        'center = [1.2, 0.0, -1.1]\n[[connection]]\nname = "mount"\npoint = [1.0, 0.0, -1.0]\n')
    return tmp_path


def write_system(d, **changes):
    spec = dict(bearing_a="rotor.sba", axis="[0, 0, 1]", dof="rz",
                clock="[0, 90]")
    spec.update(changes)
    path = d / "system.toml"
    path.write_text(SYSTEM_TOML.format(**spec))
    return path


def test_system_toml_builds_the_same_model_as_code(toml_dir):
    from reduction.io import read_system

    system = read_system(write_system(toml_dir))
    assert system.expected_rigid() == 8
    assert system.design_configurations() == [{"clock": 0.0}, {"clock": 90.0}]
    config = {"clock": 90.0}
    asm = assemble(system, config)
    md = eigen.modes(asm.K, asm.M, 14, expected_rigid=8, method="lanczos")
    w, _, _ = dense_system_modes(system, config)
    np.testing.assert_allclose(md.omega2[8:], w[8:14], rtol=1e-8)


@pytest.mark.parametrize("changes, message", [
    ({"bearing_a": "rotor.hub"}, r"system\.toml.*\[\[joint\]\] 'bearing'.*no connection 'hub'"),
    ({"bearing_a": "rotor"}, r"system\.toml.*\[\[joint\]\] 'bearing'.*component\.connection"),
    ({"axis": "[0, 0, 0]"}, r"system\.toml.*\[\[joint\]\] 'bearing'.*axis.*nonzero length"),
    ({"dof": "rw"}, r"system\.toml.*\[\[output\]\] 'gyro'.*unknown DOF 'rw'"),
    ({"clock": '[0, "ninety"]'}, r"system\.toml.*configurations\] clock.*'ninety' is not a "
                                 r"number"),
])
def test_bad_system_toml_is_reported_with_file_and_item(toml_dir, changes, message):
    from reduction.io import read_system

    with pytest.raises(fe.ModelError, match=message):
        read_system(write_system(toml_dir, **changes))


def test_system_toml_joining_points_that_do_not_coincide_is_reported(toml_dir):
    from reduction.io import read_system

    text = write_system(toml_dir).read_text().replace('b = "stator.sba"', 'b = "stator.scan"')
    (toml_dir / "system.toml").write_text(text)
    with pytest.raises(fe.ModelError, match=r"system\.toml.*joint 'bearing'.*do not coincide"):
        read_system(toml_dir / "system.toml")


def test_system_toml_that_falls_apart_is_reported(toml_dir):
    from reduction.io import read_system

    text = write_system(toml_dir).read_text()
    start = text.index('[[joint]]\nname = "scan"')
    end = text.index("[[input]]")
    (toml_dir / "system.toml").write_text(text[:start] + text[end:])
    with pytest.raises(fe.ModelError, match=r"system\.toml.*falls apart.*platform"):
        read_system(toml_dir / "system.toml")


def test_a_grid_of_too_many_configurations_is_an_error_before_it_is_built():
    """A grid of 3000 x 3000 angles ran for minutes before anything was said."""
    from reduction.system import MAX_CONFIGURATIONS, configurations

    assert len(configurations({"a": [0.0, 1.0], "b": [0.0, 1.0, 2.0]}, grid=True)) == 6
    with pytest.raises(fe.ModelError, match=r"9000000 configurations \(the grid of 3000 x 3000\)"):
        configurations({"a": list(range(3000)), "b": list(range(3000))}, grid=True, src="s.toml")
    assert MAX_CONFIGURATIONS >= 10_000  # a design study on Dask reaches thousands


def test_a_grid_flag_that_is_not_a_boolean_is_an_error(tmp_path):
    """System(grid="no") (any truthy value) gave the cross product of the lists."""
    import dataclasses

    from arm import write_arm

    from reduction import read_system

    system = read_system(write_arm(tmp_path / "m", nel=3))
    with pytest.raises(fe.ModelError, match=r"\[configurations\]: grid must be true or false, "
                                            r"got 'no'"):
        dataclasses.replace(system, grid="no")


def test_a_rigid_payload_on_the_hinge_of_a_clamped_mast_is_one_mechanism_mode(tmp_path,
                                                                             capsys):
    """A [rigid] body hinged to a clamped beam: its swing is the one mechanism mode, the
    flexible modes and the pseudo-static gain those of the assembled pencil (dense, by hand).
    Its energy ratio was 0/0 (no DOF of it has stiffness), the round-off elsewhere made it a
    "flexible" 0 Hz mode, and both `epa modes` and `epa reduce` then factorised the singular
    K (exit 2, misleading errors; fuzz round 9)."""
    import json

    import meshio

    from reduction.cli import main
    from reduction.io import read_system
    from reduction.system import assemble

    x = np.linspace(0.0, 1.0, 9)
    meshio.write(tmp_path / "base.inp", meshio.Mesh(
        np.c_[x, 0 * x, 0 * x], [("line", np.c_[np.arange(8), np.arange(1, 9)])],
        cell_sets={"b": [np.arange(8)]}, point_sets={"root": np.array([0])}))
    (tmp_path / "base.toml").write_text(
        'name = "base"\nmesh = "base.inp"\n[materials.st]\nE = 2.1e11\nnu = 0.3\nrho = 7850\n'
        '[[beam]]\ncells = "b"\nmaterial = "st"\nA = 1e-4\nIy = 8e-10\nIz = 3e-9\nJ = 2e-9\n'
        '[[support]]\nnodes = "root"\n[[connection]]\nname = "tip"\npoint = [1, 0, 0]\n')
    (tmp_path / "arm.toml").write_text(
        'name = "arm"\n[rigid]\nmass = 0.5\ninertia = [0.01, 0.02, 0.03, 0.0, 0.0, 0.0]\n'
        'center = [1.0, 1.0, 0.0]\n[[connection]]\nname = "root"\npoint = [1.0, 0.0, 0.0]\n'
        '[[connection]]\nname = "tip"\npoint = [1.0, 1.0, 0.0]\n')
    system = tmp_path / "system.toml"
    system.write_text(
        'name = "stand"\ncomponents = { base = "base.toml", arm = "arm.toml" }\n[[joint]]\n'
        'name = "hinge"\na = "base.tip"\nb = "arm.root"\naxis = [0, 0, 1]\narticulation = "q"\n'
        'release = ["rz"]\n[[input]]\nname = "f"\nloads = [{ at = "arm.tip", dof = "uz", '
        'value = 1.0 }]\n[[output]]\nname = "z"\nat = "arm.tip"\ndof = "uz"\n'
        '[configurations]\nq = [0, 60]\n[response]\nband_hz = [0.0, 20.0]\n'
        '[reduction]\ncount = 3\n')
    code = main(["modes", str(system), "--at", "q=30", "--count", "8", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    got = json.loads(out)
    assert got["rigid_body_modes"] == 1
    s = read_system(system)
    asm = assemble(s[0] if isinstance(s, tuple) else s, {"q": 30.0})
    K, M = asm.K.toarray(), asm.M.toarray()
    w2 = sla.eigh(K, M, eigvals_only=True)
    np.testing.assert_allclose(got["frequencies_hz"][1:], np.sqrt(w2[1:8]) / (2 * np.pi),
                               rtol=1e-8)
    # the static response off the mechanism (M-orthogonal to it): K^+ on its complement
    w, V = sla.eigh(K, M)
    flex = V[:, 1:]
    u = flex @ ((flex.T @ asm.G.toarray()[:, 0]) / w[1:])
    np.testing.assert_allclose(got["pseudo_static_gain"]["z"]["f"],
                               (asm.H.toarray() @ u)[0], rtol=1e-8)
    assert main(["reduce", str(system), "--out", str(tmp_path / "o"), "--no-plots"]) == 0
