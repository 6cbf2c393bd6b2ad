"""v2's look (envs/appearance.py): materials per instance and structure, lights, textures (MaterialsMixin, a part
of Controller)."""

import hashlib

import numpy as np

from envs import appearance, raster
from envs.minithor.camera import FAR, HAND_OFFSET, _camera
from envs.minithor.geometry import RECEPTACLES

STATIC_RGB_BYTES = 16 * 2**20  # v2's shaded static scenes kept per controller (until the materials or light change)


class MaterialsMixin:
    """Controller's v2 look: the materials drawn per face, lit, textured and shaded."""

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
            obj_normals = self._obj_normals.reshape(-1, 3)
            normals = np.concatenate([[[0.0, 0.0, 0.0]], self.scene["normals"], obj_normals])
            origins = np.concatenate(
                [np.zeros((1 + len(self.scene["faces"]), 3)), np.repeat(self._obj_centres, self._faces_per_object, 0)]
            )
            lit = (self._materials["base"] * appearance.face_light(normals, self._lighting)).astype(np.float32)
            if self._static_tangents is None:  # the static faces' never change (tangents() is row by row)
                self._static_tangents = appearance.tangents(normals[: 1 + len(self.scene["faces"])])
            obj_t1, obj_t2 = appearance.tangents(obj_normals)
            t1, t2 = (np.concatenate([s, o]) for s, o in zip(self._static_tangents, (obj_t1, obj_t2)))
            self._look_state = (lit, t1, t2, origins)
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
        # the texture coordinates of the faces that are shaded: the drawn objects' here, the static faces' only
        # when the static scene is shaded (_static_frame); the other rows are never read
        coefficients = np.empty((len(t1), 8), np.float32)
        fpo, first = self._faces_per_object, self._n_static + 1
        drawn_rows = (first + fpo * self._drawn_objects[:, None] + np.arange(fpo)).ravel()

        def fill_coefficients(face_ids):
            raster.texture_coefficients(face_ids, t1, t2, origins, m["period"], cam, rot, coefficients)

        fill_coefficients(drawn_rows)
        noise = appearance.NOISE_TABLE
        shading = (planes, self._xn, self._yn_row, lit, m["texture"], m["contrast"], coefficients, noise)
        frame = self._static_frame(shading, fill_coefficients)
        h, w = buf.shape
        counts = np.zeros(len(self._ids) + 1, np.int64)
        inst = np.empty((h, w) if self.renderInstanceSegmentation else (1, 1), np.int32)  # the masks' source
        depth = np.empty((h, w) if self.renderDepthImage else (1, 1), np.float32)
        # the objects' pixels over the static scene's, and the instances, counts and depth of every pixel; Event
        # draws the segmentation frame from buf when it is read
        raster.shade_and_look_up(buf, *shading, self._n_static + 1, frame, self._face_inst, inst, counts, depth,
                                 np.float32(FAR))  # fmt: skip
        segmented, depth = self.renderInstanceSegmentation, depth if self.renderDepthImage else None
        return frame, inst if segmented else None, counts, depth, (self._face_seg, buf) if segmented else None, cam

    def _static_frame(self, shading, fill_coefficients):
        """A copy of this pose's static scene in RGB, shaded once per pose while the materials and the light stay
        (most of a frame's pixels; a step then shades only the objects' pixels over it). fill_coefficients(rows):
        writes those faces' rows of shading's texture coefficients (the static faces' are needed only here)."""
        key = self._pose_key()
        frame = self._static_rgb.get(key)
        if frame is None:
            fill_coefficients(np.arange(1, self._n_static + 1))
            starts, ids, _ = self._static_runs()
            frame = np.zeros((self.height, self.width, 3), np.uint8)
            raster.shade_runs(starts, ids, *shading, frame)
            self._static_rgb[key] = frame
            if len(self._static_rgb) > max(1, STATIC_RGB_BYTES // frame.nbytes):
                self._static_rgb.popitem(last=False)
        else:
            self._static_rgb.move_to_end(key)
        return frame.copy()
