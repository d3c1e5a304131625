"""Scenarios: typed dataclasses loaded from YAML (a misspelt key is an error).

A scenario is everything one run needs: the robot, its initial state, the motion
problem and its reference, the controller's gains and limits, the compensator,
the obstacles, the simulator settings, the duration and the logging period.
"""


import dataclasses
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from drake_mm.faults import Faults
from drake_mm.guards import GuardConfig
from drake_mm.obstacles import Obstacle
from drake_mm.robot import RobotConfig
from drake_mm.systems.dynamic_compensator import CompensatorParams
from drake_mm.systems.impedance_filter import ObstacleAvoidanceParams
from drake_mm.systems.kinematic_controller import KinematicControllerParams
from drake_mm.systems.range_sensor import RangeSensorParams

PROBLEMS = ("point_stabilization", "trajectory_tracking", "path_following")

#: chi of the default simulated robot, identified by ``python -m drake_mm.identify``
#: (40 s of excitation, least squares with the compensator's regressor).
IDENTIFIED_CHI = [0.25027, 0.20068, 0.00113, 1.00074, 0.0132, 0.99848]


@dataclasses.dataclass
class PaperCurve:
    """h(s) = [a s, b sin(pi s / period_factor), z] (section 5, experiment 2)."""

    a: float = 0.15
    b: float = 1.0
    period_factor: float = 17.0
    z: float = 0.47


@dataclasses.dataclass
class ReferenceConfig:
    """The motion problem and its reference (section 3).

    Attributes
    ----------
    problem : "point_stabilization", "trajectory_tracking" or "path_following".
    target : point stabilisation: the constant h_d (m).
    curve : "paper" (the PaperCurve) or "waypoints" (a cubic spline through
        ``waypoints``; for trajectories at ``waypoint_times``).
    paper : parameters of the paper's curve.
    waypoints : list of [x, y, z] points.
    waypoint_times : trajectory tracking with waypoints: times of the points (s).
    s_range : path following on the paper's curve: range of its parameter s.
    v_P : path following: desired speed along the path (m/s) (ours).
    k1 : path following: |v_hd| = v_P / (1 + k1 |h_tilde|) (ours).
    """

    problem: str = "trajectory_tracking"
    target: list[float] = dataclasses.field(default_factory=lambda: [3.0, -2.0, 0.55])
    curve: str = "paper"
    paper: PaperCurve = dataclasses.field(default_factory=PaperCurve)
    waypoints: list[list[float]] = dataclasses.field(default_factory=list)
    waypoint_times: list[float] = dataclasses.field(default_factory=list)
    s_range: list[float] = dataclasses.field(default_factory=lambda: [0.0, 68.0])
    v_P: float = 0.2
    k1: float = 5.0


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
    obstacles : obstacles on the floor.
    compensator : dynamic compensator (eqs. 27-30).
    chi_true : identified chi of the simulated robot (the reference of the initial error).
    simulator : pydrake SimulatorConfig (integrator of the continuous states).
    implementation : "symbolic" (default): the blocks that run at plant rate and are
        polynomial (the compensator, the impedance filter) are C++
        SymbolicVectorSystems with the paper's expressions; "python": the reference
        LeafSystems.  Both compute the same thing (tests/test_fast_blocks.py).
    guards : bounds beyond which a run is stopped as diverged.
    faults : a payload changed mid-run, sensor noise (see :mod:`drake_mm.faults`).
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
            raise ValueError(f"duration = {self.duration}: must be > 0")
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
        if self.implementation not in ("symbolic", "python"):
            raise ValueError(f"implementation = {self.implementation!r}: allowed "
                             "'symbolic', 'python'")
        ref = self.reference
        if ref.problem not in PROBLEMS:
            raise ValueError(f"reference.problem = {ref.problem!r}: allowed {PROBLEMS}")
        if ref.curve not in ("paper", "waypoints"):
            raise ValueError(f"reference.curve = {ref.curve!r}: allowed 'paper', 'waypoints'")
        if len(ref.target) != 3 or not np.all(np.isfinite(ref.target)):
            raise ValueError(f"reference.target = {ref.target}: needs finite [x, y, z]")


def load_scenario(path) -> Scenario:
    """Load a scenario YAML file (unknown keys and wrong types are errors)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"scenario file not found: {path}")
    scenario = yaml_load_typed(schema=Scenario, filename=str(path), defaults=Scenario())
    if scenario.name == "run":
        scenario.name = path.stem
    return scenario


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text, every default filled in."""
    return yaml_dump_typed(scenario)
