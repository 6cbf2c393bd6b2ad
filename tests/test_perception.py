# Tests of perception/ (offline, tiny models): batched SAM == SamPredictor, the encoding layout, weights errors,
# the class mapping, the dataset writer.
import os

import numpy as np
import pytest
import torch
from segment_anything import SamPredictor

os.environ.setdefault("YOLO_OFFLINE", "1")

from perception import (
    benchmark,  # noqa: E402
    weights,  # noqa: E402
)
from perception import yolo_sam as ys  # noqa: E402
from perception.boxes import box_iou, box_masks, boxes_from_masks  # noqa: E402
from perception.cache import DetectionCache, frame_key  # noqa: E402
from perception.dataset import load_masks, write_data_yaml, write_sample, yolo_label_lines  # noqa: E402
from perception.encoding import encode_detections  # noqa: E402
from perception.overlay import overlay  # noqa: E402
from perception.segmenter import (  # noqa: E402
    MINI_SAM_CONFIG,
    add_box_logit_prior,
    box_mask_prompt,
    build_sam,
    build_sam_mini,
    sam_predict_batched,
)
from perception.vocabulary import THOR_TO_COCO, THOR_WITHOUT_COCO, VOCABULARY  # noqa: E402
from perception.weights import (  # noqa: E402
    DEFAULT_SAM_CHECKPOINT,
    DEFAULT_YOLO_WEIGHTS,
    describe_weights,
    download_sam_checkpoint,
)


@pytest.fixture(scope="module")
def sam_model():
    torch.manual_seed(0)
    return build_sam_mini(None)


@pytest.fixture
def sam(sam_model):
    """The module's mini SAM (built once); the prompting config a test sets is undone after it."""
    config = dict(sam_model.config)
    yield sam_model
    sam_model.config.clear()
    sam_model.config.update(config)


def random_frames_and_boxes(B=5, size=128, seed=0):
    rng = np.random.default_rng(seed)
    frames = rng.integers(0, 256, (B, size, size, 3), dtype=np.uint8)
    boxes = []
    for k in [3, 0, 2, 1, 4][:B]:
        xy = rng.uniform(0, size / 2, (k, 2))
        boxes.append(np.concatenate([xy, xy + rng.uniform(4, size / 2, (k, 2))], 1).astype(np.float32))
    return frames, boxes


@pytest.mark.parametrize("multimask,box_prompt", [(False, True), (True, True), (False, False)])
def test_batched_sam_equals_per_image_predictor(sam, multimask, box_prompt):
    # False: the official checkpoints' prompting (boxes only, no box prior on the logits)
    sam.config.update(box_mask_prompt=box_prompt, box_logit_prior=1.0 if box_prompt else 0.0)
    frames, boxes = random_frames_and_boxes()
    out = sam_predict_batched(sam, frames, boxes, multimask_output=multimask)
    predictor = SamPredictor(sam)
    for b in range(len(frames)):
        logits, iou, low_res = out[b]
        assert logits.shape == (len(boxes[b]), 3 if multimask else 1, 128, 128)
        for i, box in enumerate(boxes[b]):  # the public per-image, per-box API
            predictor.set_image(frames[b])
            mask_input = None
            if box_prompt:
                model_box = torch.as_tensor(predictor.transform.apply_boxes(box[None], (128, 128)))
                mask_input = box_mask_prompt(sam, model_box)[0].numpy()
            m_ref, iou_ref, low_ref = predictor.predict(
                box=box, mask_input=mask_input, multimask_output=multimask, return_logits=True
            )
            m_ref = add_box_logit_prior(sam, torch.as_tensor(m_ref)[None], box[None], 128, 128)[0].numpy()
            np.testing.assert_allclose(logits[i].numpy(), m_ref, atol=1e-4)
            np.testing.assert_allclose(iou[i].numpy(), iou_ref, atol=1e-5)
            np.testing.assert_allclose(low_res[i].numpy(), low_ref, atol=1e-4)
            decided = np.abs(m_ref) > 1e-3
            assert ((logits[i].numpy() > 0) == (m_ref > 0))[decided].all()


