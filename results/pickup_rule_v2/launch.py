"""Which pickup rule stops the RGB baseline gambling on PickupObject on MiniThor v2 (issue 35, item 3)? The baseline
under each rule of envs/episodes.py's PICKUP_RULES (how the reward's c charges a failed or wrong pickup) on FloorPlan5,
a training kitchen in neither table (Table I's FloorPlan1-4, the test split's 21-25): seeds 1-5 for lenient and
wrong-invalid (two seeds could not separate them), seeds 1-2 for the others, 204,800 steps, evaluated every 25k steps
on v2's held-out layouts and at the end on 100 episodes; random and the oracle scored under each rule on those
same 100 episodes. v2's rule (envs/tasks.py: lenient) was chosen from it (note.md).

    python -m results.pickup_rule_v2.launch                  # print the commands
    python -m results.pickup_rule_v2.launch --run            # run them, 2 at a time; rerun to resume (--workers 1: one)
    python -m results.pickup_rule_v2.launch --references     # random and the oracle under each rule, into runs/
    python -m results.tools.aggregate results/pickup_rule_v2 --runs runs

A rule's runs are named by it (--exp-name ppo_baseline__pickup-rule_<rule>, as results.tools.sweep names a variant),
its references alike (random__pickup-rule_<rule>, oracle__pickup-rule_<rule>: reference_policies --pickup-rule);
--references also scores plain random and oracle (the task's rule) for the aggregation's chance tables, whose success
does not depend on the rule. The runs go seed by seed, so that a study cut short still compares the rules on the
same seeds.
"""

import sys

from envs.episodes import PICKUP_RULES
from results.tools import reference_policies
from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands, variant_name

SCENE = "FloorPlan5"
# two seeds could not separate lenient from wrong-invalid (15 / 50 % against 11 / 35 %): those two get five; the
# interaction-x rules, at 0 % on both seeds, keep their two
SEEDS = {
    "lenient": [1, 2, 3, 4, 5],
    "wrong-invalid": [1, 2, 3, 4, 5],
    "interaction-x10": [1, 2],
    "interaction-x50": [1, 2],
}
FINAL_EPISODES = 100  # the runs' final evaluation, and the episodes the references play
EXTRA = preset("v2", 204_800)  # results/tools/presets.py: 100 final episodes (FINAL_EPISODES), evaluations every 25k
RULES = ("lenient", "interaction-x10", "wrong-invalid", "interaction-x50")  # the order the run sets go in
assert sorted(SEEDS) == sorted(RULES)
assert sorted(RULES) == sorted(PICKUP_RULES), "one run set per pickup rule"


def commands(python="python"):
    """Seed by seed, the rules in RULES' order: a study cut short has every rule on the same seeds."""
    runs = []
    for seed in sorted({s for seeds in SEEDS.values() for s in seeds}):
        for rule in (r for r in RULES if seed in SEEDS[r]):
            flags = f"--pickup-rule {rule}"
            extra = f"{flags} --exp-name {variant_name('ppo_baseline', flags)} {EXTRA}"
            runs += sweep_commands(["ppo_baseline"], [SCENE], [seed], (), extra, python)
    return runs


def score_references(runs_dir="runs", episodes=FINAL_EPISODES):
    """random and the oracle on the runs' final evaluation episodes (v2's held-out layouts of SCENE, reset seeds
    10**6 + k, k < episodes), under the task's rule and then each rule, each run's eval.json into runs_dir."""
    base = ["--scenes", SCENE, "--task", "v2", "--episodes", str(episodes), "--runs-dir", runs_dir]
    reference_policies.main(base)
    for rule in RULES:
        reference_policies.main(base + ["--pickup-rule", rule])


if __name__ == "__main__":
    if "--references" in sys.argv:
        sys.exit(score_references())
    sys.exit(launch(commands(), "results/pickup_rule_v2/LOG.md", sys.argv))
