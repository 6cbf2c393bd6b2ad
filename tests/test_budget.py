"""The budget rule (results/tools/budget.py): its band and windows by hand, and the decision on synthetic curves."""

import json
import math

import pytest

from results.tools import budget

BUDGET = 1_000_000


def run(tmp_path, agent, seed, success_at, final_episodes=100):
    """A finished run whose evaluations every 25k steps (the last, at the budget, the final one) score success_at(step)."""
    folder = tmp_path / f"{agent}_{seed}"
    folder.mkdir()
    steps = range(25_000, BUDGET + 1, 25_000)
    rows = ["tag,step,value"] + [f"eval/success_rate,{s},{success_at(s)}" for s in steps]
    (folder / "curves.csv").write_text("\n".join(rows) + "\n")
    return dict(exp_name=agent, seed=seed, global_step=BUDGET, final=True, episodes=final_episodes,
                curves_path=str(folder / "curves.csv"))  # fmt: skip


def test_band_by_hand():
    # 3 * sqrt(0.5 * 0.5 * (1/100 + 1/100)) = 0.2121320
    assert budget.band(50.0, 100, 100) == pytest.approx(21.21320, abs=1e-4)
    # a level of 0 %: the rate is kept half an episode (of the smaller count) from 0: p = 0.005
    assert budget.band(0.0, 100, 100) == pytest.approx(100 * 3 * math.sqrt(0.005 * 0.995 * 0.02), abs=1e-9)
    assert budget.band(100.0, 100, 100) == pytest.approx(budget.band(0.0, 100, 100), rel=1e-12)


def test_pooled_weights_by_episodes():
    assert budget.pooled([(1, 0.0, 20), (2, 50.0, 20), (3, 40.0, 100)]) == (pytest.approx(5000 / 140), 140)


def test_the_final_evaluation_counts_its_own_episodes(tmp_path):
    points = budget.evaluations(run(tmp_path, "ppo_baseline", 1, lambda s: 10))
    assert points[0] == (25_000, 10.0, 20) and points[-1] == (BUDGET, 10.0, 100) and len(points) == 40


def test_a_step_up_at_500k_is_level_from_475k_by_hand(tmp_path):
    """0 % before 500k, 50 % from it: the level is 50 % (800k-975k periodic, the final at 1M); the window from 450k
    (0, 0, 50, 50: 25 %) lies 25 points off, more than its band, 3 * sqrt(.25 * (1/260 + 1/80)) = 19.18 points; the
    one from 475k (0, 50, 50, 50: 37.5 %) lies 12.5 off, inside it, and so does every later one."""
    lv = budget.level_of("ppo_perception", [run(tmp_path, "ppo_perception", 1, lambda s: 0 if s < 500_000 else 50)],
                         BUDGET)  # fmt: skip
    assert lv.level == 50.0 and lv.level_from == 475_000
    by_start = {w[0]: w for w in lv.windows}
    assert by_start[450_000][1:] == (25.0, pytest.approx(19.18, abs=0.01), False)
    assert by_start[475_000][1] == 37.5 and by_start[475_000][3]


def test_a_curve_still_rising_is_not_level_and_b_is_the_budget(tmp_path):
    runs = [run(tmp_path, "ppo_baseline", 1, lambda s: 30), run(tmp_path, "ppo_perception", 1, lambda s: s / 10_000)]
    decision = budget.decide(runs, BUDGET, seeds=1)
    assert decision["agents"]["ppo_baseline"]["level_from"] == budget.MIN_STEPS  # flat: the floor
    assert decision["agents"]["ppo_perception"]["level_from"] is None
    assert decision["steps"] == BUDGET and "ppo_perception not level" in decision["why"]


def test_b_is_the_later_agent_and_waits_for_every_seed(tmp_path):
    runs = [run(tmp_path, "ppo_baseline", 1, lambda s: 30),
            run(tmp_path, "ppo_perception", 1, lambda s: 0 if s < 500_000 else 50)]  # fmt: skip
    assert budget.decide(runs, BUDGET, seeds=1)["steps"] == 475_000
    undecided = budget.decide(runs, BUDGET, seeds=2)
    assert undecided["steps"] is None and "ppo_baseline: 1 of 2 finished runs" in undecided["why"]
    unfinished = dict(runs[0], final=False)
    assert "ppo_baseline: 0 of 1" in budget.decide([unfinished, runs[1]], BUDGET, seeds=1)["why"]


def test_write_refuses_an_undecided_budget_and_writes_a_decided_one(tmp_path, monkeypatch):
    study = tmp_path / "study"
    (study / "data").mkdir(parents=True)
    runs = [run(tmp_path, "ppo_baseline", 1, lambda s: 30)]
    monkeypatch.setattr(budget, "load", lambda data_dir: runs)
    with pytest.raises(SystemExit, match="not decided yet"):
        budget.main([str(study), "--seeds", "1", "--write"])
    runs.append(run(tmp_path, "ppo_perception", 1, lambda s: 0 if s < 500_000 else 50))
    budget.main([str(study), "--seeds", "1", "--write"])
    written = json.loads((study / "budget.json").read_text())
    assert written["steps"] == 475_000 and written["generalization_steps"] == BUDGET
    assert (study / "budget.png").is_file()
