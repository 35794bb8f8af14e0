"""Integer primitives of the vectorized builders: nonzero, divmod, ranges, repeat, edge sorting.

Each takes `use_numpy`: with it, CPU tensors go through numpy, whose kernels for these are 7-10x
faster than torch's there (measured: torch 2.13, numpy 2.4); without it, or on other devices,
everything is torch. Both give the same results.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError


def on_numpy(t: Tensor, use_numpy: bool) -> bool:
    """Whether `t`'s integer work goes through numpy: `use_numpy` and a CPU tensor."""
    return use_numpy and t.device.type == "cpu"


def flatnonzero(mask: Tensor, *, use_numpy: bool) -> Tensor:
    """`[M]` int64 indices of the True entries of a 1-D mask, ascending."""
    if on_numpy(mask, use_numpy):
        return torch.from_numpy(np.flatnonzero(mask.numpy()).astype(np.int64, copy=False))
    return mask.nonzero().squeeze(1)


def divmod_int(x: Tensor, m: int, *, use_numpy: bool) -> tuple[Tensor, Tensor]:
    """`(x // m, x % m)` for non-negative integers `x [M]`."""
    if on_numpy(x, use_numpy):
        q = x.numpy() // m
        return torch.from_numpy(q), torch.from_numpy(x.numpy() - q * m)
    q = torch.div(x, m, rounding_mode="floor")
    return q, x - q * m


def ranges(starts: Tensor, counts: Tensor, total: int, *, use_numpy: bool) -> Tensor:
    """The concatenated integer ranges [starts[i], starts[i] + counts[i]): `[total]`,
    total = sum(counts)."""
    first = counts.cumsum(0) - counts
    if on_numpy(starts, use_numpy):
        out = np.repeat((starts - first).numpy(), counts.numpy())
        out += np.arange(total, dtype=out.dtype)
        return torch.from_numpy(out)
    out = torch.repeat_interleave(starts - first, counts, output_size=total)
    return out + torch.arange(total, device=starts.device)


def repeat(values: Tensor, counts: Tensor, total: int, *, use_numpy: bool) -> Tensor:
    """`torch.repeat_interleave(values, counts)`: `[total]`, total = sum(counts)."""
    if on_numpy(values, use_numpy):
        return torch.from_numpy(np.repeat(values.numpy(), counts.numpy()))
    return torch.repeat_interleave(values, counts, output_size=total)


def id_bits(v: int) -> int:
    """Bits for a node id below V; (target, source) pairs are packed as `dst << bits | src`."""
    bits = max(1, (v - 1).bit_length())
    if 2 * bits > 62:
        raise ConfigError("pos", f"at most 2**31 nodes per call, got {v}")
    return bits


def sorted_edges(src: list[Tensor], dst: list[Tensor], v: int, *, use_numpy: bool) -> Tensor:
    """Concatenates edge parts (each `[E_k]` source and target ids below `v`) into
    `edge_index [2, E]` ordered by (target, source): each edge becomes one unique int64 key
    `dst << bits | src`, sorted and unpacked."""
    bits = id_bits(v)
    mask = (1 << bits) - 1
    if on_numpy(src[0], use_numpy):
        # numpy's SIMD sort is about 10x faster than torch's on the CPU; the keys are unique, so
        # any sort gives the same result.
        key = np.empty(sum(s.numel() for s in src), dtype=np.int64)
        at = 0
        for s, d in zip(src, dst, strict=True):
            part = key[at : at + s.numel()]
            np.left_shift(d.numpy(), bits, out=part)
            np.bitwise_or(part, s.numpy(), out=part)
            at += s.numel()
        key.sort()
        out = np.empty((2, key.size), dtype=np.int64)
        np.bitwise_and(key, mask, out=out[0])
        np.right_shift(key, bits, out=out[1])
        return torch.from_numpy(out)
    key = torch.sort(torch.cat([(d << bits) | s for s, d in zip(src, dst, strict=True)])).values
    return torch.stack([key & mask, key >> bits])
