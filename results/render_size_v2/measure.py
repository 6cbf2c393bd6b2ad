"""Which frame size should MiniThor v2 render (issue 35, item 1)? For 128, 224, 256 and 300 px (AI2-THOR's default),
side by side on one machine:

    python -m results.render_size_v2.measure sizes              # object sizes over FloorPlan1-20's training layouts
    python -m results.render_size_v2.measure speed --old-tree /tmp/old   # MiniThor steps/s, this tree vs an older one
    python -m results.render_size_v2.measure sps                # both scripts' SPS, a short run each
    python -m results.render_size_v2.measure detector           # the committed v2 detector on fresh frames per size
    python -m results.render_size_v2.measure finetune --sizes 256 --hours 0.5   # the same short fine-tune per size

Each writes <what>.json here with the CPU and the commit (finetune: finetune_<size>.json; one size per process, so
two sizes can run side by side, one core each; rerun after an interruption: the data is kept and the training
resumes); README.md is the table and the choice. `--old-tree` is a checkout of the code before the compiled
renderer (git worktree add /tmp/old 1bed8f4~2), so both renderers run in one measurement, interleaved.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import run_utils
from envs import episodes, thor
from envs.machine import describe_machine
from envs.minithor import AGENT_Y, Controller

HERE = Path(__file__).resolve().parent
SIZES = (128, 224, 256, 300)
ALFWORLD_MIN_PIXELS = 100  # ALFWorld's Mask R-CNN training skips boxes under 100 px^2 (on 300^2 frames)
SMALL_PIXELS = 64  # a mask under this many pixels is a few pixels across


def machine():
    return dict(cpu=describe_machine(), git_commit=run_utils.git_state()[0], date=time.strftime("%Y-%m-%d"))


def agent_views(scene, rng, layouts_per_scene, poses_per_layout):
    """(spawn seed, TeleportFull pose) pairs: training layouts only, the agent's own poses (a reachable cell, a
    heading, a horizon of the task's)."""
    probe = Controller(scene=scene, width=32, height=32, minithorVersion="v2")
    layout = probe.scene["layout"]
    views = []
    for _ in range(layouts_per_scene):
        seed = episodes.spawn_seed("train", rng)
        for _ in range(poses_per_layout):
            x, z = layout[rng.integers(len(layout))]
            pose = dict(x=float(x), y=AGENT_Y, z=float(z), rotation=90 * int(rng.integers(4)),
                        horizon=float(thor.HORIZONS[rng.integers(len(thor.HORIZONS))]))  # fmt: skip
            views.append((seed, pose))
    return views


def object_sizes(sizes, scenes, layouts_per_scene, poses_per_layout, seed=0):
    """Per size, the instance-mask pixels of every pickupable object in frame (and of the target types in reach,
    the ones a pickup needs), over the same views at every size."""
    rng = np.random.default_rng(seed)
    views = {scene: agent_views(scene, rng, layouts_per_scene, poses_per_layout) for scene in scenes}
    out = {}
    for size in sizes:
        in_frame, targets_in_reach = [], []
        for scene, scene_views in views.items():
            c = Controller(scene=scene, width=size, height=size, renderInstanceSegmentation=True, minithorVersion="v2")
            for spawn_seed, pose in scene_views:
                c.step(action="InitialRandomSpawn", randomSeed=spawn_seed)
                event = c.step(action="TeleportFull", **pose)
                masks = event.instance_masks
                for o in event.metadata["objects"]:
                    if not o["pickupable"] or o["objectId"] not in masks:
                        continue
                    pixels = int(masks[o["objectId"]].sum())
                    in_frame.append(pixels)
                    if o["visible"] and o["objectType"] in thor.DEFAULT_TARGETS:
                        targets_in_reach.append(pixels)
        out[size] = dict(pickupable_in_frame=summary(in_frame, size), targets_in_reach=summary(targets_in_reach, size))
        print(size, json.dumps(out[size]))
    return dict(views=sum(len(v) for v in views.values()), scenes=list(scenes), sizes=out, **machine())


def summary(pixels, size):
    p = np.asarray(pixels)
    q25, q50, q75 = np.percentile(p, [25, 50, 75]) if len(p) else (np.nan,) * 3
    return dict(count=len(p), q25=float(q25), median=float(q50), q75=float(q75),
                share_under_64px=float((p < SMALL_PIXELS).mean()),
                share_at_least_100px=float((p >= ALFWORLD_MIN_PIXELS).mean()))  # fmt: skip


BENCH = """
import sys
from envs import minithor_tools
minithor_tools.benchmark(steps=int(sys.argv[1]), size=int(sys.argv[2]), version="v2")
"""


