"""The conflict rule of robots on a waypoint graph: vectorized against a plain loop of the rule."""

from __future__ import annotations

import torch

from swarmgnn.envs.coverage.claims import resolve_claims, resolve_claims_loop


def test_stayers_keep_their_nodes_and_earlier_robots_claim_first():
    # robot 0 stays on 3; robot 1 wants 3 (taken: stays on 1); robot 2 wants 1, which robot 1
    # now keeps (stays on 2); robot 3 wants 5, robot 4 wants 5 too (robot 3 was first).
    current = torch.tensor([[3, 1, 2, 4, 6]])
    target = torch.tensor([[3, 3, 1, 5, 5]])
    out = resolve_claims(current, target, num_nodes=8)
    assert out.tolist() == [[3, 1, 2, 5, 6]]
    assert out.tolist()[0] == resolve_claims_loop(current[0].tolist(), target[0].tolist())


def test_an_earlier_mover_can_share_a_node_with_a_blocked_robot():
    # robot 0 moves into robot 1's node 2; robot 1 wants 0 (robot 2 stays there), so it stays
    # on 2: both end on node 2, as in the original env.
    current = torch.tensor([[1, 2, 0]])
    target = torch.tensor([[2, 0, 0]])
    assert resolve_claims(current, target, 4).tolist() == [[2, 2, 0]]
    assert resolve_claims_loop([1, 2, 0], [2, 0, 0]) == [2, 2, 0]


def test_random_cases_match_the_loop():
    gen = torch.Generator().manual_seed(0)
    for n, m in [(2, 3), (4, 6), (8, 10), (16, 20), (30, 32)]:
        b = 300
        current = torch.randint(0, m, (b, n), generator=gen)
        # Targets near the current nodes, many of them equal to others' nodes or targets.
        target = torch.where(torch.rand(b, n, generator=gen) < 0.3, current, torch.randint(0, m, (b, n), generator=gen))
        out = resolve_claims(current, target, m)
        for row in range(b):
            assert out[row].tolist() == resolve_claims_loop(current[row].tolist(), target[row].tolist()), row
