"""`swarmgnn sweep` end to end on a local Ray: a 2 x 2 grid x 2 seeds of tiny runs, one configuration
failing in its trials (a flocking expert cannot act in a discrete task: valid config, failing build),
the second invocation skipping what finished and resuming what did not, the ranked table against
the trials' own metrics.csv, --dry-run, and bad sweep files as one-line errors before any trial."""

import copy
import csv
import json
import math
import os
from pathlib import Path

import pytest
import ray
import yaml
from tiny_runs import TINY_DQN
from typer.testing import CliRunner

from swarmgnn.cli import app
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.stats import mean_ci
from swarmgnn.sweep.spec import SweepSpec, expand, load_sweep
from swarmgnn.sweep.table import TrialRecord, rank, team_size_table
from swarmgnn.sweep.tune import start_ray

TINY = copy.deepcopy(TINY_DQN)
TINY["train"] = {"total_transitions": 160, "log_every": 40, "checkpoint_every": 80}
SWEEP = {
    "name": "tiny",
    "base": TINY,
    "grid": {"learner.options.lr": [1e-3, 3e-4], "learner.options.exploration_expert": [None, "flocking_central"]},
    "seeds": [0, 1],
    "metric": "episode_return",
    "mode": "max",
}
FAILING_EXPERT = "flocking_central"


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def local_ray():
    start_ray(None, 2)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def swept(local_ray, tmp_path_factory):
    """The sweep run once: (sweep file, sweep folder, the command's result)."""
    root = tmp_path_factory.mktemp("sweep")
    path = root / "tiny.yaml"
    path.write_text(yaml.safe_dump(SWEEP, sort_keys=False))
    out = root / "out"
    return path, out, invoke("sweep", path, "--out", out, "--workers", 2)


@ray.remote
def _niceness() -> int:
    return os.nice(0)


@pytest.mark.slow
def test_trials_run_at_the_sweeps_own_priority(local_ray):
    assert ray.get(_niceness.remote()) == os.nice(0)  # Ray's default adds 15 to its workers' niceness


@ray.remote
def _start_environment() -> dict[str, str]:
    """The worker process's environment as it was when the process started (glibc reads it then)."""
    entries = Path("/proc/self/environ").read_bytes().split(b"\0")
    return dict(e.decode().split("=", 1) for e in entries if b"=" in e)


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="Linux's /proc")
def test_trial_workers_start_with_the_single_arena_allocator(local_ray):
    from swarmgnn.experiment.allocator import SINGLE_ARENA_ENV

    environment = ray.get(_start_environment.remote())
    for key, value in SINGLE_ARENA_ENV.items():
        assert environment.get(key) == value


def _summary(out):
    return json.loads((out / "sweep.json").read_text())


def _final(run_dir, metric):
    with (run_dir / "metrics.csv").open() as f:
        values = [float(row[metric]) for row in csv.DictReader(f) if row[metric] not in ("", "nan")]
    values = [v for v in values if not math.isnan(v)]
    return values[-1]


@pytest.mark.slow
def test_sweep_runs_every_trial_and_records_the_failures(swept):
    _, out, result = swept
    assert result.exit_code == 1, result.output  # some trials failed, no --allow-failures
    trials = _summary(out)["trials"]
    assert len(trials) == 8
    failed = [t for t in trials if t["status"] == "failed"]
    assert {t["varied"]["learner.options.exploration_expert"] for t in failed} == {FAILING_EXPERT}
    assert len(failed) == 4
    for t in failed:
        assert t["error"].startswith("expert: flocking experts give continuous actions"), t["error"]
        assert "\n" not in t["error"]
        assert (out / "errors" / f"{t['trial']}.txt").is_file()  # the traceback, beside the run folders
    finished = [t for t in trials if t["status"] == "finished"]
    assert len(finished) == 4
    for t in finished:
        run = RunLayout(out / "trials" / t["trial"])
        assert run.root.resolve() == (out / "trials" / t["trial"]).resolve()
        assert run.train_summary.is_file() and run.config.is_file() and run.last_checkpoint.is_file()
        assert run.foreign_entries() == []  # nothing of Ray's in a run folder
        assert yaml.safe_load(run.config.read_text())["seed"] == t["seed"]
    assert any((out / "ray").iterdir())
    assert (out / "sweep.png").is_file() and (out / "sweep.md").is_file()
    assert "failed" in result.output and "flocking experts" in result.output


