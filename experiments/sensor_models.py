"""The paper's obstacle run under both range-sensor models, side by side.

    python experiments/sensor_models.py --out out/sensor_models [--duration S]

Runs ``obstacle_avoidance`` with ``sensor.model: scanner`` (the default: a forward
180 deg laser scan) and ``all_round`` (the platform's distance to the obstacle seen
all round), then draws ``sensor_models.png`` in the output folder: the top view of
both runs, the sensed d and alpha, and omega_obs (the all-round run's safety layer
reads the obstacles' outlines, ``safety.source: scene_graph``: it has no scan).  It prints, per model, the samples
inside the interaction zone (d < r) and those among them with |alpha| > pi/2, where
eqs. (10)-(11) change the sign of the "repulsion".
"""

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from drake_mm.analysis.figures import obstacle_patch
from drake_mm.scenarios import experiment_path
from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario

MODELS = ("scanner", "all_round")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/sensor_models")
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    out = Path(args.out)
    base = load_scenario(experiment_path("obstacle_avoidance"))
    def sensor(model):
        def change(sc):
            sc.sensor.model = model
            if model == "all_round":
                # The safety layer's scan memory needs the scanner's rays; with the
                # all-round sensor it reads the obstacles' outlines instead.
                sc.safety.source = "scene_graph"
        return change

    runs = run_variants(base, {m: (f"obstacle_avoidance_{m}", sensor(m)) for m in MODELS},
                        out, duration=args.duration)
    logs = {m: log for m, (_, _, log) in runs.items()}
    results = {m: summary for m, (_, summary, _) in runs.items()}
    r = base.obstacle_avoidance.r
    fig = Figure(figsize=(12, 7), layout="constrained")
    axes = fig.subplot_mosaic([["top", "top", "top"], ["d", "alpha", "w"]],
                              height_ratios=[1.1, 1])
    ax = axes["top"]
    for obs in base.obstacles:
        ax.add_patch(obstacle_patch(obs, color="tab:orange", alpha=0.6))
        ax.add_patch(obstacle_patch(obs, grow=r, fill=False, ls=":", color="tab:orange"))
    colors = {"scanner": "tab:blue", "all_round": "tab:red"}
    log0 = logs[MODELS[0]]
    ax.plot(log0["h_d"][:, 0], log0["h_d"][:, 1], "k--", lw=1, label="desired $h_d$")
    for model, log in logs.items():
        m = results[model]["metrics"]
        ax.plot(log["q"][:, 0], log["q"][:, 1], color=colors[model], lw=1.2,
                label=f"platform, {model} (clearance {1e3 * m['min_clearance_m']:.0f} mm, "
                      f"RMS $\\|\\tilde h\\|$ 2nd half {1e3 * m['rms_error_second_half_m']:.1f} mm)")
        ax.plot(log["h"][:, 0], log["h"][:, 1], color=colors[model], lw=0.8, ls=":")
    ax.set_xlim(-0.8, 4.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("top view: platform paths (solid), end-effector (dotted); "
                 "interaction zone of radius r around the obstacle (dotted circle)")
    for model, log in logs.items():
        t, d, alpha = log["t"], log["d"], log["alpha"]
        zone = d < r
        axes["d"].plot(t, np.where(np.isfinite(d), d, np.nan), color=colors[model],
                       label=model)
        axes["alpha"].plot(t[zone], alpha[zone], ".", ms=2, color=colors[model],
                           label=model)
        axes["w"].plot(t, log["v_obs"][:, 1], color=colors[model], label=model)
        behind = int(np.sum(zone & (np.abs(alpha) > math.pi / 2)))
        print(f"{model}: {int(zone.sum())} logged samples in the zone d < r, {behind} of "
              f"them with |alpha| > pi/2; min clearance "
              f"{1e3 * results[model]['metrics']['min_clearance_m']:.1f} mm")
    axes["d"].axhline(r, color="k", ls="--", lw=0.8)
    axes["d"].set(xlabel="t [s]", ylabel="d [m]", title="sensed distance d (r dashed)",
                  xlim=(0, 40))
    for a in (math.pi / 2, -math.pi / 2):
        axes["alpha"].axhline(a, color="k", ls="--", lw=0.8)
    axes["alpha"].set(xlabel="t [s]", ylabel="alpha [rad]",
                      title="alpha inside the zone (|alpha| = pi/2 dashed)", xlim=(0, 40))
    axes["w"].set(xlabel="t [s]", ylabel="omega_obs [rad/s]", title="omega_obs = Z^-1 f_w",
                  xlim=(0, 40))
    for k in ("d", "alpha", "w"):
        axes[k].legend(fontsize=7)
    fig.suptitle("Paper's obstacle run: forward laser scanner vs all-round sensor")
    path = out / "sensor_models.png"
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
