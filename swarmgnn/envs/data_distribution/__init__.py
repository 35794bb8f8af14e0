"""Data distribution in a robot mesh network (Tolstaya et al., learning connectivity): radio, buffers, the env."""

from swarmgnn.envs.data_distribution.env import METRICS, DataDistributionEnv
from swarmgnn.envs.data_distribution.task import DataDistributionTask

__all__ = ["METRICS", "DataDistributionEnv", "DataDistributionTask"]
