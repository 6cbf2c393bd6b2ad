"""The first sweep: both agents and three perception ablations at 10,240 steps per run, where neither agent learned
(results/budget_10k_v1/README.md). Rebuilt from its log, results/budget_10k_v1/sweep_commands.log.

    python -m results.budget_10k_v1.launch          # print the commands
    python -m results.budget_10k_v1.launch --run    # run them, 2 at a time; rerun to resume (--workers 1: one at a time)

The log holds 45 starts: these 33 commands, and the 12 default ppo_perception commands once more before them, run
with the mini SAM of c1fd3be (results/sam_v1, whose launcher prints those). The flags are the ones of that day's
scripts: today's defaults for the flags they leave out (threads, final evaluation episodes) differ.
"""

import sys

from results.tools.sweep import launch, sweep_commands

SCENES = ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"]
EXTRA = "--backend minithor --total-timesteps 10240 --eval-interval 5120 --task v1"
ABLATIONS = ["--masks box", "--masks gt", "--detections gt --masks gt"]  # each on FloorPlan1 only


def commands(python="python"):
    main = sweep_commands(["ppo_baseline", "ppo_perception"], SCENES, [1, 2, 3], (), EXTRA, python)
    ablations = sweep_commands(["ppo_perception"], ["FloorPlan1"], [1, 2, 3], ABLATIONS, EXTRA, python, True)
    return main + ablations


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/budget_10k_v1/LOG.md", sys.argv))
