# Held-out quality of the perception models under a given precision/device: detector mAP50 and SAM mask IoU.
# Results: README.md, section "Perception" (fp32 vs bf16 on the MiniThor val split).
"""Evaluates a `Perception` configuration on a split written by `python -m perception.dataset`.

- detector mAP50, over the dataset's classes (data.yaml: the vocabulary, or the 19 targets) and over the target types
  alone: `Perception.detect` on every frame at a low confidence threshold (0.001, as ultralytics' val), each
  prediction matched to at most one ground-truth box of its class at IoU >= 0.5 (highest IoU first, as ultralytics'
  `match_predictions`), then ultralytics' own `ap_per_class`; ground-truth boxes are the mask extents (the labels);
- `--min-pixels N`: ground-truth objects of fewer visible pixels are ignored, as COCO's area ranges do: they are no
  targets, and a prediction that matches one of them (same class, IoU >= 0.5) is dropped instead of counted false;
- target recall: the share of ground-truth objects of >= recall_min_pixels pixels (25 px at 128 x 128, the same
  share of a larger frame) that a detection of their type above the agent's threshold (`--recall-conf`,
  ppo_perception's --conf) finds at IoU >= 0.5; every class is some episode's target; also by the targets' size;
- mask IoU: SAM prompted with the ground-truth boxes, mean IoU with the ground-truth masks over all objects, beside
  the IoU of the filled boxes themselves, also for the round shapes alone (envs.appearance.SHAPES; the v2 look).
Both go through the same code as RL (detect, sam_predict_batched), so `--precision bf16` measures what bf16 costs
and `--runtime onnxruntime` what ONNX Runtime does.
"""

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import tyro

from envs.episodes import same_share
from perception.boxes import box_iou, box_masks, boxes_from_masks
from perception.dataset import load_masks
from perception.segmenter import sam_predict_batched
from perception.vocabulary import TARGETS, THOR_TO_COCO, VOCABULARY, label_types
from perception.weights import DEFAULT_SAM_CHECKPOINT, DEFAULT_SAM_TYPE, DEFAULT_YOLO_WEIGHTS
from perception.yolo_sam import CLASSES, Perception


@dataclass
class Args:
    data: str = "runs/perception/minithor_data"
    """dataset root written by python -m perception.dataset"""
    split: str = "val"
    """split to evaluate"""
    yolo_weights: str = DEFAULT_YOLO_WEIGHTS
    """detector weights"""
    sam_checkpoint: str = DEFAULT_SAM_CHECKPOINT
    """SAM checkpoint"""
    sam_type: str = DEFAULT_SAM_TYPE
    """mini | vit_b | vit_l | vit_h"""
    precision: str = "fp32"
    """fp32 | bf16 | fp16 (as Perception)"""
    device: str = "cpu"
    """torch device"""
    batch: int = 8
    """frames per call (the RL's number of envs)"""
    threads: int = 1
    """torch threads"""
    runtime: str = "torch"
    """torch | onnxruntime | auto (as Perception)"""
    min_pixels: int = 0
    """ignore ground-truth objects of fewer visible pixels (0: every labelled object)"""
    recall_conf: float = 0.05
    """the detector threshold of the target recall (ppo_perception's --conf)"""


RECALL_MIN_PIXELS = 25  # the smallest in-view target the recall counts, at 128 x 128 ...


def recall_min_pixels(height, width):
    """... and the same share of any other frame (100 px at 256 x 256)."""
    return same_share(RECALL_MIN_PIXELS, height, width)


RECALL_SIZE_BINS = (1, 4, 16)  # the recall by size: targets of [1, 4), [4, 16) and >= 16 times recall_min_pixels


def recall_by_size(hits, pixels, min_pixels):
    """{"<lo>-<hi> px": (recall, objects)} of the counted targets by visible pixels, in RECALL_SIZE_BINS multiples of
    min_pixels (the last bin open-ended): where the misses are, small objects or all."""
    hits, pixels = np.asarray(hits, bool), np.asarray(pixels)
    edges = [b * min_pixels for b in RECALL_SIZE_BINS] + [np.inf]
    out = {}
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (pixels >= lo) & (pixels < hi)
        name = f"{lo:g}-{hi:g} px" if np.isfinite(hi) else f">={lo:g} px"  # 100-400 px, not 100.0-400.0
        out[name] = (float(hits[inside].mean()) if inside.any() else float("nan"), int(inside.sum()))
    return out


