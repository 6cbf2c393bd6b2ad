"""Collect a study's runs (runs/*/eval.json and their TensorBoard curves) into results/<study>/data/, then write the
study's README.md and plots, and the index results/README.md.

    python -m results.tools.aggregate results/table1               # collect from runs/, then write tables and plots
    python -m results.tools.aggregate results/table1 --headline README.md   # and README.md's two-line headline
    python -m results.tools.aggregate --no-collect                 # every study rebuilt from its committed data/
    python -m results.tools.aggregate --no-collect results/budget  # one study (and the index)
    python -m results.tools.aggregate results/table1 --recollect   # collect every run again (after changing collect)

A study's README is titled by the question on the first line of its note.md, and the note follows. Tables: the paper's
Table I (metric x agent, mean +- std over seeds, each seed first averaged over its scenes), a per-scene table, the
perception ablations and other agents (any exp_name is an agent: a fork's file name gets its own row), rliable's
interquartile means and probabilities of improvement with 95 % stratified-bootstrap intervals, one sentence per
comparison, a cost table and a provenance table (the script, commit and CPU each run's eval.json names); a
sample-efficiency plot (eval success vs steps, 95 % intervals) and learning curves (mean +- std over runs) as PNGs.
The paper's numbers stand beside ours, labelled as AI2-THOR results from the paper; random and the oracle beside both.
results/README.md is the index: Table I's headline and table (results/table1), and one line per study.
"""

from __future__ import annotations

import argparse
import collections
import glob
import json
import math
import os
import re
import shutil
import warnings
from pathlib import Path

import numpy as np

from results.tools.study import is_perception, launcher_command, logs_of, read_note, studies_in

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
CURVE_TAGS = ("charts/success_rate", "charts/episodic_return", "eval/success_rate")
# results/tools/reference_policies.py: chance and the ceiling on the agents' episodes (no training, no curves)
REFERENCES = ("random", "oracle")
TABLE_ONE_STUDY = "table1"  # the study whose runs are Table I: results/README.md's headline and table
NOT_RECORDED = "not recorded"  # provenance a run's eval.json lacks (runs from before it carried its commit)
COST_TAGS = ("charts/SPS", "perf/perception_ms", "perf/env_step_ms", "perf/forward_ms", "perf/update_ms",
             "perf/peak_memory_mb")  # fmt: skip


def mean_std(values) -> tuple[float, float, int]:
    """Mean and sample standard deviation of the finite values (std is nan with fewer than two). The mean is rounded
    to 9 decimals, so that one value reached by two summation orders (59.4499999 over runs, 59.4500001 over seeds)
    prints the same in every table."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, 0
    return round(float(v.mean()), 9), float(v.std(ddof=1)) if len(v) > 1 else math.nan, len(v)


def fmt(mean: float, std: float, digits: int = 1) -> str:
    if math.isnan(mean):
        return "–"
    return f"{mean:.{digits}f}" if math.isnan(std) else f"{mean:.{digits}f} ± {std:.{digits}f}"


# ---------------------------------------------------------------------------------------------------------------
# Collecting from runs/
# ---------------------------------------------------------------------------------------------------------------
def read_scalars(run_dir: str, tags=None) -> dict:
    """{tag: (steps, values, wall_times)} from a run's TensorBoard event files (tags=None: every scalar tag)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(run_dir, size_guidance={"scalars": 0})
    acc.Reload()
    have = set(acc.Tags().get("scalars", []))
    out = {}
    for tag in have if tags is None else tags:
        if tag in have:
            events = acc.Scalars(tag)
            out[tag] = ([e.step for e in events], [e.value for e in events], [e.wall_time for e in events])
    return out


