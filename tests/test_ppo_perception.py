"""ppo_perception.py: subprocess smoke runs on MiniThor with the committed perception weights (and the gt ablation),
the missing-weights error, and that the fork stays a short, perception-only diff of ppo_baseline.py. Its maths are
checked by tests/test_ppo_baseline.py (the `ppo` fixture runs those cases on both scripts)."""

import difflib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from envs.episodes import RENDER_SIZES

import test_ppo_baseline
from test_ppo_baseline import EVAL_KEYS, TAGS, check_per_episode, scalars

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "ppo_perception.py"
# 2 iterations of 2 envs x 64 steps; 16-step episodes so that truncations (perceived final_obs) happen
SMOKE = ["--backend", "minithor", "--scene", "FloorPlan1", "--num-envs", "2", "--num-steps", "64",
         "--max-episode-steps", "16", "--final-eval-episodes", "1", "--seed", "3", "--total-timesteps", "256"]  # fmt: skip


def run_script(args, cwd, timeout=300, cache=None):
    """The script in a subprocess; cache: the disk cache of detections it uses ($THOR_PICKUP_CACHE)."""
    env = dict(THOR_PICKUP_CACHE=str(cache)) if cache else {}
    return test_ppo_baseline.run_script(args, cwd, timeout, script=SCRIPT, env=env)


@pytest.mark.slow
def test_smoke_run_writes_tags_overlay_and_eval_json(tmp_path):
    result = run_script([*SMOKE, "--eval-interval", "128"], tmp_path, cache=tmp_path / "cache")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("FloorPlan1__ppo_perception__minithor__3__")
    acc = scalars(run_dir)
    stages = [f"perf/perception_{stage}_ms" for stage in ("detect", "segment", "encode")]  # ms an iteration
    tags = [*TAGS, "perf/perception_ms", "perf/perception_reused", *stages]
    missing = [tag for tag in tags if tag not in acc.Tags()["scalars"]]
    assert not missing, f"missing TensorBoard tags: {missing}"
    assert {"images/first_person", "perception/overlay"} <= set(acc.Tags()["images"])
    overlay = acc.Images("perception/overlay")[0]
    assert (overlay.width, overlay.height) == (2 * RENDER_SIZES["v2"],) * 2  # the frame at overlay()'s scale 2
    assert all(e.value > 0 for e in acc.Scalars("perf/perception_ms"))
    assert all(0 <= e.value < 1 for e in acc.Scalars("perf/perception_reused"))
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert set(metrics) == EVAL_KEYS | {
        "perception_disk_cache",
        "perception_runtime",
        "encoding",
        "detections",
        "masks",
        "obs",
    }
    assert metrics["script"] == "ppo_perception.py" and metrics["perception_runtime"] == "onnxruntime"  # auto, on CPU
    assert metrics["perception_disk_cache"].startswith(str(tmp_path / "cache" / "detections-"))
    assert (metrics["global_step"], metrics["exp_name"], metrics["episodes"]) == (256, "ppo_perception", 1)
    check_per_episode(metrics)
    from results.tools.aggregate import read_text  # the weights label the run carries into results/

    assert read_text(str(run_dir), "perception/weights").startswith("yolo yolov5nu_minithor_v2_vocabulary.pt sha256:")
    # periodic evaluations at 128 and 256, then the final one (always run: its eval.json marks the run finished)
    assert [e.step for e in acc.Scalars("eval/success_rate")] == [128, 256, 256]
    import torch

    checkpoint = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    # the frozen perception is not in the checkpoint, only its settings; the CNN reads v2's default encoding's 4
    # channels (semantic: target, pickupables, structure, confidence)
    assert not any(k.startswith(("yolo", "sam", "perception")) for k in checkpoint["model"])
    assert checkpoint["args"]["encoding"] == "semantic" and checkpoint["model"]["network.0.weight"].shape[1] == 4
    assert (checkpoint["args"]["masks"], checkpoint["args"]["detections"]) == ("sam", "yolo")
    # a tool rebuilds the run's perception from its checkpoint (default weights: --yolo-weights "") and replays the
    # final evaluation as the run played it
    from results.tools import agent_states

    logits, env, args, script = agent_states.policy_of(str(run_dir))
    counts, _, successes = agent_states.count_states(env, logits, args.seed, metrics["episodes"], script)
    env.close()
    assert (env.width, env.height) == (RENDER_SIZES["v2"],) * 2
    assert sum(sum(c.values()) for c in counts.values()) == sum(e["length"] for e in metrics["per_episode"])
    assert successes == sum(e["success"] for e in metrics["per_episode"])

    # the same run again, with the first run's disk cache: the same frames, so YOLO and SAM run on none of them (the
    # memory cache starts empty and misses), and the same training, loss for loss
    again = tmp_path / "again"
    again.mkdir()
    result = run_script([*SMOKE, "--eval-interval", "128"], again, cache=tmp_path / "cache")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_again,) = (again / "runs").iterdir()
    acc_again = scalars(run_again)
    assert [e.value for e in acc_again.Scalars("perf/perception_computed")] == [0.0, 0.0]
    assert [e.value for e in acc.Scalars("perf/perception_computed")][0] > 0
    sam_ms = [sum(e.value for e in a.Scalars("perf/perception_segment_ms")) for a in (acc, acc_again)]
    assert sam_ms[1] < sam_ms[0] / 10, sam_ms  # SAM ran on no frame of the second run
    for tag in ("losses/value_loss", "losses/policy_loss", "losses/approx_kl", "eval/avg_cumulative_reward"):
        assert [e.value for e in acc_again.Scalars(tag)] == [e.value for e in acc.Scalars(tag)], tag
    again_metrics = json.loads((run_again / "eval.json").read_text())
    for key in ("success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency"):
        assert again_metrics[key] == metrics[key], key


