"""The swarmgnn command end to end on tiny runs, and its one-line errors for bad input."""

import csv
import json
from pathlib import Path

import pytest
import torch
import yaml
from tiny_runs import TINY_DQN
from typer.testing import CliRunner

from swarmgnn.cli import app, main
from swarmgnn.envs import TASKS

TINY = TINY_DQN


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    text = result.stderr.strip() if result.stderr else result.output.strip()
    assert "Traceback" not in result.output and "Traceback" not in (result.stderr or "")
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert len(text.splitlines()) == 1, text
    for fragment in fragments:
        assert fragment in text, text


@pytest.fixture
def tiny_config(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture
def trained_run(tmp_path, tiny_config):
    run = tmp_path / "run"
    result = invoke("train", "--config", tiny_config, "--out", run, "--no-progress")
    assert result.exit_code == 0, result.output
    return run


def test_train_writes_a_run_folder(trained_run):
    assert (trained_run / "config.yaml").is_file()
    assert (trained_run / "checkpoints" / "last.pt").is_file()
    assert list((trained_run / "tb").glob("events.out.tfevents.*"))
    rows = list(csv.DictReader((trained_run / "metrics.csv").open()))
    assert [int(r["transitions"]) for r in rows] == [80, 160, 240, 320]
    assert {"episode_return", "loss", "epsilon", "env_steps_per_s", "metric/obstacle_collisions"} <= set(rows[0])
    saved = torch.load(trained_run / "checkpoints" / "last.pt", weights_only=True)
    assert saved["meta"]["task"] == "obstacle_avoidance" and saved["meta"]["model"] == "gat_q"


def test_resume_continues_from_the_checkpoint(trained_run):
    config = yaml.safe_load((trained_run / "config.yaml").read_text())
    assert config["train"]["total_transitions"] == 320
    result = invoke("train", "--resume", trained_run, "train.total_transitions=480", "--no-progress")
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((trained_run / "metrics.csv").open()))
    assert [int(r["transitions"]) for r in rows] == [80, 160, 240, 320, 400, 480]
    saved = torch.load(trained_run / "checkpoints" / "last.pt", weights_only=True)
    assert saved["meta"]["progress"]["transitions"] == 480
    assert saved["payload"]["learner"]["buffer"]["size"] == 480  # the replay buffer came back too


def test_resume_after_a_kill_drops_rows_past_the_checkpoint(trained_run):
    with (trained_run / "metrics.csv").open("a") as f:
        f.write("400,99,0,1.0,0,0,0,0,,0,0,0,0\n")  # logged, then killed before the next checkpoint
    result = invoke("train", "--resume", trained_run, "train.total_transitions=400", "--no-progress")
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((trained_run / "metrics.csv").open()))
    assert [int(r["transitions"]) for r in rows] == [80, 160, 240, 320, 400]
    assert rows[-1]["episodes"] != "99"


def test_eval_plot_render(trained_run, tmp_path):
    result = invoke("eval", trained_run, "--episodes", 6, "--agents", "2,4")
    assert result.exit_code == 0, result.output
    data = json.loads((trained_run / "eval" / "trained_n2-4.json").read_text())
    assert set(data["sizes"]) == {"2", "4"}
    stats = data["sizes"]["4"]
    assert set(stats) == {"trained", "random", "idle", "goal_seeking"}
    assert stats["idle"]["normalized_return"] == 0 and stats["goal_seeking"]["normalized_return"] == 1
    assert {"mean", "ci95"} <= set(stats["trained"]["team_return"])
    assert "metric/obstacle_collisions" in stats["trained"]
    result = invoke("eval", trained_run, "--episodes", 4, "--policy", "goal_seeking", "--no-baselines")
    assert result.exit_code == 0, result.output
    result = invoke("eval", trained_run, "--episodes", 4, "--set", "task.options.start_jitter=0.0", "--name", "fixed")
    assert result.exit_code == 0, result.output
    fixed = json.loads((trained_run / "eval" / "fixed.json").read_text())
    assert fixed["task_spec"]["options"]["start_jitter"] == 0.0
    one_line_error(invoke("eval", trained_run, "--set", "learner.options.lr=1"), "--set")

    result = invoke("plot", trained_run, "-o", tmp_path / "curves.png")
    assert result.exit_code == 0 and (tmp_path / "curves.png").stat().st_size > 1000
    result = invoke("render", trained_run, "-o", tmp_path / "ep.gif")
    assert result.exit_code == 0, result.output
    import imageio.v2 as imageio

    frames = imageio.mimread(tmp_path / "ep.gif")
    assert len(frames) == 10


