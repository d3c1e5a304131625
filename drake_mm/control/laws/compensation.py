"""Adaptive dynamic compensation (paper section 4.5, eqs. 26-30 and 34).

The velocity-input dynamic model (3), ``M v' + C v + G + d = v_ref``, is linear
in a parameter vector ``chi`` (Property 4).  For the unicycle platform
(De La Cruz & Carelli 2008; Martins et al. 2008), with ``chi = [theta_1 ..
theta_6]``::

    theta_1 u' - theta_3 omega^2 + theta_4 u           = u_ref
    theta_2 omega' + theta_5 u omega + theta_6 omega   = omega_ref

i.e. ``M = diag(theta_1, theta_2)`` and ``C(v) = [[theta_4, -theta_3 omega],
[theta_5 omega, theta_6]]``.  The compensation law (27)/(29) is
``v_ref = M_hat sigma + C_hat v_c = Phi(v, v_c, sigma) chi_hat`` (``C_hat``
multiplies ``v_c``), with the platform regressor

    Phi = [[sigma_1, 0, -omega omega_c, u_c, 0,         0      ],
           [0, sigma_2, 0,              0,   omega u_c, omega_c]]

and ``chi_hat`` is adapted by the sigma-modification law (30).

Diagonal matrices (``K_v``, ``L_v``, ``H``, ``gamma``, ``Gamma``) are passed as
1-D arrays of their diagonals (scalars are broadcast).  Only the first two
entries (``u``, ``omega``) of the velocity vectors are used by the platform
functions, so full mobile-manipulator vectors may be passed to them.
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.checks import positive_diagonal as _diagonal

__all__ = [
    "N_CHI_PLATFORM",
    "velocity_error",
    "sigma_term",
    "platform_regressor",
    "compensation_law",
    "chi_hat_derivative",
    "lyapunov",
    "platform_model_derivative",
]

#: Number of platform dynamic parameters ``theta_1 .. theta_6``.
N_CHI_PLATFORM = 6


def _vector(name, value, size=None, min_size=None):
    a = np.asarray(value, dtype=float)
    bad = a.ndim != 1
    if not bad and size is not None:
        bad = a.shape[0] != size
    if not bad and min_size is not None:
        bad = a.shape[0] < min_size
    if bad:
        if size is not None:
            want = f"shape ({size},)"
        elif min_size is not None:
            want = f"a 1-D array of length >= {min_size}"
        else:
            want = "a 1-D array"
        raise ValueError(f"{name} must be {want}, got shape {a.shape}: {value!r}")
    return a


def _matrix(name, value):
    a = np.asarray(value, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array, got shape {a.shape}")
    return a


def velocity_error(v_c, v):
    """Velocity error ``v_tilde = v_c - v`` (eq. 26).

    Parameters
    ----------
    v_c : array_like, shape (n,)
        Velocities commanded by the kinematic controller.
    v : array_like, shape (n,)
        Measured velocities.

    Returns
    -------
    v_tilde : ndarray, shape (n,)
    """
    v_c = _vector("v_c", v_c)
    v = _vector("v", v, v_c.shape[0])
    return v_c - v  # eq. (26)


def sigma_term(v_c_dot, v_tilde, K_v, L_v):
    """Auxiliary reference acceleration ``sigma`` (eq. 28).

    ``sigma = v_c_dot + L_v tanh(L_v^-1 K_v v_tilde)`` (tanh component-wise).

    Parameters
    ----------
    v_c_dot : array_like, shape (n,)
        Time derivative of the commanded velocity.
    v_tilde : array_like, shape (n,)
        Velocity error (eq. 26).
    K_v, L_v : array_like, shape (n,) or scalar
        Diagonals of the positive gain and saturation matrices.

    Returns
    -------
    sigma : ndarray, shape (n,)
    """
    v_c_dot = _vector("v_c_dot", v_c_dot)
    n = v_c_dot.shape[0]
    v_tilde = _vector("v_tilde", v_tilde, n)
    K_v = _diagonal("K_v", K_v, n)
    L_v = _diagonal("L_v", L_v, n)
    return v_c_dot + L_v * np.tanh(K_v * v_tilde / L_v)  # eq. (28)


def platform_regressor(v, v_c, sigma):
    """Regressor ``Phi(v, v_c, sigma)`` of the platform model, shape (2, 6).

    ``Phi chi = M sigma + C(v) v_c`` (Property 4 / eq. 29) for
    ``chi = [theta_1, ..., theta_6]``.

    Parameters
    ----------
    v : array_like, shape (>= 2,)
        Measured velocities; ``v[0] = u``, ``v[1] = omega`` are used.
    v_c : array_like, shape (>= 2,)
        Commanded velocities; ``u_c``, ``omega_c`` are used.
    sigma : array_like, shape (>= 2,)
        Output of :func:`sigma_term`; ``sigma_1``, ``sigma_2`` are used.

    Returns
    -------
    Phi : ndarray, shape (2, 6)
        ``[[s1, 0, -w w_c, u_c, 0, 0], [0, s2, 0, 0, w u_c, w_c]]``.
    """
    v = _vector("v", v, min_size=2)
    v_c = _vector("v_c", v_c, min_size=2)
    sigma = _vector("sigma", sigma, min_size=2)
    w = v[1]
    u_c, w_c = v_c[0], v_c[1]
    Phi = np.zeros((2, N_CHI_PLATFORM))
    Phi[0, 0] = sigma[0]
    Phi[0, 2] = -w * w_c
    Phi[0, 3] = u_c
    Phi[1, 1] = sigma[1]
    Phi[1, 4] = w * u_c
    Phi[1, 5] = w_c
    return Phi


def compensation_law(Phi, chi_hat):
    """Velocity reference of the adaptive compensation, ``v_ref = Phi chi_hat`` (eq. 29).

    Parameters
    ----------
    Phi : array_like, shape (m, l)
        Regressor (e.g. :func:`platform_regressor`, ``m = 2``, ``l = 6``).
    chi_hat : array_like, shape (l,)
        Estimated dynamic parameters.

    Returns
    -------
    v_ref : ndarray, shape (m,)
        Velocity references sent to the robot (platform part ``[u_ref,
        omega_ref]`` for the platform regressor).
    """
    Phi = _matrix("Phi", Phi)
    chi_hat = _vector("chi_hat", chi_hat, Phi.shape[1])
    return Phi @ chi_hat  # eq. (29)


def chi_hat_derivative(Phi, H, v_tilde, gamma, Gamma, chi_hat):
    """Parameter update law with sigma-modification (leakage), eq. (30).

    ``chi_hat' = gamma^-1 Phi^T H v_tilde - gamma^-1 Gamma chi_hat``.

    Parameters
    ----------
    Phi : array_like, shape (m, l)
        Regressor.
    H : array_like, shape (m,) or scalar
        Diagonal of the positive matrix ``H`` of the model (actuator
        constants; for the platform, length 2).
    v_tilde : array_like, shape (m,)
        Velocity error (eq. 26) of the channels covered by ``Phi``.
    gamma : array_like, shape (l,) or scalar
        Diagonal of the positive adaptation-gain matrix ``gamma``
        (large gamma = slow adaptation).
    Gamma : array_like, shape (l,) or scalar
        Diagonal of the leakage matrix ``Gamma``; must be >= 0 (the paper
        requires positive, 0 disables the leakage).
    chi_hat : array_like, shape (l,)
        Current estimate.

    Returns
    -------
    chi_hat_dot : ndarray, shape (l,)
    """
    Phi = _matrix("Phi", Phi)
    m, l = Phi.shape
    H = _diagonal("H", H, m)
    v_tilde = _vector("v_tilde", v_tilde, m)
    gamma = _diagonal("gamma", gamma, l)
    Gamma = _diagonal("Gamma", Gamma, l, allow_zero=True)
    chi_hat = _vector("chi_hat", chi_hat, l)
    return (Phi.T @ (H * v_tilde) - Gamma * chi_hat) / gamma  # eq. (30)


def lyapunov(v_tilde, HM, chi_tilde, gamma):
    """Lyapunov function of the adaptive compensation (eq. 34).

    ``V = 1/2 v_tilde^T HM v_tilde + 1/2 chi_tilde^T gamma chi_tilde``.

    Parameters
    ----------
    v_tilde : array_like, shape (m,)
        Velocity error.
    HM : array_like, shape (m, m) or (m,)
        Symmetric positive definite matrix ``H M`` (full matrix or its
        diagonal).
    chi_tilde : array_like, shape (l,)
        Parameter error ``chi_hat - chi``.
    gamma : array_like, shape (l,), (l, l) or scalar
        Adaptation-gain matrix (diagonal or full).

    Returns
    -------
    V : float
    """
    v_tilde = _vector("v_tilde", v_tilde)
    chi_tilde = _vector("chi_tilde", chi_tilde)
    m, l = v_tilde.shape[0], chi_tilde.shape[0]
    HM = np.asarray(HM, dtype=float)
    if HM.shape == (m, m):
        Vv = v_tilde @ HM @ v_tilde
    elif HM.shape == (m,):
        Vv = v_tilde @ (HM * v_tilde)
    else:
        raise ValueError(f"HM must have shape ({m}, {m}) or ({m},), got shape {HM.shape}")
    gamma = np.asarray(gamma, dtype=float)
    if gamma.shape == (l, l):
        Vc = chi_tilde @ gamma @ chi_tilde
    else:
        Vc = chi_tilde @ (_diagonal("gamma", gamma, l) * chi_tilde)
    return 0.5 * float(Vv) + 0.5 * float(Vc)  # eq. (34)


def platform_model_derivative(v, v_ref, chi):
    """Accelerations of the true platform model (3) for given references.

    Solves ``theta_1 u' - theta_3 omega^2 + theta_4 u = u_ref`` and
    ``theta_2 omega' + theta_5 u omega + theta_6 omega = omega_ref`` for the
    accelerations (used as a simulated plant in tests and identification).

    Parameters
    ----------
    v : array_like, shape (>= 2,)
        Current ``[u, omega, ...]``.
    v_ref : array_like, shape (>= 2,)
        References ``[u_ref, omega_ref, ...]``.
    chi : array_like, shape (6,)
        True parameters ``theta_1 .. theta_6`` (``theta_1, theta_2 > 0``).

    Returns
    -------
    v_dot : ndarray, shape (2,)
        ``[u', omega']``.
    """
    v = _vector("v", v, min_size=2)
    v_ref = _vector("v_ref", v_ref, min_size=2)
    chi = _vector("chi", chi, N_CHI_PLATFORM)
    if chi[0] <= 0.0 or chi[1] <= 0.0:
        raise ValueError(f"chi: theta_1 and theta_2 must be positive, got {chi!r}")
    u, w = v[0], v[1]
    th1, th2, th3, th4, th5, th6 = chi
    return np.array(
        [
            (v_ref[0] + th3 * w * w - th4 * u) / th1,  # model (3), u channel
            (v_ref[1] - th5 * u * w - th6 * w) / th2,  # model (3), omega channel
        ]
    )
