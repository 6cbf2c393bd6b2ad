"""One run with both cores, or two runs with one core each? The sweep's layout, measured on this machine.

    python -m results.speed.benchmark_threads                       # both scripts, 16 iterations per run
    python -m results.speed.benchmark_threads --scripts ppo_baseline --iterations 8

Per script (MiniThor, FloorPlan1, defaults otherwise, as `results.speed.benchmark_speed` runs them): one run with
`--threads 2` alone, then two runs with `--threads 1` at the same time (seeds 1 and 2, each with its own empty
perception disk cache). Each run's speed is its steady state (`benchmark_speed.steady_sps`); the pair's throughput is
the sum of its two runs'. The output names the CPU and whether it has AMX; the last line per script is
`<script>: one_run_2_threads_sps=<x> two_runs_1_thread_sps=<y> ratio=<y/x>`.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor

from envs import machine
from results.speed.benchmark_speed import ROOT, SCRIPTS, run_once


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--iterations", type=int, default=16, help="PPO iterations (x 1024 steps) per run")
    p.add_argument("--scripts", nargs="+", default=list(SCRIPTS), choices=SCRIPTS)
    p.add_argument("--extra", default="", help="further flags for every run, e.g. '--num-envs 4'")
    args = p.parse_args(argv)
    if args.iterations < 4:
        p.error(f"--iterations must be >= 4 (the first two are start-up), got {args.iterations}")
    print(
        f"CPU: {machine.describe_machine()}; load average before: {os.getloadavg()[0]:.2f}; {args.iterations} iterations"
    )
    with tempfile.TemporaryDirectory(prefix="benchmark_threads_") as tmp:
        results, extra = {}, args.extra.split()
        for script in args.scripts:
            one = run_once(ROOT, script, args.iterations, tempfile.mkdtemp(dir=tmp), 1, ["--threads", "2", *extra])
            print(f"{script} alone, --threads 2: {one:.1f} SPS", flush=True)
            with ThreadPoolExecutor(2) as pool:  # two subprocesses at once
                pair = list(pool.map(lambda seed: run_once(ROOT, script, args.iterations, tempfile.mkdtemp(dir=tmp),
                                                           seed, ["--threads", "1", *extra]), (1, 2)))  # fmt: skip
            print(f"{script} two at once, --threads 1: {pair[0]:.1f} + {pair[1]:.1f} SPS", flush=True)
            results[script] = one, sum(pair)
    for script, (one, two) in results.items():
        print(f"{script}: one_run_2_threads_sps={one:.1f} two_runs_1_thread_sps={two:.1f} ratio={two / one:.2f}")


if __name__ == "__main__":
    main()
