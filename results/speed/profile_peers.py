"""Where ppo_baseline.py and Stable-Baselines3's PPO spend a run, with the same sampling profiler (issue 38, item 1):
py-spy samples each trainer, one after the other, on the same env, settings and steps as benchmark_peers, and each
sample is put in one phase by its stack. SB3 runs twice: with its default network for a dict observation (Nature
CNN to 256 features, then 64 x 64 MLP heads) and with the baseline's sizes (512 features, the heads on them).

    pip install py-spy stable-baselines3        # benchmark-only: not requirements of the project or its tests
    python -m envs.minithor_tools --fill-pose-store FloorPlan1      # first: no trainer computes pose answers
    python -m results.speed.profile_peers --steps 8192 --out results/speed/profile_peers_<commit>_<cpu>.md

Phases, from the innermost frame outwards:
  - env: ThorPickupEnv and MiniThor (envs/), the vector env's own bookkeeping, SB3's Monitor;
  - preprocess: the frame to the policy's 64 x 64 input (policy_view; SB3's wrapper resize, obs_as_tensor,
    preprocess_obs);
  - rollout forward: the policy's forward passes while collecting the rollout (and the truncation bootstrap);
  - rollout bookkeeping: the rest of the rollout loop's Python (storage, rewards, episode records);
  - update forward, backward, optimizer: the PPO update's minibatch losses, autograd, Adam and gradient clipping;
  - logging: TensorBoard (SummaryWriter) and prints;
  - evaluation: the baseline's final evaluation episodes (SB3 has none);
  - start-up: imports, env and model construction, before the first rollout step;
  - other: everything else (buffers, GAE, Python between the phases).
The baseline's phases come from the line of its __main__ block a sample is on (the markers below), SB3's from its own
functions. Shares are of each run's samples; ms per 1,000 steps divide the samples (at --rate Hz) by the steps run.
"""

import argparse
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from envs import machine, pose_store  # noqa: E402

PHASES = ("start-up", "env", "preprocess", "rollout forward", "rollout bookkeeping", "update forward", "backward",
          "optimizer", "logging", "evaluation", "other")  # fmt: skip
# ppo_baseline.py's __main__ block, in source order: (the first line's text, the phase its lines are in until the next)
BASELINE_MARKERS = (
    ("if __name__ ==", "start-up"),
    ("for iteration in range(start_iteration", "other"),
    ("for step in range(0, args.num_steps)", "rollout forward"),
    ("# task metrics of the episodes", "logging"),
    ("# bootstrap value if not done", "other"),
    ("# Optimizing the policy and value network", "update forward"),
    ("explained_var = run_utils.explained_variance", "other"),
    ("# TRY NOT TO MODIFY: record rewards", "logging"),
    ("if evaluation.due(global_step)", "other"),
)
LIBRARY_PHASES = (  # (frame pattern, phase), the first match from the innermost frame outwards wins
    (r"\bbackward \(|torch/autograd/", "backward"),
    (r"torch/optim/|clip_grad_norm_", "optimizer"),
    (r"tensorboard|SummaryWriter|add_scalar|add_image|add_text", "logging"),
    (r"policy_view|AreaResizedView\.view|obs_as_tensor|preprocess_obs", "preprocess"),
    (r"\(envs/|gymnasium/vector|gymnasium/wrappers|stable_baselines3/common/(vec_env|monitor)", "env"),
)
EVALUATION = r"\brun_eval \(|\bevaluate \(run_utils"  # the baseline's evaluation episodes
TORCH_FORWARD = r"torch/nn/|get_action_and_value|get_value|\(torch/"


def baseline_line_phases(script: Path) -> dict[int, str]:
    """{line number of ppo_baseline.py: phase} for its __main__ block, from BASELINE_MARKERS."""
    lines = script.read_text().splitlines()
    starts = []
    for text, phase in BASELINE_MARKERS:
        after = starts[-1][0] if starts else 0
        number = next((i for i, line in enumerate(lines, 1) if text in line and i > after), None)
        if number is None:
            raise SystemExit(f"{script.name} has no line with {text!r} after line {after}: the script changed; "
                             "update BASELINE_MARKERS in results/speed/profile_peers.py to its phases")  # fmt: skip
        starts.append((number, phase))
    phases = {}
    for (first, phase), (nxt, _) in zip(starts, starts[1:] + [(len(lines) + 1, None)]):
        phases.update({n: phase for n in range(first, nxt)})
    return phases


def sb3_phase(frames: list[str]) -> str | None:
    """SB3's phase of a stack from its own functions (None: not inside learn())."""
    names = " ".join(frames)
    if "train (stable_baselines3/ppo/ppo.py" in names:
        return "update forward"
    if "collect_rollouts" in names:
        return "rollout forward"
    if "learn (stable_baselines3" in names:
        return "other"
    return None


