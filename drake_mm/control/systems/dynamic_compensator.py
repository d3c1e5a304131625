"""The adaptive dynamic compensator (paper eqs. 26-30, Fig. 7).

v_ref = Phi(q, v, sigma) chi_hat with sigma = v_c_dot + L_v tanh(L_v^-1 K_v v_tilde),
v_tilde = v_c - v, and the robust update law with sigma-modification
chi_hat_dot = gamma^-1 Phi^T H v_tilde - gamma^-1 Gamma chi_hat; chi_hat is
continuous state.  As in the paper's experiments only the platform is
compensated: the arm channels of v_ref are v_c itself.
"""



import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_mm.control.laws.compensation import (
    chi_hat_derivative,
    compensation_law,
    platform_regressor,
    sigma_term,
    velocity_error,
)
from drake_mm.schema import CompensatorParams


class AdaptiveDynamicCompensator(LeafSystem):
    """Eqs. (26)-(30): v_ref from v_c with the estimated platform dynamics.

    Input ports
    -----------
    v_c : (2 + na,) kinematic controller command.
    v_c_dot : (2 + na,) its rate (from the kinematic controller's own samples).
    v : (2 + na,) measured velocities [u, omega, theta_dot...].
    q : (3 + na,) configuration (the platform regressor does not use it; kept so an
        arm model's regressor can).

    Output ports
    ------------
    v_ref : (2 + na,) the velocity references sent to the robot.
    chi_hat : (6,) the current parameter estimate.

    State
    -----
    Continuous chi_hat (6,), constant in the "fixed" and "none" modes.
    """

    def __init__(self, params: CompensatorParams, chi_hat0, na: int):
        super().__init__()
        params.validate()
        self._p = params
        self._mode = params.mode
        nv = 2 + na
        f = lambda name: np.asarray(getattr(params, name), dtype=float)  # noqa: E731
        self._H, self._K_v, self._L_v = f("H"), f("K_v"), f("L_v")
        self._gamma, self._Gamma = f("gamma"), f("Gamma")
        chi_hat0 = np.asarray(chi_hat0, dtype=float)
        if chi_hat0.shape != (6,) or not np.all(np.isfinite(chi_hat0)):
            raise ValueError(f"chi_hat0 = {chi_hat0}: needs 6 finite values")
        self._v_c = self.DeclareVectorInputPort("v_c", nv)
        self._v_c_dot = self.DeclareVectorInputPort("v_c_dot", nv)
        self._v = self.DeclareVectorInputPort("v", nv)
        self._q = self.DeclareVectorInputPort("q", 3 + na)
        self.DeclareContinuousState(BasicVector(chi_hat0), 0, 0, 6)
        self.DeclareVectorOutputPort(
            "v_ref", nv, self._CalcVref,
            prerequisites_of_calc={self._v_c.ticket(), self._v_c_dot.ticket(),
                                   self._v.ticket(), self.all_state_ticket()})
        self.DeclareVectorOutputPort("chi_hat", 6, self._CalcChiHat,
                                     prerequisites_of_calc={self.all_state_ticket()})

    def regressor(self, context):
        """(Phi, v_tilde, v_c) at this context (eqs. 26, 28)."""
        v_c = self._v_c.Eval(context)
        v = self._v.Eval(context)
        v_tilde = velocity_error(v_c[:2], v[:2])                              # eq. 26
        sigma = sigma_term(self._v_c_dot.Eval(context)[:2], v_tilde, self._K_v,
                           self._L_v)                                         # eq. 28
        return platform_regressor(v, v_c, sigma), v_tilde, v_c

    def _CalcVref(self, context, output: BasicVector):
        v_c = self._v_c.Eval(context)
        if self._mode == "none":
            output.SetFromVector(v_c)
            return
        Phi, _, _ = self.regressor(context)
        chi_hat = context.get_continuous_state_vector().CopyToVector()
        v_ref = v_c.copy()
        v_ref[:2] = compensation_law(Phi, chi_hat)                            # eq. 29
        output.SetFromVector(v_ref)

    def _CalcChiHat(self, context, output: BasicVector):
        output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._mode != "adaptive":
            derivatives.get_mutable_vector().SetFromVector(np.zeros(6))
            return
        Phi, v_tilde, _ = self.regressor(context)
        chi_hat = context.get_continuous_state_vector().CopyToVector()
        derivatives.get_mutable_vector().SetFromVector(
            chi_hat_derivative(Phi, self._H, v_tilde, self._gamma, self._Gamma,
                               chi_hat))                                       # eq. 30


