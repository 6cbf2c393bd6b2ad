# Tests of perception/runtime.py (offline, exported at test time from the committed weights): ONNX Runtime's
# detections, masks and encoding against PyTorch's on held-out MiniThor frames, the export cache, the runtime choice,
# and the exact overhead cuts of yolo_sam.py (bit for bit).
import os

import numpy as np
import pytest
import torch

os.environ.setdefault("YOLO_OFFLINE", "1")

from perception import runtime as rt  # noqa: E402
from perception import yolo_sam as ys  # noqa: E402
from perception.boxes import box_iou  # noqa: E402
from perception.runtime_benchmark import held_out_frames  # noqa: E402
from perception.segmenter import build_sam_mini, upscale_masks  # noqa: E402
from perception.weights import DEFAULT_SAM_CHECKPOINT, DEFAULT_YOLO_WEIGHTS  # noqa: E402

CONF = 0.05  # ppo_perception.py's default threshold: more boxes, and more of them near the threshold, than 0.25
SCORE_MARGIN = 1e-3  # a detection this close to the threshold may be kept by one runtime and not the other
BOX_IOU, MASK_IOU = 0.99, 0.98


def committed_weights():
    import onnxruntime  # noqa: F401  (in requirements.txt: missing, it is a failure)

    missing = [p for p in (DEFAULT_YOLO_WEIGHTS, DEFAULT_SAM_CHECKPOINT) if not os.path.exists(p)]
    assert not missing, f"committed weights missing: {missing}"  # part of the repository: a failure, not a skip


@pytest.fixture(scope="module")
def frames():
    """16 frames none of the weights' data contains: resets at seeds 10**6 + k in each MiniThor scene."""
    return held_out_frames()


@pytest.fixture(scope="module")
def both():
    """PyTorch's and ONNX Runtime's Perception of the committed weights."""
    committed_weights()
    return ys.Perception(conf=CONF), ys.Perception(conf=CONF, runtime="onnxruntime")


def mask_iou(a, b):
    union = (a | b).sum()
    return (a & b).sum() / union if union else 1.0


def test_onnxruntime_matches_torch_on_held_out_frames(both, frames):
    """Every detection above the threshold (bar a margin) is found by both runtimes with the same class, boxes at
    IoU >= 0.99, masks at IoU >= 0.98; the encodings' channels agree up to that."""
    p_torch, p_ort = both
    assert p_ort.runtime == "onnxruntime" and set(p_ort.export_paths) == {"yolo", "sam_encoder", "sam_decoder"}
    rgb, targets = frames
    enc_t, dets_t = p_torch.encode(rgb, targets, return_detections=True)
    enc_o, dets_o = p_ort.encode(rgb, targets, return_detections=True)
    matched = 0
    for dt, do in zip(dets_t, dets_o):
        for a, b in ((dt, do), (do, dt)):  # each way: a's clear detections must be in b
            iou = box_iou(a["boxes"], b["boxes"]) * (np.array(a["labels"])[:, None] == np.array(b["labels"])[None])
            for i in range(len(a["boxes"])):
                if a["scores"][i] < CONF + SCORE_MARGIN:
                    continue
                j = int(iou[i].argmax()) if iou.shape[1] else -1
                assert j >= 0 and iou[i, j] >= BOX_IOU, (a["labels"][i], a["scores"][i], iou[i])
                assert abs(a["scores"][i] - b["scores"][j]) < SCORE_MARGIN
                assert mask_iou(a["masks"][i], b["masks"][j]) >= MASK_IOU
                matched += a is dt
    assert matched >= 30, matched  # the frames hold real detections (47 at this threshold)
    for b in range(len(rgb)):  # target and object channels: the masks' union, at the masks' IoU
        for c in range(2):
            assert mask_iou(enc_t[b, c].numpy() > 0, enc_o[b, c].numpy() > 0) >= MASK_IOU, (b, c)
    both_on = (enc_t[:, 2] > 0) & (enc_o[:, 2] > 0)
    assert (enc_t[:, 2] - enc_o[:, 2])[both_on].abs().max() < SCORE_MARGIN  # confidences: float rounding only


