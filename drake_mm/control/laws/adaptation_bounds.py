"""Bounds of ours on the adaptive compensation: the box, saturation, the dead zone.

None is in the paper's law (eq. 30, :mod:`drake_mm.control.laws.compensation`);
within its bounds each leaves that law unchanged.

The *projection* of the update law onto a box ``lower <= chi_hat <= upper`` (off by
default, the paper's law exactly; :func:`projected_chi_hat_dot`): ``chi_hat_dot_i = 0``
while ``chi_hat_i`` is on a face of the box and eq. (30) points out of it, eq. (30)
otherwise.  The box is invariant (the estimate cannot run away when the platform is
blocked and ``v_tilde`` stays large), and inside it the law is eq. (30) unchanged.  The
boxes in use (e.g. the set the model allows,
:func:`~drake_mm.control.laws.platform_model.physical_parameter_box`) are intersected
(:func:`intersect_boxes`).  A projection keeps Theorem 2's argument when the true chi is
in the box: ``V`` (eq. 34) holds the parameters through ``1/2 (chi_hat - chi)^T gamma
(chi_hat - chi)`` with ``gamma`` diagonal, so ``V_dot`` holds ``(chi_hat_i - chi_i)
gamma_i chi_hat_dot_i`` for each i.  On a face the rate removed points out of the box,
the way ``chi_hat_i - chi_i`` points when chi is inside: the term it contributed is
>= 0, and removing it only makes ``V_dot`` smaller (Ioannou & Sun 1996, sec. 8.5.2).

In continuous time the projected law never leaves the box; a discrete integration
(explicit Euler at the plant step) can step past a face by one step's change, which for
theta_3 (a box a few thousandths wide, a rate of several per second) is a sign change.
The estimate is therefore the state clipped to the box (:func:`clip_to_box`; equal to
the state in exact arithmetic), used in v_ref, in eq. (30) and as the block's output,
and a state past a face returns to it with the time constant
:data:`RETURN_TIME` (a term that is zero inside the box).

Saturation with anti-windup (on by default; :func:`saturate`, :func:`anti_windup`).
``v_ref`` is limited to the robot's firmware limits (what the firmware would clamp it
to anyway) and the unsaturated demand ``Phi chi_hat`` stays available.  While a channel
saturates, the robot does not receive what the law asks, so ``v_tilde`` no longer
measures the parameters' error on that channel: the parameters its row of Phi drives
are frozen (the u row: theta_1, theta_3, theta_4; the omega row: theta_2, theta_5,
theta_6; :data:`~drake_mm.control.laws.platform_model.PLATFORM_ROW_PARAMETERS`).
Freezing sets ``chi_hat_dot_i = 0``, which keeps ``chi_hat`` in any box it is projected
onto.  (While a channel saturates the loop is not the paper's, and no theorem speaks
for it; the freeze only keeps the estimate from winding up meanwhile.)

A dead zone on the velocity error (off by default; :func:`dead_zone`): ``v_tilde``
enters eq. (30) less its part within ``+-delta``, so errors within the dead zone
adapt nothing.

Conventions (diagonals, symbolic signals, the ``_body`` functions):
:mod:`drake_mm.control.laws.compensation`.
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.arrays import choose, vector
from drake_mm.control.laws.platform_model import N_CHI_PLATFORM, PLATFORM_ROW_PARAMETERS

__all__ = [
    "RETURN_TIME",
    "projected_chi_hat_dot",
    "projected_chi_hat_dot_body",
    "checked_box",
    "intersect_boxes",
    "clip_to_box",
    "clip_to_box_body",
    "saturate",
    "saturate_body",
    "saturated_channels",
    "anti_windup",
    "anti_windup_body",
    "dead_zone",
    "dead_zone_body",
]

#: s, the time constant with which a state stepped past a face of the projection's box
#: returns to it (ours; explicit Euler is stable on it for steps below 2 RETURN_TIME).
RETURN_TIME = 0.05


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
        The unprojected law (:func:`~drake_mm.control.laws.compensation.chi_hat_derivative`).
    chi_hat : array_like, shape (l,)
        Current estimate.
    lower, upper : array_like, shape (l,)
        The box (floats, ``lower <= upper``).

    Returns
    -------
    ndarray, shape (l,)
        Floats, or symbolic expressions (``if_then_else``) when an input is symbolic.
    """
    chi_hat_dot = vector("chi_hat_dot", chi_hat_dot)
    l = chi_hat_dot.shape[0]
    chi_hat = vector("chi_hat", chi_hat, l)
    lower, upper = checked_box(lower, upper, l)
    return projected_chi_hat_dot_body(chi_hat_dot, chi_hat, lower, upper)


