"""results/tools/reference_policies.py and envs/oracle.py: the metrics of chance and the ceiling, checked by hand."""

import glob
import json
import math
from pathlib import Path

import numpy as np
import pytest

import run_utils
from envs.oracle import ACTION_INDEX, plan_pickup, shortest_plan
from envs.thor import ACTIONS, ThorPickupEnv
from results.tools import reference_policies as rp

from test_ppo_baseline import check_per_episode

ROOT = Path(__file__).resolve().parents[1]

EVAL_KEYS = {"success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency", "episodes",
             "global_step", "scene", "backend", "seed", "exp_name", "final", "pickup_rule", "interaction_attempts",
             "wrong_pickups", "invalid_cost"}  # fmt: skip


def test_the_reward_is_the_scripts_default_reward(ppo):
    """The references' return is the scripts' default reward, not a copy that could drift from it."""
    args = ppo.Args()
    assert (rp.ALPHA, rp.BETA, rp.GAMMA_C) == (args.alpha, args.beta, args.gamma_c)
    info = dict(delta_d=0.25, success=True, c=3.0)
    assert rp.step_reward(info) == pytest.approx(float(ppo.compute_reward(info, args.alpha, args.beta, args.gamma_c)))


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
    """Two FloorPlan2 evaluation episodes of v1 (reset seeds 10**6, 10**6 + 1: a Bread 1.0 m away, a Pan at the start
    pose, which v2 no longer draws). The oracle wins both, in 5 and 3 steps, with returns 1.0 + 10 and 0 + 10; the summary is the episodes'
    mean, as a run's eval.json is."""
    rp.main(
        [
            "--policies",
            "random",
            "oracle",
            "--scenes",
            "FloorPlan2",
            "--episodes",
            "2",
            "--runs-dir",
            str(tmp_path),
            "--task",
            "v1",
        ]  # fmt: skip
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
        episodes = m["per_episode"]
        assert [ep["reset_seed"] for ep in episodes] == [10**6, 10**6 + 1]
        assert [(ep["target_type"], ep["optimal_path_length"]) for ep in episodes] == [("Bread", 1.0), ("Pan", 0.0)]
        assert m["success_rate"] == 50.0 * sum(ep["success"] for ep in episodes)
        assert m["avg_cumulative_reward"] == pytest.approx(sum(ep["episode_return"] for ep in episodes) / 2)
    oracle = json.loads(written[0].read_text())
    assert oracle["success_rate"] == 100.0 and oracle["avg_cumulative_reward"] == pytest.approx(10.5)
    assert [(ep["length"], ep["episode_return"]) for ep in oracle["per_episode"]] == [(5, 11.0), (3, 10.0)]
    assert "oracle FloorPlan2: success" in capsys.readouterr().out
    assert {json.loads(path.read_text())["pickup_rule"] for path in written} == {"lenient"}  # v1's


def test_a_pickup_rule_changes_what_random_pays_not_what_it_does(tmp_path):
    """random, seed 0, on the same two v1 evaluation episodes of FloorPlan2 under lenient and interaction-x10: the same
    steps, failed actions and wrong pickups, each run named by its rule; the returns differ by gamma_c times the
    difference in c, and under interaction-x10 c is the failed actions plus 9 per failed interaction and 10 per wrong
    pickup."""
    runs = {}
    for rule in ("lenient", "interaction-x10"):
        rp.main(["--policies", "random", "--scenes", "FloorPlan2", "--episodes", "2", "--runs-dir",
                 str(tmp_path / rule), "--task", "v1", "--pickup-rule", rule])  # fmt: skip
        (path,) = (tmp_path / rule).glob("*/eval.json")
        assert path.parent.name.startswith(f"FloorPlan2__random__pickup-rule_{rule}__minithor__0__")
        runs[rule] = json.loads(path.read_text())
        assert runs[rule]["exp_name"] == f"random__pickup-rule_{rule}" and runs[rule]["pickup_rule"] == rule
    lenient, x10 = runs["lenient"]["per_episode"], runs["interaction-x10"]["per_episode"]
    same = ("length", "success", "collisions", "wrong_pickups", "interaction_attempts", "target_type")
    assert [{k: e[k] for k in same} for e in lenient] == [{k: e[k] for k in same} for e in x10]
    assert sum(e["wrong_pickups"] for e in x10) > 0  # the test sees wrong pickups
    for a, b in zip(lenient, x10):
        assert a["invalid_cost"] == a["collisions"]
        extra = b["invalid_cost"] - b["collisions"] - 10 * b["wrong_pickups"]
        assert extra >= 0 and extra % 9 == 0
        assert b["episode_return"] - a["episode_return"] == pytest.approx(
            -rp.GAMMA_C * (b["invalid_cost"] - a["invalid_cost"])
        )


class RecordingEnv:
    """A stand-in for ThorPickupEnv that records how it was built, its resets and the actions it is given; each
    episode lasts `length` steps with no reward."""

    built, resets, actions = [], [], []
    pickup_rule = "lenient"

    def __init__(self, length=1, **kwargs):
        RecordingEnv.built.append(kwargs)
        self.length, self.steps = length, 0

    def reset(self, seed=None):
        RecordingEnv.resets.append(seed)
        self.steps = 0
        return {}, {}

    def step(self, action):
        RecordingEnv.actions.append(action)
        self.steps += 1
        done = self.steps == self.length
        episode = {key: 0 for key in run_utils.EPISODE_LOG_KEYS} | dict(success=False, navigation_efficiency=math.nan)
        return {}, 0.0, False, done, dict(delta_d=0.0, success=False, collision=False, c=0.0, episode=episode)

    def close(self):
        pass


def chi_square(counts) -> float:
    """Pearson's statistic of action counts against the uniform distribution."""
    expected = sum(counts) / len(counts)
    return sum((c - expected) ** 2 / expected for c in counts)


# chi-square's 0.999 quantile with 6 degrees of freedom (7 actions): a uniform sampler exceeds it 1 time in 1000
CHI2_6_999 = 22.458


def test_random_draws_every_action_uniformly():
    """4200 actions of `random` from a fixed seed: each of the 7 actions about 600 times, the chi-square statistic
    well under its 0.999 quantile; the same test rejects a policy that draws the first action twice as often."""
    RecordingEnv.actions.clear()
    rp.play(RecordingEnv(length=4200), "random", np.random.default_rng(0))
    counts = np.bincount(RecordingEnv.actions, minlength=len(ACTIONS))
    assert len(RecordingEnv.actions) == 4200 and len(counts) == len(ACTIONS) == 7
    assert chi_square(counts) < CHI2_6_999, counts
    rng = np.random.default_rng(0)
    biased = np.bincount(rng.choice(7, size=4200, p=[2 / 8] + [1 / 8] * 6), minlength=7)
    assert chi_square(biased) > CHI2_6_999, biased


def test_oracle_succeeds_on_a_hand_checked_episode():
    """FloorPlan1, reset seed 10**6 + 2 (the agents' third evaluation episode): the target is a Bread 2.0 m (8 grid
    steps) away with nothing nearer in the way. The oracle looks up, walks 6 cells, turns left, walks 2 and picks it
    up: 11 actions, 2.0 m walked (navigation efficiency 100 %), one attempt, no collision, and the return
    alpha * 2.0 + beta = 12.0."""
    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", **rp.eval_env_kwargs("v1"))
    env.reset(seed=rp.EVAL_SEED_OFFSET + 2)
    assert env.target_type == "Bread" and env.optimal_path_length == 2.0
    plan, takes_target = plan_pickup(env)
    assert takes_target and plan == ["LookUp"] + ["MoveAhead"] * 6 + ["RotateLeft"] + ["MoveAhead"] * 2 + [
        "PickupObject"
    ]
    ep, ep_return = rp.play(env, "oracle", rng=None)
    assert ep["success"] and ep["length"] == 11 and ep["path_length"] == 2.0 and ep["navigation_efficiency"] == 100.0
    assert (ep["interaction_attempts"], ep["wrong_pickups"], ep["collisions"]) == (1, 0, 0)
    assert ep_return == pytest.approx(rp.ALPHA * 2.0 + rp.BETA)


def test_reference_policies_play_the_scripts_evaluation_episodes(ppo, monkeypatch):
    """The references build the env the scripts evaluate in (their Args' defaults: task, episode length; v2's held-out
    layouts) and reset it with the scripts' evaluation seeds 10**6 + k, so they play the agents' episodes."""
    args = ppo.Args()
    monkeypatch.setattr(rp, "ThorPickupEnv", RecordingEnv)
    RecordingEnv.built.clear()
    RecordingEnv.resets.clear()
    rp.evaluate_policy("random", "FloorPlan3", "minithor", 3, task=args.task)
    script_env = dict(max_episode_steps=args.max_episode_steps, task=args.task, layouts="eval")  # the scripts' eval_env
    assert args.task == "v2" and RecordingEnv.built == [dict(scene="FloorPlan3", backend="minithor", **script_env)]
    assert RecordingEnv.resets == [run_utils.EVAL_SEED_OFFSET + k for k in range(3)] == [10**6, 10**6 + 1, 10**6 + 2]


def test_reference_episodes_are_those_a_committed_agent_run_played():
    """The first evaluation episodes of a committed Table I baseline run (its eval.json's per_episode: reset seed,
    target, start distance) are the episodes the references' env draws today."""
    (run,) = glob.glob(str(ROOT / "results/table1_v1/data/FloorPlan1__ppo_baseline__minithor__1__*/eval.json"))
    played = json.loads(Path(run).read_text())["per_episode"][:4]
    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", **rp.eval_env_kwargs("v1"))
    for k, ep in enumerate(played):
        assert ep["reset_seed"] == rp.EVAL_SEED_OFFSET + k
        env.reset(seed=ep["reset_seed"])
        assert (env.target_type, env.optimal_path_length) == (ep["target_type"], ep["optimal_path_length"])


def test_scene_difficulty_facts_of_a_clean_and_a_cluttered_episode():
    """results/tools/scene_difficulty.py on FloorPlan1's first evaluation episodes: where the oracle's first plan takes
    the target, it walks that plan and clears nothing; where it does not, the oracle clears (a second pickup). The
    start distance counts grid steps to the nearest pose that can pick the target, so it is at most the plan's moves."""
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
