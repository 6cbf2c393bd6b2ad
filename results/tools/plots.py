"""The studies' figures: learning curves (mean ± std over runs, from the TensorBoard scalars CURVE_TAGS) and the
sample-efficiency plot (evaluation success against steps, with 95 % intervals), written as PNGs beside a study's
README."""

from __future__ import annotations

import collections
import os

import numpy as np

from results.tools.statistics import _rliable, interval_estimates, mean_std

CURVE_TAGS = ("charts/success_rate", "charts/episodic_return", "eval/success_rate")


def read_curve(path: str, tag: str):
    steps, values = [], []
    if os.path.exists(path):
        for line in open(path).read().splitlines()[1:]:
            t, step, value = line.rsplit(",", 2)
            if t == tag:
                steps.append(int(step))
                values.append(float(value))
    return np.asarray(steps), np.asarray(values)


def plot_curves(groups: dict, out_dir: str, references: dict | None = None) -> list[str]:
    """One PNG per curve tag: mean ± std over runs per agent; success-rate plots also draw each reference policy's
    mean success (over its scenes) as a horizontal line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    for tag in CURVE_TAGS:
        fig, ax = plt.subplots(figsize=(6, 4))
        for a in sorted(groups):
            curves = [read_curve(r["curves_path"], tag) for r in groups[a]]
            curves = [(s, v) for s, v in curves if len(s) > 1]
            if not curves:
                continue
            grid = np.linspace(max(s[0] for s, _ in curves), min(s[-1] for s, _ in curves), 50)  # no extrapolation
            ys = np.stack([np.interp(grid, s, v) for s, v in curves])
            mean, std = ys.mean(0), ys.std(0, ddof=1) if len(ys) > 1 else np.zeros(len(grid))
            ax.plot(grid, mean, label=f"{a} (n={len(ys)})")
            ax.fill_between(grid, mean - std, mean + std, alpha=0.2)
        for (name, runs), style in zip((references or {}).items(), (":", "--")):
            if tag.endswith("success_rate"):
                ax.axhline(
                    mean_std(r["success_rate"] for r in runs)[0],
                    color="gray",
                    linestyle=style,
                    label=f"{name} ({len(runs)} scene evals)",
                )
        ax.set_xlabel("environment steps")
        ax.set_ylabel(tag)
        what = "held-out evaluation" if tag.startswith("eval/") else "training episodes ended in each iteration"
        ax.set_title(f"{tag} on MiniThor\n{what}; mean ± std over runs", fontsize=9)
        if ax.lines:
            ax.legend(fontsize=8)
        fig.tight_layout()
        path = os.path.join(out_dir, tag.replace("/", "_") + ".png")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written


def sample_efficiency(runs: list[dict], reps: int = 2000, seed: int = 0, points: int = 9):
    """Eval success vs environment steps: (steps, mean, low, high), the mean over seeds x scenes with rliable's
    stratified-bootstrap 95 % interval at each step. The steps are the evaluations every run made (runs with one
    budget and --eval-interval evaluate at the same steps), so each point is measured, not interpolated; runs with
    no two evaluation steps in common are interpolated onto `points` steps that all of them span."""
    _, metrics = _rliable()
    curves = [(r, read_curve(r["curves_path"], "eval/success_rate")) for r in runs]
    curves = [(r, s, v) for r, (s, v) in curves if len(s) > 1]
    if not curves:
        return None
    shared = sorted(set.intersection(*(set(s.tolist()) for _, s, _ in curves)))
    if len(shared) > 1:
        steps = np.asarray(shared, dtype=float)
    else:
        steps = np.linspace(max(s[0] for _, s, _ in curves), min(s[-1] for _, s, _ in curves), points)
    scenes = sorted({r["scene"] for r, _, _ in curves})
    by_seed = collections.defaultdict(dict)
    for r, s, v in curves:
        by_seed[r["seed"]][r["scene"]] = np.interp(steps, s, v)
    rows = [[c[sc] for sc in scenes] for _, c in sorted(by_seed.items()) if all(sc in c for sc in scenes)]
    if not rows:
        return None
    scores = np.asarray(rows)  # (seeds, scenes, steps)

    def mean_per_step(x):
        return np.array([metrics.aggregate_mean(x[..., t]) for t in range(x.shape[-1])])

    point, ci = interval_estimates({"a": scores}, mean_per_step, reps, seed)
    return steps, point["a"], ci["a"][0], ci["a"][1], len(rows), len(scenes)


def plot_sample_efficiency(groups: dict, out_dir: str, references: dict | None = None, reps: int = 2000) -> str:
    """results/sample_efficiency.png: eval success vs steps per agent (mean over seeds x scenes, 95 % interval),
    with random and the oracle (their mean over the same scenes) as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    scenes = set()
    for a in sorted(groups):
        curve = sample_efficiency(groups[a], reps)
        if curve is None:
            continue
        steps, mean, low, high, n_seeds, n_scenes = curve
        scenes |= {r["scene"] for r in groups[a]}
        (line,) = ax.plot(
            steps, mean, marker=".", label=f"{a} ({n_seeds} seed{'s' * (n_seeds != 1)} x {n_scenes} scenes)"
        )
        ax.fill_between(steps, low, high, alpha=0.2, color=line.get_color())
    for (name, runs), style in zip((references or {}).items(), (":", "--")):
        on = [r["success_rate"] for r in runs if r["scene"] in scenes] or [r["success_rate"] for r in runs]
        ax.axhline(mean_std(on)[0], color="gray", linestyle=style, label=f"{name} (same episodes)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("eval success rate (%)")
    ax.set_title("Sample efficiency on MiniThor: held-out evaluation success\nmean over seeds x scenes, 95 % "
                 "stratified-bootstrap interval (rliable)", fontsize=9)  # fmt: skip
    if ax.lines:
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "sample_efficiency.png")
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
