"""Action heads: log-probs and entropies per action type, checked by hand; value heads; ActorCritic shapes."""

import math

import pytest
import torch
from torch import nn

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import ContinuousActions, DiscreteActions, EdgeChoiceActions, MultiDiscreteActions
from swarmgnn.envs import make_task
from swarmgnn.models.actor_critic import ActorCritic, build_actor_critic
from swarmgnn.models.heads import (
    CategoricalHead,
    EdgeChoiceHead,
    FewCategorical,
    GaussianHead,
    MultiCategoricalHead,
    PooledValueHead,
    SquashedNormal,
    TeamContextValueHead,
    ValueHead,
    build_head,
    candidate_table,
)

B, N, H = 3, 4, 6


def features(seed=0):
    return torch.randn(B, N, H, generator=torch.Generator().manual_seed(seed))


def test_categorical_matches_softmax_by_hand():
    head = build_head(DiscreteActions(5), H, {})
    assert isinstance(head, CategoricalHead)
    h = features()
    dist = head(h)
    assert dist.batch_shape == (B, N)
    actions = dist.sample()
    assert actions.shape == (B, N) and actions.dtype == torch.int64
    logits = head.out(h)
    log_p = logits - logits.logsumexp(-1, keepdim=True)
    expected = log_p.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
    torch.testing.assert_close(dist.log_prob(actions), expected)
    torch.testing.assert_close(dist.entropy(), -(log_p.exp() * log_p).sum(-1))
    torch.testing.assert_close(head.mode(dist), logits.argmax(-1))


@pytest.mark.parametrize("scale", [1.0, 80.0])
def test_few_categorical_is_torchs_categorical_with_its_gradients(scale):
    gen = torch.Generator().manual_seed(1)
    raw = torch.randn(64, 4, 9, generator=gen) * scale
    raw[0, 0, :3] = float("-inf")  # masked choices, as the edge-choice head pads
    actions = torch.randint(3, 9, (64, 4), generator=gen)
    results = []
    for make in (lambda x: torch.distributions.Categorical(logits=x), FewCategorical):
        logits = raw.clone().requires_grad_(True)
        dist = make(logits)
        values = [dist.logits, dist.probs, dist.log_prob(actions), dist.entropy(), dist.mode]
        (values[2].sum() + values[3].sum()).backward()
        results.append([*values, logits.grad])
    for ours, torchs in zip(results[1], results[0], strict=True):
        torch.testing.assert_close(ours, torchs, rtol=1e-5, atol=1e-5)
    torch.manual_seed(0)
    sampled = FewCategorical(raw).sample((200,))
    assert bool((sampled[:, 0, 0] >= 3).all())  # never a masked choice
    frequencies = torch.bincount(FewCategorical(torch.zeros(20000, 3)).sample(), minlength=3) / 20000
    torch.testing.assert_close(frequencies, torch.full((3,), 1 / 3), atol=0.02, rtol=0)


def test_gaussian_mean_is_bounded_and_log_prob_is_the_normal_density():
    space = ContinuousActions(2, low=-0.5, high=2.0)
    head = build_head(space, H, {"log_std_init": -1.0})
    assert isinstance(head, GaussianHead)
    h = features() * 100  # saturates tanh: the mean must still lie in the box
    dist = head(h)
    assert dist.batch_shape == (B, N) and dist.event_shape == (2,)
    mean = head.mode(dist)
    assert mean.shape == (B, N, 2)
    assert bool((mean >= -0.5).all() and (mean <= 2.0).all())
    z = head.out(h)
    torch.testing.assert_close(mean, -0.5 + 2.5 * (torch.tanh(z) + 1) / 2)
    a = torch.randn(B, N, 2)
    std = math.exp(-1.0)
    by_hand = (-((a - mean) ** 2) / (2 * std**2) - math.log(std) - 0.5 * math.log(2 * math.pi)).sum(-1)
    torch.testing.assert_close(dist.log_prob(a), by_hand)
    torch.testing.assert_close(dist.entropy(), torch.full((B, N), 2 * (0.5 + 0.5 * math.log(2 * math.pi) - 1.0)))
    # The log-std is learned: it gets a gradient.
    dist.log_prob(a).sum().backward()
    assert head.log_std.grad is not None and bool(head.log_std.grad.abs().sum() > 0)


