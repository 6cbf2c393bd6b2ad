"""Collect a study's runs (runs/*/eval.json and their TensorBoard curves) into results/<study>/data/, then write the
study's README.md and plots, and the index results/README.md.

    python -m results.tools.aggregate results/table1_v2               # collect from runs/, then write tables and plots
    python -m results.tools.aggregate results/table1_v2 --headline README.md   # and README.md's two-line headline
    python -m results.tools.aggregate --no-collect                 # every study rebuilt from its committed data/
    python -m results.tools.aggregate --no-collect results/budget_v1  # one study (and the index)
    python -m results.tools.aggregate results/table1_v2 --recollect   # collect every run again (after changing collect)
    python -m results.tools.aggregate results/pilot_v2 --carry     # at a stop: and the unfinished runs into inflight/

Only the study's runs are collected from --runs (runs/ may hold several studies'): those of the commands its sweep
started (LOG.md), their --eval-only evaluations, and random and the oracle on the kitchens they name; --every-run takes
every finished run, as a study without LOG.md does. --carry also copies the study's unfinished runs (checkpoint and
curves, ~26 MB a run at v2's 96 px) into results/<study>/inflight/, where `--restore-from results/<study>/data`
resumes them on a new machine; a run's copy goes when the run has finished.

A study's README is titled by the question on the first line of its note.md, and the note follows. Tables: the paper's
Table I (metric x agent, mean +- std over seeds, each seed first averaged over its scenes), a per-scene table, the
perception ablations and other agents (any exp_name is an agent: a fork's file name gets its own row), rliable's
interquartile means and probabilities of improvement with 95 % stratified-bootstrap intervals, one sentence per
comparison, a cost table and a provenance table (the script, commit and CPU each run's eval.json names); a
sample-efficiency plot (eval success vs steps, 95 % intervals) and learning curves (mean +- std over runs) as PNGs.
The paper's numbers stand beside ours, labelled as AI2-THOR results from the paper; random and the oracle beside both.
results/README.md is the index: Table I's headline and table (results/table1_v2, the frozen v2 task; until it has runs,
a line that says so and links v1's archived Table I, results/table1_v1), and one line per study.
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
from pathlib import Path

import numpy as np

from results.tools.normalized import normalized_text
from results.tools.plots import CURVE_TAGS, plot_curves, plot_sample_efficiency
from results.tools.statistics import (
    REFERENCES,
    _rliable,
    compare,
    comparison_pairs,
    fmt_interval,
    mean_std,
)
from results.tools.study import is_perception, launcher_command, logs_of, read_note, studies_in
from results.tools.sweep import INFLIGHT, carry_unfinished, run_filter
from results.tools.tables import (
    COST_TAGS,
    ablation_table,
    behaviour_table,
    chance_table,
    cost_table,
    full_scene_agents,
    interval_table,
    per_scene_table,
    per_seed,
    per_target_table,
    provenance_table,
    table_one,
)

TABLE_ONE_STUDY = "table1_v2"  # the study whose runs are Table I: results/README.md's headline and table
ARCHIVED_TABLE_ONE = "table1_v1"  # v1's Table I: linked from the index as the archive, never its headline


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


def collect(runs_dir: str, data_dir: str, recollect: bool = False, belongs=None) -> int:
    """Copy each finished run's eval.json, its curves, its cost figures and (perception runs) the weights it used
    into data_dir/<run_name>/; a run collected before and unchanged since is left as it is, unless recollect; with
    belongs (a run folder's name -> bool, study.run_filter), only the runs it accepts. Returns the number of runs
    (re)collected."""
    n = unchanged = others = 0
    for eval_path in sorted(glob.glob(os.path.join(runs_dir, "*", "eval.json"))):
        eval_text = Path(eval_path).read_text()
        if json.loads(eval_text).get("final") is False:
            continue  # a run still training: its eval.json is a periodic evaluation
        run_dir = os.path.dirname(eval_path)
        if belongs is not None and not belongs(os.path.basename(run_dir)):
            others += 1
            continue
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
    if others:
        print(f"{others} finished runs in {runs_dir}/ left out: not started by the study's LOG.md (--every-run)")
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


# ---------------------------------------------------------------------------------------------------------------
# Curves
# ---------------------------------------------------------------------------------------------------------------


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


def index_text(results_dir: str, reps: int = 2000) -> str:
    """results/README.md: the headline and Table I (from the study TABLE_ONE_STUDY), and one line per study: its
    question, linked to its README, and its answer where its note gives one."""
    table_dir = os.path.join(results_dir, TABLE_ONE_STUDY)
    groups = group_runs(load(os.path.join(table_dir, "data")))
    top = headline(groups, reps=reps, link=f"{TABLE_ONE_STUDY}/README.md") if groups else []
    archive = os.path.join(results_dir, ARCHIVED_TABLE_ONE)
    if not top and os.path.isdir(archive):  # until the frozen task's Table I exists: say so, v1's only linked
        top = [f"**No Table I on the frozen task yet** (its runs: `{TABLE_ONE_STUDY}/`). The archived Table I on "
               f"MiniThor v1 cannot answer the question (the top README says why): "
               f"[{ARCHIVED_TABLE_ONE}/]({ARCHIVED_TABLE_ONE}/README.md)."]  # fmt: skip
    text = [
        "# Results",
        "",
        "Made by `python -m results.tools.aggregate` from each study's data/ (do not edit: each study's note.md and "
        "data/ are its sources). One folder per study: its question, launcher, note, data, plots and sweep log.",
        "",
        *(["  \n".join(top), ""] if top else []),
        f"## Table I ([{TABLE_ONE_STUDY}/]({TABLE_ONE_STUDY}/README.md))"
        if os.path.isdir(table_dir)
        else f"## Table I (`{TABLE_ONE_STUDY}/`, not started)",
        "",
        table_one(groups) if {"ppo_perception", "ppo_baseline"} & set(groups) else "No Table I runs yet.",
        "",
        "## Studies",
        "",
    ]
    first = (TABLE_ONE_STUDY, ARCHIVED_TABLE_ONE)  # Table I first, then its v1 archive, then the rest by name
    studies = sorted(
        studies_in(results_dir), key=lambda d: first.index(b) if (b := os.path.basename(d)) in first else 2
    )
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
        help="study folders, e.g. results/table1_v1 (with --no-collect, default: every study in results/)",
    )
    p.add_argument("--runs", default="runs", help="where the training scripts wrote their runs")
    p.add_argument("--no-collect", action="store_true", help="only rebuild from each study's data/")
    p.add_argument("--every-run", action="store_true",
                   help="collect every finished run of --runs, not only those the study's LOG.md started")  # fmt: skip
    p.add_argument("--recollect", action="store_true",
                   help="collect runs again that are unchanged since their last collect (after a change to collect)")  # fmt: skip
    p.add_argument("--carry", action="store_true",
                   help="also copy the study's unfinished runs into its inflight/, for a new machine to resume")  # fmt: skip
    p.add_argument("--headline", help="also put Table I's two-line headline between <!-- headline --> markers here")
    args = p.parse_args(argv)
    if not args.studies and not args.no_collect:
        p.error("name the study the runs of --runs belong to (e.g. results/table1_v1), or pass --no-collect")
    studies = [os.path.normpath(s) for s in args.studies] or studies_in("results")
    for study_dir in studies:
        data_dir = os.path.join(study_dir, "data")
        if not args.no_collect:
            n = collect(args.runs, data_dir, args.recollect, None if args.every_run else run_filter(study_dir))
            print(f"collected {n} runs from {args.runs}/ into {data_dir}/")
        if args.carry:
            carried, removed = carry_unfinished(study_dir, args.runs)
            for name in carried:
                size = os.path.getsize(os.path.join(study_dir, INFLIGHT, name, "checkpoint.pt")) / 1e6
                print(f"carried {name} ({size:.0f} MB checkpoint) into {study_dir}/{INFLIGHT}/")
            for name in removed:
                print(f"removed {study_dir}/{INFLIGHT}/{name}: finished or started again")
        is_table_one = os.path.basename(study_dir) in (TABLE_ONE_STUDY, ARCHIVED_TABLE_ONE)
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
        if not lines:  # no Table I runs yet: the headline README.md has stays
            print(f"no Table I runs in {table_dir}/data: the headline of {args.headline} is left as it is")
            return
        lines = [*lines, "", table_one(groups)]  # README.md shows Table I itself, not only its headline
        print(f"headline {'written to' if write_headline(args.headline, lines) else 'NOT written to'} {args.headline}")


if __name__ == "__main__":
    main()
