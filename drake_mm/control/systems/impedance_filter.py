"""The impedance filter Z^-1 of the obstacle-avoidance velocities (paper eqs. 10, 11).

v_obs = [u_obs, omega_obs] = Z^-1 f(d, alpha) with the mechanical impedance
Z = I p^2 + B p + K (p = d/dt), a second-order filter of continuous state
[y_u, y_u', y_w, y_w'] (zero at the start), and the fictitious repulsion

    f = [k_uobs (r - d)(pi/2 - |alpha|), k_wobs (r - d) sign(alpha)(pi/2 - |alpha|)]

inside the interaction zone d < r, zero outside it (d = inf: no obstacle seen);
sign(0) = +1.  The laws are those of :mod:`drake_mm.control.laws.impedance`.

The filter is one Diagram named ``impedance_filter`` of two blocks:

- ``obstacle_repulsion`` (:class:`ObstacleRepulsion`), the piecewise f as a small
  stateless Python LeafSystem whose output Drake caches on d and alpha: it runs only
  when the range sensor's reading changes;
- ``impedance_Z_inverse`` (:func:`impedance_inverse_block`), the linear Z^-1 as a
  :class:`~drake_mm.common.law_blocks.LawBlock`, built as a LeafSystem ("python") or
  as a C++ SymbolicVectorSystem ("symbolic") from the same functions.

Input ports
-----------
d : (1,) distance to the closest obstacle (m; inf: none).
alpha : (1,) its incidence angle (rad).

Output ports
------------
v_obs : (2,) [u_obs, omega_obs].

State
-----
Continuous [y_u, y_u', y_w, y_w'] (in ``impedance_Z_inverse``), initially zero.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from drake_mm.common.errors import check_finite
from drake_mm.common.law_blocks import LawBlock, Output, build_block
from drake_mm.control.laws.impedance import (
    impedance_derivatives,
    impedance_output,
    obstacle_force,
)
from drake_mm.schema import ObstacleAvoidanceParams


def _assert_valid(params: ObstacleAvoidanceParams) -> None:
    """The parameters are checked by ``ObstacleAvoidanceParams.validate``; this only asserts."""
    p = params
    values = np.array([p.r, p.k_uobs, p.k_wobs, p.I, p.B, p.K], dtype=float)
    assert np.all(np.isfinite(values) & (values > 0.0)), params


class ObstacleRepulsion(LeafSystem):
    """The input of Z^-1 in eqs. (10)-(11), f(d, alpha), zero outside the zone d < r.

    Input ports ``d``, ``alpha`` (1 each); output port ``f`` (2,) = [f_u, f_w].
    Stateless; its output is cached by Drake until d or alpha change (the range
    sensor holds them between scans), so it runs at the sensor's rate.  A NaN d or a
    non-finite alpha raises :class:`~drake_mm.common.errors.NonFiniteSignal`
    (d = inf is allowed: no obstacle).
    """

    def __init__(self, params: ObstacleAvoidanceParams):
        super().__init__()
        _assert_valid(params)
        self._p = params
        self._d = self.DeclareVectorInputPort("d", 1)
        self._alpha = self.DeclareVectorInputPort("alpha", 1)
        self.DeclareVectorOutputPort(
            "f", 2, self._CalcF,
            prerequisites_of_calc={self._d.ticket(), self._alpha.ticket()})

    def _CalcF(self, context, output: BasicVector):
        p = self._p
        d, alpha = self._d.Eval(context)[0], self._alpha.Eval(context)[0]
        if np.isnan(d) or not np.isfinite(alpha):  # d = inf means: no obstacle in range
            check_finite(self.get_name(), "d" if np.isnan(d) else "alpha", [d, alpha],
                         context.get_time())
        output.SetFromVector(obstacle_force(d, alpha, p.r, p.k_uobs, p.k_wobs))  # eqs. 10-11


def impedance_inverse_block(params: ObstacleAvoidanceParams) -> LawBlock:
    """Z^-1 of both channels: input ``f`` (2), state [y_u, y_u', y_w, y_w'], output ``v_obs``."""
    I, B, K = params.I, params.B, params.K
    return LawBlock(
        name="impedance_Z_inverse",
        inputs={"f": 2},
        outputs={"v_obs": Output(2, impedance_output)},               # [u_obs, omega_obs]
        initial_state=np.zeros(4),
        dynamics=lambda x, f: impedance_derivatives(x, f, I, B, K))  # Z y = f, eqs. 10-11


def make_impedance_filter(params: ObstacleAvoidanceParams, implementation: str = "symbolic"):
    """The impedance filter as a Diagram named ``impedance_filter`` (see the module docstring).

    ``implementation``: "symbolic" (Z^-1 as a C++ SymbolicVectorSystem) or "python"
    (a LeafSystem); the repulsion is the Python :class:`ObstacleRepulsion` in both.
    """
    _assert_valid(params)
    builder = DiagramBuilder()
    repulsion = builder.AddNamedSystem("obstacle_repulsion", ObstacleRepulsion(params))
    z_inv = builder.AddSystem(build_block(impedance_inverse_block(params), implementation))
    builder.Connect(repulsion.GetOutputPort("f"), z_inv.GetInputPort("f"))
    builder.ExportInput(repulsion.GetInputPort("d"), "d")
    builder.ExportInput(repulsion.GetInputPort("alpha"), "alpha")
    builder.ExportOutput(z_inv.GetOutputPort("v_obs"), "v_obs")
    diagram = builder.Build()
    diagram.set_name("impedance_filter")
    return diagram
