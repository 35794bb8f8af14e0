"""PPO (IPPO / MAPPO) over B environments at once, on graph observations.

One `iterate()` = one rollout of `rollout_steps` batched steps (T x B environment-steps),
GAE(lambda) advantages, then `epochs` passes over the rollout in shuffled minibatches of
`minibatch_size` environment-steps; each minibatch's graphs are rebuilt from the stored
observation tensors in one call. Every robot is one sample of the clipped surrogate (the
actor's parameters are shared by all robots).

IPPO and MAPPO are the policy's `critic_mode`: `ippo` (each robot's critic sees what its
actor sees) and `mappo` (a centralized critic with an agent-specific global state) learn
each robot's own return; with `mappo_team` (`policy.team_value`) the critic learns one team
value, so the rewards are averaged over the robots and every robot gets the team's advantage.

Defaults (our choice, not the CNN-vs-GNN paper's 32 iterations / minibatch 128 / lr 5e-5):
that paper trained for hours on a GPU; here a run must learn in minutes on a shared 2-core
CPU, so we take fewer, larger steps: 4 epochs over a 32 x B rollout in minibatches of 512
environment-steps (2,560 robot samples with 5 robots), Adam 3e-4 decayed linearly, the usual
clip 0.2, GAE 0.95, gamma 0.99, gradient norm 0.5.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

import torch
from torch import Tensor, nn

from swarmgnn.algos.optim import MAX_COUNT, make_optimizer
from swarmgnn.algos.rollout import Rollout, collect, gae
from swarmgnn.core.components import LearnerConfig
from swarmgnn.core.config import parse_config, setting
from swarmgnn.core.env import Expert, Observation, TeamEnv
from swarmgnn.core.learner import IterationStats, Learner, tensors_to

LR_SCHEDULES = ("constant", "linear")
STAT_KEYS = ("loss", "policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction")  # update() means


@dataclass
class PPOConfig(LearnerConfig):
    """PPO settings (counts of steps are environment-steps; one env-step holds N robot samples).

    - `rollout_steps`: T, batched steps per rollout (T x B env-steps per iteration).
    - `epochs`: passes over each rollout; `minibatch_size`: env-steps per gradient step.
    - `lr`, `lr_schedule` ("constant" or "linear" to 0 over `total_steps`), `total_steps`: the
      env-steps the linear schedule spans (the experiment sets it to `train.total_transitions`
      when left at 0).
    - `gamma`, `gae_lambda`; `clip`: surrogate clip epsilon; `value_clip`: clip of the value
      change around the old value (null: unclipped value loss); `value_coef`, `entropy_coef`.
    - `normalize_advantages`: over the whole rollout; `max_grad_norm`: gradient clipping.
    - `reward_scale`: rewards are multiplied by it before GAE (returns of the swarm tasks are large).
    - `target_kl`: stop the epochs of an iteration early once the approximate KL exceeds it (null: never).
    - `critic_warmup`: env-steps at the start of a run in which only the critic learns (the policy
      loss is left out), so that a policy started from imitation (`train.init_from`) with a fresh
      critic is not moved by the advantages of an untrained critic.
    """

    name: ClassVar[str] = "ppo"
    description: ClassVar[str] = "PPO (IPPO or MAPPO by the model's critic_mode), batched rollouts, GAE"

    rollout_steps: int = setting(32, "T, batched steps per rollout", ge=1, le=100_000)
    epochs: int = setting(4, "passes over each rollout", ge=1, le=10_000)
    minibatch_size: int = setting(512, "env-steps per gradient step", ge=1, le=MAX_COUNT)
    lr: float = setting(3e-4, "learning rate", gt=0)
    lr_schedule: str = setting("linear", "constant, or linear to 0 over total_steps", choices=LR_SCHEDULES)
    total_steps: int = setting(0, "env-steps the linear schedule spans (0: train.total_transitions)", ge=0)
    gamma: float = setting(0.99, "discount", ge=0, le=1)
    gae_lambda: float = setting(0.95, "GAE lambda", ge=0, le=1)
    clip: float = setting(0.2, "surrogate clip epsilon", gt=0)
    value_clip: float | None = setting(None, "clip of the value change around the old value (null: none)", gt=0)
    value_coef: float = setting(0.5, "weight of the value loss", ge=0)
    entropy_coef: float = setting(0.0, "weight of the entropy bonus", ge=0)
    normalize_advantages: bool = setting(True, "normalize advantages over the whole rollout")
    max_grad_norm: float = setting(0.5, "gradient norm clip", ge=0)
    reward_scale: float = setting(1.0, "rewards are multiplied by it before GAE", ge=0)
    target_kl: float | None = setting(None, "stop an iteration's epochs once approx. KL exceeds it (null: never)", gt=0)
    critic_warmup: int = setting(0, "env-steps at the start in which only the critic learns", ge=0)

    def for_run(self, total_transitions: int) -> PPOConfig:
        return dataclasses.replace(self, total_steps=total_transitions) if self.total_steps == 0 else self

    def build(self, env: TeamEnv, net: nn.Module, expert: Expert | None = None) -> PPO:
        return PPO(env, net, self)


class PPO(Learner):
    """Clipped-surrogate PPO for an `ActorCritic` policy over a `TeamEnv`.

    Args:
        env: the batched task.
        policy: `distribution_and_value(graph)`, `value(graph)`, `evaluate_actions(graph, actions)`
            and optionally `team_value` (bool), e.g. `swarmgnn.models.actor_critic.ActorCritic`.
        config: `PPOConfig`.
    """

    log_keys: tuple[str, ...] = ("policy_loss", "value_loss", "entropy", "approx_kl", "clip_fraction", "lr")

    def __init__(self, env: TeamEnv, policy: nn.Module, config: PPOConfig) -> None:
        config = parse_config(PPOConfig, config, "learner.options")
        self.env = env
        self.policy = policy
        self.config = config
        self.team_value = bool(getattr(policy, "team_value", False))
        self.optimizer = make_optimizer("adam", policy.parameters(), config.lr, eps=1e-5)
        self.transitions = 0
        self.updates = 0
        self.obs: Observation | None = None

    @property
    def policy_net(self) -> nn.Module:
        """The network that acts (`act(graph, deterministic=True)`) once training is done."""
        return self.policy

    def start(self, seed: int) -> None:
        self.obs = self.env.reset(seed=seed)

    def current_lr(self) -> float:
        cfg = self.config
        if cfg.lr_schedule == "constant" or cfg.total_steps <= 0:
            return cfg.lr
        return cfg.lr * max(0.0, 1.0 - self.transitions / cfg.total_steps)

    def iterate(self) -> IterationStats:
        """One rollout and its update: the update's mean loss, its means of the other `log_keys`
        (the learning rate it used among them), and `episodes` (info of the episodes that ended)."""
        if self.obs is None:
            raise RuntimeError("call start(seed) first")
        lr = self.current_lr()
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        self.policy.eval()
        rollout, self.obs, finished = collect(self.env, self.policy, self.obs, self.config.rollout_steps)
        self.policy.train()
        self.transitions += rollout.num_steps
        means = self.update(rollout)
        stats = IterationStats(loss=means.pop("loss"), values={**means, "lr": float(lr)})
        if finished:
            stats.episodes = {k: torch.cat([f[k] for f in finished]) for k in finished[0]}
        return stats

    def advantages(self, rollout: Rollout) -> tuple[Tensor, Tensor]:
        """`(advantages, returns)` `[T, B, N]` of a rollout (`team_value`: of the team's mean reward)."""
        cfg = self.config
        rewards = rollout.rewards * cfg.reward_scale
        if self.team_value:
            rewards = rewards.mean(dim=-1, keepdim=True).expand_as(rewards)
        return gae(
            rewards,
            rollout.values,
            rollout.next_values,
            rollout.terminated,
            rollout.truncated,
            cfg.gamma,
            cfg.gae_lambda,
        )

    def update(self, rollout: Rollout) -> dict[str, float]:
        cfg = self.config
        advantages, returns = self.advantages(rollout)
        if cfg.normalize_advantages:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
        flat = {k: v.flatten(0, 1) for k, v in rollout.obs.items()}  # [T * B, ...]
        actions = rollout.actions.flatten(0, 1)
        old_log_probs = rollout.log_probs.flatten(0, 1)
        old_values = rollout.values.flatten(0, 1)
        advantages, returns = advantages.flatten(0, 1), returns.flatten(0, 1)
        total = actions.shape[0]
        policy_weight = 0.0 if self.transitions <= cfg.critic_warmup else 1.0
        params = [p for p in self.policy.parameters() if p.requires_grad]
        sums = dict.fromkeys(STAT_KEYS, 0.0)
        count = 0
        for _ in range(cfg.epochs):
            # The minibatch statistics stay tensors until the epoch ends: one conversion per epoch, not six
            # host syncs per minibatch; summed in the same order as floats.
            stats = []
            for index in torch.randperm(total, device=actions.device).split(cfg.minibatch_size):
                graph = self.env.graph_builder({k: v[index] for k, v in flat.items()})
                log_prob, entropy, value = self.policy.evaluate_actions(graph, actions[index])
                # Bounded so that exp cannot overflow (an inf ratio would turn the clipped branch's zero
                # gradient into NaN); the clip of the surrogate acts long before 20.
                log_ratio = (log_prob - old_log_probs[index]).clamp(-20.0, 20.0)
                ratio = log_ratio.exp()
                adv = advantages[index]
                policy_loss = -torch.min(ratio * adv, ratio.clamp(1 - cfg.clip, 1 + cfg.clip) * adv).mean()
                value_loss = (value - returns[index]).pow(2)
                if cfg.value_clip is not None:
                    clipped = old_values[index] + (value - old_values[index]).clamp(-cfg.value_clip, cfg.value_clip)
                    value_loss = torch.max(value_loss, (clipped - returns[index]).pow(2))
                value_loss = 0.5 * value_loss.mean()
                entropy_mean = entropy.mean()
                loss = policy_weight * (policy_loss - cfg.entropy_coef * entropy_mean) + cfg.value_coef * value_loss
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                if cfg.max_grad_norm > 0:
                    nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
                self.optimizer.step()
                self.updates += 1
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - log_ratio).mean()  # the k3 estimator, >= 0
                    clip_fraction = ((ratio - 1).abs() > cfg.clip).float().mean()
                    stats.append(torch.stack([loss, policy_loss, value_loss, entropy_mean, approx_kl, clip_fraction]))
            rows = torch.stack(stats).tolist()  # [minibatches, len(STAT_KEYS)]
            for row in rows:
                for key, val in zip(STAT_KEYS, row, strict=True):
                    sums[key] += val
            count += len(rows)
            kl = STAT_KEYS.index("approx_kl")
            if cfg.target_kl is not None and sum(row[kl] for row in rows) / len(rows) > cfg.target_kl:
                break
        return {k: v / max(count, 1) for k, v in sums.items()}

    def state_dict(self) -> dict[str, object]:
        """Weights, optimizer, counters (the learning rate is a function of `transitions`) and the
        observation the next rollout starts from (`obs`)."""
        state: dict[str, object] = {
            "policy": self.policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "counters": {"transitions": self.transitions, "updates": self.updates},
        }
        if self.obs is not None:
            state["obs"] = self.obs
        return state

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.policy.load_state_dict(state["policy"])  # type: ignore[arg-type]
        self.optimizer.load_state_dict(state["optimizer"])  # type: ignore[arg-type]
        counters = state["counters"]
        self.transitions = int(counters["transitions"])  # type: ignore[index]
        self.updates = int(counters["updates"])  # type: ignore[index]
        # A checkpoint without it (written before it was saved) needs `start` to act again.
        self.obs = tensors_to(state["obs"], self.env.device) if "obs" in state else None
