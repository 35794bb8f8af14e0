"""Graphs from positions: full and radius edge sets, typed robot + landmark graphs."""

from swarmgnn.graphs.entity import EntityGraphBuilder
from swarmgnn.graphs.pairs import full_pairs, radius_pairs

__all__ = ["EntityGraphBuilder", "full_pairs", "radius_pairs"]
