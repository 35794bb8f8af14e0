"""How the process's C allocator treats freed memory: kept for reuse rather than handed back.

glibc's malloc serves every block above 32 MiB (its largest mmap threshold) with a fresh `mmap`
and returns it with `munmap` when freed. A CNN's minibatch makes such blocks at every layer
(2,400 images x 8 channels x 32 x 32 floats is 79 MB), so each forward and backward pass faults
in, and the kernel zeroes, hundreds of MB of new pages. `keep_freed_memory` makes malloc take
every block from its heap and keep what is freed there, so the next pass reuses the same pages.
On this 2-core machine 6,400 transitions of CNN MAPPO (configs/ta_cnn_mappo.yaml) took 79 s
instead of 146 s with glibc's default (2 s in the kernel instead of 62 s), with the same
metrics. The cost is that the process's resident memory stays at its peak.
"""

from __future__ import annotations

import ctypes

# mallopt parameters (glibc's malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4

# Freed memory at the top of the heap is handed back only beyond this many bytes.
TRIM_THRESHOLD = 2**31 - 1

_applied = False


def keep_freed_memory() -> bool:
    """Tell glibc's malloc to serve large blocks from its heap and keep freed memory there.

    Process-wide, and applied once; returns whether it took effect (False where the C library
    is not glibc, which then keeps its own behaviour).
    """
    global _applied
    if _applied:
        return True
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the process's own symbols: libc's, where it is glibc
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _applied = bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _applied
