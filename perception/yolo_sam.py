# Perception for the pickup agent: ultralytics YOLO boxes -> segment-anything masks -> a small tensor for the CNN.
# Results (benchmark, detector mAP50, mask IoU) are in README.md, section "Perception".
"""Batched YOLO + SAM perception.

Pipeline, for B frames at once (one per vector env):
  1. detection: one ultralytics YOLO call for all B frames (or the simulator's ground truth, ``detections="gt"``);
  2. segmentation: one SAM image-encoder call for the frames that have boxes, then one prompt-encoder + mask-decoder
     call for all boxes of all frames (boxes flattened, each box paired with its frame's image embedding);
     ``masks="box"`` fills the boxes instead, ``masks="gt"`` takes the simulator's instance masks;
  3. encoding: a fixed-size float32 tensor (B, C=3, H, W) at the frame's resolution.

Encoding layout (``Perception.num_channels == 3``), values in [0, 1]:
  ch0  TARGET   1 where a detection of the episode's target type covers the pixel, else 0;
  ch1  OBJECTS  1 where any detection (any of the known types) covers the pixel, else 0;
  ch2  CONF     max detector confidence over the target-type detections covering the pixel (1 for ground truth).
A detection "is of the target type" when its detector class maps to that THOR type: the project's MiniThor detector
predicts THOR types directly; the official COCO detector (yolov5su.pt) goes through THOR_TO_COCO, so "cup" counts for
both Mug and Cup, and types COCO lacks (Bread, Egg, Pan, ...) are never detected by it.

Weights: by default the MiniThor detector and small SAM the project trains and commits under perception/weights/
(see the Perception section of README.md for the commands). Official weights: ``yolo_weights="yolov5su.pt"`` (ultralytics
downloads it when online) and ``sam_type="vit_b"|"vit_l"|"vit_h"`` with ``sam_checkpoint`` a local file or the
official file name (downloaded to a cache and checked against its SHA-256 when online).

`python -m perception.benchmark` (perception/benchmark.py) times batched vs per-image perception at 8 environments.
Runtime: ``runtime="onnxruntime"`` (or ``"auto"``) runs the YOLO network and SAM's encoder and decoder on ONNX Runtime,
exported by perception/runtime.py; perception/README.md, section "Runtime", has its figures.
"""

import copy
import hashlib
import importlib.metadata
import os
import platform
import time
import urllib.request
import warnings
import zipfile
from functools import lru_cache, partial
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from segment_anything import sam_model_registry
from segment_anything.modeling import ImageEncoderViT, MaskDecoder, PromptEncoder, Sam, TwoWayTransformer
from segment_anything.utils.transforms import ResizeLongestSide

from perception import runtime as rt
from perception.cache import DetectionCache, DiskDetectionCache, frame_key

# the project's object types (envs.thor.DEFAULT_TARGETS); the MiniThor detector's class list, in this order
CLASSES = (
    "Mug",
    "Apple",
    "Knife",
    "Bread",
    "Book",
    "Fork",
    "CellPhone",
    "Pot",
    "Cup",
    "Egg",
    "Tomato",
    "Potato",
    "Spatula",
    "Spoon",
    "ButterKnife",
    "Kettle",
    "Plate",
    "Bowl",
    "Pan",
)
NUM_CHANNELS = 3