IGNORED_PIXELS_AT_128 = 16  # the studies' --min-pixels: ground truth smaller than this at 128 x 128 is ignored ...


def ignored_min_pixels(height, width):
    """... and the same share of any other frame, rounded (64 px at 256 x 256)."""
    return round(same_share(IGNORED_PIXELS_AT_128, height, width))


def fresh_split(size, frames, scenes, classes="vocabulary"):
    """`frames` freshly rendered frames at `size` px of `scenes`' held-out (evaluation) layouts, no pickups, labelled
    with `classes` (perception.dataset): (images, masks, class ids, class names), as load_split and data_classes give
    them. The frames are drawn from seed 1, so every caller scores on the same ones."""
    import tempfile

    from perception import dataset

    with tempfile.TemporaryDirectory() as tmp:
        dataset.collect(dataset.Args(out=tmp, frames=frames, val_fraction=1.0, scenes=scenes, layouts="eval",
                                     size=size, seed=1, classes=classes, pickups=False))  # fmt: skip
        images, masks, ids = load_split(tmp, "val")
        return images, masks, ids, data_classes(tmp)


def data_classes(root):
    """The class names of a dataset (its data.yaml, written by perception.dataset), by id."""
    import yaml

    path = Path(root) / "data.yaml"
    if not path.exists():
        raise FileNotFoundError(f"{path}: not a dataset of python -m perception.dataset (no data.yaml)")
    names = yaml.safe_load(path.read_text())["names"]
    return tuple(names[i] for i in sorted(names)) if isinstance(names, dict) else tuple(names)


def load_split(root, split):
    """uint8 RGB frames (N, H, W, 3), per frame the instance masks (Ni, H, W) bool and class ids (Ni,)."""
    frames, masks, classes = [], [], []
    for img in sorted((Path(root) / "images" / split).glob("*.png")):
        frames.append(cv2.imread(str(img))[..., ::-1].copy())
        m, c = load_masks(Path(root) / "masks" / split / f"{img.stem}.npz")
        masks.append(m)
        classes.append(np.asarray(c, np.int64))
    if not frames:
        raise FileNotFoundError(
            f"no images under {Path(root) / 'images' / split}: write the dataset first with "
            f"python -m perception.dataset --out {root}"
        )
    return np.stack(frames), masks, classes


def class_iou(pred_boxes, pred_cls, gt_boxes, gt_cls):
    """(N, M) box IoU of predictions and ground-truth objects, 0 where their classes differ (and for no boxes)."""
    if not len(pred_boxes) or not len(gt_boxes):
        return np.zeros((len(pred_boxes), len(gt_boxes)), np.float32)
    iou = box_iou(np.asarray(pred_boxes, np.float32), np.asarray(gt_boxes, np.float32))
    return iou * (np.asarray(pred_cls)[:, None] == np.asarray(gt_cls)[None])


def match_at_iou(pred_boxes, pred_cls, gt_boxes, gt_cls, threshold=0.5):
    """(N,) bool: prediction i is a true positive; each ground-truth box takes at most one prediction, pairs of the
    same class taken by decreasing IoU (ultralytics' match_predictions)."""
    tp = np.zeros(len(pred_boxes), bool)
    iou = class_iou(pred_boxes, pred_cls, gt_boxes, gt_cls)
    p, g = np.nonzero(iou >= threshold)
    order = np.argsort(-iou[p, g], kind="stable")
    used_p, used_g = set(), set()
    for i, j in zip(p[order], g[order]):
        if i not in used_p and j not in used_g:
            tp[i] = True
            used_p.add(i)
            used_g.add(j)
    return tp


def map50(tp, conf, pred_cls, target_cls):
    """Mean over the classes present in the ground truth of ultralytics' AP at IoU 0.5."""
    from ultralytics.utils.metrics import ap_per_class

    if not len(target_cls):
        return float("nan")
    if not len(tp):
        return 0.0
    ap = ap_per_class(np.asarray(tp, bool)[:, None], np.asarray(conf), np.asarray(pred_cls), np.asarray(target_cls))[5]
    return float(ap[:, 0].sum() / len(np.unique(target_cls)))  # classes never predicted count as AP 0


