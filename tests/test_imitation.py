"""Imitation learners: DAgger's beta schedule and FIFO buffer, expert datasets, BC matching a
scripted expert, DAgger's labels, the potential-field expert, option errors."""

from __future__ import annotations

import pytest
import torch
from torch import Tensor

from swarmgnn.algos.dataset import ExpertDataset, LabelBuffer, TeamSizeBuffers, record_expert
from swarmgnn.algos.imitation import BC, BCConfig, DAgger, DAggerConfig, beta_schedule, imitation_loss
from swarmgnn.core.config import parse_config
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.spaces import ContinuousActions, DiscreteActions
from swarmgnn.envs import TASKS, make_task
from swarmgnn.experiment.config import config_from_dict
from swarmgnn.experts import EXPERTS, GoalSeekingExpert
from swarmgnn.experts.potential_field import PotentialFieldExpert
from swarmgnn.models.actor_critic import build_actor_critic

MLP_POLICY = {"actor": {"backbone": "mlp", "hidden": [64, 64]}, "critic": "shared"}


def small_t1(num_envs: int = 8, n_agents: int = 3, max_steps: int = 20, seed: int = 0):
    return make_task("go_to_position", num_envs=num_envs, n_agents=n_agents, max_steps=max_steps, seed=seed)


def policy_for(env, options: dict | None = None) -> torch.nn.Module:
    b = env.graph_builder
    return build_actor_critic(env.action_space, b.node_dim, b.edge_dim, options or MLP_POLICY)


class ConstantExpert:
    """Always the same grid action (so its labels are recognizable)."""

    def __init__(self, action: int) -> None:
        self.action = action

    def act(self, state: dict[str, Tensor]) -> Tensor:
        b, n, _ = state["pos"].shape
        return torch.full((b, n), self.action, dtype=torch.long)


# --- DAgger's schedule and buffer --------------------------------------------------------


def test_beta_schedule_decays_by_the_factor_to_the_floor() -> None:
    assert beta_schedule(0, 1.0, 0.993, 0.5) == 1.0
    assert beta_schedule(10, 1.0, 0.993, 0.5) == pytest.approx(0.993**10)
    assert beta_schedule(99, 1.0, 0.993, 0.5) == 0.5  # 0.993**99 = 0.4989 < 0.5
    assert beta_schedule(98, 1.0, 0.993, 0.5) == pytest.approx(0.993**98)
    assert beta_schedule(3, 1.0, 0.5, 0.2) == 0.2


def test_dagger_beta_decays_once_per_round() -> None:
    env = small_t1(num_envs=2, max_steps=5)
    config = DAggerConfig(beta_decay=0.5, beta_min=0.2, round_steps=3, updates_per_round=1, batch_size=4)
    dagger = DAgger(env, policy_for(env), config, expert=GoalSeekingExpert(env.action_space))
    dagger.start(0)
    betas = [dagger.iterate().values["beta"] for _ in range(12)]
    assert betas == [1.0] * 3 + [0.5] * 3 + [0.25] * 3 + [0.2] * 3
    assert dagger.rounds == 4 and dagger.updates == 4
    # Default round: one episode of every environment (max_steps batched steps).
    assert DAgger(env, policy_for(env), DAggerConfig(), expert=ConstantExpert(0)).round_length == 5


def test_label_buffer_is_a_bounded_fifo() -> None:
    buffer = LabelBuffer(capacity=10)
    added = []
    for start in range(0, 37, 4):  # batches of 4 rows, row id in the observation and the label
        ids = torch.arange(start, start + 4)
        buffer.add({"x": ids.float().unsqueeze(-1)}, ids.unsqueeze(-1))
        added.extend(ids.tolist())
        assert len(buffer) == min(len(added), 10) <= buffer.capacity
        held = sorted(buffer.storage["actions"][: len(buffer), 0].tolist())
        assert held == sorted(added[-10:])  # the newest rows, oldest overwritten first
    buffer.add({"x": torch.arange(100, 125).float().unsqueeze(-1)}, torch.arange(100, 125).unsqueeze(-1))
    assert len(buffer) == 10
    assert sorted(buffer.storage["actions"][:, 0].tolist()) == list(range(115, 125))
    obs, actions = buffer.sample(64)
    assert torch.equal(obs["x"].long(), actions)  # rows stay together


# --- datasets --------------------------------------------------------------------------


