"""Minimal-norm kinematic controller of a mobile manipulator (paper section 4.1-4.3).

Eqs. (7), (8), (9) and (12) of Andaluz et al. (2012), plus two numerical safeguards
the paper does not spell out: a damped least-squares pseudo-inverse used only at
(near-)singular configurations, and a direction-preserving scaling of the command to
the robot's velocity limits.

One implementation
------------------
:class:`KinematicControlLaw` (eqs. 7, 8, 9 and the limit scaling) and
:class:`SecondaryTask` (eq. 12) hold their gains, checked once at construction; their
``__call__`` is *the* law, the one the loop's
:class:`~drake_mm.control.systems.kinematic_controller.KinematicController` calls at
every sample, without re-checking anything.  The functions
:func:`kinematic_control_law`, :func:`secondary_task`, :func:`weighted_pseudo_inverse`,
:func:`damped_weighted_pseudo_inverse`, :func:`manipulability` and
:func:`scale_to_limits` are thin checked wrappers: they validate their arguments and
then run the same bodies (:func:`_pinv`, :func:`_manipulability`,
:func:`_scale_to_limits`, the two ``__call__``).  The two classes also give the law's
time derivative (``KinematicControlLaw.evaluate`` then ``.rate``, ``SecondaryTask.rate``):
eq. (8) differentiated term by term, the controller's exact ``v_c_dot``.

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

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dpotrs as _potrs

from drake_mm.common.checks import positive_diagonal as _diagonal

__all__ = [
    "N_PLATFORM",
    "KinematicControlResult",
    "KinematicControlLaw",
    "SecondaryTask",
    "weighted_pseudo_inverse",
    "damped_weighted_pseudo_inverse",
    "manipulability",
    "secondary_task",
    "joint_limit_potential",
    "joint_limit_gradient",
    "kinematic_control_law",
    "scale_to_limits",
]

#: Number of platform velocities ``[u, omega]`` at the front of ``v``.
N_PLATFORM = 2


# ----------------------------------------------------------------------------
# argument checking (the checked wrappers only)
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


def _positive_scalar(name, value):
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name} must be finite and strictly positive, got {value!r}")
    return x


# ----------------------------------------------------------------------------
# the bodies (no checks: float arrays of the right sizes)
# ----------------------------------------------------------------------------
def _cholesky(A):
    """The upper Cholesky factor of the symmetric ``A`` (LAPACK ``potrf``), or None when
    ``A`` is not numerically positive definite."""
    c, info = _potrf(A)
    return c if info == 0 else None


def _det(A) -> float:
    """``det(A)``: the cofactor expansion for ``m <= 3`` (exact zero for an exactly
    singular matrix, a few float operations), LU (``numpy.linalg.det``) above."""
    m = A.shape[0]
    if m > 3:
        return float(np.linalg.det(A))
    a = A.tolist()
    if m == 3:
        return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    if m == 2:
        return a[0][0] * a[1][1] - a[0][1] * a[1][0]
    return a[0][0]


def _solve_spd(A, c, B):
    """``A^-1 B`` for the symmetric ``A``: by its Cholesky factor ``c`` (LAPACK
    ``potrs``), or by LU (``numpy.linalg.solve``, which raises ``LinAlgError`` if ``A``
    is exactly singular) when ``c`` is None."""
    if c is None:
        return np.linalg.solve(A, B)
    return _potrs(c, B)[0]


def _pinv(J, W_inv, damping2):
    """``W^-1 J^T (J W^-1 J^T + damping2 I)^-1``: eq. (7) for ``damping2 = 0``, else
    the damped least-squares inverse.  ``W_inv`` is the diagonal of ``W^-1`` as an
    ``(n, 1)`` column."""
    return _pinv_factored(J, W_inv, damping2)[0]


def _pinv_factored(J, W_inv, damping2):
    """``(J_plus, A, chol)``: :func:`_pinv`, the matrix ``A = J W^-1 J^T + damping2 I``
    it inverts and ``A``'s Cholesky factor (None when not positive definite)."""
    Winv_JT = J.T * W_inv  # W^-1 J^T
    A = J @ Winv_JT  # J W^-1 J^T (symmetric)
    if damping2:
        A[np.diag_indices_from(A)] += damping2
    chol = _cholesky(A)
    return _solve_spd(A, chol, Winv_JT.T).T, A, chol  # eq. (7)


