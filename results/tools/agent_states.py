"""Where a trained agent spends its evaluation steps, and what it does there, read from privileged simulator state.

    python -m results.tools.agent_states runs/FloorPlan1__ppo_perception__detections_gt_masks_gt__minithor__1__*
    python -m results.tools.agent_states RUN [RUN ...] --episodes 30 --out results/floorplan1_v1/agent_states.md

Each run's checkpoint.pt plays the first `--episodes` evaluation episodes (reset seeds 10^6 + k) the way the scripts'
evaluate() does (the policy sampled from a generator seeded with the run's seed, at the run's precision), so they are
the first episodes of its final evaluation, and the success count can be checked against eval.json's per_episode.
Every step is put in one state, before the action:

- `holding`: the hand holds an object (never the target: that ends the episode);
- `pickable`: the nearest visible pickupable object is the target: PickupObject now succeeds;
- `other nearer`: the target is visible (in reach) but another pickupable object is nearer: PickupObject takes that;
- `out of reach`: no visible (in-reach) target;

each split by whether the agent stands on a pickup cell (a cell from which some heading and horizon make the target
pickable: the cells at delta_d distance 0, where the distance term no longer changes). Per state: its share of the
steps, and the share of each action taken there, with (in brackets) the share of the state's steps in which that
action failed (a collision in the reward's sense). The random policy's row shows what chance does in the same states.
"""

from __future__ import annotations

import argparse
import collections
import glob
import importlib
import os
import sys
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import run_utils  # noqa: E402
from envs.thor import ACTIONS, EVAL_LAYOUTS, ThorPickupEnv  # noqa: E402

STATES = ["holding", "pickable", "other nearer", "out of reach"]


def state_of(env) -> str:
    """The state of the step about to be taken (see the module docstring), from the env's privileged metadata."""
    meta = env.event.metadata
    if meta["inventoryObjects"]:
        return "holding"
    visible = [o for o in meta["objects"] if o["visible"] and o["pickupable"] and not o["isPickedUp"]]
    if not any(o["objectType"] == env.target_type for o in visible):
        return "out of reach"
    nearest = min(visible, key=lambda o: o["distance"])
    return "pickable" if nearest["objectType"] == env.target_type else "other nearer"


def policy_of(run_dir: str):
    """(a function obs, info, prev -> logits, the run's evaluation env, its args, the script's module) from a run's
    checkpoint, for either script or a fork of one."""
    checkpoint = run_utils.load_checkpoint(os.path.join(run_dir, "checkpoint.pt"))
    script = importlib.import_module(checkpoint["script"][: -len(".py")])
    args = argparse.Namespace(**checkpoint["args"])
    precision = run_utils.resolve_precision(args.precision, torch.device("cpu"))  # as the run resolved it
    frame = getattr(args, "render_size", run_utils.PRE_RENDER_SIZE_FLAG)  # the run's frame (older runs: 128 px)
    env = ThorPickupEnv(
        scene=args.scene, backend="minithor", task=args.task, layouts=EVAL_LAYOUTS[args.task],
        max_episode_steps=args.max_episode_steps, width=frame, height=frame, pickup_rule=getattr(args, "pickup_rule", None),
        ground_truth="gt" in (getattr(args, "masks", ""), getattr(args, "detections", "")),
    )  # fmt: skip

    class Spaces:  # what the Agents read from a vector env
        single_observation_space, single_action_space = env.observation_space, env.action_space

    size = getattr(args, "policy_input_size", run_utils.PRE_FLAG_VALUES["policy_input_size"])
    if hasattr(script, "perceive"):
        from perception.weights import task_weights
        from perception.yolo_sam import Perception

        yolo_weights, sam_checkpoint = task_weights(args.task, args.yolo_weights, args.sam_checkpoint)  # as the run did
        perception = Perception(yolo_weights=yolo_weights, sam_checkpoint=sam_checkpoint, masks=args.masks,
                                detections=args.detections, conf=args.conf, cache_bytes=0,
                                encoding=getattr(args, "encoding", run_utils.PRE_FLAG_VALUES["encoding"]))  # fmt: skip
        channels = perception.num_channels + 3 * (args.obs == "rgb+percept")

        def view(obs, info):
            gt = [info["gt"]] if "gt" in info else None
            return script.perceive(perception, obs["rgb"][None], [obs["target"]], gt, size, args.obs == "rgb+percept")[
                0
            ]
    else:
        channels = 3

        def view(obs, info):
            return script.policy_view(obs["rgb"][None], size, "cpu")

    agent = script.Agent(Spaces, channels, size, precision, prev_action=args.prev_action)
    agent.load_state_dict(checkpoint["model"])
    agent.eval()

    def logits(obs, info, prev):
        with torch.no_grad():
            return agent.actor(agent.hidden(view(obs, info), torch.as_tensor([obs["target"]]), torch.as_tensor(prev)))

    return logits, env, args, script


