"""The dead zone of the update law (ours, off by default) and the chi_hat settling
metrics: numbers worked out by hand from eqs. (26)-(30), in both implementations of
the compensator block."""

import math

import numpy as np
import pytest

from drake_mm.analysis.metrics import chi_hat_settling
from drake_mm.control.laws.adaptation_bounds import dead_zone
from drake_mm.schema import CompensatorParams
from test_compensator_limits import CHI, _within_the_limits_case, block, impl  # noqa: F401


def test_dead_zone_by_hand():
    np.testing.assert_allclose(dead_zone([0.003, -0.0005, -0.004, 0.0], [0.001] * 4),
                               [0.002, 0.0, -0.003, 0.0], atol=1e-15)
    np.testing.assert_array_equal(dead_zone([0.3, -0.2], [0.0, 0.0]), [0.3, -0.2])
    with pytest.raises(ValueError, match="delta"):
        dead_zone([0.1, 0.2], [0.1, -0.1])


def test_dead_zone_of_symbolic_signals():
    from pydrake.symbolic import Variable

    x = [Variable("u"), Variable("w")]
    out = dead_zone(np.array(x, dtype=object), [0.04, 0.05])
    for values, want in (((0.1, -0.2), (0.06, -0.15)), ((0.03, 0.049), (0.0, 0.0)),
                         ((-0.05, 0.06), (-0.01, 0.01))):
        env = {x[0]: values[0], x[1]: values[1]}
        np.testing.assert_allclose([e.Evaluate(env) for e in out], want, atol=1e-15)


def test_block_adapts_on_the_error_beyond_the_zone(impl):  # noqa: F811
    """The within-the-limits case (u~ = 0.1, w~ = -0.2) with a zone [0.04, 0.05]: eq. (30)
    sees [0.06, -0.15], H times it [2.004, -2.505]; sigma and v_ref are unchanged."""
    inputs, u, w, _ = _within_the_limits_case()
    s1, s2 = 0.5 + math.tanh(1.0), 0.2 - 2 * math.tanh(1.0)
    hu, hw = 33.4 * 0.06, 16.7 * -0.15
    want = (np.array([hu * s1, hw * s2, -0.03 * hu, 0.4 * hu, -0.04 * hw, -0.3 * hw])
            - 1e-3 * CHI) / 2
    v_ref, _, chi_dot = block(impl, CHI, inputs, dead_zone=[0.04, 0.05])
    np.testing.assert_allclose(v_ref[:2], [u, w], rtol=1e-12)
    np.testing.assert_allclose(chi_dot, want, rtol=1e-12)


def test_inside_the_zone_only_the_leakage_acts(impl):  # noqa: F811
    inputs, _, _, _ = _within_the_limits_case()
    _, _, chi_dot = block(impl, CHI, inputs, dead_zone=[0.2, 0.3])
    np.testing.assert_allclose(chi_dot, -1e-3 * CHI / 2, rtol=1e-12)


def test_dead_zone_field_is_checked():
    with pytest.raises(ValueError, match=r"compensator\.dead_zone"):
        CompensatorParams(dead_zone=[0.01, -0.01]).validate()
    with pytest.raises(ValueError, match=r"compensator\.dead_zone"):
        CompensatorParams(dead_zone=[0.01]).validate()


def test_settling_metrics_by_hand():
    """Ten samples, the last 10 % from sample 9: theta_1 goes 1 .. 1.1 over the last two
    (range 0.1 / 1.1), theta_2 is constant, theta_3 crosses zero once."""
    chi = np.ones((11, 3))
    chi[9:, 0] = [1.05, 1.1]
    chi[:, 2] = np.linspace(0.5, 1.5, 11)
    chi[4, 2] = -0.01
    m = chi_hat_settling(chi, 9)
    np.testing.assert_allclose(m["chi_hat_range_last_10pct"], [0.05 / 1.1, 0.0, 0.1 / 1.5])
    assert m["chi_hat_worst_range_last_10pct"] == pytest.approx(0.1 / 1.5)
    assert m["chi_hat_sign_changes"] == 1
