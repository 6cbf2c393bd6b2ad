"""The plumbing both PPO scripts share, written once: argument checks and the resume merge, checkpoints with their
RNG states, stop signals, the evaluation loop and eval.json, the machine's settings and the perf timers.

The algorithm (network, rollout, reward, GAE, loss, update) and every TensorBoard line stay in the scripts, the way
CleanRL keeps cleanrl_utils/ beside its single-file scripts. A forked ppo_*.py imports this module unchanged.
"""

import ctypes
import ctypes.util
import importlib.util
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import torch

from envs.machine import describe_machine, has_amx

ROOT = Path(__file__).resolve().parent
EVAL_SEED_OFFSET = 10**6  # evaluation episodes use reset seeds 10**6 + k; training resets use seed + env index
# what eval.json's per_episode keeps of each evaluation episode (optimal_path_length: the start's geodesic distance
# to the nearest pose that can pick the target, metres; invalid_cost: its sum of the reward's c), beside its reset
# seed and return
EPISODE_LOG_KEYS = ("scene", "target_type", "success", "length", "optimal_path_length", "interaction_attempts",
                    "wrong_pickups", "collisions", "invalid_cost")  # fmt: skip
# eval.json's means over all the evaluation episodes (interaction_efficiency is the paper's: attempts per success)
EPISODE_MEANS = ("interaction_attempts", "wrong_pickups", "invalid_cost")
MIN_POLICY_INPUT_SIZE = 36  # the smallest input the Nature CNN (8/4, 4/2, 3/1) leaves a 1x1 map of
PRE_RENDER_SIZE_FLAG = 128  # the frame every run rendered before --render-size existed (its checkpoints lack it)
# what a checkpoint saved before these flags existed was trained with: a resumed or re-evaluated policy keeps its eyes
PRE_FLAG_VALUES = dict(render_size=PRE_RENDER_SIZE_FLAG, policy_input_size=64, encoding="targets")
CHECKPOINT_FORMAT = 2  # bumped when the checkpoint's contents change; older checkpoints are refused in one line
CHECKPOINT_KEYS = ("format", "script", "model", "optimizer", "args", "run_name", "global_step", "iteration",
                   "next_eval_step", "rng")  # fmt: skip
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # mallopt() parameters (glibc's malloc.h)


# ---- arguments -------------------------------------------------------------------------------------------------


def fail(message, status=2):
    """Stop the script with one line on stderr, argparse-style: '<script>: error: <message>'."""
    print(f"{os.path.basename(sys.argv[0])}: error: {message}", file=sys.stderr)
    sys.exit(status)


def check_args(args):
    """One line saying what is wrong with the arguments both scripts share, or None. Runs before any env starts."""
    for name in ("total_timesteps", "num_envs", "num_steps", "minibatch_size", "update_epochs", "final_eval_episodes",
                 "max_episode_steps", "learning_rate", "clip_coef"):  # fmt: skip
        if not getattr(args, name) > 0:
            return f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}"
    for name in ("eval_interval", "alpha", "beta", "gamma_c", "ent_coef", "vf_coef", "max_grad_norm", "threads"):
        if not getattr(args, name) >= 0:
            return f"--{name.replace('_', '-')} must be >= 0, got {getattr(args, name)}"
    if not (0 < args.gamma <= 1 and 0 <= args.gae_lambda <= 1):
        return f"need 0 < --gamma <= 1 and 0 <= --gae-lambda <= 1, got {args.gamma} and {args.gae_lambda}"
    batch = args.num_envs * args.num_steps
    if batch % args.minibatch_size:
        return f"the batch num_envs * num_steps = {batch} does not split into minibatches of {args.minibatch_size}"
    if args.total_timesteps < batch:
        return f"--total-timesteps {args.total_timesteps} is less than one batch ({batch} = num_envs * num_steps)"
    if args.policy_input_size is not None and args.policy_input_size < MIN_POLICY_INPUT_SIZE:
        return (f"--policy-input-size must be >= {MIN_POLICY_INPUT_SIZE} (the Nature CNN's three convolutions), "
                f"got {args.policy_input_size}")  # fmt: skip
    if args.render_size is not None:
        from envs.episodes import check_render_size

        try:
            check_render_size(args.render_size)
        except ValueError as e:
            return f"--render-size: {e}"
    return None