def checked_box(lower, upper, size):
    """The box ``(lower, upper)`` as float arrays, checked.

    Parameters
    ----------
    lower, upper : array_like, shape (size,)
    size : int

    Returns
    -------
    (lower, upper) : two float arrays, shape (size,).

    Raises
    ------
    ValueError
        when a face has another length, or ``lower <= upper`` does not hold.
    """
    lower = np.asarray(vector("lower", lower, size), dtype=float)
    upper = np.asarray(vector("upper", upper, size), dtype=float)
    if not np.all(lower <= upper):
        raise ValueError(f"lower must be <= upper, got lower = {lower.tolist()}, upper = "
                         f"{upper.tolist()}")
    return lower, upper


def projected_chi_hat_dot_body(f, chi_hat, lower, upper):
    """The body of :func:`projected_chi_hat_dot`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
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
    x = vector("x", x)
    lower = np.asarray(vector("lower", lower, x.shape[0]), dtype=float)
    upper = np.asarray(vector("upper", upper, x.shape[0]), dtype=float)
    return clip_to_box_body(x, lower, upper)


def clip_to_box_body(x, lower, upper):
    """The body of :func:`clip_to_box`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    if x.dtype != object:
        return np.clip(x, lower, upper)

    from pydrake.symbolic import max as s_max
    from pydrake.symbolic import min as s_min

    # max then min, not two if_then_else: x appears once in the tree (the branches
    # held it three times) and the value is the same, one of x, lower, upper exactly.
    def one(i):
        out = x[i]
        if lower[i] > -np.inf:
            out = s_max(out, lower[i])
        if upper[i] < np.inf:
            out = s_min(out, upper[i])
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
    v = vector("v", v)
    limits = np.asarray(vector("limits", limits, v.shape[0]), dtype=float)
    return saturate_body(v, limits)


def saturate_body(v, limits):
    """The body of :func:`saturate`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    return clip_to_box_body(v, -limits, limits)


def saturated_channels(v, limits):
    """``|v_i| > limits_i`` for each channel (bools, or symbolic Formulas)."""
    v = vector("v", v)
    limits = np.asarray(vector("limits", limits, v.shape[0]), dtype=float)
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
    f = vector("chi_hat_dot", chi_hat_dot, N_CHI_PLATFORM)
    v_demand = vector("v_demand", v_demand, min_size=2)
    limits = np.asarray(vector("limits", limits, min_size=2), dtype=float)
    return anti_windup_body(f, v_demand, limits)


def anti_windup_body(f, v_demand, limits):
    """The body of :func:`anti_windup`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    out = np.array(f, dtype=object if object in (f.dtype, v_demand.dtype) else float)
    for row, params in enumerate(PLATFORM_ROW_PARAMETERS):
        over = abs(v_demand[row]) > limits[row]
        for j in params:
            out[j] = choose(over, 0.0 * f[j], f[j])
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
    v_tilde = vector("v_tilde", v_tilde)
    delta = np.asarray(vector("delta", delta, v_tilde.shape[0]), dtype=float)
    if not np.all(np.isfinite(delta) & (delta >= 0)):
        raise ValueError(f"delta must be finite and >= 0, got {delta.tolist()}")
    return dead_zone_body(v_tilde, delta)


def dead_zone_body(v_tilde, delta):
    """The body of :func:`dead_zone`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    inside = clip_to_box_body(v_tilde, -delta, delta)
    if v_tilde.dtype != object:
        return v_tilde - inside
    return np.array([x - c for x, c in zip(v_tilde, inside)], dtype=object)