def ap50_by_class(tp, conf, pred_cls, target_cls, names):
    """{class name: [AP at IoU 0.5, its ground-truth objects]} over the classes present in the ground truth (0 where
    never predicted): where map50's mean is lost. names: detector class id -> name."""
    target_cls = np.asarray(target_cls)
    present = [int(c) for c in np.unique(target_cls)]
    if not len(tp):
        return {names.get(c, str(c)): [0.0, int((target_cls == c).sum())] for c in present}
    from ultralytics.utils.metrics import ap_per_class

    out = ap_per_class(np.asarray(tp, bool)[:, None], np.asarray(conf), np.asarray(pred_cls), target_cls)
    ap = dict(zip(out[6].tolist(), out[5][:, 0].tolist()))
    return {names.get(c, str(c)): [round(ap.get(c, 0.0), 4), int((target_cls == c).sum())] for c in present}


def recall_by_type(hits, types):
    """{target type: [share found, objects]} of the counted targets, most objects first."""
    hits, types = np.asarray(hits, bool), np.asarray(types, dtype=object)
    order = sorted(set(types.tolist()), key=lambda t: (-(types == t).sum(), t))
    return {t: [round(float(hits[types == t].mean()), 4), int((types == t).sum())] for t in order}


def binary_iou(a, b):
    """IoU of two boolean masks of one shape (0 when both are empty)."""
    return (a & b).sum() / max((a | b).sum(), 1)


@torch.no_grad()
def mask_iou(sam, frames, masks, batch=32, onnx=None, per_object=False):
    """Mean IoU with the ground-truth masks of SAM prompted with the ground-truth boxes, and of those filled boxes,
    over all objects (masks: per frame (Ni, H, W) bool); returns (sam IoU, box IoU, objects), or with per_object the
    two (N,) arrays of IoUs in the frames' object order. onnx: SAM's ONNX Runtime sessions (Perception.onnx_sam)
    instead of torch."""
    ious, box_ious = [], []
    H, W = frames.shape[1:3]
    for s in range(0, len(frames), batch):
        chunk = slice(s, min(s + batch, len(frames)))
        gt_boxes = [boxes_from_masks(m) for m in masks[chunk]]
        out = sam_predict_batched(sam, frames[chunk], gt_boxes, onnx=onnx)
        for (logits, _, _), gb, gm in zip(out, gt_boxes, masks[chunk]):
            pred = (logits[:, 0] > sam.mask_threshold).cpu().numpy()
            for pm, g, bm in zip(pred, gm, box_masks(gb, H, W)):
                ious.append(binary_iou(pm, g))
                box_ious.append(binary_iou(bm, g))
    if per_object:
        return np.array(ious, float), np.array(box_ious, float)
    return float(np.mean(ious)), float(np.mean(box_ious)), len(ious)


def ignored_predictions(pred_boxes, pred_cls, tp, ignored_boxes, ignored_cls, threshold=0.5):
    """(N,) bool: prediction i is no true positive but matches an ignored ground-truth object of its class."""
    return ~np.asarray(tp, bool) & (class_iou(pred_boxes, pred_cls, ignored_boxes, ignored_cls) >= threshold).any(1)


def found(pred_boxes, pred_cls, gt_boxes, gt_cls, threshold=0.5):
    """(M,) bool: ground-truth object j has some prediction of its class at IoU >= threshold."""
    return (class_iou(pred_boxes, pred_cls, gt_boxes, gt_cls) >= threshold).any(0)


