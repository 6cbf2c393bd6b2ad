"""Controller: the ai2thor.controller.Controller subset MiniThor supports, its setup (scene, view caches, spawns)
and the per-spawn tables; its actions, rendering, v2 look and metadata are its mixins' (actions.py, render.py,
materials.py, metadata.py)."""

import hashlib
import math
import pickle

import numpy as np

from envs import appearance, pose_store
from envs.catalog import SCENE_FILES, available_scenes, scene_folders
from envs.minithor.actions import ActionsMixin
from envs.minithor.camera import FAR, NEAR
from envs.minithor.geometry import FACE_SHADE, _box_corners, _box_faces
from envs.minithor.materials import MaterialsMixin
from envs.minithor.metadata import MetadataMixin, _meta_template, _vec
from envs.minithor.objects import DEFAULT_OBJECT, OBJECTS, _seg_colour
from envs.minithor.render import RenderMixin, StaticCache
from envs.minithor.scenes import _load_scene
from envs.minithor.spawn import _object_box, _spawn, _vary_placement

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


class Controller(ActionsMixin, RenderMixin, MaterialsMixin, MetadataMixin):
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
            self._static_tangents = None  # v2's texture axes of the static faces (MaterialsMixin._look_tables)
        if getattr(self, "_view", None) != view:  # renders and pose answers stay valid across resets of one scene
            self._view = view
            if view not in _VIEW_CACHES:
                store = pose_store.open_store(view, scene_folders()[scene], SCENE_FILES)
                _VIEW_CACHES[view] = (StaticCache(), {}, store)
            self._cache, self._interactable_cache, self._pose_store = _VIEW_CACHES[view]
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
