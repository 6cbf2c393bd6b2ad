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

Which module holds what (lower ones first; each imports only those above it):
    objects.py     the pickupable types (size, colour, pose at centre or bottom), objectIds, segmentation colours
    geometry.py    the grid, boxes and their faces, counter blocks, the room's shell, receptacles: static faces
    scenes.py      loading a scene's files and deriving its static geometry
    camera.py      the camera: height, near/far planes, tilt range, the hand's offset, pose, face planes, clipping
    event.py       Event, one step's answer (segmentation frame, masks and boxes computed on first use)
    metadata.py    AI2-THOR's metadata: object templates, the scene's constant fields, each step's (MetadataMixin)
    spawn.py       the objects of a real pose set and v2's placement variants
    render.py      id buffers: the static scene per pose, v1's painter's order and z-test, v2's raster (RenderMixin)
    materials.py   v2's look: materials, lights, textures, shading (MaterialsMixin)
    actions.py     the action handlers, GetInteractablePoses included (ActionsMixin)
    controller.py  Controller: its settings, view caches, spawns and per-spawn tables, with the mixins above

Pictures, maps and the speed benchmark live beside it in envs/minithor_tools.py (`python -m envs.minithor_tools`);
envs/catalog.py lists the scenes.
"""

from envs import pose_store
from envs.minithor import controller, render  # noqa: F401  (the cache settings live there: tests patch them)
from envs.minithor.camera import CAMERA_HEIGHT, FAR, HAND_OFFSET, HORIZON_MAX, HORIZON_MIN, NEAR
from envs.minithor.camera import _camera as _camera
from envs.minithor.camera import _planes as _planes
from envs.minithor.controller import _VIEW_CACHES as _VIEW_CACHES
from envs.minithor.controller import SPAWN_STATE, VERSIONS, Controller
from envs.minithor.event import Event
from envs.minithor.geometry import (
    BOX_CORNER_SIGNS,
    BOX_FACES,
    BOX_NORMALS,
    CEILING_RGB,
    CELL,
    COUNTER_BOTTOM_MAX,
    COUNTER_BOTTOM_MIN,
    COUNTER_RECEPTACLE_MAX_Y,
    COUNTER_RGB,
    DEFAULT_COUNTER_TOP,
    FACE_SHADE,
    FLOOR_RGB,
    FREESTANDING,
    FRIDGE_HALF_WIDTH,
    LEVEL_GAP,
    NEIGHBOUR_STEPS,
    PANEL_GAP,
    PANEL_MAX_Y,
    RECEPTACLES,
    STRUCTURE_IDS,
    SURFACE_REACH,
    SURFACES,
    TOP_BELOW_OBJECTS,
    TOP_MIN_OBJECTS,
    TOP_SHARE_OF_COMMONEST,
    WALL_CABINET_DROP,
    WALL_CABINET_SIZE,
    WALL_HEIGHT,
    WALL_RGB,
)
from envs.minithor.geometry import _box_corners as _box_corners
from envs.minithor.geometry import _box_faces as _box_faces
from envs.minithor.geometry import _static_geometry as _static_geometry
from envs.minithor.materials import STATIC_RGB_BYTES
from envs.minithor.metadata import OPENABLE
from envs.minithor.objects import DEFAULT_OBJECT, OBJECTS, object_id
from envs.minithor.render import CACHE_BYTES, POSE_CACHE_SIZE, SHIFT
from envs.minithor.scenes import AGENT_Y, ROOM_MARGIN
from envs.minithor.scenes import _load_scene as _load_scene
from envs.minithor.spawn import PLACEMENT_VARIANTS, SIZE_CLASSES

__all__ = [
    "AGENT_Y", "BOX_CORNER_SIGNS", "BOX_FACES", "BOX_NORMALS", "CACHE_BYTES", "CAMERA_HEIGHT", "CEILING_RGB", "CELL",
    "COUNTER_BOTTOM_MAX", "COUNTER_BOTTOM_MIN", "COUNTER_RECEPTACLE_MAX_Y", "COUNTER_RGB", "Controller",
    "DEFAULT_COUNTER_TOP", "DEFAULT_OBJECT", "Event", "FACE_SHADE", "FAR", "FLOOR_RGB", "FREESTANDING",
    "FRIDGE_HALF_WIDTH", "HAND_OFFSET", "HORIZON_MAX", "HORIZON_MIN", "LEVEL_GAP", "NEAR", "NEIGHBOUR_STEPS", "OBJECTS",
    "OPENABLE", "PANEL_GAP", "PANEL_MAX_Y", "PLACEMENT_VARIANTS", "POSE_CACHE_SIZE", "RECEPTACLES", "ROOM_MARGIN",
    "SHIFT", "SIZE_CLASSES", "SPAWN_STATE", "STATIC_RGB_BYTES", "STRUCTURE_IDS", "SURFACES", "SURFACE_REACH",
    "TOP_BELOW_OBJECTS", "TOP_MIN_OBJECTS", "TOP_SHARE_OF_COMMONEST", "VERSIONS", "WALL_CABINET_DROP",
    "WALL_CABINET_SIZE", "WALL_HEIGHT", "WALL_RGB", "object_id", "pose_store",
]  # fmt: skip
