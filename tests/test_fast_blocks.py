"""The C++ implementations of the plant-rate blocks compute what the LeafSystems compute.

The station uses C++ blocks (SymbolicVectorSystem, LinearSystem, InverseDynamics) for
the blocks that run at every plant step; the Python LeafSystems are the reference
implementations.  Here both are evaluated at the same random inputs and states.
"""

import numpy as np
import pytest

from drake_mm.control.systems.dynamic_compensator import (
    AdaptiveDynamicCompensator,
    make_dynamic_compensator_symbolic,
)
from drake_mm.control.systems.impedance_filter import (
    ImpedanceFilter,
    make_impedance_filter_fast,
)
from drake_mm.robot.low_level_loops import (
    LowLevelVelocityLoops,
    make_low_level_loops_symbolic,
)
from drake_mm.robot.sensors import OdometryAndEncoders, make_velocity_encoder_symbolic
from drake_mm.robot.subsystem import compute_low_level_gains, make_robot
from drake_mm.schema import CompensatorParams, ObstacleAvoidanceParams, RobotConfig

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("mode", ["adaptive", "fixed", "none"])
def test_symbolic_compensator_equals_leaf_system(mode):
    params = CompensatorParams(mode=mode)
    chi0 = np.array([0.3, 0.25, 0.01, 0.8, 0.02, 0.9])
    leaf = AdaptiveDynamicCompensator(params, chi0, 3)
    diagram, law = make_dynamic_compensator_symbolic(params, chi0, 3)
    for _ in range(20):
        inputs = {"v_c": RNG.uniform(-1, 1, 5), "v_c_dot": RNG.uniform(-2, 2, 5),
                  "v": RNG.uniform(-1, 1, 5), "q": RNG.uniform(-1, 1, 6)}
        chi = RNG.uniform(-1, 1, 6)
        c1, c2 = leaf.CreateDefaultContext(), diagram.CreateDefaultContext()
        c1.SetContinuousState(chi)
        law.GetMyMutableContextFromRoot(c2).SetContinuousState(chi)
        for name, val in inputs.items():
            leaf.GetInputPort(name).FixValue(c1, val)
            diagram.GetInputPort(name).FixValue(c2, val)
        np.testing.assert_allclose(diagram.GetOutputPort("v_ref").Eval(c2),
                                   leaf.GetOutputPort("v_ref").Eval(c1), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(diagram.GetOutputPort("chi_hat").Eval(c2), chi)
        np.testing.assert_allclose(diagram.EvalTimeDerivatives(c2).CopyToVector(),
                                   leaf.EvalTimeDerivatives(c1).CopyToVector(),
                                   rtol=1e-12, atol=1e-14)


def test_fast_impedance_filter_equals_leaf_system():
    params = ObstacleAvoidanceParams()
    leaf = ImpedanceFilter(params)
    diagram, _ = make_impedance_filter_fast(params)
    cases = [(0.4, 0.3), (0.4, 0.0), (0.1, -1.2), (params.r, 0.2), (2.0, 0.1), (np.inf, 0.0)]
    for d, alpha in cases:
        x = RNG.uniform(-1, 1, 4)
        c1, c2 = leaf.CreateDefaultContext(), diagram.CreateDefaultContext()
        c1.SetContinuousState(x)
        c2.SetContinuousState(x)
        for c, sys_ in ((c1, leaf), (c2, diagram)):
            sys_.GetInputPort("d").FixValue(c, [d])
            sys_.GetInputPort("alpha").FixValue(c, [alpha])
        np.testing.assert_allclose(diagram.EvalTimeDerivatives(c2).CopyToVector(),
                                   leaf.EvalTimeDerivatives(c1).CopyToVector(), atol=1e-12)
        np.testing.assert_allclose(diagram.GetOutputPort("v_obs").Eval(c2),
                                   leaf.GetOutputPort("v_obs").Eval(c1), atol=1e-15)


def test_symbolic_low_level_loops_equal_leaf_system():
    robot = make_robot(RobotConfig())
    plant, idx, kin = robot.plant, robot.indices, robot.kinematics
    nq, nv = plant.num_positions(), plant.num_velocities()
    leaf = LowLevelVelocityLoops(robot.gains, idx, nq, nv, plant.time_step(),
                                 gravity=kin.arm_gravity_torque)
    fast = make_low_level_loops_symbolic(robot.gains, idx, nq, nv, gravity_plant=kin.plant)
    for _ in range(10):
        x = np.concatenate([RNG.uniform(-1, 1, nq), RNG.uniform(-1, 1, nv)])
        v_ref = RNG.uniform(-1, 1, idx.nv)
        integral = RNG.uniform(-0.1, 0.1, idx.nv)
        q_arm = x[idx.q_index[3:]]
        c1, c2 = leaf.CreateDefaultContext(), fast.CreateDefaultContext()
        c1.SetDiscreteState(leaf.integral_group, integral)
        c1.SetDiscreteState(leaf.gravity_group, kin.arm_gravity_torque(q_arm))
        c2.SetContinuousState(integral)
        for c, sys_ in ((c1, leaf), (c2, fast)):
            sys_.GetInputPort("plant_state").FixValue(c, x)
            sys_.GetInputPort("v_ref").FixValue(c, v_ref)
        np.testing.assert_allclose(fast.GetOutputPort("generalized_force").Eval(c2),
                                   leaf.GetOutputPort("generalized_force").Eval(c1),
                                   rtol=1e-10, atol=1e-10)


def test_symbolic_velocity_encoders_equal_odometry():
    robot = make_robot(RobotConfig())
    plant, idx = robot.plant, robot.indices
    nq, nv = plant.num_positions(), plant.num_velocities()
    leaf = OdometryAndEncoders(robot.kinematics, nq, nv)
    fast = make_velocity_encoder_symbolic(idx, nq, nv)
    for _ in range(10):
        x = np.concatenate([RNG.uniform(-3, 3, nq), RNG.uniform(-1, 1, nv)])
        c1, c2 = leaf.CreateDefaultContext(), fast.CreateDefaultContext()
        leaf.GetInputPort("plant_state").FixValue(c1, x)
        fast.get_input_port().FixValue(c2, x)
        np.testing.assert_allclose(fast.get_output_port().Eval(c2),
                                   leaf.GetOutputPort("v").Eval(c1), atol=1e-14)


def test_gains_come_from_the_model():
    robot = make_robot(RobotConfig())
    g = compute_low_level_gains(robot.plant, robot.plant.CreateDefaultContext(),
                                robot.indices, RobotConfig())
    # Forward loop: kp = m / tau_u with m the robot's total mass (SPEC masses + arm).
    total = sum(robot.plant.get_body(b).default_mass()
                for b in robot.plant.GetBodyIndices(robot.indices.model_instance))
    assert g.kp[0] == pytest.approx(total / 0.25)