def parse_args(args_class, script):
    """tyro.cli(args_class); with --resume, the checkpoint's arguments become the defaults and the flags given now
    override them (e.g. a larger --total-timesteps). Then the checks, --pickup-rule None resolved to the task's and
    --backend auto to the simulator that runs here. Returns (args, checkpoint or None); bad input stops the script
    with one line."""
    import tyro

    from envs.episodes import DEFAULT_PICKUP_RULE, check_task
    from envs.thor import SCENE_SPLITS, BackendUnavailable, check_scene, resolve_backend, resolve_scenes

    args = tyro.cli(args_class)
    checkpoint = None
    if args.resume is not None:
        if not os.path.isfile(args.resume):
            fail(f"--resume {args.resume}: no such checkpoint file")
        try:
            checkpoint = load_checkpoint(args.resume, script)
        except ValueError as e:
            fail(str(e))
        saved = {k: v for k, v in checkpoint["args"].items() if k in {f.name for f in fields(args_class)}}
        for name, value in PRE_FLAG_VALUES.items():
            if name in {f.name for f in fields(args_class)}:
                saved.setdefault(name, value)
        args = tyro.cli(args_class, default=args_class(**{**saved, "resume": args.resume}))
    problem = check_args(args)
    if problem:
        fail(problem)
    # the task's defaults, resolved here, so that the hyperparameters, the checkpoint and eval.json all say them
    from envs.tasks import TASKS

    if args.render_size is None:
        args.render_size = TASKS[args.task].render_size
    if args.policy_input_size is None:
        args.policy_input_size = TASKS[args.task].policy_input_size
    if getattr(args, "encoding", None) == "":  # perception's
        args.encoding = TASKS[args.task].encoding
    if args.eval_only and checkpoint is None:
        fail("--eval-only plays a trained policy: give it with --resume <run>/checkpoint.pt")
    if checkpoint is not None and checkpoint.get("exported") and not args.eval_only:
        fail(f"--resume {args.resume}: an exported policy (results/tools/export_policy.py) has no optimizer state; it "
             "evaluates with --eval-only; training goes on from its run's own checkpoint.pt")  # fmt: skip
    if args.track and importlib.util.find_spec("wandb") is None:
        fail("--track needs Weights and Biases: pip install wandb")
    try:
        check_task(args.task, None, None, args.pickup_rule)
        # the rule that runs, recorded in the hyperparameters, the checkpoint and eval.json (a resumed run keeps it)
        args.pickup_rule = DEFAULT_PICKUP_RULE[args.task] if args.pickup_rule is None else args.pickup_rule
        check_scene(args.scene, args.backend)  # "auto": either backend's scenes; checked again once resolved
        args.backend = resolve_backend(args.backend)  # the one that runs, recorded in run_name and hyperparameters
        held_out = sorted(set(resolve_scenes(args.scene, args.backend)) & set(SCENE_SPLITS["test"]))
    except ValueError as e:
        fail(str(e))
    except BackendUnavailable as e:
        fail(str(e), status=1)
    if held_out and not args.eval_only:  # the zero-shot kitchens: training or tuning on them would void the test split
        fail(f"--scene {args.scene}: {', '.join(held_out)} are the test split, never trained on; use --scene train "
             "(FloorPlan1-20) or name kitchens of it")  # fmt: skip
    return args, checkpoint


