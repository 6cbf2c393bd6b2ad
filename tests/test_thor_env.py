"""The task logic of envs/thor.py on a hand-built corridor, its MiniThor integration, and the thor backend's wiring."""

import math
import types
from pathlib import Path

import numpy as np
import pytest

from envs import episodes, thor
from envs.oracle import oracle_actions, plan_pickup
from envs.thor import ACTIONS, ThorPickupEnv

A = {name: i for i, name in enumerate(ACTIONS)}


class CorridorController:
    """A scripted stand-in: cells x = 0..4 at z = 0 (0.25 m grid), the agent always starts at cell 0 facing +x.
    A Mug is visible from cells 1-2 facing +x, an Apple from cells 3-4; the Apple can be picked from cell 3 only."""

    def __init__(self, crash_at_step=None, **settings):
        self.settings, self.crash_at_step, self.calls = settings, crash_at_step, 0
        self.x, self.rot, self.horizon, self.held = 0, 90, 0, []
        self.objects = {
            "Mug|+00.50|+00.90|+00.00": dict(objectType="Mug", cells=(1, 2)),
            "Apple|+01.00|+00.90|+00.00": dict(objectType="Apple", cells=(3, 4)),
        }
        self.last_event = self._event(True)

    def _event(self, ok, ret=None):
        objects = [
            dict(
                objectId=oid,
                objectType=o["objectType"],
                pickupable=True,
                isPickedUp=oid in self.held,
                visible=oid not in self.held and self.rot == 90 and self.x in o["cells"],
                distance=abs(float(oid.split("|")[1]) - 0.25 * self.x),
            )
            for oid, o in self.objects.items()
        ]
        meta = dict(
            lastActionSuccess=ok,
            errorMessage="" if ok else "failed",
            actionReturn=ret,
            objects=objects,
            agent=dict(
                position=dict(x=0.25 * self.x, y=0.9, z=0.0),
                rotation=dict(x=0, y=self.rot, z=0),
                cameraHorizon=self.horizon,
            ),
            inventoryObjects=[dict(objectId=h, objectType=self.objects[h]["objectType"]) for h in self.held],
        )
        frame = np.full((16, 16, 3), self.x * 50, np.uint8)
        masks = {o["objectId"]: np.eye(16, dtype=bool) for o in objects if o["visible"]}
        return types.SimpleNamespace(metadata=meta, frame=frame, instance_masks=masks)

    def step(self, action=None, **kw):
        self.calls += 1
        if self.crash_at_step is not None and self.calls == self.crash_at_step:
            raise TimeoutError("Unity stopped answering")
        ok, ret = True, None
        if action == "GetReachablePositions":
            ret = [dict(x=0.25 * i, y=0.9, z=0.0) for i in range(5)]
        elif action == "GetInteractablePoses":
            ret = (
                [dict(x=0.75, y=0.9, z=0.0, rotation=90, horizon=0, standing=True)] if "Apple" in kw["objectId"] else []
            )
        elif action == "TeleportFull":
            self.x, self.rot, self.horizon = 0, 90, kw["horizon"]
        elif action == "MoveAhead":
            nx = self.x + {90: 1, 270: -1}.get(self.rot, 0)
            ok = self.rot in (90, 270) and 0 <= nx <= 4
            self.x = nx if ok else self.x
        elif action in ("RotateLeft", "RotateRight"):
            self.rot = (self.rot + (-90 if action == "RotateLeft" else 90)) % 360
        elif action in ("LookUp", "LookDown"):
            self.horizon += -30 if action == "LookUp" else 30
        elif action == "PickupObject":
            ok = not self.held
            self.held += [kw["objectId"]] if ok else []
        elif action == "DropHandObject":
            ok, self.held = bool(self.held), []
        self.last_event = self._event(ok, ret)
        return self.last_event

    def reset(self, scene=None):
        self.held = []
        return self.last_event

    def stop(self):
        pass


