"""The kinematic controller's exact v_c_dot: the derivative of eq. (8) along the ideal motion.

The expected rate is computed here from the paper's eq. (8) written out with the
hand-derived geometry of tests/closed_form.py, differentiated numerically along
q_dot = T(q) v_c, h_d_dot = v_hd, v_hd_dot = a_hd with a step of its own (1e-4 s, a
fourth-order central difference) -- not the controller's code.
"""

import numpy as np
import pytest
from closed_form import J_closed_form, h_closed_form

from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.schema import KinematicControllerParams

K, L_K = np.full(3, 0.12), np.full(3, 0.15)
D, L_D = np.array([0.14, 0.2, 0.02, 0.02, 0.02]), np.array([0.7, 1.0, 0.1, 0.1, 0.1])
K_V, THETA_D = np.ones(3), np.array([0.0, 0.6065, -1.2346])


def eq8(q, h_d, v_hd, v_obs):
    J = J_closed_form(q)
    J_plus = J.T @ np.linalg.inv(J @ J.T)                                  # eq. 7, W = I
    v0 = np.concatenate(([-v_obs[0], v_obs[1]], K_V * (THETA_D - q[3:])))  # eq. 12
    primary = v_hd + L_K * np.tanh(K * (h_d - h_closed_form(q)) / L_K)
    return J_plus @ primary + (np.eye(5) - J_plus @ J) @ (L_D * np.tanh(D * v0 / L_D))


def T_of(q):
    T = np.zeros((6, 5))
    T[0, 0], T[1, 0], T[2, 1] = np.cos(q[2]), np.sin(q[2]), 1.0
    T[3:, 2:] = np.eye(3)
    return T


def expected_rate(q, h_d, v_hd, a_hd, v_obs, e=1e-4):
    v_c = eq8(q, h_d, v_hd, v_obs)
    qd = T_of(q) @ v_c
    f = lambda k: eq8(q + k * e * qd, h_d + k * e * v_hd, v_hd + k * e * a_hd, v_obs)
    return (8 * (f(1) - f(-1)) - (f(2) - f(-2))) / (12 * e)


STATES = [
    ([0.2, -0.5, 0.3, 0.1, 0.6, -1.2], [0.6, -0.4, 0.50], [0.15, 0.05, 0.0],
     [0.0, -0.03, 0.0], [0.0, 0.0]),
    ([1.0, 0.4, -0.7, 0.4, 0.3, -0.9], [1.4, 0.1, 0.45], [0.1, -0.05, 0.01],
     [0.02, 0.01, 0.0], [0.3, -0.4]),
]


@pytest.mark.parametrize("q, h_d, v_hd, a_hd, v_obs", STATES)
def test_exact_rate_is_the_derivative_of_eq8_along_the_ideal_motion(kinematics, q, h_d,
                                                                      v_hd, a_hd, v_obs):
    ctrl = KinematicController(kinematics, KinematicControllerParams())   # exact (default)
    ctx = ctrl.CreateDefaultContext()
    for name, value in (("q", q), ("h_d", h_d), ("v_hd", v_hd), ("v_obs", v_obs),
                        ("a_hd", a_hd)):
        ctrl.GetInputPort(name).FixValue(ctx, np.asarray(value, float))
    ctx.SetDiscreteState(ctrl.EvalUniquePeriodicDiscreteUpdate(ctx))
    args = [np.asarray(x, float) for x in (q, h_d, v_hd, a_hd, v_obs)]
    want = expected_rate(*args)
    got = ctrl.GetOutputPort("v_c_dot").Eval(ctx)
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert np.linalg.norm(want) > 1e-3           # a rate that is not zero
    # the first sample already has it (no "previous sample" needed), and a jump of h_d
    # between samples moves v_c but gives no 1 / period spike in the rate
    h_d2 = args[1] + [0.05, 0.0, 0.0]
    ctrl.GetInputPort("h_d").FixValue(ctx, h_d2)
    ctx.SetDiscreteState(ctrl.EvalUniquePeriodicDiscreteUpdate(ctx))
    got2 = ctrl.GetOutputPort("v_c_dot").Eval(ctx)
    np.testing.assert_allclose(got2, expected_rate(args[0], h_d2, *args[2:]), atol=1e-7)
    jump = (eq8(args[0], h_d2, args[2], args[4]) - eq8(*args[:3], args[4])) / 0.01
    assert np.max(np.abs(got2)) < 0.1 * np.max(np.abs(jump))


