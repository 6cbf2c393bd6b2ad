"""MiniThor: an in-process numpy/OpenCV stand-in for AI2-THOR, so the pickup task (envs/thor.py) runs and is tested
on any CPU, without Unity, Vulkan or a display.

What it mirrors of ai2thor: `Controller(scene, gridSize, rotateStepDegrees, visibilityDistance, width, height,
fieldOfView, renderInstanceSegmentation, renderDepthImage)` with `step(action=..., **kw)` (or `step(dict)`),
`reset(scene)`, `stop()` and `last_event`; an `Event` with `metadata` in AI2-THOR 5.x format (objectIds like
`Mug|-00.67|+00.77|-00.84`; it validates against AI2-THOR's own schema, tests/test_minithor.py), `frame`,
`depth_frame`, `instance_segmentation_frame`, `instance_masks` and `instance_detections2D`. The actions are the ones
envs/thor.py sends: moves on the reachable grid, rotations, LookUp/LookDown, Teleport(Full), Pass, PickupObject,
DropHandObject, GetReachablePositions, GetInteractablePoses and InitialRandomSpawn (envs/scenes/README.md lists them).

Where its data comes from: a scene is a folder of real ALFRED/AI2-THOR files in envs/scenes/ (the reachable grid,
the receptacles and the agent poses that reach them, 25 real object placements; envs/scenes/README.md says where
they come from), or in the folder $MINITHOR_SCENES_DIR names. Everything else is derived or drawn here: counters
from the cells and heights objects rest at, receptacles and appliances as boxes, each pickupable type a box of its
own size and colour at its real pose.

How it renders: a perspective camera 0.675 m above the agent (vertical fieldOfView and horizon tilt, as in Unity)
rasterises box faces with OpenCV into one per-pixel face-id buffer, from which RGB, depth and instance segmentation
are looked up, so they agree pixel for pixel. The static scene's buffer is cached per pose; objects are z-tested
over it. As in AI2-THOR, a held object is drawn in the hand (heldObjectPose's localPosition, in front of the
camera): the agent sees what it holds, and it blocks part of the view.

Two looks (`minithorVersion`): "v1", the boxes of one colour per type that the committed results ran on (kept bit
for bit), and "v2" (issue 29; envs/appearance.py), where round types are round, every instance draws its colour and
texture, floor, walls and counters are textured, AI2-THOR's RandomizeMaterials / RandomizeLighting redraw them, and
InitialRandomSpawn also varies where the real objects stand.

Pictures, maps and the speed benchmark live beside it in envs/minithor_tools.py (`python -m envs.minithor_tools`);
envs/catalog.py lists the scenes.
"""

import hashlib
import json
import math
import os
import pickle
from collections import OrderedDict

import cv2
import numpy as np

from envs import appearance, pose_store, raster
from envs.catalog import SCENE_FILES, available_scenes, scene_folders
from envs.masks import first_last_true

AGENT_Y = 0.9009992  # agent position y in these kitchens (ALFRED init actions)
CAMERA_HEIGHT = 0.675  # camera above the agent position, as in AI2-THOR
NEAR, FAR = 0.1, 20.0  # AI2-THOR's cameraNearPlane / cameraFarPlane
CELL = 0.25  # the grid of the ALFRED layouts
# Where a held object sits in the camera's frame (right, up, forward), metres: AI2-THOR's heldObjectPose
# localPosition. AI2-THOR keeps the hand in camera view, so what the agent holds is seen (and blocks the view).
HAND_OFFSET = np.array([0.0, -0.25, 0.5])
WALL_HEIGHT = 2.6
HORIZON_MIN, HORIZON_MAX = -30.0, 60.0
SHIFT = 4  # sub-pixel bits for cv2.fillConvexPoly
CACHE_BYTES = 128 * 2**20  # static id buffers kept per view (scene and camera settings)
STATIC_RGB_BYTES = 16 * 2**20  # v2's shaded static scenes kept per controller (until the materials or light change)
# Finished images kept per Controller for its last poses while no object changes: an agent often comes back to a
# pose (it turns back, looks back up, bumps into something), and then the frame is the same.
POSE_CACHE_SIZE = 16
# What Controller._build_spawn derives from a scene's pose set: kept per pose set, each spawn gets a copy.
SPAWN_STATE = (
    "_objects", "_ids", "_n_rec", "_templates", "_obj_faces", "_obj_normals", "_obj_centres", "_obj_rgb", "_centres",
    "_face_inst", "_face_rgb", "_face_seg", "object_id_to_color", "color_to_object_id", "_n_static",
)  # fmt: skip
# Per view: (static id buffers by pose, interactable poses by spawn and object, their file on disk: a
# pose_store.PoseStore or None). Shared by every Controller of the process, so that the 8 training envs and the eval
# env of one run fill them once, not each their own copy; the file shares the answers with the machine's other runs.
_VIEW_CACHES = {}
VERSIONS = ("v1", "v2")  # minithorVersion: v1's boxes of one colour each, or v2's look (envs/appearance.py)
# v2's InitialRandomSpawn: a seed's pose set is seed mod 25 and its placement variant (seed // 25) mod this; variant
# 0 is the real pose set, the others swap the real positions between objects of a size class (as AI2-THOR's
# InitialRandomSpawn places the same objects elsewhere for each seed)
PLACEMENT_VARIANTS = 8
SIZE_CLASSES = (0.12, 0.22)  # an object's largest side (m) below the first: small, below the second: medium

# pickupable types: (width x, height y, depth z) in metres, RGB, and whether the pose is the box centre (else bottom)
OBJECTS = {
    "Apple": ((0.09, 0.09, 0.09), (200, 30, 30), True),
    "Tomato": ((0.08, 0.07, 0.08), (240, 70, 40), True),
    "Potato": ((0.10, 0.07, 0.07), (150, 110, 60), True),
    "Egg": ((0.05, 0.06, 0.05), (250, 240, 210), True),
    "Lettuce": ((0.16, 0.16, 0.16), (90, 200, 60), True),
    "Bread": ((0.30, 0.12, 0.13), (215, 160, 90), True),
    "Mug": ((0.10, 0.10, 0.10), (40, 90, 220), False),
    "Cup": ((0.08, 0.10, 0.08), (120, 200, 240), False),
    "Bowl": ((0.15, 0.07, 0.15), (250, 150, 20), False),
    "Plate": ((0.25, 0.03, 0.25), (245, 245, 245), False),
    "Pot": ((0.30, 0.20, 0.30), (70, 70, 80), False),
    "Pan": ((0.30, 0.05, 0.45), (25, 25, 25), False),
    "Kettle": ((0.20, 0.25, 0.20), (190, 190, 200), False),
    "Knife": ((0.03, 0.02, 0.30), (160, 170, 180), True),
    "ButterKnife": ((0.02, 0.015, 0.22), (210, 200, 150), True),
    "Fork": ((0.03, 0.015, 0.19), (130, 130, 230), True),
    "Spoon": ((0.03, 0.015, 0.18), (230, 130, 230), True),
    "Spatula": ((0.06, 0.02, 0.30), (250, 90, 160), True),
    "Ladle": ((0.08, 0.03, 0.30), (120, 60, 160), True),
    "SaltShaker": ((0.04, 0.10, 0.04), (225, 225, 190), False),
    "PepperShaker": ((0.04, 0.10, 0.04), (60, 40, 30), False),
    "SoapBottle": ((0.07, 0.18, 0.07), (30, 170, 130), False),
    "DishSponge": ((0.10, 0.04, 0.06), (250, 230, 40), False),
    "WineBottle": ((0.08, 0.32, 0.08), (20, 90, 40), False),
    "Glassbottle": ((0.08, 0.25, 0.08), (110, 220, 190), False),
    "Vase": ((0.12, 0.25, 0.12), (150, 60, 200), False),
    "CreditCard": ((0.08, 0.01, 0.05), (255, 200, 0), False),
    "CellPhone": ((0.07, 0.015, 0.14), (10, 10, 60), False),
    "PaperTowelRoll": ((0.12, 0.25, 0.12), (235, 235, 255), False),
    "Statue": ((0.10, 0.25, 0.10), (200, 170, 40), False),
    "Book": ((0.20, 0.04, 0.25), (160, 20, 80), False),
    # in FloorPlan8, 13, 17 and 23 only (so FloorPlan1-4's v1 frames are unchanged)
    "SprayBottle": ((0.08, 0.25, 0.08), (40, 140, 200), False),
    "Pen": ((0.015, 0.015, 0.14), (30, 30, 160), True),
    "Pencil": ((0.01, 0.01, 0.17), (240, 200, 30), True),
}
DEFAULT_OBJECT = ((0.10, 0.10, 0.10), (255, 0, 255), True)

