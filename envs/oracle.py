"""The ceiling: a scripted expert for ThorPickupEnv that reads privileged simulator state (the map, every object).

It plans a shortest action sequence (breadth-first over reachable cell x heading x horizon) to a pose from which
PickupObject takes the target: the target visible, within reach, and the nearest visible pickupable object (the
env's PickupObject takes the nearest). Where clutter makes no such pose exist, it walks to a pose that sees the
target, picks up the nearer object, turns around, drops it behind, turns back, and plans again.
results/tools/reference_policies.py runs it (and a random policy) on the agents' evaluation episodes.
"""

from __future__ import annotations

from envs.thor import ACTIONS, HORIZONS, grid_cell

ACTION_INDEX = {name: i for i, name in enumerate(ACTIONS)}
HEADING_STEP = {0: (0, 1), 90: (1, 0), 180: (0, -1), 270: (-1, 0)}  # MoveAhead's grid step per heading (degrees)
CLEAR_CLUTTER = ["RotateRight", "RotateRight", "DropHandObject", "RotateRight", "RotateRight"]
MAX_PLANS = 6  # plans per episode: one, plus one after each clutter object cleared


def pose_key(pose: dict, grid_size: float) -> tuple:
    return (*grid_cell(pose, grid_size), int(round(pose["rotation"])) % 360, int(round(pose["horizon"])))


def goal_poses(env, require_nearest: bool = True) -> set:
    """(x, z, heading, horizon) poses from which the target is interactable, and, with require_nearest, also the
    nearest visible pickupable object. Each candidate pose is rendered (a teleport), then the agent goes back."""
    controller, meta = env.controller, env.event.metadata
    agent, grid = meta["agent"], env.grid_size
    goals = set()
    for obj in meta["objects"]:
        if obj["objectType"] != env.target_type or obj["isPickedUp"]:
            continue
        event = controller.step(
            action="GetInteractablePoses", objectId=obj["objectId"], horizons=list(HORIZONS), standings=[True]
        )
        for p in event.metadata["actionReturn"] or []:
            if not require_nearest:
                goals.add(pose_key(p, grid))
                continue
            seen = controller.step(
                action="TeleportFull",
                x=p["x"],
                y=p["y"],
                z=p["z"],
                horizon=p["horizon"],
                rotation=dict(x=0, y=p["rotation"], z=0),
                standing=True,
            ).metadata["objects"]
            visible = [o for o in seen if o["visible"] and o["pickupable"] and not o["isPickedUp"]]
            if visible and min(visible, key=lambda o: o["distance"])["objectType"] == env.target_type:
                goals.add(pose_key(p, grid))
    back = controller.step(
        action="TeleportFull",
        **agent["position"],
        rotation=agent["rotation"],
        horizon=agent["cameraHorizon"],
        standing=True,
    )
    env.event = back  # the env reads its next action's preconditions from this event: the agent where it was
    return goals


def shortest_plan(cells: set, start: tuple, goals: set) -> list[str] | None:
    """Breadth-first search over (x, z, heading, horizon); the action names from start to the nearest goal pose."""
    parent, queue = {start: None}, [start]
    for state in queue:
        if state in goals:
            plan = []
            while parent[state] is not None:
                state, action = parent[state]
                plan.append(action)
            return plan[::-1]
        x, z, heading, horizon = state
        dx, dz = HEADING_STEP[heading]
        nexts = {
            "RotateLeft": (x, z, (heading - 90) % 360, horizon),
            "RotateRight": (x, z, (heading + 90) % 360, horizon),
            "LookUp": (x, z, heading, max(horizon - 30, HORIZONS[0])),
            "LookDown": (x, z, heading, min(horizon + 30, HORIZONS[-1])),
            "MoveAhead": (x + dx, z + dz, heading, horizon),
        }
        for action, n in nexts.items():
            if n[:2] in cells and n not in parent:
                parent[n] = (state, action)
                queue.append(n)
    return None


def plan_pickup(env) -> tuple[list[str], bool]:
    """(actions ending in PickupObject, whether that pickup takes the target); ([], False) when the target is out
    of reach from everywhere."""
    agent = env.event.metadata["agent"]
    start = pose_key(
        dict(agent["position"], rotation=agent["rotation"]["y"], horizon=agent["cameraHorizon"]), env.grid_size
    )
    for require_nearest in (True, False):
        plan = shortest_plan(env.cells, start, goal_poses(env, require_nearest))
        if plan is not None:
            return plan + ["PickupObject"], require_nearest
    return [], False


def oracle_actions(env):
    """Yield the oracle's action indices for the episode env is in; it replans after each clutter object cleared.
    Stops yielding when it has no plan left (the caller ends the episode as it likes)."""
    for _ in range(MAX_PLANS):
        plan, takes_target = plan_pickup(env)
        if not plan:
            return
        yield from (ACTION_INDEX[a] for a in plan)
        if takes_target:
            return
        held = env.event.metadata["inventoryObjects"]
        if held and held[0]["objectType"] != env.target_type:
            yield from (ACTION_INDEX[a] for a in CLEAR_CLUTTER)
