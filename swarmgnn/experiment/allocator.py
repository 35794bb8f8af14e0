"""How the process's C allocator treats freed memory: kept for reuse rather than handed back.

glibc's malloc serves every block above 32 MiB (its largest mmap threshold) with a fresh `mmap`
and returns it with `munmap` when freed. A CNN's minibatch makes such blocks at every layer
(2,400 images x 8 channels x 32 x 32 floats is 79 MB), so each forward and backward pass faults
in, and the kernel zeroes, hundreds of MB of new pages. `keep_freed_memory` makes malloc take
every block from its heap and keep what is freed there, so the next pass reuses the same pages.
On this 2-core machine 6,400 transitions of CNN MAPPO (configs/ta_cnn_mappo.yaml) took 79 s
instead of 146 s with glibc's default (2 s in the kernel instead of 62 s), with the same
metrics. The cost is that the process's resident memory stays at its peak.

That holds for the main thread's arena only. A thread of its own (a Ray Tune trial runs in one)
allocates from an arena whose heaps are at most 64 MiB, and glibc maps every larger block afresh
whatever `mallopt` says. `SINGLE_ARENA_ENV` puts every thread on the main arena; it must be in the
process's environment when it starts, so a sweep gives it to its Ray workers (`sweep.tune.start_ray`).
A 9,600-transition CNN MAPPO trial (minibatch 800) took 155 s in a Ray trial without it and 88 s
with it, against 96 s for `swarmgnn train`.
"""

from __future__ import annotations

import ctypes

# mallopt parameters (glibc's malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4

# Freed memory at the top of the heap is handed back only beyond this many bytes.
TRIM_THRESHOLD = 2**31 - 1

# glibc's arena count, read at process start: 1 keeps every thread's blocks in the main heap.
SINGLE_ARENA_ENV = {"MALLOC_ARENA_MAX": "1"}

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