def run_names(args, checkpoint):
    """(run_name, run_dir): runs/<scene>__<exp_name>__<backend>__<seed>__<time>; a resumed run goes on in its own
    directory. --eval-only writes to a folder of its own, runs/eval/<run_name>__on__<scene>__<task>__<time>, so the
    training run's eval.json keeps its own kitchen and result."""
    now = int(time.time())
    run_name = f"{args.scene}__{args.exp_name}__{args.backend}__{args.seed}__{now}"
    run_name = checkpoint["run_name"] if checkpoint else run_name
    if args.eval_only:
        eval_name = f"{run_name}__on__{args.scene}__{args.task}__{now}"
        return eval_name, f"runs/eval/{eval_name}"
    return run_name, f"runs/{run_name}"


def open_run(args, checkpoint, machine, perception=None):
    """(run_name, run_dir, writer, settings): the run's folder (run_names), W&B when --track, its TensorBoard writer
    with the hyperparameters table and the settings as text, and the settings themselves (what the run's speed depends
    on and where its policy came from: the machine, the pose store, perception's caches and runtime; eval.json records
    them too). A resumed run's writer drops whatever the crashed run logged after its checkpoint (purge_step)."""
    from torch.utils.tensorboard import SummaryWriter

    from envs import pose_store

    env_cache = pose_store.describe() if args.backend == "minithor" else "none (AI2-THOR answers itself)"
    more = perception.speed_settings() if perception is not None else {}
    start_step = checkpoint["global_step"] if checkpoint else 0
    settings = dict(machine, env_pose_cache=env_cache, **more, **policy_origin(args, checkpoint),
                    trained_on=trained_on(args, checkpoint, machine, start_step))  # fmt: skip
    run_name, run_dir = run_names(args, checkpoint)
    if args.track:
        init_wandb(args, run_name)
    writer = SummaryWriter(run_dir, purge_step=start_step + 1 if checkpoint else None)
    writer.add_text(
        "hyperparameters",
        "|param|value|\n|-|-|\n%s" % ("\n".join([f"|{key}|{value}|" for key, value in vars(args).items()])),
        start_step,
    )
    writer.add_text("perf/settings", "  \n".join(f"{k}: {v}" for k, v in settings.items()), start_step)
    if perception is not None:  # the weights' file names and SHA-256: a result's label
        writer.add_text("perception/weights", perception.weights, start_step)
    return run_name, run_dir, writer, settings


def make_envs(args, **more):
    """(envs, eval_env): args.num_envs training envs in a SyncVectorEnv with SAME_STEP autoreset (a finished env
    resets in step(), and infos["final_obs"] holds its last observation, for the truncation bootstrap), and one env on
    the task's held-out evaluation layouts, which training never sees; both with the run's task, episode length,
    pickup rule, render size and `more` (ground_truth). Bad settings stop the script in one line."""
    import gymnasium as gym

    from envs.thor import EVAL_LAYOUTS, ThorPickupEnv, make_env

    env_kwargs = dict(task=args.task, max_episode_steps=args.max_episode_steps, pickup_rule=args.pickup_rule,
                      width=args.render_size, height=args.render_size, **more)  # fmt: skip
    try:
        envs = gym.vector.SyncVectorEnv(
            [make_env(args.scene, args.backend, args.seed, i, **env_kwargs) for i in range(args.num_envs)],
            autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
        )
        eval_env = ThorPickupEnv(scene=args.scene, backend=args.backend, layouts=EVAL_LAYOUTS[args.task], **env_kwargs)
    except ValueError as e:
        fail(str(e))
    assert isinstance(envs.single_action_space, gym.spaces.Discrete), "only discrete action space is supported"
    return envs, eval_env


