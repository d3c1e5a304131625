"""Least-squares identification of the platform dynamic parameters ``chi``.

Model (3) of the platform is linear in ``chi = [theta_1 .. theta_6]``::

    u_ref     = theta_1 u' - theta_3 omega^2 + theta_4 u
    omega_ref = theta_2 omega' + theta_5 u omega + theta_6 omega

i.e. ``v_ref = Phi(v, v, v') chi`` with the regressor of
:func:`drake_mm.control.laws.compensation.platform_regressor` evaluated with
``v_c = v`` and ``sigma = v'``.  Stacking both rows over all samples gives an
over-determined linear system solved by least squares.

The accelerations are obtained with a Savitzky-Golay smoothing differentiator
(:func:`scipy.signal.savgol_filter`, cubic, zero phase), not by naive finite
differences, so moderate measurement noise is tolerated.  The velocities in the
regressor are passed through the same (order-0) filter so that both share the
same smoothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.signal import savgol_filter

from .compensation import platform_regressor

__all__ = [
    "PlatformIdentification",
    "identify_platform_chi",
    "excitation_signal",
]


class PlatformIdentification(NamedTuple):
    """Result of :func:`identify_platform_chi`.

    Attributes
    ----------
    chi : ndarray, shape (6,)
        Identified ``[theta_1, ..., theta_6]``.
    rms_residual : float
        RMS of ``Phi chi - v_ref`` over both channels and all samples (units
        of ``v_ref``: m/s for u, rad/s for omega).
    residual_per_channel : ndarray, shape (2,)
        RMS residual of the ``u`` and ``omega`` channels.
    """

    chi: np.ndarray
    rms_residual: float
    residual_per_channel: np.ndarray


def identify_platform_chi(t, v, v_ref, smoothing=0.05, polyorder=3):
    """Identify ``chi`` of the platform model (3) from sampled responses.

    Parameters
    ----------
    t : array_like, shape (N,)
        Uniformly spaced sample times (s).
    v : array_like, shape (N, >= 2)
        Measured velocities; columns 0, 1 are ``u`` (m/s) and ``omega``
        (rad/s).
    v_ref : array_like, shape (N, >= 2)
        Velocity references applied to the robot (same column order).
    smoothing : float, optional
        Length (s) of the Savitzky-Golay window used to estimate ``v'``
        (default 0.05 s; rounded to an odd number of samples, at least
        ``polyorder + 2``).  Longer windows reject more noise but smear fast
        transients.
    polyorder : int, optional
        Polynomial order of the Savitzky-Golay filter (default 3).

    Returns
    -------
    PlatformIdentification
        ``(chi, rms_residual, residual_per_channel)``.

    Raises
    ------
    ValueError
        On bad shapes, non-uniform / non-increasing ``t``, or too few samples.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(v, dtype=float)
    v_ref = np.asarray(v_ref, dtype=float)
    if t.ndim != 1 or t.shape[0] < 3:
        raise ValueError(f"t must be a 1-D array of at least 3 samples, got shape {t.shape}")
    N = t.shape[0]
    if v.ndim != 2 or v.shape[0] != N or v.shape[1] < 2:
        raise ValueError(f"v must have shape ({N}, >= 2), got shape {v.shape}")
    if v_ref.ndim != 2 or v_ref.shape[0] != N or v_ref.shape[1] < 2:
        raise ValueError(f"v_ref must have shape ({N}, >= 2), got shape {v_ref.shape}")
    dt_all = np.diff(t)
    dt = float(np.mean(dt_all))
    if not dt > 0.0 or np.max(np.abs(dt_all - dt)) > 1e-6 * dt:
        raise ValueError("t must be strictly increasing and uniformly sampled")
    if int(polyorder) != polyorder or polyorder < 1:
        raise ValueError(f"polyorder must be an integer >= 1, got {polyorder!r}")
    polyorder = int(polyorder)
    smoothing = float(smoothing)
    if not smoothing > 0.0:
        raise ValueError(f"smoothing must be positive, got {smoothing!r}")

    window = max(int(round(smoothing / dt)), polyorder + 2)
    if window % 2 == 0:
        window += 1  # Savitzky-Golay needs an odd window
    if window > N:
        raise ValueError(f"smoothing window of {window} samples is longer than the {N} samples")

    vp = v[:, :2]
    v_s = savgol_filter(vp, window, polyorder, deriv=0, axis=0, mode="interp")
    v_dot = savgol_filter(vp, window, polyorder, deriv=1, delta=dt, axis=0, mode="interp")

    # The compensator's regressor Phi(v, v_c = v, sigma = v') at every sample, rows
    # stacked: [u rows; omega rows]
    Phi = np.array([platform_regressor(v_s[k], v_s[k], v_dot[k]) for k in range(N)])
    A = np.concatenate([Phi[:, 0, :], Phi[:, 1, :]])
    b = np.concatenate([v_ref[:, 0], v_ref[:, 1]])
    chi, *_ = np.linalg.lstsq(A, b, rcond=None)

    res = (A @ chi - b).reshape(2, N)
    per_channel = np.sqrt(np.mean(res * res, axis=1))
    rms = float(np.sqrt(np.mean(res * res)))
    return PlatformIdentification(chi=chi, rms_residual=rms, residual_per_channel=per_channel)


