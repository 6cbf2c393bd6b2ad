"""Run seeds x scenes x agents (x ablations) as jobs of submitit (local processes here, a Slurm array on a cluster).

    python -m results.tools.sweep --agents ppo_baseline ppo_perception --scenes FloorPlan1 FloorPlan2 FloorPlan3 \
        FloorPlan4 --seeds 1 2 3 --workers 2 --extra "--total-timesteps 50000 --backend minithor" \
        --log results/my_study/LOG.md
    python -m results.tools.sweep ... --cluster slurm --slurm-partition gpu --timeout-min 720 --cpus-per-task 8 \
        --gpus-per-node 1

An agent is any ppo_*.py script at the repository root: a fork (`cp ppo_perception.py ppo_perception_depth.py`) is
`--agents ppo_perception_depth`, its exp_name its file name. Every agent gets the same seeds.

Run again after an interruption, the same command finishes the sweep: a run whose runs/<run_name>/eval.json is its
final evaluation is skipped, one with a checkpoint.pt continues with --resume. Each job decides that when it starts
(`plan`), so a job that Slurm requeues after a timeout or a preemption resumes too, and one whose run is still being
finished by an earlier sweep waits for it (a lock per run) instead of doubling it. Each run's start or resume (with
the git commit, whether the tree was dirty, and the CPU), its end (exit status, wall time) or interruption, and a
stopped sweep go to --log, a study's LOG.md; the jobs' own stdout/stderr are in --jobs-dir.
`--print-commands` only prints the commands, one per line. On a new machine (runs/ gone), `--restore-from
results/table1_v1/data` first puts a study's committed eval.json files back into runs/, so they count as finished.
"""

from __future__ import annotations

import argparse
import datetime
import fcntl
import glob
import hashlib
import json
import os
import re
import shlex
import shutil
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import submitit

import run_utils
from envs.machine import describe_machine as describe  # the CPU line of LOG.md (the one import of it here)
from envs.thor import SCENE_SPLITS
from results.tools.study import is_perception

START_LINE = re.compile(r" START \((?:new|resume)\) .*`(.+)`\s*$")  # LOG.md: a job's command, as launch() logs it
REFERENCES = ("random", "oracle")  # results.tools.reference_policies' runs, on the kitchens a study names

ROOT = Path(__file__).resolve().parents[2]  # the repository root, where the ppo_*.py scripts are
LOG_HEADER = """# Sweep log

Written by results/tools/sweep.py as the runs go, one line per event, not by hand: each run's start or resume, with
the git commit of the checkout it ran from (dirty: with uncommitted changes to tracked files) and the CPU; its end,
with the exit status and the wall time, or its interruption (checkpoint saved); a stopped sweep. A pause (kill -STOP)
is invisible to the sweep and so is not here.

"""


def agent_error(agent: str) -> str | None:
    """Why `agent` cannot be swept (one line), or None: it must name a ppo_*.py script at the repository root."""
    if not re.fullmatch(r"ppo_\w+", agent):
        return f"agent {agent!r}: an agent is the name of a ppo_*.py script at the repository root (e.g. ppo_baseline)"
    if not (ROOT / f"{agent}.py").is_file():
        return f"agent {agent!r}: there is no {agent}.py in {ROOT}"
    return None


def variant_name(agent: str, flags: str) -> str:
    """The --exp-name of an agent run with extra flags: "ppo_perception", "--masks box" -> "ppo_perception__masks_box"."""
    return f"{agent}__" + "_".join(flags.replace("--", "").split())


def sweep_commands(agents, scenes, seeds, ablations=(), extra="", python=sys.executable, only_ablations=False):
    """One command per (agent, ablation, scene, seed); ablations only apply to ppo_perception and its forks (with
    only_ablations, their default variant is left out, e.g. when it already ran in the main sweep).

    An ablation is a space-separated flag string such as "--masks box" or "--detections gt --masks gt"; its run is
    named by --exp-name so that results/tools/aggregate.py can tell the variants apart.
    """
    commands = []
    for agent in agents:
        variants = [] if only_ablations and is_perception(agent) else [("", "")]
        if is_perception(agent):
            variants += [(a, variant_name(agent, a)) for a in ablations]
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


