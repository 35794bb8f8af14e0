"""Point-mass flocking (CoRL'19): experts, delayed aggregation, reset, observations, DAgger."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from swarmgnn.core.errors import ConfigError
from swarmgnn.envs import make_task
from swarmgnn.envs.flocking import comm_edges
from swarmgnn.envs.flocking.features import (
    is_connected,
    local_features,
    neighbour_sums,
    neighbour_sums_torch,
    potential_gradient,
    velocity_variance,
)
from swarmgnn.envs.flocking.reset import disc_radius
from swarmgnn.experts import EXPERTS
from swarmgnn.experts.flocking import (
    CentralizedFlockingExpert,
    LocalFlockingExpert,
    consensus_all,
    dense_potential_sum,
    potential,
)
from swarmgnn.graphs import open_radius_edges, radius_edges
from swarmgnn.graphs.delayed import (
    DelayedAggregation,
    dense_delayed_step,
    incoming_mean,
    neighbour_mean,
    normalized_adjacency,
)
from swarmgnn.graphs.distance import sq_dist, squared_norm
from swarmgnn.graphs.radius import RADIUS_METHODS


def _spread_positions(b: int, n: int, seed: int) -> torch.Tensor:
    """Positions on a jittered grid (no two closer than 0.3), float64."""
    g = torch.Generator().manual_seed(seed)
    side = math.ceil(math.sqrt(n))
    grid = torch.stack(torch.meshgrid(torch.arange(side), torch.arange(side), indexing="ij"), -1).reshape(-1, 2)
    pos = grid[:n].double().expand(b, n, 2) * 0.5 + 0.1 * torch.rand(b, n, 2, generator=g, dtype=torch.float64)
    return pos


# --- experts ---------------------------------------------------------------------------------------------


def test_potential_gradient_matches_autograd() -> None:
    pos = _spread_positions(2, 9, seed=0).requires_grad_(True)
    diff = pos.unsqueeze(2) - pos.unsqueeze(1)
    iu = torch.triu_indices(9, 9, offset=1)
    r = diff[:, iu[0], iu[1]].norm(dim=-1)
    total = potential(r).sum()
    (grad,) = torch.autograd.grad(total, pos)
    torch.testing.assert_close(dense_potential_sum(pos.detach()), grad)


def test_velocity_alignment_term() -> None:
    vel = torch.randn(1, 4, 2, dtype=torch.float64)
    expected = (vel.unsqueeze(2) - vel.unsqueeze(1)).sum(2)  # sum_j (v_i - v_j)
    torch.testing.assert_close(consensus_all(vel), expected)


def test_local_expert_sees_only_neighbours() -> None:
    cluster = _spread_positions(1, 6, seed=2).float()
    far = cluster + torch.tensor([50.0, 0.0])
    pos = torch.cat([cluster, far], dim=1)
    vel = torch.randn(1, 12, 2)
    state = {"pos": pos, "vel": vel, "comm_radius": torch.tensor([5.0]), "accel_scale": torch.tensor([1e6])}
    local = LocalFlockingExpert().act(state)
    alone = {**state, "pos": cluster, "vel": vel[:, :6]}
    central_alone = CentralizedFlockingExpert().act(alone)
    torch.testing.assert_close(local[:, :6], central_alone)
    central = CentralizedFlockingExpert().act(state)
    assert not torch.allclose(central[:, :6], central_alone)


def test_expert_clips_to_action_range() -> None:
    pos = torch.tensor([[[0.0, 0.0], [0.05, 0.0], [2.0, 2.0]]])
    state = {
        "pos": pos,
        "vel": torch.zeros(1, 3, 2),
        "comm_radius": torch.ones(1),
        "accel_scale": torch.full((1,), 10.0),
    }
    actions = CentralizedFlockingExpert().act(state)
    assert actions.abs().max() <= 1.0 and actions[0, 0, 0] == -1.0  # pushed away from its close neighbour
    half = CentralizedFlockingExpert(clip=5.0).act(state)
    assert half.abs().max() == pytest.approx(0.5)


# --- delayed aggregation ----------------------------------------------------------------------------------


def test_delayed_matches_dense_reference_on_changing_graphs() -> None:
    g = torch.Generator().manual_seed(3)
    b, n, f, k = 3, 8, 2, 4
    delayed = DelayedAggregation(k, b, n, f)
    state = torch.zeros(b, n, k, f)
    for t in range(7):
        pos = 2.0 * torch.rand(b, n, 2, generator=g)  # a new graph every step
        x = torch.randn(b, n, f, generator=g)
        edges = comm_edges(pos, 0.9)
        out = delayed.step(x, edges)
        state = dense_delayed_step(state, x, normalized_adjacency(edges, b, n))
        torch.testing.assert_close(out, state.reshape(b, n, k * f))
        if t == 3:  # one environment starts a new episode
            mask = torch.tensor([False, True, False])
            x = torch.randn(b, n, f, generator=g)
            out = delayed.restart(mask, x)
            state[1] = 0.0
            state[1, :, 0] = x[1]
            torch.testing.assert_close(out, state.reshape(b, n, k * f))
    assert state[..., 1:, :].abs().sum() > 0  # the higher levels did carry something


def test_level_k_depends_only_on_robots_within_k_hops() -> None:
    g = torch.Generator().manual_seed(4)
    n, f, k = 12, 3, 4
    pos = torch.stack([torch.arange(n, dtype=torch.float32) * 0.8, torch.zeros(n)], -1).unsqueeze(0)  # a path
    edges = comm_edges(pos, 1.0)
    hops = (torch.arange(n).unsqueeze(0) - torch.arange(n).unsqueeze(1)).abs()  # hop distance on the path
    xs = torch.randn(10, 1, n, f, generator=g)
    target = 5

    def levels(inputs: torch.Tensor) -> torch.Tensor:
        agg = DelayedAggregation(k, 1, n, f)
        for x in inputs:
            out = agg.step(x, edges)
        return out.view(n, k, f)

    base = levels(xs)
    for level in range(k):
        far = hops[target] > level
        perturbed = xs.clone()
        perturbed[:, 0, far] += 10.0
        torch.testing.assert_close(levels(perturbed)[target, level], base[target, level])
        near = hops[target] == level
        perturbed = xs.clone()
        perturbed[:, 0, near] += 10.0
        assert not torch.allclose(levels(perturbed)[target, level], base[target, level])


# --- the task ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "radius"), [(100, 1.0), (200, 0.5)])
def test_reset_conditions(n: int, radius: float) -> None:
    env = make_task("point_flocking", num_envs=4, n_agents=n, seed=0, comm_range=radius, max_steps=5)
    env.reset(seed=7)
    pos, vel = env.state()["pos"], env.state()["vel"]
    dist = torch.cdist(pos, pos) + torch.eye(n) * 1e9
    assert dist.min() >= 0.1
    assert ((dist <= radius).sum(-1) >= 2).all()
    assert pos.norm(dim=-1).max() <= disc_radius(n) + 1e-5
    spread = vel - vel.mean(dim=1, keepdim=True)
    assert spread.abs().max() <= 2 * 3.0


def test_observation_matches_pairwise_loop() -> None:
    g = torch.Generator().manual_seed(5)
    pos, vel = 1.5 * torch.rand(2, 6, 2, generator=g), torch.randn(2, 6, 2, generator=g)
    obs = local_features(pos, vel, comm_edges(pos, 1.0))
    for b in range(2):
        for i in range(6):
            rows = []
            for j in range(6):
                dx, dy = (pos[b, i] - pos[b, j]).tolist()
                d2 = dx * dx + dy * dy
                if j != i and d2 <= 1.0:
                    dvx, dvy = (vel[b, i] - vel[b, j]).tolist()
                    rows.append([dvx, dx / d2**2, dx / d2, dvy, dy / d2**2, dy / d2])
            expected = torch.tensor(rows).mean(0) if rows else torch.zeros(6)
            torch.testing.assert_close(obs[b, i], expected, rtol=1e-4, atol=1e-4)


def test_connectivity_matches_scipy() -> None:
    g = torch.Generator().manual_seed(6)
    pos = 3.0 * torch.rand(6, 15, 2, generator=g)
    edges = comm_edges(pos, 0.9)
    ours = is_connected(edges, 6, 15)
    for b in range(6):
        keep = edges[1] // 15 == b
        e = edges[:, keep] % 15
        adj = coo_matrix((np.ones(e.shape[1]), (e[0].numpy(), e[1].numpy())), shape=(15, 15))
        assert bool(ours[b]) == (connected_components(adj, directed=False)[0] == 1)
    assert ours.any() or not ours.all()


def test_step_dynamics_reward_and_episode_end() -> None:
    env = make_task("point_flocking", num_envs=2, n_agents=10, seed=0, max_steps=3, levels=2)
    obs = env.reset(seed=0)
    assert obs["x"].shape == (2, 10, 12) and obs["pos"].shape == (2, 10, 2)
    pos0, vel0 = env.pos.clone(), env.vel.clone()
    action = torch.full((2, 10, 2), 0.5)
    result = env.step(action)
    torch.testing.assert_close(env.vel, vel0 + 5.0 * 0.01)
    torch.testing.assert_close(env.pos, pos0 + vel0 * 0.01 + 0.5 * 5.0 * 0.01**2)
    torch.testing.assert_close(result.reward, -velocity_variance(env.vel).unsqueeze(1).expand(2, 10))
    for _ in range(2):
        result = env.step(torch.zeros(2, 10, 2))
    assert result.truncated.all()
    assert {"episode_return", "metric/cost", "metric/connected", "metric/min_spacing"} <= set(result.info)
    torch.testing.assert_close(result.info["metric/cost"], -result.info["episode_return"])
    # the new episode's higher levels start empty
    assert result.obs["x"][..., 6:].abs().sum() == 0 and result.final_obs["x"][..., 6:].abs().sum() > 0


def test_own_reward_is_each_robots_deviation_and_averages_to_the_team_reward() -> None:
    team = make_task("point_flocking", num_envs=2, n_agents=10, seed=0, max_steps=3)
    own = make_task("point_flocking", num_envs=2, n_agents=10, seed=0, max_steps=3, reward="own")
    team.reset(seed=4), own.reset(seed=4)
    action = torch.rand(2, 10, 2, generator=torch.Generator().manual_seed(0)) * 2 - 1
    team_result, own_result = team.step(action), own.step(action)
    deviation = own.vel - own.vel.mean(dim=1, keepdim=True)
    torch.testing.assert_close(own_result.reward, -(deviation**2).sum(-1))
    torch.testing.assert_close(own_result.reward.mean(dim=1), team_result.reward[:, 0])
    assert not torch.allclose(own_result.reward, own_result.reward[:, :1].expand(2, 10))
    torch.testing.assert_close(own_result.info["team_reward"], team_result.info["team_reward"])


def test_velocity_feature_is_the_velocity_relative_to_the_neighbours_mean_of_the_step_before() -> None:
    def make(**options):
        return make_task("point_flocking", num_envs=2, n_agents=12, seed=0, max_steps=5, levels=2, **options)

    plain, env = make(), make(velocity_feature=True)
    obs, plain_obs = env.reset(seed=3), plain.reset(seed=3)
    assert obs["x"].shape == (2, 12, 16)
    levels = obs["x"].view(2, 12, 2, 8)
    assert levels[:, :, 0, 6:].abs().max() == 0  # level 0: v_i - v_i
    torch.testing.assert_close(levels[..., :6], plain_obs["x"].view(2, 12, 2, 6))
    before = env.vel.clone()
    action = torch.rand(2, 12, 2, generator=torch.Generator().manual_seed(1)) * 2 - 1
    levels = env.step(action).obs["x"].view(2, 12, 2, 8)
    src, dst = env.state()["comm_edges"]
    flat = before.reshape(24, 2)
    total = torch.zeros(24, 2).index_add_(0, dst, flat[src])
    degree = torch.zeros(24).index_add_(0, dst, torch.ones(dst.numel())).clamp_min(1).unsqueeze(-1)
    expected = env.vel.reshape(24, 2) - total / degree
    torch.testing.assert_close(levels[:, :, 1, 6:].reshape(24, 2), expected)
    # blind to a velocity the whole team shares: the same start with every velocity shifted
    same, shifted = make(velocity_feature=True, dtype="float64"), make(velocity_feature=True, dtype="float64")
    same.reset(seed=3), shifted.reset(seed=3)
    state = same.get_state()
    shifted.set_state({**state, "vel": state["vel"] + torch.tensor([2.0, -1.0], dtype=torch.float64)})
    for _ in range(3):
        a, b = same.step(action).obs["x"], shifted.step(action).obs["x"]
    torch.testing.assert_close(a, b, atol=1e-9, rtol=1e-9)


def test_bad_settings_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="task.options.speed"):
        make_task("point_flocking", num_envs=1, n_agents=10, speed=1.0)
    with pytest.raises(ConfigError, match="levels"):
        make_task("point_flocking", num_envs=1, n_agents=10, levels=0)
    with pytest.raises(ConfigError, match="topology"):
        make_task("point_flocking", num_envs=1, n_agents=10, topology="full")


# --- learning ---------------------------------------------------------------------------------------------


def _policy_cost(env: object, policy: torch.nn.Module, seed: int) -> float:
    obs = env.reset(seed=seed)
    with torch.no_grad():
        for _ in range(env.max_steps):
            result = env.step(policy.act(env.graph_builder(obs), deterministic=True).clamp(-1, 1))
            obs = result.obs
    return float(result.info["metric/cost"].mean())


@pytest.mark.slow
def test_dagger_reduces_cost_on_a_small_swarm() -> None:
    from swarmgnn.algos.imitation import DAgger, DAggerConfig
    from swarmgnn.models.actor_critic import build_actor_critic

    torch.manual_seed(0)
    env = make_task("point_flocking", num_envs=4, n_agents=20, seed=0, max_steps=60, levels=2)
    eval_env = make_task("point_flocking", num_envs=4, n_agents=20, seed=1, max_steps=60, levels=2)
    expert = EXPERTS.get("flocking_central")(env.action_space, 0)
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, {"actor": {"backbone": "delayed_filter"}})
    before = _policy_cost(eval_env, policy, seed=99)
    config = DAggerConfig(
        expert="flocking_central", buffer_size=2000, updates_per_round=60, batch_size=32, lr=3e-3, beta_decay=0.5
    )
    learner = DAgger(env, policy, config, expert=expert)
    learner.start(0)
    for _ in range(6 * env.max_steps):
        learner.iterate()
    after = _policy_cost(eval_env, policy, seed=99)
    assert after < 0.5 * before


def test_delayed_filter_backbone_is_per_robot_and_checks_widths() -> None:
    from swarmgnn.models import build_backbone

    env = make_task("point_flocking", num_envs=2, n_agents=12, seed=0, max_steps=5, levels=3)
    graph = env.graph_builder(env.reset(seed=0))
    net = build_backbone("delayed_filter", graph.x.shape[1], graph.edge_attr.shape[1], {"hidden": [32, 16]})
    assert net.levels == 3 and net.out_dim == 16
    out = net(graph)
    assert out.shape == (24, 16)
    graph.edge_index = graph.edge_index[:, :0]  # edges do not matter: the levels hold the neighbours
    torch.testing.assert_close(net(graph), out)
    with pytest.raises(ConfigError, match="level_features"):
        build_backbone("delayed_filter", 18, 3, {"level_features": 5})


def test_sparse_centralized_expert_equals_the_dense_sum_with_the_radius_cutoff() -> None:
    g = torch.Generator().manual_seed(11)
    pos = torch.rand(3, 40, 2, generator=g, dtype=torch.float64) * 4
    vel = torch.randn(3, 40, 2, generator=g, dtype=torch.float64)
    state = {"pos": pos, "vel": vel, "comm_radius": torch.full((3,), 1.0), "accel_scale": torch.full((3,), 1e9)}
    dp = pos.unsqueeze(2) - pos.unsqueeze(1)
    s = (dp * dp).sum(-1)
    s.diagonal(dim1=1, dim2=2).fill_(math.inf)
    within = (s < 1.0).unsqueeze(-1)
    dense_grad = torch.where(within, -2.0 * dp / (s * s).unsqueeze(-1) + 2.0 * dp / s.unsqueeze(-1), 0.0).sum(2)
    expected = -dense_grad - consensus_all(vel)
    torch.testing.assert_close(CentralizedFlockingExpert().act(state) * 1e9, expected)
    all_pairs = CentralizedFlockingExpert(cutoff="all_pairs").act(state) * 1e9
    torch.testing.assert_close(all_pairs, -dense_potential_sum(pos) - consensus_all(vel))


def test_cohesive_expert_is_the_gradient_of_the_spaced_potential_within_the_radius() -> None:
    pos = _spread_positions(2, 30, seed=12).requires_grad_(True)  # distances 0.4 to 0.8 and beyond
    vel = torch.randn(2, 30, 2, generator=torch.Generator().manual_seed(12), dtype=torch.float64)
    state = {
        "pos": pos.detach(),
        "vel": vel,
        "comm_radius": torch.full((2,), 0.8, dtype=torch.float64),
        "accel_scale": torch.full((2,), 1e9),
    }
    r = (pos.unsqueeze(2) - pos.unsqueeze(1)).norm(dim=-1)
    iu = torch.triu_indices(30, 30, offset=1)
    pairs = r[:, iu[0], iu[1]]
    within = pairs < 0.8
    (grad,) = torch.autograd.grad(potential(pairs[within], minimum=0.7 * 0.8).sum(), pos)
    expected = -grad - consensus_all(vel)
    torch.testing.assert_close(CentralizedFlockingExpert(spacing=0.7).act(state) * 1e9, expected)
    cohesive = EXPERTS.get("flocking_cohesive")(None, 0)  # type: ignore[arg-type]
    assert cohesive.spacing == 0.7


def test_cohesive_expert_attracts_between_its_spacing_and_the_radius() -> None:
    def pair_at(distance: float) -> dict[str, torch.Tensor]:
        pos = torch.tensor([[[0.0, 0.0], [distance, 0.0]]], dtype=torch.float64)
        return {
            "pos": pos,
            "vel": torch.zeros(1, 2, 2, dtype=torch.float64),
            "comm_radius": torch.ones(1),
            "accel_scale": torch.full((1,), 1e3),
        }

    cohesive, reference = CentralizedFlockingExpert(spacing=0.7), CentralizedFlockingExpert()
    assert cohesive.act(pair_at(0.85))[0, 0, 0] > 0 > reference.act(pair_at(0.85))[0, 0, 0]  # toward / away
    assert cohesive.act(pair_at(0.6))[0, 0, 0] < 0  # repels below the spacing
    assert cohesive.act(pair_at(1.2))[0, 0, 0] == 0  # nothing beyond the radius
    with pytest.raises(ConfigError, match="expert.spacing"):
        CentralizedFlockingExpert(spacing=1.5)
    with pytest.raises(ConfigError, match="expert.spacing"):
        CentralizedFlockingExpert(spacing=0.5, cutoff="all_pairs")


# --- gym-flock, the reference -----------------------------------------------------------------------------

REFERENCE = np.load(Path(__file__).parent / "data" / "gym_flock_reference.npz")
REFERENCE_RUNS = sorted({key.rsplit("/", 1)[0] for key in REFERENCE.files if key.count("/") == 3})


@pytest.mark.parametrize("run", REFERENCE_RUNS)
def test_experts_and_features_match_gym_flock_on_its_recorded_states(run: str) -> None:
    """tests/data/gym_flock_reference.npz (scripts/reference/record_gym_flock.sh): gym-flock's own
    states, observations and expert actions; swarmgnn's features and experts on the same states."""
    radius = float(REFERENCE["comm_radius"])
    expert = CentralizedFlockingExpert() if "/central/" in run else LocalFlockingExpert()
    for x, observation, action in zip(
        REFERENCE[f"{run}/states"], REFERENCE[f"{run}/observations"], REFERENCE[f"{run}/actions"], strict=True
    ):
        state = torch.from_numpy(x).unsqueeze(0)
        pos, vel = state[..., :2], state[..., 2:]
        edges = open_radius_edges(pos, radius)
        features = local_features(pos, vel, edges, aggregation="sum")[0].numpy()
        np.testing.assert_allclose(features, observation, rtol=1e-12, atol=1e-12)
        team = {"pos": pos, "vel": vel, "comm_radius": torch.tensor([radius]), "accel_scale": torch.tensor([10.0])}
        for given_edges in (None, edges):
            if given_edges is not None:
                team["comm_edges"] = given_edges
            np.testing.assert_allclose(expert.act(team)[0].numpy(), action, rtol=1e-9, atol=1e-12)