def running_wall_clock_s(run_dir: str) -> float:
    """Seconds a run's processes lived: the span of each event file's summaries, summed (nan: none). Every start and
    every --resume writes its own event file, so the hours a run lay stopped between two of them do not count, as
    they did in one span over all of its files; a process paused (SIGSTOP) still counts its pause."""
    from tensorboard.backend.event_processing.event_file_loader import EventFileLoader

    spans = []
    for path in glob.glob(os.path.join(run_dir, "events.out.tfevents.*")):
        walls = [e.wall_time for e in EventFileLoader(path).Load() if e.HasField("summary")]
        if walls:
            spans.append(max(walls) - min(walls))
    return float(sum(spans)) if spans else math.nan


def read_text(run_dir: str, tag: str) -> str | None:
    """The first value of a text summary (SummaryWriter.add_text) in a run's event files, or None."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(run_dir, size_guidance={"tensors": 0})
    acc.Reload()
    name = f"{tag}/text_summary"
    if name not in acc.Tags().get("tensors", []):
        return None
    return acc.Tensors(name)[0].tensor_proto.string_val[0].decode()


def collected_unchanged(run_dir: str, out: str, eval_text: str) -> bool:
    """out already holds the run as it is now: the same eval.json, and no event file written after out's cost.json
    (reading a run's event files is most of an aggregation's time: ~10 s for a 400k-step run)."""
    cost_path, eval_path = os.path.join(out, "cost.json"), os.path.join(out, "eval.json")
    if not (os.path.isfile(cost_path) and os.path.isfile(eval_path)) or Path(eval_path).read_text() != eval_text:
        return False
    collected_at = os.path.getmtime(cost_path)
    return all(os.path.getmtime(p) <= collected_at for p in glob.glob(os.path.join(run_dir, "events.out.tfevents.*")))


def collect(runs_dir: str, data_dir: str, recollect: bool = False) -> int:
    """Copy each finished run's eval.json, its curves, its cost figures and (perception runs) the weights it used
    into data_dir/<run_name>/; a run collected before and unchanged since is left as it is, unless recollect.
    Returns the number of runs (re)collected."""
    n = unchanged = 0
    for eval_path in sorted(glob.glob(os.path.join(runs_dir, "*", "eval.json"))):
        eval_text = Path(eval_path).read_text()
        if json.loads(eval_text).get("final") is False:
            continue  # a run still training: its eval.json is a periodic evaluation
        run_dir = os.path.dirname(eval_path)
        out = os.path.join(data_dir, os.path.basename(run_dir))
        if not glob.glob(os.path.join(run_dir, "events.out.tfevents.*")) and os.path.isfile(
            os.path.join(out, "curves.csv")
        ):
            continue  # runs/ rebuilt from a study's data/ on a new machine (eval.json only): keep the committed curves
        if not recollect and collected_unchanged(run_dir, out, eval_text):
            unchanged += 1
            continue
        os.makedirs(out, exist_ok=True)
        if os.path.exists(os.path.join(out, "cost.json")):  # written last: a collect cut short here redoes the run
            os.remove(os.path.join(out, "cost.json"))
        shutil.copy(eval_path, os.path.join(out, "eval.json"))
        scalars = read_scalars(run_dir, CURVE_TAGS + COST_TAGS)
        with open(os.path.join(out, "curves.csv"), "w") as f:
            f.write("tag,step,value\n")
            for tag in CURVE_TAGS:
                for step, value in zip(*scalars.get(tag, ([], []))[:2]):
                    f.write(f"{tag},{step},{value:.6g}\n")
        cost = {
            tag: float(np.mean(scalars[tag][1][len(scalars[tag][1]) // 2 :])) for tag in COST_TAGS if tag in scalars
        }
        if "perf/update_ms" in cost:
            cost["perf/update_s"] = cost["perf/update_ms"] / 1000.0
        if len(scalars.get("charts/SPS", [[]])[0]) > 2:  # charts/SPS is cumulative: a pause or a resume skews it
            steps, _, walls = (np.asarray(x) for x in scalars["charts/SPS"])
            order = np.argsort(steps)
            rates = np.diff(steps[order]) / np.maximum(np.diff(walls[order]), 1e-9)
            cost["charts/SPS"] = float(np.median(rates[1:]))  # per-iteration steady state, the first one left out
        cost["wall_clock_s"] = running_wall_clock_s(run_dir)
        with open(os.path.join(out, "cost.json"), "w") as f:
            json.dump(cost, f, indent=1)
        weights = read_text(run_dir, "perception/weights")
        if weights is not None:  # runs from before the tag keep the weights.txt written for them, if any
            with open(os.path.join(out, "weights.txt"), "w") as f:
                f.write(weights + "\n")
        n += 1
    if unchanged:
        print(f"{unchanged} runs unchanged since they were collected into {data_dir}/ (--recollect redoes them)")
    return n


def load(data_dir: str) -> list[dict]:
    runs = []
    for path in sorted(glob.glob(os.path.join(data_dir, "*", "eval.json"))):
        with open(path) as f:
            run = json.load(f)
        cost_path = os.path.join(os.path.dirname(path), "cost.json")
        run["cost"] = json.load(open(cost_path)) if os.path.exists(cost_path) else {}
        run["curves_path"] = os.path.join(os.path.dirname(path), "curves.csv")
        weights_path = os.path.join(os.path.dirname(path), "weights.txt")
        run["weights"] = open(weights_path).read().strip() if os.path.exists(weights_path) else None
        runs.append(run)
    return runs


# ---------------------------------------------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------------------------------------------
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


def score_matrix(runs: list[dict], scenes: list[str], key: str = "success_rate") -> np.ndarray:
    """(seeds, scenes) values of one eval.json metric, for the seeds that ran every one of the scenes (rliable's
    layout); success rates and efficiencies stay in %, as in the tables."""
    by_seed = collections.defaultdict(dict)
    for r in runs:
        value = r.get(key)
        by_seed[r["seed"]][r["scene"]] = math.nan if value is None else float(value)
    rows = [[s[scene] for scene in scenes] for _, s in sorted(by_seed.items()) if all(sc in s for sc in scenes)]
    return np.asarray(rows, dtype=float).reshape(-1, len(scenes))


# attempts per episode: fewer is better, so improvement is P(X < Y), i.e. of the negated scores
LOWER_IS_BETTER = {"interaction_efficiency"}


def _rliable():
    # rliable hands its RandomState to arch, which warns that it will want a Generator: not ours to act on
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    try:
        from rliable import library as rly
        from rliable import metrics
    except ImportError as e:  # rliable pulls in arch, which needs pandas < 3 (requirements.txt pins it)
        raise RuntimeError(f"rliable does not import ({e}); pip install -r requirements.txt") from e
    return rly, metrics


def interval_estimates(score_dict: dict, func, reps: int, seed: int):
    """rliable's get_interval_estimates, reproducible: its stratified bootstraps draw their indices from numpy's
    global RNG (np.random.choice), not from the random_state they are given, so that RNG is seeded here (and put
    back after)."""
    rly, _ = _rliable()
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        return rly.get_interval_estimates(score_dict, func, reps=reps, random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(state)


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


def fmt_interval(point: float, low: float, high: float, digits: int = 1, sign: str = "") -> str:
    point, low, high = (round(float(v), 9) for v in (point, low, high))  # as mean_std: one value prints one way
    return f"{point:{sign}.{digits}f} [{low:{sign}.{digits}f}, {high:{sign}.{digits}f}]"


def improvement(x: np.ndarray, y: np.ndarray, key: str, reps: int, seed: int = 0):
    """rliable's probability that X improves on Y (per scene, averaged), its 95 % interval: (point, low, high)."""
    _, metrics = _rliable()
    if key in LOWER_IS_BETTER:
        x, y = -x, -y
    p, ci = interval_estimates({"p": (x, y)}, metrics.probability_of_improvement, reps, seed)
    return float(p["p"]), float(ci["p"][0][0]), float(ci["p"][1][0])


