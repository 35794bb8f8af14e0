"""Typed entity graphs: robot nodes plus landmark nodes (obstacles), built for B envs at once."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch
from torch import Tensor

from swarmgnn.core.env import Observation
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.graphs.build import TOPOLOGIES
from swarmgnn.graphs.features import EDGE_DIM, edge_features, source_typed
from swarmgnn.graphs.knn import knn_edges
from swarmgnn.graphs.pairs import full_pairs, radius_pairs
from swarmgnn.graphs.radius import radius_edges_with_stats, use_dense, warn_dropped


@dataclass
class EntityGraphBuilder:
    """Builds a `GraphBatch` from an observation with robots and (optionally) landmarks.

    The observation holds `agent_x [B, N, Fa]`, `agent_pos [B, N, 2]` and, where the task
    has landmarks, `landmark_x [B, L, Fl]`, `landmark_pos [B, L, 2]`, and optionally
    `landmark_visible [B, L]` (bool): a hidden landmark keeps its node but sends no edges (task
    allocation's closed tasks).

    Node features are `[agent features | landmark features | is_robot, is_landmark]`
    (zeros in the block a node does not have), plus the robot's index when
    `agent_id_feature` is set. Edges: robot -> robot (all pairs for `full`, pairs within
    `comm_range` for `radius`, each robot's `k` nearest robots for `knn`) and landmark -> robot
    (all, or within `landmark_range`). Edge features: source position minus target position,
    and distance; with `typed_edges`, those followed by their product with every feature of
    the source node (`features.source_typed`: `3 + 3 F` per edge).

    Radius edges come from `radius.radius_edges` (dense for small teams, the cell list for
    large ones). Ranged landmark -> robot edges are dense (B x N x L distances) while B N L is
    small, as in the swarm tasks; beyond that they come from one cell list over robots and
    landmarks together, keeping only the landmark -> robot pairs, so the cost grows with
    N + L + (pairs within `landmark_range`) instead of N x L.

    Args:
        agent_dim: Fa. landmark_dim: Fl (0 when the task has no landmarks).
        topology: "full", "radius" or "knn".
        comm_range: robot-robot communication range for "radius".
        k: neighbours per robot for "knn" (clipped to N - 1).
        max_neighbours: optional cap for "radius": each robot keeps its nearest robots and a
            `UserWarning` says how many edges were dropped.
        landmark_range: sensing range of landmarks; None means every robot sees every landmark.
        agent_id_feature: append the robot's index to its features (breaks permutation invariance).
        typed_edges: add the edge features' product with the source's node features.
    """

    agent_dim: int
    landmark_dim: int = 0
    topology: str = "full"
    comm_range: float = 0.5
    landmark_range: float | None = None
    agent_id_feature: bool = False
    k: int = 4
    max_neighbours: int | None = None
    typed_edges: bool = False

    def __post_init__(self) -> None:
        if self.topology not in TOPOLOGIES:
            raise ConfigError("task.topology", f"unknown topology {self.topology!r}; allowed: {', '.join(TOPOLOGIES)}")
        if not self.comm_range > 0:
            raise ConfigError("task.comm_range", f"must be > 0, got {self.comm_range}")
        if not isinstance(self.k, int) or self.k < 1:
            raise ConfigError("task.k", f"must be an integer >= 1, got {self.k!r}")
        if self.max_neighbours is not None and self.max_neighbours < 1:
            raise ConfigError("task.max_neighbours", f"must be >= 1 or None, got {self.max_neighbours}")
        if self.landmark_range is not None and not self.landmark_range > 0:
            raise ConfigError("task.landmark_range", f"must be > 0 or None, got {self.landmark_range}")

    @property
    def node_dim(self) -> int:
        return self.agent_dim + self.landmark_dim + 2 + int(self.agent_id_feature)

    @property
    def edge_dim(self) -> int:
        return EDGE_DIM * (1 + self.node_dim) if self.typed_edges else EDGE_DIM

    def __call__(self, obs: Observation) -> GraphBatch:
        agent_x, agent_pos = obs["agent_x"], obs["agent_pos"]
        b, n, _ = agent_x.shape
        device = agent_x.device
        landmark_x = obs.get("landmark_x", agent_x.new_zeros(b, 0, self.landmark_dim))
        landmark_pos = obs.get("landmark_pos", agent_pos.new_zeros(b, 0, 2))
        n_landmarks = landmark_x.shape[1]
        nodes_per_env = n + n_landmarks

        # One preallocated block per node kind instead of concatenating zero blocks.
        fa, fl = self.agent_dim, self.landmark_dim
        x = agent_x.new_zeros(b, nodes_per_env, self.node_dim)
        x[:, :n, :fa] = agent_x
        x[:, :n, fa + fl] = 1.0
        if n_landmarks:
            x[:, n:, fa : fa + fl] = landmark_x
            x[:, n:, fa + fl + 1] = 1.0
        if self.agent_id_feature:
            x[:, :n, fa + fl + 2] = torch.arange(n, device=device, dtype=agent_x.dtype)
        pos = torch.cat([agent_pos, landmark_pos], dim=1) if n_landmarks else agent_pos

        complete_team = None
        if self.topology == "full" and (self.landmark_range is None or n_landmarks == 0):
            edge_index, batch, node_type, agent_index = _fixed_layout(b, n, n_landmarks, str(device))
            complete_team = n if n_landmarks == 0 else None
        else:
            edge_index = self._edges_by_distance(agent_pos, landmark_pos, nodes_per_env)
            _, batch, node_type, agent_index = _fixed_layout(b, n, n_landmarks, str(device), with_full_edges=False)
        visible = obs.get("landmark_visible")
        if visible is not None and n_landmarks and not bool(visible.all()):
            edge_index = _drop_hidden_landmarks(edge_index, visible, n, nodes_per_env)
            complete_team = None
        flat_pos = pos.reshape(b * nodes_per_env, 2)
        flat_x = x.reshape(b * nodes_per_env, -1)
        edge_attr = edge_features(flat_pos, edge_index)
        if self.typed_edges:
            edge_attr = source_typed(edge_attr, flat_x, edge_index)
        return GraphBatch(
            x=flat_x,
            edge_index=edge_index,
            edge_attr=edge_attr,
            pos=flat_pos,
            batch=batch,
            node_type=node_type,
            agent_index=agent_index,
            complete_team=complete_team,
            agent_image=obs.get("agent_image"),
        )

    def _edges_by_distance(self, agent_pos: Tensor, landmark_pos: Tensor, nodes_per_env: int) -> Tensor:
        """`[2, E]` global edge ids for the radius topology and/or ranged landmarks."""
        b, n, _ = agent_pos.shape
        n_landmarks = landmark_pos.shape[1]
        device = agent_pos.device
        if self.topology == "full":
            env, src, dst = full_pairs(b, n, n, exclude_diagonal=True, device=device)
        else:
            if self.topology == "radius":
                robot_edges, dropped = radius_edges_with_stats(
                    agent_pos, self.comm_range, max_neighbours=self.max_neighbours
                )
                if dropped:
                    warn_dropped(dropped, self.max_neighbours, stacklevel=3)
            else:
                robot_edges = knn_edges(agent_pos, self.k)
            env = torch.div(robot_edges[1], n, rounding_mode="floor")
            src, dst = robot_edges[0] - env * n, robot_edges[1] - env * n
        if n_landmarks:
            if self.landmark_range is None:
                l_env, l_src, l_dst = full_pairs(b, n_landmarks, n, exclude_diagonal=False, device=device)
            else:
                l_env, l_src, l_dst = _sensing_pairs(landmark_pos, agent_pos, self.landmark_range)
            env = torch.cat([env, l_env])
            src = torch.cat([src, l_src + n])  # landmarks sit after the robots of their env
            dst = torch.cat([dst, l_dst])
        offset = env * nodes_per_env
        return torch.stack([src + offset, dst + offset])


def _drop_hidden_landmarks(edge_index: Tensor, visible: Tensor, n: int, nodes_per_env: int) -> Tensor:
    """`edge_index [2, E]` without the edges whose source is a landmark hidden by `visible [B, L]`
    (landmark l of environment b is node b * nodes_per_env + n + l)."""
    src = edge_index[0]
    env = torch.div(src, nodes_per_env, rounding_mode="floor")
    local = src - env * nodes_per_env
    from_landmark = local >= n
    keep = ~from_landmark
    keep[from_landmark] = visible[env[from_landmark], local[from_landmark] - n]
    return edge_index[:, keep]


def _sensing_pairs(landmark_pos: Tensor, agent_pos: Tensor, sensing_range: float) -> tuple[Tensor, Tensor, Tensor]:
    """(env, landmark, robot) local ids of the landmark -> robot pairs within `sensing_range`.

    Dense B x L x N distances while that is small; otherwise one cell list over robots and
    landmarks together (N + L nodes per environment), keeping the landmark -> robot edges."""
    b, n, _ = agent_pos.shape
    n_landmarks = landmark_pos.shape[1]
    if use_dense(b, max(n, n_landmarks)):
        return radius_pairs(landmark_pos, agent_pos, sensing_range, exclude_diagonal=False)
    per_env = n + n_landmarks
    both = torch.cat([agent_pos, landmark_pos], dim=1)
    edges, _ = radius_edges_with_stats(both, sensing_range, method="cells")
    env = torch.div(edges[1], per_env, rounding_mode="floor")
    src, dst = edges[0] - env * per_env, edges[1] - env * per_env
    keep = (src >= n) & (dst < n)
    return env[keep], src[keep] - n, dst[keep]


@lru_cache(maxsize=32)
def _fixed_layout(
    b: int, n: int, n_landmarks: int, device: str, with_full_edges: bool = True
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """What depends only on the sizes: full-topology edges (robot <-> robot, landmark ->
    robot), `batch [V]`, `node_type [V]`, `agent_index [B, N]`. Cached: the swarm tasks
    build graphs of the same sizes every step."""
    nodes_per_env = n + n_landmarks
    edge_index = torch.empty(2, 0, dtype=torch.long, device=device)
    if with_full_edges:
        env, src, dst = full_pairs(b, n, n, exclude_diagonal=True, device=torch.device(device))
        if n_landmarks:
            l_env, l_src, l_dst = full_pairs(b, n_landmarks, n, exclude_diagonal=False, device=torch.device(device))
            env, src, dst = torch.cat([env, l_env]), torch.cat([src, l_src + n]), torch.cat([dst, l_dst])
        edge_index = torch.stack([src + env * nodes_per_env, dst + env * nodes_per_env])
    batch = torch.arange(b, device=device).repeat_interleave(nodes_per_env)
    node_type = torch.cat(
        [torch.zeros(n, dtype=torch.long, device=device), torch.ones(n_landmarks, dtype=torch.long, device=device)]
    ).repeat(b)
    agent_index = torch.arange(b, device=device).unsqueeze(1) * nodes_per_env + torch.arange(n, device=device)
    return edge_index, batch, node_type, agent_index
