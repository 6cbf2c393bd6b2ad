# PPO on the YOLO + SAM perception encoding + target type (the paper's agent); usage, tags and results in README.md
"""CleanRL-style PPO perception agent read top to bottom: ppo_baseline.py with the frozen perception/yolo_sam.py
between the frames and the CNN; run_utils.py holds the plumbing the two share.
Beyond CleanRL's ppo_atari.py: time-limit truncations are bootstrapped with V(final_obs) (compute_gae), the paper's
reward is computed from the env's step info (compute_reward), held-out evaluations write runs/<run_name>/eval.json,
and runs/<run_name>/checkpoint.pt resumes a run (model, Adam, counters, RNG states; episodes in progress restart).
"""

import math
import os
import random
import time
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torch.optim as optim
from torch.distributions.categorical import Categorical

import run_utils  # isort:skip
from perception.cache import default_cache_dir  # isort:skip
from perception.overlay import overlay  # isort:skip
from perception.weights import task_weights, weights_mismatch  # isort:skip
from perception.yolo_sam import Perception  # isort:skip

EVAL_EPISODES = 20  # episodes of each periodic evaluation (about +/- 10 points of binomial noise)
CHECKPOINT_INTERVAL = 10  # iterations between checkpoints (and one at the end and on SIGINT/SIGTERM)
IMAGE_INTERVAL = 25  # iterations between the first-person frames logged to TensorBoard
PERCEPTION_CACHE_MB = 2048  # exact per-frame detection cache (a 200k-step run at --conf 0.05 fills 512 MB by ~100k)


