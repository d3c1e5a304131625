"""The impedance filter Z^-1 of the obstacle-avoidance velocities (paper eqs. 10, 11).

v_obs = [u_obs, omega_obs] = Z^-1 f(d, alpha) with the mechanical impedance
Z = I p^2 + B p + K (p = d/dt), a second-order filter of continuous state
[y_u, y_u', y_w, y_w'] (zero at the start), and the fictitious repulsion

    f = [k_uobs (r - d)(pi/2 - |alpha|), k_wobs (r - d) sign(alpha)(pi/2 - |alpha|)]

inside the interaction zone d < r, zero outside it (d = inf: no obstacle seen);
sign(0) = +1.  The laws are those of :mod:`drake_mm.control.laws.impedance`.

The filter is one :class:`~drake_mm.common.law_blocks.LawBlock` named
``impedance_filter`` (:func:`impedance_filter_block`): its state is Z^-1's, its
derivatives the filter driven by the repulsion of the reading held at its inputs.  It
is built as a LeafSystem ("python") or as a C++ SymbolicVectorSystem ("symbolic", the
piecewise f as ``if_then_else`` expressions) from the same functions.  The Python
implementation raises :class:`~drake_mm.common.errors.NonFiniteSignal` on a NaN d or a
non-finite alpha (d = inf is legal: no obstacle); the C++ one passes such a value to
its state and to v_obs, where the kinematic controller's input check names it.

Input ports
-----------
d : (1,) distance to the closest obstacle (m; inf: none).
alpha : (1,) its incidence angle (rad).

Output ports
------------
v_obs : (2,) [u_obs, omega_obs].

State
-----
Continuous [y_u, y_u', y_w, y_w'], initially zero.
"""

import numpy as np

from drake_mm.common.law_blocks import LawBlock, Output, build_block
from drake_mm.control.laws.impedance import (
    impedance_derivatives,
    impedance_output,
    repulsion,
)
from drake_mm.schema import ObstacleAvoidanceParams


def impedance_filter_block(params: ObstacleAvoidanceParams) -> LawBlock:
    """The ports and laws of the filter: inputs ``d``, ``alpha`` (1 each), state
    [y_u, y_u', y_w, y_w'], output ``v_obs`` = [y_u, y_w] (see the module docstring)."""
    p = params

    def dynamics(x, d, alpha):
        f = repulsion(d[0], alpha[0], p.r, p.k_uobs, p.k_wobs)               # eqs. 10-11
        return impedance_derivatives(x, f, p.I, p.B, p.K)                    # Z y = f

    return LawBlock(
        name="impedance_filter", inputs={"d": 1, "alpha": 1},
        outputs={"v_obs": Output(2, impedance_output)},               # [u_obs, omega_obs]
        initial_state=np.zeros(4), dynamics=dynamics, infinite_allowed=("d",))


def make_impedance_filter(params: ObstacleAvoidanceParams, implementation: str = "symbolic"):
    """The impedance filter as a system named ``impedance_filter`` (see the module
    docstring): "symbolic" (a C++ SymbolicVectorSystem) or "python" (a LeafSystem)."""
    return build_block(impedance_filter_block(params), implementation)