# receptacles drawn as boxes: size (x, y, z), RGB, y of the box bottom relative to the objectId's y (None: floor)
RECEPTACLES = {
    "Fridge": ((0.75, 1.85, 0.75), (225, 230, 235), None),
    "Microwave": ((0.50, 0.30, 0.38), (50, 50, 55), -0.15),
    "Shelf": ((0.40, 0.03, 0.30), (140, 100, 60), -0.02),
    "GarbageCan": ((0.30, 0.45, 0.30), (60, 120, 60), None),
    "SinkBasin": ((0.45, 0.03, 0.35), (110, 120, 130), None),  # laid on the counter top
    "Cabinet": ((0.45, 0.60, 0.04), (120, 75, 40), -0.30),  # lower ones become door panels on the counter front
    "Drawer": ((0.45, 0.14, 0.04), (170, 110, 60), -0.07),
}
SURFACES = ("CounterTop", "DiningTable", "SideTable")  # receptacles that are counter blocks
OPENABLE = ("Cabinet", "Drawer", "Fridge", "Microwave")
FLOOR_RGB, WALL_RGB, CEILING_RGB, COUNTER_RGB = (150, 130, 110), (200, 205, 195), (235, 235, 235), (185, 180, 170)
STRUCTURE_IDS = ("Floor", "Wall", "Ceiling", "Counter")
ROOM_MARGIN = 0.3  # the walls stand this far (m) beyond the outermost cell, object or receptacle

# Counter blocks, derived from where the pose sets put objects (_counter_tops) and drawn as boxes (_static_geometry)
COUNTER_BOTTOM_MIN, COUNTER_BOTTOM_MAX = 0.5, 1.5  # an object whose bottom is in this range (m) rests on a counter
COUNTER_RECEPTACLE_MAX_Y = 1.45  # a receptacle lower than this (m) is in a counter block (higher: wall units)
FREESTANDING = ("Fridge", "GarbageCan", "Shelf")  # receptacles that are never part of a counter block
FRIDGE_HALF_WIDTH = 0.45  # no counter within this x and z distance (m) of a fridge's position: its box stands there
TOP_MIN_OBJECTS = 2  # a level is a counter top if this many of a cell's objects rest at it ...
TOP_SHARE_OF_COMMONEST = 0.25  # ... or this share of its commonest level's count (less where a drawer holds more)
TOP_BELOW_OBJECTS = 0.005  # the top lies this far (m) below the objects' bottoms, so they do not sink into it
NEIGHBOUR_STEPS = 2  # a cell without objects takes the lowest top within this many grid steps (city-block) ...
DEFAULT_COUNTER_TOP = 0.9  # ... or this height (m), AI2-THOR kitchens' usual counter height
LEVEL_GAP = 0.03  # counter tops closer than this (m) merge into one level, so a counter reads as one slab
SURFACE_REACH = 1.5  # a counter cell nearer than this (m) to a counter-top receptacle is part of its mask
PANEL_MAX_Y = 1.3  # cabinets and drawers centred lower than this (m) are door panels on a counter's front
PANEL_GAP = 0.02  # a panel stands this far (m) out from the counter face and below the counter top
WALL_CABINET_SIZE = (0.5, 0.75, 0.35)  # the higher cabinets: closed boxes (x, y, z) that hide what they hold
WALL_CABINET_DROP = 0.1  # their box centre sits this far (m) below their objectId's y

# box face k: corner indices (corners ordered by bits x, y, z) and outward normal
BOX_CORNER_SIGNS = np.array([[(i >> 2) & 1, (i >> 1) & 1, i & 1] for i in range(8)], float) - 0.5  # corner i's x, y, z
BOX_FACES = np.array([[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]])
BOX_NORMALS = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]], float)
FACE_SHADE = np.array([0.75, 0.85, 0.5, 1.0, 0.65, 0.9])


def object_id(object_type, x, y, z):
    """AI2-THOR's objectId: `Mug|-00.67|+00.77|-00.84` (sign always, two digits before the point)."""
    return f"{object_type}|{x:+06.2f}|{y:+06.2f}|{z:+06.2f}"


def _vec(x, y, z):
    return {"x": float(x), "y": float(y), "z": float(z)}


def _box_corners(centre, size, yaw=0.0):
    """8 world corners of a box rotated by yaw (degrees, Unity's y rotation) about its centre."""
    local = BOX_CORNER_SIGNS * np.asarray(size, float)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # local x,z -> world (left-handed y rotation)
    return np.asarray(centre, float) + local @ rot.T, rot


def _box_faces(centre, size, yaw=0.0):
    corners, rot = _box_corners(centre, size, yaw)
    return corners[BOX_FACES], BOX_NORMALS @ rot.T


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


def _cell(x, z):
    """The grid cell (i, j) holding the point (x, z)."""
    return round(x / CELL), round(z / CELL)


def _near_fridge(cell, fridges):
    """Whether a fridge box stands on the cell (fridges: their positions)."""
    x, z = cell[0] * CELL, cell[1] * CELL
    return any(abs(x - f[0]) < FRIDGE_HALF_WIDTH and abs(z - f[2]) < FRIDGE_HALF_WIDTH for f in fridges)


def _counter_cells(scene):
    """{cell: the bottoms (m) of the objects resting there} of the non-reachable cells that counters fill."""
    bottoms = {}
    for name_pose in (p for s in scene["samples"] for p in s["object_poses"]):
        size, _, centred = OBJECTS.get(name_pose["objectName"].split("_")[0], DEFAULT_OBJECT)
        pos = name_pose["position"]
        bottom = pos["y"] - (size[1] / 2 if centred else 0.0)
        cell = _cell(pos["x"], pos["z"])
        if COUNTER_BOTTOM_MIN <= bottom <= COUNTER_BOTTOM_MAX and cell not in scene["cells"]:
            bottoms.setdefault(cell, []).append(round(bottom, 2))
    for r in scene["receptacles"]:
        x, y, z = r["position"]
        cell = _cell(x, z)
        if r["objectType"] not in FREESTANDING and y < COUNTER_RECEPTACLE_MAX_Y and cell not in scene["cells"]:
            bottoms.setdefault(cell, [])
    # close one-cell gaps between counter cells so counters run along the walls
    for i, j in list(bottoms):
        for di, dj in ((1, 0), (0, 1)):
            gap, far = (i + di, j + dj), (i + 2 * di, j + 2 * dj)
            if far in bottoms and gap not in bottoms and gap not in scene["cells"]:
                bottoms[gap] = []
    return bottoms


def _top_level(bottoms):
    """A counter cell's top from its objects' bottoms: the highest level holding many of them, not a drawer inside."""
    levels, counts = np.unique(bottoms, return_counts=True)
    many = min(counts.max(), max(TOP_MIN_OBJECTS, counts.max() * TOP_SHARE_OF_COMMONEST))
    return float(levels[counts >= many].max()) - TOP_BELOW_OBJECTS


def _counter_tops(scene):
    """Counter blocks: {cell: top height (m)} of non-reachable cells holding objects or receptacles."""
    bottoms = _counter_cells(scene)
    fridges = [r["position"] for r in scene["receptacles"] if r["objectType"] == "Fridge"]
    tops = {cell: _top_level(values) for cell, values in bottoms.items() if values and not _near_fridge(cell, fridges)}
    for cell in bottoms:  # cells without objects take their nearest neighbour's height
        if cell not in tops and not _near_fridge(cell, fridges):
            steps = [(abs(k[0] - cell[0]) + abs(k[1] - cell[1]), t) for k, t in tops.items()]
            near = [t for d, t in steps if d <= NEIGHBOUR_STEPS]
            tops[cell] = min(near) if near else DEFAULT_COUNTER_TOP
    return _merge_levels(tops)


def _merge_levels(tops, gap=LEVEL_GAP):
    """Snap nearly equal counter heights to one level (their median) so a counter reads as one slab."""
    keys = sorted(tops, key=tops.get)
    clusters, current = [], [keys[0]] if keys else []
    for a, b in zip(keys, keys[1:]):
        if tops[b] - tops[a] > gap:
            clusters.append(current)
            current = []
        current.append(b)
    clusters.append(current)
    return {k: float(np.median([tops[c] for c in cluster])) for cluster in clusters if cluster for k in cluster}


def _front_axis(r):
    """Unit xz direction from a receptacle towards the agent pose that reaches it (its front)."""
    d = np.array([r["reach"][0] - r["position"][0], r["reach"][1] - r["position"][2]])
    axis = np.zeros(2)
    k = int(np.argmax(np.abs(d)))
    axis[k] = np.sign(d[k]) or 1.0
    return axis


def _add_faces(geometry, corners, normals, rgb, inst, kind, keep=range(6), shade=True):
    """Append the kept faces of one box (or one quad) to geometry's lists, as one drawing group of this kind."""
    geometry["group_centre"].append(corners.reshape(-1, 3).mean(0))
    geometry["group_kind"].append(kind)
    group = len(geometry["group_centre"]) - 1
    for k in keep:
        geometry["faces"].append(corners[k])
        geometry["normals"].append(normals[k])
        geometry["rgb"].append(np.clip(np.array(rgb) * FACE_SHADE[k], 0, 255) if shade else np.array(rgb, float))
        geometry["inst"].append(inst)
        geometry["group"].append(group)


