"""run_utils.py, the plumbing both scripts share: argument checks, checkpoints and their RNG states, the evaluation
loop, the H.264 video, the git state in eval.json, and the run-time choices from the machine."""

import ctypes
import ctypes.util
import math
import random
import subprocess
import sys
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import torch

import run_utils
from envs import machine

# A 3 MB block, as `x.float() / 255.0` of a 64x3x64x64 minibatch makes, in a fresh process (glibc's thresholds are
# per process). glibc's mallinfo2 counts the blocks that have their own mmap (hblks) and the free bytes the heap keeps
# (fordblks): by default the block is mmapped and unmapped on free (page-faulted in again by the next minibatch); with
# keep_freed_memory() it comes from the heap, and the heap keeps it once freed. (Page-fault counts say the same, but
# depend on the kernel's transparent huge pages: 1504 vs 0 a round on one machine, 189 vs 77 on another.)
BLOCK_FATE = """
import ctypes, ctypes.util, sys
import run_utils
setting = run_utils.keep_freed_memory() if sys.argv[1] == "keep" else "default"
libc = ctypes.CDLL(ctypes.util.find_library("c"))
class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                     "fsmblks", "uordblks", "fordblks", "keepcost")]
libc.mallinfo2.restype, libc.malloc.restype, libc.free.argtypes = MallInfo2, ctypes.c_void_p, [ctypes.c_void_p]
before = libc.mallinfo2().hblks
block = libc.malloc(3 << 20)
mmapped = libc.mallinfo2().hblks - before
libc.free(block)
print(setting)
print(mmapped, libc.mallinfo2().fordblks >= 3 << 20)
"""


def block_fate(mode):
    """(the allocator setting, whether a 3 MB block got its own mmap, whether the heap keeps 3 MB free after it)."""
    out = subprocess.run([sys.executable, "-c", BLOCK_FATE, mode], capture_output=True, text=True, check=True)
    setting, fate = out.stdout.strip().splitlines()
    mmapped, kept = fate.split()
    return setting, mmapped == "1", kept == "True"


def test_keep_freed_memory_keeps_a_minibatch_block_in_the_heap():
    try:
        ctypes.CDLL(ctypes.util.find_library("c")).mallinfo2
    except (OSError, AttributeError):
        pytest.skip("no glibc >= 2.33 (mallinfo2) here")
    assert block_fate("default")[1:] == (True, False)  # its own mmap, gone when freed
    setting, mmapped, kept = block_fate("keep")
    assert setting == "glibc malloc keeps freed memory (mmap threshold 32 MiB, trim 256 MiB)"
    assert (mmapped, kept) == (False, True)


def test_resolve_precision():
    assert run_utils.resolve_precision("fp32", "cpu") == "fp32" and run_utils.resolve_precision("bf16", "cpu") == "bf16"
    assert run_utils.resolve_precision("auto", "cpu") == ("bf16" if machine.has_amx() else "fp32")
    with pytest.raises(ValueError, match="valid: auto, fp32, bf16"):
        run_utils.resolve_precision("fp8", "cpu")


# ---------------------------------------------------------------------------------------------------- arguments
@pytest.mark.parametrize(
    "fields, words",
    [
        (dict(total_timesteps=0), "--total-timesteps"),
        (dict(num_envs=-1), "--num-envs"),
        (dict(num_steps=10), "does not split"),
        (dict(learning_rate=0), "--learning-rate"),
        (dict(gamma=1.5), "--gamma"),
        (dict(total_timesteps=100), "less than one batch"),
        (dict(threads=-1), "--threads"),
        (dict(max_episode_steps=0), "--max-episode-steps"),
    ],
)
def test_bad_arguments_are_named_in_one_line(ppo, fields, words):
    """check_args() runs before any environment starts: one line naming what is wrong (every ppo_*.py)."""
    problem = run_utils.check_args(ppo.Args(**fields))
    assert problem and words in problem and "\n" not in problem, problem


def test_the_default_arguments_are_valid(ppo):
    assert run_utils.check_args(ppo.Args()) is None


