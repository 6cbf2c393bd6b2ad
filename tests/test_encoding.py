"""The vocabulary (perception/vocabulary.py) and the encodings (perception/encoding.py), on hand-made detections."""

import numpy as np
import pytest

from perception import encoding as pe
from perception import vocabulary as vocab
from perception import yolo_sam as ys
from perception.boxes import boxes_from_masks
from perception.weights import DEFAULT_YOLO_WEIGHTS, WEIGHTS_DIR, file_sha256


def hand_detections():
    """An 8x8 frame: a Mug (target type 0) at rows 1-2 cols 1-3 (score 0.6), a Fridge (structure) at rows 4-7
    cols 0-3 (score 0.9), a Vase (another pickupable) at rows 5-6 cols 5-6 (score 0.3)."""
    masks = np.zeros((3, 8, 8), bool)
    masks[0, 1:3, 1:4] = True
    masks[1, 4:8, 0:4] = True
    masks[2, 5:7, 5:7] = True
    return dict(
        boxes=boxes_from_masks(masks),
        scores=np.array([0.6, 0.9, 0.3], np.float32),
        match=np.array([[1], [0], [0]], bool),
        labels=["Mug", "Fridge", "Vase"],
        masks=masks,
    )


def test_the_vocabulary_is_the_targets_then_the_kitchen_types_coco_has():
    import envs.thor as thor

    assert vocab.TARGETS == tuple(thor.DEFAULT_TARGETS) == ys.CLASSES
    assert vocab.VOCABULARY[: len(vocab.TARGETS)] == vocab.TARGETS and len(set(vocab.VOCABULARY)) == 35
    # every type beyond the targets is there because COCO names it; the targets COCO lacks are the only gaps
    assert all(t in vocab.THOR_TO_COCO for t in vocab.OTHER_PICKUPABLES + vocab.STRUCTURE)
    assert set(vocab.THOR_WITHOUT_COCO) == {
        "Bread",
        "Pot",
        "Egg",
        "Tomato",
        "Potato",
        "Spatula",
        "Kettle",
        "Plate",
        "Pan",
    }
    assert set(vocab.OTHER_PICKUPABLES) <= thor.PICKUPABLE_TYPES and not set(vocab.STRUCTURE) & thor.PICKUPABLE_TYPES


def test_a_coco_label_stands_for_its_thor_types_and_keeps_their_group():
    assert vocab.label_types("cup") == ("Mug", "Cup") and vocab.label_types("Mug") == ("Mug",)
    assert vocab.label_types("sink") == ("Sink", "SinkBasin") and vocab.label_types("person") == ("person",)
    assert vocab.in_group("bottle", "pickupables") and not vocab.in_group("bottle", "structure")
    assert vocab.in_group("refrigerator", "structure") and vocab.in_group("Fridge", "structure")
    assert not vocab.in_group("person", "structure") and not vocab.in_group("CounterTop", "vocabulary")
    # one COCO class never spans two groups: the official detector's labels sort as the MiniThor detector's do
    for coco in set(vocab.THOR_TO_COCO.values()):
        assert len({g for g in ("pickupables", "structure") if vocab.in_group(coco, g)}) == 1, coco


def test_the_targets_encoding_is_target_objects_confidence():
    d = hand_detections()
    d = dict(d, labels=["Mug", "Apple", "Cup"])  # the targets encoding keeps target types only: all three here
    enc = pe.encode_detections([d], np.array([0]), 8, 8, "targets").numpy()[0]
    np.testing.assert_array_equal(enc[0], d["masks"][0])
    np.testing.assert_array_equal(enc[1], d["masks"].any(0))
    np.testing.assert_array_equal(enc[2], np.float32(0.6) * d["masks"][0])


def test_the_semantic_encoding_sorts_the_room_from_the_small_things():
    d = hand_detections()
    enc = pe.encode_detections([d], np.array([0]), 8, 8, "semantic+outlines").numpy()[0]
    assert pe.ENCODINGS["semantic+outlines"].channels == (
        "target",
        "pickupables",
        "structure",
        "target_conf",
        "outlines",
    )
    np.testing.assert_array_equal(enc[0], d["masks"][0])  # the Mug
    np.testing.assert_array_equal(enc[1], d["masks"][0] | d["masks"][2])  # Mug and Vase
    np.testing.assert_array_equal(enc[2], d["masks"][1])  # the Fridge
    np.testing.assert_array_equal(enc[3], np.float32(0.6) * d["masks"][0])
    # outlines 1 px wide at 8 px (H // 64 rounds up to 1): the filled Mug box minus nothing (2 rows), the Fridge's and
    # the Vase's rims
    fridge_rim = d["masks"][1].copy()
    fridge_rim[5:7, 1:3] = False
    np.testing.assert_array_equal(enc[4], d["masks"][0] | fridge_rim | d["masks"][2])
    assert pe.encode_detections([d], np.array([0]), 8, 8, "vocabulary").numpy()[0, 1].sum() == 6 + 16 + 4