def test_batched_sam_resizes_like_predictor_for_other_frame_sizes(sam):
    sam.config.update(box_mask_prompt=True, box_logit_prior=1.0)
    frames, boxes = random_frames_and_boxes(B=2, size=96, seed=1)
    out = sam_predict_batched(sam, frames, boxes)
    predictor = SamPredictor(sam)
    predictor.set_image(frames[0])
    model_boxes = predictor.transform.apply_boxes_torch(torch.as_tensor(boxes[0]), (96, 96))
    ref, _, _ = predictor.predict_torch(
        None, None, model_boxes, box_mask_prompt(sam, model_boxes), multimask_output=False, return_logits=True
    )
    ref = add_box_logit_prior(sam, ref, boxes[0], 96, 96)
    assert out[0][0].shape == (3, 1, 96, 96)
    np.testing.assert_allclose(out[0][0].numpy(), ref.numpy(), atol=1e-4)


def test_box_logit_prior_starts_at_the_filled_box(sam, tmp_path):
    """With the decoder's mask output layers at zero (train_sam's start), the logits are exactly +prior inside the
    box and -prior outside, so the masks are the filled boxes; a checkpoint without the key has no prior."""
    import copy

    zeroed = copy.deepcopy(sam)
    zeroed.config.update(box_mask_prompt=True, box_logit_prior=2.0)
    for mlp in zeroed.mask_decoder.output_hypernetworks_mlps:
        torch.nn.init.zeros_(mlp.layers[-1].weight)
        torch.nn.init.zeros_(mlp.layers[-1].bias)
    frames, boxes = random_frames_and_boxes(B=2)
    logits = sam_predict_batched(zeroed, frames, boxes)[0][0]
    inside = box_masks(boxes[0], 128, 128)
    np.testing.assert_array_equal(logits[:, 0].numpy(), np.where(inside, 2.0, -2.0))
    old = dict(zeroed.config)
    del old["box_logit_prior"]
    torch.save(dict(config=old, model=zeroed.state_dict()), tmp_path / "old.pt")
    assert build_sam_mini(str(tmp_path / "old.pt")).config["box_logit_prior"] == 0.0
    assert build_sam_mini(None).config["box_logit_prior"] == MINI_SAM_CONFIG["box_logit_prior"] > 0


def test_a_mini_sam_built_at_256_keeps_its_weights_on_a_16x16_grid(sam, tmp_path):
    """train_sam --img-size 256 from a 128 px checkpoint: the position embeddings are interpolated to the 16 x 16 grid
    (a constant embedding stays that constant), every other weight is the checkpoint's, and with zeroed mask outputs
    the masks of a 256 px frame start as its filled boxes, exactly."""
    import copy

    small = copy.deepcopy(sam)
    with torch.no_grad():
        small.image_encoder.pos_embed.fill_(0.25)
        for mlp in small.mask_decoder.output_hypernetworks_mlps:
            torch.nn.init.zeros_(mlp.layers[-1].weight)
            torch.nn.init.zeros_(mlp.layers[-1].bias)
    torch.save(dict(config=small.config, model=small.state_dict()), tmp_path / "sam128.pt")
    big = build_sam_mini(str(tmp_path / "sam128.pt"), img_size=256)
    assert big.config["img_size"] == 256 and big.prompt_encoder.image_embedding_size == (16, 16)
    assert big.image_encoder.pos_embed.shape == (1, 16, 16, small.config["encoder_embed_dim"])
    torch.testing.assert_close(big.image_encoder.pos_embed, torch.full_like(big.image_encoder.pos_embed, 0.25))
    assert big.image_encoder.blocks[0].attn.rel_pos_h.shape[0] == 2 * 16 - 1
    same = [k for k in small.state_dict() if "pos_embed" not in k and ".rel_pos_" not in k]
    assert all(torch.equal(small.state_dict()[k], big.state_dict()[k]) for k in same)
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (1, 256, 256, 3), dtype=np.uint8)
    boxes = [np.array([[20.0, 30.0, 90.0, 70.0], [150.0, 160.0, 170.0, 200.0]], np.float32)]
    logits = sam_predict_batched(big, frames, boxes)[0][0]
    prior = big.config["box_logit_prior"]
    np.testing.assert_array_equal(logits[:, 0].numpy(), np.where(box_masks(boxes[0], 256, 256), prior, -prior))


def test_batched_sam_frames_without_boxes(sam):
    frames, _ = random_frames_and_boxes(B=2)
    out = sam_predict_batched(sam, frames, [np.zeros((0, 4), np.float32)] * 2)
    assert [o[0].shape for o in out] == [(0, 1, 128, 128)] * 2


def hand_gt():
    """8x8 frame: a Mug (target 0) at rows 1-2 cols 1-3, an Apple at rows 5-6 cols 4-6, a CounterTop (unknown)."""
    masks = np.zeros((3, 8, 8), bool)
    masks[0, 1:3, 1:4] = True
    masks[1, 5:7, 4:7] = True
    masks[2, 7, :] = True
    return dict(types=["Mug", "Apple", "CounterTop"], boxes=boxes_from_masks(masks), masks=masks)