def test_record_expert_and_save_load_round_trip(tmp_path) -> None:
    env = small_t1(num_envs=4, max_steps=5)
    dataset = record_expert(env, GoalSeekingExpert(env.action_space), transitions=30, seed=3)
    assert len(dataset) == 30
    assert dataset.actions.shape == (30, 3) and dataset.actions.dtype == torch.long
    assert set(dataset.obs) == {"agent_x", "agent_pos"} and dataset.obs["agent_x"].shape[0] == 30
    # 8 steps of 4 envs with 5-step episodes: each env's rows change episode id at step 5.
    assert torch.equal(dataset.episode[:20], torch.arange(4).repeat(5))
    assert set(dataset.episode[20:].tolist()) == {4, 5, 6, 7}
    assert dataset.returns.shape == (4,)

    path = tmp_path / "data" / "expert.pt"
    dataset.save(path)
    raw = torch.load(path, weights_only=True)
    assert raw["format"] == "swarmgnn-expert-dataset/1"
    loaded = ExpertDataset.load(path)
    assert torch.equal(loaded.actions, dataset.actions) and torch.equal(loaded.episode, dataset.episode)
    assert torch.equal(loaded.returns, dataset.returns)
    for key, value in dataset.obs.items():
        assert torch.equal(loaded.obs[key], value)

    train, held = dataset.split_episodes(0.25, seed=0)
    assert len(train) + len(held) == 30
    assert not set(train.episode.tolist()) & set(held.episode.tolist())


def test_dataset_errors_name_the_field(tmp_path) -> None:
    with pytest.raises(ConfigError, match="no such dataset file"):
        ExpertDataset.load(tmp_path / "missing.pt", field="learner.options.dataset")
    torch.save({"something": torch.zeros(2)}, tmp_path / "other.pt")
    with pytest.raises(ConfigError, match="not a swarmgnn expert dataset"):
        ExpertDataset.load(tmp_path / "other.pt")
    # A dataset of another task's observations does not fit.
    env = small_t1(num_envs=2, max_steps=5)
    other = make_task("obstacle_avoidance", num_envs=2, n_agents=3, max_steps=5, seed=0)
    wrong = record_expert(other, GoalSeekingExpert(other.action_space), transitions=10, seed=0)
    with pytest.raises(ConfigError, match="do not match"):
        BC(env, policy_for(env), BCConfig(), dataset=wrong)


def sized_dataset(n: int, rows: int) -> ExpertDataset:
    """`rows` states of an `n`-robot team; observation `x [rows, n, 1]` and labels hold the row id."""
    ids = torch.arange(rows)
    return ExpertDataset(
        {"x": ids.float().view(-1, 1, 1).expand(rows, n, 1), "step": ids},
        ids.unsqueeze(-1).expand(rows, n),
        ids,
        torch.zeros(0),
    )


def test_team_size_buffers_draw_each_minibatch_from_one_size_in_proportion() -> None:
    buffers = TeamSizeBuffers()
    buffers.fill([sized_dataset(3, 30), sized_dataset(5, 10), sized_dataset(3, 20)])
    assert buffers.team_sizes == [3, 5] and len(buffers) == 60
    assert len(buffers.rings[3]) == 50 and len(buffers.rings[5]) == 10  # same-size datasets joined
    generator = torch.Generator().manual_seed(0)
    sizes = []
    for _ in range(600):
        obs, actions = buffers.sample(8, generator)
        n = actions.shape[1]
        assert obs["x"].shape == (8, n, 1) and torch.equal(obs["x"][..., 0].long(), actions)  # rows stay together
        sizes.append(n)
    share = sizes.count(5) / len(sizes)
    assert 0.11 < share < 0.23, share  # 10 of 60 rows hold 5 robots
    # Restored from its own state, and from a single `LabelBuffer`'s state (one size).
    restored = TeamSizeBuffers()
    restored.load_state_dict(buffers.state_dict())
    assert restored.team_sizes == [3, 5] and len(restored) == 60
    assert torch.equal(restored.rings[5].storage["actions"], buffers.rings[5].storage["actions"])
    single = LabelBuffer(capacity=12)
    single.add_dataset(sized_dataset(4, 7))
    restored.load_state_dict(single.state_dict())
    assert restored.team_sizes == [4] and len(restored) == 7
    assert restored.sample(5, generator)[1].shape == (5, 4)


