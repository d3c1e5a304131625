"""Tests of drake_mm.control.laws.kinematic_control (eqs. 7, 8, 9, 12).

The Jacobian used here is written in closed form in this file for a simple
mobile manipulator (unicycle platform + 3-joint yaw/pitch/pitch arm) and is
itself checked against finite differences of the forward kinematics, so the
controller is compared with numbers that do not come from the code under test.

:class:`KinematicControlLaw` and :class:`SecondaryTask` are the objects the loop's
KinematicController calls at every sample; the checked functions
(:func:`kinematic_control_law`, :func:`secondary_task`, ...) run the same bodies.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_mm.control.laws.kinematic_control import (
    KinematicControlLaw,
    SecondaryTask,
    damped_weighted_pseudo_inverse,
    kinematic_control_law,
    manipulability,
    scale_to_limits,
    secondary_task,
    weighted_pseudo_inverse,
)
from drake_mm.schema import DEFAULT_DAMPING, DEFAULT_W_THRESHOLD

# geometry of the test robot
A_OFF, L2, L3, Z0 = 0.2, 0.3, 0.35, 0.4

# paper gains (section 5)
K_PAPER = 0.12
LK_PAPER = 0.15
D_PAPER = np.array([0.14, 0.2, 0.02, 0.02, 0.02])
LD_PAPER = np.array([0.7, 1.0, 0.1, 0.1, 0.1])
LIMITS = np.array([1.0, 2.0, 1.5, 1.5, 1.5])
# the singularity safeguard as a scenario has it by default
SAFEGUARD = dict(w_threshold=DEFAULT_W_THRESHOLD, damping=DEFAULT_DAMPING)

Q_REGULAR = (0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346)  # x, y, psi, th1, th2, th3
Q_SINGULAR = (0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0)  # arm straight up


def fk(x, y, psi, th1, th2, th3):
    r = L2 * np.cos(th2) + L3 * np.cos(th2 + th3)
    return np.array(
        [
            x + A_OFF * np.cos(psi) + r * np.cos(psi + th1),
            y + A_OFF * np.sin(psi) + r * np.sin(psi + th1),
            Z0 + L2 * np.sin(th2) + L3 * np.sin(th2 + th3),
        ]
    )


def jac(x, y, psi, th1, th2, th3):
    """Closed-form J with columns for v = [u, omega, th1dot, th2dot, th3dot]."""
    r = L2 * np.cos(th2) + L3 * np.cos(th2 + th3)
    dr2 = -L2 * np.sin(th2) - L3 * np.sin(th2 + th3)
    dr3 = -L3 * np.sin(th2 + th3)
    c, s = np.cos(psi + th1), np.sin(psi + th1)
    return np.array(
        [
            [np.cos(psi), -A_OFF * np.sin(psi) - r * s, -r * s, dr2 * c, dr3 * c],
            [np.sin(psi), A_OFF * np.cos(psi) + r * c, r * c, dr2 * s, dr3 * s],
            [0.0, 0.0, 0.0, L2 * np.cos(th2) + L3 * np.cos(th2 + th3), L3 * np.cos(th2 + th3)],
        ]
    )


def test_closed_form_jacobian_matches_finite_differences():
    q = np.array([0.3, -0.2, 0.7, 0.4, 0.5, -0.9])
    v = np.array([0.4, -0.3, 0.2, 0.5, -0.6])
    x, y, psi = q[:3]
    qdot = np.array([v[0] * np.cos(psi), v[0] * np.sin(psi), v[1], *v[2:]])
    eps = 1e-6
    hdot_fd = (fk(*(q + eps * qdot)) - fk(*(q - eps * qdot))) / (2 * eps)
    np.testing.assert_allclose(jac(*q) @ v, hdot_fd, atol=1e-8)


def _states():
    return [
        (Q_REGULAR, np.array([0.1, -0.05, 0.02]), np.zeros(3)),
        ((1.0, -0.5, 0.8, -0.3, 0.2, -0.7), np.array([0.5, 0.8, -0.3]), np.array([0.05, 0.1, 0.0])),
        ((0.0, 2.0, -2.1, 1.2, 0.9, -1.6), np.array([-2.0, 0.3, 0.4]), np.array([0.0, -0.1, 0.02])),
    ]


@pytest.mark.parametrize("q, h_tilde, v_hd", _states())
def test_pinv_identity_weight_equals_moore_penrose(q, h_tilde, v_hd):
    J = jac(*q)
    np.testing.assert_allclose(weighted_pseudo_inverse(J, np.ones(5)), np.linalg.pinv(J), atol=1e-12)


@pytest.mark.parametrize("q, h_tilde, v_hd", _states())
def test_eq8_against_hand_evaluation(q, h_tilde, v_hd):
    J = jac(*q)
    W = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
    v0 = np.array([-0.2, 0.3, 0.5, -0.4, 0.1])
    # Independent weighted pseudo-inverse: J+ = W^-1/2 pinv(J W^-1/2)
    Wm12 = np.diag(1.0 / np.sqrt(W))
    Jp = Wm12 @ np.linalg.pinv(J @ Wm12)
    # scalar-by-scalar evaluation of eq. (8)
    prim = np.array([v_hd[i] + LK_PAPER * np.tanh(K_PAPER * h_tilde[i] / LK_PAPER) for i in range(3)])
    sec = np.array([LD_PAPER[i] * np.tanh(D_PAPER[i] * v0[i] / LD_PAPER[i]) for i in range(5)])
    expected = Jp @ prim + (np.eye(5) - Jp @ J) @ sec
    res = kinematic_control_law(J, h_tilde, v_hd, v0, K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, W,
                                **SAFEGUARD)
    np.testing.assert_allclose(res.v_c, expected, atol=1e-12)
    assert res.damped is False
    assert res.w == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)))
    # the task velocity is exactly the primary term (null-space term invisible)
    np.testing.assert_allclose(J @ res.v_c, prim, atol=1e-12)


def test_eq8_scalar_numbers_at_zero_pose():
    """At psi = th1 = 0 with the arm folded, J has a simple structure."""
    q = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # arm horizontal, r = L2 + L3
    J = jac(*q)
    # J = [[1, 0, 0, 0, 0], [0, a + r, r, 0, 0], [0, 0, 0, L2 + L3, L3]]
    r = L2 + L3
    np.testing.assert_allclose(
        J, [[1, 0, 0, 0, 0], [0, A_OFF + r, r, 0, 0], [0, 0, 0, L2 + L3, L3]], atol=1e-15
    )
    h_tilde = np.array([0.0, 0.1, 0.0])
    res = kinematic_control_law(J, h_tilde, np.zeros(3), np.zeros(5), 1.0, 10.0, 1.0, 1.0, 1.0,
                                **SAFEGUARD)
    # primary = 10 tanh(0.01) in y; minimal-norm split over omega, th1dot:
    e = 10.0 * np.tanh(0.01)
    den = (A_OFF + r) ** 2 + r**2
    np.testing.assert_allclose(res.v_c, [0, e * (A_OFF + r) / den, e * r / den, 0, 0], atol=1e-14)


def _random_state(rng):
    q = rng.uniform([-2, -2, -np.pi, -np.pi, -1.2, -2.5], [2, 2, np.pi, np.pi, 1.2, -0.2])
    return q


def test_null_space_projection_and_right_inverse():
    rng = np.random.default_rng(1)
    for _ in range(200):
        J = jac(*_random_state(rng))
        W = rng.uniform(0.2, 5.0, 5)
        Jp = weighted_pseudo_inverse(J, W)
        v0 = rng.normal(size=5)
        np.testing.assert_allclose(J @ (v0 - Jp @ (J @ v0)), 0.0, atol=1e-10)  # J (I - J+ J) v0 = 0
        np.testing.assert_allclose(J @ Jp, np.eye(3), atol=1e-10)  # J J+ = I
        # secondary task only changes the joint motion, not the task velocity
        h_tilde = rng.normal(size=3)
        a = kinematic_control_law(J, h_tilde, np.zeros(3), np.zeros(5), K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, W,
                                  **SAFEGUARD)
        b = kinematic_control_law(J, h_tilde, np.zeros(3), 10 * v0, K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, W,
                                  **SAFEGUARD)
        np.testing.assert_allclose(J @ a.v_c, J @ b.v_c, atol=1e-10)


def test_damped_pinv_formula():
    rng = np.random.default_rng(2)
    J = jac(*_random_state(rng))
    W = rng.uniform(0.5, 2.0, 5)
    lam = 0.1
    Wi = np.diag(1.0 / W)
    expected = Wi @ J.T @ np.linalg.inv(J @ Wi @ J.T + lam**2 * np.eye(3))
    np.testing.assert_allclose(damped_weighted_pseudo_inverse(J, W, lam), expected, atol=1e-12)


def test_manipulability_hand_value():
    J = np.array([[2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    assert manipulability(J) == pytest.approx(6.0)
    J = np.array([[1.0, 1.0], [1.0, 1.0]])
    assert manipulability(J) == 0.0


def test_secondary_task_eq12():
    v0 = secondary_task([0.1, 0.2, 0.3, 0.4], [0.0, 0.5, 0.3, -0.6], [1.0, 2.0, 3.0, 0.5], 0.3, -0.2)
    np.testing.assert_allclose(v0, [-0.3, -0.2, -0.1, 0.6, 0.0, -0.5])
    # the object the loop calls, gains given once
    task = SecondaryTask([0.0, 0.5, 0.3, -0.6], [1.0, 2.0, 3.0, 0.5])
    np.testing.assert_allclose(task(np.array([0.1, 0.2, 0.3, 0.4]), 0.3, -0.2),
                               [-0.3, -0.2, -0.1, 0.6, 0.0, -0.5])
    np.testing.assert_allclose(SecondaryTask([1.0, -1.0], 2.0)(np.zeros(2), 0.0, 0.0),
                               [0.0, 0.0, 2.0, -2.0])  # scalar k_v broadcast


def _hand_eq8(J, h_tilde, v_hd, v0, W):
    """Eq. (8) with the paper gains, J+ = W^-1/2 pinv(J W^-1/2), component by component."""
    Wm12 = np.diag(1.0 / np.sqrt(W))
    Jp = Wm12 @ np.linalg.pinv(J @ Wm12)
    prim = np.array([v_hd[i] + LK_PAPER * np.tanh(K_PAPER * h_tilde[i] / LK_PAPER) for i in range(3)])
    sec = np.array([LD_PAPER[i] * np.tanh(D_PAPER[i] * v0[i] / LD_PAPER[i]) for i in range(5)])
    return Jp @ prim + (np.eye(5) - Jp @ J) @ sec


def test_law_object_with_limits_is_eq8_then_scaled():
    """KinematicControlLaw(..., limits) as the loop builds it: eq. (8), then v_c / ratio."""
    W = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
    law = KinematicControlLaw([K_PAPER] * 3, [LK_PAPER] * 3, D_PAPER, LD_PAPER, W, limits=LIMITS,
                              **SAFEGUARD)
    rng = np.random.default_rng(7)
    n_scaled = 0
    for _ in range(100):
        J = jac(*_random_state(rng))
        h_tilde, v_hd, v0 = rng.uniform(-1, 1, 3), rng.uniform(-0.6, 0.6, 3), rng.uniform(-5, 5, 5)
        raw = _hand_eq8(J, h_tilde, v_hd, v0, W)
        ratio = np.max(np.abs(raw) / LIMITS)
        res = law(J, h_tilde, v_hd, v0)
        assert res.damped is False
        assert res.w == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-12)
        if ratio > 1:
            n_scaled += 1
            assert res.scaled is True
            np.testing.assert_allclose(res.v_c, raw / ratio, rtol=1e-10, atol=1e-12)
            assert np.max(np.abs(res.v_c) / LIMITS) == pytest.approx(1.0, rel=1e-12)
        else:
            assert res.scaled is False
            np.testing.assert_allclose(res.v_c, raw, atol=1e-12)
    assert 10 < n_scaled < 90, n_scaled  # both branches exercised


def test_law_object_without_limits_is_the_checked_function():
    """The same numbers with and without the argument checks (one body)."""
    J = jac(*Q_REGULAR)
    W = np.array([1.0, 2.0, 0.5, 3.0, 1.5])
    h_tilde, v_hd, v0 = np.array([0.3, -0.1, 0.2]), np.array([0.1, 0.0, 0.05]), np.ones(5)
    law = KinematicControlLaw(K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, W, sizes=(3, 5), **SAFEGUARD)
    a = law(J, h_tilde, v_hd, v0)
    b = kinematic_control_law(J, h_tilde, v_hd, v0, K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, W,
                              **SAFEGUARD)
    np.testing.assert_allclose(a.v_c, _hand_eq8(J, h_tilde, v_hd, v0, W), atol=1e-12)
    np.testing.assert_array_equal(a.v_c, b.v_c)
    assert a.scaled is False and b.scaled is False


def test_law_object_damped_at_singularity_matches_damped_formula():
    """Below w_threshold the loop's law uses W^-1 J^T (J W^-1 J^T + lambda^2 I)^-1."""
    J = jac(*Q_SINGULAR)
    lam = 0.05
    law = KinematicControlLaw([K_PAPER] * 3, [LK_PAPER] * 3, D_PAPER, LD_PAPER, np.ones(5),
                              w_threshold=DEFAULT_W_THRESHOLD, damping=lam)
    h_tilde, v_hd, v0 = np.array([0.1, 0.0, -0.5]), np.array([0.0, 0.0, -0.2]), np.zeros(5)
    res = law(J, h_tilde, v_hd, v0)
    assert res.damped is True and res.w < 1e-12
    Jd = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    prim = v_hd + LK_PAPER * np.tanh(K_PAPER * h_tilde / LK_PAPER)
    np.testing.assert_allclose(res.v_c, Jd @ prim, atol=1e-12)  # v0 = 0: no secondary term