def make_dynamic_compensator_symbolic(params: CompensatorParams, chi_hat0, na: int):
    """Eqs. (26)-(30) as C++ blocks: the same math as :class:`AdaptiveDynamicCompensator`.

    The regressor is polynomial and tanh, so the block is one ``SymbolicVectorSystem``
    (state chi_hat) with the paper's expressions, behind a Diagram with the
    LeafSystem's port names (``v_c``, ``v_c_dot``, ``v``, ``q`` -> ``v_ref``,
    ``chi_hat``).  The platform regressor does not use q: that input is accepted and
    not read.
    """
    from pydrake.symbolic import MakeVectorVariable, tanh
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import (
        Demultiplexer,
        Multiplexer,
        PassThrough,
        SymbolicVectorSystem,
    )

    params.validate()
    nv = 2 + na
    chi_hat0 = np.asarray(chi_hat0, dtype=float)
    f = lambda name: np.asarray(getattr(params, name), dtype=float)  # noqa: E731
    H, K_v, L_v, gamma, Gamma = f("H"), f("K_v"), f("L_v"), f("gamma"), f("Gamma")
    chi = MakeVectorVariable(6, "chi_hat")
    v_c = MakeVectorVariable(nv, "v_c")
    v_c_dot = MakeVectorVariable(nv, "v_c_dot")
    v = MakeVectorVariable(nv, "v")
    u_c, w_c = v_c[0], v_c[1]
    w = v[1]
    v_tilde = [v_c[k] - v[k] for k in range(2)]                                 # eq. 26
    sigma = [v_c_dot[k] + L_v[k] * tanh(K_v[k] * v_tilde[k] / L_v[k])
             for k in range(2)]                                                 # eq. 28
    zero = 0.0 * chi[0]
    Phi = [[sigma[0], zero, -w * w_c, u_c, zero, zero],
           [zero, sigma[1], zero, zero, w * u_c, w_c]]                          # SPEC
    if params.mode == "none":
        v_ref = list(v_c)
    else:
        v_ref = [sum(Phi[r][j] * chi[j] for j in range(6)) for r in range(2)]  # eq. 29
        v_ref += list(v_c[2:])
    if params.mode == "adaptive":
        dyn = [(sum(Phi[r][j] * H[r] * v_tilde[r] for r in range(2)) - Gamma[j] * chi[j])
               / gamma[j] for j in range(6)]                                     # eq. 30
    else:
        dyn = [zero] * 6
    system = SymbolicVectorSystem(state=chi, input=np.concatenate([v_c, v_c_dot, v]),
                                  dynamics=dyn, output=v_ref + list(chi))
    system.set_name("adaptive_law")

    builder = DiagramBuilder()
    builder.AddSystem(system)
    mux = builder.AddNamedSystem("compensator_inputs", Multiplexer([nv, nv, nv]))
    demux = builder.AddNamedSystem("compensator_outputs", Demultiplexer([nv, 6]))
    q_sink = builder.AddNamedSystem("q_unused", PassThrough(3 + na))
    builder.Connect(mux.get_output_port(), system.get_input_port())
    builder.Connect(system.get_output_port(), demux.get_input_port())
    for k, name in enumerate(("v_c", "v_c_dot", "v")):
        builder.ExportInput(mux.get_input_port(k), name)
    builder.ExportInput(q_sink.get_input_port(), "q")
    builder.ExportOutput(demux.get_output_port(0), "v_ref")
    builder.ExportOutput(demux.get_output_port(1), "chi_hat")
    diagram = builder.Build()
    diagram.set_name("dynamic_compensator")
    diagram.chi_hat0 = chi_hat0
    return diagram, system
