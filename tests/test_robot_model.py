"""The model package, the URDF and the kinematics computed from the plant."""

import numpy as np
import pytest
from closed_form import A_MOUNT, L2, L3, Z_SHOULDER, J_closed_form, h_closed_form
from pydrake.multibody.plant import MultibodyPlant
from pydrake.symbolic import MakeVectorVariable

from drake_mm.robot.model import make_parser, models_dir
from drake_mm.schema import DEFAULT_MODEL_URL


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    q = np.column_stack([
        rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-3, 3, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-2.5, 2.5, n),
    ])
    return q


def test_model_loads_through_package_url():
    assert (models_dir() / "package.xml").exists()
    plant = MultibodyPlant(0.0)
    parser = make_parser(plant)
    assert parser.package_map().Contains("drake_mm")
    (instance,) = parser.AddModels(url=DEFAULT_MODEL_URL)
    plant.Finalize()
    names = {plant.get_body(i).name() for i in plant.GetBodyIndices(instance)}
    assert {"platform", "end_effector", "wheel_front_left", "wheel_rear_right"} <= names
    # Masses of SPEC.md: chassis 21.5 kg, each wheel 1.2 kg.
    assert plant.GetBodyByName("platform").default_mass() == pytest.approx(21.5)
    assert plant.GetBodyByName("wheel_front_left").default_mass() == pytest.approx(1.2)
    # Three servo joints with limits, velocity limits and reflected rotor inertia.
    assert plant.num_actuators() == 3
    for k in plant.GetJointActuatorIndices():
        act = plant.get_joint_actuator(k)
        assert act.default_reflected_inertia() > 1e-3
        j = act.joint()
        assert np.isfinite(j.position_lower_limits()[0])
        assert j.velocity_upper_limits()[0] == pytest.approx(1.5)


def test_h_matches_hand_geometry(kinematics):
    for q in random_states(20):
        np.testing.assert_allclose(kinematics.h(q), h_closed_form(q), atol=1e-12)
    # The paper's start pose: arm straight ahead, horizontal.
    np.testing.assert_allclose(kinematics.h([0, -0.5, 0, 0, 0, 0]),
                               [A_MOUNT + L2 + L3, -0.5, Z_SHOULDER], atol=1e-12)


def test_symbolic_h_is_the_float_h(kinematics):
    """h of a symbolic q (the model's symbolic plant) evaluates to h of a float q."""
    q_sym = MakeVectorVariable(6, "q")
    h_sym = kinematics.h(q_sym)
    assert h_sym.dtype == object and h_sym.shape == (3,)
    for q in random_states(20, seed=5):
        env = dict(zip(q_sym, q))
        h = np.array([e.Evaluate(env) for e in h_sym])
        np.testing.assert_allclose(h, kinematics.h(q), atol=1e-12)
        np.testing.assert_allclose(h, h_closed_form(q), atol=1e-12)


def test_J_against_finite_differences_along_T(kinematics):
    rng = np.random.default_rng(1)
    eps = 1e-6
    for q in random_states(25, seed=2):
        J = kinematics.J(q)
        assert J.shape == (3, 5)
        for _ in range(2):
            v = rng.normal(size=5)
            qdot = kinematics.T(q) @ v
            fd = (kinematics.h(q + eps * qdot) - kinematics.h(q - eps * qdot)) / (2 * eps)
            assert np.linalg.norm(J @ v - fd) <= 1e-6 * np.linalg.norm(fd) + 1e-12


def test_J_and_T_match_closed_form(kinematics):
    for q in random_states(10, seed=3):
        np.testing.assert_allclose(kinematics.J(q), J_closed_form(q), atol=1e-12)
        h, J = kinematics.h_and_J(q)            # the controller's one-update path
        np.testing.assert_allclose(J, J_closed_form(q), atol=1e-12)
        np.testing.assert_allclose(h, h_closed_form(q), atol=1e-12)
        T = kinematics.T(q)
        v = np.arange(1.0, 6.0)
        np.testing.assert_allclose(
            T @ v, [np.cos(q[2]), np.sin(q[2]), 2, 3, 4, 5] * np.array([1, 1, 1, 1, 1, 1]),
            atol=1e-15)


def test_manipulability_is_eq9(kinematics):
    for q in random_states(5, seed=4):
        J = J_closed_form(q)
        assert kinematics.manipulability(q) == pytest.approx(
            np.sqrt(np.linalg.det(J @ J.T)), rel=1e-10)


def test_manipulability_optimum_is_the_papers_theta_d(kinematics):
    theta, w = kinematics.optimal_arm_configuration()
    assert abs(theta[1] - 0.6065) < 0.02
    assert abs(theta[2] - (-1.2346)) < 0.02
    # Independent check on a grid of the hand formula w = l2 l3 |sin th3| r.
    th2, th3 = np.meshgrid(np.linspace(0.4, 0.8, 401), np.linspace(-1.5, -1.0, 501))
    w_grid = L2 * L3 * np.abs(np.sin(th3)) * (L2 * np.cos(th2) + L3 * np.cos(th2 + th3))
    k = np.unravel_index(np.argmax(w_grid), w_grid.shape)
    assert abs(th2[k] - theta[1]) < 2e-3 and abs(th3[k] - theta[2]) < 2e-3
    assert w == pytest.approx(w_grid.max(), rel=1e-4)


def test_singular_configuration_has_no_z_velocity(kinematics):
    J = kinematics.J([0, 0, 0, 0, np.pi / 2, 0])
    np.testing.assert_allclose(J[2], 0.0, atol=1e-12)
    assert kinematics.manipulability([0, 0, 0, 0, np.pi / 2, 0]) < 1e-9
