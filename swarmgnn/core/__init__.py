"""Shared types: graphs, the batched team-env and expert protocols, action spaces, errors."""

from swarmgnn.core.env import Expert, GraphBuilder, Observation, StepResult, TeamEnv
from swarmgnn.core.errors import ConfigError, RunError, SwarmgnnError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import DiscreteActions

__all__ = [
    "ConfigError",
    "DiscreteActions",
    "Expert",
    "GraphBatch",
    "GraphBuilder",
    "Observation",
    "RunError",
    "StepResult",
    "SwarmgnnError",
    "TeamEnv",
]
