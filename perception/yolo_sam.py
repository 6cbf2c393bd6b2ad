# Perception for the pickup agent: ultralytics YOLO boxes -> segment-anything masks -> a small tensor for the CNN.
# Results (benchmark, detector mAP50, mask IoU) are in README.md, section "Perception".
"""Batched YOLO + SAM perception.

Pipeline, for B frames at once (one per vector env):
  1. detection: one ultralytics YOLO call for all B frames (or the simulator's ground truth, ``detections="gt"``);
  2. segmentation: one SAM image-encoder call for the frames that have boxes, then one prompt-encoder + mask-decoder
     call for all boxes of all frames (boxes flattened, each box paired with its frame's image embedding);
     ``masks="box"`` fills the boxes instead, ``masks="gt"`` takes the simulator's instance masks;
  3. encoding: a fixed-size float32 tensor (B, C, H, W) at the frame's resolution, its channels named by the
     `encoding` (perception/encoding.py; "targets", the default: target, objects of the target types, confidence).

What perception can name is perception/vocabulary.py: the 19 target types and the kitchen types a COCO detector has.
A detection "is of the target type" when its detector class maps to that THOR type: the project's MiniThor detector
predicts THOR types directly; the official COCO detector (yolov5su.pt) goes through THOR_TO_COCO, so "cup" counts for
both Mug and Cup, and types COCO lacks (Bread, Egg, Pan, ...) are never detected by it.

Weights: by default the MiniThor detector and small SAM the project trains and commits under perception/weights/
(see the Perception section of README.md for the commands). Official weights: ``yolo_weights="yolov5su.pt"`` (ultralytics
downloads it when online) and ``sam_type="vit_b"|"vit_l"|"vit_h"`` with ``sam_checkpoint`` a local file or the
official file name (downloaded to a cache and checked against its SHA-256 when online).

`python -m perception.benchmark` (perception/benchmark.py) times batched vs per-image perception at 8 environments.
Runtime: ``runtime="onnxruntime"`` (or ``"auto"``) runs the YOLO network and SAM's encoder and decoder on ONNX Runtime,
exported by perception/runtime.py; results/perception_runtime_v1/README.md has its figures.
"""

import copy
import hashlib
import importlib.metadata
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from perception import runtime as rt
from perception.boxes import box_iou, box_masks
from perception.cache import DetectionCache, DiskDetectionCache, frame_key
from perception.encoding import encode_detections, resolve_encoding
from perception.segmenter import build_sam, sam_predict_batched, sam_prompt_decode
from perception.vocabulary import TARGETS, label_types
from perception.weights import (
    DEFAULT_SAM_CHECKPOINT,
    DEFAULT_YOLO_WEIGHTS,
    OFFICIAL_YOLO_URL,
    SAM_CHECKPOINTS,
    describe_weights,
    file_sha256,
    is_online,
    sam_type_of,
    torch_file_problem,
    weights_record,
)

CLASSES = TARGETS  # the episode's target types (envs.thor.DEFAULT_TARGETS): the 19-class MiniThor detector's classes


