# Speed and accuracy of the inference runtimes of perception/runtime.py; figures in results/perception_runtime_v1/README.md.
"""PyTorch vs ONNX Runtime for the frozen perception networks, side by side in one process, one thread.

    python -m perception.runtime_benchmark                  # Perception.encode per stage under each runtime
    python -m perception.runtime_benchmark --alternatives   # per network: OpenVINO, int8 (ORT), torch bf16

Frames: the first frames of episodes at seeds 10**6 + k (`held_out_frames`), which neither the weights' training nor
their validation data contain. The candidates take turns within each repetition, so that a slow spell of a shared
machine hits all of them; CPU figures are the process's CPU time, which other load on the machine hardly changes.
"""

import argparse
import logging
import tempfile
import time
import warnings

import numpy as np
import torch
from segment_anything.utils.transforms import ResizeLongestSide

from envs.machine import cpu_model, describe_machine
from perception import runtime as rt
from perception.boxes import box_iou
from perception.segmenter import box_mask_prompt
from perception.yolo_sam import Perception

CONF = 0.05  # ppo_perception.py's default detection threshold


def held_out_frames(scenes=("FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"), per_scene=4, task="v1"):
    """uint8 (N, 128, 128, 3) frames and their targets: resets at seeds 10**6 + k, k < per_scene, in each scene, in
    the look of `task` (v1: the committed weights', trained on v1 frames; a v2 detector's: v2, held-out layouts)."""
    from envs.thor import EVAL_LAYOUTS, ThorPickupEnv

    frames, targets = [], []
    layouts = EVAL_LAYOUTS[task]
    for scene in scenes:
        env = ThorPickupEnv(scene=scene, backend="minithor", width=128, height=128, task=task, layouts=layouts)
        for k in range(per_scene):
            obs, _ = env.reset(seed=10**6 + k)
            frames.append(obs["rgb"])
            targets.append(obs["target"])
        env.close()
    return np.stack(frames), np.array(targets)


def match_detections(ref, other, conf, margin=1e-3):
    """For the detections of `ref` scored at least conf + margin: how many `other` has with the same class at box
    IoU >= 0.99, and the lowest mask IoU among those."""
    clear = found = 0
    mask_ious = []
    for a, b in zip(ref, other):
        iou = box_iou(a["boxes"], b["boxes"]) * (np.array(a["labels"])[:, None] == np.array(b["labels"])[None])
        for i in np.nonzero(a["scores"] >= conf + margin)[0]:
            clear += 1
            j = int(iou[i].argmax()) if iou.shape[1] else -1
            if j >= 0 and iou[i, j] >= 0.99:
                found += 1
                union = (a["masks"][i] | b["masks"][j]).sum()
                mask_ious.append((a["masks"][i] & b["masks"][j]).sum() / union if union else 1.0)
    return found, clear, min(mask_ious, default=float("nan"))


def benchmark_runtimes(runtimes=("torch", "onnxruntime"), num_envs=8, repeats=20, warmup=3, conf=CONF):
    """Perception.encode under each runtime on the same held-out FloorPlan1 frames; medians of each stage (wall
    clock; the total also in CPU time), and each runtime's speed-up over the first."""
    frames, targets = held_out_frames(("FloorPlan1",), num_envs)
    models = {r: Perception(conf=conf, runtime=r) for r in runtimes}
    stages = ("yolo_net_ms", "detect_ms", "sam_encoder_ms", "sam_mask_decoder_ms", "sam_decoder_ms", "encode_ms")
    runs = {r: [] for r in runtimes}
    for i in range(repeats + warmup):
        for r, p in models.items():
            t, cpu = time.perf_counter(), time.process_time()
            p.encode(frames, targets)
            wall, cpu = (time.perf_counter() - t) * 1000, (time.process_time() - cpu) * 1000
            if i >= warmup:
                runs[r].append(dict(total_ms=wall, total_cpu_ms=cpu, **{k: p.times[k] for k in stages}))
    boxes = sum(len(d["boxes"]) for d in models[runtimes[0]].detect(frames))
    print(
        f"{describe_machine()} ({cpu_model()}), torch threads {torch.get_num_threads()}; "
        f"{num_envs} held-out MiniThor frames 128x128, conf {conf}, {boxes} boxes; median of {repeats}"
    )
    rows = ("total_ms", "total_cpu_ms") + stages
    med = {r: {k: float(np.median([x[k] for x in runs[r]])) for k in rows} for r in runtimes}
    print(f"{'stage (ms)':22s}" + "".join(f"{r:>14s}" for r in runtimes) + "".join(
        f"{r + ' speed-up':>24s}" for r in runtimes[1:]))  # fmt: skip
    for k in rows:
        row = f"{k:22s}" + "".join(f"{med[r][k]:14.1f}" for r in runtimes)
        print(row + "".join(f"{med[runtimes[0]][k] / max(med[r][k], 1e-9):23.2f}x" for r in runtimes[1:]))
    return med


