"""ppo_perception.py: subprocess smoke runs on MiniThor with the committed perception weights (and the gt ablation),
the missing-weights error, and that the fork stays a short, perception-only diff of ppo_baseline.py. Its maths are
checked by tests/test_ppo_baseline.py (the `ppo` fixture runs those cases on both scripts)."""

import difflib
import json
from pathlib import Path

import pytest
import torch

import test_ppo_baseline
from test_ppo_baseline import EVAL_KEYS, TAGS, check_per_episode, scalars

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "ppo_perception.py"
# 2 iterations of 2 envs x 64 steps; 16-step episodes so that truncations (perceived final_obs) happen
SMOKE = ["--backend", "minithor", "--scene", "FloorPlan1", "--num-envs", "2", "--num-steps", "64",
         "--max-episode-steps", "16", "--eval-episodes", "1", "--final-eval-episodes", "1", "--seed", "3",
         "--total-timesteps", "256"]  # fmt: skip


def run_script(args, cwd, timeout=300):
    return test_ppo_baseline.run_script(args, cwd, timeout, script=SCRIPT)


@pytest.mark.slow
def test_smoke_run_writes_tags_overlay_and_eval_json(tmp_path):
    result = run_script([*SMOKE, "--eval-interval", "128", "--perception-cache-dir", str(tmp_path / "cache")], tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("FloorPlan1__ppo_perception__minithor__3__")
    acc = scalars(run_dir)
    tags = [*TAGS, "perf/perception_ms", "perf/perception_reused"]
    missing = [tag for tag in tags if tag not in acc.Tags()["scalars"]]
    assert not missing, f"missing TensorBoard tags: {missing}"
    assert {"images/first_person", "perception/overlay"} <= set(acc.Tags()["images"])
    overlay = acc.Images("perception/overlay")[0]
    assert (overlay.width, overlay.height) == (256, 256)  # the 128x128 frame at overlay()'s scale 2
    assert all(e.value > 0 for e in acc.Scalars("perf/perception_ms"))
    assert all(0 <= e.value < 1 for e in acc.Scalars("perf/perception_reused"))
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert set(metrics) == EVAL_KEYS | {"perception_precision", "perception_cache_mb", "perception_disk_cache"}
    assert metrics["perception_disk_cache"].startswith(str(tmp_path / "cache" / "detections-"))
    assert (metrics["global_step"], metrics["exp_name"], metrics["episodes"]) == (256, "ppo_perception", 1)
    check_per_episode(metrics)
    from results.aggregate import read_text  # the weights label the run carries into results/

    assert read_text(str(run_dir), "perception/weights").startswith("yolo yolov5nu_minithor.pt sha256:")
    # periodic evaluations at 128 and 256, then the final one (always run: its eval.json marks the run finished)
    assert [e.step for e in acc.Scalars("eval/success_rate")] == [128, 256, 256]
    import torch

    checkpoint = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    # the frozen perception is not in the checkpoint, only its settings; the CNN reads its 3 channels
    assert not any(k.startswith(("yolo", "sam", "perception")) for k in checkpoint["model"])
    assert checkpoint["model"]["network.0.weight"].shape[1] == 3
    assert (checkpoint["args"]["masks"], checkpoint["args"]["detections"]) == ("sam", "yolo")

    # the same run again, with the first run's disk cache and no memory cache: the same frames, so YOLO and SAM run
    # on none of them, and the same training, loss for loss
    again = tmp_path / "again"
    again.mkdir()
    flags = [*SMOKE, "--eval-interval", "128", "--perception-cache-dir", str(tmp_path / "cache"),
             "--perception-cache-mb", "0"]  # fmt: skip
    result = run_script(flags, again)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_again,) = (again / "runs").iterdir()
    acc_again = scalars(run_again)
    assert [e.value for e in acc_again.Scalars("perf/perception_computed")] == [0.0, 0.0]
    assert [e.value for e in acc.Scalars("perf/perception_computed")][0] > 0
    for tag in ("losses/value_loss", "losses/policy_loss", "losses/approx_kl", "eval/avg_cumulative_reward"):
        assert [e.value for e in acc_again.Scalars(tag)] == [e.value for e in acc.Scalars(tag)], tag
    again_metrics = json.loads((run_again / "eval.json").read_text())
    for key in ("success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency"):
        assert again_metrics[key] == metrics[key], key


@pytest.mark.slow
def test_ground_truth_ablation_runs(tmp_path):
    result = run_script([*SMOKE, "--total-timesteps", "128", "--eval-interval", "0", "--masks", "gt",
                         "--detections", "gt", "--yolo-weights", "not/needed.pt", "--prev-action"], tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert json.loads((run_dir / "eval.json").read_text())["global_step"] == 128
    assert "prev_embedding.weight" in torch.load(run_dir / "checkpoint.pt", weights_only=True)["model"]
    assert "perf/perception_ms" in scalars(run_dir).Tags()["scalars"]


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
    """The fork adds perception and nothing else: ~210 changed lines of ~980 now; a jump means unrelated drift."""
    baseline = (ROOT / "ppo_baseline.py").read_text().splitlines()
    fork = SCRIPT.read_text().splitlines()
    changed = [
        line
        for line in difflib.unified_diff(baseline, fork, lineterm="", n=0)
        if line[:1] in "+-" and not line.startswith(("+++", "---"))
    ]
    assert len(changed) < 240, f"{len(changed)} changed lines"
