"""The robot's plant-rate blocks, each built from one law in both implementations.

``low_level_velocity_loops`` and ``odometry_and_encoders`` are LawBlocks: the
LeafSystem ("python") and the C++ SymbolicVectorSystems ("symbolic") run the same
functions.  Each is checked against numbers worked out by hand, and a closed robot
run gives the same trajectory in both.
"""

import numpy as np
import pytest
from closed_form import h_closed_form
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_mm.common.law_blocks import IMPLEMENTATIONS, default_context
from drake_mm.robot.kinematics import MobileManipulatorKinematics
from drake_mm.robot.low_level_loops import (
    LowLevelGains,
    make_arm_gravity_feedforward,
    make_low_level_loops,
)
from drake_mm.robot.model import models_dir
from drake_mm.robot.sensors import make_odometry_and_encoders
from drake_mm.robot.subsystem import compute_low_level_gains, make_robot
from drake_mm.schema import RobotConfig, Scenario

NQ = NV = 6  # the default model's plant: planar base (3) + three arm joints
S3 = np.sqrt(3.0)


def plant_state(kinematics, q, qd):
    """The plant's state holding q = [x, y, psi, theta...] and qd (world velocities)."""
    idx = kinematics.indices
    x = np.zeros(NQ + NV)
    x[idx.q_index] = q
    x[NQ + idx.qd_index] = qd
    return x


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_odometry_and_encoders_by_hand(kinematics, implementation):
    block = make_odometry_and_encoders(kinematics, NQ, NV, implementation)
    assert block.get_name() == "odometry_and_encoders"
    assert [block.get_output_port(k).get_name() for k in range(4)] == ["q", "v", "h", "slip"]
    # Heading 30 deg, the platform moving 0.3 m/s along world x and -0.2 m/s along y.
    q = np.array([1.0, -2.0, np.pi / 6, 0.3, 0.5, -1.0])
    qd = np.array([0.3, -0.2, 0.4, 0.1, 0.2, 0.3])
    ctx = block.CreateDefaultContext()
    block.GetInputPort("plant_state").FixValue(ctx, plant_state(kinematics, q, qd))
    out = {name: block.GetOutputPort(name).Eval(ctx) for name in ("q", "v", "h", "slip")}
    # u = cos psi x_dot + sin psi y_dot; v_lat = -sin psi x_dot + cos psi y_dot.
    u = 0.3 * S3 / 2 - 0.2 / 2              # 0.159808
    v_lat = -0.3 / 2 - 0.2 * S3 / 2         # -0.323205
    np.testing.assert_allclose(out["q"], q, atol=0)
    np.testing.assert_allclose(out["v"], [u, 0.4, 0.1, 0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(out["slip"], [v_lat], atol=1e-15)
    np.testing.assert_allclose(out["h"], h_closed_form(q), atol=1e-12)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_low_level_loops_by_hand(kinematics, implementation):
    gains = LowLevelGains(kp=np.array([100.0, 20.0, 2.0, 3.0, 4.0]),
                          ki=np.array([4.0, 1.0, 10.0, 20.0, 30.0]), lateral_damping=1000.0)
    block = make_low_level_loops(gains, kinematics.indices, NQ, NV, implementation)
    assert block.get_name() == "low_level_velocity_loops"
    ctx = default_context(block)
    np.testing.assert_array_equal(block.GetMyContextFromRoot(ctx).get_continuous_state_vector()
                                  .CopyToVector(), np.zeros(5))
    # Heading 90 deg: forward is world +y, the platform slides 0.05 m/s along world +x
    # (lateral speed -0.05 m/s).
    q = np.array([0.0, 0.0, np.pi / 2, 0.0, 0.6, -1.2])
    qd = np.array([0.05, 0.4, 0.1, 0.2, -0.1, 0.3])
    v_ref = np.array([0.5, 0.3, 0.0, 0.1, -0.2])
    integral = np.array([0.01, 0.02, -0.03, 0.04, 0.05])
    tau_g = np.array([0.0, 1.5, 0.4])
    block.GetMyMutableContextFromRoot(ctx).SetContinuousState(integral)
    block.GetInputPort("plant_state").FixValue(ctx, plant_state(kinematics, q, qd))
    block.GetInputPort("v_ref").FixValue(ctx, v_ref)
    block.GetInputPort("tau_g").FixValue(ctx, tau_g)
    force = block.GetOutputPort("generalized_force").Eval(ctx)
    f_forward = 100 * (0.5 - 0.4) + 4 * 0.01           # 10.04 N along world +y
    f_lateral = -1000 * (-0.05)                          # 50 N grip, along body +y = world -x
    tau_psi = 20 * (0.3 - 0.1) + 1 * 0.02                # 4.02 N m
    arm = [2 * (0.0 - 0.2) + 10 * -0.03 + 0.0,           # -0.7
           3 * (0.1 + 0.1) + 20 * 0.04 + 1.5,            # 2.9
           4 * (-0.2 - 0.3) + 30 * 0.05 + 0.4]           # -0.1
    expected = np.zeros(NV)
    expected[kinematics.indices.qd_index] = [-f_lateral, f_forward, tau_psi, *arm]
    np.testing.assert_allclose(force, expected, atol=1e-12)
    # The state integrates v_ref - v with v = [u, omega, theta_dot...] = [0.4, 0.1, ...].
    np.testing.assert_allclose(block.EvalTimeDerivatives(ctx).CopyToVector(),
                               [0.1, 0.2, -0.2, 0.2, -0.5], atol=1e-15)


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
def test_gravity_inside_the_law_is_drakes_inverse_dynamics(kinematics, implementation):
    # The short arm's loops carry the gravity torque in their law (symbolic plant for the
    # C++ block, the plant for the LeafSystem): the same force as the loops fed by
    # Drake's InverseDynamics block in gravity mode.
    gains = LowLevelGains(kp=np.array([100.0, 20.0, 2.0, 3.0, 4.0]),
                          ki=np.array([4.0, 1.0, 10.0, 20.0, 30.0]), lateral_damping=1000.0)
    idx = kinematics.indices
    inside = make_low_level_loops(gains, idx, NQ, NV, implementation,
                                  gravity=kinematics.arm_gravity_torque)
    fed = make_low_level_loops(gains, idx, NQ, NV, implementation)
    assert [inside.get_input_port(k).get_name() for k in range(inside.num_input_ports())] \
        == ["v_ref", "plant_state"]
    feedforward = make_arm_gravity_feedforward(kinematics)
    contexts = [default_context(b) for b in (inside, fed)]
    ff_ctx = feedforward.CreateDefaultContext()
    rng = np.random.default_rng(8)
    for _ in range(5):
        x = plant_state(kinematics, rng.uniform(-1.5, 1.5, 6), rng.uniform(-1, 1, 6))
        v_ref, integral = rng.uniform(-0.5, 0.5, 5), rng.uniform(-0.1, 0.1, 5)
        feedforward.GetInputPort("plant_state").FixValue(ff_ctx, x)
        for block, ctx in zip((inside, fed), contexts):
            block.GetMyMutableContextFromRoot(ctx).SetContinuousState(integral)
            block.GetInputPort("plant_state").FixValue(ctx, x)
            block.GetInputPort("v_ref").FixValue(ctx, v_ref)
        fed.GetInputPort("tau_g").FixValue(contexts[1],
                                           feedforward.GetOutputPort("tau_g").Eval(ff_ctx))
        forces = [b.GetOutputPort("generalized_force").Eval(c) for b, c in zip((inside, fed),
                                                                               contexts)]
        np.testing.assert_allclose(forces[0], forces[1], atol=1e-12)
        assert abs(forces[0][idx.qd_index[4]]) > 0.1      # the shoulder carries weight


def test_gravity_feedforward_is_the_models(kinematics):
    block = make_arm_gravity_feedforward(kinematics)
    ctx = block.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 6)
        block.GetInputPort("plant_state").FixValue(
            ctx, plant_state(kinematics, q, rng.uniform(-1, 1, 6)))
        tau = block.GetOutputPort("tau_g").Eval(ctx)
        np.testing.assert_allclose(tau, kinematics.arm_gravity_torque(q[3:]), atol=1e-12)
        assert tau[0] == pytest.approx(0.0, abs=1e-12)   # the yaw joint carries no weight
        assert abs(tau[1]) > 0.1                          # the shoulder does
    off = make_arm_gravity_feedforward(kinematics, enabled=False)
    np.testing.assert_array_equal(off.GetOutputPort("tau_g").Eval(off.CreateDefaultContext()),
                                  np.zeros(3))


def test_robot_ports_and_shared_kinematics(kinematics):
    robot = make_robot(RobotConfig(), kinematics=kinematics)
    d = robot.diagram
    assert robot.kinematics is kinematics
    assert [d.get_input_port(k).get_name() for k in range(d.num_input_ports())] == ["v_ref"]
    assert [d.get_output_port(k).get_name() for k in range(d.num_output_ports())] == [
        "q", "v", "h", "slip", "plant_state", "query"]
    for name in ("low_level_velocity_loops", "odometry_and_encoders", "firmware_limits",
                 "plant", "scene_graph"):
        d.GetSubsystemByName(name)
    # The 3-joint arm's gravity torque is inside the loops' law: no separate block.
    assert not d.HasSubsystemNamed("arm_gravity_feedforward")
    assert "tau_g" not in [d.GetSubsystemByName("low_level_velocity_loops").get_input_port(k)
                           .get_name() for k in range(2)]
    other = MobileManipulatorKinematics(str(models_dir() / "urdf" / "mobile_manipulator.urdf"))
    with pytest.raises(ValueError, match="kinematics of"):
        make_robot(RobotConfig(), kinematics=other)


def test_arm_gains_from_the_models_optimal_posture(kinematics):
    """The arm loops are tuned at theta_d from the model (not the paper's numbers)."""
    robot = make_robot(RobotConfig(), kinematics=kinematics)
    theta, _ = kinematics.optimal_arm_configuration()
    assert kinematics.optimal_arm_configuration()[0] is not theta  # a copy of the cache
    paper = compute_low_level_gains(robot.plant, robot.plant.CreateDefaultContext(),
                                    robot.indices, RobotConfig(),
                                    np.array([0, 0, 0, 0, 0.6065, -1.2346]))
    # The model's optimum (0.6068, -1.2310) is 3.6 mrad off the paper's theta_3: the arm
    # inertias, hence gains, move by 1.1e-3 at most.
    np.testing.assert_allclose(robot.gains.kp, paper.kp, rtol=1.5e-3)
    np.testing.assert_allclose(robot.gains.ki, paper.ki, rtol=1.5e-3)


def run_robot(kinematics, implementation, duration=3.0):
    robot = make_robot(RobotConfig(), implementation=implementation, kinematics=kinematics)
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    src = builder.AddSystem(ConstantVectorSource(np.array([0.5, 0.8, 0.3, -0.2, 0.4])))
    builder.Connect(src.get_output_port(), r.GetInputPort("v_ref"))
    logs = {name: LogVectorOutput(r.GetOutputPort(name), builder, 0.01)
            for name in ("q", "v", "h", "slip")}
    sim = Simulator(builder.Build())
    ApplySimulatorConfig(Scenario().simulator, sim)
    robot.set_initial_state(sim.get_mutable_context(), [0, -0.5, 0.2, 0, 0.6, -1.2])
    sim.AdvanceTo(duration)
    return {name: log.FindLog(sim.get_context()).data().T for name, log in logs.items()}


def test_closed_robot_run_is_the_same_in_both_implementations(kinematics):
    """Same law, same integrator: the two agree to rounding."""
    runs = {impl: run_robot(kinematics, impl) for impl in IMPLEMENTATIONS}
    a, b = runs["symbolic"], runs["python"]
    assert a["q"].shape == (301, 6)
    for name in ("q", "v", "h", "slip"):
        np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-12, err_msg=name)
    # It really moved: about 1.2 m along a turning arc, the arm swung.
    assert np.linalg.norm(a["q"][-1, :2] - a["q"][0, :2]) > 1.0
    assert abs(a["q"][-1, 3]) > 0.5


def test_forward_loop_gain_is_the_total_mass_over_tau_u(kinematics):
    robot = make_robot(RobotConfig(), kinematics=kinematics)
    # Forward loop: kp = m / tau_u with m the robot's total mass (the URDF's links).
    total = sum(robot.plant.get_body(b).default_mass()
                for b in robot.plant.GetBodyIndices(robot.indices.model_instance))
    assert 20.0 < total < 40.0
    assert robot.gains.kp[0] == pytest.approx(total / RobotConfig().tau_u)