def test_bc_learns_from_datasets_of_other_team_sizes(tmp_path) -> None:
    env = small_t1(num_envs=4, n_agents=3, max_steps=5)
    files = []
    for n in (3, 5):
        other = small_t1(num_envs=4, n_agents=n, max_steps=5)
        files.append(tmp_path / f"expert_n{n}.pt")
        record_expert(other, GoalSeekingExpert(other.action_space), transitions=24, seed=n).save(files[-1])
    config = parse_config(
        BCConfig, {"dataset": [str(f) for f in files], "batch_size": 6, "updates_per_step": 8}, "learner.options"
    )
    assert config.dataset == tuple(str(f) for f in files)
    bc = BC(env, policy_for(env), config)
    assert bc.buffer.team_sizes == [3, 5] and bc.expert_labels == 48
    bc.start(0)
    stats = bc.iterate()  # 8 gradient steps on minibatches of 3 and of 5 robots, then a 3-robot step
    assert stats.loss is not None and bc.updates == 8
    resumed = BC(env, policy_for(env), config)
    resumed.load_state_dict(bc.state_dict())
    assert resumed.buffer.team_sizes == [3, 5] and resumed.updates == 8
    # Another task's dataset still does not fit, whatever its size; an empty list is refused.
    other = make_task("obstacle_avoidance", num_envs=2, n_agents=5, max_steps=5, seed=0)
    wrong = record_expert(other, GoalSeekingExpert(other.action_space), transitions=10, seed=0)
    with pytest.raises(ConfigError, match="of 5 robots do not match"):
        BC(env, policy_for(env), BCConfig(), dataset=[wrong])
    with pytest.raises(ConfigError, match="learner.options.dataset: an empty list"):
        BC(env, policy_for(env), parse_config(BCConfig, {"dataset": []}, "learner.options"))


# --- behaviour cloning -------------------------------------------------------------------


@pytest.mark.slow
def test_bc_matches_the_goal_seeking_expert_on_held_out_states() -> None:
    torch.manual_seed(0)
    env = small_t1(num_envs=16, max_steps=40)
    expert = GoalSeekingExpert(env.action_space)
    dataset = record_expert(env, expert, transitions=3200, seed=1)
    train, held = dataset.split_episodes(0.2, seed=0)
    policy = policy_for(env)
    bc = BC(env, policy, BCConfig(batch_size=128, lr=3e-3, updates_per_step=40), dataset=train)
    assert bc.expert_labels == len(train)
    bc.start(2)
    for _ in range(20):
        stats = bc.iterate()
    assert bc.updates == 800 and bc.transitions == 20 * 16
    with torch.no_grad():
        predicted = policy.act(env.graph_builder(held.obs), deterministic=True)
    accuracy = float((predicted == held.actions).float().mean())
    assert accuracy > 0.85, accuracy
    assert stats.loss is not None and stats.loss < 0.6

    # On the same fresh episodes, the clone's return is close to the expert's.
    def mean_return(act) -> float:
        obs = env.reset(seed=7)
        for _ in range(env.max_steps):
            result = env.step(act(obs))
            obs = result.obs
        return float(result.info["episode_return"].mean())

    cloned = mean_return(bc.policy_actions)
    original = mean_return(lambda obs: expert.act(env.state()))
    assert cloned > 0.85 * original, (cloned, original)


def test_bc_records_its_dataset_from_the_expert_when_no_file_is_given() -> None:
    env = small_t1(num_envs=4, max_steps=5)
    bc = BC(
        env,
        policy_for(env),
        BCConfig(expert="goal_seeking", record_transitions=40, updates_per_step=1),
        expert=ConstantExpert(7),
    )
    bc.start(0)
    assert bc.expert_labels == 40 and len(bc.buffer) == 40
    assert bool((bc.buffer.rings[3].storage["actions"] == 7).all())
    stats = bc.iterate()
    assert stats.values["expert_labels"] == 40 and stats.loss is not None


# --- DAgger ------------------------------------------------------------------------------


