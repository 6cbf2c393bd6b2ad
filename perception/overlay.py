"""What the perception agent sees, drawn for a person: a frame with its masks, boxes and labels (the episode's
target in white), upscaled, for TensorBoard's images and the README's pictures."""

import cv2
import numpy as np

PALETTE = np.array(
    [
        (230, 25, 75),
        (60, 180, 75),
        (255, 225, 25),
        (0, 130, 200),
        (245, 130, 48),
        (145, 30, 180),
        (70, 240, 240),
        (240, 50, 230),
        (210, 245, 60),
        (250, 190, 212),
    ],
    np.uint8,
)


def draw_overlay(frame, masks, boxes, labels, is_target, scale=2):
    """Frame with translucent masks, boxes and labels (target in white), upscaled for viewing; (sH, sW, 3) uint8."""
    img = frame.astype(np.float32)
    for i, m in enumerate(masks):
        img[m] = 0.5 * img[m] + 0.5 * PALETTE[i % len(PALETTE)]
    img = cv2.resize(img.clip(0, 255).astype(np.uint8), None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    for i, (box, label) in enumerate(zip(boxes, labels)):
        color = (255, 255, 255) if is_target[i] else tuple(int(c) for c in PALETTE[i % len(PALETTE)])
        x1, y1, x2, y2 = (np.asarray(box) * scale).astype(int)
        cv2.rectangle(img, (x1, y1), (x2 - 1, y2 - 1), color, 1)
        cv2.putText(img, label, (x1, max(8, y1 - 2)), cv2.FONT_HERSHEY_SIMPLEX, 0.3, color, 1, cv2.LINE_AA)
    return img


def overlay(frame, det, target_idx, scale=2):
    """uint8 (scale*H, scale*W, 3) image (HWC, for SummaryWriter.add_image(..., dataformats="HWC")) of one frame and
    its detection dict (from encode(..., return_detections=True)): masks, boxes, labels with confidences; the boxes
    of the episode's target type (target_idx) in white."""
    labels = [f"{lab} {s:.2f}" for lab, s in zip(det["labels"], det["scores"])]
    return draw_overlay(frame, det["masks"], det["boxes"], labels, det["match"][:, target_idx], scale)
