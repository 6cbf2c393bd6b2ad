"""ppo_baseline.py against Stable-Baselines3's PPO, the library most users would pick instead: the same env, settings
and machine, side by side, one torch thread each, in alternating rounds.

    pip install stable-baselines3      # benchmark-only: not a requirement of the project or its tests
    python -m results.speed.benchmark_sb3 --steps 16384 --rounds 2

Both train on MiniThor FloorPlan1 (ThorPickupEnv, the same task version) with 8 envs x 128 steps, minibatch 64, 4
epochs, lr 3e-4, gamma 0.99, GAE 0.95, clip 0.2, the project's reward r = delta_d + 10 success - 0.01 collision, and
the frame area-resized to 64x64 (SB3 through a wrapper, ppo_baseline in policy_view()). SB3 keeps its own default
network for a dict observation (NatureCNN + one-hot target, 64x64 MLP heads). Steady-state SPS: environment steps
per second from the end of the 2nd iteration to the end of the run (start-up, the first rollout and the first
update's allocations left out), from the TensorBoard wall times (ppo_baseline) or a rollout callback (SB3).
"""

import argparse
import glob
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
        reward = 1.0 * info["delta_d"] + 10.0 * info["success"] - 0.01 * info["collision"]
        info["pickup_episode"] = info.pop("episode", None)  # SB3 reads info["episode"] as its Monitor's
        return self.view(obs), float(reward), terminated, truncated, info


def sb3_steady_sps(steps, env_kwargs):
    """Train SB3's PPO for `steps` in this process; steady-state SPS."""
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

    envs = DummyVecEnv([lambda: Monitor(AreaResizedView(ThorPickupEnv(**env_kwargs)))] * 8)
    model = PPO("MultiInputPolicy", envs, n_steps=128, batch_size=64, n_epochs=4, learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, clip_range=0.2, ent_coef=0.01, vf_coef=0.5, max_grad_norm=0.5, seed=1, device="cpu",
                verbose=0)  # fmt: skip
    model.learn(total_timesteps=steps, callback=Marks())
    marks.append((model.num_timesteps, time.perf_counter()))
    (s0, t0), (s1, t1) = marks[SKIP_ITERATIONS], marks[-1]
    return (s1 - s0) / (t1 - t0)


def baseline_steady_sps(steps, extra):
    """Train ppo_baseline.py for `steps` in a subprocess; steady-state SPS from its event file's wall times."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    with tempfile.TemporaryDirectory() as cwd:
        cmd = [sys.executable, str(ROOT / "ppo_baseline.py"), "--backend", "minithor", "--scene", "FloorPlan1",
               "--threads", "1", "--total-timesteps", str(steps), "--eval-interval", "0", "--final-eval-episodes", "1",
               *extra]  # fmt: skip
        subprocess.run(cmd, cwd=cwd, check=True, capture_output=True)
        (run_dir,) = glob.glob(f"{cwd}/runs/*")
        events = EventAccumulator(run_dir, size_guidance={"scalars": 0})
        events.Reload()
        sps = events.Scalars("charts/SPS")  # one event at the end of each iteration
        first, last = sps[SKIP_ITERATIONS - 1], sps[-1]
        return (last.step - first.step) / (last.wall_time - first.wall_time)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=16384, help="environment steps per run (16 iterations)")
    p.add_argument("--rounds", type=int, default=2, help="alternating rounds: SB3, then ppo_baseline")
    p.add_argument("--task", default="v2", choices=["v1", "v2"], help="the MiniThor task both train on")
    p.add_argument("--sb3-worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    env_kwargs = dict(backend="minithor", scene="FloorPlan1", task=args.task)
    if args.sb3_worker:
        print(sb3_steady_sps(args.steps, env_kwargs))
        sys.exit(0)
    print(
        f"CPU: {run_utils.describe_machine()}; load average before: {os.getloadavg()[0]:.2f}; {args.steps} steps a run"
    )
    results = {"sb3": [], "ppo_baseline": []}
    for round_ in range(args.rounds):
        worker = [sys.executable, "-m", "results.speed.benchmark_sb3", "--sb3-worker", "--steps", str(args.steps),
                  "--task", args.task]  # fmt: skip
        out = subprocess.run(worker, cwd=ROOT, check=True, capture_output=True, text=True).stdout
        results["sb3"].append(float(out.strip().splitlines()[-1]))
        results["ppo_baseline"].append(baseline_steady_sps(args.steps, ["--task", args.task]))
        print(
            f"round {round_ + 1}: sb3_sps={results['sb3'][-1]:.1f} ppo_baseline_sps={results['ppo_baseline'][-1]:.1f}"
        )
    sb3, ours = np.mean(results["sb3"]), np.mean(results["ppo_baseline"])
    print(f"sb3_sps={sb3:.1f} ppo_baseline_sps={ours:.1f} ratio={ours / sb3:.2f}")
