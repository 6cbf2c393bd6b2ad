"""The encoding probe's table (note.md quotes it): per run set, the final evaluation (100 held-out episodes of
FloorPlan5, seeds side by side and pooled), beside the RGB baseline, random and the oracle on the same episodes (their
runs copied into data/ from results/pickup_rule_v2: the same kitchen, steps, seeds, rule and episodes).

    python -m results.encoding_probe_v2.table [--data results/encoding_probe_v2/data]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from results.encoding_probe_v2.launch import SEEDS, phases
from results.tools.sweep import variant_name

HERE = Path(__file__).resolve().parent
BASELINE_64 = "ppo_baseline__pickup-rule_lenient"  # the baseline at 64 px under v2's rule (results/pickup_rule_v2)


def load(data_dir):
    """{exp_name: {seed: eval.json}} of the final evaluations in data_dir/*/eval.json."""
    runs = defaultdict(dict)
    for path in sorted(Path(data_dir).glob("*/eval.json")):
        result = json.loads(path.read_text())
        if result.get("final", True):
            runs[result["exp_name"]][result["seed"]] = result
    return runs


def row(name, results):
    """A table row: success % per seed and pooled, navigation efficiency, PickupObject per episode, episodes."""
    by_seed = " / ".join(f"{results[s]['success_rate']:.0f}" if s in results else "-" for s in SEEDS)
    by_seed = by_seed if set(results) & set(SEEDS) else "(one policy)"  # random and the oracle: seed 0
    episodes = [e for r in results.values() for e in r["per_episode"]]
    if not episodes:
        return f"| {name} | not run | | | | |"
    success = 100 * np.mean([e["success"] for e in episodes])
    nav = [r["navigation_efficiency"] for r in results.values() if r["navigation_efficiency"] is not None]
    nav = f"{np.mean(nav):.0f}" if nav else "-"
    attempts = np.mean([e["interaction_attempts"] for e in episodes])
    return f"| {name} | {by_seed} | {success:.1f} | {nav} | {attempts:.1f} | {len(episodes)} |"


def table(data_dir):
    runs = load(data_dir)
    lines = ["| agent (input) | success % (seed 1 / 2) | pooled | nav. eff. | PickupObject / ep | episodes |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    lines.append(row("random", {s: r for s, r in runs["random"].items()}))
    lines.append(row("RGB baseline, 64 px", {s: runs[BASELINE_64][s] for s in SEEDS if s in runs[BASELINE_64]}))
    for phase in phases():
        for agent, flags in phase:
            name = variant_name(agent, flags)
            label = flags.replace("--detections gt --masks gt", "ground truth").replace("--", "")
            lines.append(row(f"{agent.replace('ppo_', '')}: {label}", runs.get(name, {})))
    lines.append(row("oracle", {s: r for s, r in runs["oracle"].items()}))
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default=str(HERE / "data"))
    print(table(parser.parse_args().data))
