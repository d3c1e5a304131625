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

A bound of ours (off by default, the paper's law exactly): the *projection* of the
update law onto a box ``lower <= chi_hat <= upper`` (:func:`projected_chi_hat_dot`):
``chi_hat_dot_i = 0`` while ``chi_hat_i`` is on a face of the box and eq. (30) points
out of it, eq. (30) otherwise.  The box is invariant (the estimate cannot run away
when the platform is blocked and ``v_tilde`` stays large), and inside it the law is
eq. (30) unchanged.

The set the model allows (ours, on by default in a scenario;
:func:`physical_parameter_box`).  Eq. (3)'s ``M = H^-1 (M_bar + D)`` and ``C = H^-1
(C_bar + P)`` written out for the unicycle (De La Cruz & Carelli 2008, eq. 3; Martins et
al. 2008) give the thetas in terms of the platform's physics: mass ``m``, yaw inertia
``I_z``, wheel radius ``r``, track ``d``, the distance ``b`` of the centre of mass ahead of
the wheel axle, the motors' constants ``k_a``, ``k_b``, ``R_a``, the wheels' inertia
``I_e`` and friction ``B_e``, and the low-level PD gains ``k_PT, k_PR > 0``, ``k_DT, k_DR
>= 0`` (the tyre's radius taken equal to the wheel's ``r``)::

    theta_1 = [R_a/k_a (m r^2 + 2 I_e) + 2 r k_DT] / (2 r k_PT)                 > 0
    theta_2 = [R_a/k_a (I_e d^2 + 2 r^2 (I_z + m b^2)) + 2 r d k_DR] / (2 r d k_PR) > 0
    theta_3 = R_a m b r / (2 k_a k_PT)                                           ~ b
    theta_4 = R_a/k_a (k_a k_b/R_a + B_e) / (r k_PT) + 1                         > 0
    theta_5 = R_a m b r / (d k_a k_PR)                                           ~ b
    theta_6 = R_a/k_a (k_a k_b/R_a + B_e) d / (2 r k_PR) + 1                     > 0

theta_1, theta_2 (time constants: inertia over gain), theta_4, theta_6 (damping over gain,
plus one) are positive whatever the robot; theta_3 and theta_5 are ``m b`` times
positive constants, so they carry the sign of ``b`` (zero for ``b = 0``).  The set is
the box ``s_i theta_i in [|theta_i(0)| / f, f |theta_i(0)|]`` with ``s = [1, 1, sign b,
1, sign b, 1]`` (for ``b = 0``, theta_3 and theta_5 only in ``[-f |theta_i(0)|,
f |theta_i(0)|]``) and ``f > 1`` a factor: within it the estimate keeps the model's
signs and stays within a factor of what was identified.  The update law is projected
onto it as onto any box (:func:`projected_chi_hat_dot`), the intersection of all the
boxes in use (:func:`intersect_boxes`).  A projection keeps Theorem 2's argument when
the true chi is in the box: ``V`` (eq. 34) holds the parameters through ``1/2
(chi_hat - chi)^T gamma (chi_hat - chi)`` with ``gamma`` diagonal, so ``V_dot`` holds
``(chi_hat_i - chi_i) gamma_i chi_hat_dot_i`` for each i.  On a face the rate removed
points out of the box, the way ``chi_hat_i - chi_i`` points when chi is inside: the
term it contributed is >= 0, and removing it only makes ``V_dot`` smaller (Ioannou &
Sun 1996, sec. 8.5.2).

In continuous time the projected law never leaves the box; a discrete integration
(explicit Euler at the plant step) can step past a face by one step's change, which for
theta_3 (a box a few thousandths wide, a rate of several per second) is a sign change.
The estimate is therefore the state clipped to the box (:func:`clip_to_box`; equal to
the state in exact arithmetic), used in v_ref, in eq. (30) and as the block's output,
and a state past a face returns to it with the time constant
:data:`RETURN_TIME` (a term that is zero inside the box).

Saturation with anti-windup (ours, on by default; :func:`saturate`,
:func:`anti_windup`).  ``v_ref`` is limited to the robot's firmware limits (what the
firmware would clamp it to anyway) and the unsaturated demand ``Phi chi_hat`` stays
available.  While a channel saturates, the robot does not receive what the law asks,
so ``v_tilde`` no longer measures the parameters' error on that channel: the parameters
its row of Phi drives are frozen (the u row: theta_1, theta_3, theta_4; the omega row:
theta_2, theta_5, theta_6; :data:`PLATFORM_ROW_PARAMETERS`).  Freezing sets
``chi_hat_dot_i = 0``, which keeps ``chi_hat`` in any box it is projected onto.  (While
a channel saturates the loop is not the paper's, and no theorem speaks for it; the
freeze only keeps the estimate from winding up meanwhile.)

