"""Bad input to every swarmgnn command, as one table: each case ends with exactly one line
`error: FIELD: ...` on stderr and exit code 2, prints no traceback and touches no file (paths,
sizes and mtimes of the whole workspace are compared before and after). The workspace holds a
tiny trained run and the broken things the cases point at (`make_workspace`).

docs/bad_input.md is this table with the errors the cases print (scripts/bad_input_table.py
writes it from `CASES` and `run_case`).
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import torch
import yaml

sys.path.insert(0, str(Path(__file__).parent))
from tiny_runs import TINY_DQN  # noqa: E402

from swarmgnn.cli import main  # noqa: E402

ALLOCATION_FAILURE = "DefaultCPUAllocator: not enough memory: you tried to allocate 80000000000 bytes."


@dataclass(frozen=True)
class Case:
    """One bad input: `swarmgnn ARGS` in the workspace must fail naming `field` first (and `fragment`)."""

    id: str
    args: tuple[str, ...]
    field: str
    fragment: str = ""
    fail: str | None = None  # an attribute made to fail as an allocation does ("module.attr" or "module.Class.method")
    skip: str | None = None  # why the case cannot run on this machine

    @property
    def command(self) -> str:
        return "swarmgnn " + " ".join(repr(a) if not a or " " in a else a for a in self.args)


def _case(id: str, command: str, field: str, fragment: str = "", **kw: str | None) -> Case:
    return Case(id, tuple(command.split()), field, fragment, **kw)


ROOT = os.geteuid() == 0 if hasattr(os, "geteuid") else False
NO_CUDA = None if not torch.cuda.is_available() else "a CUDA device is here"
T = "train -c tiny.yaml --no-progress"
REC = "record-expert -o ds.pt --expert goal_seeking --task go_to_position"
COV = "record-expert -o cov.pt --expert coverage_greedy --task coverage task.num_envs=1 task.max_steps=2"
DD = "record-expert -o dd.pt --expert mst --task data_distribution task.num_envs=1 task.max_steps=2"

CASES = [
    # train: the run folder
    _case("out_existing_run", f"{T} --out run", "--out", "--force"),
    _case("out_config_only", f"{T} --out half_run", "--out", "already holds a run"),
    _case("out_foreign_folder", f"{T} --out foreign", "--out", "notes.txt"),
    _case("out_foreign_folder_force", f"{T} --out foreign --force", "--out", "notes.txt"),
    _case("out_foreign_inside_run", f"{T} --out run_with_notes --force", "--out", "eval/notes.txt"),
    _case("out_is_a_file", f"{T} --out afile.txt", "--out", "is a file"),
    _case("out_inside_a_file", f"{T} --out afile.txt/run", "--out", "is a file"),
    # train: the config
    _case("lr_nan", f"{T} --out new learner.options.lr=.nan", "learner.options.lr", "finite"),
    _case("lr_inf", f"{T} --out new learner.options.lr=-.inf", "learner.options.lr", "finite"),
    _case("num_envs_huge", f"{T} --out new task.num_envs={10**9}", "task.num_envs"),
    _case("n_agents_huge", f"{T} --out new task.n_agents={10**9}", "task.n_agents"),
    _case("robots_over_cap", f"{T} --out new task.num_envs=1000000 task.n_agents=1000", "task.num_envs", "robots"),
    _case("seed_huge", f"{T} --out new seed={10**23}", "seed"),
    _case("seed_negative", f"{T} --out new seed=-1", "seed"),
    _case("threads_huge", f"{T} --out new threads={10**9}", "threads"),
    _case("config_is_a_list", "train -c list.yaml --out new", "--config", "mapping"),
    _case("config_is_a_folder", "train -c cfgdir --out new", "--config", "folder"),
    _case("config_missing", "train -c none.yaml --out new", "--config"),
    _case("config_not_yaml", "train -c binary.yaml --out new", "--config", "YAML"),
    _case(
        "config_unreadable",
        "train -c locked.yaml --out new",
        "--config",
        skip="root reads every file" if ROOT else None,
    ),
    _case("no_config", "train --out new", "--config"),
    _case("override_unknown_key", f"{T} --out new foo=1", "foo", "allowed"),
    _case("override_unknown_option", f"{T} --out new learner.options.nope=1", "learner.options.nope", "allowed"),
    _case("override_inside_a_number", f"{T} --out new seed.x=1", "seed"),
    _case("override_without_equals", f"{T} --out new seed", "seed", "key.path=value"),
    _case("override_bad_yaml", f"{T} --out new task.n_agents=[1", "task.n_agents", "YAML"),
    _case("device_unknown", f"{T} --out new --device tpu", "device", "cpu"),
    _case("device_cuda_missing", f"{T} --out new --device cuda", "device", "cpu", skip=NO_CUDA),
    _case("init_from_missing", f"{T} --out new train.init_from=nowhere", "train.init_from"),
    _case("init_from_other_network", f"{T} --out new train.init_from=ckpt/other_model.pt", "train.init_from"),
    _case("init_log_std_alone", f"{T} --out new train.init_log_std=-2", "train.init_log_std", "init_from"),
    _case("init_log_std_no_gaussian", f"{T} --out new train.init_from=run train.init_log_std=-2", "train.init_log_std"),
    _case("dataset_missing", "train -c bc.yaml --out new learner.options.dataset=nope.pt", "learner.options.dataset"),
    _case(
        "dataset_not_a_dataset",
        "train -c bc.yaml --out new learner.options.dataset=tiny.yaml",
        "learner.options.dataset",
    ),
    _case("dataset_other_task", "train -c bc.yaml --out new learner.options.dataset=t1.pt", "learner.options.dataset"),
    _case(
        "train_out_of_memory", f"{T} --out new", "task.num_envs", "memory", fail="swarmgnn.experiment.run.build_task"
    ),
    _case(
        "train_out_of_memory_late",
        f"{T} --out new",
        "task.num_envs",
        "memory",
        fail="swarmgnn.experiment.run.Run.checkpoint",
    ),
    # train --resume
    _case("resume_with_config", "train --resume run -c tiny.yaml", "--resume"),
    _case("resume_with_out", "train --resume run --out elsewhere", "--out"),
    _case("resume_with_force", "train --resume run --force", "--force"),
    _case("resume_missing", "train --resume nowhere", "run", "no such"),
    _case("resume_not_a_run", "train --resume emptydir", "run", "config.yaml"),
    _case("resume_without_checkpoint", "train --resume half_run", "--resume", "last.pt"),
    _case("resume_other_team_size", "train --resume run task.n_agents=7 --no-progress", "checkpoint", "n_agents"),
    _case("resume_copied_checkpoint", "train --resume run_7_robots --no-progress", "checkpoint", "n_agents=7"),
    _case("resume_other_learner", "train --resume run_ppo_checkpoint --no-progress", "checkpoint", "learner='ppo'"),
    _case("resume_other_task", "train --resume run_other_task --no-progress", "checkpoint", "task="),
    _case(
        "resume_other_model_options",
        "train --resume run model.options.hidden=[16,16] --no-progress",
        "checkpoint",
        "model_options.hidden",
    ),
    _case("resume_other_model", "train --resume run model.name=gnn_q --no-progress", "checkpoint", "model="),
    _case("resume_fewer_transitions", "train --resume run train.total_transitions=100", "train.total_transitions"),
    _case("resume_unknown_override", "train --resume run foo=1", "foo"),
    _case("resume_bad_config_yaml", "train --resume run_bad_yaml", "run", "YAML"),
    _case("resume_config_not_mapping", "train --resume run_list_config", "run", "mapping"),
    _case("resume_garbage_checkpoint", "train --resume run_garbage_checkpoint --no-progress", "checkpoint"),
    # eval
    _case("eval_episodes_0", "eval run --episodes 0", "--episodes"),
    _case("eval_episodes_huge", f"eval run --episodes {10**9}", "--episodes"),
    _case("eval_episodes_text", "eval run --episodes abc", "swarmgnn eval", "--episodes"),
    _case("eval_episodes_x_agents", "eval run --episodes 1000000 --agents 1000", "--episodes", "robots"),
    _case("eval_agents_0", "eval run --agents 0", "--agents"),
    _case("eval_agents_0x", "eval run --agents 0,x", "--agents"),
    _case("eval_agents_empty", "eval run --agents ,", "--agents"),
    _case("eval_agents_huge", f"eval run --agents {10**9}", "--agents"),
    _case("eval_seed_negative", "eval run --seed -1", "--seed"),
    _case("eval_seed_huge", f"eval run --seed {10**20}", "--seed"),
    _case("eval_policy_unknown", "eval run --policy oracle", "--policy", "goal_seeking"),
    _case("eval_policy_wrong_actions", "eval run --episodes 2 --policy flocking_central", "--policy", "continuous"),
    _case("eval_checkpoint_garbage", "eval run --episodes 2 --checkpoint ckpt/garbage.pt", "checkpoint"),
    _case("eval_checkpoint_yaml", "eval run --episodes 2 --checkpoint tiny.yaml", "checkpoint"),
    _case("eval_checkpoint_missing", "eval run --episodes 2 --checkpoint nope.pt", "checkpoint"),
    _case("eval_checkpoint_folder", "eval run --episodes 2 --checkpoint emptydir", "checkpoint", "folder"),
    _case("eval_checkpoint_other_task", "eval run --episodes 2 --checkpoint ckpt/other_task.pt", "checkpoint", "task="),
    _case(
        "eval_checkpoint_other_model", "eval run --episodes 2 --checkpoint ckpt/other_model.pt", "checkpoint", "model="
    ),
    _case(
        "eval_checkpoint_other_dims", "eval run --episodes 2 --checkpoint ckpt/other_dims.pt", "checkpoint", "node_dim"
    ),
    _case("eval_untrained_run", "eval half_run --episodes 2 --no-baselines", "checkpoint"),
    _case("eval_run_missing", "eval nowhere", "run"),
    _case("eval_not_a_run", "eval emptydir", "run"),
    _case("eval_run_without_config", "eval run_without_config", "run", "config.yaml"),
    _case("eval_bad_config_yaml", "eval run_bad_yaml", "run", "YAML"),
    _case("eval_set_not_task", "eval run --set learner.options.lr=1", "--set"),
    _case("eval_set_bad_value", "eval run --set task.n_agents=0", "task.n_agents"),
    _case("eval_name_a_path", "eval run --name ../../x", "--name"),
    _case("eval_name_empty", "eval run --name=", "--name"),
    _case("eval_folder_is_a_file", "eval run_eval_file --episodes 2 --no-baselines", "run", "is a file"),
    _case(
        "eval_out_of_memory",
        "eval run --episodes 2",
        "--episodes",
        "memory",
        fail="swarmgnn.experiment.evaluate.build_task",
    ),
    # plot
    _case("plot_metric_unknown", "plot run --metric nope -o plot.png", "--metric", "episode_return"),
    _case("plot_metric_empty", "plot run --metric= -o plot.png", "--metric"),
    _case("plot_not_a_run", "plot emptydir -o plot.png", "run"),
    _case("plot_run_missing", "plot nowhere -o plot.png", "run"),
    _case("plot_run_without_config", "plot run_without_config -o plot.png", "run", "config.yaml"),
    _case("plot_bad_metrics", "plot run_bad_metrics -o plot.png", "run", "metrics"),
    _case("plot_out_inside_a_file", "plot run -o afile.txt/plot.png", "--out", "is a file"),
    _case("plot_out_folder", "plot run -o emptydir", "--out", "folder"),
    _case("plot_out_format", "plot run -o plot.xyz", "--out", ".png"),
    _case(
        "plot_out_unwritable",
        "plot run -o /proc/swarmgnn/plot.png",
        "--out",
        skip=None if ROOT else "needs root's /proc",
    ),
    # render
    _case("render_fps_0", "render run --fps 0", "--fps"),
    _case("render_fps_huge", "render run --fps 1000", "--fps"),
    _case("render_out_inside_a_file", "render run -o afile.txt/ep.gif", "--out", "is a file"),
    _case("render_out_folder", "render run -o emptydir", "--out", "folder"),
    _case("render_out_format", "render run -o ep.png", "--out", ".gif"),
    _case(
        "render_out_unwritable",
        "render run -o /proc/swarmgnn/ep.gif",
        "--out",
        skip=None if ROOT else "needs root's /proc",
    ),
    _case("render_agents_0", "render run --agents 0", "--agents"),
    _case("render_agents_huge", f"render run --agents {10**9}", "--agents"),
    _case("render_seed_negative", "render run --seed -1", "--seed"),
    _case("render_policy_unknown", "render run --policy oracle", "--policy"),
    _case("render_policy_wrong_actions", "render run --policy flocking_central", "--policy", "continuous"),
    _case("render_not_a_run", "render emptydir", "run"),
    _case("render_untrained_run", "render half_run", "checkpoint"),
    _case("render_out_of_memory", "render run", "--agents", "memory", fail="swarmgnn.experiment.render.build_task"),
    # report
    _case("report_not_a_run", "report emptydir -o r.html", "run", "not a run folder"),
    _case("report_run_missing", "report nowhere -o r.html", "run"),
    _case("report_out_format", "report run -o r.xyz", "--out", ".html"),
    _case("report_out_inside_a_file", "report run -o afile.txt/r.html", "--out", "is a file"),
    _case("report_gif_steps_0", "report run --gif-steps 0 -o r.html", "--gif-steps"),
    # sweep
    _case("sweep_file_missing", "sweep nowhere.yaml", "sweep", "no such file"),
    _case("sweep_file_not_a_mapping", "sweep list.yaml", "sweep", "mapping"),
    _case("sweep_unknown_key", "sweep bad_sweep.yaml", "grid.learner.options.nope", "unknown key"),
    _case("sweep_base_missing", "sweep sweep_no_base.yaml --dry-run", "base", "no such file"),
    _case("sweep_workers_0", "sweep bad_sweep.yaml --workers 0", "--workers"),
    # record-expert
    _case("record_transitions_0", f"{REC} --transitions 0", "--transitions"),
    _case("record_transitions_huge", f"{REC} --transitions {10**12}", "--transitions"),
    _case("record_transitions_x_robots", f"{REC} --transitions 10000000 task.n_agents=10", "--transitions", "robot"),
    _case("record_expert_unknown", "record-expert -o ds.pt --expert oracle --task go_to_position", "--expert"),
    _case(
        "record_expert_wrong_actions",
        "record-expert -o ds.pt --expert flocking_central --task go_to_position task.num_envs=2",
        "--expert",
        "continuous",
    ),
    _case("record_out_inside_a_file", f"{REC} -o afile.txt/ds.pt", "--out", "is a file"),
    _case("record_out_folder", f"{REC} -o emptydir", "--out", "folder"),
    _case("record_out_user_file", f"{REC} -o tiny.yaml", "--out", "not an expert dataset"),
    _case(
        "record_out_unwritable",
        f"{REC} -o /proc/swarmgnn/ds.pt --transitions 4",
        "--out",
        skip=None if ROOT else "needs root's /proc",
    ),
    _case("record_seed_negative", f"{REC} --seed -1", "--seed"),
    _case("record_config_and_task", f"{REC} -c tiny.yaml", "--config"),
    _case("record_no_task", "record-expert -o ds.pt --expert goal_seeking", "--config"),
    _case("record_task_unknown", "record-expert -o ds.pt --expert goal_seeking --task swim", "task.name"),
    _case("record_override_not_task", f"{REC} seed=3", "overrides"),
    _case("record_config_is_a_list", "record-expert -o ds.pt --expert goal_seeking -c list.yaml", "--config"),
    # the command line itself
    _case("list_unknown", "list nope", "list", "go_to_position"),
    _case("command_unknown", "evaluate run", "swarmgnn", "evaluate"),
    _case("option_unknown", "train --bogus", "swarmgnn train", "--bogus"),
    # coverage maps
    _case("map_missing", f"{COV} task.options.map=nomap.npy", "task.options.map", "existing file"),
    _case("map_empty", f"{COV} task.options.map=empty_map.npy", "task.options.map", "empty"),
    _case("map_all_occupied", f"{COV} task.options.map=full_map.npy", "task.options.map", "all cells occupied"),
    _case("map_wrong_dtype", f"{COV} task.options.map=text_map.npy", "task.options.map", "dtype"),
    # data distribution
    _case("dd_buffers_too_large", f"{DD} task.n_agents=20000", "task.n_agents", "buffer entries"),
    _case("dd_one_robot", f"{DD} task.n_agents=1", "task.n_agents", "at least 2"),
    _case("dd_variance_stationary", f"{DD} task.options.reward=variance", "task.options.reward", "moving robots"),
    _case("dd_protocol_unknown", f"{DD} task.options.protocol=udp", "task.options.protocol", "two_way, push"),
    _case("dd_power_zero", f"{DD} task.options.power=0", "task.options.power", "(0, 10,000]"),
    _case("dd_sinr_not_positive", f"{DD} task.options.min_sinr_db=0", "task.options.min_sinr_db", "(0, 60]"),
]


def _failing(*args: object, **kwargs: object) -> None:
    raise RuntimeError(ALLOCATION_FAILURE)


def make_workspace(root: Path) -> None:
    """A tiny trained run (`run`) and everything broken that the cases point at, in `root`."""
    (root / "tiny.yaml").write_text(yaml.safe_dump(TINY_DQN))
    bc = {**TINY_DQN, "model": {"name": "actor_critic", "options": {}}}
    bc["learner"] = {"name": "bc", "options": {"expert": "goal_seeking", "batch_size": 4, "record_transitions": 16}}
    (root / "bc.yaml").write_text(yaml.safe_dump(bc))
    with _inside(root), contextlib.redirect_stdout(io.StringIO()):
        assert main(["train", "-c", "tiny.yaml", "--out", "run", "--no-progress"]) == 0
        recording = ["-o", "t1.pt", "--expert", "goal_seeking", "--task", "go_to_position", "--transitions", "8"]
        assert main(["record-expert", *recording, "task.num_envs=4", "task.max_steps=4"]) == 0
    run = root / "run"
    (root / "list.yaml").write_text("- a\n- b\n")
    (root / "binary.yaml").write_bytes(b"\xff\xfe\x00: [")
    (root / "locked.yaml").write_text("name: x\n")
    (root / "locked.yaml").chmod(0)
    (root / "afile.txt").write_text("the user's notes\n")
    np.save(root / "empty_map.npy", np.zeros((0, 5), dtype=bool))
    np.save(root / "full_map.npy", np.ones((5, 5), dtype=bool))
    np.save(root / "text_map.npy", np.array([["a", "b"]]))
    sweep = "name: s\nbase: {}\ngrid: {learner.options.nope: [1, 2]}\nseeds: [0]\nmetric: validation_return\n"
    (root / "bad_sweep.yaml").write_text(sweep)
    (root / "sweep_no_base.yaml").write_text("name: s\nbase: nowhere.yaml\nseeds: [0]\nmetric: validation_return\n")
    for folder in ("cfgdir", "emptydir", "foreign", "ckpt"):
        (root / folder).mkdir()
    (root / "foreign" / "notes.txt").write_text("mine\n")
    (root / "half_run").mkdir()
    shutil.copy(run / "config.yaml", root / "half_run" / "config.yaml")
    checkpoint = torch.load(run / "checkpoints" / "last.pt", weights_only=True)

    def copy_run(name: str) -> Path:
        shutil.copytree(run, root / name)
        return root / name

    def variant(path: Path, **meta: object) -> None:
        torch.save({**checkpoint, "meta": {**checkpoint["meta"], **meta}}, path)

    seven = {**checkpoint["meta"]["config"], "task": {**checkpoint["meta"]["config"]["task"], "n_agents": 7}}
    variant(copy_run("run_7_robots") / "checkpoints" / "last.pt", n_agents=7, config=seven)
    variant(copy_run("run_ppo_checkpoint") / "checkpoints" / "last.pt", learner="ppo")
    variant(copy_run("run_other_task") / "checkpoints" / "last.pt", task="go_to_position")
    variant(root / "ckpt" / "other_task.pt", task="go_to_position")
    variant(root / "ckpt" / "other_dims.pt", node_dim=99)
    other_model = {**checkpoint, "meta": {**checkpoint["meta"], "model": "gnn_q"}}
    other_model["payload"] = {**checkpoint["payload"], "learner": {"q_net": {"w": torch.zeros(1)}}}
    torch.save(other_model, root / "ckpt" / "other_model.pt")
    (root / "ckpt" / "garbage.pt").write_bytes(b"not a checkpoint")
    (copy_run("run_garbage_checkpoint") / "checkpoints" / "last.pt").write_bytes(b"junk")
    (copy_run("run_without_config") / "config.yaml").unlink()
    (copy_run("run_bad_yaml") / "config.yaml").write_text("name: [unclosed\n")
    (copy_run("run_list_config") / "config.yaml").write_text("- task\n- model\n")
    (copy_run("run_bad_metrics") / "metrics.csv").write_text("transitions,episode_return\nabc,def\n")
    (copy_run("run_eval_file") / "eval").write_text("not a folder\n")
    (copy_run("run_with_notes") / "eval").mkdir()
    (root / "run_with_notes" / "eval" / "notes.txt").write_text("mine\n")


@contextlib.contextmanager
def _inside(folder: Path) -> Iterator[None]:
    before = Path.cwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def run_case(case: Case, root: Path) -> tuple[int, str, str]:
    """`swarmgnn ARGS` in the workspace `root`: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    patches = mock.patch(case.fail, _failing) if case.fail else contextlib.nullcontext()
    with _inside(root), patches, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(case.args))
    return code, out.getvalue(), err.getvalue()


def snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every path under `root` with its size and mtime (ns)."""
    found = {}
    for folder, folders, files in os.walk(root):
        for name in folders + files:
            path = os.path.join(folder, name)
            stat = os.lstat(path)
            found[os.path.relpath(path, root)] = (stat.st_size, stat.st_mtime_ns)
    return found


@pytest.fixture(scope="module")
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    root = tmp_path_factory.mktemp("bad_input")
    make_workspace(root)
    yield root
    (root / "locked.yaml").chmod(0o644)


def test_case_ids_are_unique() -> None:
    assert len({case.id for case in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[case.id for case in CASES])
def test_bad_input_is_one_line_and_touches_nothing(case: Case, workspace: Path) -> None:
    if case.skip:
        pytest.skip(case.skip)
    before = snapshot(workspace)
    code, out, err = run_case(case, workspace)
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {case.field}"), lines[0]
    assert case.fragment in lines[0], lines[0]
    after = snapshot(workspace)
    changed = sorted(p for p in before.keys() | after.keys() if before.get(p) != after.get(p))
    assert not changed, changed


def test_force_replaces_a_run_and_says_what(workspace: Path, tmp_path: Path) -> None:
    run = tmp_path / "old"
    shutil.copytree(workspace / "run", run)
    (run / "eval").mkdir()
    (run / "eval" / "trained.json").write_text("{}")
    (run / "plots").mkdir()
    (run / "plots" / "curves.png").write_bytes(b"png")
    code, out, err = run_case(
        Case("force", ("train", "-c", "tiny.yaml", "--out", str(run), "--force", "--no-progress"), ""), workspace
    )
    assert code == 0, err
    said = out.splitlines()[0]
    assert said.startswith(f"replacing the run in {run}: removing config.yaml, metrics.csv, tb/")
    assert "checkpoints/ (last.pt)" in said and "eval/ (trained.json)" in said and "plots/ (curves.png)" in said
    assert not (run / "eval").exists() and not (run / "plots").exists()
    assert (run / "checkpoints" / "last.pt").is_file() and (run / "train_summary.json").is_file()


def test_an_empty_folder_takes_a_new_run(workspace: Path, tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run_case(
        Case("empty", ("train", "-c", "tiny.yaml", "--out", str(empty), "--no-progress"), ""), workspace
    )
    assert code == 0, err
    assert (empty / "checkpoints" / "last.pt").is_file()
