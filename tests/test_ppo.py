"""PPO: GAE by hand, truncation bootstraps from the final observation, a short run improves,
runs build/train/evaluate through the experiment layer, bad settings are ConfigErrors."""

import pytest
import torch

from swarmgnn.algos import PPO, PPOConfig
from swarmgnn.algos.rollout import collect, gae
from swarmgnn.core.errors import ConfigError
from swarmgnn.envs import make_task
from swarmgnn.experiment.config import config_from_dict
from swarmgnn.experiment.evaluate import evaluate
from swarmgnn.experiment.train import train
from swarmgnn.models.actor_critic import build_actor_critic

GAT = {"actor": {"backbone": "gnn", "conv": "gat", "hidden": [16, 16]}, "value_hidden": [16]}


def test_gae_matches_a_hand_computed_example():
    # One env, T = 4: step 1 is truncated (bootstrap from its final obs, then a new episode),
    # step 3 is terminated (no bootstrap).
    gamma, lam = 0.9, 0.8
    r = torch.tensor([1.0, 2.0, 0.5, 3.0]).view(4, 1)
    v = torch.tensor([0.4, 0.3, 0.2, 0.1]).view(4, 1)
    # next values: V(obs_1), V(final_obs_1) = 5.0, V(obs_3), whatever after the terminal step
    nv = torch.tensor([0.3, 5.0, 0.1, 7.0]).view(4, 1)
    terminated = torch.tensor([False, False, False, True]).view(4, 1)
    truncated = torch.tensor([False, True, False, False]).view(4, 1)
    adv, ret = gae(r, v, nv, terminated, truncated, gamma, lam)
    d0 = 1.0 + 0.9 * 0.3 - 0.4
    d1 = 2.0 + 0.9 * 5.0 - 0.3
    d2 = 0.5 + 0.9 * 0.1 - 0.2
    d3 = 3.0 - 0.1
    a3 = d3
    a2 = d2 + gamma * lam * a3
    a1 = d1  # the episode ended (truncated): no advantage flows back from step 2
    a0 = d0 + gamma * lam * a1
    torch.testing.assert_close(adv.flatten(), torch.tensor([a0, a1, a2, a3]))
    torch.testing.assert_close(ret, adv + v)


def test_gae_broadcasts_over_robots():
    t, b, n = 5, 3, 2
    r, v, nv = torch.randn(t, b, n), torch.randn(t, b, n), torch.randn(t, b, n)
    term = torch.rand(t, b) < 0.2
    trunc = torch.rand(t, b) < 0.2
    adv, _ = gae(r, v, nv, term, trunc, 0.99, 0.95)
    for i in range(n):
        one, _ = gae(r[..., i], v[..., i], nv[..., i], term, trunc, 0.99, 0.95)
        torch.testing.assert_close(adv[..., i], one)


class RecordingEnv:
    """A real env, with the final observations of its steps kept for the test."""

    def __init__(self, env):
        self.env = env
        self.final_obs = []
        self.step_obs = []

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, actions):
        result = self.env.step(actions)
        self.final_obs.append(result.final_obs)
        self.step_obs.append(result.obs)
        return result


def test_truncated_steps_bootstrap_from_the_final_observation():
    torch.manual_seed(0)
    env = RecordingEnv(make_task("go_to_position", num_envs=4, n_agents=2, max_steps=3, seed=0))
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, GAT)
    rollout, _, finished = collect(env, policy, env.reset(seed=0), steps=5)
    assert rollout.truncated[:, 0].tolist() == [False, False, True, False, False]
    assert not bool(rollout.terminated.any())
    assert len(finished) == 1 and finished[0]["episode_return"].shape == (4,)
    with torch.no_grad():
        final_value = policy.value(b(env.final_obs[2]))
        reset_value = policy.value(b(env.step_obs[2]))
    torch.testing.assert_close(rollout.next_values[2], final_value)
    torch.testing.assert_close(rollout.values[3], reset_value)  # the next step starts a new episode
    assert not torch.allclose(final_value, reset_value)
    torch.testing.assert_close(rollout.next_values[1], rollout.values[2])  # within an episode: the next value


def _ppo(seed, mode="ippo", **options):
    torch.manual_seed(seed)
    env = make_task("go_to_position", num_envs=64, n_agents=1, max_steps=25, seed=seed, shared_reward=False)
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, {**GAT, "critic_mode": mode})
    settings = dict(rollout_steps=25, epochs=4, minibatch_size=400, lr=3e-3, lr_schedule="constant", reward_scale=0.05)
    ppo = PPO(env, policy, PPOConfig(**{**settings, **options}))
    ppo.start(seed)
    return ppo


@pytest.mark.slow
def test_short_ppo_run_improves_its_return():
    ppo = _ppo(0)
    returns, distances = [], []
    for _ in range(12):  # one 25-step episode per environment per iteration
        episodes = ppo.iterate().episodes
        assert episodes is not None
        returns.append(float(episodes["episode_return"].mean()))
        distances.append(float(episodes["metric/final_goal_distance"].mean()))
    assert ppo.transitions == 12 * 25 * 64
    mean = lambda xs: sum(xs) / len(xs)  # noqa: E731
    assert mean(returns[-3:]) > mean(returns[:3]) + 2.0, returns
    assert mean(distances[-3:]) < mean(distances[:3]) - 0.15, distances


