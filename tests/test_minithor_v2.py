"""MiniThor v2 and the v2 task (issue 29): no free wins, disjoint layouts, the kitchen splits, placement variants,
round shapes, per-instance materials, AI2-THOR's randomization actions, images that agree pixel for pixel, and
the colour-only classifier's figure."""

import math

import numpy as np
import pytest

from envs import episodes, minithor, thor
from envs.minithor import AGENT_Y, Controller
from envs.thor import ThorPickupEnv

from test_thor_env import grid_steps  # the tests' own BFS


def pickup_cells(env):
    """Every cell from which some object of the target type can be picked up (GetInteractablePoses, all of them)."""
    cells = set()
    for o in env.event.metadata["objects"]:
        if o["pickupable"] and o["objectType"] == env.target_type:
            e = env.controller.step(action="GetInteractablePoses", objectId=o["objectId"], horizons=list(thor.HORIZONS))
            cells |= {thor.grid_cell(p, env.grid_size) for p in e.metadata["actionReturn"]}
    return cells


@pytest.mark.parametrize("scene", thor.SCENE_SPLITS["paper"])
def test_v2_starts_at_least_min_start_steps_from_every_pickup_pose(scene):
    env = ThorPickupEnv(scene=scene, backend="minithor", width=32, height=32)
    assert env.task == "v2" and env.min_start_steps == episodes.DEFAULT_MIN_START_STEPS["v2"] == 4
    for seed in range(12):
        env.reset(seed=seed)
        start = thor.grid_cell(env.event.metadata["agent"]["position"], env.grid_size)
        steps = grid_steps(env.cells, start, pickup_cells(env))
        assert env.min_start_steps <= steps < math.inf and steps == env.start_steps, (scene, seed)
        assert not any(o["visible"] and o["objectType"] == env.target_type for o in env.event.metadata["objects"])


def test_a_small_kitchen_starts_at_its_farthest_cells_when_none_is_far_enough():
    steps_to_goal = {(0, 0): 0, (1, 0): 1, (2, 0): 2, (3, 0): 2}
    assert episodes.start_cells(steps_to_goal, 2) == [(2, 0), (3, 0)]
    assert episodes.start_cells(steps_to_goal, 5) == [(2, 0), (3, 0)]
    assert episodes.start_cells(steps_to_goal, 0) == sorted(steps_to_goal)


@pytest.mark.parametrize("layouts, pose_sets", [("train", range(0, 20)), ("eval", range(20, 25))])
def test_training_and_evaluation_layouts_are_disjoint(layouts, pose_sets):
    rng = np.random.default_rng(0)
    seeds = [episodes.spawn_seed(layouts, rng) for _ in range(2000)]
    assert {s % 25 for s in seeds} == set(pose_sets) and all(0 <= s < 2**31 - 1 for s in seeds)
    env = ThorPickupEnv(scene="FloorPlan2", backend="minithor", width=32, height=32, layouts=layouts)
    for seed in range(6):
        env.reset(seed=seed)
        pose_set, variant = env.controller._sample
        assert pose_set in pose_sets and 0 <= variant < minithor.PLACEMENT_VARIANTS


def test_v1_layouts_draw_as_before():
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    assert [episodes.spawn_seed("all", rng_a) for _ in range(5)] == [int(rng_b.integers(2**31 - 1)) for _ in range(5)]


def test_scene_lists_and_splits_resolve():
    assert thor.resolve_scenes("paper", "minithor") == ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"]
    assert thor.resolve_scenes("train", "minithor") == [f"FloorPlan{n}" for n in range(1, 21)]
    assert thor.resolve_scenes("test", "minithor") == [f"FloorPlan{n}" for n in range(21, 26)]
    assert thor.resolve_scenes("FloorPlan3, FloorPlan21,FloorPlan3", "minithor") == ["FloorPlan3", "FloorPlan21"]
    assert thor.resolve_scenes("paper,test", "minithor")[4:] == list(thor.SCENE_SPLITS["test"])
    assert len(thor.resolve_scenes("all", "minithor")) == 25
    assert not set(thor.SCENE_SPLITS["train"]) & set(thor.SCENE_SPLITS["test"])
    with pytest.raises(ValueError, match=r"^unknown scene 'Kitchen'; valid scenes: FloorPlan1, .* paper\), or a"):
        thor.resolve_scenes("paper,Kitchen", "minithor")
    env = ThorPickupEnv(scene="test", backend="minithor", width=32, height=32)
    assert {env.reset(seed=s)[1]["scene"] for s in range(8)} <= set(thor.SCENE_SPLITS["test"])