def test_onnx_networks_match_torch(both, frames):
    """The exported networks alone, at batch sizes other than the example's: raw YOLO predictions, SAM embeddings."""
    p_torch, p_ort = both
    rgb = frames[0]
    x = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div(255)
    S = p_torch.yolo_imgsz  # the detector's input size (v2's: 256, twice the frame's)
    x = torch.nn.functional.interpolate(x, size=(S, S), mode="bilinear") if x.shape[-1] != S else x
    for batch in (1, 5):
        with torch.inference_mode():
            ref = p_torch._torch_yolo(x[:batch])
        np.testing.assert_allclose(p_ort.onnx_yolo(images=x[:batch])[0].numpy(), ref.numpy(), atol=2e-3, rtol=1e-4)
    images = p_torch.sam.preprocess(torch.from_numpy(rgb[:3]).permute(0, 3, 1, 2).contiguous())
    with torch.no_grad():
        ref = p_torch.sam.image_encoder(images)
    np.testing.assert_allclose(p_ort.onnx_sam.embed(images).numpy(), ref.numpy(), atol=1e-4)


def test_onnxruntime_output_does_not_depend_on_batch_or_threads(both, frames):
    """What the exact detection cache needs of a runtime: a frame gives the same encoding alone or in a batch, and
    with a session of one or of two threads."""
    _, p_ort = both
    rgb, targets = frames[0][:6], frames[1][:6]
    whole = p_ort.encode(rgb, targets).numpy()
    alone = np.concatenate([p_ort.encode(rgb[i : i + 1], targets[i : i + 1]).numpy() for i in range(len(rgb))])
    np.testing.assert_array_equal(alone, whole)
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        two = ys.Perception(conf=CONF, runtime="onnxruntime")  # its sessions take the torch thread count
    finally:
        torch.set_num_threads(threads)
    assert two.onnx_yolo.session.get_session_options().intra_op_num_threads == 2
    np.testing.assert_array_equal(two.encode(rgb, targets).numpy(), whole)


def test_export_is_cached_and_keyed_by_the_weights(both, tmp_path):
    """The same weights find their export (not written again); a changed weights file gets a new one, and so would
    another version of a package or of the graph's code."""
    first = both[1].export_paths
    assert all(p.startswith(str(rt.onnx_cache_dir())) for p in first.values())  # conftest's temporary cache
    stamps = {k: os.stat(p).st_mtime_ns for k, p in first.items()}
    again = ys.Perception(runtime="onnxruntime").export_paths
    assert again == first and {k: os.stat(p).st_mtime_ns for k, p in again.items()} == stamps
    ckpt = torch.load(DEFAULT_SAM_CHECKPOINT, weights_only=True)
    ckpt["model"] = {
        k: v + 1e-3 if k.endswith("mask_decoder.iou_token.weight") else v for k, v in ckpt["model"].items()
    }
    torch.save(ckpt, tmp_path / "sam.pt")
    yolo = ys.load_yolo(DEFAULT_YOLO_WEIGHTS)
    with torch.no_grad():
        yolo.model.model[0].conv.weight[0, 0, 0, 0] += 1e-3
    yolo.save(tmp_path / "yolo.pt")
    changed = ys.Perception(
        yolo_weights=str(tmp_path / "yolo.pt"), sam_checkpoint=str(tmp_path / "sam.pt"), runtime="onnxruntime"
    )
    assert changed.export_paths["yolo"] != first["yolo"] and changed.export_paths["sam_decoder"] != first["sam_decoder"]
    assert changed.export_paths["sam_encoder"] == first["sam_encoder"]  # the encoder's weights did not change
    x = torch.full((1, 3, both[1].yolo_imgsz, both[1].yolo_imgsz), 0.5)  # at the detector's input size
    assert not torch.equal(changed.onnx_yolo(images=x)[0], both[1].onnx_yolo(images=x)[0])  # the new weights ran
    key = rt.export_key("yolo", torch.nn.Linear(2, 2), None, [rt.YoloNet])
    assert rt.export_key("yolo", torch.nn.Linear(2, 2), None, [rt.YoloNet, rt.SamDecoderNet]) != key  # graph code
    assert set(key) >= {"weights_sha256", "versions", "code_sha256", "opset", "architecture"}
    assert set(key["versions"]) == {"torch", "onnx", "onnxruntime", "ultralytics", "segment_anything"}


