"""The v2 detector's learning curves, 128 against 256 px input: mAP50 on the 630 validation frames (FloorPlan1-20,
training layouts, episodes of their own) by epoch and by training hour, from ultralytics' results.csv of each run
(copied here as results_<size>.csv).

    python -m results.detector_v2.plot
"""

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent


def read(path):
    with open(path) as f:
        rows = [{k.strip(): float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    return [r["epoch"] for r in rows], [r["time"] / 3600 for r in rows], [r["metrics/mAP50(B)"] for r in rows]


if __name__ == "__main__":
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), sharey=True)
    for size in (128, 256):
        path = HERE / f"results_{size}.csv"
        if not path.exists():
            continue
        epochs, hours, map50 = read(path)
        axes[0].plot(epochs, map50, marker="o", label=f"{size} px input")
        axes[1].plot(hours, map50, marker="o", label=f"{size} px input")
    axes[0].set(xlabel="epoch (11,970 frames)", ylabel="val mAP50 (ultralytics)")
    axes[1].set(xlabel="training hours (one core, AMD EPYC)")
    for ax in axes:
        ax.axhline(0.70, color="gray", ls="--", lw=1)
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[1].text(0.02, 0.66, "target on held-out layouts (0.70)", color="gray", fontsize=8)
    fig.suptitle("YOLOv5nu on MiniThor v2 (fine-tuned from the v1 detector)")
    fig.tight_layout()
    fig.savefig(HERE / "learning_curves.png", dpi=120)
    print(HERE / "learning_curves.png")