def test_gaussian_state_std_is_an_output_bounded_into_the_log_std_range():
    space = ContinuousActions(2, low=-1.0, high=1.0)
    head = build_head(space, H, {"state_std": True, "log_std_init": -1.0, "min_log_std": -3.0, "max_log_std": 0.0})
    assert not hasattr(head, "log_std") and head.out.out_features == 4
    with torch.no_grad():
        head.out.weight.zero_()
    dist = head(features())
    # With no weights, every robot's log-std is the output bias: log_std_init.
    torch.testing.assert_close(dist.base_dist.scale, torch.full((B, N, 2), math.exp(-1.0)))
    dist.log_prob(torch.ones(B, N, 2)).sum().backward()
    assert bool(head.out.weight.grad[2:].abs().sum() > 0)  # the std rows learn
    torch.nn.init.normal_(head.out.weight, std=100.0)
    scale = head(features()).base_dist.scale
    assert bool((scale >= math.exp(-3.0) - 1e-6).all() and (scale <= 1.0 + 1e-6).all())
    assert scale.std() > 0  # it depends on the robot's features


def test_squashed_gaussian_log_prob_is_the_change_of_variables():
    low, high = -2.0, 1.0
    loc = torch.tensor([[0.3, -1.2], [2.0, 0.0]])
    scale = torch.tensor([[0.5, 1.5], [0.2, 1.0]])
    dist = SquashedNormal(loc, scale, low, high)
    u = torch.tensor([[0.1, -0.7], [1.9, 2.5]])
    a = low + (high - low) * (torch.tanh(u) + 1) / 2
    # density of a: N(u) / |da/du|, da/du = (high - low) / 2 * (1 - tanh(u)^2), per dim
    base = torch.distributions.Normal(loc, scale).log_prob(u)
    jac = torch.log((high - low) / 2 * (1 - torch.tanh(u) ** 2))
    torch.testing.assert_close(dist.log_prob(a), (base - jac).sum(-1), rtol=1e-4, atol=1e-4)
    # Numerically: P(a in a small box) / box volume, in 1-D, against exp(log_prob).
    one = SquashedNormal(torch.tensor([[0.4]]), torch.tensor([[0.8]]), low, high)
    x, eps = torch.tensor(0.2), 1e-3
    inv = lambda y: torch.atanh(2 * (y - low) / (high - low) - 1)  # noqa: E731
    normal = torch.distributions.Normal(0.4, 0.8)
    mass = normal.cdf(inv(x + eps)) - normal.cdf(inv(x - eps))
    torch.testing.assert_close(one.log_prob(x.view(1, 1, 1)).exp().squeeze(), mass / (2 * eps), rtol=1e-3, atol=1e-4)
    # Samples stay in the box; the mode is the squashed mean.
    samples = dist.sample(torch.Size([1000]))
    assert bool((samples >= low).all() and (samples <= high).all())
    torch.testing.assert_close(dist.mode, low + (high - low) * (torch.tanh(loc) + 1) / 2)


def test_squashed_entropy_estimate_matches_monte_carlo():
    torch.manual_seed(0)
    dist = SquashedNormal(torch.tensor([[0.5, -0.3]]), torch.tensor([[0.7, 0.4]]), -1.0, 1.0)
    estimates = torch.stack([dist.entropy() for _ in range(4000)]).mean()
    a = dist.sample(torch.Size([4000]))
    reference = -dist.log_prob(a).mean()
    assert abs(float(estimates) - float(reference)) < 0.05


def test_squash_head_option_builds_a_squashed_normal():
    head = build_head(ContinuousActions(3), H, {"squash": True})
    dist = head(features())
    assert isinstance(dist, SquashedNormal) and dist.batch_shape == (B, N)
    assert dist.log_prob(dist.sample()).shape == (B, N) and dist.entropy().shape == (B, N)


