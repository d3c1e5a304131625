"""KinematicController (the pydrake block of eqs. 7, 8, 9, 12) against hand evaluations.

Every expected number here comes from the paper's equations evaluated with the
closed-form geometry of our robot (tests/closed_form.py, derived by hand), never
from drake_mm.control.laws.
"""

import numpy as np
import pytest

# Closed-form geometry of drake_mm/models/urdf/mobile_manipulator.urdf.
from closed_form import J_closed_form, h_closed_form  # hand-derived geometry

from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.schema import KinematicControllerParams

# Paper section 5 gains (the defaults of KinematicControllerParams), W = I (ours).
K = np.array([0.12, 0.12, 0.12])
L_K = np.array([0.15, 0.15, 0.15])
D = np.array([0.14, 0.2, 0.02, 0.02, 0.02])
L_D = np.array([0.7, 1.0, 0.1, 0.1, 0.1])
K_V = np.array([1.0, 1.0, 1.0])
THETA_D = np.array([0.0, 0.6065, -1.2346])
LIMITS = np.array([1.0, 2.0, 1.5, 1.5, 1.5])
PERIOD = 0.01


def eq8(q, h_d, v_hd, v_obs):
    """Eq. (8) with eq. (7) (W = I) and eq. (12), written out from the paper."""
    q = np.asarray(q, float)
    J = J_closed_form(q)
    J_plus = J.T @ np.linalg.inv(J @ J.T)                                  # eq. 7, W = I
    h_tilde = np.asarray(h_d) - h_closed_form(q)
    v0 = np.concatenate(([-v_obs[0], v_obs[1]], K_V * (THETA_D - q[3:])))  # eq. 12
    primary = np.asarray(v_hd) + L_K * np.tanh(K * h_tilde / L_K)
    secondary = L_D * np.tanh(D * v0 / L_D)
    return J_plus @ primary + (np.eye(5) - J_plus @ J) @ secondary


@pytest.fixture(scope="module")
def controller(kinematics):
    return KinematicController(kinematics, KinematicControllerParams())


def fix(sys, ctx, q, h_d, v_hd, v_obs):
    sys.GetInputPort("q").FixValue(ctx, np.asarray(q, float))
    sys.GetInputPort("h_d").FixValue(ctx, np.asarray(h_d, float))
    sys.GetInputPort("v_hd").FixValue(ctx, np.asarray(v_hd, float))
    sys.GetInputPort("v_obs").FixValue(ctx, np.asarray(v_obs, float))


def step(sys, ctx):
    """One sample of the periodic update.

    (CalcForcedDiscreteVariableUpdate does not run it: the block declares only a
    periodic event, so the Drake API for one periodic sample is used.)
    """
    ctx.SetDiscreteState(sys.EvalUniquePeriodicDiscreteUpdate(ctx))


def one_sample(sys, q, h_d, v_hd, v_obs=(0.0, 0.0)):
    ctx = sys.CreateDefaultContext()
    fix(sys, ctx, q, h_d, v_hd, v_obs)
    step(sys, ctx)
    return ctx


def out(sys, ctx, name):
    return sys.GetOutputPort(name).Eval(ctx).copy()


# Chosen states: (q, h_d, v_hd, v_obs); all give commands inside the limits.
STATES = [
    ([0.2, -0.5, 0.3, 0.1, 0.6, -1.2], [0.6, -0.4, 0.50], [0.15, 0.05, 0.0], [0.0, 0.0]),
    ([1.0, 0.4, -0.7, 0.4, 0.3, -0.9], [1.4, 0.1, 0.45], [0.1, -0.05, 0.01], [0.3, -0.4]),
    ([-0.5, 2.0, 2.5, -0.3, 0.8, -1.5], [-0.9, 2.3, 0.55], [0.0, 0.0, 0.0], [0.12, 0.6]),
]


@pytest.mark.parametrize("q, h_d, v_hd, v_obs", STATES)
def test_v_c_is_eq8(controller, q, h_d, v_hd, v_obs):
    expected = eq8(q, h_d, v_hd, v_obs)
    assert np.all(np.abs(expected) <= LIMITS)  # the states are chosen unsaturated
    ctx = one_sample(controller, q, h_d, v_hd, v_obs)
    np.testing.assert_allclose(out(controller, ctx, "v_c"), expected, atol=1e-9)
    assert out(controller, ctx, "scaling_count")[0] == 0
    assert out(controller, ctx, "damped_count")[0] == 0


