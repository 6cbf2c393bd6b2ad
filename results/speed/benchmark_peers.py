"""The agents against their peers, side by side in one run, one torch thread each, in alternating rounds: ppo_perception
with its frozen models on PyTorch and on the runtime "auto" picks, ppo_baseline, and Stable-Baselines3's PPO, the
library most users would pick instead of the baseline, on the same env, settings and machine.

    pip install stable-baselines3      # benchmark-only: not a requirement of the project or its tests
    python -m results.speed.benchmark_peers --steps 8192 --rounds 3    # each ratio taken within its round, the median
    python -m results.speed.benchmark_peers --rounds 3 --perception-runtime auto   # perception on one runtime only

Both train on MiniThor FloorPlan1 (ThorPickupEnv, the same task version) with 8 envs x 128 steps, minibatch 64, 4
epochs, lr 3e-4, gamma 0.99, GAE 0.95, clip 0.2, the project's reward r = delta_d + 10 success - 0.01 c, and
the frame area-resized to the task's policy input (--policy-input-size; SB3 through a wrapper, the scripts in
policy_view()). SB3 keeps its own default
network for a dict observation (NatureCNN + one-hot target, 64x64 MLP heads). Steady-state SPS: environment steps
per second from the end of the 2nd iteration to the end of the run (start-up, the first rollout and the first
update's allocations left out), from the TensorBoard wall times (ppo_baseline) or a rollout callback (SB3). Every run
reads MiniThor's GetInteractablePoses answers from the same store, filled first
(`python -m envs.minithor_tools --fill-pose-store FloorPlan1`), so that no trainer computes them.
"""

import argparse
import glob
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
import run_utils  # noqa: E402
from envs import machine, pose_store  # noqa: E402
from envs.tasks import TASKS  # noqa: E402
from perception.runtime import resolve_runtime  # noqa: E402

SETTINGS = dict(num_envs=8, num_steps=128, minibatch_size=64, update_epochs=4, learning_rate=3e-4)
SKIP_ITERATIONS = 2  # steady state: measured from the end of this iteration on


class AreaResizedView(gym.Wrapper):
    """ThorPickupEnv as SB3 sees it: the frame area-resized to size x size (what ppo_baseline's policy_view gives),
    the target index, and the project's reward computed from the step's info."""

    def __init__(self, env, size=64):
        super().__init__(env)
        self.size = size
        self.observation_space = gym.spaces.Dict(
            rgb=gym.spaces.Box(0, 255, (size, size, 3), np.uint8), target=env.observation_space["target"]
        )

    def view(self, obs):
        return dict(
            rgb=cv2.resize(obs["rgb"], (self.size, self.size), interpolation=cv2.INTER_AREA), target=obs["target"]
        )

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self.view(obs), info

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        reward = 1.0 * info["delta_d"] + 10.0 * info["success"] - 0.01 * info["c"]  # c: the task's pickup rule
        info["pickup_episode"] = info.pop("episode", None)  # SB3 reads info["episode"] as its Monitor's
        return self.view(obs), float(reward), terminated, truncated, info


# SB3's network: its default for a dict observation, or the baseline's sizes (Nature CNN to 512 features, the heads
# straight on them: the one-hot target beside the features, as the baseline's embedding is)
SB3_NETS = {"default": {}, "baseline": dict(net_arch=[], features_extractor_kwargs=dict(cnn_output_dim=512))}


def sb3_steady_sps(steps, env_kwargs, net="default", size=64):
    """Train SB3's PPO for `steps` in this process (net: SB3_NETS) on frames area-resized to size; steady-state SPS."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    from envs.thor import ThorPickupEnv

    torch.set_num_threads(1)
    marks = []

    class Marks(BaseCallback):
        def _on_rollout_start(self):
            marks.append((self.num_timesteps, time.perf_counter()))

        def _on_step(self):
            return True

    envs = DummyVecEnv([lambda: Monitor(AreaResizedView(ThorPickupEnv(**env_kwargs), size))] * 8)
    model = PPO("MultiInputPolicy", envs, n_steps=128, batch_size=64, n_epochs=4, learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, clip_range=0.2, ent_coef=0.01, vf_coef=0.5, max_grad_norm=0.5, seed=1, device="cpu",
                policy_kwargs=SB3_NETS[net], verbose=0)  # fmt: skip
    model.learn(total_timesteps=steps, callback=Marks())
    marks.append((model.num_timesteps, time.perf_counter()))
    (s0, t0), (s1, t1) = marks[SKIP_ITERATIONS], marks[-1]
    return (s1 - s0) / (t1 - t0)


def ratio_line(name, ratios):
    """`name = median` of per-round ratios, with every round's figure when there are several."""
    rounds = f" (median of {len(ratios)} rounds: {', '.join(f'{r:.2f}' for r in ratios)})" if len(ratios) > 1 else ""
    return f"{name} = {np.median(ratios):.2f}{rounds}"


