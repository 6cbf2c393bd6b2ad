"""The pickup-rule study's table (note.md quotes it): per rule, the baseline's final evaluation (seeds pooled) beside
random and the oracle scored under the same rule on the same 100 episodes, from the eval.json files in data/.

    python -m results.pickup_rule_v2.table [--data results/pickup_rule_v2/data]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from results.pickup_rule_v2.launch import RULES

HERE = Path(__file__).resolve().parent


def load(data_dir):
    """{(policy, rule): [eval.json, ...]} of the final evaluations; policy is ppo_baseline, random or oracle."""
    runs = defaultdict(list)
    for path in sorted(Path(data_dir).glob("*/eval.json")):
        result = json.loads(path.read_text())
        if not result.get("final", True):
            continue
        policy, _, rule = result["exp_name"].partition("__pickup-rule_")
        if rule:  # the plain random and oracle (for the aggregation's chance tables) repeat the lenient ones
            runs[policy, rule].append(result)
    return runs


def row(results):
    """Success %, PickupObject per episode and per success, wrong pickups and c per episode, over all episodes."""
    episodes = [e for r in results for e in r["per_episode"]]
    success = np.mean([e["success"] for e in episodes])
    attempts = np.array([e["interaction_attempts"] for e in episodes], float)
    wrong = np.mean([e["wrong_pickups"] for e in episodes])
    cost = np.mean([e.get("invalid_cost", np.nan) for e in episodes])
    successes = sum(e["success"] for e in episodes)
    per_success = attempts.sum() / successes if successes else np.nan  # no success: no attempts per success
    several = len(results) > 1
    by_seed = " / ".join(f"{r['success_rate']:.0f}" for r in results) if several else ""
    attempts_by_seed = " / ".join(
        f"{np.mean([e['interaction_attempts'] for e in r['per_episode']]):.1f}" for r in results
    ) if several else ""  # fmt: skip
    return dict(success=100 * success, by_seed=by_seed, attempts=attempts.mean(), attempts_by_seed=attempts_by_seed,
                per_success=per_success, wrong=wrong, cost=cost, episodes=len(episodes))  # fmt: skip


def table(data_dir):
    runs = load(data_dir)
    lines = [
        "| rule | policy | success % (per seed) | PickupObject / episode (per seed) | per success | wrong pickups / episode "
        "| c / episode | episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for rule in RULES:
        for policy in ("random", "ppo_baseline", "oracle"):
            results = runs.get((policy, rule))
            if not results:
                lines.append(f"| {rule} | {policy} | not run | | | | | |")
                continue
            r = row(results)
            seeds = f" ({r['by_seed']})" if r["by_seed"] else ""
            attempt_seeds = f" ({r['attempts_by_seed']})" if r["attempts_by_seed"] else ""
            lines.append(f"| {rule} | {policy} | {r['success']:.1f}{seeds} | {r['attempts']:.1f}{attempt_seeds} | {r['per_success']:.1f} "
                         f"| {r['wrong']:.2f} | {r['cost']:.2f} | {r['episodes']} |")  # fmt: skip
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=str(HERE / "data"))
    print(table(parser.parse_args().data))
