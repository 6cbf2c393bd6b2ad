"""Table II on the frozen MiniThor v2, generalization (issue 39, part 3): both agents trained on `--scene train`
(FloorPlan1-20, a kitchen per episode), 3 seeds each, then evaluated zero-shot with --eval-only on the test split
FloorPlan21-25 (never trained on) and on FloorPlan1-4's held-out layouts, 100 episodes per kitchen.

    python -m results.table2_v2.launch                  # print the training commands (steps: results/pilot_v2/budget.json)
    python -m results.table2_v2.launch --run            # train, 2 at a time; rerun to resume
    python -m results.table2_v2.launch --run --perception   # the perception agent's 3 runs too (after issues 36, 38)
    python -m results.table2_v2.launch --evaluate --run     # every finished policy on the 9 kitchens (--eval-only)
    python -m results.tools.reference_policies --scenes FloorPlan21 FloorPlan22 FloorPlan23 FloorPlan24 FloorPlan25 FloorPlan1 FloorPlan2 FloorPlan3 FloorPlan4 --episodes 100 --task v2
    python -m results.tools.aggregate results/table2_v2 --runs runs/eval

The training budget is the pilot's choice for this setting ("generalization_steps" in budget.json, at least Table I's
B). The evaluations are commands of their own, built from the training runs that have finished; the sweep counts one
done when its runs/eval/<run>__on__<kitchen>__v2__<time>/eval.json is final. Each plays the run's policy as committed
in policies/<run>/policy.pt (the checkpoint less Adam's moments, exported the first time), so that anyone can
re-evaluate a policy on any kitchen: `python ppo_baseline.py --eval-only --resume
results/table2_v2/policies/<run>/policy.pt --scene FloorPlan23`. The perception runs wait for v2's
detector and its speed and launch only with --perception, v2's weights pinned by file. v2's policy input size is
spelled out in the training commands; an evaluation takes its policy's own from the checkpoint.
"""

import json
import os
import sys

from envs.thor import SCENE_SPLITS
from results.pilot_v2.launch import PINNED, SIZE, SPS, v2_flags
from results.table1_v2.launch import BUDGET_FILE
from results.tools.export_policy import export_policy
from results.tools.sweep import existing_run, is_finished, launch, sweep_commands

SEEDS = (1, 2, 3)
# the zero-shot kitchens first, then the held-out layouts of the kitchens Table I trains on
EVAL_SCENES = SCENE_SPLITS["test"] + SCENE_SPLITS["paper"]
EVAL_EPISODES = 100
POLICIES = "results/table2_v2/policies"  # the final policies, committed: <run>/policy.pt (results/tools/export_policy)


def budget():
    """The generalization runs' steps, as the pilot chose them."""
    if not BUDGET_FILE.is_file() or "generalization_steps" not in json.loads(BUDGET_FILE.read_text()):
        raise SystemExit(f"{BUDGET_FILE}: no generalization_steps. Table II's budget is chosen as Table I's B is "
                         "(results/pilot_v2), at least B: write it there first")  # fmt: skip
    return int(json.loads(BUDGET_FILE.read_text())["generalization_steps"])


def training(steps, python="python", perception=False):
    extra = v2_flags(steps)
    runs = sweep_commands(["ppo_baseline"], ["train"], list(SEEDS), (), extra, python)
    if perception:
        runs += [c + PINNED for c in sweep_commands(["ppo_perception"], ["train"], list(SEEDS), (), extra, python)]
    return runs


def policy_of(cmd, runs_dir="runs", policies_dir=POLICIES):
    """The committed policy of a finished training command (exported from its run's checkpoint the first time it is
    asked for), or None while the run trains or where neither file is here."""
    run_dir = existing_run(cmd, runs_dir)
    if not is_finished(run_dir):
        return None
    path = os.path.join(policies_dir, os.path.basename(run_dir), "policy.pt")
    if not os.path.isfile(path):
        checkpoint = os.path.join(run_dir, "checkpoint.pt")
        if not os.path.isfile(checkpoint):
            print(f"{run_dir}: finished, but neither its checkpoint nor {path} is here: not evaluated", file=sys.stderr)
            return None
        export_policy(checkpoint, policies_dir)
    return path


def evaluations(train_commands, runs_dir="runs", python="python", policies_dir=POLICIES):
    """--eval-only commands for every finished training run among train_commands, on each of EVAL_SCENES, each
    playing the run's committed policy (policy_of), so that the same command re-evaluates it on any machine."""
    out = []
    for cmd in train_commands:
        policy = policy_of(cmd, runs_dir, policies_dir)
        if policy is None:
            continue
        script = cmd.split()[1]
        for scene in EVAL_SCENES:
            out.append(f"{python} {script} --eval-only --resume {policy} --scene {scene} --backend minithor "
                       f"--task v2 --threads 1 --final-eval-episodes {EVAL_EPISODES}")  # fmt: skip
    return out


if __name__ == "__main__":
    runs = training(budget(), perception="--perception" in sys.argv)
    if "--evaluate" in sys.argv:
        runs = evaluations(runs)
        if not runs:
            sys.exit("no finished training run yet: train first (python -m results.table2_v2.launch --run)")
    sys.exit(launch(runs, "results/table2_v2/LOG.md", sys.argv, SPS.get(SIZE)))
