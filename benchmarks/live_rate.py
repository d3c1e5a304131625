"""Benchmark: the real-time rate a live run holds (``drake-mm live``), and its headroom.

A live run of a scenario (default: the paper's trajectory tracking) with its page
served (Meshcat on localhost, the scene drawn: h_d, the traces, the scan rays, the
status line; no browser needed) and a script of interactions (an obstacle dropped at
2 s, the offset moved at 4 s and 7 s), paced at real-time rate 1.0 for ``--duration``
simulated seconds.  At every step of the loop (:data:`drake_mm.live.driver.STEP`) the
simulated and the wall time are taken; it reports

- the rate over the whole run (simulated / wall seconds);
- the rate over each wall second (min, max) and the share of those seconds within 5 %
  of 1.0 (the issue's target: within 5 % over 10 s on an idle machine);
- the largest lag of the simulation behind the wall clock (s);
- the rate of the same run unpaced (``rate 0``, no page): the headroom.

    python benchmarks/live_rate.py [--scenario trajectory_tracking] [--duration 10]
        [--json benchmarks/live_rate_results.json]
"""

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from drake_mm.scenarios import experiment_path
from drake_mm.live.command import live_scenario
from drake_mm.live.controls import Script, ScriptEvent
from drake_mm.live.driver import LiveRun
from drake_mm.live.interactions import BUTTON_OF_PROBLEM, ScriptedInteractions
from drake_mm.live.reference import initial_sliders, live_reference_for
from drake_mm.pipeline.run import run_scenario
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.pipeline.validation import kinematics_for

SCRIPT = Script([ScriptEvent(t=2.0, press="drop_obstacle"),
                 ScriptEvent(t=4.0, set="offset_y", value=0.2),
                 ScriptEvent(t=7.0, set="offset_y", value=-0.2)])


class ClockedScript(ScriptedInteractions):
    """The script, with (wall, simulated) time taken at every step of the loop."""

    def __init__(self, *args):
        super().__init__(*args)
        self.clock = []

    def presses(self, t):
        self.clock.append((time.perf_counter(), t))
        return super().presses(t)


def live_once(name: str, duration: float, rate: float, page: bool):
    """(summary, [(wall, t)] at each step) of one live run."""
    scenario = live_scenario(load_scenario(experiment_path(name)), duration)
    source = ClockedScript(SCRIPT, initial_sliders(scenario, kinematics_for(scenario.robot)),
                           BUTTON_OF_PROBLEM[scenario.reference.problem])
    meshcat = None
    if page:
        from pydrake.geometry import Meshcat, MeshcatParams

        meshcat = Meshcat(MeshcatParams(host="localhost"))
    live = LiveRun(scenario, source, live_reference_for(scenario, source), meshcat=meshcat,
                   rate=rate)
    with tempfile.TemporaryDirectory() as out:
        summary = run_scenario(scenario, out, figures=False, progress=False, live=live)
    return summary, source.clock


def rates(clock) -> dict:
    """The figures of the paced run from its (wall, simulated) clock."""
    wall, sim = (np.array(v) for v in zip(*clock))
    wall -= wall[0]
    sim -= sim[0]
    per_second = []
    edges = np.arange(0.0, wall[-1] + 1e-9, 1.0)
    for a, b in zip(edges, edges[1:]):
        ka, kb = np.searchsorted(wall, a), np.searchsorted(wall, b) - 1
        if kb > ka:
            per_second.append((sim[kb] - sim[ka]) / (wall[kb] - wall[ka]))
    per_second = np.array(per_second)
    return {"rate_over_run": float(sim[-1] / wall[-1]),
            "rate_per_wall_second_min": float(per_second.min()),
            "rate_per_wall_second_max": float(per_second.max()),
            "seconds_within_5pct": int(np.sum(np.abs(per_second - 1.0) <= 0.05)),
            "seconds": int(len(per_second)),
            "max_lag_s": float(np.max(wall - sim)),
            "steps": int(len(sim))}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="trajectory_tracking")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--json", type=Path,
                    default=Path(__file__).with_name("live_rate_results.json"))
    args = ap.parse_args(argv)
    paced, clock = live_once(args.scenario, args.duration, 1.0, page=True)
    free, _ = live_once(args.scenario, args.duration, 0.0, page=False)
    out = {"machine": platform.platform(), "cpus": os.cpu_count(),
           "load_average_1min_at_end": os.getloadavg()[0],
           "scenario": args.scenario, "duration_s": args.duration,
           "paced_at_1": rates(clock),
           "unpaced_real_time_factor": free["live_run"]["real_time_factor_running"],
           "collisions": len(paced["collisions"]), "complete": paced["complete"]}
    r = out["paced_at_1"]
    print(f"{args.scenario}, {args.duration:g} s at real-time rate 1.0 with the page: "
          f"rate over the run {r['rate_over_run']:.4f}; per wall second "
          f"{r['rate_per_wall_second_min']:.3f} - {r['rate_per_wall_second_max']:.3f} "
          f"({r['seconds_within_5pct']} of {r['seconds']} s within 5 %); largest lag "
          f"{1e3 * r['max_lag_s']:.1f} ms", flush=True)
    print(f"unpaced, no page: real-time factor {out['unpaced_real_time_factor']} "
          f"(load average {out['load_average_1min_at_end']:.2f} on {out['cpus']} cores)",
          flush=True)
    args.json.write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
