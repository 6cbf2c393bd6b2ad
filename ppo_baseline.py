# PPO on raw RGB + target type for AI2-THOR / MiniThor object pickup; usage and TensorBoard tags in README.md
"""CleanRL-style PPO baseline (one file, read top to bottom).

Batch: 8 envs x 128 steps = 1024 transitions per iteration = 16 minibatches of the paper's 64, 4 epochs each (64
gradient steps per iteration). 8 envs keep the CNN forward batched and decorrelate the batch; 128 steps is well under
an episode (200) so advantages are refreshed often, and 1,000,000 steps give 976 iterations.

Where this goes further than CleanRL's ppo_atari.py: time-limit truncations are bootstrapped with V(final_obs)
(see compute_gae), the reward is computed here from the env's step info (compute_reward), periodic evaluation on
held-out episode seeds writes runs/<run_name>/eval.json, and runs/<run_name>/checkpoint.pt lets a run go on.

What --resume restores: the model, the optimizer (Adam's moments and step counts), the counters (global_step,
iteration, the evaluation schedule and early-stopping state) and the RNG states (python, numpy, torch, CUDA). The
simulators' state is not saved: the episodes in progress are dropped and new ones start from new reset seeds, so a
resumed run continues the same training, not step for step the run that was not interrupted. Checkpoints hold
tensors and plain values only and are read with torch.load(weights_only=True): loading one runs no code.
"""

import json
import math
import os
import pickle
import random
import re
import resource
import signal
import sys
import time
import warnings
from dataclasses import asdict, dataclass
from typing import Literal, Optional

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torch.optim as optim
import tyro
from torch.distributions.categorical import Categorical
from torch.utils.tensorboard import SummaryWriter
from tqdm import tqdm

from envs import hardware, pose_store  # isort:skip
from envs.thor import (  # isort:skip
    DEFAULT_TARGETS,
    BackendUnavailable,
    ThorPickupEnv,
    check_scene,
    check_targets,
    make_env,
    resolve_backend,
)

EVAL_SEED_OFFSET = 10**6  # evaluation episodes use reset seeds 10**6 + k; training resets use seed + env index
# what eval.json's per_episode keeps of each evaluation episode (optimal_path_length: the start's geodesic distance
# to the nearest pose that can pick the target, metres), beside its reset seed and return
EPISODE_LOG_KEYS = ("target_type", "success", "length", "optimal_path_length", "interaction_attempts",
                    "wrong_pickups", "collisions")  # fmt: skip


@dataclass
class Args:
    exp_name: str = os.path.basename(__file__)[: -len(".py")]
    """the name of this experiment"""
    seed: int = 1
    """seed of the experiment"""
    torch_deterministic: bool = True
    """if toggled, `torch.backends.cudnn.deterministic=False`"""
    cuda: bool = True
    """if toggled, cuda will be enabled by default"""
    track: bool = False
    """if toggled, this experiment will be tracked with Weights and Biases (needs `pip install wandb`)"""
    wandb_project_name: str = "thor-pickup"
    """the wandb's project name"""
    wandb_entity: Optional[str] = None
    """the entity (team) of wandb's project"""
    capture_video: bool = False
    """whether to write mp4s of evaluation episodes under videos/<run_name>/"""
    save_model: bool = False
    """whether to save the final model weights to runs/<run_name>/<exp_name>.cleanrl_model"""
    resume: Optional[str] = None
    """path of a checkpoint.pt to continue from (same run directory, same global_step)"""
    checkpoint_interval: int = 10
    """save runs/<run_name>/checkpoint.pt every this many iterations (0: only at the end and on SIGINT/SIGTERM)"""
    image_interval: int = 25
    """log a first-person frame to TensorBoard every this many iterations"""

    # Environment specific arguments
    scene: str = "FloorPlan1"
    """the scene: a MiniThor scene folder (envs/scenes/: FloorPlan1-4, and $MINITHOR_SCENES_DIR), or all (one of them
    per episode); on --backend thor any iTHOR kitchen FloorPlan1..30"""
    backend: Literal["auto", "thor", "minithor"] = "auto"
    """the simulator: thor (AI2-THOR, needs Vulkan/X and its build), minithor (bundled), auto (thor if it can start)"""
    width: int = 128
    """frame width in pixels (the render size: it decides what is visible, so keep it equal across agents)"""
    height: int = 128
    """frame height in pixels"""
    policy_input_size: int = 64
    """the CNN's input is the frame area-resized to this square size (5x cheaper updates at 64 than at 128)"""
    prev_action: bool = False
    """also feed the policy its previous action and whether it failed: a blocked MoveAhead leaves the frame as it was,
    so a memoryless policy cannot tell that it bumped (results/floorplan1/README.md); off: the paper's agent"""
    max_episode_steps: int = 200
    """episodes are truncated (and bootstrapped) after this many steps"""
    targets: tuple[str, ...] = DEFAULT_TARGETS
    """object types the episode target is drawn from (those present in the scene)"""

    # Reward: alpha * delta_d + beta * success - gamma_c * collision
    alpha: float = 1.0
    """alpha, reward per metre of geodesic progress towards the target (delta_d)"""
    beta: float = 10.0
    """beta, reward for picking up the target (ends the episode)"""
    gamma_c: float = 0.01
    """gamma_c, penalty for a failed action (blocked move, failed pickup/drop, look past its limit); see README"""

    # Evaluation
    eval_interval: int = 50_000
    """evaluate every this many environment steps (0: only at the end)"""
    eval_episodes: int = 20
    """number of held-out evaluation episodes of the periodic evaluations (reset seeds 10**6 + k, k < this)"""
    final_eval_episodes: int = 100
    """number of held-out episodes of the final evaluation (the same seeds 10**6 + k as results/reference_policies.py;
    100 episodes give about +/- 5 points of binomial noise, 20 about +/- 10)"""
    eval_deterministic: bool = False
    """evaluate the greedy (argmax) policy instead of sampling from it (a memoryless greedy policy can loop forever)"""
    early_stop_patience: int = 0
    """stop when eval success has not improved for this many evaluations (0: off)"""

    # Algorithm specific arguments
    total_timesteps: int = 1_000_000
    """total timesteps of the experiments"""
    learning_rate: float = 3e-4
    """the learning rate of the optimizer"""
    num_envs: int = 8
    """the number of parallel game environments"""
    num_steps: int = 128
    """the number of steps to run in each environment per policy rollout"""
    anneal_lr: bool = True
    """Toggle learning rate annealing for policy and value networks"""
    gamma: float = 0.99
    """the discount factor gamma"""
    gae_lambda: float = 0.95
    """the lambda for the general advantage estimation"""
    minibatch_size: int = 64
    """the mini-batch size (num_envs * num_steps must be a multiple of it)"""
    update_epochs: int = 4
    """the K epochs to update the policy"""
    norm_adv: bool = True
    """Toggles advantages normalization"""
    clip_coef: float = 0.2
    """the surrogate clipping coefficient"""
    clip_vloss: bool = True
    """Toggles whether or not to use a clipped loss for the value function, as per the paper."""
    ent_coef: float = 0.01
    """coefficient of the entropy"""
    vf_coef: float = 0.5
    """coefficient of the value function"""
    max_grad_norm: float = 0.5
    """the maximum norm for the gradient clipping"""
    target_kl: Optional[float] = None
    """the target KL divergence threshold"""

    # Speed (recorded in the hyperparameters and eval.json: they change SPS, not the algorithm)
    threads: int = 0
    """torch CPU threads (0: torch's default, one per core); 1 for two runs side by side on two cores"""
    policy_precision: Literal["auto", "fp32", "bf16"] = "auto"
    """autocast precision of the CNN's convolutions (auto: bf16 on CUDA or a CPU with AMX, else fp32); the heads,
    the distribution and the losses always run in fp32"""

    # to be filled in runtime
    batch_size: int = 0
    """the batch size (computed in runtime)"""
    num_minibatches: int = 0
    """the number of mini-batches (computed in runtime)"""
    num_iterations: int = 0
    """the number of iterations (computed in runtime)"""


