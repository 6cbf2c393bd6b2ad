"""envs/hardware.py: run-time choices from the machine."""

import subprocess
import sys

import pytest

from envs import hardware

# Two 3 MB temporaries per round, as `x.float() / 255.0` of a 64x3x64x64 minibatch makes: with glibc's default
# thresholds each round page-faults their ~1500 pages in again; with keep_freed_memory() they come back from the heap.
FAULTS_PER_ROUND = """
import resource, sys, torch
from envs import hardware
setting = hardware.keep_freed_memory() if sys.argv[1] == "keep" else "default"
x = torch.zeros(64, 3, 64, 64)
for _ in range(5):
    (x + 0) / 255.0
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    (x + 0) / 255.0
print(setting)
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20)
"""


def faults_per_round(mode):
    out = subprocess.run([sys.executable, "-c", FAULTS_PER_ROUND, mode], capture_output=True, text=True, check=True)
    setting, faults = out.stdout.strip().splitlines()
    return setting, float(faults)


def test_keep_freed_memory_stops_the_page_faults():
    setting, kept = faults_per_round("keep")
    if setting.startswith("default allocator"):
        pytest.skip(f"no glibc mallopt here: {setting}")
    assert setting == "glibc malloc keeps freed memory (mmap threshold 32 MiB, trim 256 MiB)"
    _, default = faults_per_round("default")
    assert kept <= 16, f"{kept} page faults per round with the freed memory kept (default: {default})"


def test_resolve_precision():
    assert hardware.resolve_precision("fp32", "cpu") == "fp32" and hardware.resolve_precision("bf16", "cpu") == "bf16"
    assert hardware.resolve_precision("auto", "cpu") == ("bf16" if hardware.has_amx() else "fp32")
    with pytest.raises(ValueError, match="valid: auto, fp32, bf16"):
        hardware.resolve_precision("fp8", "cpu")
