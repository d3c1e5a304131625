"""The robot subsystem: non-holonomic constraint and the low-level velocity loops."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_mm.common.law_blocks import IMPLEMENTATIONS
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import RobotConfig

THETA_D = [0.0, 0.6065, -1.2346]


@pytest.fixture(params=IMPLEMENTATIONS)
def robot(request, kinematics):
    # A Diagram belongs to one parent: every test builds its own robot (both
    # implementations of the loops and encoders; the kinematics is shared).
    return make_robot(RobotConfig(), implementation=request.param, kinematics=kinematics)


def simulate(robot, v_ref, duration, q0=(0, 0, 0, *THETA_D), period=None):
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    src = builder.AddSystem(ConstantVectorSource(np.asarray(v_ref, float)))
    builder.Connect(src.get_output_port(), r.GetInputPort("v_ref"))
    period = period or robot.plant.time_step()
    logs = {name: LogVectorOutput(r.GetOutputPort(name), builder, period)
            for name in ("q", "v", "slip")}
    diagram = builder.Build()
    sim = Simulator(diagram)
    robot.set_initial_state(sim.get_mutable_context(), q0)
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    out = {k: log.FindLog(ctx).data().T for k, log in logs.items()}
    out["t"] = logs["v"].FindLog(ctx).sample_times()
    return out


def time_constant(t, y, y_final):
    """Time to reach 63.2 % of a step from 0 to y_final (linear interpolation)."""
    target = (1 - np.exp(-1)) * y_final
    k = np.argmax(y >= target)
    return np.interp(target, [y[k - 1], y[k]], [t[k - 1], t[k]])


def test_non_holonomic_slip_bound_while_turning(robot):
    """Drive at 1 m/s and turn at 1 rad/s: lateral slip <= 1 % |u| + 2 mm/s at every step."""
    out = simulate(robot, [1.0, 1.0, 0.0, 0.0, 0.0], 6.0)
    u = out["v"][:, 0]
    slip = np.abs(out["slip"][:, 0])
    assert len(slip) >= 5999  # every plant step
    bound = 0.01 * np.abs(u) + 0.002
    assert np.all(slip <= bound), f"max slip excess {np.max(slip - bound):.2e} m/s"
    assert u[-1] == pytest.approx(1.0, abs=1e-3)
    # The platform really turns: after 6 s at 1 rad/s it has gone round ~6 rad.
    assert out["q"][-1, 2] == pytest.approx(6.0 - 0.2, abs=0.1)


@pytest.mark.parametrize("channel,amplitude,low,high", [
    (0, 0.5, 0.15, 0.5),   # u: first-order-like, 0.15-0.5 s (Pioneer ~0.25 s)
    (1, 1.0, 0.15, 0.5),   # omega
    (2, 0.5, 0.0, 0.1),    # theta_1 rate
    (3, 0.5, 0.0, 0.1),    # theta_2 rate
    (4, 0.5, 0.0, 0.1),    # theta_3 rate
])
def test_step_response_time_constant_and_zero_steady_state_error(
        robot, channel, amplitude, low, high):
    v_ref = np.zeros(5)
    v_ref[channel] = amplitude
    duration = 3.0 if channel < 2 else 1.5
    out = simulate(robot, v_ref, duration)
    y = out["v"][:, channel]
    tau = time_constant(out["t"], y, amplitude)
    assert low <= tau <= high, f"time constant {tau:.3f} s"
    # First-order-like: no large overshoot.
    assert y.max() <= 1.12 * amplitude
    # Zero steady-state error (integral action) on a constant reference.
    assert abs(y[-1] - amplitude) <= 2e-3 * amplitude + 1e-4
    # The other channels stay near zero.
    others = np.delete(out["v"][-1], channel)
    assert np.all(np.abs(others) < 0.02)


def test_robot_diagram_ports_and_fixed_input(robot):
    d = robot.diagram
    assert d.get_input_port(0).get_name() == "v_ref"
    assert d.GetInputPort("v_ref").size() == 5
    sizes = {name: d.GetOutputPort(name).size() for name in ("q", "v", "h", "slip")}
    assert sizes == {"q": 6, "v": 5, "h": 3, "slip": 1}
    d.GetOutputPort("query")  # exists
    ctx = d.CreateDefaultContext()
    robot.set_initial_state(ctx, [0, -0.5, 0, 0, 0, 0])
    d.GetInputPort("v_ref").FixValue(ctx, [0.2, 0.0, 0.0, 0.0, 0.0])
    sim = Simulator(d, ctx)
    sim.AdvanceTo(2.0)
    q = d.GetOutputPort("q").Eval(ctx)
    h = d.GetOutputPort("h").Eval(ctx)
    # About 0.2 m/s for 2 s minus the lag tau_u = 0.25 s: x ~ 0.2 (2 - 0.25).
    assert q[0] == pytest.approx(0.2 * (2.0 - 0.25), abs=0.01)
    assert q[1] == pytest.approx(-0.5, abs=1e-3)
    np.testing.assert_allclose(h, [q[0] + 0.505, -0.5, 0.49], atol=2e-3)
