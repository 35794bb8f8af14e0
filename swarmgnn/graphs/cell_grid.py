"""What both cell lists (vectorized and compiled) share: cell slack, int64 cell keys, and
squeezing empty stretches of cell coordinates so large arenas cannot overflow those keys."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from swarmgnn.core.errors import ConfigError

# Cells are a hair wider than their nominal side, so rounding in the cell coordinates never
# hides a pair.
CELL_SLACK = 1e-6
KEY_LIMIT = 2**62


def keys_overflow(batch: int, sizes: list[int]) -> bool:
    """Whether B environments of `sizes` cells per dimension need keys beyond `KEY_LIMIT`."""
    return batch * math.prod(sizes) >= KEY_LIMIT


def check_keys_fit(batch: int, sizes: list[int]) -> None:
    """Raises when even squeezed coordinates (`compress_coords`) overflow the int64 keys."""
    if keys_overflow(batch, sizes):
        raise ConfigError("radius", "too small for the spread of the positions (cell keys exceed int64)")


def compress_coords(coords: Tensor, spare: int) -> tuple[Tensor, list[int]]:
    """Per dimension, shrinks every gap of more than s = `spare` empty cells between occupied
    cell coordinates to exactly s empty cells: which cells lie within s of each other (and so
    the candidate set) is unchanged, and every coordinate is then below (s + 1)(V + 1).

    Args:
        coords: `[V, D]` int64 cell coordinates, all >= s.
    Returns:
        `(coords [V, D], sizes)`: the squeezed coordinates, starting at s, and per dimension
        the number of cells, leaving s spare cells after the largest.
    """
    s = spare
    out = torch.empty_like(coords)
    sizes = []
    for k in range(coords.shape[1]):
        values, inverse = torch.unique(coords[:, k], return_inverse=True)
        steps = torch.diff(values, prepend=values[:1] - s).clamp_(max=s + 1)
        compressed = torch.cumsum(steps, 0)  # starts at s
        out[:, k] = compressed[inverse]
        sizes.append(int(compressed[-1]) + s + 1)
    return out, sizes
