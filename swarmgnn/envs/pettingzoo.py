"""View any `TeamEnv` with one environment as a PettingZoo `ParallelEnv`."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarmgnn.core.env import TeamEnv
from swarmgnn.core.errors import ConfigError


class TeamParallelEnv(ParallelEnv):
    """PettingZoo parallel API over a `TeamEnv` with `num_envs == 1`.

    Each robot `agent_i` observes its own node features (a float32 numpy vector, the
    `agent_x` row of the team observation) and takes a `Discrete` action. Rewards are
    the per-robot rewards of the env; `truncations` mark the episode limit.
    """

    metadata = {"name": "swarmgnn_team_v0", "render_modes": []}

    def __init__(self, env: TeamEnv) -> None:
        if env.num_envs != 1:
            raise ConfigError("num_envs", f"the PettingZoo view needs exactly 1 environment, got {env.num_envs}")
        self.env = env
        self.possible_agents = [f"agent_{i}" for i in range(env.n_agents)]
        self.agents = list(self.possible_agents)
        self._obs = env.reset(seed=0)
        feature_dim = int(self._obs["agent_x"].shape[-1])
        self._observation_space = spaces.Box(-np.inf, np.inf, shape=(feature_dim,), dtype=np.float32)
        self._action_space = spaces.Discrete(env.action_space.n)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_space

    def _per_agent(self, values: np.ndarray) -> dict[str, Any]:
        return dict(zip(self.possible_agents, values, strict=True))

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        self.agents = list(self.possible_agents)
        self._obs = self.env.reset(seed=seed)
        obs = self._obs["agent_x"][0].cpu().numpy().astype(np.float32)
        return self._per_agent(obs), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ConfigError("actions", f"missing actions for {', '.join(missing)}")
        joint = torch.tensor([[int(actions[a]) for a in self.possible_agents]], device=self.env.device)
        result = self.env.step(joint)
        self._obs = result.obs
        obs = result.final_obs["agent_x"][0].cpu().numpy().astype(np.float32)
        rewards = result.reward[0].cpu().numpy().astype(float)
        terminated = bool(result.terminated[0])
        truncated = bool(result.truncated[0])
        n = len(self.possible_agents)
        out = (
            self._per_agent(obs),
            self._per_agent(rewards),
            self._per_agent(np.full(n, terminated)),
            self._per_agent(np.full(n, truncated)),
            {a: {} for a in self.possible_agents},
        )
        if terminated or truncated:
            self.agents = []
        return out
