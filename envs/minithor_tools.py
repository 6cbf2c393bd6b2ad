"""MiniThor's tools, beside the simulator (envs/minithor/): pictures of each scene, a speed benchmark, and the
pose-answer file filled ahead of a sweep.

    python -m envs.minithor_tools --pictures docs/images/scenes   # a first-person view and a map per scene
    OMP_NUM_THREADS=1 python -m envs.minithor_tools --benchmark [--steps 10000]   # steps/s of random actions
    python -m envs.minithor_tools --fill-pose-store FloorPlan1 FloorPlan2   # every answer a reset can ask for

`python -m envs.minithor ...` forwards here, so the older command keeps working. envs/scenes/README.md shows the
pictures.
"""

import argparse
import math
import os
import time

import cv2
import numpy as np

from envs import episodes, minithor
from envs.catalog import available_scenes
from envs.minithor import AGENT_Y, CELL, DEFAULT_OBJECT, OBJECTS, RECEPTACLES, Controller


def top_down_map(controller, scale=80):
    """A map of the scene seen from above (x right, z up): reachable cells, counters, receptacles, objects, agent."""
    scene = controller.scene
    (x0, z0), (x1, z1) = scene["lo"], scene["hi"]
    w, h = int((x1 - x0) * scale), int((z1 - z0) * scale)
    img = np.full((h, w, 3), 60, np.uint8)

    def px(x, z):
        return int((x - x0) * scale), int((z1 - z) * scale)

    half = CELL / 2
    for (i, j), top in scene["tops"].items():
        shade = int(120 + 80 * min(top, 1.4) / 1.4)
        cv2.rectangle(
            img,
            px(i * CELL - half, j * CELL + half),
            px(i * CELL + half, j * CELL - half),
            (shade, shade - 10, shade - 25),
            -1,
        )
    for i, j in scene["cells"]:
        cv2.rectangle(
            img,
            px(i * CELL - half + 0.02, j * CELL + half - 0.02),
            px(i * CELL + half - 0.02, j * CELL - half + 0.02),
            (170, 170, 170),
            -1,
        )
    for r in scene["receptacles"]:
        if "box" in r:
            lo, hi = r["box"].min(0), r["box"].max(0)
            rgb = RECEPTACLES[r["objectType"]][1]
            cv2.rectangle(img, px(lo[0], hi[2]), px(hi[0], lo[2]), rgb, -1)
        cv2.circle(img, px(r["position"][0], r["position"][2]), 3, (120, 60, 20), -1)
    for k, o in enumerate(controller._objects):
        if k + controller._n_rec != controller._held:
            rgb = OBJECTS.get(o["objectType"], DEFAULT_OBJECT)[1]
            cv2.circle(img, px(o["position"][0], o["position"][2]), 4, rgb, -1)
            cv2.circle(img, px(o["position"][0], o["position"][2]), 4, (0, 0, 0), 1)
    ax, az = controller._position[0], controller._position[2]
    a = math.radians(controller._yaw)
    cv2.circle(img, px(ax, az), 8, (30, 60, 255), -1)
    cv2.line(img, px(ax, az), px(ax + 0.3 * math.sin(a), az + 0.3 * math.cos(a)), (30, 60, 255), 3)
    return img


