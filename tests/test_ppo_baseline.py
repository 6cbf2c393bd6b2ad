"""ppo_baseline.py: hand-computed maths (run on every ppo_*.py via the `ppo` fixture) and subprocess smoke runs on
MiniThor asserting what the run wrote (TensorBoard tags, eval.json, checkpoint, resume, signals)."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from envs import episodes

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "ppo_baseline.py"

EVAL_KEYS = {"success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency", "episodes",
             "per_episode", "script", "exp_name", "scene", "backend", "seed", "global_step", "final", "eval_seconds",
             # what the run ran at, and the machine settings (they change SPS, not the algorithm)
             "git_commit", "git_dirty", "torch", "precision", "task", "threads", "device", "cpu", "allocator",
             "env_pose_cache", "pickup_rule", "render_size", "policy_input_size", "trained_on",
             # means over the evaluation episodes
             "interaction_attempts", "wrong_pickups", "invalid_cost"}  # fmt: skip
EPISODE_KEYS = {"reset_seed", "episode_return", "scene", "target_type", "success", "length", "optimal_path_length",
                "interaction_attempts", "wrong_pickups", "collisions", "invalid_cost"}  # fmt: skip


def check_per_episode(metrics):
    """eval.json's per_episode: one record per evaluation episode, in reset-seed order, that the summary metrics are
    the means of."""
    per_episode = metrics["per_episode"]
    assert [set(e) for e in per_episode] == [EPISODE_KEYS] * metrics["episodes"]
    assert [e["reset_seed"] for e in per_episode] == [10**6 + k for k in range(metrics["episodes"])]
    assert metrics["success_rate"] == pytest.approx(100 * np.mean([e["success"] for e in per_episode]))
    assert metrics["avg_cumulative_reward"] == pytest.approx(np.mean([e["episode_return"] for e in per_episode]))
    assert all(isinstance(e["target_type"], str) and 1 <= e["length"] <= 200 for e in per_episode)
    assert all(0 <= e["wrong_pickups"] <= e["interaction_attempts"] for e in per_episode)
    for key in ("interaction_attempts", "wrong_pickups", "invalid_cost"):
        assert metrics[key] == pytest.approx(np.mean([e[key] for e in per_episode])), key


def check_invalid_cost(metrics, rule):
    """Each evaluation episode's sum of c is what its pickup rule makes of its failed actions and wrong pickups: under
    lenient the failed actions; under interaction-x10 those, 9 more for each failed pickup or drop, 10 a wrong pickup."""
    assert metrics["pickup_rule"] == rule and rule in ("lenient", "interaction-x10")
    for e in metrics["per_episode"]:
        if rule == "lenient":
            assert e["invalid_cost"] == e["collisions"], e
        else:
            extra = e["invalid_cost"] - e["collisions"] - 10 * e["wrong_pickups"]
            assert extra >= 0 and extra % 9 == 0, e


TAGS = [
    # CleanRL's
    "charts/episodic_return", "charts/episodic_length", "charts/learning_rate", "charts/SPS", "losses/value_loss",
    "losses/policy_loss", "losses/entropy", "losses/old_approx_kl", "losses/approx_kl", "losses/clipfrac",
    "losses/explained_variance",
    # the task's
    "charts/success_rate", "charts/navigation_efficiency", "charts/interaction_attempts", "charts/wrong_pickups",
    "charts/collisions",
    "charts/reward_delta_d", "charts/reward_success", "charts/reward_collision",
    "eval/success_rate", "eval/avg_cumulative_reward", "eval/navigation_efficiency", "eval/interaction_efficiency",
    "perf/env_step_ms", "perf/forward_ms", "perf/update_ms", "perf/peak_memory_mb", "perf/eval_s",
]  # fmt: skip
SMOKE = ["--backend", "minithor", "--scene", "FloorPlan1", "--num-envs", "2", "--num-steps", "64",
         "--max-episode-steps", "16", "--final-eval-episodes", "2", "--eval-interval", "128", "--seed", "3"]  # fmt: skip


# ---------------------------------------------------------------------------------------------------------- maths
def test_compute_gae_termination_and_truncation(ppo):
    """gamma = lambda = 0.5 so that every number is exact. Columns: env 0 terminates after step 1 and is truncated
    after step 2; env 1 never ends; env 2 is truncated after the last step (next_value must then be ignored)."""
    t = lambda rows: torch.tensor(rows, dtype=torch.float32)  # noqa: E731
    rewards = t([[1, 1, 0], [2, 1, 0], [3, 1, 0], [4, 1, 0]])
    values = t([[0.5, 0, 0], [1.0, 0, 0], [1.5, 0, 0], [2.0, 0, 0]])
    terminations = t([[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 0, 0]])
    truncations = t([[0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 1]])
    # V(final_obs); where the step was not a truncation (t=1 env 0: a termination) it must not be used
    final_values = t([[0, 0, 0], [100, 0, 0], [4.0, 0, 0], [0, 0, 2.0]])
    next_value = t([[3.0, 2.0, 50.0]])
    advantages, returns = ppo.compute_gae(
        rewards, values, terminations, truncations, final_values, next_value, gamma=0.5, gae_lambda=0.5
    )
    # env 0, backwards: t3 4 + .5*3 - 2 = 3.5 | t2 (truncated) 3 + .5*4 - 1.5 = 3.5, trace cut |
    #                   t1 (terminated) 2 - 1 = 1, trace cut | t0 1 + .5*1 - .5 = 1, + .25*1 = 1.25
    # env 1: deltas 2, 1, 1, 1 -> 2, 1.5, 1.375, 1.34375
    # env 2: t3 (truncated) 0 + .5*2 = 1 (not .5*50) -> 1, .25, .0625, .015625
    expected = t([[1.25, 1.34375, 0.015625], [1.0, 1.375, 0.0625], [3.5, 1.5, 0.25], [3.5, 2.0, 1.0]])
    torch.testing.assert_close(advantages, expected)
    torch.testing.assert_close(returns, expected + values)


def test_compute_gae_matches_cleanrl_without_truncations(ppo):
    """With no truncation the result is CleanRL's GAE (its `dones` are ours shifted by one step)."""
    g = torch.Generator().manual_seed(0)
    T, N, gamma, lam = 7, 3, 0.99, 0.95
    rewards, values = torch.randn(T, N, generator=g), torch.randn(T, N, generator=g)
    terminations = (torch.rand(T, N, generator=g) < 0.3).float()
    next_value = torch.randn(1, N, generator=g)
    adv, _ = ppo.compute_gae(
        rewards, values, terminations, torch.zeros(T, N), torch.zeros(T, N), next_value, gamma, lam
    )
    dones = torch.cat([torch.zeros(1, N), terminations[:-1]])  # CleanRL: dones[t] = the episode ended before t
    next_done = terminations[-1]
    ref, lastgaelam = torch.zeros(T, N), 0
    for t in reversed(range(T)):
        if t == T - 1:
            nextnonterminal, nextvalues = 1.0 - next_done, next_value
        else:
            nextnonterminal, nextvalues = 1.0 - dones[t + 1], values[t + 1]
        delta = rewards[t] + gamma * nextvalues * nextnonterminal - values[t]
        ref[t] = lastgaelam = delta + gamma * lam * nextnonterminal * lastgaelam
    torch.testing.assert_close(adv, ref)


