"""Boxes from instance masks, as AI2-THOR's instance_detections2D gives them, and the pickup task's ground truth of
the objects in view (info["gt"]): shared by MiniThor's Event and envs/thor.py, so that --backend thor needs nothing of
the stand-in simulator."""

import types as types_

import numpy as np


def first_last_true(present):
    """The first and the last True index in each row of a 2-D bool array whose rows all hold a True."""
    return present.argmax(1), present.shape[1] - 1 - present[:, ::-1].argmax(1)


def ground_truth(event, objects_by_id: dict) -> types_.MappingProxyType:
    """Instance masks, xyxy boxes (pixel edges) and types of every scene object with at least one pixel in view."""
    in_view = [(i, m) for i, m in (event.instance_masks or {}).items() if i in objects_by_id]  # not walls, floor
    h, w = event.frame.shape[:2]
    masks = np.asarray([m for _, m in in_view], dtype=bool).reshape(-1, h, w)
    rows, cols = masks.any(2), masks.any(1)  # all masks at once: one pass over the pixels, not one per object
    seen = rows.any(1)  # a mask without pixels is not in view
    if not seen.all():
        in_view, masks, rows, cols = [iv for iv, s in zip(in_view, seen) if s], masks[seen], rows[seen], cols[seen]
    types = [objects_by_id[i]["objectType"] for i, _ in in_view]
    (x0, x1), (y0, y1) = first_last_true(cols), first_last_true(rows)
    boxes = np.stack([x0, y0, x1 + 1, y1 + 1], 1).astype(np.float32)
    # A read-only mapping, not a dict: gymnasium's vector envs would try to stack its per-frame-sized arrays
    # across envs (and fail); other objects they keep whole, one per env, in an object array.
    return types_.MappingProxyType(dict(types=types, boxes=boxes, masks=masks))
