"""Hop distances on graphs given as neighbour tables `[B, M, D]` (local ids, -1 padded), for all B
graphs at once (`multi_source_hops`: breadth-first search as repeated relaxation, one hop per
iteration), or of one graph on the CPU through scipy (`adjacency`, `hops_from`)."""

from __future__ import annotations

import numpy as np
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path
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


def adjacency(neighbors: np.ndarray, node_valid: np.ndarray) -> csr_matrix:
    """The motion graph of one environment as a CSR matrix `[M, M]` (1 per directed edge), from its
    neighbour table `neighbors [M, D]` (-1 padded) and `node_valid [M]`."""
    m, d = neighbors.shape
    rows = np.repeat(np.arange(m), d)
    cols = neighbors.reshape(-1)
    keep = (cols >= 0) & node_valid[rows]
    rows, cols = rows[keep], cols[keep]
    return csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, m))


def hops_from(graph: csr_matrix, sources: np.ndarray) -> np.ndarray:
    """Hop distances `[S, M]` (float, inf where unreachable) from each node of `sources [S]` (repeats allowed)."""
    unique, inverse = np.unique(sources, return_inverse=True)
    return shortest_path(graph, directed=False, unweighted=True, indices=unique)[inverse]
