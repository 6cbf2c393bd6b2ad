# MiniThor physics, rendering and metadata checks (envs/minithor/); hand-chosen cells from envs/scenes/FloorPlan1.
import hashlib
import json
import os
import re
import subprocess
import sys

import cv2
import jsonschema
import numpy as np
import pytest

from envs import minithor, minithor_tools, thor
from envs.catalog import available_scenes
from envs.minithor import AGENT_Y, Controller

SCHEMA = os.path.join(os.path.dirname(__file__), "..", "envs", "scenes", "ai2thor-metadata-schema.json")


def make_controller(version):
    """FloorPlan1 at 64x64 with depth and segmentation, in one of MiniThor's looks (v2: after AI2-THOR's
    RandomizeMaterials and RandomizeLighting, as envs/thor.py sends them)."""
    c = Controller(scene="FloorPlan1", width=64, height=64, renderInstanceSegmentation=True, renderDepthImage=True,
                   minithorVersion=version)  # fmt: skip
    if version == "v2":
        c.step(action="RandomizeMaterials")
        c.step(action="RandomizeLighting", **thor.LIGHTING)
    return c


@pytest.fixture(params=["v1", "v2"])
def c(request):
    return make_controller(request.param)


def teleport(c, x, z, rotation, horizon=0):
    return c.step(action="TeleportFull", x=x, y=AGENT_Y, z=z, rotation=rotation, horizon=horizon, standing=True)


def test_scenes_are_found_from_the_data_folder():
    assert available_scenes() == [f"FloorPlan{n}" for n in range(1, 26)]
    with pytest.raises(ValueError, match="FloorPlan1"):
        Controller(scene="FloorPlan999")


def test_bounding_boxes_have_the_8_corners_of_ai2thor(c):
    """AI2-THOR's cornerPoints are a box's 8 corners; the axis-aligned box's span its min and max on each axis."""
    for o in c.last_event.metadata["objects"]:
        aabb = np.array(o["axisAlignedBoundingBox"]["cornerPoints"])
        assert aabb.shape == (8, 3), (o["objectId"], aabb.shape)
        lo, hi = aabb.min(0), aabb.max(0)
        assert {tuple(p) for p in aabb} == {
            (x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])
        }
        size = o["axisAlignedBoundingBox"]["size"]
        np.testing.assert_allclose(hi - lo, [size["x"], size["y"], size["z"]], atol=1e-3)
        if o["pickupable"]:
            assert len(o["objectOrientedBoundingBox"]["cornerPoints"]) == 8


def test_unknown_action_raises(c):
    with pytest.raises(ValueError):
        c.step(action="Fly")
    with pytest.raises(ValueError):
        c.step(dict(action="Fly"))


def test_blocked_moves_at_the_grid_edge(c):
    # (1.75, -2.0) is FloorPlan1's corner cell: x=2.0 and z=-2.25 are off the grid, (1.5, -2.0) is on it
    teleport(c, 1.75, -2.0, rotation=90)
    e = c.step(action="MoveAhead")  # facing +x
    assert not e.metadata["lastActionSuccess"] and e.metadata["errorMessage"]
    assert e.metadata["agent"]["position"]["x"] == pytest.approx(1.75)
    e = c.step(action="MoveRight")  # right of +x is -z
    assert not e.metadata["lastActionSuccess"]
    e = c.step(action="MoveBack")
    assert e.metadata["lastActionSuccess"]
    assert (e.metadata["agent"]["position"]["x"], e.metadata["agent"]["position"]["z"]) == pytest.approx((1.5, -2.0))
    e = c.step(dict(action="MoveLeft"))  # left of +x is +z: (1.5, -1.75)
    assert e.metadata["lastActionSuccess"]
    assert e.metadata["agent"]["position"]["z"] == pytest.approx(-1.75)


