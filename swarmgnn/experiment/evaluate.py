"""Evaluation: run a policy (trained, or a registered expert/baseline) for many episodes at
once, per team size, and summarize return and task metrics with 95% CIs."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from swarmgnn.algos.rollout import env_actions
from swarmgnn.core.env import Observation, TeamEnv
from swarmgnn.core.errors import ConfigError, RunError
from swarmgnn.experiment.build import build_expert, build_policy_net, build_task, model_meta
from swarmgnn.experiment.checkpoint import MODEL_KEYS, check_compatible, load_checkpoint
from swarmgnn.experiment.config import ExperimentConfig
from swarmgnn.experiment.layout import RunLayout
from swarmgnn.experiment.stats import mean_ci, normalized

Policy = Callable[[Observation, TeamEnv], Tensor]
TRAINED = "trained"
NORMALIZED_ZERO = "idle"  # the normalized return maps idle to 0 and the task's normalizing expert to 1


def baselines(config: ExperimentConfig) -> tuple[str, ...]:
    """The experts `swarmgnn eval` runs beside a policy on the config's task (the task's `baselines`)."""
    return type(config.task.options).baselines


def trained_policy(net: nn.Module) -> Policy:
    """The actions of a trained network: `net.act(graph, deterministic=True)` for a policy that has
    `act` (an `ActorCritic`: argmax, or the mean clipped into a continuous action box), sampled
    instead in envs that say `sampled_policy = True` (a communication policy's mode is silence: its
    behaviour is its probabilities), else greedy argmax over the Q-values the network gives each robot (DQN)."""

    if hasattr(net, "act"):

        def act(obs: Observation, env: TeamEnv) -> Tensor:
            deterministic = not getattr(env, "sampled_policy", False)
            return env_actions(net.act(env.graph_builder(obs), deterministic=deterministic), env)

        return act

    def act_greedy(obs: Observation, env: TeamEnv) -> Tensor:
        return net(env.graph_builder(obs)).argmax(dim=-1)

    return act_greedy


def expert_policy(name: str, seed: int, field: str = "--policy") -> Policy:
    """The registered expert `name` as a policy, built for each env it first acts in; an expert that
    does not fit the env's actions is a `ConfigError` naming `field`."""
    experts: dict[int, Any] = {}

    def act(obs: Observation, env: TeamEnv) -> Tensor:
        if id(env) not in experts:
            try:
                experts[id(env)] = build_expert(name, env, seed=seed)
            except ConfigError as err:
                raise ConfigError(field, f"{name}: {str(err)[len(err.field) + 2 :]}") from None
        return experts[id(env)].act(env.state())

    return act


def load_trained_net(
    config: ExperimentConfig, run_dir: Path, env: TeamEnv, checkpoint: Path | None = None
) -> nn.Module:
    """The run's trained network for `env`, from `checkpoint` (default the run's last.pt), once the
    checkpoint is found to be of the same task, model and sizes (any team size)."""
    path = checkpoint or RunLayout(run_dir).last_checkpoint
    if path.is_dir():
        raise RunError(f"checkpoint: {str(path)!r} is a folder; allowed: a checkpoint file (RUN/checkpoints/*.pt)")
    if not path.is_file():
        raise RunError(f"checkpoint: {str(path)!r} does not exist (has the run been trained?)")
    data = load_checkpoint(path)
    check_compatible(data["meta"], model_meta(config, env), path, keys=MODEL_KEYS)
    net = build_policy_net(config, env)
    net.load_state_dict(policy_weights(data["payload"]["learner"], path))
    return net.eval()


def policy_weights(learner_state: dict[str, Any], path: Path) -> Any:
    """The acting network's weights in a learner's state: `policy` (PPO, imitation) or `q_net` (DQN)."""
    for key in ("policy", "q_net"):
        if key in learner_state:
            return learner_state[key]
    raise RunError(f"checkpoint: {str(path)!r} holds no policy or q_net weights")


@torch.no_grad()
def run_episodes(env: TeamEnv, policy: Policy, seed: int) -> dict[str, list[float]]:
    """One episode in each of the env's B environments; per-episode return and metrics.

    Each environment's values are those of its first episode's end; an environment whose episode
    ends early (terminated) goes on stepping its next episode, unrecorded, until all have ended.
    Policies that sample draw from torch's generator seeded by `seed`, inside a fork of its state:
    the same episodes every time, and the caller's random stream untouched.
    """
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return _run_episodes(env, policy, seed)


def _run_episodes(env: TeamEnv, policy: Policy, seed: int) -> dict[str, list[float]]:
    obs = env.reset(seed=seed)
    ended = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
    values: dict[str, Tensor] = {}
    for _ in range(env.max_steps):
        result = env.step(policy(obs, env))
        obs = result.obs
        first = result.done & ~ended
        if bool(first.any()):
            for key, value in result.info.items():
                if key == "episode_return" or key.startswith("metric/"):
                    kept = values.get(key, torch.zeros_like(value, dtype=torch.float32))
                    values[key] = torch.where(first, value.float(), kept)
            ended |= first
        if bool(ended.all()):
            return {k: v.tolist() for k, v in values.items()}
    raise RuntimeError("episodes did not end within max_steps")


def evaluate(
    config: ExperimentConfig,
    run_dir: Path | None,
    policies: list[str],
    team_sizes: list[int],
    episodes: int,
    seed: int = 10_000,
    checkpoint: Path | None = None,
) -> dict[str, Any]:
    """Evaluate each policy at each team size on `episodes` episodes with the same seeds.

    Returns `{"sizes": {N: {policy: {"team_return": {mean, ci95, ...}, "metric/...": ...,
    "normalized_return": ...}}}}`; the normalized return (idle = 0, the task's
    `normalizing_expert` = 1: goal-seeking for the swarm tasks) is given when both are among the
    policies; `seconds_per_episode` is each policy's wall time over its batch of episodes divided by
    their count (one batch of `episodes` environments, stepped together). Runs with the config's torch thread
    count, as training does (small batched tensors run faster on one thread here).
    """
    torch.set_num_threads(config.threads)
    results: dict[str, Any] = {
        "task": config.task.name,
        "task_spec": config.task.to_dict(),
        "episodes": episodes,
        "seed": seed,
        "sizes": {},
    }
    net: nn.Module | None = None
    for n in team_sizes:
        env = build_task(config.task, seed=seed, n_agents=n, num_envs=episodes)
        per_policy: dict[str, Any] = {}
        for name in policies:
            if name == TRAINED:
                if run_dir is None:
                    raise RunError("--policy trained needs a run folder")
                net = net or load_trained_net(config, run_dir, env, checkpoint)
                policy = trained_policy(net)
            else:
                policy = expert_policy(name, seed)
            started = time.perf_counter()
            values = run_episodes(env, policy, seed)
            seconds = time.perf_counter() - started
            per_policy[name] = {("team_return" if k == "episode_return" else k): mean_ci(v) for k, v in values.items()}
            per_policy[name]["seconds_per_episode"] = seconds / episodes
            per_policy[name]["_returns"] = values["episode_return"]
        reference = type(config.task.options).normalizing_expert
        if NORMALIZED_ZERO in per_policy and reference in per_policy:
            zero = per_policy[NORMALIZED_ZERO]["team_return"]["mean"]
            one = per_policy[reference]["team_return"]["mean"]
            for stats in per_policy.values():
                stats["normalized_return"] = normalized(stats["team_return"]["mean"], zero, one)
        for stats in per_policy.values():
            stats.pop("_returns")
        results["sizes"][str(n)] = per_policy
    return results
