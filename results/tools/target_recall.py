"""Target recall of the committed MiniThor detector on an agent's frames: `python -m results.tools.target_recall`.

Among the frames of random walks (12 evaluation episodes x 60 moves per scene) where the episode's target is in view
(>= 20 pixels of the simulator's mask), how often a detection of the target type overlaps it (box IoU > 0.3), at each
confidence threshold in THRESHOLDS; and among the frames without the target in view, how often some detection of the
target type fires anyway (a false alarm). It says how much of the target the YOLO+SAM agent can see at all, and what
ppo_perception's --conf trades; perception.evaluate gives the detector's mAP50.
"""

import numpy as np

from envs.thor import ThorPickupEnv, scene_list
from perception.boxes import box_iou
from perception.yolo_sam import Perception
from results.tools.reference_policies import EVAL_SEED_OFFSET

MIN_PIXELS, MIN_IOU, EPISODES, STEPS = 20, 0.3, 12, 60
THRESHOLDS = (0.01, 0.05, 0.1, 0.25)


def main() -> None:
    perception = Perception(masks="box", conf=min(THRESHOLDS))
    rng = np.random.default_rng(0)
    print("scene: frames with the target in view (without) | recall % / false-alarm % at conf " + str(THRESHOLDS))
    for scene in scene_list("minithor"):
        env = ThorPickupEnv(scene=scene, backend="minithor", ground_truth=True)
        seen = unseen = 0
        hit, alarm = np.zeros(len(THRESHOLDS)), np.zeros(len(THRESHOLDS))
        for k in range(EPISODES):
            obs, info = env.reset(seed=EVAL_SEED_OFFSET + k)
            for _ in range(STEPS):
                gt = info["gt"]
                ids = [
                    i for i, t in enumerate(gt["types"]) if t == env.target_type and gt["masks"][i].sum() >= MIN_PIXELS
                ]
                det = perception.detect(obs["rgb"][None])[0]
                is_target = det["match"][:, perception.targets.index(env.target_type)]
                boxes, scores = det["boxes"][is_target], det["scores"][is_target]
                for j, threshold in enumerate(THRESHOLDS):
                    kept = boxes[scores >= threshold]
                    if ids:
                        hit[j] += bool(len(kept)) and box_iou(kept, gt["boxes"][ids]).max() > MIN_IOU
                    else:
                        alarm[j] += bool(len(kept))
                seen, unseen = seen + bool(ids), unseen + (not ids)
                obs, _, terminated, truncated, info = env.step(int(rng.integers(5)))  # moves and looks only
                if terminated or truncated:
                    break
        env.close()
        recall = " ".join(f"{100 * h / max(seen, 1):.0f}" for h in hit)
        false_alarm = " ".join(f"{100 * a / max(unseen, 1):.0f}" for a in alarm)
        print(f"{scene}: {seen} ({unseen}) | recall {recall} | false alarm {false_alarm}")


if __name__ == "__main__":
    main()
