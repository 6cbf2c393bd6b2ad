# Collects a detector/segmenter dataset from the env's ground truth (YOLO-format images/labels + masks + data.yaml).
# Usage and the dataset behind the committed weights: README.md, section "Perception".
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import tyro

from perception.boxes import boxes_from_masks
from perception.vocabulary import TARGETS, VOCABULARY

CLASS_LISTS = dict(vocabulary=VOCABULARY, targets=TARGETS)  # --classes: the whole vocabulary, or v1/v2's 19 targets
# the random walk's action probabilities (envs.thor.ACTIONS order): mostly moves and turns, now and then a look up or
# down, a PickupObject (the held object then shows in the frames, as the agents see it) and a drop; without pickups
# (--no-pickups, the datasets before the vocabulary) the objects stay in place
ACTION_PROBABILITIES = dict(pickups=(0.46, 0.2, 0.2, 0.05, 0.05, 0.03, 0.01), none=(0.5, 0.2, 0.2, 0.05, 0.05))


def yolo_label_lines(types, masks, classes=VOCABULARY, min_pixels=4):
    """YOLO label lines "cls cx cy w h" (normalised, 6 decimals) for the objects of `classes` with >= min_pixels
    pixels; boxes are the masks' pixel-edge extents."""
    masks = np.asarray(masks, bool)
    H, W = masks.shape[1:] if masks.ndim == 3 else (1, 1)
    lines = []
    for t, m, (x1, y1, x2, y2) in zip(types, masks, boxes_from_masks(masks)):
        if t not in classes or m.sum() < min_pixels:
            continue
        lines.append(
            f"{classes.index(t)} {(x1 + x2) / 2 / W:.6f} {(y1 + y2) / 2 / H:.6f} "
            f"{(x2 - x1) / W:.6f} {(y2 - y1) / H:.6f}"
        )
    return lines


def write_sample(root, split, name, frame, gt, classes=VOCABULARY, min_pixels=4):
    """images/<split>/<name>.png (RGB), labels/<split>/<name>.txt, masks/<split>/<name>.npz (masks of the kept
    objects, their class ids) under root."""
    import cv2

    root = Path(root)
    for sub in ("images", "labels", "masks"):
        (root / sub / split).mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(root / "images" / split / f"{name}.png"), np.ascontiguousarray(frame[..., ::-1]))
    lines = yolo_label_lines(gt["types"], gt["masks"], classes, min_pixels)
    (root / "labels" / split / f"{name}.txt").write_text("".join(line + "\n" for line in lines))
    keep = [i for i, t in enumerate(gt["types"]) if t in classes and np.asarray(gt["masks"][i]).sum() >= min_pixels]
    masks = np.asarray(gt["masks"], bool)[keep] if keep else np.zeros((0,) + frame.shape[:2], bool)
    np.savez_compressed(
        root / "masks" / split / f"{name}.npz",
        masks=np.packbits(masks, axis=-1),
        cls=np.array([classes.index(gt["types"][i]) for i in keep], np.int64),
        shape=np.array(masks.shape),
    )
    return lines


def load_masks(path):
    z = np.load(path)
    shape = tuple(z["shape"])
    return np.unpackbits(z["masks"], axis=-1, count=shape[2]).astype(bool).reshape(shape), z["cls"]


def write_data_yaml(root, classes=VOCABULARY):
    root = Path(root).resolve()
    names = "".join(f"  {i}: {c}\n" for i, c in enumerate(classes))
    (root / "data.yaml").write_text(f"path: {root}\ntrain: images/train\nval: images/val\nnames:\n{names}")
    return root / "data.yaml"


