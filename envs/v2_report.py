"""Measurements behind MiniThor v2's choices (issue 29), written to results/minithor_v2/:

    python -m envs.v2_report start-steps --scenes FloorPlan1 FloorPlan2 FloorPlan3 FloorPlan4 --episodes 50
    python -m envs.v2_report reference --scenes all --episodes 20

start-steps: for each min_start_steps, the share of free-win starts (the target can be picked up from the start
cell) and the success of a uniformly random policy, on v2's evaluation episodes (layouts "eval", reset seeds
10**6 + k as the PPO scripts' final evaluation). reference: random and oracle on v2 per kitchen: success,
free-win share, attempts per success and wrong pickups per episode.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from envs.thor import ThorPickupEnv, resolve_scenes

OUT_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results", "minithor_v2")
EVAL_SEED_OFFSET = 10**6  # the PPO scripts' evaluation seeds


def cpu_model() -> str:
    with open("/proc/cpuinfo") as f:
        names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
    return names[0] if names else platform.processor()


def play_episodes(policy: str, scene: str, episodes: int, seed: int = 0, **env_kwargs) -> list[dict]:
    """Episodes of `policy` ("random" or "oracle") on reset seeds EVAL_SEED_OFFSET + k; the env's episode stats."""
    from results.reference_policies import play  # the reference policies' own episode loop

    env = ThorPickupEnv(scene=scene, backend="minithor", **env_kwargs)
    rng = np.random.default_rng(seed)
    stats = []
    for k in range(episodes):
        env.reset(seed=EVAL_SEED_OFFSET + k)
        stats.append(play(env, policy, rng)[0])
    env.close()
    return stats


def summary(stats: list[dict]) -> dict:
    """Success %, free-win starts %, mean start steps, attempts per success and wrong pickups per episode."""
    won = [s for s in stats if s["success"]]
    return dict(
        episodes=len(stats),
        success=100.0 * len(won) / len(stats),
        free_win_starts=100.0 * float(np.mean([s["start_steps"] == 0 for s in stats])),
        mean_start_steps=float(np.mean([s["start_steps"] for s in stats])),
        attempts_per_success=sum(s["interaction_attempts"] for s in stats) / len(won) if won else None,
        wrong_pickups_per_episode=float(np.mean([s["wrong_pickups"] for s in stats])),
    )


def start_steps_study(scenes, steps_list, episodes) -> dict:
    rows = {}
    for scene in scenes:
        for steps in steps_list:
            t0 = time.time()
            stats = play_episodes("random", scene, episodes, task="v2", layouts="eval", min_start_steps=steps)
            rows[f"{scene} {steps}"] = summary(stats) | dict(seconds=round(time.time() - t0, 1))
            print(scene, steps, rows[f"{scene} {steps}"], flush=True)
    return rows


def reference_study(scenes, episodes) -> dict:
    rows = {}
    for scene in scenes:
        for policy in ("random", "oracle"):
            t0 = time.time()
            stats = play_episodes(policy, scene, episodes, task="v2", layouts="eval")
            rows[f"{scene} {policy}"] = summary(stats) | dict(seconds=round(time.time() - t0, 1))
            print(scene, policy, rows[f"{scene} {policy}"], flush=True)
    return rows


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", choices=["start-steps", "reference"])
    p.add_argument("--scenes", nargs="+", default=["paper"], help="names or splits (envs.thor.resolve_scenes)")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--steps", type=int, nargs="+", default=[0, 2, 4, 6, 8], help="min_start_steps values")
    args = p.parse_args(argv)
    scenes = resolve_scenes(",".join(args.scenes), "minithor")
    t0 = time.time()
    if args.study == "start-steps":
        rows = start_steps_study(scenes, args.steps, args.episodes)
    else:
        rows = reference_study(scenes, args.episodes)
    os.makedirs(OUT_DIR, exist_ok=True)
    out = os.path.join(OUT_DIR, f"{args.study}.json")
    meta = dict(
        command="python -m envs.v2_report " + " ".join(sys.argv[1:] if argv is None else argv),
        cpu=cpu_model(),
        seconds=round(time.time() - t0, 1),
    )
    with open(out, "w") as f:
        json.dump(dict(meta=meta, rows=rows), f, indent=1)
    print(f"-> {out}")


if __name__ == "__main__":
    main()
