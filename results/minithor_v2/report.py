"""Measurements behind MiniThor v2's choices (issue 29), written to results/minithor_v2/:

    python -m results.minithor_v2.report start-steps --scenes FloorPlan1 FloorPlan2 FloorPlan3 FloorPlan4 --episodes 50
    python -m results.minithor_v2.report reference --scenes all --episodes 20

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

OUT_DIR = os.path.dirname(os.path.abspath(__file__))  # results/minithor_v2: the study this writes
EVAL_SEED_OFFSET = 10**6  # the PPO scripts' evaluation seeds


def cpu_model() -> str:
    with open("/proc/cpuinfo") as f:
        names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
    return names[0] if names else platform.processor()


def play_episodes(policy: str, scene: str, episodes: int, seed: int = 0, **env_kwargs) -> list[dict]:
    """Episodes of `policy` ("random" or "oracle") on reset seeds EVAL_SEED_OFFSET + k; the env's episode stats."""
    from results.tools.reference_policies import play  # the reference policies' own episode loop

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


MIN_MASK_PIXELS = 25  # an object counts where its mask has this many pixels at 128 x 128 (the same share of a larger
# frame: the detector targets' threshold)
VIEWS_PER_RESET = 6


def colour_samples(scene: str, task: str, layouts: str, resets: int, size: int | None = None, seed: int = 0):
    """(mean RGB of each pickupable object's instance mask, its type) over random views (a reachable cell, a
    heading, horizon 30) of `resets` episodes of one kitchen at the task's render size (or size): the colour-only
    classifier's data."""
    from envs.episodes import RENDER_SIZES, same_share
    from envs.thor import ground_truth

    size = size or RENDER_SIZES[task]
    min_pixels = same_share(MIN_MASK_PIXELS, size, size)

    env = ThorPickupEnv(scene=scene, backend="minithor", width=size, height=size, ground_truth=True, task=task,
                        layouts=layouts)  # fmt: skip
    rng = np.random.default_rng(seed)
    features, labels = [], []
    for k in range(resets):
        env.reset(seed=seed * 10**5 + k)
        cells = sorted(env.cells)
        for _ in range(VIEWS_PER_RESET):
            x, z = cells[rng.integers(len(cells))]
            event = env.controller.step(action="TeleportFull", x=x * env.grid_size, y=0.9009992, z=z * env.grid_size,
                                        rotation=dict(x=0, y=90 * int(rng.integers(4)), z=0), horizon=30, standing=True)  # fmt: skip
            objects = {o["objectId"]: o for o in event.metadata["objects"] if o["pickupable"]}
            gt = ground_truth(event, objects)
            for object_type, mask in zip(gt["types"], gt["masks"]):
                if mask.sum() >= min_pixels:
                    features.append(event.frame[mask].mean(0))
                    labels.append(object_type)
    env.close()
    return np.array(features, np.float32).reshape(-1, 3), labels


def nearest_neighbour_accuracy(train_x, train_y, test_x, test_y) -> float:
    """Share of test objects whose nearest training object (Euclidean, mean RGB) has their type."""
    d = ((test_x[:, None, :] - train_x[None, :, :]) ** 2).sum(-1)
    predicted = np.asarray(train_y)[d.argmin(1)]
    return float((predicted == np.asarray(test_y)).mean())


def colour_classifier(scenes, task: str, resets: int, size: int | None = None) -> dict:
    """The colour-only classifier: nearest neighbour on mean mask RGB, fitted on the training layouts of the
    kitchens and tested on their evaluation layouts (issue 29's target: <= 50 % on v2)."""
    train = [colour_samples(s, task, "train", resets, size, seed=1) for s in scenes]
    test = [colour_samples(s, task, "eval", resets, size, seed=2) for s in scenes]
    train_x, test_x = np.concatenate([x for x, _ in train]), np.concatenate([x for x, _ in test])
    train_y, test_y = sum((y for _, y in train), []), sum((y for _, y in test), [])
    chance = max(test_y.count(t) for t in set(test_y)) / len(test_y)  # always naming the commonest type
    accuracy = nearest_neighbour_accuracy(train_x, train_y, test_x, test_y)
    return dict(accuracy=100 * accuracy, majority_baseline=100 * chance, train_objects=len(train_y),
                test_objects=len(test_y), types=len(set(test_y)))  # fmt: skip


def env_speed(task: str, steps: int, scene: str = "FloorPlan1", size: int | None = None) -> float:
    """ThorPickupEnv steps per second of uniformly random actions at the scripts' frame size, resets included."""
    import cv2

    cv2.setNumThreads(1)
    env = ThorPickupEnv(scene=scene, backend="minithor", width=size, height=size, task=task)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        *_, terminated, truncated, _ = env.step(int(rng.integers(env.action_space.n)))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def start_steps_study(scenes, steps_list, episodes) -> dict:
    rows = {}
    for scene in scenes:
        for steps in steps_list:
            t0 = time.time()
            stats = play_episodes("random", scene, episodes, task="v2", layouts="eval", min_start_steps=steps)
            below = 100.0 * float(np.mean([s["start_steps"] < steps for s in stats]))  # a small kitchen's farthest
            rows[f"{scene} {steps}"] = summary(stats) | dict(starts_below_min=below, seconds=round(time.time() - t0, 1))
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


