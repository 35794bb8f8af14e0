"""Edge features from positions (and velocities) of the edges' end nodes."""

from __future__ import annotations

import torch
from torch import Tensor

# Width of `edge_features` for 2D positions without velocities: relative position (source minus
# target) and distance.
EDGE_DIM = 3


def edge_features(pos: Tensor, edge_index: Tensor, vel: Tensor | None = None) -> Tensor:
    """Per-edge features: source minus target position, distance, and (when `vel` is given)
    source minus target velocity.

    Args:
        pos: `[V, D]` flattened positions; vel: `[V, D]` or None; edge_index: `[2, E]`.
    Returns:
        `[E, D + 1]`, or `[E, 2 D + 1]` with `vel`.
    """
    src, dst = edge_index[0], edge_index[1]
    d = pos.shape[-1]
    rel = pos.index_select(0, src) - pos.index_select(0, dst)
    out = rel.new_empty(rel.shape[0], 2 * d + 1 if vel is not None else d + 1)
    out[:, :d] = rel
    if d == 2:  # hypot is several times faster than vector_norm on the CPU here
        torch.hypot(rel[:, 0], rel[:, 1], out=out[:, 2])
    else:
        out[:, d] = torch.linalg.vector_norm(rel, dim=-1)
    if vel is not None:
        torch.sub(vel.index_select(0, src), vel.index_select(0, dst), out=out[:, d + 1 :])
    return out


def source_typed(edge_attr: Tensor, x: Tensor, edge_index: Tensor) -> Tensor:
    """`edge_attr` followed by its outer product with each edge's source node features:
    `[E, D] , x [V, F] -> [E, D + D F]`, row e holding `edge_attr[e]` and then
    `edge_attr[e, d] * x[src_e, f]` for every d, f (d-major).

    With kinds of node marked by flags in `x` (robot, landmark; a task's own kinds), a message
    that is linear in its edge features (GCN's weight, GAT's and TransformerConv's values) then
    carries the offset of each kind of neighbour in a block of its own, so a layer can tell
    tasks from boxes without attention having to learn to separate them first."""
    src_x = x.index_select(0, edge_index[0])  # [E, F]
    product = edge_attr.unsqueeze(2) * src_x.unsqueeze(1)  # [E, D, F]
    return torch.cat([edge_attr, product.reshape(edge_attr.shape[0], -1)], dim=1)
