"""Data distribution learns: a GN-MLP communication policy cloned from MST on 8 robots speaks about as
often as MST, keeps the team's information far fresher than silence and than chattering at random, and
runs zero-shot on a team twice as large."""

from __future__ import annotations

import torch

from swarmgnn.algos.dataset import record_expert
from swarmgnn.algos.imitation import BC, BCConfig
from swarmgnn.envs.registry import make_task
from swarmgnn.experiment.evaluate import expert_policy, run_episodes, trained_policy
from swarmgnn.experts import MSTExpert
from swarmgnn.models.actor_critic import build_actor_critic

STEPS = 40


def _env(n: int, b: int, seed: int):
    return make_task("data_distribution", n_agents=n, num_envs=b, max_steps=STEPS, seed=seed)


def _mean(values: list[float]) -> float:
    return sum(values) / len(values)


def test_bc_of_mst_speaks_like_mst_and_beats_silence_and_chatter() -> None:
    torch.manual_seed(0)
    env = _env(8, 8, seed=0)
    expert = MSTExpert(env.action_space, p=0.2, seed=0)
    dataset = record_expert(env, expert, transitions=8 * STEPS * 2, seed=1)
    net = build_actor_critic(
        env.action_space,
        env.graph_builder.node_dim,
        env.graph_builder.edge_dim,
        {
            "actor": {"backbone": "graphnet", "latent": 16, "mlp_layers": 2, "steps": 2, "out_dim": 16},
            "critic": "shared",
            "critic_mode": "mappo_team",
            "head": {"hidden": [16]},
        },
    )
    bc = BC(env, net, BCConfig(batch_size=16, lr=3e-3, updates_per_step=8), dataset=dataset)
    bc.start(2)
    for _ in range(30):
        bc.iterate()
    net.eval()

    def run(policy, n: int = 8) -> dict[str, list[float]]:
        return run_episodes(_env(n, 16, seed=7), policy, seed=123)

    cloned = run(trained_policy(net))
    mst = run(lambda obs, e: MSTExpert(e.action_space, p=0.2, seed=3).act(e.state()))
    idle = run(expert_policy("idle", 0))
    chatter = run(lambda obs, e: torch.randint(1, e.n_agents, (e.num_envs, e.n_agents)))  # always addressing
    runs = {"cloned": cloned, "mst": mst, "idle": idle, "chatter": chatter}
    aoi = {name: _mean(values["metric/aoi"]) for name, values in runs.items()}
    speak = _mean(cloned["metric/transmissions"])
    assert 0.5 * 0.2 < speak < 2.0 * 0.2, speak  # MST's robots (all but the root) speak with p = 0.2
    assert aoi["cloned"] < 0.5 * aoi["idle"], aoi
    assert aoi["cloned"] < 0.8 * aoi["chatter"], aoi
    assert aoi["cloned"] < 1.5 * aoi["mst"], aoi
    larger = run(trained_policy(net), n=16)  # the same weights on a team of 16: candidates grow with N
    assert _mean(larger["metric/aoi"]) < 0.8 * _mean(run(expert_policy("idle", 0), n=16)["metric/aoi"])