def _fmt(value, digits=1):
    return "-" if value is None else f"{value:.{digits}f}"


def tables() -> str:
    """Markdown tables of the studies' JSON files in OUT_DIR (for results/minithor_v2/README.md)."""
    out = []

    def load(name):
        path = os.path.join(OUT_DIR, f"{name}.json")
        return json.load(open(path)) if os.path.exists(path) else None

    steps = load("start-steps")
    if steps:
        by_n = {}
        for key, row in steps["rows"].items():
            by_n.setdefault(int(key.split()[1]), []).append(row)
        out += ["| min_start_steps | random success % | free-win starts % | mean start steps | episodes |",
                "|---|---|---|---|---|"]  # fmt: skip
        for n, rows in sorted(by_n.items()):
            k = sum(r["episodes"] for r in rows)
            mean = {
                f: sum(r[f] * r["episodes"] for r in rows) / k
                for f in ("success", "free_win_starts", "mean_start_steps")
            }
            out.append(
                f"| {n} | {mean['success']:.1f} | {mean['free_win_starts']:.1f} | {mean['mean_start_steps']:.2f} | {k} |"
            )
        out += ["", f"`{steps['meta']['command']}` ({steps['meta']['seconds']:.0f} s, {steps['meta']['cpu']})", ""]
    reference = load("reference")
    if reference:
        out += ["| kitchen | split | policy | success % | free-win starts % | attempts per success | wrong pickups per episode | episodes |",
                "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        from envs.thor import SCENE_SPLITS

        totals = {}
        for key, row in reference["rows"].items():
            scene, policy = key.split()
            split = "test" if scene in SCENE_SPLITS["test"] else "train"
            out.append(f"| {scene} | {split} | {policy} | {row['success']:.1f} | {row['free_win_starts']:.1f} | "
                       f"{_fmt(row['attempts_per_success'])} | {row['wrong_pickups_per_episode']:.2f} | {row['episodes']} |")  # fmt: skip
            totals.setdefault((split, policy), []).append(row)
        out += ["", "| split | policy | success % | attempts per success | wrong pickups per episode | kitchens |",
                "|---|---|---|---|---|---|"]  # fmt: skip
        for (split, policy), rows in sorted(totals.items()):
            won = sum(r["success"] * r["episodes"] / 100 for r in rows)
            attempts = sum((r["attempts_per_success"] or 0) * r["success"] * r["episodes"] / 100 for r in rows)
            k = sum(r["episodes"] for r in rows)
            out.append(f"| {split} | {policy} | {100 * won / k:.1f} | {_fmt(attempts / won if won else None)} | "
                       f"{sum(r['wrong_pickups_per_episode'] * r['episodes'] for r in rows) / k:.2f} | {len(rows)} |")  # fmt: skip
        out += [
            "",
            f"`{reference['meta']['command']}` ({reference['meta']['seconds']:.0f} s, {reference['meta']['cpu']})",
            "",
        ]
    return "\n".join(out)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", choices=["start-steps", "reference", "colour", "speed", "tables"])
    p.add_argument("--scenes", nargs="+", default=["paper"], help="names or splits (envs.thor.resolve_scenes)")
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--steps", type=int, nargs="+", default=[0, 2, 4, 6, 8], help="min_start_steps values")
    args = p.parse_args(argv)
    if args.study == "tables":
        print(tables())
        return
    scenes = resolve_scenes(",".join(args.scenes), "minithor")
    t0 = time.time()
    if args.study == "start-steps":
        rows = start_steps_study(scenes, args.steps, args.episodes)
    elif args.study == "speed":  # --episodes: thousands of steps per task, the two tasks one after the other
        rows = {}
        for task in ("v1", "v2", "v1", "v2"):  # twice each, so a drift of the machine shows
            rows.setdefault(task, []).append(round(env_speed(task, 1000 * args.episodes), 1))
            print(task, rows[task], flush=True)
    elif args.study == "colour":
        rows = {task: colour_classifier(scenes, task, args.episodes) for task in ("v1", "v2")}
        print(rows)
    else:
        rows = reference_study(scenes, args.episodes)
    os.makedirs(OUT_DIR, exist_ok=True)
    out = os.path.join(OUT_DIR, f"{args.study}.json")
    meta = dict(
        command="python -m results.minithor_v2.report " + " ".join(sys.argv[1:] if argv is None else argv),
        cpu=cpu_model(),
        seconds=round(time.time() - t0, 1),
    )
    with open(out, "w") as f:
        json.dump(dict(meta=meta, rows=rows), f, indent=1)
    print(f"-> {out}")


if __name__ == "__main__":
    main()
