"""The vocabulary detector for v2 (issue 36, items 3-4): which YOLOv5u, trained how long, on which frames.

    python -m results.detector_vocabulary_v2.measure data                 # the frames (runs/perception/vocab_v2_data)
    python -m results.detector_vocabulary_v2.measure speed                # ms per frame, nano and small, this CPU
    python -m results.detector_vocabulary_v2.measure train --model n --hours 10   # rerun: resumes (--resume)
    python -m results.detector_vocabulary_v2.measure train --model s --hours 1.6          # the small, from scratch
    python -m results.detector_vocabulary_v2.measure train --model n_scratch --hours 0.35 # the nano, from scratch
    python -m results.detector_vocabulary_v2.measure save                 # at every stop: curves/, training.json, weights
    python -m results.detector_vocabulary_v2.measure evaluate --model n   # fresh held-out frames, the targets
    python -m results.detector_vocabulary_v2.measure bf16 --model n       # bf16 against fp32, box by box
    python -m results.detector_vocabulary_v2.measure curve --model n      # the lineage's curve, its fit: curves/

The data: DATA_FRAMES frames of FloorPlan1-20's training layouts at v2's 256 px (never FloorPlan21-25, never the
evaluation layouts), labelled with the 35 types of perception/vocabulary.py, drawn by perception.dataset's random walk
(moves, turns, looks, pickups and drops; v2's lighting and material draws at each reset), 5 % of them (their own
episodes) the validation split. The models: YOLOv5u nano, fine-tuned from the committed 19-class v2 detector (its
backbone and neck; the head is new for 35 classes), and YOLOv5u small from scratch (no COCO weights offline), both at
imgsz 256 on one torch thread, each a resumable ultralytics run under runs/perception/. The per-hour comparison of the
two needs the nano from scratch too (n_scratch): a fine-tuned nano against a small from random weights would compare
their starts, not the models.
"""

from __future__ import annotations

import argparse
import hashlib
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
MODELS = dict(n="yolov5nu.yaml", s="yolov5su.yaml")  # the two networks compared
# nano: from the committed v2 detector; the small model and n_scratch (the nano's twin for the per-hour comparison with
# the small one, item 4) from random weights, as no COCO weights are at hand offline
START = dict(n="perception/weights/yolov5nu_minithor_v2.pt", s="yolov5su.yaml", n_scratch="yolov5nu.yaml")
RUN_STEM = dict(n="vocab_v2_yolov5nu", s="vocab_v2_yolov5su", n_scratch="vocab_v2_yolov5nu_scratch")
SHIPPED = "n"  # the chosen detector: only its weights become v2's default (SHIPPED_PATH); the others are comparisons
SHIPPED_PATH = "perception/weights/yolov5nu_minithor_v2_vocabulary.pt"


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


def record():
    """training.json: every training segment (one ultralytics run each) and the committed candidate weights."""
    path = HERE / "training.json"
    return json.loads(path.read_text()) if path.exists() else dict(segments=[], candidate={})


def lineage_hours(rec, model):
    """Hours of training behind the model's committed candidate: its segment and every segment it started from."""
    by_name = {s["run"]: s for s in rec["segments"]}
    hours, run = 0.0, rec["candidate"].get(model, {}).get("run")
    while run in by_name:
        hours += by_name[run]["hours"]
        run = by_name[run].get("started_from_run")
    return hours