def loss_case():
    """Ratios 1.5 and 0.5 outside the clip range [0.8, 1.2], 1.1 and 0.9 inside, 1.3 outside with A = 0. The raw
    advantages [3, -1, 3, -1, 1] have mean 1 and (unbiased) std 2, so they normalise exactly to [1, -1, 1, -1, 0]."""
    return dict(
        newlogprob=torch.log(torch.tensor([1.5, 0.5, 1.1, 0.9, 1.3])),
        oldlogprob=torch.zeros(5),
        advantages=torch.tensor([3.0, -1.0, 3.0, -1.0, 1.0]),
        newvalue=torch.tensor([[1.0], [-0.1], [0.1], [0.0], [0.0]]),
        oldvalue=torch.zeros(5),
        returns=torch.tensor([2.0, 1.0, 0.1, 0.0, 0.0]),
        entropy=torch.tensor([1.0, 2.0, 0.0, 0.0, 2.0]),
        clip_coef=0.2,
    )


def test_ppo_loss_clipped(ppo):
    pg, v, ent, old_kl, kl, clipfrac = ppo.ppo_loss(**loss_case())
    # pg: max(-A r, -A clip(r)) with A = [1, -1, 1, -1, 0]: max(-1.5, -1.2), max(.5, .8), -1.1, .9, 0 -> -0.6 / 5
    assert pg.item() == pytest.approx(-0.6 / 5)
    # v: clipped values .2, -.1, .1, 0, 0 -> max((1-2)^2, (.2-2)^2) = 3.24, max(1.21, 1.21), 0, 0, 0
    assert v.item() == pytest.approx(0.5 * (3.24 + 1.21) / 5)
    assert ent.item() == pytest.approx(1.0)
    logr = [math.log(r) for r in (1.5, 0.5, 1.1, 0.9, 1.3)]
    assert old_kl.item() == pytest.approx(-sum(logr) / 5, rel=1e-5)  # float32
    assert kl.item() == pytest.approx(sum(math.exp(x) - 1 - x for x in logr) / 5, rel=1e-5)
    assert clipfrac.item() == pytest.approx(3 / 5)


