"""The budget rule of the v2 tables (issue 39, part 1): from how many steps an agent's evaluation success stays within
its noise. Written down before the pilot's runs on the frozen task started, so that the curves cannot choose it.

    python -m results.tools.budget results/pilot_v2            # the decision, from the study's data/ (and budget.png)
    python -m results.tools.budget results/pilot_v2 --write    # and results/pilot_v2/budget.json (the tables read it)
    python -m results.tools.budget results/table2_v2           # the same rule on Table II's own curves

The rule, for each agent, on its evaluations (eval/success_rate: 20 episodes every 25k steps, 100 at the end), pooled
over its seeds:
- its level is the success of the evaluations in the last PLATEAU_STEPS (200k) of the budget;
- the window from step s holds the evaluations in [s, s + WINDOW_STEPS) (100k, about 4 per seed); it is level when
  its success lies within Z (3) standard errors of the level (binomial, of the difference of the two pooled means);
- the agent is level from the smallest s >= MIN_STEPS (400k, the issue's floor), on a 25k grid, from which every
  window is level, up to the one that ends at the budget. If that s lies inside the last PLATEAU_STEPS, the agent has
  not levelled: B is the whole budget.
B is the larger of the agents' steps. Z is 3, not 2, because about 20 windows are tested: at 2 standard errors a flat
curve would fail one of them by chance more often than not. Table II's generalization budget is the pilot's whole
budget (1M, the paper's): no pilot trains on `--scene train`, and at least B is the issue's requirement; this rule on
Table II's own curves then says whether it levelled.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import asdict, dataclass

from results.tools.aggregate import load
from results.tools.plots import read_curve

MIN_STEPS = 400_000  # the floor for B
PLATEAU_STEPS = 200_000  # the end of the budget that defines the level
WINDOW_STEPS = 100_000  # the span of one window (about 4 evaluations per seed)
GRID_STEPS = 25_000  # where windows may start: the evaluation interval
Z = 3.0  # standard errors a level window may lie from the level
PERIODIC_EPISODES = 20  # ppo_baseline.EVAL_EPISODES / ppo_perception.EVAL_EPISODES
AGENTS = ("ppo_baseline", "ppo_perception")  # the pilot's two agents, both needed for B


@dataclass
class Level:
    agent: str
    seeds: list
    level: float  # success (%) of the last PLATEAU_STEPS, pooled over seeds
    level_from: int | None  # the smallest level start >= MIN_STEPS, None if only inside the plateau (not levelled)
    windows: list  # (start, success %, half-width of its band in points, level?) per window


def evaluations(run: dict) -> list[tuple[int, float, int]]:
    """(step, success %, episodes) of one run's evaluations: the periodic ones, and the final one (the last point at
    eval.json's global_step) with its final_eval episodes."""
    steps, values = read_curve(run["curves_path"], "eval/success_rate")
    out = [(int(s), float(v), PERIODIC_EPISODES) for s, v in zip(steps, values)]
    if out and out[-1][0] == run.get("global_step") and run.get("final"):
        out[-1] = (out[-1][0], out[-1][1], int(run.get("episodes", PERIODIC_EPISODES)))
    return out


def pooled(points: list[tuple[int, float, int]]) -> tuple[float, int]:
    """(success %, episodes) of evaluation points taken together."""
    episodes = sum(n for _, _, n in points)
    return (sum(v * n for _, v, n in points) / episodes if episodes else math.nan), episodes


def band(level: float, level_episodes: int, window_episodes: int, z: float = Z) -> float:
    """z binomial standard errors, in points, of the difference between a window's and the level's success; the rate
    is kept half an episode from 0 and 1 so that a level of 0 % or 100 % still has a band."""
    half = 0.5 / min(level_episodes, window_episodes)
    p = min(max(level / 100, half), 1 - half)
    return 100 * z * math.sqrt(p * (1 - p) * (1 / level_episodes + 1 / window_episodes))


def level_of(agent: str, runs: list[dict], budget: int) -> Level:
    """The rule, for one agent's runs of `budget` steps."""
    points = [p for r in runs for p in evaluations(r)]
    level, level_n = pooled([p for p in points if p[0] >= budget - PLATEAU_STEPS])
    windows = []
    for start in range(MIN_STEPS, budget - WINDOW_STEPS + 1, GRID_STEPS):
        success, n = pooled([p for p in points if start <= p[0] < start + WINDOW_STEPS])
        if n == 0:
            continue
        half_width = band(level, level_n, n)
        windows.append((start, round(success, 2), round(half_width, 2), abs(success - level) <= half_width))
    level_from = None
    for i, (start, *_) in enumerate(windows):
        if all(ok for *_, ok in windows[i:]):
            level_from = start
            break
    if level_from is not None and level_from >= budget - PLATEAU_STEPS:
        level_from = None  # level only where the level itself is measured: not levelled
    return Level(agent, sorted(r["seed"] for r in runs), round(level, 2), level_from, windows)