def validate(args: Args) -> Optional[str]:
    """Return one line saying what is wrong with the arguments, or None. Runs before any environment starts."""
    positive = ["total_timesteps", "num_envs", "num_steps", "minibatch_size", "update_epochs", "eval_episodes",
                "final_eval_episodes",
                "max_episode_steps", "learning_rate", "clip_coef"]  # fmt: skip
    for name in positive:
        if not getattr(args, name) > 0:
            return f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}"
    for name in ["eval_interval", "early_stop_patience", "checkpoint_interval", "image_interval", "alpha", "beta",
                 "gamma_c", "ent_coef", "vf_coef", "max_grad_norm"]:  # fmt: skip
        if not getattr(args, name) >= 0:
            return f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}"
    if not (0 < args.gamma <= 1 and 0 <= args.gae_lambda <= 1):
        return f"need 0 < --gamma <= 1 and 0 <= --gae-lambda <= 1, got {args.gamma} and {args.gae_lambda}"
    if args.policy_input_size < 36:
        return f"--policy-input-size must be >= 36 for the Nature CNN, got {args.policy_input_size}"
    if args.width < 16 or args.height < 16:
        return f"--width/--height must be >= 16, got {args.width}x{args.height}"
    if args.threads < 0:
        return f"--threads must be >= 0 (0: torch's default), got {args.threads}"
    batch = args.num_envs * args.num_steps
    if batch % args.minibatch_size:
        return (
            f"the batch num_envs * num_steps = {args.num_envs} * {args.num_steps} = {batch} does not split into "
            f"minibatches of {args.minibatch_size}"
        )
    if args.total_timesteps < batch:
        return f"--total-timesteps {args.total_timesteps} is less than one batch ({batch} = num_envs * num_steps)"
    if args.target_kl is not None and not args.target_kl > 0:
        return f"--target-kl must be > 0, got {args.target_kl}"
    try:
        check_targets(tuple(args.targets))
        check_scene(args.scene, args.backend)  # "auto": either backend's scenes; checked again once resolved
    except ValueError as e:
        return str(e)
    if args.resume is not None and not os.path.isfile(args.resume):
        return f"--resume {args.resume}: no such checkpoint file"
    return None


def compute_reward(info, alpha, beta, gamma_c):
    """The paper's reward from the env's step info: alpha * delta_d + beta * success - gamma_c * collision."""
    delta_d = np.asarray(info["delta_d"], dtype=np.float64)
    success = np.asarray(info["success"], dtype=np.float64)
    collision = np.asarray(info["collision"], dtype=np.float64)
    return alpha * delta_d + beta * success - gamma_c * collision


