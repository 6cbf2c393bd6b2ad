"""The static kitchen geometry: the grid, oriented boxes and their faces, counter blocks derived from where the
pose sets put objects, the room's floor, walls and ceiling, and the receptacles drawn as boxes, as flat face
arrays of the scene (_static_geometry)."""

import math

import numpy as np

from envs.minithor.objects import DEFAULT_OBJECT, OBJECTS

CELL = 0.25  # the grid of the ALFRED layouts
WALL_HEIGHT = 2.6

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
FLOOR_RGB, WALL_RGB, CEILING_RGB, COUNTER_RGB = (150, 130, 110), (200, 205, 195), (235, 235, 235), (185, 180, 170)
STRUCTURE_IDS = ("Floor", "Wall", "Ceiling", "Counter")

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


def _box_corners(centre, size, yaw=0.0):
    """8 world corners of a box rotated by yaw (degrees, Unity's y rotation) about its centre."""
    local = BOX_CORNER_SIGNS * np.asarray(size, float)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # local x,z -> world (left-handed y rotation)
    return np.asarray(centre, float) + local @ rot.T, rot


def _box_faces(centre, size, yaw=0.0):
    corners, rot = _box_corners(centre, size, yaw)
    return corners[BOX_FACES], BOX_NORMALS @ rot.T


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
