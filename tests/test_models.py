"""The GAT Q-network: permutation equivariance, any team size, presets."""

import pytest
import torch

from swarmgnn.core.errors import ConfigError
from swarmgnn.graphs import EntityGraphBuilder
from swarmgnn.models import build_model


def _obs(b, n, generator):
    return {"agent_x": torch.randn(b, n, 6, generator=generator), "agent_pos": torch.rand(b, n, 2, generator=generator)}


@pytest.mark.parametrize("topology", ["full", "radius"])
def test_permuting_robots_permutes_q_values(topology):
    g = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    builder = EntityGraphBuilder(6, topology=topology, comm_range=0.6)
    net = build_model("gat_q", builder.node_dim, builder.edge_dim, 9, {})
    obs = _obs(3, 6, g)
    perm = torch.randperm(6, generator=g)
    permuted = {k: v[:, perm] for k, v in obs.items()}
    q = net(builder(obs))
    q_perm = net(builder(permuted))
    assert q.shape == (3, 6, 9)
    assert torch.allclose(q[:, perm], q_perm, atol=1e-5)


@pytest.mark.parametrize("n", [1, 5, 50])
def test_any_team_size_and_a_lonely_robot_acts_on_its_own_state(n):
    g = torch.Generator().manual_seed(0)
    builder = EntityGraphBuilder(6, topology="radius", comm_range=1e-6)  # nobody has neighbours
    net = build_model("gat_q", builder.node_dim, builder.edge_dim, 9, {})
    obs = _obs(2, n, g)
    q = net(builder(obs))
    assert q.shape == (2, n, 9) and torch.isfinite(q).all()
    # Without neighbours, a robot's Q depends on its own features.
    obs2 = {k: v.clone() for k, v in obs.items()}
    obs2["agent_x"][0, 0] += 1.0
    assert not torch.allclose(net(builder(obs2))[0, 0], q[0, 0])


def test_thesis_preset_and_bad_options():
    builder = EntityGraphBuilder(6)
    net = build_model("gat_q", builder.node_dim, builder.edge_dim, 9, {"preset": "thesis"})
    assert not net.backbone.config.self_loops and net.backbone.convs[0].lin_edge is None
    # No self loops and no root weight: a robot without neighbours does not see its own state.
    lonely = EntityGraphBuilder(6, topology="radius", comm_range=1e-6)
    thesis = build_model("gat_q", lonely.node_dim, lonely.edge_dim, 9, {"preset": "thesis"})
    obs = _obs(1, 2, torch.Generator().manual_seed(0))
    moved = {k: v.clone() for k, v in obs.items()}
    moved["agent_x"][0, 0] += 1.0
    assert torch.allclose(thesis(lonely(obs)), thesis(lonely(moved)))
    custom = build_model("gat_q", builder.node_dim, builder.edge_dim, 9, {"hidden": [16, 8], "head": []})
    assert len(custom.backbone.convs) == 2
    with pytest.raises(ConfigError, match="model.options.preset"):
        build_model("gat_q", 8, 3, 9, {"preset": "nope"})
    with pytest.raises(ConfigError, match="model.options.hidden"):
        build_model("gat_q", 8, 3, 9, {"hidden": "wide"})
    with pytest.raises(ConfigError, match="model.options.depth"):
        build_model("gat_q", 8, 3, 9, {"depth": 3})