def step_info(infos, done):
    """This step's delta_d/success/collision per env, and the stats of the episodes that ended.

    With AutoresetMode.SAME_STEP an env that just finished reports its *reset* info at the top level and this
    step's info under infos["final_info"] (gymnasium batches both dicts; `_key` arrays say which env has the key).
    """
    final = infos.get("final_info", {})
    n = len(done)
    out = {}
    for key in ("delta_d", "success", "collision"):
        top = np.asarray(infos.get(key, np.zeros(n)), dtype=np.float64)
        fin = np.asarray(final.get(key, np.zeros(n)), dtype=np.float64)
        out[key] = np.where(done, fin, top)
    episodes = [None] * n
    if "episode" in final:
        for i in np.nonzero(final["_episode"])[0]:
            episodes[i] = {k: v[i] for k, v in final["episode"].items() if not k.startswith("_")}
    return out, episodes


def compute_gae(rewards, values, terminations, truncations, final_values, next_value, gamma, gae_lambda):
    """GAE(lambda) over a (num_steps, num_envs) rollout; returns (advantages, returns).

    terminations[t] / truncations[t]: the episode ended after action t (success / time limit). An ended episode
    cuts the trace (nextnonterminal = 0), like CleanRL; but a time-limit truncation is not a real end, so its
    step's target is r_t + gamma * V(final_obs) (final_values[t], the value of the observation the env returned
    before its autoreset), not r_t alone. A termination bootstraps nothing. next_value: V(next_obs) after the
    last step, used unless that step ended an episode.
    """
    num_steps = rewards.shape[0]
    dones = torch.maximum(terminations, truncations)
    bootstrap = gamma * final_values * truncations * (1.0 - terminations)
    advantages = torch.zeros_like(rewards)
    lastgaelam = 0
    for t in reversed(range(num_steps)):
        nextnonterminal = 1.0 - dones[t]
        nextvalues = next_value if t == num_steps - 1 else values[t + 1]
        delta = rewards[t] + bootstrap[t] + gamma * nextvalues * nextnonterminal - values[t]
        advantages[t] = lastgaelam = delta + gamma * gae_lambda * nextnonterminal * lastgaelam
    returns = advantages + values
    return advantages, returns


def ppo_loss(
    newlogprob, oldlogprob, advantages, newvalue, oldvalue, returns, entropy, clip_coef, clip_vloss=True, norm_adv=True
):
    """Clipped surrogate, (clipped) value loss, entropy and the diagnostics, as in CleanRL's update loop.

    Returns pg_loss, v_loss, entropy_loss, old_approx_kl, approx_kl, clipfrac; the loss to minimise is
    pg_loss - ent_coef * entropy_loss + vf_coef * v_loss.
    """
    logratio = newlogprob - oldlogprob
    ratio = logratio.exp()
    with torch.no_grad():
        # calculate approx_kl http://joschu.net/blog/kl-approx.html
        old_approx_kl = (-logratio).mean()
        approx_kl = ((ratio - 1) - logratio).mean()
        clipfrac = ((ratio - 1.0).abs() > clip_coef).float().mean()
    if norm_adv:
        advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    pg_loss1 = -advantages * ratio
    pg_loss2 = -advantages * torch.clamp(ratio, 1 - clip_coef, 1 + clip_coef)
    pg_loss = torch.max(pg_loss1, pg_loss2).mean()
    newvalue = newvalue.view(-1)
    if clip_vloss:
        v_loss_unclipped = (newvalue - returns) ** 2
        v_clipped = oldvalue + torch.clamp(newvalue - oldvalue, -clip_coef, clip_coef)
        v_loss_clipped = (v_clipped - returns) ** 2
        v_loss = 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()
    else:
        v_loss = 0.5 * ((newvalue - returns) ** 2).mean()
    return pg_loss, v_loss, entropy.mean(), old_approx_kl, approx_kl, clipfrac


def prev_action_index(action, failed, first):
    """The policy's previous-action input per env: 0 at an episode's first step, else 1 + 2 * action + failed."""
    return np.where(first, 0, 1 + 2 * np.asarray(action, dtype=np.int64) + np.asarray(failed, dtype=np.int64))


def policy_view(rgb, size, device):
    """(N, H, W, 3) uint8 frames -> (N, 3, size, size) uint8 on device: the CNN's input. Area resize (block means
    when H and W are multiples of size), rounded back to uint8 so rollout storage stays small."""
    x = torch.as_tensor(np.asarray(rgb), device=device).permute(0, 3, 1, 2)
    if tuple(x.shape[-2:]) == (size, size):
        return x.contiguous()
    return F.interpolate(x.float(), size=(size, size), mode="area").round_().to(torch.uint8)


