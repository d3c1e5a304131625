"""Joint limits kept in the null space: ``drake_mm/scenarios/joint_limits.yaml`` run with
today's eq. (12) (``controller.joint_limit_margin: 0``) and with the joint-limit term of
ours (margin 0.4 rad), side by side in ``docs/joint_limits.png``.

    python experiments/joint_limits.py [--out out] [--figure docs/joint_limits.png]
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.validation import kinematics_for

HERE = Path(__file__).resolve().parent
SCENARIO = SCENARIOS_DIR / "joint_limits.yaml"
MARGIN = 0.4  # rad (ours)


def _margin(margin):
    def change(sc):
        sc.controller.joint_limit_margin = margin
    return change


def run_both(out: Path, duration=None) -> dict:
    """{margin: (scenario, summary, log)} for joint_limit_margin 0 (off) and MARGIN."""
    return run_variants(load_scenario(SCENARIO),
                        {0.0: ("joint_limits_off", _margin(0.0)),
                         MARGIN: ("joint_limits_on", _margin(MARGIN))},
                        out, duration=duration, progress=False)


def joint_margins(sc, log) -> np.ndarray:
    """Per arm joint, the smallest distance to either limit over the run (rad)."""
    lo, hi = kinematics_for(sc.robot).joint_limits()
    th = log["q"][:, 3:]
    return np.minimum((th - lo).min(axis=0), (hi - th).min(axis=0))


def draw(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True, sharey="row")
    titles = {0.0: "today: eq. (12), joint_limit_margin = 0",
              MARGIN: f"with the joint-limit term (ours), margin {MARGIN} rad"}
    for col, (margin, (sc, _, log)) in enumerate(sorted(results.items())):
        lo, hi = kinematics_for(sc.robot).joint_limits()
        t = log["t"]
        ax = axes[0, col]
        ax.plot(t, log["q"][:, 5], color="tab:blue", label=r"$\theta_3$")
        ax.axhline(lo[2], color="k", lw=1.5, label=r"limit of $\theta_3$")
        ax.axhspan(lo[2], lo[2] + MARGIN, color="tab:orange", alpha=0.2,
                   label=f"band of {MARGIN} rad")
        ax.set_ylabel("rad")
        ax.set_title(titles[margin], fontsize=11)
        ax.legend(loc="upper right", fontsize=8)
        closest = max(float(joint_margins(sc, log)[2]), 0.0)
        ax.text(0.18, 0.72, f"closest to its limit: {closest:.3f} rad"
                + (" (at the limit)" if closest < 1e-3 else ""),
                transform=ax.transAxes, fontsize=9)
        ax = axes[1, col]
        ax.plot(t, 1e3 * np.linalg.norm(log["h_tilde"], axis=1), color="tab:red")
        ax.set_ylabel(r"$\|\tilde h\|$ [mm]")
        ax.set_yscale("log")
        ax = axes[2, col]
        ax.plot(t, log["q"][:, 0], color="tab:green", label="platform x")
        ax.set_ylabel("m")
        ax.set_xlabel("t [s]")
        ax.legend(loc="lower left", fontsize=8)
    fig.suptitle("Elbow folded towards its limit: the target 7 cm below the shoulder, "
                 "the platform costly to move (W = 300)", fontsize=12)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out")
    parser.add_argument("--figure", default=str(HERE.parent / "docs" / "joint_limits.png"))
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    results = run_both(Path(args.out), args.duration)
    for margin, (sc, summary, log) in sorted(results.items()):
        m = summary["metrics"]
        print(f"{sc.name}: closest to a limit per joint "
              f"{np.round(joint_margins(sc, log), 3).tolist()} rad; |h~| final "
              f"{1e3 * m['final_error_m']:.2f} mm, RMS 2nd half "
              f"{1e3 * m['rms_error_second_half_m']:.2f} mm; platform x final "
              f"{log['q'][-1, 0]:.3f} m")
    draw(results, Path(args.figure))
    print(f"figure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
