"""Minimal-norm kinematic controller of a mobile manipulator (paper section 4.1-4.3).

Implements eqs. (7), (8), (9) and (12) of Andaluz et al. (2012) as plain numpy
functions, plus two numerical safeguards the paper does not spell out: a damped
least-squares pseudo-inverse used only at (near-)singular configurations, and a
direction-preserving scaling of the command to the robot's velocity limits.

Conventions
-----------
* ``m`` is the task dimension (3 for the end-effector position ``h``).
* ``n = n_p + n_a`` is the number of velocity inputs, ordered as in the paper:
  ``v = [u, omega, theta_1_dot, ..., theta_na_dot]`` with ``n_p = 2`` platform
  velocities (linear ``u`` and angular ``omega``) followed by the ``n_a`` arm
  joint rates.  ``n_a`` is taken from the array sizes, never hard-coded.
* Diagonal gain / weight matrices (``W``, ``K``, ``L_K``, ``D``, ``L_D``) are
  passed as 1-D arrays holding their diagonals (a scalar is broadcast to all
  entries).  All of them must be strictly positive.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from drake_mm.common.checks import positive_diagonal as _diagonal

__all__ = [
    "N_PLATFORM",
    "DEFAULT_W_THRESHOLD",
    "DEFAULT_DAMPING",
    "KinematicControlResult",
    "weighted_pseudo_inverse",
    "damped_weighted_pseudo_inverse",
    "manipulability",
    "secondary_task",
    "kinematic_control_law",
    "scale_to_limits",
]

#: Number of platform velocities ``[u, omega]`` at the front of ``v``.
N_PLATFORM = 2

#: Default manipulability below which :func:`kinematic_control_law` switches to
#: the damped pseudo-inverse.  It is far below the manipulability of the
#: configurations the robot normally works in (of order 1e-2 .. 1 for
#: sub-metre arms), so in regular operation the exact eq. (7) is used.
DEFAULT_W_THRESHOLD = 1e-4

#: Default damping factor (same units as the entries of ``J``) of the damped
#: least-squares fallback.
DEFAULT_DAMPING = 0.05


# ----------------------------------------------------------------------------
# argument checking
# ----------------------------------------------------------------------------
def _vector(name, value, size=None):
    a = np.asarray(value, dtype=float)
    if a.ndim != 1 or (size is not None and a.shape[0] != size):
        want = f"shape ({size},)" if size is not None else "a 1-D array"
        raise ValueError(f"{name} must be {want}, got shape {a.shape}: {value!r}")
    return a


def _jacobian(J):
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or J.shape[0] > J.shape[1] or J.shape[0] == 0:
        raise ValueError(
            f"J must be a 2-D m x n array with 0 < m <= n (redundant robot), got shape {J.shape}"
        )
    return J


# ----------------------------------------------------------------------------
# pseudo-inverses and manipulability
# ----------------------------------------------------------------------------
def weighted_pseudo_inverse(J, W):
    """Weighted right pseudo-inverse of the Jacobian (eq. 7).

    Parameters
    ----------
    J : array_like, shape (m, n)
        Jacobian of the task, ``h_dot = J v``, full row rank, ``m <= n``.
    W : array_like, shape (n,) or scalar
        Diagonal of the positive definite weighting matrix ``W`` of the
        control actions (larger weight = that velocity is used less).

    Returns
    -------
    J_plus : ndarray, shape (n, m)
        ``W^-1 J^T (J W^-1 J^T)^-1``, so that ``J J_plus = I``.

    Raises
    ------
    ValueError
        On bad shapes or non-positive weights.
    numpy.linalg.LinAlgError
        If ``J W^-1 J^T`` is exactly singular.
    """
    J = _jacobian(J)
    W = _diagonal("W", W, J.shape[1])
    Winv_JT = J.T / W[:, None]  # W^-1 J^T
    A = J @ Winv_JT  # J W^-1 J^T (symmetric)
    return np.linalg.solve(A, Winv_JT.T).T  # eq. (7)


def damped_weighted_pseudo_inverse(J, W, damping):
    """Damped (regularised) weighted pseudo-inverse.

    ``W^-1 J^T (J W^-1 J^T + damping^2 I)^-1``: the damped least-squares
    fallback used near singular configurations, where eq. (7) is ill defined.
    It stays bounded for any ``J`` but no longer satisfies ``J J_plus = I``.

    Parameters
    ----------
    J : array_like, shape (m, n)
        Task Jacobian.
    W : array_like, shape (n,) or scalar
        Diagonal of the positive definite weighting matrix.
    damping : float
        Damping factor ``lambda > 0`` (same units as the entries of ``J``).

    Returns
    -------
    J_plus : ndarray, shape (n, m)
    """
    J = _jacobian(J)
    W = _diagonal("W", W, J.shape[1])
    damping = float(damping)
    if not np.isfinite(damping) or damping <= 0.0:
        raise ValueError(f"damping must be finite and strictly positive, got {damping!r}")
    Winv_JT = J.T / W[:, None]
    A = J @ Winv_JT
    A[np.diag_indices_from(A)] += damping * damping
    return np.linalg.solve(A, Winv_JT.T).T


def manipulability(J):
    """Manipulability measure ``w = sqrt(det(J J^T))`` (eq. 9).

    Parameters
    ----------
    J : array_like, shape (m, n)
        Task Jacobian.

    Returns
    -------
    w : float
        Non-negative manipulability (0 at singular configurations; tiny
        negative determinants from round-off are clamped to 0).
    """
    J = _jacobian(J)
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))  # eq. (9)


# ----------------------------------------------------------------------------
# control law
# ----------------------------------------------------------------------------
def secondary_task(theta, theta_d, k_v, u_obs, omega_obs):
    """Secondary-objective velocity vector ``v0`` (eq. 12).

    Parameters
    ----------
    theta : array_like, shape (n_a,)
        Current arm joint angles.
    theta_d : array_like, shape (n_a,)
        Desired joint angles (those maximising manipulability).
    k_v : array_like, shape (n_a,) or scalar
        Positive joint gains ``k_v1 .. k_vna`` (diagonal).
    u_obs, omega_obs : float
        Obstacle-avoidance velocities of eqs. (10), (11) (outputs of the
        impedance filter, see :mod:`drake_mm.control.laws.impedance`).

    Returns
    -------
    v0 : ndarray, shape (2 + n_a,)
        ``[-u_obs, omega_obs, k_v1 (theta_1d - theta_1), ...]``.
    """
    theta = _vector("theta", theta)
    theta_d = _vector("theta_d", theta_d, theta.shape[0])
    k_v = _diagonal("k_v", k_v, theta.shape[0])
    v0 = np.empty(N_PLATFORM + theta.shape[0])
    v0[0] = -float(u_obs)  # eq. (12): -u_obs slows the platform down
    v0[1] = float(omega_obs)
    v0[N_PLATFORM:] = k_v * (theta_d - theta)  # eq. (12)
    return v0


class KinematicControlResult(NamedTuple):
    """Output of :func:`kinematic_control_law`.

    Attributes
    ----------
    v_c : ndarray, shape (n,)
        Commanded velocities ``[u_c, omega_c, theta_1c_dot, ...]`` (eq. 8).
    w : float
        Manipulability ``sqrt(det(J J^T))`` at this configuration (eq. 9).
    damped : bool
        True when ``w < w_threshold`` and the damped pseudo-inverse replaced
        eq. (7).  False in regular operation.
    """

    v_c: np.ndarray
    w: float
    damped: bool


def kinematic_control_law(
    J,
    h_tilde,
    v_hd,
    v0,
    K,
    L_K,
    D,
    L_D,
    W,
    w_threshold=DEFAULT_W_THRESHOLD,
    damping=DEFAULT_DAMPING,
):
    """Minimal-norm kinematic controller with null-space secondary task (eq. 8).

    ``v_c = J+ (v_hd + L_K tanh(L_K^-1 K h_tilde)) + (I - J+ J) L_D tanh(L_D^-1 D v0)``

    with ``J+`` the weighted pseudo-inverse of eq. (7) and ``tanh``
    component-wise.

    Parameters
    ----------
    J : array_like, shape (m, n)
        Task Jacobian at the current configuration, ``h_dot = J v``.
    h_tilde : array_like, shape (m,)
        Control error ``h_d - h``.
    v_hd : array_like, shape (m,)
        Desired end-effector velocity.
    v0 : array_like, shape (n,)
        Secondary-task velocities (eq. 12, see :func:`secondary_task`).
    K, L_K : array_like, shape (m,) or scalar
        Diagonals of the positive gain and saturation matrices of the primary
        task.
    D, L_D : array_like, shape (n,) or scalar
        Diagonals of the positive gain and saturation matrices of the
        secondary task (``D`` is the controller gain of eq. (8), not the
        derivative-gain matrix of the dynamic model).
    W : array_like, shape (n,) or scalar
        Diagonal of the positive weighting matrix of eq. (7).
    w_threshold : float, optional
        Manipulability below which the damped pseudo-inverse
        :func:`damped_weighted_pseudo_inverse` is used instead of eq. (7).
        The default, 1e-4, is far below the manipulability of normal working
        configurations, so the safeguard is off in regular operation and only
        prevents a division by (almost) zero at singularities.  Use 0 to
        disable it.
    damping : float, optional
        Damping factor of the fallback (default 0.05).

    Returns
    -------
    KinematicControlResult
        Named tuple ``(v_c, w, damped)``.
    """
    J = _jacobian(J)
    m, n = J.shape
    h_tilde = _vector("h_tilde", h_tilde, m)
    v_hd = _vector("v_hd", v_hd, m)
    v0 = _vector("v0", v0, n)
    K = _diagonal("K", K, m)
    L_K = _diagonal("L_K", L_K, m)
    D = _diagonal("D", D, n)
    L_D = _diagonal("L_D", L_D, n)
    w_threshold = float(w_threshold)
    if not w_threshold >= 0.0:
        raise ValueError(f"w_threshold must be >= 0, got {w_threshold!r}")

    w = manipulability(J)  # eq. (9)
    damped = w < w_threshold
    if damped:
        J_plus = damped_weighted_pseudo_inverse(J, W, damping)
    else:
        J_plus = weighted_pseudo_inverse(J, W)  # eq. (7)

    primary = v_hd + L_K * np.tanh(K * h_tilde / L_K)  # eq. (8), first term
    secondary = L_D * np.tanh(D * v0 / L_D)  # eq. (8), L_D tanh(L_D^-1 D v0)
    # (I - J+ J) secondary without forming the n x n projector
    v_c = J_plus @ (primary - J @ secondary) + secondary  # eq. (8)
    return KinematicControlResult(v_c=v_c, w=w, damped=bool(damped))


def scale_to_limits(v_c, limits):
    """Scale a velocity command into the robot's limits, keeping its direction.

    If any ``|v_c[i]| > limits[i]``, the whole vector is multiplied by the
    single factor ``min_i(limits[i] / |v_c[i]|) < 1``; otherwise it is returned
    unchanged.  The command is never clipped component-wise (which would
    change its direction and hence the end-effector motion).

    Parameters
    ----------
    v_c : array_like, shape (n,)
        Velocity command (finite).
    limits : array_like, shape (n,) or scalar
        Strictly positive maximum absolute value of each component.

    Returns
    -------
    v_scaled : ndarray, shape (n,)
        The scaled command (a new array), or the input itself (not copied)
        when it is already within the limits.
    scaled : bool
        True if scaling was applied.
    """
    v_c = _vector("v_c", v_c)
    limits = _diagonal("limits", limits, v_c.shape[0])
    if not np.all(np.isfinite(v_c)):
        raise ValueError(f"v_c must be finite, got {v_c!r}")
    ratio = float(np.max(np.abs(v_c) / limits))
    if ratio <= 1.0:
        return v_c, False
    return v_c / ratio, True  # 1/ratio = min(limits / |v_c|)


class KinematicControlLaw:
    """Eq. (8) with its gains validated once, for repeated evaluation in a loop.

    ``law(J, h_tilde, v_hd, v0)`` returns the same as :func:`kinematic_control_law`
    with these gains (without re-checking the gains on every call); the inputs must be
    arrays of the right sizes.  ``limits`` adds :func:`scale_to_limits`.
    """

    def __init__(self, K, L_K, D, L_D, W, limits=None, w_threshold=DEFAULT_W_THRESHOLD,
                 damping=DEFAULT_DAMPING):
        K = np.asarray(K, dtype=float)
        D = np.asarray(D, dtype=float)
        m, n = K.shape[0], D.shape[0]
        self._L_K = _diagonal("L_K", L_K, m)
        self._K_over_L = _diagonal("K", K, m) / self._L_K
        self._L_D = _diagonal("L_D", L_D, n)
        self._D_over_L = _diagonal("D", D, n) / self._L_D
        self._W_inv = 1.0 / _diagonal("W", W, n)
        self._limits = None if limits is None else _diagonal("limits", limits, n)
        self._w_threshold = float(w_threshold)
        if not self._w_threshold >= 0.0:
            raise ValueError(f"w_threshold must be >= 0, got {w_threshold!r}")
        self._damping2 = float(damping) ** 2
        if not self._damping2 > 0.0:
            raise ValueError(f"damping must be > 0, got {damping!r}")
        self._eye = np.eye(m)

    def __call__(self, J, h_tilde, v_hd, v0):
        """Returns (v_c, w, damped, scaled); v_c already scaled when limits were given."""
        Winv_JT = J.T * self._W_inv[:, None]                     # W^-1 J^T
        JJt = J @ J.T
        w = float(np.sqrt(max(np.linalg.det(JJt), 0.0)))         # eq. (9)
        A = J @ Winv_JT                                          # J W^-1 J^T
        damped = w < self._w_threshold
        if damped:
            A = A + self._damping2 * self._eye                   # damped least squares
        J_plus = np.linalg.solve(A, Winv_JT.T).T                 # eq. (7)
        primary = v_hd + self._L_K * np.tanh(self._K_over_L * h_tilde)
        secondary = self._L_D * np.tanh(self._D_over_L * v0)
        v_c = J_plus @ (primary - J @ secondary) + secondary     # eq. (8)
        scaled = False
        if self._limits is not None:
            ratio = float(np.max(np.abs(v_c) / self._limits))
            if ratio > 1.0:
                v_c = v_c / ratio
                scaled = True
        return v_c, w, damped, scaled
