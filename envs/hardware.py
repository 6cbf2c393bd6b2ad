"""What this machine can do, for the scripts' run-time choices and for labelling every speed figure.

The project's machines differ: on a CPU with AMX (bf16 matrix units) bf16 autocast trains the CNN faster than fp32;
on one with AVX-512 alone it is about 2x slower. So precision is chosen here, at run time, from the hardware, and
every benchmark prints `describe()` beside its figures. `keep_freed_memory()` sets glibc's allocator up for the
scripts' many same-sized tensors.
"""

import ctypes
import ctypes.util
import os
import platform

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # mallopt() parameters (glibc's malloc.h)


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


def keep_freed_memory(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20) -> str:
    """Have glibc's malloc keep the memory torch frees, for the next tensor of the same size; returns what it set.

    By default glibc hands freed memory back to the kernel (a large block's own mmap is unmapped; the heap's top is
    trimmed once ~2x the mmap threshold is free), so the next minibatch's tensors page-fault in again, 4 KiB at a time.
    On a 2-core AMD EPYC, two 3 MB temporaries (`(x + 0) / 255.0` of a 64x3x64x64 float minibatch) took 8.3 ms with
    1504 minor faults, 0.6 ms with none once both thresholds were raised; a PPO minibatch step of the Nature CNN went
    from ~57 to ~46 ms (the fault counts depend on the kernel's transparent huge pages).
    It changes only where memory comes from, not a single value computed. Other C libraries: left as they are."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):  # macOS, musl, Windows: no glibc mallopt
        return "default allocator (no glibc mallopt here)"
    if mallopt(M_MMAP_THRESHOLD, mmap_threshold) != 1 or mallopt(M_TRIM_THRESHOLD, trim_threshold) != 1:
        return "default allocator (mallopt refused the thresholds)"
    return (
        f"glibc malloc keeps freed memory (mmap threshold {mmap_threshold >> 20} MiB, trim {trim_threshold >> 20} MiB)"
    )