def test_rotation(c):
    teleport(c, 0.75, 0.0, rotation=0)
    assert c.step(action="RotateRight").metadata["agent"]["rotation"]["y"] == pytest.approx(90)
    assert c.step(action="RotateLeft", degrees=180).metadata["agent"]["rotation"]["y"] == pytest.approx(270)
    assert c.step(action="RotateLeft").metadata["agent"]["rotation"]["y"] == pytest.approx(180)


def test_horizon_limits(c):
    teleport(c, 0.75, 0.0, rotation=0, horizon=-30)
    assert not c.step(action="LookUp").metadata["lastActionSuccess"]
    horizons = [c.step(action="LookDown").metadata for _ in range(3)]
    assert [m["agent"]["cameraHorizon"] for m in horizons] == [0, 30, 60]
    e = c.step(action="LookDown")
    assert not e.metadata["lastActionSuccess"] and e.metadata["agent"]["cameraHorizon"] == 60
    assert e.metadata["errorMessage"]


def test_off_grid_start_snaps_to_the_nearest_cell():
    c = Controller(scene="FloorPlan2", width=32, height=32)
    pos = c.last_event.metadata["agent"]["position"]  # ALFRED's first start pose is (-2.75, 3.0), off the grid
    reachable = {(p["x"], p["z"]) for p in c.step(action="GetReachablePositions").metadata["actionReturn"]}
    assert (pos["x"], pos["z"]) in reachable
    assert abs(pos["x"] + 2.75) + abs(pos["z"] - 3.0) <= 0.5


def test_reachable_positions_equal_the_layout(c):
    e = c.step(action="GetReachablePositions")
    layout = np.load(os.path.join(os.path.dirname(__file__), "..", "envs", "scenes", "FloorPlan1", "layout.npy"))
    got = sorted((p["x"], p["z"]) for p in e.metadata["actionReturn"])
    assert got == sorted((round(x, 2), round(z, 2)) for x, z in layout)
    assert all(p["y"] == pytest.approx(AGENT_Y) for p in e.metadata["actionReturn"])


def find_pickup_pose(c, max_distance, min_distance=0.0):
    """A reachable pose and a pickupable object that is visible from it within the given camera distance."""
    for p in c.step(action="GetReachablePositions").metadata["actionReturn"]:
        for rotation in (0, 90, 180, 270):
            for horizon in (30, 60):
                e = teleport(c, p["x"], p["z"], rotation, horizon)
                for o in e.metadata["objects"]:
                    if o["pickupable"] and o["visible"] and min_distance <= o["distance"] <= max_distance:
                        return p, rotation, horizon, o
    raise AssertionError("no pose sees a pickupable object")


def test_pickup_only_when_visible_and_close_then_drop(c):
    p, rotation, horizon, o = find_pickup_pose(c, 1.2)
    oid = o["objectId"]
    e = c.step(action="PickupObject", objectId=oid)
    assert e.metadata["lastActionSuccess"], e.metadata["errorMessage"]
    assert e.metadata["inventoryObjects"] == [{"objectId": oid, "objectType": o["objectType"]}]
    held = next(x for x in e.metadata["objects"] if x["objectId"] == oid)
    assert held["isPickedUp"] and not held["visible"]
    # as in AI2-THOR, the hand (and what it holds) stays in camera view: below the centre, the same after a turn
    mask = e.instance_masks[oid]
    rows, cols = np.nonzero(mask)
    assert rows.mean() > mask.shape[0] / 2 and abs(cols.mean() - mask.shape[1] / 2) < 2
    assert np.array_equal(c.step(action="RotateRight").instance_masks[oid], mask)
    c.step(action="RotateLeft")
    assert not c.step(action="PickupObject", objectId=oid).metadata["lastActionSuccess"]  # hand full
    e = c.step(action="DropHandObject")
    assert e.metadata["lastActionSuccess"] and e.metadata["inventoryObjects"] == []
    dropped = next(x for x in e.metadata["objects"] if x["objectId"] == oid)
    assert not dropped["isPickedUp"] and dropped["position"] != o["position"]
    assert not c.step(action="DropHandObject").metadata["lastActionSuccess"]  # nothing to drop
    # too far: the same kind of object seen beyond visibilityDistance (1.5 m) cannot be picked up
    c.step(action="InitialRandomSpawn", randomSeed=0)
    far = next((x for x in c.last_event.metadata["objects"] if x["pickupable"] and x["distance"] > 1.6), None)
    assert far is not None and not far["visible"]
    e = c.step(action="PickupObject", objectId=far["objectId"])
    assert not e.metadata["lastActionSuccess"] and e.metadata["errorMessage"]
    # forceAction skips the visibility check, but not the object's existence
    assert c.step(action="PickupObject", objectId=far["objectId"], forceAction=True).metadata["lastActionSuccess"]
    c.step(action="DropHandObject")
    assert not c.step(action="PickupObject", objectId="Mug|+09.00|+09.00|+09.00", forceAction=True).metadata[
        "lastActionSuccess"
    ]