# THOR objectType -> COCO class name of the official detector (only the types COCO has)
THOR_TO_COCO = {
    "Apple": "apple",
    "Mug": "cup",
    "Cup": "cup",
    "Knife": "knife",
    "ButterKnife": "knife",
    "Fork": "fork",
    "Spoon": "spoon",
    "Bowl": "bowl",
    "Bottle": "bottle",
    "WineBottle": "bottle",
    "CellPhone": "cell phone",
    "Book": "book",
    "Vase": "vase",
    "HousePlant": "potted plant",
    "Microwave": "microwave",
    "Toaster": "toaster",
    "Sink": "sink",
    "Fridge": "refrigerator",
}
THOR_WITHOUT_COCO = ("Bread", "Tomato", "Potato", "Lettuce", "Egg", "Pan", "Pot")

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
# the project's MiniThor weights per task version (envs.episodes.TASKS): v1's stay for its committed results
TASK_WEIGHTS = {
    "v1": (str(WEIGHTS_DIR / "yolov5nu_minithor.pt"), str(WEIGHTS_DIR / "sam_mini_minithor.pt")),
    # trained on v2's training kitchens and layouts; the detector sees the 128 px frames at 256 (results/detector_v2)
    "v2": (str(WEIGHTS_DIR / "yolov5nu_minithor_v2.pt"), str(WEIGHTS_DIR / "sam_mini_minithor_v2.pt")),
}
DEFAULT_YOLO_WEIGHTS, DEFAULT_SAM_CHECKPOINT = TASK_WEIGHTS["v2"]
DEFAULT_SAM_TYPE = "mini"
OFFICIAL_YOLO_URL = "https://github.com/ultralytics/assets/releases/download/v8.4.0/{name}"
ZIP_MAGIC = b"PK\x03\x04"  # torch.save (and ultralytics) .pt files are zip archives

# Official SAM checkpoints. Meta names each file with the first 6 hex digits of its MD5; Meta's README gives no
# SHA-256, so the SHA-256 and sizes below are the values reported identically by several independent projects
# (e.g. micro-sam's _CHECKSUMS); both the SHA-256 and the MD5 prefix are checked.
SAM_CHECKPOINTS = {
    "vit_b": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_b_01ec64.pth",
        "ec2df62732614e57411cdcf32a23ffdf28910380d03139ee0f4fcbe91eb8c912",
        375042383,
    ),
    "vit_l": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_l_0b3195.pth",
        "3adcc4315b642a4d2101128f611684e8734c41232a17c648ed1693702a49a622",
        1249524607,
    ),
    "vit_h": (
        "https://dl.fbaipublicfiles.com/segment_anything/sam_vit_h_4b8939.pth",
        "a7bf3b02f3ebf1267aba913ff637d9a2d5c33d3173bb679e46d9f338c26f262e",
        2564550879,
    ),
}
SAM_CACHE = Path(os.environ.get("SAM_CACHE", Path.home() / ".cache" / "segment_anything"))

# the project's small SAM, same modules as the official ones, shrunk to 128x128 frames (no upscaling): patch 16
# (an 8x8 token grid, like the official 64x64 grid at 1024 px, 32x32 low-res masks), a 4-block ViT of width 128 with
# global attention and relative positions, prompt/decoder width 64 (decoder MLP 256); sized so that the SAM part of
# batched perception of 8 frames and ~13 boxes costs ~20 ms on one CPU thread.
# box_mask_prompt: each box is also given as SAM's dense (mask) prompt, the filled box at the mask-input
# resolution; a SAM trained from scratch on a few minutes of CPU learns from that prior far faster than from the
# two box-corner tokens alone (the official checkpoints are used without it)
# box_logit_prior: the mask logits at the frame's resolution get + prior inside the box and - prior outside, so the
# decoder predicts a correction of the filled box (trained from a zero output layer, it starts at the box): an 8x8
# token grid cannot draw the edges of objects a few pixels wide, the box can; 0 (older checkpoints) = off
MINI_SAM_CONFIG = dict(
    img_size=128,
    patch_size=16,
    encoder_embed_dim=128,
    encoder_depth=4,
    encoder_num_heads=4,
    prompt_embed_dim=64,
    decoder_mlp_dim=256,
    decoder_num_heads=4,
    use_rel_pos=True,
    box_mask_prompt=True,
    box_logit_prior=4.0,
)


def sam_type_of(checkpoint):
    """The SAM architecture of a checkpoint from its file name: vit_b / vit_l / vit_h where the name says so (Meta's
    sam_vit_b_01ec64.pth, ...), else the project's "mini"."""
    name = Path(checkpoint).name if checkpoint else ""  # None: random init of the mini SAM
    return next((sam_type for sam_type in SAM_CHECKPOINTS if sam_type in name), "mini")


