"""The communication graph of the flocking task and the `GraphBatch` handed to policies."""

from __future__ import annotations

from dataclasses import dataclass

from torch import Tensor

from swarmgnn.core.env import Observation
from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs import build_graph, open_radius_edges
from swarmgnn.graphs.features import EDGE_DIM


def comm_edges(pos: Tensor, radius: float) -> Tensor:
    """Robots strictly within `radius` of each other (gym-flock's `s < r^2`), both directions, no self-loops.

    Dense for small teams, a cell list (O(N + E)) for large ones (`open_radius_edges`, method auto).

    Args:
        pos: `[B, N, 2]`.
    Returns:
        `edge_index [2, E]` over flattened ids `b * N + i` (source row 0, target row 1).
    """
    return open_radius_edges(pos, radius)


@dataclass
class FlockingGraphBuilder:
    """`{"x" [B, N, F], "pos" [B, N, 2]}` -> `GraphBatch`: one node per robot with features `x`,
    the communication edges within `comm_radius`, edge features (relative position, distance).

    Args:
        node_dim: F (K levels x 6 features).
        comm_radius: r.
    """

    node_dim: int
    comm_radius: float
    edge_dim: int = EDGE_DIM

    def __call__(self, obs: Observation) -> GraphBatch:
        return build_graph(obs["x"], obs["pos"], "radius", radius=self.comm_radius)