def renderer_speed(sizes, old_tree, steps, rounds):
    """MiniThor v2 steps/s (random actions with resets, RGB + instance segmentation, one thread), each size with
    this tree's renderer and, with old_tree, the older one's, interleaved in one measurement."""
    trees = {"new": str(HERE.parents[1])} | ({"old": str(Path(old_tree).resolve())} if old_tree else {})
    figures = {tree: {size: [] for size in sizes} for tree in trees}
    for _ in range(rounds):
        for size in sizes:
            for tree, path in trees.items():
                env = dict(os.environ, PYTHONPATH=path, OMP_NUM_THREADS="1")
                printed = subprocess.run([sys.executable, "-c", BENCH, str(steps), str(size)], cwd=path, env=env,
                                         capture_output=True, text=True, check=True).stdout  # fmt: skip
                cold, warm = re.search(r"(\d+) steps/s from a cold start, (\d+) steps/s", printed).groups()
                figures[tree][size].append(dict(cold=int(cold), warm=int(warm)))
                print(tree, size, cold, warm, flush=True)
    return dict(steps=steps, rounds=rounds, steps_per_s=figures, old_tree=old_tree, **machine())


def late_sps(run_dir, skip=0.5):
    """Steps per second over the run's last (1 - skip) of its iterations, from the wall times of its charts/SPS events:
    the first iterations pay the one-off pose answers of a kitchen at a new size, a long run does not."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run_dir), size_guidance={"scalars": 0}).Reload().Scalars("charts/SPS")
    first = events[int(len(events) * skip)]
    return (events[-1].step - first.step) / (events[-1].wall_time - first.wall_time)


def script_sps(sizes, steps, old_tree=None, scripts=("ppo_baseline", "ppo_perception"), rounds=1):
    """Both scripts' SPS at each render size over the second half of a run of `steps` (one thread, FloorPlan1, no
    evaluation); with old_tree, that checkout's scripts at their 128 px first (today's figure). rounds > 1: the whole
    set again, interleaved, each figure a list of one SPS per round (the machine's speed drifts between runs)."""
    trees = [("new", HERE.parents[1], size) for size in sizes]
    if old_tree:
        trees.insert(0, ("old", Path(old_tree).resolve(), 128))
    out = {}
    for _ in range(rounds):
        for tree, path, size in trees:
            env = dict(os.environ, PYTHONPATH=str(path))
            for script in scripts:
                size_flag = ["--render-size", str(size)] if tree == "new" else []
                with tempfile.TemporaryDirectory() as tmp:
                    cmd = [sys.executable, str(path / f"{script}.py"), "--scene", "FloorPlan1", *size_flag,
                           "--total-timesteps", str(steps), "--threads", "1", "--eval-interval", "0",
                           "--final-eval-episodes", "1", "--backend", "minithor"]  # fmt: skip
                    subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, check=True)
                    sps = round(late_sps(next(Path(tmp, "runs").glob("FloorPlan1__*"))), 1)
                figures = out.setdefault(tree, {}).setdefault(script, {})
                figures[size] = [*figures.get(size, []), sps] if rounds > 1 else sps
                print(tree, script, size, sps, flush=True)
    return dict(steps=steps, rounds=rounds, sps=out, old_tree=old_tree, **machine())


# the study's detector and SAM: v2's first ones (19 target types, trained at 128 px), v2's defaults when it ran
STUDY_WEIGHTS = ("yolov5nu_minithor_v2.pt", "sam_mini_minithor_v2.pt")


def fresh_frames(size, frames, scenes):
    """(images, masks, classes, min_pixels) of `frames` fresh frames at `size` of `scenes`' held-out layouts, the 19
    targets labelled, and the ground-truth size perception.evaluate ignores below at that size."""
    from perception import evaluate

    images, masks, classes, _ = evaluate.fresh_split(size, frames, scenes, classes="targets")
    return images, masks, classes, evaluate.ignored_min_pixels(size, size)


def detector_quality(sizes, frames):
    """The committed v2 detector and SAM (STUDY_WEIGHTS, trained on 128 px frames seen at 256) on fresh frames
    of FloorPlan1-4's held-out layouts rendered at each size, as perception.evaluate scores them (ground truth of
    fewer than 16 px at 128, the same share of larger frames, ignored): what a size gives before any fine-tune."""
    import torch

    from perception import evaluate
    from perception.weights import WEIGHTS_DIR
    from perception.yolo_sam import Perception

    torch.set_num_threads(1)
    yolo, sam = (str(WEIGHTS_DIR / name) for name in STUDY_WEIGHTS)
    p = Perception(yolo_weights=yolo, sam_checkpoint=sam, sam_type="mini", conf=0.001, runtime="torch")
    out = {}
    for size in sizes:
        images, masks, classes, min_pixels = fresh_frames(size, frames, "paper")
        r = evaluate.evaluate(p, images, masks, classes, min_pixels=min_pixels, recall_conf=0.05)
        out[size] = dict(r, min_pixels=min_pixels, recall_min_pixels=evaluate.recall_min_pixels(size, size))
        print(size, json.dumps(out[size]), flush=True)
    return dict(frames=frames, weights=[Path(yolo).name, Path(sam).name], quality=out, **machine())


