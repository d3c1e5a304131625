"""A least-squares gain for the composite law (ours, off by default).

Slotine & Li 1991, *Applied Nonlinear Control*, sec. 8.8.  With a constant ``gamma^-1``
the estimate of the composite law
(:mod:`drake_mm.control.laws.composite_adaptation`) keeps answering whatever the
model (3) does not capture, and never settles.  With the gain ``P(t)`` in its place::

    chi_hat' = P (Phi^T H v_tilde - Gamma chi_hat - Y_f^T K_e e)
    P'       = lambda (1 - tr P_r / tr P_r(0)) P_r - K_e,r (P_r y_r)(P_r y_r)^T   per row r

``P(0) = gamma^-1``, and ``P`` stays block diagonal: one 3 x 3 block ``P_r`` per row of
the regressor (the u row's theta_1, theta_3, theta_4 and the omega row's theta_2,
theta_5, theta_6, :data:`~drake_mm.control.laws.platform_model.PLATFORM_ROW_PARAMETERS`),
``y_r`` that row of ``Y_f`` on its three parameters
(:func:`least_squares_gain_derivative`; the states are :func:`gain_matrix`'s).
``P^-1`` grows by ``Y_f^T K_e Y_f`` (the information the data carry) and shrinks by the
forgetting ``lambda >= 0``, bounded so that ``tr P_r <= tr P_r(0)`` (bounded-gain
forgetting): without forgetting the gain decays like ``1 / t`` along the excited
directions and the estimate settles.  With ``V = ... + 1/2 (chi_hat - chi)^T P^-1
(chi_hat - chi)`` in place of eq. (34)'s ``gamma`` term, ``(P^-1)' = Y_f^T K_e Y_f -
lambda P^-1`` gives ``V_dot`` = eq. (34)'s terms ``- 1/2 e^T K_e e - lambda/2 (chi_hat -
chi)^T P^-1 (chi_hat - chi)``: Theorem 2's argument holds.  A box is then projected onto
in the metric of ``P`` (:func:`gain_projected`, Ioannou & Sun 1996, sec. 4.10): on a
face the rate becomes ``f - P e_i f_i / P_ii``, which removes the component leaving the
face and keeps the ``V_dot`` term it contributed ``<= 0``.

Conventions (diagonals, symbolic signals, the ``_body`` functions):
:mod:`drake_mm.control.laws.compensation`.
"""

from __future__ import annotations

import numpy as np

from drake_mm.common.arrays import and_, choose, matrix, or_, vector
from drake_mm.common.checks import positive_diagonal as _diagonal
from drake_mm.control.laws.adaptation_bounds import checked_box
from drake_mm.control.laws.platform_model import N_CHI_PLATFORM, PLATFORM_ROW_PARAMETERS

__all__ = [
    "N_GAIN_STATES",
    "gain_matrix",
    "gain_matrix_body",
    "gain_entries",
    "gain_entries_body",
    "least_squares_gain_derivative",
    "least_squares_gain_derivative_body",
    "gain_projected",
    "gain_projected_body",
]

#: Number of states of the least-squares gain (:func:`gain_matrix`): per row of the
#: platform regressor, the 6 upper-triangular entries of its symmetric 3 x 3 block.
N_GAIN_STATES = 12

#: The (row, column) pairs within a 3 x 3 block, in the order of the gain's states.
_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


def gain_matrix(p):
    """The least-squares gain ``P`` (6 x 6, block diagonal, symmetric) from its states.

    Parameters
    ----------
    p : array_like, shape (12,)
        Per row ``r`` of the regressor
        (:data:`~drake_mm.control.laws.platform_model.PLATFORM_ROW_PARAMETERS`), the
        entries ``(0,0), (0,1), (0,2), (1,1), (1,2), (2,2)`` of the block ``P_r`` on that
        row's parameters.

    Returns
    -------
    P : ndarray, shape (6, 6)
    """
    return gain_matrix_body(vector("p", p, N_GAIN_STATES))


def gain_matrix_body(p):
    """The body of :func:`gain_matrix`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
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
    P = matrix("P", P)
    if P.shape != (N_CHI_PLATFORM, N_CHI_PLATFORM):
        raise ValueError(f"P must be 6 x 6, got {P.shape}")
    return gain_entries_body(P)


def gain_entries_body(P):
    """The body of :func:`gain_entries`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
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
        The filtered regressor
        (:func:`~drake_mm.control.laws.composite_adaptation.filtered_model_regressor`).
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
    p = vector("p", p, N_GAIN_STATES)
    Y_f = matrix("Y_f", Y_f)
    K_e = _diagonal("K_e", K_e, 2)
    trace0 = _diagonal("trace0", trace0, 2)
    forgetting = float(forgetting)
    if not (np.isfinite(forgetting) and forgetting >= 0):
        raise ValueError(f"forgetting must be finite and >= 0, got {forgetting}")
    return least_squares_gain_derivative_body(p, Y_f, K_e, forgetting, trace0)


def least_squares_gain_derivative_body(p, Y_f, K_e, forgetting, trace0):
    """The body of :func:`least_squares_gain_derivative`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    P = gain_matrix_body(p)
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
    :func:`~drake_mm.control.laws.adaptation_bounds.projected_chi_hat_dot`'s whatever the
    faces.  With several active faces in a row and a ``P`` not diagonal it is an
    approximation; the compensator's estimate is its state clipped to the box
    (:func:`~drake_mm.control.laws.adaptation_bounds.clip_to_box`), so it never leaves
    the box either way.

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
    f = vector("f", f, N_CHI_PLATFORM)
    P = matrix("P", P)
    chi_hat = vector("chi_hat", chi_hat, N_CHI_PLATFORM)
    lower, upper = checked_box(lower, upper, N_CHI_PLATFORM)
    return gain_projected_body(f, P, chi_hat, lower, upper)


def gain_projected_body(f, P, chi_hat, lower, upper):
    """The body of :func:`gain_projected`: arguments valid, not checked (what
    :class:`~drake_mm.control.laws.compensation.PlatformCompensationLaw` calls)."""
    symbolic = object in (f.dtype, P.dtype, chi_hat.dtype)
    f = np.array(f, dtype=object if symbolic else float)
    out = f.copy()
    for params in PLATFORM_ROW_PARAMETERS:     # P is block diagonal: faces act per row
        for i in params:
            if lower[i] == -np.inf and upper[i] == np.inf:
                continue
            leaves = _leaves(f[i], chi_hat[i], lower[i], upper[i])
            for j in params:   # each face's step from the unprojected rate: no nesting
                out[j] = out[j] - choose(leaves, P[j, i] * f[i] / P[i, i], 0.0 * f[i])
    return out


def _leaves(f_i, chi_i, lower_i, upper_i):
    """Whether the rate ``f_i`` leaves the box at ``chi_i`` (a bool, or a symbolic
    Formula)."""
    out = False
    if upper_i < np.inf:
        out = or_(out, and_(chi_i >= upper_i, f_i > 0.0))
    if lower_i > -np.inf:
        out = or_(out, and_(chi_i <= lower_i, f_i < 0.0))
    return out