def iqm_difference(x: np.ndarray, y: np.ndarray, reps: int, seed: int = 0):
    """IQM(X) - IQM(Y) and its 95 % stratified-bootstrap interval (X and Y resampled independently, within each
    scene): (point, low, high)."""
    _, metrics = _rliable()

    def diff(a, b):
        return np.array([metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)])

    d, ci = interval_estimates({"d": (x, y)}, diff, reps, seed)
    return float(d["d"][0]), float(ci["d"][0][0]), float(ci["d"][1][0])


def is_other_agent(name: str) -> bool:
    """A learner that is neither a perception agent nor the baseline or a variant of it (e.g. a fork ppo_lstm)."""
    return name not in REFERENCES and not is_perception(name) and not name.startswith("ppo_baseline")


def base_of(name: str, groups) -> str | None:
    """The group a variant modifies: the longest other group name that `name` extends at a flag boundary
    ("ppo_perception__detections_gt_masks_gt_prev-action" -> "ppo_perception__detections_gt_masks_gt" where it ran,
    else "ppo_perception"); None for an agent that extends none."""
    bases = [g for g in groups if g != name and g not in REFERENCES and name.startswith(g + "_")]
    return max(bases, key=len, default=None)


def comparison_pairs(groups: dict) -> list[tuple[str, str]]:
    """The comparisons the tables answer: perception vs the baseline, also where both ran the same variant
    ("ppo_perception_400k" vs "ppo_baseline_400k", "ppo_perception__prev-action" vs "ppo_baseline__prev-action"),
    then each variant vs the group it modifies (base_of: a perception ablation vs the default perception agent, a
    variant of an ablation vs that ablation, a baseline variant vs the baseline), then any other agent (a fork such as
    ppo_lstm) vs the baseline."""
    agent, baseline = "ppo_perception", "ppo_baseline"
    variants = [""] + sorted(a[len(agent) :] for a in groups if a.startswith(agent + "_"))
    pairs = [(agent + v, baseline + v) for v in variants if agent + v in groups and baseline + v in groups]
    pairs += [(a, base_of(a, groups)) for a in sorted(groups) if base_of(a, groups)]
    if baseline in groups:  # a fork of neither script is compared with the baseline, as perception is
        pairs += [(a, baseline) for a in sorted(groups) if is_other_agent(a) and not base_of(a, groups)]
    return pairs


