"""Batched on-policy rollouts (T steps of B environments) and GAE(lambda).

A rollout stores the observation tensors, not graphs: `obs[k]` is `[T, B, ...]`, and a
learner rebuilds the graphs of any set of (t, b) environment-steps with the env's graph
builder. Truncation is not termination: at a step where an episode hit its step limit,
the return bootstraps from the value of the final observation the env reports
(`StepResult.final_obs`); only `terminated` stops the bootstrap.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from swarmgnn.core.env import Observation, TeamEnv
from swarmgnn.core.spaces import ContinuousActions


@dataclass
class Rollout:
    """T steps of B environments with N robots.

    Attributes:
        obs: observation at each step, `{k: [T, B, ...]}`.
        actions: `[T, B, N]` or `[T, B, N, A]`, as sampled (before any clipping into the box).
        log_probs: `[T, B, N]` log-probabilities of the actions under the collecting policy.
        values: `[T, B, N]` critic values of `obs`.
        rewards: `[T, B, N]`.
        terminated, truncated: `[T, B]` bool.
        next_values: `[T, B, N]` value of the state each step led to: the next step's value,
            the final observation's value where `truncated`, `last_value` after the last step
            (irrelevant where `terminated`).
    """

    obs: Observation
    actions: Tensor
    log_probs: Tensor
    values: Tensor
    rewards: Tensor
    terminated: Tensor
    truncated: Tensor
    next_values: Tensor

    @property
    def num_steps(self) -> int:
        return int(self.rewards.shape[0] * self.rewards.shape[1])


def env_actions(actions: Tensor, env: TeamEnv) -> Tensor:
    """What is sent to the env: continuous samples clipped into the action box, others as they are."""
    space = env.action_space
    if isinstance(space, ContinuousActions):
        return actions.clamp(space.low, space.high)
    return actions


@torch.no_grad()
def collect(
    env: TeamEnv, policy: nn.Module, obs: Observation, steps: int
) -> tuple[Rollout, Observation, list[dict[str, Tensor]]]:
    """Run `policy` (an `ActorCritic`: `distribution_and_value(graph)`, `value(graph)`) for `steps` steps.

    Returns the rollout, the observation to continue from, and the info of every step at
    which some episodes ended, restricted to those environments.
    """
    build = env.graph_builder
    keys = list(obs)
    store: dict[str, list[Tensor]] = {k: [] for k in keys}
    actions, log_probs, values, rewards, terminated, truncated, next_values = [], [], [], [], [], [], []
    finished: list[dict[str, Tensor]] = []
    for _ in range(steps):
        dist, value = policy.distribution_and_value(build(obs))
        action = dist.sample()
        result = env.step(env_actions(action, env))
        for k in keys:
            store[k].append(obs[k])
        actions.append(action)
        log_probs.append(dist.log_prob(action))
        values.append(value)
        rewards.append(result.reward)
        terminated.append(result.terminated)
        truncated.append(result.truncated)
        # Value of the state reached: filled from the next step's values below, except where truncated.
        bootstrap = torch.zeros_like(value)
        if bool(result.truncated.any()):
            cut = result.truncated.nonzero().flatten()
            final = {k: v[cut] for k, v in result.final_obs.items()}
            bootstrap[cut] = policy.value(build(final))
        next_values.append(bootstrap)
        if bool(result.done.any()):
            done = result.done
            finished.append({k: v[done] for k, v in result.info.items() if k != "team_reward"})
        obs = result.obs
    last_value = policy.value(build(obs))
    values_t = torch.stack(values)
    truncated_t = torch.stack(truncated)
    following = torch.cat([values_t[1:], last_value.unsqueeze(0)])
    cut = truncated_t.unsqueeze(-1)
    rollout = Rollout(
        obs={k: torch.stack(v) for k, v in store.items()},
        actions=torch.stack(actions),
        log_probs=torch.stack(log_probs),
        values=values_t,
        rewards=torch.stack(rewards),
        terminated=torch.stack(terminated),
        truncated=truncated_t,
        next_values=torch.where(cut, torch.stack(next_values), following),
    )
    return rollout, obs, finished


def gae(
    rewards: Tensor,
    values: Tensor,
    next_values: Tensor,
    terminated: Tensor,
    truncated: Tensor,
    gamma: float,
    lam: float,
) -> tuple[Tensor, Tensor]:
    """Generalized advantage estimates and returns over time.

    `delta_t = r_t + gamma * (1 - terminated_t) * next_values_t - values_t`;
    `A_t = delta_t + gamma * lam * (1 - done_t) * A_{t+1}` with `done = terminated | truncated`
    (the next step belongs to a new episode). Returns `(advantages, returns = advantages + values)`.

    Args:
        rewards, values, next_values: `[T, B, N]` (or `[T, B]`).
        terminated, truncated: `[T, B]` bool.
    """
    extra = rewards.dim() - terminated.dim()
    shape = terminated.shape + (1,) * extra
    alive = (~terminated).to(rewards.dtype).view(shape)
    carry = (~(terminated | truncated)).to(rewards.dtype).view(shape)
    delta = rewards + gamma * alive * next_values - values
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    for t in range(rewards.shape[0] - 1, -1, -1):
        running = delta[t] + gamma * lam * carry[t] * running
        advantages[t] = running
    return advantages, advantages + values
