"""The studies' Markdown tables from their runs' eval.json records: the paper's Table I beside ours (mean ± std over
seeds, each seed first averaged over its kitchens), chance and ceiling, per kitchen, the perception ablations, per
target type, behaviour (interaction attempts, wrong pickups), rliable's interval estimates, cost and provenance.
results/tools/aggregate.py puts them into each study's README."""

from __future__ import annotations

import collections
import math

import numpy as np

from results.tools.statistics import (
    REFERENCES,
    _rliable,
    fmt,
    fmt_interval,
    improvement,
    interval_estimates,
    is_other_agent,
    mean_std,
    score_matrix,
)
from results.tools.study import is_perception

METRICS = (  # eval.json key, row label
    ("success_rate", "Success rate (%)"),
    ("avg_cumulative_reward", "Cumulative reward"),
    ("navigation_efficiency", "Navigation efficiency (%)"),
    ("interaction_efficiency", "Interaction attempts"),
)


# The paper's Table I (AI2-THOR FloorPlan1-4, 5 runs, 1M steps): mean, std.
PAPER = {
    "ppo_perception": dict(success_rate=(73.5, 2.1), avg_cumulative_reward=(136.4, 5.6),
                           navigation_efficiency=(82.1, 1.9), interaction_efficiency=(1.2, 0.1)),
    "ppo_baseline": dict(success_rate=(48.2, 4.5), avg_cumulative_reward=(81.1, 9.3),
                         navigation_efficiency=(61.7, 3.1), interaction_efficiency=(2.1, 0.3)),
}  # fmt: skip


NOT_RECORDED = "not recorded"  # provenance a run's eval.json lacks (runs from before it carried its commit)


COST_TAGS = ("charts/SPS", "perf/perception_ms", "perf/env_step_ms", "perf/forward_ms", "perf/update_ms",
             "perf/peak_memory_mb")  # fmt: skip


def complete_seeds(runs: list[dict]) -> list:
    """The seeds that ran every scene these runs cover (a sweep in progress has seeds with some scenes still to go)."""
    scenes = {r["scene"] for r in runs}
    by_seed = collections.defaultdict(set)
    for r in runs:
        by_seed[r["seed"]].add(r["scene"])
    return sorted(seed for seed, have in by_seed.items() if have == scenes)


def per_seed(runs: list[dict], key: str) -> list[float]:
    """One value per seed: the mean over that seed's scenes (how 'over 5 runs in FloorPlan1-4' reads), for the seeds
    that ran every scene, so that each value averages the same scenes."""
    complete = set(complete_seeds(runs))
    by_seed = collections.defaultdict(list)
    for r in runs:
        if r["seed"] in complete:
            by_seed[r["seed"]].append(r[key])
    return [mean_std(v)[0] for _, v in sorted(by_seed.items())]


