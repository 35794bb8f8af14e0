"""Controllers that see the whole state (experts and baselines), registered by name."""

from swarmgnn.core.registry import Registry
from swarmgnn.experts.baselines import GoalSeekingExpert, IdleExpert, RandomExpert

EXPERTS: Registry[type] = Registry("expert")
EXPERTS.register("random", "uniformly random action for every robot")(RandomExpert)
EXPERTS.register("idle", "never moves (action 0); normalized return 0")(IdleExpert)
EXPERTS.register("goal_seeking", "drives each robot straight at the goal, braking; normalized return 1")(
    GoalSeekingExpert
)

__all__ = ["EXPERTS", "GoalSeekingExpert", "IdleExpert", "RandomExpert"]