def cpu_ms(fn, calls=5):
    fn()
    start = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - start) * 1000 / calls


def network_inputs(p, frames):
    """The three networks' inputs for `frames`, as Perception computes them: YOLO images, SAM images, and the
    decoder's per-box embeddings, boxes and mask prompts for the boxes YOLO finds."""
    yolo = torch.from_numpy(frames).permute(0, 3, 1, 2).float().div(255).numpy()
    sam = p.sam.preprocess(torch.from_numpy(frames).permute(0, 3, 1, 2).contiguous()).numpy()
    boxes = [d["boxes"] for d in p.detect(frames)]
    frame_of_box = torch.cat([torch.full((len(b),), j, dtype=torch.long) for j, b in enumerate(boxes)])
    model_boxes = ResizeLongestSide(128).apply_boxes_torch(torch.as_tensor(np.concatenate(boxes)), (128, 128))
    embeddings = p.onnx_sam.embed(torch.from_numpy(sam))[frame_of_box]
    decoder = dict(embeddings=embeddings.numpy(), boxes=model_boxes.numpy())
    decoder.update(mask_prompt=box_mask_prompt(p.sam, model_boxes).numpy())
    return dict(yolo=dict(images=yolo), sam_encoder=dict(images=sam), sam_decoder=decoder)


def quantize(p, calibration, directory):
    """int8 variants of the exports: YOLO's convolutions static (QDQ, per channel, calibrated on `calibration`
    frames), SAM's encoder static and dynamic, SAM's decoder dynamic. {(network, variant): path}."""
    from onnxruntime.quantization import (
        CalibrationDataReader,
        QuantFormat,
        QuantType,
        quantize_dynamic,
        quantize_static,
    )

    class Frames(CalibrationDataReader):
        def __init__(self, images):
            self.batches = iter([dict(images=images[i : i + 8]) for i in range(0, len(images), 8)])

        def get_next(self):
            return next(self.batches, None)

    inputs = network_inputs(p, calibration)
    paths = p.export_paths
    out = {}
    static = dict(quant_format=QuantFormat.QDQ, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)
    for name, ops in (("yolo", ["Conv"]), ("sam_encoder", None)):
        out[name, "int8 static"] = f"{directory}/{name}_static.onnx"
        images = Frames(inputs[name]["images"])
        quantize_static(
            paths[name], out[name, "int8 static"], images, per_channel=True, op_types_to_quantize=ops, **static
        )
    for name in ("sam_encoder", "sam_decoder"):
        out[name, "int8 dynamic"] = f"{directory}/{name}_dynamic.onnx"
        quantize_dynamic(paths[name], out[name, "int8 dynamic"], weight_type=QuantType.QInt8)
    return out


