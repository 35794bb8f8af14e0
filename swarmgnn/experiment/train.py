"""The training loop of a run: build everything, iterate the learner, log, checkpoint, resume."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import torch
import yaml
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from swarmgnn.core.errors import RunError
from swarmgnn.core.seeding import rng_state, seed_everything, set_rng_state
from swarmgnn.experiment.build import build_learner, build_policy_net, build_task, model_meta, resolve_device
from swarmgnn.experiment.checkpoint import check_compatible, load_checkpoint, save_checkpoint, versions
from swarmgnn.experiment.config import ExperimentConfig, config_from_dict
from swarmgnn.experiment.layout import BEST_CHECKPOINT, CHECKPOINT, RunLayout
from swarmgnn.experiment.metrics import MetricsLogger

VALIDATION_SEED_OFFSET = 1_000_000  # validation episodes never share seeds with `swarmgnn eval`'s


def load_run_config(run_dir: Path) -> ExperimentConfig:
    path = RunLayout(run_dir).config
    if not run_dir.is_dir():
        raise RunError(f"run: no such run folder {str(run_dir)!r}")
    if not path.is_file():
        raise RunError(f"run: {str(run_dir)!r} has no config.yaml (not a swarmgnn run folder)")
    return config_from_dict(yaml.safe_load(path.read_text()))


def train(
    config: ExperimentConfig,
    run_dir: Path,
    resume: bool = False,
    show_progress: bool = True,
) -> dict[str, Any]:
    """Train `config` into `run_dir`; with `resume`, continue from its last checkpoint."""
    device = resolve_device(config.device)
    torch.set_num_threads(config.threads)
    run_dir.mkdir(parents=True, exist_ok=True)
    RunLayout(run_dir).config.write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    seed_everything(config.seed)
    env = build_task(config.task, seed=config.seed, device=device)
    net = build_policy_net(config, env)
    learner = build_learner(config, env, net)
    meta = {**model_meta(config, env), "config": config.to_dict(), "versions": versions()}

    if config.train.init_from and not resume:
        init_policy_from(learner.policy_net, Path(config.train.init_from))
    episodes, start_wall, best_score = 0, 0.0, float("-inf")
    if resume:
        path = run_dir / CHECKPOINT
        data = load_checkpoint(path)
        check_compatible(data["meta"], meta, path)
        learner.load_state_dict(data["payload"]["learner"])
        set_rng_state(data["payload"]["rng"])
        episodes = int(data["meta"]["progress"]["episodes"])
        start_wall = float(data["meta"]["progress"]["wall_time"])
        best_score = float(data["meta"]["progress"].get("best_validation", float("-inf")))
    # A resumed run starts fresh episodes, seeded by how far it got.
    learner.start(config.seed + learner.transitions)

    columns = [
        "transitions",
        "episodes",
        "updates",
        "episode_return",
        "loss",
        "epsilon",
        "env_steps_per_s",
        "wall_time",
    ]
    extra_keys = learner.log_keys  # learner-specific stats, averaged per row
    columns += ["validation_return"] + [f"metric/{m}" for m in env.metric_names] + list(extra_keys)
    columns += [f"validation/{m}" for m in env.metric_names]  # the task's metrics on the greedy episodes
    logger = MetricsLogger(run_dir, columns, keep_until=learner.transitions if resume else None)

    def checkpoint(path: Path = CHECKPOINT) -> None:
        progress = {
            "transitions": learner.transitions,
            "episodes": episodes,
            "wall_time": wall(),
            "best_validation": best_score,
        }
        payload = {"learner": learner.state_dict(), "rng": rng_state()}
        save_checkpoint(run_dir / path, {**meta, "progress": progress}, payload)

    validation_env = None
    if config.train.validate_every:
        validation_env = build_task(
            config.task, seed=config.seed, device=device, num_envs=config.train.validate_episodes
        )
    last_validation = learner.transitions
    validation: dict[str, float] = {}  # the latest validation, logged once with the next row

    t0 = time.perf_counter()

    def wall() -> float:
        return start_wall + time.perf_counter() - t0

    total = config.train.total_transitions
    pending: dict[str, list[float]] = {}
    losses: list[float] = []
    extras: dict[str, list[float]] = {k: [] for k in extra_keys}
    last_log, last_ckpt = learner.transitions, learner.transitions
    log_t, log_n = time.perf_counter(), learner.transitions
    last_eps = float("nan")
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("return {task.fields[ret]}"),
        TimeRemainingColumn(),
        disable=not show_progress,
    ) as bar:
        task_id = bar.add_task(config.name, total=total, completed=learner.transitions, ret="-")
        while learner.transitions < total:
            stats = learner.iterate()
            last_eps = float("nan") if stats.epsilon is None else stats.epsilon
            if stats.loss is not None:
                losses.append(stats.loss)
            for key in extra_keys:
                if key in stats.values:
                    extras[key].append(stats.values[key])
            if stats.episodes is not None:
                finished = stats.episodes
                episodes += int(finished["episode_return"].numel())
                for key, value in finished.items():
                    pending.setdefault(key, []).extend(value.float().tolist())
            if validation_env is not None and learner.transitions - last_validation >= config.train.validate_every:
                validation = _validate(learner.policy_net, validation_env, config.seed + VALIDATION_SEED_OFFSET)
                last_validation = learner.transitions
                if validation["episode_return"] > best_score:
                    best_score = validation["episode_return"]
                    checkpoint(BEST_CHECKPOINT)
            if learner.transitions - last_log >= config.train.log_every or learner.transitions >= total:
                now = time.perf_counter()
                row = {
                    "transitions": learner.transitions,
                    "episodes": episodes,
                    "updates": learner.updates,
                    "episode_return": _mean(pending.get("episode_return", [])),
                    "loss": _mean(losses),
                    "epsilon": last_eps,
                    "env_steps_per_s": (learner.transitions - log_n) / max(now - log_t, 1e-9),
                    "wall_time": wall(),
                    "validation_return": validation.get("episode_return", float("nan")),
                }
                for m in env.metric_names:
                    row[f"validation/{m}"] = validation.get(f"metric/{m}", float("nan"))
                for m in env.metric_names:
                    row[f"metric/{m}"] = _mean(pending.get(f"metric/{m}", []))
                for key in extra_keys:
                    row[key] = _mean(extras[key])
                    extras[key] = []
                logger.log(row)
                if not math.isnan(row["episode_return"]):
                    bar.update(task_id, ret=f"{row['episode_return']:.1f}")
                pending, losses, validation = {}, [], {}
                last_log, log_t, log_n = learner.transitions, now, learner.transitions
            if learner.transitions - last_ckpt >= config.train.checkpoint_every:
                checkpoint()
                last_ckpt = learner.transitions
            bar.update(task_id, completed=learner.transitions)
    checkpoint()
    logger.close()
    summary = {"transitions": learner.transitions, "episodes": episodes, "wall_time": wall()}
    RunLayout(run_dir).train_summary.write_text(json.dumps(summary, indent=2))
    return summary


def init_policy_from(net: torch.nn.Module, source: Path) -> None:
    """Load the acting network's weights from a run folder (its checkpoints/last.pt) or a checkpoint
    file into `net`, so a policy from one learner (BC, DAgger) starts another (PPO); shapes must match."""
    from swarmgnn.experiment.evaluate import policy_weights

    path = source / CHECKPOINT if source.is_dir() else source
    if not path.is_file():
        raise RunError(f"train.init_from: no checkpoint {str(path)!r}")
    try:
        net.load_state_dict(policy_weights(load_checkpoint(path)["payload"]["learner"], path))
    except RuntimeError as err:
        raise RunError(f"train.init_from: {str(path)!r} holds another network ({str(err).splitlines()[0]})") from None


def _validate(net: torch.nn.Module, env: Any, seed: int) -> dict[str, float]:
    """Means over one greedy episode of `net` in each of `env`'s environments: `episode_return`
    (the team return) and every `metric/NAME` of the task."""
    from swarmgnn.experiment.evaluate import greedy_policy, run_episodes

    net.eval()
    values = run_episodes(env, greedy_policy(net), seed=seed)
    net.train()
    return {key: sum(v) / len(v) for key, v in values.items() if key == "episode_return" or key.startswith("metric/")}


def _mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else float("nan")
