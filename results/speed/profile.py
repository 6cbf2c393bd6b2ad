"""Where an iteration's time goes (issue 30, item 1): both agents at their defaults (8 envs x 128 steps) on MiniThor v2
FloorPlan1, one torch thread, read back from each run's own perf/ tags.

    python -m envs.minithor_tools --fill-pose-store FloorPlan1 --size 256 --task v2   # first: the env's pose answers
    python -m results.speed.profile --iterations 8 --out results/speed/profile_<commit>_<cpu>.md

Per iteration, after the first SKIP iterations (start-up, first allocations): the env's steps, the policy's forward
passes, the PPO update, and for perception the three stages of Perception.encode (detect: YOLO with the cache
lookups; segment: SAM; encode: the channels), each in ms and as a share of the iteration's wall time (from the
TensorBoard wall times of charts/SPS); "rest" is everything else (buffers, GAE, the frame-equality checks, logging).
The perception caches start empty (a disk cache of its own), as a first run's do, so their hit rates are what a run
gets from repeated frames in its own rollouts. The ceiling is the SPS with the three perception stages at zero cost.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from envs import machine, pose_store  # noqa: E402

NUM_ENVS, NUM_STEPS = 8, 128  # the scripts' defaults
SKIP = 2  # iterations left out at the start
STAGES = ("detect", "segment", "encode")
CACHES = ("perception_reused", "perception_cache_hit_rate", "perception_disk_hit_rate", "perception_computed")


def run(script, iterations, workdir, extra=()):
    """The script for `iterations` iterations in workdir (no periodic evaluation, a 1-episode final one)."""
    cmd = [sys.executable, str(ROOT / script), "--backend", "minithor", "--task", "v2", "--scene", "FloorPlan1",
           "--threads", "1", "--total-timesteps", str(iterations * NUM_ENVS * NUM_STEPS), "--eval-interval", "0",
           "--final-eval-episodes", "1", *extra]  # fmt: skip
    # an empty detection cache of its own, but MiniThor's filled pose answers (else the env's time would include
    # computing them: issue 38)
    env = dict(os.environ, OMP_NUM_THREADS="1", THOR_PICKUP_CACHE=str(Path(workdir) / "cache"), PYTHONPATH=str(ROOT),
               **pose_store.same_store_env())  # fmt: skip
    result = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True)
    if result.returncode:
        raise SystemExit(f"{script} failed:\n{result.stderr[-3000:]}")
    (run_dir,) = (Path(workdir) / "runs").iterdir()
    return run_dir


def profile(run_dir):
    """dict: per-iteration ms of each part, the iteration's wall ms, SPS, and the caches' rates (means over the
    iterations after SKIP)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    tags = set(acc.Tags()["scalars"])

    def values(tag):
        return np.array([e.value for e in acc.Scalars(tag)][SKIP:], float)

    walls = np.array([e.wall_time for e in acc.Scalars("charts/SPS")])
    iteration_ms = 1000 * np.diff(walls)[SKIP - 1 :]
    parts = dict(
        env=NUM_STEPS * values("perf/env_step_ms"),
        forward=NUM_STEPS * values("perf/forward_ms"),
        update=values("perf/update_ms"),
    )
    for stage in STAGES:
        if f"perf/perception_{stage}_ms" in tags:
            parts[stage] = values(f"perf/perception_{stage}_ms")
    n = min(len(iteration_ms), *(len(v) for v in parts.values()))
    out = {k: float(v[:n].mean()) for k, v in parts.items()}
    out["iteration"] = float(iteration_ms[:n].mean())
    out["rest"] = out["iteration"] - sum(out[k] for k in parts)
    out["sps"] = NUM_ENVS * NUM_STEPS / out["iteration"] * 1000
    perception = sum(out.get(stage, 0.0) for stage in STAGES)
    out["ceiling_sps"] = NUM_ENVS * NUM_STEPS / (out["iteration"] - perception) * 1000
    out.update({k: float(values(f"perf/{k}").mean()) for k in CACHES if f"perf/{k}" in tags})
    out["iterations"] = n
    metrics = json.loads((Path(run_dir) / "eval.json").read_text())
    out["label"] = f"{metrics['precision']}" + (
        f", {metrics['perception_runtime']}" if "perception_runtime" in metrics else ""
    )
    return out


def table(profiles):
    parts = ("env", "detect", "segment", "encode", "forward", "update", "rest")
    names = [f"{name} ({p['label']})" for name, p in profiles.items()]
    lines = ["| part (ms per iteration of 1,024 steps) | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(profiles)]  # fmt: skip
    for part in parts:
        cells = [
            f"{p[part]:.0f} ({100 * p[part] / p['iteration']:.0f} %)" if part in p else "-" for p in profiles.values()
        ]
        lines.append(f"| {part} | " + " | ".join(cells) + " |")
    lines.append("| **iteration** | " + " | ".join(f"**{p['iteration']:.0f}**" for p in profiles.values()) + " |")
    lines.append("| SPS | " + " | ".join(f"{p['sps']:.0f}" for p in profiles.values()) + " |")
    lines.append("| SPS if perception cost nothing | " + " | ".join(
        f"{p['ceiling_sps']:.0f}" for p in profiles.values()) + " |")  # fmt: skip
    for key in CACHES:
        cells = [f"{100 * p[key]:.1f} %" if key in p else "-" for p in profiles.values()]
        lines.append(f"| {key.replace('perception_', '')} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iterations", type=int, default=8)
    p.add_argument("--out", help="also write the table (markdown) here")
    p.add_argument("--perception-args", default="", help="extra flags of ppo_perception.py, e.g. '--yolo-weights X'")
    args = p.parse_args()
    if args.iterations <= SKIP:
        raise SystemExit(f"--iterations must be > {SKIP} (the first {SKIP} are start-up)")
    profiles = {}
    for script, extra in (("ppo_baseline.py", []), ("ppo_perception.py", args.perception_args.split())):
        with tempfile.TemporaryDirectory() as workdir:
            profiles[script.removesuffix(".py")] = profile(run(script, args.iterations, workdir, extra))
    head = (f"CPU: {machine.describe_machine()}; MiniThor v2 FloorPlan1, {NUM_ENVS} envs x {NUM_STEPS} steps, one "
            f"torch thread (precision, runtime: as each run chose them); means over iterations {SKIP + 1}-{args.iterations}")  # fmt: skip
    text = head + "\n\n" + table(profiles) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text)