def test_team_value_mappo_uses_the_team_advantage_and_lr_decays_linearly():
    ppo = _ppo(1, mode="mappo_team", lr_schedule="linear", total_steps=2 * 25 * 64, rollout_steps=5)
    assert ppo.current_lr() == pytest.approx(3e-3)
    rollout, _, _ = collect(ppo.env, ppo.policy, ppo.obs, steps=5)
    adv, _ = ppo.advantages(rollout)
    torch.testing.assert_close(adv, adv[..., :1].expand_as(adv))
    ppo.transitions = 25 * 64
    assert ppo.current_lr() == pytest.approx(1.5e-3)


def test_critic_warmup_trains_only_the_critic_until_it_ends():
    ppo = _ppo(2, rollout_steps=5, critic_warmup=2 * 5 * 64)
    critic = ("critic_backbone.", "value_head.")

    def weights(of_critic: bool) -> dict[str, torch.Tensor]:
        items = ppo.policy.state_dict().items()
        return {k: v.clone() for k, v in items if k.startswith(critic) == of_critic}

    actor, value = weights(False), weights(True)
    assert actor and value
    for _ in range(2):
        ppo.iterate()
    assert all(torch.equal(v, actor[k]) for k, v in weights(False).items())
    assert any(not torch.equal(v, value[k]) for k, v in weights(True).items())
    ppo.iterate()
    assert any(not torch.equal(v, actor[k]) for k, v in weights(False).items())


def _tiny_config(learner_options=None, model=None):
    return {
        "name": "tiny_ppo",
        "task": {"name": "go_to_position", "n_agents": 2, "num_envs": 8, "max_steps": 10},
        "model": model or {"name": "actor_critic", "options": GAT},
        "learner": {"name": "ppo", "options": {"rollout_steps": 5, "minibatch_size": 16, **(learner_options or {})}},
        "train": {
            "total_transitions": 160,
            "log_every": 40,
            "checkpoint_every": 80,
            "validate_every": 80,
            "validate_episodes": 4,
        },
    }


def test_ppo_runs_train_resume_and_evaluate(tmp_path):
    config = config_from_dict(_tiny_config())
    run = tmp_path / "run"
    summary = train(config, run, show_progress=False)
    assert summary["transitions"] == 160
    header = (run / "metrics.csv").read_text().splitlines()[0]
    assert "policy_loss" in header and "approx_kl" in header
    assert (run / "checkpoints" / "best.pt").is_file()
    resumed = config_from_dict({**_tiny_config(), "train": {**_tiny_config()["train"], "total_transitions": 240}})
    assert train(resumed, run, resume=True, show_progress=False)["transitions"] == 240
    results = evaluate(config, run, ["trained", "idle", "goal_seeking"], [2, 3], episodes=4)
    stats = results["sizes"]["3"]["trained"]
    assert "normalized_return" in stats and stats["team_return"]["n"] == 4


@pytest.mark.parametrize(
    "learner_options, model, field",
    [
        ({"epochs": 0}, None, "learner.options.epochs"),
        ({"lr_schedule": "cosine"}, None, "learner.options.lr_schedule"),
        ({"gae_lambda": 1.5}, None, "learner.options.gae_lambda"),
        ({"clip": -0.1}, None, "learner.options.clip"),
        ({"value_clip": 0.0}, None, "learner.options.value_clip"),
        ({"minibatch": 3}, None, "learner.options.minibatch"),
        (None, {"name": "gat_q"}, "model.name"),
        (None, {"name": "actor_critic", "options": {"critic_mode": "central"}}, "model.options.critic_mode"),
        (None, {"name": "actor_critic", "options": {"actor": {"backbone": "resnet"}}}, "model.options.actor.backbone"),
        (None, {"name": "actor_critic", "options": {"head": {"hidden": [-1]}}}, "model.options.head.hidden"),
    ],
)
def test_bad_ppo_settings_are_config_errors(learner_options, model, field):
    with pytest.raises(ConfigError) as err:
        config_from_dict(_tiny_config(learner_options, model))
    assert err.value.field == field


def test_dqn_configs_still_default_to_a_q_network():
    config = config_from_dict({"learner": {"name": "dqn"}})
    assert config.model.name == "gat_q"
    with pytest.raises(ConfigError, match="model.name"):
        config_from_dict({"learner": {"name": "dqn"}, "model": {"name": "actor_critic"}})
    assert config_from_dict({"learner": {"name": "ppo"}}).model.name == "actor_critic"


@pytest.mark.parametrize("squash", [False, True])
def test_ppo_on_continuous_actions_sends_actions_inside_the_box(squash):
    torch.manual_seed(0)
    env = make_task("point_flocking", num_envs=8, n_agents=4, max_steps=6, seed=0)
    sent = []
    step = env.step

    def recording_step(actions):
        sent.append(actions.clone())
        return step(actions)

    env.step = recording_step
    b = env.graph_builder
    options = {"actor": {"backbone": "mlp", "hidden": [16]}, "critic_mode": "mappo", "head": {"squash": squash}}
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, options)
    before = [p.detach().clone() for p in policy.parameters()]
    ppo = PPO(env, policy, PPOConfig(rollout_steps=4, epochs=2, minibatch_size=8, lr_schedule="constant"))
    ppo.start(0)
    stats = ppo.iterate()
    losses = [stats.loss] + [stats.values[k] for k in ("policy_loss", "value_loss", "entropy")]
    assert all(torch.isfinite(torch.tensor(float(loss))) for loss in losses)
    actions = torch.stack(sent)
    assert actions.shape == (4, 8, 4, 2)
    assert bool((actions >= -1).all() and (actions <= 1).all())
    assert any(not torch.equal(a, p) for a, p in zip(before, policy.parameters(), strict=True))
