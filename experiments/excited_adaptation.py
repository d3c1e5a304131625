"""chi_hat under a persistently exciting reference, with the paper's law (eq. 30) and with
composite adaptation (``compensator.composite``, ours).  Runs the packaged
``excited_tracking`` scenario both ways, prints chi_hat / chi at a few times and how much
each estimate moves over the last 10 %, and draws ``docs/excited_adaptation.png``
(theta_hat_i(t) / theta_i, like the paper's Figs. 16 and 25).

    python experiments/excited_adaptation.py [--out out] [--figure docs/excited_adaptation.png]
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from drake_mm.scenarios import SCENARIOS_DIR
from drake_mm.pipeline.run import run_variants
from drake_mm.pipeline.scenario import load_scenario

HERE = Path(__file__).resolve().parent
SCENARIO = SCENARIOS_DIR / "excited_tracking.yaml"
LABELS = [r"$\hat\theta_1$", r"$\hat\theta_2$", r"$\hat\theta_3$", r"$\hat\theta_4$",
          r"$\hat\theta_5$", r"$\hat\theta_6$"]
VARIANTS = {"paper": False, "composite": True}


def _composite(on):
    def change(sc):
        sc.compensator.composite.enabled = on
    return change


def run_both(out: Path, duration=None) -> dict:
    """{variant: (scenario, summary, log)} for "paper" (eq. 30) and "composite"."""
    return run_variants(load_scenario(SCENARIO),
                        {name: (f"excited_{name}", _composite(on))
                         for name, on in VARIANTS.items()},
                        out, duration=duration, progress=False)


def settling(log) -> dict:
    """chi_hat / chi at 20, 40 s and the end; each estimate's change over the last 10 % of
    the run (max - min, in % of its final magnitude); sign changes from chi_hat(0)."""
    t, chi = log["t"], log["chi_hat"]
    last = t >= t[0] + 0.9 * (t[-1] - t[0])
    seg = chi[last]
    return {"change_last_10pct_percent": (100 * (seg.max(0) - seg.min(0))
                                          / np.abs(seg[-1])).round(2).tolist(),
            "sign_changes": [i + 1 for i in range(chi.shape[1])
                             if np.any(np.sign(chi[:, i]) != np.sign(chi[0, i]))]}


def draw(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    titles = {"paper": "paper's law, eq. (30)",
              "composite": "composite adaptation: eq. (30) + prediction error (ours)"}
    for ax, (name, (sc, _summary, log)) in zip(axes, results.items()):
        ratio = log["chi_hat"] / np.asarray(sc.chi_true)
        for i in range(ratio.shape[1]):
            ax.plot(log["t"], ratio[:, i], label=LABELS[i])
        ax.axhspan(0.9, 1.1, color="gray", alpha=0.15, label="±10 % of χ")
        ax.set_title(titles[name], fontsize=10)
        ax.set_xlabel("t (s)")
        ax.set_ylim(0.0, 4.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"$\hat\theta_i(t)\, /\, \theta_i$ (identified)")
    axes[0].legend(ncol=4, fontsize=8, loc="upper right")
    fig.suptitle("χ̂ under a persistently exciting reference "
                 "(drake_mm/scenarios/excited_tracking.yaml)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out")
    parser.add_argument("--figure",
                        default=str(HERE.parent / "docs" / "excited_adaptation.png"))
    parser.add_argument("--duration", type=float, default=None)
    args = parser.parse_args(argv)
    results = run_both(Path(args.out), args.duration)
    draw(results, Path(args.figure))
    for name, (sc, summary, log) in results.items():
        t, ratio = log["t"], log["chi_hat"] / np.asarray(sc.chi_true)
        at = {f"{s:g} s": ratio[np.argmin(np.abs(t - s))].round(3).tolist()
              for s in (20.0, 40.0, t[-1])}
        print(json.dumps({"variant": name, "chi_hat_over_chi": at, **settling(log),
                          "rms_error_second_half_mm": round(
                              1e3 * summary["metrics"]["rms_error_second_half_m"], 3),
                          "v_ref_limit_events": summary["v_ref_limit_events"]["count"]}))
    print(f"figure: {args.figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
