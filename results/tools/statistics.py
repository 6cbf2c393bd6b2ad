"""The statistics of the studies' tables: mean and std over seeds, the (seeds x kitchens) score matrix, rliable's
interval estimates (95 % stratified bootstrap), probabilities of improvement and IQM differences, and which agents
are compared with which. results/tools/aggregate.py writes the tables from them, results/tools/normalized.py the
per-kitchen normalized scores."""

from __future__ import annotations

import collections
import math
import warnings

import numpy as np

from results.tools.study import is_perception

REFERENCES = ("random", "oracle")


# results/tools/reference_policies.py: chance and the ceiling on the agents' episodes (no training, no curves)


def mean_std(values) -> tuple[float, float, int]:
    """Mean and sample standard deviation of the finite values (std is nan with fewer than two). The mean is rounded
    to 9 decimals, so that one value reached by two summation orders (59.4499999 over runs, 59.4500001 over seeds)
    prints the same in every table."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, 0
    return round(float(v.mean()), 9), float(v.std(ddof=1)) if len(v) > 1 else math.nan, len(v)


def fmt(mean: float, std: float, digits: int = 1) -> str:
    if math.isnan(mean):
        return "–"
    return f"{mean:.{digits}f}" if math.isnan(std) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def score_matrix(runs: list[dict], scenes: list[str], key: str = "success_rate") -> np.ndarray:
    """(seeds, scenes) values of one eval.json metric, for the seeds that ran every one of the scenes (rliable's
    layout); success rates and efficiencies stay in %, as in the tables."""
    by_seed = collections.defaultdict(dict)
    for r in runs:
        value = r.get(key)
        by_seed[r["seed"]][r["scene"]] = math.nan if value is None else float(value)
    rows = [[s[scene] for scene in scenes] for _, s in sorted(by_seed.items()) if all(sc in s for sc in scenes)]
    return np.asarray(rows, dtype=float).reshape(-1, len(scenes))


# attempts per episode: fewer is better, so improvement is P(X < Y), i.e. of the negated scores
LOWER_IS_BETTER = {"interaction_efficiency"}


def _rliable():
    # rliable hands its RandomState to arch, which warns that it will want a Generator: not ours to act on
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    try:
        from rliable import library as rly
        from rliable import metrics
    except ImportError as e:  # rliable pulls in arch, which needs pandas < 3 (requirements.txt pins it)
        raise RuntimeError(f"rliable does not import ({e}); pip install -r requirements.txt") from e
    return rly, metrics


def interval_estimates(score_dict: dict, func, reps: int, seed: int):
    """rliable's get_interval_estimates, reproducible: its stratified bootstraps draw their indices from numpy's
    global RNG (np.random.choice), not from the random_state they are given, so that RNG is seeded here (and put
    back after)."""
    rly, _ = _rliable()
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        return rly.get_interval_estimates(score_dict, func, reps=reps, random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(state)


def fmt_interval(point: float, low: float, high: float, digits: int = 1, sign: str = "") -> str:
    point, low, high = (round(float(v), 9) for v in (point, low, high))  # as mean_std: one value prints one way
    return f"{point:{sign}.{digits}f} [{low:{sign}.{digits}f}, {high:{sign}.{digits}f}]"


def improvement(x: np.ndarray, y: np.ndarray, key: str, reps: int, seed: int = 0):
    """rliable's probability that X improves on Y (per scene, averaged), its 95 % interval: (point, low, high)."""
    _, metrics = _rliable()
    if key in LOWER_IS_BETTER:
        x, y = -x, -y
    p, ci = interval_estimates({"p": (x, y)}, metrics.probability_of_improvement, reps, seed)
    return float(p["p"]), float(ci["p"][0][0]), float(ci["p"][1][0])


def iqm_difference(x: np.ndarray, y: np.ndarray, reps: int, seed: int = 0):
    """IQM(X) - IQM(Y) and its 95 % stratified-bootstrap interval (X and Y resampled independently, within each
    scene): (point, low, high)."""
    _, metrics = _rliable()

    def diff(a, b):
        return np.array([metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)])

    d, ci = interval_estimates({"d": (x, y)}, diff, reps, seed)
    return float(d["d"][0]), float(ci["d"][0][0]), float(ci["d"][1][0])


def is_other_agent(name: str) -> bool:
    """A learner that is neither a perception agent nor the baseline or a variant of it (e.g. a fork ppo_lstm)."""
    return name not in REFERENCES and not is_perception(name) and not name.startswith("ppo_baseline")


def base_of(name: str, groups) -> str | None:
    """The group a variant modifies: the longest other group name that `name` extends at a flag boundary
    ("ppo_perception__detections_gt_masks_gt_prev-action" -> "ppo_perception__detections_gt_masks_gt" where it ran,
    else "ppo_perception"); None for an agent that extends none."""
    bases = [g for g in groups if g != name and g not in REFERENCES and name.startswith(g + "_")]
    return max(bases, key=len, default=None)


def comparison_pairs(groups: dict) -> list[tuple[str, str]]:
    """The comparisons the tables answer: perception vs the baseline, also where both ran the same variant
    ("ppo_perception_400k" vs "ppo_baseline_400k", "ppo_perception__prev-action" vs "ppo_baseline__prev-action"),
    then each variant vs the group it modifies (base_of: a perception ablation vs the default perception agent, a
    variant of an ablation vs that ablation, a baseline variant vs the baseline), then any other agent (a fork such as
    ppo_lstm) vs the baseline."""
    agent, baseline = "ppo_perception", "ppo_baseline"
    variants = [""] + sorted(a[len(agent) :] for a in groups if a.startswith(agent + "_"))
    pairs = [(agent + v, baseline + v) for v in variants if agent + v in groups and baseline + v in groups]
    pairs += [(a, base_of(a, groups)) for a in sorted(groups) if base_of(a, groups)]
    if baseline in groups:  # a fork of neither script is compared with the baseline, as perception is
        pairs += [(a, baseline) for a in sorted(groups) if is_other_agent(a) and not base_of(a, groups)]
    return pairs


def compare(groups: dict, x_name: str, y_name: str, reps: int = 2000, seed: int = 0, scenes=None) -> dict | None:
    """Success of x_name against y_name on the scenes both ran (or those of `scenes`), for the seeds that ran all of
    them."""
    both = {r["scene"] for r in groups[x_name]} & {r["scene"] for r in groups[y_name]}
    scenes = sorted(both if scenes is None else both & set(scenes))
    x, y = score_matrix(groups[x_name], scenes), score_matrix(groups[y_name], scenes)
    if not scenes or not len(x) or not len(y):
        return None
    d = iqm_difference(x, y, reps, seed)
    return dict(scenes=scenes, seeds=(len(x), len(y)), diff=d, p=improvement(x, y, "success_rate", reps, seed),
                excludes_zero=d[1] > 0 or d[2] < 0)  # fmt: skip