@settings(derandomize=True, max_examples=300, deadline=None)
@given(
    q=st.tuples(*[st.floats(-np.pi, np.pi) for _ in range(6)]),
    h_tilde=st.tuples(*[st.floats(-5.0, 5.0) for _ in range(3)]),
    v_hd=st.tuples(*[st.floats(-1.0, 1.0) for _ in range(3)]),
    v0=st.tuples(*[st.floats(-10.0, 10.0) for _ in range(5)]),
)
def test_scale_to_limits_paper_gains(q, h_tilde, v_hd, v0):
    J = jac(*q)
    res = kinematic_control_law(J, h_tilde, v_hd, v0, K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, np.ones(5),
                                **SAFEGUARD)
    assert np.all(np.isfinite(res.v_c))
    v_s, scaled = scale_to_limits(res.v_c, LIMITS)
    assert np.all(np.isfinite(v_s))
    assert np.all(np.abs(v_s) <= LIMITS * (1 + 1e-12))
    # parallel, same direction, shrunk by a factor in (0, 1]
    norm = np.linalg.norm(res.v_c)
    if norm > 0:
        c = v_s @ res.v_c / norm**2
        assert 0 < c <= 1 + 1e-12
        np.testing.assert_allclose(v_s, c * res.v_c, atol=1e-12 * norm)
    assert scaled == bool(np.any(np.abs(res.v_c) > LIMITS))
    if scaled:  # at least one component sits exactly at its limit
        assert np.isclose(np.max(np.abs(v_s) / LIMITS), 1.0)