def test_placement_variants_move_the_real_objects_between_real_spots():
    c = Controller(scene="FloorPlan1", width=32, height=32, minithorVersion="v2")

    def placed(seed):
        c.step(action="InitialRandomSpawn", randomSeed=seed)
        return sorted((o["objectType"], o["objectId"]) for o in c.last_event.metadata["objects"] if o["pickupable"])

    real, varied = placed(3), placed(3 + 25)
    assert [t for t, _ in real] == [t for t, _ in varied] and real != varied  # the same objects, elsewhere
    real_xz = {tuple(i.split("|")[1:4:2]) for _, i in real}
    assert {tuple(i.split("|")[1:4:2]) for _, i in varied} <= real_xz  # only at the pose set's own spots
    v1 = Controller(scene="FloorPlan1", width=32, height=32)
    v1.step(action="InitialRandomSpawn", randomSeed=3)
    assert (
        sorted((o["objectType"], o["objectId"]) for o in v1.last_event.metadata["objects"] if o["pickupable"]) == real
    )


def v2_controller(scene="FloorPlan1", size=96):
    c = Controller(scene=scene, width=size, height=size, renderInstanceSegmentation=True, renderDepthImage=True,
                   minithorVersion="v2")  # fmt: skip
    c.step(action="InitialRandomSpawn", randomSeed=4)
    c.step(action="RandomizeMaterials")
    c.step(action="RandomizeLighting", **thor.LIGHTING)
    return c


def views(c, n=12, seed=0):
    """Events at n random reachable cells and headings, looking down 30 degrees at the counters."""
    rng = np.random.default_rng(seed)
    layout = c.scene["layout"]
    for _ in range(n):
        x, z = layout[rng.integers(len(layout))]
        yield c.step(action="TeleportFull", x=x, y=AGENT_Y, z=z, rotation=90 * int(rng.integers(4)), horizon=30)


def test_rgb_changes_exactly_where_an_instance_mask_is():
    """RGB comes from the same face ids as segmentation: repainting one object changes exactly its mask's pixels."""
    c = v2_controller()
    checked = 0
    for e in views(c, 16):
        for object_id, mask in e.instance_masks.items():
            k = c._ids.index(object_id)
            if k < c._n_rec or mask.sum() < 20:
                continue
            i = k - c._n_rec
            fpo = c._faces_per_object
            faces = slice(1 + len(c.scene["faces"]) + fpo * i, 1 + len(c.scene["faces"]) + fpo * (i + 1))
            saved = c._materials["base"][faces].copy()
            c._materials["base"][faces] = np.where(saved > 128, 20.0, 235.0)  # far from what it was
            c._objects_changed()
            repainted = c.step(action="Pass").frame
            c._materials["base"][faces] = saved
            c._objects_changed()
            assert (np.any(repainted != e.frame, axis=-1) == mask).all(), object_id
            checked += 1
            break
    assert checked >= 5


def test_depth_and_segmentation_agree_with_the_masks_in_v2():
    c = v2_controller(size=64)
    for e in views(c, 8, seed=1):
        assert np.isfinite(e.depth_frame).all() and (e.depth_frame > 0).all()
        for object_id, mask in e.instance_masks.items():
            colour = np.array(c.object_id_to_color[object_id], np.uint8)
            assert ((e.instance_segmentation_frame == colour).all(-1) == mask).all()


def test_round_objects_are_round():
    """A round type's mask fills less of its box than a box's would (an ellipse fills pi/4 of its box)."""
    c = v2_controller(size=128)
    fills = []
    for e in views(c, 40, seed=2):
        for o in e.metadata["objects"]:
            mask = e.instance_masks.get(o["objectId"])
            if o["pickupable"] and o["objectType"] in ("Apple", "Tomato", "Plate", "Bowl", "Egg") and mask is not None:
                if mask.sum() >= 60:
                    x0, y0, x1, y1 = e.instance_detections2D[o["objectId"]]
                    fills.append(mask.sum() / ((x1 - x0 + 1) * (y1 - y0 + 1)))
    assert len(fills) >= 3 and np.median(fills) < 0.85, fills