class Evaluation:
    """A run's held-out evaluations: `run(policy_logits, episodes, global_step)` plays them (evaluate(), the return
    summed with the script's compute_reward), writes
    runs/<run>/eval.json (the metrics, RESULT_LABELS, the settings) and the eval/ scalars; `due(global_step)` says
    whether the next periodic one (every --eval-interval steps) is due, and moves it on."""

    def __init__(self, args, script, eval_env, agent, writer, compute_reward, settings, next_step):
        self.args, self.script, self.env, self.agent, self.run_dir = args, script, eval_env, agent, writer.log_dir
        self.writer, self.settings, self.next_step = writer, settings, next_step
        self.reward_fn = lambda info: compute_reward(info, args.alpha, args.beta, args.gamma_c)  # the script's reward

    def due(self, global_step):
        if global_step < self.next_step:
            return False
        while self.next_step <= global_step:
            self.next_step += self.args.eval_interval
        return True

    def run(self, policy_logits, episodes, global_step, final=False):
        args = self.args
        video_path = (
            f"videos/{os.path.basename(self.run_dir)}/eval_step{global_step}.mp4" if args.capture_video else None
        )
        t_eval = time.perf_counter()
        self.agent.eval()
        metrics = evaluate(self.env, sampled(policy_logits, args.seed), episodes, self.reward_fn, video_path)
        self.agent.train()
        eval_seconds = round(time.perf_counter() - t_eval, 1)
        settings = dict(self.settings)
        if args.backend == "minithor":  # the pose store's hits so far
            from envs import pose_store

            settings["env_pose_cache"] = pose_store.describe()
        write_eval_json(f"{self.run_dir}/eval.json", metrics, script=self.script, **result_labels(args),
                        global_step=global_step, final=final, eval_seconds=eval_seconds, **settings)  # fmt: skip
        for key in ("success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency"):
            self.writer.add_scalar(f"eval/{key}", math.nan if metrics[key] is None else metrics[key], global_step)
        self.writer.add_scalar("perf/eval_s", eval_seconds, global_step)  # wall time of this evaluation
        print(f"eval global_step={global_step}, success_rate={metrics['success_rate']:.1f}%")


def policy_origin(args, checkpoint):
    """--eval-only: the evaluated policy and what it was trained on, for eval.json and perf/settings; else {}."""
    if not args.eval_only:
        return {}
    trained = checkpoint["args"]
    return dict(policy=args.resume, trained_run=checkpoint["run_name"], trained_scene=trained["scene"],
                trained_task=trained["task"], trained_steps=checkpoint["global_step"])  # fmt: skip


def trained_on(args, checkpoint, machine, start_step):
    """Where the policy trained: one entry per start or resume (the step it began at, CPU, precision, threads, commit),
    carried in the checkpoint, so that eval.json of a run resumed on another machine says so and comparisons can keep
    to one CPU and precision. --eval-only: the evaluated policy's own list (this machine is eval.json's `cpu`)."""
    earlier = (
        checkpoint.get("trained_on", [dict(from_step=0, cpu="not recorded (a checkpoint from before trained_on)")])
        if checkpoint
        else []
    )
    if args.eval_only:
        return earlier
    here = {key: machine[key] for key in ("cpu", "precision", "threads", "git_commit", "git_dirty")}
    return [*earlier, dict(from_step=start_step, **here)]


def init_wandb(args, run_name):
    """--track: Weights and Biases mirrors the TensorBoard logs (project $WANDB_PROJECT, default thor-pickup); a
    resumed run continues its W&B run, whose id is made from run_name."""
    import wandb  # parse_args() checked that it is installed

    run_id = "".join(c if c.isalnum() or c in "_-" else "-" for c in run_name)[-64:]
    project = os.environ.get("WANDB_PROJECT", "thor-pickup")
    wandb.init(project=project, sync_tensorboard=True, config=vars(args), name=run_name, id=run_id, resume="allow",
               save_code=True)  # fmt: skip


# ---- checkpoints ---------------------------------------------------------------------------------------------------


def rng_states():
    """The RNG states as tensors and plain values, so that torch.load(weights_only=True) reads them back."""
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
    if rng["cuda"] is not None and torch.device(device).type == "cuda":
        torch.cuda.set_rng_state_all(rng["cuda"])