def test_encoding_layout_from_ground_truth():
    g = hand_gt()
    p = ys.Perception(targets=("Mug", "Apple"), masks="gt", detections="gt")
    assert p.num_channels == 3
    frames = np.zeros((2, 8, 8, 3), np.uint8)
    enc, dets = p.encode(frames, np.array([0, 1]), [g, g], return_detections=True)
    assert enc.shape == (2, 3, 8, 8) and enc.dtype == torch.float32
    assert torch.equal(p.encode(frames, np.array([0, 1]), [g, g]), enc)
    mug, apple = g["masks"][0].astype(np.float32), g["masks"][1].astype(np.float32)
    np.testing.assert_array_equal(enc[0, 0].numpy(), mug)  # target = Mug
    np.testing.assert_array_equal(enc[0, 1].numpy(), np.maximum(mug, apple))  # CounterTop is not a known type
    np.testing.assert_array_equal(enc[0, 2].numpy(), mug)  # ground-truth confidence is 1
    np.testing.assert_array_equal(enc[1, 0].numpy(), apple)  # target = Apple
    assert overlay(frames[1], dets[1], 1).shape == (16, 16, 3)


def test_encoding_confidence_and_box_masks():
    d = dict(
        boxes=np.array([[0, 0, 4, 4], [2, 2, 6, 6], [6, 0, 8, 2]], np.float32),
        scores=np.array([0.5, 0.9, 0.3], np.float32),
        match=np.array([[1, 0], [1, 0], [0, 1]], bool),
    )
    d["masks"] = box_masks(d["boxes"], 8, 8)
    assert d["masks"][0].sum() == 16 and d["masks"][0][:4, :4].all()
    enc = encode_detections([d], np.array([0]), 8, 8).numpy()[0]
    assert enc[2, 0, 0] == 0.5 and enc[2, 3, 3] == pytest.approx(0.9) and enc[2, 5, 5] == pytest.approx(0.9)
    assert enc[0, 0, 7] == 0 and enc[1, 0, 7] == 1  # the other type is an object but not the target
    assert enc[:, 7, 0].sum() == 0


def test_yolo_detections_with_masks_from_gt():
    g = hand_gt()
    p = ys.Perception(targets=("Mug", "Apple"), masks="gt", detections="gt")
    dets = [
        dict(
            boxes=np.array([[1, 1, 4, 3.5], [0, 0, 1, 1]], np.float32),
            scores=np.array([0.8, 0.4]),
            match=np.array([[1, 0], [0, 1]], bool),
            labels=["Mug", "Apple"],
        )
    ]
    p.segment(np.zeros((1, 8, 8, 3), np.uint8), dets, [g])
    np.testing.assert_array_equal(dets[0]["masks"][0], g["masks"][0])
    assert not dets[0]["masks"][1].any()  # no ground-truth object under the box


def test_perception_with_tiny_yolo_and_sam_runs(sam):
    p = ys.Perception(yolo_weights="yolov5nu.yaml", sam_checkpoint=None, conf=0.0)
    p.sam = sam
    frames, _ = random_frames_and_boxes(B=3)
    enc, dets = p.encode(frames, np.array([0, 3, 5]), return_detections=True)
    assert enc.shape == (3, 3, 128, 128)
    assert ((enc >= 0) & (enc <= 1)).all()
    assert overlay(frames[0], dets[0], 0).shape == (256, 256, 3)