def compare(groups: dict, x_name: str, y_name: str, reps: int = 2000, seed: int = 0, scenes=None) -> dict | None:
    """Success of x_name against y_name on the scenes both ran (or those of `scenes`), for the seeds that ran all of
    them."""
    both = {r["scene"] for r in groups[x_name]} & {r["scene"] for r in groups[y_name]}
    scenes = sorted(both if scenes is None else both & set(scenes))
    x, y = score_matrix(groups[x_name], scenes), score_matrix(groups[y_name], scenes)
    if not scenes or not len(x) or not len(y):
        return None
    d = iqm_difference(x, y, reps, seed)
    return dict(scenes=scenes, seeds=(len(x), len(y)), diff=d, p=improvement(x, y, "success_rate", reps, seed),
                excludes_zero=d[1] > 0 or d[2] < 0)  # fmt: skip


def evidence(c: dict) -> str:
    """What compare()'s intervals support: "single" (an agent has one seed: nothing to resample), "iqm only" (the IQM
    interval excludes 0, the P(improvement) interval still includes 0.5), "excludes" or "includes" (the IQM interval, 0)."""
    if min(c["seeds"]) < 2:
        return "single"
    if c["excludes_zero"]:
        return "iqm only" if c["p"][1] <= 0.5 <= c["p"][2] else "excludes"
    return "includes"


