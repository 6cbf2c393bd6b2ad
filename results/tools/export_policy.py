"""A finished run's policy as a file small enough to commit, that `--eval-only --resume` plays exactly as the run's own
checkpoint would: the checkpoint less Adam's moments (two thirds of its size), marked `exported` so that it cannot
resume training by mistake (the scripts refuse it without --eval-only).

    python -m results.tools.export_policy runs/<run>/checkpoint.pt results/table2_v2/policies
    python ppo_baseline.py --eval-only --resume results/table2_v2/policies/<run>/policy.pt --scene FloorPlan21

The policy lands in <out_dir>/<run name>/policy.pt: the folder keeps the run's name, which the --eval-only run's
folder (runs/eval/<run>__on__<scene>__...) and the sweep's bookkeeping read from the path.
"""

import os
import sys

import torch

from perception.weights import file_sha256
from run_utils import load_checkpoint


def export_policy(checkpoint_path: str, out_dir: str) -> str:
    """Write <out_dir>/<run name>/policy.pt from a run's checkpoint (atomically) and return its path."""
    checkpoint = load_checkpoint(checkpoint_path)
    optimizer = checkpoint["optimizer"]
    policy = dict(
        checkpoint,
        optimizer=dict(optimizer, state={}),  # the learning rate and the rest of the settings stay; no moments
        exported=dict(source=checkpoint_path, source_sha256=file_sha256(checkpoint_path)),
    )
    path = os.path.join(out_dir, checkpoint["run_name"], "policy.pt")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    torch.save(policy, f"{path}.tmp")
    os.replace(f"{path}.tmp", path)
    return path


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python -m results.tools.export_policy runs/<run>/checkpoint.pt <out_dir>")
    try:
        out = export_policy(sys.argv[1], sys.argv[2])
    except (ValueError, FileNotFoundError) as e:
        sys.exit(str(e))
    print(f"{out}: {os.path.getsize(out) / 1e6:.1f} MB (from {os.path.getsize(sys.argv[1]) / 1e6:.1f} MB)")