Composite adaptation (ours, off by default).  Eq. (30) learns from the velocity error
alone.  The composite law of Slotine & Li (1989, "Composite adaptive control of robot
manipulators") adds the error with which the model (3) predicts the references the robot
received.  Filtering both sides of ``Y(v, v_dot) chi = v_ref`` (eq. 3 with ``v_c = v``,
``sigma = v_dot``) by ``L = 1 / (tau p + 1)`` gives ``Y_f chi = L v_ref`` without any
acceleration (:func:`filtered_model_regressor`), so the prediction error ``e = Y_f
chi_hat - L v_ref`` (:func:`prediction_error`) is ``Y_f (chi_hat - chi)`` when the model
holds, and the law becomes::

    chi_hat' = gamma^-1 (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)

with ``K_e`` positive diagonal.  The new term adds ``-(chi_hat - chi)^T Y_f^T K_e Y_f
(chi_hat - chi) <= 0`` to ``V_dot`` of eq. (34), so Theorem 2's argument holds; under
persistent excitation of ``Y_f`` it drives chi_hat to chi.  ``L v_ref`` filters the
references the robot received (saturated): the term stays valid while a channel
saturates and is not frozen there.

A least-squares gain for the composite law (ours, off by default; Slotine & Li 1991,
*Applied Nonlinear Control*, sec. 8.8).  With a constant ``gamma^-1`` the estimate
keeps answering whatever the model (3) does not capture, and never settles.  With the
gain ``P(t)`` in its place::

    chi_hat' = P (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)
    P'       = lambda (1 - tr P_r / tr P_r(0)) P_r - K_e,r (P_r y_r)(P_r y_r)^T   per row r

``P(0) = gamma^-1``, and ``P`` stays block diagonal: one 3 x 3 block ``P_r`` per row of
the regressor (the u row's theta_1, theta_3, theta_4 and the omega row's theta_2,
theta_5, theta_6, :data:`PLATFORM_ROW_PARAMETERS`), ``y_r`` that row of ``Y_f`` on its
three parameters (:func:`least_squares_gain_derivative`).  ``P^-1`` grows by
``Y_f^T K_e Y_f`` (the information the data carry) and shrinks by the forgetting
``lambda >= 0``, bounded so that ``tr P_r <= tr P_r(0)`` (bounded-gain forgetting):
without forgetting the gain decays like ``1 / t`` along the excited directions and
the estimate settles.  With ``V = ... + 1/2 (chi_hat - chi)^T P^-1 (chi_hat - chi)``
in place of eq. (34)'s ``gamma`` term, ``(P^-1)' = Y_f^T K_e Y_f - lambda P^-1``
gives ``V_dot`` = eq. (34)'s terms ``- 1/2 e^T K_e e - lambda/2 (chi_hat - chi)^T P^-1
(chi_hat - chi)``: Theorem 2's argument holds.  A box is then projected onto in the
metric of ``P`` (:func:`gain_projected`, Ioannou & Sun 1996, sec. 4.10): on a face the
rate becomes ``f - P e_i f_i / P_ii``, which removes the component leaving the face and
keeps the ``V_dot`` term it contributed ``<= 0``.

Diagonal matrices (``K_v``, ``L_v``, ``H``, ``gamma``, ``Gamma``) are passed as
1-D arrays of their diagonals (scalars are broadcast).  The signals (velocities,
``sigma``, ``Phi``, ``chi_hat``) may be float arrays or arrays of
``pydrake.symbolic`` expressions: the C++ compensator is generated by calling these
functions on symbolic variables (:mod:`drake_mm.control.systems.dynamic_compensator`).  Only the first two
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
    "projected_chi_hat_dot",
    "PLATFORM_ROW_PARAMETERS",
    "physical_parameter_box",
    "intersect_boxes",
    "clip_to_box",
    "saturate",
    "saturated_channels",
    "anti_windup",
    "dead_zone",
    "N_PREDICTION_FILTERS",
    "prediction_filter_derivative",
    "filtered_model_regressor",
    "prediction_error",
    "N_GAIN_STATES",
    "gain_matrix",
    "gain_entries",
    "least_squares_gain_derivative",
    "gain_projected",
    "PlatformCompensationLaw",
]

#: Number of platform dynamic parameters ``theta_1 .. theta_6``.
N_CHI_PLATFORM = 6

#: s, the time constant with which a state stepped past a face of the projection's box
#: returns to it (ours; explicit Euler is stable on it for steps below 2 RETURN_TIME).
RETURN_TIME = 0.05

#: Number of states of the composite adaptation's filters (:func:`prediction_filter_derivative`).
N_PREDICTION_FILTERS = 6

#: The parameters (0-based indices of chi) each row of the platform regressor drives:
#: the u row theta_1, theta_3, theta_4; the omega row theta_2, theta_5, theta_6.
PLATFORM_ROW_PARAMETERS = ((0, 2, 3), (1, 4, 5))

#: Number of states of the least-squares gain (:func:`gain_matrix`): per row of the
#: platform regressor, the 6 upper-triangular entries of its symmetric 3 x 3 block.
N_GAIN_STATES = 12

#: The (row, column) pairs within a 3 x 3 block, in the order of the gain's states.
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def _signal(value):
    """A float array, or an object array of symbolic expressions left as it is."""
    a = np.asarray(value)
    return a if a.dtype == object else a.astype(float)


def _vector(name, value, size=None, min_size=None):
    a = _signal(value)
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
    a = _signal(value)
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
    return _velocity_error(v_c, v)


def _velocity_error(v_c, v):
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
    return _sigma(v_c_dot, v_tilde, K_v, L_v)


def _sigma(v_c_dot, v_tilde, K_v, L_v):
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
    return _platform_regressor(v, v_c, sigma)


def _platform_regressor(v, v_c, sigma):
    w = v[1]
    u_c, w_c = v_c[0], v_c[1]
    symbolic = object in (v.dtype, v_c.dtype, sigma.dtype)
    Phi = np.zeros((2, N_CHI_PLATFORM), dtype=object if symbolic else float)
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
    return Phi @ chi_hat  # eq. (29), as PlatformCompensationLaw.v_ref_platform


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
    return _chi_hat_dot(Phi, H, v_tilde, gamma, Gamma, chi_hat)


