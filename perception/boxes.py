"""Box geometry shared by the detector, the segmenter and the evaluation: boxes from instance masks, filled boxes as
masks, and box IoU (xyxy, pixel-edge coordinates)."""

import numpy as np


def boxes_from_masks(masks):
    """(N, H, W) bool -> (N, 4) float32 xyxy with exclusive right/bottom edges (pixel-edge coordinates)."""
    out = np.zeros((len(masks), 4), np.float32)
    for i, m in enumerate(masks):
        ys, xs = np.nonzero(m)
        if len(xs):
            out[i] = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    return out


def box_masks(boxes, H, W):
    """Filled boxes as masks: a pixel is in a box when its centre is."""
    boxes = np.asarray(boxes, np.float32).reshape(-1, 4)
    xc, yc = np.arange(W) + 0.5, np.arange(H) + 0.5
    inx = (xc[None] >= boxes[:, 0:1]) & (xc[None] <= boxes[:, 2:3])
    iny = (yc[None] >= boxes[:, 1:2]) & (yc[None] <= boxes[:, 3:4])
    return iny[:, :, None] & inx[:, None, :]


def box_iou(a, b):
    a, b = np.asarray(a, np.float32).reshape(-1, 4), np.asarray(b, np.float32).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a, area_b = (np.prod(np.clip(x[:, 2:] - x[:, :2], 0, None), axis=1) for x in (a, b))
    return inter / np.maximum(area_a[:, None] + area_b[None] - inter, 1e-9)
