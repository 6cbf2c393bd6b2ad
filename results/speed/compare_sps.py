"""ppo_perception vs ppo_baseline training speed, measured back to back on the same machine (issue 4, Performance).

    nice -n 5 python -m results.speed.compare_sps            # defaults below; extra flags go to both scripts
    python -m results.speed.compare_sps --total-timesteps 8192 -- --scene FloorPlan2
    python -m results.speed.compare_sps --perception-flags "--precision bf16"   # flags for ppo_perception alone

Both scripts run as subprocesses on MiniThor with the same budget, seed, scene and OMP_NUM_THREADS=1, each in its
own temporary directory; charts/SPS is read from each run's event file and averaged over the iterations after the
first (the first carries start-up: imports, model loading, first resets). Last line:
`baseline_sps=<x> perception_sps=<y> ratio=<y/x>`. The machine may be shared: the load average is printed too.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from results.tools.aggregate import read_scalars

ROOT = Path(__file__).resolve().parents[2]


def run_sps(script, flags):
    """Run one script with flags; return (its charts/SPS values after the first iteration, perf/* means)."""
    with tempfile.TemporaryDirectory(prefix="compare_sps_") as cwd:
        env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
        result = subprocess.run(
            [sys.executable, str(ROOT / script), *flags], cwd=cwd, env=env, capture_output=True, text=True
        )
        if result.returncode != 0:
            sys.exit(f"{script} failed ({result.returncode}):\n{result.stdout[-2000:]}{result.stderr[-2000:]}")
        (run_dir,) = (Path(cwd) / "runs").iterdir()
        scalars = read_scalars(str(run_dir))
        sps = [v for _, v in sorted(zip(*scalars["charts/SPS"][:2]))]
        perf = {tag: float(np.mean(values)) for tag, (_, values, _) in scalars.items() if tag.startswith("perf/")}
    return sps, perf


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--total-timesteps", type=int, default=4096)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--num-steps", type=int, default=128)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--scene", default="FloorPlan1")
    p.add_argument("--perception-flags", default="", help="flags for ppo_perception only, e.g. '--precision bf16'")
    p.add_argument("extra", nargs="*", help="further flags for both scripts (after --)")
    args = p.parse_args(argv)
    flags = ["--backend", "minithor", "--scene", args.scene, "--seed", str(args.seed), "--total-timesteps",
             str(args.total_timesteps), "--num-envs", str(args.num_envs), "--num-steps", str(args.num_steps),
             "--eval-interval", "0", "--final-eval-episodes", "1",
             *args.extra]  # fmt: skip
    print("flags:", " ".join(flags))
    means = {}
    for name in ("ppo_baseline", "ppo_perception"):
        load = os.getloadavg()[0]
        sps, perf = run_sps(f"{name}.py", flags + (args.perception_flags.split() if name == "ppo_perception" else []))
        if len(sps) < 2:
            sys.exit(f"{name}: need >= 2 iterations to drop the first, got {len(sps)} (raise --total-timesteps)")
        means[name] = float(np.mean(sps[1:]))
        print(
            f"{name}: SPS per iteration {[int(s) for s in sps]}, mean after the first {means[name]:.1f}; "
            f"load average before {load:.2f}; " + ", ".join(f"{k} {v:.1f}" for k, v in sorted(perf.items()))
        )
    x, y = means["ppo_baseline"], means["ppo_perception"]
    print(f"baseline_sps={x:.1f} perception_sps={y:.1f} ratio={y / x:.3f}")


if __name__ == "__main__":
    main()
