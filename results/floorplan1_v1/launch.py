"""Why the ground-truth perception agent misses the learning issue's 70 % on FloorPlan1 (44.0 +/- 3.6 % over 3 seeds
at 200k steps; 71-84 % on FloorPlan2-4), and what fixes it: results/floorplan1_v1/README.md.

`python -m results.tools.agent_states` (privileged state of each evaluation step) shows the seed-1 agent spending 20 % of its
steps on a pickup cell with the target in reach but another object nearer, pressing MoveAhead there (66 % of those
steps are blocked moves, 97 % of its MoveAheads there; results/floorplan1_v1/agent_states.md). A blocked move leaves the frame as it was, so the memoryless policy sees the same
input again and samples the same action; at gamma_c 0.01 it costs almost nothing, and the distance term is flat there
(delta_d is measured between cells, not headings). Two fixes, each against Table I's runs at the defaults:

- the failed-action penalty gamma_c (the reward scale the issue names): 0.1 (one seed: its agent stopped trying
  pickups, a failed one costs 0.1 too, and succeeded in 1 % of the final evaluation), 0.03 (three seeds);
- `--prev-action`: the policy also sees its previous action and whether it failed, so it can tell that it bumped.

    python -m results.floorplan1_v1.launch          # print the commands
    python -m results.floorplan1_v1.launch --run    # run them, 2 at a time; rerun to resume (--workers 1: one at a time)

Budget: 200k steps a run, as Table I, and 400k for three FloorPlan1 runs. On the 2-core AMX Xeon, two at a time: gt
runs 4-10 min (400k: ~20), baseline ~11, YOLO+SAM ~34 (the first 19 runs: ~2 h; the 8 after them: ~2 h, one
at a time beside Table I's sweep).
"""

import sys

from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands, variant_name

EXTRA = preset("v1", 200_000)  # results/tools/presets.py
GT = "--detections gt --masks gt"
# (flags, agent, scenes, seeds[, budget]), in the order they ran; Table I's gt runs have gamma_c 0.01 and no --prev-action. 0.1 came
# first: by 75k steps its agent had stopped trying pickups and succeeded in no evaluation episode, so one seed, 0.3 none.
STUDY = [
    (f"{GT} --gamma-c 0.1", "ppo_perception", ["FloorPlan1"], [1]),
    (f"{GT} --gamma-c 0.03", "ppo_perception", ["FloorPlan1"], [1]),
    (f"{GT} --prev-action", "ppo_perception", ["FloorPlan1"], [1, 2, 3]),
    # seed 1 on FloorPlan1 went from 45 to 65 %: the other kitchens (the 70 % is for every scene), the RGB
    # baseline and YOLO+SAM perception with the same input, then the rest of gamma_c 0.03
    (f"{GT} --prev-action", "ppo_perception", ["FloorPlan2", "FloorPlan3", "FloorPlan4"], [1]),
    ("--prev-action", "ppo_baseline", ["FloorPlan1"], [1, 2, 3]),
    # FloorPlan1 with --prev-action: 65 / 61 / 74 %, its training success still rising when the learning rate reached
    # zero at 200k: the same runs at twice the budget
    (f"{GT} --prev-action", "ppo_perception", ["FloorPlan1"], [1, 2, 3], 400_000),
    ("--prev-action", "ppo_perception", ["FloorPlan1"], [1]),
    (f"{GT} --gamma-c 0.03", "ppo_perception", ["FloorPlan1"], [2, 3]),
    # seed 1 met the 70 % on FloorPlan2-4 (88 / 77 / 91 %): seeds 2-3 there, then YOLO+SAM with it on FloorPlan1
    (f"{GT} --prev-action", "ppo_perception", ["FloorPlan2", "FloorPlan3", "FloorPlan4"], [2, 3]),
    ("--prev-action", "ppo_perception", ["FloorPlan1"], [2, 3]),
]


def commands(python="python"):
    out = []
    for flags, agent, scenes, seeds, *budget in STUDY:
        for seed in seeds:
            if budget:  # a longer run: named by its budget, which comes after EXTRA's (the last flag wins)
                name = variant_name(agent, flags) + f"_{budget[0] // 1000}k"
                for scene in scenes:
                    out.append(
                        f"{python} {agent}.py --seed {seed} --scene {scene} {flags} --exp-name {name} {EXTRA} "
                        f"--total-timesteps {budget[0]}"
                    )
            elif agent == "ppo_perception":
                out += sweep_commands([agent], scenes, [seed], [flags], EXTRA, python, only_ablations=True)
            else:  # the baseline takes no ablation flags in sweep_commands: its variant is named here
                for scene in scenes:
                    out.append(
                        f"{python} {agent}.py --seed {seed} --scene {scene} {flags} "
                        f"--exp-name {variant_name(agent, flags)} {EXTRA}"
                    )
    return out


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/floorplan1_v1/LOG.md", sys.argv))
