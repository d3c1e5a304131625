"""Every Python block is evaluated once per sample of its own rate (per output port),
counted by drake_mm.analysis.profiling.SystemProfiler on 1 s runs.

By hand, for 1 s: the controller samples every 5 ms at t = 0, 0.005 ... 0.995 (200
samples) plus its initialization sample; the range sensor scans at 50 Hz (t = 0 ... 1.0:
51 scans); the logger samples every 50 ms (21 samples).  A consumer at another rate (the
logger) may ask an output once more at its own instants.
"""

import pytest

from drake_mm.analysis.profiling import SystemProfiler
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.simulation import prepare_run, simulate

SAMPLES, SCANS, LOGS = 200, 51, 21


def _counts(name, implementation="symbolic"):
    sc = load_scenario(SCENARIOS_DIR / f"{name}.yaml")
    sc.duration = 1.0
    sc.implementation = implementation
    assert sc.controller.period == 0.005 and sc.log_period == 0.05
    with SystemProfiler() as prof:
        run = prepare_run(sc)
        _, _, error = simulate(run, progress=False)
    assert error is None, error
    return {label: row["callbacks"] for label, row in prof.table().items()}


@pytest.mark.parametrize("name", ["trajectory_tracking", "path_following"])
def test_each_block_once_per_sample(name):
    counts = _counts(name)
    ctrl = counts["KinematicController"]
    assert ctrl["_Update"] == SAMPLES + 1                   # + the initialization sample
    # its six held outputs are its state groups: reading them runs no Python
    assert set(ctrl) == {"_Update"}, ctrl
    safety = counts["SafetyFilter"]
    assert safety["_Update"] == SAMPLES                     # its sample, after the controller's
    assert safety["_CalcStatus"] <= LOGS + 2, safety        # read by the logger
    sensor = counts["RangeSensor"]
    assert sensor == {"_CalcAlpha": SCANS, "_CalcD": SCANS, "_Update": SCANS}
    assert "impedance_filter" not in counts              # C++ in the default implementation
    if name == "trajectory_tracking":
        assert "TrajectoryReference" not in counts        # C++ (TrajectorySource / SVS)
        ref = _counts(name, "python")["TrajectoryReference"]
        for port in ("_CalcHd", "_CalcVhd", "_CalcAhd"):
            assert ref[port] <= SAMPLES + LOGS + 2, ref
    else:
        ref = counts["PathReference"]
        # the closest-point search: once per sample, and once per log sample (h moved)
        assert ref["_CalcReference"] <= SAMPLES + LOGS + 2, ref
        assert ref["_UpdateS"] == SAMPLES