@pytest.fixture
def corridor(monkeypatch):
    started = []

    def fake_start(backend, scene, width, height, ground_truth, timeout_s, task="v1"):
        crash = fake_start.crashes.pop(0) if fake_start.crashes else None
        started.append(CorridorController(crash_at_step=crash))
        return started[-1]

    fake_start.crashes = []  # the call at which each next controller dies (None: never)
    monkeypatch.setattr(thor, "start_controller", fake_start)
    return fake_start, started


def run(env, actions):
    return [env.step(A[a]) for a in actions]


def test_hand_checked_episode(corridor):
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple", "Mug"), width=16, height=16)
    obs, info = env.reset(seed=0)
    # Only the Apple has a pose it can be picked from, so it is the target whatever the seed.
    assert info["target_type"] == "Apple" and obs["target"] == 0 and env.distance_m == 0.75
    steps = run(env, ["RotateLeft", "MoveAhead", "RotateRight", "MoveAhead", "PickupObject", "PickupObject",
                      "DropHandObject", "MoveAhead", "MoveAhead", "LookUp", "LookUp", "MoveAhead",
                      "PickupObject"])  # fmt: skip
    delta_d = [s[4]["delta_d"] for s in steps]
    collision = [s[4]["collision"] for s in steps]
    assert delta_d == [0, 0, 0, 0.25, 0, 0, 0, 0.25, 0.25, 0, 0, -0.25, 0]
    # blocked move, pickup with a full hand, LookUp past -30
    assert collision == [False, True, False, False, False, True, False, False, False, False, True, False, False]
    assert [s[4]["success"] for s in steps] == [False] * 12 + [True]
    assert steps[4][4]["success"] is False  # the Mug was picked: wrong object, allowed
    assert all(not s[2] and not s[3] for s in steps[:-1]) and steps[-1][2] and not steps[-1][3]
    ep = steps[-1][4]["episode"]
    assert ep["success"] and ep["length"] == 13 and ep["interaction_attempts"] == 3 and ep["collisions"] == 3
    assert ep["wrong_pickups"] == 1  # the Mug; the full-hand pickup failed, the last one took the Apple
    assert ep["path_length"] == 1.0 and ep["optimal_path_length"] == 0.75
    assert ep["navigation_efficiency"] == 75.0  # 0.75 / 1.0 * 100
    assert ep["target_type"] == "Apple" and ep["backend"] == "minithor" and ep["restarts"] == 0


@pytest.mark.parametrize(
    "rule, wrong, failed_interaction",
    [("lenient", 0.0, 1.0), ("wrong-invalid", 1.0, 1.0), ("interaction-x10", 10.0, 10.0),
     ("interaction-x50", 50.0, 50.0)],
)  # fmt: skip
def test_action_cost_by_hand(rule, wrong, failed_interaction):
    """c of each kind of step under each rule: a success costs 0, a failed move or look 1 under every rule, a failed
    PickupObject or DropHandObject and a wrong pickup what the rule charges."""
    cost = episodes.action_cost
    assert cost(rule, "MoveAhead", False, False) == cost(rule, "PickupObject", False, False) == 0.0
    assert cost(rule, "DropHandObject", False, False) == cost(rule, "LookUp", False, False) == 0.0
    assert cost(rule, "MoveAhead", True, False) == cost(rule, "LookDown", True, False) == 1.0
    assert cost(rule, "RotateLeft", True, False) == 1.0
    assert cost(rule, "PickupObject", True, False) == cost(rule, "DropHandObject", True, False) == failed_interaction
    assert cost(rule, "PickupObject", False, True) == wrong
    assert isinstance(cost(rule, "PickupObject", False, True), float)


def test_every_pickup_rule_has_its_costs_and_every_task_a_default():
    assert set(episodes.PICKUP_RULES) == set(episodes.INTERACTION_COSTS)
    assert set(episodes.DEFAULT_PICKUP_RULE) == set(episodes.TASKS)
    assert set(episodes.DEFAULT_PICKUP_RULE.values()) <= set(episodes.PICKUP_RULES)
    assert episodes.DEFAULT_PICKUP_RULE["v1"] == "lenient"  # v1 reproduces the committed results


