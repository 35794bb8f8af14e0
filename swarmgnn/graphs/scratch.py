"""Memory for the compiled cell list: reusable scratch arrays and results in 2 MiB pages.

Fresh memory costs a page fault per 4 KiB on first touch, which on this project's VMs was about
a third of the compiled search at N = 100,000 (measured: ~4,000 faults, ~5 ms per call). So
scratch arrays are kept and reused (one `Workspace` per Python thread), and large results, which
go to the caller and cannot be reused, are mapped with 2 MiB pages.
"""

from __future__ import annotations

import math
import mmap
import threading

import numpy as np


class Workspace:
    """Scratch arrays reused from call to call, each grown to the largest size asked for."""

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def take(self, name: str, shape: tuple[int, ...], dtype: type) -> np.ndarray:
        """An uninitialized `[*shape]` array of `dtype`, the same memory as the last call's `name`
        where it is large enough."""
        size = math.prod(shape)
        buf = self._arrays.get(name)
        if buf is None or buf.size < size or buf.dtype != dtype:
            grown = size if buf is None or buf.dtype != dtype else max(size, buf.size * 5 // 4)
            buf = self._arrays[name] = np.empty(grown, dtype)
        return buf[:size].reshape(shape)

    def nbytes(self) -> int:
        """Bytes held (about 160 per node for 2D radius graphs of ~6 neighbours)."""
        return sum(a.nbytes for a in self._arrays.values())

    def clear(self) -> None:
        """Releases the arrays (they are allocated again on the next call)."""
        self._arrays.clear()


_local = threading.local()
_HUGE_PAGE = 2 * 1024 * 1024


def workspace() -> Workspace:
    """This Python thread's workspace (threads do not share scratch memory)."""
    if not hasattr(_local, "workspace"):
        _local.workspace = Workspace()
    return _local.workspace


def output_array(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """An uninitialized array for a result handed to the caller (so not reusable scratch).
    From 4 MiB on it is its own mapping advised for 2 MiB pages: fresh 4 KiB pages each cost a
    fault on first touch, and after other large allocations were freed (memory given back to
    the system) the 9.6 MB edge_index of N = 100,000 took ~2,300 faults, ~4.5 ms here; with
    2 MiB pages it takes 5. The mapping is released with the array."""
    nbytes = math.prod(shape) * np.dtype(dtype).itemsize
    if nbytes < 2 * _HUGE_PAGE or not hasattr(mmap, "MADV_HUGEPAGE"):
        return np.empty(shape, dtype)
    size = -(-nbytes // _HUGE_PAGE) * _HUGE_PAGE
    # Private: shared anonymous memory is shmem, whose huge pages are configured apart.
    mapping = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    mapping.madvise(mmap.MADV_HUGEPAGE)
    return np.frombuffer(mapping, dtype, count=math.prod(shape)).reshape(shape)