def train(model, hours):
    """Resumes this machine's latest run of the model (--resume: optimizer, epoch, schedule), or, on a machine without
    it, starts a new segment from the committed candidate weights (the best of earlier sessions; START before there is
    one) with what is left of `hours` in all."""
    rec = record()
    mine = [s for s in rec["segments"] if s["model"] == model]
    latest = mine[-1] if mine else None
    if latest and not latest["epochs"] and not (RUNS / latest["run"] / "weights" / "last.pt").exists():
        rec["segments"].remove(latest)  # cut off before its first epoch ended: nothing of it was kept
        mine, latest = mine[:-1], (mine[-2] if len(mine) > 1 else None)
    if latest and (RUNS / latest["run"] / "weights" / "last.pt").exists():
        name, start, extra = latest["run"], START[model], ["--resume"]
        csv = RUNS / name / "results.csv"
        latest.setdefault("resumed_after", []).append(len(epochs_of(csv)) if csv.exists() else 0)  # segment_hours
        (HERE / "training.json").write_text(json.dumps(rec, indent=1) + "\n")
    else:
        candidate = rec["candidate"].get(model)
        name = f"{RUN_STEM[model]}_s{len(mine) + 1}"
        start = candidate["path"] if candidate else START[model]
        left = hours - lineage_hours(rec, model)
        if left <= 0.05:
            print(f"{RUN_STEM[model]}: {hours} h trained already (training.json); nothing to do")
            return 0
        hours = left
        schedule = continuation(candidate) if candidate else {}
        extra = [f"--{key.replace('_', '-')}={value}" for key, value in schedule.items()]
        origin = dict(started_from=start, started_from_run=candidate["run"] if candidate else None, **schedule)
        trainer = {**machine(), "torch_threads": 1}  # the trainer's thread (--threads 1), not this process's
        rec["segments"].append(dict(model=model, run=name, hours=0.0, epochs=0, **origin, **trainer))
        (HERE / "training.json").write_text(json.dumps(rec, indent=1) + "\n")
    argv = ["--data", str(DATA / "data.yaml"), "--model", start, "--imgsz", str(IMGSZ), "--time", f"{hours:.2f}",
            "--threads", "1", "--workers", "0", "--project", str(RUNS), "--name", name, "--epochs", "1000",
            "--out", str(RUNS / f"{name}.pt"), *extra]  # fmt: skip
    print(" ".join(["python -m perception.train_yolo", *argv]), flush=True)
    return subprocess.run(
        [sys.executable, "-m", "perception.train_yolo", *argv], env=dict(os.environ, OMP_NUM_THREADS="1")
    ).returncode


def continuation(candidate):
    """A new segment goes on from the candidate's epoch at the learning rate that epoch trained at, without warm-up:
    a fresh schedule (warm-up, then lr0 0.003) undoes what the parent's decay had reached (s5, from s4's epoch 16 at
    0.00088: val mAP50 0.380 -> 0.330 after its first epoch). The rate is in the parent's committed curve; a parent
    without one (a lost run) starts the default schedule."""
    curve = HERE / "curves" / f"{candidate['run']}.csv"
    if not curve.exists():
        return {}
    row = next(r for r in epochs_of(curve) if int(r["epoch"]) == candidate["epoch"])
    return dict(lr0=round(row["lr/pg0"], 8), warmup_epochs=0.0)


def epochs_of(csv):
    """An ultralytics results.csv as one dict of floats per epoch."""
    header, *rows = csv.read_text().split()
    keys = [k.strip() for k in header.split(",")]
    return [dict(zip(keys, map(float, row.split(",")))) for row in rows]


def segment_hours(rows, resumed_after=()):
    """Hours of training behind a segment's last epoch. ultralytics' time column counts from the trainer's start, and
    a --resume starts it again: an epoch's duration is its time less the row before it, or its time alone after a
    resume (resumed_after: the epochs done at each, which train() records; a time below the row before it marks one
    too). The epoch an interruption cut off is lost with it and not counted."""
    total = previous = 0.0
    for k, row in enumerate(rows):
        restarted = k in resumed_after or row["time"] <= previous
        total += row["time"] if restarted else row["time"] - previous
        previous = row["time"]
    return total / 3600


def save():
    """At every stop: each segment's per-epoch log into curves/, its hours and best epoch into training.json, and the
    nano's best weights, stripped of the optimizer, as the committed candidate (v2's default) whenever they beat the
    candidate's val mAP50 (always the same validation frames: the data is drawn from a fixed seed). The small model
    is a comparison (mAP50 per hour): its log is kept, its weights stay in runs/."""
    import shutil

    from ultralytics.utils.torch_utils import strip_optimizer

    rec = record()
    (HERE / "curves").mkdir(exist_ok=True)
    for seg in rec["segments"]:
        csv = RUNS / seg["run"] / "results.csv"
        if not csv.exists():
            continue  # another machine's segment: its curve is committed already
        shutil.copy(csv, HERE / "curves" / f"{seg['run']}.csv")
        rows = epochs_of(csv)
        best = max(rows, key=lambda r: r["metrics/mAP50(B)"])
        hours = segment_hours(rows, seg.get("resumed_after", ()))
        seg.update(epochs=len(rows), hours=round(hours, 3), best_epoch=int(best["epoch"]),
                   best_val_map50=best["metrics/mAP50(B)"])  # fmt: skip
        best_pt = RUNS / seg["run"] / "weights" / "best.pt"
        committed = rec["candidate"].get(seg["model"], {})
        shipped = seg["model"] == SHIPPED  # the comparisons' weights stay in runs/
        if shipped and best_pt.exists() and best["metrics/mAP50(B)"] > committed.get("val_map50", -1.0):
            path = SHIPPED_PATH
            strip_optimizer(str(best_pt), s=path)
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
            rec["candidate"][seg["model"]] = dict(path=path, sha256=digest, run=seg["run"], epoch=int(best["epoch"]),
                                                  val_map50=best["metrics/mAP50(B)"])  # fmt: skip
            print(f"{path}: epoch {int(best['epoch'])} of {seg['run']}, val mAP50 {best['metrics/mAP50(B)']:.4f}")
        print(f"{seg['run']}: {len(rows)} epochs, {seg['hours']} h; best val mAP50 {best['metrics/mAP50(B)']:.4f}")
    for model in rec["candidate"]:
        rec["candidate"][model]["hours_in_lineage"] = round(lineage_hours(rec, model), 3)
    (HERE / "training.json").write_text(json.dumps(rec, indent=1) + "\n")