@dataclass
class Args:
    exp_name: str = os.path.basename(__file__)[: -len(".py")]
    """the name of this experiment"""
    seed: int = 1
    """seed of the experiment"""
    track: bool = False
    """if toggled, this experiment will be tracked with Weights and Biases ($WANDB_PROJECT, default thor-pickup)"""
    capture_video: bool = False
    """whether to write an H.264 mp4 of each evaluation's first episode under videos/<run_name>/"""
    resume: Optional[str] = None
    """path of a checkpoint.pt to continue from (same run directory, same global_step)"""
    eval_only: bool = False
    """only play the final evaluation of the --resume'd policy on --scene (any kitchen), into runs/eval/ (README)"""

    # Environment specific arguments
    scene: str = "FloorPlan1"
    """the kitchen(s): FloorPlanN, a comma list, or a split: train (FloorPlan1-20, one per episode) or paper (1-4)"""
    task: Literal["v1", "v2"] = "v2"
    """MiniThor v2 (no free wins, varied looks, held-out evaluation layouts), or v1, the committed v1 results' task"""
    render_size: Optional[int] = None
    """the frame's side in pixels, as the simulator renders it (default: the task's, v2 256, v1 128; README)"""
    policy_input_size: Optional[int] = None
    """the side of the CNN's square input, area-resized from the frame (default: the task's: v1 64, v2 96)"""
    backend: Literal["auto", "thor", "minithor"] = "auto"
    """the simulator: thor (AI2-THOR, needs Vulkan/X and its build), minithor (bundled), auto (thor if it can start)"""
    max_episode_steps: int = 200
    """episodes are truncated (and bootstrapped) after this many steps (the paper's 200)"""
    prev_action: bool = False
    """also feed the policy its last action and whether it failed (a bump leaves the frame as it was); off: the paper's"""
    obs: Literal["percept", "rgb+percept"] = "percept"
    """the CNN's input: the perception channels alone (the paper), or the RGB frame beside them (sees walls, floor)"""

    # Perception (frozen: not trained, not in the checkpoint; its settings are, with the other args)
    yolo_weights: str = ""
    """the ultralytics YOLO .pt (default: the project's MiniThor detector of --task; yolov5su.pt = official, online)"""
    sam_checkpoint: str = ""
    """the SAM checkpoint (default: the MiniThor SAM of --task), or Meta's sam_vit_b_01ec64.pth / vit_l / vit_h"""
    masks: Literal["sam", "box", "gt"] = "sam"
    """where the masks come from: sam (prompted by the boxes), box (filled boxes), gt (the simulator's, ablation)"""
    detections: Literal["yolo", "gt"] = "yolo"
    """where the boxes come from: yolo, or gt (the simulator's objects of the target types, ablation)"""
    encoding: str = ""
    """the CNN's channels (perception/encoding.py): semantic (v2's default: target, pickupables, structure,
    confidence), targets (v1's: target, its types, confidence), vocabulary, semantic+outlines"""
    conf: float = 0.05
    """the detector's confidence threshold (the CONF channel gives the policy each detection's score)"""

    # Reward: alpha * delta_d + beta * success - gamma_c * c (c: failed or invalid actions, as --pickup-rule counts)
    alpha: float = 1.0
    """alpha, reward per metre of geodesic progress towards the target (delta_d)"""
    beta: float = 10.0
    """beta, reward for picking up the target (ends the episode)"""
    gamma_c: float = 0.01
    """gamma_c, penalty per unit of c (a blocked move or a look past its limit: 1; a pickup or drop: --pickup-rule)"""
    pickup_rule: Optional[str] = None
    """how interactions count in c: lenient, wrong-invalid, interaction-x10, interaction-x50; default: the task's"""

    # Evaluation on held-out episodes (reset seeds 10**6 + k, the same for every agent)
    eval_interval: int = 50_000
    """evaluate on 20 episodes every this many environment steps (0: only at the end)"""
    final_eval_episodes: int = 100
    """episodes of the final evaluation, written to eval.json (100 give about +/- 5 points of binomial noise)"""

    # Algorithm specific arguments
    total_timesteps: int = 1_000_000
    """total timesteps of the experiments"""
    learning_rate: float = 3e-4
    """the learning rate of the optimizer (annealed linearly to 0)"""
    num_envs: int = 8
    """the number of parallel game environments"""
    num_steps: int = 128
    """the number of steps to run in each environment per policy rollout"""
    gamma: float = 0.99
    """the discount factor gamma"""
    gae_lambda: float = 0.95
    """the lambda for the general advantage estimation"""
    minibatch_size: int = 64
    """the mini-batch size (num_envs * num_steps must be a multiple of it)"""
    update_epochs: int = 4
    """the K epochs to update the policy"""
    clip_coef: float = 0.2
    """the surrogate clipping coefficient (also clips the value loss)"""
    ent_coef: float = 0.01
    """coefficient of the entropy"""
    vf_coef: float = 0.5
    """coefficient of the value function"""
    max_grad_norm: float = 0.5
    """the maximum norm for the gradient clipping"""

    # Machine (recorded in perf/settings and eval.json: they change SPS, not the algorithm)
    threads: int = 0
    """torch CPU threads (0: torch's default, one per core); 1 for two runs side by side on two cores"""
    precision: Literal["auto", "fp32", "bf16"] = "auto"
    """autocast precision of the CNN's convolutions (auto: bf16 on CUDA or a CPU with AMX, else fp32)"""


def compute_reward(info, alpha, beta, gamma_c):
    """The paper's reward from the env's step info: alpha * delta_d + beta * success - gamma_c * c (info["c"])."""
    delta_d, success, c = (np.asarray(info[key], dtype=np.float64) for key in ("delta_d", "success", "c"))
    return alpha * delta_d + beta * success - gamma_c * c


def step_info(infos, done):
    """This step's delta_d/success/collision/c per env, and the stats of the episodes that ended. With SAME_STEP
    autoreset, an env that just finished reports its *reset* info at the top level and this step's info under
    infos["final_info"] (gymnasium batches both dicts; `_key` arrays say which env has the key)."""
    final = infos.get("final_info", {})
    n = len(done)
    out = {}
    for key in ("delta_d", "success", "collision", "c"):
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


