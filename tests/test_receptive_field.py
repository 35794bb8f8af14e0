"""The receptive field of K message-passing rounds, and the Graph Network run on it (`forward_at`)
against its plain definition on the whole graph."""

import pytest
import torch
from torch_geometric.utils import scatter

from swarmgnn.experiment.build import build_policy_net, build_task
from swarmgnn.experiment.config import load_config
from swarmgnn.graphs import build_graph
from swarmgnn.graphs.receptive import receptive_field
from swarmgnn.models import build_backbone
from swarmgnn.models.actor_critic import robot_rows

F, D = 5, 3


def test_a_chain_keeps_the_nodes_and_edges_within_k_hops_nearest_first():
    # 0 <-> 1 <-> 2 <-> 3 <-> 4, edge ids in this order: 0->1, 1->0, 1->2, 2->1, 2->3, 3->2, 3->4, 4->3
    pairs = [(0, 1), (1, 0), (1, 2), (2, 1), (2, 3), (3, 2), (3, 4), (4, 3)]
    edge_index = torch.tensor(pairs).t()
    field = receptive_field(edge_index, 5, torch.tensor([4, 4]), hops=2)
    assert field.node_order.tolist() == [4, 3, 2]
    assert field.node_counts == (3, 2, 1)  # round 0: within 2 hops; round 1: within 1; round 2: the target
    assert field.edge_order.tolist() == [6, 4, 7]  # into 4 (3->4), then into 3 (2->3, 4->3)
    assert field.edge_counts == (3, 3, 1)
    assert field.edge_index.tolist() == [[1, 2, 0], [0, 1, 1]]  # in the new ids 4 -> 0, 3 -> 1, 2 -> 2
    assert field.target_rows.tolist() == [0, 0]
    whole = receptive_field(edge_index, 5, torch.tensor([0]), hops=10)  # stops once all are reached
    assert whole.node_order.tolist() == [0, 1, 2, 3, 4] and whole.node_counts[-5:] == (5, 4, 3, 2, 1)
    alone = receptive_field(edge_index, 5, torch.tensor([2]), hops=0)
    assert alone.node_order.tolist() == [2] and alone.edge_order.numel() == 0 and alone.edge_counts == (0,)


def plain_graphnet(net: torch.nn.Module, graph) -> torch.Tensor:
    """Encode-process-decode as defined, on every node and edge: edge update on `[e, h_src, h_dst]`."""
    src, dst = graph.edge_index
    h = net.node_encoder(graph.x)
    mlp = net.config.core == "mlp"
    e = net.edge_encoder(graph.edge_attr) if mlp else None
    decoded = [net.decoder(h)]
    for _ in range(net.config.steps):
        e = net.edge_update(torch.cat([e, h[src], h[dst]], dim=-1)) if mlp else h[src]
        aggregated = scatter(e, dst, dim=0, dim_size=graph.num_nodes, reduce=net._reduce)
        h = net.node_update(torch.cat([h, aggregated], dim=-1))
        decoded.append(net.decoder(h))
    return net.output(torch.cat(decoded, dim=-1))


@pytest.mark.parametrize(
    "options",
    [
        {"steps": 3},
        {"steps": 3, "aggr": "max"},
        {"steps": 2, "aggr": "sum"},
        {"steps": 4, "core": "linear"},
        {"steps": 0},
    ],
)
def test_graphnet_on_the_receptive_field_gives_the_whole_graphs_values_and_gradients(options):
    g = torch.Generator().manual_seed(3)
    x, pos = torch.randn(3, 40, F, generator=g), torch.rand(3, 40, 2, generator=g) * 4.0
    graph = build_graph(x, pos, "radius", radius=1.0)
    graph.edge_attr = torch.cat([graph.edge_attr, torch.randn(graph.num_edges, D - 3, generator=g)], dim=-1)
    torch.manual_seed(0)
    net = build_backbone("graphnet", F, D, {"latent": 8, "out_dim": 6, **options})
    nodes = torch.tensor([0, 7, 7, 45, 119, 80])
    reference = plain_graphnet(net, graph)
    assert torch.allclose(net(graph), reference, atol=1e-5)
    at = net.forward_at(graph, nodes)
    assert torch.allclose(at, reference[nodes], atol=1e-5)
    weights = torch.randn(at.shape, generator=g)
    grads = []
    for out in (at, plain_graphnet(net, graph)[nodes]):
        net.zero_grad()
        (out * weights).sum().backward()
        grads.append([p.grad.clone() if p.grad is not None else torch.zeros_like(p) for p in net.parameters()])
    for mine, plain in zip(*grads, strict=True):
        assert torch.allclose(mine, plain, atol=1e-4)
    if options["steps"]:
        far = receptive_field(graph.edge_index, graph.num_nodes, nodes, options["steps"]).node_order.numel()
        assert far < graph.num_nodes  # the test covers a field smaller than the graph


def test_the_coverage_policy_reads_the_backbone_only_where_its_head_and_value_do():
    config = load_config("configs/cov_gn_bc.yaml", ["task.num_envs=3", "model.options.actor.steps=3"])
    env = build_task(config.task, seed=1)
    torch.manual_seed(0)
    net = build_policy_net(config, env)
    graph = env.graph_builder(env.reset(seed=1))
    dist, value = net.distribution_and_value(graph)
    whole = net.actor_backbone(graph)
    expected = net.head(robot_rows(whole, graph.agent_index), graph, whole)
    assert torch.allclose(dist.logits, expected.logits, atol=1e-5)
    assert torch.allclose(value, net.value_head(robot_rows(whole, graph.agent_index)), atol=1e-5)
    assert (
        receptive_field(graph.edge_index, graph.num_nodes, net.head.read_nodes(graph), 3).node_counts[0]
        < graph.num_nodes
    )
