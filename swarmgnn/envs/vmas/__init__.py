"""VMAS scenarios of swarmgnn and the adapter that makes a VMAS env a `TeamEnv`."""

from swarmgnn.envs.vmas.adapter import VmasTeamEnv
from swarmgnn.envs.vmas.swarm import Flocking, GoToPosition, ObstacleAvoidance

__all__ = ["Flocking", "GoToPosition", "ObstacleAvoidance", "VmasTeamEnv"]
