"""The reward-scale study of the learning issue: the failed-action penalty gamma_c, on the ground-truth perception agent
in FloorPlan1, the one scene where that agent misses the issue's 70 % (44.0 +/- 3.6 % over 3 seeds at gamma_c 0.01).

Why gamma_c: replaying the 200k-step seed-1 agent (results/reward_scale/README.md) shows it spending ~23 % of its
evaluation steps at a pickup cell with the target within reach but another object nearer, pressing MoveAhead into the
counter (blocked) or DropHandObject with an empty hand: failed actions, at 0.01 each, against 10 for success. The
distance term is flat there (delta_d is measured between cells, not headings), so only gamma_c says "do something else".

    python -m results.reward_scale.launch          # print the commands
    python -m results.reward_scale.launch --run    # run them one at a time (a core stays free); rerun to resume

Budget: 200k steps a run, as Table I; ~12 min a run on one core of the 2-core AMX Xeon beside one other run (4 runs:
~50 min).
"""

import sys

from results.sweep import make_executor, run_sweep, sweep_commands

EXTRA = (
    "--backend minithor --total-timesteps 200000 --threads 1 --eval-interval 25000 --eval-episodes 20 "
    "--final-eval-episodes 100"
)
# (gamma_c, seeds); Table I's runs have the default 0.01. 0.1 came first: by 75k steps its agent had stopped trying
# pickups (a failed one costs 0.1 too) and succeeded in none of its evaluation episodes, so it has one seed, 0.3 none.
GAMMA_C = [("0.1", [1]), ("0.03", [1, 2, 3])]


def commands(python="python"):
    out = []
    for gamma_c, seeds in GAMMA_C:
        out += sweep_commands(
            ["ppo_perception"], ["FloorPlan1"], seeds, [f"--detections gt --masks gt --gamma-c {gamma_c}"],
            EXTRA, python, only_ablations=True,
        )  # fmt: skip
    return out


if __name__ == "__main__":
    order = commands()
    print("\n".join(order))
    if "--run" in sys.argv:
        workers = int(sys.argv[sys.argv.index("--workers") + 1]) if "--workers" in sys.argv else 1
        executor = make_executor("local", "runs/submitit", timeout_min=24 * 60, workers=workers)
        sys.exit(run_sweep(order, executor, workers, "results/reward_scale/sweep_commands.log") and 1)
