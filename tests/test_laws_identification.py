"""Tests of drake_mm.control.laws.identification."""

import numpy as np
import pytest
from oracles import platform_model_derivative  # the true platform, model (3)
from scipy.integrate import solve_ivp

from drake_mm.control.laws.identification import (
    excitation_signal,
    identify_platform_chi,
)

# theta_3, theta_5 chosen larger than the published Pioneer values so that
# they are identifiable with a 2 % relative tolerance
CHI_TRUE = np.array([0.3, 0.25, 0.05, 0.95, 0.08, 1.05])
CHI_PAPER = np.array([0.2604, 0.2509, -0.0005, 0.9965, 0.0026, 1.0768])


def _simulate(chi, seed, T=60.0, fs=1000.0):
    t = np.arange(0.0, T + 0.5 / fs, 1.0 / fs)
    sol = solve_ivp(
        lambda tt, v: platform_model_derivative(v, excitation_signal(tt, seed), chi),
        (0.0, t[-1]), np.zeros(2), t_eval=t, method="DOP853", rtol=1e-10, atol=1e-12,
        max_step=0.05,
    )
    assert sol.success
    return t, sol.y.T, excitation_signal(t, seed)


def test_excitation_signal_bounds_and_determinism():
    t = np.linspace(0.0, 300.0, 30001)
    a = excitation_signal(t, 3)
    assert a.shape == (t.size, 2)
    assert np.all(np.abs(a[:, 0]) <= 0.8 + 1e-12)
    assert np.all(np.abs(a[:, 1]) <= 1.5 + 1e-12)
    np.testing.assert_allclose(a[0], 0.0, atol=1e-15)  # starts from rest
    # rich: both channels use a good part of their range and are not correlated
    assert np.std(a[:, 0]) > 0.15 and np.std(a[:, 1]) > 0.3
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.3
    # point-wise evaluation equals vector evaluation
    np.testing.assert_allclose(excitation_signal(t[1234], 3), a[1234], atol=1e-14)
    assert not np.allclose(excitation_signal(t, 4), a)
    # continuous (raised-cosine transitions): the slope never exceeds the bound
    # amp * (step_fraction * 2 * pi / (2 ramp_time) + (1 - step_fraction) * 2 pi f_max / 2)
    slope_bound = np.array([0.8, 1.5]) * (0.6 * np.pi / 0.3 + 0.4 * np.pi * 1.5)
    slope = np.max(np.abs(np.diff(a, axis=0)), axis=0) / (t[1] - t[0])
    assert np.all(slope <= slope_bound)


def test_identify_known_chi_within_2_percent():
    t, v, v_ref = _simulate(CHI_TRUE, seed=7)
    res = identify_platform_chi(t, v, v_ref)
    # every entry of CHI_TRUE has magnitude >= 0.05: relative tolerance
    np.testing.assert_allclose(res.chi, CHI_TRUE, rtol=0.02)
    assert res.chi.shape == (6,)
    assert res.residual_per_channel.shape == (2,)
    assert res.rms_residual < 1e-3  # noiseless data: residual from the derivative estimate only


def test_identify_paper_chi_and_noise():
    """Published Pioneer values; theta_3 = -0.0005 and theta_5 = 0.0026 are tiny,
    so a relative tolerance is meaningless for them: they are checked with an
    absolute tolerance of 2e-3 (2 % of the O(0.1-1) parameters), the others
    relatively.  Measurement noise of 2 mm/s and 4 mrad/s is added to v."""
    t, v, v_ref = _simulate(CHI_PAPER, seed=11)
    rng = np.random.default_rng(0)
    v_noisy = v + rng.normal(0.0, [0.002, 0.004], size=v.shape)
    res = identify_platform_chi(t, v_noisy, v_ref, smoothing=0.1)
    big = np.abs(CHI_PAPER) >= 0.05
    np.testing.assert_allclose(res.chi[big], CHI_PAPER[big], rtol=0.02)
    np.testing.assert_allclose(res.chi[~big], CHI_PAPER[~big], atol=2e-3)


def test_bad_arguments():
    t = np.linspace(0, 1, 101)
    v = np.zeros((101, 2))
    with pytest.raises(ValueError, match="^v "):
        identify_platform_chi(t, np.zeros((100, 2)), v)
    with pytest.raises(ValueError, match="^v_ref "):
        identify_platform_chi(t, v, np.zeros((101, 1)))
    with pytest.raises(ValueError, match="^t "):
        identify_platform_chi(t[::-1], v, v)
    with pytest.raises(ValueError, match="^t "):
        identify_platform_chi(np.r_[t[:50], t[50:] + 0.001], v, v)
    with pytest.raises(ValueError, match="^smoothing "):
        identify_platform_chi(t, v, v, smoothing=0.0)
    with pytest.raises(ValueError, match="^ramp_time "):
        excitation_signal(t, 0, ramp_time=0.0)
