"""The frozen YOLO and SAM networks on an inference runtime: ONNX export, cached by content, and ONNX Runtime sessions.

`Perception(runtime=...)` picks where its three networks run:
  - "torch": PyTorch eager, the reference and the fallback;
  - "onnxruntime": the YOLO network (before NMS: ultralytics' NMS stays in torch), SAM's image encoder, and SAM's
    prompt encoder + mask decoder in the batch-of-prompts form (`segmenter.sam_prompt_decode`), exported to ONNX with
    dynamic batch and run by ONNX Runtime's CPU provider;
  - "auto": "onnxruntime" on CPU in fp32 where onnxruntime is installed (measured ~1.3-1.5x faster there, see
    results/perception_runtime_v1/README.md, "Runtime"), else "torch" (CUDA and CPU bf16 keep their torch paths); $PERCEPTION_RUNTIME
    (torch | onnxruntime) overrides it on a machine, e.g. to compare a run against an older commit's torch outputs.

An export lives in cache_dir("onnx") (perception/cache.py's root, $THOR_PICKUP_CACHE) as <name>-<digest>.onnx, where
the digest covers the SHA-256 of the weights actually loaded (the exported module's tensors), its architecture, the
versions of torch, onnx, onnxruntime, ultralytics and segment-anything, and the source of the code that defines the
graph (this file and the segmenter functions it exports): another weights file or another version gets another file,
so a stale export is never used. `python -m perception.export` writes them ahead of a run.
"""

import hashlib
import importlib.metadata
import importlib.util
import inspect
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import torch

from envs.disk_store import cache_dir
from perception.segmenter import _decode, uses_box_mask_prompt

RUNTIMES = ("auto", "torch", "onnxruntime")
ONNX_OPSET = 17
EXPORT_FORMAT = 1  # bump when the exported graphs' inputs or outputs change


def onnx_cache_dir() -> Path:
    """$THOR_PICKUP_CACHE, else $XDG_CACHE_HOME/thor-pickup/onnx (~/.cache/thor-pickup/onnx)."""
    return cache_dir("onnx")


def resolve_runtime(runtime, device, precision):
    """The runtime "auto" stands for on this machine, or `runtime` itself once checked against the device."""
    if runtime not in RUNTIMES:
        raise ValueError(f"runtime must be one of {', '.join(RUNTIMES)}; got '{runtime}'")
    cpu_fp32 = torch.device(device).type == "cpu" and precision == "fp32"
    if runtime == "auto" and os.environ.get("PERCEPTION_RUNTIME"):  # a machine's override, e.g. torch to compare
        return resolve_runtime(os.environ["PERCEPTION_RUNTIME"], device, precision)
    if runtime == "auto":
        return "onnxruntime" if cpu_fp32 and importlib.util.find_spec("onnxruntime") else "torch"
    if runtime == "onnxruntime" and not cpu_fp32:
        raise ValueError(f"runtime onnxruntime runs fp32 on CPU; got device {device}, precision {precision}")
    if runtime == "onnxruntime" and not importlib.util.find_spec("onnxruntime"):
        raise ValueError("runtime onnxruntime: the onnxruntime package is not installed (pip install onnxruntime)")
    return runtime


# ------------------------------------------------------------------------------------------ the exported modules
class YoloNet(torch.nn.Module):
    """The fused ultralytics detection model up to its raw predictions (B, 4 + classes, anchors), before NMS."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, images):
        preds = self.net(images)
        return preds[0] if isinstance(preds, (list, tuple)) else preds


class SamEncoderNet(torch.nn.Module):
    """SAM's image encoder on preprocessed frames (`Sam.preprocess`): (F, 3, S, S) -> (F, C, h, w)."""

    def __init__(self, sam):
        super().__init__()
        self.image_encoder = sam.image_encoder

    def forward(self, images):
        return self.image_encoder(images)


class SamDecoderNet(torch.nn.Module):
    """SAM's prompt encoder + mask decoder for N box prompts, each with its own frame's embedding: (N, C, h, w)
    embeddings, (N, 4) boxes in the model's input frame [, (N, 1, 4h, 4w) mask prompts] -> single-mask low-res logits
    (N, 1, 4h, 4w) and IoU predictions (N, 1), as `segmenter.sam_prompt_decode`."""

    def __init__(self, sam, decode):
        super().__init__()
        self.sam, self.decode = sam, decode

    def forward(self, embeddings, boxes, mask_prompt=None):
        return self.decode(self.sam, embeddings, boxes, mask_prompt, False)


# ---------------------------------------------------------------------------------------------- export and cache
def tensors_sha256(module):
    """SHA-256 of a module's tensors (names, dtypes, shapes, bytes): the weights it would export."""
    h = hashlib.sha256()
    for name, t in module.state_dict().items():
        t = t.detach().cpu().contiguous()
        h.update(f"{name} {t.dtype} {tuple(t.shape)}\n".encode())
        h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def versions():
    """The packages an export depends on: the exporter, the runtime and the models' code."""
    names = ("torch", "onnx", "onnxruntime", "ultralytics", "segment_anything")
    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def export_key(name, module, architecture, code):
    """Everything an export depends on: the module's weights, its architecture, the versions and the graph's code."""
    return dict(
        name=name,
        format=EXPORT_FORMAT,
        opset=ONNX_OPSET,
        weights_sha256=tensors_sha256(module),
        architecture=architecture,
        versions=versions(),
        code_sha256=hashlib.sha256(
            (Path(__file__).read_text() + "".join(inspect.getsource(f) for f in code)).encode()
        ).hexdigest(),
    )