def test_a_pose_seen_again_looks_as_when_first_drawn(c, monkeypatch):
    """The pose cache (coming back to a pose, the images are not drawn again) gives what a fresh render gives:
    the same images as a Controller without it, a new frame once the object is picked up or dropped, and events
    whose arrays are their own."""
    p, rotation, horizon, o = find_pickup_pose(c, 1.2)
    turn_back = [dict(action="RotateRight"), dict(action="RotateLeft")]
    actions = turn_back + [dict(action="PickupObject", objectId=o["objectId"])] + turn_back
    actions += [dict(action="DropHandObject")] + turn_back

    def run(controller):
        return [teleport(controller, p["x"], p["z"], rotation, horizon)] + [controller.step(**a) for a in actions]

    cached = run(c)
    monkeypatch.setattr(minithor.render, "POSE_CACHE_SIZE", 0)
    fresh = run(make_controller(c.minithorVersion))
    for a, b in zip(cached, fresh):
        for image in ("frame", "depth_frame", "instance_segmentation_frame"):
            assert np.array_equal(getattr(a, image), getattr(b, image))
        assert json.dumps(a.metadata, sort_keys=True) == json.dumps(b.metadata, sort_keys=True)
        assert a.instance_masks.keys() == b.instance_masks.keys()
        assert all(np.array_equal(m, b.instance_masks[k]) for k, m in a.instance_masks.items())
    start, held, dropped = cached[0], cached[5], cached[8]  # the same pose: as it was, holding, after the drop
    assert np.array_equal(cached[2].frame, start.frame)
    assert not np.array_equal(held.frame, start.frame) and not np.array_equal(dropped.frame, held.frame)
    dropped.frame[:] = 0  # changes no later event of the same pose
    assert np.array_equal(c.step(action="RotateRight").frame, cached[7].frame)
    assert np.array_equal(c.step(action="RotateLeft").frame, fresh[8].frame)


def test_a_spawn_places_its_pose_set_afresh(c):
    """InitialRandomSpawn with a seed places that pose set as it is, whatever moved since or was done to an
    earlier event's metadata (each spawn has its own objects and metadata)."""
    p, rotation, horizon, o = find_pickup_pose(c, 1.2)
    placed = c.step(action="InitialRandomSpawn", randomSeed=0).metadata["objects"]
    before = json.dumps(placed)
    placed[-1]["position"]["x"] += 1.0
    placed[-1]["axisAlignedBoundingBox"]["cornerPoints"].clear()
    assert c.step(action="PickupObject", objectId=o["objectId"]).metadata["lastActionSuccess"]
    c.step(action="MoveAhead")
    assert c.step(action="DropHandObject").metadata["lastActionSuccess"]
    teleport(c, p["x"], p["z"], rotation, horizon)
    assert json.dumps(c.step(action="InitialRandomSpawn", randomSeed=0).metadata["objects"]) == before


