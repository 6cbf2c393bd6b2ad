"""The 12 ppo_perception runs with the mini SAM from before the box logit prior (c1fd3be's weights), beside the 12
baseline runs of the first sweep: results/sam_v1/README.md. Their commands are the first 24 runs logged in
results/budget_10k_v1/sweep_commands.log (this study has no log of its own).

    python -m results.sam_v1.launch          # print the commands
    python -m results.sam_v1.launch --run    # run them, 2 at a time; rerun to resume (--workers 1: one at a time)

The commands name no weights: the runs used the SAM file committed at the time. To run them with those weights
today, in a checkout of c1fd3be or after `git show c1fd3be:perception/weights/sam_mini_minithor.pt > sam_v1.pt`
with `--sam-checkpoint sam_v1.pt` added to the perception commands.
"""

import sys

from results.budget_10k_v1.launch import EXTRA, SCENES
from results.tools.sweep import launch, sweep_commands


def commands(python="python"):
    return sweep_commands(["ppo_baseline", "ppo_perception"], SCENES, [1, 2, 3], (), EXTRA, python)


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/sam_v1/LOG.md", sys.argv))