def write_pictures(folder, size=256):
    """Per scene, <scene>-view.png (RGB, depth, instance segmentation side by side) and <scene>-map.png in folder."""
    os.makedirs(folder, exist_ok=True)
    for name in available_scenes():
        c = Controller(scene=name, width=size, height=size, renderDepthImage=True, renderInstanceSegmentation=True)
        e = c.last_event
        depth = cv2.applyColorMap(np.clip(e.depth_frame / 5.0 * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
        views = np.concatenate([e.frame, depth[..., ::-1], e.instance_segmentation_frame], axis=1)
        cv2.imwrite(os.path.join(folder, f"{name}-view.png"), views[..., ::-1])
        cv2.imwrite(os.path.join(folder, f"{name}-map.png"), top_down_map(c)[..., ::-1])
        print(f"{name}: {os.path.join(folder, name)}-view.png, -map.png")


def busiest_pose(controller, tries=80, seed=0):
    """Among random reachable cells and headings at horizon 30, the pose that sees the most pickupable objects."""
    rng = np.random.default_rng(seed)
    layout, best = controller.scene["layout"], (-1, None)
    for _ in range(tries):
        x, z = layout[rng.integers(len(layout))]
        pose = dict(x=float(x), y=AGENT_Y, z=float(z), rotation=90 * int(rng.integers(4)), horizon=30)
        seen = sum(
            o["visible"] and o["pickupable"] for o in controller.step(action="TeleportFull", **pose).metadata["objects"]
        )
        best = max(best, (seen, tuple(pose.items())), key=lambda b: b[0])
    return dict(best[1])


def write_v1_v2_pictures(folder, scenes, size=192):
    """Per scene, <scene>-v1-v2.png: one pose in MiniThor v1, then v2 under three episodes' RandomizeMaterials and
    RandomizeLighting, then v2's instance segmentation and depth (the same pixels)."""
    from envs.thor import LIGHTING

    os.makedirs(folder, exist_ok=True)
    for name in scenes:
        v1 = Controller(scene=name, width=size, height=size)
        pose = busiest_pose(v1)
        panels = [v1.step(action="TeleportFull", **pose).frame]
        v2 = Controller(scene=name, width=size, height=size, renderDepthImage=True, renderInstanceSegmentation=True,
                        minithorVersion="v2")  # fmt: skip
        for seed in (0, 25 * 3, 25 * 5):  # pose set 0: its real placement and two variants
            v2.step(action="InitialRandomSpawn", randomSeed=seed)
            v2.step(action="RandomizeMaterials")
            v2.step(action="RandomizeLighting", **LIGHTING)
            e = v2.step(action="TeleportFull", **pose)
            panels.append(e.frame)
        depth = cv2.applyColorMap(np.clip(e.depth_frame / 5.0 * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
        panels += [e.instance_segmentation_frame, depth[..., ::-1]]
        path = os.path.join(folder, f"{name}-v1-v2.png")
        cv2.imwrite(path, np.concatenate(panels, axis=1)[..., ::-1])
        print(path)


def benchmark(steps=10000, size=128, seed=0, version="v1"):
    """Random actions with RGB + instance segmentation, one thread: cold (cache filling) and warm figures, in
    MiniThor's v1 or v2 look (v2 randomizes materials and lighting at each spawn, as the v2 task does)."""
    cv2.setNumThreads(1)
    rng = np.random.default_rng(seed)
    c = Controller(
        scene="FloorPlan1", width=size, height=size, renderInstanceSegmentation=True, minithorVersion=version
    )
    actions = ["MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "PickupObject", "DropHandObject"]

    def run(n):
        start = time.perf_counter()
        for t in range(n):
            a = actions[rng.integers(len(actions))]
            if a == "PickupObject":
                ids = [o["objectId"] for o in c.last_event.metadata["objects"] if o["visible"] and o["pickupable"]]
                c.step(action=a, objectId=ids[0] if ids else "Mug|+00.00|+00.00|+00.00")
            else:
                c.step(action=a)
            if t % 200 == 199:
                c.step(action="InitialRandomSpawn", randomSeed=int(rng.integers(1 << 30)))
                if version == "v2":
                    c.step(action="RandomizeMaterials")
                    c.step(action="RandomizeLighting", brightness=(0.6, 1.4), hue=(0.0, 1.0), saturation=(0.0, 0.3))
        return n / (time.perf_counter() - start)

    cold = run(steps)
    # the static scene is cached per pose; visit every pose once so the figure is the long-run (training) speed
    for x, z in c.scene["layout"]:
        for yaw in (0, 90, 180, 270):
            for horizon in (-30, 0, 30, 60):
                c.step(action="TeleportFull", x=x, y=AGENT_Y, z=z, rotation=yaw, horizon=horizon)
    warm = run(steps)
    print(
        f"MiniThor {version}: {steps} random steps at {size}x{size}, RGB + instance segmentation, one thread: "
        f"{cold:.0f} steps/s from a cold start, {warm:.0f} steps/s with the static-scene cache filled"
    )
    print(f"steps_per_s={warm:.0f}")
    return cold, warm


def fill_pose_store(scenes, width=128, height=128, pose_sets=None, task="v2"):
    """Compute every GetInteractablePoses answer that ThorPickupEnv's resets can ask for (each pose set, in v2 each
    of its placement variants, x each pickupable object of a target type), into MiniThor's pose-answer file
    (envs/pose_store.py), so that every run of a sweep starts with it full (pose_sets: only the first that many).
    Returns {scene: (answers, answers computed now, the first reset's included)}."""
    from envs.thor import ThorPickupEnv

    variants = minithor.PLACEMENT_VARIANTS if task == "v2" else 1
    done = {}
    for scene in scenes:
        env = ThorPickupEnv(scene=scene, backend="minithor", width=width, height=height, task=task)
        before = minithor.pose_store.computed()  # the reset below may compute some of the answers already
        t0 = time.perf_counter()
        env.reset(seed=0)
        store = env.controller._pose_store
        if store is None:
            raise SystemExit(f"MiniThor's pose-answer file is not used: {minithor.pose_store.describe()}")
        calls = 0
        n_sets = len(env.controller.scene["samples"])
        for sample in range(n_sets)[:pose_sets]:
            for variant in range(variants):
                env._spawn(sample + n_sets * variant)  # MiniThor: pose set seed mod n_sets, variant seed // n_sets
                for o in env.event.metadata["objects"]:
                    if o["pickupable"] and o["objectType"] in env.targets:
                        env._interactable_poses(o["objectId"])
                        calls += 1
        if store.store.failed:
            raise SystemExit(f"{scene}: the pose-answer file {store.path} failed during the fill: {store.store.failed}")
        done[scene] = (calls, minithor.pose_store.computed() - before)  # each key is looked up once per process
        print(f"{scene}: {calls} answers in {store.path}, {done[scene][1]} computed now "
              f"({time.perf_counter() - t0:.0f} s)")  # fmt: skip
        env.close()
    return done


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m envs.minithor_tools", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--benchmark", action="store_true", help="print steps_per_s of random actions (at --size)")
    parser.add_argument("--steps", type=int, default=10000, help="benchmark steps")
    parser.add_argument("--versions", nargs="+", default=["v1"], choices=minithor.VERSIONS, help="benchmark looks")
    parser.add_argument("--pictures", metavar="FOLDER", help="write a first-person view and a map per scene")
    parser.add_argument("--v1-v2", metavar="FOLDER", help="write v1 and v2 frames of --scenes side by side")
    parser.add_argument("--scenes", nargs="+", default=["FloorPlan1"], help="scenes of --v1-v2")
    parser.add_argument(
        "--fill-pose-store",
        nargs="+",
        metavar="SCENE",
        help="compute every pose answer a reset of these scenes can ask for into the pose-answer file",
    )
    parser.add_argument(
        "--size", type=int, help="render size of --fill-pose-store and --benchmark (default: the task's)"
    )
    parser.add_argument(
        "--task", default="v2", choices=["v1", "v2"], help="the task whose resets --fill-pose-store serves"
    )
    args = parser.parse_args(argv)
    if args.fill_pose_store:
        unknown = sorted(set(args.fill_pose_store) - set(available_scenes()))
        if unknown:
            parser.error(f"unknown scene(s) {unknown}; MiniThor has {available_scenes()}")
        size = args.size or episodes.RENDER_SIZES[args.task]
        fill_pose_store(args.fill_pose_store, size, size, task=args.task)
    if args.pictures:
        write_pictures(args.pictures)
    if args.v1_v2:
        write_v1_v2_pictures(args.v1_v2, args.scenes)
    if args.benchmark:
        for version in args.versions:
            benchmark(args.steps, size=args.size or episodes.RENDER_SIZES[version], version=version)


if __name__ == "__main__":
    main()
