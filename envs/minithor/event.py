"""Event: one step's answer, with ai2thor's attribute names."""

import numpy as np

from envs.masks import first_last_true


class Event:
    """One step's answer, with ai2thor's attribute names; the segmentation frame (from the face-id buffer and the
    faces' colours, `segmentation`), masks and boxes are computed on first use: most steps never read them."""

    def __init__(self, metadata, frame, depth_frame, segmentation, inst_buffer, instance_ids, counts):
        self.metadata = metadata
        self.frame = frame
        self.depth_frame = depth_frame
        self._segmentation, self._segmentation_frame = segmentation, None  # (face colours, face-id buffer) or None
        self._inst, self._ids, self._counts = inst_buffer, instance_ids, counts
        self._masks = self._boxes = None

    @property
    def instance_segmentation_frame(self):
        if self._segmentation_frame is None and self._segmentation is not None:
            face_seg, buf = self._segmentation
            self._segmentation_frame = np.take(face_seg, buf, axis=0)
        return self._segmentation_frame

    def _compute_masks(self):
        self._masks, self._boxes = {}, {}
        if self._inst is None:
            return
        seen = np.flatnonzero(self._counts[: len(self._ids)]).astype(self._inst.dtype)  # int32 == int32: 4x faster
        masks = self._inst == seen[:, None, None]  # every instance in one comparison, not one pass each
        (x0, x1), (y0, y1) = first_last_true(masks.any(1)), first_last_true(masks.any(2))
        for j, i in enumerate(seen.tolist()):
            self._masks[self._ids[i]] = masks[j]
            self._boxes[self._ids[i]] = (int(x0[j]), int(y0[j]), int(x1[j]), int(y1[j]))

    @property
    def instance_masks(self):
        if self._masks is None:
            self._compute_masks()
        return self._masks

    @property
    def instance_detections2D(self):
        if self._boxes is None:
            self._compute_masks()
        return self._boxes
