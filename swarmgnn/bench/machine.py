"""What a benchmark ran on: one dict of machine facts, recorded the same way by every benchmark.

A benchmark calls `machine_info()` once its thread settings are made and before it measures,
and `finish(info)` when it is done, so that the load average (as `uptime` prints it: the
1, 5 and 15 minute averages of runnable processes) is known before and after.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import platform
from collections.abc import Iterator, Sequence
from typing import Any

import torch

# The libraries every benchmark's numbers depend on; a benchmark may name more.
PACKAGES = ("torch", "numpy", "numba")


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages, rounded to 2 decimals; None where the OS has none."""
    try:
        return [round(value, 2) for value in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _version(module: str) -> str | None:
    try:
        return str(importlib.import_module(module).__version__)
    except (ImportError, AttributeError):
        return None


def machine_info(packages: Sequence[str] = ()) -> dict[str, Any]:
    """Platform, processor, CPU count, Python and library versions (`PACKAGES` plus `packages`,
    by import name), the torch thread count now, and the load average now (`load_average_before`)."""
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
    }
    for module in (*PACKAGES, *(p for p in packages if p not in PACKAGES)):
        info[module] = _version(module)
    info["torch_threads"] = torch.get_num_threads()
    info["load_average_before"] = load_average()
    info["load_average_after"] = None
    return info


def finish(info: dict[str, Any]) -> dict[str, Any]:
    """Records the load average after the run in `info` (in place) and returns it."""
    info["load_average_after"] = load_average()
    return info


def busy(info: dict[str, Any]) -> bool:
    """Whether other processes kept more than half of the cores busy before or after the run. The
    1-minute load after the run still counts the bench's own threads, so those are taken off it."""
    before, after = info["load_average_before"], info["load_average_after"]
    loads = [before[0]] if before else []
    if after:
        loads.append(after[0] - (info.get("torch_threads") or 1))
    return bool(loads) and max(loads) > 0.5 * (info["cpu_count"] or 1)


def _load(load: list[float] | None) -> str:
    return "unknown" if load is None else ", ".join(f"{value:.2f}" for value in load)


def describe(info: dict[str, Any], packages: Sequence[str] = ()) -> str:
    """One Markdown paragraph: the machine, the versions of `PACKAGES` and `packages`, the torch
    threads and the load average before and after."""
    versions = ", ".join(
        f"{module.replace('_', '-')} {info.get(module) or '?'}"
        for module in (*PACKAGES, *(p for p in packages if p not in PACKAGES))
    )
    threads = info["torch_threads"]
    return (
        f"Machine: {info['cpu_count']} CPU cores ({info['processor']}), {info['platform']}, Python "
        f"{info['python']}, {versions}, {threads} torch thread{'s' if threads != 1 else ''}. Load average "
        f"(1, 5, 15 min) {_load(info['load_average_before'])} before, {_load(info['load_average_after'])} after"
        + (": other processes shared the CPU." if busy(info) else ".")
    )


@contextlib.contextmanager
def torch_threads(threads: int) -> Iterator[None]:
    """Run the block on `threads` torch threads, then restore the thread count it found."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        yield
    finally:
        torch.set_num_threads(previous)