# the hand-checked episode with a DropHandObject first (an empty hand: it fails): per step, c under each rule
HAND_CHECKED = ["DropHandObject", "RotateLeft", "MoveAhead", "RotateRight", "MoveAhead", "PickupObject", "PickupObject",
                "DropHandObject", "MoveAhead", "MoveAhead", "LookUp", "LookUp", "MoveAhead", "PickupObject"]  # fmt: skip
COSTS = {  # failed drop, blocked move, wrong pickup (the Mug), pickup with a full hand, LookUp past -30
    "lenient": [1, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0],
    "wrong-invalid": [1, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 1, 0, 0],
    "interaction-x10": [10, 0, 1, 0, 0, 10, 10, 0, 0, 0, 0, 1, 0, 0],
    "interaction-x50": [50, 0, 1, 0, 0, 50, 50, 0, 0, 0, 0, 1, 0, 0],
}


@pytest.mark.parametrize("rule", COSTS)
def test_pickup_rules_charge_the_hand_checked_episode(corridor, rule):
    """info["c"] per step is the rule's; info["collision"] and the episode's counters are the same under every rule
    (collision: whether the action failed, which --prev-action reads), and the episode's invalid_cost sums c."""
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple", "Mug"), width=16, height=16, pickup_rule=rule)
    _, info = env.reset(seed=0)
    assert (info["c"], info["wrong_pickup"]) == (0.0, False)
    infos = [s[4] for s in run(env, HAND_CHECKED)]
    assert [i["c"] for i in infos] == COSTS[rule] and all(isinstance(i["c"], float) for i in infos)
    assert [i["wrong_pickup"] for i in infos] == [k == 5 for k in range(14)]
    assert [i["collision"] for i in infos] == [bool(c) for c in COSTS["lenient"]]
    ep = infos[-1]["episode"]
    assert ep["success"] and (ep["collisions"], ep["wrong_pickups"], ep["interaction_attempts"]) == (4, 1, 3)
    assert ep["invalid_cost"] == sum(COSTS[rule]) and ep["pickup_rule"] == rule


def test_the_pickup_rule_defaults_to_the_tasks_and_make_env_passes_it():
    for task in ("v1", "v2"):
        env = ThorPickupEnv(task=task, backend="minithor", targets=("Apple",), width=16, height=16)
        assert env.pickup_rule == episodes.DEFAULT_PICKUP_RULE[task]
    env = thor.make_env("FloorPlan1", "minithor", 0, 0, pickup_rule="interaction-x10", width=16, height=16)()
    assert (env.task, env.pickup_rule) == ("v2", "interaction-x10")


def test_a_restart_costs_nothing(corridor):
    fake_start, started = corridor
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple",), width=16, height=16,
                        pickup_rule="interaction-x50")  # fmt: skip
    env.reset(seed=0)
    started[0].crash_at_step = started[0].calls + 1
    *_, truncated, info = env.step(A["DropHandObject"])  # Unity dies in it: the episode ends, the agent pays nothing
    assert truncated and (info["c"], info["collision"], info["wrong_pickup"]) == (0.0, False, False)
    assert info["episode"]["invalid_cost"] == 0.0


def test_truncation_is_not_termination(corridor):
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple",), width=16, height=16, max_episode_steps=3)
    env.reset(seed=1)
    steps = run(env, ["RotateLeft"] * 3)
    assert [(s[2], s[3]) for s in steps] == [(False, False), (False, False), (False, True)]
    ep = steps[-1][4]["episode"]
    assert not ep["success"] and math.isnan(ep["navigation_efficiency"]) and ep["length"] == 3


def test_navigation_efficiency_cases():
    assert thor.navigation_efficiency(True, 1.0, 2.0) == 50.0
    assert thor.navigation_efficiency(True, 1.0, 0.5) == 100.0  # capped
    assert thor.navigation_efficiency(True, 0.0, 0.0) == 100.0  # started where it can pick
    assert math.isnan(thor.navigation_efficiency(False, 1.0, 1.0))


def test_geodesic_distances_go_around_walls():
    cells = {(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2)}  # a U: (0,0) to (0,2) is 6 steps round
    assert thor.geodesic_distances(cells, {(0, 2)})[(0, 0)] == 6
    assert thor.geodesic_distances(cells, {(5, 5)}) == {}