def test_ppo_loss_gradient_is_zero_where_clipped(ppo):
    case = loss_case()
    case["newlogprob"] = case["newlogprob"].clone().requires_grad_()
    pg, *_ = ppo.ppo_loss(**case)
    pg.backward()
    grad = case["newlogprob"].grad.tolist()
    assert grad[0] == 0.0 and grad[1] == 0.0  # clipped on the side the advantage pushes: no gradient
    # inside the clip range d(-A r / 5)/dlogp = -A r / 5; A = 0 gives none
    assert grad[2:] == pytest.approx([-1.1 / 5, 0.9 / 5, 0.0], abs=1e-7)


def test_compute_reward(ppo):
    """The penalty reads the pickup rule's c, not whether the action failed: a wrong pickup (no failure) under
    wrong-invalid has c = 1, a failed pickup under interaction-x10 c = 10."""
    info = dict(delta_d=0.25, success=True, collision=False, c=0.0)
    assert ppo.compute_reward(info, alpha=1.0, beta=10.0, gamma_c=0.1) == pytest.approx(10.25)
    info = dict(
        delta_d=np.array([-0.25, 0.0, 0.5, 0.0, 0.0]),
        success=np.array([False, False, True, False, False]),
        collision=np.array([False, True, False, False, True]),
        c=np.array([0.0, 1.0, 0.0, 1.0, 10.0]),
    )
    np.testing.assert_allclose(ppo.compute_reward(info, 2.0, 5.0, 0.5), [-0.5, -0.5, 6.0, -0.5, -5.0])


def test_lenient_rewards_are_bit_for_bit_those_of_the_collision_penalty(ppo):
    """Under lenient c == float(collision), so the reward is the old alpha * delta_d + beta * success - gamma_c *
    collision to the last bit (v1's committed runs reproduce)."""
    rng = np.random.default_rng(0)
    collision = rng.random(1000) < 0.3
    info = dict(delta_d=rng.choice([-0.25, 0.0, 0.25], 1000), success=rng.random(1000) < 0.05, collision=collision)
    info["c"] = np.array([episodes.action_cost("lenient", "MoveAhead", bool(f), False) for f in collision])
    old = 1.0 * info["delta_d"] + 10.0 * info["success"].astype(np.float64) - 0.01 * collision.astype(np.float64)
    assert np.array_equal(ppo.compute_reward(info, 1.0, 10.0, 0.01), old)


class CountingEnv(gym.Env):
    """Episodes of 3 steps; delta_d = the step number, success on the last step of odd episodes."""

    observation_space = gym.spaces.Dict(rgb=gym.spaces.Box(0, 255, (4, 4, 3), np.uint8), target=gym.spaces.Discrete(2))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.episodes = 0, getattr(self, "episodes", 0) + 1
        return self._obs(), dict(delta_d=0.0, success=False, collision=False, c=0.0)

    def _obs(self):
        return dict(rgb=np.full((4, 4, 3), self.t, np.uint8), target=self.episodes % 2)

    def step(self, action):
        self.t += 1
        end = self.t == 3
        success = end and self.episodes % 2 == 1
        info = dict(delta_d=float(self.t), success=success, collision=bool(action), c=10.0 * action)
        if end:
            info["episode"] = dict(success=success, length=self.t, navigation_efficiency=50.0 if success else math.nan)
        return self._obs(), 0.0, success, end and not success, info