def ppo_loss(newlogprob, oldlogprob, advantages, newvalue, oldvalue, returns, entropy, clip_coef):
    """CleanRL's clipped surrogate with per-minibatch advantage normalisation, clipped value loss and entropy.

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
    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    pg_loss1 = -advantages * ratio
    pg_loss2 = -advantages * torch.clamp(ratio, 1 - clip_coef, 1 + clip_coef)
    pg_loss = torch.max(pg_loss1, pg_loss2).mean()
    newvalue = newvalue.view(-1)
    v_loss_unclipped = (newvalue - returns) ** 2
    v_clipped = oldvalue + torch.clamp(newvalue - oldvalue, -clip_coef, clip_coef)
    v_loss_clipped = (v_clipped - returns) ** 2
    v_loss = 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()
    return pg_loss, v_loss, entropy.mean(), old_approx_kl, approx_kl, clipfrac


def prev_action_index(action, failed, first):
    """The policy's previous-action input per env: 0 at an episode's first step, else 1 + 2 * action + failed."""
    return np.where(first, 0, 1 + 2 * np.asarray(action, dtype=np.int64) + np.asarray(failed, dtype=np.int64))


def perceive(perception, frames, target, gt, size, with_rgb):
    """The CNN's input: the encoding (computed at the frame's size) area-resized to size x size, with the RGB frame
    as 3 more channels when with_rgb, as uint8 (B, C, size, size) = round(255 x value): plenty for 0/1 masks and a
    confidence. Returns (that, the per-frame detections it was made of, for overlay())."""
    frames = np.asarray(frames)
    x, dets = perception.encode(frames, np.asarray(target), gt, return_detections=True)
    x = x.float() * 255.0
    if with_rgb:
        x = torch.cat([x, torch.as_tensor(frames, device=x.device).permute(0, 3, 1, 2).float()], dim=1)
    if tuple(x.shape[-2:]) != (size, size):
        x = F.interpolate(x, size=(size, size), mode="area")
    return x.round_().to(torch.uint8), dets


def layer_init(layer, std=np.sqrt(2), bias_const=0.0):
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    """Nature CNN over the policy's C x S x S uint8 input (S = 64 -> 64x4x4) + an embedding of the target type ->
    policy and value. precision "bf16" autocasts the convolutions only. With prev_action, an embedding of prev_action_index()
    joins the target's (without, the prev argument is ignored)."""

    def __init__(self, envs, num_channels, input_size, precision="fp32", prev_action=False, embed_dim=32):
        super().__init__()
        obs_space = envs.single_observation_space
        h, w, c = input_size, input_size, num_channels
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

    def hidden(self, view, target, prev=None):
        """view: (B, C, S, S) uint8, the policy's input; target, prev: (B,) int64 tensors."""
        with torch.autocast(view.device.type, dtype=torch.bfloat16, enabled=self.precision == "bf16"):
            x = self.network(view.float() / 255.0)
        x = [x.float(), self.target_embedding(target)]
        if self.prev_embedding is not None:
            x.append(self.prev_embedding(prev))
        return self.trunk(torch.cat(x, dim=1))

    def get_value(self, view, target, prev=None):
        return self.critic(self.hidden(view, target, prev))

    def get_action_and_value(self, view, target, action=None, prev=None):
        hidden = self.hidden(view, target, prev)
        logits = self.actor(hidden)
        probs = Categorical(logits=logits)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action), probs.entropy(), self.critic(hidden)


def make_perception(args, checkpoint, device, precision):
    """The frozen perception of the run (eval mode, no grad, not in the optimizer), built before seeding (building
    draws from torch's RNG); a resumed policy keeps the weights and encoding it was trained with. Bad weights or a
    mismatch stop the script in one line, before any run directory."""
    try:
        yolo_weights, sam_checkpoint = task_weights(args.task, args.yolo_weights, args.sam_checkpoint)
        perception = Perception(
            yolo_weights=yolo_weights, sam_checkpoint=sam_checkpoint, masks=args.masks, conf=args.conf,
            detections=args.detections, device=device, precision=precision, runtime="auto",
            cache_bytes=PERCEPTION_CACHE_MB * 2**20, cache_dir=str(default_cache_dir()), encoding=args.encoding,
        )  # fmt: skip
    except (FileNotFoundError, ValueError, RuntimeError) as e:  # e.g. a missing weights file
        run_utils.fail(str(e))
    mismatch = weights_mismatch(checkpoint.get("perception"), perception.record) if checkpoint else None
    if mismatch:  # new default weights never silently change what an old policy sees
        run_utils.fail(f"--resume {args.resume}: {mismatch}")
    return perception


