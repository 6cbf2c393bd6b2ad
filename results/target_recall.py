"""Target recall of the committed MiniThor detector on the frames an agent sees (`python -m results.target_recall`).

Among the frames of random walks (12 evaluation episodes x 60 moves per scene) where the episode's target is in view
(>= 20 pixels of the simulator's mask), how often a detection of the target type overlaps it (box IoU > 0.3). It says
how much of the target the YOLO+SAM agent can see at all; perception.evaluate gives the detector's mAP50.
"""

import numpy as np

from envs.thor import ThorPickupEnv, scene_list
from perception.yolo_sam import Perception, box_iou

MIN_PIXELS, MIN_IOU, EPISODES, STEPS = 20, 0.3, 12, 60


def main() -> None:
    perception = Perception(masks="box")
    rng = np.random.default_rng(0)
    for scene in scene_list("minithor"):
        env = ThorPickupEnv(scene=scene, backend="minithor", ground_truth=True)
        seen = hit = 0
        for k in range(EPISODES):
            obs, info = env.reset(seed=10**6 + k)
            for _ in range(STEPS):
                gt = info["gt"]
                ids = [
                    i for i, t in enumerate(gt["types"]) if t == env.target_type and gt["masks"][i].sum() >= MIN_PIXELS
                ]
                if ids:
                    seen += 1
                    det = perception.detect(obs["rgb"][None])[0]
                    boxes = det["boxes"][det["match"][:, perception.targets.index(env.target_type)]]
                    hit += bool(len(boxes)) and box_iou(boxes, gt["boxes"][ids]).max() > MIN_IOU
                obs, _, terminated, truncated, info = env.step(int(rng.integers(5)))  # moves and looks only
                if terminated or truncated:
                    break
        env.close()
        print(f"{scene}: target in view in {seen} frames, detected in {hit} ({100 * hit / max(seen, 1):.0f}%)")


if __name__ == "__main__":
    main()
