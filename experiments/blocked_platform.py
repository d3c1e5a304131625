"""The platform blocked by a wall: chi_hat and v_ref with the paper's update law (eq. 30,
sigma-modification) and with the projection of ours (``compensator.bound.mode:
projection``).  Runs ``drake_mm/scenarios/blocked_platform.yaml`` both ways and draws
``docs/blocked_platform.png``.

    python experiments/blocked_platform.py [--out out] [--figure docs/blocked_platform.png]
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario
from drake_mm.scenarios import SCENARIOS_DIR

HERE = Path(__file__).resolve().parent
SCENARIO = SCENARIOS_DIR / "blocked_platform.yaml"
LABELS = [r"$\hat\theta_1$", r"$\hat\theta_2$", r"$\hat\theta_3$", r"$\hat\theta_4$",
          r"$\hat\theta_5$", r"$\hat\theta_6$"]


def _bound(mode):
    """"off": the paper's law and v_ref exactly (no physical set, no saturation in the
    compensator); "projection": the box, with the defaults (the physical set, v_ref
    saturated with anti-windup)."""
    def change(sc):
        sc.compensator.bound.mode = mode
        if mode == "off":
            sc.compensator.bound.physical = False
            sc.compensator.anti_windup = False
    return change


def run_both(out: Path, duration=None) -> dict:
    """{mode: (scenario, summary, log)} for compensator.bound.mode "off" and "projection"."""
    return run_variants(load_scenario(SCENARIO),
                        {mode: (f"blocked_platform_{mode}", _bound(mode))
                         for mode in ("off", "projection")},
                        out, duration=duration, progress=False)


def draw(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    titles = {"off": "paper's law, eq. (30) with σ-modification",
              "projection": "with the projection onto |χ̂ − χ̂(0)| ≤ |χ̂(0)| (ours)"}
    for col, (mode, (sc, summary, log)) in enumerate(results.items()):
        t, chi = log["t"], log["chi_hat"]
        ratio = chi / chi[0]
        contact = summary["collisions"][0]["t_start"] if summary["collisions"] else None
        ax = axes[0, col]
        for i in range(chi.shape[1]):
            ax.plot(t, ratio[:, i], label=LABELS[i])
        if mode == "projection":
            ax.axhline(2.0, color="k", ls="--", lw=0.8, label="box")
            ax.axhline(0.0, color="k", ls="--", lw=0.8)
        ax.set_ylabel(r"$\hat\chi_i(t)\, /\, \hat\chi_i(0)$")
        ax.set_title(titles[mode], fontsize=10)
        ax.legend(ncol=4, fontsize=8, loc="upper left")
        ax = axes[1, col]
        lim = log["firmware_limits"]
        ax.plot(t, log["v_ref"][:, 0], label=r"$u_{ref}$ (m/s)")
        ax.plot(t, log["v_ref"][:, 1], label=r"$\omega_{ref}$ (rad/s)")
        ax.plot(t, log["v"][:, 0], label="u measured (m/s)")
        ax.plot(t, log["v_c"][:, 0], ls=":", label=r"$u_c$ (m/s)")
        ax.axhline(lim[0], color="r", ls="--", lw=0.8, label="firmware limit of u")
        ev = summary["v_ref_limit_events"]
        ax.set_title(f"v_ref beyond the firmware limits: {ev['count']} of {ev['samples']} "
                     f"samples (1 ms), peak {ev['peak_ratio']:.2f} × ({ev['channel']})",
                     fontsize=9)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("velocity")
        ax.legend(fontsize=8, loc="upper left")
        for a in axes[:, col]:
            if contact is not None:
                a.axvline(contact, color="gray", lw=3, alpha=0.4)
                a.text(contact, 0.04, " contact", transform=a.get_xaxis_transform(),
                       va="bottom", fontsize=8, color="gray")
            a.grid(alpha=0.3)
    fig.suptitle("Platform pushed against a wall from t ≈ 5.7 s "
                 "(drake_mm/scenarios/blocked_platform.yaml)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out")
    parser.add_argument("--figure", default=str(HERE.parent / "docs" / "blocked_platform.png"))
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    results = run_both(Path(args.out), args.duration)
    draw(results, Path(args.figure))
    for mode, (sc, summary, log) in results.items():
        chi = log["chi_hat"]
        print(json.dumps({"mode": mode, "chi_hat_max_over_initial": (
            np.max(chi / chi[0], axis=0)).round(4).tolist(),
            "v_ref_limit_events": summary["v_ref_limit_events"],
            "collisions": summary["collisions"]}))
    print(f"figure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