def _room_shell(lo, hi):
    """The room seen from inside, as (quad, inward normal, RGB, structure name): floor, ceiling, four walls."""
    (x0, z0), (x1, z1), top = lo, hi, WALL_HEIGHT
    wall = np.array(WALL_RGB)  # the walls in four shades, so that the room's corners show
    return [
        ([[x0, 0, z0], [x1, 0, z0], [x1, 0, z1], [x0, 0, z1]], [0, 1, 0], FLOOR_RGB, "Floor"),
        ([[x0, top, z0], [x0, top, z1], [x1, top, z1], [x1, top, z0]], [0, -1, 0], CEILING_RGB, "Ceiling"),
        ([[x0, 0, z0], [x0, top, z0], [x1, top, z0], [x1, 0, z0]], [0, 0, 1], WALL_RGB, "Wall"),
        ([[x0, 0, z1], [x1, 0, z1], [x1, top, z1], [x0, top, z1]], [0, 0, -1], wall * 0.9, "Wall"),
        ([[x0, 0, z0], [x0, 0, z1], [x0, top, z1], [x0, top, z0]], [1, 0, 0], wall * 0.8, "Wall"),
        ([[x1, 0, z0], [x1, top, z0], [x1, top, z1], [x1, 0, z1]], [-1, 0, 0], wall * 0.95, "Wall"),
    ]


def _add_shell(geometry, scene, structure):
    """The room's six quads, unshaded (their colours are already the shades of _room_shell)."""
    for quad, normal, rgb, name in _room_shell(scene["lo"], scene["hi"]):
        quad, normal = np.array([quad], float), np.array([normal], float)
        _add_faces(geometry, quad, normal, rgb, structure[name], "shell", keep=[0], shade=False)


def _counter_owner(surfaces, structure, x, z):
    """The instance a counter cell at (x, z) belongs to (for its mask): the nearest counter-top receptacle (surfaces:
    (index, receptacle) pairs) if it is near, else the structure."""
    best = min(surfaces, key=lambda kr: (kr[1]["position"][0] - x) ** 2 + (kr[1]["position"][2] - z) ** 2, default=None)
    if best is not None and math.dist(best[1]["position"][[0, 2]], (x, z)) < SURFACE_REACH:
        return best[0]
    return structure["Counter"]


def _add_counters(geometry, scene, structure):
    """One box per counter cell, floor to top, without the side faces that a neighbour at least as high covers."""
    tops = scene["tops"]
    surfaces = [(k, r) for k, r in enumerate(scene["receptacles"]) if r["objectType"] in SURFACES]
    sides = {0: (-1, 0), 1: (1, 0), 4: (0, -1), 5: (0, 1)}  # box face -> the neighbour cell it faces
    for (i, j), top in tops.items():
        x, z = i * CELL, j * CELL
        keep = [3] + [k for k, (di, dj) in sides.items() if tops.get((i + di, j + dj), -1) < top]
        corners, normals = _box_faces((x, top / 2, z), (CELL, top, CELL))
        _add_faces(geometry, corners, normals, COUNTER_RGB, _counter_owner(surfaces, structure, x, z), "counter", keep)


def _receptacle_box(r, tops):
    """Centre and size of a receptacle's box: lower cabinets and drawers become panels on the counter front that
    looks at their agent pose, upper cabinets closed boxes, sinks lie on the counter top."""
    size, _, dy = RECEPTACLES[r["objectType"]]
    x, y, z = r["position"]
    cell = _cell(x, z)
    size = np.array(size)
    if r["objectType"] == "SinkBasin":
        y = tops.get(cell, y) + size[1] / 2
    elif dy is None:
        y = y + size[1] / 2
    else:
        y = y + dy + size[1] / 2
    if r["objectType"] in ("Cabinet", "Drawer") and y < PANEL_MAX_Y:
        axis = _front_axis(r)
        if cell in tops:
            edge = np.array(cell) * CELL + axis * CELL / 2
            x, z = np.where(axis != 0, edge + axis * PANEL_GAP, (x, z))
        y = min(y, tops.get(cell, DEFAULT_COUNTER_TOP) - size[1] / 2 - PANEL_GAP)
        if axis[0] != 0:
            size = size[[2, 1, 0]]
    elif r["objectType"] == "Cabinet":
        size = np.array(WALL_CABINET_SIZE)
        y = r["position"][1] - WALL_CABINET_DROP
    return (x, y, z), size


def _add_receptacles(geometry, scene):
    """A box per drawn receptacle (its faces carry its instance); each receptacle keeps its 8 corners as r["box"]."""
    for k, r in enumerate(scene["receptacles"]):
        if r["objectType"] in RECEPTACLES:
            centre, size = _receptacle_box(r, scene["tops"])
            corners, normals = _box_faces(centre, size)
            _add_faces(geometry, corners, normals, RECEPTACLES[r["objectType"]][1], k, "receptacle")
            r["box"] = _box_corners(centre, size)[0]  # its 8 corners (the faces repeat each corner 3 times)


def _static_geometry(scene):
    """Flat arrays of static faces into scene: corners "faces" (S,4,3), "normals", "rgb", instance index "inst",
    drawing "group" with its "group_centre" and "group_kind", and the "structure" instance indices."""
    structure = {name: len(scene["receptacles"]) + k for k, name in enumerate(STRUCTURE_IDS)}  # after receptacles
    geometry = {name: [] for name in ("faces", "normals", "rgb", "inst", "group", "group_centre", "group_kind")}
    _add_shell(geometry, scene, structure)
    _add_counters(geometry, scene, structure)
    _add_receptacles(geometry, scene)
    scene.update({name: np.array(values) for name, values in geometry.items()})
    scene["rgb"] = scene["rgb"].astype(np.uint8)
    scene["structure"] = structure


def _spawn(scene, sample_index):
    """The pickupable objects of one ALFRED pose set: ids, names, types and box faces."""
    objects, seen_ids, seen_names = [], set(), set()
    for pose in scene["samples"][sample_index]["object_poses"]:
        name = pose["objectName"]
        otype = name.split("_")[0]
        p, r = pose["position"], pose["rotation"]
        oid = object_id(otype, p["x"], p["y"], p["z"])
        while oid in seen_ids:  # two copies at the same spot would share an id
            oid += "|copy"
        if name in seen_names:  # a second instance of the same object (ALFRED duplicates it)
            name = f"{otype}_{hashlib.md5(oid.encode()).hexdigest()[:8]}"
        seen_ids.add(oid)
        seen_names.add(name)
        objects.append(
            dict(
                objectId=oid,
                objectType=otype,
                name=name,
                position=np.array([p["x"], p["y"], p["z"]]),
                rotation=_vec(r["x"], r["y"], r["z"]),
            )
        )
    return objects


def _vary_placement(objects, pose_set, variant):
    """v2's placement variant of a pose set: the real positions swapped between objects of one size class
    (SIZE_CLASSES), each at the new spot's resting height, turned by a multiple of 90 degrees; variant 0 unchanged.
    The objectIds follow the positions, as in AI2-THOR."""
    if variant == 0:
        return objects
    rng = np.random.default_rng([pose_set, variant])
    sizes = [OBJECTS.get(o["objectType"], DEFAULT_OBJECT) for o in objects]
    bottoms = [o["position"][1] - (size[1] / 2 if centred else 0.0) for o, (size, _, centred) in zip(objects, sizes)]
    classes = [int(np.searchsorted(SIZE_CLASSES, max(size))) for size, _, _ in sizes]
    moved = [dict(o) for o in objects]
    for c in set(classes):
        members = [i for i, k in enumerate(classes) if k == c]
        for i, j in zip(members, rng.permutation(members)):
            size, _, centred = sizes[i]
            x, _, z = objects[j]["position"]
            moved[i]["position"] = np.array([x, bottoms[j] + (size[1] / 2 if centred else 0.0), z])
            yaw = (objects[i]["rotation"]["y"] + 90.0 * int(rng.integers(4))) % 360
            moved[i]["rotation"] = _vec(objects[i]["rotation"]["x"], yaw, objects[i]["rotation"]["z"])
    seen = set()
    for o in moved:
        oid = object_id(o["objectType"], *o["position"])
        while oid in seen:
            oid += "|copy"
        seen.add(oid)
        o["objectId"] = oid
    return moved


def _object_box(obj):
    size, _, centred = OBJECTS.get(obj["objectType"], DEFAULT_OBJECT)
    centre = obj["position"] + (0.0, 0.0 if centred else size[1] / 2, 0.0)
    return _box_faces(centre, size, obj["rotation"]["y"])


def _seg_colour(object_id_):
    return tuple(hashlib.md5(object_id_.encode()).digest()[:3])


def _meta_template(oid, otype, name, pos, rot, corners, pickupable, receptacle):
    """An object's metadata; corners: the 8 corners of its (oriented) box."""
    lo, hi = corners.min(0), corners.max(0)
    aabb = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return {
        "name": name,
        "position": _vec(*pos),
        "rotation": rot,
        "visible": False,
        "obstructed": False,
        "receptacle": receptacle,
        "toggleable": False,
        "isToggled": False,
        "breakable": False,
        "isBroken": False,
        "canFillWithLiquid": False,
        "fillLiquid": None,
        "isFilledWithLiquid": False,
        "dirtyable": False,
        "isDirty": False,
        "canBeUsedUp": False,
        "isUsedUp": False,
        "cookable": False,
        "isCooked": False,
        "ObjectTemperature": "RoomTemp",
        "isHeatSource": False,
        "isColdSource": False,
        "sliceable": False,
        "isSliced": False,
        "openable": otype in OPENABLE,
        "isOpen": False,
        "pickupable": pickupable,
        "isPickedUp": False,
        "moveable": pickupable,
        "mass": 0.2 if pickupable else 0.0,
        "salientMaterials": None,
        "receptacleObjectIds": [] if receptacle else None,
        "distance": 0.0,
        "objectType": otype,
        "objectId": oid,
        "parentReceptacles": None,
        "isMoving": False,
        "axisAlignedBoundingBox": {
            "cornerPoints": aabb.round(4).tolist(),
            "center": _vec(*((lo + hi) / 2)),
            "size": _vec(*(hi - lo)),
        },
        "objectOrientedBoundingBox": {"cornerPoints": corners.round(4).tolist()} if pickupable else None,
    }