def _chi_hat_dot(Phi, H, v_tilde, gamma, Gamma, chi_hat):
    return (Phi.T @ (H * v_tilde) - Gamma * chi_hat) / gamma  # eq. (30)


def projected_chi_hat_dot(chi_hat_dot, chi_hat, lower, upper):
    """The update law projected onto the box ``lower <= chi_hat <= upper`` (ours).

    Component-wise::

        0              if chi_hat_i >= upper_i and chi_hat_dot_i > 0
        0              if chi_hat_i <= lower_i and chi_hat_dot_i < 0
        chi_hat_dot_i  otherwise

    i.e. ``chi_hat_dot - [chi_hat >= upper] max(chi_hat_dot, 0) - [chi_hat <= lower]
    min(chi_hat_dot, 0)``: the law (e.g. eq. 30) inside the box and along its faces,
    nothing that leaves it.

    Parameters
    ----------
    chi_hat_dot : array_like, shape (l,)
        The unprojected law (:func:`chi_hat_derivative`).
    chi_hat : array_like, shape (l,)
        Current estimate.
    lower, upper : array_like, shape (l,)
        The box (floats, ``lower <= upper``).

    Returns
    -------
    ndarray, shape (l,)
        Floats, or symbolic expressions (``if_then_else``) when an input is symbolic.
    """
    chi_hat_dot = _vector("chi_hat_dot", chi_hat_dot)
    l = chi_hat_dot.shape[0]
    chi_hat = _vector("chi_hat", chi_hat, l)
    lower = np.asarray(_vector("lower", lower, l), dtype=float)
    upper = np.asarray(_vector("upper", upper, l), dtype=float)
    if not np.all(lower <= upper):
        raise ValueError(f"lower must be <= upper, got lower = {lower.tolist()}, upper = "
                         f"{upper.tolist()}")
    return _projected(chi_hat_dot, chi_hat, lower, upper)


def _projected(f, chi_hat, lower, upper):
    if object in (f.dtype, chi_hat.dtype):
        from pydrake.symbolic import if_then_else
        from pydrake.symbolic import max as s_max
        from pydrake.symbolic import min as s_min

        def face(i):  # an infinite face never holds: no branch for it
            out = f[i]
            if lower[i] > -np.inf:
                out = if_then_else(chi_hat[i] <= lower[i], f[i] - s_min(f[i], 0.0), out)
            if upper[i] < np.inf:
                out = if_then_else(chi_hat[i] >= upper[i], f[i] - s_max(f[i], 0.0), out)
            return out

        return np.array([face(i) for i in range(f.shape[0])], dtype=object)
    f = np.asarray(f, dtype=float)
    out = np.where(chi_hat >= upper, np.minimum(f, 0.0), f)
    return np.where(chi_hat <= lower, np.maximum(out, 0.0), out)


def physical_parameter_box(chi_hat0, factor, b=None):
    """The box of the platform's chi that the model (3) allows (ours; module docstring).

    ``s_i chi_i in [|chi_hat0_i| / factor, factor |chi_hat0_i|]`` with the signs
    ``s = [1, 1, sign b, 1, sign b, 1]`` of eq. (3)'s definitions of theta_1 .. theta_6;
    for ``b = 0``, theta_3 and theta_5 within ``[-factor |chi_hat0_i|, factor
    |chi_hat0_i|]``.

    Parameters
    ----------
    chi_hat0 : array_like, shape (6,)
        The initial estimate (the identified chi with its error).
    factor : float
        > 1: how far (as a factor) each magnitude may move from ``|chi_hat0_i|``.
    b : float or None
        m, the distance of the platform's centre of mass ahead of the wheel axle, from
        the robot's model.  None: the signs of theta_3, theta_5 are those of
        ``chi_hat0`` (e.g. to draw the box of a compensator built with ``b``).

    Returns
    -------
    (lower, upper) : two float arrays, shape (6,).

    Raises
    ------
    ValueError
        when ``factor <= 1``, an entry of ``chi_hat0`` is zero (where a sign is needed)
        or has the sign opposite to the model's (chi_hat0 outside the set).
    """
    chi0 = np.asarray(_vector("chi_hat0", chi_hat0, N_CHI_PLATFORM), dtype=float)
    factor = float(factor)
    if not (np.isfinite(factor) and factor > 1.0):
        raise ValueError(f"factor must be finite and > 1, got {factor!r}")
    if b is not None and not np.isfinite(b):
        raise ValueError(f"b must be finite, got {b!r}")
    s_b = np.sign(chi0[[2, 4]]) if b is None else np.full(2, np.sign(float(b)))
    signs = np.array([1.0, 1.0, s_b[0], 1.0, s_b[1], 1.0])     # eq. (3)'s thetas
    magnitude = np.abs(chi0)
    lower, upper = signs * magnitude / factor, signs * magnitude * factor
    lower, upper = np.minimum(lower, upper), np.maximum(lower, upper)   # s = -1 faces
    free_sign = signs == 0.0                                   # b = 0: theta_3, theta_5
    lower[free_sign], upper[free_sign] = -factor * magnitude[free_sign], \
        factor * magnitude[free_sign]
    names = [f"theta_{i + 1}" for i in range(N_CHI_PLATFORM)]
    for i in np.flatnonzero(~free_sign):
        if chi0[i] == 0.0 or np.sign(chi0[i]) != signs[i]:
            want = "> 0" if signs[i] > 0 else "< 0"
            why = f" (the sign of b = {b:g} m)" if i in (2, 4) and b is not None else ""
            raise ValueError(f"chi_hat0 {names[i]} = {chi0[i]:g}: the model's set needs "
                             f"{want}{why}")
    return lower, upper