def count_states(env, logits, seed: int, episodes: int, script):
    """(counts[state][action], failures[state][action], successes) over `episodes` evaluation episodes, played by the
    scripts' evaluation loop (run_utils.evaluate) with the run's policy (logits None: uniform over the actions)."""
    generator = torch.Generator().manual_seed(seed)
    counts = collections.defaultdict(collections.Counter)
    failures = collections.defaultdict(collections.Counter)
    decided = []  # the state each action was chosen in

    def act(obs, info, last_action, last_failed):
        prev = script.prev_action_index([last_action or 0], [last_failed], last_action is None)
        if logits is None:  # the random policy: uniform over the actions
            action = int(torch.randint(len(ACTIONS), (1,), generator=generator))
        else:
            action = int(torch.multinomial(torch.softmax(logits(obs, info, prev), 1), 1, generator=generator))
        decided.append(state_of(env) + (" @ pickup cell" if env.distance_m == 0 else ""))
        return action

    def on_step(action, info):
        state = decided.pop()
        counts[state][ACTIONS[action]] += 1
        failures[state][ACTIONS[action]] += info["collision"]

    result = run_utils.evaluate(env, act, episodes, lambda info: 0.0, on_step=on_step)
    return counts, failures, sum(e["success"] for e in result["per_episode"])


def table(name: str, counts, failures, successes: int, episodes: int) -> str:
    total = sum(sum(c.values()) for c in counts.values())
    head = f"**{name}**: {successes} of {episodes} episodes succeeded, {total} steps.\n\n"
    head += "| state | steps | " + " | ".join(ACTIONS) + " |\n|---|---" + "|---" * len(ACTIONS) + "|\n"
    rows = []
    for state in [s + cell for s in STATES for cell in (" @ pickup cell", "")]:
        c, f = counts.get(state), failures.get(state)
        if not c:
            continue
        n = sum(c.values())
        cells = [f"{100 * c[a] / n:.0f}" + (f" ({100 * f[a] / n:.0f})" if f[a] else "") for a in ACTIONS]
        rows.append(f"| {state} | {100 * n / total:.1f} % | " + " | ".join(cells) + " |")
    return head + "\n".join(rows) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="run directories (with checkpoint.pt), or 'random:FloorPlanN'")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--out", help="also write the tables to this markdown file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    out = []
    for run in [r for pattern in args.runs for r in (sorted(glob.glob(pattern)) or [pattern])]:
        if run.startswith("random:"):
            scene = run.split(":", 1)[1]
            env = ThorPickupEnv(scene=scene, backend="minithor", layouts="eval")  # v2's evaluation episodes
            import ppo_baseline as script  # its prev_action_index, which random ignores

            logits, seed, name = None, 0, f"random, {scene}"
        else:
            if not os.path.isfile(os.path.join(run, "checkpoint.pt")):
                parser.error(f"{run}: no checkpoint.pt there (pass a run directory of ppo_perception/ppo_baseline)")
            logits, env, run_args, script = policy_of(run)
            seed, name = run_args.seed, os.path.basename(os.path.normpath(run))
        counts, failures, successes = count_states(env, logits, seed, args.episodes, script)
        out.append(table(name, counts, failures, successes, args.episodes))
        print(out[-1], flush=True)
        env.close()
    if args.out:
        Path(args.out).write_text("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