# Largest deviation allowed, relative to the largest magnitude of each recorded array (cost: to each
# step's cost). Measured over the 12 recorded runs: float64 within 2e-14, float32 within 3e-3
# (states 9e-4, actions 2e-3, features 9e-4, cost 6e-5 after 100 steps).
TRAJECTORY_TOLERANCE = {"float64": (1e-9, 1e-9), "float32": (5e-3, 5e-4)}


def _close(mine: np.ndarray, reference: np.ndarray, tolerance: float) -> None:
    scale = max(1.0, float(np.abs(reference).max()))
    assert float(np.abs(mine - reference).max()) <= tolerance * scale


@pytest.mark.parametrize("dtype", sorted(TRAJECTORY_TOLERANCE))
@pytest.mark.parametrize("run", REFERENCE_RUNS)
def test_trajectories_from_gym_flocks_starts_match_it(run: str, dtype: str) -> None:
    """From each recorded start, swarmgnn's env driven by swarmgnn's expert follows gym-flock's
    trajectory: states, features and actions at the snapshots, the cost at every step."""
    tolerance, cost_tolerance = TRAJECTORY_TOLERANCE[dtype]
    x0 = torch.from_numpy(REFERENCE[f"{run}/x0"]).unsqueeze(0)
    radius = float(REFERENCE["comm_radius"])
    env = make_task("point_flocking", num_envs=1, n_agents=x0.shape[1], comm_range=radius, levels=1, dtype=dtype)
    expert = EXPERTS.get("flocking_central" if "/central/" in run else "flocking_local")(env.action_space, 0)
    obs = env.reset_to(x0[..., :2], x0[..., 2:])
    snapshots = [int(t) for t in REFERENCE["snapshots"]]
    costs = []
    for t in range(snapshots[-1] + 1):
        actions = expert.act(env.state())
        if t in snapshots:
            k = snapshots.index(t)
            state = torch.cat([env.state()["pos"], env.state()["vel"]], dim=-1)[0].double().numpy()
            _close(state, REFERENCE[f"{run}/states"][k], tolerance)
            _close(obs["x"][0].double().numpy(), REFERENCE[f"{run}/observations"][k], tolerance)
            _close(actions[0].double().numpy(), REFERENCE[f"{run}/actions"][k], tolerance)
        if t == snapshots[-1]:
            break
        result = env.step(actions)
        obs = result.obs
        costs.append(float(-result.info["team_reward"][0]))
    np.testing.assert_allclose(costs, REFERENCE[f"{run}/costs"], rtol=cost_tolerance)


