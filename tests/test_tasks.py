"""envs/tasks.py, the one table of what a task version fixes: every row names valid layouts, a pickup rule, a MiniThor
look, a render size in range and committed weights, and the modules that take per-task defaults read this table."""

from pathlib import Path

import pytest

from envs import episodes, minithor, tasks, thor
from perception import weights


@pytest.mark.parametrize("name", sorted(tasks.TASKS))
def test_every_task_version_names_valid_settings(name):
    task = tasks.TASKS[name]
    assert {task.layouts, task.eval_layouts} <= set(episodes.LAYOUT_SPLITS)
    assert task.pickup_rule in episodes.PICKUP_RULES and task.look in minithor.VERSIONS
    episodes.check_render_size(task.render_size)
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
