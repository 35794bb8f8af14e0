"""The model zoo: every backbone at any team size, equivariant, local; DQN trains with each by a config change."""

import math
from pathlib import Path

import pytest
import torch

from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task
from swarmgnn.experiment.config import load_config
from swarmgnn.graphs import build_graph
from swarmgnn.models import BACKBONES, MODELS, build_backbone, build_model

CONVS = ["gcn", "graphconv", "gat", "gatv2", "transformer"]
F_DIM = 5
# Two layers / steps each, so K = 2 hops.
SPECS = {
    **{f"gnn-{conv}": ("gnn", {"conv": conv, "hidden": [16, 16], "heads": 2}) for conv in CONVS},
    "gnn-graphconv-max": ("gnn", {"conv": "graphconv", "hidden": [16, 16], "aggr": "max"}),
    "gnn-transformer-mlp-head": ("gnn", {"conv": "transformer", "hidden": [16, 16], "head": [16, 16]}),
    "graphnet-mlp": ("graphnet", {"steps": 2}),
    "graphnet-mlp-max": ("graphnet", {"steps": 2, "aggr": "max"}),
    "graphnet-linear": ("graphnet", {"steps": 2, "core": "linear"}),
    "mlp": ("mlp", {"hidden": [16, 16]}),
    # One delayed level of F features: the filter acts on each robot's own row (the task builds the levels).
    "delayed_filter": ("delayed_filter", {"level_features": F_DIM, "filter_width": 8, "hidden": [8]}),
}
HOPS = 2
# Backbones that read node features only: they hear no other robot (their inputs carry the team's information).
NODE_ONLY = {"mlp", "delayed_filter"}
F, D = F_DIM, 3


# Backbones that read robots' images (graph.agent_image): their invariants are in tests/test_cnn.py.
IMAGE_BACKBONES = {"cnn", "cnn_gnn"}


def test_every_registered_backbone_is_in_the_invariant_tests():
    assert {name for name, _ in SPECS.values()} | IMAGE_BACKBONES == set(BACKBONES.names())


def radius_graph(x: torch.Tensor, pos: torch.Tensor, radius: float) -> GraphBatch:
    """GraphBatch of B environments (`x [B, N, F]`, `pos [B, N, 2]`): edges j -> i within `radius`, no self
    loops; edge features: relative position (source - target) and distance."""
    return build_graph(x, pos, "radius", radius=radius)


def _backbone(spec: str, seed: int = 0) -> torch.nn.Module:
    torch.manual_seed(seed)
    name, options = SPECS[spec]
    return build_backbone(name, F, D, options).eval()


def _team(b: int, n: int, seed: int, neighbours: float = 6.0) -> tuple[torch.Tensor, torch.Tensor, float]:
    """Random features and positions at a density of about `neighbours` robots within radius 1."""
    g = torch.Generator().manual_seed(seed)
    side = math.sqrt(max(n, 1) * math.pi / neighbours)
    return torch.randn(b, n, F, generator=g), torch.rand(b, n, 2, generator=g) * side, 1.0


@pytest.mark.parametrize("spec", SPECS)
@pytest.mark.parametrize("n", [1, 5, 500])
def test_any_team_size(spec, n):
    net = _backbone(spec)
    x, pos, radius = _team(2, n, seed=n)
    graph = radius_graph(x, pos, radius)
    with torch.no_grad():
        out = net(graph)
    assert out.shape == (2 * n, net.out_dim) and torch.isfinite(out).all()


@pytest.mark.parametrize("spec", SPECS)
def test_a_robot_with_no_neighbours_acts_on_its_own_state(spec):
    net = _backbone(spec)
    x, pos, _ = _team(1, 4, seed=1)
    graph = radius_graph(x, pos, radius=1e-6)
    assert graph.num_edges == 0
    with torch.no_grad():
        out = net(graph)
        x2 = x.clone()
        x2[0, 2] += 1.0
        out2 = net(radius_graph(x2, pos, radius=1e-6))
    assert torch.isfinite(out).all()
    assert not torch.allclose(out[2], out2[2])  # its own features reach its output
    assert torch.allclose(out[[0, 1, 3]], out2[[0, 1, 3]])  # and nobody else's