def test_v_obs_enters_as_minus_u_obs_plus_omega_obs(controller):
    # With v0 = [-u_obs, omega_obs, ...] of eq. 12, a nonzero u_obs must slow the
    # platform (it enters with a minus sign) and omega_obs turns it the same way.
    q, h_d, v_hd, _ = STATES[0]
    base = eq8(q, h_d, v_hd, [0.0, 0.0])
    with_obs = eq8(q, h_d, v_hd, [0.4, 0.5])
    got = out(controller, one_sample(controller, q, h_d, v_hd, [0.4, 0.5]), "v_c")
    np.testing.assert_allclose(got, with_obs, atol=1e-9)
    # Wrong-sign variant (v0 = [+u_obs, ...]) is distinguishable from the right one.
    wrong = eq8(q, h_d, v_hd, [-0.4, 0.5])
    assert np.linalg.norm(wrong - with_obs) > 1e-3
    assert np.linalg.norm(got - base) > 1e-3


@pytest.mark.parametrize("q, h_d, v_hd, v_obs", STATES)
def test_h_tilde_and_w_outputs(controller, q, h_d, v_hd, v_obs):
    ctx = one_sample(controller, q, h_d, v_hd, v_obs)
    np.testing.assert_allclose(out(controller, ctx, "h_tilde"),
                               np.asarray(h_d) - h_closed_form(q), atol=1e-12)
    J = J_closed_form(q)
    np.testing.assert_allclose(out(controller, ctx, "w")[0],
                               np.sqrt(np.linalg.det(J @ J.T)), rtol=1e-9)


def test_hand_numbers_at_home_pose(controller):
    # q = 0: the arm straight ahead, horizontal. h = [0.505, 0, 0.49],
    # J = [[1, 0, 0, 0, 0], [0, 0.505, 0.405, 0, 0], [0, 0, 0, 0.405, 0.2]] by hand.
    q = np.zeros(6)
    ctx = one_sample(controller, q, [0.505, 0.0, 0.49], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(out(controller, ctx, "h_tilde"), 0.0, atol=1e-12)
    # det(J J^T) = 1 * (0.505^2 + 0.405^2) * (0.405^2 + 0.2^2)
    w = np.sqrt((0.505**2 + 0.405**2) * (0.405**2 + 0.2**2))
    np.testing.assert_allclose(out(controller, ctx, "w")[0], w, rtol=1e-9)


@pytest.mark.parametrize("q, h_d, v_hd, v_obs", STATES)
def test_secondary_task_lies_in_the_null_space(controller, q, h_d, v_hd, v_obs):
    va = out(controller, one_sample(controller, q, h_d, v_hd, [0.0, 0.0]), "v_c")
    vb = out(controller, one_sample(controller, q, h_d, v_hd, [0.35, -0.6]), "v_c")
    assert np.linalg.norm(va - vb) > 1e-3
    np.testing.assert_allclose(J_closed_form(q) @ (va - vb), 0.0, atol=1e-9)
    # And the task-space velocity of both is the primary term of eq. 8.
    h_tilde = np.asarray(h_d) - h_closed_form(q)
    np.testing.assert_allclose(J_closed_form(q) @ va,
                               np.asarray(v_hd) + L_K * np.tanh(K * h_tilde / L_K),
                               atol=1e-9)


def test_command_within_limits_for_random_inputs(controller):
    rng = np.random.default_rng(12345)
    n_scaled = 0
    for _ in range(60):
        q = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi),
                      rng.uniform(-np.pi, np.pi), rng.uniform(-1.2, 1.2),
                      rng.uniform(-2.2, -0.3)])
        h_d = h_closed_form(q) + rng.uniform(-3, 3, 3)
        v_hd = rng.uniform(-2, 2, 3)
        v_obs = rng.uniform(-1, 1, 2)
        ctx = one_sample(controller, q, h_d, v_hd, v_obs)
        v_c = out(controller, ctx, "v_c")
        assert np.all(np.isfinite(v_c))
        assert np.all(np.abs(v_c) <= LIMITS * (1 + 1e-12)), (q, v_c)
        raw = eq8(q, h_d, v_hd, v_obs)
        ratio = np.max(np.abs(raw) / LIMITS)
        scaled = out(controller, ctx, "scaling_count")[0]
        if ratio > 1:
            n_scaled += 1
            assert scaled == 1
            # Direction kept: v_c = raw / ratio, with the largest ratio exactly at the limit.
            np.testing.assert_allclose(v_c, raw / ratio, rtol=1e-9, atol=1e-12)
        else:
            assert scaled == 0
            np.testing.assert_allclose(v_c, raw, atol=1e-9)
    assert n_scaled > 5  # the loop really exercises the scaling


