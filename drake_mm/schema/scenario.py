"""A whole run (:class:`Scenario`): its sections, the identified chi of the default
robot, and :meth:`Scenario.validate`, the one pass of checks over every section.
"""

import dataclasses

import numpy as np
from pydrake.systems.analysis import SimulatorConfig

from drake_mm.common.law_blocks import IMPLEMENTATIONS
from drake_mm.schema.compensator import CompensatorParams
from drake_mm.schema.controller import KinematicControllerParams
from drake_mm.schema.faults import Faults
from drake_mm.schema.guards import GuardConfig
from drake_mm.schema.obstacles import (Obstacle, ObstacleAvoidanceParams,
                                       RangeSensorParams, SafetyParams)
from drake_mm.schema.reference import PROBLEMS, ReferenceConfig
from drake_mm.schema.robot import RobotConfig

#: chi of the default simulated robot, identified by ``drake-mm identify``
#: (40 s of excitation, least squares with the compensator's regressor).
IDENTIFIED_CHI = [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]


@dataclasses.dataclass
class Scenario:
    """One run of the closed loop of the paper's Fig. 4.

    Attributes
    ----------
    name : run name (output folder and figure prefix).
    description : one line for reports.
    duration : simulated seconds.
    log_period : s between logged samples.
    robot : the simulated robot.
    initial_q : [x, y, psi, theta_1 ...] at t = 0.
    reference : motion problem and reference.
    controller : kinematic controller (eq. 8).
    obstacle_avoidance : eqs. 10-11 and the impedance.
    sensor : the range sensor.
    safety : the safety layer (ours).
    obstacles : obstacles on the floor.
    compensator : dynamic compensator (eqs. 27-30).
    chi_true : identified chi of the simulated robot (the reference of the initial error).
    simulator : pydrake SimulatorConfig (integrator of the continuous states).
    implementation : the one switch for the blocks that run at every plant step
        (dynamic compensator, impedance filter, low-level loops, odometry and
        encoders): "symbolic" (default) builds them as C++ ``SymbolicVectorSystem``s
        generated from the laws of :mod:`drake_mm.control.laws`; "python" runs the same
        laws in LeafSystems.  Both give the same run (tests/test_implementations.py).
    guards : bounds beyond which a run is stopped as diverged.
    faults : a payload changed mid-run, sensor noise (see :mod:`drake_mm.pipeline.faults`).
    """

    name: str = "run"
    description: str = ""
    duration: float = 60.0
    log_period: float = 0.05
    robot: RobotConfig = dataclasses.field(default_factory=RobotConfig)
    initial_q: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0, 0.0, 0.6065, -1.2346])
    reference: ReferenceConfig = dataclasses.field(default_factory=ReferenceConfig)
    controller: KinematicControllerParams = dataclasses.field(
        default_factory=KinematicControllerParams)
    obstacle_avoidance: ObstacleAvoidanceParams = dataclasses.field(
        default_factory=ObstacleAvoidanceParams)
    sensor: RangeSensorParams = dataclasses.field(default_factory=RangeSensorParams)
    safety: SafetyParams = dataclasses.field(default_factory=SafetyParams)
    obstacles: list[Obstacle] = dataclasses.field(default_factory=list)
    compensator: CompensatorParams = dataclasses.field(default_factory=CompensatorParams)
    chi_true: list[float] = dataclasses.field(default_factory=lambda: list(IDENTIFIED_CHI))
    simulator: SimulatorConfig = dataclasses.field(
        default_factory=lambda: SimulatorConfig(
            integration_scheme="explicit_euler", max_step_size=1e-3,
            use_error_control=False, accuracy=1e-3))
    implementation: str = "symbolic"
    guards: GuardConfig = dataclasses.field(default_factory=GuardConfig)
    faults: Faults = dataclasses.field(default_factory=Faults)

    def validate(self, na: int | None = None) -> None:
        """Check every value before anything runs; raise ValueError naming the field."""
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration = {self.duration}: must be finite and > 0")
        if not (np.isfinite(self.log_period) and 0 < self.log_period <= self.duration):
            raise ValueError(f"log_period = {self.log_period}: must be in (0, duration]")
        self.robot.validate()
        na = na if na is not None else len(self.initial_q) - 3
        if len(self.initial_q) != 3 + na or not np.all(np.isfinite(self.initial_q)):
            raise ValueError(f"initial_q = {self.initial_q}: needs {3 + na} finite values "
                             "[x, y, psi, theta_1 ...]")
        self.controller.validate(na)
        if self.controller.period > self.duration:
            raise ValueError(f"controller.period = {self.controller.period}: longer than "
                             f"the run ({self.duration} s)")
        self.obstacle_avoidance.validate()
        self.sensor.validate()
        self.safety.validate()
        if self.safety.enabled and self.safety.source == "scan" \
                and self.sensor.model != "scanner":
            raise ValueError(f"safety.source = 'scan' needs sensor.model = 'scanner' (it is "
                             f"{self.sensor.model!r}): set safety.source: scene_graph")
        if self.sensor.period > self.duration:
            raise ValueError(f"sensor.period = {self.sensor.period}: must be in "
                             "(0, duration]")
        for i, obs in enumerate(self.obstacles):
            obs.validate(f"obstacles[{i}]")
        self.compensator.validate()
        self.guards.validate()
        self.faults.validate(3 + na, 2 + na)
        chi = np.asarray(self.chi_true, dtype=float)
        if chi.shape != (6,) or not np.all(np.isfinite(chi)):
            raise ValueError(f"chi_true = {self.chi_true}: needs 6 finite values")
        if self.implementation not in IMPLEMENTATIONS:
            raise ValueError(f"implementation = {self.implementation!r}: allowed "
                             f"{IMPLEMENTATIONS}")
        ref = self.reference
        if ref.problem not in PROBLEMS:
            raise ValueError(f"reference.problem = {ref.problem!r}: allowed {PROBLEMS}")
        if ref.curve not in ("paper", "waypoints"):
            raise ValueError(f"reference.curve = {ref.curve!r}: allowed 'paper', 'waypoints'")
        if len(ref.target) != 3 or not np.all(np.isfinite(ref.target)):
            raise ValueError(f"reference.target = {ref.target}: needs finite [x, y, z]")
