"""Table I's runs (issue 10), seed-major so that an interruption leaves whole seeds: for each seed, each scene,
ppo_baseline then ppo_perception (YOLO+SAM); then the ablations on seeds 1-3, one ablation after another (each
seed-major), ground-truth detections and masks first: it is the perception design's upper bound, and the learning
issue's target (>= 70 % on every scene) rests on it.

    python -m results.table1_v1.launch          # print the commands
    python -m results.table1_v1.launch --run    # run them, 2 at a time; run again after an interruption to finish
    python -m results.table1_v1.launch --run --workers 1   # one at a time, leaving a core for other work
    python -m results.table1_v1.launch --run --restore-from results/table1_v1/data   # a new machine: skip the committed runs

    python -m results.tools.aggregate results/table1_v1 --headline README.md   # Table I so far, and results/README.md

Budget: 200k steps per run (results/learning_v1/README.md: the agents learn by 200k). Finished runs are skipped and
interrupted ones resume from their checkpoint (results.tools.sweep.plan).
"""

import sys

from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands

SCENES = ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"]
EXTRA = preset("v1", 200_000)  # results/tools/presets.py
# issue 10's four (ground-truth boxes and masks, ground-truth masks, box masks, the RGB frame beside the perception
# channels), then the detector's former confidence threshold
ABLATIONS = ["--detections gt --masks gt", "--masks gt", "--masks box", "--obs rgb+percept", "--conf 0.25"]


def commands(python="python"):
    main = []
    for seed in range(1, 6):
        for scene in SCENES:
            main += sweep_commands(["ppo_baseline", "ppo_perception"], [scene], [seed], (), EXTRA, python)
    ablations = []
    for ablation in ABLATIONS:
        for seed in range(1, 4):
            for scene in SCENES:
                ablations += sweep_commands(["ppo_perception"], [scene], [seed], [ablation], EXTRA, python, True)
    return main + ablations


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/table1_v1/LOG.md", sys.argv))
