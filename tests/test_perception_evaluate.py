# Tests of perception/evaluate.py: the prediction-to-ground-truth matching and mAP50, on hand-made cases.
import numpy as np
import pytest

from perception.evaluate import (
    ap50_by_class,
    found,
    ignored_predictions,
    map50,
    match_at_iou,
    recall_by_size,
    recall_by_type,
)


def test_match_is_one_to_one_class_aware_highest_iou_first():
    gt = np.array([[0, 0, 10, 10], [20, 20, 30, 30]], np.float32)
    gt_cls = np.array([0, 1])
    pred = np.array(
        [
            [0, 0, 10, 9],  # IoU 0.9 with gt 0, class 0: TP
            [0, 0, 10, 10],  # IoU 1.0 with gt 0, class 0: takes gt 0 first -> the one above is a FP
            [20, 20, 30, 30],  # exact box of gt 1 but class 0: FP
            [20, 20, 30, 26],  # IoU 0.6 with gt 1, class 1: TP
            [40, 40, 50, 50],
        ],
        np.float32,
    )  # nothing there: FP
    pred_cls = np.array([0, 0, 0, 1, 1])
    np.testing.assert_array_equal(match_at_iou(pred, pred_cls, gt, gt_cls), [False, True, False, True, False])
    # below the threshold: no match
    np.testing.assert_array_equal(match_at_iou(pred[3:4], [1], gt, gt_cls, threshold=0.7), [False])
    assert match_at_iou(np.zeros((0, 4)), [], gt, gt_cls).shape == (0,)
    assert not match_at_iou(pred, pred_cls, np.zeros((0, 4)), []).any()


def test_map50_hand_cases():
    # one class, two objects, one found by the only prediction: precision 1 up to recall 0.5, then 0 (ultralytics
    # 8.4 closes the curve with a step at the last recall); trapezoid over the 101 COCO recall points 0, 0.01, ...:
    # 1 on [0, 0.49], 0 from 0.50 on -> 0.49 + 0.01 * (1 + 0) / 2 = 0.495
    assert map50([True], [0.9], [0], [0, 0]) == pytest.approx(0.495, abs=1e-9)
    # a second class with an object that is never predicted counts as AP 0: the mean halves
    assert map50([True], [0.9], [0], [0, 0, 1]) == pytest.approx(0.2475, abs=1e-9)
    # both objects found, a false positive ranked in between: the envelope is 1 to recall 0.5, then 2/3 up to
    # recall 1, then the closing 0: 1 on [0, 0.49], 2/3 on [0.50, 0.99], 0 at 1.0
    ranked = map50([True, False, True], [0.9, 0.8, 0.7], [0, 0, 0], [0, 0])
    assert ranked == pytest.approx(0.49 + 0.005 * (1 + 2 / 3) + 0.49 * 2 / 3 + 0.005 * 2 / 3, abs=1e-9)
    # a false positive ranked above the true one lowers AP; no true positive at all gives 0
    ranked_low = map50([False, True], [0.9, 0.8], [0, 0], [0, 0])
    assert 0 < ranked_low < 0.495
    assert map50([False], [0.9], [0], [0]) == 0.0
    assert map50([], [], [], [0]) == 0.0


def test_ignored_predictions_drop_only_unmatched_hits_on_ignored_objects_of_their_class():
    ignored = np.array([[0, 0, 4, 4]], np.float32)  # a 16-pixel object under --min-pixels
    pred = np.array(
        [
            [0, 0, 4, 4],  # exact box of the ignored object, its class, no TP: dropped
            [0, 0, 4, 2],  # IoU 0.5 with it, its class: dropped (>= threshold)
            [0, 0, 4, 1],  # IoU 0.25: an ordinary false positive, kept
            [0, 0, 4, 4],  # exact box but another class: kept (counted false)
            [0, 0, 4, 4],  # exact box, its class, but a true positive of a kept object: kept
        ],
        np.float32,
    )
    pred_cls, tp = np.array([2, 2, 2, 3, 2]), np.array([False, False, False, False, True])
    np.testing.assert_array_equal(
        ignored_predictions(pred, pred_cls, tp, ignored, np.array([2])), [True, True, False, False, False]
    )
    assert not ignored_predictions(pred, pred_cls, tp, np.zeros((0, 4)), np.zeros(0)).any()  # nothing ignored
    assert ignored_predictions(np.zeros((0, 4)), np.zeros(0), np.zeros(0, bool), ignored, [2]).shape == (0,)