# -------------------------------------------------------------------------------------------------- checkpoints
def save_small_checkpoint(path, script="ppo_baseline.py"):
    """save_checkpoint() of a Linear layer after one Adam step, with non-trivial RNG states (cached gaussians)."""
    import ppo_baseline

    agent = torch.nn.Linear(2, 2)
    optimizer = torch.optim.Adam(agent.parameters())
    agent(torch.ones(1, 2)).sum().backward()
    optimizer.step()
    random.gauss(0, 1), np.random.randn()  # each caches a second gaussian, part of the state
    evaluation = SimpleNamespace(next_step=math.inf, settings=dict(trained_on=[dict(from_step=0, cpu="here")]))
    run_utils.save_checkpoint(str(path), script, agent, optimizer, ppo_baseline.Args(), "run", 256, 2, evaluation)


def draws():
    return random.random(), random.gauss(0, 1), float(np.random.randn()), float(torch.rand(1))


def test_checkpoint_reads_with_weights_only_and_restores_the_rng_states(tmp_path):
    path = tmp_path / "checkpoint.pt"
    save_small_checkpoint(path)
    expected = draws()
    torch.load(path, map_location="cpu", weights_only=True)  # tensors and plain values only
    checkpoint = run_utils.load_checkpoint(str(path), "ppo_baseline.py")
    assert float(checkpoint["optimizer"]["state"][0]["step"]) == 1 and checkpoint["next_eval_step"] == math.inf
    assert checkpoint["trained_on"] == [dict(from_step=0, cpu="here")]
    assert (checkpoint["global_step"], checkpoint["iteration"], checkpoint["format"]) == (256, 2, 2)
    run_utils.set_rng_states(checkpoint["rng"], torch.device("cpu"))
    assert draws() == expected
    assert not (tmp_path / "checkpoint.pt.tmp").exists()  # written to a temporary file, then renamed


@pytest.mark.parametrize(
    "kind, words",
    [
        ("random bytes", "not a readable checkpoint"),
        ("truncated", "not a readable checkpoint"),
        ("pickled module", "not a readable checkpoint"),  # unpickling it would run its class's code
        ("foreign dict", "not a checkpoint of format 2"),
        ("an older commit's", "checkpoints of older commits do not load"),
        ("missing keys", "missing optimizer"),
        ("another script's", "written by other.py, not ppo_baseline.py"),
    ],
)
def test_a_bad_checkpoint_is_refused_in_one_line_naming_the_file(kind, words, tmp_path):
    path = tmp_path / "checkpoint.pt"
    if kind == "random bytes":
        path.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "truncated":
        save_small_checkpoint(path)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif kind == "pickled module":
        torch.save(torch.nn.Linear(2, 2), path)
    elif kind == "foreign dict":
        torch.save({"state_dict": torch.zeros(3)}, path)
    else:
        save_small_checkpoint(path)
        checkpoint = torch.load(path, weights_only=True)
        if kind == "an older commit's":  # before CHECKPOINT_FORMAT: no format key, RNG states as numpy's tuple
            del checkpoint["format"], checkpoint["script"]
        elif kind == "missing keys":
            del checkpoint["optimizer"]
        else:
            checkpoint["script"] = "other.py"
        torch.save(checkpoint, path)
    with pytest.raises(ValueError) as error:
        run_utils.load_checkpoint(str(path), "ppo_baseline.py")
    message = str(error.value)
    assert message.startswith(f"--resume {path}: ") and words in message and "\n" not in message, message


# --------------------------------------------------------------------------------------------------- evaluation
class CorridorEnv(gym.Env):
    """Action 1 moves on (delta_d = 1); 3 moves end the episode with success; action 0 bumps (collision)."""

    metadata = {"render_fps": 5}
    observation_space = gym.spaces.Dict(rgb=gym.spaces.Box(0, 255, (4, 6, 3), np.uint8), target=gym.spaces.Discrete(1))
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        self.position, self.steps, self.bumps = 0, 0, 0
        return dict(rgb=np.zeros((4, 6, 3), np.uint8), target=0), {}

    def step(self, action):
        self.steps += 1
        self.position += int(action)
        self.bumps += int(action == 0)
        success = self.position == 3
        info = dict(delta_d=float(action), success=success, collision=action == 0, c=float(action == 0))
        if success or self.steps == 10:
            info["episode"] = dict(scene="Corridor", target_type="Mug", success=success, length=self.steps, optimal_path_length=0.75,
                                   interaction_attempts=1, wrong_pickups=0, collisions=self.bumps,
                                   invalid_cost=float(self.bumps), navigation_efficiency=3 / self.steps)  # fmt: skip
        frame = np.full((4, 6, 3), 40 * self.position, np.uint8)
        return dict(rgb=frame, target=0), 0.0, success, self.steps == 10 and not success, info