def test_not_visible_when_turned_away(c):
    p, rotation, horizon, o = find_pickup_pose(c, 1.2)
    teleport(c, p["x"], p["z"], (rotation + 180) % 360, horizon)
    e = c.step(action="PickupObject", objectId=o["objectId"])
    seen = next(x for x in c.last_event.metadata["objects"] if x["objectId"] == o["objectId"])
    assert not seen["visible"] and not e.metadata["lastActionSuccess"]


def test_receptacles_and_object_ids(c):
    objects = c.last_event.metadata["objects"]
    ids = [o["objectId"] for o in objects]
    assert len(ids) == len(set(ids))
    assert "Cabinet|+00.68|+00.50|-02.20" in ids and "Sink|-01.90|+00.97|-01.50|SinkBasin" in ids
    for o in objects:
        if o["pickupable"]:
            t, x, y, z = o["objectId"].split("|")[:4]
            assert t == o["objectType"] and o["name"].startswith(t + "_") and len(o["name"]) == len(t) + 9
            assert all(len(v) == 6 and v[0] in "+-" for v in (x, y, z))
            assert float(x) == pytest.approx(o["position"]["x"], abs=0.006)


def test_determinism():
    def run(seed):
        c = Controller(scene="FloorPlan1", width=48, height=48, renderInstanceSegmentation=True)
        c.step(action="InitialRandomSpawn", randomSeed=seed)
        frames, metas = [], []
        for a in ["MoveAhead", "RotateLeft", "LookDown", "MoveAhead", "RotateRight", "MoveAhead"]:
            e = c.step(action=a)
            frames.append(e.frame.copy())
            metas.append(json.dumps(e.metadata, sort_keys=True))
        return frames, metas, {o["objectId"] for o in e.metadata["objects"] if o["pickupable"]}

    f1, m1, ids1 = run(3)
    f2, m2, ids2 = run(3)
    assert all((a == b).all() for a, b in zip(f1, f2)) and m1 == m2
    _, _, ids3 = run(4)
    assert ids1 != ids3


def test_frames_masks_depth_and_visibility_agree(c):
    checked = 0
    for p, rotation, horizon in [
        ((0.75, 0.0), 180, 30),
        ((0.0, -1.0), 180, 30),
        ((-0.75, -0.5), 270, 30),
        ((0.75, -1.25), 270, 60),
    ]:
        e = teleport(c, p[0], p[1], rotation, horizon)
        assert e.frame.shape == (64, 64, 3) and e.frame.dtype == np.uint8
        assert e.depth_frame.shape == (64, 64) and e.depth_frame.dtype == np.float32
        assert np.isfinite(e.depth_frame).all() and (e.depth_frame > 0).all()
        for o in e.metadata["objects"]:
            mask = e.instance_masks.get(o["objectId"])
            assert o["visible"] == (mask is not None and o["distance"] <= 1.5)
            if mask is None:
                continue
            checked += 1
            colour = np.array(c.object_id_to_color[o["objectId"]], np.uint8)
            assert (e.instance_segmentation_frame[mask] == colour).all()
            assert ((e.instance_segmentation_frame == colour).all(-1) == mask).all()
            x1, y1, x2, y2 = e.instance_detections2D[o["objectId"]]
            rows, cols = np.nonzero(mask)
            assert (x1, y1, x2, y2) == (cols.min(), rows.min(), cols.max(), rows.max())
    assert checked > 5


def test_depth_and_segmentation_only_on_request():
    c = Controller(scene="FloorPlan3", width=32, height=24)
    e = c.last_event
    assert e.frame.shape == (24, 32, 3) and e.depth_frame is None and e.instance_segmentation_frame is None
    c2 = Controller(scene="FloorPlan3", width=32, height=24, renderDepthImage=True, quality="Very Low")
    assert (c2.last_event.frame == e.frame).all() and c2.last_event.depth_frame.shape == (24, 32)


