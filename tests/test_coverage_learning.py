"""Coverage learns: a GN-Linear policy cloned from the greedy expert on windows of the real map covers
far more than random and most of what greedy does, on fresh episodes."""

from __future__ import annotations

import pytest
import torch

from swarmgnn.algos.dataset import record_expert
from swarmgnn.algos.imitation import BC, BCConfig
from swarmgnn.envs.registry import make_task
from swarmgnn.experiment.evaluate import expert_policy, run_episodes
from swarmgnn.experts import EXPERTS
from swarmgnn.models.actor_critic import build_actor_critic


@pytest.mark.slow
def test_bc_of_greedy_covers_most_of_what_greedy_does() -> None:
    torch.manual_seed(0)
    env = make_task("coverage", num_envs=16, max_steps=30, seed=0, windows=64, horizon=5)
    dataset = record_expert(env, EXPERTS.get("coverage_greedy")(env.action_space, 0), transitions=1600, seed=1)
    graph = env.graph_builder(env.reset(seed=0))
    net = build_actor_critic(
        env.action_space,
        graph.x.shape[1],
        env.graph_builder.edge_dim,
        {"actor": {"backbone": "graphnet", "core": "linear", "steps": 5}, "critic": "shared", "head": {"hidden": [16]}},
    )
    bc = BC(env, net, BCConfig(batch_size=32, lr=3e-3, updates_per_step=20), dataset=dataset)
    bc.start(2)
    for _ in range(20):
        bc.iterate()

    def mean_return(policy) -> float:
        evaluation = make_task("coverage", num_envs=32, max_steps=30, seed=5, windows=64, horizon=5)
        return sum(run_episodes(evaluation, policy, seed=123)["episode_return"]) / 32

    cloned = mean_return(lambda obs, e: net.act(e.graph_builder(obs), deterministic=True))
    greedy = mean_return(expert_policy("coverage_greedy", 0))
    random = mean_return(expert_policy("random", 0))
    assert cloned > 2.5 * random, (cloned, random)
    assert cloned > 0.8 * greedy, (cloned, greedy)


def test_bc_on_coverage_learns_from_several_team_sizes_at_once() -> None:
    """Windows of 2- and 6-robot teams in one BC run on a 4-robot task: a minibatch of each size trains."""

    def task(n: int):
        return make_task("coverage", num_envs=4, n_agents=n, max_steps=10, seed=n, windows=8, horizon=3)

    datasets = []
    for n in (2, 6):
        env = task(n)
        datasets.append(record_expert(env, EXPERTS.get("coverage_greedy")(env.action_space, 0), transitions=40, seed=n))
    env = task(4)
    net = build_actor_critic(
        env.action_space,
        env.graph_builder.node_dim,
        env.graph_builder.edge_dim,
        {"actor": {"backbone": "graphnet", "core": "linear", "steps": 3}, "critic": "shared", "head": {"hidden": [16]}},
    )
    bc = BC(env, net, BCConfig(batch_size=8, updates_per_step=1), dataset=datasets)
    assert bc.buffer.team_sizes == [2, 6]
    bc.start(0)
    before = [p.detach().clone() for p in net.parameters()]
    seen = set()
    for _ in range(12):
        obs, actions = bc.buffer.sample(8, bc.generator)
        seen.add(actions.shape[1])
        bc.iterate()
    assert seen == {2, 6}
    assert any(not torch.equal(a, b.detach()) for a, b in zip(before, net.parameters(), strict=True))