def comparison_sentence(x_name: str, y_name: str, c: dict) -> str:
    """One sentence: the IQM success difference, its interval, P(improvement), and whether no difference is ruled
    out."""
    low, high = c["diff"][1:]
    kind = evidence(c)
    if kind == "single":
        one = x_name if c["seeds"][0] < 2 else y_name
        verdict = f"it rests on a single seed of {one}, so these runs cannot say whether the difference is real"
    elif kind == "iqm only":
        verdict = (f"the IQM interval excludes 0 ({x_name} {'ahead' if low > 0 else 'behind'}), but the "
                   "P(improvement) interval includes 0.5: not yet a difference that holds run against run")  # fmt: skip
    elif kind == "excludes":
        verdict = f"the interval excludes 0 (0 = no difference): {x_name} is {'better' if low > 0 else 'worse'}"
    else:
        verdict = "the interval includes 0 (0 = no difference): these runs cannot tell the two apart"
    return (f"- **{x_name} vs {y_name}** ({c['seeds'][0]} and {c['seeds'][1]} seeds x {len(c['scenes'])} scenes): "
            f"IQM success {fmt_interval(*c['diff'], sign='+')} points, P(improvement) "
            f"{fmt_interval(*c['p'], digits=2)}; {verdict}.")  # fmt: skip


def seeds_on(groups: dict, name: str, scene: str) -> int:
    return len({r["seed"] for r in groups[name] if r["scene"] == scene})


def comparisons_text(groups: dict, reps: int = 2000) -> str:
    try:
        _rliable()
    except RuntimeError as e:
        return str(e)
    lines = []
    for x_name, y_name in comparison_pairs(groups):
        c = compare(groups, x_name, y_name, reps)
        if c is None:
            continue
        lines.append(comparison_sentence(x_name, y_name, c))
        # one seed ran all the common scenes, but several ran some (more seeds on one kitchen): compare there too
        several = [sc for sc in c["scenes"] if min(seeds_on(groups, x_name, sc), seeds_on(groups, y_name, sc)) > 1]
        if evidence(c) == "single" and several:
            again = comparison_sentence(x_name, y_name, compare(groups, x_name, y_name, reps, scenes=several))
            lines.append(f"  - on {', '.join(several)}, where both ran several seeds: {again[2:]}")
    return "\n".join(lines) or "No pair of agents ran a common scene yet."


def headline(groups: dict, reps: int = 2000, link: str | None = None) -> list[str]:
    """Two lines for the top of README.md: Table I's success rates beside chance and the ceiling, and whether the
    difference is real; with link (the results README's path from the headline's file), where to read more."""
    if not {"ppo_perception", "ppo_baseline"} <= set(groups):
        return []
    agents, scenes = full_scene_agents(groups)
    if not {"ppo_perception", "ppo_baseline"} <= set(agents):
        return []
    c = compare(groups, "ppo_perception", "ppo_baseline", reps)
    if c is None:
        return []
    n_perception, n_baseline = c["seeds"]  # the seeds that ran every scene
    seeds = min(n_perception, n_baseline)
    if n_perception == n_baseline:
        seeds_text = f"{seeds} seed{'s' if seeds > 1 else ''}"
    else:
        seeds_text = f"{n_perception} seed{'s' if n_perception > 1 else ''} of perception, {n_baseline} of the baseline"

    def success(name):
        return mean_std(per_seed([r for r in groups[name] if r["scene"] in scenes], "success_rate"))[0]

    steps = sorted({r["global_step"] for a in ("ppo_perception", "ppo_baseline") for r in groups[a]})
    # the task version (eval.json's task; runs from before MiniThor v2 have none and ran v1)
    task = "/".join(sorted({r.get("task") or "v1" for a in ("ppo_perception", "ppo_baseline") for r in groups[a]}))
    refs = ", ".join(f"{a} {success(a):.1f} %" for a in REFERENCES if a in groups)
    kind = evidence(c)
    if kind == "single":
        one = "perception" if n_perception < 2 else "the baseline"
        verdict = f"rests on a single seed of {one}, so it cannot say whether the difference is real"
    elif kind == "iqm only":
        verdict = (f"excludes 0, but P(improvement) {fmt_interval(*c['p'], digits=2)} includes 0.5: "
                   "perception is ahead on the IQM, not yet run against run")  # fmt: skip
    elif kind == "excludes":
        verdict = f"excludes 0 (0 = no difference): perception is {'better' if c['diff'][1] > 0 else 'worse'}"
    else:
        verdict = "includes 0 (0 = no difference): these runs cannot tell the two apart"
    return [
        f"**Table I on MiniThor {task}** ({', '.join(scenes)}; {seeds_text}; {round(steps[-1], -3) // 1000}k steps; "
        f"committed MiniThor weights): YOLO+SAM perception **{success('ppo_perception'):.1f} %** success vs RGB baseline "
        f"**{success('ppo_baseline'):.1f} %**" + (f" ({refs})." if refs else "."),
        f"Perception minus baseline, interquartile mean (IQM) of the runs' success: {fmt_interval(*c['diff'], sign='+')}"
        " points (95 % stratified bootstrap, rliable; the IQM leaves out each agent's best and worst quarter of runs, "
        f"so it is not the means' gap); the interval {verdict}." + (f" Details: [{link}]({link})." if link else ""),
    ]


