"""The one implementation switch: the whole closed loop gives the same run either way.

``Scenario.implementation`` picks, for every block that runs at plant rate (dynamic
compensator, impedance filter's Z^-1, low-level loops, odometry and encoders), either
the C++ SymbolicVectorSystems generated from the laws ("symbolic") or LeafSystems
calling the same laws on numpy arrays ("python").  Here 20 s of each paper scenario
runs both ways and the logs are compared sample by sample.

Tolerance: both evaluate the same expressions, in a different order of floating-point
operations (an expression tree in C++ against vectorised numpy), so each evaluation
differs by a few ulps (~1e-16 relative).  The loop is stable, so the differences stay
at that level: measured over 20 s, at most 3e-14 (v_ref) in the runs without
obstacles; the tolerance there is 1e-9 (absolute, in m, rad, m/s, rad/s and the units
of chi), five orders above what was measured and five below the 0.1 mm the paper's
figures resolve.  Once the robot is inside an obstacle's interaction zone the runs may part a little
more: the closest points of two convex shapes are not unique when their faces are
nearly parallel (the platform's box and the obstacle), so a 1e-13 difference in the
pose can move the sensed incidence angle by 1e-4 rad; measured, v_obs then differs by
1.3e-5 and q by 2.8e-6.  Those samples are held to 1e-4 (0.1 mm), the samples before
the robot first enters an obstacle's interaction zone (d < r) to 1e-9.
"""

import multiprocessing

import numpy as np
import pytest

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import collect_log, prepare_run, simulate
from drake_mm.pipeline.station import BLOCKS, SAFETY_BLOCK

EXPERIMENTS = SCENARIOS_DIR  # the packaged scenario files
PAPER = ["point_stabilization", "trajectory_tracking", "path_following", "obstacle_avoidance"]
SIGNALS = ("q", "v", "v_c", "v_ref", "chi_hat", "h", "v_obs")
TOLERANCE = 1e-9
TOLERANCE_NEAR_OBSTACLES = 1e-4


def _run(job):
    """20 s of a paper scenario in one implementation: (log, compensator's class name)."""
    name, implementation = job
    sc = load_scenario(EXPERIMENTS / f"{name}.yaml")
    sc.duration = 20.0
    sc.implementation = implementation
    prepared = prepare_run(sc)
    context, _, error = simulate(prepared, progress=False)
    assert error is None, error
    kind = type(prepared.station.system("dynamic_compensator")).__name__
    return collect_log(prepared, context), kind, sc.obstacle_avoidance.r


@pytest.fixture(scope="module")
def runs():
    """The eight runs, two at a time (one process per core)."""
    jobs = [(name, impl) for name in PAPER for impl in ("symbolic", "python")]
    with multiprocessing.get_context("fork").Pool(2) as pool:
        return dict(zip(jobs, pool.map(_run, jobs, chunksize=1)))


@pytest.mark.parametrize("name", PAPER)
def test_both_implementations_give_the_same_run(runs, name):
    (log_s, kind_s, r), (log_p, kind_p, _) = runs[name, "symbolic"], runs[name, "python"]
    np.testing.assert_array_equal(log_s["t"], log_p["t"])
    assert len(log_s["t"]) == 401
    zone = log_s["d"] < r                         # inside an interaction zone
    first = int(np.argmax(zone)) if zone.any() else len(zone)
    for part, tol in ((slice(0, first), TOLERANCE),
                      (slice(first, None), TOLERANCE_NEAR_OBSTACLES)):
        worst = {key: float(np.max(np.abs(log_s[key][part] - log_p[key][part]), initial=0))
                 for key in SIGNALS}
        print(name, part, worst)
        for key, diff in worst.items():
            assert diff <= tol, f"{key}[{part}]: largest difference {diff:.3g} > {tol}"
    # The runs are not trivially equal: the loop moved and chi_hat adapted.
    assert np.ptp(log_s["q"][:, 0]) > 0.1 or np.ptp(log_s["q"][:, 3]) > 0.1
    assert np.max(np.abs(log_s["chi_hat"][-1] - log_s["chi_hat"][0])) > 1e-4
    # And they really ran different code: C++ diagrams against Python LeafSystems.
    assert (kind_s, kind_p) == ("Diagram", "StatefulPythonLawSystem")


def test_the_station_picture_has_one_box_per_block_in_both():
    for impl in ("symbolic", "python"):
        sc = load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")
        sc.implementation = impl
        station = prepare_run(sc).station
        names = [system.get_name() for system in station.diagram.GetSystems()]
        assert sorted(names) == sorted(BLOCKS + (SAFETY_BLOCK,)), (impl, names)
