"""What was decided about a user's robot when its model was loaded, for the run's
first output line and its summary: the locked joints and their values, the wheels left
free, the actuators added, the collision meshes replaced, the arm loops' gains and
their stability margin over the workspace."""

from __future__ import annotations

from drake_mm.pipeline.validation import kinematics_for
from drake_mm.robot.loop_gains import arm_loop_report

__all__ = ["model_notes", "model_summary"]


def _report(scenario):
    kin = kinematics_for(scenario.robot)
    _, report = arm_loop_report(kin, scenario.robot, kin.optimal_arm_configuration()[0])
    return kin, report


def model_notes(scenario) -> list:
    """One line per decision a user should know of (locked joints, added actuators,
    replaced meshes, bounded loop gains); empty for a model that needed none."""
    kin, report = _report(scenario)
    return kin.layout.notes() + report.notes()


def model_summary(scenario) -> dict:
    """The same as plain data, for summary.json's ``robot`` entry."""
    kin, report = _report(scenario)
    layout = kin.layout
    return {
        "arm_joints": list(layout.arm_joints),
        "locked_joints": layout.locked_joints,
        "wheels": list(layout.wheels),
        "added_actuators": list(layout.added_actuators),
        "replaced_meshes": [{"link": link, "file": f, "box_size_m": size}
                            for link, f, size in layout.replaced_meshes],
        "arm_loops": report.as_dict(),
        "notes": model_notes(scenario),
    }
