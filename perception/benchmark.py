# Speed of perception/yolo_sam.py: batched vs per-image perception, and batched SAM throughput; figures in README.md.
"""Benchmarks and the per-image reference pipeline of perception/yolo_sam.py.

    python -m perception.benchmark [--precision bf16] [--threads 2]   # batched vs per-image at 8 MiniThor frames
    python -m perception.benchmark --sam-throughput --sam-type vit_b --device cuda --precision bf16

`encode_per_image_reference` is the conventional pipeline (YOLO.predict, then SamPredictor per frame and box) that
the tests and the benchmark compare the batched `Perception.encode` with.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from segment_anything import SamPredictor

from perception.encoding import encode_detections
from perception.segmenter import (
    add_box_logit_prior,
    box_mask_prompt,
    build_sam,
    sam_predict_batched,
    uses_box_mask_prompt,
)
from perception.weights import DEFAULT_SAM_CHECKPOINT, DEFAULT_SAM_TYPE, DEFAULT_YOLO_WEIGHTS
from perception.yolo_sam import Perception


@torch.no_grad()
def encode_per_image_reference(p, frames, target_idx, return_detections=False):
    """The conventional per-image pipeline through the packages' public APIs, for the benchmark and the tests: per
    frame one `YOLO.predict`, one `SamPredictor.set_image` and one `SamPredictor.predict` per box; then the same
    encoding as `Perception.encode` (which must give the same tensor, fp32), with its detections on request.
    Needs detections="yolo", masks="sam"."""
    if p.yolo is None or p.sam is None:
        raise ValueError("the per-image reference needs Perception(detections='yolo', masks='sam')")
    predictor = SamPredictor(p.sam)
    H, W = frames[0].shape[:2]
    dets = []
    for f in frames:
        d = p._detection(p._predict([f])[0])
        d["masks"] = np.zeros((len(d["boxes"]), H, W), bool)
        if len(d["boxes"]):
            predictor.set_image(f)
        for i, box in enumerate(d["boxes"]):
            mask_input = None
            if uses_box_mask_prompt(p.sam):
                model_box = torch.as_tensor(predictor.transform.apply_boxes(box[None], (H, W)))
                mask_input = box_mask_prompt(p.sam, model_box)[0].cpu().numpy()
            logits, _, _ = predictor.predict(box=box, mask_input=mask_input, multimask_output=False, return_logits=True)
            logits = add_box_logit_prior(p.sam, torch.as_tensor(logits)[None], box[None], H, W)[0]
            d["masks"][i] = (logits[0] > p.sam.mask_threshold).numpy()
        dets.append(d)
    enc = encode_detections(dets, np.asarray(target_idx), H, W).to(p.device)
    return (enc, dets) if return_detections else enc


def benchmark(
    num_envs=8,
    size=128,
    repeats=20,
    yolo_weights=DEFAULT_YOLO_WEIGHTS,
    sam_checkpoint=DEFAULT_SAM_CHECKPOINT,
    sam_type=DEFAULT_SAM_TYPE,
    device="cpu",
    precision="fp32",
    reference=True,
):
    """Batched vs per-image perception on `num_envs` frames (MiniThor frames when the env is there, else noise):
    batched = one `Perception.encode` of all frames; per_image = the same `encode` one frame at a time (B = 1), both
    at `precision`; reference = `encode_per_image_reference` (the packages' per-image APIs, fp32)."""
    frames = None
    try:
        from envs.thor import ThorPickupEnv

        env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", width=size, height=size)
        frames, targets = [], []
        obs, _ = env.reset(seed=0)
        rng = np.random.default_rng(0)
        while len(frames) < num_envs:
            obs, *_ = env.step(int(rng.integers(0, 5)))
            frames.append(obs["rgb"])
            targets.append(obs["target"])
        env.close()
        frames, targets, source = np.stack(frames), np.array(targets), "MiniThor FloorPlan1"
    except Exception as e:  # the env is optional here
        rng = np.random.default_rng(0)
        frames = rng.integers(0, 256, (num_envs, size, size, 3), dtype=np.uint8)
        targets, source = np.zeros(num_envs, np.int64), f"random noise ({type(e).__name__}: no MiniThor)"
    p = Perception(
        yolo_weights=yolo_weights, sam_checkpoint=sam_checkpoint, sam_type=sam_type, device=device, precision=precision
    )
    # fp32 models for the public per-image APIs, and for per-image at fp32 when `precision` is not: bf16 only pays off
    # batched, so batched bf16 is compared with the faster of the two per-image runs
    p32 = (
        p
        if precision == "fp32"
        else Perception(yolo_weights=yolo_weights, sam_checkpoint=sam_checkpoint, sam_type=sam_type, device=device)
    )
    stages = ("detect_ms", "sam_encoder_ms", "sam_decoder_ms", "encode_ms")

    def sync():
        if p.device.type == "cuda":
            torch.cuda.synchronize()

    def run(model, chunks, ref=False):
        """One encode per chunk of frames; returns wall ms and per-stage ms summed over the chunks."""
        sync()
        t = time.perf_counter()
        st = dict.fromkeys(stages, 0.0)
        boxes = 0
        for c in chunks:
            if ref:
                _, dets = encode_per_image_reference(model, frames[c], targets[c], return_detections=True)
            else:
                _, dets = model.encode(frames[c], targets[c], return_detections=True)
                for k in stages:
                    st[k] += model.times[k]
            boxes += sum(len(d["boxes"]) for d in dets)
        sync()
        return (time.perf_counter() - t) * 1000, st, boxes

    whole, singles = [slice(0, num_envs)], [slice(b, b + 1) for b in range(num_envs)]
    modes = {
        "batched": (p, whole),  # one encode on B = num_envs frames
        "per_image": (p, singles),
    }  # the same encode on B = 1, frame by frame
    if p32 is not p:
        modes["per_image_fp32"] = (p32, singles)
    if reference:  # YOLO.predict + SamPredictor, frame by frame and box by box
        modes["reference"] = (p32, whole)
    for name, (model, chunks) in modes.items():
        run(model, chunks, name == "reference")  # warm-up
    # the modes take turns within each repetition, so that a slow spell of a shared machine hits all of them
    runs = {name: [] for name in modes}
    for _ in range(repeats):
        for name, (model, chunks) in modes.items():
            runs[name].append(run(model, chunks, name == "reference"))
    res = {}
    for name in modes:
        order = np.argsort([r[0] for r in runs[name]])
        ms, st, boxes = runs[name][order[len(order) // 2]]  # the median repetition
        res[name] = dict(ms=ms, boxes=boxes, **st)
    print(
        f"frames: {num_envs} x {size}x{size} ({source}), device {device}, threads {torch.get_num_threads()}, "
        f"sam {sam_type} ({Path(sam_checkpoint).name if sam_checkpoint else 'random init'}), yolo "
        f"{Path(str(yolo_weights)).name}, conf {p.conf}, boxes {res['batched']['boxes']}, median of {repeats}"
    )
    for name in [m for m in modes if m != "reference"]:
        r = res[name]
        print(
            f"  {name:9s}: total {r['ms']:6.1f} ms = detect {r['detect_ms']:5.1f} + sam encoder "
            f"{r['sam_encoder_ms']:5.1f} + sam decoder {r['sam_decoder_ms']:5.1f} + encoding {r['encode_ms']:4.1f} "
            f"(+ rest {r['ms'] - sum(r[k] for k in stages):4.1f})"
        )
    best = min(res["per_image"]["ms"], res.get("per_image_fp32", res["per_image"])["ms"])  # the faster per-image
    line = f"batched_ms={res['batched']['ms']:.1f} per_image_ms={best:.1f} speedup={best / res['batched']['ms']:.2f}"
    if reference:
        print(
            f"  reference: total {res['reference']['ms']:6.1f} ms (YOLO.predict + SamPredictor per frame and box, "
            f"fp32; boxes {res['reference']['boxes']})"
        )
        line += (
            f" reference_ms={res['reference']['ms']:.1f} "
            f"speedup_vs_reference={res['reference']['ms'] / res['batched']['ms']:.2f}"
        )
    print(line)
    return res


def benchmark_sam_throughput(sam_type="vit_b", batch=32, repeats=5, device="cuda", precision="bf16", boxes_per_image=1):
    """Batched SAM images/s (random init; encoder + decoder, one box per image), for the GPU report."""
    sam = build_sam(sam_type, None).to(device).eval()
    s = sam.image_encoder.img_size
    frames = np.random.default_rng(0).integers(0, 256, (batch, s, s, 3), dtype=np.uint8)
    boxes = [np.array([[s * 0.25, s * 0.25, s * 0.75, s * 0.75]] * boxes_per_image, np.float32)] * batch
    dtype = {"bf16": torch.bfloat16, "fp16": torch.float16}.get(precision)
    with torch.autocast(torch.device(device).type, dtype=dtype, enabled=dtype is not None):
        sam_predict_batched(sam, frames, boxes)
        torch.cuda.synchronize() if device.startswith("cuda") else None
        t = time.perf_counter()
        for _ in range(repeats):
            sam_predict_batched(sam, frames, boxes)
        torch.cuda.synchronize() if device.startswith("cuda") else None
    ips = batch * repeats / (time.perf_counter() - t)
    print(f"sam {sam_type} batch {batch} {precision} on {device}: images_per_s={ips:.1f}")
    return ips


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sam-throughput", action="store_true", help="batched SAM images/s (GPU report) instead")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 = one core, as measured in README)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--precision", default="fp32")
    ap.add_argument("--sam-type", default=DEFAULT_SAM_TYPE)
    ap.add_argument("--batch", type=int, default=32)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    if a.sam_throughput:
        benchmark_sam_throughput(a.sam_type, a.batch, device=a.device, precision=a.precision)
    else:
        benchmark(a.num_envs, a.size, device=a.device, precision=a.precision)
