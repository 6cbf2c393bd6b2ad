"""What makes a kitchen hard, on exactly the agents' evaluation episodes: distances, clutter and the oracle's effort.

    python -m results.tools.scene_difficulty        # every scene, 100 episodes, -> results/table1_v1/scene_difficulty.md
    python -m results.tools.scene_difficulty --scenes FloorPlan1 --episodes 20 --out -

Per scene, over the episodes reset with seeds 10**6 + k (those of the agents' final evaluation and of
results/tools/reference_policies.py): the reachable cells; the start's distance to the nearest pose from which the
target can be picked up (grid steps of 0.25 m); how often the target is visible at the start; the oracle's episode
length and how often it must first clear an object that stands nearer than the target (the env's PickupObject takes the
nearest visible pickupable object, so a cluttered target needs pick up, turn, drop, turn back); the oracle's success;
which target types the episodes draw. Nothing here trains: it reads the simulator's privileged state.
"""

from __future__ import annotations

import argparse
import collections
import sys

import numpy as np

from envs.oracle import ACTION_INDEX, oracle_actions
from envs.thor import ThorPickupEnv, resolve_backend, scene_list
from results.tools.reference_policies import EVAL_SEED_OFFSET, play


def episode_facts(env, k: int, rng) -> dict:
    """Reset env to evaluation episode k, read its start, play the oracle; one dict of facts."""
    env.reset(seed=EVAL_SEED_OFFSET + k)
    meta = env.event.metadata
    start_steps = round(env.distance_m / env.grid_size)
    visible = any(o["visible"] and o["objectType"] == env.target_type for o in meta["objects"])
    planned = collections.Counter()

    def watched(plan):  # the oracle's own actions; once its plan runs out, play() takes uniform ones
        for action in plan:
            planned[action] += 1
            yield action

    ep, _ = play(env, "oracle", rng, watched(oracle_actions(env)))
    pickups = planned[ACTION_INDEX["PickupObject"]]
    return dict(target=env.target_type, start_steps=start_steps, visible_at_start=visible, cleared=pickups > 1,
                oracle_length=ep["length"], oracle_success=ep["success"])  # fmt: skip


def scene_row(scene: str, backend: str, episodes: int) -> dict:
    env = ThorPickupEnv(scene=scene, backend=backend)
    rng = np.random.default_rng(0)
    facts = [episode_facts(env, k, rng) for k in range(episodes)]
    cells = len(env.cells)
    env.close()
    targets = collections.Counter(f["target"] for f in facts)
    won = [f for f in facts if f["oracle_success"]]
    return dict(
        scene=scene,
        cells=cells,
        start_steps=float(np.mean([f["start_steps"] for f in facts])),
        far=100.0 * np.mean([f["start_steps"] >= 20 for f in facts]),
        visible=100.0 * np.mean([f["visible_at_start"] for f in facts]),
        cleared=100.0 * np.mean([f["cleared"] for f in facts]),
        oracle_length=float(np.mean([f["oracle_length"] for f in won])) if won else float("nan"),
        oracle_success=100.0 * len(won) / len(facts),
        targets=", ".join(f"{t} {n}" for t, n in targets.most_common()),
        episodes=episodes,
    )


def table(rows: list[dict]) -> str:
    lines = [
        "| Scene | reachable cells | start distance (steps) | start >= 20 steps (%) | target `visible` at start (in view, <= 1.5 m) (%) | "
        "oracle must clear clutter (%) | oracle length (steps, successes) | oracle success (%) | target types (episodes) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['cells']} | {r['start_steps']:.1f} | {r['far']:.0f} | {r['visible']:.0f} | "
            f"{r['cleared']:.0f} | {r['oracle_length']:.1f} | {r['oracle_success']:.0f} | {r['targets']} |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenes", nargs="+", help="default: every scene of the backend (envs.thor.scene_list)")
    p.add_argument("--episodes", type=int, default=100, help="evaluation episodes per scene (seeds 10**6 + k)")
    p.add_argument("--backend", default="minithor", choices=["auto", "thor", "minithor"])
    p.add_argument("--out", default="results/table1_v1/scene_difficulty.md", help="markdown file, or - for stdout")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    backend = resolve_backend(args.backend)
    rows = [scene_row(scene, backend, args.episodes) for scene in args.scenes or scene_list(backend)]
    command = "python -m results.tools.scene_difficulty " + " ".join(argv if argv is not None else sys.argv[1:])
    text = (
        f"# Scene difficulty\n\n`{command.strip()}` ({backend}, {args.episodes} evaluation episodes per scene, "
        "reset seeds 10^6 + k, 128x128, 200-step episodes).\n\n" + table(rows) + "\n"
    )
    if args.out == "-":
        print(text)
    else:
        with open(args.out, "w") as f:
            f.write(text)
        print(text)


if __name__ == "__main__":
    main()