def newest_match(folder: str, pattern: str):
    """The directory in folder whose name matches pattern (its last "__<time>" the run's start) started last, or None."""
    found = [d for d in glob.glob(os.path.join(folder, "*")) if re.match(pattern, os.path.basename(d))]
    return max(found, key=lambda d: int(d.rsplit("__", 1)[1])) if found else None


def is_finished(run_dir) -> bool:
    """Whether run_dir holds a final eval.json (the end of training, or an --eval-only run's episodes)."""
    eval_path = os.path.join(run_dir, "eval.json") if run_dir else None
    if not eval_path or not os.path.isfile(eval_path):
        return False
    with open(eval_path) as f:
        return bool(json.load(f).get("final"))


def run_pattern(cmd: str):
    """(subfolder of runs/, regex of its run folders' names) for a command: a training run's
    <scene>__<exp_name>__<backend>__<seed>__<time> in runs/, an --eval-only run's <trained run>__on__<scene>__<task>__<time>
    in runs/eval/; None for a command of no training script."""
    argv = shlex.split(cmd)
    script = next((a for a in argv if a.endswith(".py")), None)
    if script is None:
        return None  # not a training script's command: nothing to find
    scene = flag(argv, "--scene", "FloorPlan1")
    if "--eval-only" in argv:
        trained = os.path.basename(os.path.dirname(flag(argv, "--resume", "")))
        task = flag(argv, "--task", "v2")
        return "eval", rf"^{re.escape(trained)}__on__{re.escape(scene)}__{re.escape(task)}__\d+$"
    exp_name = flag(argv, "--exp-name", os.path.basename(script)[: -len(".py")])
    seed = flag(argv, "--seed", "1")
    return "", rf"^{re.escape(scene)}__{re.escape(exp_name)}__(thor|minithor)__{re.escape(seed)}__\d+$"


def existing_run(cmd: str, runs_dir: str = "runs"):
    """The newest runs/<scene>__<exp_name>__<backend>__<seed>__<time> directory of this command, or None."""
    found = run_pattern(cmd)
    return newest_match(runs_dir, found[1]) if found and not found[0] else None


def existing_evaluation(cmd: str, runs_dir: str = "runs"):
    """An --eval-only command's newest runs/eval/<trained run>__on__<scene>__<task>__<time> directory, or None."""
    found = run_pattern(cmd)
    return newest_match(os.path.join(runs_dir, found[0]), found[1]) if found and found[0] else None


def logged_commands(study_dir: str) -> list[str] | None:
    """The commands the study's sweep started (its LOG.md's START lines, as launch() writes them), or None where it has no LOG.md."""
    path = Path(study_dir, "LOG.md")
    if not path.is_file():
        return None
    return [m.group(1) for line in path.read_text().splitlines() if (m := START_LINE.search(line))]


def run_filter(study_dir: str):
    """Which run folders (by name) are the study's: the runs of the commands its sweep started, their --eval-only
    evaluations, and random and the oracle on the kitchens those commands name; so that runs/ may hold several studies'
    runs at once. None where the study has no LOG.md: every run is then its own, as before the sweep kept one."""
    commands = logged_commands(study_dir)
    if commands is None:
        return None
    patterns, scenes = set(), set()
    for cmd in commands:
        found = run_pattern(cmd)
        if found:
            patterns.add(found[1])
            scenes.add(flag(shlex.split(cmd), "--scene", "FloorPlan1"))  # the kitchen run_pattern names it by
    if scenes:
        names = "|".join(re.escape(s) for s in sorted(scenes))
        patterns.add(rf"^({names})__({'|'.join(REFERENCES)})__(thor|minithor)__\d+__\d+$")
    compiled = [re.compile(p) for p in patterns]
    return lambda name: any(p.match(name) for p in compiled)


