"""Does a code change change what the scripts compute? Train each script at a fixed seed with the code of an older
commit and with the working tree, side by side on this machine, and compare every logged loss, step for step.

    python -m results.loss_parity.compare --old b8ec604 --new-flags "--task v1" --out results/loss_parity/README.md

The older commit's tree comes from `git archive` into a temporary folder; each run gets its own working directory and
a fresh perception disk cache, so nothing is shared between the two. Exact equality is the test: a refactor that
changes no result trains loss for loss the same (on one machine, torch version and precision).
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
import run_utils  # noqa: E402
from envs import machine  # noqa: E402

TAGS = ("losses/policy_loss", "losses/value_loss", "losses/entropy", "losses/approx_kl", "losses/clipfrac",
        "charts/episodic_return")  # fmt: skip
FLAGS = "--seed 1 --backend minithor --total-timesteps 4096 --threads 1 --eval-interval 0 --final-eval-episodes 2"


def train(tree, script, flags, workdir):
    """Run tree/script.py with flags in workdir; return {tag: [(step, value), ...]} from its event file."""
    # PERCEPTION_RUNTIME=torch: the eager reference (ONNX Runtime agrees to ~1e-5, not bit for bit); older code ignores it
    env = dict(os.environ, THOR_PICKUP_CACHE=str(workdir / "cache"), PYTHONHASHSEED="0", PERCEPTION_RUNTIME="torch")
    cmd = [sys.executable, str(tree / f"{script}.py"), *flags.split()]
    subprocess.run(cmd, cwd=workdir, env=env, check=True, capture_output=True, text=True)
    (run_dir,) = (workdir / "runs").iterdir()
    events = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    events.Reload()
    return {tag: [(e.step, e.value) for e in events.Scalars(tag)] for tag in TAGS if tag in events.Tags()["scalars"]}


def compare(old_commit, scripts, flags, new_flags=""):
    """Markdown lines: per script and tag, the number of logged values and whether old and new are equal."""
    lines = [f"Old code: {old_commit}; new code: {run_utils.git_state()[0]} (dirty: {run_utils.git_state()[1]}).",
             f"Machine: {machine.describe_machine()}; flags: `{flags}`" + (f", new code also `{new_flags}`." if new_flags else "."),
             "",
             "| script | tag | values | equal | max abs difference |", "|---|---|---|---|---|"]  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        old_tree = Path(tmp) / "old"
        old_tree.mkdir()
        archive = subprocess.run(["git", "archive", old_commit], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old_tree)], input=archive, check=True)
        for script in scripts:
            runs = {}
            for name, tree, more in (("old", old_tree, ""), ("new", ROOT, new_flags)):
                workdir = Path(tmp) / f"{script}_{name}"
                workdir.mkdir()
                runs[name] = train(tree, script, f"{flags} {more}", workdir)
            for tag in TAGS:
                old, new = runs["old"].get(tag, []), runs["new"].get(tag, [])
                equal = old == new and len(old) > 0
                diff = max((abs(a[1] - b[1]) for a, b in zip(old, new)), default=float("nan"))
                lines.append(
                    f"| {script} | {tag} | {len(old)} / {len(new)} | {'yes' if equal else 'NO'} | {diff:.3g} |"
                )
    return lines


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--old", required=True, help="the older commit to compare against, e.g. b8ec604")
    p.add_argument("--scripts", nargs="+", default=["ppo_baseline", "ppo_perception"])
    p.add_argument("--flags", default=FLAGS, help="flags both versions accept")
    p.add_argument("--new-flags", default="", help="flags for the new code alone, e.g. '--task v1' (the old task)")
    p.add_argument("--out", help="also write the table to this markdown file")
    args = p.parse_args()
    lines = compare(args.old, args.scripts, args.flags, args.new_flags)
    print("\n".join(lines))
    if args.out:
        command = f"python -m results.loss_parity.compare --old {args.old}" + (
            f" --new-flags '{args.new_flags}'" if args.new_flags else ""
        )
        Path(args.out).write_text("\n".join(["# Does the refactor change what the scripts compute?", "",
                                             f"`{command} --out {args.out}`", "", *lines, ""]))  # fmt: skip
