"""Success normalized per kitchen, 0 = random and 100 = the oracle on that kitchen's episodes (as Atari scores are
normalized by random and human play), so that statistics compare agents, not kitchens of unequal difficulty.

A pooled IQM over raw success rates keeps or trims whole kitchens: where one kitchen is easy for everyone, its runs
fill the top quartile and a hard one's the bottom, and the IQM compares the kitchens the trimming kept. Normalized,
each kitchen's scores span the same 0-100 between chance and the ceiling. The verdict uses the normalized mean
difference with its 95 % stratified-bootstrap interval (rliable; seeds resampled within each kitchen), beside the IQM,
P(improvement) and each kitchen's own difference with its interval.

Runs of one comparison must come from one CPU model and one precision (eval.json's `cpu` and `precision`, and those of
each machine a run trained on, `trained_on`); a mix is stated and not pooled.
"""

from __future__ import annotations

import numpy as np

from results.tools.statistics import (
    REFERENCES,
    _rliable,
    comparison_pairs,
    fmt_interval,
    interval_estimates,
    score_matrix,
)


def reference_success(groups: dict, scenes: list[str]) -> dict | None:
    """{"random": (n_scenes,), "oracle": (n_scenes,)} mean success per kitchen, or None if a kitchen lacks one."""
    out = {}
    for ref in REFERENCES:
        values = []
        for scene in scenes:
            runs = [r["success_rate"] for r in groups.get(ref, []) if r["scene"] == scene]
            if not runs:
                return None
            values.append(float(np.mean(runs)))
        out[ref] = np.array(values)
    return out


def normalize(x: np.ndarray, random: np.ndarray, oracle: np.ndarray) -> np.ndarray:
    """(seeds, scenes) success in % -> 100 * (x - random) / (oracle - random), per scene (column)."""
    span = np.asarray(oracle, float) - np.asarray(random, float)
    if not (span > 0).all():
        raise ValueError(f"the oracle must beat random on every kitchen to normalize: oracle - random = {span}")
    return 100.0 * (np.asarray(x, float) - random) / span


def machines(runs: list[dict]) -> set[tuple[str, str]]:
    """The (CPU, precision) pairs of these runs: where each evaluated and every machine it trained on (eval.json's
    trained_on: a run resumed on another machine has two); "not recorded" where an older eval.json lacks them."""
    return {
        (m.get("cpu") or "not recorded", m.get("precision") or "not recorded")
        for r in runs
        for m in [r, *r.get("trained_on", [])]
    }


def normalized_comparison(x: np.ndarray, y: np.ndarray, reps: int = 2000, seed: int = 0) -> dict:
    """Normalized (seeds, scenes) scores of X and Y: IQM and mean of each, the mean and IQM differences, P(X > Y),
    and per scene the mean difference; each (point, low, high) with its 95 % stratified-bootstrap interval."""
    _, metrics = _rliable()

    def iqm_mean(a):
        return np.array([metrics.aggregate_iqm(a), metrics.aggregate_mean(a)])

    def differences(a, b):
        return np.array([np.mean(a) - np.mean(b), metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)])

    def mean_difference(a, b):
        return np.array([np.mean(a) - np.mean(b)])

    def triple(point, ci, i=0):
        return float(point[i]), float(ci[0][i]), float(ci[1][i])

    point, ci = interval_estimates({"x": x, "y": y}, iqm_mean, reps, seed)
    d_point, d_ci = interval_estimates({"d": (x, y)}, differences, reps, seed)
    p_point, p_ci = interval_estimates({"p": (x, y)}, metrics.probability_of_improvement, reps, seed)
    per_scene = []
    for j in range(x.shape[1]):
        s_point, s_ci = interval_estimates({"d": (x[:, [j]], y[:, [j]])}, mean_difference, reps, seed)
        per_scene.append(triple(s_point["d"], s_ci["d"]))
    return dict(
        x_iqm=triple(point["x"], ci["x"], 0), x_mean=triple(point["x"], ci["x"], 1),
        y_iqm=triple(point["y"], ci["y"], 0), y_mean=triple(point["y"], ci["y"], 1),
        mean_diff=triple(d_point["d"], d_ci["d"], 0), iqm_diff=triple(d_point["d"], d_ci["d"], 1),
        p=(float(p_point["p"]), float(p_ci["p"][0][0]), float(p_ci["p"][1][0])),
        per_scene=per_scene, seeds=(len(x), len(y)),
    )  # fmt: skip