def _camera(position, yaw, horizon):
    """Camera centre and rows (right, up, forward) of its rotation, Unity axes (x right, y up, z forward)."""
    y, h = math.radians(yaw), math.radians(horizon)
    rot = np.array(
        [
            [math.cos(y), 0.0, -math.sin(y)],
            [math.sin(y) * math.sin(h), math.cos(h), math.cos(y) * math.sin(h)],
            [math.sin(y) * math.cos(h), -math.sin(h), math.cos(y) * math.cos(h)],
        ]
    )
    return np.array([position[0], position[1] + CAMERA_HEIGHT, position[2]]), rot


def _planes(faces, normals, cam, rot):
    """Per face (a, b, c) with 1/depth = a*xn + b*yn + c at normalised pixel coords (zeros for back faces), and
    which faces look at the camera."""
    nc = normals @ rot.T
    d = np.einsum("ij,ij->i", normals, faces[:, 0] - cam)
    out = np.zeros((len(faces), 3))
    front = d < -1e-9
    out[front] = nc[front] / d[front, None]
    return out, front


def _clip_near(poly):
    """Sutherland-Hodgman clip of a camera-space polygon against z = NEAR (plain floats: 4 corners)."""
    out = []
    pts = poly.tolist()
    for a, b in zip(pts, pts[1:] + pts[:1]):
        if a[2] >= NEAR:
            out.append(a)
        if (a[2] >= NEAR) != (b[2] >= NEAR):
            t = (NEAR - a[2]) / (b[2] - a[2])
            out.append([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), NEAR])
    return np.array(out)


def _copy(array):
    return None if array is None else array.copy()


class Event:
    """One step's answer, with ai2thor's attribute names; the segmentation frame (from the face-id buffer and the
    faces' colours, `segmentation`), masks and boxes are computed on first use: most steps never read them."""

    def __init__(self, metadata, frame, depth_frame, segmentation, inst_buffer, instance_ids, counts):
        self.metadata = metadata
        self.frame = frame
        self.depth_frame = depth_frame
        self._segmentation, self._segmentation_frame = segmentation, None  # (face colours, face-id buffer) or None
        self._inst, self._ids, self._counts = inst_buffer, instance_ids, counts
        self._masks = self._boxes = None

    @property
    def instance_segmentation_frame(self):
        if self._segmentation_frame is None and self._segmentation is not None:
            face_seg, buf = self._segmentation
            self._segmentation_frame = np.take(face_seg, buf, axis=0)
        return self._segmentation_frame

    def _compute_masks(self):
        self._masks, self._boxes = {}, {}
        if self._inst is None:
            return
        seen = np.flatnonzero(self._counts[: len(self._ids)]).astype(self._inst.dtype)  # int32 == int32: 4x faster
        masks = self._inst == seen[:, None, None]  # every instance in one comparison, not one pass each
        (x0, x1), (y0, y1) = first_last_true(masks.any(1)), first_last_true(masks.any(2))
        for j, i in enumerate(seen.tolist()):
            self._masks[self._ids[i]] = masks[j]
            self._boxes[self._ids[i]] = (int(x0[j]), int(y0[j]), int(x1[j]), int(y1[j]))

    @property
    def instance_masks(self):
        if self._masks is None:
            self._compute_masks()
        return self._masks

    @property
    def instance_detections2D(self):
        if self._boxes is None:
            self._compute_masks()
        return self._boxes


