"""envs/hardware.py: run-time choices from the machine."""

import ctypes
import ctypes.util
import subprocess
import sys

import pytest

from envs import hardware

# A 3 MB block, as `x.float() / 255.0` of a 64x3x64x64 minibatch makes, in a fresh process (glibc's thresholds are
# per process). glibc's mallinfo2 counts the blocks that have their own mmap (hblks) and the free bytes the heap keeps
# (fordblks): by default the block is mmapped and unmapped on free (page-faulted in again by the next minibatch); with
# keep_freed_memory() it comes from the heap, and the heap keeps it once freed. (Page-fault counts say the same, but
# depend on the kernel's transparent huge pages: 1504 vs 0 a round on one machine, 189 vs 77 on another.)
BLOCK_FATE = """
import ctypes, ctypes.util, sys
from envs import hardware
setting = hardware.keep_freed_memory() if sys.argv[1] == "keep" else "default"
libc = ctypes.CDLL(ctypes.util.find_library("c"))
class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                     "fsmblks", "uordblks", "fordblks", "keepcost")]
libc.mallinfo2.restype, libc.malloc.restype, libc.free.argtypes = MallInfo2, ctypes.c_void_p, [ctypes.c_void_p]
before = libc.mallinfo2().hblks
block = libc.malloc(3 << 20)
mmapped = libc.mallinfo2().hblks - before
libc.free(block)
print(setting)
print(mmapped, libc.mallinfo2().fordblks >= 3 << 20)
"""


def block_fate(mode):
    """(the allocator setting, whether a 3 MB block got its own mmap, whether the heap keeps 3 MB free after it)."""
    out = subprocess.run([sys.executable, "-c", BLOCK_FATE, mode], capture_output=True, text=True, check=True)
    setting, fate = out.stdout.strip().splitlines()
    mmapped, kept = fate.split()
    return setting, mmapped == "1", kept == "True"


def test_keep_freed_memory_keeps_a_minibatch_block_in_the_heap():
    try:
        ctypes.CDLL(ctypes.util.find_library("c")).mallinfo2
    except (OSError, AttributeError):
        pytest.skip("no glibc >= 2.33 (mallinfo2) here")
    assert block_fate("default")[1:] == (True, False)  # its own mmap, gone when freed
    setting, mmapped, kept = block_fate("keep")
    assert setting == "glibc malloc keeps freed memory (mmap threshold 32 MiB, trim 256 MiB)"
    assert (mmapped, kept) == (False, True)


def test_resolve_precision():
    assert hardware.resolve_precision("fp32", "cpu") == "fp32" and hardware.resolve_precision("bf16", "cpu") == "bf16"
    assert hardware.resolve_precision("auto", "cpu") == ("bf16" if hardware.has_amx() else "fp32")
    with pytest.raises(ValueError, match="valid: auto, fp32, bf16"):
        hardware.resolve_precision("fp8", "cpu")
