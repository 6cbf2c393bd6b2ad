# Trains the project's small SAM (segment_anything modules, 128x128 input; --img-size 256 for a 16x16 token grid) on
# ground-truth masks with box prompts.
# The committed weights, their mask IoU and the exact command: README.md, section "Perception".
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import tyro

from perception.boxes import box_masks, boxes_from_masks
from perception.evaluate import load_split, mask_iou
from perception.segmenter import build_sam_mini, sam_decode, sam_embed


@dataclass
class Args:
    data: str = "runs/perception/v2_data"
    """dataset root written by python -m perception.dataset"""
    out: str = "perception/weights/sam_mini_minithor_v2.pt"
    """checkpoint (config + fp16 weights)"""
    seed: int = 0
    """torch/numpy seed"""
    minutes: float = 8.0
    """wall-clock training budget"""
    max_steps: int = 20000
    """upper bound on optimizer steps"""
    frames_per_batch: int = 16
    """frames per step"""
    boxes_per_frame: int = 6
    """at most this many objects (box prompts) per frame and step"""
    learning_rate: float = 1e-3
    """AdamW learning rate (cosine-decayed over the time budget, or over --max-steps where those end first)"""
    box_jitter: float = 0.1
    """box corners move by up to this share of the box size (detector boxes are not exact)"""
    threads: int = 1
    """torch threads"""
    init: str = ""
    """continue from this checkpoint (the same format as --out) instead of a random init"""
    box_logit_prior: float = 4.0
    """the box prior on the mask logits (segmenter.MINI_SAM_CONFIG); when the model did not have this one, the
    decoder's mask output layers start at zero, so training starts from the filled boxes"""
    val_data: str = ""
    """dataset whose val split is evaluated at the end (default: --data)"""
    img_size: int = 0
    """SAM's input side (a multiple of its 16 px patch): 0 keeps --init's (128 without one); another size
    interpolates --init's position embeddings to the new token grid (segmenter.build_sam_mini)"""


def dice_loss(logits, target):
    p = logits.sigmoid().flatten(1)
    t = target.flatten(1)
    return (1 - (2 * (p * t).sum(1) + 1) / (p.sum(1) + t.sum(1) + 1)).mean()


if __name__ == "__main__":
    args = tyro.cli(Args)
    if args.img_size < 0 or args.img_size % 16:
        raise SystemExit(f"--img-size {args.img_size}: use 0 (keep --init's) or a multiple of SAM's 16 px patch")
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    frames, masks, _ = load_split(args.data, "train")
    val_frames, val_masks, _ = load_split(args.val_data or args.data, "val")
    with_objects = [i for i in range(len(frames)) if len(masks[i])]
    print(
        f"train {len(frames)} frames ({len(with_objects)} with objects, {sum(map(len, masks))} masks), "
        f"val {len(val_frames)} frames"
    )
    sizes = dict(img_size=args.img_size) if args.img_size else {}
    sam = build_sam_mini(args.init or None, **sizes).float().train()
    print(f"SAM input {sam.image_encoder.img_size} px: a {sam.image_encoder.img_size // 16}^2 token grid")
    if sam.config["box_logit_prior"] != args.box_logit_prior or not args.init:
        sam.config["box_logit_prior"] = args.box_logit_prior
        for mlp in sam.mask_decoder.output_hypernetworks_mlps:  # logits = the prior: the masks start as the boxes
            torch.nn.init.zeros_(mlp.layers[-1].weight)
            torch.nn.init.zeros_(mlp.layers[-1].bias)
    H, W = frames.shape[1:3]
    sam.eval()
    print(f"start: val mask IoU (SAM, gt box prompts) = {mask_iou(sam, val_frames, val_masks)[0]:.3f}")
    sam.train()
    optimizer = torch.optim.AdamW(sam.parameters(), lr=args.learning_rate, weight_decay=1e-4)
    start, step = time.time(), 0
    budget = args.minutes * 60
    while step < args.max_steps and time.time() - start < budget:
        frac = max((time.time() - start) / budget, step / args.max_steps)  # whichever budget ends first
        for g in optimizer.param_groups:
            g["lr"] = args.learning_rate * (0.02 + 0.98 * 0.5 * (1 + np.cos(np.pi * min(frac, 1.0))))
        idx = rng.choice(with_objects, args.frames_per_batch, replace=False)
        gt, fob = [], []
        for j, i in enumerate(idx):
            pick = rng.permutation(len(masks[i]))[: args.boxes_per_frame]
            gt.append(masks[i][pick])
            fob += [j] * len(pick)
        gt = np.concatenate(gt)
        boxes = boxes_from_masks(gt)
        size = np.tile(boxes[:, 2:] - boxes[:, :2], 2)  # w, h, w, h
        boxes = boxes + rng.uniform(-args.box_jitter, args.box_jitter, boxes.shape) * np.maximum(size, 2)
        boxes = np.clip(boxes, 0, [W, H, W, H]).astype(np.float32)
        emb, input_size = sam_embed(sam, list(frames[idx]))
        logits, iou_pred, _ = sam_decode(sam, emb, torch.as_tensor(fob), torch.as_tensor(boxes), input_size, (H, W))
        target = torch.as_tensor(gt, dtype=torch.float32)
        logits = logits[:, 0]
        with torch.no_grad():
            p = logits > 0
            iou = (p & (target > 0)).flatten(1).sum(1) / ((p | (target > 0)).flatten(1).sum(1)).clamp(min=1)
        # most pixels are far from the (small) objects: BCE over the whole frame saturates every logit negative
        # before dice can act, so BCE is weighted to the prompt box grown by half its size
        grow = np.tile(boxes[:, 2:] - boxes[:, :2], 2) * np.array([-0.5, -0.5, 0.5, 0.5])
        near = torch.as_tensor(box_masks(boxes + grow, H, W), dtype=torch.float32)
        bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
        bce = ((bce * near).flatten(1).sum(1) / near.flatten(1).sum(1).clamp(min=1)).mean() + 0.1 * bce.mean()
        loss = bce + dice_loss(logits, target) + F.mse_loss(iou_pred[:, 0], iou.float())
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(sam.parameters(), 1.0)
        optimizer.step()
        step += 1
        if step % 50 == 0:
            print(f"step {step} {time.time() - start:.0f}s loss {loss.item():.3f} batch IoU {iou.mean().item():.3f}")
    sam.eval()
    miou, box_miou, n = mask_iou(sam, val_frames, val_masks)
    print(
        f"val mask IoU (SAM, gt box prompts) = {miou:.3f}; filled-box IoU = {box_miou:.3f}; {n} objects; {step} steps"
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        dict(
            config=sam.config,
            model={k: v.half() for k, v in sam.state_dict().items()},
            val_mask_iou=miou,
            val_box_iou=box_miou,
            steps=step,
            init=args.init,
        ),
        args.out,
    )
    print(f"{args.out}: {Path(args.out).stat().st_size / 2**20:.1f} MiB")