def test_scale_to_limits_hand_values():
    v, s = scale_to_limits(np.array([2.0, -1.0, 0.3]), np.array([1.0, 2.0, 1.0]))
    assert s
    np.testing.assert_allclose(v, [1.0, -0.5, 0.15])
    v, s = scale_to_limits(np.array([0.5, -1.0, 0.3]), np.array([1.0, 2.0, 1.0]))
    assert not s
    np.testing.assert_allclose(v, [0.5, -1.0, 0.3])


def test_singular_configuration_uses_damped_and_stays_bounded():
    J = jac(*Q_SINGULAR)
    assert manipulability(J) < 1e-12  # no z velocity possible
    h_tilde = np.array([0.0, 0.0, -1.0])  # asks for motion along z
    v_hd = np.array([0.0, 0.0, -0.2])
    v0 = np.array([0.0, 0.0, 1.0, -1.0, 1.0])
    lam = 0.05
    res = kinematic_control_law(J, h_tilde, v_hd, v0, K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, np.ones(5),
                                w_threshold=DEFAULT_W_THRESHOLD, damping=lam)
    assert res.damped is True
    assert np.all(np.isfinite(res.v_c))
    # W = I: ||J+_damped|| <= 1/(2 lam), ||I - J+ J|| <= 1
    prim = v_hd + LK_PAPER * np.tanh(K_PAPER * h_tilde / LK_PAPER)
    bound = np.linalg.norm(prim) / (2 * lam) + np.linalg.norm(LD_PAPER)
    assert np.linalg.norm(res.v_c) <= bound


