"""Experts of the coverage task (robots on a waypoint graph visit points of interest): shared helpers,
the greedy expert and the random baseline over candidate slots.

They read the coverage env's `state()`, padded per environment with local node ids 0..M-1:
`node_pos [B, M, 2]`, `node_valid [B, M]` (False: padding), `neighbors [B, M, 4]` (local ids of each
node's motion-edge neighbours, -1 padded; undirected), `robot_node [B, N]`, `unvisited [B, M]`,
`known [B, M]` (discovered nodes), `candidate_nodes [B, N, C]` (-1 padded; slot 0 is the robot's own
node, then its neighbours), `step [B]`, `steps_left [B]`, `horizon [B]` (planning horizon K in hops,
-1: unlimited) and `plan_targets [B]` (0: plan over known unvisited nodes, 1: over all unvisited nodes).
An expert's action is, per robot, a slot index into `candidate_nodes` (`[B, N]` int64, 0 = stay).
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace
from swarmgnn.graphs.hops import UNREACHED, multi_source_hops


def slot_toward(state: dict[str, Tensor], next_node: Tensor) -> Tensor:
    """The candidate slot `[B, N]` (int64) of each robot whose candidate node is `next_node [B, N]`;
    0 (stay) where no candidate is that node (e.g. `next_node` -1)."""
    candidates = state["candidate_nodes"]  # [B, N, C]
    match = (candidates == next_node.unsqueeze(-1)) & (candidates >= 0)
    return torch.where(match.any(dim=-1), match.long().argmax(dim=-1), torch.zeros_like(next_node))


def target_mask(state: dict[str, Tensor]) -> Tensor:
    """The nodes to visit `[B, M]` (bool): unvisited and known ones, or every unvisited one where
    `plan_targets` is 1."""
    omniscient = (state["plan_targets"] == 1).unsqueeze(-1)
    return state["unvisited"] & state["node_valid"] & (state["known"] | omniscient)


def random_slots(candidate_nodes: Tensor, generator: torch.Generator) -> Tensor:
    """A uniformly random valid candidate slot `[B, N]` per robot (`candidate_nodes [B, N, C]`, -1 padded).

    The uniform numbers are drawn on the CPU from `generator` (one per robot, every call) and then
    moved to the candidates' device, so the draws do not depend on the device.
    """
    b, n, _ = candidate_nodes.shape
    valid = candidate_nodes >= 0
    count = valid.sum(dim=-1)  # [B, N]
    u = torch.rand((b, n), generator=generator).to(candidate_nodes.device)
    pick = (u * count).long().clamp_max((count - 1).clamp_min(0))  # which valid slot, 0..count-1
    chosen = valid & (valid.long().cumsum(dim=-1) - 1 == pick.unsqueeze(-1))
    return chosen.long().argmax(dim=-1)


def greedy_slots(state: dict[str, Tensor], generator: torch.Generator) -> Tensor:
    """The greedy expert's slots `[B, N]`: one hop toward each robot's nearest target within `horizon`
    hops, a random valid slot where none is (see `GreedyCoverageExpert`)."""
    horizon = state["horizon"]
    max_hops = None if bool((horizon < 0).any()) else int(horizon.max())
    distance = multi_source_hops(state["neighbors"], state["node_valid"], target_mask(state), max_hops)  # [B, M]
    b, m = distance.shape
    padded = torch.cat([distance, torch.full((b, 1), UNREACHED, dtype=torch.long, device=distance.device)], dim=1)
    candidates = state["candidate_nodes"]  # [B, N, C]
    index = torch.where(candidates >= 0, candidates, m).reshape(b, -1)
    candidate_distance = padded.gather(1, index).view(candidates.shape)  # [B, N, C]
    toward = candidate_distance.argmin(dim=-1)  # the first slot of least distance: stay (slot 0) at distance 0
    robot_distance = distance.gather(1, state["robot_node"])  # [B, N]
    limit = torch.where(horizon < 0, UNREACHED - 1, horizon).unsqueeze(-1)  # [B, 1]
    in_reach = robot_distance <= limit
    return torch.where(in_reach, toward, random_slots(candidates, generator))


class GreedyCoverageExpert:
    """Each robot moves one hop along a shortest path toward its nearest target by hop count.

    Targets are the unvisited nodes that are known (`plan_targets` 0) or all unvisited nodes
    (`plan_targets` 1). Per environment, the distance to the nearest target `d [M]` comes from one
    multi-source BFS with the targets as sources; a robot at node v moves to the candidate of least
    `d` (a neighbour at `d[v] - 1`, the first such slot), and stays where `d[v]` is 0. A robot with
    no target within `horizon` hops (any distance where the horizon is -1) takes a uniformly random
    valid candidate slot, drawn from `generator` (seeded by `seed`).
    """

    def __init__(self, action_space: ActionSpace, seed: int = 0) -> None:
        self.action_space = action_space
        self.generator = torch.Generator().manual_seed(seed)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Candidate slots `[B, N]` (int64)."""
        return greedy_slots(state, self.generator)


class RandomCandidateExpert:
    """A uniformly random valid candidate slot per robot (its own node included), from `generator`."""

    def __init__(self, action_space: ActionSpace, seed: int = 0) -> None:
        self.action_space = action_space
        self.generator = torch.Generator().manual_seed(seed)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        """Candidate slots `[B, N]` (int64)."""
        return random_slots(state["candidate_nodes"], self.generator)


def greedy(action_space: ActionSpace, seed: int) -> GreedyCoverageExpert:
    """Factory of the registry: the greedy coverage expert."""
    return GreedyCoverageExpert(action_space, seed=seed)


def random_candidates(action_space: ActionSpace, seed: int) -> RandomCandidateExpert:
    """Factory of the registry: uniformly random candidate slots."""
    return RandomCandidateExpert(action_space, seed=seed)
