"""A scenario resolved once: every default filled, every check done, the model's facts.

The chain from a file to a run is ``load_scenario(path) -> Scenario``,
:func:`resolve` ``(Scenario) -> ResolvedScenario``, then
:func:`~drake_mm.pipeline.station.build_station` ``(ResolvedScenario)``, which checks
nothing of its own.  :func:`resolve` works on a copy: the scenario given is left as it
was, the resolved one holds the values the model supplied
(:func:`~drake_mm.pipeline.model_defaults.fill_model_defaults`) and has passed
:func:`~drake_mm.pipeline.validation.check_scenario`.  ``--check``, ``run``, sweeps and
studies all resolve through this one function.

A :class:`ResolvedScenario` travels to a sweep's worker processes by pickling: its
scenario goes, and the facts are rebuilt from it there without a second check (the
kinematics are built once per model and process).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from drake_mm.pipeline.budget import RunEstimate, estimate_run
from drake_mm.pipeline.validation import (
    check_scenario,
    kinematics_for,
    null_space_avoidance_warning,
    platform_footprint,
)
from drake_mm.robot.facts import arm_height_range
from drake_mm.robot.subsystem import robot_velocity_limits
from drake_mm.schema import Scenario

__all__ = ["ResolvedScenario", "resolve", "trusted"]


@dataclasses.dataclass(frozen=True)
class ResolvedScenario:
    """A checked scenario with its model's facts.

    Attributes
    ----------
    scenario : the scenario, every model default filled in, checked (a copy of the one
        given to :func:`resolve`; not to be changed: a changed scenario is resolved
        again).
    kinematics : the model's shared
        :class:`~drake_mm.robot.kinematics.MobileManipulatorKinematics`.
    estimate : the run's :class:`~drake_mm.pipeline.budget.RunEstimate` (samples, log
        size, memory).
    footprint : the platform's footprint ``(shapes, description)`` of
        :func:`~drake_mm.pipeline.validation.platform_footprint`.
    height_range : the end effector's height range (m) over the arm's joint limits.
    firmware_limits : the limits of v_ref, one per channel.
    avoidance_warning : the warning of
        :func:`~drake_mm.pipeline.validation.null_space_avoidance_warning`, or None.
    """

    scenario: Scenario
    kinematics: object
    estimate: RunEstimate
    footprint: tuple
    height_range: tuple
    firmware_limits: np.ndarray
    avoidance_warning: str | None = None

    @property
    def name(self) -> str:
        return self.scenario.name

    def __reduce__(self):
        return (trusted, (self.scenario,))


def trusted(scenario: Scenario, estimate: RunEstimate | None = None) -> ResolvedScenario:
    """The facts of a scenario that has already been resolved (its defaults filled in,
    checked): for a sweep's worker, which receives what :func:`resolve` made. Nothing
    is checked here; ``estimate``: the run's, if already computed."""
    kin = kinematics_for(scenario.robot)
    if estimate is None:
        estimate = estimate_run(scenario, kin.na)
    return ResolvedScenario(
        scenario=scenario, kinematics=kin, estimate=estimate,
        footprint=platform_footprint(kin), height_range=arm_height_range(kin),
        firmware_limits=robot_velocity_limits(scenario.robot, kin),
        avoidance_warning=null_space_avoidance_warning(scenario, kin))


def resolve(scenario) -> ResolvedScenario:
    """Resolve ``scenario`` once: a copy with the model's defaults filled in, checked
    against its model (:func:`~drake_mm.pipeline.validation.check_scenario`), with the
    model's facts attached.  A :class:`ResolvedScenario` is returned as it is.

    Raises
    ------
    ScenarioError
        Naming the field (dotted path), its value and what is allowed.
    """
    if isinstance(scenario, ResolvedScenario):
        return scenario
    if not isinstance(scenario, Scenario):
        raise TypeError(f"resolve takes a Scenario, not {type(scenario).__name__}")
    sc = copy.deepcopy(scenario)
    return trusted(sc, check_scenario(sc))
