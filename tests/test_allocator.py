"""The allocator setting: large blocks freed by torch are reused, not faulted in again."""

from __future__ import annotations

import subprocess
import sys

import pytest

# Makes and frees two 96 MB tensors 12 times and prints the minor page faults of the last 4
# passes: about 49,000 per pass when each block is a fresh mmap; near 0 once the heap holds freed
# blocks that fit. Where small allocations land between the blocks, the heap may still grow by one
# block (24,576 pages) in those passes: about one run in three here.
PROBE = """
import resource, sys, torch
from swarmgnn.experiment.allocator import keep_freed_memory
applied = keep_freed_memory() if sys.argv[1] == "keep" else None
def fill():
    x = torch.ones(24 * 2**20)
    (x * 2).sum()
for _ in range(8):
    fill()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(4):
    fill()
print(applied, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def probe(mode: str) -> tuple[str, int]:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True).stdout
    applied, faults = out.split()
    return applied, int(faults)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_freed_large_blocks_are_reused() -> None:
    applied, kept = probe("keep")
    _, default = probe("default")
    assert applied == "True"
    assert default > 4 * 40_000  # each pass faulted in its 49,000 pages
    assert kept < default / 4  # at most one of the 8 blocks faulted in again


def test_keep_freed_memory_is_idempotent() -> None:
    from swarmgnn.experiment.allocator import keep_freed_memory

    first = keep_freed_memory()
    assert keep_freed_memory() == first
