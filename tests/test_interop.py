"""The scenarios are real VMAS scenarios: vmas.make_env and TorchRL's VmasEnv run them, with their
rewards, infos and dones; the adapter's rewards stay what they were."""

from pathlib import Path

import pytest
import torch
import vmas

from swarmgnn.core.config import parse_config
from swarmgnn.core.errors import ConfigError
from swarmgnn.envs import make_task, task_spec
from swarmgnn.envs.vmas import Flocking, GoToPosition, ObstacleAvoidance
from swarmgnn.envs.vmas.allocation import TaskAllocation
from swarmgnn.envs.vmas.navigation import Navigation
from swarmgnn.envs.vmas.swarm import GoToPositionOptions
from swarmgnn.experiment.config import config_from_dict

SCENARIOS = [GoToPosition, Flocking, ObstacleAvoidance]
METRICS = {
    GoToPosition: {"on_goal", "final_goal_distance", "robot_collisions"},
    Flocking: {"on_goal", "final_goal_distance", "robot_collisions"},
    ObstacleAvoidance: {"on_goal", "final_goal_distance", "robot_collisions", "obstacle_collisions"},
    TaskAllocation: {
        "tasks_completed",
        "all_done",
        "completion_steps",
        "duplicate_approaches",
        "obstacle_collisions",
        "robot_collisions",
    },
}
TASK_OF = {GoToPosition: "go_to_position", Flocking: "flocking", ObstacleAvoidance: "obstacle_avoidance"}
REWARDS_FIXTURE = Path(__file__).parent / "data" / "vmas_rewards.pt"


def _make(scenario_class, num_envs=4, n_agents=3, max_steps=10, **kwargs):
    return vmas.make_env(
        scenario=scenario_class(),
        num_envs=num_envs,
        n_agents=n_agents,
        continuous_actions=False,
        seed=0,
        max_steps=max_steps,
        **kwargs,
    )


def _random_actions(generator, num_envs=4, n_agents=3):
    return [torch.randint(0, 9, (num_envs, 1), generator=generator) for _ in range(n_agents)]


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_vmas_make_env_runs(scenario_class):
    env = _make(scenario_class)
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


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("scenario_class", [*SCENARIOS, Navigation, TaskAllocation])
def test_reward_asked_again_gives_the_same_answer(scenario_class, shared):
    env = _make(scenario_class, shared_rew=shared)
    env.reset()
    generator = torch.Generator().manual_seed(0)
    for _ in range(4):
        _, rewards, _, _ = env.step(_random_actions(generator))
        for agent, reward in zip(env.agents, rewards, strict=True):
            first, second = env.scenario.reward(agent), env.scenario.reward(agent)
            assert torch.equal(first, second) and torch.equal(first, reward)
    assert shared or not torch.equal(rewards[0], rewards[1])


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_a_reset_environment_starts_from_its_own_potentials(scenario_class):
    """After `reset_at(1)` a step without pushes moves nothing in env 1: no progress, reward 0."""
    env = _make(scenario_class)
    env.reset()
    generator = torch.Generator().manual_seed(1)
    for _ in range(5):
        env.step(_random_actions(generator))
    env.reset_at(1)
    assert all(float(env.scenario.reward(agent)[1]) == 0.0 for agent in env.agents)
    _, rewards, _, _ = env.step([torch.zeros(4, 1, dtype=torch.long) for _ in range(3)])
    assert all(float(reward[1]) == 0.0 for reward in rewards)
    assert any(float(reward[0]) != 0.0 for reward in rewards)  # env 0 was moving and keeps moving


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_info_carries_the_metrics_and_done_is_all_false(scenario_class):
    env = _make(scenario_class, max_steps=3)
    env.reset()
    assert env.scenario.done().dtype == torch.bool and env.scenario.done().shape == (4,)
    generator = torch.Generator().manual_seed(2)
    for step in range(3):
        _, _, dones, infos = env.step(_random_actions(generator))
        assert not bool(env.scenario.done().any())
        assert bool(dones.all()) == (step == 2)  # truncated by max_steps only
        assert len(infos) == 3
        for info in infos:
            assert set(info) == METRICS[scenario_class]
            assert all(value.shape == (4,) and value.dtype == torch.float32 for value in info.values())
            assert all(torch.equal(info[k], infos[0][k]) for k in info)  # team values, the same for every agent


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_info_agrees_with_the_adapter_metrics_at_episode_end(scenario_class):
    """The same seed and actions through `vmas.make_env` and the adapter: the adapter's `metric/...` are
    the infos of the last step ("last" metrics) or their sums over the episode (collisions)."""
    steps, seed = 12, 3
    team = make_task(TASK_OF[scenario_class], num_envs=4, n_agents=3, max_steps=steps, seed=seed)
    env = vmas.make_env(
        scenario=scenario_class(), num_envs=4, n_agents=3, continuous_actions=False, seed=seed, max_steps=steps
    )
    # VMAS's make_env draws one reset: both stand at the same start.
    assert torch.equal(env.scenario.positions(), team.scenario.positions())
    generator = torch.Generator().manual_seed(4)
    sums = {}
    for _ in range(steps):
        actions = torch.randint(0, 9, (4, 3), generator=generator)
        _, rewards, _, infos = env.step(list(actions.unsqueeze(-1).unbind(dim=1)))
        result = team.step(actions)
        assert torch.equal(torch.stack(rewards, dim=1), result.reward)
        for name, value in infos[0].items():
            sums[name] = sums.get(name, 0) + value
    modes = {name: mode for name, (_, mode) in env.scenario.step_metrics().items()}
    assert bool(result.truncated.all())
    for name, mode in modes.items():
        expected = sums[name] if mode == "sum" else infos[0][name]
        assert torch.allclose(result.info[f"metric/{name}"], expected), name


