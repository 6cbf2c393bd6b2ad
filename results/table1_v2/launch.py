"""Table I on the frozen MiniThor v2 (issue 39, part 2): both agents, 5 seeds x FloorPlan1-4 at the pilot's budget B,
the ground-truth-perception ablation (--detections gt --masks gt) on 3 seeds x FloorPlan1-4, then random and the
oracle on the same final episodes.

    python -m results.table1_v2.launch                 # print the commands (B from results/pilot_v2/budget.json)
    python -m results.table1_v2.launch --run           # run them, 2 at a time; rerun to resume
    python -m results.table1_v2.launch --run --restore-from results/table1_v2/data   # a new machine: skip committed runs,
                                                     # resume the carried ones (inflight/)
    python -m results.table1_v2.launch --run --perception   # the perception agent's 20 runs too (see below)
    python -m results.tools.reference_policies --scenes FloorPlan1 FloorPlan2 FloorPlan3 FloorPlan4 --episodes 100 --task v2
    python -m results.tools.aggregate results/table1_v2 --headline README.md --carry   # at a stop: and inflight/

Seed-major (each seed's kitchens before the next seed), so an interruption leaves whole seeds. The runs that need no
detector (the baseline, the ground-truth ablation) run first; the perception agent's runs wait for v2's detector and
its speed (issues 36 and 38) and launch only with --perception, with v2's weights pinned by file as the pilot does.
Both agents get v2's policy input size, spelled out.
"""

import json
import sys
from pathlib import Path

from results.pilot_v2.launch import PINNED, SIZE, SPS, v2_flags
from results.tools.sweep import launch, sweep_commands

SCENES = ("FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4")  # the paper's kitchens (SCENE_SPLITS["paper"])
SEEDS, ABLATION_SEEDS = (1, 2, 3, 4, 5), (1, 2, 3)
GT = "--detections gt --masks gt"
BUDGET_FILE = Path("results/pilot_v2/budget.json")  # {"steps": B, "why": ...}, written when the pilot decides


def budget():
    """Table I's steps per run, B, as the pilot chose it."""
    if not BUDGET_FILE.is_file():
        raise SystemExit(f"{BUDGET_FILE}: missing. Table I's budget B comes from the pilot (results/pilot_v2): finish "
                         'its runs, choose B there and write {"steps": B, "why": "..."} to that file')  # fmt: skip
    return int(json.loads(BUDGET_FILE.read_text())["steps"])


def commands(steps, python="python", perception=False):
    extra = v2_flags(steps)
    first, then = [], []
    for seed in SEEDS:
        for scene in SCENES:
            first += sweep_commands(["ppo_baseline"], [scene], [seed], (), extra, python)
            then += [c + PINNED for c in sweep_commands(["ppo_perception"], [scene], [seed], (), extra, python)]
    for seed in ABLATION_SEEDS:
        for scene in SCENES:
            first += sweep_commands(["ppo_perception"], [scene], [seed], [GT], extra, python, only_ablations=True)
    return first + (then if perception else [])


if __name__ == "__main__":
    sys.exit(
        launch(
            commands(budget(), perception="--perception" in sys.argv),
            "results/table1_v2/LOG.md",
            sys.argv,
            SPS.get(SIZE),
        )
    )
