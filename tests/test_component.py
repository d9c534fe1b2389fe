"""The component builder: spiders, supports, rigid bodies and mass properties."""

import numpy as np

import fe


def test_rigid_component_mass_properties_and_null_stiffness():
    c = fe.rigid_component("p", 10.0, [1, 2, 3, 0.1, 0.0, 0.2], [0.5, 0.0, 1.0],
                           {"a": [0, 0, 0], "b": [1, 0, 0]})
    mp = c.mass_properties()
    assert np.isclose(mp["mass"], 10.0)
    np.testing.assert_allclose(mp["center"], [0.5, 0.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(mp["inertia"], [[1, 0.1, 0.2], [0.1, 2, 0], [0.2, 0, 3]], atol=1e-12)
    assert abs(c.K).max() == 0.0


def test_spider_rows_are_rigid_motion_of_master():
    c = fe.rigid_component("p", 1.0, [1, 1, 1, 0, 0, 0], [0, 0, 0],
                           {"a": [0, 0, 0], "b": [1.0, 2.0, 3.0]})
    rows = c.dof_rows(c.connection("b").node).toarray()
    theta = np.array([0.1, -0.2, 0.3])
    x = np.concatenate([[0.01, 0.02, 0.03], theta])
    u = rows @ x
    np.testing.assert_allclose(u[:3], x[:3] + np.cross(theta, [1.0, 2.0, 3.0]), atol=1e-15)
    np.testing.assert_allclose(u[3:], theta, atol=1e-15)