def intersect_boxes(*boxes):
    """The intersection of boxes ``(lower, upper)``, None entries skipped.

    Returns
    -------
    (lower, upper) or None (no box given).

    Raises
    ------
    ValueError
        when the intersection is empty.
    """
    boxes = [b for b in boxes if b is not None]
    if not boxes:
        return None
    lower = np.max([np.asarray(b[0], dtype=float) for b in boxes], axis=0)
    upper = np.min([np.asarray(b[1], dtype=float) for b in boxes], axis=0)
    if not np.all(lower <= upper):
        raise ValueError(f"the boxes do not intersect: lower = {lower.tolist()}, upper = "
                         f"{upper.tolist()}")
    return lower, upper


def _choose(condition, if_true, if_false):
    """``if_true if condition else if_false`` for a bool, ``if_then_else`` for a symbolic
    ``Formula``."""
    if isinstance(condition, (bool, np.bool_)):
        return if_true if condition else if_false
    from pydrake.symbolic import if_then_else

    return if_then_else(condition, if_true, if_false)


def clip_to_box(x, lower, upper):
    """``x`` clipped component-wise to ``[lower, upper]`` (floats or symbolic; an
    infinite face never clips).

    Parameters
    ----------
    x : array_like, shape (l,)
    lower, upper : array_like, shape (l,), floats, ``lower <= upper``.

    Returns
    -------
    ndarray, shape (l,)
    """
    x = _vector("x", x)
    lower = np.asarray(_vector("lower", lower, x.shape[0]), dtype=float)
    upper = np.asarray(_vector("upper", upper, x.shape[0]), dtype=float)
    return _clip(x, lower, upper)


def _clip(x, lower, upper):
    if x.dtype != object:
        return np.clip(x, lower, upper)

    def one(i):
        out = x[i]
        if lower[i] > -np.inf:
            out = _choose(x[i] < lower[i], lower[i] + 0.0 * x[i], out)
        if upper[i] < np.inf:
            out = _choose(x[i] > upper[i], upper[i] + 0.0 * x[i], out)
        return out

    return np.array([one(i) for i in range(x.shape[0])], dtype=object)


def saturate(v, limits):
    """``v`` limited to ``[-limits, limits]`` component-wise (the firmware's clamp).

    Parameters
    ----------
    v : array_like, shape (n,)
        Floats or ``pydrake.symbolic`` expressions.
    limits : array_like, shape (n,)
        Positive floats.

    Returns
    -------
    ndarray, shape (n,)
    """
    v = _vector("v", v)
    limits = np.asarray(_vector("limits", limits, v.shape[0]), dtype=float)
    return _saturate(v, limits)


def _saturate(v, limits):
    return _clip(v, -limits, limits)


def saturated_channels(v, limits):
    """``|v_i| > limits_i`` for each channel (bools, or symbolic Formulas)."""
    v = _vector("v", v)
    limits = np.asarray(_vector("limits", limits, v.shape[0]), dtype=float)
    return [abs(v[i]) > limits[i] for i in range(v.shape[0])]


def anti_windup(chi_hat_dot, v_demand, limits):
    """The update law frozen on the saturated platform channels (ours).

    ``chi_hat_dot_j = 0`` for the parameters j of the u row of Phi (theta_1, theta_3,
    theta_4) while ``|u_demand| > u_max``, and of the omega row (theta_2, theta_5,
    theta_6) while ``|omega_demand| > omega_max``; the law unchanged otherwise.

    Parameters
    ----------
    chi_hat_dot : array_like, shape (6,)
        The update law (eq. 30, projected or not).
    v_demand : array_like, shape (>= 2,)
        The unsaturated v_ref (``Phi chi_hat`` on the platform channels).
    limits : array_like, shape (>= 2,)
        Positive limits of the same channels (the firmware's).

    Returns
    -------
    ndarray, shape (6,): floats, or symbolic expressions (``if_then_else``).
    """
    f = _vector("chi_hat_dot", chi_hat_dot, N_CHI_PLATFORM)
    v_demand = _vector("v_demand", v_demand, min_size=2)
    limits = np.asarray(_vector("limits", limits, min_size=2), dtype=float)
    return _anti_windup(f, v_demand, limits)


def _anti_windup(f, v_demand, limits):
    out = np.array(f, dtype=object if object in (f.dtype, v_demand.dtype) else float)
    for row, params in enumerate(PLATFORM_ROW_PARAMETERS):
        over = abs(v_demand[row]) > limits[row]
        for j in params:
            out[j] = _choose(over, 0.0 * f[j], f[j])
    return out


def dead_zone(v_tilde, delta):
    """``v_tilde`` with a dead zone of half-width ``delta`` (ours; module docstring).

    Component-wise ``v_tilde_i - clip(v_tilde_i, -delta_i, delta_i)``: zero while
    ``|v_tilde_i| <= delta_i``, ``v_tilde_i -+ delta_i`` beyond (continuous).

    Parameters
    ----------
    v_tilde : array_like, shape (n,)
        Velocity error (eq. 26): floats or ``pydrake.symbolic`` expressions.
    delta : array_like, shape (n,)
        Half-widths, finite and >= 0 (0: no dead zone on that channel).

    Returns
    -------
    ndarray, shape (n,)
    """
    v_tilde = _vector("v_tilde", v_tilde)
    delta = np.asarray(_vector("delta", delta, v_tilde.shape[0]), dtype=float)
    if not np.all(np.isfinite(delta) & (delta >= 0)):
        raise ValueError(f"delta must be finite and >= 0, got {delta.tolist()}")
    return _dead_zone(v_tilde, delta)