def test_scaling_count_increases_by_one_per_scaled_sample(controller):
    q = [0.0, 0.0, 0.0, 0.0, 0.6, -1.2]
    h_d = h_closed_form(q)
    v_hd = [3.0, 0.0, 0.0]  # u_c would be about 3 m/s before scaling
    raw = eq8(q, h_d, v_hd, [0, 0])
    ratio = np.max(np.abs(raw) / LIMITS)
    assert ratio > 1
    ctx = one_sample(controller, q, h_d, v_hd)
    assert out(controller, ctx, "scaling_count")[0] == 1
    np.testing.assert_allclose(out(controller, ctx, "v_c"), raw / ratio, rtol=1e-9)
    step(controller, ctx)
    assert out(controller, ctx, "scaling_count")[0] == 2
    # An unsaturated sample does not count.
    controller.GetInputPort("v_hd").FixValue(ctx, np.zeros(3))
    step(controller, ctx)
    assert out(controller, ctx, "scaling_count")[0] == 2


def test_v_c_dot_is_the_backward_difference(kinematics):
    controller = KinematicController(kinematics,
                                     KinematicControllerParams(v_c_dot="difference"))
    q1, h_d1, v_hd1, v_obs1 = STATES[0]
    q2 = np.array(q1) + [0.01, -0.005, 0.02, 0.01, -0.01, 0.02]
    h_d2 = np.array(h_d1) + [0.002, 0.001, 0.0]
    ctx = controller.CreateDefaultContext()
    fix(controller, ctx, q1, h_d1, v_hd1, v_obs1)
    step(controller, ctx)
    np.testing.assert_array_equal(out(controller, ctx, "v_c_dot"), np.zeros(5))
    fix(controller, ctx, q2, h_d2, v_hd1, [0.1, 0.2])
    step(controller, ctx)
    v1 = eq8(q1, h_d1, v_hd1, v_obs1)
    v2 = eq8(q2, h_d2, v_hd1, [0.1, 0.2])
    np.testing.assert_allclose(out(controller, ctx, "v_c"), v2, atol=1e-9)
    np.testing.assert_allclose(out(controller, ctx, "v_c_dot"), (v2 - v1) / PERIOD,
                               atol=1e-6)


def test_simulated_samples_are_periodic(kinematics):
    from pydrake.systems.analysis import Simulator
    # the backward difference of samples of fixed inputs is 0
    controller = KinematicController(kinematics,
                                     KinematicControllerParams(v_c_dot="difference"))
    q, h_d, v_hd, v_obs = STATES[1]
    ctx = controller.CreateDefaultContext()
    fix(controller, ctx, q, h_d, v_hd, v_obs)
    sim = Simulator(controller, ctx)
    sim.AdvanceTo(0.0355)  # samples at t = 0, 0.01, 0.02, 0.03
    np.testing.assert_allclose(out(controller, ctx, "v_c"), eq8(q, h_d, v_hd, v_obs),
                               atol=1e-9)
    np.testing.assert_allclose(out(controller, ctx, "v_c_dot"), 0.0, atol=1e-9)


def test_singular_configuration_gives_a_finite_damped_command(controller):
    # theta2 = pi/2, theta3 = 0: the arm points straight up, the third row of J is
    # zero (no vertical motion available), det(J J^T) = 0.
    q = [0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0]
    J = J_closed_form(q)
    assert np.allclose(J[2], 0.0, atol=1e-12)
    h_d = h_closed_form(q) + [0.2, 0.1, -0.1]
    ctx = one_sample(controller, q, h_d, [0.1, 0.0, 0.0])
    v_c = out(controller, ctx, "v_c")
    assert np.all(np.isfinite(v_c))
    assert np.all(np.abs(v_c) <= LIMITS * (1 + 1e-12))
    assert out(controller, ctx, "damped_count")[0] == 1
    assert out(controller, ctx, "w")[0] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("field, value", [
    ("K", [0.12, 0.12]),
    ("D", [0.14, 0.2, 0.02, 0.02]),
    ("L_K", [0.15, 0.0, 0.15]),
    ("L_K", [0.15, -0.1, 0.15]),
    ("limits", [1.0, 2.0, 1.5, 1.5, -1.5]),
])
def test_validation_names_the_field(kinematics, field, value):
    # The parameters are validated once per run, when the scenario is resolved
    # (test_resolve_names_the_controller_field); the block does not check them again.
    params = KinematicControllerParams(**{field: value})
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        params.validate(kinematics.na)


def test_validation_of_period(kinematics):
    params = KinematicControllerParams(period=0.0)
    with pytest.raises(ValueError, match=r"\bperiod\b"):
        params.validate(kinematics.na)


def test_the_block_runs_the_law_objects(controller):
    """The block's sample is SecondaryTask (eq. 12) then KinematicControlLaw (eqs. 7-9,
    limits): the objects tests/test_laws_kinematic_control.py checks by hand."""
    from drake_mm.control.laws.kinematic_control import (
        KinematicControlLaw,
        SecondaryTask,
    )

    assert isinstance(controller.law, KinematicControlLaw)
    assert isinstance(controller.secondary_task, SecondaryTask)
    np.testing.assert_array_equal(controller.law.limits, LIMITS)
    np.testing.assert_array_equal(controller.secondary_task.theta_d, THETA_D)