class Controller:
    """The ai2thor.controller.Controller subset MiniThor supports (README.md lists it)."""

    def __init__(
        self,
        scene="FloorPlan1",
        gridSize=0.25,
        rotateStepDegrees=90,
        visibilityDistance=1.5,
        width=128,
        height=128,
        fieldOfView=90,
        renderInstanceSegmentation=False,
        renderDepthImage=False,
        minithorVersion="v1",
        **ignored,
    ):
        if minithorVersion not in VERSIONS:
            raise ValueError(f"unknown minithorVersion {minithorVersion!r}; valid: {', '.join(VERSIONS)}")
        self.minithorVersion = minithorVersion
        self._faces_per_object = 6 if minithorVersion == "v1" else appearance.FACES_PER_OBJECT
        self.scene = None
        self.last_event = None
        self.reset(
            scene=scene,
            gridSize=gridSize,
            rotateStepDegrees=rotateStepDegrees,
            visibilityDistance=visibilityDistance,
            width=width,
            height=height,
            fieldOfView=fieldOfView,
            renderInstanceSegmentation=renderInstanceSegmentation,
            renderDepthImage=renderDepthImage,
        )

    # SETUP
    def reset(self, scene=None, **settings):
        """Load (or reload) a scene: pose set 0 and its agent start pose, like a fresh ai2thor scene."""
        scene = scene or self.scene["name"]
        valid = available_scenes()
        if scene not in valid:
            raise ValueError(f"Unknown scene {scene!r}; valid scenes: {', '.join(valid)}")
        for key in (
            "gridSize",
            "rotateStepDegrees",
            "visibilityDistance",
            "width",
            "height",
            "fieldOfView",
            "renderInstanceSegmentation",
            "renderDepthImage",
        ):
            if key in settings:
                setattr(self, key, settings[key])
        self.width, self.height = int(self.width), int(self.height)
        view = (scene, self.width, self.height, self.fieldOfView, self.visibilityDistance)
        if self.minithorVersion != "v1":  # other shapes: other renders and pose answers
            view += (self.minithorVersion,)
        if self.scene is None or self.scene["name"] != scene:
            self.scene = _load_scene(scene)
            self._spawns = {}  # pickled SPAWN_STATE by pose set
        if getattr(self, "_view", None) != view:  # renders and pose answers stay valid across resets of one scene
            self._view = view
            if view not in _VIEW_CACHES:
                store = pose_store.open_store(view, scene_folders()[scene], SCENE_FILES)
                _VIEW_CACHES[view] = (OrderedDict(), {}, store)
            self._cache, self._interactable_cache, self._pose_store = _VIEW_CACHES[view]
            self._cache_size = max(16, CACHE_BYTES // (self.width * self.height * 2))
        f = (self.height / 2) / math.tan(math.radians(self.fieldOfView) / 2)  # fieldOfView is vertical, as Unity
        self._f = f
        self._xn = ((np.arange(self.width) + 0.5 - self.width / 2) / f).astype(np.float32)
        self._yn = (-(np.arange(self.height) + 0.5 - self.height / 2) / f).astype(np.float32)[:, None]
        self._yn_row = self._yn[:, 0].copy()
        self._held = None
        self._horizon, self._yaw, self._standing = 0.0, 0.0, True
        self._constant = self._constant_metadata()
        self._appearance_rng = np.random.default_rng(0)
        self._lighting = appearance.DEFAULT_LIGHT  # a reset brings the original light and materials back, as THOR
        self._set_objects(0)
        init = self.scene["samples"][0]["init_action"]
        self._position = self._snap(init["x"], init["z"])
        self._yaw, self._horizon = float(init["rotation"]) % 360, float(init["horizon"])
        return self._event("Initialize", True, "", {"cameraFarPlane": FAR, "cameraNearPlane": NEAR})

    def stop(self):
        """Nothing to release: the render caches are shared by the process's controllers of the same view."""

    def _set_objects(self, sample_index):
        """Objects of one pose set, and the per-spawn tables (face ids, colour LUTs, metadata templates). They are
        built once per pose set (every reset places pose set 0, then InitialRandomSpawn another); later spawns
        unpickle a copy, so that each spawn has its own objects and metadata dicts, as when they are built."""
        if sample_index in self._spawns:
            self.__dict__.update(pickle.loads(self._spawns[sample_index]))
        else:
            self._build_spawn(sample_index)
            self._spawns[sample_index] = pickle.dumps({name: getattr(self, name) for name in SPAWN_STATE})
        self._sample = sample_index
        self._moved = False  # GetInteractablePoses answers are cached per pose set while no object has moved
        self._objects_changed(look=True)
        self._held = None
        if self.minithorVersion != "v1":
            self._original_materials()

    def _build_spawn(self, sample_index):
        """Set SPAWN_STATE for one pose set (v2: a (pose set, placement variant) pair)."""
        scene = self.scene
        if isinstance(sample_index, tuple):
            self._objects = _vary_placement(_spawn(scene, sample_index[0]), *sample_index)
        else:
            self._objects = _spawn(scene, sample_index)
        recs = scene["receptacles"]
        self._ids = [r["objectId"] for r in recs] + [o["objectId"] for o in self._objects]
        self._n_rec = len(recs)
        self._templates = []
        for r in recs:
            box = r.get("box", _box_corners(r["position"], (0.5, 0.5, 0.5))[0])
            self._templates.append(
                _meta_template(
                    r["objectId"],
                    r["objectType"],
                    f"{r['objectType']}_{hashlib.md5(r['objectId'].encode()).hexdigest()[:8]}",
                    r["position"],
                    _vec(0, 0, 0),
                    box,
                    False,
                    True,
                )
            )
        for o in self._objects:
            self._templates.append(self._object_template(o))
        self._update_object_geometry()
        # face id 0 = nothing, 1..S static faces, then 6 faces per object; instance n = none (structure)
        n = len(self._ids)
        n_static = len(scene["faces"])
        struct = scene["structure"]
        static_inst = np.where(scene["inst"] >= self._n_rec, n, scene["inst"])
        obj_inst = np.repeat(np.arange(self._n_rec, n), self._faces_per_object)
        self._face_inst = np.concatenate([[n], static_inst, obj_inst]).astype(np.int32)
        self._face_rgb = np.concatenate([[[0, 0, 0]], scene["rgb"], self._obj_rgb.reshape(-1, 3)]).astype(np.uint8)
        colours = [_seg_colour(oid) for oid in self._ids] + [(0, 0, 0)]
        struct_colour = {idx: _seg_colour(name) for name, idx in struct.items()}
        seg_static = [struct_colour[i] if i >= self._n_rec else colours[i] for i in scene["inst"]]
        self._face_seg = np.concatenate(
            [[[0, 0, 0]], seg_static, np.repeat(colours[self._n_rec : n], self._faces_per_object, 0)], axis=0
        ).astype(np.uint8)
        self.object_id_to_color = {oid: colours[i] for i, oid in enumerate(self._ids)}
        self.object_id_to_color.update({name: struct_colour[idx] for name, idx in struct.items()})
        self.color_to_object_id = {c: oid for oid, c in self.object_id_to_color.items()}
        self._n_static = n_static

    def _object_template(self, o):
        if self.minithorVersion == "v1":
            faces, _ = _object_box(o)
            corners = np.unique(faces.reshape(-1, 3).round(6), axis=0)
        else:  # the 8 corners of the shape's box
            size, _, centred = OBJECTS.get(o["objectType"], DEFAULT_OBJECT)
            centre = o["position"] + (0.0, 0.0 if centred else size[1] / 2, 0.0)
            corners = _box_corners(centre, size, o["rotation"]["y"])[0]
        return _meta_template(
            o["objectId"],
            o["objectType"],
            o["name"],
            o["position"],
            o["rotation"],
            corners,
            True,
            o["objectType"] in ("Bowl", "Plate", "Pot", "Pan", "Mug", "Cup"),
        )

    def _object_faces(self, obj, centre=None, yaw=None):
        """An object's faces and normals: v1 its box, v2 its type's shape (appearance.shape_faces) or its padded
        box; at its pose, or centred at centre with this yaw (the hand)."""
        size, _, centred = OBJECTS.get(obj["objectType"], DEFAULT_OBJECT)
        if centre is None:
            centre = obj["position"] + (0.0, 0.0 if centred else size[1] / 2, 0.0)
            yaw = obj["rotation"]["y"]
        if self.minithorVersion == "v1":
            return _box_faces(centre, size, yaw)
        return appearance.shape_faces(obj["objectType"], centre, size, yaw) or appearance.pad_box(
            *_box_faces(centre, size, yaw)
        )

    def _update_object_geometry(self):
        fpo = self._faces_per_object
        boxes = [self._object_faces(o) for o in self._objects]
        self._obj_faces = np.array([b[0] for b in boxes]).reshape(-1, fpo, 4, 3)
        self._obj_normals = np.array([b[1] for b in boxes]).reshape(-1, fpo, 3)
        self._obj_centres = np.array([o["position"] for o in self._objects]).reshape(-1, 3)
        rgb = np.array([OBJECTS.get(o["objectType"], DEFAULT_OBJECT)[1] for o in self._objects]).reshape(-1, 1, 3)
        shade = FACE_SHADE if fpo == 6 else np.ones(fpo)  # v2 lights its faces per render (appearance.face_light)
        self._obj_rgb = np.clip(rgb * shade[None, :, None], 0, 255).astype(np.uint8)
        rec_pos = np.array([r["position"] for r in self.scene["receptacles"]]).reshape(-1, 3)
        self._centres = np.concatenate([rec_pos, self._obj_centres])

    # GEOMETRY HELPERS
    def _snap(self, x, z):
        """The nearest reachable cell (AI2-THOR start poses can sit just off the grid)."""
        layout = self.scene["layout"]
        k = int(np.argmin((layout[:, 0] - x) ** 2 + (layout[:, 1] - z) ** 2))
        return np.array([layout[k, 0], AGENT_Y, layout[k, 1]])

    def _reachable(self, x, z):
        i, j = x / CELL, z / CELL
        return abs(i - round(i)) < 0.02 and abs(j - round(j)) < 0.02 and (round(i), round(j)) in self.scene["cells"]

    # ACTIONS
    def step(self, action=None, **kwargs):
        if isinstance(action, dict):
            kwargs = {**action, **kwargs}
            action = kwargs.pop("action", None)
        handler = getattr(self, "_do_" + str(action), None)
        if handler is None:
            raise ValueError(f"Invalid action: {action!r}")
        success, error, ret = handler(**kwargs)
        return self._event(action, success, error, ret)

    def _move(self, angle, moveMagnitude=None, **_):
        mag = self.gridSize if moveMagnitude is None else moveMagnitude
        a = math.radians(self._yaw + angle)
        x, z = self._position[0] + mag * math.sin(a), self._position[2] + mag * math.cos(a)
        if not self._reachable(x, z):
            return (
                False,
                f"Collided with something while moving to ({x:.2f}, {z:.2f}): position is not reachable.",
                None,
            )
        self._position = np.array([round(x / CELL) * CELL, AGENT_Y, round(z / CELL) * CELL])
        return True, "", None

    def _do_MoveAhead(self, **kw):
        return self._move(0, **kw)

    def _do_MoveRight(self, **kw):
        return self._move(90, **kw)

    def _do_MoveBack(self, **kw):
        return self._move(180, **kw)

    def _do_MoveLeft(self, **kw):
        return self._move(270, **kw)

    def _do_RotateRight(self, degrees=None, **_):
        self._yaw = (self._yaw + (self.rotateStepDegrees if degrees is None else degrees)) % 360
        return True, "", None

    def _do_RotateLeft(self, degrees=None, **_):
        self._yaw = (self._yaw - (self.rotateStepDegrees if degrees is None else degrees)) % 360
        return True, "", None

    def _look(self, delta):
        horizon = self._horizon + delta
        if horizon < HORIZON_MIN - 1e-3:
            return False, f"can't look up beyond {-HORIZON_MIN:g} degrees above the forward horizon", None
        if horizon > HORIZON_MAX + 1e-3:
            return False, f"can't look down beyond {HORIZON_MAX:g} degrees below the forward horizon", None
        self._horizon = horizon
        return True, "", None

    def _do_LookUp(self, degrees=30, **_):
        return self._look(-degrees)

    def _do_LookDown(self, degrees=30, **_):
        return self._look(degrees)

    def _do_Pass(self, **_):
        return True, "", None

    def _do_Teleport(self, x=None, y=None, z=None, rotation=None, horizon=None, standing=True, position=None, **_):
        if position is not None:
            x, z = position["x"], position["z"]
        x = self._position[0] if x is None else x
        z = self._position[2] if z is None else z
        if isinstance(rotation, dict):
            rotation = rotation["y"]
        if horizon is not None and not HORIZON_MIN - 1e-3 <= horizon <= HORIZON_MAX + 1e-3:
            return False, f"horizon {horizon} is outside [{HORIZON_MIN:g}, {HORIZON_MAX:g}]", None
        self._position = self._snap(x, z)
        if rotation is not None:
            self._yaw = float(rotation) % 360
        if horizon is not None:
            self._horizon = float(horizon)
        self._standing = bool(standing)
        return True, "", None

    def _do_TeleportFull(self, **kw):
        return self._do_Teleport(**kw)

    def _do_GetReachablePositions(self, **_):
        return True, "", [_vec(round(x, 2), AGENT_Y, round(z, 2)) for x, z in self.scene["layout"]]

    def _do_InitialRandomSpawn(self, randomSeed=0, **_):
        """Re-place the objects: the seed picks one of the scene's real pose sets (seed mod their number); in v2
        also a placement variant of it ((seed // their number) mod PLACEMENT_VARIANTS; 0: the real one), and the
        seed seeds the material and lighting draws that follow."""
        n_sets = len(self.scene["samples"])
        if self.minithorVersion == "v1":
            self._set_objects(int(randomSeed) % n_sets)
        else:
            self._appearance_rng = np.random.default_rng(int(randomSeed))
            self._set_objects((int(randomSeed) % n_sets, int(randomSeed) // n_sets % PLACEMENT_VARIANTS))
        return True, "", None

    def _do_RandomizeMaterials(self, useTrainMaterials=None, useValMaterials=None, useTestMaterials=None,
                               inRoomTypes=None, **_):  # fmt: skip
        """AI2-THOR's RandomizeMaterials: every object a new material of its kind, and the floor, walls and counters
        new ones (v2's look; v1 has one look). MiniThor's materials are one pool: the split flags are accepted."""
        if self.minithorVersion != "v1":
            self._draw_materials(self._appearance_rng)
            self._objects_changed(look=True)
        return True, "", None

    def _do_RandomizeLighting(self, brightness=(0.5, 1.5), randomizeColor=True, hue=(0.0, 1.0),
                              saturation=(0.5, 1.0), synchronized=False, **_):  # fmt: skip
        """AI2-THOR's RandomizeLighting: a new brightness and colour per light (v2's look; v1 has one light)."""
        if self.minithorVersion != "v1":
            args = dict(brightness=brightness, randomizeColor=randomizeColor, hue=hue, saturation=saturation)
            self._lighting = appearance.draw_lighting(self._appearance_rng, synchronized=synchronized, **args)
            self._objects_changed(look=True)
        return True, "", None

    def _do_GetInteractablePoses(
        self, objectId=None, positions=None, rotations=None, horizons=None, standings=None, **_
    ):
        """Agent poses (reachable cell, heading, horizon) from which objectId is visible and within reach: each
        candidate within visibilityDistance and facing the object is rendered, so occlusion counts."""
        if objectId not in self._ids:
            return False, f"Object ID appears to be invalid: {objectId}", None
        k = self._ids.index(objectId)
        rotations = tuple(rotations if rotations is not None else range(0, 360, int(self.rotateStepDegrees)))
        horizons = tuple(horizons if horizons is not None else (-30, 0, 30, 60))
        key = (self._sample, k, rotations, horizons, positions and tuple((p["x"], p["z"]) for p in positions))
        poses = self._interactable_cache.get(key) if not self._moved else None
        if poses is None and not self._moved and self._pose_store is not None:  # another run's answer, on disk
            poses = self._pose_store.get(key)
            if poses is not None:
                self._interactable_cache[key] = poses
        if poses is None:
            poses = self._interactable_poses(k, positions, rotations, horizons)
            if not self._moved:
                self._interactable_cache[key] = poses
                if self._pose_store is not None:
                    self._pose_store.put(key, poses)
        return True, "", [dict(p) for p in poses]

    def _interactable_poses(self, k, positions, rotations, horizons):
        saved = self._position, self._yaw, self._horizon
        cells = self.scene["layout"] if positions is None else [(p["x"], p["z"]) for p in positions]
        centre = self._centres[k]
        half_fov = math.radians(self.fieldOfView) / 2 * max(1.0, self.width / self.height) + 0.35  # + object size
        poses = []
        try:
            for x, z in cells:
                cam_y = AGENT_Y + CAMERA_HEIGHT
                if math.dist((x, cam_y, z), centre) > self.visibilityDistance:
                    continue
                bearing = math.degrees(math.atan2(centre[0] - x, centre[2] - z))
                for rotation in rotations:
                    off = abs((bearing - rotation + 180) % 360 - 180)
                    if math.radians(off) > half_fov:
                        continue
                    for horizon in horizons:
                        self._position, self._yaw, self._horizon = (
                            np.array([x, AGENT_Y, z]),
                            float(rotation),
                            float(horizon),
                        )
                        if self._seen_from_here(k):
                            poses.append(
                                dict(
                                    x=float(x),
                                    y=AGENT_Y,
                                    z=float(z),
                                    rotation=float(rotation),
                                    standing=True,
                                    horizon=float(horizon),
                                )
                            )
        finally:
            self._position, self._yaw, self._horizon = saved
        return poses

    def _seen_from_here(self, k):
        """Whether instance k has a pixel in this pose's render. For an object, only its own faces and the nearer
        objects' drawn after them are painted: the farther ones, painted before, never end on top of its pixels.
        An object none of whose faces reaches the screen has none, and needs no static scene (nor its render, on a
        cache miss)."""
        cam, rot = _camera(self._position, self._yaw, self._horizon)
        if self.minithorVersion != "v1":  # v2: the pose's whole render (depth-tested, so no order to exploit)
            buf = self._compose_v2(cam, rot)[0]
            if k < self._n_rec:
                return bool((np.take(self._face_inst, buf) == k).any())
            first = self._n_static + 1 + self._faces_per_object * (k - self._n_rec)
            return bool(((buf >= first) & (buf < first + self._faces_per_object)).any())
        drawn, obj_planes = self._object_polygons(cam, rot)
        if k < self._n_rec:  # a receptacle is in the static scene: the whole frame decides
            buf = self._compose(drawn, obj_planes, cam)[0]
            return bool((np.take(self._face_inst, buf) == k).any())
        first = next((j for j, (_, fid) in enumerate(drawn) if self._face_inst[fid] == k), None)
        if first is None:
            return False
        static_buf, static_planes = self._static()
        planes = np.concatenate([static_planes, obj_planes.reshape(-1, 3)])
        won = self._ztest(static_buf, drawn[first:], planes, drawn)  # the whole frame's patch, so the same pixels
        return won is not None and bool((self._face_inst[won[3]] == k).any())

    def _do_PickupObject(self, objectId=None, forceAction=False, **_):
        if objectId not in self._ids:
            return False, f"Object ID appears to be invalid: {objectId}", None
        k = self._ids.index(objectId)
        if self._held is not None:
            return False, "Agent hand has something in it already! Can't pick up anything else", None
        if k < self._n_rec:
            return False, f"{objectId} must have the Pickupable property to be picked up.", None
        if not forceAction and not (self._visible[k] and self._distance[k] <= self.visibilityDistance):
            return False, f"{objectId} is not interactable and (perhaps it is occluded by something).", None
        self._held = k
        self._templates[k] = dict(self._templates[k], isPickedUp=True)
        self._moved = True
        self._objects_changed()
        return True, "", None

    def _do_DropHandObject(self, **_):
        if self._held is None:
            return False, "nothing in hand to drop!", None
        k = self._held
        obj = self._objects[k - self._n_rec]
        size, _, centred = OBJECTS.get(obj["objectType"], DEFAULT_OBJECT)
        a = math.radians(self._yaw)
        x, z = self._position[0] + 0.3 * math.sin(a), self._position[2] + 0.3 * math.cos(a)
        floor = self.scene["tops"].get((round(x / CELL), round(z / CELL)), 0.0)  # a counter top or the floor
        obj["position"] = np.array([x, floor + (size[1] / 2 if centred else 0.0), z])
        self._held = None
        self._templates[k] = self._object_template(obj)  # its objectId stays, as in AI2-THOR
        i = k - self._n_rec
        self._obj_faces[i], self._obj_normals[i] = self._object_faces(obj)
        self._obj_centres[i] = obj["position"]
        self._centres[k] = obj["position"]
        self._moved = True
        self._objects_changed()
        return True, "", None

    # RENDERING
    def _pose_key(self):
        """The agent pose the static scene's caches are keyed by (rounded, so a teleport to the same pose hits)."""
        return round(self._position[0], 3), round(self._position[2], 3), round(self._yaw, 2), round(self._horizon, 2)

    def _static(self):
        """Id buffer (int16) and per-face inverse-depth planes of the static scene for this pose (cached)."""
        key = self._pose_key()
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        scene = self.scene
        cam, rot = _camera(self._position, self._yaw, self._horizon)
        planes = np.zeros((len(scene["faces"]) + 1, 3), np.float32)
        planes[1:], front = _planes(scene["faces"], scene["normals"], cam, rot)
        buf = np.zeros((self.height, self.width), np.int32)
        if self.minithorVersion != "v1":  # v2: every face depth-tested (envs/raster.py), no painter's order
            idx = np.flatnonzero(front)
            raster.draw_polygons(buf, planes, (scene["faces"][idx] - cam) @ rot.T, (idx + 1).astype(np.int32),
                                 self._xn, self._yn_row, self._f, NEAR)  # fmt: skip
            return self._keep_static(key, buf, planes)
        polys = self._project_many((scene["faces"] - cam) @ rot.T, front)
        dist = np.linalg.norm(scene["group_centre"] - cam, axis=1)[scene["group"]]
        kinds = scene["group_kind"][scene["group"]]
        boxes = {}
        for k in np.lexsort((-dist, kinds != "shell")):  # shell first, then counters far to near
            if k in polys:
                if kinds[k] == "receptacle":  # they overlap counters: z-test instead of painter's order
                    boxes.setdefault(scene["group"][k], []).append((polys[k], k + 1))
                else:
                    cv2.fillConvexPoly(buf, polys[k], int(k + 1), cv2.LINE_8, SHIFT)
        for box in boxes.values():
            self._draw_ztest(buf, box, planes)
        return self._keep_static(key, buf, planes)

    def _keep_static(self, key, buf, planes):
        hit = (buf.astype(np.int16), planes)
        self._cache[key] = hit
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return hit

    def _project_many(self, q, mask):
        """{face: cv2 points (shifted ints)} for camera-space quads q (n,4,3) under mask that reach the screen."""
        idx = np.flatnonzero(mask)
        qm = q[idx]
        x, y, z = qm[..., 0] * self._f, qm[..., 1] * self._f, qm[..., 2]
        hw, hh = self.width / 2 * z, self.height / 2 * z
        # frustum cull: all corners outside one side plane (or behind the near plane)
        out = (x < -hw).all(1) | (x > hw).all(1) | (y < -hh).all(1) | (y > hh).all(1) | (z < NEAR).all(1)
        ahead = ~out & (z >= NEAR).all(1)
        qa = qm[ahead]
        u = self.width / 2 + self._f * qa[..., 0] / qa[..., 2]
        v = self.height / 2 - self._f * qa[..., 1] / qa[..., 2]
        pts = np.round((np.stack([u, v], -1) - 0.5) * (1 << SHIFT)).astype(np.int32)
        polys = dict(zip(idx[ahead].tolist(), pts))
        for k in idx[~out & ~ahead]:  # crossing the near plane: clip (floor, walls, boxes beside the camera)
            poly = self._project(q[k])
            if poly is not None:
                polys[int(k)] = poly
        return polys

    def _project(self, q):
        """One camera-space polygon -> cv2 points, clipped at the near plane; None if off screen."""
        q = _clip_near(q)
        u = self.width / 2 + self._f * q[:, 0] / q[:, 2]
        v = self.height / 2 - self._f * q[:, 1] / q[:, 2]
        if u.max() < 0 or v.max() < 0 or u.min() > self.width or v.min() > self.height:
            return None
        return np.round((np.stack([u, v], 1) - 0.5) * (1 << SHIFT)).astype(np.int32)

    def _inv_depth(self, ids, planes, x0=0, y0=0):
        """1/depth per pixel from each face's plane (linear in the normalised pixel coordinates)."""
        h, w = ids.shape
        return (
            np.take(planes[:, 0], ids) * self._xn[x0 : x0 + w]
            + np.take(planes[:, 1], ids) * self._yn[y0 : y0 + h]
            + np.take(planes[:, 2], ids)
        )

    def _draw_ztest(self, buf, polys, planes):
        """Draw polygons into buf where they are nearer than what it holds, over their bounding patch."""
        won = self._ztest(buf, polys, planes, polys)
        if won is not None:
            cur, rows, cols, ids = won
            cur[rows, cols] = ids

    def _ztest(self, buf, polys, planes, bounds):
        """Paint polygons in order over the patch that bounds' polygons span; the patch of buf and the (rows, cols,
        face ids) in it of the painted pixels nearer than what buf holds there (None if the patch is off screen)."""
        pts = np.concatenate([p for p, _ in bounds]) >> SHIFT
        (x0, y0), (x1, y1) = pts.min(0).tolist(), pts.max(0).tolist()
        x0, y0, x1, y1 = max(x0 - 1, 0), max(y0 - 1, 0), min(x1 + 2, self.width), min(y1 + 2, self.height)
        if x1 <= x0 or y1 <= y0:
            return None
        patch = np.zeros((y1 - y0, x1 - x0), np.int32)
        offset = np.array([x0, y0], np.int32) << SHIFT
        for poly, fid in polys:  # painter's order among the polygons themselves
            cv2.fillConvexPoly(patch, poly - offset, int(fid), cv2.LINE_8, SHIFT)
        cur = buf[y0:y1, x0:x1]
        rows, cols = np.nonzero(patch)  # test only the covered pixels: objects cover little of their patch
        ids, old = patch[rows, cols], cur[rows, cols]
        xn, yn = self._xn[cols + x0], self._yn[rows + y0, 0]
        d = planes[ids] - planes[old]  # all three plane coefficients in one gather each
        nearer = d[:, 0] * xn + d[:, 1] * yn + d[:, 2] > 0
        return cur, rows[nearer], cols[nearer], ids[nearer]

    def _render(self):
        """Per-pixel face ids: the cached static scene, then every object face z-tested against it."""
        cam, rot = _camera(self._position, self._yaw, self._horizon)
        if self.minithorVersion != "v1":
            return self._compose_v2(cam, rot)
        return self._compose(*self._object_polygons(cam, rot), cam)

    def _compose_v2(self, cam, rot):
        """v2: the cached static scene's id buffer with the objects' front faces depth-tested over it."""
        static_buf, static_planes = self._static()
        faces, front, obj_planes, kept, _ = self._kept_object_faces(cam, rot)
        fpo = self._faces_per_object
        planes = np.concatenate([static_planes, obj_planes.reshape(-1, 3)])
        buf = static_buf.astype(np.int32)
        fronts = np.flatnonzero(front)
        ids = (self._n_static + 1 + fpo * kept[fronts // fpo] + fronts % fpo).astype(np.int32)
        raster.draw_polygons(buf, planes, (faces[fronts] - cam) @ rot.T, ids, self._xn, self._yn_row, self._f, NEAR)
        return buf, planes, cam

    def _compose(self, drawn, obj_planes, cam):
        """The cached static scene's id buffer with the objects' polygons (drawn) z-tested over it."""
        static_buf, static_planes = self._static()
        buf = static_buf.astype(np.int32)
        planes = np.concatenate([static_planes, obj_planes.reshape(-1, 3)])
        if drawn:
            self._draw_ztest(buf, drawn, planes)
        return buf, planes, cam

    def _kept_object_faces(self, cam, rot):
        """The faces (n, 4, 3) of the objects that may reach the screen (the held one's in the hand), which of them
        face the camera, every object face's plane (unkept objects': zero), the kept objects' indices, and every
        object centre in camera coordinates."""
        obj_faces, obj_normals, obj_centres = self._held_in_hand(cam, rot)
        # cull whole objects outside the view cone first (0.3 m covers the largest object's half diagonal)
        c = (obj_centres - cam) @ rot.T
        r = 0.3 * self._f
        keep = (
            (c[:, 2] > -0.3)
            & (np.abs(c[:, 0] * self._f) < c[:, 2] * self.width / 2 + r)
            & (np.abs(c[:, 1] * self._f) < c[:, 2] * self.height / 2 + r + 0.3 * self._f)
        )
        kept = np.flatnonzero(keep)
        faces = obj_faces[kept].reshape(-1, 4, 3)
        fpo = self._faces_per_object
        obj_planes = np.zeros((len(self._objects), fpo, 3), np.float32)
        kept_planes, front = _planes(faces, obj_normals[kept].reshape(-1, 3), cam, rot)
        obj_planes[kept] = kept_planes.reshape(-1, fpo, 3)
        return faces, front, obj_planes, kept, c

    def _object_polygons(self, cam, rot):
        """The objects' faces on screen as (cv2 points, face id) far to near, and every object face's plane."""
        faces, front, obj_planes, kept, c = self._kept_object_faces(cam, rot)
        fpo = self._faces_per_object
        polys = self._project_many((faces - cam) @ rot.T, front)
        dist = np.linalg.norm(c, axis=1)
        base = self._n_static + 1
        order = sorted(polys, key=lambda k: -dist[kept[k // fpo]])  # objects far to near
        return [(polys[k], base + fpo * kept[k // fpo] + k % fpo) for k in order], obj_planes

    def _held_in_hand(self, cam, rot):
        """The objects' faces, normals and centres for this render, the held object's moved to the hand."""
        if self._held is None:
            return self._obj_faces, self._obj_normals, self._obj_centres
        i = self._held - self._n_rec
        hand = cam + HAND_OFFSET @ rot  # rot's rows are the camera's axes in world coordinates
        faces, normals, centres = self._obj_faces.copy(), self._obj_normals.copy(), self._obj_centres.copy()
        faces[i], normals[i] = self._object_faces(self._objects[i], hand, self._yaw)
        centres[i] = hand
        return faces, normals, centres

    def _images(self):
        """This pose's (frame, instance buffer, pixels per instance, depth, segmentation source, camera centre), from
        the pose cache when the objects have not changed since it was drawn. The frame and depth, which Event exposes,
        are the caller's own copies, so that changing them changes no later event; the segmentation source (face
        colours, face-id buffer) is only read, and each Event draws its own frame from it."""
        settings = self.renderDepthImage, self.renderInstanceSegmentation
        key = (*self._position.tolist(), self._yaw, self._horizon, *settings)
        hit = self._pose_cache.get(key)
        if hit is None:
            hit = self._pose_cache[key] = self._draw_images()
            if len(self._pose_cache) > POSE_CACHE_SIZE:
                self._pose_cache.popitem(last=False)
        else:
            self._pose_cache.move_to_end(key)
        frame, inst, counts, depth, seg, cam = hit
        return frame.copy(), inst, counts, _copy(depth), seg, cam  # seg: what Event computes its frame from

    def _draw_images(self):
        """Render this pose and look up its images (what _images keeps)."""
        buf, planes, cam = self._render()
        if self.minithorVersion != "v1":
            return self._shade_v2(buf, planes, cam)
        inst = np.take(self._face_inst, buf)
        counts = np.bincount(inst.ravel(), minlength=len(self._ids) + 1)
        depth = None
        if self.renderDepthImage:
            inv = self._inv_depth(buf, planes)
            depth = np.where(inv > 0, 1.0 / np.maximum(inv, 1e-6), FAR).astype(np.float32)
        seg = (self._face_seg, buf) if self.renderInstanceSegmentation else None
        frame = np.take(self._face_rgb, buf, axis=0)
        return frame, inst, counts, depth, seg, cam

    # V2'S LOOK (envs/appearance.py): materials per instance and structure, lights, textures
    def _original_materials(self):
        """The materials a spawn starts with: drawn per instance from its name, so the same instance looks the same
        after every reset (AI2-THOR's reset restores the original materials); structures take their first."""
        self._draw_materials(None)

    def _draw_materials(self, rng):
        """Per face id: base colour, texture, period and contrast (v2). rng None: the original materials."""
        n_static, fpo = len(self.scene["faces"]), self._faces_per_object
        n = 1 + n_static + fpo * len(self._objects)
        base, texture = np.zeros((n, 3), np.float32), np.zeros(n, np.int32)  # face id 0 (nothing) stays black
        period, contrast = np.ones(n, np.float32), np.zeros(n, np.float32)
        for k, material in enumerate(self._static_materials(rng)):
            base[1 + k], texture[1 + k], period[1 + k], contrast[1 + k] = material
        for i, o in enumerate(self._objects):
            own = rng or np.random.default_rng(int(hashlib.md5(o["name"].encode()).hexdigest()[:8], 16))
            faces = slice(1 + n_static + fpo * i, 1 + n_static + fpo * (i + 1))
            base[faces], texture[faces], period[faces], contrast[faces] = appearance.draw_object_material(
                o["objectType"], own
            )
        self._materials = dict(base=base, texture=texture, period=period, contrast=contrast)

    def _static_materials(self, rng):
        """The material of each static face: one per structure (floor, walls, ceiling, counters) and per drawn
        receptacle (its v1 colour, jittered, faintly textured)."""
        scene = self.scene
        names = {idx: name for name, idx in scene["structure"].items()}
        kinds = scene["group_kind"][scene["group"]]
        drawn = {}
        for k in range(len(scene["faces"])):
            inst = int(scene["inst"][k])
            key = "Counter" if kinds[k] == "counter" else names[inst] if kinds[k] == "shell" else inst
            if key not in drawn and isinstance(key, str):
                drawn[key] = appearance.draw_structure_material(key, rng)
            elif key not in drawn:
                rgb = np.array(RECEPTACLES[scene["receptacles"][inst]["objectType"]][1], float)
                jitter = 1.0 if rng is None else rng.uniform(0.85, 1.15)
                texture, period, contrast = appearance.RECEPTACLE_TEXTURE
                drawn[key] = (rgb * jitter, appearance.TEXTURES.index(texture), period, contrast)
            yield drawn[key]

    def _look_tables(self):
        """Per face id, for the objects' resting poses: lit colour, tangents and texture origins (v2). Kept until
        an object, a material or the light changes."""
        if self._look_state is None:
            normals = np.concatenate([[[0.0, 0.0, 0.0]], self.scene["normals"], self._obj_normals.reshape(-1, 3)])
            origins = np.concatenate(
                [np.zeros((1 + len(self.scene["faces"]), 3)), np.repeat(self._obj_centres, self._faces_per_object, 0)]
            )
            lit = (self._materials["base"] * appearance.face_light(normals, self._lighting)).astype(np.float32)
            self._look_state = (lit, *appearance.tangents(normals), origins)
        return self._look_state

    def _shade_v2(self, buf, planes, cam):
        """v2's images in one pass over the face ids (envs/raster.py): each pixel its face's material under the
        lights, times its texture at the surface point; its instance; depth and segmentation where asked for."""
        _, rot = _camera(self._position, self._yaw, self._horizon)
        lit, t1, t2, origins = self._look_tables()
        m = self._materials
        if self._held is not None:  # the held object's faces are in the hand: lit and textured there
            i, fpo = self._held - self._n_rec, self._faces_per_object
            hand = cam + HAND_OFFSET @ rot
            _, normals = self._object_faces(self._objects[i], hand, self._yaw)
            rows = slice(1 + len(self.scene["faces"]) + fpo * i, 1 + len(self.scene["faces"]) + fpo * (i + 1))
            lit, t1, t2, origins = lit.copy(), t1.copy(), t2.copy(), origins.copy()
            lit[rows] = m["base"][rows] * appearance.face_light(normals, self._lighting)
            t1[rows], t2[rows] = appearance.tangents(normals)
            origins[rows] = hand
        coefficients = np.empty((len(t1), 8), np.float32)
        raster.texture_coefficients(t1, t2, origins, m["period"], cam, rot, coefficients)
        noise = appearance.NOISE_TABLE
        shading = (planes, self._xn, self._yn_row, lit, m["texture"], m["contrast"], coefficients, noise)
        frame = self._static_frame(buf, shading)
        raster.shade(buf, *shading, self._n_static + 1, frame)  # the objects' pixels over the static scene's
        h, w = buf.shape
        counts = np.zeros(len(self._ids) + 1, np.int64)
        inst = np.empty((h, w) if self.renderInstanceSegmentation else (1, 1), np.int32)  # the masks' source
        depth = np.empty((h, w) if self.renderDepthImage else (1, 1), np.float32)
        no_seg = np.empty((1, 1, 3), np.uint8)  # Event draws the segmentation frame from buf when it is read
        raster.look_up(buf, planes, self._xn, self._yn_row, self._face_inst, inst, counts, depth, self._face_seg,
                       no_seg, np.float32(FAR))  # fmt: skip
        segmented, depth = self.renderInstanceSegmentation, depth if self.renderDepthImage else None
        return frame, inst if segmented else None, counts, depth, (self._face_seg, buf) if segmented else None, cam

    def _static_frame(self, buf, shading):
        """A copy of this pose's static scene in RGB, shaded once per pose while the materials and the light stay
        (most of a frame's pixels; a step then shades only the objects' pixels over it)."""
        key = self._pose_key()
        frame = self._static_rgb.get(key)
        if frame is None:
            static_buf = self._static()[0]
            frame = np.zeros((*buf.shape, 3), np.uint8)
            raster.shade(static_buf, *shading, 1, frame)
            self._static_rgb[key] = frame
            if len(self._static_rgb) > max(1, STATIC_RGB_BYTES // frame.nbytes):
                self._static_rgb.popitem(last=False)
        else:
            self._static_rgb.move_to_end(key)
        return frame.copy()

    def _objects_changed(self, look=False):
        """Forget the pose cache's images (and v2's lit face tables): an object was placed, picked up or dropped,
        or (look) a material or the light changed, which also forgets v2's shaded static scenes."""
        self._pose_cache = OrderedDict()
        self._look_state = None
        if look:
            self._static_rgb = OrderedDict()

    def _event(self, action, success, error, action_return):
        frame, inst, counts, depth, seg, cam = self._images()
        n = len(self._ids)
        self._distance = np.linalg.norm(self._centres - cam, axis=1)
        self._visible = (counts[:n] > 0) & (self._distance <= self.visibilityDistance)
        objects = [
            dict(t, visible=v, distance=d)
            for t, v, d in zip(self._templates, self._visible.tolist(), self._distance.round(4).tolist())
        ]
        if self._held is not None:
            objects[self._held]["visible"] = False
        return self._finish(action, success, error, action_return, objects, frame, depth, seg, inst, counts, cam)

    def _constant_metadata(self):
        """The metadata fields that never change within a scene (copied into each event)."""
        (x0, z0), (x1, z1) = self.scene["lo"], self.scene["hi"]
        bounds = np.array([[x, y, z] for x in (x0, x1) for y in (0.0, WALL_HEIGHT) for z in (z0, z1)])
        return {
            "isSceneAtRest": True,
            "fov": float(self.fieldOfView),
            "cameraOrthSize": 0.0,
            "thirdPartyCameras": [],
            "collided": False,
            "collidedObjects": [],
            "sceneName": self.scene["name"],
            "errorCode": None,
            "screenWidth": self.width,
            "screenHeight": self.height,
            "agentId": 0,
            "colors": None,
            "colorBounds": None,
            "flatSurfacesOnGrid": [],
            "distances": [],
            "normals": [],
            "isOpenableGrid": [],
            "segmentedObjectIds": [],
            "objectIdsInBox": [],
            "actionIntReturn": 0,
            "actionFloatReturn": 0.0,
            "actionStringsReturn": [],
            "actionFloatsReturn": [],
            "actionVector3sReturn": [],
            "visibleRange": None,
            "currentTime": 0.0,
            "sceneBounds": {
                "cornerPoints": bounds.tolist(),
                "center": _vec(*bounds.mean(0)),
                "size": _vec(*(bounds.max(0) - bounds.min(0))),
            },
        }

    def _finish(self, action, success, error, action_return, objects, frame, depth, seg, inst, counts, cam):
        held = self._templates[self._held] if self._held is not None else None
        metadata = dict(self._constant)
        metadata.update(
            {
                "objects": objects,
                "agent": {
                    "name": "agent",
                    "position": _vec(*self._position),
                    "rotation": _vec(0.0, self._yaw, 0.0),
                    "cameraHorizon": float(self._horizon),
                    "isStanding": self._standing,
                    "inHighFrictionArea": False,
                },
                "heldObjectPose": {
                    "position": held["position"] if held else _vec(0, 0, 0),
                    "rotation": held["rotation"] if held else _vec(0, 0, 0),
                    "localPosition": _vec(0, -0.25, 0.5) if held else _vec(0, 0, 0),
                    "localRotation": _vec(0, 0, 0),
                },
                "cameraPosition": _vec(*cam),
                "inventoryObjects": [{"objectId": held["objectId"], "objectType": held["objectType"]}] if held else [],
                "lastAction": action,
                "errorMessage": error,
                "lastActionSuccess": bool(success),
                "actionReturn": action_return,
            }
        )
        masks = inst if self.renderInstanceSegmentation else None
        self.last_event = Event(metadata, frame, depth, seg, masks, self._ids, counts)
        return self.last_event