def cached_export(name, module, example, input_names, output_names, dynamic_axes, key, directory=None):
    """The path of `module` exported to ONNX under `directory`/<name>-<digest of key>.onnx, exporting it first if
    no such file exists (atomically: concurrent runs see a whole file or none). A <name>-<digest>.json beside it holds
    the key."""
    directory = Path(directory or onnx_cache_dir())
    digest = hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()[:20]
    path = directory / f"{name}-{digest}.onnx"
    if path.exists():
        return path
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}-", suffix=".onnx", dir=directory)
    os.close(fd)
    try:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore", torch.jit.TracerWarning)  # shapes fixed by design: the frame size
            torch.onnx.export(
                module.eval(),
                example,
                tmp,
                input_names=list(input_names),
                output_names=list(output_names),
                dynamic_axes=dynamic_axes,
                opset_version=ONNX_OPSET,
                dynamo=False,  # the TorchScript exporter: no onnxscript needed, and dynamic batch as declared
            )
        path.with_suffix(".json").write_text(json.dumps(key, indent=1, sort_keys=True, default=str))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def export_yolo(fused_net, imgsz, directory=None):
    """The fused ultralytics model (fp32, CPU) before NMS, dynamic batch at a fixed imgsz x imgsz."""
    net = YoloNet(fused_net)
    key = export_key("yolo", net, dict(yaml=getattr(fused_net, "yaml", None), imgsz=imgsz), [YoloNet])
    example = torch.zeros(2, 3, imgsz, imgsz)
    axes = {"images": {0: "batch"}, "preds": {0: "batch"}}
    return cached_export("yolo", net, (example,), ["images"], ["preds"], axes, key, directory)


def export_sam(sam, decode, directory=None):
    """SAM's image encoder and its prompt encoder + mask decoder (`decode`, segmenter.sam_prompt_decode; with the
    mask prompt where the SAM's config asks for it): paths of the two exports."""
    s = sam.image_encoder.img_size
    config = dict(getattr(sam, "config", {}), img_size=s)
    encoder = SamEncoderNet(sam)
    key = export_key("sam_encoder", encoder, config, [SamEncoderNet])
    axes = {"images": {0: "frames"}, "embeddings": {0: "frames"}}
    enc_path = cached_export(
        "sam_encoder", encoder, (torch.zeros(2, 3, s, s),), ["images"], ["embeddings"], axes, key, directory
    )
    decoder = SamDecoderNet(sam, decode)
    with_mask = uses_box_mask_prompt(sam)
    key = export_key("sam_decoder", decoder, dict(config, mask_prompt=with_mask), [SamDecoderNet, decode, _decode])
    c, (h, w) = sam.prompt_encoder.embed_dim, sam.prompt_encoder.image_embedding_size
    n = 3
    boxes = torch.tensor([[0.0, 0.0, s / 2, s / 2], [s / 4, s / 4, s, s], [1.0, 2.0, 3.0, 4.0]])
    example = (torch.zeros(n, c, h, w), boxes) + ((torch.zeros(n, 1, 4 * h, 4 * w),) if with_mask else ())
    names = ["embeddings", "boxes"] + (["mask_prompt"] if with_mask else [])
    axes = {k: {0: "prompts"} for k in names + ["low_res", "iou"]}
    dec_path = cached_export("sam_decoder", decoder, example, names, ["low_res", "iou"], axes, key, directory)
    return enc_path, dec_path


# ------------------------------------------------------------------------------------------------ ONNX Runtime
class OnnxModel:
    """One ONNX Runtime CPU session; calling it with numpy float32 inputs by name gives its outputs as tensors."""

    def __init__(self, path, threads=None):
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = threads or torch.get_num_threads()  # the caller's torch thread budget
        options.inter_op_num_threads = 1
        options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")  # no busy cores between calls
        self.path = str(path)
        self.session = ort.InferenceSession(self.path, options, providers=["CPUExecutionProvider"])
        self.input_names = [i.name for i in self.session.get_inputs()]

    def __call__(self, **inputs):
        feed = {k: np.ascontiguousarray(v.detach().cpu().numpy() if torch.is_tensor(v) else v, np.float32)
                for k, v in inputs.items() if k in self.input_names}  # fmt: skip
        return [torch.from_numpy(o) for o in self.session.run(None, feed)]


class OnnxSam:
    """SAM's image encoder and prompt+mask decoder as ONNX Runtime sessions, with `sam_predict_batched`'s calls."""

    def __init__(self, encoder_path, decoder_path, threads=None):
        self.encoder, self.decoder = OnnxModel(encoder_path, threads), OnnxModel(decoder_path, threads)

    def embed(self, images):
        return self.encoder(images=images)[0]

    def decode(self, embeddings, boxes, mask_prompt):
        low_res, iou = self.decoder(embeddings=embeddings, boxes=boxes, mask_prompt=mask_prompt)
        return low_res, iou
