"""Plot training (smoothed) and evaluation success rate of one or more runs from their TensorBoard events.

    python -m results.plot_curve --out results/baseline_learning_curve.png \
        "runs/FloorPlan1__ppo_baseline_gc0.01__minithor__1__1797292164=gamma_c 0.01 (default)" \
        "runs/FloorPlan1__ppo_baseline__minithor__1__1797291103=gamma_c 0.1"
"""

import argparse

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from results.aggregate import read_scalars  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", help="RUN_DIR=LABEL")
    p.add_argument("--out", required=True)
    p.add_argument(
        "--title", default="ppo_baseline on MiniThor FloorPlan1, seed 1 (raw RGB, 128x128, 8 envs x 128 steps)"
    )
    p.add_argument("--smooth", type=int, default=8, help="moving average over this many iterations")
    args = p.parse_args(argv)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    k = args.smooth
    for i, spec in enumerate(args.runs):
        run_dir, _, label = spec.partition("=")
        s = read_scalars(run_dir, ("charts/success_rate", "eval/success_rate"))
        steps, vals = map(np.asarray, s["charts/success_rate"][:2])
        ax.plot(
            steps[k - 1 :],
            np.convolve(vals, np.ones(k) / k, mode="valid"),
            color=f"C{i}",
            label=f"{label}: train, mean of last {k} iterations",
        )
        if "eval/success_rate" in s:
            ax.plot(*s["eval/success_rate"][:2], "o--", color=f"C{i}", label=f"{label}: eval, held-out episodes")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate (%)")
    ax.set_title(args.title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
