"""The scenarios are real VMAS scenarios: vmas.make_env and TorchRL's VmasEnv run them."""

import pytest
import torch
import vmas

from swarmgnn.envs.vmas import Flocking, GoToPosition, ObstacleAvoidance

SCENARIOS = [GoToPosition, Flocking, ObstacleAvoidance]


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_vmas_make_env_runs(scenario_class):
    env = vmas.make_env(
        scenario=scenario_class(), num_envs=4, n_agents=3, continuous_actions=False, seed=0, max_steps=10
    )
    obs = env.reset()
    assert len(obs) == 3 and obs[0].shape[0] == 4
    for _ in range(3):
        obs, rewards, dones, _ = env.step([torch.randint(0, 9, (4, 1)) for _ in range(3)])
    assert env.action_space[0].n == 9
    assert rewards[0].shape == (4,)


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_vmas_continuous_actions_run_too(scenario_class):
    env = vmas.make_env(scenario=scenario_class(), num_envs=2, n_agents=4, seed=0)
    start = env.reset()
    push = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    for _ in range(3):
        obs, rewards, _, _ = env.step([push for _ in range(4)])
    assert env.action_space[0].shape == (2,)
    assert len(rewards) == 4 and rewards[0].shape == (2,) and torch.isfinite(rewards[0]).all()
    # A push along +x moves every robot along +x (observations start with the robot's position).
    assert bool((obs[0][:, 0] > start[0][:, 0]).all())


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_torchrl_vmas_env_runs(scenario_class):
    from torchrl.envs.libs.vmas import VmasEnv

    env = VmasEnv(scenario=scenario_class(), num_envs=4, n_agents=3, continuous_actions=False, max_steps=10, seed=0)
    rollout = env.rollout(5)
    assert rollout.batch_size == torch.Size([4, 5])
    assert ("next", "agents", "reward") in rollout.keys(True)
