"""The camera: its height above the agent, near and far planes and tilt range, where the hand holds an object in
its frame, its pose (rotation rows), each face's inverse-depth plane, and clipping at the near plane."""

import math

import numpy as np

CAMERA_HEIGHT = 0.675  # camera above the agent position, as in AI2-THOR
NEAR, FAR = 0.1, 20.0  # AI2-THOR's cameraNearPlane / cameraFarPlane
# Where a held object sits in the camera's frame (right, up, forward), metres: AI2-THOR's heldObjectPose
# localPosition. AI2-THOR keeps the hand in camera view, so what the agent holds is seen (and blocks the view).
HAND_OFFSET = np.array([0.0, -0.25, 0.5])
HORIZON_MIN, HORIZON_MAX = -30.0, 60.0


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
    front = d < -1e-9
    with np.errstate(divide="ignore", invalid="ignore"):  # back faces' quotients are discarded
        return np.where(front[:, None], nc / d[:, None], 0.0), front  # a select: faster than masked assignment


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
