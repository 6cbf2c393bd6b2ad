"""Table I's budget on MiniThor v2, from the paper's protocol (issue 31, part 1): both agents on FloorPlan1, seeds 1-3,
1M steps, evaluated every 25k steps on v2's held-out layouts. Table I's budget is the step count from which both
curves are level within noise (at least 400k): results/pilot_v2/README.md.

    python -m results.pilot_v2.launch                # print the commands
    python -m results.pilot_v2.launch --run          # run them, 2 at a time; rerun to resume (--workers 1: one)
    python -m results.pilot_v2.launch --run --restore-from results/pilot_v2/data   # a new machine: skip committed runs
    python -m results.tools.aggregate results/pilot_v2 --runs runs

The perception runs use v2's own detector and SAM (perception/README.md), pinned by file so that a later detector
does not change a resumed run; they are left out, with a message, while those files are missing. The baseline runs
first: it needs no detector.

Budget, on the 2-core AMD EPYC, one torch thread a run: results/pilot_v2/note.md.
"""

import os
import sys

from perception.weights import TASK_WEIGHTS
from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands

BUDGET = 1_000_000
EXTRA = preset("v2", BUDGET)  # results/tools/presets.py
V2_WEIGHTS = tuple(os.path.relpath(path) for path in TASK_WEIGHTS["v2"])  # pinned by file, as the repository names it


def commands(python="python"):
    runs = sweep_commands(["ppo_baseline"], ["FloorPlan1"], [1, 2, 3], (), EXTRA, python)
    missing = [path for path in V2_WEIGHTS if not os.path.isfile(path)]
    if missing:
        print(f"perception runs left out until v2's weights exist: {', '.join(missing)}", file=sys.stderr)
        return runs
    pinned = f" --yolo-weights {V2_WEIGHTS[0]} --sam-checkpoint {V2_WEIGHTS[1]}"
    return runs + [
        cmd + pinned for cmd in sweep_commands(["ppo_perception"], ["FloorPlan1"], [1, 2, 3], (), EXTRA, python)
    ]


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/pilot_v2/LOG.md", sys.argv))