@dataclass
class Args:
    out: str = "runs/perception/minithor_data"
    """output folder (under runs/, not committed)"""
    frames: int = 1500
    """frames in total (train + val)"""
    val_fraction: float = 0.2
    """share of frames written to the val split; val frames come from their own episodes (seed offset)"""
    scenes: str = "train"
    """kitchens visited in turn: names, a comma list or a split (train = FloorPlan1-20; test = FloorPlan21-25, for a
    test set only: --val-fraction 1 --layouts eval)"""
    task: str = "v2"
    """the MiniThor task version whose look and layouts the frames have (v1: the committed weights' data)"""
    layouts: str = "train"
    """object layouts: train (0-19: the detector's train and val frames), eval (20-24: its test frames, held out
    like the agents' evaluation), all (v1)"""
    backend: str = "minithor"
    """env backend: minithor | thor | auto"""
    size: Optional[int] = None
    """frame width and height (default: the task's render size, v2 256, v1 128)"""
    seed: int = 0
    """seed of the episodes and random actions"""
    every: int = 2
    """keep one frame in `every` steps (consecutive frames are near duplicates)"""
    episode_steps: int = 40
    """random-action steps per episode before a reset (new object placement and start pose)"""
    min_pixels: int = 4
    """objects with fewer visible pixels get no label"""
    pickups: bool = True
    """the random walk also picks up and drops objects (so held objects show), as the agents do"""
    classes: str = "vocabulary"
    """the labelled types: vocabulary (perception/vocabulary.py, 35 types) or targets (the 19 target types)"""


def collect(args):
    from envs.thor import SCENE_SPLITS, ThorPickupEnv, resolve_backend, resolve_scenes

    if args.classes not in CLASS_LISTS:
        raise SystemExit(f"--classes {args.classes}: choose one of {', '.join(CLASS_LISTS)}")
    classes = CLASS_LISTS[args.classes]
    walk = ACTION_PROBABILITIES["pickups" if args.pickups else "none"]
    backend = resolve_backend(args.backend)
    scenes = resolve_scenes(args.scenes, backend)
    n_val = int(round(args.frames * args.val_fraction))
    held_out = sorted(set(scenes) & set(SCENE_SPLITS["test"]))
    if held_out and (n_val < args.frames or args.layouts != "eval"):
        raise SystemExit(f"{', '.join(held_out)}: the test split, never trained on; use it for a test set only "
                         "(--val-fraction 1 --layouts eval)")  # fmt: skip
    rng = np.random.default_rng(args.seed)
    counts = dict(train=0, val=0)
    boxes = 0
    for split, n, seed0 in (("train", args.frames - n_val, args.seed), ("val", n_val, args.seed + 10_000)):
        envs = {
            s: ThorPickupEnv(
                scene=s,
                backend=backend,
                width=args.size,  # None: the task's
                height=args.size,
                max_episode_steps=args.episode_steps,
                ground_truth=True,
                task=args.task,
                layouts=args.layouts,
            )
            for s in scenes
        }
        episode = 0
        while counts[split] < n:
            scene = scenes[episode % len(scenes)]
            env = envs[scene]
            obs, info = env.reset(seed=seed0 + episode)
            episode += 1
            last = None
            for step in range(args.episode_steps):
                # a blocked move repeats the frame exactly: keep one copy
                if step % args.every == 0 and counts[split] < n and not np.array_equal(obs["rgb"], last):
                    last = obs["rgb"].copy()
                    name = f"{scene}_{seed0 + episode - 1:05d}_{step:03d}"
                    boxes += len(write_sample(args.out, split, name, obs["rgb"], info["gt"], classes, args.min_pixels))
                    counts[split] += 1
                a = int(rng.choice(len(walk), p=walk))
                obs, _, terminated, truncated, info = env.step(a)
                if terminated or truncated:
                    break
        for env in envs.values():
            env.close()
    path = write_data_yaml(args.out, classes)
    recipe = dict(vars(args), frames_written=counts, boxes=boxes, action_probabilities=walk)
    (Path(args.out) / "recipe.json").write_text(json.dumps(recipe, indent=2))  # how the frames were drawn
    print(f"wrote {counts['train']} train + {counts['val']} val frames, {boxes} boxes, {path}")
    return path


if __name__ == "__main__":
    collect(tyro.cli(Args))
