"""glibc malloc tuning for training on CPUs.

By default glibc maps and zeroes the large activation buffers of every gradient update afresh, so much
of the training time can go to the kernel. Keeping freed memory in the heap (no mmap for large blocks,
no trimming) avoids that for the cost of resident memory (``docs/benchmarks.md``). ``tune_malloc()``
applies it through ``mallopt`` (no effect, and no error, off glibc).
"""

from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4


def tune_malloc() -> bool:
    """Keep freed memory for reuse; returns True when glibc accepted the settings."""
    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        return bool(libc.mallopt(M_MMAP_MAX, 0)) and bool(libc.mallopt(M_TRIM_THRESHOLD, 2**30))
    except (OSError, AttributeError):
        return False