def excitation_signal(
    t,
    seed,
    u_max=0.8,
    w_max=1.5,
    step_period=1.5,
    ramp_time=0.3,
    step_fraction=0.6,
    n_sines=6,
    f_min=0.05,
    f_max=1.5,
    n_steps=512,
):
    """Rich random-step + multisine velocity reference for identification.

    Each channel is ``amp * (step_fraction * s(t) + (1 - step_fraction) * m(t))``
    where ``s`` is a piecewise-constant random level in [-1, 1] changing every
    ``step_period`` seconds with a raised-cosine transition of ``ramp_time``
    (so ``v_ref`` is continuously differentiable and ``v'`` continuous), and
    ``m`` is a sum of ``n_sines`` sines of random frequency in
    ``[f_min, f_max]`` Hz and random phase, normalised to ``|m| <= 1``.
    Hence ``|u_ref| <= u_max`` and ``|omega_ref| <= w_max``.  The signal is a
    deterministic function of ``(t, seed)`` (it can be evaluated point-wise
    inside an ODE solver) and repeats after ``n_steps * step_period`` seconds.

    Parameters
    ----------
    t : float or array_like, shape (N,)
        Time(s), ``>= 0``.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    u_max, w_max : float, optional
        Amplitudes of the linear (m/s) and angular (rad/s) references.
    step_period, ramp_time : float, optional
        Hold time of each random level and duration of its transition (s),
        ``0 < ramp_time <= step_period``.
    step_fraction : float, optional
        Share of the random steps in the amplitude, in [0, 1].
    n_sines : int, optional
        Number of sines per channel.
    f_min, f_max : float, optional
        Frequency band of the sines (Hz).
    n_steps : int, optional
        Number of random levels before the sequence repeats.

    Returns
    -------
    v_ref : ndarray, shape (2,) for scalar ``t`` or (N, 2)
        Columns ``[u_ref, omega_ref]``.
    """
    if not 0.0 < ramp_time <= step_period:
        raise ValueError(f"ramp_time must be in (0, step_period], got {ramp_time!r}")
    if not 0.0 <= step_fraction <= 1.0:
        raise ValueError(f"step_fraction must be in [0, 1], got {step_fraction!r}")
    if u_max <= 0.0 or w_max <= 0.0:
        raise ValueError(f"u_max and w_max must be positive, got {u_max!r}, {w_max!r}")
    rng = np.random.default_rng(seed)
    levels = rng.uniform(-1.0, 1.0, size=(n_steps, 2))
    levels[0] = 0.0  # start from rest
    freqs = rng.uniform(f_min, f_max, size=(n_sines, 2))
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(n_sines, 2))

    t_arr = np.asarray(t, dtype=float)
    scalar = t_arr.ndim == 0
    tt = np.atleast_1d(t_arr)[:, None, None]  # (N, 1, 1)

    k = np.floor(tt[:, 0, 0] / step_period).astype(int)
    tau = tt[:, 0, 0] - k * step_period
    prev = levels[(k - 1) % n_steps]
    cur = levels[k % n_steps]
    blend = np.where(tau < ramp_time, 0.5 * (1.0 - np.cos(np.pi * tau / ramp_time)), 1.0)
    blend = np.where(k == 0, 1.0, blend)  # level 0 is 0: no transition at t = 0
    steps = prev + (cur - prev) * blend[:, None]  # (N, 2)

    # multisine, zero at t = 0 (sin(2 pi f t + phi) - sin(phi)) / (2 n_sines)
    sines = (np.sin(2.0 * np.pi * freqs * tt + phases) - np.sin(phases)).sum(axis=1) / (2.0 * n_sines)

    out = (step_fraction * steps + (1.0 - step_fraction) * sines) * np.array([u_max, w_max])
    return out[0] if scalar else out