def plan(cmd: str, runs_dir: str = "runs"):
    """(command to run or None, status): 'done' (final eval.json there), 'resume' (from its checkpoint) or 'new'.
    An --eval-only command is done when its evaluation folder has a final eval.json, else new (it trains nothing, so
    there is nothing to resume: it plays its episodes again)."""
    if "--eval-only" in shlex.split(cmd):
        return (None, "done") if is_finished(existing_evaluation(cmd, runs_dir)) else (cmd, "new")
    run_dir = existing_run(cmd, runs_dir)
    if run_dir is None:
        return cmd, "new"
    if is_finished(run_dir):
        return None, "done"
    checkpoint = os.path.join(run_dir, "checkpoint.pt")
    if os.path.isfile(checkpoint):
        return f"{cmd} --resume {shlex.quote(checkpoint)}", "resume"
    return cmd, "new"  # died before its first checkpoint: start again


def restore_finished(data_dir: str, runs_dir: str = "runs") -> int:
    """Copy each final eval.json of data_dir (a study's data/, where results.tools.aggregate commits them) to
    runs_dir/<run_name>/eval.json where runs_dir has no such run, so that a sweep continued on a new machine or a
    fresh clone skips the runs whose results are committed instead of training them again. Returns how many."""
    restored = 0
    for eval_path in sorted(glob.glob(os.path.join(data_dir, "*", "eval.json"))):
        if not is_finished(os.path.dirname(eval_path)):
            continue
        run_dir = os.path.join(runs_dir, os.path.basename(os.path.dirname(eval_path)))
        if not os.path.exists(run_dir):
            os.makedirs(run_dir)
            shutil.copy(eval_path, os.path.join(run_dir, "eval.json"))
            restored += 1
    return restored


INFLIGHT = "inflight"  # a study's folder of unfinished runs (beside data/), committed at a stop: see carry_unfinished


def carry_unfinished(study_dir: str, runs_dir: str = "runs") -> tuple[list[str], list[str]]:
    """At a stop: copy each unfinished run of the study's commands (its LOG.md) that has a checkpoint, its whole folder
    (checkpoint.pt, TensorBoard events, the last periodic eval.json), into study_dir/inflight/<run_name>/, replacing an
    older copy, so that a sweep on a new machine resumes it (restore) instead of starting it again: a run of 1M steps
    outlasts a session. Copies of runs finished or started again since are removed. Returns (carried, removed) names."""
    commands = logged_commands(study_dir) or []
    inflight = Path(study_dir, INFLIGHT)
    carried, newest = [], set()
    for cmd in commands:  # in the order the sweep started them (a resume's START line names its run again)
        run_dir = existing_run(cmd, runs_dir)
        if run_dir is None or os.path.basename(run_dir) in newest:
            continue
        name = os.path.basename(run_dir)
        newest.add(name)
        if is_finished(run_dir) or not os.path.isfile(os.path.join(run_dir, "checkpoint.pt")):
            continue
        tmp = inflight / f".{name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        # the checkpoint first (it is replaced atomically while the run goes on), then the events: they reach at least
        # its step, and a resume purges whatever they hold after it
        shutil.copy2(os.path.join(run_dir, "checkpoint.pt"), tmp / "checkpoint.pt")
        for path in sorted(Path(run_dir).iterdir()):
            if path.is_file() and path.name != "checkpoint.pt" and not path.name.endswith(".tmp"):
                shutil.copy2(path, tmp / path.name)
        shutil.rmtree(inflight / name, ignore_errors=True)
        tmp.rename(inflight / name)
        carried.append(name)
    removed = []
    for copy in sorted(inflight.glob("[!.]*")) if inflight.is_dir() else []:
        finished = is_finished(os.path.join(runs_dir, copy.name)) or is_finished(Path(study_dir, "data", copy.name))
        if copy.name not in carried and (finished or started_again(copy.name, newest)):
            shutil.rmtree(copy)
            removed.append(copy.name)
    return carried, removed


