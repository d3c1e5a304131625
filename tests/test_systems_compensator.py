"""make_dynamic_compensator (eqs. 26-30), both implementations, against hand evaluations
of the paper's equations and the Lyapunov function (eq. 34)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_mm.common.law_blocks import default_context, set_initial_state
from drake_mm.control.systems.dynamic_compensator import make_dynamic_compensator
from drake_mm.schema import AdaptationBound, CompensatorParams

IMPLEMENTATIONS = ["python", "symbolic"]
NA = 3
CHI_HAT0 = np.array([0.33, 0.31, -0.02, 0.75, 0.01, 0.8])
V_C = np.array([0.4, -0.3, 0.2, -0.1, 0.05])
V_C_DOT = np.array([0.5, 0.2, 1.0, 1.0, 1.0])
V = np.array([0.3, -0.1, 0.15, -0.12, 0.0])
Q = np.array([0.1, 0.2, 0.3, 0.0, 0.6, -1.2])
RNG = np.random.default_rng(7)


@pytest.fixture(params=IMPLEMENTATIONS)
def impl(request):
    return request.param


def hand_phi(v, v_c, v_c_dot, K_v, L_v):
    v_tilde = v_c[:2] - v[:2]                                     # eq. 26
    s1, s2 = v_c_dot[:2] + L_v * np.tanh(K_v * v_tilde / L_v)      # eq. 28
    u_c, w_c, w = v_c[0], v_c[1], v[1]
    Phi = np.array([[s1, 0.0, -w * w_c, u_c, 0.0, 0.0],
                    [0.0, s2, 0.0, 0.0, w * u_c, w_c]])
    return Phi, v_tilde


def hand_chi_hat_dot(p, Phi, v_tilde, chi_hat):
    """eq. 30 with the diagonal matrices written out."""
    return np.linalg.inv(np.diag(p.gamma)) @ (Phi.T @ np.diag(p.H) @ v_tilde
                                              - np.diag(p.Gamma) @ chi_hat)


def make(impl, mode="adaptive", inputs=None, **kw):
    # The paper's eq. (30): without the physical set (ours; tests/test_compensator_limits.py).
    kw.setdefault("bound", AdaptationBound(physical=False))
    p = CompensatorParams(mode=mode, **kw)
    comp = make_dynamic_compensator(p, CHI_HAT0, NA, impl)
    ctx = default_context(comp)
    inputs = inputs or {"v_c": V_C, "v_c_dot": V_C_DOT, "v": V, "q": Q}
    for name, val in inputs.items():
        comp.GetInputPort(name).FixValue(ctx, val)
    return comp, ctx, p


def gains(p):
    return np.asarray(p.K_v, float), np.asarray(p.L_v, float)


def test_ports_names_and_initial_state(impl):
    comp, ctx, _ = make(impl)
    assert comp.get_name() == "dynamic_compensator"
    assert [(comp.get_input_port(i).get_name(), comp.get_input_port(i).size())
            for i in range(comp.num_input_ports())] == [("v_c", 5), ("v_c_dot", 5), ("v", 5),
                                                         ("q", 6)]
    assert [(comp.get_output_port(i).get_name(), comp.get_output_port(i).size())
            for i in range(comp.num_output_ports())] == [("v_ref", 5), ("chi_hat", 6),
                                                          ("v_ref_demand", 5)]
    np.testing.assert_array_equal(ctx.get_continuous_state_vector().CopyToVector(), CHI_HAT0)
    # v_ref feeds through from the velocities (eqs. 26-29).
    v_ref = comp.GetOutputPort("v_ref").get_index()
    for name in ("v_c", "v_c_dot", "v"):
        assert comp.HasDirectFeedthrough(comp.GetInputPort(name).get_index(), v_ref)
    if impl == "python":
        # Exactly what the laws read: not q (the platform regressor does not use it) and
        # nothing into chi_hat.  (The symbolic block stacks all inputs into one port of
        # one SymbolicVectorSystem, so Drake sees every input feed every output.)
        q = comp.GetInputPort("q").get_index()
        chi_hat = comp.GetOutputPort("chi_hat").get_index()
        assert not comp.HasDirectFeedthrough(q, v_ref)
        assert not any(comp.HasDirectFeedthrough(i, chi_hat) for i in range(4))


def test_hand_sigma_numbers():
    # v_tilde = [0.1, -0.2]; sigma = [0.5 + tanh(0.4), 0.2 + 2 tanh(-0.4)] with the
    # default K_v = 4, L_v = [1, 2].
    Phi, v_tilde = hand_phi(V, V_C, V_C_DOT, np.array([4.0, 4.0]), np.array([1.0, 2.0]))
    np.testing.assert_allclose(v_tilde, [0.1, -0.2])
    np.testing.assert_allclose(Phi[:, :2].diagonal(),
                               [0.5 + np.tanh(0.4), 0.2 + 2 * np.tanh(-0.4)])


@pytest.mark.parametrize("extra", [{}, {"Gamma": [0.0] * 6},
                                   {"gamma": [1, 2, 3, 4, 5, 6], "Gamma": [0.1] * 6,
                                    "K_v": [2.0, 3.0], "L_v": [0.5, 0.7]}])
def test_time_derivatives_are_eq30(extra, impl):
    comp, ctx, p = make(impl, **extra)
    Phi, v_tilde = hand_phi(V, V_C, V_C_DOT, *gains(p))
    np.testing.assert_allclose(comp.EvalTimeDerivatives(ctx).CopyToVector(),
                               hand_chi_hat_dot(p, Phi, v_tilde, CHI_HAT0),
                               rtol=1e-12, atol=1e-14)


def test_v_ref_is_phi_chi_hat_on_the_platform_and_v_c_on_the_arm(impl):
    comp, ctx, p = make(impl)
    Phi, _ = hand_phi(V, V_C, V_C_DOT, *gains(p))
    v_ref = comp.GetOutputPort("v_ref").Eval(ctx)
    np.testing.assert_allclose(v_ref[:2], Phi @ CHI_HAT0, rtol=1e-12)
    np.testing.assert_array_equal(v_ref[2:], V_C[2:])
    np.testing.assert_array_equal(comp.GetOutputPort("chi_hat").Eval(ctx), CHI_HAT0)
    # With a different state the output follows it.
    chi = np.array([0.26, 0.25, 0.0, 1.0, 0.0, 1.08])
    ctx.SetContinuousState(chi)
    np.testing.assert_allclose(comp.GetOutputPort("v_ref").Eval(ctx)[:2], Phi @ chi,
                               rtol=1e-12)
    np.testing.assert_array_equal(comp.GetOutputPort("chi_hat").Eval(ctx), chi)


def test_fixed_mode(impl):
    comp, ctx, p = make(impl, "fixed")
    np.testing.assert_array_equal(comp.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(6))
    Phi, _ = hand_phi(V, V_C, V_C_DOT, *gains(p))
    np.testing.assert_allclose(comp.GetOutputPort("v_ref").Eval(ctx)[:2], Phi @ CHI_HAT0,
                               rtol=1e-12)


def test_none_mode(impl):
    comp, ctx, _ = make(impl, "none")
    np.testing.assert_array_equal(comp.EvalTimeDerivatives(ctx).CopyToVector(), np.zeros(6))
    np.testing.assert_array_equal(comp.GetOutputPort("v_ref").Eval(ctx), V_C)


@pytest.mark.parametrize("mode", ["adaptive", "fixed", "none"])
def test_random_inputs_and_states_by_hand(mode, impl):
    for _ in range(20):
        inputs = {"v_c": RNG.uniform(-1, 1, 5), "v_c_dot": RNG.uniform(-2, 2, 5),
                  "v": RNG.uniform(-1, 1, 5), "q": RNG.uniform(-1, 1, 6)}
        chi = RNG.uniform(-1, 1, 6)
        comp, ctx, p = make(impl, mode, inputs)
        ctx.SetContinuousState(chi)
        v_c = inputs["v_c"]
        Phi, v_tilde = hand_phi(inputs["v"], v_c, inputs["v_c_dot"], *gains(p))
        v_ref = v_c if mode == "none" else np.concatenate([Phi @ chi, v_c[2:]])
        chi_dot = hand_chi_hat_dot(p, Phi, v_tilde, chi) if mode == "adaptive" else np.zeros(6)
        np.testing.assert_allclose(comp.GetOutputPort("v_ref").Eval(ctx), v_ref,
                                   rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(comp.GetOutputPort("chi_hat").Eval(ctx), chi)
        np.testing.assert_allclose(comp.EvalTimeDerivatives(ctx).CopyToVector(), chi_dot,
                                   rtol=1e-12, atol=1e-14)


def test_validation(impl):
    # The parameters are validated by the schema, when the scenario is resolved.
    with pytest.raises(ValueError, match="mode"):
        CompensatorParams(mode="bogus").validate()
    with pytest.raises(ValueError, match=r"\bH\b"):
        CompensatorParams(H=[33.4]).validate()
    with pytest.raises(ValueError):
        make_dynamic_compensator(CompensatorParams(bound=AdaptationBound(physical=False)),
                                 CHI_HAT0, NA, "bogus")
    # The physical set (the default) needs the robot's b.
    with pytest.raises(ValueError, match="bound.physical needs b"):
        make_dynamic_compensator(CompensatorParams(), CHI_HAT0, NA, impl)
    # CHI_HAT0's theta_3 < 0 and theta_5 > 0: outside the set whatever the sign of b.
    for b in (0.01, -0.01):
        with pytest.raises(ValueError, match="chi_hat0 theta_[35] = .*the sign of b"):
            make_dynamic_compensator(CompensatorParams(), CHI_HAT0, NA, impl, b=b)


# ----------------------------------------------------------------------------
# Lyapunov: the compensator closed on the TRUE velocity-input model (3)
# ----------------------------------------------------------------------------
CHI_TRUE = np.array([0.2604, 0.2509, 0.0, 0.9965, 0.0, 1.0768])  # theta3 = theta5 = 0


class VcSource(LeafSystem):
    """v_c(t) = [0.2 + 0.1 sin t, 0.3 cos(t/2), 0, 0, 0] and its exact derivative."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("v_c", 5, self._vc, prerequisites_of_calc={self.time_ticket()})
        self.DeclareVectorOutputPort("v_c_dot", 5, self._vcd,
                                     prerequisites_of_calc={self.time_ticket()})

    @staticmethod
    def v_c(t):
        return np.array([0.2 + 0.1 * np.sin(t), 0.3 * np.cos(0.5 * t), 0.0, 0.0, 0.0])

    def _vc(self, context, out: BasicVector):
        out.SetFromVector(self.v_c(context.get_time()))

    def _vcd(self, context, out: BasicVector):
        t = context.get_time()
        out.SetFromVector([0.1 * np.cos(t), -0.15 * np.sin(0.5 * t), 0.0, 0.0, 0.0])