def layer_init(layer, std=np.sqrt(2), bias_const=0.0):
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    """Nature CNN over the RGB frame at the policy's input size (64x64 -> 64x4x4) + an embedding of the target type
    -> policy and value. precision "bf16" autocasts the convolutions only. With prev_action, an embedding of
    prev_action_index() joins the target's (without, the prev argument is ignored)."""

    def __init__(self, envs, input_size, precision="fp32", embed_dim=32, prev_action=False):
        super().__init__()
        obs_space = envs.single_observation_space
        h, w, c = input_size, input_size, obs_space["rgb"].shape[2]
        self.precision = precision
        self.network = nn.Sequential(
            layer_init(nn.Conv2d(c, 32, 8, stride=4)),
            nn.ReLU(),
            layer_init(nn.Conv2d(32, 64, 4, stride=2)),
            nn.ReLU(),
            layer_init(nn.Conv2d(64, 64, 3, stride=1)),
            nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            n_flat = self.network(torch.zeros(1, c, h, w)).shape[1]
        self.target_embedding = nn.Embedding(obs_space["target"].n, embed_dim)
        n_actions = envs.single_action_space.n
        self.prev_embedding = nn.Embedding(1 + 2 * n_actions, embed_dim) if prev_action else None
        self.trunk = nn.Sequential(layer_init(nn.Linear(n_flat + embed_dim * (1 + prev_action), 512)), nn.ReLU())
        self.actor = layer_init(nn.Linear(512, envs.single_action_space.n), std=0.01)
        self.critic = layer_init(nn.Linear(512, 1), std=1)

    def hidden(self, rgb, target, prev=None):
        """rgb: (B, 3, S, S) uint8 tensor from policy_view(); target, prev: (B,) int64 tensors."""
        with torch.autocast(rgb.device.type, dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            x = self.network(rgb.float() / 255.0)
        x = [x.float(), self.target_embedding(target)]
        if self.prev_embedding is not None:
            x.append(self.prev_embedding(prev))
        return self.trunk(torch.cat(x, dim=1))

    def get_value(self, rgb, target, prev=None):
        return self.critic(self.hidden(rgb, target, prev))

    def get_action_and_value(self, rgb, target, action=None, prev=None):
        hidden = self.hidden(rgb, target, prev)
        logits = self.actor(hidden)
        probs = Categorical(logits=logits)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action), probs.entropy(), self.critic(hidden)


def evaluate(agent, env, args, device, episodes, video_path=None):
    """Run `episodes` held-out episodes (reset seeds 10**6 + k); return the paper's four metrics.

    The policy is sampled (or argmax with --eval-deterministic) with its own generator, so evaluating does not
    change the training RNG streams. With video_path the first episode is written there as mp4.
    """
    generator = torch.Generator().manual_seed(args.seed)
    returns, successes, nav_effs, attempts, per_episode = [], [], [], [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED_OFFSET + k)
        video = None
        if video_path is not None and k == 0:
            import cv2

            video = cv2.VideoWriter(
                video_path, cv2.VideoWriter_fourcc(*"mp4v"), env.metadata["render_fps"], (args.width, args.height)
            )
        ep_return, done, prev = 0.0, False, torch.zeros(1, dtype=torch.long, device=device)
        while not done:
            if video is not None:
                video.write(obs["rgb"][:, :, ::-1])  # opencv wants BGR
            rgb = policy_view(obs["rgb"][None], args.policy_input_size, device)
            target = torch.as_tensor([obs["target"]], device=device)
            with torch.no_grad():
                logits = agent.actor(agent.hidden(rgb, target, prev)).cpu()
            if args.eval_deterministic:
                action = int(logits.argmax(dim=1))
            else:
                action = int(torch.multinomial(torch.softmax(logits, dim=1), 1, generator=generator))
            obs, _, terminated, truncated, info = env.step(action)
            prev = torch.as_tensor(prev_action_index([action], [info["collision"]], False), device=device)
            ep_return += float(compute_reward(info, args.alpha, args.beta, args.gamma_c))
            done = terminated or truncated
        if video is not None:
            video.write(obs["rgb"][:, :, ::-1])
            video.release()
        ep = info["episode"]
        per_episode.append(
            dict(
                reset_seed=EVAL_SEED_OFFSET + k, episode_return=ep_return, **{key: ep[key] for key in EPISODE_LOG_KEYS}
            )
        )
        returns.append(ep_return)
        successes.append(bool(ep["success"]))
        if ep["success"]:
            nav_effs.append(float(ep["navigation_efficiency"]))
            attempts.append(float(ep["interaction_attempts"]))
    return dict(
        success_rate=100.0 * float(np.mean(successes)),
        avg_cumulative_reward=float(np.mean(returns)),
        # over successful episodes only; null in eval.json (nan in TensorBoard) when none succeeded
        navigation_efficiency=float(np.mean(nav_effs)) if nav_effs else None,
        interaction_efficiency=float(np.mean(attempts)) if attempts else None,
        episodes=episodes,
        per_episode=per_episode,  # one record per episode k: which target, whether it was taken, how long it took
    )


def rng_states():
    """The RNG states as tensors and plain lists (numpy's key array as an int64 tensor), so that
    torch.load(weights_only=True) reads them back."""
    version, internal, gauss_next = random.getstate()
    name, keys, pos, has_gauss, cached_gaussian = np.random.get_state()
    return dict(
        python=[version, list(internal), gauss_next],
        numpy=[name, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, cached_gaussian],
        torch=torch.get_rng_state(),
        cuda=torch.cuda.get_rng_state_all() if torch.cuda.is_available() else None,
    )


def set_rng_states(rng, device):
    """Undo rng_states(); the CUDA states only where this run is on CUDA."""
    version, internal, gauss_next = rng["python"]
    random.setstate((version, tuple(internal), gauss_next))
    name, keys, pos, has_gauss, cached_gaussian = rng["numpy"]
    np.random.set_state((name, np.asarray(keys, dtype=np.uint32), pos, has_gauss, cached_gaussian))
    torch.set_rng_state(rng["torch"])
    if rng["cuda"] is not None and device.type == "cuda":
        torch.cuda.set_rng_state_all(rng["cuda"])


CHECKPOINT_KEYS = ("model", "optimizer", "global_step", "iteration", "args", "run_name", "rng", "best_success",
                   "evals_since_best", "next_eval_step")  # fmt: skip
ZIP_MAGIC = b"PK\x03\x04"  # torch.save writes a zip archive
# checkpoints written before the RNG states were stored as tensors and lists hold numpy's state as an ndarray
LEGACY_NUMPY_GLOBALS = [np._core.multiarray._reconstruct, np.ndarray, np.dtype, np.dtypes.UInt32DType]


def save_checkpoint(path, agent, optimizer, args, run_name, global_step, iteration, extra):
    """Everything needed to continue the run: weights, optimizer, counters, RNG states, args (nanoGPT-style)."""
    checkpoint = dict(
        model=agent.state_dict(),
        optimizer=optimizer.state_dict(),
        global_step=global_step,
        iteration=iteration,
        args=asdict(args),
        run_name=run_name,
        script=os.path.basename(__file__),
        rng=rng_states(),
        **extra,
    )
    torch.save(checkpoint, path + ".tmp")
    os.replace(path + ".tmp", path)  # never leave a half-written checkpoint behind


def load_checkpoint(path):
    """save_checkpoint()'s dict, read with weights_only=True; a ValueError of one line naming the file and what is
    wrong when it is not one (corrupt, truncated, or a foreign file)."""
    with open(path, "rb") as f:
        if f.read(4) != ZIP_MAGIC:
            raise ValueError(
                f"--resume {path}: not a checkpoint written by torch.save (corrupt, or another kind of file)"
            )
    try:
        with warnings.catch_warnings(), torch.serialization.safe_globals(LEGACY_NUMPY_GLOBALS):
            warnings.simplefilter("ignore")  # the weights-only unpickler warns about some foreign pickles
            checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:  # a whole archive, but of objects other than tensors and plain values
        unsupported = re.search(r"Unsupported (global: GLOBAL \S+|operand \d+)", str(e))
        raise ValueError(
            f"--resume {path}: holds objects other than tensors and plain values, which "
            f"torch.load(weights_only=True) refuses ({unsupported[0] if unsupported else 'pickle'})"
        ) from None
    except Exception as e:  # the zip reader's RuntimeError, EOFError, ...
        reason = str(e).split(".")[0] or "the file ends too early"
        raise ValueError(f"--resume {path}: truncated or corrupt ({type(e).__name__}: {reason})") from None
    script = os.path.basename(__file__)
    missing = [key for key in CHECKPOINT_KEYS if not isinstance(checkpoint, dict) or key not in checkpoint]
    if missing or not isinstance(checkpoint["args"], dict):
        what = f"missing {', '.join(missing)}" if missing else "its args are not a dict"
        raise ValueError(f"--resume {path}: not a checkpoint of {script} ({what})")
    if checkpoint.get("script", script) != script:
        raise ValueError(f"--resume {path}: written by {checkpoint['script']}, not {script}")
    return checkpoint


def fail(message, status=2):
    print(f"{os.path.basename(__file__)}: error: {message}", file=sys.stderr)
    sys.exit(status)


if __name__ == "__main__":
    args = tyro.cli(Args)
    checkpoint = None
    if args.resume is not None:
        if not os.path.isfile(args.resume):
            fail(f"--resume {args.resume}: no such checkpoint file")
        try:
            checkpoint = load_checkpoint(args.resume)
        except ValueError as e:
            fail(str(e))
        # the checkpoint's arguments are the defaults; flags given now (e.g. a larger --total-timesteps) override them
        saved = {k: v for k, v in checkpoint["args"].items() if k in Args.__dataclass_fields__}
        saved["targets"] = tuple(saved["targets"])
        args = tyro.cli(Args, default=Args(**{**saved, "resume": args.resume}))
    problem = validate(args)
    if problem:
        fail(problem)
    if args.track:
        try:
            import wandb
        except ImportError:
            fail("--track needs Weights and Biases: pip install wandb")
    args.batch_size = int(args.num_envs * args.num_steps)
    args.num_minibatches = int(args.batch_size // args.minibatch_size)
    args.num_iterations = args.total_timesteps // args.batch_size
    try:
        args.backend = resolve_backend(args.backend)  # the one that runs, recorded in run_name and hyperparameters
        check_scene(args.scene, args.backend)
    except (BackendUnavailable, ValueError) as e:
        fail(str(e), status=1)
    if checkpoint is not None:
        run_name = checkpoint["run_name"]
    else:
        run_name = f"{args.scene}__{args.exp_name}__{args.backend}__{args.seed}__{int(time.time())}"
    run_dir = f"runs/{run_name}"
    if args.track:
        wandb.init(
            project=args.wandb_project_name,
            entity=args.wandb_entity,
            sync_tensorboard=True,
            config=vars(args),
            name=run_name,
            id=re.sub(r"[^A-Za-z0-9_-]", "-", run_name)[-64:],
            resume="allow",
            save_code=True,
        )
    start_step = 0 if checkpoint is None else checkpoint["global_step"]
    # purge_step: a resumed run drops whatever the crashed run logged after its checkpoint
    writer = SummaryWriter(run_dir, purge_step=None if checkpoint is None else start_step + 1)
    writer.add_text(
        "hyperparameters",
        "|param|value|\n|-|-|\n%s" % ("\n".join([f"|{key}|{value}|" for key, value in vars(args).items()])),
        start_step,
    )

    # TRY NOT TO MODIFY: seeding
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.backends.cudnn.deterministic = args.torch_deterministic

    device = torch.device("cuda" if torch.cuda.is_available() and args.cuda else "cpu")
    if args.threads:
        torch.set_num_threads(args.threads)
    allocator = hardware.keep_freed_memory()  # exact; the minibatches' tensors stop page-faulting in
    precision = hardware.resolve_precision(args.policy_precision, device)  # "auto" resolved here, on this machine
    speed_settings = dict(
        policy_input_size=args.policy_input_size,
        render_size=f"{args.width}x{args.height}",
        threads=torch.get_num_threads(),
        policy_precision=precision,
        device=str(device),
        cpu=hardware.describe(),
        allocator=allocator,
        env_pose_cache=pose_store.describe() if args.backend == "minithor" else "none (AI2-THOR answers itself)",
    )
    writer.add_text("perf/settings", "  \n".join(f"{k}: {v}" for k, v in speed_settings.items()), start_step)

    # env setup. SAME_STEP autoreset: a finished env is reset inside step() and infos["final_obs"] holds the
    # observation the episode ended on, which the truncation bootstrap needs.
    env_kwargs = dict(
        width=args.width, height=args.height, max_episode_steps=args.max_episode_steps, targets=args.targets
    )
    try:
        envs = gym.vector.SyncVectorEnv(
            [make_env(args.scene, args.backend, args.seed, i, **env_kwargs) for i in range(args.num_envs)],
            autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
        )
        eval_env = ThorPickupEnv(scene=args.scene, backend=args.backend, **env_kwargs)
    except ValueError as e:
        fail(str(e))
    assert isinstance(envs.single_action_space, gym.spaces.Discrete), "only discrete action space is supported"

    agent = Agent(envs, args.policy_input_size, precision, prev_action=args.prev_action).to(device)
    optimizer = optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    # ALGO Logic: Storage setup
    rgb_shape = (3, args.policy_input_size, args.policy_input_size)  # policy_view()'s output
    obs_rgb = torch.zeros((args.num_steps, args.num_envs) + rgb_shape, dtype=torch.uint8, device=device)
    obs_target = torch.zeros((args.num_steps, args.num_envs), dtype=torch.long, device=device)
    obs_prev = torch.zeros((args.num_steps, args.num_envs), dtype=torch.long, device=device)  # prev_action_index()
    actions = torch.zeros((args.num_steps, args.num_envs) + envs.single_action_space.shape).to(device)
    logprobs = torch.zeros((args.num_steps, args.num_envs)).to(device)
    rewards = torch.zeros((args.num_steps, args.num_envs)).to(device)
    terminations = torch.zeros((args.num_steps, args.num_envs)).to(device)
    truncations = torch.zeros((args.num_steps, args.num_envs)).to(device)
    final_values = torch.zeros((args.num_steps, args.num_envs)).to(device)
    values = torch.zeros((args.num_steps, args.num_envs)).to(device)

    global_step, start_iteration = 0, 1
    best_success, evals_since_best = -1.0, 0
    next_eval_step = args.eval_interval if args.eval_interval else math.inf
    reset_seed = args.seed
    if checkpoint is not None:
        try:
            agent.load_state_dict(checkpoint["model"])
            optimizer.load_state_dict(checkpoint["optimizer"])
        except (RuntimeError, ValueError, KeyError) as e:  # right keys, wrong shapes: another agent's checkpoint
            fail(f"--resume {args.resume}: does not fit this agent ({' '.join(str(e).split())[:300]})")
        global_step, start_iteration = checkpoint["global_step"], checkpoint["iteration"] + 1
        best_success, evals_since_best = checkpoint["best_success"], checkpoint["evals_since_best"]
        next_eval_step = checkpoint["next_eval_step"] if args.eval_interval else math.inf
        set_rng_states(checkpoint["rng"], device)
        # the simulators' state is not in the checkpoint: the episodes in progress are dropped and new ones
        # start from seeds that differ from the first run's
        reset_seed = args.seed + global_step
        print(f"resuming {run_name} from global_step={global_step} (iteration {start_iteration})")

    stop_signal = []

    def on_signal(signum, frame):
        # only set a flag: the checkpoint is written at the end of the iteration, where the state is consistent
        stop_signal.append(signum)
        signal.signal(signum, signal.SIG_DFL)  # a second Ctrl-C kills at once

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    def checkpoint_now(iteration):
        save_checkpoint(
            f"{run_dir}/checkpoint.pt",
            agent,
            optimizer,
            args,
            run_name,
            global_step,
            iteration,
            dict(best_success=best_success, evals_since_best=evals_since_best, next_eval_step=next_eval_step),
        )

    def run_eval(episodes, final=False):
        global best_success, evals_since_best
        video_path = None
        if args.capture_video:
            os.makedirs(f"videos/{run_name}", exist_ok=True)
            video_path = f"videos/{run_name}/eval_step{global_step}.mp4"
        agent.eval()
        t_eval = time.perf_counter()
        metrics = evaluate(agent, eval_env, args, device, episodes, video_path)
        agent.train()
        metrics.update(
            global_step=global_step,
            scene=args.scene,
            backend=args.backend,
            seed=args.seed,
            exp_name=args.exp_name,
            final=final,
            eval_seconds=round(time.perf_counter() - t_eval, 1),
            **speed_settings,
        )
        if args.backend == "minithor":  # what the envs' pose-answer file did so far, not only where it is
            metrics["env_pose_cache"] = pose_store.describe()
        with open(f"{run_dir}/eval.json", "w") as f:
            json.dump(metrics, f, indent=2)
        for key in ("success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency"):
            value = metrics[key]
            writer.add_scalar(f"eval/{key}", math.nan if value is None else value, global_step)
        writer.add_scalar("perf/eval_s", metrics["eval_seconds"], global_step)  # wall time of this evaluation
        print(
            f"eval global_step={global_step}, success_rate={metrics['success_rate']:.1f}%, "
            f"avg_cumulative_reward={metrics['avg_cumulative_reward']:.2f}"
        )
        if metrics["success_rate"] > best_success:
            best_success, evals_since_best = metrics["success_rate"], 0
        else:
            evals_since_best += 1

    # TRY NOT TO MODIFY: start the game
    start_time = time.time()
    next_obs, _ = envs.reset(seed=reset_seed)
    next_rgb = policy_view(next_obs["rgb"], args.policy_input_size, device)
    next_target = torch.as_tensor(next_obs["target"], device=device)
    next_prev = torch.zeros(args.num_envs, dtype=torch.long, device=device)  # every env at its episode's first step
    ep_return = np.zeros(args.num_envs)
    ep_terms = np.zeros((args.num_envs, 3))  # alpha * delta_d, beta * success, -gamma_c * collision
    iteration, stopped_early = start_iteration - 1, False
    # environment steps with an ETA, on a terminal only (quiet in logs and CI, where the print lines below are enough)
    progress = tqdm(
        total=args.num_iterations * args.batch_size, initial=global_step, unit="step", disable=not sys.stderr.isatty()
    )

    for iteration in range(start_iteration, args.num_iterations + 1):
        # Annealing the rate if instructed to do so.
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / args.num_iterations
            lrnow = frac * args.learning_rate
            optimizer.param_groups[0]["lr"] = lrnow

        env_time, forward_time, finished = 0.0, 0.0, []
        for step in range(0, args.num_steps):
            global_step += args.num_envs
            progress.update(args.num_envs)
            obs_rgb[step] = next_rgb
            obs_target[step] = next_target
            obs_prev[step] = next_prev

            # ALGO LOGIC: action logic
            t0 = time.perf_counter()
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_rgb, next_target, prev=next_prev)
                values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob
            forward_time += time.perf_counter() - t0

            # TRY NOT TO MODIFY: execute the game and log data.
            t0 = time.perf_counter()
            next_obs, _, terminated, truncated, infos = envs.step(action.cpu().numpy())
            env_time += time.perf_counter() - t0
            done = np.logical_or(terminated, truncated)
            info, episodes = step_info(infos, done)
            reward = compute_reward(info, args.alpha, args.beta, args.gamma_c)
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32, device=device)
            terminations[step] = torch.as_tensor(terminated, dtype=torch.float32, device=device)
            truncations[step] = torch.as_tensor(truncated, dtype=torch.float32, device=device)
            next_rgb = policy_view(next_obs["rgb"], args.policy_input_size, device)
            next_target = torch.as_tensor(next_obs["target"], device=device)
            step_prev = prev_action_index(action.cpu().numpy(), info["collision"], False)  # what the next obs follows
            next_prev = torch.as_tensor(np.where(done, 0, step_prev), device=device)  # a reset env starts afresh

            # bootstrap time-limit truncations: V(final_obs), the observation before the autoreset
            final_values[step] = 0.0
            cut = np.nonzero(truncated & ~terminated)[0]
            if len(cut):
                final_rgb = policy_view(
                    np.stack([infos["final_obs"][i]["rgb"] for i in cut]), args.policy_input_size, device
                )
                final_target = torch.as_tensor([infos["final_obs"][i]["target"] for i in cut], device=device)
                with torch.no_grad():
                    final_values[step, torch.as_tensor(cut, device=device)] = agent.get_value(
                        final_rgb, final_target, torch.as_tensor(step_prev[cut], device=device)
                    ).flatten()

            ep_return += reward
            ep_terms += np.stack(
                [args.alpha * info["delta_d"], args.beta * info["success"], -args.gamma_c * info["collision"]], axis=1
            )
            for i in np.nonzero(done)[0]:
                ep = episodes[i]
                print(f"global_step={global_step}, episodic_return={ep_return[i]:.2f}, success={ep['success']}")
                writer.add_scalar("charts/episodic_return", ep_return[i], global_step)
                writer.add_scalar("charts/episodic_length", ep["length"], global_step)
                writer.add_scalar("charts/reward_delta_d", ep_terms[i, 0], global_step)
                writer.add_scalar("charts/reward_success", ep_terms[i, 1], global_step)
                writer.add_scalar("charts/reward_collision", ep_terms[i, 2], global_step)
                finished.append(ep)
                ep_return[i], ep_terms[i] = 0.0, 0.0

        # task metrics of the episodes that ended in this rollout
        if finished:
            successes = [ep for ep in finished if ep["success"]]
            writer.add_scalar("charts/success_rate", 100.0 * len(successes) / len(finished), global_step)
            writer.add_scalar(
                "charts/navigation_efficiency",
                np.mean([ep["navigation_efficiency"] for ep in successes]) if successes else math.nan,
                global_step,
            )
            writer.add_scalar(
                "charts/interaction_attempts", np.mean([ep["interaction_attempts"] for ep in finished]), global_step
            )
            writer.add_scalar("charts/wrong_pickups", np.mean([ep["wrong_pickups"] for ep in finished]), global_step)
            writer.add_scalar("charts/collisions", np.mean([ep["collisions"] for ep in finished]), global_step)
        if iteration == start_iteration or (args.image_interval and iteration % args.image_interval == 0):
            writer.add_image("images/first_person", next_obs["rgb"][0], global_step, dataformats="HWC")

        # bootstrap value if not done
        with torch.no_grad():
            next_value = agent.get_value(next_rgb, next_target, next_prev).reshape(1, -1)
            advantages, returns = compute_gae(
                rewards, values, terminations, truncations, final_values, next_value, args.gamma, args.gae_lambda
            )

        # flatten the batch
        b_rgb = obs_rgb.reshape((-1,) + rgb_shape)
        b_target = obs_target.reshape(-1)
        b_prev = obs_prev.reshape(-1)
        b_logprobs = logprobs.reshape(-1)
        b_actions = actions.reshape((-1,) + envs.single_action_space.shape)
        b_advantages = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = values.reshape(-1)

        # Optimizing the policy and value network
        t0 = time.perf_counter()
        b_inds = np.arange(args.batch_size)
        clipfracs = []
        for epoch in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for start in range(0, args.batch_size, args.minibatch_size):
                end = start + args.minibatch_size
                mb_inds = b_inds[start:end]

                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_rgb[mb_inds], b_target[mb_inds], b_actions.long()[mb_inds], b_prev[mb_inds]
                )
                pg_loss, v_loss, entropy_loss, old_approx_kl, approx_kl, clipfrac = ppo_loss(
                    newlogprob,
                    b_logprobs[mb_inds],
                    b_advantages[mb_inds],
                    newvalue,
                    b_values[mb_inds],
                    b_returns[mb_inds],
                    entropy,
                    args.clip_coef,
                    args.clip_vloss,
                    args.norm_adv,
                )
                clipfracs += [clipfrac.item()]
                loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef

                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

            if args.target_kl is not None and approx_kl > args.target_kl:
                break
        update_time = time.perf_counter() - t0

        y_pred, y_true = b_values.cpu().numpy(), b_returns.cpu().numpy()
        var_y = np.var(y_true)
        explained_var = np.nan if var_y == 0 else 1 - np.var(y_true - y_pred) / var_y

        # TRY NOT TO MODIFY: record rewards for plotting purposes
        writer.add_scalar("charts/learning_rate", optimizer.param_groups[0]["lr"], global_step)
        writer.add_scalar("losses/value_loss", v_loss.item(), global_step)
        writer.add_scalar("losses/policy_loss", pg_loss.item(), global_step)
        writer.add_scalar("losses/entropy", entropy_loss.item(), global_step)
        writer.add_scalar("losses/old_approx_kl", old_approx_kl.item(), global_step)
        writer.add_scalar("losses/approx_kl", approx_kl.item(), global_step)
        writer.add_scalar("losses/clipfrac", np.mean(clipfracs), global_step)
        writer.add_scalar("losses/explained_variance", explained_var, global_step)
        sps = int((global_step - start_step) / (time.time() - start_time))
        print("SPS:", sps)
        writer.add_scalar("charts/SPS", sps, global_step)
        writer.add_scalar("perf/env_step_ms", 1000.0 * env_time / args.num_steps, global_step)
        writer.add_scalar("perf/forward_ms", 1000.0 * forward_time / args.num_steps, global_step)
        writer.add_scalar("perf/update_ms", 1000.0 * update_time, global_step)
        if device.type == "cuda":
            peak_mb = torch.cuda.max_memory_allocated(device) / 2**20
        else:
            peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
        writer.add_scalar("perf/peak_memory_mb", peak_mb, global_step)

        if global_step >= next_eval_step:
            while next_eval_step <= global_step:
                next_eval_step += args.eval_interval
            run_eval(args.eval_episodes)
            if args.early_stop_patience and evals_since_best >= args.early_stop_patience:
                print(f"early stop: eval success has not improved for {evals_since_best} evaluations")
                stopped_early = True
        if stop_signal or stopped_early or (args.checkpoint_interval and iteration % args.checkpoint_interval == 0):
            checkpoint_now(iteration)
        if stop_signal:
            print(
                f"got signal {stop_signal[0]}: saved {run_dir}/checkpoint.pt at global_step={global_step}; "
                f"continue with --resume {run_dir}/checkpoint.pt"
            )
            break
        if stopped_early:
            break

    progress.close()
    if not stop_signal:
        run_eval(args.final_eval_episodes, final=True)  # always: its eval.json marks the run finished (sweep)
        checkpoint_now(iteration)
        if args.save_model:
            model_path = f"{run_dir}/{args.exp_name}.cleanrl_model"
            torch.save(agent.state_dict(), model_path)
            print(f"model saved to {model_path}")

    envs.close()
    eval_env.close()
    writer.close()
