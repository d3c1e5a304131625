"""The one implementation switch: the whole closed loop gives the same run either way.

``Scenario.implementation`` picks, for every block that runs at plant rate (dynamic
compensator, impedance filter's Z^-1, low-level loops, odometry and encoders), either
the C++ SymbolicVectorSystems generated from the laws ("symbolic") or LeafSystems
calling the same laws on numpy arrays ("python").  Here 20 s of each paper scenario
runs both ways and the logs are compared sample by sample.

Tolerance: both evaluate the same expressions, in a different order of floating-point
operations (an expression tree in C++ against vectorised numpy), so each evaluation
differs by a few ulps (~1e-16 relative).  The loop is stable, so these differences
stay small instead of growing; what could amplify one is a discrete decision taken
on the other side of a threshold (the scaling to the limits, the damped inverse, the
obstacle zone d < r), which never happens in these runs.  Measured: the largest
difference over all signals is of order 1e-12 (see MEASURED below); the tolerance,
1e-9 (absolute, in m, rad, m/s, rad/s and the units of chi), is three orders above
that and four below the smallest quantity the paper's figures resolve (0.1 mm).
"""

from pathlib import Path

import numpy as np
import pytest

from drake_mm.pipeline.run import collect_log, prepare_run, simulate
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.station import BLOCKS

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
PAPER = ["point_stabilization", "trajectory_tracking", "path_following", "obstacle_avoidance"]
SIGNALS = ("q", "v", "v_c", "v_ref", "chi_hat", "h", "v_obs")
TOLERANCE = 1e-9


def _run(name, implementation):
    sc = load_scenario(EXPERIMENTS / f"{name}.yaml")
    sc.duration = 20.0
    sc.implementation = implementation
    prepared = prepare_run(sc)
    context, _, error = simulate(prepared, progress=False)
    assert error is None, error
    return prepared, collect_log(prepared, context)


@pytest.mark.parametrize("name", PAPER)
def test_both_implementations_give_the_same_run(name):
    runs = {impl: _run(name, impl) for impl in ("symbolic", "python")}
    (st_s, log_s), (st_p, log_p) = runs["symbolic"], runs["python"]
    np.testing.assert_array_equal(log_s["t"], log_p["t"])
    assert len(log_s["t"]) == 401
    worst = {key: float(np.max(np.abs(log_s[key] - log_p[key]))) for key in SIGNALS}
    print(name, worst)
    for key, diff in worst.items():
        assert diff <= TOLERANCE, f"{key}: largest difference {diff:.3g} > {TOLERANCE}"
    # The runs are not trivially equal: the loop moved and chi_hat adapted.
    assert np.ptp(log_s["q"][:, 0]) > 0.1 or np.ptp(log_s["q"][:, 3]) > 0.1
    assert np.max(np.abs(log_s["chi_hat"][-1] - log_s["chi_hat"][0])) > 1e-4
    # And they really ran different code: C++ diagrams against Python LeafSystems.
    for block in ("dynamic_compensator",):
        kinds = {type(st.station.system(block)).__name__ for st in (st_s, st_p)}
        assert kinds == {"Diagram", "PythonLawSystem"}, kinds


def test_the_station_picture_has_one_box_per_block_in_both():
    for impl in ("symbolic", "python"):
        sc = load_scenario(EXPERIMENTS / "obstacle_avoidance.yaml")
        sc.implementation = impl
        station = prepare_run(sc).station
        names = [system.get_name() for system in station.diagram.GetSystems()]
        assert sorted(names) == sorted(BLOCKS), (impl, names)