class TruePlatform(LeafSystem):
    """theta1 u' - theta3 w^2 + theta4 u = u_ref, theta2 w' + theta5 u w + theta6 w = w_ref.

    The arm channels of v are those of the (constant zero) arm command, taken from
    their own input so that v does not feed through from v_ref (no algebraic loop).
    """

    def __init__(self, chi):
        super().__init__()
        self._chi = chi
        self._v_ref = self.DeclareVectorInputPort("v_ref", 5)
        self._arm = self.DeclareVectorInputPort("arm", 5)
        self.DeclareContinuousState(2)
        self.DeclareVectorOutputPort("v", 5, self._out,
                                     prerequisites_of_calc={self.all_state_ticket(),
                                                            self._arm.ticket()})

    def _out(self, context, out):
        x = context.get_continuous_state_vector().CopyToVector()
        out.SetFromVector(np.concatenate((x, self._arm.Eval(context)[2:])))

    def DoCalcTimeDerivatives(self, context, derivatives):
        u, w = context.get_continuous_state_vector().CopyToVector()
        u_ref, w_ref = self._v_ref.Eval(context)[:2]
        th1, th2, th3, th4, th5, th6 = self._chi
        derivatives.get_mutable_vector().SetFromVector([
            (u_ref + th3 * w * w - th4 * u) / th1,
            (w_ref - th5 * u * w - th6 * w) / th2])


