"""What this machine can do, for the scripts' run-time choices and for labelling every speed figure.

The project's machines differ: on a CPU with AMX (bf16 matrix units) bf16 autocast trains the CNN faster than fp32;
on one with AVX-512 alone it is about 2x slower. So precision is chosen here, at run time, from the hardware, and
every benchmark prints `describe()` beside its figures.
"""

import os
import platform


def cpu_flags() -> set:
    """The CPU feature flags of /proc/cpuinfo (empty where there is none, e.g. macOS)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def has_amx() -> bool:
    return "amx_bf16" in cpu_flags()


def bf16_pays(device) -> bool:
    """Whether bf16 autocast is faster than fp32 for the CNNs here: CUDA with bf16 support, or a CPU with AMX."""
    import torch

    if torch.device(device).type == "cuda":
        return torch.cuda.is_bf16_supported()
    return has_amx()


def resolve_precision(precision: str, device) -> str:
    """'auto' -> 'bf16' where bf16_pays(device), else 'fp32'; 'fp32' and 'bf16' stay as they are."""
    if precision not in ("auto", "fp32", "bf16"):
        raise ValueError(f"unknown precision {precision!r}; valid: auto, fp32, bf16")
    if precision == "auto":
        return "bf16" if bf16_pays(device) else "fp32"
    return precision


def describe() -> str:
    """One line for logs and benchmark output, e.g. 'Intel(R) Xeon(R) Processor, 2 cores, AMX: yes'."""
    return f"{cpu_model()}, {os.cpu_count()} cores, AMX: {'yes' if has_amx() else 'no'}"