def test_regular_configuration_not_damped():
    J = jac(*Q_REGULAR)
    assert manipulability(J) > 1e-2
    res = kinematic_control_law(J, [0.1, 0.1, 0.1], np.zeros(3), np.zeros(5), K_PAPER, LK_PAPER, D_PAPER, LD_PAPER, np.ones(5),
                                **SAFEGUARD)
    assert res.damped is False


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(K=-0.1), "K"),
        (dict(L_K=0.0), "L_K"),
        (dict(D=np.array([0.1, 0.2, 0.3])), "D"),
        (dict(L_D=np.array([1, 1, 1, 1, -1.0])), "L_D"),
        (dict(W=np.zeros(5)), "W"),
        (dict(h_tilde=np.zeros(2)), "h_tilde"),
        (dict(v_hd=np.zeros((3, 1))), "v_hd"),
        (dict(v0=np.zeros(4)), "v0"),
        (dict(J=np.zeros(5)), "J"),
        (dict(damping=0.0, w_threshold=1.0), "damping"),
    ],
)
def test_bad_arguments_raise(kwargs, name):
    args = dict(
        J=jac(*Q_REGULAR), h_tilde=np.zeros(3), v_hd=np.zeros(3), v0=np.zeros(5),
        K=K_PAPER, L_K=LK_PAPER, D=D_PAPER, L_D=LD_PAPER, W=np.ones(5), **SAFEGUARD,
    )
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        kinematic_control_law(**args)