def test_materials_are_per_instance_randomized_and_restored_by_reset():
    c = v2_controller()
    base = c._materials["base"].copy()
    c.step(action="RandomizeMaterials")
    assert not np.array_equal(base, c._materials["base"])
    c.reset(scene="FloorPlan1")
    original = c._materials["base"].copy()
    c.reset(scene="FloorPlan1")
    assert np.array_equal(original, c._materials["base"])  # a reset brings the original materials back
    mugs = [o for o in c._objects if o["objectType"] in ("Mug", "Cup", "Bowl", "Plate")]
    n_static, fpo = len(c.scene["faces"]), c._faces_per_object
    colours = {tuple(original[1 + n_static + fpo * c._objects.index(o)]) for o in mugs}
    assert len(colours) > 1  # instances of one kind differ


def test_randomize_lighting_takes_ai2thors_arguments_and_changes_the_frame():
    c = v2_controller()
    before = c.step(action="Pass").frame
    e = c.step(action="RandomizeLighting", brightness=(1.5, 1.5), randomizeColor=False, synchronized=True)
    assert e.metadata["lastActionSuccess"] and e.frame.mean() > before.mean()
    with pytest.raises(ValueError, match="Invalid action"):
        c.step(action="RandomizeWeather")


def test_v2_episodes_are_deterministic():
    def frames(seed):
        env = ThorPickupEnv(scene="FloorPlan3", backend="minithor", width=32, height=32, max_episode_steps=10)
        obs, _ = env.reset(seed=seed)
        out = [obs["rgb"]]
        for a in [0, 1, 0, 4, 2, 0]:
            out.append(env.step(a)[0]["rgb"])
        return np.array(out)

    assert np.array_equal(frames(3), frames(3)) and not np.array_equal(frames(3), frames(4))


def test_the_colour_only_classifier_cannot_name_v2_types():
    """Nearest neighbour on each object's mean mask RGB, fitted on training layouts and tested on evaluation
    layouts: near-perfect on v1 (one colour per type), at most 50 % on v2 (issue 29's target)."""
    from results.minithor_v2.report import colour_classifier

    v1 = colour_classifier(["FloorPlan1"], "v1", resets=4, size=128)
    v2 = colour_classifier(["FloorPlan1"], "v2", resets=4)  # at v2's render size
    assert v1["accuracy"] >= 85 and v2["accuracy"] <= 50, (v1, v2)
    assert v2["test_objects"] >= 60


@pytest.mark.parametrize("scene", [f"FloorPlan{n}" for n in range(5, 26)])
def test_every_new_kitchen_loads_and_plays_a_v2_episode(scene):
    """FloorPlan5-25: the scene loads, a v2 evaluation episode starts far enough from a present target type, and
    its metadata's types are MiniThor's (no unknown type drawn as the default box)."""
    env = ThorPickupEnv(scene=scene, backend="minithor", width=32, height=32, layouts="eval", max_episode_steps=3)
    _, info = env.reset(seed=0)
    assert info["target_type"] in thor.DEFAULT_TARGETS and env.start_steps >= min(4, max(env.steps_to_goal.values()))
    types = {o["objectType"] for o in env.event.metadata["objects"] if o["pickupable"]}
    assert types <= set(minithor.OBJECTS), types - set(minithor.OBJECTS)
    for _ in range(3):
        env.step(env.action_space.sample())


def test_make_env_passes_the_task_and_the_layouts():
    env = thor.make_env("paper", "minithor", 0, 0, task="v1", width=32, height=32)()
    assert (env.task, env.layouts, env.min_start_steps, env.scenes) == (
        "v1",
        "all",
        0,
        list(thor.SCENE_SPLITS["paper"]),
    )
    env = thor.make_env("FloorPlan2,FloorPlan21", "minithor", 0, 0, layouts="eval", width=32, height=32)()
    assert (env.task, env.layouts, env.min_start_steps, env.scenes) == ("v2", "eval", 4, ["FloorPlan2", "FloorPlan21"])
