"""Replay finished runs' final evaluation from their checkpoints, to add what newer code records (eval.json's
per_episode) and to check that the evaluation reproduces.

    python -m results.tools.reevaluate --runs runs --scenes FloorPlan1            # every finished run there without it
    python -m results.tools.reevaluate --runs runs --exp-names ppo_baseline --dry-run

Each run's checkpoint.pt (written after its final evaluation) is copied into a temporary folder and the run's script
resumes from it with nothing left to train, so it only plays the final evaluation again (same agent, same episodes,
same sampling seed). Where the summary it writes equals the run's eval.json (success rate, return, efficiencies,
episodes), the new per_episode records are added to the run's eval.json; where it differs, nothing is written and the
difference is printed (the evaluation did not reproduce: a bug to find). The run's directory is otherwise untouched.
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SUMMARY = ("success_rate", "avg_cumulative_reward", "navigation_efficiency", "interaction_efficiency", "episodes")


def script_of(run: dict) -> str:
    """The script a run's eval.json names (a fork's own file), else the one its exp_name comes from."""
    if run.get("script"):
        return run["script"]
    return "ppo_perception.py" if run["exp_name"].startswith("ppo_perception") else "ppo_baseline.py"


def same_summary(old: dict, new: dict) -> list[str]:
    """The summary keys on which two eval.json differ (floats to 1e-9: json rounds nothing, but be safe)."""
    differ = []
    for key in SUMMARY:
        a, b = old.get(key), new.get(key)
        if isinstance(a, float) and isinstance(b, float):
            if not math.isclose(a, b, rel_tol=0, abs_tol=1e-9):
                differ.append(f"{key} {a} -> {b}")
        elif a != b:
            differ.append(f"{key} {a} -> {b}")
    return differ


def todo(runs_dir: str, scenes=None, exp_names=None) -> list[str]:
    """Finished runs (final eval.json, a checkpoint) without per_episode records, filtered by scene and exp_name."""
    out = []
    for path in sorted(glob.glob(os.path.join(runs_dir, "*", "eval.json"))):
        with open(path) as f:
            ev = json.load(f)
        run_dir = os.path.dirname(path)
        if not ev.get("final") or "per_episode" in ev or not os.path.isfile(os.path.join(run_dir, "checkpoint.pt")):
            continue
        if (scenes and ev["scene"] not in scenes) or (exp_names and ev["exp_name"] not in exp_names):
            continue
        out.append(run_dir)
    return out


def reevaluate(run_dir: str, python: str = sys.executable) -> tuple[bool, str]:
    """Replay one run's final evaluation; (whether per_episode was added, one line saying what happened)."""
    with open(os.path.join(run_dir, "eval.json")) as f:
        old = json.load(f)
    name = os.path.basename(os.path.normpath(run_dir))
    with tempfile.TemporaryDirectory(prefix="reevaluate_") as tmp:
        copy = os.path.join(tmp, "runs", name)
        os.makedirs(copy)
        shutil.copy(os.path.join(run_dir, "checkpoint.pt"), copy)
        result = subprocess.run(
            [python, str(ROOT / script_of(old)), "--resume", f"runs/{name}/checkpoint.pt"],
            cwd=tmp,
            capture_output=True,
            text=True,
        )
        new_path = os.path.join(copy, "eval.json")
        if result.returncode != 0 or not os.path.exists(new_path):
            return False, f"{name}: the replay failed (exit {result.returncode}): {result.stderr.strip()[-500:]}"
        with open(new_path) as f:
            new = json.load(f)
    if new.get("global_step") != old.get("global_step"):
        return (
            False,
            f"{name}: the checkpoint is at step {new.get('global_step')}, the eval at {old.get('global_step')}",
        )
    differ = same_summary(old, new)
    if differ:
        return False, f"{name}: the evaluation did not reproduce ({'; '.join(differ)}); eval.json left as it was"
    old["per_episode"] = new["per_episode"]
    tmp_path = os.path.join(run_dir, "eval.json.tmp")
    with open(tmp_path, "w") as f:
        json.dump(old, f, indent=2)
    os.replace(tmp_path, os.path.join(run_dir, "eval.json"))
    return True, f"{name}: reproduced (success {old['success_rate']:.1f} %); per_episode added"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", default="runs", help="the folder of run directories")
    p.add_argument("--scenes", nargs="+", help="only these scenes")
    p.add_argument("--exp-names", nargs="+", help="only these exp_names (ppo_baseline, ppo_perception, ...)")
    p.add_argument("--dry-run", action="store_true", help="list the runs it would replay")
    args = p.parse_args(argv)
    runs = todo(args.runs, args.scenes, args.exp_names)
    print(f"{len(runs)} finished runs without per_episode records", flush=True)
    failed = 0
    for run_dir in runs:
        if args.dry_run:
            print(run_dir)
            continue
        ok, line = reevaluate(run_dir)
        failed += not ok
        print(line, flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
