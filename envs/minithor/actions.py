"""The action handlers (ActionsMixin, a part of Controller): step, moves on the reachable grid, rotations, looks,
teleports, spawns, materials and lighting, GetInteractablePoses, pickup and drop."""

import math

import numpy as np

from envs import appearance
from envs.minithor.camera import CAMERA_HEIGHT, HORIZON_MAX, HORIZON_MIN, _camera
from envs.minithor.geometry import CELL
from envs.minithor.metadata import _vec
from envs.minithor.objects import DEFAULT_OBJECT, OBJECTS
from envs.minithor.scenes import AGENT_Y
from envs.minithor.spawn import PLACEMENT_VARIANTS


class ActionsMixin:
    """Controller's actions: step() calls the handler _do_<action>, which returns (success, error, actionReturn)."""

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