@pytest.mark.parametrize("spec", SPECS)
def test_permuting_robots_permutes_outputs(spec):
    net = _backbone(spec)
    x, pos, radius = _team(3, 12, seed=2)
    perm = torch.randperm(12, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        out = net(radius_graph(x, pos, radius)).reshape(3, 12, -1)
        out_perm = net(radius_graph(x[:, perm], pos[:, perm], radius)).reshape(3, 12, -1)
    assert torch.allclose(out[:, perm], out_perm, atol=1e-5)


@pytest.mark.parametrize("spec", SPECS)
def test_a_robot_more_than_k_hops_away_does_not_change_the_output(spec):
    """Robots on a line 1 apart, radius 1.1: a chain, robot j is j hops from robot 0."""
    net = _backbone(spec)
    n = 8
    g = torch.Generator().manual_seed(4)
    x = torch.randn(1, n, F, generator=g)
    pos = torch.stack([torch.arange(n, dtype=torch.float), torch.zeros(n)], dim=-1).unsqueeze(0)

    def out_at_robot_0(moved: int, move: bool = True) -> torch.Tensor:
        x2, pos2 = x.clone(), pos.clone()
        x2[0, moved] += 2.0
        if move:
            pos2[0, moved, 1] += 0.3  # keeps the chain, changes its edges' features
        graph = radius_graph(x2, pos2, 1.1)
        assert graph.num_edges == 2 * (n - 1)
        with torch.no_grad():
            return net(graph)[0]

    with torch.no_grad():
        base = net(radius_graph(x, pos, 1.1))[0]
    # GCN's normalization 1/sqrt(deg_i deg_j) reads each neighbour's (weighted) degree, which its
    # own neighbours' edges set: a K-layer GCN hears a robot K + 1 hops away through the edges
    # that robot changes, though not its features.
    reach = HOPS + 1 if spec == "gnn-gcn" else HOPS
    for far in range(reach + 1, n):
        assert torch.allclose(out_at_robot_0(far), base, atol=1e-6), f"robot {far} hops away changed it"
    for far in range(HOPS + 1, n):
        assert torch.allclose(out_at_robot_0(far, move=False), base, atol=1e-6), f"robot {far}'s features did"
    if SPECS[spec][0] not in NODE_ONLY:  # the graph models do hear a robot K hops away
        assert not torch.allclose(out_at_robot_0(HOPS), base, atol=1e-6)


def test_gnn_options_reach_the_layers():
    from torch_geometric.nn import GATConv, GCNConv, GraphConv, TransformerConv

    net = build_backbone("gnn", F, D, {"conv": "graphconv", "hidden": [32, 16, 8], "aggr": "mean"})
    assert [type(c) for c in net.convs] == [GraphConv] * 3 and net.convs[0].aggr == "mean" and net.out_dim == 8
    paper = build_backbone("gnn", F, D, {"preset": "transformer_mlp"})
    assert [type(c) for c in paper.convs] == [TransformerConv] * 3 and len(paper.head) == 4 and paper.out_dim == 32
    options = {"conv": "gat", "heads": 3, "edge_features": False, "self_loops": False, "residual": False}
    gat = build_backbone("gnn", F, D, options)
    assert isinstance(gat.convs[0], GATConv) and gat.convs[0].heads == 3 and gat.convs[0].lin_edge is None
    x, pos, _ = _team(1, 3, seed=5)
    moved = x.clone()
    moved[0, 0] += 1.0
    with torch.no_grad():  # neither self loops nor root weight: a lonely robot's own state is lost
        assert torch.allclose(gat(radius_graph(x, pos, 1e-6)), gat(radius_graph(moved, pos, 1e-6)))
    gcn = build_backbone("gnn", F, D, {"conv": "gcn", "residual": False})
    assert isinstance(gcn.convs[0], GCNConv) and gcn.skips is None

    # Edge features reach every conv (gcn/graphconv as one learned weight per edge), and only when asked.
    x, pos, radius = _team(1, 30, seed=5)
    graph = radius_graph(x, pos, radius)
    shifted = GraphBatch(**{**graph.__dict__, "edge_attr": graph.edge_attr + 1.0})
    for conv in CONVS:
        for edge_features in (True, False):
            net = build_backbone("gnn", F, D, {"conv": conv, "edge_features": edge_features})
            with torch.no_grad():
                same = torch.allclose(net(graph), net(shifted))
            assert same != edge_features, (conv, edge_features)


def test_graphnet_shares_core_weights_over_steps_and_gives_edge_latents():
    sizes = {}
    for steps in (1, 4):
        torch.manual_seed(0)
        net = build_backbone("graphnet", F, D, {"steps": steps, "latent": 8, "out_dim": 6})
        sizes[steps] = sum(p.numel() for name, p in net.named_parameters() if not name.startswith("output"))
        assert net.output[0].in_features == (steps + 1) * 8  # K + 1 decoded outputs, concatenated
    assert sizes[1] == sizes[4]
    x, pos, radius = _team(2, 20, seed=6)
    graph = radius_graph(x, pos, radius)
    for core in ("mlp", "linear"):
        net = build_backbone("graphnet", F, D, {"core": core, "latent": 8, "out_dim": 6})
        node_out, edge_latent = net.forward_with_edges(graph)
        assert node_out.shape == (40, 6) and edge_latent.shape == (graph.num_edges, 8)
        assert torch.allclose(node_out, net(graph))
    linear = build_backbone("graphnet", F, D, {"core": "linear"})
    assert linear.edge_encoder is None and isinstance(linear.node_update, torch.nn.Linear)


def test_graphnet_with_zero_steps_decodes_every_node_alone():
    """K = 0: a node's output depends on its own features only (no message crosses an edge)."""
    x, pos, radius = _team(2, 20, seed=7)
    graph = radius_graph(x, pos, radius)
    torch.manual_seed(0)
    net = build_backbone("graphnet", F, D, {"steps": 0, "latent": 8, "out_dim": 6})
    assert net.output[0].in_features == 8
    out = net(graph)
    changed = graph.x.clone()
    changed[1:] += 1.0  # every node but node 0
    graph.x = changed
    assert torch.equal(net(graph)[0], out[0]) and not torch.allclose(net(graph)[1:], out[1:])


def test_bad_options_name_the_field_and_the_allowed_values():
    cases = [
        ({"conv": "sage"}, "model.options.conv: unknown 'sage'; allowed: gcn, graphconv, gat, gatv2, transformer"),
        ({"conv": "gat", "activation": "swish"}, "model.options.activation"),
        ({"hidden": []}, "model.options.hidden"),
        ({"aggr": "median"}, "model.options.aggr"),
        ({"backbone": "resnet"}, "model.options.backbone: unknown backbone 'resnet'; allowed: .*gnn, graphnet, mlp"),
        ({"backbone": "graphnet", "core": "gru"}, "model.options.core: unknown 'gru'; allowed: mlp, linear"),
        ({"backbone": "graphnet", "steps": -1}, "model.options.steps"),
        ({"backbone": "mlp", "conv": "gat"}, "model.options.conv: unknown key"),
        ({"preset": "huge"}, "model.options.preset"),
    ]
    for options, message in cases:
        with pytest.raises(ConfigError, match=message):
            build_model("gnn_q", F, D, 9, options)
    assert set(BACKBONES.names()) >= {"gnn", "graphnet", "mlp"} and {"gat_q", "gnn_q"} <= set(MODELS.names())


def test_gat_q_is_the_gat_preset_of_gnn_q_and_loads_the_first_layout():
    x, pos, radius = _team(2, 6, seed=7)
    graph = radius_graph(x, pos, radius)
    torch.manual_seed(0)
    gat_q = build_model("gat_q", F, D, 9, {})
    torch.manual_seed(0)
    gnn_q = build_model("gnn_q", F, D, 9, {"conv": "gat", "hidden": [32, 32, 32], "head": [32]})
    assert torch.equal(gat_q(graph), gnn_q(graph))
    # The first GATQNet stored `convs.*` and `head.{0,2}.*` (Linear 32, act, Linear -> Q).
    first = {}
    for key, value in gat_q.state_dict().items():
        key = key.removeprefix("backbone.").replace("out.", "head.2.")
        first[key] = value
    assert any(k.startswith("convs.") for k in first) and "head.2.weight" in first
    fresh = build_model("gat_q", F, D, 9, {})
    fresh.load_state_dict(first)
    assert torch.equal(fresh(graph), gat_q(graph))


DQN_MODELS = {
    **{conv: ("gnn_q", f"{{conv: {conv}, hidden: [16, 16], heads: 2}}") for conv in CONVS},
    "transformer-mlp": ("gnn_q", "{preset: transformer_mlp}"),
    "graphnet-mlp": ("gnn_q", "{backbone: graphnet, steps: 2}"),
    "graphnet-linear": ("gnn_q", "{backbone: graphnet, core: linear, steps: 2}"),
    "mlp": ("gnn_q", "{backbone: mlp}"),
    "gat_q": ("gat_q", "{preset: thesis}"),
}


@pytest.mark.parametrize("model", DQN_MODELS)
def test_dqn_trains_with_every_model_by_a_config_change(model):
    name, options = DQN_MODELS[model]
    root = Path(__file__).resolve().parents[1]
    config = load_config(
        root / "configs" / "t1_go_to_position.yaml",
        [
            f"model.name={name}",
            f"model.options={options}",
            "task.num_envs=4",
            "task.n_agents=3",
            "task.topology=radius",
            "learner.options.learning_starts=16",
            "learner.options.batch_size=16",
            "learner.options.lr=0.01",
        ],
    )
    torch.manual_seed(0)
    env = build_task(config.task, seed=0)
    net = build_policy_net(config, env)
    before = [p.detach().clone() for p in net.parameters()]
    dqn = build_learner(config, env, net)
    dqn.start(0)
    losses = [dqn.iterate().loss for _ in range(6)]
    losses = [loss for loss in losses if loss is not None]
    assert len(losses) >= 3 and all(math.isfinite(loss) for loss in losses)
    changed = [not torch.equal(a, b) for a, b in zip(before, net.parameters(), strict=True)]
    assert all(changed), f"{changed.count(False)} of {len(changed)} parameter tensors did not change"


@pytest.mark.parametrize("edge_features", [False, True])
@pytest.mark.parametrize("self_loops", [True, False])
@pytest.mark.parametrize("heads", [1, 2])
def test_gat_on_complete_teams_is_the_same_layer_dense(self_loops, heads, edge_features):
    """A full-topology batch without landmarks is marked `complete_team`; gat then runs per environment
    on [B, n, n]: the same outputs and gradients as on the edge list."""
    from dataclasses import replace

    from swarmgnn.graphs import EntityGraphBuilder
    from swarmgnn.graphs.masks import mask_graph_edges

    gen = torch.Generator().manual_seed(3)
    obs = {"agent_x": torch.randn(5, 4, 6, generator=gen), "agent_pos": torch.rand(5, 4, 2, generator=gen)}
    graph = EntityGraphBuilder(6, topology="full")(obs)
    assert graph.complete_team == 4
    assert EntityGraphBuilder(6, topology="radius", comm_range=2.0)(obs).complete_team is None
    assert mask_graph_edges(graph, torch.ones(graph.num_edges, dtype=torch.bool)).complete_team is None
    torch.manual_seed(0)
    options = {"conv": "gat", "hidden": [16, 16], "heads": heads, "edge_features": edge_features}
    options["self_loops"] = self_loops
    net = build_backbone("gnn", graph.x.shape[1], graph.edge_attr.shape[1], {**options, "residual": True})
    results = []
    for batch in (graph, replace(graph, complete_team=None)):
        x = batch.x.clone().requires_grad_(True)
        out = net(replace(batch, x=x))
        (out * torch.linspace(-1, 1, out.numel()).view_as(out)).sum().backward()
        results.append([out, x.grad, *(p.grad.clone() for p in net.parameters())])
        net.zero_grad()
    for dense, sparse in zip(*results, strict=True):
        torch.testing.assert_close(dense, sparse, rtol=1e-5, atol=1e-5)