def test_metadata_validates_against_ai2thor_schema(c):
    with open(SCHEMA) as f:
        schema = json.load(f)
    events = [
        c.last_event,
        c.step(action="MoveAhead"),
        c.step(action="RotateLeft"),
        c.step(action="LookUp"),
        c.step(action="InitialRandomSpawn", randomSeed=7),
        c.step(action="Pass"),
        c.step(action="DropHandObject"),
        c.step(action="GetReachablePositions"),
    ]
    p, rotation, horizon, o = find_pickup_pose(c, 1.4)
    events.append(c.step(action="PickupObject", objectId=o["objectId"]))
    assert events[-1].metadata["lastActionSuccess"]
    for e in events:
        metadata = dict(e.metadata)
        if metadata["lastAction"] == "GetReachablePositions":
            # real AI2-THOR answers GetReachablePositions with a list, which its own schema (object|null) omits
            assert isinstance(metadata["actionReturn"], list)
            metadata["actionReturn"] = None
        jsonschema.validate(metadata, schema)


def test_get_interactable_poses_are_exactly_the_poses_that_see_the_object(c):
    c.step(action="InitialRandomSpawn", randomSeed=2)
    answers = {}
    for o in c.last_event.metadata["objects"]:
        if o["pickupable"]:
            e = c.step(action="GetInteractablePoses", objectId=o["objectId"], horizons=[-30, 0, 30, 60])
            answers[o["objectId"]] = e.metadata["actionReturn"]
    # objects inside closed cabinets and the fridge are seen from nowhere; most others from somewhere
    assert sum(bool(p) for p in answers.values()) >= len(answers) / 2
    obj_id, poses = max(answers.items(), key=lambda kv: len(kv[1]))
    obj = {"objectId": obj_id}
    seen = set()
    for p in poses:
        e = teleport(c, p["x"], p["z"], rotation=p["rotation"], horizon=p["horizon"])
        o = next(o for o in e.metadata["objects"] if o["objectId"] == obj["objectId"])
        assert o["visible"] and o["distance"] <= 1.5
        seen.add((p["x"], p["z"], p["rotation"], p["horizon"]))
    # a pose of the same cells that is not in the answer does not see it
    x, z = poses[0]["x"], poses[0]["z"]
    for rotation in (0, 90, 180, 270):
        for horizon in (-30, 0, 30, 60):
            if (x, z, rotation, horizon) not in seen:
                e = teleport(c, x, z, rotation=rotation, horizon=horizon)
                assert not next(o for o in e.metadata["objects"] if o["objectId"] == obj["objectId"])["visible"]
    bad = c.step(action="GetInteractablePoses", objectId="Egg|+09.99|+09.99|+09.99")
    assert not bad.metadata["lastActionSuccess"]


def pickupable_answers(spawn=3, width=40):
    """GetInteractablePoses of 12 pickupable objects after a spawn, from a fresh Controller; its PoseStore."""
    c = Controller(scene="FloorPlan1", width=width, height=width)
    c.step(action="InitialRandomSpawn", randomSeed=spawn)
    ids = [o["objectId"] for o in c.last_event.metadata["objects"] if o["pickupable"]][:12]
    return [c.step(action="GetInteractablePoses", objectId=i, horizons=[-30, 0, 30, 60]).metadata["actionReturn"]
            for i in ids], c._pose_store  # fmt: skip