def test_simulator_crash_is_survived(corridor):
    fake_start, started = corridor
    fake_start.crashes = [None, 3, None]  # the 2nd controller dies during reset (its 3rd call)
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple",), width=16, height=16)
    env.reset(seed=0)
    started[0].crash_at_step = started[0].calls + 2
    run(env, ["RotateLeft"])
    obs, r, terminated, truncated, info = env.step(A["MoveAhead"])  # Unity dies here
    assert truncated and not terminated and info["episode"]["restarts"] == 1 and obs["rgb"].shape == (16, 16, 3)
    obs, info = env.reset()  # the next controller dies in reset too; the env starts a third one
    assert len(started) == 3 and env.restarts == 2 and info["target_type"] == "Apple"
    assert env.step(A["MoveAhead"])[4]["delta_d"] == 0.25


def test_ground_truth_in_info(corridor):
    env = ThorPickupEnv(task="v1", backend="minithor", targets=("Apple",), width=16, height=16, ground_truth=True)
    env.reset(seed=0)
    info = env.step(A["MoveAhead"])[4]
    gt = info["gt"]
    assert gt["types"] == ["Mug"] and gt["masks"].shape == (1, 16, 16)
    assert gt["boxes"].tolist() == [[0, 0, 16, 16]]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(scene="FloorPlan29"), "valid scenes: FloorPlan1, FloorPlan2, .*, FloorPlan25, all, a split"),
        (
            dict(scene="paper,FloorPlan99"),
            "unknown scene 'FloorPlan99'; valid scenes: FloorPlan1, .*train, test, paper",
        ),
        (dict(task="v3"), "valid tasks: v1, v2"),
        (dict(layouts="test"), "valid layouts: train, eval, all"),
        (dict(targets=("Unicorn",)), "valid target types: .*Apple"),
        (
            dict(pickup_rule="strict"),
            "unknown pickup rule 'strict'; valid pickup rules: lenient, wrong-invalid, interaction-x10, interaction-x50$",
        ),
        (dict(backend="unity"), "resolve_backend"),
    ],
)
def test_bad_input_names_the_valid_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ThorPickupEnv(**{"backend": "minithor", **kwargs})


def test_resolve_backend_here(capsys):
    if thor.thor_unavailable_reason() is None:
        pytest.skip("AI2-THOR can start on this machine; the no-renderer/no-build case is what this checks")
    assert thor.resolve_backend("auto") == "minithor"
    assert "backend auto -> minithor (AI2-THOR cannot start here:" in capsys.readouterr().err
    with pytest.raises(thor.BackendUnavailable, match="Use --backend minithor"):
        thor.resolve_backend("thor")
    with pytest.raises(ValueError, match="valid backends: auto, thor, minithor"):
        thor.resolve_backend("gpu")


def test_auto_picks_thor_when_it_can_start(monkeypatch, capsys):
    monkeypatch.setattr(thor, "thor_unavailable_reason", lambda: None)
    assert thor.resolve_backend("auto") == "thor" and "auto -> thor" in capsys.readouterr().err


def test_thor_backend_wiring(monkeypatch):
    import ai2thor.controller
    import ai2thor.platform
    import ai2thor.wsgi_server

    received = {}

    class Recorder:
        def __init__(self, **kwargs):
            received.update(kwargs)

    monkeypatch.setattr(ai2thor.controller, "Controller", Recorder)
    monkeypatch.setattr(thor, "thor_platform_name", lambda: "CloudRendering")
    thor.start_controller("thor", "FloorPlan2", 128, 96, ground_truth=True, timeout_s=30.0)
    assert received["platform"] is ai2thor.platform.CloudRendering  # a class: the string form crashes in 5.0.0
    assert received["server_class"] is ai2thor.wsgi_server.WsgiServer and received["server_timeout"] == 30.0
    expected = dict(
        scene="FloorPlan2",
        width=128,
        height=96,
        gridSize=0.25,
        rotateStepDegrees=90,
        visibilityDistance=1.5,
        fieldOfView=90,
        renderInstanceSegmentation=True,
    )
    assert {k: received[k] for k in expected} == expected
    ThorPickupEnv(scene="FloorPlan27", backend="thor")  # any iTHOR kitchen is valid on thor