@pytest.mark.parametrize("task", TASKS.names())
def test_render_draws_a_tiny_run_of_every_task(task, tmp_path):
    steps = 4
    config = {
        "name": f"tiny_{task}",
        "task": {"name": task, "n_agents": 3, "num_envs": 2, "max_steps": steps},
        "model": {"name": "actor_critic", "options": {"actor": {"backbone": "mlp", "hidden": [8]}}},
        "learner": {"name": "ppo", "options": {"rollout_steps": 2, "epochs": 1, "minibatch_size": 4}},
        "train": {"total_transitions": 8, "log_every": 4, "checkpoint_every": 8},
    }
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(config))
    run, gif = tmp_path / "run", tmp_path / "episode.gif"
    assert main(["train", "-c", str(path), "--out", str(run), "--no-progress"]) == 0
    assert main(["render", str(run), "-o", str(gif), "--agents", "4"]) == 0
    import imageio.v3 as iio

    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == steps and frames.shape[-1] == 3
    assert len({frame.tobytes() for frame in frames}) == steps  # every step drawn (the title changes at least)
    # Every task evaluates beside its own baselines, normalized by its normalizing expert.
    assert main(["eval", str(run), "--episodes", "2"]) == 0
    results = json.loads((run / "eval" / "trained.json").read_text())["sizes"]["3"]
    options = TASKS.get(task)
    assert list(results) == ["trained", *options.baselines]
    assert results[options.normalizing_expert]["normalized_return"] == pytest.approx(1.0)


def test_list_names_every_registry():
    result = invoke("list")
    assert result.exit_code == 0
    for name in ("go_to_position", "flocking", "obstacle_avoidance", "gat_q", "dqn", "random", "idle", "goal_seeking"):
        assert name in result.output


@pytest.mark.parametrize(
    "override, fragments",
    [
        ("task.name=swim", ["task.name", "go_to_position"]),
        ("model.name=cnn", ["model.name", "gat_q"]),
        ("learner.name=sac", ["learner.name", "dqn"]),
        ("task.n_agents=0", ["task.n_agents", "in [1, "]),
        ("task.num_envs=0", ["task.num_envs", "in [1, "]),
        ("task.n_agents=five", ["task.n_agents", "integer"]),
        ("learner.options.lr=fast", ["learner.options.lr", "number"]),
        ("learner.options.batchsize=3", ["learner.options.batchsize", "batch_size"]),
        ("trian.total_transitions=3", ["trian", "allowed"]),
        ("task.options.gaol=1", ["gaol", "goal"]),
        ("task.topology=ring", ["task.topology", "radius"]),
        ("device=tpu", ["device", "cpu"]),
    ],
)
def test_bad_config_is_a_one_line_error(tiny_config, tmp_path, override, fragments):
    result = invoke("train", "--config", tiny_config, "--out", tmp_path / "bad", override, "--no-progress")
    one_line_error(result, *fragments)
    assert not (tmp_path / "bad" / "checkpoints").exists()


def test_missing_things_are_one_line_errors(tmp_path, trained_run, tiny_config):
    one_line_error(invoke("eval", tmp_path / "nowhere"), "run", "nowhere")
    one_line_error(invoke("train", "--config", tmp_path / "none.yaml"), "--config")
    one_line_error(invoke("eval", trained_run, "--policy", "oracle"), "--policy", "goal_seeking")
    one_line_error(invoke("eval", trained_run, "--agents", "0"), "--agents")
    one_line_error(invoke("train", "--config", tiny_config, "--out", trained_run), "--out", "--resume")


def test_checkpoint_from_another_model_or_task_is_refused(tmp_path, trained_run):
    other = dict(TINY, task=dict(TINY["task"], name="go_to_position"))
    path = tmp_path / "other.yaml"
    path.write_text(yaml.safe_dump(other))
    assert invoke("train", "--config", path, "--out", tmp_path / "other", "--no-progress").exit_code == 0
    before = (trained_run / "checkpoints" / "last.pt").read_bytes()
    one_line_error(
        invoke("eval", trained_run, "--checkpoint", tmp_path / "other" / "checkpoints" / "last.pt"),
        "checkpoint",
        "task",
    )
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    one_line_error(invoke("eval", trained_run, "--checkpoint", garbage), "checkpoint")
    assert (trained_run / "checkpoints" / "last.pt").read_bytes() == before  # nothing lost
    assert Path(trained_run / "metrics.csv").is_file()


def test_usage_errors_of_the_script_are_one_line(capsys, trained_run):
    from swarmgnn.cli import main

    assert main(["eval", str(trained_run), "--episodes", "abc"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--episodes" in err and err.startswith("error:")
    assert main(["evaluate"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "evaluate" in err
    assert main(["list"]) == 0


def test_validation_keeps_the_best_checkpoint(tiny_config, tmp_path):
    run = tmp_path / "validated"
    args = ["train.validate_every=160", "train.validate_episodes=4", "--no-progress"]
    result = invoke("train", "--config", tiny_config, "--out", run, *args)
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((run / "metrics.csv").open()))
    validated = [r for r in rows if r["validation_return"] not in ("", "nan")]
    scores = [float(r["validation_return"]) for r in validated]
    assert len(scores) == 2
    # the task's metrics of the greedy validation episodes are logged beside the return
    assert all(0.0 <= float(r["validation/final_goal_distance"]) < 10 for r in validated)
    best = torch.load(run / "checkpoints" / "best.pt", weights_only=True)
    assert best["meta"]["progress"]["best_validation"] == max(scores)
    result = invoke("eval", run, "--episodes", 4, "--checkpoint", run / "checkpoints" / "best.pt")
    assert result.exit_code == 0, result.output