def test_navigation_keeps_vmas_done_and_infos():
    env = _make(Navigation)
    env.reset()
    _, _, dones, infos = env.step(_random_actions(torch.Generator().manual_seed(0)))
    assert set(infos[0]) == {
        "pos_rew",
        "final_rew",
        "agent_collisions",
        "on_goal",
        "final_goal_distance",
        "robot_collisions",
    }
    assert all(value.shape == (4,) for value in infos[0].values())
    # VMAS's own done: every robot within its radius of its goal.
    pos, goals = env.scenario.positions(), env.scenario.goals()
    on_goal = ((pos - goals).norm(dim=-1) < env.scenario.agent_radius).all(dim=-1)
    assert torch.equal(env.scenario.done(), on_goal) and torch.equal(dones, on_goal)


@pytest.mark.parametrize("scenario_class", [*SCENARIOS, Navigation, TaskAllocation])
def test_torchrl_vmas_env_runs_with_the_infos(scenario_class):
    from torchrl.envs.libs.vmas import VmasEnv

    env = VmasEnv(scenario=scenario_class(), num_envs=4, n_agents=3, continuous_actions=False, max_steps=10, seed=0)
    rollout = env.rollout(5)
    assert rollout.batch_size == torch.Size([4, 5])
    keys = rollout.keys(True)
    assert ("next", "agents", "reward") in keys
    names = METRICS.get(scenario_class, {"on_goal", "final_goal_distance", "robot_collisions"})
    for name in names:
        assert ("next", "agents", "info", name) in keys
        assert rollout["next", "agents", "info", name].shape == (4, 5, 3, 1)  # TorchRL's [B] -> [B, 1]


def _adapter_rewards(name: str, shared: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Team rewards `[30, 4]` and per-robot rewards `[30, 4, 3]` of a fixed-seed random-action
    rollout through the adapter (B=4, N=3, episodes of 10 steps: the resets are in it)."""
    key = "shared_rew" if name == "navigation" else "shared_reward"
    env = make_task(name, num_envs=4, n_agents=3, max_steps=10, seed=7, **{key: shared})
    env.reset()
    generator = torch.Generator().manual_seed(11)
    team, per_robot = [], []
    for _ in range(30):
        result = env.step(torch.randint(0, 9, (4, 3), generator=generator))
        team.append(result.info["team_reward"])
        per_robot.append(result.reward)
    return torch.stack(team), torch.stack(per_robot)


@pytest.mark.parametrize("shared", [True, False])
@pytest.mark.parametrize("name", ["go_to_position", "flocking", "obstacle_avoidance", "navigation"])
def test_adapter_rewards_are_the_recorded_ones(name, shared):
    """`tests/data/vmas_rewards.pt` holds these rollouts' rewards as the scenarios computed them in
    `reward(agent 0)`; computed in `post_step` they are bit-identical."""
    recorded = torch.load(REWARDS_FIXTURE, weights_only=True)
    tag = f"{name}/{'shared' if shared else 'own'}"
    team, per_robot = _adapter_rewards(name, shared)
    assert torch.equal(team, recorded[f"{tag}/team_reward"])
    assert torch.equal(per_robot, recorded[f"{tag}/reward"])


@pytest.mark.parametrize("scenario_class", SCENARIOS)
def test_shared_rew_is_vmas_name_of_shared_reward(scenario_class):
    assert _make(scenario_class, shared_rew=False).scenario.shared_reward is False
    assert _make(scenario_class, shared_reward=False).scenario.shared_reward is False
    assert _make(scenario_class, shared_reward=False, shared_rew=False).scenario.shared_reward is False
    assert _make(scenario_class).scenario.shared_reward is True
    with pytest.raises(ConfigError, match="shared_rew"):
        _make(scenario_class, shared_reward=False, shared_rew=True)


def test_navigation_takes_shared_reward_too():
    assert _make(Navigation, shared_reward=False).scenario.shared_rew is False
    assert _make(Navigation, shared_rew=False).scenario.shared_reward is False
    with pytest.raises(ConfigError, match="shared_reward"):
        _make(Navigation, shared_reward=True, shared_rew=False)


@pytest.mark.parametrize(
    ("name", "options", "shared"),
    [
        ("go_to_position", {}, True),
        ("go_to_position", {"shared_reward": False}, False),
        ("flocking", {"shared_rew": False}, False),
        ("obstacle_avoidance", {"shared_rew": True, "shared_reward": True}, True),
        ("navigation", {"shared_reward": False}, False),
        ("navigation", {"shared_rew": False}, False),
        ("navigation", {}, True),
    ],
)
def test_task_configs_take_either_name_and_round_trip(name, options, shared):
    spec = task_spec({"name": name, "options": options})
    assert spec.options.shared_reward is shared and spec.options.shared_rew is shared
    assert spec.build().scenario.shared_reward is shared
    written = spec.to_dict()["options"]
    assert ("shared_rew" if name == "navigation" else "shared_reward") in written
    assert ("shared_reward" if name == "navigation" else "shared_rew") not in written
    assert task_spec(spec.to_dict()) == spec
    config = config_from_dict({"task": {"name": name, "options": options}})
    assert config_from_dict(config.to_dict()) == config


@pytest.mark.parametrize("name", ["go_to_position", "navigation"])
def test_both_names_with_different_values_is_one_config_error(name):
    with pytest.raises(ConfigError, match=r"^task\.options\.shared_rew"):
        task_spec({"name": name, "options": {"shared_reward": True, "shared_rew": False}})
    with pytest.raises(ConfigError, match="shared_rew"):
        parse_config(GoToPositionOptions, GoToPositionOptions(shared_reward=True, shared_rew=False), "options")