def benchmark_alternatives(num_envs=8, rounds=8):
    """Per network, CPU ms of ONNX Runtime fp32 against OpenVINO fp32, ORT int8 and torch fp32 / bf16; and for each
    int8 variant in Perception, the clear torch detections it finds at box IoU >= 0.99 and its lowest mask IoU."""
    try:  # optional, benchmark-only: pip install openvino
        import openvino
    except ImportError:
        openvino = None
    logging.getLogger().setLevel(logging.ERROR)  # the quantizer's advice
    p_torch, p_ort = Perception(conf=CONF), Perception(conf=CONF, runtime="onnxruntime")
    p_bf16 = Perception(conf=CONF, precision="bf16")
    frames, _ = held_out_frames(("FloorPlan1",), num_envs)
    from envs.thor import ThorPickupEnv

    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", width=128, height=128)
    calibration = np.stack([env.reset(seed=k)[0]["rgb"] for k in range(32)])  # training seeds, not held out
    env.close()
    directory = tempfile.mkdtemp(prefix="perception_int8_")
    variants = quantize(p_ort, calibration, directory)
    inputs = network_inputs(p_ort, frames)
    core = openvino.Core() if openvino else None
    ov_config = {"INFERENCE_NUM_THREADS": torch.get_num_threads(), "PERFORMANCE_HINT": "LATENCY"}
    torch_nets = dict(
        yolo=(p_torch._torch_yolo, p_bf16._torch_yolo, lambda x: torch.from_numpy(x["images"])),
        sam_encoder=(p_torch.sam.image_encoder, p_bf16.sam.image_encoder, lambda x: torch.from_numpy(x["images"])),
    )
    print(f"{describe_machine()} ({cpu_model()}), threads {torch.get_num_threads()}; "
          f"{num_envs} held-out frames, {len(inputs['sam_decoder']['boxes'])} boxes; CPU ms, median of {rounds}")  # fmt: skip
    for name, feed in inputs.items():
        fns = {"ort fp32": (lambda s=rt.OnnxModel(p_ort.export_paths[name]).session: s.run(None, feed))}
        if core is not None:
            compiled = core.compile_model(core.read_model(p_ort.export_paths[name]), "CPU", ov_config)
            fns["openvino fp32"] = lambda: compiled(feed)
        for (net, variant), path in variants.items():
            if net == name:
                fns[f"ort {variant}"] = lambda s=rt.OnnxModel(path).session: s.run(None, feed)
        if name in torch_nets:
            fp32, bf16, tensor = torch_nets[name]
            x = tensor(feed)
            fns["torch fp32"] = lambda: fp32(x)
            fns["torch bf16"] = lambda: bf16(x.bfloat16() if name == "sam_encoder" else x)
        times = {k: [] for k in fns}
        with torch.inference_mode():
            for _ in range(rounds):
                for k, fn in fns.items():
                    times[k].append(cpu_ms(fn))
        base = np.median(times["ort fp32"])
        print(
            f"  {name:12s}"
            + "  ".join(f"{k} {np.median(v):.1f} ({base / np.median(v):.2f}x)" for k, v in times.items())
        )
    test_frames, test_targets = held_out_frames()
    _, ref = p_torch.encode(test_frames, test_targets, return_detections=True)
    for (net, variant), path in variants.items():
        q = Perception(conf=CONF, runtime="onnxruntime")
        if net == "yolo":
            q.onnx_yolo = rt.OnnxModel(path)
        else:
            setattr(q.onnx_sam, "encoder" if net == "sam_encoder" else "decoder", rt.OnnxModel(path))
        _, dets = q.encode(test_frames, test_targets, return_detections=True)
        found, clear, worst = match_detections(ref, dets, CONF)
        print(
            f"  {net} {variant}: {found}/{clear} clear torch detections at box IoU >= 0.99, lowest mask IoU {worst:.3f}"
        )
    _, dets = p_ort.encode(test_frames, test_targets, return_detections=True)
    found, clear, worst = match_detections(ref, dets, CONF)
    print(f"  onnxruntime fp32: {found}/{clear} clear torch detections at box IoU >= 0.99, lowest mask IoU {worst:.3f}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alternatives", action="store_true", help="OpenVINO, int8 and bf16 per network instead")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    warnings.filterwarnings("ignore", category=torch.jit.TracerWarning)
    if a.alternatives:
        benchmark_alternatives(a.num_envs)
    else:
        benchmark_runtimes(num_envs=a.num_envs)
