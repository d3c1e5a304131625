"""The compensator's v_ref saturated at the firmware limits with anti-windup, and chi_hat
projected onto the set the model allows (ours): numbers worked out by hand from eqs.
(26)-(30), in both implementations of the block."""

import math

import numpy as np
import pytest

from drake_mm.common.law_blocks import (
    block_state,
    block_state_rate,
    default_context,
    set_block_state,
)
from drake_mm.control.laws.adaptation_bounds import (
    anti_windup,
    intersect_boxes,
    projected_chi_hat_dot,
    saturate,
)
from drake_mm.control.laws.platform_model import physical_parameter_box
from drake_mm.control.systems.dynamic_compensator import (
    make_dynamic_compensator,
    platform_com_offset,
)
from drake_mm.robot.kinematics import shared_kinematics
from drake_mm.schema import AdaptationBound, CompensatorParams

IMPLEMENTATIONS = ["python", "symbolic"]
LIMITS = np.array([1.2, 5.236, 1.5, 1.5, 1.5])      # the default robot's firmware limits
CHI = np.array([0.5, 0.3, 0.002, 1.0, 0.02, 1.0])
T5 = math.tanh(5.0)


@pytest.fixture(params=IMPLEMENTATIONS)
def impl(request):
    return request.param


def block(impl, chi, inputs, *, limits=LIMITS, physical=False, b=None, **kw):
    """The compensator with the default gains (H [33.4, 16.7], K_v 10, L_v [1, 2],
    gamma 2, Gamma 1e-3), its inputs fixed and its state ``chi``."""
    chi0 = kw.pop("chi0", chi)
    p = CompensatorParams(bound=AdaptationBound(physical=physical, factor=3.0), **kw)
    comp = make_dynamic_compensator(p, chi0, 3, impl, limits=limits, b=b)
    ctx = default_context(comp)
    for name, value in inputs.items():
        comp.GetInputPort(name).FixValue(ctx, value)
    set_block_state(comp, ctx, chi)
    return (comp.GetOutputPort("v_ref").Eval(ctx), comp.GetOutputPort("v_ref_demand").Eval(ctx),
            block_state_rate(comp, ctx))


# -- the laws, by hand ---------------------------------------------------------------------
def test_saturate_by_hand():
    np.testing.assert_array_equal(saturate([-2.0, 0.5, 1.6, 1.5], [1.2, 1.0, 1.5, 1.5]),
                                  [-1.2, 0.5, 1.5, 1.5])


def test_anti_windup_freezes_the_rows_parameters():
    f = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    lim = [1.2, 5.236]
    np.testing.assert_array_equal(anti_windup(f, [1.3, 0.0], lim), [0, 2, 0, 0, 5, 6])
    np.testing.assert_array_equal(anti_windup(f, [0.0, -5.3], lim), [1, 0, 3, 4, 0, 0])
    np.testing.assert_array_equal(anti_windup(f, [-1.3, 5.3], lim), np.zeros(6))
    np.testing.assert_array_equal(anti_windup(f, [1.2, -5.236], lim), f)   # on the limits


def test_u_saturated_omega_not(impl):
    """v_c = [1, 0.5, 2, -0.1, 0.05], v = [0.5, 0.5, 0...], v_c_dot = 0: u~ = 0.5, w~ = 0,
    sigma = [tanh 5, 2 tanh 0] = [tanh 5, 0]; Phi = [[tanh 5, 0, -0.25, 1, 0, 0],
    [0, 0, 0, 0, 0.5, 0.5]].  With chi = CHI: u demand = 0.5 tanh 5 - 0.25 * 0.002 + 1
    = 1.49995 > 1.2, omega demand = 0.5 * 0.02 + 0.5 * 1 = 0.51; the first joint asks
    2 > 1.5.  Eq. (30): Phi^T H v~ = 16.7 * row u = [16.7 tanh 5, 0, -4.175, 16.7, 0, 0],
    chi_dot = (that - 1e-3 CHI) / 2; u saturated: theta_1, theta_3, theta_4 frozen."""
    inputs = {"v_c": [1.0, 0.5, 2.0, -0.1, 0.05], "v_c_dot": np.zeros(5),
              "v": [0.5, 0.5, 0.0, 0.0, 0.0], "q": np.zeros(6)}
    demand_u = 0.5 * T5 - 0.25 * 0.002 + 1.0
    v_ref, demand, chi_dot = block(impl, CHI, inputs)
    np.testing.assert_allclose(demand, [demand_u, 0.51, 2.0, -0.1, 0.05], rtol=1e-12)
    np.testing.assert_allclose(v_ref, [1.2, 0.51, 1.5, -0.1, 0.05], rtol=1e-12)
    np.testing.assert_allclose(chi_dot, [0.0, -0.00015, 0.0, 0.0, -0.00001, -0.0005],
                               rtol=1e-12, atol=1e-16)
    # Without anti-windup: the paper's v_ref and eq. (30) as they are.
    v_ref, demand, chi_dot = block(impl, CHI, inputs, anti_windup=False)
    np.testing.assert_allclose(v_ref, [demand_u, 0.51, 2.0, -0.1, 0.05], rtol=1e-12)
    np.testing.assert_allclose(chi_dot, [8.35 * T5 - 0.00025, -0.00015, -2.087501,
                                         8.3495, -0.00001, -0.0005], rtol=1e-12)


