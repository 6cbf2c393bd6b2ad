"""envs/tasks.py, the one table of what a task version fixes: every row names valid layouts, a pickup rule, a MiniThor
look, a render size in range and committed weights, and the modules that take per-task defaults read this table."""

from pathlib import Path

import pytest

import run_utils
from envs import episodes, minithor, tasks, thor
from perception import encoding, weights


@pytest.mark.parametrize("name", sorted(tasks.TASKS))
def test_every_task_version_names_valid_settings(name):
    task = tasks.TASKS[name]
    assert {task.layouts, task.eval_layouts} <= set(episodes.LAYOUT_SPLITS)
    assert task.pickup_rule in episodes.PICKUP_RULES and task.look in minithor.VERSIONS
    episodes.check_render_size(task.render_size)
    assert task.encoding in encoding.ENCODINGS and task.policy_input_size >= run_utils.MIN_POLICY_INPUT_SIZE
    for path in weights.TASK_WEIGHTS[name]:
        assert Path(path).is_file(), f"{path}: the committed weights of task {name} are missing"


def test_the_defaults_come_from_the_table():
    v2 = tasks.TASKS["v2"]
    assert tasks.DEFAULT_TASK == "v2" and episodes.RENDER_SIZES["v2"] == v2.render_size == 256
    assert episodes.DEFAULT_PICKUP_RULE["v2"] == v2.pickup_rule and episodes.EVAL_LAYOUTS["v2"] == v2.eval_layouts
    assert Path(weights.DEFAULT_YOLO_WEIGHTS).name == v2.detector
    env = thor.ThorPickupEnv(scene="FloorPlan1", backend="minithor")  # no task named: the default one
    try:
        assert (env.task, env.width, env.pickup_rule, env.min_start_steps) == ("v2", 256, v2.pickup_rule, 4)
    finally:
        env.close()


@pytest.mark.parametrize("task", ["v1", "v2"])
def test_the_scripts_take_the_tasks_encoding_and_input_size(task, monkeypatch):
    """No --encoding or --policy-input-size given: parse_args fills in the task's (so the hyperparameters, the
    checkpoint and eval.json say them); given, the flag wins."""
    import importlib
    import sys

    for script in ("ppo_baseline", "ppo_perception"):
        module = importlib.import_module(script)
        monkeypatch.setattr(sys, "argv", [f"{script}.py", "--task", task, "--backend", "minithor"])
        args, _ = run_utils.parse_args(module.Args, script)
        assert args.policy_input_size == tasks.TASKS[task].policy_input_size
        assert getattr(args, "encoding", tasks.TASKS[task].encoding) == tasks.TASKS[task].encoding
        flags = ["--policy-input-size", "96"] + (["--encoding", "vocabulary"] if script == "ppo_perception" else [])
        monkeypatch.setattr(sys, "argv", [f"{script}.py", "--task", task, "--backend", "minithor", *flags])
        args, _ = run_utils.parse_args(module.Args, script)
        assert args.policy_input_size == 96 and getattr(args, "encoding", "vocabulary") == "vocabulary"