def perceive_changed(perception, obs, last_obs, done, infos, views, dets, shape):
    """Re-encodes, in one batched call, the envs whose frame or target changed or whose episode ended (a failed
    action leaves the frame, and so its encoding, as it was): their rows of views (B, C, S, S) and entries of dets
    (the detections overlay() draws) in place. Returns the indices of those envs."""
    same = np.array([np.array_equal(a, b) for a, b in zip(obs["rgb"], last_obs["rgb"])])
    fresh = np.nonzero(done | (obs["target"] != last_obs["target"]) | ~same)[0]
    if len(fresh):
        gt = infos["gt"][fresh] if "gt" in infos else None
        view, new = perceive(perception, obs["rgb"][fresh], obs["target"][fresh], gt, **shape)
        views[torch.as_tensor(fresh, device=views.device)] = view
        for i, det in zip(fresh, new):
            dets[i] = det
    return fresh


def evaluation_policy(agent, perception, shape, device):
    """The evaluation's policy (run_utils.evaluate): one frame -> logits, fed exactly as in the rollout."""

    def policy_logits(obs, info, last_action, last_failed):
        prev = prev_action_index([last_action or 0], [last_failed], last_action is None)
        gt = [info["gt"]] if "gt" in info else None
        view = perceive(perception, obs["rgb"][None], [obs["target"]], gt, **shape)[0]
        target = torch.as_tensor([obs["target"]], device=device)
        with torch.no_grad():
            return agent.actor(agent.hidden(view, target, torch.as_tensor(prev, device=device))).cpu()

    return policy_logits