def started_again(name: str, names) -> bool:
    """Whether names hold a run folder of the same command (its name but the start time) that started after name."""
    stem, start = name.rsplit("__", 1)
    return any(n.rsplit("__", 1)[0] == stem and int(n.rsplit("__", 1)[1]) > int(start) for n in names)


def restore_unfinished(inflight_dir: str, runs_dir: str = "runs") -> int:
    """Copy each run carried in inflight_dir (carry_unfinished) to runs_dir/<run_name>/ where runs_dir has no such run,
    so that plan() resumes it from its checkpoint; a run this machine has already is never overwritten. Returns how
    many."""
    restored = 0
    for carried in sorted(Path(inflight_dir).glob("*/checkpoint.pt")) if os.path.isdir(inflight_dir) else []:
        run_dir = Path(runs_dir, carried.parent.name)
        if not run_dir.exists():
            shutil.copytree(carried.parent, run_dir)
            restored += 1
    return restored


def restore(data_dir: str, runs_dir: str = "runs") -> str:
    """--restore-from DATA_DIR on a new machine: the study's committed finished runs (restore_finished) and its carried
    unfinished ones (restore_unfinished, from the inflight/ beside DATA_DIR); one line saying how many of each."""
    inflight = os.path.join(os.path.dirname(os.path.normpath(data_dir)), INFLIGHT)
    finished, unfinished = restore_finished(data_dir, runs_dir), restore_unfinished(inflight, runs_dir)
    return f"restored {finished} finished runs from {data_dir} and {unfinished} unfinished ones from {inflight}"


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def log_line(log_path: str, text: str) -> None:
    """Append one event to the sweep's LOG.md, as a list item stamped with the UTC time; a new log gets its header
    first (jobs on several nodes may write at once: lock the file)."""
    os.makedirs(os.path.dirname(os.path.abspath(log_path)), exist_ok=True)
    with open(log_path, "a") as log:
        fcntl.flock(log, fcntl.LOCK_EX)
        if log.tell() == 0:
            log.write(LOG_HEADER)
        log.write(f"- {now()} {text.rstrip()}\n")


def git_state(cwd: str = ".") -> str:
    """The commit of the checkout in cwd and whether the code a run executes has uncommitted changes (not the
    studies' folders or the docs: run_utils.NOT_RUN_CODE), for LOG.md."""
    commit, dirty = run_utils.git_state(cwd, code_only=True)
    if commit is None:
        return "commit not recorded (not a git checkout)"
    return f"commit {commit} ({'dirty' if dirty else 'clean'})"


class SweepJob(submitit.helpers.Checkpointable):
    """One training command as a submitit job: skip, resume or start it (decided when the job starts), log it.

    On a Slurm timeout or preemption (and the local executor's --timeout-min), submitit calls checkpoint(): the training
    script gets SIGTERM, saves its checkpoint.pt, and the job is requeued, where plan() resumes it.
    """

    def __init__(self):
        self.process = None

    def __call__(self, cmd: str, log_path: str, runs_dir: str = "runs") -> str:
        os.makedirs(os.path.join(runs_dir, ".locks"), exist_ok=True)
        lock_path = os.path.join(runs_dir, ".locks", hashlib.blake2b(cmd.encode(), digest_size=8).hexdigest())
        with open(lock_path, "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # wait while an earlier sweep's job still finishes this run
            run, status = plan(cmd, runs_dir)
            if run is None:
                return "done"
            start = time.time()
            log_line(log_path, f"START ({status}) · {git_state()} · {describe()} · `{run}`")
            # the training process inherits the lock: it is held until the run exits, even if this job is killed
            self.process = subprocess.Popen(shlex.split(run), pass_fds=(lock.fileno(),))
            try:
                rc = self.process.wait()
            except KeyboardInterrupt:  # the sweep was stopped (job.cancel() sends SIGINT): let the script checkpoint
                self.process.send_signal(signal.SIGTERM)
                rc = self.process.wait()
        interrupted = rc == 0 and plan(cmd, runs_dir)[1] == "resume"  # a clean exit that left a run to go on with
        if interrupted:
            outcome = "interrupted (checkpoint saved; run the sweep again to resume)"
        else:
            outcome = f"rc={rc}" + ("" if rc == 0 else f" (stderr: {submitit.JobEnvironment().paths.stderr})")
        log_line(log_path, f"END {outcome} · wall_s={time.time() - start:.0f} · `{run}`")
        if rc != 0:
            raise RuntimeError(f"{run} exited with {rc}; its stderr is in this job's log")
        return "interrupted" if interrupted else "done"

    def checkpoint(self, cmd: str, log_path: str, runs_dir: str = "runs"):
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)  # the script saves checkpoint.pt at the end of its iteration
            self.process.wait()
        return submitit.helpers.DelayedSubmission(SweepJob(), cmd, log_path, runs_dir)


