# Tests of results/tools/normalized.py: success normalized per kitchen (0 = random, 100 = oracle), on hand-made cases.
import numpy as np
import pytest

from results.tools import tables
from results.tools.aggregate import group_runs
from results.tools.normalized import normalize, normalized_comparison, normalized_text, verdict
from results.tools.statistics import score_matrix

# an easy kitchen (random 50 %, oracle 100 %) and a hard one (random 0 %, oracle 20 %)
RANDOM, ORACLE = np.array([50.0, 0.0]), np.array([100.0, 20.0])
# X masters the easy kitchen and fails the hard one; Y is fair on the easy one and near the ceiling of the hard one
X = np.array([[95.0, 2.0]] * 4)  # normalized: 90, 10
Y = np.array([[75.0, 16.0]] * 4)  # normalized: 50, 80


def test_normalize_is_zero_at_random_and_100_at_the_oracle():
    assert normalize(np.stack([RANDOM, ORACLE, [75.0, 5.0]]), RANDOM, ORACLE).tolist() == [
        [0.0, 0.0],
        [100.0, 100.0],
        [50.0, 25.0],
    ]
    with pytest.raises(ValueError, match="oracle must beat random"):
        normalize(X, RANDOM, np.array([100.0, 0.0]))


def test_the_pooled_iqm_misleads_where_kitchens_differ_and_the_normalized_mean_does_not():
    """Raw and pooled, X looks ahead: the IQM of the 8 raw scores keeps 2, 2, 95, 95 for X (48.5) and 16, 16, 75, 75
    for Y (45.5). Per kitchen, Y reaches 50 % and 80 % of the way from chance to the ceiling, X 90 % and 10 %: Y is
    ahead by 15 points, and the kitchens disagree (+40 and -70)."""
    from rliable import metrics

    assert metrics.aggregate_iqm(X) == pytest.approx(48.5) and metrics.aggregate_iqm(Y) == pytest.approx(45.5)
    c = normalized_comparison(normalize(X, RANDOM, ORACLE), normalize(Y, RANDOM, ORACLE), reps=200)
    # the seeds are equal within a kitchen, so every bootstrap resample gives the point: exact intervals
    assert c["x_mean"] == pytest.approx((50.0, 50.0, 50.0)) and c["y_mean"] == pytest.approx((65.0, 65.0, 65.0))
    assert c["mean_diff"] == pytest.approx((-15.0, -15.0, -15.0))
    assert [d[0] for d in c["per_scene"]] == pytest.approx([40.0, -70.0])
    assert c["p"][0] == pytest.approx(0.5)  # one kitchen each way
    text = verdict("X", "Y", c, ["FloorPlanA", "FloorPlanB"])
    assert "-15.0 [-15.0, -15.0]" in text and "X is behind" in text
    assert "ahead on FloorPlanA, behind on FloorPlanB" in text


def run(exp_name, scene, seed, success, cpu="AMD EPYC", precision="fp32"):
    return dict(exp_name=exp_name, scene=scene, seed=seed, success_rate=success, cpu=cpu, precision=precision,
                backend="minithor", final=True, global_step=1000)  # fmt: skip


def study(cpu_of_y="AMD EPYC"):
    runs = [run(ref, s, 0, v) for ref, values in (("random", RANDOM), ("oracle", ORACLE))
            for s, v in zip(("FloorPlanA", "FloorPlanB"), values)]  # fmt: skip
    for seed in range(4):
        runs += [run("ppo_perception", s, seed, v) for s, v in zip(("FloorPlanA", "FloorPlanB"), X[seed])]
        runs += [run("ppo_baseline", s, seed, v, cpu_of_y) for s, v in zip(("FloorPlanA", "FloorPlanB"), Y[seed])]
    return group_runs(runs)


def test_the_study_section_normalizes_with_each_kitchens_references():
    groups = study()
    assert score_matrix(groups["ppo_perception"], ["FloorPlanA", "FloorPlanB"]).tolist() == X.tolist()
    text = normalized_text(groups, reps=200)
    assert "**ppo_perception vs ppo_baseline**: normalized mean difference -15.0 [-15.0, -15.0]" in text
    assert "| FloorPlanB | 0.0 | 20.0 | -70.0 [-70.0, -70.0] |" in text


def test_runs_of_two_cpus_are_not_pooled():
    text = normalized_text(study(cpu_of_y="Intel Xeon"), reps=200)
    assert "not pooled" in text and "AMD EPYC, fp32; Intel Xeon, fp32" in text and "difference" not in text


def test_a_run_resumed_on_another_cpu_is_not_pooled():
    """eval.json names the CPU it ended on; trained_on, every machine it trained on: one resume elsewhere is a mix."""
    groups = study()
    moved = groups["ppo_baseline"][0]
    moved["trained_on"] = [dict(from_step=0, cpu="Intel Xeon", precision="bf16"), dict(from_step=500, cpu="AMD EPYC",
                                                                                       precision="fp32")]  # fmt: skip
    text = normalized_text(groups, reps=200)
    assert "not pooled" in text and "AMD EPYC, fp32; Intel Xeon, bf16" in text and "difference" not in text
    assert tables.cpu_cell(moved) == "AMD EPYC; trained on Intel Xeon then AMD EPYC"
    assert tables.cpu_cell(dict(moved, trained_on=moved["trained_on"][1:])) == "AMD EPYC"
    assert "difference" in normalized_text(study(), reps=200)  # one machine throughout: compared
