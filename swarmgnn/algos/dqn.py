"""DQN over B environments at once, on graph observations.

Every robot is one Q-learner with shared parameters: `Q(graph)[b, i, a]`. All counts
(buffer capacity, target-update period, schedules, learning start) are in transitions of
one environment, so the same numbers mean the same thing at any B.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import ClassVar

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from swarmgnn.algos.optim import MAX_COUNT, OPTIMIZER_NAMES, make_optimizer
from swarmgnn.algos.replay import NStepWindow, ReplayBuffer
from swarmgnn.algos.schedules import SCHEDULES, EpsilonSchedule
from swarmgnn.core.components import LearnerConfig
from swarmgnn.core.config import parse_config, setting
from swarmgnn.core.env import Expert, Observation, TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.learner import IterationStats, Learner, tensors_to
from swarmgnn.core.seeding import generator_state_of, set_generator_state_of


@dataclass
class DQNConfig(LearnerConfig):
    """DQN settings. Defaults follow the thesis where it gives them (batch 256, gamma 0.99,
    Huber loss, RMSprop 1e-4, buffer 6000, epsilon 0.99 -> 0.05 with x0.9 per episode)."""

    name: ClassVar[str] = "dqn"
    description: ClassVar[str] = "DQN with a tensor replay buffer, batched over B environments"
    network: ClassVar[str] = "q_network"
    expert_fields: ClassVar[tuple[str, ...]] = ("exploration_expert",)

    buffer_size: int = setting(6000, "replay capacity, in transitions of one environment", ge=1, le=MAX_COUNT)
    batch_size: int = setting(256, "transitions per gradient step", ge=1, le=MAX_COUNT)
    gamma: float = setting(0.99, "discount", ge=0, le=1)
    lr: float = setting(1e-4, "learning rate", gt=0)
    optimizer: str = setting("rmsprop", "optimizer", choices=OPTIMIZER_NAMES)
    grad_clip: float = setting(10.0, "gradient norm clip", gt=0)
    target_update: int = setting(1000, "transitions between hard target syncs (when tau is null)", ge=1)
    tau: float | None = setting(None, "Polyak rate of a soft target update every step (null: hard syncs)", gt=0, le=1)
    eps_schedule: str = setting("exponential", "epsilon schedule", choices=SCHEDULES)
    eps_start: float = setting(0.99, "initial epsilon", ge=0, le=1)
    eps_end: float = setting(0.05, "final epsilon", ge=0, le=1)
    eps_decay: float = setting(0.9, "exponential schedule: factor per episode", gt=0, le=1)
    eps_duration: int = setting(50_000, "linear schedule: transitions from start to end", ge=1)
    double_dqn: bool = setting(False, "Double DQN targets")
    n_step: int = setting(1, "n of n-step returns", ge=1, le=1000)
    updates_per_step: int = setting(1, "gradient steps per batched env step", ge=0, le=10_000)
    learning_starts: int = setting(1000, "transitions before the first update", ge=1)
    reward_scale: float = setting(1.0, "rewards are multiplied by it", ge=0)
    exploration_expert: str | None = setting(None, "expert whose actions replace part of the random exploration")
    expert_fraction: float = setting(0.5, "share of exploratory actions taken from the expert", ge=0, le=1)
    expert_margin: float = setting(0.0, "DQfD large-margin l on the expert's actions (0: off)", ge=0)
    expert_margin_weight: float = setting(1.0, "weight of the margin loss", ge=0)

    def check(self, path: str) -> None:
        if self.expert_margin > 0 and self.exploration_expert is None:
            raise ConfigError(f"{path}.expert_margin", "needs learner.options.exploration_expert (the demonstrator)")

    def build(self, env: TeamEnv, net: nn.Module, expert: Expert | None = None) -> DQN:
        return DQN(env, net, self, expert)


class DQN(Learner):
    """Collects from a `TeamEnv` with epsilon-greedy actions and learns Q-values.

    Call `iterate()` repeatedly: one batched env step (B transitions) then
    `updates_per_step` gradient updates. Truncated episodes bootstrap from the final
    observation the env reports; only `terminated` cuts the bootstrap. With `n_step` > 1 the
    targets are n-step returns (the reward sum over up to n steps, never past an episode's
    end, then gamma^steps times the bootstrap), which carry a distant reward back faster.

    Exploration: with probability epsilon a robot takes a random action; when an
    `expert` is given (`exploration_expert` in the config), that exploratory action is the
    expert's with probability `expert_fraction`, so that exploration reaches states (a far
    goal) that a random walk does not.

    Learning from those demonstrations (DQfD's large-margin loss, Hester et al. 2018): with
    `expert_margin` l > 0, the buffer also records which robots took the expert's action, and
    on those robots the loss adds `expert_margin_weight * (max_a [Q(s, a) + l [a != a_E]] -
    Q(s, a_E))`: the expert's action must beat every other by l, unless the TD targets say
    otherwise. It keeps the greedy policy on what the demonstrations did where Q-values have
    not yet learned better.

    Args:
        env: the batched task (gives observations, rewards and its graph builder).
        q_net: maps a `GraphBatch` to Q-values `[B, N, n_actions]`.
        expert: optional object with `act(state) -> [B, N]`, used only for exploration.
    """

    log_keys: tuple[str, ...] = ()  # no learner-specific stats: loss and epsilon have their own columns

    def __init__(self, env: TeamEnv, q_net: nn.Module, config: DQNConfig, expert: Expert | None = None) -> None:
        config = parse_config(DQNConfig, config, "learner.options")
        if config.exploration_expert is not None and expert is None:
            raise ConfigError("learner.options.exploration_expert", "is set but no expert object was given to DQN")
        self.env = env
        self.expert = expert
        self.config = config
        self.q_net = q_net
        self.target_net = copy.deepcopy(q_net).requires_grad_(False)
        self.optimizer = make_optimizer(config.optimizer, q_net.parameters(), config.lr)
        self.buffer = ReplayBuffer(config.buffer_size, env.device)
        self.window = NStepWindow(config.n_step, config.gamma)
        self.epsilon = EpsilonSchedule(
            config.eps_schedule, config.eps_start, config.eps_end, config.eps_decay, config.eps_duration, env.max_steps
        )
        self.transitions = 0
        self.updates = 0
        self.target_syncs = 0
        self.obs: Observation | None = None
        # Which robots took the expert's action, per step held in the n-step window (oldest first).
        self._expert_taken: list[Tensor] = []

    @property
    def policy_net(self) -> nn.Module:
        """The network that acts (greedily on its outputs) once training is done."""
        return self.q_net

    def start(self, seed: int) -> None:
        self.obs = self.env.reset(seed=seed)
        self.window.clear()
        self._expert_taken = []

    def q_values(self, obs: Observation, net: nn.Module | None = None) -> Tensor:
        """`[B, N, n_actions]` Q-values of a batched observation."""
        return (net or self.q_net)(self.env.graph_builder(obs))

    def act(self, obs: Observation, epsilon: float) -> Tensor:
        """Epsilon-greedy actions `[B, N]` (the exploratory ones partly the expert's)."""
        return self.act_with_source(obs, epsilon)[0]

    @torch.no_grad()
    def act_with_source(self, obs: Observation, epsilon: float) -> tuple[Tensor, Tensor]:
        """`(actions [B, N], expert_taken [B, N])`: the actions, and which robots took the
        expert's."""
        greedy = self.q_values(obs).argmax(dim=-1)
        explore = torch.rand(greedy.shape, device=greedy.device) < epsilon
        exploratory = self.env.action_space.sample(tuple(greedy.shape), device=greedy.device)
        expert_taken = torch.zeros_like(explore)
        if self.expert is not None:
            use_expert = torch.rand(greedy.shape, device=greedy.device) < self.config.expert_fraction
            exploratory = torch.where(use_expert, self.expert.act(self.env.state()), exploratory)
            expert_taken = explore & use_expert
        return torch.where(explore, exploratory, greedy), expert_taken

    def iterate(self) -> IterationStats:
        """One batched env step and its updates: the epsilon it acted with, the mean loss of
        the updates (once learning has started) and, at episode ends, `episodes`: the step's
        info restricted to the finished environments."""
        if self.obs is None:
            raise RuntimeError("call start(seed) first")
        epsilon = self.epsilon(self.transitions)
        actions, expert_taken = self.act_with_source(self.obs, epsilon)
        result = self.env.step(actions)
        transition = self.window.push(
            self.obs, actions, result.reward, result.final_obs, result.terminated, result.done
        )
        self._expert_taken.append(expert_taken)
        if transition is not None:
            taken = self._expert_taken.pop(0)  # the window's transition starts at its oldest step
            self.buffer.add(*transition, expert_taken=taken if self.config.expert_margin > 0 else None)
        self.obs = result.obs
        self.transitions += self.env.num_envs

        stats = IterationStats(epsilon=epsilon)
        if len(self.buffer) >= min(self.config.learning_starts, self.config.buffer_size):
            losses = [self.update() for _ in range(self.config.updates_per_step)]
            if losses:
                stats.loss = sum(losses) / len(losses)
        self._sync_target()
        done = result.done
        if bool(done.any()):
            stats.episodes = {k: v[done] for k, v in result.info.items() if k != "team_reward"}
        return stats

    def update(self) -> float:
        cfg = self.config
        batch = self.buffer.sample(cfg.batch_size)
        q_all = self.q_values(batch.obs)
        q = q_all.gather(-1, batch.actions.unsqueeze(-1)).squeeze(-1)
        with torch.no_grad():
            next_q_target = self.q_values(batch.next_obs, self.target_net)
            if cfg.double_dqn:
                best = self.q_values(batch.next_obs).argmax(dim=-1, keepdim=True)
                next_q = next_q_target.gather(-1, best).squeeze(-1)
            else:
                next_q = next_q_target.max(dim=-1).values
            alive = (~batch.terminated).float().unsqueeze(-1)
            discount = (cfg.gamma ** batch.steps.float()).unsqueeze(-1)
            target = cfg.reward_scale * batch.rewards + discount * alive * next_q
        loss = F.smooth_l1_loss(q, target)
        if cfg.expert_margin > 0 and batch.expert_taken is not None:
            demo = margin_loss(q_all, batch.actions, batch.expert_taken, cfg.expert_margin)
            loss = loss + cfg.expert_margin_weight * demo
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(self.q_net.parameters(), cfg.grad_clip)
        self.optimizer.step()
        self.updates += 1
        if cfg.tau is not None:
            with torch.no_grad():
                for p, tp in zip(self.q_net.parameters(), self.target_net.parameters(), strict=True):
                    tp.lerp_(p, cfg.tau)
        return float(loss.detach())

    def _sync_target(self) -> None:
        if self.config.tau is not None:
            return
        due = self.transitions // self.config.target_update
        if due > self.target_syncs:
            self.target_net.load_state_dict(self.q_net.state_dict())
            self.target_syncs = due

    def state_dict(self) -> dict[str, object]:
        """Weights, optimizer, replay buffer, counters (epsilon is a function of `transitions`), the
        observation to act on next (`obs`), the n-step window and its expert flags, and the
        exploration expert's generator where it has one."""
        state: dict[str, object] = {
            "q_net": self.q_net.state_dict(),
            "target_net": self.target_net.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "counters": {"transitions": self.transitions, "updates": self.updates, "target_syncs": self.target_syncs},
            "window": self.window.state_dict(),
            "expert_taken": list(self._expert_taken),
        }
        if self.obs is not None:
            state["obs"] = self.obs
        if (expert_generator := generator_state_of(self.expert)) is not None:
            state["expert_generator"] = expert_generator
        return state

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.q_net.load_state_dict(state["q_net"])  # type: ignore[arg-type]
        self.target_net.load_state_dict(state["target_net"])  # type: ignore[arg-type]
        self.optimizer.load_state_dict(state["optimizer"])  # type: ignore[arg-type]
        self.buffer.load_state_dict(state["buffer"])  # type: ignore[arg-type]
        storage = self.buffer.storage
        if self.config.expert_margin > 0 and storage and "expert_taken" not in storage:
            # a run resumed with the margin loss newly on: its stored transitions were not tagged
            storage["expert_taken"] = torch.zeros_like(storage["actions"], dtype=torch.bool)
        counters = state["counters"]
        self.transitions = int(counters["transitions"])  # type: ignore[index]
        self.updates = int(counters["updates"])  # type: ignore[index]
        self.target_syncs = int(counters["target_syncs"])  # type: ignore[index]
        device = self.env.device
        # A checkpoint without them (written before they were saved) needs `start` to act again.
        self.obs = tensors_to(state["obs"], device) if "obs" in state else None
        self.window.load_state_dict(tensors_to(state.get("window", {"steps": []}), device))
        self._expert_taken = tensors_to(list(state.get("expert_taken", [])), device)  # type: ignore[call-overload]
        set_generator_state_of(self.expert, state.get("expert_generator"))  # type: ignore[arg-type]


def margin_loss(q_all: Tensor, expert_actions: Tensor, mask: Tensor, margin: float) -> Tensor:
    """DQfD's large-margin loss, averaged over the robots where `mask` is set (0 when none is).

    Args:
        q_all: `[M, N, A]` Q-values. expert_actions: `[M, N]` the demonstrated actions.
        mask: `[M, N]` bool, the robots whose action was the expert's.
    Returns:
        scalar: mean over masked robots of `max_a [Q(s, a) + margin [a != a_E]] - Q(s, a_E)`.
    """
    penalty = torch.full_like(q_all, margin).scatter_(-1, expert_actions.unsqueeze(-1), 0.0)
    q_expert = q_all.gather(-1, expert_actions.unsqueeze(-1)).squeeze(-1)
    gap = (q_all + penalty).max(dim=-1).values - q_expert  # [M, N], >= 0
    weight = mask.float()
    return (gap * weight).sum() / weight.sum().clamp(min=1.0)
