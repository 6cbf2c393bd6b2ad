"""A segmenter sized for v2's 256 px frames (issue 36, item 5): the mini SAM built at 256 px (a 16 x 16 token grid,
64 x 64 low-res masks), fine-tuned from the committed v2 SAM, against that committed SAM (built at 128 px: an 8 x 8
grid, so it sees a 256 px frame halved) and against the filled box itself, on the same frames and boxes.

    python -m results.detector_vocabulary_v2.measure data                     # the frames, shared with the detector
    python -m results.segmenter_v2.measure train --img-size 256 --minutes 60  # the 16 x 16 SAM (runs/perception/)
    python -m results.segmenter_v2.measure train --img-size 128 --steps N     # the control: same data and steps
    python -m results.segmenter_v2.measure evaluate                           # evaluate.json: IoU by size, ms
    python -m results.segmenter_v2.measure ceiling                            # ceiling.json: what a mask grid allows

The data is the vocabulary detector's (results/detector_vocabulary_v2: FloorPlan1-20's training layouts at 256 px,
never FloorPlan21-25 or an evaluation layout); SAM trains on its train split and is compared on its validation split
(episodes of their own), prompted with the ground-truth boxes. The control continues the committed SAM at its own
128 px on the same data for the same optimizer steps (the same frames and boxes, in the same order: one seed), so
that a gain of the 256 px SAM is the grid's, not the extra training's.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RUNS = Path("runs/perception")
DATA = RUNS / "vocab_v2_data"
INIT = "perception/weights/sam_mini_minithor_v2.pt"  # the committed v2 SAM (128 px, trained on the 19 targets' masks)
SIZE_BINS = ((0, 64), (64, 256), (256, 10**9))  # ground-truth mask pixels at 256 px: small, medium, large


def trained(img_size):
    return RUNS / f"sam_mini_v2_vocab_{img_size}.pt"


COMMITTED_256 = Path("perception/weights/sam_mini_minithor_v2_256.pt")  # the 256 px arm, committed as a candidate


def weights_of(img_size):
    """This machine's training of the arm, else its committed copy (the 256 px arm has one)."""
    return COMMITTED_256 if img_size == 256 and not trained(256).exists() else trained(img_size)


def train(img_size, minutes, steps):
    """perception.train_sam at img_size from INIT on the data's train split, for `minutes` or `steps` optimizer
    steps, whichever ends first; its log beside this file."""
    cmd = [sys.executable, "-m", "perception.train_sam", "--data", str(DATA), "--init", INIT, "--img-size",
           str(img_size), "--minutes", str(minutes), "--max-steps", str(steps), "--threads", "1",
           "--out", str(trained(img_size))]  # fmt: skip
    print(" ".join(cmd[1:]), flush=True)
    log = HERE / f"train_{img_size}_log.txt"
    with open(log, "w") as f:
        f.write(f"python {' '.join(cmd[1:])}\n")
        f.flush()
        return subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT).returncode


def speed(sam, frames, boxes, repeats=10):
    """Median ms per frame of SAM on batches of 8 frames with their boxes (encoder + decoder, one thread)."""
    from perception.segmenter import sam_predict_batched

    times = []
    for r in range(repeats):
        chunk = slice(8 * r, 8 * r + 8)
        t = time.process_time()
        sam_predict_batched(sam, frames[chunk], boxes[chunk])
        times.append((time.process_time() - t) * 1000 / 8)
    return float(np.median(times))


def object_groups(masks, classes):
    """The validation objects' pixel counts and the groups evaluate() and ceiling() report: all, the round shapes and
    SIZE_BINS, each a boolean (N,) over the objects in the frames' order."""
    from envs.appearance import SHAPES
    from perception.evaluate import data_classes

    names = data_classes(DATA)
    pixels = np.concatenate([m.sum((1, 2)) for m in masks])
    is_round = np.array([names[c] in SHAPES for c in np.concatenate(classes)], bool)
    groups = dict(all=np.ones(len(pixels), bool), round=is_round)
    groups.update({f"{lo}-{hi if hi < 10**9 else 'up'} px": (pixels >= lo) & (pixels < hi) for lo, hi in SIZE_BINS})
    return pixels, groups


