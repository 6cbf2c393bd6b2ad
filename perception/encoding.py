"""The encoding of the detections (B boxes, C classes, M masks) that the policy's CNN sees: a (B, C, H, W) float32
tensor in [0, 1] at the frame's resolution, one channel per name of an Encoding.

Channels:
  target       1 where a detection of the episode's target type covers the pixel;
  target_conf  the highest detector confidence among the target-type detections covering the pixel (1 for ground truth);
  objects      1 where any detection the encoding keeps (its `types`) covers the pixel;
  pickupables  1 where a detection of a small movable type (vocabulary.GROUPS) covers the pixel;
  structure    1 where an appliance or piece of furniture (fridge, stove, sink, table, chairs, plants) covers it;
  outlines     1 on the outline of every kept detection's box, about one policy pixel wide (H // 64 frame pixels).
An encoding names its channels and the THOR types perception keeps for it (the detector's other classes, and the
simulator's other objects under --detections gt, are dropped before the channels are drawn). A fork adds its own to
ENCODINGS in one line.
"""

from typing import NamedTuple

import numpy as np
import torch

from perception import vocabulary as vocab


class Encoding(NamedTuple):
    name: str
    channels: tuple
    types: tuple  # the THOR types kept; None: the episode's target types (Perception's `targets`)

    @property
    def num_channels(self):
        return len(self.channels)


ENCODINGS = {
    e.name: e
    for e in (
        # v1's and v2's runs so far: the target types alone (the room is invisible to the policy)
        Encoding("targets", ("target", "objects", "target_conf"), None),
        Encoding("vocabulary", ("target", "objects", "target_conf"), vocab.VOCABULARY),
        Encoding("semantic", ("target", "pickupables", "structure", "target_conf"), vocab.VOCABULARY),
        Encoding(
            "semantic+outlines", ("target", "pickupables", "structure", "target_conf", "outlines"), vocab.VOCABULARY
        ),
    )
}
GROUP_CHANNELS = ("pickupables", "structure")  # the channels drawn from the detections' labels (vocabulary.GROUPS)


def resolve_encoding(name):
    """The Encoding called name, or ValueError listing the names there are."""
    if isinstance(name, Encoding):
        return name
    if name not in ENCODINGS:
        raise ValueError(
            f"--encoding {name!r}: not an encoding; choose one of {', '.join(ENCODINGS)} (perception/encoding.py)"
        )
    return ENCODINGS[name]


def outline_masks(boxes, H, W, width):
    """(N, H, W) bool: each xyxy box's outline (pixel edges), `width` pixels thick, inside the box and the frame."""
    out = np.zeros((len(boxes), H, W), bool)
    for m, (x0, y0, x1, y1) in zip(out, np.asarray(boxes, np.float64)):
        x0, y0 = max(int(np.floor(x0)), 0), max(int(np.floor(y0)), 0)
        x1, y1 = min(int(np.ceil(x1)), W), min(int(np.ceil(y1)), H)
        if x1 <= x0 or y1 <= y0:
            continue
        m[y0:y1, x0:x1] = True
        m[y0 + width : y1 - width, x0 + width : x1 - width] = False
    return out


def encode_detections(dets, target_idx, H, W, encoding="targets"):
    """The (B, C, H, W) float32 encoding from per-frame detection dicts: masks (N, H, W) bool, scores (N,), match
    (N, T) bool (which target types each detection counts for), and for the label channels labels (N,) str."""
    encoding = resolve_encoding(encoding)
    enc = np.zeros((len(dets), encoding.num_channels, H, W), np.float32)
    for b, d in enumerate(dets):
        if len(d["scores"]) == 0:
            continue
        masks = d["masks"]
        is_t = d["match"][:, target_idx[b]]
        for c, name in enumerate(encoding.channels):
            if name == "objects":
                enc[b, c] = masks.any(0)
            elif name == "target" and is_t.any():
                enc[b, c] = masks[is_t].any(0)
            elif name == "target_conf" and is_t.any():
                enc[b, c] = (masks[is_t] * d["scores"][is_t, None, None]).max(0)
            elif name in GROUP_CHANNELS:
                member = np.array([vocab.in_group(label, name) for label in d["labels"]], bool)
                if member.any():
                    enc[b, c] = masks[member].any(0)
            elif name == "outlines":
                enc[b, c] = outline_masks(d["boxes"], H, W, max(1, H // 64)).any(0)
    return torch.from_numpy(enc)
