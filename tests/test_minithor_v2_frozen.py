"""v2 is frozen for the tables (issue 35): the episodes of fixed seeds on FloorPlan1-4 (target, start pose, the
step infos behind the reward, the instance pixels in view) are recorded exactly, and their frames to within float32
rounding (per-frame channel means, a 16 x 16 thumbnail of each first frame), in tests/data/v2_frozen.json.

A change that moves any of them changes the tables' task: it needs a new task version, not a new file. Regenerate
only when v2 is deliberately redefined before any table has run on it:

    python tests/test_minithor_v2_frozen.py --write
"""

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script too

from envs import episodes  # noqa: E402
from envs.thor import ACTIONS, SCENE_SPLITS, ThorPickupEnv  # noqa: E402

FROZEN = Path(__file__).with_name("data") / "v2_frozen.json"
SEEDS, STEPS = (0, 1), 40
THUMBNAIL = 16
MEAN_TOLERANCE = 0.05  # a frame's channel mean, 0-255: float32 rounding moves it by far less, a look change by more
THUMBNAIL_TOLERANCE = 2  # per value of the area-resized first frame
INFO_KEYS = ("delta_d", "success", "collision", "c", "wrong_pickup")


def record(scene):
    """The frozen facts of SEEDS' episodes in scene, with v2's defaults (render size, pickup rule, layouts)."""
    env = ThorPickupEnv(scene=scene, backend="minithor", max_episode_steps=STEPS, ground_truth=True)
    out = []
    for seed in SEEDS:
        obs, info = env.reset(seed=seed)
        agent = env.event.metadata["agent"]
        episode = dict(
            target=info["target_type"], position=agent["position"], rotation=agent["rotation"]["y"],
            horizon=agent["cameraHorizon"], start_steps=env.start_steps, distance_m=env.distance_m,
            render_size=obs["rgb"].shape[0], pickup_rule=env.pickup_rule,
            thumbnail=cv2.resize(obs["rgb"], (THUMBNAIL, THUMBNAIL), interpolation=cv2.INTER_AREA).tolist(),
            steps=[],
        )  # fmt: skip
        rng = np.random.default_rng(seed)
        done = False
        while not done:
            action = int(rng.integers(len(ACTIONS)))
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            pixels = sorted(int(m.sum()) for m in info["gt"]["masks"])
            episode["steps"].append(dict(action=action, **{k: info[k] for k in INFO_KEYS}, instance_pixels=pixels,
                                         rgb_mean=obs["rgb"].reshape(-1, 3).mean(0).round(3).tolist()))  # fmt: skip
        out.append(episode)
    env.close()
    return out


def frozen():
    if not FROZEN.is_file():
        pytest.fail(f"{FROZEN} is missing: v2's pinned episodes are part of the repository")
    return json.loads(FROZEN.read_text())


def test_v2_defaults_are_the_frozen_ones():
    pinned = frozen()
    assert pinned["render_size"] == episodes.RENDER_SIZES["v2"]
    assert pinned["pickup_rule"] == episodes.DEFAULT_PICKUP_RULE["v2"]
    assert pinned["min_start_steps"] == episodes.DEFAULT_MIN_START_STEPS["v2"]


@pytest.mark.parametrize("scene", SCENE_SPLITS["paper"])
def test_v2_episodes_are_unchanged(scene):
    pinned, now = frozen()["episodes"][scene], record(scene)
    for old, new in zip(pinned, now, strict=True):
        exact = [k for k in old if k not in ("thumbnail", "steps")]
        assert {k: new[k] for k in exact} == {k: old[k] for k in exact}
        assert np.abs(np.array(new["thumbnail"]) - old["thumbnail"]).max() <= THUMBNAIL_TOLERANCE
        assert len(new["steps"]) == len(old["steps"])
        for t, (a, b) in enumerate(zip(old["steps"], new["steps"])):
            assert {k: b[k] for k in a if k != "rgb_mean"} == {k: a[k] for k in a if k != "rgb_mean"}, (scene, t)
            assert np.abs(np.array(b["rgb_mean"]) - a["rgb_mean"]).max() <= MEAN_TOLERANCE, (scene, t)


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit(__doc__)
    FROZEN.parent.mkdir(exist_ok=True)
    data = dict(render_size=episodes.RENDER_SIZES["v2"], pickup_rule=episodes.DEFAULT_PICKUP_RULE["v2"],
                min_start_steps=episodes.DEFAULT_MIN_START_STEPS["v2"],
                episodes={scene: record(scene) for scene in SCENE_SPLITS["paper"]})  # fmt: skip
    FROZEN.write_text(json.dumps(data) + "\n")
    print(f"wrote {FROZEN} ({FROZEN.stat().st_size} bytes)")