def is_whole(run: dict, budget: int) -> bool:
    """A finished run of the whole budget (its last step lies within the last batch: 999,424 of 1M)."""
    return bool(run.get("final")) and run.get("global_step", 0) >= 0.99 * budget


def decide(runs: list[dict], budget: int, seeds: int) -> dict:
    """B from the finished runs of `budget` steps of each of AGENTS (`seeds` each): {"steps", "why", "agents", ...};
    "steps" is None while an agent lacks runs."""
    levels, missing = {}, []
    for agent in AGENTS:
        mine = [r for r in runs if r.get("exp_name") == agent and is_whole(r, budget)]
        if len(mine) < seeds:
            missing.append(f"{agent}: {len(mine)} of {seeds} finished runs")
        if mine:
            levels[agent] = level_of(agent, mine, budget)
    decision = dict(agents={a: asdict(lv) for a, lv in levels.items()}, budget=budget, rule="results/tools/budget.py")
    if missing:
        return dict(decision, steps=None, why="not decided: " + "; ".join(missing))
    late = [a for a, lv in levels.items() if lv.level_from is None]
    if late:
        return dict(decision, steps=budget, generalization_steps=budget,
                    why=f"{', '.join(late)} not level before the last {PLATEAU_STEPS:,} steps: B is the whole budget")  # fmt: skip
    steps = max(lv.level_from for lv in levels.values())
    why = "; ".join(f"{a} level from {lv.level_from:,} ({lv.level} %)" for a, lv in levels.items())
    return dict(decision, steps=steps, generalization_steps=budget, why=why + f": B = {steps:,}")


def plot(levels: dict, budget_steps, out_path: str) -> str:
    """out_path: each agent's window successes against their start, the level and its band, and B."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for agent, lv in levels.items():
        starts = [w[0] for w in lv["windows"]]
        (line,) = ax.plot(starts, [w[1] for w in lv["windows"]], marker=".", label=f"{agent} (seeds {lv['seeds']})")
        ax.fill_between(starts, [lv["level"] - w[2] for w in lv["windows"]], [lv["level"] + w[2] for w in lv["windows"]],
                        color=line.get_color(), alpha=0.15)  # fmt: skip
    if budget_steps:
        ax.axvline(budget_steps, color="k", linestyle="--", label=f"B = {budget_steps:,}")
    ax.set_xlabel(f"window start (steps; each window {WINDOW_STEPS:,})")
    ax.set_ylabel("eval success rate (%)")
    ax.set_title(f"The budget rule: windows against the last {PLATEAU_STEPS:,} steps' level, ±{Z:g} s.e.", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_path, dpi=100)
    plt.close(fig)
    return out_path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", help="a study folder whose data/ holds the runs (results/pilot_v2)")
    parser.add_argument("--budget", type=int, default=1_000_000, help="the runs' length in steps")
    parser.add_argument("--seeds", type=int, default=3, help="finished runs each agent needs before B is decided")
    parser.add_argument("--write", action="store_true", help="write <study>/budget.json (only once decided)")
    args = parser.parse_args(argv)
    data_dir = os.path.join(args.study, "data")
    if not os.path.isdir(data_dir):
        sys.exit(f"{data_dir}: no such folder; collect the runs first (python -m results.tools.aggregate {args.study})")
    decision = decide(load(data_dir), args.budget, args.seeds)
    for agent, lv in decision["agents"].items():
        start = f"{lv['level_from']:,}" if lv["level_from"] else "not level"
        print(f"{agent}: seeds {lv['seeds']}, level {lv['level']} % (last {PLATEAU_STEPS:,} steps), level from {start}")
    print(f"B = {decision['steps']}: {decision['why']}")
    if decision["agents"]:
        print("plot:", plot(decision["agents"], decision["steps"], os.path.join(args.study, "budget.png")))
    if args.write:
        if decision["steps"] is None:
            sys.exit(f"--write: B is not decided yet ({decision['why']})")
        path = os.path.join(args.study, "budget.json")
        with open(path, "w") as f:
            json.dump(decision, f, indent=1)
        print("wrote", path)


if __name__ == "__main__":
    main()