# -- MiniThor integration: the same env code on the stand-in ----------------------------------------------------
def rollout(env, seed, n):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames, infos = [obs["rgb"]], [info]
    for _ in range(n):
        obs, _, terminated, truncated, info = env.step(int(rng.integers(len(ACTIONS))))
        frames.append(obs["rgb"])
        infos.append({k: v for k, v in info.items() if k != "gt"})
        if terminated or truncated:
            obs, info = env.reset()
    return frames, infos


@pytest.mark.parametrize("scene", ["FloorPlan1", "all"])
def test_minithor_same_seed_same_episodes(scene):
    a = ThorPickupEnv(scene=scene, backend="minithor", max_episode_steps=20)
    b = ThorPickupEnv(scene=scene, backend="minithor", max_episode_steps=20)
    fa, ia = rollout(a, 7, 60)
    fb, ib = rollout(b, 7, 60)
    assert all((x == y).all() for x, y in zip(fa, fb)) and ia == ib
    fc, ic = rollout(ThorPickupEnv(scene=scene, backend="minithor", max_episode_steps=20), 8, 60)
    assert not all((x == y).all() for x, y in zip(fa, fc))


def grid_steps(cells, start, goals):
    """Steps of the shortest 4-connected path on cells from start to any goal (the test's own BFS, by layers)."""
    frontier, seen, steps = {start}, {start}, 0
    while frontier and not frontier & goals:
        frontier = {n for x, z in frontier for n in ((x + 1, z), (x - 1, z), (x, z + 1), (x, z - 1)) if n in cells}
        frontier -= seen
        seen |= frontier
        steps += 1
    return steps if frontier else math.inf


def test_minithor_episode_contract():
    env = ThorPickupEnv(scene="FloorPlan2", backend="minithor", ground_truth=True, max_episode_steps=50)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert info["target_type"] in thor.DEFAULT_TARGETS and info["scene"] == "FloorPlan2"
    # distance_m: the grid path from the start cell to the nearest cell the target can be picked from, in metres
    start = thor.grid_cell(env.event.metadata["agent"]["position"], env.grid_size)
    goals = set()
    for o in env.event.metadata["objects"]:
        if o["pickupable"] and o["objectType"] == info["target_type"]:
            e = env.controller.step(action="GetInteractablePoses", objectId=o["objectId"], horizons=list(thor.HORIZONS))
            goals |= {thor.grid_cell(p, env.grid_size) for p in e.metadata["actionReturn"]}
    assert math.isfinite(env.distance_m) and env.distance_m >= 0
    assert env.distance_m == env.steps_to_goal[start] * env.grid_size == grid_steps(env.cells, start, goals) * 0.25
    gt = info["gt"]
    assert gt["masks"].shape[1:] == (episodes.RENDER_SIZES["v2"],) * 2 and len(gt["types"]) == len(gt["boxes"]) == len(
        gt["masks"]
    )
    for box, mask in zip(gt["boxes"], gt["masks"]):
        ys, xs = np.nonzero(mask)
        assert box.tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
    ends = 0
    for t in range(50):
        *_, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            ends += 1
            assert set(info["episode"]) >= {"success", "length", "path_length", "optimal_path_length",
                                            "navigation_efficiency", "interaction_attempts", "wrong_pickups",
                                            "collisions", "invalid_cost", "pickup_rule"}  # fmt: skip
            break
    assert ends == 1


