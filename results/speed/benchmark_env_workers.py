"""Does stepping the envs in worker processes pay on this machine? The learning issue's lever "AsyncVectorEnv where it
helps", measured: the scripts' 8 MiniThor envs (FloorPlan1, 128x128, random actions) stepped three ways, in turns.

    python -m results.speed.benchmark_env_workers           # 3 rounds of 512 vector steps per mode, after a warm-up
    python -m results.speed.benchmark_env_workers --rounds 5 --steps 1024

- sync: gymnasium's SyncVectorEnv in this process, what the scripts use;
- async: gymnasium's AsyncVectorEnv, one process per env (8 processes on the machine's cores);
- groups: one SyncVectorEnv of 8 / W envs in each of W worker processes (--groups W, default 2), actions and results
  over a pipe: one process per core.

Each mode first steps --warmup vector steps (MiniThor's per-process render and pose caches fill), then --rounds
timed rounds. For the sync mode it also counts the GetInteractablePoses answers MiniThor had to compute (cache
misses: a reset needs them) in the timed rounds. The output names the CPU and whether it has AMX; its last line per
mode is `<mode>: ms_per_vector_step=` with the median over rounds.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

import gymnasium as gym
import numpy as np

from envs import machine, minithor
from envs.thor import make_env

SAME_STEP = gym.vector.AutoresetMode.SAME_STEP


def _group_worker(conn, env_fns):
    envs = gym.vector.SyncVectorEnv(env_fns, autoreset_mode=SAME_STEP)
    while True:
        command, arg = conn.recv()
        if command == "step":
            conn.send(envs.step(arg)[2:4])  # terminated, truncated: the frames stay in the worker, as a lower bound
        elif command == "reset":
            envs.reset(seed=arg)
            conn.send(None)
        else:
            envs.close()
            return


class GroupedEnvs:
    """num_envs envs split over `groups` worker processes, each a SyncVectorEnv; step() returns when all have."""

    def __init__(self, env_fns, groups):
        ctx = mp.get_context("fork")
        self.bounds = np.linspace(0, len(env_fns), groups + 1).astype(int)
        self.conns, self.procs = [], []
        for a, b in zip(self.bounds[:-1], self.bounds[1:]):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_group_worker, args=(child, env_fns[a:b]), daemon=True)
            proc.start()
            self.conns.append(parent)
            self.procs.append(proc)

    def _all(self, command, args):
        for conn, arg in zip(self.conns, args):
            conn.send((command, arg))
        return [conn.recv() for conn in self.conns]

    def reset(self, seed):
        self._all("reset", [[seed + i for i in range(a, b)] for a, b in zip(self.bounds[:-1], self.bounds[1:])])

    def step(self, actions):
        self._all("step", [actions[a:b] for a, b in zip(self.bounds[:-1], self.bounds[1:])])

    def close(self):
        for conn in self.conns:
            conn.send(("close", None))
        for proc in self.procs:
            proc.join(timeout=10)


def make_envs(mode, num_envs, groups, size):
    env_fns = [make_env("FloorPlan1", "minithor", 1, i, width=size, height=size) for i in range(num_envs)]
    if mode == "sync":
        return gym.vector.SyncVectorEnv(env_fns, autoreset_mode=SAME_STEP)
    if mode == "async":
        return gym.vector.AsyncVectorEnv(env_fns, autoreset_mode=SAME_STEP, context="fork")
    return GroupedEnvs(env_fns, groups)


def ms_per_step(envs, rng, steps, num_envs):
    start = time.perf_counter()
    for _ in range(steps):
        envs.step(rng.integers(7, size=num_envs))
    return 1000.0 * (time.perf_counter() - start) / steps


def count_pose_misses() -> list:
    """Wrap MiniThor's GetInteractablePoses computation (what runs on a cache miss) with a counter, in this process
    and the ones forked after; returns the counter, [calls, seconds]."""
    counter = [0, 0.0]
    compute = minithor.Controller._interactable_poses

    def counted(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return compute(self, *args, **kwargs)
        finally:
            counter[0] += 1
            counter[1] += time.perf_counter() - start

    minithor.Controller._interactable_poses = counted
    return counter


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--groups", type=int, default=2, help="worker processes of the groups mode")
    p.add_argument("--size", type=int, default=128, help="render size (the scripts' default)")
    p.add_argument("--warmup", type=int, default=1024, help="untimed vector steps per mode first")
    p.add_argument("--steps", type=int, default=512, help="vector steps per timed round")
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args(argv)
    if not 1 <= args.groups <= args.num_envs:
        p.error(f"--groups must be in 1..{args.num_envs}, got {args.groups}")
    print(f"CPU: {machine.describe_machine()}; load average before: {os.getloadavg()[0]:.2f}; {args.num_envs} envs "
          f"{args.size}x{args.size}, warm-up {args.warmup} vector steps, rounds of {args.steps}")  # fmt: skip
    modes = ("sync", "async", "groups")
    misses = count_pose_misses()
    envs = {m: make_envs(m, args.num_envs, args.groups, args.size) for m in modes}
    rngs = {m: np.random.default_rng(0) for m in modes}
    times = {m: [] for m in modes}
    for m in modes:
        envs[m].reset(seed=1)
        ms_per_step(envs[m], rngs[m], args.warmup, args.num_envs)
    timed_misses = [0, 0.0]
    for r in range(args.rounds):  # in turns, so a slow spell of a shared machine hits every mode
        for m in modes:
            before = list(misses)
            times[m].append(ms_per_step(envs[m], rngs[m], args.steps, args.num_envs))
            if m == "sync":  # the other modes' envs count in their own processes
                timed_misses = [timed_misses[i] + misses[i] - before[i] for i in range(2)]
            print(f"round {r + 1} {m}: {times[m][-1]:.2f} ms per vector step", flush=True)
    sync_ms = sum(times["sync"]) * args.steps
    print(f"sync: {timed_misses[0]} GetInteractablePoses misses in {args.rounds * args.steps * args.num_envs} env steps, "
          f"{1000 * timed_misses[1]:.0f} of {sync_ms:.0f} ms")  # fmt: skip
    for m in modes:
        envs[m].close()
    for m in modes:
        label = f"{m} ({args.groups} processes)" if m == "groups" else m
        print(f"{label}: ms_per_vector_step={np.median(times[m]):.2f}")


if __name__ == "__main__":
    main()
