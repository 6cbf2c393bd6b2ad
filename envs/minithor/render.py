"""Rendering (RenderMixin, a part of Controller): the static scene's per-pose id buffers (cached), v1's OpenCV
polygons in painter's order and z-tested patches, v2's depth-tested polygons (envs/raster.py), and the finished
images per pose."""

from collections import OrderedDict

import cv2
import numpy as np

from envs import raster
from envs.minithor.camera import FAR, HAND_OFFSET, NEAR, _camera, _clip_near, _planes

SHIFT = 4  # sub-pixel bits for cv2.fillConvexPoly
# Finished images kept per Controller for its last poses while no object changes: an agent often comes back to a
# pose (it turns back, looks back up, bumps into something), and then the frame is the same.
POSE_CACHE_SIZE = 16
CACHE_BYTES = 128 * 2**20  # static scenes kept per view (scene and camera settings), as id buffers or runs


class StaticCache(OrderedDict):
    """A view's static scenes by pose, least recently used first, with the bytes they hold."""

    def __init__(self):
        super().__init__()
        self.nbytes = 0


def _copy(array):
    return None if array is None else array.copy()


class RenderMixin:
    """Controller's rendering: per-pixel face ids, then the images looked up from them."""

    # RENDERING
    def _pose_key(self):
        """The agent pose the static scene's caches are keyed by (rounded, so a teleport to the same pose hits)."""
        x, _, z = self._position.tolist()  # Python floats: numpy scalars round ten times slower
        return round(x, 3), round(z, 3), round(float(self._yaw), 2), round(float(self._horizon), 2)

    def _static(self):
        """Id buffer and per-face inverse-depth planes of the static scene for this pose (cached). v1: the cached
        int16 buffer itself, to be read only; v2: a new int32 buffer, decoded from the cached runs."""
        key = self._pose_key()
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return self._static_buffer(hit)
        scene = self.scene
        cam, rot = _camera(self._position, self._yaw, self._horizon)
        planes = np.zeros((len(scene["faces"]) + 1, 3), np.float32)
        planes[1:], front = _planes(scene["faces"], scene["normals"], cam, rot)
        buf = np.zeros((self.height, self.width), np.int32)
        if self.minithorVersion != "v1":  # v2: every face depth-tested (envs/raster.py), no painter's order
            idx = np.flatnonzero(front)
            raster.draw_polygons(buf, planes, (scene["faces"][idx] - cam) @ rot.T, (idx + 1).astype(np.int32),
                                 self._xn, self._yn_row, self._f, NEAR)  # fmt: skip
            self._keep_static(key, buf, planes)
            return buf, planes  # not cached itself: the caller's to draw into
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
        return self._static_buffer(self._keep_static(key, buf, planes))

    def _keep_static(self, key, buf, planes):
        """Cache the pose's static scene: v1's as an int16 buffer, v2's as runs (raster.encode_runs), so that every
        pose of a kitchen fits (FloorPlan1 at 256 px: 2,064 poses, 13 MB of runs and 8 MB of planes; as buffers,
        264 MB)."""
        hit = (buf.astype(np.int16),) if self.minithorVersion == "v1" else raster.encode_runs(buf)
        self._cache[key] = hit = (*hit, planes)
        self._cache.nbytes += sum(a.nbytes for a in hit)  # the planes too: 4 KB a pose beside 6 KB of runs
        while self._cache.nbytes > CACHE_BYTES and len(self._cache) > 1:
            self._cache.nbytes -= sum(a.nbytes for a in self._cache.popitem(last=False)[1])
        return hit

    def _static_runs(self):
        """v2: the cached runs and planes of this pose's static scene, (starts, ids, planes), drawn on a miss."""
        hit = self._cache.get(self._pose_key())
        if hit is None:
            self._static()
            hit = self._cache[self._pose_key()]
        return hit

    def _static_buffer(self, hit):
        """The cache entry as (id buffer, planes)."""
        if self.minithorVersion == "v1":
            return hit
        starts, ids, planes = hit
        buf = np.empty((self.height, self.width), np.int32)
        raster.decode_runs(starts, ids, buf)
        return buf, planes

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
        buf, static_planes = self._static()  # a new buffer: the objects are drawn into it
        faces, front, obj_planes, kept, _ = self._kept_object_faces(cam, rot)
        fpo = self._faces_per_object
        planes = np.concatenate([static_planes, obj_planes.reshape(-1, 3)])
        fronts = np.flatnonzero(front)
        ids = (self._n_static + 1 + fpo * kept[fronts // fpo] + fronts % fpo).astype(np.int32)
        self._drawn_objects = kept  # the objects that may have pixels: only their faces are shaded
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

    def _objects_changed(self, look=False):
        """Forget the pose cache's images (and v2's lit face tables): an object was placed, picked up or dropped,
        or (look) a material or the light changed, which also forgets v2's shaded static scenes."""
        self._pose_cache = OrderedDict()
        self._look_state = None
        if look:
            self._static_rgb = OrderedDict()