def phase_of(stack: str, line_phases: dict[int, str] | None) -> str:
    """One sample's phase: start-up and evaluation by where the script is; otherwise the first library pattern from
    the innermost frame outwards; otherwise the script's own phase (a rollout's Python: its bookkeeping)."""
    frames = stack.split(";")
    outer = outer_phase(frames, line_phases)
    if outer == "start-up":
        return outer
    if any(re.search(EVALUATION, f) for f in frames):
        return "evaluation"
    for frame in reversed(frames):
        for pattern, phase in LIBRARY_PHASES:
            if re.search(pattern, frame):
                return phase
    if outer == "rollout forward":  # in the rollout, but in neither the env, the preprocessing nor torch
        return "rollout forward" if any(re.search(TORCH_FORWARD, f) for f in frames) else "rollout bookkeeping"
    return outer


def outer_phase(frames: list[str], line_phases: dict[int, str] | None) -> str:
    if line_phases is None:
        return sb3_phase(frames) or "start-up"
    for frame in frames:
        match = re.match(r"<module> \(ppo_baseline\.py:(\d+)\)", frame)
        if match:
            return line_phases.get(int(match.group(1)), "start-up")
    return "start-up"


def phases(raw: Path, line_phases) -> collections.Counter:
    counts = collections.Counter()
    for line in raw.read_text().splitlines():
        stack, _, n = line.rpartition(" ")
        if n.isdigit():  # a stack and its sample count (py-spy may add a line of its own)
            counts[phase_of(stack, line_phases)] += int(n)
    return counts


def profile(cmd: list[str], cwd: str, out: Path, rate: int) -> None:
    env = dict(
        os.environ,
        OMP_NUM_THREADS="1",
        PYTHONPATH=str(ROOT),
        THOR_PICKUP_CACHE=os.path.join(cwd, "cache"),
        **pose_store.same_store_env(),
    )  # every trainer reads the same pose answers
    py_spy = shutil.which("py-spy") or sys.exit("py-spy is not installed: pip install py-spy")
    subprocess.run([py_spy, "record", "--nonblocking", "-r", str(rate), "-f", "raw", "-o", str(out), "--", *cmd], cwd=cwd, env=env,
                   check=True, capture_output=True)  # fmt: skip


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=8192, help="environment steps per trainer (8 iterations of 8 x 128)")
    p.add_argument("--rate", type=int, default=250, help="py-spy samples per second")
    p.add_argument("--out", help="write the table here (Markdown) as well as printing it")
    args = p.parse_args(argv)
    script = ROOT / "ppo_baseline.py"
    with tempfile.TemporaryDirectory() as cwd:
        runs = {
            "ppo_baseline": [sys.executable, str(script), "--backend", "minithor", "--scene", "FloorPlan1", "--threads",
                             "1", "--total-timesteps", str(args.steps), "--eval-interval", "0",
                             "--final-eval-episodes", "1"],
            "sb3": [sys.executable, "-m", "results.speed.benchmark_peers", "--sb3-worker", "--steps", str(args.steps)],
            "sb3, baseline's net": [sys.executable, "-m", "results.speed.benchmark_peers", "--sb3-worker", "--steps",
                                    str(args.steps), "--sb3-net", "baseline"],
        }  # fmt: skip
        counts = {}
        for name, cmd in runs.items():
            raw = Path(cwd) / f"{name.replace(' ', '_')}.raw"
            profile(cmd, cwd, raw, args.rate)
            counts[name] = phases(raw, baseline_line_phases(script) if name == "ppo_baseline" else None)
    head = (f"CPU: {machine.describe_machine()}; MiniThor v2 FloorPlan1 at the task's render size, 8 envs x 128 "
            f"steps, {args.steps} steps each, one torch thread, py-spy at {args.rate} Hz, one trainer at a time")  # fmt: skip
    lines = [head, "", "| phase | " + " | ".join(f"{n}: share | {n}: ms per 1k steps" for n in counts) + " |",
             "|---|" + "---|---|" * len(counts)]  # fmt: skip
    for phase in PHASES:
        cells = []
        for c in counts.values():
            total = sum(c.values())
            cells += [f"{100 * c[phase] / total:.1f} %", f"{1000 * c[phase] / args.rate / args.steps * 1000:.0f}"]
        lines.append(f"| {phase} | " + " | ".join(cells) + " |")
    totals = [f"{sum(c.values()) / args.rate:.1f} s" for c in counts.values()]
    lines.append("| all (wall) | " + " | ".join(f"100 % | {t}" for t in totals) + " |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