def test_bad_v_c_dot_mode_is_named():
    with pytest.raises(ValueError, match=r"controller.v_c_dot = 'forward'"):
        KinematicControllerParams(v_c_dot="forward").validate(3)


def eq8_general(q, h_d, v_hd, v_obs, W, limits, damping=None, band=None):
    """Eq. (8) with the weights W (eq. 7), the damped inverse (``damping``), the joint-limit
    term of v0 (``band = (lower, upper, margin, gain)``) and the direction-preserving
    scaling into ``limits``, written out here (not the controller's code)."""
    J = J_closed_form(q)
    Winv = np.diag(1.0 / W)
    A = J @ Winv @ J.T + (0.0 if damping is None else damping ** 2) * np.eye(3)
    J_plus = Winv @ J.T @ np.linalg.inv(A)                                  # eq. 7
    theta = q[3:]
    arm = K_V * (THETA_D - theta)                                            # eq. 12
    if band is not None:
        lower, upper, margin, gain = band
        arm = arm - gain * (np.maximum(0, theta - upper + margin)
                            - np.maximum(0, lower + margin - theta))
    v0 = np.concatenate(([-v_obs[0], v_obs[1]], arm))
    primary = v_hd + L_K * np.tanh(K * (h_d - h_closed_form(q)) / L_K)
    v = J_plus @ primary + (np.eye(5) - J_plus @ J) @ (L_D * np.tanh(D * v0 / L_D))
    ratio = np.max(np.abs(v) / limits)
    return v / ratio if ratio > 1 else v


def expected_general_rate(args, e=1e-5, **options):
    q, h_d, v_hd, a_hd, v_obs = args
    v_c = eq8_general(q, h_d, v_hd, v_obs, **options)
    qd = T_of(q) @ v_c
    f = lambda k: eq8_general(q + k * e * qd, h_d + k * e * v_hd, v_hd + k * e * a_hd, v_obs,
                              **options)
    return v_c, (8 * (f(1) - f(-1)) - (f(2) - f(-2))) / (12 * e)


W_OURS = np.array([1.0, 1.0, 1000.0, 1000.0, 500.0])
WIDE = np.full(5, 10.0)


@pytest.mark.parametrize("case, options, params", [
    ("weights", {"W": W_OURS, "limits": WIDE}, {"W": list(W_OURS)}),
    ("scaled", {"W": W_OURS, "limits": np.array([0.05, 2.0, 1.5, 1.5, 1.5])},
     {"W": list(W_OURS), "limits": [0.05, 2.0, 1.5, 1.5, 1.5]}),
    ("damped", {"W": np.ones(5), "limits": WIDE, "damping": 0.05},
     {"w_threshold": 10.0, "damping": 0.05}),
    ("joint-limit band", {"W": np.ones(5), "limits": WIDE, "band": (None, None, 0.3, 10.0)},
     {"joint_limit_margin": 0.3, "joint_limit_gain": 10.0}),
])
def test_exact_rate_in_every_branch_of_the_law(kinematics, case, options, params):
    """The one-pass rate (J_dot of the model, the law's rate) against eq. (8) with that
    branch written out and differentiated by a central difference."""
    q, h_d, v_hd, a_hd, v_obs = [np.asarray(x, float) for x in STATES[1]]
    options = dict(options)
    if "band" in options:  # the elbow inside the band next to its upper limit
        lower, upper = kinematics.joint_limits()
        q[5] = upper[2] - 0.1
        options["band"] = (np.asarray(lower), np.asarray(upper), 0.3, 10.0)
    base = {"limits": [10.0] * 5}
    ctrl = KinematicController(kinematics, KinematicControllerParams(**{**base, **params}))
    v_c, _, _, scaled, damped, got = ctrl.compute_with_rate(q, h_d, v_hd, v_obs, a_hd)
    want_v, want = expected_general_rate((q, h_d, v_hd, a_hd, v_obs), **options)
    np.testing.assert_allclose(v_c, want_v, atol=1e-12)
    np.testing.assert_allclose(got, want, atol=1e-7)
    assert np.linalg.norm(want) > 1e-3
    assert scaled == (case == "scaled") and damped == (case == "damped")


def test_J_dot_is_the_time_derivative_of_the_hand_derived_J(kinematics):
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, q_dot = rng.uniform(-1.5, 1.5, 6), rng.normal(size=6)
        e = 1e-5
        want = (J_closed_form(q + e * q_dot) - J_closed_form(q - e * q_dot)) / (2 * e)
        np.testing.assert_allclose(kinematics.J_dot(q, q_dot), want, atol=1e-8)
