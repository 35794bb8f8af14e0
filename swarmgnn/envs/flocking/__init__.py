"""Point-mass flocking with delayed multi-hop communication (Tolstaya et al., CoRL 2019)."""

from swarmgnn.envs.flocking.env import METRICS, PointFlockingEnv, PointFlockingTask
from swarmgnn.envs.flocking.graph import FlockingGraphBuilder, comm_edges

__all__ = ["METRICS", "FlockingGraphBuilder", "PointFlockingEnv", "PointFlockingTask", "comm_edges"]
