"""Resuming reproduces the run that was never interrupted.

(a) Every registered task's `get_state` / `set_state` continues bit-identically in a fresh env.
(b) For DQN, PPO, BC and DAgger on tiny runs: a run trained to N/2 and resumed to N, and runs
    interrupted right after a checkpoint (the one written at start, and one in the middle of a
    metrics row with a validation not yet logged) and resumed, write the same metrics rows (but
    the timing columns) and end in the same checkpoint (weights, optimizer, buffers, env, random
    streams) as the uninterrupted run.
(c) (slow) A real `swarmgnn train` child process killed with SIGKILL at random moments, several
    times, checkpoints among them, and resumed until done gives the same as in (b).
"""

from __future__ import annotations

import copy
import csv
import io
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml

from swarmgnn.core.errors import ConfigError, RunError
from swarmgnn.envs import TASKS
from swarmgnn.envs.registry import make_task
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.run import Run
from swarmgnn.experiment.train import train

TIMING = ("env_steps_per_s", "wall_time")
TOTAL = 160  # transitions of the tiny runs; rows every 40, checkpoints every 60, validations every 60
ACTOR_CRITIC = {"name": "actor_critic", "options": {"actor": {"backbone": "mlp", "hidden": [8]}}}
GO_TO = {"name": "go_to_position", "n_agents": 2, "num_envs": 4, "max_steps": 5}
LEARNERS: dict[str, dict[str, Any]] = {
    # n-step returns, a random exploration expert (a generator of its own) and the DQfD margin
    "dqn": {
        "task": GO_TO,
        "model": {"name": "gat_q", "options": {"hidden": [8, 8], "head": [8]}},
        "learner": {
            "name": "dqn",
            "options": {
                "learning_starts": 8,
                "batch_size": 8,
                "buffer_size": 100,
                "n_step": 3,
                "target_update": 24,
                "exploration_expert": "random",
                "expert_margin": 0.5,
            },
        },
    },
    # the linear learning-rate schedule spans the whole run's transitions in every session
    "ppo": {
        "task": GO_TO,
        "model": ACTOR_CRITIC,
        "learner": {
            "name": "ppo",
            "options": {"rollout_steps": 5, "epochs": 2, "minibatch_size": 8, "total_steps": TOTAL},
        },
    },
    # the dataset is recorded at start (so the checkpoint written at start holds it)
    "bc": {
        "task": {**GO_TO, "name": "obstacle_avoidance"},
        "model": ACTOR_CRITIC,
        "learner": {
            "name": "bc",
            "options": {
                "expert": "goal_seeking",
                "record_transitions": 40,
                "batch_size": 8,
                "updates_per_step": 1,
                "learner_action": "sample",
            },
        },
    },
    # point_flocking (delayed levels, continuous actions), robot mixture, sampled learner actions
    "dagger": {
        "task": {"name": "point_flocking", "n_agents": 4, "num_envs": 4, "max_steps": 5, "options": {"levels": 2}},
        "model": ACTOR_CRITIC,
        "learner": {
            "name": "dagger",
            "options": {
                "expert": "flocking_central",
                "round_steps": 2,
                "updates_per_round": 2,
                "batch_size": 4,
                "beta_decay": 0.7,
                "beta_min": 0.0,
                "mixture": "robot",
                "learner_action": "sample",
            },
        },
    },
}


def raw_config(name: str, total: int = TOTAL) -> dict[str, Any]:
    train_spec = {
        "total_transitions": total,
        "log_every": 40,
        "checkpoint_every": 60,
        "validate_every": 60,
        "validate_episodes": 2,
    }
    return {"name": f"tiny_{name}", "seed": 3, **copy.deepcopy(LEARNERS[name]), "train": train_spec}


def tiny(name: str, total: int = TOTAL) -> ExperimentConfig:
    return config_from_dict(raw_config(name, total))