@pytest.mark.parametrize("task", ["v1", "v2"])
def test_minithor_episodes_are_solvable_and_delta_d_adds_up(task):
    """The oracle (envs/oracle.py: walk to a pose where the target is the nearest visible object, clearing nearer
    objects where it must) succeeds in most episodes of the paper's kitchens; delta_d sums to d(0) - d(T)."""
    successes, episodes = 0, 0
    for scene in thor.SCENE_SPLITS["paper"]:
        env = ThorPickupEnv(scene=scene, backend="minithor", task=task)
        for seed in range(4):
            env.reset(seed=seed)
            d0, total, info = env.distance_m, 0.0, {}
            for action in oracle_actions(env):
                *_, terminated, truncated, info = env.step(action)
                total += info["delta_d"]
                if terminated or truncated:
                    break
            assert total == pytest.approx(d0 - env.distance_m)
            successes += info.get("success", False)
            episodes += 1
            if info.get("success"):
                ep = info["episode"]
                assert 0 <= ep["navigation_efficiency"] <= 100 and ep["interaction_attempts"] >= 1
    assert successes / episodes >= 0.75, f"{successes}/{episodes}"


@pytest.mark.parametrize(
    "rule, wrong, full_hand", [("lenient", 0.0, 1.0), ("wrong-invalid", 1.0, 1.0), ("interaction-x10", 10.0, 10.0)]
)
def test_minithor_wrong_and_failed_pickups_cost_what_the_rule_says(rule, wrong, full_hand):
    """On MiniThor, an evaluation episode of FloorPlan1 where another object stands nearer than the target: the
    oracle's first plan walks to a pose that can pick the target and presses PickupObject, which takes the nearer
    object (a wrong pickup); a second PickupObject fails, the hand being full."""
    env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", layouts="eval", pickup_rule=rule)
    for k in range(10):
        env.reset(seed=10**6 + k)
        plan, takes_target = plan_pickup(env)
        if plan and not takes_target:
            break
    else:
        pytest.fail("no cluttered evaluation episode among the first 10")
    infos = [env.step(A[a])[4] for a in plan]
    assert all(i["c"] == float(i["collision"]) for i in infos[:-1])  # moves and turns: 1 where they fail
    assert infos[-1]["wrong_pickup"] and not infos[-1]["collision"] and infos[-1]["c"] == wrong
    assert env.event.metadata["inventoryObjects"][0]["objectType"] != env.target_type
    *_, info = env.step(A["PickupObject"])
    assert info["collision"] and not info["wrong_pickup"] and info["c"] == full_hand
    env.close()


@pytest.fixture
def user_scene(tmp_path, monkeypatch):
    """FloorPlan1's data copied as FloorPlan901 into a folder that MINITHOR_SCENES_DIR names."""
    import shutil

    shutil.copytree(Path(thor.__file__).parent / "scenes" / "FloorPlan1", tmp_path / "FloorPlan901")
    monkeypatch.setenv("MINITHOR_SCENES_DIR", str(tmp_path))
    return "FloorPlan901"


def test_a_scene_folder_from_minithor_scenes_dir_is_a_scene(user_scene):
    assert thor.scene_list("minithor")[-1] == user_scene and user_scene not in thor.scene_list("thor")
    thor.check_scene(user_scene, "minithor")
    thor.check_scene(user_scene, "auto")  # the default backend: minithor may run it
    with pytest.raises(ValueError, match="valid scenes: FloorPlan1, FloorPlan2, .*, FloorPlan25, all"):
        thor.check_scene(user_scene, "thor")  # not an iTHOR kitchen
    env = ThorPickupEnv(scene=user_scene, backend="minithor", width=32, height=32)
    obs, info = env.reset(seed=0)
    assert info["scene"] == user_scene and env.observation_space.contains(obs)
    obs, _, _, _, info = env.step(A["RotateLeft"])
    assert env.observation_space.contains(obs) and info["scene"] == user_scene
    env.close()
    with pytest.raises(ValueError, match="valid scenes"):  # what the scripts' --scene check raises for a missing one
        thor.check_scene("FloorPlan902", "minithor")


def test_a_folder_without_the_four_files_is_not_a_scene(tmp_path, monkeypatch):
    (tmp_path / "FloorPlan902").mkdir()
    (tmp_path / "FloorPlan902" / "layout.npy").write_bytes(b"")
    monkeypatch.setenv("MINITHOR_SCENES_DIR", str(tmp_path))
    assert thor.scene_list("minithor") == [f"FloorPlan{n}" for n in range(1, 26)]