def save_checkpoint(
    path, script, agent, optimizer, args, run_name, global_step, iteration, evaluation, stopping=None, **extra
):
    """Everything needed to continue the run (nanoGPT-style): with the run's Evaluation, its next step and the
    machines the run has trained on (its settings' trained_on); and `extra` (perception: what the policy sees
    through); written atomically: never half a checkpoint. An --eval-only run trains nothing and writes none. When
    `stopping` (a signal), it says how to resume."""
    if args.eval_only:
        return
    checkpoint = dict(
        format=CHECKPOINT_FORMAT,
        script=script,
        model=agent.state_dict(),
        optimizer=optimizer.state_dict(),
        args=asdict(args),
        run_name=run_name,
        global_step=global_step,
        iteration=iteration,
        next_eval_step=evaluation.next_step,
        trained_on=evaluation.settings["trained_on"],
        rng=rng_states(),
        **extra,
    )
    torch.save(checkpoint, f"{path}.tmp")
    os.replace(f"{path}.tmp", path)
    if stopping:  # the signal StopSignals received: the script stops after this
        print(f"got signal {stopping}: saved {path}; continue with --resume <that file>")


def restore(args, checkpoint, agent, optimizer, device):
    """(global_step, start_iteration, reset_seed, next_eval_step) of a new run (checkpoint None), or of a resumed one
    after loading its model, optimizer and RNG states; a resumed run starts new episodes (the ones in progress were
    not saved)."""
    if not checkpoint:
        return 0, 1, args.seed, args.eval_interval if args.eval_interval else math.inf
    try:
        agent.load_state_dict(checkpoint["model"])
        optimizer.load_state_dict(checkpoint["optimizer"])
    except (RuntimeError, ValueError, KeyError) as e:  # right keys, wrong shapes: another agent's checkpoint
        fail(f"--resume: the checkpoint does not fit this agent ({' '.join(str(e).split())[:300]})")
    set_rng_states(checkpoint["rng"], device)
    print(f"resuming {checkpoint['run_name']} from global_step={checkpoint['global_step']}")
    global_step, next_eval_step = checkpoint["global_step"], checkpoint["next_eval_step"]
    return (
        global_step,
        checkpoint["iteration"] + 1,
        args.seed + global_step,
        next_eval_step if args.eval_interval else math.inf,
    )


def load_checkpoint(path, script=None):
    """save_checkpoint()'s dict, read with weights_only=True (loading runs no code); a ValueError of one line naming
    the file and the problem when it is not a checkpoint of this format (and of `script`, unless None)."""
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated, corrupt, a foreign file, or objects that weights_only refuses
        raise ValueError(
            f"--resume {path}: not a readable checkpoint ({type(e).__name__}; corrupt or foreign)"
        ) from None
    if not isinstance(checkpoint, dict) or checkpoint.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(
            f"--resume {path}: not a checkpoint of format {CHECKPOINT_FORMAT} (checkpoints of older commits do not "
            "load: start a new run, or resume with the commit that wrote it)"
        )
    missing = [key for key in CHECKPOINT_KEYS if key not in checkpoint]
    if missing:
        raise ValueError(f"--resume {path}: not a whole checkpoint (missing {', '.join(missing)})")
    if script is not None and checkpoint["script"] != script:
        raise ValueError(f"--resume {path}: written by {checkpoint['script']}, not {script}")
    return checkpoint


class StopSignals:
    """SIGINT and SIGTERM only set `received`: the script checkpoints at the end of the iteration, where its state is
    consistent, and exits. A second Ctrl-C kills at once."""

    def __init__(self):
        self.received = None
        signal.signal(signal.SIGINT, self._handle)
        signal.signal(signal.SIGTERM, self._handle)

    def _handle(self, signum, frame):
        self.received = signum
        signal.signal(signum, signal.SIG_DFL)


# ---- evaluation ----------------------------------------------------------------------------------------------------


