"""Coverage and exploration of a waypoint graph (Tolstaya et al., spatial GNNs): maps, windows, the env."""

from swarmgnn.envs.coverage.env import METRICS, CoverageEnv
from swarmgnn.envs.coverage.task import CoverageTask

__all__ = ["METRICS", "CoverageEnv", "CoverageTask"]
