import sys

from results.tools.sweep import make_executor, run_sweep, sweep_commands

extra = (
    "--backend minithor --total-timesteps 200000 --threads 1 --eval-interval 25000 --eval-episodes 20 "
    "--final-eval-episodes 100"
)
py = "python"
gt = sweep_commands(
    ["ppo_perception"],
    ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"],
    [1],
    ["--detections gt --masks gt"],
    extra,
    py,
    only_ablations=True,
)
gt_rgb = sweep_commands(
    ["ppo_perception"],
    ["FloorPlan1"],
    [1],
    ["--detections gt --masks gt --obs rgb+percept"],
    extra,
    py,
    only_ablations=True,
)
base = sweep_commands(["ppo_baseline"], ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"], [1], (), extra, py)
yolo = sweep_commands(["ppo_perception"], ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"], [1], (), extra, py)
order = [gt[0], gt_rgb[0], base[0], gt[1], gt[2], gt[3], base[1], base[2], base[3]] + yolo
print("\n".join(order))
if "--run" in sys.argv:  # (it ran on the thread pool that results.tools.sweep used before submitit; same commands)
    sys.exit(
        run_sweep(order, make_executor("local", "runs/submitit", 24 * 60, 2), 2, "results/learning/sweep_commands.log")
        and 1
    )