def test_pose_answers_on_disk_are_exact_and_per_view(tmp_path, monkeypatch):
    """A second process (here: the process-wide caches emptied) finds every answer the first one computed in the
    file and computes none; the answers equal those computed without the file; another view gets another file; off
    means no file; a directory that cannot be used, or a damaged entry, costs the file with a warning, not the
    answers."""
    from envs import pose_store

    monkeypatch.setenv(pose_store.VARIABLE, "off")
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    computed, store = pickupable_answers()
    assert store is None and sum(map(bool, computed)) >= 3
    monkeypatch.setenv(pose_store.VARIABLE, str(tmp_path / "poses"))
    misses = []
    compute = minithor.Controller._interactable_poses
    monkeypatch.setattr(minithor.Controller, "_interactable_poses", lambda *a: misses.append(1) or compute(*a))
    for run in range(2):
        monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
        answers, store = pickupable_answers()
        assert answers == computed
        assert (store.hits, len(misses)) == ((0, len(computed)) if run == 0 else (len(computed), len(computed)))
    assert len(store.store) == len(computed) and store.path.parent == tmp_path / "poses"
    assert pose_store.unpack(pose_store.pack(computed[0])) == computed[0]
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    assert pickupable_answers(width=48)[1].path != store.path
    (tmp_path / "a_file").write_text("")
    monkeypatch.setenv(pose_store.VARIABLE, str(tmp_path / "a_file"))
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    with pytest.warns(UserWarning, match="computes its pose answers instead"):
        assert pickupable_answers() == (computed, None)
    monkeypatch.setenv(pose_store.VARIABLE, str(tmp_path / "poses"))
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    db = store.store._connection()
    db.execute("UPDATE entries SET value = ?", (b"12345",))  # 5 bytes: no float64 row
    with pytest.warns(UserWarning, match="switched off for this run"):
        assert pickupable_answers()[0] == computed


def test_a_child_with_its_own_detection_cache_keeps_the_parents_pose_answers(tmp_path, monkeypatch):
    """same_store_env names this process's pose store for a child (the speed harnesses give each trainer an empty
    THOR_PICKUP_CACHE, which the pose answers would otherwise fall back to), and passes "off" on as off."""
    from envs import pose_store

    monkeypatch.setenv(pose_store.VARIABLE, str(tmp_path / "poses"))
    assert pose_store.same_store_env() == {"MINITHOR_POSE_CACHE": str(tmp_path / "poses")}
    monkeypatch.setenv(pose_store.VARIABLE, "off")
    assert pose_store.same_store_env() == {"MINITHOR_POSE_CACHE": "off"}
    monkeypatch.delenv(pose_store.VARIABLE)
    monkeypatch.setenv("THOR_PICKUP_CACHE", str(tmp_path / "parent"))  # the parent's answers: its cache folder's
    passed = pose_store.same_store_env()
    monkeypatch.setenv("THOR_PICKUP_CACHE", str(tmp_path / "child"))  # the child's own, empty cache folder
    monkeypatch.setenv(pose_store.VARIABLE, passed[pose_store.VARIABLE])
    assert pose_store.store_dir() == tmp_path / "parent"


def test_fill_pose_store_leaves_nothing_for_a_reset_to_compute(tmp_path, monkeypatch):
    """After --fill-pose-store, another process (the caches emptied) answers every reset of those pose sets from the
    file: the task's own calls (ThorPickupEnv._interactable_poses) hit it, and the fill computes nothing again."""
    from envs import pose_store
    from envs.thor import ThorPickupEnv

    monkeypatch.setenv(pose_store.VARIABLE, str(tmp_path))
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    ((calls, computed),) = minithor_tools.fill_pose_store(["FloorPlan3"], 32, 32, pose_sets=2, task="v1").values()
    assert computed >= calls > 10  # the fill's first reset may compute answers of a pose set beyond the first two
    monkeypatch.setattr(minithor.controller, "_VIEW_CACHES", {})
    env = ThorPickupEnv(scene="FloorPlan3", backend="minithor", width=32, height=32, task="v1")
    env.reset(seed=0)
    store = env.controller._pose_store
    before = store.lookups - store.hits
    env._spawn(26)  # pose set 26 mod 25 = 1
    for o in env.event.metadata["objects"]:
        if o["pickupable"] and o["objectType"] in env.targets:
            env._interactable_poses(o["objectId"])
    assert store.lookups - store.hits == before and store.hits > 5
    monkeypatch.setattr(
        minithor.controller, "_VIEW_CACHES", {}
    )  # a fresh process: every answer must come from the file
    assert minithor_tools.fill_pose_store(["FloorPlan3"], 32, 32, pose_sets=2, task="v1") == {"FloorPlan3": (calls, 0)}
    assert re.search(rf"{re.escape(str(store.path))}: (\d+) of \1 lookups found$", pose_store.describe())


