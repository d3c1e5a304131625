"""Composite adaptation (ours, off by default): the model's prediction error.

Eq. (30) (:mod:`drake_mm.control.laws.compensation`) learns from the velocity error
alone.  The composite law of Slotine & Li (1989, "Composite adaptive control of robot
manipulators") adds the error with which the model (3) predicts the references the robot
received.  Filtering both sides of ``Y(v, v_dot) chi = v_ref`` (eq. 3 with ``v_c = v``,
``sigma = v_dot``) by ``L = 1 / (tau p + 1)`` (:func:`prediction_filter_derivative`)
gives ``Y_f chi = L v_ref`` without any acceleration (:func:`filtered_model_regressor`),
so the prediction error ``e = Y_f chi_hat - L v_ref`` (:func:`prediction_error`) is
``Y_f (chi_hat - chi)`` when the model holds, and the law becomes::

    chi_hat' = gamma^-1 (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)

with ``K_e`` positive diagonal.  The new term adds ``-(chi_hat - chi)^T Y_f^T K_e Y_f
(chi_hat - chi) <= 0`` to ``V_dot`` of eq. (34), so Theorem 2's argument holds; under
persistent excitation of ``Y_f`` it drives chi_hat to chi.  ``L v_ref`` filters the
references the robot received (saturated): the term stays valid while a channel
saturates and is not frozen there.  The constant gain ``gamma^-1`` may be replaced by
a least-squares gain (:mod:`drake_mm.control.laws.least_squares_gain`).

Conventions (diagonals, symbolic signals, the ``_body`` functions):
:mod:`drake_mm.control.laws.compensation`.
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.arrays import matrix, vector
from drake_mm.common.checks import positive_diagonal as _diagonal
from drake_mm.control.laws.platform_model import N_CHI_PLATFORM

__all__ = [
    "N_PREDICTION_FILTERS",
    "prediction_filter_derivative",
    "prediction_filter_derivative_body",
    "filtered_model_regressor",
    "filtered_model_regressor_body",
    "prediction_error",
]

#: Number of states of the composite adaptation's filters (:func:`prediction_filter_derivative`).
N_PREDICTION_FILTERS = 6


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
    z = vector("z", z, N_PREDICTION_FILTERS)
    v = vector("v", v, min_size=2)
    v_ref = vector("v_ref", v_ref, min_size=2)
    return prediction_filter_derivative_body(z, v, v_ref, _diagonal("tau", tau, 1)[0])


def prediction_filter_derivative_body(z, v, v_ref, tau):
    """The body of :func:`prediction_filter_derivative`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    u, w = v[0], v[1]
    raw = np.array([u, w, w * w, u * w, v_ref[0], v_ref[1]],
                   dtype=object if object in (z.dtype, v.dtype, v_ref.dtype) else float)
    return (raw - z) / tau


def filtered_model_regressor(z, v, tau):
    """The regressor of eq. (3)'s model filtered by ``L = 1 / (tau p + 1)``, shape (2, 6).

    Eq. (3) for the platform is ``Y(v, v_dot) chi = v_ref`` with ``Y = [[u_dot, 0,
    -omega^2, u, 0, 0], [0, omega_dot, 0, 0, u omega, omega]]``
    (:func:`~drake_mm.control.laws.compensation.platform_regressor` with ``v_c = v``,
    ``sigma = v_dot``).  Filtered, ``L Y chi = L v_ref``, where ``L u_dot = (u - L u) /
    tau`` needs no acceleration::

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
    z = vector("z", z, N_PREDICTION_FILTERS)
    v = vector("v", v, min_size=2)
    return filtered_model_regressor_body(z, v, _diagonal("tau", tau, 1)[0])


def filtered_model_regressor_body(z, v, tau):
    """The body of :func:`filtered_model_regressor`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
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
    Y_f = matrix("Y_f", Y_f)
    chi_hat = vector("chi_hat", chi_hat, N_CHI_PLATFORM)
    z = vector("z", z, N_PREDICTION_FILTERS)
    return Y_f @ chi_hat - z[4:6]