def is_online(timeout=2.0):
    if os.environ.get("YOLO_OFFLINE", "").lower() in ("1", "true"):
        return False
    try:
        urllib.request.urlopen("https://github.com", timeout=timeout)
        return True
    except Exception:
        return False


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


def torch_file_problem(path, kind):
    """What is wrong with a .pt file that did not load as `kind`, in a few words (for a one-line error)."""
    with open(path, "rb") as f:
        if f.read(4) != ZIP_MAGIC:
            return "not a torch .pt file (empty, corrupt, or another kind of file)"
    try:
        zipfile.ZipFile(path).close()
    except zipfile.BadZipFile:
        return "a truncated or corrupt .pt file"
    return f"not {kind} (a .pt file of something else)"


def load_torch_file(path, kind):
    """torch.load(path, weights_only=True) (tensors and plain values; loading runs no code), or a one-line
    ValueError naming the file and what is wrong with it."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the weights-only unpickler warns about some foreign pickles
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception:
        raise ValueError(f"SAM checkpoint '{path}': {torch_file_problem(path, kind)}") from None


def load_sam_state(sam, state, path, kind):
    """sam.load_state_dict(state), or a one-line ValueError naming the file when the weights do not fit."""
    if not isinstance(state, dict) or not all(torch.is_tensor(v) for v in state.values()):
        raise ValueError(f"SAM checkpoint '{path}': not {kind} (not a dict of tensors)")
    try:
        sam.load_state_dict(state)
    except RuntimeError:
        missing, unexpected = sam.state_dict().keys() - state.keys(), state.keys() - sam.state_dict().keys()
        what = (
            f"{len(missing)} missing and {len(unexpected)} unexpected weights"
            if missing or unexpected
            else "weights of other shapes"
        )
        raise ValueError(f"SAM checkpoint '{path}': not {kind} ({what})") from None


def file_digests(path, algorithms=("sha256",), chunk=1 << 20):
    """Hex digests of a file, one per hashlib algorithm, in one read."""
    hashes = [hashlib.new(a) for a in algorithms]
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(chunk), b""):
            for h in hashes:
                h.update(block)
    return [h.hexdigest() for h in hashes]


def file_sha256(path):
    """The SHA-256 of a file, read once per process for each version of it (the run's label and the disk cache's
    namespace both need it, and an official SAM checkpoint is up to 2.4 GB)."""
    st = os.stat(path)
    return _sha256_of(os.path.realpath(path), st.st_size, st.st_mtime_ns)


@lru_cache(maxsize=16)
def _sha256_of(realpath, size, mtime_ns):
    return file_digests(realpath)[0]


def describe_weights(yolo_weights, sam_type, sam_checkpoint):
    """One line naming the weights in use by file name and SHA-256 prefix (a result's label: a file name alone does
    not say which version of the file ran), e.g. "yolo yolov5nu_minithor.pt sha256:1a2b3c4d5e6f; sam mini ..."."""

    def one(path):
        return (
            f"{Path(path).name} sha256:{file_sha256(path)[:12]}"
            if path and os.path.isfile(path)
            else f"{path or 'random init'}"
        )

    parts = [
        f"yolo {one(yolo_weights)}" if yolo_weights else "yolo none (gt detections)",
        f"sam {sam_type} {one(sam_checkpoint)}" if sam_type else "sam none (box or gt masks)",
    ]
    return "; ".join(parts)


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
            m[c, t] = name == ttype or THOR_TO_COCO.get(ttype) == name
    return m


# ----------------------------------------------------------------------------------------------------------- SAM
def build_sam_mini(checkpoint=None, **overrides):
    """The project's small SAM (segment_anything's own modules, shrunk); a checkpoint carries its config."""
    state = None
    cfg = dict(MINI_SAM_CONFIG)
    if checkpoint is not None:
        ckpt = load_torch_file(checkpoint, "a mini SAM checkpoint")
        if not (isinstance(ckpt, dict) and isinstance(ckpt.get("config"), dict) and "model" in ckpt):
            raise ValueError(
                f"SAM checkpoint '{checkpoint}': not a mini SAM checkpoint (no config and model; "
                f"python -m perception.train_sam writes one)"
            )
        cfg["box_logit_prior"] = 0.0  # checkpoints from before the prior have no such key
        cfg.update(ckpt["config"])
        state = ckpt["model"]
    cfg.update(overrides)
    s, p, d = cfg["img_size"], cfg["patch_size"], cfg["prompt_embed_dim"]
    sam = Sam(
        image_encoder=ImageEncoderViT(
            img_size=s,
            patch_size=p,
            embed_dim=cfg["encoder_embed_dim"],
            depth=cfg["encoder_depth"],
            num_heads=cfg["encoder_num_heads"],
            mlp_ratio=4,
            norm_layer=partial(torch.nn.LayerNorm, eps=1e-6),
            qkv_bias=True,
            use_rel_pos=cfg["use_rel_pos"],
            window_size=0,
            out_chans=d,
        ),
        prompt_encoder=PromptEncoder(
            embed_dim=d, image_embedding_size=(s // p, s // p), input_image_size=(s, s), mask_in_chans=16
        ),
        mask_decoder=MaskDecoder(
            num_multimask_outputs=3,
            transformer=TwoWayTransformer(
                depth=2, embedding_dim=d, mlp_dim=cfg["decoder_mlp_dim"], num_heads=cfg["decoder_num_heads"]
            ),
            transformer_dim=d,
            iou_head_depth=3,
            iou_head_hidden_dim=d,
        ),
        pixel_mean=[123.675, 116.28, 103.53],
        pixel_std=[58.395, 57.12, 57.375],
    )
    sam.config = cfg
    if state is not None:
        load_sam_state(sam, state, checkpoint, "a mini SAM checkpoint")
    return sam.eval()


def download_sam_checkpoint(sam_type, cache_dir=SAM_CACHE):
    """Path of the official checkpoint in the cache, downloading it (SHA-256 checked) when missing and online."""
    url, sha256, size = SAM_CHECKPOINTS[sam_type]
    path = Path(cache_dir) / Path(url).name
    if path.exists():
        return str(path)
    if not is_online():
        raise FileNotFoundError(
            f"SAM checkpoint {path.name} ({sam_type}, {size / 2**20:.0f} MiB) not found and offline: download {url} "
            f"(sha256 {sha256}) to {path} or pass --sam-checkpoint /path/to/{path.name}."
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".partial")
    print(f"downloading {url} -> {path}")
    urllib.request.urlretrieve(url, tmp)
    got_sha256, got_md5 = file_digests(tmp, ("sha256", "md5"))
    md5_prefix = path.stem.split("_")[-1]
    if got_sha256 != sha256 or not got_md5.startswith(md5_prefix):
        tmp.unlink()
        raise RuntimeError(f"{url}: checksum mismatch (sha256 {got_sha256}, expected {sha256}); file removed")
    tmp.rename(path)
    return str(path)


def _resize_sam_state(state, img_size, patch_size=16):
    """Interpolate an official checkpoint's absolute and (global-attention) relative position embeddings for an
    image encoder built at another input size."""
    state = dict(state)
    g = img_size // patch_size
    pos = state["image_encoder.pos_embed"]  # (1, 64, 64, C)
    if pos.shape[1] != g:
        state["image_encoder.pos_embed"] = F.interpolate(
            pos.permute(0, 3, 1, 2), (g, g), mode="bicubic", align_corners=False
        ).permute(0, 2, 3, 1)
        for k, v in state.items():
            if ".rel_pos_" in k and v.shape[0] == 2 * pos.shape[1] - 1:  # global blocks; windowed ones keep 2*14-1
                state[k] = F.interpolate(v.T[None], 2 * g - 1, mode="linear", align_corners=False)[0].T
    return state


def build_sam(sam_type=DEFAULT_SAM_TYPE, checkpoint=DEFAULT_SAM_CHECKPOINT, img_size=None):
    """segment_anything's `sam_model_registry[sam_type](checkpoint)` for vit_b/vit_l/vit_h, or the project's "mini".
    checkpoint None = random init (speed tests); an official file name that is not a local path is fetched with
    `download_sam_checkpoint`. img_size (official types) builds the encoder at another input size."""
    if sam_type == "mini":
        if checkpoint is not None and not Path(checkpoint).exists():
            raise FileNotFoundError(
                f"SAM checkpoint '{checkpoint}' not found; the project's MiniThor SAM is "
                f"{DEFAULT_SAM_CHECKPOINT} (train it with python -m perception.train_sam)."
            )
        return build_sam_mini(checkpoint)
    if sam_type not in SAM_CHECKPOINTS:
        raise ValueError(f"unknown sam_type '{sam_type}'; valid: mini, {', '.join(SAM_CHECKPOINTS)}")
    if checkpoint is not None and not Path(checkpoint).exists():
        if Path(checkpoint).name != Path(SAM_CHECKPOINTS[sam_type][0]).name:
            raise FileNotFoundError(
                f"SAM checkpoint '{checkpoint}' not found; the official {sam_type} weights are "
                f"{SAM_CHECKPOINTS[sam_type][0]}."
            )
        checkpoint = download_sam_checkpoint(sam_type)
    kind = f"a segment-anything {sam_type} checkpoint"
    state = None if checkpoint is None else load_torch_file(checkpoint, kind)
    sam = sam_model_registry[sam_type](None)
    if img_size is None or img_size == 1024:
        if state is not None:
            load_sam_state(sam, state, checkpoint, kind)
        return sam.eval()
    enc = sam.image_encoder
    blocks = enc.blocks
    new = {
        "vit_b": (768, 12, 12, [2, 5, 8, 11]),
        "vit_l": (1024, 24, 16, [5, 11, 17, 23]),
        "vit_h": (1280, 32, 16, [7, 15, 23, 31]),
    }[sam_type]
    sam.image_encoder = ImageEncoderViT(
        depth=new[1],
        embed_dim=new[0],
        img_size=img_size,
        mlp_ratio=4,
        norm_layer=partial(torch.nn.LayerNorm, eps=1e-6),
        num_heads=new[2],
        patch_size=16,
        qkv_bias=True,
        use_rel_pos=True,
        global_attn_indexes=new[3],
        window_size=14,
        out_chans=256,
    )
    del enc, blocks
    g = img_size // 16
    sam.prompt_encoder.image_embedding_size = (g, g)
    sam.prompt_encoder.input_image_size = (img_size, img_size)
    sam.prompt_encoder.mask_input_size = (4 * g, 4 * g)
    if state is not None:
        if not isinstance(state, dict) or "image_encoder.pos_embed" not in state:
            raise ValueError(f"SAM checkpoint '{checkpoint}': not {kind} (no image_encoder.pos_embed)")
        load_sam_state(sam, _resize_sam_state(state, img_size), checkpoint, kind)
    return sam.eval()


def _decode(mask_decoder, image_embeddings, image_pe, sparse, dense, multimask_output):
    """MaskDecoder.forward for a batch of prompts that each bring their own image embedding (the official code
    repeats one image's embedding per prompt, so it cannot mix frames)."""
    md = mask_decoder
    output_tokens = torch.cat([md.iou_token.weight, md.mask_tokens.weight], dim=0)
    output_tokens = output_tokens.unsqueeze(0).expand(sparse.size(0), -1, -1)
    tokens = torch.cat((output_tokens, sparse.to(output_tokens.dtype)), dim=1)
    src = image_embeddings + dense
    pos_src = image_pe.expand(src.shape[0], -1, -1, -1)
    b, c, h, w = src.shape
    hs, src = md.transformer(src, pos_src, tokens)
    iou_token_out = hs[:, 0, :]
    mask_tokens_out = hs[:, 1 : (1 + md.num_mask_tokens), :]
    src = src.transpose(1, 2).reshape(b, c, h, w)
    upscaled = md.output_upscaling(src)
    hyper_in = torch.stack(
        [md.output_hypernetworks_mlps[i](mask_tokens_out[:, i, :]) for i in range(md.num_mask_tokens)], dim=1
    )
    b, c, h, w = upscaled.shape
    masks = (hyper_in @ upscaled.view(b, c, h * w)).view(b, -1, h, w)
    iou_pred = md.iou_prediction_head(iou_token_out)
    sl = slice(1, None) if multimask_output else slice(0, 1)
    return masks[:, sl], iou_pred[:, sl]


def sam_prompt_decode(sam, embeddings, model_boxes, mask_prompt, multimask_output):
    """SAM's prompt encoder and mask decoder for N box prompts (xyxy in the model's input frame, (N, 4)), each with its
    own image embedding (N, C, h, w) and optional mask prompt (N, 1, 4h, 4w) -> low-res logits, iou; the graph that
    perception/runtime.py exports."""
    sparse, dense = sam.prompt_encoder(points=None, boxes=model_boxes, masks=mask_prompt)
    return _decode(sam.mask_decoder, embeddings, sam.prompt_encoder.get_dense_pe(), sparse, dense, multimask_output)


def sam_embed(sam, frames, transform=None, onnx=None):
    """One image-encoder call for a list/array of equally sized uint8 RGB frames -> (F, C, h, w), input size;
    onnx: a runtime.OnnxSam to run the encoder instead of torch."""
    transform = transform or ResizeLongestSide(sam.image_encoder.img_size)
    if frames[0].shape[0] == frames[0].shape[1] == sam.image_encoder.img_size:
        imgs = np.ascontiguousarray(np.stack(frames))  # what apply_image returns at the same size
    else:
        imgs = np.stack([transform.apply_image(f) for f in frames])  # the predictor's exact (PIL) resize
    x = torch.as_tensor(imgs, device=sam.device).permute(0, 3, 1, 2).contiguous()
    input_size = tuple(x.shape[-2:])
    if onnx is not None:
        return onnx.embed(sam.preprocess(x)), input_size
    dtype = sam.image_encoder.patch_embed.proj.weight.dtype  # bf16 when Perception cast the encoder (CPU)
    emb = sam.image_encoder(sam.preprocess(x).to(dtype))
    return (emb if dtype == torch.float32 else emb.float()), input_size


def box_mask_prompt(sam, boxes):
    """(N, 1, h, w) mask-prompt logits (+1 in the box, -1 outside) at SAM's mask-input resolution, from boxes
    already in the model's input frame (N, 4); `box_masks` at that scale."""
    h, w = sam.prompt_encoder.mask_input_size
    scale = h / sam.image_encoder.img_size
    b = boxes.detach().float().cpu().numpy() * scale
    return torch.as_tensor(box_masks(b, h, w)[:, None] * 2.0 - 1.0, dtype=torch.float32, device=boxes.device)


def uses_box_mask_prompt(sam):
    return bool(getattr(sam, "config", {}).get("box_mask_prompt", False))


def add_box_logit_prior(sam, logits, boxes, H, W):
    """logits (N, M, H, W) at the frame's resolution + the mini SAM's box prior (MINI_SAM_CONFIG) for boxes (N, 4)
    xyxy pixels of the frame; unchanged for SAMs without one (the official checkpoints)."""
    prior = float(getattr(sam, "config", {}).get("box_logit_prior", 0.0))
    if not prior:
        return logits
    b = boxes.detach().float().cpu().numpy() if torch.is_tensor(boxes) else np.asarray(boxes, np.float32)
    inside = torch.as_tensor(box_masks(b, H, W), dtype=logits.dtype, device=logits.device)
    return logits + (prior * (2 * inside - 1))[:, None]


def upscale_masks(sam, low_res, input_size, original_size):
    """`Sam.postprocess_masks` without its second resize where the frame is at SAM's input size (bilinear to the same
    size is a copy): the same logits, bit for bit (tested)."""
    s = sam.image_encoder.img_size
    masks = F.interpolate(low_res, (s, s), mode="bilinear", align_corners=False)
    masks = masks[..., : input_size[0], : input_size[1]]
    if tuple(masks.shape[-2:]) != tuple(original_size):
        masks = F.interpolate(masks, original_size, mode="bilinear", align_corners=False)
    return masks


def sam_decode(
    sam, embeddings, frame_of_box, boxes, input_size, original_size, multimask_output=False, onnx=None, times=None
):
    """One prompt-encoder + mask-decoder call for all boxes (xyxy pixels of the original frames, (N, 4) tensor);
    frame_of_box (N,) indexes `embeddings`. Returns mask logits at the original size (N, M, H, W) (with the mini
    SAM's box prior added, `add_box_logit_prior`), iou (N, M), the decoder's own low-res logits (N, M, h, w).
    onnx: a runtime.OnnxSam to run the prompt encoder and decoder instead of torch (single-mask output only);
    times: a dict that receives sam_mask_decoder_ms, the prompt encoder + mask decoder call alone."""
    transform = ResizeLongestSide(sam.image_encoder.img_size)
    model_boxes = transform.apply_boxes_torch(boxes.to(sam.device, torch.float32), original_size)
    masks = box_mask_prompt(sam, model_boxes) if uses_box_mask_prompt(sam) else None
    t0 = time.perf_counter()
    if onnx is not None and not multimask_output:
        low_res, iou = onnx.decode(embeddings[frame_of_box], model_boxes, masks)
    else:
        low_res, iou = sam_prompt_decode(sam, embeddings[frame_of_box], model_boxes, masks, multimask_output)
    if times is not None:
        times["sam_mask_decoder_ms"] = (time.perf_counter() - t0) * 1000
    logits = upscale_masks(sam, low_res.float(), input_size, original_size)
    return add_box_logit_prior(sam, logits, boxes, *original_size), iou, low_res


@torch.no_grad()
def sam_predict_batched(sam, frames, boxes, multimask_output=False, times=None, onnx=None):
    """Masks for every box of every frame with one encoder and one decoder call.
    frames: (B, H, W, 3) uint8 RGB; boxes: list of B arrays (Ni, 4) xyxy pixels.
    Returns a list of B tuples (mask logits (Ni, M, H, W), iou (Ni, M), low-res logits), as SamPredictor.predict_torch
    (return_logits=True) gives per image; threshold the logits at sam.mask_threshold (0) for masks.
    times: a dict that receives sam_encoder_ms and sam_decoder_ms (CPU wall clock; unsynchronised on CUDA).
    onnx: a runtime.OnnxSam that runs the encoder and (single-mask) decoder instead of torch."""
    B, H, W = len(frames), frames[0].shape[0], frames[0].shape[1]
    m = 3 if multimask_output else 1
    out = [None] * B
    with_boxes = [b for b in range(B) if len(boxes[b])]
    if with_boxes:
        t0 = time.perf_counter()
        emb, input_size = sam_embed(sam, [frames[b] for b in with_boxes], onnx=onnx)
        t1 = time.perf_counter()
        frame_of_box = torch.cat(
            [torch.full((len(boxes[b]),), j, dtype=torch.long) for j, b in enumerate(with_boxes)]
        ).to(sam.device)
        flat = torch.as_tensor(np.concatenate([np.asarray(boxes[b], np.float32) for b in with_boxes]))
        logits, iou, low_res = sam_decode(
            sam, emb, frame_of_box, flat, input_size, (H, W), multimask_output, onnx, times
        )
        if times is not None:
            times["sam_encoder_ms"] = (t1 - t0) * 1000
            times["sam_decoder_ms"] = (time.perf_counter() - t1) * 1000
        splits = [len(boxes[b]) for b in with_boxes]
        for b, lg, io, lr in zip(with_boxes, logits.split(splits), iou.split(splits), low_res.split(splits)):
            out[b] = (lg, io, lr)
    g = sam.prompt_encoder.image_embedding_size
    for b in range(B):
        if out[b] is None:
            out[b] = (torch.zeros(0, m, H, W), torch.zeros(0, m), torch.zeros(0, m, 4 * g[0], 4 * g[1]))
    return out


# ---------------------------------------------------------------------------------------------- helpers, encoding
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


def encode_detections(dets, target_idx, H, W):
    """The (B, 3, H, W) float32 encoding (layout in the module docstring) from per-frame detections
    dict(masks (N, H, W) bool, scores (N,), match (N, T) bool)."""
    enc = np.zeros((len(dets), NUM_CHANNELS, H, W), np.float32)
    for b, d in enumerate(dets):
        if len(d["scores"]) == 0:
            continue
        masks = d["masks"]
        is_t = d["match"][:, target_idx[b]]
        enc[b, 1] = masks.any(0)
        if is_t.any():
            enc[b, 0] = masks[is_t].any(0)
            enc[b, 2] = (masks[is_t] * d["scores"][is_t, None, None]).max(0)
    return torch.from_numpy(enc)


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
    import cv2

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


# ------------------------------------------------------------------------------------------------------ Perception
class Perception:
    """Frozen detector + segmenter producing the (B, 3, H, W) encoding for the agent's CNN.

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
        self.num_channels = NUM_CHANNELS
        self.yolo = self.sam = self._yolo_net = None
        self.yolo_fast = yolo_fast
        if detections == "yolo":
            self.yolo = load_yolo(yolo_weights)
            self.names = self.yolo.names
            self.match = class_target_matrix(self.names, self.targets)
            self.keep_classes = [c for c in self.names if self.match[c].any()]
            self.yolo_imgsz = yolo_imgsz or (self.yolo.overrides.get("imgsz") or 640)
            self.yolo.to(self.device)
        if masks == "sam":
            self.sam = build_sam(sam_type, sam_checkpoint, sam_img_size).to(self.device).eval()
            for p in self.sam.parameters():
                p.requires_grad_(False)
            if precision == "bf16" and self.device.type == "cpu":
                # bf16 weights for the ViT encoder on CPU (oneDNN, AMX where the CPU has it); the small decoder
                # stays fp32: its many tiny matmuls run slower in bf16 on CPU (README, "Benchmark")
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

        import run_utils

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
            device = dict(cpu=run_utils.cpu_model())
        return dict(
            yolo_sha256=file_sha256(yolo_file),
            yolo_imgsz=self.yolo_imgsz,
            yolo_fast=self.yolo_fast,
            conf=self.conf,
            iou=self.iou,
            targets=self.targets,
            masks=self.masks,
            sam=dict(type=sam_type, sha256=sam_sha256, img_size=sam_img_size, compile=compile)
            if self.masks == "sam"
            else None,
            precision=self.precision,
            # ONNX Runtime's boxes and masks differ from torch's at float rounding (a score at the threshold or a
            # logit at 0 can flip), so each runtime (and version) keeps its own cache file
            runtime=self.runtime if self.runtime == "torch" else dict(rt.versions(), name=self.runtime),
            device=device,
            python=platform.python_version(),
            numpy=np.__version__,
            torch=torch.__version__,
            ultralytics=ultralytics.__version__,
            segment_anything=importlib.metadata.version("segment_anything"),
            pillow=importlib.metadata.version("pillow"),  # SAM's resize of frames that are not at its input size
            code_sha256=code.hexdigest(),
        )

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
                keep = [i for i, t in enumerate(g["types"]) if t in self.targets]
                m = np.zeros((len(keep), T), bool)
                m[np.arange(len(keep)), [self.targets.index(g["types"][i]) for i in keep]] = True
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
        the gt ablations) -> float32 (B, 3, H, W) on `device`, layout in the module docstring; with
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
        enc = encode_detections(dets, np.asarray(target_idx), *frames.shape[1:3]).to(self.device)
        self.times.update(
            detect_ms=(t1 - t0) * 1000, segment_ms=(t2 - t1) * 1000, encode_ms=(time.perf_counter() - t2) * 1000
        )
        for stage in self.stage_ms:
            self.stage_ms[stage] += self.times[f"{stage}_ms"]
        return (enc, dets) if return_detections else enc