def make_executor(cluster: str, jobs_dir: str, timeout_min: int, workers: int, slurm: dict | None = None):
    """submitit's LocalExecutor (processes on this machine) or its Slurm executor; the jobs are the same."""
    if cluster == "local":
        executor = submitit.LocalExecutor(folder=jobs_dir)
        executor.update_parameters(timeout_min=timeout_min)
    elif cluster == "slurm":
        try:
            executor = submitit.AutoExecutor(folder=jobs_dir, cluster="slurm")
        except RuntimeError as e:  # submitit looks for srun
            raise ValueError(f"--cluster slurm: {e} Run the sweep on the cluster's login node; here, --cluster local.")
        executor.update_parameters(timeout_min=timeout_min, slurm_array_parallelism=workers, **(slurm or {}))
    else:
        raise ValueError(f"--cluster must be local or slurm, got {cluster!r}")
    return executor


def run_sweep(commands: list[str], executor, workers: int, log_path: str, runs_dir: str = "runs") -> int:
    """Submit the commands whose run has not finished, `workers` at a time; wait; return how many failed.

    Local jobs go in one by one as others finish; on Slurm they go as one job array and Slurm keeps `workers` of
    them running. Ctrl-C (or SIGTERM) stops the running jobs, whose scripts save their checkpoints first."""
    todo = [cmd for cmd in commands if plan(cmd, runs_dir)[1] != "done"]
    print(f"{len(commands) - len(todo)} of {len(commands)} runs already finished", file=sys.stderr)
    running, failed = [], 0

    def collect(job):
        try:
            job.result()
            return 0
        except Exception:  # submitit re-raises the job's exception (e.g. a nonzero exit)
            print(f"job {job.job_id} failed; its stderr: {job.paths.stderr}", file=sys.stderr)
            return 1

    # SIGTERM stops the sweep as Ctrl-C does. Setting SIGINT's handler also matters where the sweep runs in the
    # background (nohup, &), which ignores SIGINT: the job processes would inherit that, and job.cancel() is a SIGINT.
    previous = [signal.signal(sig, signal.default_int_handler) for sig in (signal.SIGINT, signal.SIGTERM)]
    try:
        if getattr(executor, "cluster", "local") == "local":
            for cmd in todo:
                while len(running) >= workers:
                    time.sleep(0.5)
                    for job in [job for job in running if job.done()]:
                        failed += collect(job)
                        running.remove(job)
                running.append(executor.submit(SweepJob(), cmd, log_path, runs_dir))
        else:
            with executor.batch():
                running = [executor.submit(SweepJob(), cmd, log_path, runs_dir) for cmd in todo]
            print(f"submitted {len(running)} jobs as array {running[0].job_id if running else '-'}", file=sys.stderr)
        for job in running:
            failed += collect(job)
    except KeyboardInterrupt:
        for job in running:
            if not job.done():
                job.cancel()  # local: SIGINT to the job, which hands SIGTERM on to the training script
        log_line(log_path, "SWEEP INTERRUPTED (Ctrl-C or SIGTERM): the running scripts were told to save checkpoints")
        raise
    finally:
        for sig, handler in zip((signal.SIGINT, signal.SIGTERM), previous):
            signal.signal(sig, handler)
    return failed


