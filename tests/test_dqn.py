"""DQN: it learns, it is reproducible, truncation bootstraps, counts are per environment."""

import pytest
import torch

from swarmgnn.algos import DQN, DQNConfig
from swarmgnn.algos.schedules import EpsilonSchedule
from swarmgnn.envs import make_task
from swarmgnn.experiment.evaluate import expert_policy, run_episodes, trained_policy
from swarmgnn.models import build_model

FAST = dict(
    buffer_size=20_000,
    optimizer="adam",
    lr=1e-3,
    tau=0.01,
    double_dqn=True,
    updates_per_step=2,
    learning_starts=500,
    reward_scale=0.1,
    eps_schedule="linear",
    eps_start=1.0,
    eps_duration=6000,
    batch_size=128,
)


def _dqn(seed, n_agents=2, num_envs=32, **options):
    torch.manual_seed(seed)
    env = make_task("go_to_position", num_envs=num_envs, n_agents=n_agents, seed=seed, shared_reward=False)
    net = build_model("gat_q", env.graph_builder.node_dim, env.graph_builder.edge_dim, 9, {"hidden": [32, 32]})
    dqn = DQN(env, net, DQNConfig(**{**FAST, **options}))
    dqn.start(seed)
    return dqn


def _greedy(net, n_agents=2):
    """Mean greedy return and final goal distance on 64 fixed episodes."""
    env = make_task("go_to_position", num_envs=64, n_agents=n_agents, seed=123, shared_reward=False)
    values = run_episodes(env, trained_policy(net), seed=123)
    return sum(values["episode_return"]) / 64, sum(values["metric/final_goal_distance"]) / 64


@pytest.mark.slow
def test_short_dqn_run_on_t1_improves_its_return():
    dqn = _dqn(0, n_agents=1)
    _, distance_before = _greedy(dqn.q_net, n_agents=1)
    while dqn.transitions < 16_000:
        dqn.iterate()
    _, distance_after = _greedy(dqn.q_net, n_agents=1)
    final_distance = {}
    for name in ("idle", "random"):
        env = make_task("go_to_position", num_envs=64, n_agents=1, seed=123, shared_reward=False)
        final_distance[name] = (
            sum(run_episodes(env, expert_policy(name, 0), seed=123)["metric/final_goal_distance"]) / 64
        )
    # It learned to drive to the goal: the final distance falls to less than half of what
    # the untrained network, standing still or random actions end at.
    assert distance_after < 0.5 * min(distance_before, final_distance["idle"], final_distance["random"])


def test_same_seed_same_run():
    runs = []
    for _ in range(2):
        dqn = _dqn(3, learning_starts=64)
        losses = [dqn.iterate().loss for _ in range(12)]
        runs.append((losses, [p.clone() for p in dqn.q_net.parameters()]))
    assert runs[0][0] == runs[1][0]
    assert all(torch.equal(a, b) for a, b in zip(runs[0][1], runs[1][1], strict=True))


def test_truncation_bootstraps_and_termination_does_not():
    dqn = _dqn(0, num_envs=4, learning_starts=1, gamma=0.5, double_dqn=False, batch_size=64, reward_scale=1.0)
    obs = dqn.env.reset(seed=0)
    terminated = torch.tensor([False, False, True, True])
    dqn.buffer.add(obs, torch.zeros(4, 2, dtype=torch.long), torch.ones(4, 2), obs, terminated)
    torch.manual_seed(7)
    batch = dqn.buffer.sample(64)
    with torch.no_grad():
        next_q = dqn.q_values(batch.next_obs, dqn.target_net).max(dim=-1).values
        q = dqn.q_values(batch.obs).gather(-1, batch.actions.unsqueeze(-1)).squeeze(-1)
    alive = (~batch.terminated).float().unsqueeze(-1)
    target = batch.rewards + 0.5 * alive * next_q
    expected = torch.nn.functional.smooth_l1_loss(q, target).item()
    torch.manual_seed(7)
    assert abs(dqn.update() - expected) < 1e-5
    assert bool(batch.terminated.any()) and bool((~batch.terminated).any())
    cut = torch.nn.functional.smooth_l1_loss(q, batch.rewards).item()
    assert abs(cut - expected) > 1e-4  # bootstrapping on the non-terminated ones changes the loss
    # The env reports truncation (not termination) at the episode limit, with the final obs.
    env = make_task("go_to_position", num_envs=2, n_agents=2, seed=0, max_steps=3)
    env.reset(seed=0)
    for _ in range(3):
        result = env.step(torch.ones(2, 2, dtype=torch.long))
    assert bool(result.truncated.all()) and not bool(result.terminated.any())
    assert not torch.allclose(result.final_obs["agent_pos"], result.obs["agent_pos"])