def test_found_is_class_aware_and_many_to_one():
    gt = np.array([[0, 0, 10, 10], [20, 20, 30, 30], [40, 40, 50, 50]], np.float32)
    gt_cls = np.array([0, 1, 1])
    pred = np.array([[0, 0, 10, 10], [0, 0, 10, 6], [20, 20, 30, 30], [40, 40, 50, 44]], np.float32)
    # gt 0: two predictions of class 0 (recall counts an object once, however many find it); gt 1: its exact box
    # but class 0 -> missed; gt 2: class 1 at IoU 0.4 -> missed
    np.testing.assert_array_equal(found(pred, np.array([0, 0, 0, 1]), gt, gt_cls), [True, False, False])
    np.testing.assert_array_equal(found(pred, np.array([0, 0, 1, 1]), gt, gt_cls, threshold=0.4), [True, True, True])
    np.testing.assert_array_equal(found(np.zeros((0, 4)), np.zeros(0), gt, gt_cls), [False, False, False])
    assert found(pred, np.zeros(4), np.zeros((0, 4)), np.zeros(0)).shape == (0,)


@pytest.mark.slow
def test_dataset_train_sam_and_evaluate_commands(tmp_path):
    """The README's pipeline on a tiny MiniThor dataset: perception.dataset -> train_sam (a few steps, starting from
    the filled boxes) -> perception.evaluate with the new checkpoint."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, OMP_NUM_THREADS="1", YOLO_OFFLINE="1", PYTHONPATH=str(root))

    def run(*args):
        r = subprocess.run(
            [sys.executable, "-m", *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        return r.stdout

    run("perception.dataset", "--out", "data", "--frames", "24", "--scenes", "FloorPlan1", "--episode-steps", "12")
    out = run(
        "perception.train_sam", "--data", "data", "--out", "sam.pt", "--max-steps", "3", "--frames-per-batch", "4"
    )
    start = [line for line in out.splitlines() if line.startswith("start:")]
    end = [line for line in out.splitlines() if line.startswith("val mask IoU")]
    assert start and end and "3 steps" in end[0]
    box_iou = float(end[0].split("filled-box IoU = ")[1].split(";")[0])
    assert float(start[0].rsplit("= ", 1)[1]) == box_iou  # zeroed mask outputs: the masks start as the boxes
    out = run("perception.evaluate", "--data", "data", "--sam-checkpoint", "sam.pt")
    assert "map50=" in out and f"box_iou={box_iou:.3f}" in out


def test_the_studies_fresh_frames_and_pixel_shares():
    """perception.evaluate's shared helpers for the studies: the ignored ground-truth size and the recall's size are
    the same share of any frame (16 and 25 px at 128, 64 and 100 at 256), and fresh_split renders held-out frames at
    the size asked, labelled with the class list asked."""
    from perception import evaluate
    from perception.vocabulary import TARGETS

    assert (evaluate.ignored_min_pixels(128, 128), evaluate.ignored_min_pixels(256, 256)) == (16, 64)
    assert (evaluate.recall_min_pixels(128, 128), evaluate.recall_min_pixels(256, 256)) == (25, 100)
    images, masks, ids, names = evaluate.fresh_split(64, 3, "FloorPlan5", classes="targets")
    assert images.shape == (3, 64, 64, 3) and len(masks) == len(ids) == 3
    assert tuple(names) == tuple(TARGETS) and all(m.shape[1:] == (64, 64) for m in masks)


def test_recall_by_size_bins_the_counted_targets_by_pixels():
    # min 100 px: bins [100, 400), [400, 1600), >= 1600; two small targets (one found), one medium (found), none large
    by_size = recall_by_size([True, False, True], [100, 399, 400], 100.0)  # same_share's minimum is a float
    assert list(by_size) == ["100-400 px", "400-1600 px", ">=1600 px"]
    assert by_size["100-400 px"] == (0.5, 2) and by_size["400-1600 px"] == (1.0, 1)
    recall, objects = by_size[">=1600 px"]
    assert objects == 0 and np.isnan(recall)


def test_ap50_by_class_and_recall_by_type_by_hand():
    # the cases of test_map50_hand_cases, per class: class 0 has two objects and one found (0.495), class 1 one object
    # never predicted (0); their mean is map50's 0.2475
    names = {0: "Egg", 1: "Apple", 2: "Mug"}
    by_class = ap50_by_class([True], [0.9], [0], [0, 0, 1], names)
    assert by_class == {"Egg": [0.495, 2], "Apple": [0.0, 1]}
    assert np.mean([ap for ap, _ in by_class.values()]) == pytest.approx(map50([True], [0.9], [0], [0, 0, 1]))
    assert ap50_by_class([], [], [], [2], names) == {"Mug": [0.0, 1]}
    # three Eggs (two found), one Apple (missed): most objects first
    assert recall_by_type([True, False, True, False], ["Egg", "Apple", "Egg", "Egg"]) == {
        "Egg": [round(2 / 3, 4), 3],
        "Apple": [0.0, 1],
    }