def test_evaluate_computes_the_four_metrics_from_its_episodes(tmp_path):
    """A policy that always moves on succeeds in 3 steps (return 3 + 10 with beta = 10); one that always bumps never
    does (return -10 x 0.5 with gamma_c = 0.5). The previous action reaches the policy (None at a first step)."""
    reward_fn = lambda info: 1.0 * info["delta_d"] + 10.0 * info["success"] - 0.5 * info["c"]  # noqa: E731
    seen = []

    def move_on(obs, info, last_action, last_failed):
        seen.append(last_action)
        return torch.tensor([[-1e9, 0.0]])

    metrics = run_utils.evaluate(
        CorridorEnv(), run_utils.sampled(move_on, 0), 2, reward_fn, video_path=tmp_path / "v" / "ep.mp4"
    )
    assert (metrics["success_rate"], metrics["avg_cumulative_reward"], metrics["episodes"]) == (100.0, 13.0, 2)
    assert metrics["navigation_efficiency"] == 1.0 and metrics["interaction_efficiency"] == 1.0
    assert seen == [None, 1, 1] * 2
    assert [e["reset_seed"] for e in metrics["per_episode"]] == [10**6, 10**6 + 1]
    bump = run_utils.evaluate(CorridorEnv(), run_utils.sampled(lambda *a: torch.tensor([[0.0, -1e9]]), 0), 1, reward_fn)
    assert (bump["success_rate"], bump["avg_cumulative_reward"], bump["navigation_efficiency"]) == (0.0, -5.0, None)
    assert bump["per_episode"][0]["collisions"] == 10
    # the means over every episode (interaction_efficiency: over the successes, none here)
    assert (bump["interaction_attempts"], bump["wrong_pickups"], bump["invalid_cost"]) == (1.0, 0.0, 10.0)
    assert bump["interaction_efficiency"] is None


def test_evaluate_samples_with_its_own_generator():
    """Evaluation leaves the training RNG streams alone, and the same seed plays the same actions."""
    reward_fn = lambda info: 0.0  # noqa: E731
    torch.manual_seed(5)
    expected = torch.rand(1)
    torch.manual_seed(5)
    lengths = [
        [
            e["length"]
            for e in run_utils.evaluate(
                CorridorEnv(), run_utils.sampled(lambda *a: torch.zeros(1, 2), 7), 5, reward_fn
            )["per_episode"]
        ]
        for _ in range(2)
    ]
    assert torch.rand(1) == expected and lengths[0] == lengths[1]


def test_write_video_is_h264_that_browsers_play(tmp_path):
    """An odd-sized 5 x 7 frame is cropped to even sides, as yuv420p needs; the file is H.264 with every frame."""
    import av

    frames = [np.full((5, 7, 3), 30 * i, np.uint8) for i in range(6)]
    run_utils.write_video(tmp_path / "x.mp4", frames, fps=5)
    with av.open(str(tmp_path / "x.mp4")) as container:
        stream = container.streams.video[0]
        decoded = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        assert stream.codec_context.name == "h264" and stream.codec_context.pix_fmt == "yuv420p"
    assert len(decoded) == 6 and decoded[0].shape == (4, 6, 3)
    assert abs(int(decoded[5].mean()) - 150) <= 3  # lossy, but the frame's level survives


def test_git_state_names_the_checked_out_commit():
    commit, dirty = run_utils.git_state()
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=run_utils.ROOT, capture_output=True, text=True)
    if head.returncode:
        assert (commit, dirty) == (None, None)
    else:
        assert commit == head.stdout.strip() and len(commit) == 40 and isinstance(dirty, bool)


def test_git_state_code_only_leaves_out_the_studies_and_the_docs(tmp_path):
    """A run's provenance is dirty when code it executes differs from the commit, not when a study's LOG.md or a
    README changed beside it; without code_only every tracked change counts."""

    def git(*argv):
        subprocess.run(["git", *argv], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "results").mkdir()
    for name in ("run.py", "README.md", "results/LOG.md"):
        (tmp_path / name).write_text("a\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    assert run_utils.git_state(tmp_path, code_only=True)[1] is False
    (tmp_path / "results" / "LOG.md").write_text("b\n")
    (tmp_path / "README.md").write_text("b\n")
    assert run_utils.git_state(tmp_path, code_only=True)[1] is False
    assert run_utils.git_state(tmp_path)[1] is True
    (tmp_path / "run.py").write_text("b\n")
    assert run_utils.git_state(tmp_path, code_only=True)[1] is True