def test_gymnasium_make_and_its_env_checker_pass_without_warnings():
    import warnings

    import gymnasium
    from gymnasium.utils.env_checker import check_env

    import envs  # noqa: F401  (registers ThorPickup-v0)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gymnasium.make("ThorPickup-v0", scene="FloorPlan2", backend="minithor", width=32, height=32)
        obs, info = env.reset(seed=0)
        env.step(env.action_space.sample())  # through gymnasium's passive checker
        check_env(env.unwrapped)  # also makes it again in each render mode, from its spec
    assert isinstance(env.unwrapped, ThorPickupEnv) and info["scene"] == "FloorPlan2" and env.render() is None
    env.close()
    env = gymnasium.make("ThorPickup-v0", backend="minithor", width=32, height=32, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    assert np.array_equal(env.render(), obs["rgb"])
    env.close()


@pytest.mark.slow
def test_import_envs_loads_no_simulator():
    """`import envs` registers the env by name: the simulators, OpenCV and torch load only when an env is made."""
    import subprocess
    import sys

    code = (
        "import envs, sys; print(sorted(m for m in sys.modules if m.startswith(('envs.', 'cv2', 'torch', 'ai2thor'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=Path(thor.__file__).parents[1], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stdout + out.stderr


# (scene, seed) -> target type, start x, z, heading, geodesic distance (m) at 32x32, recorded before reset()'s
# sampling was split into _sample_target and _sample_start_pose: the same draws in the same order, the same episodes
EPISODES = {
    ("FloorPlan1", 0): ("Mug", 1.0, -1.75, 0, 1.0),
    ("FloorPlan1", 1): ("Plate", 1.5, -2.0, 270, 0.0),
    ("FloorPlan1", 2): ("Egg", 1.0, -1.5, 90, 1.25),
    ("FloorPlan1", 3): ("Spatula", 0.25, 1.25, 180, 1.0),
    ("FloorPlan1", 4): ("Pot", 1.5, -1.0, 270, 2.25),
    ("FloorPlan1", 5): ("Knife", -0.5, 1.5, 90, 0.25),
    ("FloorPlan2", 0): ("Bread", -0.25, 3.0, 0, 1.0),
    ("FloorPlan2", 1): ("Plate", 0.75, 0.0, 270, 1.75),
    ("FloorPlan2", 2): ("Egg", 0.0, -0.75, 90, 0.0),
    ("FloorPlan2", 3): ("Spatula", -0.75, 3.25, 180, 3.5),
    ("FloorPlan2", 4): ("Apple", 0.75, 1.0, 270, 0.0),
    ("FloorPlan2", 5): ("Knife", -1.0, 3.25, 90, 4.0),
}


@pytest.mark.parametrize("scene", ["FloorPlan1", "FloorPlan2"])
def test_the_episodes_of_seeds_0_to_5_are_unchanged(scene):
    env = ThorPickupEnv(scene=scene, backend="minithor", width=32, height=32, task="v1")
    for seed in range(6):
        _, info = env.reset(seed=seed)
        agent = env.event.metadata["agent"]
        got = (
            info["target_type"],
            round(agent["position"]["x"], 2),
            round(agent["position"]["z"], 2),
            int(agent["rotation"]["y"]),
            env.distance_m,
        )
        assert got == EPISODES[scene, seed], (scene, seed)
    env.close()


def test_ground_truth_survives_gymnasium_vector_envs():
    """Frames see different numbers of objects; the vector env must keep each env's gt whole, not stack it."""
    import gymnasium as gym

    envs = gym.vector.SyncVectorEnv(
        [thor.make_env("FloorPlan1", "minithor", 0, i, ground_truth=True, max_episode_steps=5) for i in range(2)],
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    obs, infos = envs.reset(seed=0)
    for _ in range(6):  # through an autoreset
        for i in range(2):
            gt = infos["gt"][i]
            n = len(gt["types"])
            assert gt["boxes"].shape == (n, 4) and gt["masks"].shape == (n, *(episodes.RENDER_SIZES["v2"],) * 2)
        obs, _, _, _, infos = envs.step(envs.action_space.sample())
    envs.close()
