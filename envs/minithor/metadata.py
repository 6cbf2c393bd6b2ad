"""AI2-THOR 5.x metadata: Unity vectors, an object's metadata template, the scene's fields that never change,
and each step's metadata with its Event (MetadataMixin, a part of Controller)."""

import numpy as np

from envs.minithor.event import Event
from envs.minithor.geometry import WALL_HEIGHT

OPENABLE = ("Cabinet", "Drawer", "Fridge", "Microwave")


def _vec(x, y, z):
    return {"x": float(x), "y": float(y), "z": float(z)}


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


class MetadataMixin:
    """Controller's metadata: each step's event from its images, the agent and the objects."""

    def _event(self, action, success, error, action_return):
        frame, inst, counts, depth, seg, cam = self._images()
        n = len(self._ids)
        self._distance = np.linalg.norm(self._centres - cam, axis=1)
        self._visible = (counts[:n] > 0) & (self._distance <= self.visibilityDistance)
        objects = [t.copy() for t in self._templates]  # a dict's copy, then two keys set: twice as fast as dict(t, ...)
        for o, v, d in zip(objects, self._visible.tolist(), self._distance.round(4).tolist()):
            o["visible"], o["distance"] = v, d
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