def test_linear_mean_is_the_output_layer_unbounded_and_squash_refuses_it():
    head = build_head(ContinuousActions(2), H, {"mean": "linear"})
    with torch.no_grad():
        head.out.weight.zero_()
        head.out.bias.copy_(torch.tensor([3.0, -0.25]))
    dist = head(features())
    torch.testing.assert_close(head.mode(dist), torch.tensor([3.0, -0.25]).expand(B, N, 2))
    bounded = build_head(ContinuousActions(2), H, {})
    bounded.load_state_dict(head.state_dict())
    assert float(bounded.mode(bounded(features())).max()) < 1.0
    with pytest.raises(ConfigError, match="mean"):
        build_head(ContinuousActions(2), H, {"mean": "linear", "squash": True})


def test_multi_discrete_sums_independent_categoricals():
    nvec = (3, 2, 4)
    head = build_head(MultiDiscreteActions(nvec), H, {"hidden": [8]})
    assert isinstance(head, MultiCategoricalHead)
    h = features()
    dist = head(h)
    actions = dist.sample()
    assert actions.shape == (B, N, 3) and dist.batch_shape == (B, N)
    for c, n in enumerate(nvec):
        assert int(actions[..., c].max()) < n
    logits = head.out(head.trunk(h)).split(nvec, dim=-1)
    log_p = [chunk.log_softmax(-1) for chunk in logits]
    expected = sum(lp.gather(-1, actions[..., c : c + 1]).squeeze(-1) for c, lp in enumerate(log_p))
    torch.testing.assert_close(dist.log_prob(actions), expected)
    torch.testing.assert_close(dist.entropy(), sum(-(lp.exp() * lp).sum(-1) for lp in log_p))
    torch.testing.assert_close(head.mode(dist), torch.stack([chunk.argmax(-1) for chunk in logits], dim=-1))


def _edge_graph():
    """2 environments, 2 robots each (nodes 0,1 | 2,3) and one waypoint node each (4 | 5)."""
    edge_index = torch.tensor(
        [
            [4, 1, 0, 5, 3, 2, 4],
            [0, 0, 1, 2, 2, 3, 1],
        ]
    )
    candidate = torch.tensor([True, True, False, True, False, False, True])
    return GraphBatch(
        x=torch.randn(6, H),
        edge_index=edge_index,
        edge_attr=torch.randn(7, 2),
        pos=torch.zeros(6, 2),
        batch=torch.tensor([0, 0, 1, 1, 0, 1]),
        node_type=torch.tensor([0, 0, 0, 0, 1, 1]),
        agent_index=torch.tensor([[0, 1], [2, 3]]),
        candidate=candidate,
    )


def test_candidate_table_lists_each_robots_flagged_incoming_edges_in_order():
    table = candidate_table(_edge_graph(), max_candidates=3)
    expected = torch.tensor([[[0, 1, -1], [6, -1, -1]], [[3, -1, -1], [-1, -1, -1]]])
    torch.testing.assert_close(table, expected)
    with pytest.raises(ValueError, match="max_candidates"):
        candidate_table(_edge_graph(), max_candidates=1)


