"""The vocabulary detector for v2 (issue 36, items 3-4): which YOLOv5u, trained how long, on which frames.

    python -m results.detector_vocabulary_v2.measure data                 # the frames (runs/perception/vocab_v2_data)
    python -m results.detector_vocabulary_v2.measure speed                # ms per frame, nano and small, this CPU
    python -m results.detector_vocabulary_v2.measure train --model n --hours 10   # rerun: resumes (--resume)
    python -m results.detector_vocabulary_v2.measure curve                # the per-epoch logs into curves/
    python -m results.detector_vocabulary_v2.measure evaluate --model n   # fresh held-out frames, the targets

The data: DATA_FRAMES frames of FloorPlan1-20's training layouts at v2's 256 px (never FloorPlan21-25, never the
evaluation layouts), labelled with the 35 types of perception/vocabulary.py, drawn by perception.dataset's random walk
(moves, turns, looks, pickups and drops; v2's lighting and material draws at each reset), 5 % of them (their own
episodes) the validation split. The models: YOLOv5u nano, fine-tuned from the committed 19-class v2 detector (its
backbone and neck; the head is new for 35 classes), and YOLOv5u small from scratch (no COCO weights offline), both at
imgsz 256 on one torch thread, each a resumable ultralytics run under runs/perception/.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RUNS = Path("runs/perception")
DATA = RUNS / "vocab_v2_data"
DATA_FRAMES, DATA_SEED, VAL_FRACTION = 21000, 11, 0.05
IMGSZ = 256  # v2's render size: the detector sees the frame as rendered
MODELS = dict(n="yolov5nu.yaml", s="yolov5su.yaml")
START = dict(n="perception/weights/yolov5nu_minithor_v2.pt", s="yolov5su.yaml")  # nano: the committed v2 detector


def machine():
    import torch

    import run_utils
    from envs.machine import describe_machine

    commit, dirty = run_utils.git_state()
    return dict(machine=describe_machine(), torch_threads=torch.get_num_threads(), commit=commit, git_dirty=dirty)


def make_data():
    from perception import dataset

    if (DATA / "data.yaml").exists():
        print(f"{DATA}: already written ({json.loads((DATA / 'recipe.json').read_text())['frames_written']})")
        return
    dataset.collect(dataset.Args(out=str(DATA), frames=DATA_FRAMES, val_fraction=VAL_FRACTION, seed=DATA_SEED))


def speed(repeats=30, batch=8):
    """Median ms per frame of each model's network (fused, as Perception runs it) on a batch of 8 frames at 256,
    under torch (channels_last) and ONNX Runtime, one thread, the models taking turns in each repetition; CPU time."""
    import torch
    from ultralytics.nn.tasks import DetectionModel

    from perception import runtime as rt
    from perception.vocabulary import VOCABULARY

    torch.set_num_threads(1)
    x = torch.rand(batch, 3, IMGSZ, IMGSZ)
    nets = {}
    for key, cfg in MODELS.items():
        model = DetectionModel(cfg, nc=len(VOCABULARY), verbose=False).fuse(verbose=False).eval()
        for q in model.parameters():
            q.requires_grad_(False)
        onnx = rt.OnnxModel(rt.export_yolo(model, IMGSZ), threads=1)
        cl = model.to(memory_format=torch.channels_last)
        nets[f"{key} torch"] = lambda m=cl: m(x.contiguous(memory_format=torch.channels_last))
        nets[f"{key} onnxruntime"] = lambda o=onnx: o(images=x)
        nets[f"{key} params"] = sum(p.numel() for p in model.parameters())
    times = {k: [] for k, v in nets.items() if callable(v)}
    with torch.inference_mode():
        for name in times:  # warm-up
            nets[name]()
        for _ in range(repeats):
            for name in times:
                t0 = time.process_time()
                nets[name]()
                times[name].append((time.process_time() - t0) * 1000 / batch)
    out = dict(machine(), batch=batch, imgsz=IMGSZ, classes=len(VOCABULARY), repeats=repeats,
               ms_per_frame={k: round(float(np.median(v)), 2) for k, v in times.items()},
               params={k: v for k, v in nets.items() if not callable(v)})  # fmt: skip
    print(json.dumps(out, indent=1))
    return out


def train(model, hours):
    """Starts, or resumes, the ultralytics run vocab_v2_yolov5{model}u for `hours` in all (its own time budget)."""
    name = f"vocab_v2_yolov5{model}u"
    last = RUNS / name / "weights" / "last.pt"
    argv = ["--data", str(DATA / "data.yaml"), "--model", START[model], "--imgsz", str(IMGSZ), "--time", str(hours),
            "--threads", "1", "--workers", "0", "--project", str(RUNS), "--name", name, "--epochs", "1000",
            "--out", str(RUNS / f"{name}.pt")]  # fmt: skip
    if last.exists():
        argv.append("--resume")
    print(" ".join(["python -m perception.train_yolo", *argv]), flush=True)
    return subprocess.run(
        [sys.executable, "-m", "perception.train_yolo", *argv], env=dict(os.environ, OMP_NUM_THREADS="1")
    ).returncode


def curve():
    """Each run's per-epoch results.csv copied into curves/ (committed at every stop)."""
    import shutil

    (HERE / "curves").mkdir(exist_ok=True)
    for model in MODELS:
        csv = RUNS / f"vocab_v2_yolov5{model}u" / "results.csv"
        if csv.exists():
            shutil.copy(csv, HERE / "curves" / f"yolov5{model}u.csv")
            rows = csv.read_text().strip().splitlines()
            print(f"yolov5{model}u: {len(rows) - 1} epochs; last: {rows[-1]}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("data", "speed", "train", "curve"))
    parser.add_argument("--model", choices=tuple(MODELS), default="n")
    parser.add_argument("--hours", type=float, default=10.0)
    a = parser.parse_args()
    if a.what == "data":
        make_data()
    elif a.what == "speed":
        out = speed()
        (HERE / "speed.json").write_text(json.dumps(out, indent=1))
    elif a.what == "train":
        sys.exit(train(a.model, a.hours))
    else:
        curve()
