"""Every registered task, model, backbone and learner, and every file in configs/, driven by the registries.

Adding a component to a registry adds it to these tests; a learner or a config file these tests
do not know how to shrink fails `test_every_learner_has_a_tiny_setting` rather than going untested.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from swarmgnn.algos import LEARNERS
from swarmgnn.cli import app
from swarmgnn.core.config import describe_fields
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.learner import IterationStats, Learner
from swarmgnn.envs import TASKS, make_task
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task
from swarmgnn.experiment.config import config_from_dict, load_config, merge, parse_overrides
from swarmgnn.models import BACKBONES, MODELS, build_model

CONFIGS = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.yaml"))

# Overrides that make one iteration of each learner cheap and make it update at least once.
TINY_LEARNER = {
    "dqn": ["learner.options.learning_starts=1", "learner.options.batch_size=4", "learner.options.updates_per_step=1"],
    "ppo": ["learner.options.rollout_steps=2", "learner.options.minibatch_size=2", "learner.options.epochs=1"],
    "bc": [
        "learner.options.record_transitions=8",
        "learner.options.batch_size=4",
        "learner.options.updates_per_step=1",
    ],
    "dagger": ["learner.options.round_steps=1", "learner.options.updates_per_round=1", "learner.options.batch_size=2"],
}
# A task of each action type, for the models and learners that act in it.
TASK_OF_ACTION_TYPE = {"discrete": "go_to_position", "continuous": "point_flocking", "edge_choice": "coverage"}


def _tiny_task(name: str) -> list[str]:
    robots = 3 if name == "point_flocking" else 2
    return ["task.num_envs=2", f"task.n_agents={robots}", "task.max_steps=4", "train.validate_every=0"]


def _one_iteration(config) -> IterationStats:
    env = build_task(config.task, seed=config.seed)
    learner = build_learner(config, env, build_policy_net(config, env))
    assert isinstance(learner, Learner)
    learner.start(config.seed)
    stats = learner.iterate()
    assert isinstance(stats, IterationStats)
    assert learner.transitions > 0
    return stats


def test_every_learner_has_a_tiny_setting() -> None:
    assert set(TINY_LEARNER) == set(LEARNERS.names())
    assert {TASKS.get(name)().action_type for name in TASKS.names()} <= set(TASK_OF_ACTION_TYPE)


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_config_file_loads_and_runs_one_iteration(path: Path) -> None:
    config = load_config(path)
    small = load_config(path, _tiny_task(config.task.name) + TINY_LEARNER[config.learner.name])
    assert small.to_dict()["learner"]["name"] == config.learner.name
    _one_iteration(small)
    # The resolved config reads back to itself: what config.yaml holds is what ran.
    assert config_from_dict(config.to_dict()) == config


@pytest.mark.parametrize("learner", LEARNERS.names())
def test_every_learner_runs_one_iteration_from_its_defaults(learner: str) -> None:
    options = LEARNERS.get(learner)
    model = next(n for n in MODELS.names() if MODELS.get(n).network == options.network)
    task = TASK_OF_ACTION_TYPE["discrete"]
    raw = {"task": {"name": task}, "model": {"name": model}, "learner": {"name": learner, "options": {}}}
    if options.needs_expert or learner == "bc":
        raw["learner"]["options"]["expert"] = "goal_seeking"
    base = config_from_dict(raw)
    overrides = _tiny_task(task) + TINY_LEARNER[learner]
    _one_iteration(config_from_dict(merge(base.to_dict(), parse_overrides(overrides))))


@pytest.mark.parametrize("task", TASKS.names())
def test_every_task_steps_in_batches_and_builds_graphs(task: str) -> None:
    n = 3
    env = make_task(task, num_envs=2, n_agents=n, max_steps=3, seed=0)
    obs = env.reset(seed=0)
    graph = env.graph_builder(obs)
    assert isinstance(graph, GraphBatch) and graph.agent_index.shape == (2, n)
    assert graph.x.shape[1] == env.graph_builder.node_dim and graph.edge_attr.shape[1] == env.graph_builder.edge_dim
    assert env.action_space.kind == TASKS.get(task)().action_type
    generator = torch.Generator().manual_seed(0)
    for _ in range(3):
        result = env.step(env.action_space.sample((2, n), generator=generator))
        assert result.reward.shape == (2, n)
        assert result.terminated.shape == result.truncated.shape == (2,)
    assert bool(result.truncated.all()) and result.info["episode_return"].shape == (2,)
    assert set(env.metric_names) <= {k.removeprefix("metric/") for k in result.info if k.startswith("metric/")}


@pytest.mark.parametrize("model", MODELS.names())
def test_every_model_acts_in_every_task_of_its_action_types(model: str) -> None:
    config_class = MODELS.get(model)
    tasks = [TASK_OF_ACTION_TYPE[t] for t in config_class.action_types if t in TASK_OF_ACTION_TYPE]
    assert tasks
    for task in tasks:
        env = make_task(task, num_envs=2, n_agents=3, max_steps=3, seed=0)
        net = build_model(model, env.graph_builder.node_dim, env.graph_builder.edge_dim, env.action_space, {})
        graph = env.graph_builder(env.reset(seed=0))
        with torch.no_grad():
            out = net(graph)
        assert out.shape[:2] == (2, 3) and torch.isfinite(out.float()).all()


@pytest.mark.parametrize("name", sorted({*TASKS.names(), *MODELS.names(), *BACKBONES.names(), *LEARNERS.names()}))
def test_list_name_prints_every_setting(name: str) -> None:
    result = CliRunner().invoke(app, ["list", name], terminal_width=200)
    assert result.exit_code == 0, result.output
    for registry in (TASKS, MODELS, BACKBONES, LEARNERS):
        if name in registry:
            for setting_name, *_ in describe_fields(registry.get(name)):
                assert setting_name in result.output, (name, setting_name)


@pytest.mark.parametrize(
    ("raw", "value"),
    [
        ("3e-5", 3e-5),
        ("1E6", 1e6),
        ("2.5e+3", 2500.0),
        ("-2.5E-1", -0.25),
        ("3.0e-5", 3e-5),
        ("12", 12),
        ("1e", "1e"),
        ("e5", "e5"),
    ],
)
def test_overrides_and_config_files_read_exponent_floats_as_numbers(raw: str, value: object, tmp_path: Path) -> None:
    """YAML 1.1 leaves `3e-5` a string; configs read it as the number users mean, in overrides and in files."""
    parsed = parse_overrides([f"learner.options.lr={raw}"])["learner"]["options"]["lr"]
    assert parsed == value and type(parsed) is type(value)
    if isinstance(value, float) and value > 0:
        path = tmp_path / "c.yaml"
        path.write_text(f"task: {{name: go_to_position}}\nlearner: {{name: ppo, options: {{lr: {raw}}}}}\n")
        assert load_config(path).learner.options.lr == value


def test_whole_number_floats_fill_integer_fields() -> None:
    """`train.total_transitions=1e6` is the integer 1,000,000; a fraction is still refused."""
    from swarmgnn.core.errors import ConfigError

    base = {"task": {"name": "go_to_position"}, "learner": {"name": "ppo"}}
    config = config_from_dict(merge(base, parse_overrides(["train.total_transitions=1e6"])))
    assert config.train.total_transitions == 1_000_000 and type(config.train.total_transitions) is int
    with pytest.raises(ConfigError, match="train.total_transitions: expected an integer, got 2.5"):
        config_from_dict(merge(base, parse_overrides(["train.total_transitions=2.5"])))