def _manipulability(J):
    """``sqrt(det(J J^T))`` (eq. 9); round-off negative determinants give 0."""
    return math.sqrt(max(_det(J @ J.T), 0.0))  # eq. (9)


def _scale_to_limits(v_c, inv_limits):
    """``(v_c / r, True)`` with ``r = max_i |v_c[i]| / limits[i]`` if ``r > 1``, else
    ``(v_c, False)`` (the same array); ``inv_limits = 1 / limits``."""
    v, ratio = _scaled_by_ratio(v_c, inv_limits)
    return v, ratio is not None


def _scaled_by_ratio(v_c, inv_limits):
    """``(v_c / r, r)`` with ``r = max_i |v_c[i]| / limits[i]`` if ``r > 1``, else
    ``(v_c, None)``."""
    ratio = float((np.abs(v_c) * inv_limits).max())
    if ratio > 1.0:
        return v_c / ratio, ratio  # 1/ratio = min(limits / |v_c|)
    return v_c, None


# ----------------------------------------------------------------------------
# pseudo-inverses and manipulability (checked wrappers)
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
    return _pinv(J, 1.0 / _diagonal("W", W, J.shape[1])[:, None], 0.0)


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
    return _pinv(J, 1.0 / W[:, None], _positive_scalar("damping", damping) ** 2)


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
    return _manipulability(_jacobian(J))


