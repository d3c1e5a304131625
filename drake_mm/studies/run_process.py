"""Preload of the fork server that a sweep's runs are forked from.

A Dask worker of a sweep runs each run in a process of its own
(:func:`drake_mm.studies.sweep.worker.execute_isolated`), forked from a
``multiprocessing`` fork server that imported this module once: importing it imports
pydrake and the run's modules and builds the default robot model's kinematics and
reach (:func:`warm_up`), so that each forked run starts with that work done.  Nothing
else imports this module.
"""

__all__ = ["warm_up"]


def warm_up() -> None:
    """Import the run's modules and build the default model's kinematics and reach
    (cached per model URL in :mod:`drake_mm.robot.kinematics` and
    :mod:`drake_mm.robot.facts`)."""
    import drake_mm.pipeline.run
    import drake_mm.studies.sweep.worker  # noqa: F401 - the run process's own entry point
    from drake_mm.pipeline.validation import kinematics_for
    from drake_mm.robot.facts import arm_height_range
    from drake_mm.schema import DEFAULT_MODEL_URL

    arm_height_range(kinematics_for(DEFAULT_MODEL_URL))


try:
    warm_up()
except Exception:  # noqa: BLE001, S110 - a run forked without it reports what is wrong
    pass
