"""The batched graph builder equals a per-environment brute-force reference."""

import pytest
import torch

from swarmgnn.graphs import EntityGraphBuilder


def _brute_force(obs, topology, comm_range, landmark_range):
    """Edge set {(env, src, dst)} with a Python loop per environment and pair."""
    edges = set()
    agent_pos, landmark_pos = obs["agent_pos"], obs.get("landmark_pos")
    b, n, _ = agent_pos.shape
    n_l = 0 if landmark_pos is None else landmark_pos.shape[1]
    for e in range(b):
        for i in range(n):
            for j in range(n):
                if i != j and (topology == "full" or (agent_pos[e, i] - agent_pos[e, j]).norm() <= comm_range):
                    edges.add((e, i, j))
            for k in range(n_l):
                if landmark_range is None or (landmark_pos[e, k] - agent_pos[e, i]).norm() <= landmark_range:
                    edges.add((e, n + k, i))
    return edges


@pytest.mark.parametrize("topology", ["full", "radius"])
@pytest.mark.parametrize("landmarks", [0, 2])
def test_batched_graph_matches_brute_force(topology, landmarks):
    g = torch.Generator().manual_seed(1)
    b, n = 6, 7
    obs = {"agent_x": torch.randn(b, n, 4, generator=g), "agent_pos": torch.rand(b, n, 2, generator=g)}
    if landmarks:
        obs["landmark_x"] = torch.randn(b, landmarks, 3, generator=g)
        obs["landmark_pos"] = torch.rand(b, landmarks, 2, generator=g)
    landmark_range = 0.6 if topology == "radius" else None
    builder = EntityGraphBuilder(
        4, 3 if landmarks else 0, topology=topology, comm_range=0.5, landmark_range=landmark_range
    )
    graph = builder(obs)
    per_env = n + landmarks
    got = {
        (int(s) // per_env, int(s) % per_env, int(d) % per_env)
        for s, d in graph.edge_index.t().tolist()
        if int(s) // per_env == int(d) // per_env
    }
    assert len(got) == graph.num_edges  # no duplicates and no cross-environment edges
    assert got == _brute_force(obs, topology, 0.5, landmark_range)
    # Edge features: source minus target position, and distance.
    pos = graph.pos
    rel = pos[graph.edge_index[0]] - pos[graph.edge_index[1]]
    assert torch.allclose(graph.edge_attr[:, :2], rel)
    assert torch.allclose(graph.edge_attr[:, 2], rel.norm(dim=-1))
    # Robots first in every environment, then landmarks; features in their blocks.
    assert graph.agent_index.shape == (b, n)
    assert torch.equal(graph.x[graph.agent_index.flatten(), :4], obs["agent_x"].reshape(-1, 4))
    assert graph.x.shape == (b * per_env, builder.node_dim)
    assert int((graph.node_type == 1).sum()) == b * landmarks


def test_radius_boundary_is_inclusive_and_lonely_robot_has_no_edges():
    obs = {"agent_x": torch.zeros(1, 3, 1), "agent_pos": torch.tensor([[[0.0, 0.0], [0.5, 0.0], [5.0, 5.0]]])}
    graph = EntityGraphBuilder(1, topology="radius", comm_range=0.5)(obs)
    assert sorted(map(tuple, graph.edge_index.t().tolist())) == [(0, 1), (1, 0)]


def test_agent_id_feature_is_optional():
    obs = {"agent_x": torch.zeros(2, 3, 1), "agent_pos": torch.rand(2, 3, 2)}
    graph = EntityGraphBuilder(1, agent_id_feature=True)(obs)
    assert graph.x[:, -1].tolist() == [0, 1, 2, 0, 1, 2]


def test_vmas_task_takes_the_knn_topology_from_its_options():
    from swarmgnn.envs import make_task

    env = make_task("go_to_position", num_envs=3, n_agents=6, topology="knn", knn_k=2)
    graph = env.graph_builder(env.reset(seed=0))
    robot_edges = graph.edge_index[:, graph.node_type[graph.edge_index[0]] == 0]
    assert robot_edges.shape[1] == 3 * 6 * 2  # every robot hears exactly its 2 nearest robots


def test_typed_edges_hold_the_offset_times_each_source_feature():
    g = torch.Generator().manual_seed(3)
    b, n, n_l = 2, 3, 4
    obs = {
        "agent_x": torch.randn(b, n, 4, generator=g),
        "agent_pos": torch.rand(b, n, 2, generator=g),
        "landmark_x": torch.randn(b, n_l, 5, generator=g),
        "landmark_pos": torch.rand(b, n_l, 2, generator=g),
    }
    plain = EntityGraphBuilder(4, 5)(obs)
    builder = EntityGraphBuilder(4, 5, typed_edges=True)
    typed = builder(obs)
    f = builder.node_dim
    assert builder.edge_dim == 3 * (1 + f) == typed.edge_attr.shape[1]
    assert torch.equal(typed.edge_index, plain.edge_index)
    assert torch.equal(typed.edge_attr[:, :3], plain.edge_attr)
    for e in range(typed.num_edges):  # by hand: block d holds edge feature d times every source feature
        src = int(typed.edge_index[0, e])
        for d in range(3):
            block = typed.edge_attr[e, 3 + d * f : 3 + (d + 1) * f]
            assert torch.allclose(block, plain.edge_attr[e, d] * typed.x[src])
    # A landmark's block of flags separates it from a robot: a robot source has zeros where the
    # landmark features sit, so the products of kinds that are absent vanish.
    robot_edge = int((typed.edge_index[0] % (n + n_l) < n).nonzero()[0])
    assert torch.count_nonzero(typed.edge_attr[robot_edge, 3 + 4 : 3 + 9]) == 0


def test_typed_edges_is_refused_where_the_graph_is_not_an_entity_graph():
    from swarmgnn.core.errors import ConfigError
    from swarmgnn.experiment.config import config_from_dict

    for task in ("coverage", "data_distribution", "point_flocking"):
        with pytest.raises(ConfigError, match="typed_edges"):
            config_from_dict({"task": {"name": task, "typed_edges": True}})
