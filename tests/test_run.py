"""The run loop's parts: every learner satisfies the `Learner` protocol and reports `IterationStats`;
a `Run`'s steps write the run folder's layout; a resumed run continues the counters (tests/test_resume.py:
it continues exactly)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import torch
from tiny_runs import TINY_DQN

from swarmgnn.core.errors import RunError
from swarmgnn.core.learner import IterationStats, Learner
from swarmgnn.experiment import run as run_module
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.run import RowStats, Run, metrics_columns

TASK = {"name": "go_to_position", "n_agents": 2, "num_envs": 4, "max_steps": 5}
ACTOR_CRITIC = {"name": "actor_critic", "options": {"actor": {"backbone": "mlp", "hidden": [8]}}}
LEARNERS = {
    "dqn": {
        "model": {"name": "gat_q", "options": {"hidden": [8, 8], "head": [8]}},
        "learner": {"name": "dqn", "options": {"learning_starts": 8, "batch_size": 8, "buffer_size": 100}},
    },
    "ppo": {
        "model": ACTOR_CRITIC,
        "learner": {"name": "ppo", "options": {"rollout_steps": 5, "epochs": 1, "minibatch_size": 8}},
    },
    "bc": {
        "model": ACTOR_CRITIC,
        "learner": {
            "name": "bc",
            "options": {"expert": "goal_seeking", "record_transitions": 40, "batch_size": 8, "updates_per_step": 1},
        },
    },
    "dagger": {
        "model": ACTOR_CRITIC,
        "learner": {
            "name": "dagger",
            "options": {"expert": "goal_seeking", "round_steps": 2, "updates_per_round": 1, "batch_size": 4},
        },
    },
}
# The command line's tiny DQN run, validated too.
TINY = {**TINY_DQN, "train": {**TINY_DQN["train"], "validate_every": 160, "validate_episodes": 2}}


def tiny(total: int = 320, **train: int) -> ExperimentConfig:
    return config_from_dict({**TINY, "train": {**TINY["train"], "total_transitions": total, **train}})


def read_rows(run_dir: Path) -> list[dict[str, str]]:
    with RunLayout(run_dir).metrics.open() as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_every_learner_is_a_learner_and_iterates_to_typed_stats(name: str) -> None:
    torch.manual_seed(0)
    config = config_from_dict({"name": name, "task": TASK, **LEARNERS[name]})
    env = build_task(config.task, seed=0)
    learner = build_learner(config, env, build_policy_net(config, env))
    assert isinstance(learner, Learner)
    assert isinstance(learner.log_keys, tuple) and isinstance(learner.policy_net, torch.nn.Module)
    learner.start(0)
    steps = [learner.iterate() for _ in range(10)]  # 10 batched steps: two 5-step episodes per env
    assert all(isinstance(stats, IterationStats) for stats in steps)
    assert learner.transitions == 10 * 4 * (5 if name == "ppo" else 1) and learner.updates > 0
    for stats in steps:
        assert set(stats.values) <= set(learner.log_keys)
        assert all(isinstance(value, float) for value in stats.values.values())
        assert (stats.epsilon is not None) == (name == "dqn")
        assert stats.loss is None or math.isfinite(stats.loss)
    finished = [stats.episodes for stats in steps if stats.episodes is not None]
    assert finished and all(set(e) == {"episode_return", *(f"metric/{m}" for m in env.metric_names)} for e in finished)
    assert all(v.shape == finished[0]["episode_return"].shape for e in finished for v in e.values())


def test_a_non_learner_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(run_module, "build_learner", lambda config, env, net: object())
    with pytest.raises(RunError, match="Learner protocol"):
        Run(tiny(), tmp_path / "run").build()


def test_row_stats_average_between_rows() -> None:
    row = RowStats(("on_goal",), ("beta", "accuracy"))
    episodes = {"episode_return": torch.tensor([1.0, 3.0]), "metric/on_goal": torch.tensor([0.0, 1.0])}
    assert row.add(IterationStats(episodes=episodes, loss=2.0, values={"beta": 1.0})) == 2
    assert row.add(IterationStats(loss=4.0, epsilon=0.5, values={"beta": 0.5})) == 0
    means = row.means()
    assert means["episode_return"] == 2.0 and means["metric/on_goal"] == 0.5
    assert means["loss"] == 3.0 and means["beta"] == 0.75 and means["epsilon"] == 0.5
    assert math.isnan(means["accuracy"])
    row.clear()
    assert all(math.isnan(v) for k, v in row.means().items() if k != "epsilon")


def test_the_steps_of_a_run_write_its_folder(tmp_path: Path) -> None:
    run = Run(tiny(), tmp_path / "run", show_progress=False)
    summary = run.train()
    layout = run.layout
    assert summary["transitions"] == 320 and summary["episodes"] == run.episodes > 0
    for path in (layout.config, layout.metrics, layout.last_checkpoint, layout.best_checkpoint, layout.train_summary):
        assert path.is_file(), path
    rows = read_rows(layout.root)
    assert list(rows[0]) == metrics_columns(tuple(run.env.metric_names), run.learner.log_keys)
    assert [int(r["transitions"]) for r in rows] == [80, 160, 240, 320]
    validated = [not math.isnan(float(r["validation_return"])) for r in rows]
    assert validated == [False, True, False, True]  # validation is logged once, with the next row
    assert int(rows[-1]["updates"]) == run.learner.updates


def test_a_resumed_run_continues_the_counters(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    first = Run(tiny(total=160), run_dir, show_progress=False)
    first.train()
    updates, episodes = first.learner.updates, first.episodes

    resumed = Run(tiny(total=320), run_dir, show_progress=False)
    resumed.build()
    resumed.resume()  # restores everything: no start(), no fresh episodes
    assert resumed.learner.transitions == 160 and resumed.learner.updates == updates
    assert resumed.episodes == episodes and resumed.best_validation == first.best_validation
    assert resumed.wall_before > 0
    assert (resumed.last_row, resumed.last_validation, resumed.last_checkpoint) == (160, 160, 160)
    for key, value in first.learner.obs.items():  # the observation the first run would have acted on next
        assert torch.equal(resumed.learner.obs[key], value)
    while not resumed.row_due():
        resumed.iterate()
    row = resumed.log_row()
    assert row["transitions"] == 240 and row["episodes"] > episodes and row["updates"] > updates
    resumed.logger.close()

    summary = Run(tiny(total=320), run_dir, show_progress=False).train(resume=True)
    assert summary["transitions"] == 320
    assert [int(r["transitions"]) for r in read_rows(run_dir)] == [80, 160, 240, 320]  # no stretch twice
