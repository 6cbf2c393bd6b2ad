"""README's "Fork an ablation", end to end: a copy of a script, with no other edit, trains through the sweep, is
aggregated as an agent of its own, and the maths tests run on it. All of it in a copy of the repository under a
temporary folder, so that no fork or run is ever left in the checkout (where the ppo_*.py glob would find it)."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLAGS = ("--backend minithor --num-envs 2 --num-steps 64 --total-timesteps 256 --max-episode-steps 16 "
         "--eval-interval 0 --final-eval-episodes 2 --threads 1")  # fmt: skip


def copy_of_the_repository(dest):
    """The checkout's tracked files (git ls-files; all of them, if git cannot list them) copied to dest."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True)
    if listed.returncode == 0 and listed.stdout:
        for name in listed.stdout.split("\0"):
            if name and (ROOT / name).is_file():
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(ROOT / name, dest / name)
    else:
        shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".git", "runs", "__pycache__"), dirs_exist_ok=True)
    return dest


def run(cmd, root, **kwargs):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(root))
    return subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=900, **kwargs)


@pytest.mark.slow
def test_a_copied_script_runs_through_the_sweep_the_aggregation_and_the_tests(tmp_path):
    root = copy_of_the_repository(tmp_path / "repo")
    name = "ppo_forktest"  # a fork of neither script's name: an agent of its own
    shutil.copy(root / "ppo_baseline.py", root / f"{name}.py")
    sweep = run([sys.executable, "-m", "results.tools.sweep", "--agents", name, "--scenes", "FloorPlan1", "--seeds",
                 "1", "--extra", FLAGS, "--log", str(tmp_path / "LOG.md"), "--jobs-dir", str(tmp_path / "jobs")], root)  # fmt: skip
    assert sweep.returncode == 0, sweep.stdout[-2000:] + sweep.stderr[-2000:]
    (run_dir,) = (root / "runs").glob(f"FloorPlan1__{name}__minithor__1__*")
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert (metrics["script"], metrics["exp_name"], metrics["final"]) == (f"{name}.py", name, True)
    assert "END rc=0" in (tmp_path / "LOG.md").read_text()

    study = tmp_path / "study"
    study.mkdir()
    (study / "note.md").write_text("# Does a fork of the baseline learn?\n\nA test study.\n")
    aggregate = run([sys.executable, "-m", "results.tools.aggregate", str(study), "--runs", str(root / "runs")], root)
    assert aggregate.returncode == 0, aggregate.stdout[-2000:] + aggregate.stderr[-2000:]
    readme = (study / "README.md").read_text()
    assert readme.startswith("# Does a fork of the baseline learn?") and f"| {name} " in readme, readme[:3000]

    tests = run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not slow",
                 "tests/test_ppo_baseline.py", "-k", name], root)  # fmt: skip
    assert tests.returncode == 0, tests.stdout[-3000:]
    passed = int(tests.stdout.strip().splitlines()[-1].split(" passed")[0].split()[-1])
    assert passed >= 8, tests.stdout[-1000:]  # GAE, the loss, the reward, step_info, ... on the copy
    assert not list(ROOT.glob(f"{name}.py")) and not list((ROOT / "runs").glob(f"*__{name}__*"))  # nothing left here
