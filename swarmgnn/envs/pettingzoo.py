"""View any `TeamEnv` with one environment as a PettingZoo `ParallelEnv`."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv
from torch import Tensor

from swarmgnn.core.env import Observation, TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import (
    ActionSpace,
    ContinuousActions,
    DiscreteActions,
    EdgeChoiceActions,
    MultiDiscreteActions,
)


def action_space_of(space: ActionSpace) -> spaces.Space:
    """The gymnasium space of one robot's action: `Discrete(n)`, `Box(low, high, (dim,), float32)`
    or `MultiDiscrete(nvec)`; edge-choice actions are `Discrete(max_candidates)`, the slot among the
    robot's candidate edges (what a slot past its last candidate does is the task's: coverage stays)."""
    if isinstance(space, DiscreteActions):
        return spaces.Discrete(space.n)
    if isinstance(space, EdgeChoiceActions):
        return spaces.Discrete(space.max_candidates)
    if isinstance(space, ContinuousActions):
        return spaces.Box(space.low, space.high, shape=(space.dim,), dtype=np.float32)
    if isinstance(space, MultiDiscreteActions):
        return spaces.MultiDiscrete(list(space.nvec))
    raise ConfigError(
        "action_space",
        f"{space.kind} actions have no PettingZoo space; allowed: discrete, continuous, multi_discrete, edge_choice",
    )


class TeamParallelEnv(ParallelEnv):
    """PettingZoo parallel API over a `TeamEnv` with `num_envs == 1`; robot i is `agent_i`.

    Observations: each robot gets a gymnasium `Dict` of the task's own observation tensors as
    float32 arrays (float32 `Box(-inf, inf)` spaces). A per-robot key (the tensor is `[1, N, ...]`:
    `agent_x`, `agent_pos` of the VMAS tasks, `x`, `pos` of `point_flocking`) gives robot i its row
    `[...]`; every other key (e.g. `landmark_x [1, L, F]`) is given whole, `[L, F]`, to every robot.
    Which keys are per robot is read from the shapes unless `agent_keys` names them (needed where
    a key that is not per robot happens to have N rows, e.g. one landmark and one robot).

    Actions: `Discrete(n)`, `Box(low, high, (dim,), float32)` or `MultiDiscrete(nvec)`, from the
    env's action space (edge choice: `Discrete(max_candidates)`, the robot's candidate slot).
    Rewards are the env's per-robot rewards; `terminations` and `truncations`
    are the env's (the same for every robot: the team's episode ends together), after which
    `agents` is empty. Infos: per robot, the env's `[1]` infos as floats (`team_reward`; at the
    episode's end `episode_return` and `metric/...`).
    """

    metadata = {"name": "swarmgnn_team_v0", "render_modes": []}

    def __init__(self, env: TeamEnv, agent_keys: Collection[str] | None = None) -> None:
        if env.num_envs != 1:
            raise ConfigError("num_envs", f"the PettingZoo view needs exactly 1 environment, got {env.num_envs}")
        self.env = env
        self.possible_agents = [f"agent_{i}" for i in range(env.n_agents)]
        self.agents = list(self.possible_agents)
        self._action_space = action_space_of(env.action_space)
        obs = env.reset(seed=0)
        if agent_keys is None:
            agent_keys = [k for k, v in obs.items() if v.dim() >= 2 and v.shape[1] == env.n_agents]
        unknown = set(agent_keys) - set(obs)
        if unknown:
            raise ConfigError("agent_keys", f"unknown {sorted(unknown)}; allowed: {', '.join(obs)}")
        self.agent_keys = frozenset(agent_keys)
        self._observation_space = spaces.Dict(
            {
                key: spaces.Box(-np.inf, np.inf, shape=self._shape(key, value), dtype=np.float32)
                for key, value in obs.items()
            }
        )

    def _shape(self, key: str, value: Tensor) -> tuple[int, ...]:
        """One robot's shape of the observation `key` (`value`: `[1, ...]`)."""
        return tuple(value.shape[2:] if key in self.agent_keys else value.shape[1:])

    def observation_space(self, agent: str) -> spaces.Space:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_space

    def _observations(self, obs: Observation) -> dict[str, dict[str, np.ndarray]]:
        arrays = {key: value[0].detach().cpu().numpy().astype(np.float32) for key, value in obs.items()}
        return {
            agent: {key: array[i] if key in self.agent_keys else array.copy() for key, array in arrays.items()}
            for i, agent in enumerate(self.possible_agents)
        }

    def _joint_action(self, actions: Mapping[str, Any]) -> Tensor:
        """The team's action `[1, N]` (discrete) or `[1, N, A]` (continuous, multi-discrete)."""
        joint = np.stack([np.asarray(actions[a]) for a in self.possible_agents])[None]
        dtype = torch.float32 if isinstance(self.env.action_space, ContinuousActions) else torch.long
        return torch.as_tensor(joint, dtype=dtype, device=self.env.device)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self.agents = list(self.possible_agents)
        obs = self.env.reset(seed=seed)
        return self._observations(obs), {a: {} for a in self.agents}

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ConfigError("actions", f"missing actions for {', '.join(missing)}")
        result = self.env.step(self._joint_action(actions))
        rewards = result.reward[0].cpu().tolist()
        terminated = bool(result.terminated[0])
        truncated = bool(result.truncated[0])
        info = {key: float(value[0]) for key, value in result.info.items() if value.numel() == 1}
        agents = self.possible_agents
        out = (
            self._observations(result.final_obs),
            dict(zip(agents, rewards, strict=True)),
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )
        if terminated or truncated:
            self.agents = []
        return out
