"""The conflict rule of robots moving on a waypoint graph, vectorized over environments and robots.

The rule (the original coverage env's): robots whose target is their own node stay and keep it;
then, in robot index order, a robot moves to its target unless that node is already taken (by a
robot that stays, by an earlier robot that moved there, or by an earlier robot that could not move
and so stays where it is); a robot whose target is taken stays. Two robots can end on one node (a
robot that had to stay on a node another robot moved into), as in the original.
"""

from __future__ import annotations

import torch
from torch import Tensor


def resolve_claims(current: Tensor, target: Tensor, num_nodes: int) -> Tensor:
    """The robots' nodes after one step of the rule.

    Args:
        current: `[B, N]` int64 node of each robot (local ids in `[0, num_nodes)`).
        target: `[B, N]` int64 node each robot wants (its own node to stay).
        num_nodes: M, node ids per environment.
    Returns:
        `[B, N]` int64 nodes after the step.

    Robot i's decision depends only on robots j < i, so the map from a guess of who moves to the
    decisions it implies has one fixed point, the sequential answer; iterating it from any guess
    reaches that point within N + 1 rounds (typically 2-3: chains of blocked robots are short).
    """
    b, n = current.shape
    device = current.device
    base = torch.arange(b, device=device).unsqueeze(1) * num_nodes
    key_target = (base + target).reshape(-1)
    key_current = (base + current).reshape(-1)
    order = torch.arange(n, device=device).repeat(b)
    stays = (target == current).reshape(-1)
    kept = torch.zeros(b * num_nodes, dtype=torch.bool, device=device)
    kept[key_current[stays]] = True
    free = ~stays & ~kept[key_target]  # movers whose target no staying robot holds
    moves = free.clone()
    none = torch.full((b * num_nodes,), n, dtype=torch.long, device=device)
    for _ in range(n + 1):
        first_mover = none.scatter_reduce(0, key_target[moves], order[moves], reduce="amin")
        blocked = ~stays & ~moves
        first_blocked = none.scatter_reduce(0, key_current[blocked], order[blocked], reduce="amin")
        decided = free & (first_mover[key_target] >= order) & (first_blocked[key_target] >= order)
        if torch.equal(decided, moves):
            break
        moves = decided
    return torch.where(moves.view(b, n), target, current)


def resolve_claims_loop(current: list[int], target: list[int]) -> list[int]:
    """The same rule for one environment, robot by robot (the reference the tests compare with)."""
    n = len(current)
    taken: list[int | None] = [None] * n
    for i in range(n):
        if target[i] == current[i]:
            taken[i] = current[i]
    for i in range(n):
        if taken[i] is None:
            taken[i] = target[i] if target[i] not in taken else current[i]
    return [int(t) for t in taken]  # type: ignore[arg-type]