def rows(run_dir: Path) -> list[dict[str, str]]:
    with RunLayout(run_dir).metrics.open(newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def last(run_dir: Path) -> dict[str, Any]:
    return torch.load(RunLayout(run_dir).last_checkpoint, weights_only=True)


def assert_same(a: Any, b: Any, path: str = "") -> None:
    """Equal nested dicts / lists / tensors / numbers (tensors bit for bit, NaN equal to NaN)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for key in a:
            assert_same(a[key], b[key], f"{path}/{key}")
    elif isinstance(a, list | tuple):
        assert isinstance(b, list | tuple) and len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and a.dtype == b.dtype and a.shape == b.shape, path
        assert torch.equal(a, b) or bool(
            torch.equal(a.isnan(), b.isnan()) and torch.equal(a.nan_to_num(), b.nan_to_num())
        ), path
    elif isinstance(a, float) and a != a:
        assert isinstance(b, float) and b != b, path
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def assert_same_run(run_dir: Path, reference: Path) -> None:
    """The same metrics rows (but the timing columns) and the same final checkpoint."""
    assert rows(run_dir) == rows(reference)
    got, want = last(run_dir), last(reference)
    assert_same(got["payload"], want["payload"], "payload")
    progress = {k: v for k, v in got["meta"]["progress"].items() if k != "wall_time"}
    assert progress == {k: v for k, v in want["meta"]["progress"].items() if k != "wall_time"}


# --- (a) the env state ---------------------------------------------------------------------


def _round_trip(state: dict[str, Any]) -> dict[str, Any]:
    buffer = io.BytesIO()
    torch.save(state, buffer)
    buffer.seek(0)
    return torch.load(buffer, weights_only=True)  # tensors only


@pytest.mark.parametrize("name", TASKS.names())
def test_env_state_continues_bit_identically_in_a_fresh_env(name: str) -> None:
    sizes = {"num_envs": 3, "n_agents": 4, "max_steps": 7}
    original, fresh = make_task(name, seed=1, **sizes), make_task(name, seed=2, **sizes)
    original.reset(seed=5)
    actions = torch.Generator().manual_seed(0)
    for _ in range(9):  # into the second episode: some state comes from an auto-reset
        original.step(original.action_space.sample((3, 4), generator=actions))
    fresh.set_state(_round_trip(original.get_state()))
    assert_same(fresh.state(), original.state(), "state")
    for t in range(16):  # over two more episode ends, so the resets' random streams matter
        action = original.action_space.sample((3, 4), generator=actions)
        want, got = original.step(action), fresh.step(action)
        for field in ("obs", "reward", "terminated", "truncated", "final_obs", "info"):
            assert_same(getattr(got, field), getattr(want, field), f"step {t} {field}")
    assert_same(fresh.get_state(), original.get_state(), "get_state")


@pytest.mark.parametrize("name", TASKS.names())
def test_building_a_task_or_taking_its_state_draws_from_no_global_stream(name: str) -> None:
    """What lets a resumed run build its validation env anywhere and checkpoint at any step."""
    torch.manual_seed(0)
    random.seed(0)
    np.random.seed(0)
    before = (torch.get_rng_state(), random.getstate(), np.random.get_state()[1].copy())
    env = make_task(name, seed=4, num_envs=2, n_agents=3, max_steps=4)
    env.reset(seed=4)
    env.get_state()
    env.set_state(env.get_state())
    after = (torch.get_rng_state(), random.getstate(), np.random.get_state()[1])
    assert torch.equal(before[0], after[0]) and before[1] == after[1] and (before[2] == after[2]).all()


# --- (b) resumed runs, in process -----------------------------------------------------------


class Interrupted(Exception):
    pass


class StopAfterCheckpoint(Run):
    """A run that stops (as if killed) right after writing last.pt at `stop` transitions or later."""

    def __init__(self, config: ExperimentConfig, run_dir: Path, stop: int) -> None:
        super().__init__(config, run_dir, show_progress=False)
        self.stop = stop

    def checkpoint(self, best: bool = False) -> None:
        super().checkpoint(best)
        if not best and self.learner.transitions >= self.stop:
            self.logger.close()
            raise Interrupted


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    runs = {}
    for name in LEARNERS:
        runs[name] = tmp_path_factory.mktemp(f"{name}_uninterrupted")
        train(tiny(name), runs[name], show_progress=False)
    return runs


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_a_run_trained_to_half_and_resumed_to_the_end_is_the_uninterrupted_run(
    name: str, uninterrupted: dict[str, Path], tmp_path: Path
) -> None:
    train(tiny(name, total=TOTAL // 2), tmp_path, show_progress=False)
    assert [int(r["transitions"]) for r in rows(tmp_path)] == [40, 80]
    assert yaml.safe_load(RunLayout(tmp_path).config.read_text())["train"]["total_transitions"] == TOTAL // 2
    train(tiny(name), tmp_path, resume=True, show_progress=False)
    assert yaml.safe_load(RunLayout(tmp_path).config.read_text())["train"]["total_transitions"] == TOTAL
    assert_same_run(tmp_path, uninterrupted[name])


@pytest.mark.parametrize("stop", [0, 60], ids=["at_start", "mid_row"])
@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_a_run_interrupted_after_a_checkpoint_resumes_to_the_uninterrupted_run(
    name: str, stop: int, uninterrupted: dict[str, Path], tmp_path: Path
) -> None:
    with pytest.raises(Interrupted):
        StopAfterCheckpoint(tiny(name), tmp_path, stop).train()
    saved = last(tmp_path)
    assert saved["meta"]["progress"]["transitions"] == stop
    if stop == 60:  # a row half accumulated, a validation not yet logged: both in the checkpoint
        assert saved["payload"]["run"]["row"]["losses"].numel() > 0 and "validation" in saved["payload"]["run"]
    with (RunLayout(tmp_path).metrics).open("a") as f:
        f.write("80,1,2,3")  # a row cut short by the kill: dropped with the rows past the checkpoint
    stale = RunLayout(tmp_path).last_checkpoint.with_name(".last.pt.99999.tmp")
    stale.write_bytes(b"half a checkpoint")  # what a kill in a checkpoint write leaves
    train(tiny(name), tmp_path, resume=True, show_progress=False)
    assert not stale.exists()
    assert_same_run(tmp_path, uninterrupted[name])


def test_a_resume_that_does_not_fit_leaves_the_config_as_it_was(tmp_path: Path) -> None:
    train(tiny("ppo", total=40), tmp_path, show_progress=False)
    before = RunLayout(tmp_path).config.read_text()
    wrong = raw_config("ppo")
    wrong["model"] = {"name": "actor_critic", "options": {"actor": {"backbone": "mlp", "hidden": [16]}}}
    with pytest.raises(RunError, match="checkpoint"):
        train(config_from_dict(wrong), tmp_path, resume=True, show_progress=False)
    assert RunLayout(tmp_path).config.read_text() == before


def test_a_run_that_fails_to_build_writes_no_config(tmp_path: Path) -> None:
    raw = raw_config("bc")
    raw["learner"]["options"]["dataset"] = str(tmp_path / "missing.pt")
    with pytest.raises(ConfigError, match="dataset"):
        train(config_from_dict(raw), tmp_path / "run", show_progress=False)
    assert not RunLayout(tmp_path / "run").config.exists()


def test_a_buffer_of_another_version_is_a_one_line_error_that_keeps_the_checkpoint(tmp_path: Path) -> None:
    """A label buffer whose rows lack an observation the task now gives (a run of another version)."""
    train(tiny("dagger", total=TOTAL // 2), tmp_path, show_progress=False)
    data = last(tmp_path)
    del data["payload"]["learner"]["buffer"]["storage"]["obs/pos"]
    torch.save(data, RunLayout(tmp_path).last_checkpoint)
    before = RunLayout(tmp_path).last_checkpoint.read_bytes()
    with pytest.raises(RunError, match=r"another swarmgnn version.*--force"):
        train(tiny("dagger"), tmp_path, resume=True, show_progress=False)
    assert RunLayout(tmp_path).last_checkpoint.read_bytes() == before


def test_a_checkpoint_without_env_state_resumes_with_fresh_episodes(tmp_path: Path) -> None:
    """What checkpoints of versions that saved no env state get (they cannot continue exactly)."""
    train(tiny("dqn", total=80), tmp_path, show_progress=False)
    data = last(tmp_path)
    for key in ("env", "run"):
        del data["payload"][key]
    for key in ("obs", "window", "expert_taken", "expert_generator"):
        del data["payload"]["learner"][key]
    data["payload"]["rng"] = {"torch": data["payload"]["rng"]["torch"]}
    torch.save(data, RunLayout(tmp_path).last_checkpoint)
    assert train(tiny("dqn"), tmp_path, resume=True, show_progress=False)["transitions"] == TOTAL
    assert [int(r["transitions"]) for r in rows(tmp_path)] == [40, 80, 120, 160]


def test_progress_is_one_plain_line_per_row_off_a_terminal(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    Run(tiny("ppo", total=80), tmp_path, show_progress=True).train()
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and lines[0].startswith("tiny_ppo 40/80 (50%)  return ") and "env-steps/s  ETA " in lines[0]
    assert lines[1].startswith("tiny_ppo 80/80 (100%)") and lines[1].endswith("ETA 0s")


# --- (c) a real process, killed -------------------------------------------------------------

KILLED_TOTAL = 480


def _killed_config() -> dict[str, Any]:
    raw = raw_config("dqn", total=KILLED_TOTAL)
    # a checkpoint at every iteration, so that kills land in their writes
    raw["train"].update({"log_every": 80, "checkpoint_every": 4, "validate_every": 200})
    raw["learner"]["options"]["buffer_size"] = 2000
    return raw


def _train_command(*args: str | Path) -> list[str]:
    return [sys.executable, "-m", "swarmgnn.cli", "train", *map(str, args), "--no-progress"]


def _inode(path: Path) -> int | None:
    try:
        return path.stat().st_ino  # every atomic write renames a new file into place
    except FileNotFoundError:
        return None


def _kill_mid_session(child: subprocess.Popen, run: Path, chance: random.Random, in_a_write: bool) -> bool | None:
    """Once the child has written a checkpoint of its own, SIGKILL it: the moment a checkpoint's
    temporary file shows up (`in_a_write`), else after a random delay. Returns whether the kill
    cut a checkpoint write short (its temporary file is left), None if the child finished first."""
    checkpoints = RunLayout(run).last_checkpoint.parent
    before = _inode(RunLayout(run).last_checkpoint)
    while _inode(RunLayout(run).last_checkpoint) in (before, None):
        if child.poll() is not None:
            return None
        time.sleep(0.002)
    deadline = time.perf_counter() + (2.0 if in_a_write else chance.uniform(0.0, 0.5))
    while time.perf_counter() < deadline and not (in_a_write and list(checkpoints.glob(".last.pt.*.tmp"))):
        time.sleep(0.0005)
    if child.poll() is not None:
        return None
    child.send_signal(signal.SIGKILL)
    child.wait()
    return bool(list(checkpoints.glob(".last.pt.*.tmp")))


@pytest.mark.slow
def test_a_process_killed_at_random_moments_resumes_to_the_uninterrupted_run(tmp_path: Path) -> None:
    raw = _killed_config()
    reference, run, config = tmp_path / "reference", tmp_path / "killed", tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(raw))
    train(config_from_dict(raw), reference, show_progress=False)  # in process: same seed, same result
    chance = random.Random(7)
    kills, in_writes = 0, 0
    for _session in range(12):
        resume = RunLayout(run).last_checkpoint.is_file()
        command = _train_command("--resume", run) if resume else _train_command("--config", config, "--out", run)
        child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if kills < 3 or (in_writes == 0 and kills < 6):  # three kills, one of them (at least) in a write
            cut = _kill_mid_session(child, run, chance, in_a_write=in_writes == 0)
            if cut is not None:
                kills, in_writes = kills + 1, in_writes + cut
                continue
        _, stderr = child.communicate(timeout=120)
        assert child.returncode == 0, stderr.decode()
        break
    assert kills >= 2 and in_writes >= 1, (kills, in_writes)
    assert RunLayout(run).train_summary.is_file()
    assert not list(run.glob("**/.*.tmp"))  # the temporary files of the writes cut short are gone
    assert_same_run(run, reference)