def test_edge_choice_softmax_over_candidates_with_padding():
    graph = _edge_graph()
    head = build_head(EdgeChoiceActions(3), H, {}, edge_dim=2)
    assert isinstance(head, EdgeChoiceHead)
    node_h = graph.x
    dist = head(node_h[graph.agent_index], graph, node_h)
    assert dist.batch_shape == (2, 2)

    def score(e):
        s, t = graph.edge_index[:, e]
        return head.out(head.trunk(torch.cat([node_h[s], node_h[t], graph.edge_attr[e]]))).squeeze()

    pair = torch.stack([score(0), score(1)])
    log_p = pair.log_softmax(0)
    actions = torch.tensor([[1, 0], [0, 0]])
    lp = dist.log_prob(actions)
    torch.testing.assert_close(lp[0, 0], log_p[1])
    torch.testing.assert_close(lp[0, 1], torch.tensor(0.0))  # one candidate: certain
    torch.testing.assert_close(lp[1, 1], torch.tensor(0.0))  # no candidate: the dummy choice 0
    torch.testing.assert_close(dist.entropy()[0, 0], -(log_p.exp() * log_p).sum())
    torch.testing.assert_close(dist.entropy()[0, 1:], torch.zeros(1))
    # Padded slots are never sampled.
    samples = dist.sample(torch.Size([200]))
    assert int(samples[:, 0, 0].max()) <= 1 and int(samples[:, 0, 1].max()) == 0 and int(samples[:, 1, 1].max()) == 0
    assert bool(torch.isfinite(dist.entropy()).all())


def test_value_heads_shapes_and_mean_pooling():
    h = features()
    assert ValueHead(H, (8,))(h).shape == (B, N)
    context = TeamContextValueHead(H, (8,))
    v = context(h)
    assert v.shape == (B, N)
    perm = torch.randperm(N)
    torch.testing.assert_close(context(h[:, perm]), v[:, perm])  # robot i's value follows robot i
    pooled = PooledValueHead(H, (8,))
    v = pooled(h)
    assert v.shape == (B,)
    torch.testing.assert_close(v, pooled(h[:, torch.randperm(N)]))  # the team value ignores robot order


@pytest.mark.parametrize("hidden", [(), (8,), (8, 5)])
def test_team_context_value_is_the_mlp_of_each_robot_next_to_the_team_mean(hidden):
    h = features()
    head = TeamContextValueHead(H, hidden)
    both = torch.cat([h, h.mean(dim=1, keepdim=True).expand_as(h)], dim=-1)  # [B, N, 2H]
    torch.testing.assert_close(head(h), head.value(both))
    assert set(head.state_dict()) == {f"value.{k}" for k in ValueHead(2 * H, hidden).state_dict()}


@pytest.mark.parametrize("act", ["relu", "tanh", "elu"])
def test_in_place_activations_give_the_same_values_and_gradients(act):
    from swarmgnn.models.mlp import ACTIVATIONS, make_mlp

    torch.manual_seed(0)
    mlp = make_mlp(H, (16, 16), ACTIVATIONS[act], last_activation=True)
    # The same Linear layers with every activation out of place.
    reference = nn.Sequential(*(m if isinstance(m, nn.Linear) else ACTIVATIONS[act]() for m in mlp))
    x = torch.randn(40, H)
    results = []
    for net in (mlp, reference):
        net.zero_grad()
        out = net(x)
        out.square().sum().backward()
        results.append((out.detach(), [p.grad.clone() for p in net.parameters()]))
    (out, grads), (ref_out, ref_grads) = results
    assert torch.equal(out, ref_out)
    assert all(torch.equal(g, r) for g, r in zip(grads, ref_grads, strict=True))


def test_robot_rows_is_the_gather_of_the_robots_rows():
    from swarmgnn.models.actor_critic import robot_rows

    node_h = torch.randn(12, 5)
    in_order = torch.arange(12).view(3, 4)
    assert torch.equal(robot_rows(node_h, in_order), node_h[in_order])
    with_landmarks = torch.tensor([[0, 1], [4, 5], [8, 9]])  # two robots + two landmarks per environment
    assert torch.equal(robot_rows(node_h, with_landmarks), node_h[with_landmarks])
    permuted = torch.tensor([[1, 0, 2, 3], [4, 5, 6, 7], [8, 9, 10, 11]])
    assert torch.equal(robot_rows(node_h, permuted), node_h[permuted])


def test_bad_head_options_are_config_errors():
    with pytest.raises(ConfigError, match="head.hidden"):
        build_head(DiscreteActions(3), H, {"hidden": [0]})
    with pytest.raises(ConfigError, match="head.activation"):
        build_head(DiscreteActions(3), H, {"activation": "nope"})
    with pytest.raises(ConfigError, match="head.color"):
        build_head(DiscreteActions(3), H, {"color": 1})


