"""The coverage task's observation graph: waypoint and robot nodes, motion and candidate edges.

Windows of different sizes sit in one padded pool (`WindowPool`, `[P, M, ...]`); an observation names
each environment's window, and the builder flattens the B graphs into one `GraphBatch` holding only
the nodes each environment has (no padding reaches the model).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from swarmgnn.core.env import Observation
from swarmgnn.core.graph import GraphBatch

DIRECTIONS = 4  # motion edges per waypoint at most (4-connected grid)
CANDIDATES = DIRECTIONS + 1  # a robot's choices: stay, or one of its node's motion edges
ROBOT, WAYPOINT = 0, 1  # node types


@dataclass
class WindowPool:
    """P waypoint graphs padded to M nodes: the windows episodes are drawn from.

    Attributes:
        pos: `[P, M, 2]` float32 node positions (metres); 0 in the padding.
        valid: `[P, M]` bool, False in the padding.
        neighbors: `[P, M, 4]` int64 local ids of each node's motion-edge neighbours, -1 where none.
        sizes: `[P]` int64 node counts.
        cell_size: metres per grid cell (the length of a motion edge).
    """

    pos: Tensor
    valid: Tensor
    neighbors: Tensor
    sizes: Tensor
    cell_size: float

    @classmethod
    def from_graphs(cls, graphs: list, device: torch.device) -> WindowPool:
        """Pad `WaypointGraph`s (`pos [m, 2]`, `neighbors [m, 4]`) into one pool."""
        m = max(g.num_nodes for g in graphs)
        p = len(graphs)
        pos = np.zeros((p, m, 2), dtype=np.float32)
        neighbors = np.full((p, m, DIRECTIONS), -1, dtype=np.int64)
        valid = np.zeros((p, m), dtype=bool)
        for i, g in enumerate(graphs):
            pos[i, : g.num_nodes] = g.pos
            neighbors[i, : g.num_nodes] = g.neighbors
            valid[i, : g.num_nodes] = True
        sizes = torch.tensor([g.num_nodes for g in graphs], dtype=torch.long, device=device)
        return cls(
            torch.from_numpy(pos).to(device),
            torch.from_numpy(valid).to(device),
            torch.from_numpy(neighbors).to(device),
            sizes,
            float(graphs[0].cell_size),
        )

    @property
    def max_nodes(self) -> int:
        return int(self.valid.shape[1])


def candidate_nodes(neighbors: Tensor, robot_node: Tensor) -> Tensor:
    """`[B, N, 5]` each robot's choices: slot 0 its own node (stay), then its node's neighbours in
    direction order with the missing ones (-1) moved to the end.

    Args:
        neighbors: `[B, M, 4]` the environments' neighbour tables. robot_node: `[B, N]`.
    """
    rows = neighbors.gather(1, robot_node.unsqueeze(-1).expand(-1, -1, DIRECTIONS))  # [B, N, 4]
    missing = (rows < 0).to(torch.int8)
    order = torch.sort(missing, dim=-1, stable=True).indices
    return torch.cat([robot_node.unsqueeze(-1), rows.gather(-1, order)], dim=-1)


def frontier_of(neighbors: Tensor, valid: Tensor, known: Tensor) -> Tensor:
    """`[B, M]` known nodes with at least one neighbour not yet known."""
    has = neighbors >= 0
    neighbour_known = known.gather(1, neighbors.clamp_min(0).flatten(1)).view_as(neighbors)
    return known & (has & ~neighbour_known).any(-1) & valid


class CoverageGraphBuilder:
    """Observation `{window [B], unvisited [B, M], known [B, M], robot_node [B, N], step [B]}` ->
    `GraphBatch`.

    Nodes, per environment (env-major): its known waypoints in node order, then its N robots.
    Node features: `[is_robot, is_waypoint, unvisited, step / max_steps]`, with `frontier` (a known
    waypoint next to an unknown one) before the step where `exploration`. The step count is the
    original's global feature; here every node carries it, since a `GraphBatch` has no global slot.
    Edges: the motion edges between known waypoints (both ways), and for each robot its candidate
    edges waypoint -> robot (flagged in `candidate`, in slot order: its own node first) and the
    same edges robot -> waypoint. Edge feature: length / cell size (1 for a motion edge, 0 for
    the stay edge).
    """

    edge_dim = 1

    def __init__(self, pool: WindowPool, max_steps: int, exploration: bool) -> None:
        self.pool = pool
        self.max_steps = max_steps
        self.exploration = exploration
        self.node_dim = 5 if exploration else 4

    def __call__(self, obs: Observation) -> GraphBatch:
        pool = self.pool
        window = obs["window"]
        robot_node = obs["robot_node"]
        b, n = robot_node.shape
        m = pool.max_nodes
        device = robot_node.device
        valid = pool.valid[window]
        neighbors = pool.neighbors[window]  # [B, M, 4]
        present = valid & obs["known"]  # [B, M]
        n_way = present.sum(1)
        counts = n_way + n
        offset = torch.cumsum(counts, 0) - counts
        way_id = (offset.unsqueeze(1) + torch.cumsum(present, 1) - 1).view(-1)  # [B*M], meaningful where present
        robot_id = (offset + n_way).unsqueeze(1) + torch.arange(n, device=device)  # [B, N]
        num_nodes = int(counts.sum())
        base = (torch.arange(b, device=device) * m).unsqueeze(1)  # [B, 1] flat offset of each env's nodes
        slots = present.view(-1).nonzero().squeeze(1)  # [W] flat (env, node) of every present waypoint
        ways = way_id[slots]
        robots = robot_id.view(-1)
        robot_slots = (base + robot_node).view(-1)  # [B*N] flat node of each robot

        step = obs["step"].float() / self.max_steps  # [B]
        x = torch.zeros(num_nodes, self.node_dim, device=device)
        x[ways, 1] = 1.0
        x[ways, 2] = obs["unvisited"].view(-1)[slots].float()
        if self.exploration:
            x[ways, 3] = frontier_of(neighbors, valid, obs["known"]).view(-1)[slots].float()
        x[ways, -1] = step[slots // m]
        x[robots, 0] = 1.0
        x[robots, -1] = step.repeat_interleave(n)
        node_pos = pool.pos[window].view(-1, 2)
        pos = torch.empty(num_nodes, 2, device=device)
        pos[ways] = node_pos[slots]
        pos[robots] = node_pos[robot_slots]
        node_type = torch.full((num_nodes,), ROBOT, dtype=torch.long, device=device)
        node_type[ways] = WAYPOINT
        batch = torch.repeat_interleave(torch.arange(b, device=device), counts)

        # Motion edges between present waypoints, neighbour -> node: one edge per (node, direction).
        flat_neighbors = (neighbors + base.unsqueeze(-1)).view(-1, DIRECTIONS)  # [B*M, 4] flat ids
        has = (neighbors >= 0).view(-1, DIRECTIONS)[slots]  # [W, 4]
        targets = flat_neighbors[slots].clamp_min(0)
        has &= present.view(-1)[targets]
        pairs = has.nonzero()  # [E_m, 2] (present waypoint, direction)
        motion_dst = ways[pairs[:, 0]]
        motion_src = way_id[targets[pairs[:, 0], pairs[:, 1]]]

        # Candidate edges, in slot order per robot: waypoint -> robot (flagged), and back.
        cand = candidate_nodes(neighbors, robot_node)  # [B, N, 5] local ids
        cand_flat = (cand + base.unsqueeze(-1)).view(-1)
        cand_ok = (cand >= 0).view(-1)
        cand_ok &= present.view(-1)[cand_flat.clamp_min(0)]
        picked = cand_ok.nonzero().squeeze(1)  # [E_c] (robot, slot) flat
        cand_src = way_id[cand_flat[picked]]
        cand_dst = robots[picked // CANDIDATES]
        cand_len = (picked % CANDIDATES != 0).float()  # 0 for the stay edge, 1 for a motion edge

        src = torch.cat([motion_src, cand_src, cand_dst])
        dst = torch.cat([motion_dst, cand_dst, cand_src])
        # Waypoints are grid cells: every motion edge is one cell long.
        edge_attr = torch.cat([torch.ones(motion_src.numel(), device=device), cand_len, cand_len]).unsqueeze(-1)
        candidate = torch.zeros(src.numel(), dtype=torch.bool, device=device)
        candidate[motion_src.numel() : motion_src.numel() + cand_src.numel()] = True
        return GraphBatch(
            x=x,
            edge_index=torch.stack([src, dst]),
            edge_attr=edge_attr,
            pos=pos,
            batch=batch,
            node_type=node_type,
            agent_index=robot_id,
            candidate=candidate,
        )
