"""Is 200k steps enough? Table I's agents at twice its budget: results/budget_v1/README.md.

At 200k steps (Table I), the RGB baseline's evaluation success is still rising: 46 -> 48 -> 52 -> 54 % at 125k,
150k, 175k and 200k steps (mean of its 20 runs; 20 episodes per point, 100 at 200k), while YOLO+SAM perception's has
levelled off: 58 -> 55 -> 62 -> 60 %. Perception's lead (+8.3 IQM points) may then be a lead in speed of learning
rather than in where the agents end. The same agents, at Table I's settings but 400k steps (the learning rate annealed
over the whole run, so a 400k run is not a continuation of a 200k one), seeds 1-3 on FloorPlan1-4: the baseline
first (the curve that still rises), then perception.

    python -m results.budget_v1.launch          # print the commands
    python -m results.budget_v1.launch --run    # run them, 2 at a time; rerun to resume (--workers 1: one at a time)
    python -m results.budget_v1.launch --run --restore-from results/budget_v1/data   # a new machine: skip committed runs

    python -m results.tools.aggregate results/budget_v1 --runs runs
        # results/budget_v1/data also holds copies of Table I's 200k runs of seeds 1-3 (from results/table1_v1/data)

Budget: on the 2-core AMD EPYC, two at a time, a 400k baseline run took 25-31 min (12 runs: ~3 h) and a
400k YOLO+SAM run should take ~110 min (twice Table I's ~55; 12 runs: ~11 h).
"""

import sys

from results.tools.sweep import launch

SCENES = ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"]
BUDGET = 400_000
EXTRA = (
    f"--backend minithor --total-timesteps {BUDGET} --threads 1 --eval-interval 25000 --task v1 "
    "--final-eval-episodes 100"
)  # Table I's (results/table1_v1/launch.py), but the budget


def commands(python="python"):
    out = []
    for agent in ("ppo_baseline", "ppo_perception"):
        for seed in (1, 2, 3):
            for scene in SCENES:
                out.append(f"{python} {agent}.py --seed {seed} --scene {scene} --exp-name {agent}_{BUDGET // 1000}k "
                           f"{EXTRA}")  # fmt: skip
    return out


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/budget_v1/LOG.md", sys.argv))