def write_headline(readme_path: str, lines: list[str]) -> bool:
    """Replace the text between <!-- headline --> and <!-- /headline --> in readme_path; False if no markers."""
    text = open(readme_path).read()
    start, end = "<!-- headline -->", "<!-- /headline -->"
    if start not in text or end not in text or not lines:
        return False
    before, rest = text.split(start, 1)
    after = rest.split(end, 1)[1]
    with open(readme_path, "w") as f:
        f.write(before + start + "\n" + "  \n".join(lines) + "\n" + end + after)
    return True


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


# ---------------------------------------------------------------------------------------------------------------
# Curves
# ---------------------------------------------------------------------------------------------------------------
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


def group_runs(runs: list[dict]) -> dict:
    """{exp_name: [runs]}: every exp_name is an agent (a fork's too: its file name)."""
    groups = collections.defaultdict(list)
    for r in runs:
        groups[r["exp_name"]].append(r)
    return groups


def sources_text(study_dir: str) -> str:
    """Where a study's runs and commands come from: its data/, its launcher, its logs."""
    launcher, logs = launcher_command(study_dir), logs_of(study_dir)
    text = (f"Made by `python -m results.tools.aggregate {study_dir}` from the runs in `{study_dir}/data/` (each "
            "run's eval.json, its curves and its cost figures, copied from `runs/`); do not edit it, edit note.md.")  # fmt: skip
    if launcher:
        text += f" The commands: `{launcher}` prints them, `--run` runs them."
    if logs:
        text += " Starts, resumes and ends of the runs: " + ", ".join(f"[{os.path.basename(p)}]({os.path.basename(p)})"
                                                                   for p in logs) + "."  # fmt: skip
    return text


