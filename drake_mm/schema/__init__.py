"""The schema of a run: every configuration dataclass and its checks.

A scenario file is a YAML document of :class:`~drake_mm.schema.scenario.Scenario`,
loaded with ``pydrake.common.yaml.yaml_load_typed`` (a misspelt key is an error).  Each
dataclass checks its own values in ``validate`` (a ``ValueError`` naming the field, the
value and what is allowed); :meth:`~drake_mm.schema.scenario.Scenario.validate` is the
one pass over all of them.  Checks that need the robot model (reach, joint limits, the
platform's footprint) are in :mod:`drake_mm.pipeline.validation`.

Every name is imported from here (``from drake_mm.schema import Scenario``); the
modules hold the sections of a scenario:

- :mod:`~drake_mm.schema.robot`: the simulated robot (``robot``);
- :mod:`~drake_mm.schema.reference`: the motion problem and its reference
  (``reference``);
- :mod:`~drake_mm.schema.controller`: the kinematic controller (``controller``);
- :mod:`~drake_mm.schema.compensator`: the dynamic compensator (``compensator``);
- :mod:`~drake_mm.schema.obstacles`: the obstacles, obstacle avoidance, the range
  sensor and the safety layer (``obstacles``, ``obstacle_avoidance``, ``sensor``,
  ``safety``);
- :mod:`~drake_mm.schema.guards`: the bounds that stop a diverged run (``guards``);
- :mod:`~drake_mm.schema.faults`: the faults injected into a run (``faults``);
- :mod:`~drake_mm.schema.scenario`: the whole run, and the implementations of the
  plant-rate blocks (``IMPLEMENTATIONS``, one switch for the whole diagram).

Values marked (ours) are not given by the paper or the robot's data sheets.
"""

from drake_mm.schema.compensator import (BOUND_MODES, COMPOSITE_GAINS, MODES,
                                         AdaptationBound, CompensatorParams,
                                         CompositeAdaptation)
from drake_mm.schema.controller import (DEFAULT_DAMPING, DEFAULT_W_THRESHOLD,
                                        V_C_DOT_MODES, KinematicControllerParams)
from drake_mm.schema.faults import MAX_SEED, Faults, PayloadFault, SensorNoise
from drake_mm.schema.guards import ON_COLLISION, GuardConfig
from drake_mm.schema.obstacles import (SAFETY_SOLVERS, SAFETY_SOURCES, Obstacle,
                                       ObstacleAvoidanceParams, RangeSensorParams,
                                       SafetyParams)
from drake_mm.schema.reference import PROBLEMS, PaperCurve, ReferenceConfig
from drake_mm.schema.robot import DEFAULT_MODEL_URL, RobotConfig
from drake_mm.schema.scenario import IDENTIFIED_CHI, IMPLEMENTATIONS, Scenario

__all__ = [
    "BOUND_MODES", "COMPOSITE_GAINS", "DEFAULT_DAMPING", "DEFAULT_MODEL_URL",
    "DEFAULT_W_THRESHOLD", "IDENTIFIED_CHI", "IMPLEMENTATIONS", "MAX_SEED", "MODES",
    "ON_COLLISION", "PROBLEMS", "SAFETY_SOLVERS", "SAFETY_SOURCES", "V_C_DOT_MODES",
    "AdaptationBound", "CompensatorParams", "CompositeAdaptation", "Faults",
    "GuardConfig", "KinematicControllerParams", "Obstacle", "ObstacleAvoidanceParams",
    "PaperCurve", "PayloadFault", "RangeSensorParams", "ReferenceConfig", "RobotConfig",
    "SafetyParams", "Scenario", "SensorNoise",
]