def estimate(commands: list[str], sps: dict, workers: int, runs_dir: str = "runs") -> str:
    """One line: the runs not yet finished, their steps (at most: a resumed run has done part of them) and the wall
    time at the given SPS per worker ({agent or exp_name: (SPS, where it was measured)}; a run's --exp-name, a
    variant that costs more than its agent, wins over its agent's entry), `workers` running side by side."""
    left = [cmd for cmd in commands if plan(cmd, runs_dir)[1] != "done"]
    evaluations = [cmd for cmd in left if "--eval-only" in shlex.split(cmd)]  # episodes only: minutes, not hours
    todo = [cmd for cmd in left if cmd not in evaluations]
    steps, seconds, sources = 0, 0.0, set()
    for cmd in todo:
        argv = shlex.split(cmd)
        agent = Path(argv[1]).stem
        n = int(flag(argv, "--total-timesteps", 1_000_000))
        name = flag(argv, "--exp-name", agent)
        key = name if name in sps else agent if agent in sps else "default"
        rate, source = sps.get(key, (None, None))
        steps += n
        if rate:
            seconds += n / rate
            sources.add(f"{key} {rate:g} SPS ({source})")
    also = f"; and {len(evaluations)} --eval-only evaluations" if evaluations else ""
    if not todo:
        return f"estimate: every training run has finished{also}"
    hours = f"~{seconds / workers / 3600:.1f} h on {workers} workers" if seconds else "no SPS given"
    return (
        f"estimate: {len(todo)} runs left, at most {steps:,} steps, {hours}; per worker: {'; '.join(sorted(sources))}"
        + also
    )


def measured_sps(data_dir: str, cpu: str) -> dict:
    """{exp_name: (SPS, where it was measured)} from the study's committed finished runs that trained on this CPU
    alone (eval.json's trained_on; its `cpu` before trained_on existed): steps over the run's wall clock
    (data/<run>/cost.json, evaluations included), the median over its runs. A study's own runs on this CPU are the
    best estimate of its next ones there."""
    rates = {}
    for cost_path in sorted(glob.glob(os.path.join(data_dir, "*", "cost.json"))):
        run = json.loads(Path(cost_path).with_name("eval.json").read_text())
        cpus = {m.get("cpu") for m in run.get("trained_on", [])} or {run.get("cpu")}
        wall = json.loads(Path(cost_path).read_text()).get("wall_clock_s")
        trained = "trained_run" not in run and run.get("exp_name") not in REFERENCES  # no evaluation, no random/oracle
        if run.get("final") and cpus == {cpu} and wall and trained:
            rates.setdefault(run["exp_name"], []).append(run["global_step"] / wall)
    study = os.path.dirname(os.path.normpath(data_dir))
    return {
        name: (round(statistics.median(r), 1), f"{study}, {len(r)} run{'s' * (len(r) > 1)} on this CPU")
        for name, r in rates.items()
    }


