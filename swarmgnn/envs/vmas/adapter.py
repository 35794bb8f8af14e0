"""`VmasTeamEnv`: a VMAS environment seen as a batched `TeamEnv` with graph observations."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from typing import Any

import torch
import vmas
from torch import Tensor
from vmas.simulator.environment import Environment

from swarmgnn.core.env import Observation, StepResult
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.seeding import numpy_random_from, numpy_random_state, python_random_from, python_random_state
from swarmgnn.core.spaces import ActionSpace, ContinuousActions, DiscreteActions
from swarmgnn.envs.vmas.swarm import GoToPosition
from swarmgnn.graphs.entity import EntityGraphBuilder

# The physical state VMAS keeps per entity (agents add the communication, force and torque) and
# per agent action; None where a scenario does not use it.
ENTITY_STATE = ("pos", "vel", "rot", "ang_vel", "c", "force", "torque")
ACTION_STATE = ("u", "c")


class VmasTeamEnv:
    """B VMAS environments of one swarm scenario, stepped together.

    Observations are `{"agent_x" [B, N, F], "agent_pos" [B, N, 2]}` plus, where the
    scenario has landmarks, `{"landmark_x" [B, L, Fl], "landmark_pos" [B, L, 2]}`;
    `graph_builder` turns them into a `GraphBatch`. Episodes last `max_steps` steps
    (truncated), or end earlier (terminated) where a scenario with `done_terminates` says
    `done()`; finished ones are reset inside `step`.

    Args:
        scenario: a swarm scenario instance (fresh; VMAS builds its world).
        num_envs: B. n_agents: N.
        topology, comm_range, landmark_range, agent_id_feature, typed_edges: graph settings
            (see `EntityGraphBuilder`); `knn_k` is k of the "knn" topology and
            `max_neighbours` caps each robot's robot neighbours (set them under
            `task.options` in a config).
        scenario_kwargs: what `make_world` gets besides `n_agents`: the scenario's settings
            (`{"options": GoToPositionOptions(...)}` for swarmgnn's scenarios, VMAS's keyword
            settings for VMAS's own).
        continuous_actions: each robot acts with a force `[B, N, 2]` in `[-u_range, u_range]` per
            axis (`ContinuousActions(2, -u_range, u_range)`, u_range the robots'); otherwise one of
            the 9 pushes of the 3x3 grid (`DiscreteActions(9)`).

    A scenario may add observation tensors of its own (image crops, say) through an
    `extra_observations() -> {key: [B, N, ...]}` method; they join every observation.
    """

    def __init__(
        self,
        scenario: GoToPosition,
        num_envs: int,
        n_agents: int,
        device: str | torch.device = "cpu",
        seed: int = 0,
        max_steps: int = 100,
        topology: str = "full",
        comm_range: float = 0.5,
        landmark_range: float | None = None,
        agent_id_feature: bool = False,
        typed_edges: bool = False,
        knn_k: int = 4,
        max_neighbours: int | None = None,
        scenario_kwargs: Mapping[str, object] | None = None,
        continuous_actions: bool = False,
    ) -> None:
        self.device = torch.device(device)
        # VMAS draws resets from one RNG state shared by all its environments; each adapter
        # keeps a state of its own so that, e.g., validation episodes do not reseed training.
        self._rng_state = list(Environment.vmas_random_state)
        try:
            with self._own_rng():
                self.env = vmas.make_env(
                    scenario=scenario,
                    num_envs=num_envs,
                    device=self.device,
                    continuous_actions=continuous_actions,
                    seed=seed,
                    n_agents=n_agents,
                    **dict(scenario_kwargs or {}),
                )
        except (ValueError, TypeError) as err:  # VMAS's own scenarios check their keyword settings
            raise ConfigError("task.options", str(err).splitlines()[0]) from None
        self.scenario = scenario
        self.num_envs = num_envs
        self.n_agents = n_agents
        self.max_steps = max_steps
        self.action_space: ActionSpace = DiscreteActions(9)
        if continuous_actions:
            u_range = float(self.env.agents[0].u_range)
            self.action_space = ContinuousActions(2, -u_range, u_range)
        agent_dim = int(scenario.observation(self.env.agents[0]).shape[-1])
        self.graph_builder = EntityGraphBuilder(
            agent_dim=agent_dim,
            landmark_dim=scenario.landmark_dim,
            topology=topology,
            comm_range=comm_range,
            landmark_range=landmark_range,
            agent_id_feature=agent_id_feature,
            typed_edges=typed_edges,
            k=knn_k,
            max_neighbours=max_neighbours,
        )
        # How each metric is reduced over an episode ("sum" or "last"); the values of each step come
        # from the scenario's `current_metrics()`, computed once per step in its post_step.
        self._metric_modes = {name: mode for name, (_, mode) in scenario.step_metrics().items()}
        self.metric_names = tuple(self._metric_modes)
        self._steps = torch.zeros(num_envs, dtype=torch.long, device=self.device)
        self._return = torch.zeros(num_envs, device=self.device)
        self._sums = {name: torch.zeros(num_envs, device=self.device) for name in self.metric_names}

    @contextlib.contextmanager
    def _own_rng(self) -> Iterator[None]:
        shared = Environment.vmas_random_state
        others = list(shared)
        shared[:] = self._rng_state
        try:
            yield
        finally:
            self._rng_state = list(shared)
            shared[:] = others

    def _observe(self, agent_obs: list[Tensor]) -> Observation:
        obs = {"agent_x": torch.stack(agent_obs, dim=1), "agent_pos": self.scenario.positions()}
        if self.scenario.landmark_dim:
            obs["landmark_x"], obs["landmark_pos"] = self.scenario.landmark_features()
        extra = getattr(self.scenario, "extra_observations", None)
        if extra is not None:
            obs.update(extra())
        return obs

    def reset(self, seed: int | None = None) -> Observation:
        with self._own_rng():
            if seed is not None:
                self.env.seed(seed)
            agent_obs = self.env.reset()
        self._steps.zero_()
        self._return.zero_()
        for value in self._sums.values():
            value.zero_()
        return self._observe(agent_obs)

    def state(self) -> dict[str, Tensor]:
        return self.scenario.team_state()

    def get_state(self) -> dict[str, Any]:
        """Everything that decides the next steps, as copies:

        - `entities`: per VMAS entity (in the world's order, with its `name`): its physical `state`
          (`pos`, `vel` `[B, 2]`, `rot`, `ang_vel` `[B, 1]`; agents' `c`, `force`, `torque`), an agent's
          last `action` (`u`, `c`), and the tensors a scenario keeps on the entity (`attributes`:
          e.g. navigation's `pos_shaping [B]`);
        - `scenario`: the scenario's tensor attributes and dicts of tensors (the goal, obstacle and
          start positions live on the entities; here: the reward potentials `_prev`, the team
          reward of the step, navigation's reward terms);
        - `vmas_steps [B]`, VMAS's own step counter; `steps [B]`, `return [B]`, `sums {metric: [B]}`,
          the adapter's counters and running sums;
        - `rng`: this env's VMAS random state (torch `[S] uint8`, numpy and python as tensors).
        """
        entities = []
        for entity in self.scenario.world.entities:
            item: dict[str, Any] = {"name": entity.name, "state": _fields(entity.state, ENTITY_STATE)}
            if getattr(entity, "action", None) is not None:
                item["action"] = _fields(entity.action, ACTION_STATE)
            item["attributes"] = _tensor_attributes(entity, public=True)
            entities.append(item)
        torch_state, numpy_state, python_state = self._rng_state
        return {
            "entities": entities,
            "scenario": _tensor_attributes(self.scenario, public=False),
            "vmas_steps": self.env.steps.clone(),
            "steps": self._steps.clone(),
            "return": self._return.clone(),
            "sums": {name: value.clone() for name, value in self._sums.items()},
            "rng": {
                "torch": torch_state.clone(),
                "numpy": numpy_random_state(numpy_state),
                "python": python_random_state(python_state),
            },
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from `get_state()` of an env of the same spec (same scenario, sizes, options)."""
        entities = self.scenario.world.entities
        names = [item["name"] for item in state["entities"]]
        if names != [entity.name for entity in entities]:
            raise ValueError(f"a state of the entities {names}; this env has {[e.name for e in entities]}")
        device = self.device
        for entity, item in zip(entities, state["entities"], strict=True):
            for name, value in item["state"].items():
                setattr(entity.state, name, value.to(device).clone())
            for name, value in item.get("action", {}).items():
                setattr(entity.action, name, value.to(device).clone())
            for name, value in item["attributes"].items():
                setattr(entity, name, _copy(value, device))
        for name, value in state["scenario"].items():
            setattr(self.scenario, name, _copy(value, device))
        self.env.steps = state["vmas_steps"].to(device).clone()
        self._steps = state["steps"].to(device).clone()
        self._return = state["return"].to(device).clone()
        self._sums = {name: state["sums"][name].to(device).clone() for name in self.metric_names}
        rng = state["rng"]
        self._rng_state = [rng["torch"].clone(), numpy_random_from(rng["numpy"]), python_random_from(rng["python"])]

    def step(self, actions: Tensor) -> StepResult:
        """Step all B environments with `actions`: `[B, N]` grid pushes (int, in [0, 9)), or forces
        `[B, N, 2]` with continuous actions."""
        per_agent = actions if isinstance(self.action_space, ContinuousActions) else actions.unsqueeze(-1)
        with self._own_rng():  # whatever a scenario draws in a step comes from this env's stream
            agent_obs, rewards, _, _ = self.env.step(list(per_agent.unbind(dim=1)))
        reward = torch.stack(rewards, dim=1)
        team_reward = reward[:, 0] if self.scenario.shared_reward else reward.sum(dim=-1)
        self._steps += 1
        self._return += team_reward
        metrics = self.scenario.current_metrics()
        for name, mode in self._metric_modes.items():
            if mode == "sum":
                self._sums[name] += metrics[name]

        obs = self._observe(agent_obs)
        if getattr(self.scenario, "done_terminates", False):  # a scenario with a terminal state (task_allocation)
            terminated = self.scenario.done().clone()
        else:
            terminated = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        truncated = self._steps >= self.max_steps
        done = terminated | truncated
        info: dict[str, Tensor] = {"team_reward": team_reward}
        final_obs = obs
        if bool(done.any()):
            info["episode_return"] = self._return.clone()
            for name, mode in self._metric_modes.items():
                info[f"metric/{name}"] = (self._sums[name] if mode == "sum" else metrics[name]).clone()
            final_obs = {k: v.clone() for k, v in obs.items()}
            obs = self._reset_done(done)
        return StepResult(obs, reward, terminated, truncated, final_obs, info)

    def _reset_done(self, done: Tensor) -> Observation:
        with self._own_rng():
            if bool(done.all()):
                agent_obs = self.env.reset()
            else:
                # VMAS resets one environment per call; only finished ones are visited.
                for index in done.nonzero().flatten().tolist():
                    self.env.reset_at(index)
                agent_obs = self.env.get_from_scenario(
                    get_observations=True, get_rewards=False, get_infos=False, get_dones=False
                )[0]
        self._steps[done] = 0
        self._return[done] = 0
        for value in self._sums.values():
            value[done] = 0
        return self._observe(agent_obs)


def _fields(obj: object, names: tuple[str, ...]) -> dict[str, Tensor]:
    """Copies of the tensors `obj.NAME` for the `names` it has set (not None)."""
    values = {name: getattr(obj, name, None) for name in names}
    return {name: value.clone() for name, value in values.items() if isinstance(value, Tensor)}


def _tensor_attributes(obj: object, public: bool) -> dict[str, Tensor | dict[str, Tensor]]:
    """Copies of `obj`'s own attributes that are tensors or dicts of tensors (with `public`, only
    those whose names do not start with `_`: VMAS's own entity internals are its constants)."""
    out: dict[str, Tensor | dict[str, Tensor]] = {}
    for name, value in vars(obj).items():
        if public and name.startswith("_"):
            continue
        if isinstance(value, Tensor):
            out[name] = value.clone()
        elif isinstance(value, dict) and value and all(isinstance(v, Tensor) for v in value.values()):
            out[name] = {str(k): v.clone() for k, v in value.items()}
    return out


def _copy(value: Tensor | dict[str, Tensor], device: torch.device) -> Tensor | dict[str, Tensor]:
    if isinstance(value, Tensor):
        return value.to(device).clone()
    return {k: v.to(device).clone() for k, v in value.items()}