if __name__ == "__main__":
    script = os.path.basename(__file__)
    args, checkpoint = run_utils.parse_args(Args, script)  # bad input stops here, in one line
    batch_size = args.num_envs * args.num_steps
    num_iterations = 0 if args.eval_only else args.total_timesteps // batch_size  # --eval-only: no update
    device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    machine = run_utils.machine_settings(args, device)  # threads, allocator and "auto" precision, on this machine
    perception = make_perception(args, checkpoint, device, machine["precision"])  # frozen; before any run directory
    run_name, run_dir, writer, settings = run_utils.open_run(args, checkpoint, machine, perception)

    # TRY NOT TO MODIFY: seeding
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.backends.cudnn.deterministic = True

    # env setup: the training envs (SAME_STEP autoreset) and an evaluation env on held-out layouts
    envs, eval_env = run_utils.make_envs(args, ground_truth="gt" in (args.masks, args.detections))  # info["gt"]

    num_channels = perception.num_channels + 3 * (args.obs == "rgb+percept")  # with the frame: 3 more
    agent = Agent(envs, num_channels, args.policy_input_size, machine["precision"], args.prev_action).to(device)
    # foreach: one kernel per step for all parameters (a CPU's default loops over them), the same numbers
    optimizer = optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5, foreach=True)

    # ALGO Logic: Storage setup (obs_prev: prev_action_index())
    view_shape = (num_channels, args.policy_input_size, args.policy_input_size)  # perceive()'s output, uint8
    obs_view = torch.zeros((args.num_steps, args.num_envs) + view_shape, dtype=torch.uint8, device=device)
    obs_target, obs_prev = torch.zeros((2, args.num_steps, args.num_envs), dtype=torch.long, device=device)
    actions = torch.zeros((args.num_steps, args.num_envs) + envs.single_action_space.shape).to(device)
    logprobs, rewards, values = torch.zeros((3, args.num_steps, args.num_envs), device=device)
    terminations, truncations, final_values = torch.zeros((3, args.num_steps, args.num_envs), device=device)

    global_step, start_iteration, reset_seed, next_eval = run_utils.restore(args, checkpoint, agent, optimizer, device)
    stop = run_utils.StopSignals()
    evaluation = run_utils.Evaluation(args, script, eval_env, agent, writer, compute_reward, settings, next_eval)
    shape = dict(size=args.policy_input_size, with_rgb=args.obs == "rgb+percept")  # perceive()'s output shape
    policy_logits = evaluation_policy(agent, perception, shape, device)

    def save_checkpoint(iteration):
        run_utils.save_checkpoint(f"{run_dir}/checkpoint.pt", script, agent, optimizer, args, run_name, global_step,
                                  iteration, evaluation, stop.received, perception=perception.record)  # fmt: skip

    # TRY NOT TO MODIFY: start the game
    start_time, start_step = time.time(), global_step
    next_obs, infos = envs.reset(seed=reset_seed)
    next_view, next_dets = perceive(perception, next_obs["rgb"], next_obs["target"], infos.get("gt"), **shape)
    next_target = torch.as_tensor(next_obs["target"], device=device)
    next_prev = torch.zeros(args.num_envs, dtype=torch.long, device=device)  # every env at its episode's first step
    ep_return, ep_terms = np.zeros(args.num_envs), np.zeros((args.num_envs, 3))  # alpha*dd, beta*s, -gamma_c*c
    timers, iteration = run_utils.Timers(), start_iteration - 1

    for iteration in range(start_iteration, num_iterations + 1):
        # Annealing the rate
        frac = 1.0 - (iteration - 1.0) / num_iterations
        optimizer.param_groups[0]["lr"] = frac * args.learning_rate
        finished, perceived, reused = [], 0, 0
        for step in range(0, args.num_steps):
            global_step += args.num_envs
            obs_view[step] = next_view
            obs_target[step] = next_target
            obs_prev[step] = next_prev

            # ALGO LOGIC: action logic
            with timers.time("forward"), torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_view, next_target, prev=next_prev)
                values[step] = value.flatten()
            actions[step] = action
            last_obs = next_obs
            logprobs[step] = logprob

            # TRY NOT TO MODIFY: execute the game and log data.
            with timers.time("env"):
                next_obs, _, terminated, truncated, infos = envs.step(action.cpu().numpy())
            done = np.logical_or(terminated, truncated)
            info, episodes = step_info(infos, done)
            reward = compute_reward(info, args.alpha, args.beta, args.gamma_c)
            step_data = torch.as_tensor(np.stack([reward, terminated, truncated]), dtype=torch.float32, device=device)
            rewards[step], terminations[step], truncations[step] = step_data
            next_target = torch.as_tensor(next_obs["target"], device=device)
            step_prev = prev_action_index(action.cpu().numpy(), info["collision"], False)  # what the next obs follows
            next_prev = torch.as_tensor(np.where(done, 0, step_prev), device=device)  # a reset env starts afresh

            with timers.time("perception"):  # the next encoding, for the envs whose frame changed (next_dets too)
                fresh = perceive_changed(perception, next_obs, last_obs, done, infos, next_view, next_dets, shape)

            # bootstrap time-limit truncations: V(final_obs), the observation before the autoreset
            final_values[step] = 0.0
            cut = np.nonzero(truncated & ~terminated)[0]
            if len(cut):
                final_target = torch.as_tensor([infos["final_obs"][i]["target"] for i in cut], device=device)
                final_rgb = np.stack([o["rgb"] for o in infos["final_obs"][cut]])
                final_gt = infos["final_info"]["gt"][cut] if "gt" in infos["final_info"] else None  # the step's
                final_view = perceive(perception, final_rgb, final_target.cpu(), final_gt, **shape)[0]  # not timed
                with torch.no_grad():
                    final_values[step, torch.as_tensor(cut, device=device)] = agent.get_value(
                        final_view, final_target, torch.as_tensor(step_prev[cut], device=device)
                    ).flatten()
            perceived, reused = perceived + len(fresh), reused + args.num_envs - len(fresh)

            ep_return += reward
            ep_terms += np.c_[args.alpha * info["delta_d"], args.beta * info["success"], -args.gamma_c * info["c"]]
            for i in np.nonzero(done)[0]:
                ep = episodes[i]
                print(f"global_step={global_step}, episodic_return={ep_return[i]:.2f}, success={ep['success']}")
                for tag, value in zip(("episodic_return", "episodic_length", "reward_delta_d", "reward_success",
                                       "reward_collision"), (ep_return[i], ep["length"], *ep_terms[i])):  # fmt: skip
                    writer.add_scalar(f"charts/{tag}", value, global_step)
                finished.append(ep)
                ep_return[i], ep_terms[i] = 0.0, 0.0

        if finished:  # task metrics of the episodes that ended in this rollout
            successes = [ep for ep in finished if ep["success"]]
            writer.add_scalar("charts/success_rate", 100.0 * len(successes) / len(finished), global_step)
            nav_eff = np.mean([ep["navigation_efficiency"] for ep in successes]) if successes else math.nan
            writer.add_scalar("charts/navigation_efficiency", nav_eff, global_step)
            for key in ("interaction_attempts", "wrong_pickups", "collisions"):
                writer.add_scalar(f"charts/{key}", np.mean([ep[key] for ep in finished]), global_step)
        if iteration == start_iteration or iteration % IMAGE_INTERVAL == 0:
            writer.add_image("images/first_person", next_obs["rgb"][0], global_step, dataformats="HWC")
            frame_overlay = overlay(next_obs["rgb"][0], next_dets[0], next_obs["target"][0])
            writer.add_image("perception/overlay", frame_overlay, global_step, dataformats="HWC")

        # bootstrap value if not done
        with torch.no_grad():
            next_value = agent.get_value(next_view, next_target, next_prev).reshape(1, -1)
            advantages, returns = compute_gae(
                rewards, values, terminations, truncations, final_values, next_value, args.gamma, args.gae_lambda
            )

        # flatten the batch
        b_view = obs_view.reshape((-1,) + view_shape)
        b_target = obs_target.reshape(-1)
        b_prev = obs_prev.reshape(-1)
        b_logprobs = logprobs.reshape(-1)
        b_actions = actions.reshape((-1,) + envs.single_action_space.shape)
        b_advantages = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = values.reshape(-1)

        # Optimizing the policy and value network
        b_inds = np.arange(batch_size)
        clipfracs = []
        with timers.time("update"):
            for epoch in range(args.update_epochs):
                np.random.shuffle(b_inds)
                for start in range(0, batch_size, args.minibatch_size):
                    end = start + args.minibatch_size
                    mb_inds = b_inds[start:end]
                    _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                        b_view[mb_inds], b_target[mb_inds], b_actions.long()[mb_inds], b_prev[mb_inds]
                    )
                    pg_loss, v_loss, entropy_loss, old_approx_kl, approx_kl, clipfrac = ppo_loss(
                        newlogprob, b_logprobs[mb_inds], b_advantages[mb_inds], newvalue, b_values[mb_inds],
                        b_returns[mb_inds], entropy, args.clip_coef,
                    )  # fmt: skip
                    clipfracs += [clipfrac.item()]
                    loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef

                    optimizer.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm, foreach=True)
                    optimizer.step()

        explained_var = run_utils.explained_variance(b_values, b_returns)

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
        writer.add_scalar("perf/env_step_ms", 1000.0 * timers.pop("env") / args.num_steps, global_step)
        writer.add_scalar("perf/forward_ms", 1000.0 * timers.pop("forward") / args.num_steps, global_step)
        writer.add_scalar("perf/update_ms", 1000.0 * timers.pop("update"), global_step)
        writer.add_scalar("perf/peak_memory_mb", run_utils.peak_memory_mb(device), global_step)
        perception_ms = 1000.0 * timers.pop("perception") / max(perceived, 1)  # reused: the unchanged frames' share
        for tag, value in dict(
            perception_ms=perception_ms, perception_reused=reused / batch_size, **perception.cache_stats()
        ).items():  # fmt: skip  (cache hit rates, ms per stage)
            writer.add_scalar(f"perf/{tag}", value, global_step)

        if evaluation.due(global_step):
            evaluation.run(policy_logits, EVAL_EPISODES, global_step)
        if stop.received or iteration % CHECKPOINT_INTERVAL == 0:
            save_checkpoint(iteration)  # after a signal, it says how to resume
        if stop.received:
            break

    if not stop.received:
        evaluation.run(policy_logits, args.final_eval_episodes, global_step, final=True)  # marks it finished (sweep)
        save_checkpoint(iteration)
    envs.close()
    eval_env.close()
    writer.close()
