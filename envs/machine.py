"""Facts about the machine a run is on (the CPU model, AMX), for the labels every figure carries and the caches
whose answers depend on the CPU. At the bottom of the imports: it imports nothing of the project's, so the
simulator (envs/pose_store.py), perception and the scripts' plumbing (run_utils.py) all read it from here."""

import os
import platform


def cpu_info(key):
    """One field of /proc/cpuinfo's first processor ('' where there is none, e.g. macOS)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith(key):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def cpu_model():
    return cpu_info("model name") or platform.processor() or platform.machine()


def has_amx():
    return "amx_bf16" in cpu_info("flags").split()


def has_avx512():
    return "avx512f" in cpu_info("flags").split()


def describe_machine():
    """One line for logs and benchmark output, e.g. 'AMD EPYC, 2 cores, AVX-512: no, AMX: no'. The same model name
    comes with and without AVX-512 here, and the two differ in speed (and in float rounding where a library picks its
    kernels by it), so the line says which."""
    yes_no = {True: "yes", False: "no"}
    return f"{cpu_model()}, {os.cpu_count()} cores, AVX-512: {yes_no[has_avx512()]}, AMX: {yes_no[has_amx()]}"