# ---------------------------------------------------------------------------------------------------------- YOLO
def load_yolo(weights=DEFAULT_YOLO_WEIGHTS):
    """An ultralytics YOLO from a local .pt (or a model .yaml, untrained); an official name such as "yolov5su.pt"
    is downloaded by ultralytics when online. Offline and missing -> FileNotFoundError naming the file."""
    weights = str(weights)
    if not (Path(weights).exists() or weights.endswith((".yaml", ".yml"))):
        from ultralytics.utils import SETTINGS
        from ultralytics.utils.downloads import GITHUB_ASSETS_NAMES

        name = Path(weights).name
        if (Path(SETTINGS["weights_dir"]) / name).exists():
            weights = str(Path(SETTINGS["weights_dir"]) / name)
        elif not (name in GITHUB_ASSETS_NAMES and Path(weights).name == weights and is_online()):
            hint = (
                f"download {OFFICIAL_YOLO_URL.format(name=name)} and pass its path"
                if name in GITHUB_ASSETS_NAMES
                else "pass the path of an existing ultralytics .pt file"
            )
            raise FileNotFoundError(
                f"YOLO weights '{weights}' not found and cannot be downloaded here (offline or not an official "
                f"ultralytics asset): {hint} (--yolo-weights), or use the project's MiniThor weights "
                f"{DEFAULT_YOLO_WEIGHTS}."
            )
    from ultralytics import YOLO

    try:
        return YOLO(weights)
    except Exception as e:  # ultralytics' own errors span several lines: one naming the file instead
        if weights.endswith((".yaml", ".yml")):
            raise ValueError(f"YOLO model file '{weights}' does not build: {' '.join(str(e).split())[:200]}") from None
        raise ValueError(
            f"YOLO weights '{weights}': {torch_file_problem(weights, 'an ultralytics YOLO model')}"
        ) from None


def predict_keeping_threads(yolo, source, **kwargs):
    """`yolo.predict(source, **kwargs)` without its side effect on CPU: ultralytics' select_device sets torch's
    thread count to min(8, cpu_count - 1) on every call (1 on a 2-core machine), for the whole process."""
    threads = torch.get_num_threads()
    try:
        return yolo.predict(source, **kwargs)
    finally:
        torch.set_num_threads(threads)


def class_target_matrix(names, targets):
    """(max class id + 1, len(targets)) bool: which episode target types a detector class counts for."""
    m = np.zeros((max(names) + 1, len(targets)), dtype=bool)
    for c, name in names.items():
        for t, ttype in enumerate(targets):
            m[c, t] = ttype in label_types(name)  # a COCO "cup" counts for Mug and Cup
    return m


