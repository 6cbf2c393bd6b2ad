"""How an episode of the pickup task is drawn (AllenAct's task-sampler split; envs/thor.py steps it): the task
version, which object layouts a split may use, the start cells that keep the target out of reach, and how the
reward's c charges PickupObject and DropHandObject (the pickup rule).

Task versions: envs/tasks.py says what each one fixes; the per-task dicts below are views of its table.

Layouts: a kitchen has LAYOUT_SETS real object placements (ALFRED's pose sets), and InitialRandomSpawn's
`randomSeed` picks one in MiniThor (seed mod LAYOUT_SETS). A split draws seeds whose residue lies in its range, so
on real AI2-THOR, where each seed makes its own layout, the training and evaluation seeds are disjoint as well.

Pickup rules (issue 35): the paper's reward r = alpha * delta_d + beta * success - gamma_c * c counts in c "collisions
or invalid actions", which leaves open whether a pickup that takes another object than the target is invalid. Each
rule (PICKUP_RULES) is computed from AI2-THOR's own answers only (lastActionSuccess and the held object's objectType),
so both backends charge alike. A PickupObject with a full hand fails, as in AI2-THOR (drop first): a failed pickup.
"""

from __future__ import annotations

from envs.tasks import DEFAULT_TASK, TASKS  # noqa: F401  (episodes.DEFAULT_TASK: the default task)

LAYOUT_SETS = 25  # ALFRED's pose sets per kitchen (envs/scenes/*/object-poses.json)
# pose sets per split: evaluation (and the detector's test frames) use layouts that training never sees
LAYOUT_SPLITS = {"train": range(0, 20), "eval": range(20, 25), "all": range(0, LAYOUT_SETS)}
DEFAULT_LAYOUTS = {name: task.layouts for name, task in TASKS.items()}
EVAL_LAYOUTS = {
    name: task.eval_layouts for name, task in TASKS.items()
}  # the agents' evaluation, random's, the oracle's
DEFAULT_MIN_START_STEPS = {name: task.min_start_steps for name, task in TASKS.items()}  # results/minithor_v2
RENDER_SIZES = {name: task.render_size for name, task in TASKS.items()}  # v2's: results/render_size_v2
RENDER_SIZE_RANGE = (64, 1024)  # at least the policy's 64 x 64 input; at most what a step can afford
SEED_RANGE = 2**31 - 1  # InitialRandomSpawn seeds are 31-bit, as v1 drew them

PICKUP_RULES = {
    "lenient": "c = 1 for a failed action, 0 otherwise; a wrong pickup costs nothing (v1's and v2's rule)",
    "wrong-invalid": "as lenient, and a pickup that takes a non-target object is an invalid action too (c = 1)",
    "interaction-x10": "a failed or wrong pickup and a failed DropHandObject: c = 10; other failed actions: c = 1",
    "interaction-x50": "a failed or wrong pickup and a failed DropHandObject: c = 50; other failed actions: c = 1",
}
DEFAULT_PICKUP_RULE = {name: task.pickup_rule for name, task in TASKS.items()}  # v2's: results/pickup_rule_v2
INTERACTIONS = ("PickupObject", "DropHandObject")
FAILED_ACTION_COST = 1.0  # c of a failed action under every rule (a blocked move, a look past its limit, ...)
X10_COST, X50_COST = 10.0, 50.0  # the interaction-x10 and interaction-x50 rules' weights
# per rule: (c of a failed PickupObject or DropHandObject, c of a pickup that took another object than the target)
INTERACTION_COSTS = {
    "lenient": (FAILED_ACTION_COST, 0.0),
    "wrong-invalid": (FAILED_ACTION_COST, FAILED_ACTION_COST),
    "interaction-x10": (X10_COST, X10_COST),
    "interaction-x50": (X50_COST, X50_COST),
}


def same_share(pixels_at_128: float, height: int, width: int) -> float:
    """A pixel count set for 128 x 128 frames as the same share of a height x width frame (25 px at 128: 100 at 256),
    so that a size threshold means the same object at every render size."""
    return pixels_at_128 * height * width / 128**2


def check_render_size(size: int) -> None:
    """Raise ValueError when a render size is outside RENDER_SIZE_RANGE."""
    lo, hi = RENDER_SIZE_RANGE
    if not lo <= size <= hi:
        raise ValueError(f"render size {size} is outside [{lo}, {hi}] pixels; e.g. {RENDER_SIZES['v2']} (v2's)")


def check_task(task: str, layouts: str | None, min_start_steps: int | None, pickup_rule: str | None = None) -> None:
    """Raise ValueError naming the valid values when one of the episode options is not one."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid tasks: {', '.join(TASKS)}")
    if pickup_rule is not None and pickup_rule not in PICKUP_RULES:
        raise ValueError(f"unknown pickup rule {pickup_rule!r}; valid pickup rules: {', '.join(PICKUP_RULES)}")
    if layouts is not None and layouts not in LAYOUT_SPLITS:
        raise ValueError(f"unknown layouts {layouts!r}; valid layouts: {', '.join(LAYOUT_SPLITS)}")
    if min_start_steps is not None and min_start_steps < 0:
        raise ValueError(f"min_start_steps must be >= 0, got {min_start_steps}")


def action_cost(rule: str, action_name: str, failed: bool, wrong_pickup: bool) -> float:
    """The reward's c for one step under `rule` (PICKUP_RULES). failed: the action failed (AI2-THOR's
    lastActionSuccess false, or refused before the simulator: a full hand, nothing to pick, a look past its limit);
    wrong_pickup: a PickupObject that succeeded and put another object type than the target in the hand."""
    failed_interaction_cost, wrong_pickup_cost = INTERACTION_COSTS[rule]
    if wrong_pickup:
        return wrong_pickup_cost
    if not failed:
        return 0.0
    return failed_interaction_cost if action_name in INTERACTIONS else FAILED_ACTION_COST


def spawn_seed(layouts: str, rng) -> int:
    """InitialRandomSpawn's randomSeed for one episode. "all" draws any seed (as v1 did, the same draw); a split
    draws a pose set of its range and a seed that picks it (seed mod LAYOUT_SETS)."""
    if layouts == "all":
        return int(rng.integers(SEED_RANGE))
    pose_sets = LAYOUT_SPLITS[layouts]
    pose_set = pose_sets[int(rng.integers(len(pose_sets)))]
    return LAYOUT_SETS * int(rng.integers(SEED_RANGE // LAYOUT_SETS)) + pose_set


def far_enough(steps_to_goal: dict, min_start_steps: int) -> list:
    """The reachable cells (sorted) at least min_start_steps grid steps from the nearest pick-up cell."""
    return sorted(cell for cell, steps in steps_to_goal.items() if steps >= min_start_steps)


def start_cells(steps_to_goal: dict, min_start_steps: int) -> list:
    """Where an episode may start: the cells far_enough from the target, or, where the kitchen has none (a small
    one), its farthest cells; with min_start_steps 0, every cell that can reach the target (v1)."""
    cells = far_enough(steps_to_goal, min_start_steps)
    if cells:
        return cells
    farthest = max(steps_to_goal.values())
    return far_enough(steps_to_goal, farthest)
