"""Controllers that see the whole state (experts and baselines), registered by name.

Each entry is a factory `(action_space, seed) -> Expert`; only the random baseline draws random
numbers, the others ignore the seed.
"""

from collections.abc import Callable
from functools import partial

from swarmgnn.core.env import Expert
from swarmgnn.core.registry import Registry
from swarmgnn.core.spaces import ActionSpace, EdgeChoiceActions
from swarmgnn.experts.assignment import AssignmentExpert
from swarmgnn.experts.baselines import (
    GoalSeekingExpert,
    IdleExpert,
    NearestTaskExpert,
    ObstacleAvoidingExpert,
    RandomExpert,
)
from swarmgnn.experts.communication import (
    BestResponseExpert,
    MSTExpert,
    RandomFloodingExpert,
    RoundRobinExpert,
    SchedulerExpert,
)
from swarmgnn.experts.coverage import GreedyCoverageExpert, RandomCandidateExpert, greedy
from swarmgnn.experts.flocking import CentralizedFlockingExpert, LocalFlockingExpert
from swarmgnn.experts.potential_field import PotentialFieldExpert
from swarmgnn.experts.routing import VRPCoverageExpert, vrp_ortools, vrp_pyvrp

ExpertFactory = Callable[[ActionSpace, int], Expert]
EXPERTS: Registry[ExpertFactory] = Registry("expert")


def _deterministic(expert_class: Callable[[ActionSpace], Expert]) -> ExpertFactory:
    def make(action_space: ActionSpace, seed: int) -> Expert:
        return expert_class(action_space)

    return make


def _flocking(expert_class: Callable[..., Expert], cutoff: str) -> ExpertFactory:
    def make(action_space: ActionSpace, seed: int) -> Expert:
        return expert_class(action_space, cutoff=cutoff)

    return make


def _random(action_space: ActionSpace, seed: int) -> Expert:
    if isinstance(action_space, EdgeChoiceActions):
        return RandomCandidateExpert(action_space, seed=seed)
    return RandomExpert(action_space, seed=seed)  # type: ignore[arg-type]


EXPERTS.register("random", "uniformly random action for every robot (coverage: a random candidate)")(_random)
EXPERTS.register(
    "flocking_central", "point_flocking, gym-flock's: velocity consensus over all robots, potential within comm_range"
)(_deterministic(CentralizedFlockingExpert))
EXPERTS.register(
    "flocking_central_sqrt_r", "flocking_central with gym-flock's potential_grad cutoff as written (r^2 vs r)"
)(_flocking(CentralizedFlockingExpert, cutoff="sqrt_radius"))
EXPERTS.register("flocking_central_all_pairs", "flocking_central with the potential over every pair (dense, O(N^2))")(
    _flocking(CentralizedFlockingExpert, cutoff="all_pairs")
)
EXPERTS.register(
    "flocking_cohesive",
    "flocking_central with the potential's minimum at 0.7 comm_range: attracts between 0.7 r and r (a K-hop teacher)",
)(_deterministic(partial(CentralizedFlockingExpert, spacing=0.7)))
EXPERTS.register("flocking_local", "point_flocking: both sums over the neighbours within comm_range (Tanner 2003)")(
    _deterministic(LocalFlockingExpert)
)
EXPERTS.register("flocking_local_sqrt_r", "flocking_local with gym-flock's potential_grad cutoff as written")(
    _flocking(LocalFlockingExpert, cutoff="sqrt_radius")
)
EXPERTS.register("potential_field", "T2 flocking: nearest robot onto the goal, the rest on springs at 0.15")(
    _deterministic(PotentialFieldExpert)
)
EXPERTS.register("idle", "never moves (action 0); normalized return 0")(_deterministic(IdleExpert))
EXPERTS.register("goal_seeking", "drives each robot straight at the goal, braking; normalized return 1")(
    _deterministic(GoalSeekingExpert)
)
EXPERTS.register("obstacle_avoiding", "goal-seeking that detours around T3's obstacle (ignores other robots)")(
    _deterministic(ObstacleAvoidingExpert)
)
EXPERTS.register(
    "nearest_task", "task_allocation: each robot drives at its nearest open task, braking (ignores boxes, robots)"
)(_deterministic(NearestTaskExpert))
EXPERTS.register(
    "assignment",
    "task_allocation: optimal robot-to-open-task assignment by path length around the boxes, re-solved each step",
)(_deterministic(AssignmentExpert))
EXPERTS.register(
    "coverage_greedy", "coverage: one hop toward the nearest unvisited waypoint (within the task's horizon)"
)(greedy)
EXPERTS.register(
    "vrp_ortools",
    "coverage: the paper's vehicle-routing expert on OR-Tools (PATH_CHEAPEST_ARC), re-solved each step in the horizon",
)(vrp_ortools)
EXPERTS.register(
    "round_robin", "data_distribution: at step t robot t mod (N-1) exchanges with the robot nearest the origin"
)(_deterministic(RoundRobinExpert))


def _with_seed(expert_class: Callable[..., Expert]) -> ExpertFactory:
    def make(action_space: ActionSpace, seed: int) -> Expert:
        return expert_class(action_space, seed=seed)

    return make


EXPERTS.register("mst", "data_distribution: exchange with the minimum-spanning-tree parent with probability 0.08")(
    _with_seed(MSTExpert)
)
EXPERTS.register(
    "random_flooding", "data_distribution: push to a random robot with probability 0.06 (run it with protocol: push)"
)(_with_seed(RandomFloodingExpert))
EXPERTS.register(
    "aoi_scheduler",
    "data_distribution: centralized, sees every buffer: the two-way exchanges of most AoI removed that all pass SINR",
)(_deterministic(SchedulerExpert))
EXPERTS.register(
    "aoi_best_response",
    "data_distribution: each robot's one-step best answer, by the team's AoI, to its teammates' actions (DAgger)",
)(_deterministic(BestResponseExpert))
EXPERTS.register(
    "velocity_scheduler",
    "data_distribution: the centralized scheduler by velocity disagreement settled (flocking on relayed velocities)",
)(_deterministic(partial(SchedulerExpert, score="velocity")))
EXPERTS.register("vrp_pyvrp", "coverage: the same prize-collecting routing problem solved by PyVRP")(vrp_pyvrp)
# The default VRP expert is the one that covers more on the same episodes: PyVRP (docs/results/coverage.md).
EXPERTS.register("vrp", "coverage: the default VRP expert, vrp_pyvrp (it covers more than vrp_ortools)")(vrp_pyvrp)

__all__ = [
    "AssignmentExpert",
    "BestResponseExpert",
    "CentralizedFlockingExpert",
    "EXPERTS",
    "ExpertFactory",
    "GoalSeekingExpert",
    "GreedyCoverageExpert",
    "IdleExpert",
    "LocalFlockingExpert",
    "MSTExpert",
    "NearestTaskExpert",
    "ObstacleAvoidingExpert",
    "PotentialFieldExpert",
    "RandomExpert",
    "RandomFloodingExpert",
    "RoundRobinExpert",
    "SchedulerExpert",
    "VRPCoverageExpert",
]