def test_bad_arguments_other_functions():
    with pytest.raises(ValueError, match="limits"):
        scale_to_limits(np.ones(3), np.array([1.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="limits"):
        scale_to_limits(np.ones(3), np.ones(2))
    with pytest.raises(ValueError, match="k_v"):
        secondary_task([0.0, 0.0], [0.0, 0.0], [1.0, -1.0], 0.0, 0.0)
    with pytest.raises(ValueError, match="theta_d"):
        secondary_task([0.0, 0.0], [0.0], 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="W"):
        weighted_pseudo_inverse(np.eye(2, 3), [1.0, 1.0])
    with pytest.raises(ValueError, match="damping"):
        damped_weighted_pseudo_inverse(np.eye(2, 3), 1.0, 0.0)


@pytest.mark.parametrize("kwargs, name", [
    (dict(K=[0.1, -0.1, 0.1]), "K"),
    (dict(L_K=[0.1, 0.1]), "L_K"),
    (dict(D=[0.1] * 4 + [0.0]), "D"),
    (dict(W=[1.0] * 4), "W"),
    (dict(limits=[1.0, 2.0, 1.5, 1.5, -1.5]), "limits"),
    (dict(w_threshold=-1.0), "w_threshold"),
    (dict(damping=np.nan), "damping"),
    (dict(K=0.12), "K and D must be 1-D"),
])
def test_law_object_checks_its_gains_once(kwargs, name):
    args = dict(K=[K_PAPER] * 3, L_K=LK_PAPER, D=D_PAPER, L_D=LD_PAPER, W=1.0, limits=LIMITS,
                **SAFEGUARD)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        KinematicControlLaw(**args)
    with pytest.raises(ValueError, match="k_v"):
        SecondaryTask([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="theta_d"):
        SecondaryTask([0.0, np.inf], 1.0)