def learner_acting_dagger(expert) -> tuple[DAgger, list[Tensor]]:
    """DAgger on 4 environments with beta 0 (the learner acts everywhere), started, and the list that
    records every action batch the env is stepped with."""
    torch.manual_seed(0)
    env = small_t1(num_envs=4, max_steps=6)
    config = DAggerConfig(beta_start=0.0, beta_decay=1.0, beta_min=0.0, updates_per_round=0, buffer_size=1000)
    dagger = DAgger(env, policy_for(env), config, expert=expert)
    taken: list[Tensor] = []
    step = env.step

    def recording_step(actions: Tensor):
        taken.append(actions.clone())
        return step(actions)

    env.step = recording_step  # type: ignore[method-assign]
    dagger.start(0)
    return dagger, taken


def test_dagger_labels_come_from_the_expert_while_the_learner_acts() -> None:
    dagger, taken = learner_acting_dagger(ConstantExpert(8))
    wanted: list[Tensor] = []
    for _ in range(12):
        wanted.append(dagger.policy_actions(dagger.obs))
        dagger.iterate()
    assert dagger.expert_labels == dagger.transitions == 48 and len(dagger.buffer) == 48
    assert bool((dagger.buffer.storage["actions"][:48] == 8).all())  # every label is the expert's
    assert all(torch.equal(a, w) for a, w in zip(taken, wanted, strict=True))  # the learner acted
    assert not all(bool((a == 8).all()) for a in taken)


class EchoingExpert(ConstantExpert):
    """A responding expert: its label is the team's action it was shown, plus one (recognizable)."""

    def __init__(self) -> None:
        super().__init__(0)
        self.shown: list[Tensor] = []

    def respond(self, state: dict[str, Tensor], actions: Tensor) -> Tensor:
        self.shown.append(actions.clone())
        return (actions + 1) % 9


def test_a_responding_expert_labels_the_learners_own_actions() -> None:
    expert = EchoingExpert()
    dagger, taken = learner_acting_dagger(expert)
    for _ in range(5):
        dagger.iterate()
    labels = dagger.buffer.storage["actions"][:20].view(5, 4, -1)
    assert all(torch.equal(a, s) for a, s in zip(taken, expert.shown, strict=True))  # shown what the team played
    assert all(torch.equal(label, (a + 1) % 9) for label, a in zip(labels, taken, strict=True))


def test_dagger_mixture_per_robot_and_per_env() -> None:
    env = small_t1(num_envs=64, n_agents=4, max_steps=6)
    dagger = DAgger(env, policy_for(env), DAggerConfig(mixture="robot"), expert=ConstantExpert(8))
    dagger.start(0)
    expert = torch.full((64, 4), 8)
    learner = dagger.policy_actions(dagger.obs)
    mixed = dagger.mixture_actions(dagger.obs, expert, beta=0.5)
    from_expert = (mixed == 8) & (learner != 8)
    from_learner = (mixed == learner) & (learner != 8)
    assert bool((from_expert | from_learner | (learner == 8)).all())
    assert 0.3 < float(from_expert.float().sum() / (learner != 8).float().sum()) < 0.7
    dagger.config.mixture = "env"
    mixed = dagger.mixture_actions(dagger.obs, expert, beta=0.5)
    per_env = (mixed == 8).all(dim=1) | (mixed == learner).all(dim=1)
    assert bool(per_env.all())


def test_dagger_state_dict_round_trip() -> None:
    env = small_t1(num_envs=2, max_steps=4)
    config = DAggerConfig(round_steps=2, updates_per_round=2, batch_size=4)
    dagger = DAgger(env, policy_for(env), config, expert=ConstantExpert(1))
    dagger.start(0)
    for _ in range(5):
        dagger.iterate()
    other = DAgger(env, policy_for(env), config, expert=ConstantExpert(1))
    other.load_state_dict(dagger.state_dict())
    assert (other.rounds, other.round_step, other.updates, other.expert_labels) == (2, 1, 4, 10)
    assert other.beta == dagger.beta and len(other.buffer) == 10


