"""results/tools/sweep.py commands and logs, results/tools/aggregate.py tables and READMEs, on hand-made runs; the
benchmarks of results/speed/; the study folders' parts."""

import collections
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.tensorboard import SummaryWriter

from results.tools import aggregate, plots, statistics, sweep, tables

ROOT = Path(__file__).resolve().parents[1]


def test_sweep_commands_share_seeds_and_name_ablations():
    cmds = sweep.sweep_commands(
        ["ppo_baseline", "ppo_perception"],
        ["FloorPlan1"],
        [1, 2],
        ["--masks box"],
        extra="--total-timesteps 1000",
        python="python",
    )
    assert cmds == [
        "python ppo_baseline.py --seed 1 --scene FloorPlan1 --total-timesteps 1000",
        "python ppo_baseline.py --seed 2 --scene FloorPlan1 --total-timesteps 1000",
        "python ppo_perception.py --seed 1 --scene FloorPlan1 --total-timesteps 1000",
        "python ppo_perception.py --seed 2 --scene FloorPlan1 --total-timesteps 1000",
        "python ppo_perception.py --seed 1 --scene FloorPlan1 --masks box --exp-name ppo_perception__masks_box "
        "--total-timesteps 1000",
        "python ppo_perception.py --seed 2 --scene FloorPlan1 --masks box --exp-name ppo_perception__masks_box "
        "--total-timesteps 1000",
    ]


def test_sweep_only_ablations():
    cmds = sweep.sweep_commands(
        ["ppo_perception"], ["FloorPlan1"], [1], ["--masks gt"], python="python", only_ablations=True
    )
    assert cmds == [
        "python ppo_perception.py --seed 1 --scene FloorPlan1 --masks gt --exp-name ppo_perception__masks_gt"
    ]


def tiny_run(seed, total_timesteps, script=ROOT / "ppo_baseline.py"):
    """A training command that ends in seconds (its runs/ directory goes to the current directory)."""
    flags = "--scene FloorPlan1 --backend minithor --num-envs 2 --num-steps 64 --max-episode-steps 16 --threads 1"
    flags += " --eval-interval 0 --final-eval-episodes 2"  # checkpoints every 10 iterations
    return f"{sys.executable} {script} --seed {seed} {flags} --total-timesteps {total_timesteps}"