def evaluate(frames_used):
    """evaluate.json: per segmenter, mean mask IoU with the ground truth over all validation objects, the round
    shapes and three size bins, beside the filled box's, and its ms per frame."""
    import torch

    from perception.boxes import boxes_from_masks
    from perception.evaluate import load_split, mask_iou
    from perception.segmenter import build_sam_mini
    from results.detector_vocabulary_v2.measure import machine

    torch.set_num_threads(1)
    frames, masks, classes = load_split(DATA, "val")
    frames, masks, classes = frames[:frames_used], masks[:frames_used], classes[:frames_used]
    pixels, groups = object_groups(masks, classes)
    candidates = {"committed (128 px, 8x8)": INIT}
    candidates.update({f"fine-tuned {s} px ({s // 16}x{s // 16})": str(weights_of(s)) for s in (128, 256)})
    boxes = [boxes_from_masks(m) for m in masks]
    out = dict(frames=len(frames), objects=int(len(pixels)), groups={k: int(v.sum()) for k, v in groups.items()})
    rows = {}
    with torch.no_grad():
        for name, path in candidates.items():
            if not Path(path).exists():
                print(f"{name}: {path} not trained here; skipped")
                continue
            sam = build_sam_mini(path)
            ious, box_ious = mask_iou(sam, frames, masks, per_object=True)
            rows[name] = dict(weights=path, img_size=sam.config["img_size"], ms_per_frame=speed(sam, frames, boxes),
                              **{g: round(float(ious[m].mean()), 4) for g, m in groups.items()})  # fmt: skip
            print(name, rows[name], flush=True)
            if "filled box" not in rows:  # the same frames and boxes for every segmenter
                rows["filled box"] = {g: round(float(box_ious[m].mean()), 4) for g, m in groups.items()}
    out.update(segmenters=rows, **machine())
    (HERE / "evaluate.json").write_text(json.dumps(out, indent=1) + "\n")
    print("filled box", rows.get("filled box"))


THRESHOLDS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


def grid_ceiling(mask, filled_box, grid):
    """What a SAM whose low-res mask is grid x grid over the frame can draw of one object, at least: the ground truth
    averaged over each low-res cell (its ideal probability), upsampled bilinearly as SAM's postprocessing does, kept
    inside the box prompt (the mini SAM's box prior holds it there) and cut at the best of THRESHOLDS for this object
    (a decoder that knew the object's fill). A lower bound of that resolution's ceiling: other logit maps may do
    better; a low threshold gives about the filled box itself."""
    import cv2

    from perception.evaluate import binary_iou

    h, w = mask.shape
    cells = cv2.resize(mask.astype(np.float32), (grid, grid), interpolation=cv2.INTER_AREA)
    up = cv2.resize(cells, (w, h), interpolation=cv2.INTER_LINEAR)
    best = 0.0
    for t in THRESHOLDS:
        drawn = (up > t) & filled_box
        best = max(best, float(binary_iou(drawn, mask)))
    return best


def ceiling(frames_used):
    """ceiling.json: per low-res mask grid (32 x 32 over the frame: the 8 x 8-token SAM at 128 px that v2 runs, which
    sees the 256 px frame halved; 64 x 64: the 16 x 16-token SAM at 256 px), the mean of grid_ceiling over the
    validation objects, by the groups of evaluate(), beside the filled box: how far a perfect decoder at that
    resolution could beat the box."""
    from perception.boxes import box_masks, boxes_from_masks
    from perception.evaluate import binary_iou, load_split
    from results.detector_vocabulary_v2.measure import machine

    _, masks, classes = load_split(DATA, "val")
    masks, classes = masks[:frames_used], classes[:frames_used]
    pixels, groups = object_groups(masks, classes)
    rows = {}
    box_ious, per_grid = [], {32: [], 64: []}
    for frame_masks in masks:
        boxes = boxes_from_masks(frame_masks)
        filled = box_masks(boxes, *frame_masks.shape[1:])
        for m, f in zip(frame_masks, filled):
            box_ious.append(binary_iou(m, f))
            for grid in per_grid:
                per_grid[grid].append(grid_ceiling(m, f, grid))
    rows["filled box"] = {g: round(float(np.mean(np.asarray(box_ious)[k])), 4) for g, k in groups.items()}
    for grid, ious in per_grid.items():
        rows[f"ceiling, {grid}x{grid} low-res mask"] = {
            g: round(float(np.mean(np.asarray(ious)[k])), 4) for g, k in groups.items()
        }
    out = dict(frames=len(masks), objects=int(len(pixels)), groups={k: int(v.sum()) for k, v in groups.items()},
               rows=rows, **machine())  # fmt: skip
    (HERE / "ceiling.json").write_text(json.dumps(out, indent=1) + "\n")
    for name, row in rows.items():
        print(name, row)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("train", "evaluate", "ceiling"))
    parser.add_argument("--img-size", type=int, default=256, help="train: SAM's input side (128 or 256)")
    parser.add_argument("--minutes", type=float, default=60.0, help="train: wall-clock budget")
    parser.add_argument("--steps", type=int, default=20000, help="train: optimizer steps at most")
    parser.add_argument("--frames", type=int, default=1050, help="evaluate: validation frames used (all: 1050)")
    a = parser.parse_args()
    if a.what == "ceiling":
        sys.exit(ceiling(a.frames))
    sys.exit(train(a.img_size, a.minutes, a.steps) if a.what == "train" else evaluate(a.frames))