def test_runtime_choice():
    onnx = rt.importlib.util.find_spec("onnxruntime") is not None
    assert rt.resolve_runtime("auto", "cpu", "fp32") == ("onnxruntime" if onnx else "torch")
    assert rt.resolve_runtime("auto", "cpu", "bf16") == rt.resolve_runtime("auto", "cuda", "fp32") == "torch"
    assert rt.resolve_runtime("torch", "cuda", "bf16") == "torch"
    with pytest.raises(ValueError, match="fp32 on CPU"):
        rt.resolve_runtime("onnxruntime", "cuda", "fp32")
    with pytest.raises(ValueError, match="auto, torch, onnxruntime"):
        ys.Perception(runtime="tensorrt", detections="gt", masks="gt")
    assert ys.Perception(detections="gt", masks="gt").runtime == "torch"  # the default: today's path


def test_auto_falls_back_to_torch_when_the_export_fails(monkeypatch):
    committed_weights()

    def fail(*args, **kwargs):
        raise PermissionError("read-only cache")

    monkeypatch.setattr(rt, "export_yolo", fail)
    with pytest.warns(UserWarning, match="read-only cache"):
        p = ys.Perception(masks="box", runtime="auto")
    assert p.runtime == "torch" and p.onnx_yolo is None and p.export_paths == {}
    with pytest.raises(PermissionError):
        ys.Perception(masks="box", runtime="onnxruntime")


def test_disk_cache_keeps_runtimes_apart(both, tmp_path):
    committed_weights()
    torch_cache = ys.Perception(conf=CONF, cache_dir=tmp_path).disk_cache.path
    assert ys.Perception(conf=CONF, cache_dir=tmp_path, runtime="onnxruntime").disk_cache.path != torch_cache


# ------------------------------------------------------------------------------- exact cuts, bit for bit
@pytest.mark.parametrize("input_size, original_size", [((128, 128), (128, 128)), ((96, 128), (96, 128)),
                                                       ((128, 96), (256, 192)), ((128, 128), (64, 64))])  # fmt: skip
def test_upscale_masks_equals_postprocess_masks(input_size, original_size):
    sam = build_sam_mini(None)
    low_res = torch.randn(7, 1, 32, 32) * 10
    ref = sam.postprocess_masks(low_res, input_size, original_size)
    assert torch.equal(upscale_masks(sam, low_res, input_size, original_size), ref)


def test_clipping_equals_scale_boxes_at_the_input_size():
    from ultralytics.utils import ops

    boxes = torch.tensor([[-3.2, 4.1, 50.7, 140.0], [10.3, -0.5, 127.9, 99.99], [0.0, 0.0, 128.0, 128.0]])
    ref = ops.scale_boxes((128, 128), boxes.clone(), (128, 128))
    assert torch.equal(ops.clip_boxes(boxes.clone(), (128, 128)), ref)


@pytest.mark.slow
def test_runtime_benchmark_reports_every_stage(both):
    from perception import runtime_benchmark

    med = runtime_benchmark.benchmark_runtimes(num_envs=2, repeats=1, warmup=0)
    assert set(med) == {"torch", "onnxruntime"}
    assert all(med[r][k] > 0 for r in med for k in ("total_ms", "yolo_net_ms", "detect_ms"))


@pytest.mark.slow
def test_export_command(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    committed_weights()
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, THOR_PICKUP_CACHE=str(tmp_path), YOLO_OFFLINE="1", PYTHONPATH=str(root))
    r = subprocess.run([sys.executable, "-m", "perception.export"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert [line.split(":")[0] for line in r.stdout.splitlines()[1:]] == ["yolo", "sam_encoder", "sam_decoder"]
    assert len(list(tmp_path.glob("*.onnx"))) == 3
