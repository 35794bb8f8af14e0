"""A ring replay buffer of tensors: observations are stored as the env gives them, and
graphs are rebuilt from them in one batch at sampling time."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from swarmgnn.algos.ring import TensorRing, split_prefix
from swarmgnn.core.env import Observation


@dataclass
class TransitionBatch:
    """M sampled transitions: `obs`/`next_obs` `{key: [M, ...]}`, `actions [M, N]`,
    `rewards [M, N]` (discounted sums over `steps` env steps), `terminated [M]` (bool),
    `steps [M]` (how many env steps lie between obs and next_obs: 1 for one-step returns),
    `expert_taken [M, N]` (bool, which robots took a demonstrator's action; None when the
    buffer does not record it)."""

    obs: Observation
    actions: Tensor
    rewards: Tensor
    next_obs: Observation
    terminated: Tensor
    steps: Tensor
    expert_taken: Tensor | None = None


class ReplayBuffer(TensorRing):
    """Holds up to `capacity` single-environment transitions; a batched add writes B at once."""

    def add(
        self,
        obs: Observation,
        actions: Tensor,
        rewards: Tensor,
        next_obs: Observation,
        terminated: Tensor,
        steps: Tensor | None = None,
        expert_taken: Tensor | None = None,
    ) -> None:
        """Add B transitions (every tensor has leading dimension B); `steps [B]` defaults to 1;
        `expert_taken [B, N]` is stored when given (give it on every add or never)."""
        if steps is None:
            steps = torch.ones(actions.shape[0], dtype=torch.long, device=actions.device)
        items = {f"obs/{k}": v for k, v in obs.items()}
        items.update({f"next_obs/{k}": v for k, v in next_obs.items()})
        items.update({"actions": actions, "rewards": rewards, "terminated": terminated, "steps": steps})
        if expert_taken is not None:
            items["expert_taken"] = expert_taken
        self.write(items)

    def sample(self, batch_size: int) -> TransitionBatch:
        picked = self.draw(batch_size)
        return TransitionBatch(
            obs=split_prefix(picked, "obs/"),
            actions=picked["actions"],
            rewards=picked["rewards"],
            next_obs=split_prefix(picked, "next_obs/"),
            terminated=picked["terminated"],
            steps=picked["steps"],
            expert_taken=picked.get("expert_taken"),
        )

    def load_state_dict(self, state: dict[str, object]) -> None:
        super().load_state_dict(state)
        if self.storage and "steps" not in self.storage:  # buffers saved before n-step returns existed
            self.storage["steps"] = torch.ones(self.capacity, dtype=torch.long, device=self.device)


class NStepWindow:
    """Turns the last n batched env steps into n-step transitions for all B environments.

    `push` one step at a time; once n steps are held, it returns the transition that starts
    at the oldest: the discounted reward sum up to n steps or to the end of that
    environment's episode, whichever comes first, the observation reached there (the
    env's final observation at an episode end) and the number of steps taken. Steps of a
    next episode never enter a transition of the previous one. With n = 1 this is the
    plain one-step transition.
    """

    def __init__(self, n: int, gamma: float) -> None:
        self.n = n
        self.gamma = gamma
        self.steps: list[tuple[Observation, Tensor, Tensor, Observation, Tensor, Tensor]] = []

    def clear(self) -> None:
        self.steps = []

    def state_dict(self) -> dict[str, object]:
        """The held steps, oldest first: each `{obs, actions, rewards, final_obs, terminated, done}`."""
        fields = ("obs", "actions", "rewards", "final_obs", "terminated", "done")
        return {"steps": [dict(zip(fields, step, strict=True)) for step in self.steps]}

    def load_state_dict(self, state: dict[str, object]) -> None:
        steps: list[dict[str, object]] = state["steps"]  # type: ignore[assignment]
        self.steps = [
            (s["obs"], s["actions"], s["rewards"], s["final_obs"], s["terminated"], s["done"])  # type: ignore[misc]
            for s in steps
        ]

    def push(
        self,
        obs: Observation,
        actions: Tensor,
        rewards: Tensor,
        final_obs: Observation,
        terminated: Tensor,
        done: Tensor,
    ) -> tuple[Observation, Tensor, Tensor, Observation, Tensor, Tensor] | None:
        """Add one step (`rewards [B, N]`, `terminated`/`done [B]`); returns
        `(obs, actions, returns [B, N], next_obs, terminated [B], steps [B])` or None."""
        self.steps.append((obs, actions, rewards, final_obs, terminated, done))
        if len(self.steps) < self.n:
            return None
        first_obs, first_actions = self.steps[0][0], self.steps[0][1]
        b = first_actions.shape[0]
        device = first_actions.device
        returns = torch.zeros_like(self.steps[0][2])
        open_ = torch.ones(b, dtype=torch.bool, device=device)  # the episode is still running
        next_obs = {k: v.clone() for k, v in self.steps[-1][3].items()}
        ended_terminal = torch.zeros(b, dtype=torch.bool, device=device)
        steps = torch.full((b,), self.n, dtype=torch.long, device=device)
        for k, (_, _, reward, step_final_obs, step_terminated, step_done) in enumerate(self.steps):
            returns += (self.gamma**k) * open_.unsqueeze(-1) * reward
            ends_here = open_ & step_done
            for key, value in next_obs.items():
                mask = ends_here.view(-1, *([1] * (value.dim() - 1)))
                next_obs[key] = torch.where(mask, step_final_obs[key], value)
            ended_terminal |= ends_here & step_terminated
            steps = torch.where(ends_here, torch.full_like(steps, k + 1), steps)
            open_ &= ~step_done
        self.steps.pop(0)
        return first_obs, first_actions, returns, next_obs, ended_terminal, steps