def _dead_zone(v_tilde, delta):
    inside = _clip(v_tilde, -delta, delta)
    if v_tilde.dtype != object:
        return v_tilde - inside
    return np.array([x - c for x, c in zip(v_tilde, inside)], dtype=object)


def prediction_filter_derivative(z, v, v_ref, tau):
    """Rates of the prediction-error filters ``L = 1 / (tau p + 1)`` (ours; composite
    adaptation, module docstring).

    ``z = [L u, L omega, L omega^2, L (u omega), L u_ref, L omega_ref]`` and
    ``z_dot = ([u, omega, omega^2, u omega, u_ref, omega_ref] - z) / tau``.

    Parameters
    ----------
    z : array_like, shape (6,)
        The filters' states.
    v : array_like, shape (>= 2,)
        Measured velocities (``u``, ``omega`` used).
    v_ref : array_like, shape (>= 2,)
        The references the robot received (``u_ref``, ``omega_ref`` used).
    tau : float
        s, > 0.

    Returns
    -------
    ndarray, shape (6,)
    """
    z = _vector("z", z, N_PREDICTION_FILTERS)
    v = _vector("v", v, min_size=2)
    v_ref = _vector("v_ref", v_ref, min_size=2)
    return _filter_dot(z, v, v_ref, _diagonal("tau", tau, 1)[0])


def _filter_dot(z, v, v_ref, tau):
    u, w = v[0], v[1]
    raw = np.array([u, w, w * w, u * w, v_ref[0], v_ref[1]],
                   dtype=object if object in (z.dtype, v.dtype, v_ref.dtype) else float)
    return (raw - z) / tau


def filtered_model_regressor(z, v, tau):
    """The regressor of eq. (3)'s model filtered by ``L = 1 / (tau p + 1)``, shape (2, 6).

    Eq. (3) for the platform is ``Y(v, v_dot) chi = v_ref`` with ``Y = [[u_dot, 0,
    -omega^2, u, 0, 0], [0, omega_dot, 0, 0, u omega, omega]]``
    (:func:`platform_regressor` with ``v_c = v``, ``sigma = v_dot``).  Filtered, ``L Y
    chi = L v_ref``, where ``L u_dot = (u - L u) / tau`` needs no acceleration::

        Y_f = [[(u - z_0) / tau, 0, -z_2, z_0, 0,   0  ],
               [0, (omega - z_1) / tau, 0, 0, z_3, z_1]]

    Parameters
    ----------
    z : array_like, shape (6,)
        The filters' states (:func:`prediction_filter_derivative`).
    v : array_like, shape (>= 2,)
        Measured velocities.
    tau : float
        s, the filters' time constant.

    Returns
    -------
    Y_f : ndarray, shape (2, 6)
    """
    z = _vector("z", z, N_PREDICTION_FILTERS)
    v = _vector("v", v, min_size=2)
    return _filtered_regressor(z, v, _diagonal("tau", tau, 1)[0])


def _filtered_regressor(z, v, tau):
    Y = np.zeros((2, N_CHI_PLATFORM), dtype=object if object in (z.dtype, v.dtype) else float)
    Y[0, 0] = (v[0] - z[0]) / tau    # L u_dot
    Y[0, 2] = -z[2]                  # -L omega^2
    Y[0, 3] = z[0]                   # L u
    Y[1, 1] = (v[1] - z[1]) / tau    # L omega_dot
    Y[1, 4] = z[3]                   # L (u omega)
    Y[1, 5] = z[1]                   # L omega
    return Y


def prediction_error(Y_f, chi_hat, z):
    """``e = Y_f chi_hat - L v_ref``: the filtered model's prediction of the references
    the robot received, minus those references filtered (zero at the true chi when the
    model holds).

    Parameters
    ----------
    Y_f : array_like, shape (2, 6)
        :func:`filtered_model_regressor`.
    chi_hat : array_like, shape (6,)
    z : array_like, shape (6,)
        The filters' states; ``z[4:6] = L v_ref``.

    Returns
    -------
    e : ndarray, shape (2,)
    """
    Y_f = _matrix("Y_f", Y_f)
    chi_hat = _vector("chi_hat", chi_hat, N_CHI_PLATFORM)
    z = _vector("z", z, N_PREDICTION_FILTERS)
    return Y_f @ chi_hat - z[4:6]


def gain_matrix(p):
    """The least-squares gain ``P`` (6 x 6, block diagonal, symmetric) from its states.

    Parameters
    ----------
    p : array_like, shape (12,)
        Per row ``r`` of the regressor (:data:`PLATFORM_ROW_PARAMETERS`), the entries
        ``(0,0), (0,1), (0,2), (1,1), (1,2), (2,2)`` of the block ``P_r`` on that row's
        parameters.

    Returns
    -------
    P : ndarray, shape (6, 6)
    """
    return _gain_matrix(_vector("p", p, N_GAIN_STATES))


def _gain_matrix(p):
    P = np.zeros((N_CHI_PLATFORM, N_CHI_PLATFORM), dtype=object if p.dtype == object
                 else float)
    if p.dtype == object:
        P[:] = 0.0 * p[0]
    for r, params in enumerate(PLATFORM_ROW_PARAMETERS):
        for k, (a, b) in enumerate(_UPPER):
            P[params[a], params[b]] = P[params[b], params[a]] = p[6 * r + k]
    return P


