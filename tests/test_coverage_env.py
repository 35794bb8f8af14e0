"""The coverage env: episode starts, moves, rewards, metrics, the observation graph, exploration."""

from __future__ import annotations

import pytest
import torch

from swarmgnn.envs.coverage.graph import CANDIDATES, ROBOT, WAYPOINT
from swarmgnn.envs.registry import make_task
from swarmgnn.models.heads import candidate_table


def lattice_env(**options):
    settings = {"map": "lattice", "map_size": (6, 7), "window": 1.0, "perimeter": None, "cell_size": 2.0}
    settings.update(options)
    common = {k: settings.pop(k) for k in ("num_envs", "n_agents", "max_steps") if k in settings}
    return make_task("coverage", **{"num_envs": 3, "n_agents": 2, **common, **settings})


def put(env, robot_node, unvisited):
    """Place the robots and the points of interest of every environment by hand."""
    env.robot_node = torch.as_tensor(robot_node).expand(env.num_envs, -1).clone()
    mask = torch.zeros_like(env.unvisited)
    mask[:, list(unvisited)] = True
    env.unvisited = mask.clone()
    env.poi = mask.clone()
    env._steps.zero_()
    env._return.zero_()
    env._redundant.zero_()


def test_episode_start_matches_the_original():
    env = make_task("coverage", num_envs=64, seed=3)
    env.reset()
    valid = env.pool.valid[env.window]
    sizes = valid.sum(1)
    assert int(sizes.min()) >= 200
    nodes = env.robot_node
    assert (nodes.sort(1).values.diff(dim=1) > 0).all(), "robots start on distinct nodes"
    # About half of the waypoints are points of interest (those under a robot are visited).
    points = env.poi.sum(1) + env.n_agents
    assert ((points - (0.5 * sizes).floor()).abs() <= env.n_agents).all()
    assert not (env.unvisited & ~valid).any()
    assert not env.unvisited.gather(1, nodes).any()
    # The starts lie close together: within a few hops (rings holding 5 * N = 20 nodes).
    spread = (env.state()["pos"] - env.state()["pos"][:, :1]).norm(dim=-1).amax(1)
    assert float(spread.max()) <= 6 * env.pool.cell_size * 1.5


def test_moves_rewards_and_redundant_visits():
    env = lattice_env(num_envs=1, max_steps=10)
    env.reset()
    # Row-major 6 x 7 lattice: node = 7 * row + col. Robot 0 on 8 (1, 1), robot 1 on 10 (1, 3).
    put(env, [8, 10], unvisited=[9, 15, 3])
    cand = env.state()["candidate_nodes"][0]
    assert cand[0].tolist() == [8, 1, 15, 7, 9]  # stay, up, down, left, right
    right, down = 4, 2
    result = env.step(torch.tensor([[right, 0]]))  # robot 0 onto 9: a new point
    assert result.reward.tolist() == [[1.0, 1.0]]
    assert env.robot_node.tolist() == [[9, 10]]
    result = env.step(torch.tensor([[3, 0]]))  # robot 0 back to 8 (not a point), robot 1 stays
    assert result.reward.tolist() == [[0.0, 0.0]]
    env.step(torch.tensor([[4, 0]]))  # onto 9 again: a redundant visit
    assert float(env._redundant[0]) == 1.0
    env.step(torch.tensor([[down, 1]]))  # robot 0 to 16, robot 1 up onto 3
    assert env.robot_node.tolist() == [[16, 3]]
    result = env.step(torch.tensor([[3, 0]]))  # robot 0 left onto 15: the last point
    assert result.terminated.tolist() == [True]
    assert result.info["episode_return"].tolist() == [3.0]
    assert result.info["metric/coverage"].tolist() == [1.0]
    assert result.info["metric/steps_to_full_coverage"].tolist() == [5.0]
    assert result.info["metric/redundant_visits"].tolist() == [1.0]