# ------------------------------------------------------------------------------------------------------ Perception
class Perception:
    """Frozen detector + segmenter producing the (B, C, H, W) encoding for the agent's CNN.

    encoding: a name of perception/encoding.py's ENCODINGS: the channels, and the THOR types kept for them (the
    detector's other classes, and the simulator's other objects under detections="gt", are dropped).
    masks: "sam" (SAM from the boxes) | "box" (filled boxes) | "gt" (the simulator's instance masks; with YOLO
    detections each box takes the mask of the ground-truth object whose box overlaps it most).
    detections: "yolo" | "gt" (ground-truth objects of the target types, from info["gt"], confidence 1).
    yolo_fast: frames already at the detector's input size (e.g. 128x128 with the MiniThor detector) skip
    `YOLO.predict`'s per-call pipeline: the fused ultralytics model runs on one batched tensor, then ultralytics' NMS
    (same result as predict(), tested); other sizes, or yolo_fast=False, go through predict() with its letterbox.
    precision: "fp32" | "bf16" | "fp16": on CUDA, autocast for SAM and a half/fp32 detector; on CPU, "bf16" casts
    the two backbones' weights (the YOLO net of the direct path and SAM's image encoder; pays off at B >= 8 on CPUs
    with AMX, costs at B = 1), "fp16" is ignored; compile: torch.compile SAM's encoder
    and decoder; sam_img_size: official SAM encoder input size (1024 by default); cache_bytes: the size of the
    per-frame DetectionCache (0: none), used where the detections depend on the frame alone (YOLO + SAM or box);
    cache_dir: where the DiskDetectionCache that every run with these settings shares lives (None: none; also off
    for random-init weights, whose output is not a function of the settings).
    runtime: "torch" | "onnxruntime" | "auto" (perception/runtime.py): where the YOLO network of the direct path and
    SAM's encoder and decoder run; "auto" is onnxruntime on CPU in fp32 where it is installed, else torch. The
    resolved name is `self.runtime`, the ONNX files `self.export_paths` (exported on first use, cached by content)."""

    def __init__(
        self,
        targets=CLASSES,
        yolo_weights=DEFAULT_YOLO_WEIGHTS,
        sam_checkpoint=DEFAULT_SAM_CHECKPOINT,
        sam_type=None,
        masks="sam",
        detections="yolo",
        device="cpu",
        conf=0.25,
        iou=0.7,
        yolo_imgsz=None,
        precision="fp32",
        compile=False,
        sam_img_size=None,
        yolo_fast=True,
        cache_bytes=0,
        cache_dir=None,
        runtime="torch",
        encoding="targets",
    ):
        if masks not in ("sam", "box", "gt"):
            raise ValueError(f"masks must be one of sam, box, gt; got '{masks}'")
        if detections not in ("yolo", "gt"):
            raise ValueError(f"detections must be one of yolo, gt; got '{detections}'")
        if precision not in ("fp32", "bf16", "fp16"):
            raise ValueError(f"precision must be one of fp32, bf16, fp16; got '{precision}'")
        self.runtime = rt.resolve_runtime(runtime, device, precision)
        sam_type = sam_type or sam_type_of(sam_checkpoint)  # None: from the checkpoint's file name
        self.targets, self.masks, self.detections = tuple(targets), masks, detections
        self.device, self.conf, self.iou, self.precision = torch.device(device), conf, iou, precision
        self.encoding = resolve_encoding(encoding)
        self.num_channels = self.encoding.num_channels
        self.kept_types = self.targets if self.encoding.types is None else self.encoding.types
        self.yolo = self.sam = self._yolo_net = None
        self.yolo_fast = yolo_fast
        if detections == "yolo":
            self.yolo = load_yolo(yolo_weights)
            self.names = self.yolo.names
            self.match = class_target_matrix(self.names, self.targets)
            self.keep_classes = [c for c, n in self.names.items() if set(label_types(n)) & set(self.kept_types)]
            if (
                self.encoding.types is not None
                and set(self.kept_types) - set(TARGETS)
                and not any(set(label_types(self.names[c])) - set(TARGETS) for c in self.keep_classes)
            ):
                raise ValueError(
                    f"--encoding {self.encoding.name} draws the room's types, but the detector {yolo_weights} names "
                    "only target types: give it a vocabulary detector (perception/README.md) or use --encoding targets"
                )
            self.yolo_imgsz = yolo_imgsz or (self.yolo.overrides.get("imgsz") or 640)
            self.yolo.to(self.device)
        if masks == "sam":
            self.sam = build_sam(sam_type, sam_checkpoint, sam_img_size).to(self.device).eval()
            for p in self.sam.parameters():
                p.requires_grad_(False)
            if precision == "bf16" and self.device.type == "cpu":
                # bf16 weights for the ViT encoder on CPU (oneDNN, AMX where the CPU has it); the small decoder
                # stays fp32: its many tiny matmuls run slower in bf16 on CPU (results/perception_runtime_v1)
                self.sam.image_encoder.to(torch.bfloat16)
            if compile:
                self.sam.image_encoder = torch.compile(self.sam.image_encoder)
                self.sam.mask_decoder.transformer = torch.compile(self.sam.mask_decoder.transformer)
        self.onnx_yolo = self.onnx_sam = None
        self.export_paths = {}
        if self.runtime == "onnxruntime":
            try:
                self._load_onnx()
            except Exception as e:  # "auto" is a speed choice: without a working export it runs torch, as before
                if runtime != "auto":
                    raise
                warnings.warn(f"runtime auto: ONNX Runtime not usable here ({type(e).__name__}: {e}); using torch")
                self.runtime, self.onnx_yolo, self.onnx_sam, self.export_paths = "torch", None, None, {}
        self.weights = describe_weights(
            yolo_weights if self.yolo else None, sam_type if self.sam else None, sam_checkpoint if self.sam else None
        )
        self.record = weights_record(  # saved in the checkpoint: what the policy sees through (weights_mismatch)
            (getattr(self.yolo, "ckpt_path", None) or yolo_weights) if self.yolo else None, sam_type if self.sam else None, sam_checkpoint if self.sam else None,
            self.encoding.name, self.kept_types,
        )  # fmt: skip
        cacheable = detections == "yolo" and masks != "gt"
        self.cache = DetectionCache(cache_bytes) if cache_bytes and cacheable else None
        self.disk_cache = None
        if cache_dir is not None and cacheable:
            namespace = self._cache_namespace(yolo_weights, sam_type, sam_checkpoint, sam_img_size, compile)
            self.disk_cache = DiskDetectionCache(cache_dir, namespace) if namespace is not None else None
        self.times = {}  # per-stage wall-clock ms of the last encode() call (detect, segment = SAM encoder+decoder)
        self.frames, self.computed = 0, 0  # frames encoded / of those, run through YOLO and SAM (with a cache)
        self.stage_ms = dict(detect=0.0, segment=0.0, encode=0.0)  # summed over encode() calls since cache_stats()

    def _load_onnx(self):
        """Export (or find in the cache) the networks as loaded and open their ONNX Runtime sessions."""
        if self.yolo is not None and isinstance(self.yolo_imgsz, int) and self.yolo_imgsz % 32 == 0:
            path = rt.export_yolo(self._fused_yolo(), self.yolo_imgsz)
            self.onnx_yolo, self.export_paths["yolo"] = rt.OnnxModel(path), str(path)
        if self.sam is not None:
            enc, dec = rt.export_sam(self.sam, sam_prompt_decode)
            self.onnx_sam = rt.OnnxSam(enc, dec)
            self.export_paths.update(sam_encoder=str(enc), sam_decoder=str(dec))

    def _fused_yolo(self):
        """The ultralytics model with Conv+BN fused, as the predictor's AutoBackend runs it, fp32, frozen."""
        net = copy.deepcopy(self.yolo.model).to(self.device).float().fuse(verbose=False).eval()
        for q in net.parameters():
            q.requires_grad_(False)
        return net

    def _cache_namespace(self, yolo_weights, sam_type, sam_checkpoint, sam_img_size, compile):
        """Everything the detections depend on besides the frame (the disk cache's file name is its digest), or
        None where a weights file cannot be named by its content (random init)."""
        import ultralytics

        from envs.machine import cpu_model

        yolo_file = getattr(self.yolo, "ckpt_path", None)  # None for a model built from a .yaml (random init)
        if not (yolo_file and os.path.isfile(yolo_file)):
            return None
        if self.masks == "sam":
            if sam_checkpoint and os.path.isfile(sam_checkpoint):
                sam_sha256 = file_sha256(sam_checkpoint)
            elif sam_checkpoint and sam_type in SAM_CHECKPOINTS:  # official weights, SHA-256 checked on download
                sam_sha256 = SAM_CHECKPOINTS[sam_type][1]
            else:
                return None
        code = hashlib.sha256()
        code.update(Path(__file__).read_bytes())  # a change to the pipeline's code starts a new cache (cache.py's
        # stored layout has its own DISK_FORMAT)
        code.update(Path(rt.__file__).read_bytes())
        if self.device.type == "cuda":
            device = dict(
                gpu=torch.cuda.get_device_name(self.device),
                cudnn=torch.backends.cudnn.version(),
                tf32=(torch.backends.cuda.matmul.allow_tf32, torch.backends.cudnn.allow_tf32),
            )
        else:
            device = dict(cpu=cpu_model())
        return dict(
            yolo_sha256=file_sha256(yolo_file),
            yolo_imgsz=self.yolo_imgsz,
            yolo_fast=self.yolo_fast,
            conf=self.conf,
            iou=self.iou,
            targets=self.targets,
            kept_types=self.kept_types,  # the detector classes NMS keeps
            masks=self.masks,
            sam=dict(type=sam_type, sha256=sam_sha256, img_size=sam_img_size, compile=compile)
            if self.masks == "sam"
            else None,
            precision=self.precision,
            # ONNX Runtime's boxes and masks differ from torch's at float rounding (a score at the threshold or a
            # logit at 0 can flip), so each runtime (and version) keeps its own cache file
            runtime=self.runtime if self.runtime == "torch" else dict(rt.versions(), name=self.runtime),
            device=device,
            # a convolution's sums may be ordered by the thread count: the vocabulary detector's scores at 1 and 2
            # threads differ in the last bits (3e-7), so each count keeps its own file (the sweeps run 1 thread)
            threads=torch.get_num_threads() if self.device.type == "cpu" else None,
            python=platform.python_version(),
            numpy=np.__version__,
            torch=torch.__version__,
            ultralytics=ultralytics.__version__,
            segment_anything=importlib.metadata.version("segment_anything"),
            pillow=importlib.metadata.version("pillow"),  # SAM's resize of frames that are not at its input size
            code_sha256=code.hexdigest(),
        )

    def speed_settings(self):
        """What the run's speed depends on here (a run's perf/settings and eval.json): the disk cache and runtime."""
        disk_cache = str(self.disk_cache.path) if self.disk_cache is not None else "off"
        return dict(perception_disk_cache=disk_cache, perception_runtime=self.runtime)

    def cache_stats(self):
        """The caches' perf figures since this process started, by perf/ tag name: the memory cache's hit rate and
        size, the disk cache's hit rate (among the memory cache's misses) and size, and the share of frames that
        the caches left to YOLO + SAM; and the ms spent since the last call (an iteration's) in each stage of
        encode(): detect (with the cache lookups), segment (SAM), encode (the channels)."""
        stats = {f"perception_{stage}_ms": ms for stage, ms in self.stage_ms.items()}
        self.stage_ms = dict.fromkeys(self.stage_ms, 0.0)
        if self.cache is not None:
            stats.update(perception_cache_hit_rate=self.cache.hit_rate(), perception_cache_mb=self.cache.bytes / 2**20)
        if self.disk_cache is not None:
            stats.update(perception_disk_hit_rate=self.disk_cache.hit_rate())
            stats.update(perception_disk_cache_mb=self.disk_cache.size_mb())
        if self.cache is not None or self.disk_cache is not None:
            stats.update(perception_computed=self.computed / max(self.frames, 1))
        return stats

    def _autocast(self):
        """CUDA: autocast for SAM. CPU: none; bf16 there is the backbones' weight cast (see __init__)."""
        dtype = {"bf16": torch.bfloat16, "fp16": torch.float16}.get(self.precision)
        return torch.autocast(self.device.type, dtype=dtype, enabled=dtype is not None and self.device.type == "cuda")

    def _yolo_dtype(self):
        if self.precision == "bf16":
            return torch.bfloat16
        return torch.float16 if self.precision == "fp16" and self.device.type == "cuda" else torch.float32

    def detect(self, frames, gt=None):
        """Per frame dict(boxes (N, 4) float32 xyxy, scores (N,), match (N, T) bool, labels list[str])."""
        T = len(self.targets)
        dets = []
        if self.detections == "gt":
            if gt is None:
                raise ValueError("detections='gt' needs the env's info['gt'] (ThorPickupEnv(ground_truth=True))")
            for g in gt:
                keep = [i for i, t in enumerate(g["types"]) if t in self.kept_types]
                m = np.array([[g["types"][i] == t for t in self.targets] for i in keep], bool).reshape(-1, T)
                masks = np.asarray(g["masks"], bool)[keep]
                boxes = np.asarray(g["boxes"], np.float32).reshape(-1, 4)[keep]  # the env's boxes = mask extents
                dets.append(
                    dict(
                        boxes=boxes,
                        scores=np.ones(len(keep), np.float32),
                        match=m,
                        labels=[g["types"][i] for i in keep],
                        gt_masks=masks,
                    )
                )
            return dets
        frames = np.asarray(frames)
        if (
            self.yolo_fast
            and isinstance(self.yolo_imgsz, int)
            and self.yolo_imgsz % 32 == 0
            and frames.shape[1] == frames.shape[2]
        ):
            preds = self._yolo_direct(frames)
        else:
            preds = self._predict(frames)
        return [self._detection(p) for p in preds]

    def _predict(self, frames):
        """One `YOLO.predict` call for RGB frames (ultralytics takes numpy images as BGR) -> per frame (N, 6)."""
        half = dict(half=True) if self.precision == "fp16" and self.device.type == "cuda" else {}
        results = predict_keeping_threads(
            self.yolo,
            [f[..., ::-1] for f in frames],
            imgsz=self.yolo_imgsz,
            conf=self.conf,
            iou=self.iou,
            classes=self.keep_classes,
            device=self.device,
            verbose=False,
            **half,
        )
        return [r.boxes.data for r in results]

    def _detection(self, pred):
        """One frame's detection dict from an (N, 6) tensor xyxy, conf, cls (`Results.boxes.data`)."""
        p = pred.float().cpu().numpy()
        cls = p[:, 5].astype(int)
        return dict(
            boxes=p[:, :4].astype(np.float32),
            scores=p[:, 4].astype(np.float32),
            match=self.match[cls],
            labels=[self.names[c] for c in cls],
        )

    def _yolo_direct(self, frames):
        """What `YOLO.predict` computes for square frames: resized to the detector's input size S as its letterbox
        does (bilinear; no padding when square), the fused ultralytics model on one (B, 3, S, S) tensor, then
        ultralytics' own NMS and boxes scaled back to the frame. Returns per frame an (N, 6) tensor xyxy, conf, cls
        like `Results.boxes.data`."""
        import cv2
        from ultralytics.utils import nms, ops

        S = self.yolo_imgsz  # e.g. a detector trained at 256 on the env's 128 px frames: it sees them upsampled
        if frames.shape[1] != S:
            frames_in = np.stack([cv2.resize(f, (S, S), interpolation=cv2.INTER_LINEAR) for f in frames])
        else:
            frames_in = frames
        x = torch.from_numpy(np.ascontiguousarray(frames_in)).to(self.device).permute(0, 3, 1, 2).float().div_(255)
        with torch.inference_mode():
            t0 = time.perf_counter()
            if self.onnx_yolo is not None:
                preds = self.onnx_yolo(images=x)[0]
            else:
                preds = self._torch_yolo(x)
            self.times["yolo_net_ms"] = (time.perf_counter() - t0) * 1000
            out = nms.non_max_suppression(
                preds,
                self.conf,
                self.iou,
                self.keep_classes,
                False,
                max_det=300,
                end2end=getattr(self.yolo.model, "end2end", False),
            )
            for p in out:  # at the input size scale_boxes divides by 1 and subtracts 0: its clipping is all it does
                if tuple(x.shape[2:]) == tuple(frames.shape[1:3]):
                    ops.clip_boxes(p[:, :4], frames.shape[1:3])
                else:
                    p[:, :4] = ops.scale_boxes(x.shape[2:], p[:, :4], frames.shape[1:3])
        return out

    def _torch_yolo(self, x):
        """The fused network's raw predictions (B, 4 + classes, anchors) in fp32 for float frames x (B, 3, S, S)."""
        if self._yolo_net is None:  # channels_last: ~1.5x faster convolutions on CPU (oneDNN), same result up to
            # float rounding
            self._yolo_net = self._fused_yolo().to(self._yolo_dtype(), memory_format=torch.channels_last)
        dtype = self._yolo_dtype()  # bf16 on CPU: ~1.8x faster at B = 8 with AMX, slower at B = 1 (README)
        preds = self._yolo_net(x.to(dtype).contiguous(memory_format=torch.channels_last))
        return (preds[0] if isinstance(preds, (list, tuple)) else preds).float()

    def segment(self, frames, dets, gt=None):
        """Adds masks (N, H, W) bool to every detection dict."""
        H, W = frames[0].shape[:2]
        if self.masks == "box":
            for d in dets:
                d["masks"] = box_masks(d["boxes"], H, W)
        elif self.masks == "gt":
            if gt is None:
                raise ValueError("masks='gt' needs the env's info['gt'] (ThorPickupEnv(ground_truth=True))")
            for d, g in zip(dets, gt):
                if "gt_masks" in d:
                    d["masks"] = d["gt_masks"]
                    continue
                gm = np.asarray(g["masks"], bool)
                d["masks"] = np.zeros((len(d["boxes"]), H, W), bool)
                if len(gm) and len(d["boxes"]):
                    ious = box_iou(d["boxes"], np.asarray(g["boxes"], np.float32).reshape(-1, 4))
                    for i, j in enumerate(ious.argmax(1)):
                        if ious[i, j] > 0:
                            d["masks"][i] = gm[j]
        else:
            with self._autocast():
                boxes = [d["boxes"] for d in dets]
                out = sam_predict_batched(self.sam, frames, boxes, times=self.times, onnx=self.onnx_sam)
            for d, (logits, _, _) in zip(dets, out):
                d["masks"] = (logits[:, 0] > self.sam.mask_threshold).cpu().numpy()
        return dets

    @torch.no_grad()
    def encode(self, frames, target_idx, gt=None, return_detections=False):
        """frames (B, H, W, 3) uint8 RGB, target_idx (B,) int64 into `targets`, gt the envs' info["gt"] (needed by
        the gt ablations) -> float32 (B, C, H, W) on `device`, the channels of `encoding`; with
        return_detections, (that, the B per-frame detection dicts), which overlay() draws."""
        frames = np.asarray(frames)
        self.frames += len(frames)
        self.times = dict(yolo_net_ms=0.0, sam_encoder_ms=0.0, sam_decoder_ms=0.0, sam_mask_decoder_ms=0.0)
        t0 = time.perf_counter()
        if self.cache is None and self.disk_cache is None:
            dets = self.detect(frames, gt)
            t1 = time.perf_counter()
            dets = self.segment(frames, dets, gt)
        else:  # memory, then disk, then YOLO + SAM for what neither holds
            keys = [frame_key(f) for f in frames]
            dets = [self.cache.get(k) for k in keys] if self.cache is not None else [None] * len(keys)
            if self.disk_cache is not None:
                stored = self.disk_cache.get_many(k for k, d in zip(keys, dets) if d is None)
                for key, d in stored.items():
                    if self.cache is not None:
                        self.cache.put(key, d)
                dets = [d if d is not None else stored.get(k) for d, k in zip(dets, keys)]
            first = {}  # key -> index of its first missed frame: a frame twice in one batch is computed once
            for i, d in enumerate(dets):
                if d is None:
                    first.setdefault(keys[i], i)
            miss = list(first.values())
            fresh = self.detect(frames[miss]) if miss else []
            t1 = time.perf_counter()
            computed = dict(zip(first, self.segment(frames[miss], fresh) if miss else []))
            self.computed += len(computed)
            for key, d in computed.items():
                if self.cache is not None:
                    self.cache.put(key, d)
            if self.disk_cache is not None:
                self.disk_cache.put_many(computed)
            dets = [d if d is not None else computed[k] for d, k in zip(dets, keys)]
        t2 = time.perf_counter()
        enc = encode_detections(dets, np.asarray(target_idx), *frames.shape[1:3], self.encoding).to(self.device)
        self.times.update(
            detect_ms=(t1 - t0) * 1000, segment_ms=(t2 - t1) * 1000, encode_ms=(time.perf_counter() - t2) * 1000
        )
        for stage in self.stage_ms:
            self.stage_ms[stage] += self.times[f"{stage}_ms"]
        return (enc, dets) if return_detections else enc
