"""Graphs from positions: full, radius (dense or cell list) and kNN edge sets, edge features,
typed robot + landmark graphs, communication masks."""

from swarmgnn.graphs.build import build_graph
from swarmgnn.graphs.entity import EntityGraphBuilder
from swarmgnn.graphs.features import edge_features
from swarmgnn.graphs.full import full_edges
from swarmgnn.graphs.knn import knn_edges
from swarmgnn.graphs.masks import drop_edges, drop_graph_edges, mask_edges, mask_graph_edges
from swarmgnn.graphs.pairs import full_pairs, radius_pairs
from swarmgnn.graphs.radius import open_radius_edges, radius_edges, radius_edges_with_stats

__all__ = [
    "EntityGraphBuilder",
    "build_graph",
    "drop_edges",
    "drop_graph_edges",
    "edge_features",
    "full_edges",
    "full_pairs",
    "knn_edges",
    "mask_edges",
    "mask_graph_edges",
    "open_radius_edges",
    "radius_edges",
    "radius_edges_with_stats",
    "radius_pairs",
]
