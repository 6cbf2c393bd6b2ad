"""The learning issue's first 200k-step sweep (seed 1, FloorPlan1-4), in the order it ran: results/learning_v1/README.md.

    python -m results.learning_v1.launch          # print the commands
    python -m results.learning_v1.launch --run    # run them, 2 at a time; rerun to resume (--workers 1: one at a time)

The ground-truth perception agent first (FloorPlan1, then with the RGB frame beside its channels), then the baseline
and the rest of the ground-truth runs interleaved, then YOLO+SAM perception. The runs predate 866d52e (MiniThor hid
the held object): today's code does not reproduce their numbers, it reruns the same commands.
"""

import sys

from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands

SCENES = ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"]
EXTRA = preset("v1", 200_000)  # results/tools/presets.py


def commands(python="python"):
    gt = sweep_commands(["ppo_perception"], SCENES, [1], ["--detections gt --masks gt"], EXTRA, python, True)
    gt_rgb = sweep_commands(
        ["ppo_perception"], ["FloorPlan1"], [1], ["--detections gt --masks gt --obs rgb+percept"], EXTRA, python, True
    )
    base = sweep_commands(["ppo_baseline"], SCENES, [1], (), EXTRA, python)
    yolo = sweep_commands(["ppo_perception"], SCENES, [1], (), EXTRA, python)
    return [gt[0], gt_rgb[0], base[0], gt[1], gt[2], gt[3], base[1], base[2], base[3]] + yolo


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/learning_v1/LOG.md", sys.argv))
