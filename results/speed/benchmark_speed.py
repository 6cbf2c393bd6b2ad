"""Training speed of this checkout against an older commit, both scripts at their defaults, side by side in one run.

    python -m results.speed.benchmark_speed                 # against adecbe2 (before the speed work), 16 iterations
    python -m results.speed.benchmark_speed --against HEAD~3 --iterations 8 --rounds 1

The old commit is checked out with `git worktree` into a temporary folder. Each round runs, one after another,
old ppo_baseline, new ppo_baseline, old ppo_perception, new ppo_perception (MiniThor, FloorPlan1, seed 1, no periodic
evaluation, no checkpoints, every other flag at the script's default), so a slow spell of a shared machine hits old
and new alike. A run's speed is its steady state: environment steps over wall-clock between the charts/SPS events of
its third and last iterations (start-up, the first resets and the cold caches are left out; the caches do warm further
in a long run, so a 1M-step run gains more than this shows). The output names the CPU and whether it has AMX; the last
lines are `<script>: old_sps=<x> new_sps=<y> ratio=<y/x>`.

The disk caches that a machine's runs share, ppo_perception's detections (perception/cache.py) and MiniThor's
GetInteractablePoses answers (envs/pose_store.py, both scripts): `--disk-cache cold` (the default) gives each new run
empty ones, what the first run on a machine meets; `--disk-cache warm` first fills the detections with a run of the
same length and seed 2 and the pose answers with `python -m envs.minithor_tools --fill-pose-store FloorPlan1` (once per
tree: a 200k-step run asks for nearly all of them), then times the run (seed 1) with them, what a later run of a sweep
meets; this for each tree that has them (adecbe2 has neither).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from envs import machine
from results.tools.aggregate import read_scalars

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = ("ppo_baseline", "ppo_perception")


def steady_sps(run_dir: str) -> float:
    """Steps per second between the third and the last charts/SPS events of a run (TensorBoard wall times)."""
    steps, _, walls = read_scalars(run_dir, ["charts/SPS"])["charts/SPS"]
    order = np.argsort(steps)
    steps, walls = np.asarray(steps)[order], np.asarray(walls)[order]
    if len(steps) < 4:
        raise ValueError(f"{run_dir}: need >= 4 iterations for a steady-state SPS, got {len(steps)}")
    return float((steps[-1] - steps[2]) / (walls[-1] - walls[2]))


def run_once(tree: Path, script: str, iterations: int, cache_dir: str, seed: int = 1, extra=(), pose_dir=None) -> float:
    """Run tree/script.py for `iterations` PPO iterations in a temporary folder, with cache_dir as the detections'
    disk cache (THOR_PICKUP_CACHE) and pose_dir (default: cache_dir) as MiniThor's pose answers' (MINITHOR_POSE_CACHE),
    extra flags last; return its steady-state SPS."""
    source = (tree / f"{script}.py").read_text()
    flags = ["--backend", "minithor", "--scene", "FloorPlan1", "--seed", str(seed), "--total-timesteps",
             str(iterations * 1024), "--eval-interval", "0"]  # fmt: skip
    if "checkpoint_interval" in source:  # older scripts: a 1-episode periodic evaluation, no checkpoints
        flags += ["--eval-episodes", "1", "--checkpoint-interval", "0"]
    if "final_eval_episodes" in source:  # the newer scripts evaluate 100 episodes at the end by default
        flags += ["--final-eval-episodes", "1"]
    flags += list(extra)
    with tempfile.TemporaryDirectory(prefix="benchmark_speed_") as cwd:
        env = dict(os.environ, PYTHONUNBUFFERED="1", PYTHONPATH=str(tree), THOR_PICKUP_CACHE=cache_dir,
                   MINITHOR_POSE_CACHE=pose_dir or cache_dir)  # fmt: skip
        result = subprocess.run(
            [sys.executable, str(tree / f"{script}.py"), *flags], cwd=cwd, env=env, capture_output=True, text=True
        )
        if result.returncode != 0:
            sys.exit(f"{tree}/{script}.py failed ({result.returncode}):\n{result.stderr[-3000:]}")
        (run_dir,) = (Path(cwd) / "runs").iterdir()
        return steady_sps(str(run_dir))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--against", default="adecbe2", help="the older commit (default: main before the speed work)")
    p.add_argument("--iterations", type=int, default=16, help="PPO iterations (x 1024 steps) per run")
    p.add_argument("--rounds", type=int, default=1, help="old/new pairs per script; the medians are compared")
    p.add_argument("--scripts", nargs="+", default=list(SCRIPTS), choices=SCRIPTS)
    p.add_argument("--disk-cache", choices=("cold", "warm"), default="cold",
                   help="the disk caches: empty (cold), or filled first by a seed-2 run (warm)")  # fmt: skip
    args = p.parse_args(argv)
    if args.iterations < 4:
        p.error(f"--iterations must be >= 4 (the first two are start-up), got {args.iterations}")
    print(f"CPU: {machine.describe_machine()}; torch threads: default; load average before: {os.getloadavg()[0]:.2f}; "
          f"disk caches: {args.disk_cache}")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="benchmark_old_") as tmp:
        old = Path(tmp) / "tree"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.against],
            check=True,
            capture_output=True,
        )
        try:
            pose_dirs = {}  # warm: per tree, a pose-answer file filled once
            if args.disk_cache == "warm":
                for which, tree in (("old", old), ("new", ROOT)):
                    tools = tree / "envs" / "minithor_tools.py"
                    if tools.exists() and "fill-pose-store" in tools.read_text():
                        pose_dirs[which] = tempfile.mkdtemp(prefix="poses_", dir=tmp)
                        subprocess.run([sys.executable, "-m", "envs.minithor_tools", "--fill-pose-store", "FloorPlan1"],
                                       cwd=tree, env=dict(os.environ, MINITHOR_POSE_CACHE=pose_dirs[which]),
                                       check=True, capture_output=True)  # fmt: skip
            sps = {(s, which): [] for s in args.scripts for which in ("old", "new")}
            for r in range(args.rounds):
                for script in args.scripts:
                    for which, tree in (("old", old), ("new", ROOT)):
                        cache_dir = tempfile.mkdtemp(prefix="cache_", dir=tmp)  # a fresh, empty disk cache
                        has_disk_cache = "perception_cache_dir" in (tree / f"{script}.py").read_text()
                        if has_disk_cache and args.disk_cache == "warm":
                            run_once(tree, script, args.iterations, cache_dir, seed=2)  # fills it; not timed
                        pose_dir = pose_dirs.get(which)
                        sps[script, which].append(run_once(tree, script, args.iterations, cache_dir, pose_dir=pose_dir))
                        print(f"round {r + 1} {script} {which}: {sps[script, which][-1]:.1f} SPS", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], capture_output=True)
    print(f"against {args.against}, {args.iterations} iterations per run, {args.rounds} round(s), disk caches "
          f"{args.disk_cache}, medians:")  # fmt: skip
    for script in args.scripts:
        o, n = float(np.median(sps[script, "old"])), float(np.median(sps[script, "new"]))
        print(f"{script}: old_sps={o:.1f} new_sps={n:.1f} ratio={n / o:.2f}")


if __name__ == "__main__":
    main()