def write_readme(runs: list[dict], out_dir: str, with_headline: bool = False) -> str:
    """out_dir/README.md and its plots: titled by the question of out_dir/note.md, the note below the title."""
    from results.tools.normalized import normalized_text  # it builds on this module's statistics

    groups = group_runs(runs)
    title, _, note = read_note(out_dir)
    main_groups = {a: groups[a] for a in ("ppo_perception", "ppo_baseline") if a in groups}
    learners = {a: g for a, g in groups.items() if a not in REFERENCES}
    references = {a: groups[a] for a in REFERENCES if a in groups}
    backends = sorted({r["backend"] for r in runs})
    trained = [r for r in runs if r["exp_name"] not in REFERENCES]
    plots = plot_curves(learners, out_dir, references) if runs else []
    if learners:
        try:
            plots.insert(0, plot_sample_efficiency(learners, out_dir, references))
        except RuntimeError:  # rliable missing: interval_table says so
            pass
    top = headline(groups) if trained and with_headline else []
    targets, behaviour = per_target_table(groups), behaviour_table(groups)
    text = [
        f"# {title or 'Results'}",
        "",
        *(["  \n".join(top), ""] if top else []),
        *([note, ""] if note else []),
        sources_text(out_dir),
        "",
        f"Backend of our runs: {', '.join(backends) or 'none yet'}. The paper's numbers are AI2-THOR results from "
        "the paper (1M steps, 5 runs, FloorPlan1-4), not reproduced here; ours use the budgets in the cost table, "
        "which are far smaller.",
        "",
        f"Training wall-clock of these {len(trained)} training runs: "
        f"{sum(r['cost'].get('wall_clock_s', 0) for r in trained) / 60:.0f} "
        "minutes in all (sum over runs; one or two at a time on 2-core CPU machines, shared with other jobs; "
        "each run's eval.json names its CPU). Per-run budgets and times are in the cost table.",
        "",
        *weights_lines(groups),
        "## Learning beyond chance",
        "",
        chance_table(groups) if references else "No reference runs yet (python -m results.tools.reference_policies).",
        "",
        "## Table I",
        "",
        table_one(groups) if main_groups else "No runs of ppo_baseline or ppo_perception yet.",
        "",
        "## Success rate per scene (mean ± std over seeds)",
        "",
        per_scene_table(groups) if runs else "No runs yet.",
        "",
        *(["## Success per target type", "", targets, ""] if targets else []),
        *(["## How the episodes are won and lost", "", behaviour, ""] if behaviour else []),
        "## Perception ablations and other agents",
        "",
        ablation_table(groups) if len(learners) > 1 or any(is_perception(a) for a in learners) else "No ablations yet.",
        "",
        "## Interquartile mean and probability of improvement (rliable)",
        "",
        interval_table(groups) if any(a not in REFERENCES for a in groups) else "No runs yet.",
        "",
        "## Does the difference hold? (success rate, IQM difference with its 95 % interval)",
        "",
        comparisons_text(groups),
        "",
        "## Success normalized per kitchen (0 = random, 100 = oracle on that kitchen's episodes)",
        "",
        normalized_text(groups) if learners else "No runs yet.",
        "",
        "## Cost (CPU; each run's machine is named in its eval.json)",
        "",
        cost_table(groups) if runs else "No runs yet.",
        "",
        "## Provenance (each run's eval.json)",
        "",
        provenance_table(groups) if runs else "No runs yet.",
        "",
        "## Learning curves",
        "",
    ]
    text += [f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in plots]
    path = os.path.join(out_dir, "README.md")
    with open(path, "w") as f:
        f.write("\n".join(text) + "\n")
    return path


def provenance_table(groups: dict) -> str:
    """Per agent, the script, commit, tree state and CPU its runs' eval.json name, with the run count: the
    provenance that no one keeps by hand. A run from before eval.json carried them says "not recorded"."""
    rows = collections.Counter()
    for a in sorted(a for a in groups if a not in REFERENCES) + [a for a in REFERENCES if a in groups]:
        for r in groups[a]:
            commit, dirty = r.get("git_commit"), r.get("git_dirty")
            tree = NOT_RECORDED if dirty is None else "dirty" if dirty else "clean"
            rows[(a, r.get("script") or NOT_RECORDED, commit[:12] if commit else NOT_RECORDED, tree,
                  r.get("cpu") or NOT_RECORDED)] += 1  # fmt: skip
    lines = ["| Agent | script | commit | tree | CPU | runs |", "|---|---|---|---|---|---|"]
    lines += ["| " + " | ".join(key) + f" | {n} |" for key, n in rows.items()]
    return "\n".join(lines)