def test_step_info_reads_the_step_not_the_autoreset(ppo):
    """SAME_STEP autoreset: an env that just ended reports its reset info at the top level; the step's delta_d,
    success and episode stats must come from final_info, and final_obs must be the episode's last frame."""
    envs = gym.vector.SyncVectorEnv([CountingEnv, CountingEnv], autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    envs.reset(seed=0)
    envs.step(np.array([0, 0]))
    envs.step(np.array([0, 1]))
    _, _, terminated, truncated, infos = envs.step(np.array([1, 0]))
    done = terminated | truncated
    assert done.all() and terminated.all()  # first episodes are odd: success
    info, episodes = ppo.step_info(infos, done)
    np.testing.assert_array_equal(info["delta_d"], [3.0, 3.0])
    np.testing.assert_array_equal(info["success"], [1.0, 1.0])
    np.testing.assert_array_equal(info["collision"], [1.0, 0.0])
    np.testing.assert_array_equal(info["c"], [10.0, 0.0])
    assert [ep["length"] for ep in episodes] == [3, 3] and all(ep["success"] for ep in episodes)
    assert infos["final_obs"][0]["rgb"][0, 0, 0] == 3
    _, _, _, _, infos = envs.step(np.array([0, 0]))
    info, episodes = ppo.step_info(infos, np.zeros(2, bool))
    np.testing.assert_array_equal(info["delta_d"], [1.0, 1.0])
    assert episodes == [None, None]


def test_baseline_agent_shapes():
    import ppo_baseline

    envs = gym.vector.SyncVectorEnv([lambda: DummyThorEnv()] * 2)
    agent = ppo_baseline.Agent(envs, 3, 64)
    frames = torch.randint(0, 256, (5, 128, 128, 3), dtype=torch.uint8).numpy()
    rgb = ppo_baseline.policy_view(frames, 64, "cpu")  # the 128x128 render at the CNN's 64x64 input
    target = torch.tensor([0, 1, 2, 0, 1])
    action, logprob, entropy, value = agent.get_action_and_value(rgb, target)
    assert action.shape == logprob.shape == entropy.shape == (5,) and value.shape == (5, 1)
    assert agent.get_value(rgb, target).shape == (5, 1)


def test_prev_action_index(ppo):
    """0 at an episode's first step, else 1 + 2 * action + failed: MoveAhead (0) done -> 1, blocked -> 2; a failed
    DropHandObject (6) -> 14, the largest of the 15."""
    np.testing.assert_array_equal(ppo.prev_action_index([0, 0, 6, 5], [0, 1, 1, 0], False), [1, 2, 14, 11])
    np.testing.assert_array_equal(ppo.prev_action_index([0, 6], [1, 1], [True, False]), [0, 14])


def test_prev_action_feeds_the_policy_only_when_on(ppo):
    """--prev-action adds a 15-row embedding beside the target's: the logits then depend on prev; off, the agent is
    the paper's (same trunk width) and prev is ignored."""
    envs = gym.vector.SyncVectorEnv([lambda: DummyThorEnv()])

    def make(on):
        torch.manual_seed(0)
        return ppo.Agent(envs, 3, 64, prev_action=on)

    x = torch.randint(0, 256, (1, 3, 64, 64), dtype=torch.uint8).expand(2, -1, -1, -1)  # one frame, twice
    target, prevs = torch.tensor([1, 1]), torch.tensor([0, 2])
    on, off = make(True), make(False)
    assert on.prev_embedding.num_embeddings == 15 and off.prev_embedding is None
    assert on.trunk[0].in_features == off.trunk[0].in_features + 32 == 64 * 4 * 4 + 64
    with torch.no_grad():
        logits_on = on.actor(on.hidden(x, target, prevs))
        logits_off = off.actor(off.hidden(x, target, prevs))
        assert not torch.allclose(logits_on[0], logits_on[1])  # same frame and target, another previous action
        torch.testing.assert_close(logits_off[0], logits_off[1])
        torch.testing.assert_close(logits_off, off.actor(off.hidden(x, target)))


class DummyThorEnv(gym.Env):
    observation_space = gym.spaces.Dict(
        rgb=gym.spaces.Box(0, 255, (128, 128, 3), np.uint8), target=gym.spaces.Discrete(19)
    )
    action_space = gym.spaces.Discrete(7)


# ------------------------------------------------------------------------------------------- command line, runs
def run_script(args, cwd, timeout=600, script=SCRIPT, env=()):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1", **dict(env))
    return subprocess.run(
        [sys.executable, str(script), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


@pytest.mark.slow
def test_bad_arguments_stop_the_script_with_one_line(tmp_path):
    """The command line's end of the checks (an unknown kitchen; a kitchen of the test split, never trained on; an
    unknown pickup rule): exit status 2, one line on stderr, no traceback, no run directory."""
    for flags, words in (
        (["--scene", "FloorPlan99"], "valid scenes"),
        (["--scene", "FloorPlan1,FloorPlan22"], "FloorPlan22 are the test split"),
        (["--pickup-rule", "strict"], "unknown pickup rule 'strict'; valid pickup rules: lenient, wrong-invalid, "),
    ):
        result = run_script([*flags, "--backend", "minithor"], tmp_path, timeout=120)
        assert result.returncode == 2, result.stderr
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("ppo_baseline.py: error: ") and words in lines[0], lines
        assert "Traceback" not in result.stderr + result.stdout
        assert not (tmp_path / "runs").exists()  # stopped before any run directory or env


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """256 steps on MiniThor: 2 iterations of 2 envs x 64 steps, 16-step episodes, an eval after each."""
    cwd = tmp_path_factory.mktemp("smoke")
    result = run_script([*SMOKE, "--total-timesteps", "256", "--capture-video"], cwd)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    (run_dir,) = (cwd / "runs").iterdir()
    return cwd, run_dir, result


def scalars(run_dir):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0, "images": 0, "tensors": 0})
    acc.Reload()
    return acc


@pytest.mark.slow
def test_smoke_run_writes_tags_eval_json_video_and_model(smoke_run):
    cwd, run_dir, result = smoke_run
    assert run_dir.name.startswith("FloorPlan1__ppo_baseline__minithor__3__")
    acc = scalars(run_dir)
    missing = [tag for tag in TAGS if tag not in acc.Tags()["scalars"]]
    assert not missing, f"missing TensorBoard tags: {missing}"
    assert "images/first_person" in acc.Tags()["images"]
    assert any(tag.startswith("hyperparameters") for tag in acc.Tags()["tensors"])
    assert max(e.step for e in acc.Scalars("charts/SPS")) == 256

    metrics = json.loads((run_dir / "eval.json").read_text())
    assert set(metrics) == EVAL_KEYS
    assert metrics["global_step"] == 256 and metrics["episodes"] == 2 and metrics["script"] == "ppo_baseline.py"
    assert metrics["git_commit"] == subprocess.check_output(["git", "rev-parse", "HEAD"], cwd=ROOT, text=True).strip()
    assert (metrics["scene"], metrics["backend"], metrics["seed"], metrics["exp_name"]) == (
        "FloorPlan1",
        "minithor",
        3,
        "ppo_baseline",
    )
    assert 0.0 <= metrics["success_rate"] <= 100.0
    check_per_episode(metrics)
    check_invalid_cost(metrics, "lenient")  # --pickup-rule left out: the task's (v2: lenient)
    # periodic evaluations at 128 and 256, then the final one (always run: its eval.json marks the run finished)
    assert [e.step for e in acc.Scalars("eval/success_rate")] == [128, 256, 256]

    videos = sorted((cwd / "videos" / run_dir.name).glob("*.mp4"))
    assert [v.name for v in videos] == ["eval_step128.mp4", "eval_step256.mp4"]
    assert all(v.stat().st_size > 1000 for v in videos)
    checkpoint = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    assert (checkpoint["global_step"], checkpoint["iteration"]) == (256, 2)
    assert set(checkpoint["rng"]) == {"python", "numpy", "torch", "cuda"}
    assert float(checkpoint["optimizer"]["state"][0]["step"]) == 16  # 2 iterations x 4 epochs x 2 minibatches
    assert checkpoint["args"]["backend"] == "minithor" and checkpoint["run_name"] == run_dir.name
    assert checkpoint["args"]["pickup_rule"] == "lenient"  # resolved: a resumed run keeps its rule
    assert checkpoint["args"]["precision"] == metrics["precision"] in ("fp32", "bf16")  # "auto" resolved: kept too
    assert checkpoint["script"] == "ppo_baseline.py" and "network.0.weight" in checkpoint["model"]  # the final model


@pytest.mark.slow
def test_resume_continues_the_same_run(smoke_run, tmp_path):
    # resume a copy: the smoke run is the module's, and other tests read what it wrote
    cwd = tmp_path / "smoke"
    shutil.copytree(smoke_run[0], cwd)
    run_dir = cwd / "runs" / smoke_run[1].name
    result = run_script(["--resume", str(run_dir / "checkpoint.pt"), "--total-timesteps", "512"], cwd)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert f"resuming {run_dir.name} from global_step=256" in result.stdout
    assert [p.name for p in (cwd / "runs").iterdir()] == [run_dir.name]  # the same run directory
    steps = sorted(e.step for e in scalars(run_dir).Scalars("charts/SPS"))
    assert steps == [128, 256, 384, 512]  # continues from 256, no duplicated steps
    checkpoint = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    assert (checkpoint["global_step"], checkpoint["iteration"]) == (512, 4)
    assert checkpoint["args"]["seed"] == 3  # the saved arguments are kept
    # Adam came back: its step counts go on from the first run's 16 (a fresh optimizer would be at 16 again)
    assert all(float(state["step"]) == 32 for state in checkpoint["optimizer"]["state"].values())
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert metrics["global_step"] == 512
    # where it trained: the first run and the resume, each from its own step, on the machine eval.json names
    assert [(m["from_step"], m["cpu"]) for m in metrics["trained_on"]] == [(0, metrics["cpu"]), (256, metrics["cpu"])]
    assert checkpoint["trained_on"] == metrics["trained_on"]


@pytest.mark.slow
def test_eval_only_writes_a_folder_of_its_own(smoke_run, tmp_path, script=SCRIPT):
    """--eval-only --resume <run> --scene X plays the final evaluation on X (here a test-split kitchen, which
    training refuses) into runs/eval/; the training run's eval.json, checkpoint and event files stay as they were."""
    cwd = tmp_path / "smoke"
    shutil.copytree(smoke_run[0], cwd)
    run_dir = cwd / "runs" / smoke_run[1].name
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    result = run_script(["--eval-only", "--resume", str(run_dir / "checkpoint.pt"), "--scene", "FloorPlan22",
                         "--final-eval-episodes", "3"], cwd, script=script)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before
    assert json.loads(before["eval.json"])["scene"] == "FloorPlan1"
    (eval_dir,) = (cwd / "runs" / "eval").iterdir()
    assert eval_dir.name.startswith(f"{run_dir.name}__on__FloorPlan22__v2__")
    assert not (eval_dir / "checkpoint.pt").exists()  # it trained nothing
    metrics = json.loads((eval_dir / "eval.json").read_text())
    assert (metrics["scene"], metrics["final"], metrics["episodes"]) == ("FloorPlan22", True, 3)
    assert metrics["policy"] == str(run_dir / "checkpoint.pt") and metrics["trained_scene"] == "FloorPlan1"
    assert metrics["trained_steps"] == metrics["global_step"] == 256
    assert [m["from_step"] for m in metrics["trained_on"]] == [0]  # the policy's training, not this evaluation
    assert {e["scene"] for e in metrics["per_episode"]} == {"FloorPlan22"}
    check_per_episode(metrics)
    result = run_script(["--eval-only", "--backend", "minithor"], tmp_path, timeout=120, script=script)
    assert result.returncode == 2 and "--eval-only plays a trained policy" in result.stderr, result.stderr


@pytest.mark.slow
def test_an_exported_policy_evaluates_as_its_checkpoint_and_cannot_resume_training(smoke_run, tmp_path):
    """results/tools/export_policy: the file Table II commits plays the same episodes to the same results as the run's
    own checkpoint, is smaller (no Adam moments), keeps the run's name in its path, and training refuses it."""
    from results.tools.export_policy import export_policy

    cwd = tmp_path / "smoke"
    shutil.copytree(smoke_run[0], cwd)
    run_dir = cwd / "runs" / smoke_run[1].name
    policy = Path(export_policy(str(run_dir / "checkpoint.pt"), str(tmp_path / "policies")))
    assert policy == tmp_path / "policies" / run_dir.name / "policy.pt"
    assert policy.stat().st_size < 0.7 * (run_dir / "checkpoint.pt").stat().st_size
    results = []
    for resume in (run_dir / "checkpoint.pt", policy):
        result = run_script(["--eval-only", "--resume", str(resume), "--scene", "FloorPlan22",
                             "--final-eval-episodes", "3"], cwd)  # fmt: skip
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        (eval_dir,) = [d for d in (cwd / "runs" / "eval").iterdir() if d.name not in {r[0] for r in results}]
        results.append((eval_dir.name, json.loads((eval_dir / "eval.json").read_text())))
        time.sleep(1.1)  # the second folder's name gets a later time
    (_, from_checkpoint), (_, from_policy) = results
    assert from_policy["per_episode"] == from_checkpoint["per_episode"]
    assert from_policy["trained_run"] == run_dir.name and from_policy["policy"] == str(policy)
    result = run_script(["--resume", str(policy), "--total-timesteps", "512"], cwd, timeout=120)
    assert result.returncode == 2 and "an exported policy" in result.stderr and "--eval-only" in result.stderr


@pytest.mark.slow
def test_sigterm_saves_a_checkpoint_and_exits_cleanly(tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, str(SCRIPT), *SMOKE, "--total-timesteps", "100000",
                             "--eval-interval", "0"], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # fmt: skip
    try:
        deadline = time.time() + 300
        for line in proc.stdout:  # wait for the first finished iteration
            if line.startswith("SPS:") or time.time() > deadline:
                break
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 0, out[-3000:]
    assert "saved" in out and "--resume" in out
    (run_dir,) = (tmp_path / "runs").iterdir()
    checkpoint = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    assert checkpoint["global_step"] % 128 == 0 and 0 < checkpoint["global_step"] < 100000


@pytest.mark.slow
def test_track_without_wandb_stops_with_one_line(tmp_path):
    try:
        import wandb  # noqa: F401

        pytest.skip("wandb is installed here")
    except ImportError:
        pass
    result = run_script(["--track"], tmp_path, timeout=120)
    assert result.returncode == 2 and result.stderr.strip().endswith("pip install wandb"), result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr


@pytest.mark.slow
def test_a_corrupt_checkpoint_stops_the_script_with_one_line(tmp_path):
    (tmp_path / "checkpoint.pt").write_bytes(np.random.default_rng(0).bytes(4096))
    result = run_script(["--resume", "checkpoint.pt"], tmp_path, timeout=120)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip() == (
        "ppo_baseline.py: error: --resume checkpoint.pt: not a readable checkpoint (UnpicklingError; corrupt or "
        "foreign)"
    ), result.stderr
    assert not (tmp_path / "runs").exists()


# ------------------------------------------------------------------------------------- policy input size
def test_policy_view_area_resizes_to_block_means(ppo):
    """128x128 frames -> the CNN's 64x64 input: each output pixel is the rounded mean of a 2x2 block."""
    if not hasattr(ppo, "policy_view"):
        pytest.skip("ppo_perception resizes inside perceive()")
    rgb = np.zeros((1, 4, 4, 3), np.uint8)
    rgb[0, :2, :2] = [[[10, 0, 0], [20, 0, 0]], [[30, 0, 0], [41, 0, 0]]]  # mean 25.25 -> 25
    rgb[0, 2:, 2:, 1] = 255
    out = ppo.policy_view(rgb, 2, "cpu")
    assert out.dtype == torch.uint8 and out.shape == (1, 3, 2, 2)
    assert out[0, 0].tolist() == [[25, 0], [0, 0]] and out[0, 1].tolist() == [[0, 0], [0, 255]]
    assert torch.equal(ppo.policy_view(rgb, 4, "cpu"), torch.as_tensor(rgb).permute(0, 3, 1, 2))  # same size: as is


def test_agent_input_size_is_apart_from_the_render_size(ppo):
    """A 128x128 render with a 64x64 policy input: the Nature CNN flattens to 64 x 4 x 4, whatever the render."""
    envs = gym.vector.SyncVectorEnv(
        [lambda: __import__("envs.thor", fromlist=["x"]).ThorPickupEnv(backend="minithor", width=128, height=128)]
    )
    agent = ppo.Agent(envs, 3, 64)
    assert agent.trunk[0].in_features == 64 * 4 * 4 + 32
    envs.close()


@pytest.mark.slow
def test_a_copied_scene_folder_trains_with_no_code_edit(tmp_path):
    """Scenes are data: FloorPlan1's folder copied as FloorPlan901 into $MINITHOR_SCENES_DIR trains and evaluates
    (with --prev-action and --pickup-rule interaction-x10, which no other run test turns on)."""
    import shutil

    scenes = tmp_path / "scenes"
    shutil.copytree(ROOT / "envs" / "scenes" / "FloorPlan1", scenes / "FloorPlan901")
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1", MINITHOR_SCENES_DIR=str(scenes))
    args = [a if a != "FloorPlan1" else "FloorPlan901" for a in SMOKE] + ["--total-timesteps", "128", "--prev-action"]
    args += ["--pickup-rule", "interaction-x10"]
    result = subprocess.run([sys.executable, str(SCRIPT), *args], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=600)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("FloorPlan901__ppo_baseline__minithor__3__")
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert metrics["scene"] == "FloorPlan901" and metrics["final"] and metrics["episodes"] == 2
    check_invalid_cost(metrics, "interaction-x10")
    checkpoint = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert "prev_embedding.weight" in checkpoint["model"] and checkpoint["args"]["pickup_rule"] == "interaction-x10"


@pytest.mark.slow
def test_reevaluate_replays_the_final_evaluation_from_the_checkpoint(smoke_run, tmp_path):
    """results/reevaluate.py on a copy of the smoke run with its per_episode records removed: the replay from
    checkpoint.pt reproduces the summary and puts back the same records; a summary it cannot reproduce is left as it
    was, with the difference named."""
    from results.tools import reevaluate

    _, run_dir, _ = smoke_run
    copy = tmp_path / "runs" / run_dir.name
    copy.mkdir(parents=True)
    shutil.copy(run_dir / "checkpoint.pt", copy)
    original = json.loads((run_dir / "eval.json").read_text())
    stripped = {k: v for k, v in original.items() if k != "per_episode"}
    (copy / "eval.json").write_text(json.dumps(stripped))
    assert reevaluate.todo(str(tmp_path / "runs")) == [str(copy)]
    ok, line = reevaluate.reevaluate(str(copy))
    assert ok, line
    assert json.loads((copy / "eval.json").read_text()) == original

    tampered = dict(stripped, success_rate=original["success_rate"] + 50.0)
    (copy / "eval.json").write_text(json.dumps(tampered))
    ok, line = reevaluate.reevaluate(str(copy))
    assert not ok and "did not reproduce (success_rate" in line
    assert json.loads((copy / "eval.json").read_text()) == tampered


@pytest.mark.slow
def test_agent_states_replays_the_final_evaluation(smoke_run):
    """results/agent_states.py plays the run's final-evaluation episodes as evaluate() did: the steps, pickups and
    failed actions it counts add up to the per_episode records in eval.json."""
    from results.tools import agent_states

    _, run_dir, _ = smoke_run
    per_episode = json.loads((run_dir / "eval.json").read_text())["per_episode"]
    logits, env, args, script = agent_states.policy_of(str(run_dir))
    counts, failures, successes = agent_states.count_states(env, logits, args.seed, len(per_episode), script)
    env.close()
    assert sum(sum(c.values()) for c in counts.values()) == sum(e["length"] for e in per_episode)
    assert sum(c["PickupObject"] for c in counts.values()) == sum(e["interaction_attempts"] for e in per_episode)
    assert sum(sum(f.values()) for f in failures.values()) == sum(e["collisions"] for e in per_episode)
    assert successes == sum(e["success"] for e in per_episode)
    assert set(counts) <= {s + cell for s in agent_states.STATES for cell in (" @ pickup cell", "")}