def launch(commands: list[str], log_path: str, argv: list[str], sps: dict | None = None) -> int:
    """The study launchers' command line (results/<study>/launch.py): print the commands; with --run, run them on the
    local executor (--workers N, 2 by default), logging to log_path (the study's LOG.md), first counting the runs
    committed in --restore-from DIR (a study's data/) as finished. With sps ({agent: (SPS per worker, where it was
    measured)}), or the SPS of the study's own finished runs on this CPU (measured_sps, which win), the wall time left
    is printed and logged first. Returns the exit status."""
    print("\n".join(commands))
    if "--run" not in argv:
        return 0
    workers = int(argv[argv.index("--workers") + 1]) if "--workers" in argv else 2
    if "--restore-from" in argv:
        print(restore(argv[argv.index("--restore-from") + 1]), file=sys.stderr)
    sps = {**(sps or {}), **measured_sps(os.path.join(os.path.dirname(log_path), "data"), describe())}
    if sps:
        line = estimate(commands, sps, workers)
        print(line, file=sys.stderr)
        log_line(log_path, line)
    executor = make_executor("local", "runs/submitit", timeout_min=24 * 60, workers=workers)
    return run_sweep(commands, executor, workers, log_path) and 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--agents", nargs="+", default=["ppo_baseline", "ppo_perception"],
                   help="ppo_*.py scripts at the repository root, without .py (a fork: its file name)")  # fmt: skip
    p.add_argument(
        "--scenes",
        nargs="+",
        help="default: the paper's kitchens FloorPlan1-4 (envs.thor.SCENE_SPLITS; the test split is never trained on)",
    )
    p.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    p.add_argument("--ablations", nargs="*", default=[],
                   help='perception variants (ppo_perception and its forks), e.g. "--masks box" "--masks gt"')  # fmt: skip
    p.add_argument("--only-ablations", action="store_true", help="leave out the perception agents' default variant")
    p.add_argument("--extra", default="", help="flags passed to every run, e.g. '--total-timesteps 50000'")
    p.add_argument("--workers", type=int, default=1, help="runs at a time (local: one per free core is a good start)")
    p.add_argument("--log", default="runs/LOG.md",
                   help="the log of starts, resumes and ends: a study's results/<study>/LOG.md")  # fmt: skip
    p.add_argument("--print-commands", action="store_true", help="print the commands and exit")
    p.add_argument(
        "--restore-from",
        metavar="DATA_DIR",
        help="first count the runs committed in DATA_DIR (e.g. results/table1_v1/data) as finished: a new machine goes on",
    )
    engine = p.add_argument_group("job engine (submitit)")
    engine.add_argument("--cluster", choices=["local", "slurm"], default="local", help="where the jobs run")
    engine.add_argument("--jobs-dir", default="runs/submitit", help="submitit's folder: job pickles, stdout, stderr")
    engine.add_argument(
        "--timeout-min",
        type=int,
        default=24 * 60,
        help="a job's time limit; at its end the run checkpoints and requeues",
    )
    engine.add_argument("--slurm-partition", help="Slurm partition (--cluster slurm)")
    engine.add_argument("--cpus-per-task", type=int, default=2, help="Slurm: CPUs per run")
    engine.add_argument("--gpus-per-node", type=int, default=0, help="Slurm: GPUs per run")
    engine.add_argument("--mem-gb", type=int, default=16, help="Slurm: memory per run")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    for agent in args.agents:
        if agent_error(agent.removesuffix(".py")):
            p.error(agent_error(agent.removesuffix(".py")))
    args.agents = [agent.removesuffix(".py") for agent in args.agents]
    scenes = args.scenes or list(SCENE_SPLITS["paper"])
    commands = sweep_commands(
        args.agents, scenes, args.seeds, args.ablations, args.extra, only_ablations=args.only_ablations
    )
    if args.print_commands:
        print("\n".join(commands))
        return 0
    slurm = dict(cpus_per_task=args.cpus_per_task, gpus_per_node=args.gpus_per_node, mem_gb=args.mem_gb)
    if args.slurm_partition:
        slurm["slurm_partition"] = args.slurm_partition
    try:
        executor = make_executor(args.cluster, args.jobs_dir, args.timeout_min, args.workers, slurm)
    except ValueError as e:
        p.error(str(e))
    if args.restore_from:
        print(restore(args.restore_from), file=sys.stderr)
    print(f"{len(commands)} runs, {args.workers} at a time ({args.cluster}); status in {args.log}", file=sys.stderr)
    try:
        failed = run_sweep(commands, executor, args.workers, os.path.abspath(args.log))
    except KeyboardInterrupt:
        print("sweep interrupted: the running scripts saved their checkpoints; run it again to go on", file=sys.stderr)
        return 130
    print(f"{len(commands) - failed} runs finished or skipped, {failed} failed", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