def script_steady_sps(script, steps, extra, runtime=None):
    """Train script.py for `steps` in a subprocess (runtime: $PERCEPTION_RUNTIME, perception's frozen models); its
    steady-state SPS from the event file's wall times. Each run gets an empty detection cache of its own."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    with tempfile.TemporaryDirectory() as cwd:
        cmd = [sys.executable, str(ROOT / f"{script}.py"), "--backend", "minithor", "--scene", "FloorPlan1",
               "--threads", "1", "--total-timesteps", str(steps), "--eval-interval", "0", "--final-eval-episodes", "1",
               *extra]  # fmt: skip
        env = dict(
            os.environ,
            THOR_PICKUP_CACHE=os.path.join(cwd, "cache"),
            # the MiniThor pose answers from the store SB3's worker reads too (without this the empty cache above would
            # also empty them, and the script alone would compute every GetInteractablePoses answer: issue 38)
            **pose_store.same_store_env(),
            **({"PERCEPTION_RUNTIME": runtime} if runtime else {}),
        )
        subprocess.run(cmd, cwd=cwd, env=env, check=True, capture_output=True)
        (run_dir,) = glob.glob(f"{cwd}/runs/*")
        events = EventAccumulator(run_dir, size_guidance={"scalars": 0})
        events.Reload()
        sps = events.Scalars("charts/SPS")  # one event at the end of each iteration
        first, last = sps[SKIP_ITERATIONS - 1], sps[-1]
        return (last.step - first.step) / (last.wall_time - first.wall_time)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=8192, help="environment steps per run (8 iterations)")
    p.add_argument("--rounds", type=int, default=1, help="rounds, each: SB3, ppo_baseline, perception on each runtime")
    p.add_argument("--task", default="v2", choices=["v1", "v2"], help="the MiniThor task both train on")
    p.add_argument("--perception-runtime", choices=["both", "auto"], default="both",
                   help="perception on PyTorch and on the runtime 'auto' picks, or on the latter alone")  # fmt: skip
    p.add_argument(
        "--policy-input-size", type=int, help="the policy's input side for every trainer (default: the task's)"
    )
    p.add_argument("--sb3-worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--sb3-net", choices=sorted(SB3_NETS), default="default", help=argparse.SUPPRESS)
    args = p.parse_args()
    env_kwargs = dict(backend="minithor", scene="FloorPlan1", task=args.task)
    size = args.policy_input_size or TASKS[args.task].policy_input_size  # the same input for SB3 and the scripts
    if args.sb3_worker:
        print(sb3_steady_sps(args.steps, env_kwargs, args.sb3_net, size))
        sys.exit(0)
    load = os.getloadavg()[0]
    print(f"CPU: {machine.describe_machine()}; load average before: {load:.2f}; {args.steps} steps a run; {args.task}; "
          f"policy input {size} px")  # fmt: skip
    chosen = resolve_runtime("auto", "cpu", run_utils.resolve_precision("auto", "cpu"))
    runs = {
        "sb3": "default",
        "sb3, baseline's net": "baseline",
        "ppo_baseline": ("ppo_baseline", None),
        "ppo_perception (torch)": ("ppo_perception", "torch"),
    }
    if chosen != "torch":
        runs[f"ppo_perception ({chosen})"] = ("ppo_perception", chosen)
        if args.perception_runtime == "auto":
            del runs["ppo_perception (torch)"]
    if importlib.util.find_spec("stable_baselines3") is None:
        print("stable-baselines3 is not installed (pip install stable-baselines3): its row is left out")
        del runs["sb3"], runs["sb3, baseline's net"]
    sps = {name: [] for name in runs}
    for round_ in range(args.rounds):
        for name, what in runs.items():
            if isinstance(what, str):  # an SB3 network (SB3_NETS)
                worker = [sys.executable, "-m", "results.speed.benchmark_peers", "--sb3-worker", "--steps", str(args.steps),
                          "--task", args.task, "--sb3-net", what, "--policy-input-size", str(size)]  # fmt: skip
                out = subprocess.run(worker, cwd=ROOT, check=True, capture_output=True, text=True).stdout
                sps[name].append(float(out.strip().splitlines()[-1]))
            else:
                flags = ["--task", args.task, "--policy-input-size", str(size)]
                sps[name].append(script_steady_sps(what[0], args.steps, flags, runtime=what[1]))
            print(f"round {round_ + 1}: {name} sps={sps[name][-1]:.1f}", flush=True)
    for name, values in sps.items():
        print(f"{name}: sps={np.mean(values):.1f} (mean of {len(values)}; median {np.median(values):.1f})")
    # each ratio within its round (the runs minutes apart), then their median over the rounds: the VM's speed drifts
    # by up to ~16 % between rounds, more than between neighbours
    baseline = np.array(sps["ppo_baseline"])
    for name in (n for n in sps if n.startswith("sb3")):
        print(ratio_line(f"ppo_baseline / {name}", baseline / np.array(sps[name])))
    for name in (n for n in sps if n.startswith("ppo_perception")):
        print(ratio_line(f"{name} / ppo_baseline", np.array(sps[name]) / baseline))
