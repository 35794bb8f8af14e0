"""Hop distances on graphs given as neighbour tables `[B, M, D]` (local ids, -1 padded), for all B
graphs at once: breadth-first search as repeated relaxation, one hop per iteration."""

from __future__ import annotations

import torch
from torch import Tensor

UNREACHED = 2**40  # the hop distance of a node no source reaches (within the hop limit)


def multi_source_hops(
    neighbors: Tensor, node_valid: Tensor, sources_mask: Tensor, max_hops: int | None = None
) -> Tensor:
    """Hop distance `[B, M]` (int64) from each node to its nearest source, for all environments at once.

    `neighbors [B, M, D]`: local neighbour ids, -1 padded; `node_valid [B, M]`; `sources_mask [B, M]`:
    the sources (invalid nodes are never sources). Breadth-first search as repeated relaxation over
    the neighbour table, one hop per iteration, until nothing changes or after `max_hops` hops (None:
    no limit). Nodes not reached (farther than `max_hops`, in another component, or padding) get
    `UNREACHED`.
    """
    b, m, _ = neighbors.shape
    distance = torch.full((b, m), UNREACHED, dtype=torch.long, device=neighbors.device)
    distance = distance.masked_fill(sources_mask & node_valid, 0)
    index = torch.where(neighbors >= 0, neighbors, m).reshape(b, -1)  # -1 -> the UNREACHED column m
    padding = torch.full((b, 1), UNREACHED, dtype=torch.long, device=neighbors.device)
    hops = 0
    while max_hops is None or hops < max_hops:
        through = torch.cat([distance, padding], dim=1).gather(1, index).view(b, m, -1).min(dim=-1).values + 1
        relaxed = torch.where(node_valid, torch.minimum(distance, through), distance)
        if torch.equal(relaxed, distance):
            break
        distance = relaxed
        hops += 1
    return distance