def table_one(groups: dict) -> str:
    agents = [a for a in ("ppo_perception", "ppo_baseline") if a in groups]
    refs = [a for a in REFERENCES if a in groups]
    head = (
        ["Metric"]
        + [f"{a} (ours)" for a in agents]
        + [f"{a} (paper, AI2-THOR)" for a in PAPER]
        + [f"{a} (same episodes)" for a in refs]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, label in METRICS:
        ours = [fmt(*mean_std(per_seed(groups[a], key))[:2]) for a in agents]
        paper = [fmt(*PAPER[a][key]) for a in PAPER]
        ref = [fmt(*mean_std(per_seed(groups[a], key))[:2]) for a in refs]
        lines.append("| " + " | ".join([label] + ours + paper + ref) + " |")
    seeds = {a: len(complete_seeds(groups[a])) for a in agents}
    scenes = {a: sorted({r["scene"] for r in groups[a]}) for a in agents}
    lines.append("")
    lines.append("Ours: " + "; ".join(f"{a}: {seeds[a]} seed{'s' if seeds[a] != 1 else ''} × {', '.join(scenes[a])}"
                                      for a in agents) + " (seeds that ran every one of these scenes; the per-scene "
                 "table has every run).")  # fmt: skip
    return "\n".join(lines)


def chance_table(groups: dict) -> str:
    """Each learner's mean final success over the scenes it ran, beside random and the oracle on those same scenes
    (the same evaluation episodes), and its margin over random."""
    ref = {a: {r["scene"]: r["success_rate"] for r in groups[a]} for a in REFERENCES if a in groups}
    head = ["Agent", "scenes", "success (%; the scenes' means over their seeds, averaged)", "random (%)", "oracle (%)",
            "over random (points)"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in sorted(x for x in groups if x not in REFERENCES):
        scenes = sorted({r["scene"] for r in groups[a]})
        ours = mean_std(mean_std(r["success_rate"] for r in groups[a] if r["scene"] == sc)[0] for sc in scenes)[0]
        rnd, ora = (mean_std(ref.get(p, {}).get(sc, math.nan) for sc in scenes)[0] for p in REFERENCES)
        lines.append(f"| {a} | {len(scenes)} | {ours:.1f} | {rnd:.1f} | {ora:.1f} | {ours - rnd:+.1f} |")
    return "\n".join(lines)


def per_scene_table(groups: dict) -> str:
    agents = sorted(a for a in groups if a not in REFERENCES) + [a for a in REFERENCES if a in groups]
    scenes = sorted({r["scene"] for a in agents for r in groups[a]})
    lines = ["| Scene | " + " | ".join(agents) + " |", "|" + "---|" * (len(agents) + 1)]
    for scene in scenes:
        cells = []
        for a in agents:
            m, s, n = mean_std(r["success_rate"] for r in groups[a] if r["scene"] == scene)
            cells.append(f"{fmt(m, s)} (n={n})" if n else "–")
        lines.append(f"| {scene} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def ablation_table(groups: dict) -> str:
    """The perception variants (and the baseline and its variants, for reference) on the scenes every variant ran.
    With the default perception agent present, those are its scenes: a variant that has not yet run all of them is
    named below the table instead of shrinking everyone's scenes to its own (a sweep's partial ablation)."""
    names = sorted(a for a in groups if is_perception(a))
    names += sorted(a for a in groups if is_other_agent(a))  # a fork of neither script: its own row
    names += sorted(a for a in groups if a.startswith("ppo_baseline"))  # the baseline (and its variants), for reference
    ran = {a: {r["scene"] for r in groups[a]} for a in names}
    scenes = ran["ppo_perception"] if "ppo_perception" in ran else set.intersection(*ran.values())
    partial = [a for a in names if not scenes <= ran[a]]
    head = ["Variant"] + [label for _, label in METRICS] + ["runs"]
    lines = [
        f"On {', '.join(sorted(scenes))} (the scenes every variant ran); mean ± std over seeds.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for a in names:
        if a in partial:
            continue
        runs = [r for r in groups[a] if r["scene"] in scenes]
        cells = [fmt(*mean_std(per_seed(runs, key))[:2]) for key, _ in METRICS]
        lines.append(f"| {a} | " + " | ".join(cells) + f" | {len(runs)} |")
    if partial:
        lines += ["", "Not in the table until they have run every one of these scenes: "
                  + "; ".join(f"{a} (so far {', '.join(sorted(ran[a]))})" for a in partial) + "."]  # fmt: skip
    return "\n".join(lines)


def per_target_table(groups: dict) -> str | None:
    """Success per target type, pooled over the evaluation episodes of every run that keeps them (eval.json's
    per_episode, since 492bb5e), per agent; None when no run has them."""
    with_log = {a: [r for r in runs if r.get("per_episode")] for a, runs in groups.items()}
    agents = sorted(a for a, runs in with_log.items() if runs and a not in REFERENCES)
    agents += [a for a in REFERENCES if with_log.get(a)]
    if not agents:
        return None
    won = collections.defaultdict(lambda: collections.defaultdict(list))  # target -> agent -> [success, ...]
    for a in agents:
        for r in with_log[a]:
            for ep in r["per_episode"]:
                won[ep["target_type"]][a].append(bool(ep["success"]))
    order = sorted(won, key=lambda t: (-sum(len(v) for v in won[t].values()), t))
    lines = [
        "Runs with per-episode records: "
        + "; ".join(f"{a}: {len(with_log[a])} ({', '.join(sorted({r['scene'] for r in with_log[a]}))})" for a in agents)
        + ". Each cell: success % of that target's episodes (episodes).",
        "",
        "| Target | " + " | ".join(agents) + " |",
        "|" + "---|" * (len(agents) + 1),
    ]
    for t in order:
        cells = [f"{100 * np.mean(won[t][a]):.0f} ({len(won[t][a])})" if won[t][a] else "–" for a in agents]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def behaviour_table(groups: dict) -> str | None:
    """How each agent succeeds or fails, per scene, from the per-episode records: success when the episode starts at
    a pose that can already pick the target (start distance 0, where trying PickupObject at once may win) and when it
    starts farther, the pickups per episode that took a wrong object (unpenalized) and the attempts; None when no run
    has records."""
    agents = sorted(a for a, runs in groups.items() if a not in REFERENCES and any(r.get("per_episode") for r in runs))
    agents += [a for a in REFERENCES if any(r.get("per_episode") for r in groups.get(a, []))]
    if not agents:
        return None

    def pct(eps):
        return f"{100 * np.mean([e['success'] for e in eps]):.0f} ({len(eps)})" if eps else "–"

    def per_ep(runs, key):  # older runs' records lack newer counters (wrong_pickups): say how many runs have them
        have = [e[key] for r in runs for e in r["per_episode"] if key in e]
        counted = sum(any(key in e for e in r["per_episode"]) for r in runs)
        return (
            (f"{np.mean(have):.1f}" + (f" ({counted} of {len(runs)} runs)" if counted < len(runs) else ""))
            if have
            else "–"
        )

    head = ["Agent", "Scene", "runs", "success, start at a pickup pose (%)", "success, start farther (%)",
            "wrong pickups / episode", "pickup attempts / episode"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in agents:
        for scene in sorted({r["scene"] for r in groups[a] if r.get("per_episode")}):
            runs = [r for r in groups[a] if r["scene"] == scene and r.get("per_episode")]
            eps = [e for r in runs for e in r["per_episode"]]
            near = [e for e in eps if e["optimal_path_length"] == 0]
            far = [e for e in eps if e["optimal_path_length"] > 0]
            cells = [a, scene, str(len(runs)), pct(near), pct(far), per_ep(runs, "wrong_pickups"),
                     per_ep(runs, "interaction_attempts")]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def full_scene_agents(groups: dict) -> tuple[list[str], list[str]]:
    """(agents that ran every scene any learner ran, those scenes): the agents the interval statistics compare."""
    learners = sorted(a for a in groups if a not in REFERENCES)
    scenes = sorted({r["scene"] for a in learners for r in groups[a]})
    agents = [a for a in learners if {r["scene"] for r in groups[a]} == set(scenes)]
    return [a for a in agents if len(score_matrix(groups[a], scenes))], scenes


def interval_table(groups: dict, reps: int = 2000, seed: int = 0) -> str:
    """Per metric: interquartile mean and mean with stratified-bootstrap 95 % intervals (rliable, Agarwal et al.
    2021) over seeds x scenes, for the agents that ran every scene; the probability that each improves on
    ppo_baseline, with its interval."""
    try:
        _, metrics = _rliable()
    except RuntimeError as e:
        return str(e)
    agents, scenes = full_scene_agents(groups)
    if not agents:
        return "No agent ran every scene."

    def aggregate(x):
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)])

    lines = [f"On {', '.join(scenes)}; 95 % stratified-bootstrap intervals ({reps} resamples). Interaction "
             "attempts: fewer is better, so their P(improvement) is the chance of fewer.", "",
             "| Agent | metric | IQM | mean | P(improves on ppo_baseline) | seeds |", "|---|---|---|---|---|---|"]  # fmt: skip
    for a in agents:
        for key, label in METRICS:
            x = score_matrix(groups[a], scenes, key)
            if not np.isfinite(x).all():  # e.g. navigation efficiency of a run without a success
                lines.append(f"| {a} | {label} | – | – | – | {len(x)} |")
                continue
            point, ci = interval_estimates({a: x}, aggregate, reps, seed)
            cells = [fmt_interval(point[a][i], ci[a][0][i], ci[a][1][i]) for i in range(2)]
            p_cell = "–"
            if a != "ppo_baseline" and "ppo_baseline" in agents:
                y = score_matrix(groups["ppo_baseline"], scenes, key)
                if np.isfinite(y).all():
                    p_cell = fmt_interval(*improvement(x, y, key, reps, seed), digits=2)
            lines.append(f"| {a} | {label} | {cells[0]} | {cells[1]} | {p_cell} | {len(x)} |")
    if min(len(score_matrix(groups[a], scenes)) for a in agents) < 2:
        lines += ["", "With one seed per scene the stratified bootstrap has no runs to resample within a scene, so "
                  "the intervals collapse to the point estimates: they need at least two seeds."]  # fmt: skip
    return "\n".join(lines)


def cost_table(groups: dict) -> str:
    head = ["Agent", "SPS", "perception ms/frame", "env step ms", "forward ms", "update s", "peak memory (MB)",
            "wall-clock per run (min)", "steps per run"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for a in sorted(a for a in groups if a not in REFERENCES):

        def col(tag, digits=0):
            return fmt(*mean_std(r["cost"].get(tag, math.nan) for r in groups[a])[:2], digits=digits)

        wall = mean_std(r["cost"].get("wall_clock_s", math.nan) / 60 for r in groups[a])
        steps = mean_std(r["global_step"] for r in groups[a])
        lines.append(
            f"| {a} | {col('charts/SPS')} | {col('perf/perception_ms', 2)} | {col('perf/env_step_ms', 2)} | "
            f"{col('perf/forward_ms', 2)} | {col('perf/update_s', 2)} | {col('perf/peak_memory_mb')} | "
            f"{fmt(*wall[:2])} | {steps[0]:.0f} |"
        )
    return "\n".join(lines)


def cpu_cell(r: dict) -> str:
    """eval.json's CPU, and the others the run trained on where it moved (trained_on: a resume on another machine)."""
    cpu = r.get("cpu") or NOT_RECORDED
    others = list(dict.fromkeys(m.get("cpu") or NOT_RECORDED for m in r.get("trained_on", [])))
    return cpu if others in ([], [cpu]) else f"{cpu}; trained on {' then '.join(others)}"


def provenance_table(groups: dict) -> str:
    """Per agent, the script, commit, tree state and CPU its runs' eval.json name, with the run count: the
    provenance that no one keeps by hand. A run from before eval.json carried them says "not recorded"."""
    rows = collections.Counter()
    for a in sorted(a for a in groups if a not in REFERENCES) + [a for a in REFERENCES if a in groups]:
        for r in groups[a]:
            commit, dirty = r.get("git_commit"), r.get("git_dirty")
            tree = NOT_RECORDED if dirty is None else "dirty" if dirty else "clean"
            rows[(a, r.get("script") or NOT_RECORDED, commit[:12] if commit else NOT_RECORDED, tree,
                  cpu_cell(r))] += 1  # fmt: skip
    lines = ["| Agent | script | commit | tree | CPU | runs |", "|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(key) + f" | {n} |" for key, n in rows.items()]
    return "\n".join(lines)