def test_counts_are_transitions_of_one_environment():
    schedule = EpsilonSchedule("exponential", 0.99, 0.05, 0.9, 1, episode_length=100)
    assert schedule(0) == 0.99 and abs(schedule(200) - 0.99 * 0.81) < 1e-9
    dqn = _dqn(0, num_envs=8, buffer_size=40, target_update=16, learning_starts=10**6, tau=None)
    for _ in range(10):
        dqn.iterate()
    assert dqn.transitions == 80 and len(dqn.buffer) == 40 and dqn.target_syncs == 5


def test_expert_exploration_takes_the_experts_actions():
    from swarmgnn.experts import GoalSeekingExpert

    torch.manual_seed(0)
    env = make_task("obstacle_avoidance", num_envs=4, n_agents=3, seed=0)
    net = build_model("gat_q", env.graph_builder.node_dim, env.graph_builder.edge_dim, 9, {"hidden": [8]})
    expert = GoalSeekingExpert(env.action_space)
    config = DQNConfig(exploration_expert="goal_seeking", expert_fraction=1.0)
    dqn = DQN(env, net, config, expert=expert)
    obs = env.reset(seed=0)
    assert torch.equal(dqn.act(obs, epsilon=1.0), expert.act(env.state()))
    greedy = net(env.graph_builder(obs)).argmax(dim=-1)
    assert torch.equal(dqn.act(obs, epsilon=0.0), greedy)


def test_each_env_keeps_its_own_reset_rng():
    def starts(interleave: bool):
        env = make_task("go_to_position", num_envs=3, n_agents=2, seed=0, max_steps=2)
        env.reset(seed=0)
        seen = []
        for _ in range(3):
            if interleave:  # another env, reseeded in between, must not change env's episodes
                make_task("go_to_position", num_envs=5, n_agents=2, seed=0).reset(seed=99)
            for _ in range(2):
                result = env.step(torch.zeros(3, 2, dtype=torch.long))
            seen.append(result.obs["agent_pos"].clone())
        return torch.stack(seen)

    assert torch.equal(starts(False), starts(True))


def test_n_step_window_sums_rewards_and_stops_at_episode_ends():
    from swarmgnn.algos.replay import NStepWindow

    gamma = 0.5
    window = NStepWindow(3, gamma)
    b, n = 2, 1
    frames = []
    # env 0 runs on; env 1 is truncated after step 1 (its step 2 belongs to a new episode)
    dones = [torch.tensor([False, False]), torch.tensor([False, True]), torch.tensor([False, False])]
    for t in range(3):
        obs = {"x": torch.full((b, 1), float(t))}
        final = {"x": torch.full((b, 1), float(t) + 0.5)}
        rewards = torch.full((b, n), float(t + 1))
        frames.append(window.push(obs, torch.zeros(b, n, dtype=torch.long), rewards, final, dones[t] & False, dones[t]))
    assert frames[0] is None and frames[1] is None
    obs, _, returns, next_obs, terminated, steps = frames[2]
    assert obs["x"].flatten().tolist() == [0.0, 0.0]
    assert returns.flatten().tolist() == [1 + gamma * 2 + gamma**2 * 3, 1 + gamma * 2]
    assert next_obs["x"].flatten().tolist() == [2.5, 1.5]  # env 1: the final obs where its episode ended
    assert steps.tolist() == [3, 2] and not bool(terminated.any())
    # a terminated end cuts the bootstrap
    window = NStepWindow(2, gamma)
    one = torch.ones(1, 1)
    window.push({"x": one}, one.long(), one, {"x": one}, torch.tensor([True]), torch.tensor([True]))
    *_, terminated, steps = window.push(
        {"x": one}, one.long(), one, {"x": one}, torch.tensor([False]), torch.tensor([False])
    )
    assert bool(terminated.all()) and steps.tolist() == [1]


