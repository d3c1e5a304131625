"""The collision monitor checks its samples in batches, off the plant's rate, and
reports what the monitor that checked every sample in its own Python event with the
scene graph's distances reported (tests/data/collision_reference.json, made with that
monitor by tests/data/make_collision_reference.py on the runs of
tests/collision_cases.py): the same contacts, first and last times, samples and stops.
The distances are now the prisms' closed form (drake_mm.robot.prisms, tested in
tests/test_prisms.py against the scene graph and by hand); the scene graph's
box-cylinder distances differ from them by up to 0.2 um in these runs (its GJK; they
are exact for two boxes).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_mm.analysis.profiling import SystemProfiler
from drake_mm.pipeline.collisions import CollisionMonitor
from drake_mm.pipeline.simulation import prepare_run, run_events, simulate
from drake_mm.schema import GuardConfig

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE / "data"))

from collision_cases import CASES, scenario  # noqa: E402
from make_collision_reference import outcome  # noqa: E402

REFERENCE = json.loads((HERE / "data" / "collision_reference.json").read_text())


def test_the_reference_has_contacts_and_clear_runs():
    """The reference holds what the comparison needs: a stop at a contact, an episode
    that closes, one still open at the end, and runs without contact."""
    assert set(REFERENCE) == set(CASES)
    stop = REFERENCE["line_into_stop"]
    assert stop["stopped"] and stop["simulated_s"] == stop["collisions"][0]["t_start"]
    (episode,) = REFERENCE["slalom_continue"]["collisions"]
    assert episode["t_end"] < 35.0 - 1.0                  # closed before the end
    assert REFERENCE["line_into_continue"]["collisions"][0]["t_end"] == 5.0
    assert REFERENCE["line_beside"]["collisions"] == []
    # a check at every 1 ms sample, t = 0 included
    assert REFERENCE["obstacle_run"]["checks"] == 20001


#: m: the reference's scene-graph distances against the closed form, in these runs
DISTANCES = 1e-6


@pytest.mark.parametrize("name", list(CASES))
def test_batched_checks_report_what_every_sample_s_check_reported(name):
    got, ref = outcome(scenario(name)), REFERENCE[name]
    for key in ("checks", "simulated_s", "stopped"):
        assert got[key] == ref[key], key
    assert got["min_distance"] == pytest.approx(ref["min_distance"], abs=DISTANCES)
    assert len(got["collisions"]) == len(ref["collisions"])
    for mine, theirs in zip(got["collisions"], ref["collisions"]):
        depth = mine.pop("max_penetration_m"), theirs.pop("max_penetration_m")
        assert mine == theirs                   # obstacle, body, first and last time
        assert depth[0] == pytest.approx(depth[1], abs=DISTANCES)


def test_no_python_event_at_the_plant_rate():
    """Batched, the monitor has no periodic event: the samples are checked after each
    batch of 10 ms (the controller's default period) by the run's loop, every one of
    them."""
    sc = scenario("line_beside")
    sc.duration = 1.0
    with SystemProfiler((CollisionMonitor,)) as prof:
        run = prepare_run(sc)
        monitor = run.collision_monitor
        assert sc.controller.period == 0.01 and monitor.batch == 10
        calls = []
        catch_up = monitor.catch_up
        monitor.catch_up = lambda context: (calls.append(context.get_time()),
                                            catch_up(context))
        context, _, error = simulate(run, progress=False)
    assert error is None
    # its callbacks: the reset at the initialisation, no check
    assert {k: v["callbacks"] for k, v in prof.table().items()} == {
        "CollisionMonitor": {"_Reset": 1}}
    assert monitor.checks == 1001     # t = 0, 0.001 ... 1.0
    # once after the initialisation, then every 10 ms (the obstacles stay > 0.3 m
    # away: never NEAR)
    assert calls[0] == 0.0 and len(calls) == 1 + 100
    assert np.allclose(np.diff(calls), 0.01)


def test_per_step_checks_give_the_same():
    """The live runs' per-step monitor (a Python event at every sample, the obstacles
    read from the scene graph at each) reports the same as the batched one."""
    runs = {}
    for checks in ("batched", "per_step"):
        with SystemProfiler((CollisionMonitor,)) as prof:
            run = prepare_run(scenario("line_into_continue"), collision_checks=checks)
            simulate(run, progress=False)
        runs[checks] = (run_events(run)["collisions"], run.collision_monitor.min_distance,
                        run.collision_monitor.checks)
        calls = prof.table()["CollisionMonitor"]["callbacks"]
        assert calls.get("_Check", 0) == (5001 if checks == "per_step" else 0)
    assert runs["batched"] == runs["per_step"]
    assert runs["batched"][0][0]["t_start"] == REFERENCE["line_into_continue"][
        "collisions"][0]["t_start"]


def test_a_robot_geometry_that_is_no_prism_is_checked_at_every_sample():
    """A pair without prisms (here: all, as for an arm link's mesh) makes the monitor
    check every sample in its own event, on the scene graph."""
    m = CollisionMonitor([(None, "platform")], [None], GuardConfig(), num_states=3,
                         prisms=[None], batch=0)
    assert m.batch == 0
    with pytest.raises(ValueError, match="prisms of every pair"):
        CollisionMonitor([(None, "platform")], [None], GuardConfig(), num_states=3,
                         prisms=[None], batch=5)