def play_episode(env, obs, info, act, reward_fn, frames=None, on_step=None):
    """Play one episode from its reset (obs, info) to its end; returns (the env's episode stats, the return summed
    with reward_fn). act(obs, info, last_action, last_failed) -> the action, last_action None at the episode's first
    step and last_failed info["collision"]; frames: a list the frames are appended to; on_step(action, info): called
    after every step. The one episode loop of the project: the scripts' evaluations, the reference policies and the
    reports all play through it."""
    ep_return, done, action, failed = 0.0, False, None, False
    while not done:
        action = act(obs, info, action, failed)
        obs, _, terminated, truncated, info = env.step(action)
        failed = info["collision"]
        ep_return += float(reward_fn(info))
        done = terminated or truncated
        if frames is not None:
            frames.append(obs["rgb"])
        if on_step is not None:
            on_step(action, info)
    return info["episode"], ep_return


def sampled(policy_logits, seed):
    """An act() for play_episode that samples from policy_logits(obs, info, last_action, last_failed) -> (1, n)
    logits on the CPU, with a torch generator of its own: evaluating leaves the training RNG streams alone, and the
    same seed plays the same actions."""
    generator = torch.Generator().manual_seed(seed)

    def act(obs, info, last_action, last_failed):
        logits = policy_logits(obs, info, last_action, last_failed)
        return int(torch.multinomial(torch.softmax(logits, dim=1), 1, generator=generator))

    return act


def evaluate(env, act, episodes, reward_fn, video_path=None, on_step=None):
    """Play `episodes` held-out episodes (reset seeds 10**6 + k) with act (play_episode; a policy's logits through
    sampled()) and return the paper's four metrics, the means of EPISODE_MEANS and a record per episode. With
    video_path the first episode is written there as an H.264 mp4."""
    returns, successes, nav_effs, attempts, per_episode = [], [], [], [], []
    for k in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED_OFFSET + k)
        frames = [obs["rgb"]] if video_path and k == 0 else None
        ep, ep_return = play_episode(env, obs, info, act, reward_fn, frames, on_step)
        if frames is not None:
            write_video(video_path, frames, env.metadata["render_fps"])
        record = {key: ep[key] for key in EPISODE_LOG_KEYS}
        per_episode.append(dict(reset_seed=EVAL_SEED_OFFSET + k, episode_return=ep_return, **record))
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
        **{key: float(np.mean([ep[key] for ep in per_episode])) for key in EPISODE_MEANS},
        episodes=episodes,
        per_episode=per_episode,
    )


def write_video(path, frames, fps):
    """RGB uint8 frames -> an H.264 (yuv420p) mp4 that browsers and W&B play, through PyAV's bundled FFmpeg."""
    import av

    height, width = frames[0].shape[:2]
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=int(fps))
        stream.width, stream.height, stream.pix_fmt = width - width % 2, height - height % 2, "yuv420p"
        for frame in frames:
            frame = np.ascontiguousarray(frame[: stream.height, : stream.width])
            container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode())  # flush the encoder


# what a training run does not execute: the studies' folders (their notes, data and the sweep's own LOG.md, written
# while the runs go on) and the docs; an edit there leaves a run's code as committed
NOT_RUN_CODE = (":(exclude)results", ":(exclude)*.md")


def git_state(cwd=ROOT, code_only=False):
    """(commit, dirty) of the checkout at cwd (default: the code this process runs); (None, None) outside one.
    code_only: dirty only where a tracked file outside NOT_RUN_CODE differs from the commit."""
    try:
        run = dict(cwd=cwd, capture_output=True, text=True, timeout=10, check=True)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], **run).stdout.strip()
        paths = ["--", ".", *NOT_RUN_CODE] if code_only else []
        status = ["git", "status", "--porcelain", "--untracked-files=no", *paths]
        dirty = bool(subprocess.run(status, **run).stdout.strip())
        return commit, dirty
    except (OSError, subprocess.SubprocessError):
        return None, None


# the arguments that say what a result is of (the task, the agent's input), in every eval.json of either script
RESULT_LABELS = ("exp_name", "scene", "task", "pickup_rule", "render_size", "backend", "seed", "policy_input_size",
                 "encoding", "detections", "masks", "obs")  # fmt: skip


