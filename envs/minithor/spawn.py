"""Placing the objects: the pickupable objects of one of a scene's real pose sets, v2's placement variants of a
pose set, and an object's box."""

import hashlib

import numpy as np

from envs.minithor.geometry import _box_faces
from envs.minithor.metadata import _vec
from envs.minithor.objects import DEFAULT_OBJECT, OBJECTS, object_id

# v2's InitialRandomSpawn: a seed's pose set is seed mod 25 and its placement variant (seed // 25) mod this; variant
# 0 is the real pose set, the others swap the real positions between objects of a size class (as AI2-THOR's
# InitialRandomSpawn places the same objects elsewhere for each seed)
PLACEMENT_VARIANTS = 8
SIZE_CLASSES = (0.12, 0.22)  # an object's largest side (m) below the first: small, below the second: medium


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