@pytest.mark.slow
def test_ranked_table_matches_the_trials_own_metrics(swept):
    _, out, _ = swept
    summary = _summary(out)
    by_config = {}
    for t in summary["trials"]:
        if t["status"] == "finished":
            value = _final(out / "trials" / t["trial"], "episode_return")
            assert t["final_metric"] == pytest.approx(value)
            by_config.setdefault(t["config_id"], []).append(value)
    means = {c: mean_ci(v) for c, v in by_config.items()}
    expected = sorted(means, key=lambda c: -means[c]["mean"])
    assert summary["ranking"][: len(expected)] == expected
    markdown = (out / "sweep.md").read_text()
    for config_id, stats in means.items():
        assert f"{stats['mean']:.3f} ± {stats['ci95']:.3f}" in markdown
        assert config_id in markdown
    assert "## Failed trials" in markdown


@pytest.mark.slow
def test_second_invocation_skips_finished_trials_and_resumes_killed_ones(swept):
    path, out, _ = swept
    finished = [t for t in _summary(out)["trials"] if t["status"] == "finished"]
    killed = out / "trials" / finished[0]["trial"]
    (killed / "train_summary.json").unlink()  # as a run killed after its last checkpoint leaves it
    kept = {t["trial"]: (out / "trials" / t["trial"] / "metrics.csv").stat().st_mtime_ns for t in finished[1:]}
    rows_before = (killed / "metrics.csv").read_text()

    listed = invoke("sweep", path, "--out", out, "--dry-run")
    assert listed.exit_code == 0, listed.output
    assert listed.output.count("finished") == 3 and "resumable" in listed.output and listed.output.count("new") == 4

    again = invoke("sweep", path, "--out", out, "--workers", 2, "--allow-failures")
    assert again.exit_code == 0, again.output
    assert "5 of 8 trials to run (1 resumed)" in again.output
    for name, mtime in kept.items():
        assert (out / "trials" / name / "metrics.csv").stat().st_mtime_ns == mtime  # not retrained
    assert (killed / "train_summary.json").is_file()
    assert (killed / "metrics.csv").read_text() == rows_before
    statuses = sorted(t["status"] for t in _summary(out)["trials"])
    assert statuses == ["failed"] * 4 + ["finished"] * 4


@pytest.mark.slow
def test_a_per_value_budget_keeps_the_trials_and_resumes_only_them(swept, tmp_path):
    path, out, _ = swept
    sweep = copy.deepcopy(SWEEP)
    sweep["per_value"] = {"learner.options.lr": {1e-3: {"train.total_transitions": 320}}}
    longer = tmp_path / "tiny.yaml"  # the same name: the same sweep, trial folders and ids
    longer.write_text(yaml.safe_dump(sweep, sort_keys=False))
    plan = load_sweep(longer, out)
    assert [t.name for t in plan.trials] == [t.name for t in load_sweep(path, out).trials]
    assert {t.config.train.total_transitions for t in plan.trials if t.varied["learner.options.lr"] == 1e-3} == {320}
    assert {t.config.train.total_transitions for t in plan.trials if t.varied["learner.options.lr"] != 1e-3} == {160}
    listed = invoke("sweep", longer, "--out", out, "--dry-run")
    assert listed.exit_code == 0, listed.output
    finished = [t for t in _summary(out)["trials"] if t["status"] == "finished"]
    grown = sum(t["varied"]["learner.options.lr"] == 1e-3 for t in finished)
    assert listed.output.count("resumable") == grown and listed.output.count("finished") == len(finished) - grown


def test_dry_run_lists_the_trials_and_writes_nothing(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(SWEEP, sort_keys=False))
    out = tmp_path / "out"
    result = invoke("sweep", path, "--out", out, "--dry-run")
    assert result.exit_code == 0, result.output
    assert result.output.count("new") == 8 and "seed1" in result.output
    assert not out.exists()


def _with(changes):
    sweep = copy.deepcopy(SWEEP)
    for key, value in changes.items():
        if value is None:
            sweep.pop(key)
        else:
            sweep[key] = value
    return sweep


