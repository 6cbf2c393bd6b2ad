"""v1 stays the committed results' task bit for bit: frames, depth, segmentation, starts and layouts of fixed
rollouts hash to digests recorded at main's b8ec604 (before MiniThor v2), on FloorPlan1-4."""

import hashlib

import numpy as np
import pytest

from envs.minithor import Controller
from envs.thor import ACTIONS, ThorPickupEnv

WALK = ["MoveAhead", "RotateLeft", "MoveAhead", "LookDown", "RotateRight", "MoveAhead", "RotateRight", "LookUp"]


def controller_digest(scene):
    """sha256 of the RGB, depth and segmentation frames of a fixed walk in pose sets 0, 7 and 21."""
    c = Controller(scene=scene, width=48, height=40, renderInstanceSegmentation=True, renderDepthImage=True)
    h = hashlib.sha256()
    for seed in (0, 7, 21):
        c.step(action="InitialRandomSpawn", randomSeed=seed)
        for action in WALK:
            e = c.step(action=action)
            h.update(e.frame.tobytes() + e.instance_segmentation_frame.tobytes())
            h.update(np.round(e.depth_frame, 4).tobytes())
    return h.hexdigest()


def env_digest(scene):
    """sha256 of v1 episodes: target, start pose and the frames of a seeded random rollout, seeds 0-2."""
    env = ThorPickupEnv(scene=scene, backend="minithor", width=32, height=32, task="v1", max_episode_steps=12)
    h = hashlib.sha256()
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        agent = env.event.metadata["agent"]
        h.update(repr((info["target_type"], agent["position"], agent["rotation"], env.distance_m)).encode())
        rng = np.random.default_rng(seed)
        done = False
        while not done:
            h.update(obs["rgb"].tobytes())
            obs, _, terminated, truncated, info = env.step(int(rng.integers(len(ACTIONS))))
            done = terminated or truncated
    env.close()
    return h.hexdigest()


CONTROLLER_DIGESTS = {
    "FloorPlan1": "57f0ba90bf61ad80388dec3bd80f2e73c490e535302c46b8602b95fddfe49f11",
    "FloorPlan2": "fdff52f850036d7a18379c198c577acefbd8b7876c5b4564e379a4bd1ed14ba8",
    "FloorPlan3": "e7c6f2ce4072f6492a19de085857bf062eb867096903159bef811cc5df2c57b4",
    "FloorPlan4": "e31ae48c304ad4b5a88ec2f37855c83ed5afa7e9d2bfa90f2cdb72a541e1f4ce",
}
ENV_DIGESTS = {
    "FloorPlan1": "010d14bbf0c4a1a0478da22c2d7a0dcf900638734f39b8b5aa4e21c99774c3b6",
    "FloorPlan2": "b51f336044cb263f44846cff34c24985f2fc1f29f36b5dec0e6cceb7789c3bcb",
    "FloorPlan3": "31bb1e4c5002fc0eabf5b038abb25221ebed6139779ee2283eca570e3ebea736",
    "FloorPlan4": "5bf69ae681d914fb35c7baeec3dcdbffed849b3acc470fd48652594c75b15747",
}


@pytest.mark.parametrize("scene", ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"])
def test_v1_frames_are_unchanged(scene):
    assert controller_digest(scene) == CONTROLLER_DIGESTS[scene]


@pytest.mark.parametrize("scene", ["FloorPlan1", "FloorPlan2", "FloorPlan3", "FloorPlan4"])
def test_v1_episodes_are_unchanged(scene):
    assert env_digest(scene) == ENV_DIGESTS[scene]