@pytest.mark.slow
def test_ground_truth_ablation_runs_and_evaluates_elsewhere(tmp_path):
    """--detections gt --masks gt trains without the detector (its weights file is not even read) and says so; its
    policy then plays --eval-only on another kitchen, with the encoding and input size it was trained with."""
    result = run_script([*SMOKE, "--total-timesteps", "128", "--eval-interval", "0", "--masks", "gt",
                         "--detections", "gt", "--yolo-weights", "not/needed.pt", "--prev-action",
                         "--encoding", "semantic", "--policy-input-size", "96"], tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = (tmp_path / "runs").iterdir()
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert metrics["global_step"] == 128 and metrics["perception_disk_cache"] == "off"  # gt depends on more than frames
    checkpoint = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert "prev_embedding.weight" in checkpoint["model"]
    assert (checkpoint["args"]["detections"], checkpoint["args"]["masks"]) == ("gt", "gt")
    assert (metrics["encoding"], metrics["policy_input_size"]) == ("semantic", 96)
    assert checkpoint["model"]["network.0.weight"].shape[1] == 4  # target, pickupables, structure, confidence
    assert checkpoint["model"]["trunk.0.weight"].shape[1] == 64 * 8 * 8 + 2 * 32  # 96 px -> 8x8 after the CNN
    assert "perf/perception_ms" in scalars(run_dir).Tags()["scalars"]
    assert checkpoint["perception"]["encoding"] == "semantic" and checkpoint["perception"]["yolo"] is None
    # another encoding than the policy's stops in one line naming it, before any run directory
    result = run_script(
        ["--eval-only", "--resume", str(run_dir / "checkpoint.pt"), "--encoding", "vocabulary"], tmp_path
    )
    assert result.returncode == 2 and "trained on --encoding semantic" in result.stderr, result.stderr[-2000:]
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "runs" / "eval").exists()
    # --eval-only on a test-split kitchen: its own folder under runs/eval/, the training run's files untouched
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    result = run_script(["--eval-only", "--resume", str(run_dir / "checkpoint.pt"), "--scene", "FloorPlan23",
                         "--final-eval-episodes", "2"], tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    (eval_dir,) = (tmp_path / "runs" / "eval").iterdir()
    assert (
        eval_dir.name.startswith(f"{run_dir.name}__on__FloorPlan23__v2__") and not (eval_dir / "checkpoint.pt").exists()
    )
    evaluated = json.loads((eval_dir / "eval.json").read_text())
    assert (evaluated["scene"], evaluated["episodes"], evaluated["trained_scene"]) == ("FloorPlan23", 2, "FloorPlan1")
    assert (evaluated["encoding"], evaluated["policy_input_size"]) == ("semantic", 96)
    assert {e["scene"] for e in evaluated["per_episode"]} == {"FloorPlan23"}
    check_per_episode(evaluated)


def test_ground_truth_perception_is_the_simulators_masks():
    """With --detections gt --masks gt the CNN's input is the simulator's instance masks, exactly: channel 0 the
    target's objects, 1 every object of the target types in view, 2 the target's confidence (1); without gt it
    is the detector's, which differs. The pose is one where the target is in view."""
    import ppo_perception
    from envs.thor import ThorPickupEnv
    from perception.yolo_sam import Perception

    env = ThorPickupEnv(backend="minithor", ground_truth=True)
    for seed in range(50):
        obs, info = env.reset(seed=seed)
        target = env.targets[obs["target"]]
        if target in info["gt"]["types"]:
            break
    gt_perception = Perception(detections="gt", masks="gt")
    size = obs["rgb"].shape[0]  # the encoding at the render size: the masks themselves
    x, _ = ppo_perception.perceive(gt_perception, obs["rgb"][None], [obs["target"]], [info["gt"]], size, False)
    types, masks = info["gt"]["types"], info["gt"]["masks"]
    is_target = np.array([t == target for t in types])
    kept = np.array([t in gt_perception.targets for t in types])
    np.testing.assert_array_equal(x[0, 0].numpy(), 255 * masks[is_target].any(0))
    np.testing.assert_array_equal(x[0, 1].numpy(), 255 * masks[kept].any(0))
    np.testing.assert_array_equal(x[0, 2].numpy(), 255 * masks[is_target].any(0))
    yolo = Perception(conf=0.05)
    y, _ = ppo_perception.perceive(yolo, obs["rgb"][None], [obs["target"]], None, 128, False)
    assert not torch.equal(x, y)
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, words",
    [
        (["--yolo-weights", "no/such/yolo.pt"], "no/such/yolo.pt"),
        (["--sam-checkpoint", "no/such/sam.pt"], "no/such/sam.pt"),
        (["--masks", "depth"], "depth"),
    ],
)
def test_bad_perception_arguments_stop_with_one_line(args, words, tmp_path):
    result = run_script(["--backend", "minithor", *args], tmp_path, timeout=120)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    if args[0] != "--masks":  # tyro's own error for a bad Literal is a box of several lines
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and words in lines[0], result.stderr
    else:
        assert words in result.stderr
    assert not (tmp_path / "runs").exists()  # stopped before any run directory or env


def test_diff_against_the_baseline_is_short():
    """ppo_perception.py is ppo_baseline.py plus perception: at most 150 changed lines (132 today); the scripts keep
    CleanRL's proportions (<= 520 and <= 600 lines, __main__ <= 200). A jump means drift that is not perception."""
    baseline = (ROOT / "ppo_baseline.py").read_text().splitlines()
    fork = SCRIPT.read_text().splitlines()
    changed = [
        line
        for line in difflib.unified_diff(baseline, fork, lineterm="", n=0)
        if line[:1] in "+-" and not line.startswith(("+++", "---"))
    ]
    assert len(changed) <= 150, f"{len(changed)} changed lines"
    assert len(baseline) <= 520 and len(fork) <= 600, (len(baseline), len(fork))
    # the training loops read like CleanRL's (ppo_atari.py's __main__: 184 lines): plumbing lives in run_utils
    mains = [len(lines) - next(i for i, line in enumerate(lines) if line.startswith("if __name__")) for lines in
             (baseline, fork)]  # fmt: skip
    assert max(mains) <= 200, mains
