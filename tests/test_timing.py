"""The loop's sampled blocks read the plant's state just after its step (common.timing).

Two samplers of the robot's plant state, every plant step: one at the step's instant
(offset 0), one SAMPLE_OFFSET later.  Drake computes the discrete updates of one instant
from the same context, so the first reads x_n, the state before the plant's step at
t_n, and the second x_{n+1}, the state after it -- what the first reads one step later.
(With Drake's sampled output ports the plant's step is an unrestricted update, done
before the other updates of the instant, and both would read x_{n+1}.)
"""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from drake_mm.common.timing import SAMPLE_OFFSET
from drake_mm.control.laws.paths import PaperPath
from drake_mm.control.systems.kinematic_controller import KinematicController
from drake_mm.control.systems.range_sensor import RangeSensor
from drake_mm.control.systems.references import PathReference
from drake_mm.robot.subsystem import make_robot
from drake_mm.schema import KinematicControllerParams, RangeSensorParams, RobotConfig


class Sampler(LeafSystem):
    """Records the input at each of its periodic samples."""

    def __init__(self, size, period, offset):
        super().__init__()
        self.samples = []
        self._u = self.DeclareVectorInputPort("u", size)
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, offset, self._update)

    def _update(self, context, discrete_state):
        self.samples.append((context.get_time(), self._u.Eval(context).copy()))


def test_a_block_sampled_at_the_offset_reads_the_state_after_the_plant_step():
    config = RobotConfig()
    robot = make_robot(config)
    h = config.time_step
    builder = DiagramBuilder()
    r = builder.AddSystem(robot.diagram)
    command = builder.AddSystem(ConstantVectorSource(np.array([0.3, 0.5, 0.2, 0.0, 0.0])))
    builder.Connect(command.get_output_port(), r.GetInputPort("v_ref"))
    n = r.GetOutputPort("plant_state").size()
    at_step = builder.AddSystem(Sampler(n, h, 0.0))
    after_step = builder.AddSystem(Sampler(n, h, SAMPLE_OFFSET))
    for sampler in (at_step, after_step):
        builder.Connect(r.GetOutputPort("plant_state"), sampler.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    robot.set_initial_state(simulator.get_mutable_context(),
                            np.array([0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346]))
    simulator.AdvanceTo(20 * h)
    before = at_step.samples
    after = after_step.samples
    assert len(before) >= 20 and len(after) >= 19
    for k in range(19):
        t_before, x_before = before[k]
        t_after, x_after = after[k]
        assert t_after == pytest.approx(t_before + SAMPLE_OFFSET, abs=1e-15)
        np.testing.assert_array_equal(x_after, before[k + 1][1])   # x_{n+1}
        if k > 2:                                                  # the robot moves
            assert np.max(np.abs(x_after - x_before)) > 1e-9


def _offsets(system):
    return [system.GetUniquePeriodicDiscreteUpdateAttribute().offset_sec()]


def test_the_loop_s_sampled_blocks_sample_at_the_offset(kinematics):
    assert _offsets(KinematicController(kinematics, KinematicControllerParams())) == \
        [SAMPLE_OFFSET]
    assert _offsets(PathReference(PaperPath(), v_P=0.1, k1=1.0, period=0.005)) == \
        [SAMPLE_OFFSET]
    assert _offsets(RangeSensor(RangeSensorParams(model="all_round"))) == [SAMPLE_OFFSET]
