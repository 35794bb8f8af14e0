"""The PettingZoo view of every registered task passes PettingZoo's own parallel API test."""

import numpy as np
import pytest
import torch
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

from swarmgnn.core.env import StepResult
from swarmgnn.core.spaces import MultiDiscreteActions
from swarmgnn.envs import TASKS, make_task
from swarmgnn.envs.pettingzoo import TeamParallelEnv


def _view(name: str, max_steps: int = 8) -> TeamParallelEnv:
    return TeamParallelEnv(make_task(name, num_envs=1, n_agents=3, seed=0, max_steps=max_steps))


@pytest.mark.parametrize("name", TASKS.names())
def test_parallel_api(name):
    parallel_api_test(_view(name), num_cycles=20)


@pytest.mark.parametrize("name", TASKS.names())
def test_episode_ends_with_truncation_for_every_robot(name):
    env = _view(name, max_steps=5)
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"agent_0", "agent_1", "agent_2"}
    for _ in range(5):
        obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert all(truncs.values()) and not any(terms.values()) and env.agents == []
    assert all(isinstance(r, float) for r in rewards.values())
    assert "episode_return" in infos["agent_0"] and any(k.startswith("metric/") for k in infos["agent_0"])
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_spaces_per_task():
    vmas = _view("obstacle_avoidance")
    assert vmas.action_space("agent_0") == spaces.Discrete(9)
    obs_space = vmas.observation_space("agent_0")
    assert {k: v.shape for k, v in obs_space.spaces.items()} == {
        "agent_x": (8,),
        "agent_pos": (2,),
        "landmark_x": (1, 3),  # not per robot: every robot gets all landmarks
        "landmark_pos": (1, 2),
    }
    flocking = _view("point_flocking")
    assert flocking.action_space("agent_0") == spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert set(flocking.observation_space("agent_0").spaces) == {"x", "pos"}


def test_robot_i_gets_row_i():
    env = _view("go_to_position")
    obs, _ = env.reset(seed=3)
    team = env.env.reset(seed=3)
    for i in range(3):
        assert np.array_equal(obs[f"agent_{i}"]["agent_x"], team["agent_x"][0, i].numpy())


class _MultiDiscreteEnv:
    """A one-environment team of 2 robots with 2 action components; it observes the last joint action."""

    num_envs, n_agents, max_steps = 1, 2, 3
    action_space = MultiDiscreteActions((3, 2))
    device = torch.device("cpu")

    def reset(self, seed=None):
        return {"x": torch.zeros(1, 2, 2)}

    def step(self, actions):
        assert actions.shape == (1, 2, 2) and actions.dtype == torch.long
        obs = {"x": actions.float()}
        false = torch.zeros(1, dtype=torch.bool)
        return StepResult(obs, torch.ones(1, 2), false, false, obs, {"team_reward": torch.full((1,), 2.0)})


def test_multi_discrete_actions():
    env = TeamParallelEnv(_MultiDiscreteEnv())
    assert env.action_space("agent_0") == spaces.MultiDiscrete([3, 2])
    env.reset()
    obs, rewards, _, _, infos = env.step({"agent_0": np.array([2, 1]), "agent_1": np.array([0, 1])})
    assert obs["agent_0"]["x"].tolist() == [2.0, 1.0] and obs["agent_1"]["x"].tolist() == [0.0, 1.0]
    assert rewards == {"agent_0": 1.0, "agent_1": 1.0} and infos["agent_1"] == {"team_reward": 2.0}


def test_edge_choice_actions_are_candidate_slots():
    coverage = _view("coverage")
    assert coverage.action_space("agent_0") == spaces.Discrete(5)
    obs, _ = coverage.reset(seed=0)
    # Each robot gets its own node; the window's masks go to every robot whole.
    nodes = [int(obs[a]["robot_node"]) for a in coverage.agents]
    assert nodes == coverage.env.robot_node[0].tolist()
    assert obs["agent_0"]["unvisited"].shape == (coverage.env.pool.max_nodes,)