def gain_entries(P):
    """The 12 states of a block-diagonal gain ``P`` (the inverse of :func:`gain_matrix`)."""
    P = _matrix("P", P)
    if P.shape != (N_CHI_PLATFORM, N_CHI_PLATFORM):
        raise ValueError(f"P must be 6 x 6, got {P.shape}")
    return _gain_entries(P)


def _gain_entries(P):
    return np.array([P[params[a], params[b]] for params in PLATFORM_ROW_PARAMETERS
                     for a, b in _UPPER], dtype=P.dtype)


def least_squares_gain_derivative(p, Y_f, K_e, forgetting, trace0):
    """Rates of the least-squares gain's states (ours; module docstring).

    Per row ``r``: ``P_r' = lambda (1 - tr P_r / tr P_r(0)) P_r - K_e,r (P_r y_r)(P_r
    y_r)^T`` with ``y_r`` the row of ``Y_f`` on the row's three parameters.

    Parameters
    ----------
    p : array_like, shape (12,)
        The gain's states (:func:`gain_matrix`).
    Y_f : array_like, shape (2, 6)
        The filtered regressor (:func:`filtered_model_regressor`).
    K_e : array_like, shape (2,) or scalar
        Positive weights of the prediction error.
    forgetting : float
        1/s, ``lambda >= 0`` (0: no forgetting, the gain only decays).
    trace0 : array_like, shape (2,)
        ``tr P_r(0)`` of each row's block (> 0): the bound of the forgetting.

    Returns
    -------
    ndarray, shape (12,)
    """
    p = _vector("p", p, N_GAIN_STATES)
    Y_f = _matrix("Y_f", Y_f)
    K_e = _diagonal("K_e", K_e, 2)
    trace0 = _diagonal("trace0", trace0, 2)
    forgetting = float(forgetting)
    if not (np.isfinite(forgetting) and forgetting >= 0):
        raise ValueError(f"forgetting must be finite and >= 0, got {forgetting}")
    return _gain_dot(p, Y_f, K_e, forgetting, trace0)


def _gain_dot(p, Y_f, K_e, forgetting, trace0):
    P = _gain_matrix(p)
    rates = []
    for r, params in enumerate(PLATFORM_ROW_PARAMETERS):
        idx = list(params)
        P_r = P[np.ix_(idx, idx)]
        Py = P_r @ Y_f[r, idx]
        P_dot = -K_e[r] * np.outer(Py, Py)
        if forgetting > 0:
            trace = P_r[0, 0] + P_r[1, 1] + P_r[2, 2]
            P_dot = P_dot + forgetting * (1.0 - trace / trace0[r]) * P_r
        rates.extend(P_dot[a, b] for a, b in _UPPER)
    return np.array(rates, dtype=object if object in (p.dtype, Y_f.dtype) else float)


def gain_projected(f, P, chi_hat, lower, upper):
    """A rate ``f = P tau`` projected onto the box in the metric of ``P`` (ours).

    For each face ``i`` where ``chi_hat_i`` is on it and ``f_i`` points out of the box
    (``chi_hat_i >= upper_i`` and ``f_i > 0``, or ``chi_hat_i <= lower_i`` and ``f_i <
    0``), the step ``- P e_i f_i / P_ii`` (Ioannou & Sun 1996, sec. 4.10), each from the
    unprojected ``f``: with one active face per row it sets ``f_i = 0`` and keeps
    ``(chi_hat - chi)^T P^-1 f`` from growing; with a diagonal ``P`` the result is
    :func:`projected_chi_hat_dot`'s whatever the faces.  With several active faces in
    a row and a ``P`` not diagonal it is an approximation; the compensator's estimate
    is its state clipped to the box (:func:`clip_to_box`), so it never leaves the box
    either way.

    Parameters
    ----------
    f : array_like, shape (6,)
    P : array_like, shape (6, 6)
        Symmetric positive definite (:func:`gain_matrix`).
    chi_hat : array_like, shape (6,)
    lower, upper : array_like, shape (6,), floats, ``lower <= upper``.

    Returns
    -------
    ndarray, shape (6,)
    """
    f = _vector("f", f, N_CHI_PLATFORM)
    P = _matrix("P", P)
    chi_hat = _vector("chi_hat", chi_hat, N_CHI_PLATFORM)
    lower = np.asarray(_vector("lower", lower, N_CHI_PLATFORM), dtype=float)
    upper = np.asarray(_vector("upper", upper, N_CHI_PLATFORM), dtype=float)
    if not np.all(lower <= upper):
        raise ValueError(f"lower must be <= upper, got lower = {lower.tolist()}, upper = "
                         f"{upper.tolist()}")
    return _gain_projected(f, P, chi_hat, lower, upper)


def _gain_projected(f, P, chi_hat, lower, upper):
    symbolic = object in (f.dtype, P.dtype, chi_hat.dtype)
    f = np.array(f, dtype=object if symbolic else float)
    out = f.copy()
    for params in PLATFORM_ROW_PARAMETERS:     # P is block diagonal: faces act per row
        for i in params:
            if lower[i] == -np.inf and upper[i] == np.inf:
                continue
            leaves = _leaves(f[i], chi_hat[i], lower[i], upper[i])
            for j in params:   # each face's step from the unprojected rate: no nesting
                out[j] = out[j] - _choose(leaves, P[j, i] * f[i] / P[i, i], 0.0 * f[i])
    return out


