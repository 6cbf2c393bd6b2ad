"""results/tools/reference_policies.py and envs/oracle.py: the metrics of chance and the ceiling, checked by hand."""

import json
import math

import pytest

from envs.oracle import ACTION_INDEX, plan_pickup, shortest_plan
from envs.thor import ThorPickupEnv
from results.tools import reference_policies as rp

from test_ppo_baseline import check_per_episode

EVAL_KEYS = {"success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency", "episodes",
             "global_step", "scene", "backend", "seed", "exp_name", "final"}  # fmt: skip


def test_metrics_by_hand():
    """Efficiencies are means over the successful episodes only, as in the PPO scripts' evaluate()."""
    episodes = [
        dict(success=True, navigation_efficiency=50.0, interaction_attempts=1),
        dict(success=True, navigation_efficiency=100.0, interaction_attempts=3),
        dict(success=False, navigation_efficiency=math.nan, interaction_attempts=20),
    ]
    m = rp.metrics(episodes, [10.5, 9.0, -0.5])
    assert m == dict(
        success_rate=pytest.approx(200 / 3),
        avg_cumulative_reward=pytest.approx(19 / 3),
        navigation_efficiency=75.0,
        interaction_efficiency=2.0,
        episodes=3,
    )
    assert rp.metrics(episodes[2:], [-0.5])["navigation_efficiency"] is None


def test_shortest_plan_on_a_corridor():
    """Cells (0,0)-(2,0) facing north (heading 0 = +z): east is a right turn and two moves."""
    cells = {(0, 0), (1, 0), (2, 0)}
    assert shortest_plan(cells, (0, 0, 0, 0), {(2, 0, 90, 0)}) == ["RotateRight", "MoveAhead", "MoveAhead"]
    assert shortest_plan(cells, (0, 0, 0, 0), {(0, 0, 0, 30)}) == ["LookDown"]
    assert shortest_plan(cells, (0, 0, 0, 0), {(5, 5, 0, 0)}) is None


def test_oracle_episode_by_hand():
    """A clutter-free evaluation episode: the oracle walks its plan without a blocked move and picks the target
    at once, so its return is alpha * optimal_path_length + beta exactly (it ends where the distance is 0), one
    attempt, and navigation efficiency = 100 * optimal / walked path."""
    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor")
    for k in range(10):
        env.reset(seed=rp.EVAL_SEED_OFFSET + k)
        plan, takes_target = plan_pickup(env)
        if takes_target and plan.count("MoveAhead") >= 2:
            break
    else:
        pytest.fail("no clutter-free evaluation episode among the first 10")
    ep, ep_return = rp.play(env, "oracle", rng=None)
    assert ep["success"] and ep["length"] == len(plan) and ep["collisions"] == 0 and ep["interaction_attempts"] == 1
    assert ep["path_length"] == pytest.approx(0.25 * plan.count("MoveAhead"))
    assert ep_return == pytest.approx(rp.ALPHA * ep["optimal_path_length"] + rp.BETA)
    assert ep["navigation_efficiency"] == pytest.approx(100 * ep["optimal_path_length"] / ep["path_length"])
    assert [ACTION_INDEX[a] for a in plan][-1] == ACTION_INDEX["PickupObject"]


def test_cli_writes_eval_json_like_a_run(tmp_path, capsys):
    rp.main(
        ["--policies", "random", "oracle", "--scenes", "FloorPlan2", "--episodes", "2", "--runs-dir", str(tmp_path)]
    )
    written = sorted(tmp_path.glob("*/eval.json"))
    assert [p.parent.name.split("__")[:4] for p in written] == [
        ["FloorPlan2", "oracle", "minithor", "0"],
        ["FloorPlan2", "random", "minithor", "0"],
    ]
    for path in written:
        m = json.loads(path.read_text())
        assert set(m) >= EVAL_KEYS and m["episodes"] == 2 and m["global_step"] == 0 and m["final"] is True
        check_per_episode(m)
    assert "oracle FloorPlan2: success" in capsys.readouterr().out


def test_reference_policies_play_the_scripts_evaluation_episodes(ppo):
    """The scripts keep their own copy of the offset (one file per variant): it must stay the one the references use."""
    assert ppo.EVAL_SEED_OFFSET == rp.EVAL_SEED_OFFSET == 10**6
    assert ppo.EPISODE_LOG_KEYS == rp.EPISODE_LOG_KEYS  # and each eval.json records its episodes alike


def test_scene_difficulty_facts_of_a_clean_and_a_cluttered_episode():
    """results/tools/scene_difficulty.py on FloorPlan1's first evaluation episodes: where the oracle's first plan takes the
    target, it walks that plan and clears nothing; where it does not, the oracle clears (a second pickup). The start
    distance counts grid steps to the nearest pose that can pick the target, so it is at most the plan's moves."""
    import numpy as np

    from results.tools.scene_difficulty import episode_facts

    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor")
    seen = set()
    for k in range(10):
        env.reset(seed=rp.EVAL_SEED_OFFSET + k)
        plan, takes_target = plan_pickup(env)
        facts = episode_facts(env, k, np.random.default_rng(0))
        assert facts["cleared"] == (not takes_target)
        if takes_target:
            assert facts["oracle_success"] and facts["oracle_length"] == len(plan)
            assert 0 <= facts["start_steps"] <= plan.count("MoveAhead")
        seen.add(takes_target)
        if seen == {True, False}:
            break
    else:
        pytest.fail(f"the first 10 evaluation episodes are not both clean and cluttered: {seen}")


def test_scene_difficulty_cli(capsys):
    from results.tools import scene_difficulty

    scene_difficulty.main(["--scenes", "FloorPlan2", "--episodes", "2", "--out", "-"])
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| FloorPlan2 |"))
    assert len(row.strip("|").split("|")) == 9 and "2 evaluation episodes per scene" in out
