"""Loading a scene: its folder's files (envs/scenes/, or $MINITHOR_SCENES_DIR's) read, the room's bounds, and its
static geometry derived (envs/minithor/geometry.py)."""

import json
import os

import numpy as np

from envs.catalog import scene_folders
from envs.minithor.geometry import CELL, _counter_tops, _static_geometry

AGENT_Y = 0.9009992  # agent position y in these kitchens (ALFRED init actions)
ROOM_MARGIN = 0.3  # the walls stand this far (m) beyond the outermost cell, object or receptacle


def _load_scene(name):
    """Scene data and its static geometry (floor, walls, counters, receptacles) as flat face arrays."""
    folder = scene_folders()[name]
    layout = np.load(os.path.join(folder, "layout.npy"))
    with open(os.path.join(folder, "openable.json")) as f:
        openable = json.load(f)
    with open(os.path.join(folder, "object-poses.json")) as f:
        samples = json.load(f)["samples"]
    cells = {(round(x / CELL), round(z / CELL)) for x, z in layout}
    receptacles = []
    for rid in sorted(openable):
        parts = rid.split("|")
        receptacles.append(
            dict(
                objectId=rid,
                objectType=parts[4] if len(parts) > 4 else parts[0],
                position=np.array([float(p) for p in parts[1:4]]),
                reach=openable[rid],
            )
        )
    poses = np.array([[p["position"][k] for k in "xyz"] for s in samples for p in s["object_poses"]])
    points = np.concatenate([layout, poses[:, [0, 2]], [r["position"][[0, 2]] for r in receptacles]])
    lo, hi = points.min(0) - ROOM_MARGIN, points.max(0) + ROOM_MARGIN
    scene = dict(name=name, layout=layout, cells=cells, receptacles=receptacles, samples=samples, lo=lo, hi=hi)
    scene["tops"] = _counter_tops(scene)
    _static_geometry(scene)
    return scene