# --- shared per-edge sums --------------------------------------------------------------------------------


@pytest.mark.parametrize("method", RADIUS_METHODS)
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_open_radius_edges_are_the_inclusive_ones_strictly_inside(method: str, dtype: torch.dtype) -> None:
    g = torch.Generator().manual_seed(12)
    lattice = torch.stack(torch.meshgrid(torch.arange(6.0), torch.arange(6.0), indexing="ij"), -1).reshape(1, 36, 2)
    for pos, radius in ((lattice * 0.5, 1.0), (lattice * 0.5, 0.5), (3.0 * torch.rand(3, 40, 2, generator=g), 0.3)):
        pos = pos.to(dtype)
        inclusive = radius_edges(pos, radius, method=method)
        flat = pos.reshape(-1, 2)
        inside = inclusive[:, sq_dist(flat, inclusive[0], inclusive[1]) < radius * radius]
        got = open_radius_edges(pos, radius, method=method)
        assert torch.equal(got, inside)
    assert got.shape[1] > 0 and inclusive.shape[1] > 0


def _sums_case(dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(13)
    pos = (2.5 * torch.rand(3, 30, 2, generator=g, dtype=torch.float64)).to(dtype)
    pos[1, 4] = pos[1, 7]  # two robots at one point: 0 in the features, nan in the gradient
    vel = torch.randn(3, 30, 2, generator=g, dtype=torch.float64).to(dtype)
    return pos, vel, comm_edges(pos, 1.0)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_compiled_neighbour_sums_give_the_bits_of_the_torch_ones(dtype: torch.dtype) -> None:
    pos, vel, edges = _sums_case(dtype)
    compiled, reference = neighbour_sums(pos, vel, edges, 0.3), neighbour_sums_torch(pos, vel, edges, 0.3)
    for got, want in zip(compiled, reference, strict=True):
        assert got.dtype == want.dtype and torch.equal(got.nan_to_num(7.0), want.nan_to_num(7.0))
    assert compiled.grad.isnan().any() and compiled.features.isfinite().all()
    # the pieces, against their direct definitions
    flat_pos, flat_vel = pos.reshape(-1, 2), vel.reshape(-1, 2)
    dp = flat_pos[edges[1]] - flat_pos[edges[0]]
    grad = torch.zeros_like(flat_pos).index_add_(0, edges[1], potential_gradient(dp, squared_norm(dp)))
    dv = torch.zeros_like(flat_vel).index_add_(0, edges[1], flat_vel[edges[1]] - flat_vel[edges[0]])
    assert torch.equal(compiled.grad.reshape(-1, 2).nan_to_num(7.0), grad.nan_to_num(7.0))
    assert torch.equal(compiled.dv.reshape(-1, 2), dv)
    distance = torch.cdist(pos.double(), pos.double())
    pairs = ((distance * distance < 0.3 * 0.3) & ~torch.eye(30, dtype=torch.bool)).sum((1, 2)) // 2
    assert torch.equal(compiled.close_pairs, pairs) and pairs.sum() > 0
    degree = torch.zeros(90, dtype=dtype).index_add_(0, edges[1], torch.ones(edges.shape[1], dtype=dtype))
    assert torch.equal(compiled.degree.reshape(-1), degree)


@pytest.mark.parametrize("dtype", ["float32", "float64"])
@pytest.mark.parametrize("name", ["flocking_central", "flocking_local", "flocking_cohesive"])
def test_experts_given_the_envs_edge_sums_act_as_when_computing_them(name: str, dtype: str) -> None:
    env = make_task("point_flocking", num_envs=3, n_agents=25, seed=0, max_steps=4, levels=2, dtype=dtype)
    expert = EXPERTS.get(name)(env.action_space, 0)
    env.reset(seed=3)
    for _ in range(6):  # through an episode end: the reset environments' sums are fresh too
        state = env.state()
        sums = ("comm_dv_sum", "comm_grad_sum", "comm_feature_sum")
        assert set(sums) <= set(state)
        fresh = {k: v for k, v in state.items() if k not in sums}
        no_graph = {k: v for k, v in fresh.items() if k != "comm_edges"}
        actions = expert.act(state)
        assert torch.equal(actions, expert.act(fresh)) and torch.equal(actions, expert.act(no_graph))
        env.step(actions)


def test_collisions_are_the_close_pairs_at_every_step() -> None:
    for collision_dist in (0.3, 1.5):  # within the communication radius, and beyond it
        env = make_task("point_flocking", num_envs=2, n_agents=12, seed=0, max_steps=3, collision_dist=collision_dist)
        env.reset(seed=1)
        expected = torch.zeros(2)
        for _ in range(3):
            result = env.step(torch.zeros(2, 12, 2))
            pos = env.pos if not result.truncated.any() else result.final_obs["pos"]
            d2 = squared_norm(pos.unsqueeze(2) - pos.unsqueeze(1))
            expected += torch.triu(d2 < collision_dist * collision_dist, diagonal=1).sum((1, 2))
        assert torch.equal(result.info["metric/collisions"], expected) and expected.sum() > 0


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_compiled_neighbour_mean_gives_the_bits_of_the_torch_one(dtype: torch.dtype) -> None:
    g = torch.Generator().manual_seed(14)
    pos = 3.0 * torch.rand(4, 30, 2, generator=g, dtype=dtype)
    edges = comm_edges(pos, 0.8)
    values = torch.randn(120, 12, generator=g, dtype=dtype)
    want = incoming_mean(values.index_select(0, edges[0]), edges, 120)
    assert torch.equal(neighbour_mean(values, edges), want)
    assert (want == 0).all(dim=1).any()  # a robot without neighbours


@pytest.mark.parametrize("radius", [0.5, 2.0])
def test_sqrt_radius_experts_match_dense_reference(radius: float) -> None:
    """gym-flock's `potential_grad` cutoff as written (gradient where s <= r, s = squared distance):
    the centralized expert sums it over every pair, the local one over the neighbours (s < r^2)."""
    env = make_task("point_flocking", num_envs=2, n_agents=40, seed=0, comm_range=radius, dtype="float64")
    env.reset(seed=3)
    state = env.state()
    pos, vel = state["pos"], state["vel"]
    dp = pos.unsqueeze(2) - pos.unsqueeze(1)  # [B, N, N, 2]: p_i - p_j
    dv = vel.unsqueeze(2) - vel.unsqueeze(1)
    s = squared_norm(dp)
    s.diagonal(dim1=1, dim2=2).fill_(math.inf)
    grad = potential_gradient(dp, s)
    within_r = (s <= radius).unsqueeze(-1)
    neighbour = (s < radius * radius).unsqueeze(-1)
    central = -(grad * within_r).sum(2) - dv.sum(2)
    local = -(grad * (within_r & neighbour)).sum(2) - (dv * neighbour).sum(2)
    for name, accel in (("flocking_central_sqrt_r", central), ("flocking_local_sqrt_r", local)):
        expected = accel.clamp(-10.0, 10.0) / 10.0
        actions = EXPERTS.get(name)(env.action_space, 0).act(state)
        assert torch.allclose(actions, expected, rtol=0, atol=1e-12), name