def _leaves(f_i, chi_i, lower_i, upper_i):
    """Whether the rate ``f_i`` leaves the box at ``chi_i`` (a bool, or a symbolic
    Formula)."""
    out = False
    if upper_i < np.inf:
        out = _or(out, _and(chi_i >= upper_i, f_i > 0.0))
    if lower_i > -np.inf:
        out = _or(out, _and(chi_i <= lower_i, f_i < 0.0))
    return out


def _and(a, b):
    if isinstance(a, (bool, np.bool_)):
        return b if a else False
    if isinstance(b, (bool, np.bool_)):
        return a if b else False
    from pydrake.symbolic import logical_and

    return logical_and(a, b)


def _or(a, b):
    if isinstance(a, (bool, np.bool_)):
        return True if a else b
    if isinstance(b, (bool, np.bool_)):
        return True if b else a
    from pydrake.symbolic import logical_or

    return logical_or(a, b)

class PlatformCompensationLaw:
    """Eqs. (26)-(30) for the platform, with the gains checked once (the loop's law).

    The calls run the same bodies as :func:`velocity_error`, :func:`sigma_term`,
    :func:`platform_regressor`, :func:`compensation_law`, :func:`chi_hat_derivative`,
    :func:`projected_chi_hat_dot`, :func:`saturate` and :func:`anti_windup`, without
    re-checking their arguments: on float arrays in the Python implementation, on
    symbolic arrays to generate the C++ one.

    Parameters
    ----------
    H : (2,) weights of the update law.
    K_v, L_v : (2,) gain and saturation of eq. (28).
    gamma : (6,) adaptation gains' inverse scale; Gamma : (6,) leakage (>= 0).
    box : None (the paper's eq. 30) or (lower, upper), each (6,): the update law is
        projected onto that box (:func:`projected_chi_hat_dot`; ours).
    limits : None (the paper's v_ref) or (n,) positive limits of v_ref's channels
        (platform first): v_ref saturates there and the adaptation is frozen on the
        saturated platform channels (:func:`saturate`, :func:`anti_windup`; ours).

    prediction : None (the paper's eq. 30) or (K_e, tau): K_e (2,) positive weights of
        the prediction error and tau (s) its filters' time constant (composite
        adaptation: :meth:`prediction_term`, :meth:`filter_dot`; ours).

    dead_zone : None (the paper's eq. 30) or (2,) half-widths (m/s, rad/s) of the dead
        zone through which v_tilde enters eq. (30) (:func:`dead_zone`; ours).

    least_squares : None (the constant gain ``gamma^-1``) or the forgetting ``lambda``
        (1/s, >= 0) of the least-squares gain ``P(t)`` that replaces ``gamma^-1`` in the
        update law, ``P(0) = gamma^-1`` (:meth:`gain_dot`, :meth:`initial_gain`; ours,
        needs ``prediction``).

    Notes
    -----
    With a box, the estimate is the state ``x`` clipped to it (:meth:`estimate`) and
    :meth:`chi_hat_dot` is the state's rate (module docstring).
    """

    def __init__(self, H, K_v, L_v, gamma, Gamma, box=None, limits=None, prediction=None,
                 dead_zone=None, least_squares=None):
        self.H = _diagonal("H", H, 2)
        self.K_v = _diagonal("K_v", K_v, 2)
        self.L_v = _diagonal("L_v", L_v, 2)
        self.gamma = _diagonal("gamma", gamma, N_CHI_PLATFORM)
        self.Gamma = _diagonal("Gamma", Gamma, N_CHI_PLATFORM, allow_zero=True)
        self.box = None
        if box is not None:
            lower, upper = (np.asarray(_vector(name, b, N_CHI_PLATFORM), dtype=float)
                            for name, b in zip(("lower", "upper"), box))
            if not np.all(lower <= upper):
                raise ValueError(f"box: lower must be <= upper, got {lower.tolist()}, "
                                 f"{upper.tolist()}")
            self.box = (lower, upper)
        self.limits = None
        if limits is not None:
            limits = np.asarray(_vector("limits", limits, min_size=2), dtype=float)
            if not np.all(np.isfinite(limits) & (limits > 0)):
                raise ValueError(f"limits must be finite and > 0, got {limits.tolist()}")
            self.limits = limits
        self.prediction = None
        if prediction is not None:
            K_e, tau = prediction
            self.prediction = (_diagonal("K_e", K_e, 2), _diagonal("tau", tau, 1)[0])
        self.dead_zone = None
        if dead_zone is not None:
            delta = np.asarray(_vector("dead_zone", dead_zone, 2), dtype=float)
            if not np.all(np.isfinite(delta) & (delta >= 0)):
                raise ValueError(f"dead_zone must be finite and >= 0, got {delta.tolist()}")
            self.dead_zone = delta if np.any(delta > 0) else None
        self.least_squares = None
        if least_squares is not None:
            if self.prediction is None:
                raise ValueError("least_squares needs prediction (K_e, tau): the gain "
                                 "decays by the filtered regressor Y_f")
            forgetting = float(least_squares)
            if not (np.isfinite(forgetting) and forgetting >= 0):
                raise ValueError(f"least_squares forgetting must be finite and >= 0, got "
                                 f"{least_squares!r}")
            self.least_squares = forgetting

    def regressor(self, v_c, v_c_dot, v):
        """(Phi, v_tilde) from the full velocity vectors (platform entries used)."""
        v_tilde = _velocity_error(v_c[:2], v[:2])                             # eq. 26
        sigma = _sigma(v_c_dot[:2], v_tilde, self.K_v, self.L_v)              # eq. 28
        return _platform_regressor(v, v_c, sigma), v_tilde

    def estimate(self, x):
        """chi_hat: the state ``x`` clipped to the box (``x`` itself without one)."""
        if self.box is None:
            return x
        return _clip(_signal(x), *self.box)

    def v_ref_platform(self, Phi, chi_hat):
        """[u_ref, omega_ref] = Phi chi_hat (eq. 29), unsaturated (the demand)."""
        return Phi @ chi_hat

    def saturate(self, v_demand):
        """``v_demand`` (the full v_ref, platform first) within the limits; unchanged
        without limits."""
        if self.limits is None:
            return v_demand
        return _saturate(_signal(v_demand), self.limits)

    def filter_dot(self, z, v, v_ref):
        """Rates of the prediction-error filters (:func:`prediction_filter_derivative`)."""
        return _filter_dot(_signal(z), _signal(v), _signal(v_ref), self.prediction[1])

    def prediction_term(self, z, v, chi_hat):
        """``-gamma^-1 Y_f^T K_e e`` (composite adaptation, ours; module docstring); with
        the least-squares gain ``-Y_f^T K_e e`` (the gain applied by :meth:`chi_hat_dot`)."""
        K_e, tau = self.prediction
        Y_f = _filtered_regressor(_signal(z), _signal(v), tau)
        e = Y_f @ chi_hat - _signal(z)[4:6]
        if self.least_squares is not None:
            return -(Y_f.T @ (K_e * e))
        return -(Y_f.T @ (K_e * e)) / self.gamma

    def initial_gain(self):
        """The least-squares gain's states at the start: ``P(0) = gamma^-1``
        (:func:`gain_entries`)."""
        return _gain_entries(np.diag(1.0 / self.gamma))

    def gain_dot(self, p, z, v):
        """Rates of the least-squares gain's states (:func:`least_squares_gain_derivative`),
        bounded by ``tr P_r(0)`` of :meth:`initial_gain`."""
        K_e, tau = self.prediction
        Y_f = _filtered_regressor(_signal(z), _signal(v), tau)
        trace0 = np.array([sum(1.0 / self.gamma[i] for i in params)
                           for params in PLATFORM_ROW_PARAMETERS])
        return _gain_dot(_signal(p), Y_f, K_e, self.least_squares, trace0)

    def chi_hat_dot(self, Phi, v_tilde, x, v_demand=None, extra=None, p=None):
        """The state's rate: the update law with sigma-modification (eq. 30) at the
        estimate ``chi_hat = estimate(x)``, frozen on the platform channels where
        ``v_demand`` (the unsaturated v_ref) is beyond the limits if limits are given,
        with v_tilde through the dead zone if one is given,
        plus ``extra`` (e.g. :meth:`prediction_term`); with a box, projected onto it,
        plus ``(chi_hat - x) / RETURN_TIME`` (zero inside it) (all but eq. 30 ours).

        With the least-squares gain, ``p`` are its states (:func:`gain_matrix`): the
        gain ``P`` takes the place of ``gamma^-1`` and a box is projected onto in its
        metric (:func:`gain_projected`).  It is :meth:`projected` of :meth:`rate`."""
        chi_hat = self.estimate(x)
        gain = None if self.least_squares is None else self.gain(p)
        return self.projected(self.rate(Phi, v_tilde, chi_hat, v_demand, extra, gain),
                              chi_hat, x, gain)

    def rate(self, Phi, v_tilde, chi_hat, v_demand=None, extra=None, gain=None):
        """The update law before the box (:meth:`chi_hat_dot`) at the estimate
        ``chi_hat``; ``gain`` is None or the least-squares gain ``P`` (6 x 6): it is
        :meth:`weighted` of :meth:`unweighted_rate`."""
        return self.weighted(self.unweighted_rate(Phi, v_tilde, chi_hat, v_demand, extra),
                             gain)

    def unweighted_rate(self, Phi, v_tilde, chi_hat, v_demand=None, extra=None):
        """:meth:`rate` before the least-squares gain is applied (the whole rate with the
        constant gain ``gamma^-1``)."""
        if self.dead_zone is not None:
            v_tilde = _dead_zone(_signal(v_tilde), self.dead_zone)           # ours
        scale = self.gamma if self.least_squares is None else np.ones(N_CHI_PLATFORM)
        f = _chi_hat_dot(Phi, self.H, v_tilde, scale, self.Gamma, chi_hat)  # eq. 30
        if self.limits is not None and v_demand is not None:
            f = _anti_windup(_signal(f), _signal(v_demand), self.limits)
        if extra is not None:
            f = f + extra
        return f

    @staticmethod
    def weighted(f, gain=None):
        """``gain @ f`` with the least-squares gain, ``f`` without it (``gain`` None)."""
        return f if gain is None else gain @ f

    def projected(self, f, chi_hat, x, gain=None):
        """The rate ``f`` (:meth:`rate`) projected onto the box at the estimate
        ``chi_hat = estimate(x)``, plus the return of a state ``x`` past a face
        (:meth:`chi_hat_dot`); ``f`` itself without a box."""
        if self.box is None:
            return f
        chi_hat = _signal(chi_hat)
        f = (_projected(f, chi_hat, *self.box) if gain is None
             else _gain_projected(_signal(f), gain, chi_hat, *self.box))
        return f + (chi_hat - _signal(x)) / RETURN_TIME

    def gain(self, p):
        """The least-squares gain ``P`` (6 x 6) from its states (:func:`gain_matrix`)."""
        return _gain_matrix(_signal(p))