def result_labels(args):
    """{name: value} of the RESULT_LABELS the script has (the baseline has no encoding)."""
    return {name: getattr(args, name) for name in RESULT_LABELS if hasattr(args, name)}


def write_eval_json(path, metrics, **labels):
    """eval.json: the metrics with what they are of (script, commit, scene, settings), written atomically."""
    record = dict(metrics, **labels)
    with open(f"{path}.tmp", "w") as f:
        json.dump(record, f, indent=2)
    os.replace(f"{path}.tmp", path)


# ---- the machine ---------------------------------------------------------------------------------------------------


def resolve_precision(precision, device):
    """'auto' -> 'bf16' where bf16 autocast pays (CUDA with bf16, or a CPU with AMX; on AVX-512 alone it is ~2x
    slower than fp32), else 'fp32'. 'fp32' and 'bf16' stay as they are."""
    if precision not in ("auto", "fp32", "bf16"):
        raise ValueError(f"unknown precision {precision!r}; valid: auto, fp32, bf16")
    if precision != "auto":
        return precision
    if torch.device(device).type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if has_amx() else "fp32"


def keep_freed_memory(mmap_threshold=32 << 20, trim_threshold=256 << 20):
    """Have glibc's malloc keep the memory torch frees for the next tensor of the same size; returns what it set.

    By default glibc hands large freed blocks back to the kernel, so every minibatch's tensors page-fault in again,
    4 KiB at a time: on a 2-core AMD EPYC a PPO minibatch step went from ~57 to ~46 ms with these thresholds. It
    changes where memory comes from, not a value computed. Other C libraries are left as they are."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):  # macOS, musl, Windows: no glibc mallopt
        return "default allocator (no glibc mallopt here)"
    if mallopt(M_MMAP_THRESHOLD, mmap_threshold) != 1 or mallopt(M_TRIM_THRESHOLD, trim_threshold) != 1:
        return "default allocator (mallopt refused the thresholds)"
    return (
        f"glibc malloc keeps freed memory (mmap threshold {mmap_threshold >> 20} MiB, trim {trim_threshold >> 20} MiB)"
    )


def machine_settings(args, device):
    """Set the machine up for a run (torch threads, the allocator, args.precision resolved) and return what was set,
    for perf/settings and eval.json: they change SPS, not the algorithm, and runs that differ in them are not pooled."""
    if args.threads:
        torch.set_num_threads(args.threads)
    commit, dirty = git_state(code_only=True)  # a study's notes or LOG.md edited beside the run: still clean
    # resolved into the arguments, so the checkpoint keeps it: a run resumed on another CPU (AMX or not) keeps the
    # precision it started with, and its numbers stay of one precision (--precision given again overrides it)
    args.precision = resolve_precision(args.precision, device)
    return dict(
        precision=args.precision,
        threads=torch.get_num_threads(),
        device=str(device),
        cpu=describe_machine(),
        allocator=keep_freed_memory(),
        torch=torch.__version__,
        git_commit=commit,
        git_dirty=dirty,
    )


def peak_memory_mb(device):
    """Peak memory of this process: CUDA's allocator on a GPU, else the resident set's high-water mark."""
    if torch.device(device).type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2**20
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def explained_variance(values, returns):
    """1 - Var(returns - values) / Var(returns) of a rollout, nan when the returns do not vary."""
    y_pred, y_true = values.cpu().numpy(), returns.cpu().numpy()
    var_y = np.var(y_true)
    return np.nan if var_y == 0 else 1 - np.var(y_true - y_pred) / var_y


class Timers:
    """Wall-clock seconds per named phase, summed until popped: `with timers.time("env"): envs.step(...)`."""

    def __init__(self):
        self.seconds = defaultdict(float)

    @contextmanager
    def time(self, name):
        start = time.perf_counter()
        yield
        self.seconds[name] += time.perf_counter() - start

    def pop(self, name):
        return self.seconds.pop(name, 0.0)
