"""Table I's budget on MiniThor v2, from the paper's protocol (issue 39, part 1): both agents on FloorPlan1, seeds 1-3,
1M steps, evaluated every 25k steps on v2's held-out layouts. Table I's budget is the step count from which both
curves are level within noise (at least 400k): results/pilot_v2/README.md.

    python -m results.pilot_v2.launch                # print the commands (the baseline's)
    python -m results.pilot_v2.launch --run          # run them, 2 at a time; rerun to resume (--workers 1: one)
    python -m results.pilot_v2.launch --run --restore-from results/pilot_v2/data   # a new machine: skip committed runs,
                                                     # resume the carried ones (inflight/)
    python -m results.pilot_v2.launch --run --perception   # the perception runs too (see below)
    python -m results.tools.aggregate results/pilot_v2 --runs runs --carry   # at a stop: finished runs into data/,
                                                     # unfinished ones (checkpoint, curves) into inflight/

The baseline runs first: it needs no detector. The perception runs wait for v2's detector and its speed (issues 36
and 38): only with --perception are they launched, with v2's detector and SAM pinned by file, so that a later
detector does not change a resumed run (the checkpoint's SHA-256 check stops a run whose weights changed).

Both agents get v2's policy input size (envs/tasks.py, from results/encoding_probe_v2), spelled out in the command, so
that a later default cannot change a resumed run.

Budget, on the 2-core AMD EPYC, one torch thread a run: printed before the runs start (SPS below).
"""

import os
import sys

from envs.tasks import TASKS
from perception.weights import TASK_WEIGHTS
from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands

BUDGET = 1_000_000
SEEDS = (1, 2, 3)
SIZE = TASKS["v2"].policy_input_size
V2_WEIGHTS = tuple(os.path.relpath(path) for path in TASK_WEIGHTS["v2"])  # pinned by file, as the repository names it
PINNED = f" --yolo-weights {V2_WEIGHTS[0]} --sam-checkpoint {V2_WEIGHTS[1]}"  # the perception runs of the v2 tables


def v2_flags(steps):
    """The flags of the v2 tables' runs: the v2 preset (results/tools/presets.py), the length and the input size."""
    return f"{preset('v2', steps)} --policy-input-size {SIZE}"


EXTRA = v2_flags(BUDGET)
# steps per second per worker, two workers on the 2-core AMD EPYC without AVX-512, evaluations included (each study's
# LOG.md wall_s for 204,800 steps), at each policy input size; perception: its ground-truth probe runs, a lower bound
# of the cost with a detector (no YOLO or SAM), but at 96 px its two runs on v2's YOLO + SAM at ebdd476 (204,800 steps
# in 6,853 and 7,025 s of wall clock, data/<run>/cost.json)
SPS = {
    64: {"ppo_baseline": (115, "pickup_rule_v2, 2097847"), "ppo_perception": (125, "encoding_probe_v2, gt, eec749c")},
    96: {"ppo_baseline": (59, "encoding_probe_v2, eec749c"), "ppo_perception": (29.5, "encoding_probe_v2, YOLO+SAM")},
    128: {"ppo_baseline": (44, "encoding_probe_v2, eec749c"), "ppo_perception": (36, "encoding_probe_v2, gt, eec749c")},
}


def commands(python="python", perception=False):
    runs = sweep_commands(["ppo_baseline"], ["FloorPlan1"], list(SEEDS), (), EXTRA, python)
    if not perception:
        return runs
    missing = [path for path in V2_WEIGHTS if not os.path.isfile(path)]
    if missing:
        raise SystemExit(f"--perception needs v2's weights, missing here: {', '.join(missing)} (perception/README.md)")
    return runs + [
        cmd + PINNED for cmd in sweep_commands(["ppo_perception"], ["FloorPlan1"], list(SEEDS), (), EXTRA, python)
    ]


if __name__ == "__main__":
    sys.exit(
        launch(commands(perception="--perception" in sys.argv), "results/pilot_v2/LOG.md", sys.argv, SPS.get(SIZE))
    )
