# Exports the frozen YOLO and SAM networks to ONNX ahead of a run (perception/runtime.py); README: perception/README.md.
"""python -m perception.export [--yolo-weights ...] [--sam-checkpoint ...]

Writes the ONNX files that `Perception(runtime="onnxruntime")` runs (the YOLO network before NMS, SAM's image encoder,
SAM's prompt encoder + mask decoder) to the export cache, cache_dir("onnx") ($THOR_PICKUP_CACHE), unless files for
the same weights, versions and graph code are there already, and prints their paths. `Perception` does the same on
first use, so this only moves the export's few seconds out of a run's start.
"""

from dataclasses import dataclass

import tyro

from perception.weights import DEFAULT_SAM_CHECKPOINT, DEFAULT_YOLO_WEIGHTS
from perception.yolo_sam import Perception


@dataclass
class Args:
    yolo_weights: str = DEFAULT_YOLO_WEIGHTS
    """detector weights"""
    sam_checkpoint: str = DEFAULT_SAM_CHECKPOINT
    """SAM checkpoint"""


if __name__ == "__main__":
    args = tyro.cli(Args)
    p = Perception(yolo_weights=args.yolo_weights, sam_checkpoint=args.sam_checkpoint, runtime="onnxruntime")
    print(p.weights)
    for name, path in p.export_paths.items():
        print(f"{name}: {path}")