def test_missing_weights_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"yolov5su\.pt.*github\.com/ultralytics/assets"):
        ys.load_yolo("yolov5su.pt")
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        ys.load_yolo(str(tmp_path / "nope.pt"))
    with pytest.raises(FileNotFoundError, match=r"sam_vit_b_01ec64\.pth.*dl\.fbaipublicfiles\.com"):
        download_sam_checkpoint("vit_b", cache_dir=tmp_path)
    with pytest.raises(FileNotFoundError, match=r"sam_vit_h_4b8939\.pth"):
        build_sam("vit_h", "sam_vit_h_4b8939.pth")
    with pytest.raises(FileNotFoundError, match="train_sam"):
        build_sam("mini", str(tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="vit_b"):
        build_sam("vit_x", None)
    with pytest.raises(ValueError, match="sam, box, gt"):
        ys.Perception(masks="points", detections="gt")


def bad_weights_file(kind, real, path):
    """A weights file that must not load: random bytes, the first half of a real file, or a foreign torch file."""
    if kind == "random bytes":
        path.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "truncated":
        data = open(real, "rb").read()
        path.write_bytes(data[: len(data) // 2])
    else:
        torch.save({"state_dict": torch.zeros(3)}, path)
    return str(path)


BAD_WEIGHTS = [("random bytes", "not a torch .pt file"), ("truncated", "truncated or corrupt"), ("foreign", "not ")]


@pytest.mark.parametrize("kind, words", BAD_WEIGHTS)
def test_bad_yolo_weights_give_one_line_naming_the_file(kind, words, tmp_path):
    path = bad_weights_file(kind, DEFAULT_YOLO_WEIGHTS, tmp_path / "yolo.pt")
    with pytest.raises(ValueError) as error:
        ys.load_yolo(path)
    message = str(error.value)
    assert message.startswith(f"YOLO weights '{path}': ") and words in message and "\n" not in message, message
    if kind == "foreign":
        assert "not an ultralytics YOLO model" in message


# vit_b reads the file before it builds its 90M parameters: a foreign dict would cost a build, the mini case checks it
@pytest.mark.parametrize(
    "sam_type, kind, words", [("mini", *bad) for bad in BAD_WEIGHTS] + [("vit_b", *bad) for bad in BAD_WEIGHTS[:2]]
)
def test_bad_sam_checkpoints_give_one_line_naming_the_file(sam_type, kind, words, tmp_path):
    path = bad_weights_file(kind, DEFAULT_SAM_CHECKPOINT, tmp_path / "sam.pt")
    with pytest.raises(ValueError) as error:
        build_sam(sam_type, path)
    message = str(error.value)
    assert message.startswith(f"SAM checkpoint '{path}': ") and words in message and "\n" not in message, message
    if kind == "foreign":
        assert "not a mini SAM checkpoint" in message


def test_a_sam_checkpoint_of_another_shape_gives_one_line(sam, tmp_path):
    torch.save(dict(config=dict(sam.config, encoder_depth=2), model=sam.state_dict()), tmp_path / "sam.pt")
    with pytest.raises(ValueError, match=r"sam\.pt': not a mini SAM checkpoint \(0 missing and \d+ unexpected"):
        build_sam_mini(str(tmp_path / "sam.pt"))


def test_class_mapping():
    assert THOR_TO_COCO["Mug"] == THOR_TO_COCO["Cup"] == "cup"
    assert THOR_TO_COCO["ButterKnife"] == "knife" and THOR_TO_COCO["CellPhone"] == "cell phone"
    assert THOR_TO_COCO["HousePlant"] == "potted plant" and THOR_TO_COCO["Fridge"] == "refrigerator"
    assert not set(THOR_WITHOUT_COCO) & set(THOR_TO_COCO)
    coco = {0: "person", 41: "cup", 43: "knife", 47: "apple"}
    m = ys.class_target_matrix(coco, ("Mug", "Cup", "Bread", "ButterKnife", "Apple"))
    assert m.shape == (48, 5) and m.sum() == 4
    np.testing.assert_array_equal(
        m[[0, 41, 43, 47]], [[0, 0, 0, 0, 0], [1, 1, 0, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, 1]]
    )
    own = ys.class_target_matrix(dict(enumerate(ys.CLASSES)), ys.CLASSES)
    np.testing.assert_array_equal(own, np.eye(len(ys.CLASSES), dtype=bool))


def test_classes_match_env_targets():
    import envs.thor as thor

    assert ys.CLASSES == tuple(thor.DEFAULT_TARGETS)


def test_dataset_writer(tmp_path):
    g = hand_gt()
    classes = ("Apple", "Mug")
    lines = yolo_label_lines(g["types"], g["masks"], classes, min_pixels=4)
    # Mug: x 1..4, y 1..3 on an 8x8 frame; Apple: x 4..7, y 5..7; CounterTop is not a class
    assert lines == ["1 0.312500 0.250000 0.375000 0.250000", "0 0.687500 0.750000 0.375000 0.250000"]
    assert yolo_label_lines(g["types"], g["masks"], classes, min_pixels=7) == []
    frame = np.zeros((8, 8, 3), np.uint8)
    frame[..., 0] = 200  # red, to check the RGB -> PNG channel order
    write_sample(tmp_path, "train", "f0", frame, g, classes)
    assert (tmp_path / "labels/train/f0.txt").read_text() == "".join(x + "\n" for x in lines)
    import cv2

    assert cv2.imread(str(tmp_path / "images/train/f0.png"))[0, 0].tolist() == [0, 0, 200]  # BGR on read
    masks, cls = load_masks(tmp_path / "masks/train/f0.npz")
    np.testing.assert_array_equal(masks, g["masks"][:2])
    assert cls.tolist() == [1, 0]
    text = write_data_yaml(tmp_path, classes).read_text()
    assert "train: images/train" in text and "  0: Apple\n  1: Mug\n" in text


def assert_committed_weights():
    """The committed weights are part of the repository: missing, they are a failure, not a skip."""
    missing = [p for p in (DEFAULT_YOLO_WEIGHTS, DEFAULT_SAM_CHECKPOINT) if not os.path.exists(p)]
    assert not missing, f"committed weights missing: {missing} (git lfs pull, or a clone that kept them)"


def test_default_weights_load_and_detect():
    assert_committed_weights()
    p = ys.Perception()
    assert tuple(p.names.values()) == VOCABULARY  # v2's detector names the kitchen's 35 types
    enc = p.encode(np.zeros((2, 128, 128, 3), np.uint8), np.array([0, 1]))
    assert enc.shape == (2, 3, 128, 128)


@pytest.mark.parametrize("weights, imgsz", [("yolov5nu.yaml", 128), ("yolov5nu.yaml", 256), ("default", 128)])
def test_direct_yolo_equals_predict(weights, imgsz):
    """The batched direct path (fused ultralytics model on one tensor + ultralytics NMS) == YOLO.predict(), also for
    a detector whose input size is twice the frame's (the frames upsampled as its letterbox does, the boxes scaled
    back)."""
    if weights == "default":
        assert_committed_weights()
        weights, conf, targets = DEFAULT_YOLO_WEIGHTS, 0.05, ys.CLASSES
    else:
        torch.manual_seed(0)
        conf, targets = 0.0, tuple(str(c) for c in range(10))  # a yaml-built model's class names are "0", "1", ...
    p = ys.Perception(targets=targets, yolo_weights=weights, masks="box", yolo_imgsz=imgsz, conf=conf)
    frames, _ = random_frames_and_boxes(B=4)
    frames[1:] = (frames[1:] // 64) * 64  # flatter images: fewer, more separated boxes than pure noise
    fast = p.detect(frames)
    assert p._yolo_net is not None  # the direct path ran
    p.yolo_fast = False
    ref = p.detect(frames)
    assert sum(len(d["boxes"]) for d in ref) > 0, [len(d["boxes"]) for d in fast]
    for a, b in zip(fast, ref):
        assert a["labels"] == b["labels"]
        np.testing.assert_allclose(a["boxes"], b["boxes"], atol=1e-3)
        np.testing.assert_allclose(a["scores"], b["scores"], atol=1e-4)
        np.testing.assert_array_equal(a["match"], b["match"])
    single = p.detect(frames[2:3])  # B = 1 through predict and directly
    p.yolo_fast = True
    np.testing.assert_allclose(p.detect(frames[2:3])[0]["boxes"], single[0]["boxes"], atol=1e-3)


def test_encode_records_stage_times():
    g = hand_gt()
    p = ys.Perception(targets=("Mug", "Apple"), masks="gt", detections="gt")
    p.encode(np.zeros((1, 8, 8, 3), np.uint8), np.array([0]), [g])
    assert set(p.times) >= {"detect_ms", "segment_ms", "sam_encoder_ms", "sam_decoder_ms", "encode_ms"}


def minithor_frames(n=8, seed=0, size=128):
    """n MiniThor FloorPlan1 frames (size x size, random moves) and their targets, as the benchmark takes them."""
    from envs.thor import ThorPickupEnv

    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", width=size, height=size)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames, targets = [], []
    while len(frames) < n:
        obs, *_ = env.step(int(rng.integers(0, 5)))
        frames.append(obs["rgb"])
        targets.append(obs["target"])
    env.close()
    return np.stack(frames), np.array(targets)


@pytest.fixture(scope="module")
def default_perception():
    assert_committed_weights()
    return ys.Perception()


def test_batched_encode_equals_per_image_reference(default_perception):
    """The whole batched pipeline (direct YOLO, one SAM encoder and decoder call) == YOLO.predict + SamPredictor
    frame by frame and box by box, through the packages' public APIs (the benchmark's reference)."""
    p = default_perception
    frames, targets = minithor_frames()
    batched, dets = p.encode(frames, targets, return_detections=True)
    batched, boxes = batched.numpy(), [d["boxes"] for d in dets]
    reference, reference_dets = benchmark.encode_per_image_reference(p, frames, targets, return_detections=True)
    reference = reference.numpy()
    assert sum(len(b) for b in boxes) >= 5 and batched[:, 1].any()  # real detections and masks, not empty frames
    for b, d in zip(boxes, reference_dets):
        np.testing.assert_allclose(b, d["boxes"], atol=1e-3)
    np.testing.assert_allclose(batched[:, 2], reference[:, 2], atol=1e-4)  # confidences under the target mask
    # masks: pixels whose SAM logit is within float rounding of the threshold may flip; no more than that
    assert (batched[:, :2] != reference[:, :2]).mean() < 1e-3


def test_predict_keeps_torch_threads(default_perception):
    """ultralytics' predict() sets torch's thread count to cpu_count - 1; Perception's predict path restores it."""
    p = default_perception
    before, fast = torch.get_num_threads(), p.yolo_fast
    try:
        torch.set_num_threads(3)
        p.yolo_fast = False
        p.detect(np.zeros((1, 128, 128, 3), np.uint8))
        assert torch.get_num_threads() == 3
    finally:  # the fixture is shared by the module's tests: leave it as it was
        p.yolo_fast = fast
        torch.set_num_threads(before)


def test_bf16_on_cpu_casts_backbones_and_agrees_with_fp32(default_perception):
    frames, targets = minithor_frames(size=256)  # v2's render size, the detector's training size
    p16 = ys.Perception(precision="bf16")
    enc16, dets16 = p16.encode(frames, targets, return_detections=True)
    assert enc16.dtype == torch.float32 and enc16.shape == (8, 3, 256, 256)
    assert p16._yolo_net.model[0].conv.weight.dtype == torch.bfloat16
    assert p16.sam.image_encoder.patch_embed.proj.weight.dtype == torch.bfloat16
    assert p16.sam.mask_decoder.iou_token.weight.dtype == torch.float32  # the decoder stays fp32 on CPU
    _, ref = default_perception.encode(frames, targets, return_detections=True)
    paired = total = 0
    shifts = []
    for a, b in zip(dets16, ref):  # each fp32 box has a bf16 box of its class (IoU > 0.5) within a pixel or so
        total += len(b["boxes"])
        if len(a["boxes"]) and len(b["boxes"]):
            iou = box_iou(b["boxes"], a["boxes"]) * (np.array(b["labels"])[:, None] == np.array(a["labels"]))
            for i, j in enumerate(iou.argmax(1)):
                if iou[i, j] > 0.5:
                    paired += 1
                    shifts.append(np.abs(b["boxes"][i] - a["boxes"][j]).max())
    # Measured on 300 frames at 256 px (results/detector_vocabulary_v2/bf16_*.json): at conf >= 0.25, 99.9-100 % of
    # the fp32 boxes are paired, none changes class, edges move 0.5 px (median) and ~1 px (95th percentile). IoU > 0.8
    # fails on the small boxes a 1 px move takes below it; at 128 px (upsampled) near-tied Egg/Potato scores swap.
    assert total >= 5 and paired >= total - 1
    assert np.median(shifts) <= 1.0 and max(shifts) <= 3.0


def test_benchmark_reports_all_modes():
    """The fp32 modes find the same boxes as the reference pipeline, the two bf16 modes the same as each other; bf16
    against fp32 may differ by the one detection a rounding moves across --conf (v2's detector has one at 0.25 on
    these frames on a CPU without AVX-512)."""
    res = benchmark.benchmark(num_envs=2, repeats=1, precision="bf16")
    assert set(res) == {"batched", "per_image", "per_image_fp32", "reference"}
    assert all(r["ms"] > 0 for r in res.values())
    assert res["per_image_fp32"]["boxes"] == res["reference"]["boxes"]
    assert res["batched"]["boxes"] == res["per_image"]["boxes"]
    assert abs(res["batched"]["boxes"] - res["reference"]["boxes"]) <= 1


def test_sam_download_checks_sha256_and_md5_prefix(tmp_path, monkeypatch):
    """The online path, offline: urlretrieve writes known bytes; a matching file is kept under its official name,
    a mismatching one is removed with an error naming both digests."""
    import hashlib

    data = b"not really a checkpoint"
    sha, md5 = hashlib.sha256(data).hexdigest(), hashlib.md5(data).hexdigest()
    monkeypatch.setattr(weights, "is_online", lambda: True)
    monkeypatch.setattr(weights.urllib.request, "urlretrieve", lambda url, dst: open(dst, "wb").write(data))
    monkeypatch.setitem(
        weights.SAM_CHECKPOINTS, "vit_t", (f"https://example.org/sam_vit_t_{md5[:6]}.pth", sha, len(data))
    )
    path = weights.download_sam_checkpoint("vit_t", cache_dir=tmp_path)
    assert open(path, "rb").read() == data and path.endswith(f"sam_vit_t_{md5[:6]}.pth")
    monkeypatch.setitem(weights.SAM_CHECKPOINTS, "vit_u", (f"https://example.org/sam_vit_u_{md5[:6]}.pth", "0" * 64, 1))
    with pytest.raises(RuntimeError, match=f"checksum mismatch \\(sha256 {sha}"):
        weights.download_sam_checkpoint("vit_u", cache_dir=tmp_path)
    assert not list(tmp_path.glob("sam_vit_u*"))


def test_weights_are_named_with_their_sha256(tmp_path):
    import hashlib

    (tmp_path / "w.pt").write_bytes(b"weights")
    line = describe_weights(str(tmp_path / "w.pt"), "mini", None)
    assert line == f"yolo w.pt sha256:{hashlib.sha256(b'weights').hexdigest()[:12]}; sam mini random init"
    assert describe_weights(None, None, None) == "yolo none (gt detections); sam none (box or gt masks)"


def test_detection_cache_gives_exactly_the_computed_encoding(default_perception):
    """A cached frame's encoding equals a freshly computed one, bit for bit; repeats are hits; the LRU stays under
    its byte bound."""
    frames, targets = minithor_frames(n=6, seed=1)
    frames = np.concatenate([frames, frames[:3]])  # the agent comes back to three poses
    targets = np.concatenate([targets, targets[:3]])
    computed = default_perception.encode(frames, targets).numpy()
    cached = ys.Perception(cache_bytes=2**20)
    first = cached.encode(frames, targets).numpy()  # each distinct frame computed once
    again = cached.encode(frames[::-1], targets[::-1]).numpy()  # all hits, in another order
    np.testing.assert_array_equal(first, computed)
    np.testing.assert_array_equal(again, computed[::-1])
    # the first call's 9 lookups all miss (its 3 repeats are computed once, with their first); the second's 9 hit
    assert cached.cache.lookups == 18 and cached.cache.hits == 9
    assert len(cached.cache) == len({frame_key(f) for f in frames}) >= 3  # a blocked move repeats a frame too
    small = DetectionCache(max_bytes=1)  # room for none: every put is evicted again
    small.put(b"k", cached.cache.get(frame_key(frames[0])))
    assert len(small) == 0 and small.bytes == 0


def test_detection_cache_is_off_where_the_frame_alone_does_not_decide():
    """gt detections or gt masks depend on the simulator's state, not on the pixels: no cache there."""
    assert ys.Perception(detections="gt", masks="gt", cache_bytes=2**20).cache is None
    assert ys.Perception(masks="box", cache_bytes=2**20).cache is not None


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_detections_do_not_depend_on_the_batch_a_frame_comes_in(default_perception, precision):
    """What makes a shared cache exact: on one thread (the sweeps'), a frame perceived alone, in a batch of 3 or of 8
    gives the same encoding. With two threads a convolution's sums are split by the batch and the threads, so a score
    may differ in its last bits (1e-7, far below the policy's uint8 step of 1/255); the disk cache keeps one file per
    thread count."""
    perception = default_perception if precision == "fp32" else ys.Perception(precision=precision)
    frames, targets = minithor_frames(n=8, seed=3)
    threads = torch.get_num_threads()
    try:
        for n, tolerance in ((1, 0.0), (2, 1e-6)):
            torch.set_num_threads(n)
            whole = perception.encode(frames, targets).numpy()
            alone = [perception.encode(frames[i : i + 1], targets[i : i + 1]).numpy() for i in range(8)]
            threes = [perception.encode(frames[i : i + 3], targets[i : i + 3]).numpy() for i in (0, 3, 6)]
            np.testing.assert_allclose(np.concatenate(alone), whole, rtol=0, atol=tolerance)
            np.testing.assert_allclose(np.concatenate(threes), whole, rtol=0, atol=tolerance)
            keys = perception._cache_namespace(DEFAULT_YOLO_WEIGHTS, "mini", DEFAULT_SAM_CHECKPOINT, None, False)
            assert keys["threads"] == n  # the disk cache's file name is the digest of these
    finally:
        torch.set_num_threads(threads)


def test_disk_cache_is_shared_exact_and_per_setting(default_perception, tmp_path):
    """A second Perception (another run) finds every frame the first one perceived on disk, computes none, and
    encodes exactly what a Perception without caches computes; other settings get another file."""
    frames, targets = minithor_frames(n=6, seed=2)
    computed = default_perception.encode(frames, targets).numpy()
    first = ys.Perception(cache_dir=tmp_path)
    np.testing.assert_array_equal(first.encode(frames, targets).numpy(), computed)
    assert first.computed == len({frame_key(f) for f in frames}) == len(first.disk_cache) > 0
    second = ys.Perception(cache_dir=tmp_path)  # no memory cache: disk only
    assert second.disk_cache.path == first.disk_cache.path
    np.testing.assert_array_equal(second.encode(frames, targets).numpy(), computed)
    assert second.computed == 0 and second.disk_cache.hits == second.disk_cache.lookups == first.computed
    assert ys.Perception(cache_dir=tmp_path, conf=0.5).disk_cache.path != first.disk_cache.path
    assert ys.Perception(cache_dir=tmp_path, masks="box").disk_cache.path != first.disk_cache.path
    assert ys.Perception(cache_dir=tmp_path, masks="gt").disk_cache is None  # depends on the simulator's state
    assert ys.Perception(cache_dir=tmp_path, sam_checkpoint=None).disk_cache is None  # random init: no content id
    assert ys.Perception(cache_dir=tmp_path, yolo_weights="yolov5nu.yaml").disk_cache is None
    # a failure mid-run (here: the connection gone) switches the cache off with a warning; perception goes on, exact
    second.disk_cache.store._db.close()
    with pytest.warns(UserWarning, match="switched off for this run"):
        np.testing.assert_array_equal(second.encode(frames, targets).numpy(), computed)
    assert second.disk_cache.failed and second.computed == first.computed


def test_packed_detections_come_back_exactly():
    from perception.cache import pack_detection, unpack_detection

    rng = np.random.default_rng(0)
    for n in (0, 1, 4):
        det = dict(
            boxes=rng.random((n, 4), dtype=np.float32),
            scores=rng.random(n, dtype=np.float32),
            match=rng.random((n, 13)) < 0.3,
            labels=[ys.CLASSES[i] for i in range(n)],
            masks=rng.random((n, 128, 96)) < 0.5,  # a width that is not a multiple of 8 bits
        )
        back = unpack_detection(pack_detection(det))
        assert back["labels"] == det["labels"]
        for key in ("boxes", "scores", "match", "masks"):
            assert back[key].dtype == det[key].dtype and back[key].shape == det[key].shape, key
            np.testing.assert_array_equal(back[key], det[key])
    with pytest.raises(TypeError, match="float32"):
        pack_detection(dict(det, boxes=det["boxes"].astype(np.float64)))


def _write_detections(path, worker):
    from perception.cache import DiskDetectionCache

    cache = DiskDetectionCache(path, {"test": 1}, timeout=60)
    det = dict(boxes=np.zeros((1, 4), np.float32), scores=np.ones(1, np.float32), match=np.ones((1, 2), bool),
               labels=["Mug"], masks=np.ones((1, 8, 8), bool))  # fmt: skip
    for i in range(50):  # both processes write the shared keys 0-49 and their own keys
        cache.put_many({b"shared%d" % i: det, b"own%d-%d" % (worker, i): det})


def test_disk_cache_takes_two_writing_processes_and_refuses_a_foreign_file(tmp_path):
    import multiprocessing

    from perception.cache import DiskDetectionCache

    procs = [multiprocessing.get_context("spawn").Process(target=_write_detections, args=(tmp_path, w)) for w in (0, 1)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0]
    cache = DiskDetectionCache(tmp_path, {"test": 1})
    assert len(cache) == 150
    assert cache.get_many([b"shared7", b"own1-49", b"missing"]).keys() == {b"shared7", b"own1-49"}
    cache.path.write_bytes(b"not a database" * 100)
    with pytest.raises(ValueError, match=f"perception cache {cache.path}.*delete"):
        DiskDetectionCache(tmp_path, {"test": 1})


def test_frame_key_is_exact():
    a = np.zeros((4, 4, 3), np.uint8)
    b = a.copy()
    b[3, 3, 2] = 1
    assert frame_key(a) == frame_key(a.copy()) != frame_key(b)
    assert frame_key(a) != frame_key(a.reshape(4, 12, 1))  # same bytes, another shape