def test_a_slot_past_the_candidates_stays():
    env = lattice_env(num_envs=1)
    env.reset()
    put(env, [0, 20], unvisited=[1])
    # Node 0 is a corner: stay, down, right; slot 4 is past its candidates.
    assert (env.state()["candidate_nodes"][0, 0] >= 0).sum() == 3
    env.step(torch.tensor([[4, 0]]))
    assert env.robot_node[0, 0] == 0


def test_the_observation_graph_is_local():
    env = make_task("coverage", num_envs=8, seed=1)
    obs = env.reset()
    graph = env.graph_builder(obs)
    b, n = env.num_envs, env.n_agents
    sizes = env.pool.sizes[env.window]
    assert graph.num_nodes == int(sizes.sum()) + b * n  # no padding
    src, dst = graph.edge_index
    way = graph.node_type == WAYPOINT
    both_way = way[src] & way[dst]
    lengths = (graph.pos[src] - graph.pos[dst]).norm(dim=-1)
    assert torch.allclose(lengths[both_way], torch.full_like(lengths[both_way], env.pool.cell_size))
    assert torch.allclose(graph.edge_attr[both_way, 0], torch.ones(int(both_way.sum())))
    assert (graph.batch[src] == graph.batch[dst]).all()
    robot_edges = ~both_way
    # A robot's edges reach only its own node and that node's neighbours.
    assert float(lengths[robot_edges].max()) <= env.pool.cell_size + 1e-5
    assert (graph.node_type[graph.agent_index] == ROBOT).all()
    table = candidate_table(graph, CANDIDATES)
    state = env.state()
    assert ((table >= 0).sum(-1) == (state["candidate_nodes"] >= 0).sum(-1)).all()
    # Candidate slot k of the head is the env's slot k: same target position.
    first = table[..., 1]
    target_pos = graph.pos[graph.edge_index[0, first]]
    node = state["candidate_nodes"][..., 1]
    assert torch.allclose(target_pos, state["node_pos"].gather(1, node.unsqueeze(-1).expand(-1, -1, 2)))
    assert graph.x[graph.agent_index.reshape(-1), 0].eq(1).all()


def test_get_state_set_state_replays_exactly():
    env = make_task("coverage", num_envs=16, seed=5, max_steps=12)
    env.reset()
    gen = torch.Generator().manual_seed(0)
    actions = [torch.randint(0, CANDIDATES, (16, 4), generator=gen) for _ in range(30)]
    for a in actions[:7]:
        env.step(a)
    saved = env.get_state()
    first = [env.step(a) for a in actions[7:]]
    other = make_task("coverage", num_envs=16, seed=99, max_steps=12)
    other.set_state(saved)
    again = [other.step(a) for a in actions[7:]]
    for x, y in zip(first, again, strict=True):
        assert torch.equal(x.reward, y.reward) and torch.equal(x.done, y.done)
        for key in x.obs:
            assert torch.equal(x.obs[key], y.obs[key])


def test_exploration_hides_unseen_waypoints():
    env = lattice_env(num_envs=1, n_agents=1, exploration=True, sense_range=2.0, map_size=(10, 10))
    obs = env.reset()
    known = obs["known"][0]
    assert 1 <= int(known.sum()) <= 5  # the robot's node and its neighbours (2 m = one cell)
    graph = env.graph_builder(obs)
    assert graph.num_nodes == int(known.sum()) + 1
    assert graph.x.shape[1] == 5
    frontier = graph.x[graph.node_type == WAYPOINT, 3]
    assert frontier.sum() >= 1
    before = int(known.sum())
    for _ in range(4):
        cand = env.state()["candidate_nodes"]
        obs = env.step(torch.ones_like(cand[..., 0])).obs  # keep taking the first motion edge
    assert int(obs["known"][0].sum()) > before


def test_bad_options_are_refused():
    from swarmgnn.core.errors import ConfigError

    with pytest.raises(ConfigError, match="sense_range"):
        lattice_env(exploration=True, sense_range=1.0)
    with pytest.raises(ConfigError, match="n_agents"):
        lattice_env(n_agents=100)
    with pytest.raises(ConfigError, match="task.topology: does not apply"):
        make_task("coverage", topology="radius")