def test_lyapunov_function_is_non_increasing(impl):
    params = CompensatorParams(mode="adaptive", Gamma=[0.0] * 6,
                               bound=AdaptationBound(physical=False))   # eq. (30) exactly
    chi_hat0 = params.initial_chi_hat(CHI_TRUE) + [0.0, 0.0, 0.05, 0.0, -0.05, 0.0]
    b = DiagramBuilder()
    src = b.AddSystem(VcSource())
    comp = b.AddSystem(make_dynamic_compensator(params, chi_hat0, NA, impl))
    plant = b.AddSystem(TruePlatform(CHI_TRUE))
    q = b.AddSystem(ConstantVectorSource(np.zeros(6)))
    b.Connect(src.GetOutputPort("v_c"), comp.GetInputPort("v_c"))
    b.Connect(src.GetOutputPort("v_c_dot"), comp.GetInputPort("v_c_dot"))
    b.Connect(src.GetOutputPort("v_c"), plant.GetInputPort("arm"))
    b.Connect(plant.GetOutputPort("v"), comp.GetInputPort("v"))
    b.Connect(q.get_output_port(), comp.GetInputPort("q"))
    b.Connect(comp.GetOutputPort("v_ref"), plant.GetInputPort("v_ref"))
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    set_initial_state(comp, ctx)
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    plant_ctx.SetContinuousState([0.0, 0.0])  # v~(0) = v_c(0) = [0.2, 0.3]
    comp_ctx = comp.GetMyContextFromRoot(ctx)

    HM = np.array(params.H) * CHI_TRUE[:2]      # H M, M = diag(theta1, theta2)
    gamma = np.array(params.gamma)

    def V():
        t = ctx.get_time()
        v = plant_ctx.get_continuous_state_vector().CopyToVector()
        v_tilde = VcSource.v_c(t)[:2] - v
        chi_tilde = comp_ctx.get_continuous_state_vector().CopyToVector() - CHI_TRUE
        return 0.5 * v_tilde @ (HM * v_tilde) + 0.5 * chi_tilde @ (gamma * chi_tilde)

    sim = Simulator(diagram, ctx)
    integ = sim.get_mutable_integrator()
    integ.set_target_accuracy(1e-8)
    integ.set_maximum_step_size(2e-2)
    values = [V()]
    for t in np.arange(0.05, 5.0 + 1e-9, 0.05):
        sim.AdvanceTo(t)
        values.append(V())
    values = np.array(values)
    assert values[0] > 0.3  # a real initial error
    increases = np.diff(values)
    assert np.all(increases <= 1e-9 * values[:-1]), (increases.max(), values)
    assert values[-1] < 0.9 * values[0]  # and it does decrease
    # The velocity error converges (V_dot < 0 while v~ != 0).
    v_end = plant_ctx.get_continuous_state_vector().CopyToVector()
    assert np.linalg.norm(VcSource.v_c(5.0)[:2] - v_end) < 0.05