@pytest.mark.parametrize(
    ("changes", "fragments"),
    [
        ({"grid": {"learner.options.lrr": [1e-3]}}, ["grid.learner.options.lrr: unknown key", "allowed:"]),
        ({"grid": {"learner.options.lr": [1e-3, -1.0]}}, ["grid.learner.options.lr: must be > 0", "lr=-1.0"]),
        (
            {"grid": {"learner.options.exploration_expert": [None, "nobody"]}},
            ["grid.learner.options.exploration_expert: unknown expert 'nobody'"],
        ),
        ({"grid": {"model.name": ["gat_q", "actor_critic"]}}, ["base.model.options.hidden: unknown key", "actor"]),
        ({"grid": {"learner.options.lr": 1e-3}}, ["grid.learner.options.lr: expected a non-empty list"]),
        ({"sample": {"learner.options.lr": {"normal": [0, 1]}}}, ["sample.learner.options.lr: expected"]),
        ({"sample": {"learner.options.lr": {"loguniform": [0, 1]}}}, ["loguniform: needs low > 0"]),
        ({"grid": {"seed": [0, 1]}}, ["grid.seed: is set by the sweep"]),
        ({"metric": "episode_retrun"}, ["metric: unknown column 'episode_retrun'", "allowed:"]),
        ({"metric": "validation_return"}, ["metric: validation_return needs validation", "validate_every"]),
        ({"mode": "best"}, ["mode: unknown 'best'; allowed: max, min"]),
        ({"seeds": [0, 0]}, ["seeds: repeats a seed"]),
        ({"base": None}, ["base: is required"]),
        ({"base": "missing.yaml"}, ["base: no such file"]),
        ({"grids": {}}, ["grids: unknown key", "allowed:"]),
        ({"per_value": {"learner.options.gamma": {0.9: {}}}}, ["per_value.learner.options.gamma: is not a grid key"]),
        ({"per_value": {"learner.options.lr": {0.1: {}}}}, ["per_value.learner.options.lr.0.1: is not one of"]),
        (
            {"per_value": {"learner.options.lr": {1e-3: {"learner.options.lr": 0.1}}}},
            ["per_value.learner.options.lr.0.001.learner.options.lr: is varied"],
        ),
        (
            {"per_value": {"learner.options.lr": {1e-3: {"train.total_transitions": 0}}}},
            ["per_value.learner.options.lr.0.001.train.total_transitions: must be"],
        ),
        ({"metric": "eval/normalized_return"}, ["metric: eval/normalized_return needs an eval: section"]),
        ({"metric": "eval/nope", "eval": {}}, ["metric: unknown evaluation metric 'eval/nope'", "allowed:"]),
        ({"eval": {"experts": ["nobody"]}}, ["eval.experts: unknown 'nobody'", "allowed:"]),
        ({"eval": {"agents": [0]}}, ["eval.agents: must be in [1, 10,000], got 0"]),
        ({"eval": {"checkpoint": "first"}}, ["eval.checkpoint: unknown 'first'; allowed: best, last"]),
    ],
)
def test_bad_sweep_file_is_one_line_before_any_trial(tmp_path, changes, fragments):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_with(changes), sort_keys=False))
    out = tmp_path / "out"
    result = invoke("sweep", path, "--out", out, "--workers", 2)
    assert result.exit_code == 2, result.output
    text = (result.stderr or result.output).strip()
    assert len(text.splitlines()) == 1 and text.startswith("error: "), text
    for fragment in fragments:
        assert fragment in text, text
    assert not out.exists()


def test_sampled_values_are_the_same_in_every_invocation():
    spec = SweepSpec(
        grid={"learner.options.lr": [1e-3, 3e-4]},
        sample={"learner.options.gamma": {"uniform": [0.9, 0.99]}, "model.name": {"choice": ["gat_q", "gnn_q"]}},
        samples=3,
        base={},
    )
    configs = expand(spec)
    assert configs == expand(spec)
    assert len(configs) == 6 and {c["learner.options.lr"] for c in configs} == {1e-3, 3e-4}
    assert all(0.9 <= c["learner.options.gamma"] <= 0.99 for c in configs)


@pytest.mark.slow
def test_asha_stops_poor_trials_early_and_leaves_them_resumable(local_ray, tmp_path):
    base = copy.deepcopy(TINY)
    base["train"] = {"total_transitions": 640, "log_every": 40, "checkpoint_every": 160}
    sweep = {
        "base": base,
        "sample": {"learner.options.lr": {"loguniform": [1e-4, 1e-2]}},
        "samples": 4,
        "seeds": [0],
        "metric": "episode_return",
    }
    path = tmp_path / "asha.yaml"
    path.write_text(yaml.safe_dump(sweep, sort_keys=False))
    out = tmp_path / "out"
    result = invoke("sweep", path, "--out", out, "--workers", 2, "--scheduler", "asha")
    assert result.exit_code == 0, result.output
    trials = _summary(out)["trials"]
    # Which trials ASHA stops depends on the order their rows arrive; what each outcome leaves does not.
    stopped = [t for t in trials if t["status"] == "stopped"]
    assert any(t["status"] == "finished" for t in trials)
    assert all(t["status"] in ("finished", "stopped") for t in trials)
    assert all(t["transitions"] < 640 for t in stopped)
    listed = invoke("sweep", path, "--out", out, "--dry-run")
    assert listed.output.count("resumable") == len(stopped), listed.output