def test_outlines_are_width_pixels_inside_the_box():
    rim = pe.outline_masks(np.array([[2, 2, 14, 10]], np.float32), 16, 16, 2)[0]
    assert rim.sum() == 12 * 8 - 8 * 4 and rim[2:4, 2:14].all() and not rim[4:8, 4:12].any() and not rim[10:].any()
    assert pe.outline_masks(np.array([[5, 5, 5, 9]], np.float32), 16, 16, 1).sum() == 0  # an empty box


def test_an_unknown_encoding_names_the_choices():
    with pytest.raises(ValueError, match="not an encoding; choose one of targets, vocabulary, semantic"):
        pe.resolve_encoding("rgbd")


def test_ground_truth_keeps_the_encodings_types():
    masks = np.zeros((3, 8, 8), bool)
    masks[0, 0, 0] = masks[1, 1, 1] = masks[2, 2, 2] = True
    gt = dict(types=["Mug", "Fridge", "CounterTop"], boxes=boxes_from_masks(masks), masks=masks)
    frames = np.zeros((1, 8, 8, 3), np.uint8)
    for name, kept in (("targets", ["Mug"]), ("semantic", ["Mug", "Fridge"])):
        p = ys.Perception(masks="gt", detections="gt", encoding=name)
        enc, (det,) = p.encode(frames, np.array([0]), [gt], return_detections=True)
        assert det["labels"] == kept and enc.shape == (1, p.encoding.num_channels, 8, 8)
        assert det["match"].shape == (len(kept), len(p.targets)) and det["match"][:, 0].tolist() == [True] + [False] * (
            len(kept) - 1
        )


def test_an_encoding_of_the_room_needs_a_detector_that_names_it():
    with pytest.raises(ValueError, match="--encoding semantic draws the room's types, but the detector .* names only"):
        ys.Perception(masks="box", encoding="semantic", yolo_weights=str(WEIGHTS_DIR / "yolov5nu_minithor_v2.pt"))  # 19


def test_a_checkpoints_weights_record_names_what_changed():
    from perception.weights import weights_mismatch

    saved = dict(yolo=dict(path="a/yolo.pt", sha256="1" * 64), sam=dict(path="a/sam.pt", sha256="2" * 64, type="mini"),
                 encoding="targets", kept_types=list(vocab.TARGETS))  # fmt: skip
    assert weights_mismatch(saved, dict(saved)) is None and weights_mismatch(None, saved) is None  # old checkpoint
    moved = dict(saved, yolo=dict(path="b/copy.pt", sha256="1" * 64))
    assert weights_mismatch(saved, moved) is None  # the same file elsewhere is the same eyes
    new_yolo = dict(saved, yolo=dict(path="perception/weights/new.pt", sha256="3" * 64))
    assert weights_mismatch(saved, new_yolo) == (
        "the policy was trained with yolo a/yolo.pt (sha256 111111111111) but would now see through "
        "perception/weights/new.pt (sha256 333333333333): pass --yolo-weights with the file it was trained with, so "
        "that new default weights do not change what it sees"
    )
    assert "pass --sam-checkpoint" in weights_mismatch(saved, dict(saved, sam=None))
    other = dict(saved, encoding="vocabulary", kept_types=list(vocab.VOCABULARY))
    assert weights_mismatch(saved, other) == (
        "the policy was trained on --encoding targets (19 types) but would now get vocabulary (35 types): pass "
        "--encoding targets"
    )


def test_perception_records_its_weights_by_content():
    p = ys.Perception(masks="box")
    assert p.record["yolo"]["sha256"] == file_sha256(DEFAULT_YOLO_WEIGHTS) and p.record["sam"] is None
    assert p.record["encoding"] == "targets" and p.record["kept_types"] == list(ys.CLASSES)
