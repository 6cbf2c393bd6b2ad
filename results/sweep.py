"""Run seeds x scenes x agents (x ablations) as parallel subprocesses, in the spirit of CleanRL's benchmark.py.

    python -m results.sweep --agents ppo_baseline ppo_perception --scenes FloorPlan1 FloorPlan2 FloorPlan3 FloorPlan4 \
        --seeds 1 2 3 --workers 2 --extra "--total-timesteps 50000 --backend minithor"

Every agent gets the same seeds. Run again after an interruption, the same command finishes the sweep: a run whose
runs/<run_name>/eval.json is its final evaluation is skipped, one with a checkpoint.pt continues with --resume. Each command is logged (with its start, end and exit status) to --log before it
runs, so that the sweep can be re-made. `--print-commands` only prints them, one per line, which is how the same
sweep goes to a cluster (a Slurm job array runs line $SLURM_ARRAY_TASK_ID; see README.md).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import datetime
import glob
import json
import os
import re
import shlex
import subprocess
import sys
import time

from envs.thor import scene_list


def sweep_commands(agents, scenes, seeds, ablations=(), extra="", python=sys.executable, only_ablations=False):
    """One command per (agent, ablation, scene, seed); ablations only apply to ppo_perception (with only_ablations,
    its default variant is left out, e.g. when it already ran in the main sweep).

    An ablation is a space-separated flag string such as "--masks box" or "--detections gt --masks gt"; its run is
    named by --exp-name so that results/aggregate.py can tell the variants apart.
    """
    commands = []
    for agent in agents:
        variants = [] if only_ablations and agent == "ppo_perception" else [("", "")]
        if agent == "ppo_perception":
            variants += [(a, f"{agent}__" + "_".join(a.replace("--", "").split())) for a in ablations]
        for flags, exp_name in variants:
            for scene in scenes:
                for seed in seeds:
                    cmd = [python, f"{agent}.py", "--seed", str(seed), "--scene", scene]
                    cmd += shlex.split(flags) + (["--exp-name", exp_name] if exp_name else []) + shlex.split(extra)
                    commands.append(shlex.join(cmd))
    return commands


def flag(argv: list[str], name: str, default=None):
    """The value of `--name value` in argv (the last one wins, as in tyro), else default."""
    values = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == name]
    return values[-1] if values else default


def existing_run(cmd: str, runs_dir: str = "runs"):
    """The newest runs/<scene>__<exp_name>__<backend>__<seed>__<time> directory of this command, or None."""
    argv = shlex.split(cmd)
    script = next((a for a in argv if a.endswith(".py")), None)
    if script is None:
        return None  # not a training script's command: nothing to find
    exp_name = flag(argv, "--exp-name", os.path.basename(script)[: -len(".py")])
    scene, seed = flag(argv, "--scene", "FloorPlan1"), flag(argv, "--seed", "1")
    pattern = re.compile(rf"^{re.escape(scene)}__{re.escape(exp_name)}__(thor|minithor)__{re.escape(seed)}__\d+$")
    found = [d for d in glob.glob(os.path.join(runs_dir, "*")) if pattern.match(os.path.basename(d))]
    return max(found, key=lambda d: int(d.rsplit("__", 1)[1])) if found else None


def plan(cmd: str, runs_dir: str = "runs"):
    """(command to run or None, status): 'done' (final eval.json there), 'resume' (from its checkpoint) or 'new'."""
    run_dir = existing_run(cmd, runs_dir)
    if run_dir is None:
        return cmd, "new"
    eval_path = os.path.join(run_dir, "eval.json")
    if os.path.isfile(eval_path):
        with open(eval_path) as f:
            if json.load(f).get("final"):
                return None, "done"
    checkpoint = os.path.join(run_dir, "checkpoint.pt")
    if os.path.isfile(checkpoint):
        return f"{cmd} --resume {shlex.quote(checkpoint)}", "resume"
    return cmd, "new"  # died before its first checkpoint: start again


def run_all(commands: list[str], workers: int, log_path: str) -> int:
    """Run the commands with `workers` at a time; return how many failed."""

    def run_one(cmd: str) -> int:
        start = time.time()
        cmd, status = plan(cmd)
        if cmd is None:
            return 0
        with open(log_path, "a") as log:
            log.write(f"{datetime.datetime.now().isoformat(timespec='seconds')} START ({status}) {cmd}\n")
        rc = subprocess.run(cmd, shell=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        with open(log_path, "a") as log:
            log.write(f"END rc={rc.returncode} wall_s={time.time() - start:.0f} {cmd}\n")
            if rc.returncode != 0:
                log.write("".join(f"  | {line}\n" for line in rc.stderr.splitlines()[-20:]))
        return rc.returncode

    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        codes = list(pool.map(run_one, commands))
    return sum(code != 0 for code in codes)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", nargs="+", default=["ppo_baseline", "ppo_perception"])
    p.add_argument(
        "--scenes",
        nargs="+",
        help="default: every MiniThor scene (envs.thor.scene_list: envs/scenes/ and $MINITHOR_SCENES_DIR)",
    )
    p.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    p.add_argument("--ablations", nargs="*", default=[], help='perception variants, e.g. "--masks box" "--masks gt"')
    p.add_argument("--only-ablations", action="store_true", help="leave out ppo_perception's default variant")
    p.add_argument("--extra", default="", help="flags passed to every run, e.g. '--total-timesteps 50000'")
    p.add_argument("--workers", type=int, default=1, help="runs at a time (one per free core is a good start)")
    p.add_argument("--log", default="results/sweep_commands.log", help="where each command and its status go")
    p.add_argument("--print-commands", action="store_true", help="print the commands and exit (for job arrays)")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    unknown = [a for a in args.agents if a not in ("ppo_baseline", "ppo_perception")]
    if unknown:
        p.error(f"unknown agent(s) {unknown}; valid: ppo_baseline, ppo_perception")
    scenes = args.scenes or scene_list("minithor")
    commands = sweep_commands(
        args.agents, scenes, args.seeds, args.ablations, args.extra, only_ablations=args.only_ablations
    )
    if args.print_commands:
        print("\n".join(commands))
        return 0
    print(f"{len(commands)} runs, {args.workers} at a time; commands and status in {args.log}", file=sys.stderr)
    failed = run_all(commands, args.workers, args.log)
    print(f"{len(commands) - failed} runs succeeded, {failed} failed", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