@pytest.mark.slow
def test_sweep_runs_jobs_on_submitit_and_logs_them(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", str(ROOT))  # the jobs unpickle sweep.SweepJob (the sweep runs from ROOT)
    log = tmp_path / "log.txt"
    executor = sweep.make_executor("local", str(tmp_path / "jobs"), timeout_min=10, workers=2)
    assert sweep.run_sweep(["true", "false"], executor, workers=2, log_path=str(log)) == 1
    text = log.read_text()
    assert text.startswith(sweep.LOG_HEADER) and "START (new) · " in text and "`true`" in text and "`false`" in text
    assert "END rc=0 · " in text and "END rc=1 (stderr: " in text  # the failed job's log is named


def test_sweep_on_slurm_writes_the_flags_into_the_sbatch_script(tmp_path, monkeypatch):
    """Without Slurm, --cluster slurm stops with one line; with an `srun` on PATH (a stand-in: nothing is submitted)
    the flags reach the sbatch script that submitit would submit."""
    monkeypatch.setenv("PATH", str(tmp_path))  # no srun here
    with pytest.raises(SystemExit) as stop:
        sweep.main(["--cluster", "slurm", "--jobs-dir", str(tmp_path / "jobs")])
    assert stop.value.code == 2
    (tmp_path / "srun").write_text("#!/bin/sh\n")
    (tmp_path / "srun").chmod(0o755)
    slurm = dict(cpus_per_task=8, gpus_per_node=1, mem_gb=32, slurm_partition="gpu")
    executor = sweep.make_executor("slurm", str(tmp_path / "jobs"), timeout_min=720, workers=20, slurm=slurm)
    script = executor._executor._make_submission_file_text("python -m x", "uid")  # submitit's own sbatch text
    for line in ("#SBATCH --partition=gpu", "#SBATCH --time=720", "#SBATCH --cpus-per-task=8", "#SBATCH --mem=32GB",
                 "#SBATCH --gpus-per-node=1"):  # fmt: skip
        assert line in script, script
    assert executor._executor.parameters["array_parallelism"] == 20


@pytest.mark.slow
def test_sweep_skips_a_finished_run_and_resumes_an_interrupted_one(tmp_path):
    """Two runs on the local executor, one after the other; the sweep is stopped (SIGTERM) during the second, after
    its first checkpoint; the same sweep, run again, skips the first and resumes the second to its full budget."""
    commands = [tiny_run(1, 128), tiny_run(2, 128 * 20)]  # the second checkpoints at 10 of its 20 iterations
    driver = (
        "import sys; from results.tools import sweep; "
        f"sys.exit(sweep.run_sweep({commands!r}, sweep.make_executor('local', 'jobs', 10, 1), 1, 'log.txt'))"
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-c", driver], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 300
        while not list(tmp_path.glob("runs/*__2__*/checkpoint.pt")) and time.time() < deadline:
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode != 0 and "KeyboardInterrupt" in err  # it was stopped, not finished
    (second,) = tmp_path.glob("runs/*__2__*")
    deadline = time.time() + 120  # the training script finishes its iteration, saves, and lets go of the run's lock
    while not (second / "checkpoint.pt").exists() or "got signal" not in "".join(
        p.read_text() for p in tmp_path.glob("jobs/*_log.out")
    ):
        assert time.time() < deadline, "the interrupted run never saved its checkpoint"
        time.sleep(0.2)
    step = torch.load(second / "checkpoint.pt", weights_only=True)["global_step"]
    assert 0 < step < 128 * 20 and not (second / "eval.json").exists()

    rerun = subprocess.run([sys.executable, "-c", driver], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=900)  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    log = (tmp_path / "log.txt").read_text()
    assert log.count("START (new)") == 2 and log.count("START (resume)") == 1 and "SWEEP INTERRUPTED" in log
    assert f"--resume {os.path.join('runs', second.name, 'checkpoint.pt')}" in log
    assert "1 of 2 runs already finished" in rerun.stderr
    for run_dir in tmp_path.glob("runs/*__minithor__*"):
        result = json.loads((run_dir / "eval.json").read_text())
        assert result["final"] and result["global_step"] >= 128
    assert json.loads((second / "eval.json").read_text())["global_step"] == 128 * 20


def test_mean_std_and_format():
    m, s, n = statistics.mean_std([1.0, 2.0, 3.0, math.nan])
    assert (m, s, n) == (2.0, 1.0, 3)
    assert statistics.fmt(2.0, 1.0) == "2.0 ± 1.0" and statistics.fmt(2.0, math.nan) == "2.0"


def test_mean_prints_alike_whichever_way_it_is_averaged():
    """5 seeds x 4 scenes whose mean is 61.45: over scenes' means numpy gives 61.449999999999996 (prints 61.4), over
    seeds' means 61.45 (61.5). Table I (over seeds) and the chance table (over scenes) must print one value."""
    x = [[43.0, 58.0, 49.0, 43.0], [83.0, 78.0, 38.0, 85.0], [88.0, 45.0, 55.0, 62.0], [69.0, 56.0, 38.0, 85.0],
         [71.0, 32.0, 78.0, 73.0]]  # fmt: skip
    over_seeds = statistics.mean_std(statistics.mean_std(row)[0] for row in x)[0]
    over_scenes = statistics.mean_std(statistics.mean_std(col)[0] for col in zip(*x))[0]
    assert f"{over_seeds:.1f}" == f"{over_scenes:.1f}" == "61.5"
    # rliable's point estimates come unrounded: numpy's mean over the scenes' means
    assert statistics.fmt_interval(61.449999999999996, 60.0, 63.0) == "61.5 [60.0, 63.0]"


def make_run(runs, name, exp_name, scene, seed, success, sps, weights=None):
    d = runs / name
    w = SummaryWriter(str(d))
    if weights:
        w.add_text("perception/weights", weights, 0)
    for step in (0, 100, 200):
        w.add_scalar("charts/success_rate", success * step / 200, step)
        w.add_scalar("charts/episodic_return", step / 10, step)
        w.add_scalar("charts/SPS", sps, step, walltime=1000.0 + step / sps)  # iterations at exactly sps
    w.close()
    ev = dict(
        success_rate=success,
        avg_cumulative_reward=10.0,
        navigation_efficiency=50.0,
        interaction_efficiency=1.5,
        episodes=10,
        global_step=200,
        scene=scene,
        backend="minithor",
        seed=seed,
        exp_name=exp_name,
    )
    (d / "eval.json").write_text(json.dumps(ev))


def test_aggregate_tables(tmp_path):
    runs = tmp_path / "runs"
    # baseline: seed 1 scenes average (20+40)/2 = 30, seed 2 -> 50: mean 40, sample std 14.142...
    make_run(runs, "a", "ppo_baseline", "FloorPlan1", 1, 20.0, 100)
    make_run(runs, "b", "ppo_baseline", "FloorPlan2", 1, 40.0, 100)
    make_run(runs, "c", "ppo_baseline", "FloorPlan1", 2, 50.0, 300)
    make_run(runs, "d", "ppo_perception", "FloorPlan1", 1, 60.0, 50, weights="yolo y.pt sha256:abc; sam mini s.pt")
    out = tmp_path / "results"
    aggregate.main([str(out), "--runs", str(runs)])
    readme = (out / "README.md").read_text()
    assert "- ppo_perception (1 runs): yolo y.pt sha256:abc; sam mini s.pt" in readme
    assert (out / "data" / "d" / "weights.txt").read_text() == "yolo y.pt sha256:abc; sam mini s.pt\n"
    assert not (out / "data" / "a" / "weights.txt").exists()
    # Table I averages each seed over the same scenes: baseline seed 2 ran only FloorPlan1, so seed 1's (20 + 40) / 2
    assert "| Success rate (%) | 60.0 | 30.0 | 73.5 ± 2.1 | 48.2 ± 4.5 |" in readme
    assert "ppo_baseline: 1 seed × FloorPlan1, FloorPlan2 (seeds that ran every one" in readme
    assert "| FloorPlan1 | 35.0 ± 21.2 (n=2) | 60.0 (n=1) |" in readme
    assert "| ppo_baseline | 167 ± 115 |" in readme  # steady-state SPS per run: 100, 100, 300
    # ablations compare on the scenes every variant ran (FloorPlan1): baseline seeds 1, 2 there -> 20, 50
    assert (
        "On FloorPlan1 (the scenes every variant ran)" in readme and "| ppo_baseline | 35.0 ± 21.2 |" in readme
    )  # SPS: mean of the second half of each run's values
    assert os.path.exists(out / "charts_success_rate.png") and os.path.exists(out / "data" / "a" / "curves.csv")
    # rebuilt from the committed data alone
    os.remove(out / "README.md")
    aggregate.main([str(out), "--no-collect"])
    assert (out / "README.md").read_text() == readme
    # the note's first line is the README's title (the study's question), the rest follows it
    note = "# Does it learn?\n\n**Answer:** Yes,\nat once ([why](../why/README.md)).\n\nMore.\n"
    (out / "note.md").write_text(note)
    aggregate.main([str(out), "--no-collect"])
    assert (out / "README.md").read_text().startswith(note)
    # the index beside the studies: no Table I study here; one line for this one, its answer on one line, its links
    # made relative to the index
    index = (tmp_path / "README.md").read_text()
    assert index.startswith("# Results\n") and "No Table I runs yet." in index
    assert index.rstrip().endswith("- [Does it learn?](results/README.md): Yes, at once ([why](why/README.md)).")
    with pytest.raises(SystemExit):  # collecting runs/ needs the study they belong to
        aggregate.main(["--runs", str(runs)])


def test_per_target_table_pools_episodes_by_hand():
    """Success per target over every run's per_episode records: baseline Mug 1 of 2 (two runs), Pan 0 of 1; the
    oracle Mug 1 of 1; a run without records is left out, and no records at all gives no table."""
    ep = lambda target, success: dict(target_type=target, success=success)  # noqa: E731
    groups = {
        "ppo_baseline": [
            dict(scene="FloorPlan1", per_episode=[ep("Mug", True), ep("Pan", False)]),
            dict(scene="FloorPlan2", per_episode=[ep("Mug", False)]),
            dict(scene="FloorPlan3"),  # from before per_episode existed
        ],
        "oracle": [dict(scene="FloorPlan1", per_episode=[ep("Mug", True)])],
    }
    table = tables.per_target_table(groups)
    assert "ppo_baseline: 2 (FloorPlan1, FloorPlan2); oracle: 1 (FloorPlan1)" in table
    assert "| Target | ppo_baseline | oracle |" in table
    assert "| Mug | 50 (2) | 100 (1) |" in table and "| Pan | 0 (1) | – |" in table
    assert table.index("| Mug |") < table.index("| Pan |")  # the most episodes first
    assert tables.per_target_table({"ppo_baseline": [dict(scene="FloorPlan1")]}) is None


def test_behaviour_table_by_hand():
    """Per agent and scene: success split at start distance 0, wrong pickups and attempts per episode (records
    without wrong_pickups, from before it was counted, are left out of its mean only, and the cell says so)."""
    ep = lambda d, won, wrong, tries: dict(optimal_path_length=d, success=won, wrong_pickups=wrong,  # noqa: E731
                                           interaction_attempts=tries)  # fmt: skip
    old = dict(optimal_path_length=0.5, success=False, interaction_attempts=4)
    groups = {
        "ppo_baseline": [
            dict(scene="FloorPlan1", per_episode=[ep(0, True, 0, 1), ep(0, False, 3, 5), ep(1.25, True, 1, 2)]),
            dict(scene="FloorPlan1", per_episode=[old]),
            dict(scene="FloorPlan2"),
        ],
    }
    table = tables.behaviour_table(groups)
    # near: 1 of 2; far: 1 of 2 (one from the old run); wrong: (0 + 3 + 1) / 3; attempts: (1 + 5 + 2 + 4) / 4
    assert "| ppo_baseline | FloorPlan1 | 2 | 50 (2) | 50 (2) | 1.3 (1 of 2 runs) | 3.0 |" in table
    assert "FloorPlan2" not in table
    assert tables.behaviour_table({"ppo_baseline": [dict(scene="FloorPlan1")]}) is None


def test_a_partial_ablation_does_not_shrink_the_ablation_table():
    """The default perception agent ran FloorPlan1-2 (seed 1: 60, 80 -> 70); a variant so far only FloorPlan1: the
    table stays on FloorPlan1-2, with the baseline's (20 + 40) / 2 = 30, and names the variant below it instead."""

    def run(scene, success):
        return dict(scene=scene, seed=1, success_rate=success, avg_cumulative_reward=1.0,
                    navigation_efficiency=50.0, interaction_efficiency=2.0)  # fmt: skip

    groups = {
        "ppo_perception": [run("FloorPlan1", 60.0), run("FloorPlan2", 80.0)],
        "ppo_perception__conf_0.25": [run("FloorPlan1", 10.0)],
        "ppo_baseline": [run("FloorPlan1", 20.0), run("FloorPlan2", 40.0)],
    }
    table = tables.ablation_table(groups)
    assert table.startswith("On FloorPlan1, FloorPlan2 (the scenes every variant ran)")
    assert "| ppo_perception | 70.0 |" in table and "| ppo_baseline | 30.0 |" in table
    assert "| ppo_perception__conf_0.25 |" not in table
    assert table.endswith(
        "until they have run every one of these scenes: ppo_perception__conf_0.25 (so far FloorPlan1)."
    )
    groups["ppo_perception__conf_0.25"].append(run("FloorPlan2", 30.0))  # now complete: a row, (10 + 30) / 2
    table = tables.ablation_table(groups)
    assert "| ppo_perception__conf_0.25 | 20.0 |" in table and "until they have run" not in table


@pytest.mark.slow
def test_compare_sps_runs_both_scripts(capsys):
    """Two tiny runs; --perception-flags reach ppo_perception only (ppo_baseline would exit 2 on --precision)."""
    from results.speed import compare_sps

    compare_sps.main(
        ["--total-timesteps", "256", "--num-envs", "2", "--num-steps", "64", "--perception-flags", "--precision bf16"]
    )
    last = capsys.readouterr().out.strip().splitlines()[-1]
    values = dict(kv.split("=") for kv in last.split())
    assert set(values) == {"baseline_sps", "perception_sps", "ratio"}
    x, y, r = (float(values[k]) for k in ("baseline_sps", "perception_sps", "ratio"))
    assert x > 0 and y > 0 and abs(r - y / x) < 5e-3  # the printed values are rounded


def test_sweep_skips_finished_runs_and_resumes_interrupted_ones(tmp_path):
    """plan(): a run whose eval.json is final is skipped; one with only a periodic eval.json and a checkpoint goes
    on from the checkpoint; one with no directory (or none of its seed/variant) starts anew."""
    cmd = "python ppo_perception.py --seed 2 --scene FloorPlan3 --masks box --exp-name ppo_perception__masks_box"
    done = tmp_path / "FloorPlan3__ppo_perception__masks_box__minithor__2__100"
    done.mkdir()
    (done / "eval.json").write_text(json.dumps(dict(final=True)))
    assert sweep.plan(cmd, str(tmp_path)) == (None, "done")
    newer = tmp_path / "FloorPlan3__ppo_perception__masks_box__minithor__2__200"  # a later, interrupted try
    newer.mkdir()
    (newer / "eval.json").write_text(json.dumps(dict(final=False)))
    (newer / "checkpoint.pt").write_bytes(b"")
    assert sweep.plan(cmd, str(tmp_path)) == (f"{cmd} --resume {newer / 'checkpoint.pt'}", "resume")
    other_seed = cmd.replace("--seed 2", "--seed 3")
    assert sweep.plan(other_seed, str(tmp_path)) == (other_seed, "new")
    default_variant = "python ppo_perception.py --seed 2 --scene FloorPlan3"  # exp_name ppo_perception: not a prefix
    assert sweep.plan(default_variant, str(tmp_path)) == (default_variant, "new")
    # a new machine: runs/ is empty, results/table1_v1/data holds the committed runs (a final one and a periodic one)
    data, fresh = tmp_path / "data", tmp_path / "fresh_runs"
    for name, final in (("FloorPlan3__ppo_perception__masks_box__minithor__3__300", True),
                        ("FloorPlan4__ppo_perception__masks_box__minithor__3__400", False)):  # fmt: skip
        (data / name).mkdir(parents=True)
        (data / name / "eval.json").write_text(json.dumps(dict(final=final, success_rate=50.0)))
    assert sweep.plan(other_seed, str(fresh)) == (other_seed, "new")
    assert sweep.restore_finished(str(data), str(fresh)) == 1
    assert sweep.plan(other_seed, str(fresh)) == (None, "done")
    assert sweep.restore_finished(str(data), str(fresh)) == 0  # never overwrites what runs/ has


def test_unfinished_runs_are_carried_to_a_new_machine_and_resume_there(tmp_path):
    """aggregate --carry at a stop copies the study's unfinished runs (checkpoint and events) into its inflight/; on a
    new machine --restore-from puts them back in runs/, where plan() resumes them, and never over a run it has. A
    finished run, another study's run and a run started again leave no copy; a copy goes when its run finishes."""
    study, runs, fresh = tmp_path / "results" / "pilot", tmp_path / "runs", tmp_path / "fresh_runs"
    cmds = [f"python ppo_baseline.py --seed {seed} --scene FloorPlan1 --total-timesteps 1000" for seed in (1, 2, 3)]
    study.mkdir(parents=True)
    resumed = f"{cmds[0]} --resume runs/FloorPlan1__ppo_baseline__minithor__1__100/checkpoint.pt"  # logged again
    (study / "LOG.md").write_text("".join(f"- t START (new) · c · cpu · `{cmd}`\n" for cmd in [*cmds, resumed]))

    def run(name, step=None, final=None):
        (runs / name).mkdir(parents=True)
        if step is not None:
            (runs / name / "checkpoint.pt").write_text(f"step {step}")
            (runs / name / "events.out.tfevents.1.vm").write_text(f"events to {step}")
        if final is not None:
            (runs / name / "eval.json").write_text(json.dumps(dict(final=final)))

    run("FloorPlan1__ppo_baseline__minithor__1__100", step=400, final=False)  # training
    run("FloorPlan1__ppo_baseline__minithor__2__100", step=1000, final=True)  # finished
    run("FloorPlan1__ppo_baseline__minithor__3__100", step=200)  # superseded by the run below, started again
    run("FloorPlan1__ppo_baseline__minithor__3__200", step=100)
    run("FloorPlan5__ppo_baseline__minithor__1__100", step=300)  # another study's
    carried, removed = sweep.carry_unfinished(str(study), str(runs))
    assert carried == ["FloorPlan1__ppo_baseline__minithor__1__100", "FloorPlan1__ppo_baseline__minithor__3__200"]
    assert removed == [] and sorted(p.name for p in (study / "inflight").iterdir()) == carried
    copy = study / "inflight" / carried[0]
    assert sorted(p.name for p in copy.iterdir()) == ["checkpoint.pt", "eval.json", "events.out.tfevents.1.vm"]
    (study / "data" / "FloorPlan1__ppo_baseline__minithor__2__100").mkdir(parents=True)
    shutil.copy(
        runs / "FloorPlan1__ppo_baseline__minithor__2__100" / "eval.json",
        study / "data" / "FloorPlan1__ppo_baseline__minithor__2__100",
    )
    # a new machine: the finished run is done, the carried ones resume from their checkpoints
    (fresh / carried[1]).mkdir(parents=True)  # this machine has that run already: it stays as it is
    assert sweep.restore(str(study / "data"), str(fresh)).startswith("restored 1 finished runs from")
    assert (fresh / carried[1] / "checkpoint.pt").exists() is False
    assert sweep.plan(cmds[0], str(fresh)) == (f"{cmds[0]} --resume {fresh / carried[0] / 'checkpoint.pt'}", "resume")
    assert (fresh / carried[0] / "events.out.tfevents.1.vm").read_text() == "events to 400"
    assert sweep.plan(cmds[1], str(fresh)) == (None, "done")
    # the next stop: seed 1 has finished (its copy goes), seed 3 goes on (its copy is replaced)
    (runs / carried[0] / "eval.json").write_text(json.dumps(dict(final=True)))
    (runs / carried[1] / "checkpoint.pt").write_text("step 500")
    assert sweep.carry_unfinished(str(study), str(runs)) == ([carried[1]], [carried[0]])
    assert (study / "inflight" / carried[1] / "checkpoint.pt").read_text() == "step 500"
    assert sweep.restore_unfinished(str(tmp_path / "nothing"), str(fresh)) == 0


def test_the_estimate_takes_the_sps_of_the_studys_own_runs_on_this_cpu(tmp_path):
    """measured_sps: steps over wall clock of the study's finished runs that trained on this CPU alone, median per
    exp_name; a run of another CPU, one resumed across two, an unfinished one, random and an --eval-only evaluation
    are left out."""
    data = tmp_path / "pilot" / "data"
    runs = [("a1", "ppo_baseline", "A", None, True, 10.0), ("a2", "ppo_baseline", "A", None, True, 20.0),
            ("a3", "ppo_baseline", "A", None, True, 40.0), ("b", "ppo_baseline", "B", None, True, 1.0),
            ("ab", "ppo_baseline", "A", ["B", "A"], True, 1.0), ("p", "ppo_perception", "A", ["A", "A"], True, 8.0),
            ("u", "ppo_perception", "A", None, False, 1.0), ("r", "random", "A", None, True, 1.0),
            ("e", "ppo_perception", "A", ["A"], True, 0.5)]  # fmt: skip
    for name, exp_name, cpu, trained, final, wall in runs:
        (data / name).mkdir(parents=True)
        record = dict(exp_name=exp_name, cpu=cpu, final=final, global_step=1000)
        if trained:
            record["trained_on"] = [dict(from_step=0, cpu=c) for c in trained]
        if name == "e":  # an --eval-only evaluation of a trained policy: its steps are the policy's, not its own
            record["trained_run"] = "p"
        (data / name / "eval.json").write_text(json.dumps(record))
        (data / name / "cost.json").write_text(json.dumps(dict(wall_clock_s=wall)))
    where = f"{tmp_path / 'pilot'}, "
    assert sweep.measured_sps(str(data), "A") == {"ppo_baseline": (50.0, where + "3 runs on this CPU"),
                                                  "ppo_perception": (125.0, where + "1 run on this CPU")}  # fmt: skip
    assert sweep.measured_sps(str(data), "C") == {}


def test_aggregate_puts_chance_and_the_ceiling_beside_the_agents(tmp_path):
    """random / oracle eval.json (results/tools/reference_policies.py: no TensorBoard events) become Table I columns and
    per-scene columns, and stay out of the cost table."""
    runs = tmp_path / "runs"
    make_run(runs, "a", "ppo_baseline", "FloorPlan1", 1, 40.0, 100)
    for name, success in (("random", 30.0), ("oracle", 98.0)):
        d = runs / f"FloorPlan1__{name}__minithor__0__1"
        d.mkdir(parents=True)
        ev = dict(success_rate=success, avg_cumulative_reward=2.0, navigation_efficiency=20.0,
                  interaction_efficiency=9.0, episodes=100, global_step=0, scene="FloorPlan1", backend="minithor",
                  seed=0, exp_name=name, final=True)  # fmt: skip
        (d / "eval.json").write_text(json.dumps(ev))
    unfinished = runs / "FloorPlan2__ppo_baseline__minithor__1__5"  # a periodic eval of a run still training
    unfinished.mkdir()
    (unfinished / "eval.json").write_text(json.dumps(dict(final=False)))
    out = tmp_path / "results"
    aggregate.main([str(out), "--runs", str(runs)])
    readme = (out / "README.md").read_text()
    assert "| random (same episodes) | oracle (same episodes) |" in readme
    assert "| Success rate (%) | 40.0 | 73.5 ± 2.1 | 48.2 ± 4.5 | 30.0 | 98.0 |" in readme
    assert "| FloorPlan1 | 40.0 (n=1) | 30.0 (n=1) | 98.0 (n=1) |" in readme
    assert "| random |" not in readme.split("## Cost")[1].split("## Provenance")[0]
    assert "| random | not recorded | not recorded | not recorded | not recorded | 1 |" in readme
    assert "| ppo_baseline | 1 | 40.0 | 30.0 | 98.0 | +10.0 |" in readme  # learning beyond chance, same scene
    assert not (out / "data" / unfinished.name).exists()


# Four seeds on a hard kitchen and an easy one, so that the IQM, the mean and each kitchen's gap all differ. Perception
# has one lucky seed on FloorPlan1 (90). Each agent's IQM is the mean of its middle 4 of 8 scores.
HARD_AND_EASY = {
    "ppo_perception": {"FloorPlan1": (30.0, 34.0, 38.0, 90.0), "FloorPlan2": (62.0, 64.0, 66.0, 68.0)},
    "ppo_baseline": {"FloorPlan1": (10.0, 12.0, 14.0, 16.0), "FloorPlan2": (60.0, 62.0, 64.0, 70.0)},
}


def test_interval_table_uses_rliable_on_seeds_by_scenes(tmp_path):
    """By hand, from HARD_AND_EASY. IQM: perception (38 + 62 + 64 + 66) / 4 = 57.5, baseline (14 + 16 + 60 + 62) / 4 =
    38.0, a gap of +19.5; mean: 56.5 and 38.5, a gap of +18.0; per kitchen, the means' gap is +35.0 on FloorPlan1 and
    +1.0 on FloorPlan2, the IQMs' (middle two of four) 36 - 13 = +23.0 and 65 - 63 = +2.0. P(improvement): 1 on
    FloorPlan1 (every perception run beats every baseline run), 10 / 16 on FloorPlan2 (62 ties 62, 64 ties 64), so
    (1 + 0.625) / 2 = 0.8125."""
    runs = tmp_path / "runs"
    for agent, scenes in HARD_AND_EASY.items():
        for scene, successes in scenes.items():
            for seed, success in enumerate(successes, 1):
                make_run(runs, f"{agent}{scene}{seed}", agent, scene, seed, success, 100)
    make_run(runs, "x", "ppo_perception__masks_box", "FloorPlan1", 1, 90.0, 100)  # fewer scenes: left out
    groups = collections.defaultdict(list)
    aggregate.collect(str(runs), str(tmp_path / "data"))
    for r in aggregate.load(str(tmp_path / "data")):
        groups[r["exp_name"]].append(r)
    table = tables.interval_table(groups, reps=200)
    rows = {line.split(" | ")[0][2:]: line for line in table.splitlines() if "| Success rate (%) |" in line}
    assert rows["ppo_perception"].startswith("| ppo_perception | Success rate (%) | 57.5 [")
    assert "] | 56.5 [" in rows["ppo_perception"] and "| 0.81 [" in rows["ppo_perception"]
    assert rows["ppo_baseline"].startswith("| ppo_baseline | Success rate (%) | 38.0 [")
    assert "] | 38.5 [" in rows["ppo_baseline"] and rows["ppo_baseline"].endswith("| – | 4 |")
    assert "masks_box" not in table and "On FloorPlan1, FloorPlan2" in table
    # Table I averages each seed over the kitchens first: perception 46, 49, 52, 79; the baseline 35, 37, 39, 43
    assert "| Success rate (%) | 56.5 ± 15.2 | 38.5 ± 3.4 |" in tables.table_one(groups)
    per_scene = tables.per_scene_table(groups)
    assert "| FloorPlan1 | 13.0 ± 2.6 (n=4) | 48.0 ± 28.2 (n=4) |" in per_scene
    assert "| FloorPlan2 | 64.0 ± 4.3 (n=4) | 65.0 ± 2.6 (n=4) |" in per_scene

    c = statistics.compare(groups, "ppo_perception", "ppo_baseline", reps=200)
    assert c["diff"][0] == pytest.approx(19.5) and c["p"][0] == pytest.approx(0.8125)
    # Resampled within each kitchen, perception's IQM is at least (30 + 30 + 62 + 62) / 4 = 46 and the baseline's at
    # most (16 + 16 + 70 + 70) / 4 = 43, so the interval lies above 3 (and below 79 - 35 = 44).
    assert 3.0 <= c["diff"][1] <= 19.5 <= c["diff"][2] <= 44.0 and c["excludes_zero"]
    hard = statistics.compare(groups, "ppo_perception", "ppo_baseline", reps=200, scenes=["FloorPlan1"])
    easy = statistics.compare(groups, "ppo_perception", "ppo_baseline", reps=200, scenes=["FloorPlan2"])
    assert (hard["diff"][0], hard["p"][0]) == (pytest.approx(23.0), pytest.approx(1.0))
    assert (easy["diff"][0], easy["p"][0]) == (pytest.approx(2.0), pytest.approx(0.625))
    mixed = dict(c, diff=(15.2, 7.0, 24.0), p=(0.62, 0.38, 0.88))  # IQM apart, P(improvement) not clear of 0.5
    assert "but the P(improvement) interval includes 0.5" in aggregate.comparison_sentence("a", "b", mixed)
    np.random.seed(12345)  # rliable draws from numpy's global RNG: compare() seeds it, so the interval is the same
    assert statistics.compare(groups, "ppo_perception", "ppo_baseline", reps=200) == c
    sentence = aggregate.comparison_sentence("ppo_perception", "ppo_baseline", c)
    assert "(4 and 4 seeds x 2 scenes): IQM success +19.5 [" in sentence and "P(improvement) 0.81 [" in sentence
    assert "excludes 0 (0 = no difference): ppo_perception is better" in sentence
    same = statistics.compare({"a": groups["ppo_perception"], "b": groups["ppo_perception"]}, "a", "b", reps=200)
    assert same["diff"][0] == 0.0 and not same["excludes_zero"]
    assert "includes 0 (0 = no difference)" in aggregate.comparison_sentence("a", "b", same)
    # the variant is compared with the default on the one scene it ran
    assert statistics.comparison_pairs(groups) == [("ppo_perception", "ppo_baseline"),
                                                  ("ppo_perception__masks_box", "ppo_perception")]  # fmt: skip
    # a variant is compared with the group it modifies: the longest name it extends at a flag boundary
    names = dict.fromkeys(["ppo_baseline", "ppo_baseline__prev-action", "ppo_perception__detections_gt_masks_gt",
                           "ppo_perception__detections_gt_masks_gt_prev-action", "ppo_perception__masks_gt", "random"])  # fmt: skip
    assert statistics.base_of("ppo_perception__detections_gt_masks_gt_prev-action", names) == (
        "ppo_perception__detections_gt_masks_gt"
    )
    assert statistics.base_of("ppo_baseline__prev-action", names) == "ppo_baseline"
    assert statistics.base_of("ppo_perception__detections_gt_masks_gt", names) is None  # no ppo_perception here
    assert statistics.base_of("ppo_perception__masks_gt", dict(names, ppo_perception=None)) == "ppo_perception"
    assert statistics.base_of("ppo_baseline", names) is None and statistics.base_of("random", names) is None
    # where both agents ran the same variant, perception is compared with the baseline there too
    budget = dict.fromkeys(["ppo_baseline", "ppo_baseline_400k", "ppo_perception", "ppo_perception_400k",
                            "ppo_perception__masks_gt", "oracle"])  # fmt: skip
    assert statistics.comparison_pairs(budget) == [
        ("ppo_perception", "ppo_baseline"), ("ppo_perception_400k", "ppo_baseline_400k"),
        ("ppo_baseline_400k", "ppo_baseline"), ("ppo_perception_400k", "ppo_perception"),
        ("ppo_perception__masks_gt", "ppo_perception"),
    ]  # fmt: skip
    top = aggregate.headline(groups, reps=200)
    assert len(top) == 2 and "**56.5 %** success vs RGB baseline **38.5 %**" in top[0] and "4 seeds" in top[0]
    assert "Details" not in top[1]  # results/README.md's own copy links nowhere; README.md's names the file
    linked = aggregate.headline(groups, reps=200, link="results/table1_v1/README.md")
    assert linked[1] == top[1] + " Details: [results/table1_v1/README.md](results/table1_v1/README.md)."
    assert "+19.5 [" in top[1] and "excludes 0 (0 = no difference): perception is better" in top[1]
    one_seed = dict(groups, ppo_perception=[r for r in groups["ppo_perception"] if r["seed"] == 1])
    c1 = statistics.compare(one_seed, "ppo_perception", "ppo_baseline", reps=200)
    assert "rests on a single seed of ppo_perception" in aggregate.comparison_sentence(
        "ppo_perception", "ppo_baseline", c1
    )
    top1 = aggregate.headline(one_seed, reps=200)
    assert "1 seed of perception, 4 of the baseline" in top1[0] and "single seed of perception" in top1[1]
    readme = tmp_path / "README.md"
    readme.write_text("# Title\n<!-- headline -->\nold\n<!-- /headline -->\nrest\n")
    assert aggregate.write_headline(str(readme), top)
    assert readme.read_text() == "# Title\n<!-- headline -->\n" + "  \n".join(top) + "\n<!-- /headline -->\nrest\n"


def test_sample_efficiency_is_the_mean_over_seeds_and_scenes(tmp_path):
    """Two seeds x two scenes, eval curves 0 -> 40 and 20 -> 60 (and +10 on the second scene) at steps 0 and 100:
    the mean curve runs from 15 to 55 %; its interval holds the mean and lies within the runs' range."""
    runs = tmp_path / "runs"
    for seed, (start, end) in ((1, (0.0, 40.0)), (2, (20.0, 60.0))):
        for scene, shift in (("FloorPlan1", 0.0), ("FloorPlan2", 10.0)):
            w = SummaryWriter(str(runs / f"r{seed}{scene}"))
            w.add_scalar("eval/success_rate", start + shift, 0)
            w.add_scalar("eval/success_rate", end + shift, 100)
            w.close()
            (runs / f"r{seed}{scene}" / "eval.json").write_text(json.dumps(
                dict(exp_name="ppo_baseline", scene=scene, seed=seed, success_rate=end, global_step=100, final=True,
                     backend="minithor", avg_cumulative_reward=0.0, navigation_efficiency=None,
                     interaction_efficiency=1.0)))  # fmt: skip
    aggregate.collect(str(runs), str(tmp_path / "data"))
    # runs/ rebuilt on a new machine from results/table1_v1/data (eval.json only, no event files): the curves stay
    curves = (tmp_path / "data" / "r1FloorPlan1" / "curves.csv").read_text()
    assert curves.count("eval/success_rate") == 2
    for f in (runs / "r1FloorPlan1").glob("events.out.tfevents.*"):
        f.unlink()
    assert aggregate.collect(str(runs), str(tmp_path / "data")) == 0  # nothing changed since the first collect
    assert aggregate.collect(str(runs), str(tmp_path / "data"), recollect=True) == 3
    assert (tmp_path / "data" / "r1FloorPlan1" / "curves.csv").read_text() == curves
    loaded = aggregate.load(str(tmp_path / "data"))
    steps, mean, low, high, seeds, scenes = plots.sample_efficiency(loaded, 200, points=3)
    assert list(steps) == [0.0, 100.0] and (seeds, scenes) == (2, 2)  # the evaluations all runs made, not a grid
    assert mean == pytest.approx([15.0, 55.0])
    assert (low <= mean).all() and (mean <= high).all() and low[0] >= 5.0 and high[-1] <= 70.0
    # runs that share no two evaluation steps are interpolated onto a grid they all span
    for r in loaded:
        if r["seed"] == 2:
            path = Path(r["curves_path"])
            path.write_text(path.read_text().replace(",0,", ",10,").replace(",100,", ",110,"))
    steps, mean, *_ = plots.sample_efficiency(loaded, 200, points=3)
    assert list(steps) == [10.0, 55.0, 100.0]
    assert mean == pytest.approx([(4 + 20 + 14 + 30) / 4, (22 + 38 + 32 + 48) / 4, (40 + 56 + 50 + 66) / 4])


def test_wall_clock_of_a_resumed_run_leaves_out_the_time_it_lay_stopped(tmp_path):
    """A run trains 100 s (steps 0-100), lies stopped for an hour, then resumes in a new event file and trains 300 s
    more (steps 100-400): it ran 400 s, not the 4300 s from its first event to its last."""
    run = tmp_path / "runs" / "r"
    for suffix, walls in ((".first", {0: 1000.0, 100: 1100.0}), (".resume", {100: 5000.0, 400: 5300.0})):
        w = SummaryWriter(str(run), filename_suffix=suffix)
        for step, wall in walls.items():
            w.add_scalar("charts/SPS", 1.0, step, walltime=wall)
        w.close()
    assert len(list(run.glob("events.out.tfevents.*"))) == 2
    assert aggregate.running_wall_clock_s(str(run)) == pytest.approx(400.0)
    (run / "eval.json").write_text(json.dumps(dict(exp_name="ppo_baseline", scene="FloorPlan1", seed=1, final=True)))
    aggregate.collect(str(tmp_path / "runs"), str(tmp_path / "data"))
    cost = json.loads((tmp_path / "data" / "r" / "cost.json").read_text())
    assert cost["wall_clock_s"] == pytest.approx(400.0)
    assert math.isnan(aggregate.running_wall_clock_s(str(tmp_path)))  # no event file


def test_a_study_collects_only_the_runs_its_sweep_started(tmp_path):
    """runs/ holding two studies' runs: the study's LOG.md names its commands, so its collect takes their runs, their
    --eval-only evaluations and random/oracle on their kitchens, and leaves the other study's runs (and a seed it did
    not start) alone; --every-run takes all; a study without LOG.md takes all, as before."""
    study = tmp_path / "results" / "mine"
    study.mkdir(parents=True)
    trained = "FloorPlan1__ppo_baseline__minithor__1__100"
    (study / "LOG.md").write_text(
        "# Sweep log\n\n"
        "- 2026-12-22T10:00:00+00:00 START (new) · commit abc (clean) · AMD EPYC · "
        "`python ppo_baseline.py --seed 1 --scene FloorPlan1 --backend minithor --task v2`\n"
        "- 2026-12-22T11:00:00+00:00 START (resume) · commit abc (clean) · AMD EPYC · "
        f"`python ppo_baseline.py --eval-only --resume runs/{trained}/checkpoint.pt --scene FloorPlan22 --task v2`\n"
    )  # fmt: skip
    runs = tmp_path / "runs"
    mine = [trained, "FloorPlan1__random__minithor__0__300", "FloorPlan1__oracle__minithor__0__301",
            f"{trained}__on__FloorPlan22__v2__400"]  # fmt: skip
    others = ["FloorPlan5__ppo_baseline__minithor__1__500", "FloorPlan1__ppo_baseline__minithor__2__600",
              "FloorPlan5__random__minithor__0__700", f"{trained}__on__FloorPlan23__v2__800"]  # fmt: skip
    for name in mine + others:
        make_run(runs, name, "ppo_baseline", "FloorPlan1", 1, 20.0, 100)
    belongs = sweep.run_filter(str(study))
    assert [n for n in mine + others if belongs(n)] == mine
    assert aggregate.collect(str(runs), str(study / "data"), belongs=belongs) == 4
    assert sorted(p.name for p in (study / "data").iterdir()) == sorted(mine)
    aggregate.main([str(study), "--runs", str(runs), "--every-run"])
    assert len(list((study / "data").iterdir())) == 8
    assert sweep.run_filter(str(tmp_path)) is None  # no LOG.md


def test_collect_skips_a_run_unchanged_since_it_was_collected(tmp_path):
    """A second collect leaves an unchanged run alone; a run that trained on (a newer event file) or whose eval.json
    changed is collected again, and so is every run with recollect."""
    run = tmp_path / "runs" / "r"
    w = SummaryWriter(str(run))
    w.add_scalar("eval/success_rate", 40.0, 100)
    w.close()
    record = dict(exp_name="ppo_baseline", scene="FloorPlan1", seed=1, final=True, success_rate=40.0)
    (run / "eval.json").write_text(json.dumps(record))
    data = tmp_path / "data"
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 1
    curves = data / "r" / "curves.csv"
    curves.write_text("tag,step,value\n")  # a mark: a skipped run keeps it, a recollected one loses it
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 0 and curves.read_text() == "tag,step,value\n"
    assert aggregate.collect(str(tmp_path / "runs"), str(data), recollect=True) == 1
    assert "eval/success_rate,100,40" in curves.read_text()
    (run / "eval.json").write_text(json.dumps(dict(record, success_rate=45.0)))
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 1
    assert json.loads((data / "r" / "eval.json").read_text())["success_rate"] == 45.0
    events = next(run.glob("events.out.tfevents.*"))
    later = time.time() + 3600
    os.utime(events, (later, later))  # the run wrote to its event file after it was collected (e.g. a --resume)
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 1
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 1  # its event file is still the newer one
    (data / "r" / "cost.json").unlink()  # a collect cut short before it wrote cost.json: the run is redone
    os.utime(events, (0, 0))
    assert aggregate.collect(str(tmp_path / "runs"), str(data)) == 1


def test_benchmark_speed_takes_the_steady_state(tmp_path):
    """Steps over wall time between the third and the last charts/SPS events: 1024-step iterations of 2 s each after
    a slow start (10 s, 5 s) -> 512 SPS, whatever the cumulative SPS values say."""
    from results.speed import benchmark_speed

    w = SummaryWriter(str(tmp_path))
    walls = [10.0, 15.0, 17.0, 19.0, 21.0]
    for i, wall in enumerate(walls):
        w.add_scalar("charts/SPS", 1.0, 1024 * (i + 1), walltime=wall)
    w.close()
    assert benchmark_speed.steady_sps(str(tmp_path)) == pytest.approx(2 * 1024 / 4.0)  # steps 3072 -> 5120


def test_a_variant_with_several_seeds_on_one_scene_is_also_compared_there():
    """One seed ran both scenes, three ran FloorPlan1: the two-scene comparison rests on one seed, so the text adds
    the FloorPlan1 one, where IQM 75 vs 45 (three values each: nothing trimmed) is +30 and every resample is > 0."""

    def runs(successes, fp2):
        return [dict(scene="FloorPlan1", seed=s, success_rate=v) for s, v in zip((1, 2, 3), successes)] + [
            dict(scene="FloorPlan2", seed=1, success_rate=fp2)
        ]

    groups = {"agent": runs([40.0, 45.0, 50.0], 70.0), "agent_variant": runs([70.0, 75.0, 80.0], 90.0)}
    first, second = aggregate.comparisons_text(groups, reps=200).splitlines()
    assert first.startswith("- **agent_variant vs agent** (1 and 1 seeds x 2 scenes)") and "single seed" in first
    assert second.startswith("  - on FloorPlan1, where both ran several seeds: **agent_variant vs agent** (3 and 3")
    assert "IQM success +30.0 [" in second and "excludes 0 (0 = no difference)" in second
    groups["agent"] = groups["agent"][:1] + groups["agent"][3:]  # one seed everywhere: nothing to add
    assert len(aggregate.comparisons_text(groups, reps=200).splitlines()) == 1


def test_benchmark_peers_takes_each_ratio_within_its_round():
    """Ratios are taken round by round and their median reported (the VM drifts between rounds): rounds of 300/250,
    330/300 and 360/400 SPS give 1.20, 1.10 and 0.90, median 1.10, not the ratio of the means (330/316.7 = 1.04)."""
    import numpy as np

    from results.speed.benchmark_peers import ratio_line

    ratios = np.array([300.0, 330.0, 360.0]) / np.array([250.0, 300.0, 400.0])
    assert ratio_line("a / b", ratios) == "a / b = 1.10 (median of 3 rounds: 1.20, 1.10, 0.90)"
    assert ratio_line("a / b", np.array([1.06])) == "a / b = 1.06"


def test_profile_peers_finds_every_phase_marker_in_the_baseline(tmp_path):
    """profile_peers puts the baseline's samples in phases by the lines of its __main__ block: every marker is found,
    in order, in today's ppo_baseline.py; a script without one stops with a message naming it."""
    from results.speed.profile_peers import BASELINE_MARKERS, baseline_line_phases

    phases = baseline_line_phases(ROOT / "ppo_baseline.py")
    assert {phase for _, phase in BASELINE_MARKERS} <= set(phases.values())
    broken = tmp_path / "ppo_baseline.py"
    broken.write_text((ROOT / "ppo_baseline.py").read_text().replace("evaluation.due(global_step)", "due()"))
    with pytest.raises(SystemExit, match="no line with 'if evaluation.due"):
        baseline_line_phases(broken)


def test_benchmark_env_workers_steps_every_mode(capsys):
    """A tiny run: the three modes step the same envs (two, in two worker processes for the groups mode) and print
    one figure each; a bad --groups is refused with a message."""
    from results.speed import benchmark_env_workers

    benchmark_env_workers.main(["--num-envs", "2", "--warmup", "1", "--steps", "2", "--rounds", "1"])
    out = capsys.readouterr().out
    assert "AMX:" in out
    for mode in ("sync", "async", "groups (2 processes)"):
        assert re.search(rf"^{re.escape(mode)}: ms_per_vector_step=\d+\.\d\d$", out, re.M), out
    assert re.search(r"^sync: \d+ GetInteractablePoses misses in 4 env steps, \d+ of \d+ ms$", out, re.M), out
    with pytest.raises(SystemExit):
        benchmark_env_workers.main(["--num-envs", "2", "--groups", "3"])
    assert "--groups must be in 1..2" in capsys.readouterr().err


def test_benchmark_threads_times_both_layouts(capsys, monkeypatch):
    """The layouts' runs, with run_once stubbed (each real run is a training subprocess, minutes under load): the
    script alone with --threads 2 (seed 1), then two runs at once with --threads 1 (seeds 1 and 2) whose speeds add
    up; the extra flags reach every run."""
    from results.speed import benchmark_threads

    calls = []

    def fake_run_once(tree, script, iterations, cache_dir, seed=1, extra=()):
        calls.append((script, iterations, seed, tuple(extra)))
        return {"2": 400.0, "1": 260.0 + seed}[extra[1]]

    monkeypatch.setattr(benchmark_threads, "run_once", fake_run_once)
    benchmark_threads.main(["--scripts", "ppo_baseline", "--iterations", "5", "--extra", "--num-envs 4"])
    out = capsys.readouterr().out
    assert sorted(calls) == [("ppo_baseline", 5, 1, ("--threads", "1", "--num-envs", "4")),
                             ("ppo_baseline", 5, 1, ("--threads", "2", "--num-envs", "4")),
                             ("ppo_baseline", 5, 2, ("--threads", "1", "--num-envs", "4"))]  # fmt: skip
    assert "two at once, --threads 1: 261.0 + 262.0 SPS" in out
    assert out.rstrip().endswith("ppo_baseline: one_run_2_threads_sps=400.0 two_runs_1_thread_sps=523.0 ratio=1.31")
    with pytest.raises(SystemExit):
        benchmark_threads.main(["--iterations", "3"])


def test_benchmark_roofline_counts_each_convolutions_flops(capsys):
    """The FLOPs of the Nature CNN's convolutions at the 64x64 input, minibatch 64, by hand: output elements x
    kernel size x 2; the first layer's backward computes the weight gradient only (the frame needs none), the
    others' also the input gradient (twice the forward). main() prints the bound from them."""
    import torch.nn as nn

    from results.speed import benchmark_roofline

    conv1, conv2 = nn.Conv2d(3, 32, 8, stride=4), nn.Conv2d(32, 64, 4, stride=2)
    *_, fwd, bwd = benchmark_roofline.time_conv(conv1, (64, 3, 64, 64), first=True, repeats=1)
    assert (fwd, bwd) == (2 * 64 * 32 * 15 * 15 * 3 * 8 * 8,) * 2
    *_, fwd, bwd = benchmark_roofline.time_conv(conv2, (64, 32, 15, 15), first=False, repeats=1)
    assert (fwd, bwd) == (2 * 64 * 64 * 6 * 6 * 32 * 4 * 4, 4 * 64 * 64 * 6 * 6 * 32 * 4 * 4)
    threads = torch.get_num_threads()
    try:
        benchmark_roofline.main(["--steps", "2", "--repeats", "1"])
    finally:
        torch.set_num_threads(threads)
    out = capsys.readouterr().out
    assert "AMX:" in out and "conv3 (64, 64, 6, 6) -> (64, 64, 4, 4)" in out
    assert re.search(r"^bound: step_ms=\d+\.\d\d step_ms_if_convs_at_peak=\d+\.\d\d max_update_speedup=\d+\.\d\d$",
                     out, re.M), out  # fmt: skip


def test_study_launchers_print_and_run_their_commands(tmp_path, monkeypatch, capsys):
    """results.tools.sweep.launch, the study launchers' command line: prints the commands; --run hands them to the local
    executor with --workers, after counting the runs committed in --restore-from as finished."""
    from results.tools import sweep

    calls = {}
    monkeypatch.setattr(sweep, "make_executor", lambda cluster, jobs_dir, timeout_min, workers: ("local", workers))
    monkeypatch.setattr(sweep, "run_sweep", lambda cmds, ex, workers, log: calls.update(cmds=cmds, ex=ex, log=log) or 0)
    monkeypatch.setattr(
        sweep, "restore", lambda data_dir: calls.update(restored=data_dir) or f"restored 3 from {data_dir}"
    )
    assert sweep.launch(["a", "b"], "log.txt", ["launch"]) == 0 and not calls
    assert capsys.readouterr().out == "a\nb\n"
    argv = ["launch", "--run", "--workers", "1", "--restore-from", "results/table1_v1/data"]
    assert sweep.launch(["a"], "log.txt", argv) == 0
    assert calls == dict(restored="results/table1_v1/data", cmds=["a"], ex=("local", 1), log="log.txt")
    assert "restored 3 from results/table1_v1/data" in capsys.readouterr().err


def test_a_forked_script_goes_through_the_sweep_and_the_aggregation(tmp_path, monkeypatch, capsys):
    """The fork recipe: `cp ppo_perception.py ppo_perception_depth.py` (and a fork of neither, ppo_lstm.py) needs no
    other edit. The sweep takes any ppo_*.py at the repository root (the perception fork also takes the ablations)
    and refuses a missing one in one line; the aggregation makes each exp_name an agent: the perception fork is
    compared with ppo_perception, the other with ppo_baseline, each with its own ablation row and provenance."""
    for name in ("ppo_baseline", "ppo_perception", "ppo_perception_depth", "ppo_lstm"):
        (tmp_path / f"{name}.py").write_text("")
    monkeypatch.setattr(sweep, "ROOT", tmp_path)
    argv = ["--agents", "ppo_perception_depth", "ppo_lstm.py", "--scenes", "FloorPlan1", "--seeds", "1",
            "--ablations", "--masks box", "--extra", "--total-timesteps 256", "--print-commands"]  # fmt: skip
    assert sweep.main(argv) == 0
    python = sys.executable
    assert capsys.readouterr().out.splitlines() == [
        f"{python} ppo_perception_depth.py --seed 1 --scene FloorPlan1 --total-timesteps 256",
        f"{python} ppo_perception_depth.py --seed 1 --scene FloorPlan1 --masks box "
        "--exp-name ppo_perception_depth__masks_box --total-timesteps 256",
        f"{python} ppo_lstm.py --seed 1 --scene FloorPlan1 --total-timesteps 256",
    ]
    # the sweep finds a fork's runs by its file name, the exp_name a fork defaults to
    done = tmp_path / "sweep_runs" / "FloorPlan1__ppo_lstm__minithor__1__100"
    done.mkdir(parents=True)
    (done / "eval.json").write_text(json.dumps(dict(final=True)))
    assert sweep.plan("python ppo_lstm.py --seed 1 --scene FloorPlan1", str(done.parent)) == (None, "done")
    with pytest.raises(SystemExit) as stop:
        sweep.main(["--agents", "ppo_nope", "--print-commands"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.endswith(f"agent 'ppo_nope': there is no ppo_nope.py in {tmp_path}")
    with pytest.raises(SystemExit):
        sweep.main(["--agents", "train", "--print-commands"])  # not a ppo_*.py name
    assert "an agent is the name of a ppo_*.py script" in capsys.readouterr().err

    commit = "0123456789abcdef0123456789abcdef01234567"
    runs = tmp_path / "runs"
    for agent, success, script in (("ppo_baseline", 40.0, "ppo_baseline.py"), ("ppo_perception", 50.0, None),
                                   ("ppo_perception_depth", 70.0, "ppo_perception_depth.py"),
                                   ("ppo_lstm", 60.0, "ppo_lstm.py")):  # fmt: skip
        for seed in (1, 2):
            d = runs / f"FloorPlan1__{agent}__minithor__{seed}__1"
            d.mkdir(parents=True, exist_ok=True)
            ev = dict(success_rate=success + seed, avg_cumulative_reward=1.0, navigation_efficiency=50.0,
                      interaction_efficiency=2.0, episodes=10, global_step=256, scene="FloorPlan1", backend="minithor",
                      seed=seed, exp_name=agent, final=True, cpu="Test CPU, 2 cores, AMX: no")  # fmt: skip
            if script:  # ppo_perception's runs are from before eval.json carried its provenance
                ev.update(script=script, git_commit=commit, git_dirty=agent == "ppo_lstm")
            (d / "eval.json").write_text(json.dumps(ev))
    aggregate.collect(str(runs), str(tmp_path / "data"))
    groups = aggregate.group_runs(aggregate.load(str(tmp_path / "data")))
    assert statistics.comparison_pairs(groups) == [("ppo_perception", "ppo_baseline"),
                                                  ("ppo_perception_depth", "ppo_perception"),
                                                  ("ppo_lstm", "ppo_baseline")]  # fmt: skip
    table = tables.ablation_table(groups)
    rows = [line.split(" | ")[0][2:] for line in table.splitlines() if line.startswith("| ppo_")]
    assert rows == ["ppo_perception", "ppo_perception_depth", "ppo_lstm", "ppo_baseline"]
    assert "| ppo_lstm | 61.5 ± 0.7 |" in table and "| ppo_perception_depth | 71.5 ± 0.7 |" in table
    provenance = tables.provenance_table(groups)
    assert "| ppo_lstm | ppo_lstm.py | 0123456789ab | dirty | Test CPU, 2 cores, AMX: no | 2 |" in provenance
    assert "| ppo_perception_depth | ppo_perception_depth.py | 0123456789ab | clean | Test CPU" in provenance
    old_run = "| ppo_perception | not recorded | not recorded | not recorded | Test CPU, 2 cores, AMX: no | 2 |"
    assert old_run in provenance
    assert "- ppo_perception_depth (2 runs): not recorded" in aggregate.weights_lines(groups)  # a perception agent


def test_the_sweep_log_names_the_commit_the_tree_and_the_cpu(tmp_path, monkeypatch):
    """A job's start and end go to LOG.md under its header, with the commit (40 hex digits, clean or dirty) of the
    checkout it starts in and the machine's CPU; outside a git checkout the commit is "not recorded"."""
    log = tmp_path / "study" / "LOG.md"
    assert sweep.SweepJob()("true", str(log), str(tmp_path / "runs")) == "done"
    assert sweep.SweepJob()("true", str(log), str(tmp_path / "runs")) == "done"
    text = log.read_text()
    assert text.startswith(sweep.LOG_HEADER) and text.count("# Sweep log") == 1
    events = text[len(sweep.LOG_HEADER) :].splitlines()
    assert len(events) == 4
    start_line = r"- (\S+) START \(new\) · commit ([0-9a-f]{40}) \((clean|dirty)\) · (.+) · `true`"
    start = re.fullmatch(start_line, events[0])
    assert start and start.group(4) == sweep.describe(), events[0]  # the CPU line of run_utils.describe_machine
    assert re.fullmatch(r"- \S+ END rc=0 · wall_s=\d+ · `true`", events[1]), events[1]
    assert start.group(1).endswith("+00:00")  # UTC
    monkeypatch.chdir(tmp_path)
    assert sweep.git_state() == "commit not recorded (not a git checkout)"


def test_every_study_folder_has_its_parts():
    """Each study in results/: a launcher, a note whose first line is its question, a README the aggregation titled by
    it, its data; results/README.md, the index, stays within 8 KB and links every study."""
    from results.tools.study import read_note, studies_in

    studies = studies_in(str(ROOT / "results"))
    assert {os.path.basename(s) for s in studies} >= {"table1_v1", "budget_v1", "budget_10k_v1", "floorplan1_v1",
                                                       "learning_v1", "sam_v1", "pickup_rule_v2"}  # fmt: skip
    # one naming scheme: every study's folder names its task version
    assert all(re.search(r"_v[12]$", os.path.basename(s)) for s in studies), [os.path.basename(s) for s in studies]
    index = (ROOT / "results" / "README.md").read_text()
    assert len(index.encode()) <= 8192
    for study in studies:
        title, _, _ = read_note(study)
        assert "?" in title, f"{study}/note.md: its first line is the study's question"
        assert (Path(study) / "README.md").read_text().startswith(f"# {title}\n"), study
        assert (Path(study) / "launch.py").is_file() and (Path(study) / "data").is_dir(), study
        assert f"]({os.path.basename(study)}/README.md)" in index


def test_the_v2_studies_share_one_preset():
    """Every command of v2's study launchers carries results/tools/presets.py's v2 flags; only the studied flags
    and the length differ between studies."""
    import shlex

    from results.encoding_probe_v2 import launch as probe
    from results.pickup_rule_v2 import launch as pickup
    from results.pilot_v2 import launch as pilot
    from results.table1_v2 import launch as table1
    from results.tools.presets import PRESETS, preset

    shared = shlex.split(PRESETS["v2"])
    pairs = list(zip(shared[::2], shared[1::2]))
    for commands in (probe.commands(), pickup.commands(), pilot.commands(), table1.commands(400_000, perception=True)):
        assert commands
        for cmd in commands:
            argv = shlex.split(cmd)
            assert all(argv[argv.index(k) + 1] == v for k, v in pairs if k in argv), cmd
            assert all(k in argv for k, _ in pairs), cmd
    assert preset("v2", 5).endswith("--total-timesteps 5")
    with pytest.raises(ValueError, match="no preset for task 'v3'"):
        preset("v3", 5)


def test_the_pilot_waits_for_the_detector_and_pins_the_input_size():
    """The budget pilot launches the baseline's seeds alone unless asked for perception, which it pins to v2's weights
    by file; both agents' commands spell out v2's policy input size, so a later default cannot change a resumed run."""
    import shlex

    from envs.tasks import TASKS
    from results.pilot_v2 import launch as pilot

    baseline_only = pilot.commands()
    assert [shlex.split(c)[1] for c in baseline_only] == ["ppo_baseline.py"] * 3
    both = pilot.commands(perception=True)
    perception = [c for c in both if "ppo_perception.py" in c]
    assert len(both) == 6 and len(perception) == 3
    assert all(
        "--yolo-weights perception/weights/" in c and "--sam-checkpoint perception/weights/" in c for c in perception
    )
    for cmd in both:
        argv = shlex.split(cmd)
        assert argv[argv.index("--policy-input-size") + 1] == str(TASKS["v2"].policy_input_size), cmd


def test_table1_v2_runs_what_needs_no_detector_first_and_waits_for_its_budget(tmp_path, monkeypatch):
    """Table I v2: the baseline's 5 seeds x 4 kitchens and the ground-truth ablation's 3 x 4 first, the perception
    agent's 20 runs only with perception=True (v2's weights pinned by file); B from the pilot's budget.json, and
    without it one line that says where B comes from."""
    import shlex

    from results.table1_v2 import launch as table1

    first = table1.commands(400_000)
    assert len(first) == 32
    assert sum("ppo_baseline.py" in c for c in first) == 20
    assert sum("--exp-name ppo_perception__detections_gt_masks_gt" in c for c in first) == 12
    both = table1.commands(400_000, perception=True)
    assert both[:32] == first and len(both) == 52
    assert all("--yolo-weights perception/weights/" in c for c in both[32:])
    assert {shlex.split(c)[shlex.split(c).index("--total-timesteps") + 1] for c in both} == {"400000"}
    seeds = [int(shlex.split(c)[shlex.split(c).index("--seed") + 1]) for c in first[:20]]
    assert seeds == sorted(seeds)  # seed-major: an interruption leaves whole seeds
    monkeypatch.setattr(table1, "BUDGET_FILE", tmp_path / "budget.json")
    with pytest.raises(SystemExit, match="budget B comes from the pilot"):
        table1.budget()
    (tmp_path / "budget.json").write_text('{"steps": 600000, "why": "test"}')
    assert table1.budget() == 600_000


def test_sweep_estimate_prices_a_variant_by_its_exp_name(tmp_path):
    """The wall-time estimate: 100k steps at 50 SPS (the agent's rate) plus 100k at 25 SPS (a variant's own, named by
    its --exp-name) is 6,000 s, 0.8 h on 2 workers (rounded to 0.8); a finished run is left out."""
    from results.tools.sweep import estimate

    cmds = ["python ppo_perception.py --seed 1 --scene FloorPlan5 --total-timesteps 100000",
            "python ppo_perception.py --seed 1 --scene FloorPlan5 --exp-name ppo_perception__yolo --total-timesteps 100000",
            "python ppo_baseline.py --seed 1 --scene FloorPlan5 --total-timesteps 100000"]  # fmt: skip
    done = tmp_path / "FloorPlan5__ppo_baseline__minithor__1__100"
    done.mkdir()
    (done / "eval.json").write_text('{"final": true}')
    sps = {"ppo_perception": (50, "a"), "ppo_perception__yolo": (25, "b"), "ppo_baseline": (100, "c")}
    line = estimate(cmds, sps, workers=2, runs_dir=str(tmp_path))
    assert line.startswith("estimate: 2 runs left, at most 200,000 steps, ~0.8 h on 2 workers")
    assert "ppo_perception 50 SPS (a)" in line and "ppo_perception__yolo 25 SPS (b)" in line and "(c)" not in line


def test_table2_v2_evaluates_each_finished_policy_zero_shot_and_the_sweep_skips_done_evaluations(tmp_path):
    """Table II: the evaluations are built from the training runs that have finished, one --eval-only command per
    kitchen of FloorPlan21-25 and FloorPlan1-4; the sweep counts an evaluation done when its runs/eval folder has a
    final eval.json, and prices none of them in hours."""
    from results.table2_v2 import launch as table2
    from results.tools.sweep import estimate, plan

    train = table2.training(500_000)
    assert len(train) == 3 and all("--scene train" in c for c in train)
    assert len(table2.training(500_000, perception=True)) == 6
    finished = tmp_path / "train__ppo_baseline__minithor__1__100"
    finished.mkdir()
    (finished / "eval.json").write_text('{"final": true}')
    unfinished = tmp_path / "train__ppo_baseline__minithor__2__100"
    unfinished.mkdir()
    (unfinished / "checkpoint.pt").write_bytes(b"")
    policies = tmp_path / "policies"
    assert table2.evaluations(train, runs_dir=str(tmp_path), policies_dir=str(policies)) == []  # neither file here
    (policies / finished.name).mkdir(parents=True)
    (policies / finished.name / "policy.pt").write_bytes(b"")  # committed: what a new machine evaluates
    evals = table2.evaluations(train, runs_dir=str(tmp_path), policies_dir=str(policies))
    assert len(evals) == 9
    assert all(f"--resume {policies}/{finished.name}/policy.pt" in c and "--eval-only" in c for c in evals)
    assert [c.split("--scene ")[1].split()[0] for c in evals][:5] == [f"FloorPlan{n}" for n in range(21, 26)]
    assert plan(evals[0], str(tmp_path)) == (evals[0], "new")
    done = tmp_path / "eval" / f"{finished.name}__on__FloorPlan21__v2__200"
    done.mkdir(parents=True)
    (done / "eval.json").write_text('{"final": true}')
    assert plan(evals[0], str(tmp_path)) == (None, "done")
    assert plan(evals[1], str(tmp_path))[1] == "new"  # FloorPlan22: not yet
    line = estimate(evals, {"ppo_baseline": (100, "x")}, workers=2, runs_dir=str(tmp_path))
    assert line == "estimate: every training run has finished; and 8 --eval-only evaluations"


def test_detector_segment_hours_survive_a_resume():
    """ultralytics' results.csv time restarts at a --resume: epochs of 100, 150 and 50 s, a resume, then 120 and 130 s
    (the epoch cut off by the interruption is lost and not counted) make 550 s, not the last row's 250; a resume
    train() recorded counts where the column does not show it."""
    from results.detector_vocabulary_v2.measure import segment_hours

    rows = [dict(time=t) for t in (100.0, 250.0, 300.0, 120.0, 250.0)]
    assert segment_hours(rows) == pytest.approx(550 / 3600)
    assert segment_hours(rows[:3]) == pytest.approx(300 / 3600)
    # a resumed epoch longer than all before it does not show in the column: train() records the resume (after 1)
    rows = [dict(time=t) for t in (100.0, 400.0, 500.0)]
    assert segment_hours(rows, resumed_after=[1]) == pytest.approx(600 / 3600)
    assert segment_hours(rows) == pytest.approx(500 / 3600)


def test_detector_comparisons_train_from_scratch_and_never_ship(tmp_path, monkeypatch):
    """The per-hour comparison (issue 36, item 4): the nano from scratch gets its own runs, starts from the yaml (not
    the committed detector, as the shipped nano does) and, however well it does, its weights never become v2's
    default, nor does a later `train --model n` resume it."""
    import json
    import subprocess

    from results.detector_vocabulary_v2 import measure

    here, runs = tmp_path / "study", tmp_path / "runs"
    here.mkdir()
    candidate = dict(
        path="perception/weights/yolov5nu_minithor_v2_vocabulary.pt",
        run="vocab_v2_yolov5nu_s4",
        epoch=2,
        val_map50=0.38,
    )
    segments = [dict(model="n", run="vocab_v2_yolov5nu_s4", hours=8.0, epochs=16, started_from_run=None)]
    (here / "training.json").write_text(json.dumps(dict(segments=segments, candidate=dict(n=candidate))))
    monkeypatch.setattr(measure, "HERE", here)
    monkeypatch.setattr(measure, "RUNS", runs)
    monkeypatch.setattr(measure, "machine", lambda: dict(machine="test"))
    calls = []
    monkeypatch.setattr(
        subprocess, "run", lambda argv, **kw: calls.append(argv) or subprocess.CompletedProcess(argv, 0)
    )
    assert measure.train("n_scratch", 0.64) == 0
    argv = calls[-1]
    assert argv[argv.index("--model") + 1] == "yolov5nu.yaml" and "--resume" not in argv
    assert argv[argv.index("--name") + 1] == "vocab_v2_yolov5nu_scratch_s1"
    assert argv[argv.index("--time") + 1] == "0.64"
    # its epoch beats the candidate on validation: still not shipped
    (runs / "vocab_v2_yolov5nu_scratch_s1" / "weights").mkdir(parents=True)
    (runs / "vocab_v2_yolov5nu_scratch_s1" / "results.csv").write_text("epoch,time,metrics/mAP50(B)\n1,900,0.9\n")
    (runs / "vocab_v2_yolov5nu_scratch_s1" / "weights" / "last.pt").write_bytes(b"")
    (runs / "vocab_v2_yolov5nu_scratch_s1" / "weights" / "best.pt").write_bytes(b"")
    measure.save()
    rec = json.loads((here / "training.json").read_text())
    assert rec["candidate"]["n"]["run"] == "vocab_v2_yolov5nu_s4"
    assert rec["segments"][-1]["best_val_map50"] == 0.9 and rec["segments"][-1]["hours"] == 0.25
    # the shipped nano's next segment starts from its candidate, not from the comparison's run, at the learning rate
    # the candidate's epoch (2) trained at, without warm-up
    (here / "curves" / "vocab_v2_yolov5nu_s4.csv").write_text("epoch,lr/pg0\n1,0.003\n2,0.00088\n3,0.0007\n")
    measure.train("n", 10.0)
    argv = calls[-1]
    assert argv[argv.index("--model") + 1] == candidate["path"] and "--resume" not in argv
    assert argv[argv.index("--name") + 1] == "vocab_v2_yolov5nu_s2"
    assert "--lr0=0.00088" in argv and "--warmup-epochs=0.0" in argv
    assert json.loads((here / "training.json").read_text())["segments"][-1]["lr0"] == 0.00088
    # the comparisons start the default schedule (no candidate to go on from)
    assert not any(a.startswith("--lr0") for a in calls[0])


def test_segmenter_grid_ceiling_by_hand():
    """A square on whole low-res cells is drawn exactly; a 1-pixel object, 1/64 of a 32 x 32 grid's 8 x 8 cell, lies
    below every threshold and is not drawn at all."""
    from perception.boxes import box_masks
    from results.segmenter_v2.measure import grid_ceiling

    square = np.zeros((256, 256), bool)
    square[64:96, 32:48] = True  # 4 x 2 cells of 8 px
    assert grid_ceiling(square, box_masks([[32, 64, 48, 96]], 256, 256)[0], 32) == 1.0
    dot = np.zeros((256, 256), bool)
    dot[100, 100] = True
    assert grid_ceiling(dot, box_masks([[100, 100, 101, 101]], 256, 256)[0], 32) == 0.0