def geometry_digest(scene):
    """sha256 of a scene's sorted keys, its static face arrays, receptacle boxes, structure ids and counter tops
    (floats rounded to 1e-6, so that a reordered sum does not count as a change)."""
    h = hashlib.sha256(repr(sorted(scene)).encode())
    boxes = [r["box"] for r in scene["receptacles"] if "box" in r]
    tops = [(*key, top) for key, top in sorted(scene["tops"].items())]
    for name in ("faces", "normals", "rgb", "inst", "group", "group_centre", "group_kind"):
        a = np.asarray(scene[name])
        a = a.round(6) + 0.0 if a.dtype.kind == "f" else a  # + 0.0 turns -0.0 into 0.0
        h.update(f"{name}{a.dtype}{a.shape}".encode() + np.ascontiguousarray(a).tobytes())
    h.update((np.asarray(boxes).round(6) + 0.0).tobytes() + (np.asarray(tops).round(6) + 0.0).tobytes())
    h.update(repr(sorted(scene["structure"].items())).encode())
    return h.hexdigest()


# computed with _static_geometry as it was before it was split into helpers (commit 9209b69)
GEOMETRY_DIGESTS = {
    "FloorPlan1": "513a56025d8b0769234604e65705b1231f3d724e33d38a9b56c76db42a945b3b",
    "FloorPlan2": "6b83c4bd1d1bba26be7162cccf1d7004723636c91f203afbdeb9410ea1a745be",
    "FloorPlan3": "b987d4d00324e7b49e3e4613a3746772223a6c4a70a93be91458183d84fefc8c",
    "FloorPlan4": "599365a2492615635b62a9f5e171a440fad53e2bcc21393e07ee9a48e1dd5019",
}


@pytest.mark.parametrize("name", sorted(GEOMETRY_DIGESTS))
def test_static_geometry_is_unchanged(name):
    scene = minithor._load_scene(name)
    assert geometry_digest(scene) == GEOMETRY_DIGESTS[name]
    minithor._static_geometry(scene)  # again, on its own: the same arrays
    assert geometry_digest(scene) == GEOMETRY_DIGESTS[name]


def test_pictures_are_a_view_and_a_map_per_scene(tmp_path):
    minithor_tools.write_pictures(str(tmp_path), size=32)
    names = available_scenes()
    assert sorted(os.listdir(tmp_path)) == sorted(f"{n}-{kind}.png" for n in names for kind in ("map", "view"))
    assert cv2.imread(str(tmp_path / f"{names[0]}-view.png")).shape == (32, 3 * 32, 3)  # RGB, depth, segmentation


def test_the_map_is_the_scene_from_above_with_the_agent_on_it(c):
    scale = 40
    img = minithor_tools.top_down_map(c, scale)
    (x0, z0), (x1, z1) = c.scene["lo"], c.scene["hi"]
    assert img.shape == (int((z1 - z0) * scale), int((x1 - x0) * scale), 3)
    x, z = c._position[0], c._position[2]
    assert tuple(img[int((z1 - z) * scale), int((x - x0) * scale)]) == (30, 60, 255)  # the agent's disc


@pytest.mark.slow
def test_python_m_envs_minithor_tools_has_its_commands():
    """The tools' command line (README.md: `python -m envs.minithor_tools --benchmark`, `--pictures`)."""
    root = os.path.join(os.path.dirname(__file__), "..")
    printed = subprocess.run([sys.executable, "-m", "envs.minithor_tools", "--help"], cwd=root, capture_output=True,
                             text=True, check=True).stdout  # fmt: skip
    assert "--benchmark" in printed and "--pictures" in printed and "--steps" in printed