FINETUNE_FRAMES = 3000  # rendered frames per size (80 % train, 20 % val), FloorPlan1-20's training layouts
# the fine-tunes are compared on held-out layouts of the design kitchens only (FloorPlan5-20: in neither table)
FINETUNE_TEST_SCENES = ",".join(f"FloorPlan{n}" for n in range(5, 21))


def finetune(size, hours, frames, test_frames, runs="runs/perception"):
    """The committed v2 detector fine-tuned for `hours` (one torch thread, no dataloader workers) on frames rendered
    at `size` and fed at that size (no upsampling), then scored, as `detector` scores, on fresh frames of
    FINETUNE_TEST_SCENES's held-out layouts (FloorPlan5-20) at that size, beside the committed detector before the
    fine-tune.
    Resumable: the data is kept under runs/, and an interrupted training goes on from its last.pt."""
    import torch

    from perception import dataset, evaluate
    from perception.weights import WEIGHTS_DIR
    from perception.yolo_sam import Perception

    torch.set_num_threads(1)
    yolo, sam = (str(WEIGHTS_DIR / name) for name in STUDY_WEIGHTS)
    data, name = Path(runs) / f"size_{size}", f"size_{size}"
    weights, last = Path(runs) / f"{name}.pt", Path(runs) / name / "weights" / "last.pt"
    if not (data / "data.yaml").exists():
        dataset.collect(dataset.Args(out=str(data), frames=frames, seed=7, size=size, classes="targets", pickups=False))
    start = time.time()
    if not weights.exists():
        argv = ["--data", str(data / "data.yaml"), "--model", yolo, "--imgsz", str(size), "--time", str(hours),
                "--threads", "1", "--workers", "0", "--project", runs, "--name", name, "--out", str(weights)]  # fmt: skip
        resume = ["--resume"] if last.exists() else []
        subprocess.run([sys.executable, "-m", "perception.train_yolo", *argv, *resume], check=True)
    scores = {}
    images, masks, classes, min_pixels = fresh_frames(size, test_frames, FINETUNE_TEST_SCENES)
    for label, detector in (("committed", yolo), ("fine-tuned", str(weights))):
        p = Perception(yolo_weights=detector, sam_checkpoint=sam, sam_type="mini", conf=0.001, runtime="torch")
        scores[label] = dict(evaluate.evaluate(p, images, masks, classes, min_pixels=min_pixels, recall_conf=0.05),
                             yolo_imgsz=p.yolo_imgsz)  # fmt: skip
        print(size, label, json.dumps(scores[label]), flush=True)
    return dict(size=size, hours=hours, train_frames=frames, test_frames=test_frames, test_scenes=FINETUNE_TEST_SCENES,
                min_pixels=min_pixels, weights=[Path(yolo).name, Path(sam).name], quality=scores,
                wall_s=round(time.time() - start), **machine())  # fmt: skip


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("sizes", "speed", "sps", "detector", "finetune"))
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    parser.add_argument("--old-tree", help="speed, sps: a checkout of the older code, measured beside this one")
    parser.add_argument("--steps", type=int, default=None, help="speed: benchmark steps; sps: steps per run")
    parser.add_argument(
        "--rounds", type=int, default=None, help="speed (default 2), sps (default 1): interleaved rounds"
    )
    parser.add_argument("--layouts", type=int, default=5, help="sizes: training layouts per kitchen")
    parser.add_argument("--poses", type=int, default=10, help="sizes: agent poses per layout")
    parser.add_argument("--scripts", nargs="+", default=["ppo_baseline", "ppo_perception"], help="sps: which")
    parser.add_argument("--frames", type=int, default=200, help="detector, finetune: test frames per size")
    parser.add_argument("--hours", type=float, default=0.5, help="finetune: training budget per size")
    parser.add_argument("--out", help="where to write the JSON (default: results/render_size_v2/<what>.json)")
    args = parser.parse_args(argv)
    for size in args.sizes:
        episodes.check_render_size(size)
    if args.what == "sizes":
        result = object_sizes(args.sizes, thor.SCENE_SPLITS["train"], args.layouts, args.poses)
    elif args.what == "speed":
        result = renderer_speed(args.sizes, args.old_tree, args.steps or 3000, args.rounds or 2)
    elif args.what == "sps":
        result = script_sps(args.sizes, args.steps or 12288, args.old_tree, args.scripts, args.rounds or 1)
    elif args.what == "finetune":
        if len(args.sizes) != 1:
            parser.error("finetune takes one --sizes value per process (run two processes for two sizes)")
        result = finetune(args.sizes[0], args.hours, FINETUNE_FRAMES, args.frames)
    else:
        result = detector_quality(args.sizes, args.frames)
    name = f"finetune_{args.sizes[0]}" if args.what == "finetune" else args.what
    path = Path(args.out or HERE / f"{name}.json")
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