def test_labels_the_action_mask_rules_out_are_left_out_of_the_loss() -> None:
    """Edge-choice labels at blocked candidates (data_distribution's `candidate_range`) have
    log-probability -inf: the loss is the mean over the other robots, and their share is reported."""
    torch.manual_seed(0)
    env = make_task("data_distribution", n_agents=6, num_envs=2, max_steps=5, candidate_range=1.0)
    obs = env.reset(seed=0)
    for _ in range(3):  # robots hear neighbours that are farther than 1 m: their slots get blocked
        obs = env.step(torch.randint(0, 6, (2, 6))).obs
    graph = env.graph_builder(obs)
    b = env.graph_builder
    head = {"hidden": [8]}
    options = {"actor": {"backbone": "graphnet", "latent": 8, "steps": 1, "out_dim": 8}, "head": head}
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, options)
    log_prob = policy.distribution(graph).log_prob(torch.zeros(2, 6, dtype=torch.long))  # silence: open
    labels = torch.zeros(2, 6, dtype=torch.long)
    probs = policy.distribution(graph).probs
    blocked = probs == 0
    assert bool(blocked.any()), "no slot was blocked"
    envs, robots, slots = blocked.nonzero(as_tuple=True)
    labels[envs[0], robots[0]] = slots[0]
    loss, extra = imitation_loss(policy, graph, labels, env.action_space)
    kept = torch.ones(2, 6, dtype=torch.bool)
    kept[envs[0], robots[0]] = False
    assert loss.item() == pytest.approx(-log_prob[kept].mean().item(), rel=1e-6)
    assert extra["blocked_labels"] == pytest.approx(1 / 12)
    loss.backward()  # finite, with gradients


# --- continuous actions ----------------------------------------------------------------


def test_continuous_loss_is_the_mse_of_the_deterministic_action() -> None:
    torch.manual_seed(0)
    env = small_t1(num_envs=4, max_steps=5)
    space = ContinuousActions(2, -1.0, 1.0)
    b = env.graph_builder
    policy = build_actor_critic(space, b.node_dim, b.edge_dim, MLP_POLICY)
    graph = b(env.reset(seed=0))
    target = torch.rand(4, 3, 2) * 2 - 1
    loss, extra = imitation_loss(policy, graph, target, space)
    assert loss.item() == pytest.approx(((policy.act(graph, True) - target) ** 2).mean().item(), rel=1e-5)
    assert "mse" in extra
    first = loss.item()
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-2)
    for _ in range(100):
        loss, _ = imitation_loss(policy, graph, target, space)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert loss.item() < 0.25 * first, (first, loss.item())


@pytest.mark.skipif("point_flocking" not in TASKS or "flocking_central" not in EXPERTS, reason="no point flocking")
def test_dagger_runs_on_continuous_point_flocking() -> None:
    env = make_task("point_flocking", num_envs=4, n_agents=5, max_steps=8, seed=0)
    assert isinstance(env.action_space, ContinuousActions)
    b = env.graph_builder
    policy = build_actor_critic(env.action_space, b.node_dim, b.edge_dim, MLP_POLICY)
    expert = EXPERTS.get("flocking_central")(env.action_space, 0)
    dagger = DAgger(
        env,
        policy,
        DAggerConfig(beta_decay=0.5, beta_min=0.0, round_steps=4, updates_per_round=3, batch_size=8),
        expert=expert,
    )
    dagger.start(0)
    stats = [dagger.iterate() for _ in range(8)]
    assert dagger.rounds == 2 and "mse" in stats[3].values and torch.isfinite(torch.tensor(stats[7].loss))
    assert dagger.buffer.storage["actions"].shape[1:] == (5, env.action_space.dim)


# --- the expert ----------------------------------------------------------------------------


@pytest.mark.slow
def test_potential_field_expert_beats_goal_seeking_on_flocking() -> None:
    env = make_task("flocking", num_envs=8, n_agents=5, max_steps=100, seed=0, shared_reward=False)

    def team_return(expert) -> float:
        return float(record_expert(env, expert, transitions=800, seed=5).returns.mean())

    field = team_return(PotentialFieldExpert(env.action_space))
    seeking = team_return(GoalSeekingExpert(env.action_space))
    assert field > 1.1 * seeking, (field, seeking)
    state = env.state()
    assert PotentialFieldExpert(env.action_space).act(state).shape == (8, 5)
    continuous = PotentialFieldExpert(ContinuousActions(2, -1.0, 1.0)).act(state)
    assert continuous.shape == (8, 5, 2) and float(continuous.abs().max()) <= 1.0
    with pytest.raises(ConfigError):
        PotentialFieldExpert(DiscreteActions(5))


