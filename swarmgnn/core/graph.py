"""`GraphBatch`: the B graphs of one batched step, flattened into one graph."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass
class GraphBatch:
    """One graph made of the graphs of B environments.

    Attributes:
        x: node features `[V, F]`.
        edge_index: `[2, E]` (source, target) node ids; messages flow source -> target.
        edge_attr: edge features `[E, D]`.
        pos: node positions `[V, 2]`.
        batch: environment of each node `[V]`.
        node_type: `[V]` int, 0 for robots, 1 for landmarks (obstacles, goals, ...).
        agent_index: `[B, N]` node ids of the robots that act, in robot order.
        candidate: optional `[E]` bool, the edges a robot may choose (edge-choice actions:
            a robot's candidates are the flagged edges into its node, in edge order).
        blocked: optional `[E]` bool, candidate edges that keep their place in the robot's
            candidate order but may not be chosen now (a task's action mask); None: none is.
        complete_team: `n` when every environment's graph is its `n` robots and nothing else
            (nodes env-major: environment b holds nodes b*n .. b*n + n - 1) joined by every
            ordered pair of distinct robots; models may then use per-environment dense kernels
            `[B, n, n]` instead of the edge list. None otherwise; whatever changes the edges of a
            batch sets it to None.
        agent_image: optional `[B, N, C, S, S]` image of each robot (robot-centred crops, uint8
            RGB in 0..255 or float in [0, 1]), in `agent_index` order; None where the task gives
            no images.
    """

    x: Tensor
    edge_index: Tensor
    edge_attr: Tensor
    pos: Tensor
    batch: Tensor
    node_type: Tensor
    agent_index: Tensor
    candidate: Tensor | None = None
    blocked: Tensor | None = None
    complete_team: int | None = None
    agent_image: Tensor | None = None

    @property
    def num_graphs(self) -> int:
        return int(self.agent_index.shape[0])

    @property
    def num_nodes(self) -> int:
        return int(self.x.shape[0])

    @property
    def num_edges(self) -> int:
        return int(self.edge_index.shape[1])

    def to(self, device: torch.device | str) -> GraphBatch:
        return GraphBatch(**{k: v.to(device) if isinstance(v, Tensor) else v for k, v in self.__dict__.items()})