@pytest.mark.slow
def test_sweep_evaluates_each_trial_at_every_team_size_and_ranks_by_it(local_ray, tmp_path):
    sweep = {
        "base": TINY,
        "grid": {"task.n_agents": [2, 3]},
        "seeds": [0, 1],
        "metric": "eval/normalized_return",
        "eval": {"episodes": 4, "agents": [3, 4], "checkpoint": "best", "experts": ["obstacle_avoiding"]},
    }
    path = tmp_path / "eval.yaml"
    path.write_text(yaml.safe_dump(sweep, sort_keys=False))
    out = tmp_path / "out"
    result = invoke("sweep", path, "--out", out, "--workers", 2)
    assert result.exit_code == 0, result.output
    trials = _summary(out)["trials"]
    assert len(trials) == 4 and all(t["status"] == "finished" for t in trials)
    table = (out / "sweep.md").read_text()
    assert "## Evaluation: normalized return by team size" in table and "| 4 robots |" in table
    stamps = {}
    for t in trials:
        run_dir = out / "trials" / t["trial"]
        results = json.loads((RunLayout(run_dir).eval_dir / "sweep.json").read_text())
        own = t["varied"]["task.n_agents"]
        assert list(results["sizes"]) == [str(own), *(str(n) for n in (3, 4) if n != own)]
        assert set(results["sizes"]["4"]) == {"trained", "random", "idle", "goal_seeking", "obstacle_avoiding"}
        assert results["checkpoint"] == "last.pt"  # no validation: the last checkpoint
        assert t["final_metric"] == pytest.approx(results["sizes"][str(own)]["trained"]["normalized_return"])
        assert t["eval_normalized_return"]["4"]["idle"] == pytest.approx(0.0)
        stamps[t["trial"]] = (RunLayout(run_dir).eval_dir / "sweep.json").stat().st_mtime_ns
    listed = invoke("sweep", path, "--out", out, "--dry-run")
    assert "to evaluate" not in listed.output and listed.output.count("finished") == 4, listed.output
    # A wider evaluation re-evaluates the finished trials without training them again.
    sweep["eval"]["agents"] = [3, 4, 5]
    path.write_text(yaml.safe_dump(sweep, sort_keys=False))
    assert invoke("sweep", path, "--out", out, "--dry-run").output.count("finished, to evaluate") == 4
    again = invoke("sweep", path, "--out", out, "--workers", 2)
    assert again.exit_code == 0, again.output
    assert "0 of 4 trials to run (0 resumed), 4 finished to evaluate" in again.output
    for t in _summary(out)["trials"]:
        assert "5" in t["eval_normalized_return"]
        run_dir = out / "trials" / t["trial"]
        assert (RunLayout(run_dir).eval_dir / "sweep.json").stat().st_mtime_ns > stamps[t["trial"]]


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "sweeps").glob("*.yaml")), ids=str)
def test_every_committed_sweep_file_validates(path, tmp_path):
    plan = load_sweep(path, tmp_path / "out")
    assert plan.trials and all(t.config.task.name for t in plan.trials)


def test_baseline_rows_are_per_task_when_the_sweep_varies_the_task(tmp_path) -> None:
    sweep = load_sweep(Path(__file__).parents[1] / "sweeps" / "thesis_n12_demos.yaml", tmp_path)
    random_of = {"go_to_position": -0.03, "flocking": -0.15}
    records = [
        TrialRecord(
            trial,
            "finished",
            None,
            0.8,
            160_000,
            {"12": {"trained": 0.8, "random": random_of[trial.config.task.name], "idle": 0.0}},
        )
        for trial in sweep.trials
    ]
    table = "\n".join(team_size_table(sweep, rank(records, "max"), records))
    assert "| random (flocking) |  | -0.150 |" in table and "| random (go_to_position) |  | -0.030 |" in table
    assert "| idle (flocking) |" in table and "| random |" not in table
