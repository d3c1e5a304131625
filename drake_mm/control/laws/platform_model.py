"""The platform's velocity-input model (eq. 3, Property 4): its parameters chi.

The velocity-input dynamic model (3), ``M v' + C v + G + d = v_ref``, is linear
in a parameter vector ``chi`` (Property 4).  For the unicycle platform
(De La Cruz & Carelli 2008; Martins et al. 2008), with ``chi = [theta_1 ..
theta_6]``::

    theta_1 u' - theta_3 omega^2 + theta_4 u           = u_ref
    theta_2 omega' + theta_5 u omega + theta_6 omega   = omega_ref

i.e. ``M = diag(theta_1, theta_2)`` and ``C(v) = [[theta_4, -theta_3 omega],
[theta_5 omega, theta_6]]``: the u row of the model holds theta_1, theta_3, theta_4 and
the omega row theta_2, theta_5, theta_6 (:data:`PLATFORM_ROW_PARAMETERS`).  The
compensation law built on it is :mod:`drake_mm.control.laws.compensation`.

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
onto it as onto any box
(:func:`~drake_mm.control.laws.adaptation_bounds.projected_chi_hat_dot`, which says why
Theorem 2's argument holds), the intersection of all the boxes in use
(:func:`~drake_mm.control.laws.adaptation_bounds.intersect_boxes`).
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.arrays import vector

__all__ = [
    "N_CHI_PLATFORM",
    "PLATFORM_ROW_PARAMETERS",
    "physical_parameter_box",
]

#: Number of platform dynamic parameters ``theta_1 .. theta_6``.
N_CHI_PLATFORM = 6

#: The parameters (0-based indices of chi) each row of the platform regressor drives:
#: the u row theta_1, theta_3, theta_4; the omega row theta_2, theta_5, theta_6.
PLATFORM_ROW_PARAMETERS = ((0, 2, 3), (1, 4, 5))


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
    chi0 = np.asarray(vector("chi_hat0", chi_hat0, N_CHI_PLATFORM), dtype=float)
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