def lineage_curve(model):
    """The candidate's lineage (its segment and those it started from) as one curve: validation mAP50 against the
    epochs behind it (passes over the same frames: hours differ between CPUs, epochs do not), with fits that bracket
    what more epochs give: a + b epochs over the whole curve, the same over its last RECENT_EPOCHS (the pace now; the
    early epochs rose faster) and a + b ln(epochs) (a curve that flattens); and
    the epochs each puts on each test set's mAP50 target, read as validation mAP50 through that set's fresh-frame to
    validation ratio in evaluate_<model>.json; in hours at the latest segment's median epoch. Writes
    curves/lineage_<model>.png and returns what lineage_<model>.json holds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rec = record()
    by_name = {s["run"]: s for s in rec["segments"]}
    chain, run = [], rec["candidate"][model]["run"]
    while run in by_name:
        chain.insert(0, by_name[run])
        run = by_name[run].get("started_from_run")
    points = []  # (segment, epoch in the lineage, val mAP50): a segment goes on from its parent's best epoch
    for seg, child in zip(chain, chain[1:] + [None]):
        rows = epochs_of(HERE / "curves" / f"{seg['run']}.csv")
        for row in rows[: seg["best_epoch"]] if child else rows:
            points.append((seg["run"], len(points) + 1, row["metrics/mAP50(B)"]))
    last, resumes = epochs_of(HERE / "curves" / f"{chain[-1]['run']}.csv"), chain[-1].get("resumed_after", ())
    durations = [segment_hours(last[: k + 1], resumes) - segment_hours(last[:k], resumes) for k in range(len(last))]
    epoch_h = float(np.median(durations))
    epochs, val = np.array([p[1] for p in points], float), np.array([p[2] for p in points])
    fits = dict(linear=np.polyfit(epochs, val, 1), recent=np.polyfit(epochs[-RECENT_EPOCHS:], val[-RECENT_EPOCHS:], 1),
                log=np.polyfit(np.log(epochs), val, 1))  # fmt: skip
    fresh = json.loads((HERE / f"evaluate_{model}.json").read_text())
    ratio = {split: fresh["sets"][split]["map50"] / fresh["weights"]["val_map50"] for split in MAP50_TARGETS}
    val_target = {split: t / ratio[split] for split, t in MAP50_TARGETS.items()}
    needed = {
        form: {split: float(np.exp((v - a) / b) if form == "log" else (v - a) / b) for split, v in val_target.items()}
        for form, (b, a) in fits.items()
    }
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for seg in chain:
        ax.plot(*zip(*[(e, v) for r, e, v in points if r == seg["run"]]), "o-", ms=3, label=seg["run"])
    grid = np.linspace(1, max(needed["linear"]["paper"], min(needed["recent"]["paper"], 150)) * 1.1, 200)
    (b, a), (br, ar), (bl, al) = fits["linear"], fits["recent"], fits["log"]
    ax.plot(grid, a + b * grid, "k--", lw=0.8, label=f"{a:.3f} + {b:.4f} epochs")
    tail = grid[grid >= epochs[-RECENT_EPOCHS]]
    ax.plot(tail, ar + br * tail, "r--", lw=0.8, label=f"last {RECENT_EPOCHS} epochs: {ar:.3f} + {br:.4f} epochs")
    ax.plot(grid, al + bl * np.log(grid), "k:", lw=0.8, label=f"{al:.3f} + {bl:.3f} ln(epochs)")
    for split, t in MAP50_TARGETS.items():
        ax.axhline(val_target[split], color="grey", lw=0.6)
        label = f"{TEST_SETS[split]}: {t} on fresh frames (val {val_target[split]:.2f})"
        ax.annotate(label, (1, val_target[split] + 0.005), fontsize=7)
    ax.set(
        xlabel=f"epochs in the lineage (one now takes {epoch_h * 60:.0f} min of one core)", ylabel="validation mAP50"
    )
    ax.legend(fontsize=7, loc="upper left")  # the targets are labelled on the right
    fig.tight_layout()
    fig.savefig(HERE / "curves" / f"lineage_{model}.png", dpi=120)
    return dict(model=model, points=[dict(run=r, epoch=e, val_map50=v) for r, e, v in points],
                fits={form: dict(a=round(float(a), 4), b=round(float(b), 5)) for form, (b, a) in fits.items()},
                fresh_over_val={k: round(float(r), 3) for k, r in ratio.items()},
                val_map50_targets={k: round(float(v), 3) for k, v in val_target.items()},
                epochs_to_target={f: {k: round(v, 1) for k, v in d.items()} for f, d in needed.items()},
                epoch_hours_now=round(epoch_h, 3), epoch_cpu=chain[-1].get("machine"))  # fmt: skip


RECENT_EPOCHS = 8  # the pace now: a fit over the lineage's last epochs
TEST_SETS = dict(paper="FloorPlan1-4's held-out layouts", test="FloorPlan21-25 (never trained on)")
MAP50_TARGETS = dict(paper=0.70, test=0.55)  # issue 36, item 6; target recall >= 0.90 on both


def evaluate_fresh(model, frames):
    """The committed candidate, with the committed v2 SAM, on `frames` freshly rendered frames of each test set at
    256 px (held-out layouts only, the whole vocabulary labelled, no pickups), as perception.evaluate scores them:
    ground truth under 64 px (16 px at 128, the same share) ignored, target recall at ppo_perception's --conf 0.05
    for targets of >= 100 px. Returns what evaluate.json holds."""
    import torch

    from perception import evaluate
    from perception.vocabulary import VOCABULARY
    from perception.weights import TASK_WEIGHTS
    from perception.yolo_sam import Perception

    torch.set_num_threads(1)
    candidate = record()["candidate"].get(model)
    if not candidate:
        raise SystemExit(f"no committed yolov5{model}u candidate in training.json: train and save first")
    sam = TASK_WEIGHTS["v2"][1]
    p = Perception(targets=VOCABULARY, yolo_weights=candidate["path"], sam_checkpoint=sam, sam_type="mini",
                   conf=0.001, runtime="torch")  # fmt: skip
    min_pixels = evaluate.ignored_min_pixels(IMGSZ, IMGSZ)
    out = dict(model=model, weights=candidate, sam=sam, frames_per_set=frames, min_pixels=min_pixels, sets={})
    for split, label in TEST_SETS.items():
        images, masks, classes, names = evaluate.fresh_split(IMGSZ, frames, split)
        r = evaluate.evaluate(p, images, masks, classes, min_pixels=min_pixels, recall_conf=0.05, class_names=names)
        out["sets"][split] = dict(r, scenes=label, map50_target=MAP50_TARGETS[split], recall_target=0.90)
        print(split, json.dumps(out["sets"][split]), flush=True)
    return dict(out, **machine())


DESIGN_SCENES = ",".join(f"FloorPlan{i}" for i in range(5, 21))  # choices are made here, not on the tables' kitchens
CONF_BINS = (0.05, 0.1, 0.25, 0.5, 1.01)  # 0.05: ppo_perception's --conf; 0.25: Perception's default


def bf16_agreement(model, frames, weights=None):
    """What bf16 on CPU changes in one detector's boxes, over the whole vocabulary (as v2's semantic encoding keeps
    them): on `frames` fresh 256 px frames of FloorPlan5-20's held-out layouts, both precisions at ppo_perception's
    --conf 0.05. Each fp32 box is paired with the bf16 box of its class that overlaps it most. Per fp32 confidence
    bin: the share paired at IoU > 0.8 (the bf16 test's old rule) and > 0.5 (mAP50's), the pairs' largest edge shift
    in pixels, the pairs whose two scores lie on either side of 0.25 (Perception's default --conf), and the class
    changes: fp32 boxes without a partner at IoU > 0.5 that an unpaired bf16 box of another class covers (IoU > 0.5).
    The bf16 boxes without an fp32 partner are binned by their own score."""
    import torch

    from perception import evaluate
    from perception.boxes import box_iou
    from perception.vocabulary import VOCABULARY
    from perception.weights import TASK_WEIGHTS, file_sha256
    from perception.yolo_sam import Perception

    torch.set_num_threads(1)
    weights = weights or record()["candidate"][model]["path"]
    images, *_ = evaluate.fresh_split(IMGSZ, frames, DESIGN_SCENES)
    dets = {}
    for precision in ("fp32", "bf16"):
        p = Perception(targets=VOCABULARY, yolo_weights=weights, sam_checkpoint=TASK_WEIGHTS["v2"][1],
                       conf=CONF_BINS[0], precision=precision, runtime="torch")  # fmt: skip
        dets[precision] = [d for i in range(0, len(images), 8) for d in p.detect(images[i : i + 8])]
    pairs, unpaired = [], []  # per fp32 box: (score, partner IoU, partner score, edge shift, class changed)
    for a, b in zip(dets["bf16"], dets["fp32"]):
        na, nb = len(a["boxes"]), len(b["boxes"])
        iou = box_iou(b["boxes"], a["boxes"]) if na and nb else np.zeros((nb, na))
        same = np.array(b["labels"], dtype=object)[:, None] == np.array(a["labels"], dtype=object)[None, :]
        same_iou = iou * same
        a_paired = same_iou.max(0) > 0.5 if nb else np.zeros(na, bool)
        unpaired += [float(score) for score, ok in zip(a["scores"], a_paired) if not ok]
        for i, score in enumerate(b["scores"]):
            j = int(same_iou[i].argmax()) if na else 0
            best = float(same_iou[i, j]) if na else 0.0
            partner = (
                (float(a["scores"][j]), float(np.abs(b["boxes"][i] - a["boxes"][j]).max())) if best else (None,) * 2
            )
            changed = bool(best <= 0.5 and na and (iou[i] * ~same[i] * ~a_paired).max() > 0.5)
            pairs.append((float(score), best, *partner, changed))

    def share(rows):
        return round(float(np.mean(rows)), 4) if len(rows) else None

    bins = []
    for lo, hi in zip(CONF_BINS, CONF_BINS[1:]):
        rows = [r for r in pairs if lo <= r[0] < hi]
        kept = [r for r in rows if r[1] > 0.5]
        shifts = np.array([r[3] for r in kept])
        bins.append(dict(conf=[lo, min(hi, 1.0)], fp32_boxes=len(rows), share_iou_0_8=share([r[1] > 0.8 for r in rows]),
                         share_iou_0_5=share([r[1] > 0.5 for r in rows]), class_changes=sum(r[4] for r in rows),
                         across_0_25=sum((r[0] >= 0.25) != (r[2] >= 0.25) for r in kept),
                         edge_shift_px_median=round(float(np.median(shifts)), 2) if len(shifts) else None,
                         edge_shift_px_p95=round(float(np.percentile(shifts, 95)), 2) if len(shifts) else None,
                         bf16_unpaired=sum(lo <= score < hi for score in unpaired)))  # fmt: skip
    out = dict(weights=weights, weights_sha256=file_sha256(weights), frames=len(images), size=IMGSZ,
               classes=len(VOCABULARY), scenes="FloorPlan5-20, held-out layouts", conf=CONF_BINS[0], bins=bins,
               fp32_boxes=len(pairs), share_iou_0_8=share([r[1] > 0.8 for r in pairs]),
               share_iou_0_5=share([r[1] > 0.5 for r in pairs]), class_changes=sum(r[4] for r in pairs),
               bf16_unpaired=len(unpaired), **machine())  # fmt: skip
    print(json.dumps(out, indent=1), flush=True)
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=("data", "speed", "train", "save", "evaluate", "bf16", "curve"))
    parser.add_argument("--model", choices=tuple(START), default="n")
    parser.add_argument("--hours", type=float, default=10.0)
    parser.add_argument("--frames", type=int, default=300, help="evaluate, bf16: fresh frames (per test set)")
    parser.add_argument("--weights", default=None, help="bf16: a detector other than the committed candidate")
    a = parser.parse_args()
    if a.what == "data":
        make_data()
    elif a.what == "speed":
        out = speed()
        (HERE / "speed.json").write_text(json.dumps(out, indent=1))
    elif a.what == "train":
        sys.exit(train(a.model, a.hours))
    elif a.what == "evaluate":
        (HERE / f"evaluate_{a.model}.json").write_text(json.dumps(evaluate_fresh(a.model, a.frames), indent=1) + "\n")
    elif a.what == "bf16":
        out = bf16_agreement(a.model, a.frames, a.weights)
        (HERE / f"bf16_{out['weights_sha256'][:8]}.json").write_text(json.dumps(out, indent=1) + "\n")
    elif a.what == "curve":
        out = lineage_curve(a.model)
        print(json.dumps({k: out[k] for k in ("fits", "fresh_over_val", "epochs_to_target", "epoch_hours_now")}))
        (HERE / f"lineage_{a.model}.json").write_text(json.dumps(out, indent=1) + "\n")
    else:
        save()
