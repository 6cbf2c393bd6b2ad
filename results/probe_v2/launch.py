"""A short probe of both agents on MiniThor v2 (issue 29, item 5): do they start to learn, and do they still press
PickupObject far more often than it pays? One seed on FloorPlan1 at 49,152 steps (48 iterations), evaluated on v2's
held-out layouts; the tables come later, at a budget a pilot chooses (issue 31).

    python -m results.probe_v2.launch          # print the commands
    python -m results.probe_v2.launch --run    # run them, 2 at a time; rerun to resume
    python -m results.tools.aggregate results/probe_v2 --runs runs
"""

import os
import sys

from perception.weights import TASK_WEIGHTS
from results.tools.sweep import launch, sweep_commands

EXTRA = (
    "--backend minithor --task v2 --total-timesteps 49152 --threads 1 --eval-interval 16384 --final-eval-episodes 50"
)


# the probe ran before v2's detector existed, with v1's weights: pinned, so that a rerun is the same run
V1_WEIGHTS = " ".join(
    [
        "--yolo-weights",
        os.path.relpath(TASK_WEIGHTS["v1"][0]),
        "--sam-checkpoint",
        os.path.relpath(TASK_WEIGHTS["v1"][1]),
    ]
)


def commands(python="python"):
    runs = sweep_commands(["ppo_baseline", "ppo_perception"], ["FloorPlan1"], [1], (), EXTRA, python)
    return [cmd + (" " + V1_WEIGHTS if "ppo_perception.py" in cmd else "") for cmd in runs]


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/probe_v2/LOG.md", sys.argv))
