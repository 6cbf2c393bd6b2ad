# Trains the project's YOLOv5u nano (yolov5nu.yaml, from scratch, offline) on a dataset from perception.dataset.
# The committed weights, their mAP50 and the exact command: README.md, section "Perception".
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import tyro


@dataclass
class Args:
    data: str = "runs/perception/v2_data/data.yaml"
    """data.yaml written by python -m perception.dataset"""
    model: str = "yolov5nu.yaml"
    """ultralytics model: a .yaml trains from scratch, a .pt fine-tunes (e.g. yolov5su.pt on AI2-THOR frames)"""
    epochs: int = 30
    """training epochs"""
    imgsz: int = 256
    """train/val image size: v2's detector sees the env's 128 px frames upsampled to 256 (v1's: 128)"""
    batch: int = 32
    """batch size"""
    workers: int = 2
    """dataloader workers"""
    device: str = "cpu"
    """cpu or a CUDA index such as 0"""
    seed: int = 0
    """ultralytics seed"""
    time: float = 0.0
    """wall-clock budget in hours (ultralytics `time`, overrides epochs when > 0)"""
    optimizer: str = "AdamW"
    """ultralytics optimizer ("auto" picks a tiny AdamW learning rate for short runs, too low from scratch)"""
    lr0: float = 0.003
    """initial learning rate"""
    warmup_epochs: float = 1.0
    """epochs of ultralytics' warm-up (0: none, for a run that continues trained weights at the rate they left off)"""
    scale: float = 0.25
    """random rescale range (the objects are only a few pixels at 128 px: do not shrink them much)"""
    close_mosaic: int = 5
    """last epochs without mosaic augmentation"""
    project: str = "runs/perception"
    """ultralytics output root (not committed)"""
    name: str = "yolov5nu_minithor_v2"
    """ultralytics run name"""
    out: str = "perception/weights/yolov5nu_minithor_v2.pt"
    """where the best checkpoint is copied"""
    cache: bool = False
    """keep the decoded training images in RAM (ultralytics `cache="ram"`)"""
    threads: int = 0
    """torch threads (0: torch's default)"""
    resume: bool = False
    """continue the interrupted run <project>/<name> from its weights/last.pt (its own arguments)"""


def offline_ultralytics(config_dir="runs/perception/ultralytics_config"):
    """Ultralytics without network: no settings sync, no downloads, and a local font for its plots (it downloads
    Arial.ttf otherwise). Must run before ultralytics is imported."""
    config_dir = Path(config_dir).resolve()
    (config_dir / "Ultralytics").mkdir(parents=True, exist_ok=True)
    font = config_dir / "Ultralytics" / "Arial.ttf"
    if not font.exists():
        import matplotlib

        shutil.copy(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf", font)
    os.environ.setdefault("YOLO_CONFIG_DIR", str(config_dir))
    os.environ["YOLO_OFFLINE"] = "1"
    from ultralytics.utils import SETTINGS

    SETTINGS.update(
        dict(
            sync=False,
            tensorboard=False,
            wandb=False,
            clearml=False,
            comet=False,
            dvc=False,
            mlflow=False,
            raytune=False,
        )
    )


if __name__ == "__main__":
    args = tyro.cli(Args)
    offline_ultralytics()
    if args.threads:
        import torch

        torch.set_num_threads(args.threads)
    from ultralytics import YOLO

    last = Path(args.project) / args.name / "weights" / "last.pt"
    if args.resume and not last.exists():
        raise SystemExit(f"--resume: no {last}; start the run without --resume")
    model = YOLO(str(last) if args.resume else args.model)
    if args.resume:
        # The run's own arguments, optimizer, epoch and schedule. ultralytics counts --time again from here, but the
        # epochs it allows (--time / mean epoch time) from epoch 1: a resumed run ends near its planned length.
        model.train(resume=True)
    else:
        model.train(
            data=args.data,
            epochs=args.epochs,
            imgsz=args.imgsz,
            batch=args.batch,
            workers=args.workers,
            device=args.device,
            seed=args.seed,
            optimizer=args.optimizer,
            lr0=args.lr0,
            warmup_epochs=args.warmup_epochs,
            scale=args.scale,
            close_mosaic=args.close_mosaic,
            project=str(Path(args.project).resolve()),
            name=args.name,
            exist_ok=True,
            pretrained=args.model.endswith(".pt"),
            amp=False,
            plots=False,
            verbose=False,
            cache="ram" if args.cache else False,
            **(dict(time=args.time) if args.time > 0 else {}),
        )
    best = Path(model.trainer.best)
    metrics = YOLO(str(best)).val(
        data=args.data,
        imgsz=args.imgsz,
        batch=args.batch,
        device=args.device,
        workers=args.workers,
        plots=False,
        project=str(Path(args.project).resolve()),
        name=args.name + "_val",
        exist_ok=True,
        verbose=False,
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(best, args.out)
    print(
        f"{args.out}: {Path(args.out).stat().st_size / 2**20:.1f} MiB, val mAP50={metrics.box.map50:.3f} "
        f"mAP50-95={metrics.box.map:.3f}"
    )