def test_omega_saturated_u_not(impl):
    """v_c = [0.3, 6, 0, 0, 0], v = [0.3, 5, 0...]: u~ = 0, w~ = 1, sigma = [0, 2 tanh 5];
    Phi = [[0, 0, -30, 0.3, 0, 0], [0, 2 tanh 5, 0, 0, 1.5, 6]].  u demand = -30 * 0.002
    + 0.3 = 0.24; omega demand = 0.6 tanh 5 + 1.5 * 0.02 + 6 = 6.62995 > 5.236 (and
    negative: the mirror case).  Eq. (30): Phi^T H v~ = 16.7 * row omega = [0, 33.4 tanh 5,
    0, 0, 25.05, 100.2]; omega saturated: theta_2, theta_5, theta_6 frozen, theta_1,
    theta_3, theta_4 only leak: -1e-3 CHI / 2."""
    inputs = {"v_c": [0.3, 6.0, 0.0, 0.0, 0.0], "v_c_dot": np.zeros(5),
              "v": [0.3, 5.0, 0.0, 0.0, 0.0], "q": np.zeros(6)}
    v_ref, demand, chi_dot = block(impl, CHI, inputs)
    np.testing.assert_allclose(demand[:2], [0.24, 0.6 * T5 + 6.03], rtol=1e-12)
    np.testing.assert_allclose(v_ref, [0.24, 5.236, 0, 0, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(chi_dot, [-0.00025, 0.0, -0.000001, -0.0005, 0.0, 0.0],
                               rtol=1e-12, atol=1e-16)
    mirrored = {**inputs, "v_c": [0.3, -6.0, 0, 0, 0], "v": [0.3, -5.0, 0, 0, 0]}
    v_ref, demand, chi_dot = block(impl, CHI, mirrored)
    # Phi = [[0, 0, -30, 0.3, 0, 0], [0, -2 tanh 5, 0, 0, -1.5, -6]]: omega demand < -5.236.
    np.testing.assert_allclose(v_ref[:2], [0.24, -5.236], rtol=1e-12)
    np.testing.assert_allclose(chi_dot, [-0.00025, 0.0, -0.000001, -0.0005, 0.0, 0.0],
                               rtol=1e-12, atol=1e-16)


def _within_the_limits_case():
    """``(inputs, u_ref, w_ref, eq30)`` of the case below, by hand (its docstring)."""
    inputs = {"v_c": [0.4, -0.3, 0.2, -0.1, 0.05], "v_c_dot": [0.5, 0.2, 1, 1, 1],
              "v": [0.3, -0.1, 0.15, -0.12, 0.0], "q": np.zeros(6)}
    s1, s2 = 0.5 + math.tanh(1.0), 0.2 - 2 * math.tanh(1.0)
    u = s1 * 0.5 - 0.03 * 0.002 + 0.4 * 1.0
    w = s2 * 0.3 - 0.04 * 0.02 - 0.3 * 1.0
    eq30 = (np.array([3.34 * s1, -3.34 * s2, -0.03 * 3.34, 0.4 * 3.34, 0.04 * 3.34,
                      0.3 * 3.34]) - 1e-3 * CHI) / 2
    return inputs, u, w, eq30


def test_within_the_limits_nothing_changes(impl):
    """v_c = [0.4, -0.3, 0.2, -0.1, 0.05], v_c_dot = [0.5, 0.2, ...], v = [0.3, -0.1, ...]:
    u~ = 0.1, w~ = -0.2, sigma = [0.5 + tanh 1, 0.2 + 2 tanh(-1)]; Phi = [[s1, 0, -0.03,
    0.4, 0, 0], [0, s2, 0, 0, -0.04, -0.3]]; H v~ = [3.34, -3.34]."""
    inputs, u, w, eq30 = _within_the_limits_case()
    v_ref, demand, chi_dot = block(impl, CHI, inputs)
    np.testing.assert_allclose(v_ref, [u, w, 0.2, -0.1, 0.05], rtol=1e-12)
    np.testing.assert_allclose(demand, v_ref, rtol=1e-15)
    np.testing.assert_allclose(chi_dot, eq30, rtol=1e-12)


def test_modes_fixed_and_none_saturate_too(impl):
    inputs = {"v_c": [1.0, 0.5, 2.0, -0.1, 0.05], "v_c_dot": np.zeros(5),
              "v": [0.5, 0.5, 0.0, 0.0, 0.0], "q": np.zeros(6)}
    v_ref, demand, chi_dot = block(impl, CHI, inputs, mode="none")
    np.testing.assert_array_equal(demand, [1.0, 0.5, 2.0, -0.1, 0.05])
    np.testing.assert_array_equal(v_ref, [1.0, 0.5, 1.5, -0.1, 0.05])
    np.testing.assert_array_equal(chi_dot, np.zeros(6))
    v_ref, _, chi_dot = block(impl, CHI, inputs, mode="fixed")
    np.testing.assert_allclose(v_ref[:3], [1.2, 0.51, 1.5], rtol=1e-12)
    np.testing.assert_array_equal(chi_dot, np.zeros(6))


# -- the physical set ----------------------------------------------------------------------
CHI0 = np.array([0.3, 0.24, 0.0015, 0.6, 0.015, 0.9])
LOWER = np.array([0.1, 0.08, 0.0005, 0.2, 0.005, 0.3])       # |chi0| / 3
UPPER = np.array([0.9, 0.72, 0.0045, 1.8, 0.045, 2.7])       # 3 |chi0|


def test_physical_box_by_hand():
    lower, upper = physical_parameter_box(CHI0, 3.0, b=0.01)
    np.testing.assert_allclose(lower, LOWER)
    np.testing.assert_allclose(upper, UPPER)
    # b < 0: theta_3, theta_5 negative, the same magnitudes.
    neg = CHI0 * [1, 1, -1, 1, -1, 1]
    lower, upper = physical_parameter_box(neg, 3.0, b=-0.02)
    np.testing.assert_allclose(lower, [0.1, 0.08, -0.0045, 0.2, -0.045, 0.3])
    np.testing.assert_allclose(upper, [0.9, 0.72, -0.0005, 1.8, -0.005, 2.7])
    # b = 0: theta_3 and theta_5 of either sign, within 3 |chi0|.
    lower, upper = physical_parameter_box(CHI0, 3.0, b=0.0)
    np.testing.assert_allclose(lower[[2, 4]], [-0.0045, -0.045])
    np.testing.assert_allclose(upper[[2, 4]], [0.0045, 0.045])
    # No b: the signs of chi0 (what the chi_hat figure draws).
    np.testing.assert_allclose(physical_parameter_box(neg, 3.0)[0][[2, 4]], [-0.0045, -0.045])
    for chi0, b, match in ((CHI0, -0.01, "theta_3 = 0.0015: .* needs < 0"),
                           (CHI0 * [1, -1, 1, 1, 1, 1], 0.01, "theta_2 = -0.24: .* needs > 0"),
                           (CHI0 * [1, 1, 1, 1, 0, 1], 0.01, "theta_5 = 0: .* needs > 0")):
        with pytest.raises(ValueError, match=match):
            physical_parameter_box(chi0, 3.0, b=b)
    with pytest.raises(ValueError, match="factor"):
        physical_parameter_box(CHI0, 1.0, b=0.01)


def test_projection_on_and_off_each_face():
    """f = +-1 on every parameter at points inside, on each face and beyond it."""
    lower, upper = physical_parameter_box(CHI0, 3.0, b=0.01)
    np.testing.assert_allclose(lower, LOWER)   # the faces (to round-off: exactly these)
    np.testing.assert_allclose(upper, UPPER)
    inside = (LOWER + UPPER) / 2
    up = np.ones(6)
    for k in range(6):
        for point, f, kept in (
                (upper[k], +1.0, 0.0), (upper[k], -1.0, -1.0),       # on the upper face
                (lower[k], -1.0, 0.0), (lower[k], +1.0, +1.0),       # on the lower face
                (UPPER[k] * 1.5, +1.0, 0.0), (UPPER[k] * 1.5, -1.0, -1.0),   # beyond it
                (-LOWER[k], -1.0, 0.0), (-LOWER[k], +1.0, +1.0),     # the other sign
                (inside[k], +1.0, +1.0), (inside[k], -1.0, -1.0)):   # inside
            chi = inside.copy()
            chi[k] = point
            rate = up.copy()
            rate[k] = f
            expected = up.copy()
            expected[k] = kept
            np.testing.assert_array_equal(projected_chi_hat_dot(rate, chi, lower, upper),
                                          expected, err_msg=f"theta_{k + 1} at {point}, {f}")


def test_intersection_with_the_box_around_chi0():
    # relative 2 on theta_1, theta_2: [-chi0, 3 chi0]; with the physical set: [chi0/3, 3 chi0].
    bound = AdaptationBound(mode="projection", relative=2.0, parameters=[1, 2], factor=3.0)
    lower, upper = bound.projection_box(CHI0, b=0.01)
    np.testing.assert_allclose(lower, LOWER)
    np.testing.assert_allclose(upper, UPPER)
    lower, upper = AdaptationBound(mode="projection", relative=0.5,
                                   factor=3.0).projection_box(CHI0, 0.01)
    np.testing.assert_allclose(lower, np.maximum(LOWER, 0.5 * CHI0))
    np.testing.assert_allclose(upper, np.minimum(UPPER, 1.5 * CHI0))
    assert AdaptationBound(physical=False).projection_box(CHI0) is None
    assert intersect_boxes(None, None) is None
    with pytest.raises(ValueError, match="do not intersect"):
        intersect_boxes(([0.0], [1.0]), ([2.0], [3.0]))
    with pytest.raises(ValueError, match=r"compensator.bound.factor = 0.5: must be > 1"):
        AdaptationBound(factor=0.5).validate()


def test_block_projects_onto_the_physical_set(impl):
    """The blocked case: v = 0, v_c = [0.1, 0, ...], v_c_dot = 0, the default gains:
    u~ = 0.1, sigma = [tanh 1, 0], Phi^T H v~ = [3.34 tanh 1, 0, 0, 0.334, 0, 0]; eq. (30)
    = (that - 1e-3 chi) / 2.  chi: theta_1 on its upper face (eq. 30 > 0: held), theta_2
    on its lower face (leaking down: held), theta_3 inside, theta_4 on its lower face
    (going up: eq. 30), theta_5 on its upper face (leaking down: eq. 30), theta_6 a state
    0.05 below its lower face 0.3 (a step past it): the estimate is 0.3 (leaking down:
    held), and the state returns at (0.3 - 0.25) / RETURN_TIME = 0.05 / 0.05 = 1 per s.
    (The faces 3 * 0.3 and 0.24 / 3 are 0.9 and 0.08 to round-off: atol.)"""
    chi = np.array([0.9, 0.08, 0.002, 0.2, 0.045, 0.25])
    inputs = {"v_c": [0.1, 0, 0, 0, 0], "v_c_dot": np.zeros(5), "v": np.zeros(5),
              "q": np.zeros(6)}
    v_ref, _, chi_dot = block(impl, chi, inputs, physical=True, b=0.01, chi0=CHI0)
    np.testing.assert_allclose(chi_dot, [0.0, 0.0, -1e-6, (0.334 - 2e-4) / 2, -2.25e-5, 1.0],
                               rtol=1e-12, atol=1e-13)
    # v_ref = Phi chi_hat with the estimate's theta_6 = 0.3 (it multiplies omega_c = 0):
    # [0.9 tanh 1 + 0.1 * 0.2, 0].
    np.testing.assert_allclose(v_ref[:2], [0.9 * math.tanh(1.0) + 0.02, 0.0], atol=1e-13)
    # With the physical set off: eq. (30) on every parameter.
    _, _, chi_dot = block(impl, chi, inputs, chi0=CHI0)
    np.testing.assert_allclose(chi_dot, [(3.34 * math.tanh(1.0) - 9e-4) / 2, -4e-5, -1e-6,
                                         (0.334 - 2e-4) / 2, -2.25e-5, -1.25e-4], rtol=1e-12)


def test_b_of_the_default_robot_by_hand():
    """The URDF's masses (platform 21.5 kg at x = 0, wheels 4 x 1.2 kg at x = +-0.135,
    arm base 0.4 and turret 0.45 kg at the mount x = 0.1, upper arm 0.35 kg at 0.1025 m
    along it, forearm 0.25 kg at 0.090 m along it from the elbow 0.205 m out, the end
    effector 0.1 kg at 0.2 m) with the arm at theta_d = [0, 0.6065, -1.2346]: the upper
    arm at 0.6065 rad up, the forearm at 0.6065 - 1.2346 = -0.6281 rad."""
    c2, c23 = math.cos(0.6065), math.cos(0.6065 - 1.2346)
    elbow = 0.1 + 0.205 * c2
    moment = (0.85 * 0.1 + 0.35 * (0.1 + 0.1025 * c2) + 0.25 * (elbow + 0.090 * c23)
              + 0.1 * (elbow + 0.2 * c23))
    b = moment / (21.5 + 4 * 1.2 + 0.4 + 0.45 + 0.35 + 0.25 + 0.1)
    assert b == pytest.approx(0.009975, abs=1e-6)
    kin = shared_kinematics()
    assert platform_com_offset(kin, [0.0, 0.6065, -1.2346]) == pytest.approx(b, rel=1e-9)
    # The arm turned back (point stabilisation's theta_1d = pi): x of the arm's links
    # mirrored about the mount.
    back = (0.85 * 0.1 + 0.35 * (0.1 - 0.1025 * c2) + 0.25 * (0.2 - elbow - 0.090 * c23)
            + 0.1 * (0.2 - elbow - 0.2 * c23)) / 27.85
    assert platform_com_offset(kin, [math.pi, 0.6065, -1.2346]) == pytest.approx(back,
                                                                                 rel=1e-9)
    assert back > 0   # still ahead of the axle: theta_3, theta_5 > 0 in both


def test_the_estimate_is_the_state_clipped_to_the_box(impl):
    from drake_mm.control.laws.adaptation_bounds import clip_to_box

    np.testing.assert_array_equal(clip_to_box([0.0, 0.5, 3.0], [0.1, 0.1, -np.inf],
                                              [0.9, 0.9, np.inf]), [0.1, 0.5, 3.0])
    p = CompensatorParams(bound=AdaptationBound(factor=3.0))   # the physical set
    comp = make_dynamic_compensator(p, CHI0, 3, impl, limits=LIMITS, b=0.01)
    ctx = default_context(comp)
    for name, n in (("v_c", 5), ("v_c_dot", 5), ("v", 5), ("q", 6)):
        comp.GetInputPort(name).FixValue(ctx, np.zeros(n))
    state = np.array([0.95, 0.5, -0.001, 1.0, 0.01, 0.25])    # theta_1, _3, _6 outside
    set_block_state(comp, ctx, state)
    np.testing.assert_allclose(comp.GetOutputPort("chi_hat").Eval(ctx),
                               [0.9, 0.5, 0.0005, 1.0, 0.01, 0.3], rtol=1e-12)


# -- composite adaptation (ours): the prediction-error term ---------------------------------
Z = np.array([0.2, 0.1, 0.04, 0.03, 0.5, 0.2])     # [L u, L w, L w^2, L uw, L u_ref, L w_ref]


def test_prediction_error_term_by_hand():
    """tau = 0.2, v = [0.3, 0.15], sent v_ref = [0.6, 0.25]: z_dot = ([0.3, 0.15, 0.0225,
    0.045, 0.6, 0.25] - Z) / 0.2; Y_f = [[(0.3 - 0.2)/0.2, 0, -0.04, 0.2, 0, 0], [0, (0.15 -
    0.1)/0.2, 0, 0, 0.03, 0.1]]; with CHI0: e = [0.15 - 0.00006 + 0.12 - 0.5, 0.06 +
    0.00045 + 0.09 - 0.2] = [-0.23006, -0.04955]."""
    from drake_mm.control.laws.compensation import PlatformCompensationLaw
    from drake_mm.control.laws.composite_adaptation import (
        filtered_model_regressor,
        prediction_error,
        prediction_filter_derivative,
    )

    v, sent = np.array([0.3, 0.15, 0, 0, 0]), np.array([0.6, 0.25, 0, 0, 0])
    np.testing.assert_allclose(prediction_filter_derivative(Z, v, sent, 0.2),
                               [0.5, 0.25, -0.0875, 0.075, 0.5, 0.25])
    Y_f = filtered_model_regressor(Z, v, 0.2)
    np.testing.assert_allclose(Y_f, [[0.5, 0, -0.04, 0.2, 0, 0], [0, 0.25, 0, 0, 0.03, 0.1]])
    e = prediction_error(Y_f, CHI0, Z)
    np.testing.assert_allclose(e, [-0.23006, -0.04955], rtol=1e-12)
    # -gamma^-1 Y_f^T K_e e with K_e = [33.4, 16.7], gamma = 2: K_e e = [-7.684004,
    # -0.8274850], Y_f^T K_e e = [-3.842002, -0.20687125, 0.30736016, -1.5368008,
    # -0.02482455, -0.0827485].
    law = PlatformCompensationLaw([33.4, 16.7], 10, [1, 2], 2, 1e-3,
                                  prediction=([33.4, 16.7], 0.2))
    np.testing.assert_allclose(law.prediction_term(Z, v, CHI0),
                               [1.921001, 0.103435625, -0.15368008, 0.7684004, 0.012412275,
                                0.04137425], rtol=1e-12)


def test_prediction_error_is_zero_at_the_true_chi_on_the_model():
    """u(t), omega(t) given, v_ref(t) from eq. (3) with chi; the filters integrated (from
    rest, RK45 to 1e-11) over 3 s: e = Y_f chi - L v_ref vanishes at chi, and is
    Y_f (chi_hat - chi) at another chi_hat."""
    from scipy.integrate import solve_ivp

    from drake_mm.control.laws.composite_adaptation import (
        filtered_model_regressor,
        prediction_error,
        prediction_filter_derivative,
    )

    chi = np.array([0.25, 0.2, 0.0011, 1.0, 0.013, 1.0])
    tau = 0.2

    def v_and_ref(t):   # at rest at t = 0 (u, w and their rates zero there)
        u, du = 0.3 * np.sin(t) ** 2, 0.6 * np.sin(t) * np.cos(t)
        w, dw = 0.5 * np.sin(1.7 * t) ** 2, 1.7 * np.sin(1.7 * t) * np.cos(1.7 * t)
        ref = [chi[0] * du - chi[2] * w * w + chi[3] * u,
               chi[1] * dw + chi[4] * u * w + chi[5] * w]
        return np.array([u, w]), np.array(ref)

    sol = solve_ivp(lambda t, z: prediction_filter_derivative(z, *v_and_ref(t), tau),
                    (0.0, 3.0), np.zeros(6), rtol=1e-11, atol=1e-13)
    z = sol.y[:, -1]
    v, _ = v_and_ref(3.0)
    Y_f = filtered_model_regressor(z, v, tau)
    np.testing.assert_allclose(prediction_error(Y_f, chi, z), [0.0, 0.0], atol=1e-9)
    other = chi * [1.3, 0.8, 2.0, 1.1, 0.5, 0.9]
    np.testing.assert_allclose(prediction_error(Y_f, other, z), Y_f @ (other - chi),
                               atol=1e-9)


def test_composite_block_by_hand(impl):
    """The within-the-limits inputs of test_within_the_limits_nothing_changes, the
    filters at Z: chi_dot = eq. (30) + the prediction term with v = [0.3, -0.1]: Y_f =
    [[0.5, 0, -0.04, 0.2, 0, 0], [0, -1, 0, 0, 0.03, 0.1]], e = Y_f CHI - [0.5, 0.2] =
    [0.25 - 0.00008 + 0.2 - 0.5, -0.3 + 0.0006 + 0.1 - 0.2] = [-0.05008, -0.3994], K_e e =
    [-1.672672, -6.66998]; z_dot = ([0.3, -0.1, 0.01, -0.03, u_ref, w_ref] - Z) / 0.2."""
    from drake_mm.schema import CompositeAdaptation

    inputs, u, w, eq30 = _within_the_limits_case()
    term = -np.array([0.5 * -1.672672, -1.0 * -6.66998, -0.04 * -1.672672,
                      0.2 * -1.672672, 0.03 * -6.66998, 0.1 * -6.66998]) / 2
    p = CompensatorParams(bound=AdaptationBound(physical=False),
                          composite=CompositeAdaptation(enabled=True, K_e=[33.4, 16.7],
                                                        tau=0.2))
    comp = make_dynamic_compensator(p, CHI, 3, impl, limits=LIMITS)
    ctx = default_context(comp)
    np.testing.assert_array_equal(block_state(comp, ctx),
                                  np.concatenate([CHI, np.zeros(6)]))   # filters at rest
    for name, value in inputs.items():
        comp.GetInputPort(name).FixValue(ctx, value)
    set_block_state(comp, ctx, np.concatenate([CHI, Z]))
    x_dot = block_state_rate(comp, ctx)
    np.testing.assert_allclose(x_dot[:6], eq30 + term, rtol=1e-12)
    np.testing.assert_allclose(x_dot[6:], (np.array([0.3, -0.1, 0.01, -0.03, u, w]) - Z)
                               / 0.2, rtol=1e-12)
    np.testing.assert_allclose(comp.GetOutputPort("v_ref").Eval(ctx)[:2], [u, w], rtol=1e-12)
    np.testing.assert_array_equal(comp.GetOutputPort("chi_hat").Eval(ctx), CHI)


def test_composite_term_is_not_frozen_and_filters_what_the_robot_received(impl):
    """The u-saturated inputs of test_u_saturated_omega_not, the filters at Z: the
    eq. (30) part frozen on the u row ([0, -0.00015, 0, 0, -0.00001, -0.0005]), the
    prediction term not: v = [0.5, 0.5], Y_f = [[1.5, 0, -0.04, 0.2, 0, 0], [0, 2, 0, 0,
    0.03, 0.1]], e = [0.75 - 0.00008 + 0.2 - 0.5, 0.6 + 0.0006 + 0.1 - 0.2] = [0.44992,
    0.5006], K_e e = [15.027328, 8.36002]; the filter of u_ref sees 1.2 (saturated)."""
    from drake_mm.schema import CompositeAdaptation

    inputs = {"v_c": [1.0, 0.5, 2.0, -0.1, 0.05], "v_c_dot": np.zeros(5),
              "v": [0.5, 0.5, 0.0, 0.0, 0.0], "q": np.zeros(6)}
    p = CompensatorParams(bound=AdaptationBound(physical=False),
                          composite=CompositeAdaptation(enabled=True))
    comp = make_dynamic_compensator(p, CHI, 3, impl, limits=LIMITS)
    ctx = default_context(comp)
    for name, value in inputs.items():
        comp.GetInputPort(name).FixValue(ctx, value)
    set_block_state(comp, ctx, np.concatenate([CHI, Z]))
    x_dot = block_state_rate(comp, ctx)
    term = -np.array([1.5 * 15.027328, 2.0 * 8.36002, -0.04 * 15.027328, 0.2 * 15.027328,
                      0.03 * 8.36002, 0.1 * 8.36002]) / 2
    np.testing.assert_allclose(x_dot[:6], np.array([0.0, -0.00015, 0.0, 0.0, -0.00001,
                                                    -0.0005]) + term, rtol=1e-12)
    np.testing.assert_allclose(x_dot[6:], (np.array([0.5, 0.5, 0.25, 0.25, 1.2, 0.51]) - Z)
                               / 0.2, rtol=1e-12)