@torch.no_grad()
def evaluate(p, frames, masks, classes, batch=8, min_pixels=0, recall_conf=0.05, class_names=CLASSES):
    """dict(map50, map50_targets, recall, mask_iou, box_iou, round_mask_iou, round_box_iou, frames, boxes, ...) for
    Perception p (detections="yolo", masks="sam"); classes index class_names (data_classes()); see the module
    docstring."""
    from envs.appearance import SHAPES

    tp, conf, pred_cls, target_cls, hits, hit_pixels, hit_types = [], [], [], [], [], [], []
    names = {v: k for k, v in p.names.items()}  # detector class name -> its id
    target_ids = [k for k, v in p.names.items() if set(label_types(v)) & set(TARGETS)]  # a COCO "cup": Mug and Cup
    gt_is_target = []
    counted_pixels = recall_min_pixels(*frames.shape[1:3])  # the smallest target the recall counts
    for s in range(0, len(frames), batch):
        chunk = slice(s, min(s + batch, len(frames)))
        dets = p.detect(frames[chunk])  # as Perception.encode: no autocast around the detector
        for d, gm, gc in zip(dets, masks[chunk], classes[chunk]):
            gb, pixels = boxes_from_masks(gm), gm.sum((1, 2))
            pc = np.array([names[lab] for lab in d["labels"]], np.int64)
            # dataset ids index class_names; with the COCO detector a THOR type goes through THOR_TO_COCO, and types
            # the detector lacks get -1 (never predicted: AP 0)
            gt_names = [class_names[c] for c in gc]
            gc_det = np.array([names.get(t, names.get(THOR_TO_COCO.get(t), -1)) for t in gt_names], np.int64)
            kept = pixels >= min_pixels
            t = match_at_iou(d["boxes"], pc, gb[kept], gc_det[kept])
            keep = ~ignored_predictions(d["boxes"], pc, t, gb[~kept], gc_det[~kept])
            tp.append(t[keep])
            conf.append(d["scores"][keep])
            pred_cls.append(pc[keep])
            target_cls.append(gc_det[kept])
            is_target = np.isin(np.asarray(gt_names, dtype=object), TARGETS)
            gt_is_target.append(is_target[kept])
            big = (pixels >= counted_pixels) & is_target  # the recall counts targets only
            above = d["scores"] >= recall_conf
            hits.append(found(d["boxes"][above], pc[above], gb[big], gc_det[big]))
            hit_pixels.append(pixels[big])
            hit_types.append(np.asarray(gt_names, dtype=object)[big])
    with p._autocast():
        ious, box_ious = mask_iou(p.sam, frames, masks, batch, p.onnx_sam, per_object=True)
    cat = np.concatenate
    is_round = np.array([class_names[c] in SHAPES for c in cat(classes)], bool)
    hits = cat(hits)
    tp, conf, pred_cls, target_cls = cat(tp), cat(conf), cat(pred_cls), cat(target_cls)
    is_t, gt_is_t = np.isin(pred_cls, target_ids), cat(gt_is_target)
    return dict(
        map50=map50(tp, conf, pred_cls, target_cls),
        map50_targets=map50(tp[is_t], conf[is_t], pred_cls[is_t], target_cls[gt_is_t]),
        recall=float(hits.mean()) if len(hits) else float("nan"),
        recall_objects=len(hits),
        recall_by_size=recall_by_size(hits, cat(hit_pixels), counted_pixels),
        recall_by_type=recall_by_type(hits, cat(hit_types)) if len(hits) else {},
        ap50_by_class=ap50_by_class(tp, conf, pred_cls, target_cls, p.names),
        mask_iou=float(ious.mean()),
        box_iou=float(box_ious.mean()),
        round_mask_iou=float(ious[is_round].mean()) if is_round.any() else float("nan"),
        round_box_iou=float(box_ious[is_round].mean()) if is_round.any() else float("nan"),
        round_objects=int(is_round.sum()),
        frames=len(frames),
        boxes=len(ious),
        map_objects=len(target_cls),
    )


if __name__ == "__main__":
    args = tyro.cli(Args)
    torch.set_num_threads(args.threads)
    frames, masks, classes = load_split(args.data, args.split)
    class_names = data_classes(args.data)
    p = Perception(
        targets=VOCABULARY,  # with the targets encoding: every vocabulary class the detector has is kept
        yolo_weights=args.yolo_weights,
        sam_checkpoint=args.sam_checkpoint,
        sam_type=args.sam_type,
        device=args.device,
        precision=args.precision,
        conf=0.001,
        runtime=args.runtime,
    )
    r = evaluate(p, frames, masks, classes, args.batch, args.min_pixels, args.recall_conf, class_names)
    print(
        f"{args.data} {args.split}: {r['frames']} frames, {r['boxes']} objects; precision {args.precision}, "
        f"runtime {p.runtime}, "
        f"device {args.device}; yolo {Path(args.yolo_weights).name}, sam {args.sam_type} "
        f"({Path(args.sam_checkpoint).name})"
    )
    print(
        f"map50={r['map50']:.3f} ({r['map_objects']} objects of >= {args.min_pixels} px, {len(class_names)} classes) "
        f"map50_targets={r['map50_targets']:.3f} "
        f"recall={r['recall']:.3f} (conf {args.recall_conf}, IoU 0.5, {r['recall_objects']} objects of >= "
        f"{recall_min_pixels(*frames.shape[1:3]):.0f} px)\nmask_iou={r['mask_iou']:.3f} box_iou={r['box_iou']:.3f}; "
        "round shapes: "
        f"mask_iou={r['round_mask_iou']:.3f} box_iou={r['round_box_iou']:.3f} ({r['round_objects']} objects)"
    )