def scale_to_limits(v_c, limits):
    """Scale a velocity command into the robot's limits, keeping its direction.

    If any ``|v_c[i]| > limits[i]``, the whole vector is multiplied by the
    single factor ``min_i(limits[i] / |v_c[i]|) < 1``; otherwise it is returned
    unchanged.  The command is never clipped component-wise (which would
    change its direction and hence the end-effector motion).
    :class:`KinematicControlLaw` built with ``limits`` applies the same body.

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
    return _scale_to_limits(v_c, 1.0 / limits)


# ----------------------------------------------------------------------------
# secondary task (eq. 12)
# ----------------------------------------------------------------------------
def joint_limit_potential(theta, lower, upper, margin):
    """The joint-limit potential of ours kept at zero inside the safe band.

    ``P(theta) = 1/2 sum_i [max(0, lower_i + margin - theta_i)^2
    + max(0, theta_i - upper_i + margin)^2]``: zero while every joint is at least
    ``margin`` inside its limits, growing quadratically in the band of width ``margin``
    next to each limit (infinite limits: no term).

    Parameters
    ----------
    theta, lower, upper : array_like, shape (n_a,)
        Joint angles and their limits (rad).
    margin : float
        Width of the band (rad), >= 0.

    Returns
    -------
    float
    """
    theta = np.asarray(theta, dtype=float)
    below = np.maximum(0.0, np.asarray(lower, float) + margin - theta)
    above = np.maximum(0.0, theta - np.asarray(upper, float) + margin)
    return 0.5 * float(np.sum(below * below + above * above))


def joint_limit_gradient(theta, lower, upper, margin):
    """``dP/dtheta`` of :func:`joint_limit_potential`, shape (n_a,): ``-(lower + margin -
    theta)`` below the band's inner edge, ``theta - upper + margin`` above, 0 between
    (continuous, piecewise linear)."""
    theta = np.asarray(theta, dtype=float)
    below = np.maximum(0.0, np.asarray(lower, float) + margin - theta)
    above = np.maximum(0.0, theta - np.asarray(upper, float) + margin)
    return above - below


class SecondaryTask:
    """Eq. (12) with ``theta_d`` and ``k_v`` checked once.

    ``task(theta, u_obs, omega_obs)`` returns
    ``v0 = [-u_obs, omega_obs, k_v1 (theta_1d - theta_1), ...]``, shape ``(2 + n_a,)``:
    the obstacle-avoidance velocities of eqs. (10), (11) (outputs of the impedance
    filter, :mod:`drake_mm.control.laws.impedance`) for the platform, ``-u_obs``
    slowing it down, and the pull of the arm towards ``theta_d`` (the configuration
    of maximum manipulability).  ``theta`` must be a float array of ``n_a`` entries
    (not checked).

    Parameters
    ----------
    theta_d : array_like, shape (n_a,)
        Desired joint angles.
    k_v : array_like, shape (n_a,) or scalar
        Positive joint gains ``k_v1 .. k_vna`` (diagonal).
    joint_limits : (lower, upper), optional
        The arm's joint limits (rad); with ``limit_margin > 0`` the term of ours
        ``-limit_gain * dP/dtheta`` (:func:`joint_limit_gradient`) is added to the arm
        entries of v0: inside the band of width ``limit_margin`` next to a limit it
        pushes the joint back, through the null space of eq. (8), while the main task
        goes on.  Off (today's eq. 12) by default.
    limit_margin : float, optional
        Width of that band (rad); 0: off.
    limit_gain : float, optional
        Its gain (1/s), > 0.
    """

    def __init__(self, theta_d, k_v, joint_limits=None, limit_margin=0.0, limit_gain=1.0):
        self.theta_d = _vector("theta_d", theta_d)
        if not np.all(np.isfinite(self.theta_d)):
            raise ValueError(f"theta_d must be finite, got {theta_d!r}")
        na = self.theta_d.shape[0]
        self.k_v = _diagonal("k_v", k_v, na)
        self.n = N_PLATFORM + na
        self.limit_margin = float(limit_margin)
        if not (math.isfinite(self.limit_margin) and self.limit_margin >= 0.0):
            raise ValueError(f"limit_margin must be finite and >= 0, got {limit_margin!r}")
        self.limit_gain = _positive_scalar("limit_gain", limit_gain)
        self._limits = None
        if self.limit_margin > 0.0:
            if joint_limits is None:
                raise ValueError("limit_margin > 0 needs the joint_limits (lower, upper)")
            lower = np.asarray(joint_limits[0], dtype=float)
            upper = np.asarray(joint_limits[1], dtype=float)
            if lower.shape != (na,) or upper.shape != (na,) or not np.all(lower < upper):
                raise ValueError(f"joint_limits must be ({na},) arrays with lower < upper, "
                                 f"got {joint_limits!r}")
            self._limits = (lower, upper)

    def rate(self, theta, theta_dot):
        """d v0 / dt with ``u_obs``, ``omega_obs`` held and the joints moving at
        ``theta_dot``: ``[0, 0, -k_v theta_dot - limit_gain d/dt(dP/dtheta)]`` (the
        limit term's slope is 1 outside the band's inner edges, 0 between)."""
        v0_dot = np.zeros(self.n)
        arm = -self.k_v * theta_dot  # eq. (12)
        if self._limits is not None:
            outside = ((theta < self._limits[0] + self.limit_margin)
                       | (theta > self._limits[1] - self.limit_margin))
            arm = arm - self.limit_gain * np.where(outside, theta_dot, 0.0)
        v0_dot[N_PLATFORM:] = arm
        return v0_dot

    def __call__(self, theta, u_obs, omega_obs):
        v0 = np.empty(self.n)
        v0[0] = -u_obs  # eq. (12): -u_obs slows the platform down
        v0[1] = omega_obs
        v0[N_PLATFORM:] = self.k_v * (self.theta_d - theta)  # eq. (12)
        if self._limits is not None:  # ours: away from the joint limits
            v0[N_PLATFORM:] -= self.limit_gain * joint_limit_gradient(
                theta, self._limits[0], self._limits[1], self.limit_margin)
        return v0


def secondary_task(theta, theta_d, k_v, u_obs, omega_obs):
    """Secondary-objective velocity vector ``v0`` (eq. 12); checked :class:`SecondaryTask`.

    Parameters
    ----------
    theta : array_like, shape (n_a,)
        Current arm joint angles.
    theta_d : array_like, shape (n_a,)
        Desired joint angles (those maximising manipulability).
    k_v : array_like, shape (n_a,) or scalar
        Positive joint gains ``k_v1 .. k_vna`` (diagonal).
    u_obs, omega_obs : float
        Obstacle-avoidance velocities of eqs. (10), (11).

    Returns
    -------
    v0 : ndarray, shape (2 + n_a,)
        ``[-u_obs, omega_obs, k_v1 (theta_1d - theta_1), ...]``.
    """
    theta = _vector("theta", theta)
    task = SecondaryTask(_vector("theta_d", theta_d, theta.shape[0]), k_v)
    return task(theta, float(u_obs), float(omega_obs))


# ----------------------------------------------------------------------------
# control law (eqs. 7, 8, 9)
# ----------------------------------------------------------------------------
class KinematicControlResult(NamedTuple):
    """Output of :class:`KinematicControlLaw` (and :func:`kinematic_control_law`).

    Attributes
    ----------
    v_c : ndarray, shape (n,)
        Commanded velocities ``[u_c, omega_c, theta_1c_dot, ...]`` (eq. 8), scaled
        into the limits when the law has limits.
    w : float
        Manipulability ``sqrt(det(J J^T))`` at this configuration (eq. 9).
    damped : bool
        True when ``w < w_threshold`` and the damped pseudo-inverse replaced
        eq. (7).  False in regular operation.
    scaled : bool
        True when the command was scaled down to the limits (always False for a
        law without limits).
    """

    v_c: np.ndarray
    w: float
    damped: bool
    scaled: bool = False


class KinematicControlLaw:
    """Minimal-norm kinematic controller with null-space secondary task (eq. 8).

    ``v_c = J+ (v_hd + L_K tanh(L_K^-1 K h_tilde)) + (I - J+ J) L_D tanh(L_D^-1 D v0)``

    with ``J+`` the weighted pseudo-inverse of eq. (7) and ``tanh`` component-wise;
    then, with ``limits``, the direction-preserving scaling of :func:`scale_to_limits`.

    The gains are checked once here; ``law(J, h_tilde, v_hd, v0)`` checks nothing:
    ``J`` must be an ``m x n`` float array and ``h_tilde``, ``v_hd`` (``m``) and ``v0``
    (``n``, eq. 12, :class:`SecondaryTask`) float vectors.

    Parameters
    ----------
    K, L_K : array_like, shape (m,) or scalar
        Diagonals of the positive gain and saturation matrices of the primary task.
    D, L_D : array_like, shape (n,) or scalar
        Diagonals of the positive gain and saturation matrices of the secondary task
        (``D`` is the controller gain of eq. (8), not the derivative-gain matrix of the
        dynamic model).
    W : array_like, shape (n,) or scalar
        Diagonal of the positive weighting matrix of eq. (7).
    limits : array_like, shape (n,) or scalar, optional
        Strictly positive command limits; None (default): no scaling.
    w_threshold : float
        Manipulability below which the damped pseudo-inverse
        (:func:`damped_weighted_pseudo_inverse`) is used instead of eq. (7), >= 0; 0
        disables the fallback.  A scenario's value
        (``drake_mm.schema.KinematicControllerParams.w_threshold``) is far below the
        manipulability of normal working configurations, so the safeguard is off in
        regular operation and only prevents a division by (almost) zero at
        singularities.
    damping : float
        Damping factor of the fallback (same units as the entries of ``J``), > 0.
    sizes : (int, int), optional
        ``(m, n)``; by default the lengths of ``K`` and ``D`` (which must then be
        1-D).  Needed only to broadcast scalar ``K`` or ``D``.

    Raises
    ------
    ValueError
        Naming the parameter, for wrong sizes or non-positive values.
    """

    def __init__(self, K, L_K, D, L_D, W, limits=None, *, w_threshold, damping,
                 sizes=None):
        if sizes is None:
            if np.ndim(K) != 1 or np.ndim(D) != 1:
                raise ValueError(f"K and D must be 1-D diagonals unless sizes is given, "
                                 f"got K={K!r}, D={D!r}")
            sizes = (len(K), len(D))
        m, n = self.m, self.n = int(sizes[0]), int(sizes[1])
        self.L_K = _diagonal("L_K", L_K, m)
        self.K = _diagonal("K", K, m)
        self.L_D = _diagonal("L_D", L_D, n)
        self.D = _diagonal("D", D, n)
        self.W = _diagonal("W", W, n)
        self.limits = None if limits is None else _diagonal("limits", limits, n)
        self.w_threshold = float(w_threshold)
        if not self.w_threshold >= 0.0:
            raise ValueError(f"w_threshold must be >= 0, got {w_threshold!r}")
        self.damping = _positive_scalar("damping", damping)
        # precomputed for __call__
        self._K_over_L = self.K / self.L_K
        self._D_over_L = self.D / self.L_D
        self._W_inv = (1.0 / self.W)[:, None]
        self._inv_limits = None if limits is None else 1.0 / self.limits
        self._damping2 = self.damping * self.damping

    def __call__(self, J, h_tilde, v_hd, v0) -> KinematicControlResult:
        return self.evaluate(J, h_tilde, v_hd, v0)[0]

    def evaluate(self, J, h_tilde, v_hd, v0):
        """``(result, terms)``: the :class:`KinematicControlResult` of eq. (8) and the
        intermediate values :meth:`rate` needs (an opaque tuple)."""
        w = _manipulability(J)  # eq. (9)
        damped = w < self.w_threshold
        J_plus, A, chol = _pinv_factored(J, self._W_inv,
                                         self._damping2 if damped else 0.0)  # eq. (7)
        t_p = np.tanh(self._K_over_L * h_tilde)
        primary = v_hd + self.L_K * t_p  # eq. (8), first term
        t_s = np.tanh(self._D_over_L * v0)
        secondary = self.L_D * t_s  # L_D tanh(L_D^-1 D v0)
        r = primary - J @ secondary
        # (I - J+ J) secondary without forming the n x n projector
        v_c = v_raw = J_plus @ r + secondary  # eq. (8)
        ratio = None
        if self._inv_limits is not None:
            v_c, ratio = _scaled_by_ratio(v_raw, self._inv_limits)
        terms = (J, A, chol, J_plus, t_p, t_s, r, v_raw, ratio)
        return KinematicControlResult(v_c, w, damped, ratio is not None), terms

    def rate(self, terms, J_dot, h_tilde_dot, a_hd, v0_dot):
        """d v_c / dt of eq. (8), from :meth:`evaluate`'s ``terms`` and the rates of its
        inputs: ``J_dot`` (m x n), ``h_tilde_dot``, ``a_hd`` = d v_hd/dt (m) and
        ``v0_dot`` (n).  The branch taken by :meth:`evaluate` (eq. 7 or the damped
        inverse, scaled or not) is held.

        With ``A = J W^-1 J^T`` and ``y = A^-1 r``, ``r = p - J s`` (``p`` the primary,
        ``s`` the secondary term): ``d(J+)/dt r = g - J+ (J_dot J+ r + J g)``, ``g = W^-1
        J_dot^T y``; so with ``k = g + s_dot``,
        ``v_raw_dot = k + J+ (p_dot - J_dot v_raw - J k)``, ``p_dot = a_hd + K (1 -
        tanh^2) h_tilde_dot``, ``s_dot = D (1 - tanh^2) v0_dot``; the scaled command
        ``v_raw / rho`` has the rate ``(v_raw_dot - v_c rho_dot) / rho``.
        """
        J, A, chol, J_plus, t_p, t_s, r, v_raw, ratio = terms
        y = _solve_spd(A, chol, r)
        g = self._W_inv[:, 0] * (J_dot.T @ y)
        p_dot = a_hd + self.K * (1.0 - t_p * t_p) * h_tilde_dot
        s_dot = self.D * (1.0 - t_s * t_s) * v0_dot
        k = g + s_dot
        v_dot = k + J_plus @ (p_dot - J_dot @ v_raw - J @ k)
        if ratio is None:
            return v_dot
        i = int(np.argmax(np.abs(v_raw) * self._inv_limits))  # the channel at its limit
        ratio_dot = math.copysign(1.0, v_raw[i]) * v_dot[i] * self._inv_limits[i]
        return (v_dot - v_raw / ratio * ratio_dot) / ratio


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
    *,
    w_threshold,
    damping,
):
    """Eq. (8) once, all arguments checked: ``KinematicControlLaw(...)(J, h_tilde, v_hd, v0)``.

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
    K, L_K, D, L_D, W, w_threshold, damping
        As in :class:`KinematicControlLaw` (scalars are broadcast).

    Returns
    -------
    KinematicControlResult
        Named tuple ``(v_c, w, damped, scaled)``, ``scaled`` always False (no limits).
    """
    J = _jacobian(J)
    m, n = J.shape
    h_tilde = _vector("h_tilde", h_tilde, m)
    v_hd = _vector("v_hd", v_hd, m)
    v0 = _vector("v0", v0, n)
    law = KinematicControlLaw(K, L_K, D, L_D, W, w_threshold=w_threshold, damping=damping,
                              sizes=(m, n))
    return law(J, h_tilde, v_hd, v0)
