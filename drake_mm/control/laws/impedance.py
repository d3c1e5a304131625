"""Obstacle-avoidance velocities through a mechanical impedance (eqs. 10, 11).

The fictitious repulsion "forces"

    f_u     = k_uobs (r - d) (pi/2 - |alpha|)
    f_omega = k_wobs (r - d) sign(alpha) (pi/2 - |alpha|),   sign(0) = +1

act inside the interaction zone ``d < r`` and are filtered by the inverse of
the mechanical impedance ``Z = I p^2 + B p + K`` (``p = d/dt``), so that the
output ``y = Z^-1 f`` of each channel obeys

    I y'' + B y' + K y = f.

``u_obs = Z^-1 f_u`` and ``omega_obs = Z^-1 f_omega`` are then used in the
secondary task ``v0`` of eq. (12).  Both channels share the scalars I, B, K.
The filter state is ``x = [y_u, y_u_dot, y_w, y_w_dot]``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "obstacle_force",
    "impedance_derivatives",
    "impedance_output",
    "impedance_step_response",
]


def _positive(name, value):
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and strictly positive, got {value!r}")
    return value


def _vector(name, value, size):
    a = np.asarray(value, dtype=float)
    if a.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {a.shape}: {value!r}")
    return a


def obstacle_force(d, alpha, r, k_uobs, k_wobs):
    """Repulsion inputs of the impedance filter (arguments of Z^-1 in eqs. 10, 11).

    Parameters
    ----------
    d : float
        Distance to the closest obstacle (m), ``>= 0``; ``inf`` means no
        obstacle detected.
    alpha : float
        Incidence angle of the obstacle (rad), measured from the platform's
        heading.  ``sign(alpha)`` chooses the side of the avoidance, with
        ``sign(0) = +1``.  The paper uses ``|alpha| <= pi/2`` (obstacles in
        front); the formula is applied as written otherwise.
    r : float
        Radius of the interaction zone (m), ``> 0``.
    k_uobs, k_wobs : float
        Positive adjustment gains.

    Returns
    -------
    f : ndarray, shape (2,)
        ``[f_u, f_w]``; zero when ``d >= r`` (outside the interaction zone).
    """
    r = _positive("r", r)
    k_uobs = _positive("k_uobs", k_uobs)
    k_wobs = _positive("k_wobs", k_wobs)
    d = float(d)
    alpha = float(alpha)
    if math.isnan(d) or d < 0.0:
        raise ValueError(f"d must be >= 0 (or inf for no obstacle), got {d!r}")
    if not math.isfinite(alpha):
        raise ValueError(f"alpha must be finite, got {alpha!r}")
    if d >= r:  # outside the interaction zone (includes d = inf)
        return np.zeros(2)
    g = (r - d) * (0.5 * math.pi - abs(alpha))
    sign_alpha = 1.0 if alpha >= 0.0 else -1.0  # sign(0) = +1
    return np.array([k_uobs * g, k_wobs * sign_alpha * g])  # eqs. (10), (11)


def impedance_derivatives(x, f, I, B, K):
    """Time derivative of the state of the two-channel filter ``Z^-1``.

    Parameters
    ----------
    x : array_like, shape (4,)
        ``[y_u, y_u_dot, y_w, y_w_dot]``.
    f : array_like, shape (2,)
        Inputs ``[f_u, f_w]`` (see :func:`obstacle_force`).
    I, B, K : float
        Positive inertia, damping and elasticity of ``Z = I p^2 + B p + K``.

    Returns
    -------
    xdot : ndarray, shape (4,)
        From ``I y'' + B y' + K y = f`` for each channel.
    """
    x = _vector("x", x, 4)
    f = _vector("f", f, 2)
    I = _positive("I", I)
    B = _positive("B", B)
    K = _positive("K", K)
    return np.array(
        [
            x[1],
            (f[0] - B * x[1] - K * x[0]) / I,  # Z y_u = f_u
            x[3],
            (f[1] - B * x[3] - K * x[2]) / I,  # Z y_w = f_w
        ]
    )


def impedance_output(x):
    """Filter outputs ``[u_obs, omega_obs] = [y_u, y_w]`` (eqs. 10, 11).

    Parameters
    ----------
    x : array_like, shape (4,)
        Filter state ``[y_u, y_u_dot, y_w, y_w_dot]``.

    Returns
    -------
    ndarray, shape (2,)
    """
    x = _vector("x", x, 4)
    return np.array([x[0], x[2]])


def impedance_step_response(t, f, I, B, K):
    """Analytic response of ``Z^-1`` from rest to a constant input applied at t = 0.

    Solves ``I y'' + B y' + K y = f`` with ``y(0) = y'(0) = 0``.  With
    ``w_n = sqrt(K / I)`` and ``zeta = B / (2 sqrt(K I))``:

    * under-damped (``zeta < 1``), ``w_d = w_n sqrt(1 - zeta^2)``:
      ``y = f/K [1 - e^{-zeta w_n t} (cos w_d t + zeta/sqrt(1-zeta^2) sin w_d t)]``
    * critically damped (``zeta = 1``, within 1e-9):
      ``y = f/K [1 - (1 + w_n t) e^{-w_n t}]``
    * over-damped (``zeta > 1``), poles ``s_{1,2} = -w_n (zeta -+ sqrt(zeta^2 - 1))``:
      ``y = f/K [1 + (s_2 e^{s_1 t} - s_1 e^{s_2 t}) / (s_1 - s_2)]``

    Intended as an independent reference for numerical integrations.

    Parameters
    ----------
    t : float or array_like
        Time(s) since the step (``y = 0`` for ``t < 0``).
    f : float or array_like
        Constant input(s), broadcast against ``t``.
    I, B, K : float
        Positive impedance constants.

    Returns
    -------
    y : float or ndarray
        Output, with the broadcast shape of ``t`` and ``f``.
    """
    I = _positive("I", I)
    B = _positive("B", B)
    K = _positive("K", K)
    t = np.asarray(t, dtype=float)
    tp = np.maximum(t, 0.0)
    wn = math.sqrt(K / I)
    zeta = B / (2.0 * math.sqrt(K * I))
    if abs(zeta - 1.0) <= 1e-9:
        s = 1.0 - (1.0 + wn * tp) * np.exp(-wn * tp)
    elif zeta < 1.0:
        root = math.sqrt(1.0 - zeta * zeta)
        wd = wn * root
        s = 1.0 - np.exp(-zeta * wn * tp) * (np.cos(wd * tp) + zeta / root * np.sin(wd * tp))
    else:
        root = math.sqrt(zeta * zeta - 1.0)
        s1 = -wn * (zeta - root)
        s2 = -wn * (zeta + root)
        s = 1.0 + (s2 * np.exp(s1 * tp) - s1 * np.exp(s2 * tp)) / (s1 - s2)
    y = np.asarray(f, dtype=float) / K * np.where(t < 0.0, 0.0, s)
    return y[()] if y.ndim == 0 else y