def index_text(results_dir: str, reps: int = 2000) -> str:
    """results/README.md: the headline and Table I (from the study TABLE_ONE_STUDY), and one line per study: its
    question, linked to its README, and its answer where its note gives one."""
    table_dir = os.path.join(results_dir, TABLE_ONE_STUDY)
    groups = group_runs(load(os.path.join(table_dir, "data")))
    top = headline(groups, reps=reps, link=f"{TABLE_ONE_STUDY}/README.md") if groups else []
    text = [
        "# Results",
        "",
        "Made by `python -m results.tools.aggregate` from each study's data/ (do not edit: each study's note.md and "
        "data/ are its sources). One folder per study: its question, launcher, note, data, plots and sweep log.",
        "",
        *(["  \n".join(top), ""] if top else []),
        f"## Table I ([{TABLE_ONE_STUDY}/]({TABLE_ONE_STUDY}/README.md))",
        "",
        table_one(groups) if {"ppo_perception", "ppo_baseline"} & set(groups) else "No Table I runs yet.",
        "",
        "## Studies",
        "",
    ]
    studies = sorted(studies_in(results_dir), key=lambda d: os.path.basename(d) != TABLE_ONE_STUDY)  # Table I first
    for study_dir in studies:
        title, answer, _ = read_note(study_dir)
        name = os.path.basename(study_dir)
        text.append(f"- [{title or name}]({name}/README.md)" + (f": {rebase_links(answer, name)}" if answer else ""))
    return "\n".join(text) + "\n"


def rebase_links(markdown: str, study: str) -> str:
    """The relative links of a study's note, made relative to results/ (where the index is)."""

    def rebase(m):
        return f"]({os.path.normpath(os.path.join(study, m.group(1)))})"

    return re.sub(r"\]\((?!https?:|/|#)([^)\s]+)\)", rebase, markdown)


def weights_lines(groups: dict) -> list[str]:
    """Which perception weights each perception agent's runs used (their weights.txt), one bullet per distinct
    set, with the run count."""
    lines = []
    for agent, runs in sorted(groups.items()):
        if not is_perception(agent):
            continue
        for weights, n in collections.Counter(r.get("weights") or "not recorded" for r in runs).most_common():
            lines.append(f"- {agent} ({n} runs): {weights}")
    return ["Perception weights (file, SHA-256 prefix):", "", *lines, ""] if lines else []


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "studies",
        nargs="*",
        help="study folders, e.g. results/table1 (with --no-collect, default: every study in results/)",
    )
    p.add_argument("--runs", default="runs", help="where the training scripts wrote their runs")
    p.add_argument("--no-collect", action="store_true", help="only rebuild from each study's data/")
    p.add_argument("--recollect", action="store_true",
                   help="collect runs again that are unchanged since their last collect (after a change to collect)")  # fmt: skip
    p.add_argument("--headline", help="also put Table I's two-line headline between <!-- headline --> markers here")
    args = p.parse_args(argv)
    if not args.studies and not args.no_collect:
        p.error("name the study the runs of --runs belong to (e.g. results/table1), or pass --no-collect")
    studies = [os.path.normpath(s) for s in args.studies] or studies_in("results")
    for study_dir in studies:
        data_dir = os.path.join(study_dir, "data")
        if not args.no_collect:
            print(f"collected {collect(args.runs, data_dir, args.recollect)} runs from {args.runs}/ into {data_dir}/")
        is_table_one = os.path.basename(study_dir) == TABLE_ONE_STUDY
        print(f"wrote {write_readme(load(data_dir), study_dir, with_headline=is_table_one)}")
    results_dir = os.path.dirname(studies[0]) if studies else "results"
    with open(os.path.join(results_dir, "README.md"), "w") as f:  # the index, whichever studies changed
        f.write(index_text(results_dir))
    print(f"wrote {os.path.join(results_dir, 'README.md')}")
    if args.headline:
        table_dir = os.path.join(results_dir, TABLE_ONE_STUDY)
        link = os.path.relpath(os.path.join(table_dir, "README.md"), os.path.dirname(os.path.abspath(args.headline)))
        groups = group_runs(load(os.path.join(table_dir, "data")))
        lines = headline(groups, link=link)
        lines = lines and [*lines, "", table_one(groups)]  # README.md shows Table I itself, not only its headline
        print(f"headline {'written to' if write_headline(args.headline, lines) else 'NOT written to'} {args.headline}")


if __name__ == "__main__":
    main()