# --- options -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("config", "field"),
    [
        (DAggerConfig(beta_decay=1.5), "learner.options.beta_decay"),
        (DAggerConfig(beta_min=0.9, beta_start=0.5), "learner.options.beta_min"),
        (DAggerConfig(mixture="team"), "learner.options.mixture"),
        (DAggerConfig(buffer_size=0), "learner.options.buffer_size"),
        (DAggerConfig(round_steps=-1), "learner.options.round_steps"),
        (DAggerConfig(lr=0.0), "learner.options.lr"),
        (DAggerConfig(optimizer="lbfgs"), "learner.options.optimizer"),
        (BCConfig(), "learner.options.dataset"),
        (BCConfig(expert="goal_seeking", batch_size=0), "learner.options.batch_size"),
        (BCConfig(expert="goal_seeking", learner_action="greedy"), "learner.options.learner_action"),
    ],
)
def test_bad_options_raise_config_error(config, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        parse_config(type(config), config, "learner.options")
    assert err.value.field == field


def test_configs_reject_bad_imitation_options() -> None:
    base = {"task": {"name": "flocking"}, "model": {"name": "actor_critic"}}
    with pytest.raises(ConfigError, match="learner.options.beta"):
        config_from_dict({**base, "learner": {"name": "dagger", "options": {"beta": 0.5}}})
    with pytest.raises(ConfigError, match="learner.options.dataset"):
        config_from_dict({**base, "learner": {"name": "bc"}})
    env = small_t1(num_envs=2, max_steps=4)
    with pytest.raises(ConfigError, match="expert"):
        DAgger(env, policy_for(env), DAggerConfig())


# --- pretrain, then fine-tune with PPO -------------------------------------------------------


def test_bc_policy_starts_a_ppo_run(tmp_path) -> None:
    from swarmgnn.core.errors import RunError
    from swarmgnn.experiment.build import build_learner, build_policy_net, build_task
    from swarmgnn.experiment.checkpoint import load_checkpoint
    from swarmgnn.experiment.evaluate import policy_weights
    from swarmgnn.experiment.train import init_policy_from, train

    task = {"name": "go_to_position", "n_agents": 3, "num_envs": 4, "max_steps": 5}
    model = {"name": "actor_critic", "options": MLP_POLICY}
    bc = {"learner": {"name": "bc", "options": {"expert": "goal_seeking", "record_transitions": 40}}}
    bc_config = config_from_dict({"task": task, "model": model, **bc, "train": {"total_transitions": 8}})
    train(bc_config, tmp_path / "bc", show_progress=False)

    ppo = {"learner": {"name": "ppo", "options": {"rollout_steps": 2, "minibatch_size": 8, "epochs": 1}}}
    ppo_config = config_from_dict({"task": task, "model": model, **ppo, "train": {"total_transitions": 8}})
    env = build_task(ppo_config.task, seed=0)
    learner = build_learner(ppo_config, env, build_policy_net(ppo_config, env))
    init_policy_from(learner.policy_net, tmp_path / "bc")
    path = tmp_path / "bc" / "checkpoints" / "last.pt"
    cloned = policy_weights(load_checkpoint(path)["payload"]["learner"], path)
    for name, value in learner.policy_net.state_dict().items():
        assert torch.equal(value, cloned[name]), name

    ppo_config.train.init_from = str(tmp_path / "bc")
    summary = train(ppo_config, tmp_path / "ppo", show_progress=False)
    assert summary["transitions"] >= 8
    ppo_config.train.init_from = str(tmp_path / "missing")
    with pytest.raises(RunError, match="train.init_from"):
        train(ppo_config, tmp_path / "ppo2", show_progress=False)


def test_a_policy_with_a_shared_critic_starts_a_run_with_its_own_critic(tmp_path) -> None:
    """init_from loads every actor weight and leaves a critic that the source lacks (its backbone and
    its value head) at its initialization; a source whose actor differs is refused."""
    from swarmgnn.core.errors import RunError
    from swarmgnn.experiment.build import build_policy_net, build_task
    from swarmgnn.experiment.checkpoint import load_checkpoint
    from swarmgnn.experiment.evaluate import policy_weights
    from swarmgnn.experiment.train import init_policy_from, train

    task = {"name": "go_to_position", "n_agents": 3, "num_envs": 4, "max_steps": 5}
    shared = {**MLP_POLICY, "critic": "shared"}
    bc = {"learner": {"name": "bc", "options": {"expert": "goal_seeking", "record_transitions": 40}}}
    model = {"name": "actor_critic", "options": shared}
    train(
        config_from_dict({"task": task, "model": model, **bc, "train": {"total_transitions": 8}}),
        tmp_path / "bc",
        show_progress=False,
    )
    ppo = {"learner": {"name": "ppo", "options": {"rollout_steps": 2, "minibatch_size": 8, "epochs": 1}}}
    own_model = {"name": "actor_critic", "options": {**MLP_POLICY, "critic": None}}
    own = config_from_dict({"task": task, "model": own_model, **ppo})
    env = build_task(own.task, seed=0)
    net = build_policy_net(own, env)
    critic = ("critic_backbone.", "value_head.")
    fresh = {k: v.clone() for k, v in net.state_dict().items() if k.startswith(critic)}
    assert any(k.startswith("critic_backbone.") for k in fresh) and any(k.startswith("value_head.") for k in fresh)
    init_policy_from(net, tmp_path / "bc")
    path = tmp_path / "bc" / "checkpoints" / "last.pt"
    cloned = policy_weights(load_checkpoint(path)["payload"]["learner"], path)
    for name, value in net.state_dict().items():
        expected = fresh[name] if name.startswith(critic) else cloned[name]
        assert torch.equal(value, expected), name
    wider = {**MLP_POLICY, "critic": None, "actor": {**MLP_POLICY["actor"], "hidden": [24]}}
    other_config = config_from_dict({"task": task, "model": {"name": "actor_critic", "options": wider}, **ppo})
    other = build_policy_net(other_config, env)
    with pytest.raises(RunError, match="holds another network"):
        init_policy_from(other, tmp_path / "bc")


def test_init_log_std_sets_the_exploration_of_an_imitated_gaussian_policy(tmp_path) -> None:
    """A PPO run from an imitated continuous policy starts from its weights with the log-std the
    run sets; init_log_std without init_from, or on a policy without a Gaussian log-std, is refused."""
    from swarmgnn.core.errors import ConfigError
    from swarmgnn.experiment.checkpoint import load_checkpoint
    from swarmgnn.experiment.evaluate import policy_weights
    from swarmgnn.experiment.train import train

    task = {"name": "point_flocking", "n_agents": 5, "num_envs": 2, "max_steps": 4}
    model = {"name": "actor_critic", "options": {**MLP_POLICY, "critic": None}}
    bc = {"learner": {"name": "bc", "options": {"expert": "flocking_central", "record_transitions": 8}}}
    train(config_from_dict({"task": task, "model": model, **bc, "train": {"total_transitions": 4}}), tmp_path / "bc")
    source = tmp_path / "bc" / "checkpoints" / "last.pt"
    cloned = policy_weights(load_checkpoint(source)["payload"]["learner"], source)
    ppo = {"learner": {"name": "ppo", "options": {"rollout_steps": 2, "minibatch_size": 2, "epochs": 1, "lr": 1e-12}}}
    start = {"total_transitions": 4, "init_from": str(tmp_path / "bc"), "init_log_std": -2.0}
    train(config_from_dict({"task": task, "model": model, **ppo, "train": start}), tmp_path / "ppo")
    path = tmp_path / "ppo" / "checkpoints" / "last.pt"
    started = policy_weights(load_checkpoint(path)["payload"]["learner"], path)
    log_std = [name for name in started if name.endswith(".log_std")]
    assert log_std and float(cloned[log_std[0]][0]) != -2.0
    for name in log_std:
        torch.testing.assert_close(started[name], torch.full_like(started[name], -2.0), atol=1e-6, rtol=0)
    with pytest.raises(ConfigError, match="train.init_log_std"):
        config_from_dict({"task": task, "model": model, **ppo, "train": {"init_log_std": -2.0}})
    discrete = {"name": "go_to_position", "n_agents": 3, "num_envs": 2, "max_steps": 4}
    bc_discrete = {"learner": {"name": "bc", "options": {"expert": "goal_seeking", "record_transitions": 8}}}
    short = {"total_transitions": 4}
    train(config_from_dict({"task": discrete, "model": model, **bc_discrete, "train": short}), tmp_path / "bc_d")
    start_discrete = {**start, "init_from": str(tmp_path / "bc_d")}
    with pytest.raises(ConfigError, match="train.init_log_std"):
        train(config_from_dict({"task": discrete, "model": model, **ppo, "train": start_discrete}), tmp_path / "ppo_d")