def verdict(x_name: str, y_name: str, c: dict, scenes: list[str]) -> str:
    """One sentence on the normalized mean difference; with few seeds, also what the per-kitchen differences say."""
    point, low, high = c["mean_diff"]
    if min(c["seeds"]) < 2:
        says = f"one seed of {x_name if c['seeds'][0] < 2 else y_name} leaves nothing to resample: no verdict"
    elif low > 0 or high < 0:
        says = f"the interval excludes 0: {x_name} is {'ahead' if low > 0 else 'behind'}"
    else:
        says = "the interval includes 0: these runs cannot tell the two apart"
    text = (f"**{x_name} vs {y_name}**: normalized mean difference {fmt_interval(point, low, high, sign='+')} "
            f"points ({c['seeds'][0]} and {c['seeds'][1]} seeds x {len(scenes)} kitchens); {says}.")  # fmt: skip
    if min(c["seeds"]) < 5:
        ahead = [s for s, (_, lo, _) in zip(scenes, c["per_scene"]) if lo > 0]
        behind = [s for s, (_, _, hi) in zip(scenes, c["per_scene"]) if hi < 0]
        text += (f" Per kitchen, with few seeds: ahead on {', '.join(ahead) or 'none'}, behind on "
                 f"{', '.join(behind) or 'none'}, undecided on the other {len(scenes) - len(ahead) - len(behind)}.")  # fmt: skip
    return text


def normalized_text(groups: dict, reps: int = 2000, seed: int = 0) -> str:
    """The study README's section: per comparison pair on the kitchens both ran, with random and the oracle run on
    each of them."""
    try:
        _rliable()
    except RuntimeError as e:
        return str(e)
    lines = []
    for x_name, y_name in comparison_pairs(groups):
        scenes = sorted({r["scene"] for r in groups[x_name]} & {r["scene"] for r in groups[y_name]})
        refs = reference_success(groups, scenes) if scenes else None
        if refs is None:
            lines += [f"- {x_name} vs {y_name}: random and the oracle have not run on every kitchen of it.", ""]
            continue
        runs = [r for a in (x_name, y_name) for r in groups[a] if r["scene"] in scenes]
        if len(machines(runs)) > 1:
            mix = "; ".join(f"{cpu}, {precision}" for cpu, precision in sorted(machines(runs)))
            lines += [f"- {x_name} vs {y_name}: not pooled, its runs come from several CPUs or precisions ({mix}).", ""]
            continue
        x, y = score_matrix(groups[x_name], scenes), score_matrix(groups[y_name], scenes)
        if not len(x) or not len(y):
            continue
        try:
            c = normalized_comparison(normalize(x, **refs), normalize(y, **refs), reps, seed)
        except ValueError as e:
            lines += [f"- {x_name} vs {y_name}: {e}", ""]
            continue
        lines += [
            verdict(x_name, y_name, c, scenes),
            "",
            "| | IQM | mean |",
            "|---|---|---|",
            f"| {x_name} | {fmt_interval(*c['x_iqm'])} | {fmt_interval(*c['x_mean'])} |",
            f"| {y_name} | {fmt_interval(*c['y_iqm'])} | {fmt_interval(*c['y_mean'])} |",
            f"| difference | {fmt_interval(*c['iqm_diff'], sign='+')} | {fmt_interval(*c['mean_diff'], sign='+')} |",
            "",
            f"P({x_name} > {y_name}) = {fmt_interval(*c['p'], digits=2)}. Per kitchen (random, oracle success "
            "in %; the mean normalized difference):",
            "",
            "| kitchen | random | oracle | difference |",
            "|---|---|---|---|",
            *[
                f"| {s} | {refs['random'][j]:.1f} | {refs['oracle'][j]:.1f} | {fmt_interval(*c['per_scene'][j], sign='+')} |"
                for j, s in enumerate(scenes)
            ],
            "",
        ]
    return "\n".join(lines).rstrip() or "No comparison yet."
