"""What a task version is: everything that makes `--task v1` and `--task v2` different tasks, in one table. The
episode sampler (envs/episodes.py), the env (envs/thor.py), the scripts' plumbing (run_utils.py) and perception's
weights (perception/weights.py) all read their per-task defaults from TASKS; a new version is one more row.

  - "v1": the task of the archived v1 results: any of a kitchen's 25 layouts for training and evaluation, a start
    anywhere the target can be reached from, MiniThor's v1 look (one colour per type), 128 px frames.
  - "v2": the default, frozen for the tables (tests/test_minithor_v2_frozen.py): training and evaluation layouts
    disjoint, starts at least 4 grid steps from every pose that can pick the target up (results/minithor_v2), the v2
    look (shapes, materials and lighting redrawn every episode), 256 px frames (results/render_size_v2), and the
    lenient pickup rule: no stricter rule lowered the gamble without lowering success (results/pickup_rule_v2);
    perception through the kitchen's vocabulary in the `semantic` encoding (results/encoding_probe_v2).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskVersion:
    layouts: str  # the object layouts training draws from (episodes.LAYOUT_SPLITS)
    eval_layouts: str  # those the agents' evaluation (and random's and the oracle's) draws from
    min_start_steps: int  # grid steps from the start cell to the nearest cell that can pick the target up
    look: str  # MiniThor's minithorVersion (envs/appearance.py describes v2's)
    render_size: int  # the frame's side in pixels (square, as AI2-THOR's width = height)
    pickup_rule: str  # how the reward's c charges PickupObject and DropHandObject (episodes.PICKUP_RULES)
    detector: str  # the committed perception weights for this task's frames (files in perception/weights/)
    segmenter: str
    encoding: str  # ppo_perception's default --encoding (perception/encoding.py)
    policy_input_size: int  # both agents' default --policy-input-size: the CNN's square input side


TASKS = {
    "v1": TaskVersion(layouts="all", eval_layouts="all", min_start_steps=0, look="v1", render_size=128,
                      pickup_rule="lenient", detector="yolov5nu_minithor.pt", segmenter="sam_mini_minithor.pt",
                      encoding="targets", policy_input_size=64),
    # the detector: the kitchen's 35 types at 256 px, trained across sessions (results/detector_vocabulary_v2; the
    # file is replaced whenever training beats it, and a policy's checkpoint records the one it saw); the segmenter:
    # the mini SAM fine-tuned on the same frames (results/segmenter_v2); the encoding and the input size: the
    # ground-truth probes of results/encoding_probe_v2
    "v2": TaskVersion(layouts="train", eval_layouts="eval", min_start_steps=4, look="v2", render_size=256,
                      pickup_rule="lenient", detector="yolov5nu_minithor_v2_vocabulary.pt",
                      segmenter="sam_mini_minithor_v2_vocabulary.pt", encoding="semantic", policy_input_size=96),
}  # fmt: skip
DEFAULT_TASK = "v2"
