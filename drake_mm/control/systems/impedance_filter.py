"""The impedance filter Z^-1 of the obstacle-avoidance velocities (paper eqs. 10, 11).

Z = I p^2 + B p + K is a mechanical impedance (p = d/dt); Z^-1 is a second-order
filter whose state is continuous.  Its input is the fictitious repulsion of the
obstacle, zero outside the interaction zone of radius r.
"""



import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_mm.common.errors import check_finite
from drake_mm.control.laws.impedance import (
    impedance_derivatives,
    impedance_output,
    obstacle_force,
)
from drake_mm.schema import ObstacleAvoidanceParams


class ImpedanceFilter(LeafSystem):
    """v_obs = Z^-1 (repulsion(d, alpha)), continuous state [y_u, y_u', y_w, y_w'].

    Input ports
    -----------
    d : (1,) distance to the closest obstacle (inf: none).
    alpha : (1,) its incidence angle.

    Output ports
    ------------
    v_obs : (2,) [u_obs, omega_obs].
    """

    def __init__(self, params: ObstacleAvoidanceParams):
        super().__init__()
        params.validate()
        self._p = params
        self._d = self.DeclareVectorInputPort("d", 1)
        self._alpha = self.DeclareVectorInputPort("alpha", 1)
        self.DeclareContinuousState(4)
        self.DeclareVectorOutputPort(
            "v_obs", 2, self._CalcOutput,
            prerequisites_of_calc={self.all_state_ticket()})

    def _CalcOutput(self, context, output: BasicVector):
        output.SetFromVector(impedance_output(context.get_continuous_state_vector().CopyToVector()))

    def DoCalcTimeDerivatives(self, context, derivatives):
        p = self._p
        f = obstacle_force(self._d.Eval(context)[0], self._alpha.Eval(context)[0],
                           p.r, p.k_uobs, p.k_wobs)  # eqs. 10-11, input of Z^-1
        x = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(
            impedance_derivatives(x, f, p.I, p.B, p.K))


class ObstacleRepulsion(LeafSystem):
    """The input of Z^-1 in eqs. (10)-(11): f = [k_uobs (r-d)(pi/2-|alpha|),
    k_wobs (r-d) sign(alpha)(pi/2-|alpha|)], zero outside the interaction zone.

    Stateless; its output is cached by Drake until d or alpha change (the range
    sensor holds them between scans), so it runs at the sensor's rate.
    """

    def __init__(self, params: ObstacleAvoidanceParams):
        super().__init__()
        params.validate()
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


def impedance_state_space(params: ObstacleAvoidanceParams):
    """(A, B, C, D) of Z^-1 for both channels, state [y_u, y_u', y_w, y_w']."""
    p = params
    a = np.array([[0.0, 1.0], [-p.K / p.I, -p.B / p.I]])
    b = np.array([[0.0], [1.0 / p.I]])
    A = np.block([[a, np.zeros((2, 2))], [np.zeros((2, 2)), a]])
    B = np.block([[b, np.zeros((2, 1))], [np.zeros((2, 1)), b]])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return A, B, C, np.zeros((2, 2))


def make_impedance_filter_fast(params: ObstacleAvoidanceParams):
    """The impedance filter as [ObstacleRepulsion -> Z^-1 as a C++ LinearSystem].

    The same math as :class:`ImpedanceFilter` (ports ``d``, ``alpha`` -> ``v_obs``,
    continuous state [y_u, y_u', y_w, y_w']); the linear part runs in C++ and the
    repulsion only when the sensor's reading changes.

    Returns ``(diagram, linear_system)``.
    """
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LinearSystem

    builder = DiagramBuilder()
    repulsion = builder.AddNamedSystem("obstacle_repulsion", ObstacleRepulsion(params))
    A, B, C, D = impedance_state_space(params)
    z_inv = builder.AddNamedSystem("impedance_Z_inverse", LinearSystem(A, B, C, D))
    builder.Connect(repulsion.GetOutputPort("f"), z_inv.get_input_port())
    builder.ExportInput(repulsion.GetInputPort("d"), "d")
    builder.ExportInput(repulsion.GetInputPort("alpha"), "alpha")
    builder.ExportOutput(z_inv.get_output_port(), "v_obs")
    diagram = builder.Build()
    diagram.set_name("impedance_filter")
    return diagram, z_inv