def test_n_step_dqn_targets_use_gamma_to_the_steps():
    dqn = _dqn(0, num_envs=4, learning_starts=1, gamma=0.5, double_dqn=False, batch_size=64, reward_scale=1.0, n_step=3)
    dqn.start(0)
    for _ in range(5):
        dqn.iterate()
    assert len(dqn.buffer) == 4 * 3  # the first n - 1 steps only fill the window
    torch.manual_seed(3)
    batch = dqn.buffer.sample(64)
    assert bool((batch.steps == 3).all())
    with torch.no_grad():
        next_q = dqn.q_values(batch.next_obs, dqn.target_net).max(dim=-1).values
        q = dqn.q_values(batch.obs).gather(-1, batch.actions.unsqueeze(-1)).squeeze(-1)
    expected = torch.nn.functional.smooth_l1_loss(q, batch.rewards + 0.5**3 * next_q).item()
    torch.manual_seed(3)
    assert abs(dqn.update() - expected) < 1e-5


def test_margin_loss_is_dqfds_large_margin_term():
    from swarmgnn.algos.dqn import margin_loss

    q = torch.tensor([[[1.0, 3.0, 2.0], [0.0, 0.0, 5.0]]])  # [M=1, N=2, A=3]
    expert = torch.tensor([[0, 2]])
    # robot 0: max(1 + 0, 3 + 0.5, 2 + 0.5) - 1 = 2.5; robot 1: max(0.5, 0.5, 5) - 5 = 0
    assert abs(margin_loss(q, expert, torch.tensor([[True, True]]), 0.5).item() - 1.25) < 1e-6
    assert abs(margin_loss(q, expert, torch.tensor([[True, False]]), 0.5).item() - 2.5) < 1e-6
    assert margin_loss(q, expert, torch.tensor([[False, False]]), 0.5).item() == 0.0


@pytest.mark.slow
def test_margin_loss_makes_greedy_actions_follow_the_demonstrations():
    from swarmgnn.experts import GoalSeekingExpert

    def agreement(margin: float) -> float:
        torch.manual_seed(0)
        env = make_task("obstacle_avoidance", num_envs=16, n_agents=3, seed=0, shared_reward=False)
        net = build_model("gat_q", env.graph_builder.node_dim, env.graph_builder.edge_dim, 9, {"hidden": [16]})
        expert = GoalSeekingExpert(env.action_space)
        options = dict(FAST, learning_starts=200, eps_schedule="linear", eps_start=1.0, eps_end=1.0, eps_duration=1)
        config = DQNConfig(**options, exploration_expert="goal_seeking", expert_fraction=1.0, expert_margin=margin)
        dqn = DQN(env, net, config, expert=expert)
        dqn.start(0)
        while dqn.transitions < 1600:  # every action is the expert's (epsilon 1, fraction 1)
            dqn.iterate()
        assert (dqn.buffer.sample(64).expert_taken is not None) == (margin > 0)
        obs = env.reset(seed=5)
        greedy = net(env.graph_builder(obs)).argmax(dim=-1)
        return (greedy == expert.act(env.state())).float().mean().item()

    # Q-learning alone does not pick the demonstrated actions this early; with the margin
    # loss the greedy policy reproduces most of them.
    assert agreement(0.8) > 0.8 > agreement(0.0) + 0.2