class TinyBackbone(nn.Module):
    def __init__(self, node_dim: int, out_dim: int = 8) -> None:
        super().__init__()
        self.out_dim = out_dim
        self.lin = nn.Linear(node_dim, out_dim)

    def forward(self, graph: GraphBatch) -> torch.Tensor:
        return torch.tanh(self.lin(graph.x))


@pytest.mark.parametrize("mode", ["ippo", "mappo", "mappo_team"])
@pytest.mark.parametrize("critic", ["shared", None])
def test_actor_critic_shapes_with_real_backbones(mode, critic):
    env = make_task("go_to_position", num_envs=4, n_agents=3)
    graph = env.graph_builder(env.reset(seed=0))
    b = env.graph_builder
    options = {"actor": {"backbone": "gnn", "conv": "gat", "hidden": [16]}, "critic": critic, "critic_mode": mode}
    ac = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, options)
    assert isinstance(ac, ActorCritic)
    assert (ac.critic_backbone is None) == (critic == "shared")
    dist = ac.distribution(graph)
    assert dist.batch_shape == (4, 3)
    actions = ac.act(graph)
    log_prob, entropy, value = ac.evaluate_actions(graph, actions)
    assert log_prob.shape == entropy.shape == value.shape == (4, 3)
    torch.testing.assert_close(ac.value(graph), value)
    if mode == "mappo_team":  # one team value, repeated for every robot
        torch.testing.assert_close(value, value[:, :1].expand(-1, 3))
    if mode == "mappo":  # robot i's value reads the team's pooled embedding: it changes when another robot's does
        other = env.graph_builder(env.reset(seed=0))
        other.x = other.x.clone()
        other.x[1] += 1.0  # robot 1 of environment 0
        assert not torch.allclose(ac.value(other)[0, 0], value[0, 0])
    torch.testing.assert_close(ac.act(graph, deterministic=True), dist.logits.argmax(-1))


def test_actor_critic_takes_any_backbone_module_and_a_continuous_head():
    graph = _edge_graph()
    ac = ActorCritic(ContinuousActions(2), TinyBackbone(H), None, critic_mode="mappo_team", head={"squash": True})
    actions = ac.act(graph)
    assert actions.shape == (2, 2, 2)
    log_prob, entropy, value = ac.evaluate_actions(graph, actions)
    assert log_prob.shape == entropy.shape == value.shape == (2, 2)


def test_bad_actor_critic_options_are_config_errors():
    space, kw = DiscreteActions(9), dict(node_dim=5, edge_dim=3)
    with pytest.raises(ConfigError, match="critic_mode"):
        build_actor_critic(space, options={"critic_mode": "central"}, **kw)
    with pytest.raises(ConfigError, match="model.options.critic"):
        build_actor_critic(space, options={"critic": "separate"}, **kw)
    with pytest.raises(ConfigError, match="model.options.actor.backbone"):
        build_actor_critic(space, options={"actor": {"conv": "gat"}}, **kw)
    with pytest.raises(ConfigError, match="conv"):
        build_actor_critic(space, options={"actor": {"backbone": "gnn", "conv": "nope"}}, **kw)


def test_a_trained_policys_continuous_actions_reach_the_env_inside_the_box():
    from swarmgnn.experiment.evaluate import trained_policy

    env = make_task("point_flocking", num_envs=2, n_agents=5, max_steps=3, seed=0)
    b = env.graph_builder
    options = {"actor": {"backbone": "mlp", "hidden": [8]}, "head": {"mean": "linear"}}
    net = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, options)
    with torch.no_grad():
        net.head.out.bias.copy_(torch.tensor([4.0, -4.0]))
    obs = env.reset(seed=0)
    assert float(net.act(b(obs), deterministic=True).abs().max()) > 1.0
    actions = trained_policy(net)(obs, env)
    assert float(actions.abs().max()) <= 1.0 and actions.shape == (2, 5, 2)
