"""The timing loop the benchmarks share."""

from __future__ import annotations

import time
from collections.abc import Callable


def timed_calls(fn: Callable[[], object], seconds: float, min_iters: int = 3) -> tuple[int, float]:
    """Calls `fn` once to warm up, then until `seconds` have passed and at least `min_iters`
    times; returns (calls, elapsed seconds) of the timed part."""
    fn()
    count, start = 0, time.perf_counter()
    while count < min_iters or time.perf_counter() - start < seconds:
        fn()
        count += 1
    return count, time.perf_counter() - start
