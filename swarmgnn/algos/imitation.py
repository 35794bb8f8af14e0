"""Imitation learners over graph policies: behaviour cloning (`bc`) and DAgger (`dagger`).

Both train a policy with `distribution(graph) -> Distribution` (batch shape `[B, N]`) and
`act(graph, deterministic) -> actions` (e.g. `swarmgnn.models.actor_critic.ActorCritic`) to
reproduce an expert's actions. The loss (`imitation_loss`) is the negative log-probability of
the expert's action for discrete, multi-discrete and edge-choice actions, and the mean squared
error between the policy's deterministic action and the expert's for continuous actions.

Counting follows DQN: `transitions` counts environment transitions (one batched step of B
environments = B); `expert_labels` counts the expert-labelled states the learner has been
given (a BC dataset's rows, or the states DAgger labelled).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.distributions import Distribution

from swarmgnn.algos.dataset import ExpertDataset, LabelBuffer, TeamSizeBuffers, record_expert
from swarmgnn.algos.optim import MAX_COUNT, OPTIMIZER_NAMES, make_optimizer
from swarmgnn.core.components import LearnerConfig
from swarmgnn.core.config import parse_config, setting
from swarmgnn.core.env import Expert, Observation, RespondingExpert, StepResult, TeamEnv
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.learner import IterationStats, Learner, tensors_to
from swarmgnn.core.seeding import generator_state_of, set_generator_state_of
from swarmgnn.core.spaces import ActionSpace, ContinuousActions

MIXTURES = ("env", "robot")
LEARNER_ACTIONS = ("mode", "sample")


class GraphPolicy(Protocol):
    """What the imitation learners train (an `nn.Module`)."""

    def distribution(self, graph: GraphBatch) -> Distribution: ...

    def act(self, graph: GraphBatch, deterministic: bool = False) -> Tensor: ...


def imitation_loss(
    policy: GraphPolicy, graph: GraphBatch, expert_actions: Tensor, action_space: ActionSpace
) -> tuple[Tensor, dict[str, float]]:
    """Loss of `policy` against `expert_actions` (`[M, N]` or `[M, N, A]`) on `graph` (M graphs).

    Returns the scalar loss and diagnostics: `accuracy` (share of robots whose deterministic
    action equals the expert's; not for continuous actions) or `mse`. An expert action that the
    policy's action mask rules out (log-probability -inf: an edge choice `GraphBatch.blocked`) is
    left out of the loss and counted in `blocked_labels` (their share of the robots).
    """
    if isinstance(action_space, ContinuousActions):
        predicted = policy.act(graph, deterministic=True)
        loss = F.mse_loss(predicted, expert_actions.to(predicted.dtype))
        return loss, {"mse": float(loss.detach())}
    dist = policy.distribution(graph)
    log_prob = dist.log_prob(expert_actions)
    extra: dict[str, float] = {}
    if graph.blocked is not None:
        possible = log_prob > -math.inf
        log_prob = log_prob[possible]
        extra["blocked_labels"] = 1.0 - float(possible.float().mean())
    loss = -log_prob.mean() if log_prob.numel() else log_prob.sum()
    with torch.no_grad():
        predicted = dist.mode  # the argmax for the categorical distributions (no second forward pass)
        same = predicted == expert_actions
        if same.dim() > 2:  # multi-discrete: every component right
            same = same.all(dim=-1)
        accuracy = float(same.float().mean())
    return loss, {"accuracy": accuracy, **extra}


def beta_schedule(rounds: int, start: float, decay: float, floor: float) -> float:
    """DAgger's expert probability after `rounds` finished rounds: `max(floor, start * decay ** rounds)`."""
    return max(floor, start * decay**rounds)


class _Imitation(Learner):
    """What BC and DAgger share: the optimizer, gradient steps on a label buffer (a `LabelBuffer`, or
    BC's `TeamSizeBuffers`), acting, counters."""

    log_keys: tuple[str, ...] = ("expert_labels", "accuracy", "mse", "beta")  # logged by the training loop

    def __init__(
        self,
        env: TeamEnv,
        policy: nn.Module,
        config: BCConfig | DAggerConfig,
        buffer: LabelBuffer | TeamSizeBuffers,
    ) -> None:
        self.env = env
        self.policy = policy
        self.config = config
        self.optimizer = make_optimizer(config.optimizer, policy.parameters(), config.lr)
        self.buffer = buffer
        self.generator = torch.Generator()
        self.transitions = 0
        self.updates = 0
        self.expert_labels = 0
        self.obs: Observation | None = None

    @property
    def policy_net(self) -> nn.Module:
        return self.policy

    def start(self, seed: int) -> None:
        self.generator.manual_seed(seed)
        self.obs = self.env.reset(seed=seed)

    @torch.no_grad()
    def policy_actions(self, obs: Observation) -> Tensor:
        """The learner's own actions `[B, N, ...]` (mode or sample), clipped to the box if continuous."""
        actions = self.policy.act(self.env.graph_builder(obs), deterministic=self.config.learner_action == "mode")
        space = self.env.action_space
        if isinstance(space, ContinuousActions):
            actions = actions.clamp(space.low, space.high)
        return actions

    def train_steps(self, steps: int) -> dict[str, float]:
        """`steps` Adam steps on minibatches of the buffer; mean loss and diagnostics."""
        totals: dict[str, float] = {}
        for _ in range(steps):
            obs, actions = self.buffer.sample(self.config.batch_size, self.generator)
            loss, extra = imitation_loss(self.policy, self.env.graph_builder(obs), actions, self.env.action_space)
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(self.policy.parameters(), self.config.grad_clip)
            self.optimizer.step()
            self.updates += 1
            for key, value in {"loss": float(loss.detach()), **extra}.items():
                totals[key] = totals.get(key, 0.0) + value
        return {key: value / steps for key, value in totals.items()} if steps else {}

    def _stats(self, result: StepResult, trained: dict[str, float], **values: float) -> IterationStats:
        """An iteration's stats: the mean loss and diagnostics of its gradient steps (`trained`, as
        `train_steps` returns them; empty when it took none), `values`, the expert labels so far,
        and the episodes that ended with `result`'s step."""
        diagnostics = dict(trained)
        loss = diagnostics.pop("loss", None)
        done = result.done
        episodes = {k: v[done] for k, v in result.info.items() if k != "team_reward"} if bool(done.any()) else None
        values = {**values, **diagnostics, "expert_labels": float(self.expert_labels)}
        return IterationStats(episodes=episodes, loss=loss, values=values)

    def _common_state(self) -> dict[str, object]:
        """Weights, optimizer, label buffer, the minibatch (and mixture) generator, counters, the
        observation to act on next (`obs`) and the expert's generator where it has one."""
        state: dict[str, object] = {
            "policy": self.policy.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "buffer": self.buffer.state_dict(),
            "generator": self.generator.get_state(),
            "counters": {"transitions": self.transitions, "updates": self.updates, "expert_labels": self.expert_labels},
        }
        if self.obs is not None:
            state["obs"] = self.obs
        if (expert_generator := generator_state_of(getattr(self, "expert", None))) is not None:
            state["expert_generator"] = expert_generator
        return state

    def _load_common(self, state: dict[str, object]) -> None:
        self.policy.load_state_dict(state["policy"])  # type: ignore[arg-type]
        self.optimizer.load_state_dict(state["optimizer"])  # type: ignore[arg-type]
        self.buffer.load_state_dict(state["buffer"])  # type: ignore[arg-type]
        self.generator.set_state(state["generator"])  # type: ignore[arg-type]
        counters = state["counters"]
        self.transitions = int(counters["transitions"])  # type: ignore[index]
        self.updates = int(counters["updates"])  # type: ignore[index]
        self.expert_labels = int(counters["expert_labels"])  # type: ignore[index]
        # A checkpoint without it (written before it was saved) needs `start` to act again.
        self.obs = tensors_to(state["obs"], self.env.device) if "obs" in state else None
        set_generator_state_of(getattr(self, "expert", None), state.get("expert_generator"))  # type: ignore[arg-type]


# --- behaviour cloning -------------------------------------------------------------------


@dataclass
class BCConfig(LearnerConfig):
    """Behaviour-cloning settings.

    - `dataset`: a file written by `swarmgnn record-expert`, or a list of them, which may hold
      other team sizes than the task's (each gradient step draws its minibatch from one size:
      `TeamSizeBuffers`); when null, `record_transitions` states are recorded at `start` from the
      expert named by `expert` (the wiring builds it). The task's own size acts and validates.
    - Each `iterate()` runs `updates_per_step` gradient steps on minibatches of `batch_size`
      dataset rows, then one batched env step of the policy's own actions (`learner_action`:
      its mode or a sample), so training logs the cloned policy's episode returns.
    """

    name: ClassVar[str] = "bc"
    description: ClassVar[str] = "behaviour cloning from a recorded expert dataset (NLL / MSE)"
    expert_fields: ClassVar[tuple[str, ...]] = ("expert",)

    dataset: str | tuple[str, ...] | None = setting(
        None, "dataset file(s) from `swarmgnn record-expert`, any team sizes (null: record one from expert)"
    )
    expert: str | None = setting(None, "expert that records the dataset at start when no file is given")
    record_transitions: int = setting(10_000, "states to record when no file is given", ge=1, le=MAX_COUNT)
    batch_size: int = setting(256, "dataset rows per gradient step", ge=1, le=MAX_COUNT)
    lr: float = setting(1e-3, "learning rate", gt=0)
    optimizer: str = setting("adam", "optimizer", choices=OPTIMIZER_NAMES)
    grad_clip: float = setting(10.0, "gradient norm clip", gt=0)
    updates_per_step: int = setting(4, "gradient steps per batched env step", ge=0, le=10_000)
    learner_action: str = setting(
        "mode", "the policy's action when it acts: its mode or a sample", choices=LEARNER_ACTIONS
    )

    def check(self, path: str) -> None:
        if self.dataset is None and self.expert is None:
            raise ConfigError(f"{path}.dataset", "give a dataset file, or an expert to record one with (expert)")

    def build(self, env: TeamEnv, net: nn.Module, expert: Expert | None = None) -> BC:
        return BC(env, net, self, expert)


class BC(_Imitation):
    """Behaviour cloning from a dataset of expert-labelled states.

    Args:
        env: the task (its graph builder rebuilds graphs from stored observations; its steps
            monitor the policy).
        policy: a `GraphPolicy` module.
        expert: needed only when no dataset file is given (the dataset is recorded at `start`).
        dataset: an `ExpertDataset`, or a list of them, to use instead of the config's files (e.g.
            from tests).
    """

    def __init__(
        self,
        env: TeamEnv,
        policy: nn.Module,
        config: BCConfig,
        expert: Expert | None = None,
        dataset: ExpertDataset | list[ExpertDataset] | None = None,
    ) -> None:
        if dataset is None:  # a dataset object stands in for the file or the expert
            config = parse_config(BCConfig, config, "learner.options")
        datasets = [dataset] if isinstance(dataset, ExpertDataset) else dataset
        if datasets is None and config.dataset is not None:
            files = [config.dataset] if isinstance(config.dataset, str) else list(config.dataset)
            if not files:
                raise ConfigError("learner.options.dataset", "an empty list: give one file or more, or null")
            datasets = [ExpertDataset.load(f, field="learner.options.dataset") for f in files]
        if datasets is None and expert is None:
            raise ConfigError("learner.options.expert", "no dataset and no expert object was given to BC")
        self.expert = expert
        super().__init__(env, policy, config, buffer=TeamSizeBuffers(env.device))
        if datasets is not None:
            self._fill(datasets)

    def _fill(self, datasets: list[ExpertDataset]) -> None:
        probe = self.env.reset(seed=0)
        for dataset in datasets:
            self._check(dataset, probe)
        self.buffer.fill(datasets)
        self.expert_labels = len(self.buffer)

    def _check(self, dataset: ExpertDataset, probe: Observation) -> None:
        """`dataset`'s observations are the task's, but for the team size: axis 1 of a key whose
        axis 1 is the robots' in the task's observation may hold the dataset's team size."""
        if len(dataset) == 0:
            raise ConfigError("learner.options.dataset", "the dataset is empty")
        n_task, n_data = self.env.n_agents, int(dataset.actions.shape[1])

        def expected(shape: torch.Size) -> tuple[int, ...]:
            if len(shape) > 1 and shape[1] == n_task:
                return (n_data, *shape[2:])
            return tuple(shape[1:])

        shapes = {k: tuple(v.shape[1:]) for k, v in dataset.obs.items()}
        if set(shapes) != set(probe) or any(shapes[k] != expected(probe[k].shape) for k in probe):
            wanted = {k: expected(v.shape) for k, v in probe.items()}
            raise ConfigError(
                "learner.options.dataset", f"observations {shapes} of {n_data} robots do not match the task's {wanted}"
            )

    def start(self, seed: int) -> None:
        if len(self.buffer) == 0:  # not from a file, not resumed: record now
            assert self.expert is not None
            self._fill([record_expert(self.env, self.expert, self.config.record_transitions, seed)])
        super().start(seed)

    def iterate(self) -> IterationStats:
        """`updates_per_step` gradient steps, then one batched env step of the policy's own actions."""
        if self.obs is None:
            raise RuntimeError("call start(seed) first")
        trained = self.train_steps(self.config.updates_per_step)
        result = self.env.step(self.policy_actions(self.obs))
        self.obs = result.obs
        self.transitions += self.env.num_envs
        return self._stats(result, trained)

    def state_dict(self) -> dict[str, object]:
        return self._common_state()

    def load_state_dict(self, state: dict[str, object]) -> None:
        self._load_common(state)


# --- DAgger --------------------------------------------------------------------------------


@dataclass
class DAggerConfig(LearnerConfig):
    """DAgger settings (CoRL'19 values where it gives them).

    - Mixture policy: at every step, each environment (`mixture: env`) or each robot
      (`mixture: robot`) takes the expert's action with probability beta, else the learner's
      (`learner_action`: its mode or a sample).
    - beta = `max(beta_min, beta_start * beta_decay ** rounds)`: 1 -> 0.5 by x0.993 per round
      in the paper (`beta_decay: 0.993`, `beta_min: 0.5`).
    - Every visited state is labelled with the expert's action and aggregated into a FIFO
      buffer of `buffer_size` single-environment states (10k in the paper). An expert that
      answers the team (`RespondingExpert`) labels each robot with its best action against the
      learner's own actions in that state (the same actions the mixture's learner plays).
    - A round is `round_steps` batched env steps (0: one episode, `max_steps` steps, of all B
      environments); after each, `updates_per_round` gradient steps on minibatches of
      `batch_size` (200 Adam steps of batch 20 at lr 5e-5 in the paper).
    - `expert`: the expert's registered name (the wiring builds the object).
    """

    name: ClassVar[str] = "dagger"
    description: ClassVar[str] = "DAgger: beta-mixture rollouts labelled by the expert, FIFO aggregation"
    expert_fields: ClassVar[tuple[str, ...]] = ("expert",)
    needs_expert: ClassVar[bool] = True

    expert: str | None = setting(None, "the expert that labels every visited state (required)")
    beta_start: float = setting(1.0, "expert probability of the first round", ge=0, le=1)
    beta_decay: float = setting(0.993, "beta factor per round", ge=0, le=1)
    beta_min: float = setting(0.5, "floor of beta", ge=0, le=1)
    mixture: str = setting("env", "who draws expert-or-learner: each environment or each robot", choices=MIXTURES)
    learner_action: str = setting("mode", "the learner's action: its mode or a sample", choices=LEARNER_ACTIONS)
    buffer_size: int = setting(10_000, "FIFO capacity, in single-environment states", ge=1, le=MAX_COUNT)
    round_steps: int = setting(0, "batched env steps per round (0: one episode)", ge=0)
    updates_per_round: int = setting(200, "gradient steps after each round", ge=0, le=1_000_000)
    batch_size: int = setting(256, "states per gradient step", ge=1, le=MAX_COUNT)
    lr: float = setting(5e-5, "learning rate", gt=0)
    optimizer: str = setting("adam", "optimizer", choices=OPTIMIZER_NAMES)
    grad_clip: float = setting(10.0, "gradient norm clip", gt=0)

    def check(self, path: str) -> None:
        if self.beta_min > self.beta_start:
            raise ConfigError(f"{path}.beta_min", f"must be <= beta_start ({self.beta_start}), got {self.beta_min}")

    def build(self, env: TeamEnv, net: nn.Module, expert: Expert | None = None) -> DAgger:
        return DAgger(env, net, self, expert)


class DAgger(_Imitation):
    """DAgger: roll out a beta-mixture of expert and learner, label every state with the expert.

    `iterate()` is one batched env step (B transitions, B expert labels); the step that ends a
    round also runs the round's gradient steps and decays beta. Episode statistics are those of
    the mixture policy that acted (use validation for the learner alone).

    Args:
        expert: object with `act(state) -> actions` (required).
    """

    def __init__(self, env: TeamEnv, policy: nn.Module, config: DAggerConfig, expert: Expert | None = None) -> None:
        config = parse_config(DAggerConfig, config, "learner.options")
        if expert is None:
            raise ConfigError("learner.options.expert", "DAgger needs an expert object (name one in learner.expert)")
        super().__init__(env, policy, config, buffer=LabelBuffer(config.buffer_size, env.device))
        self.expert = expert
        self.rounds = 0
        self.round_step = 0
        self.round_length = config.round_steps or env.max_steps

    @property
    def beta(self) -> float:
        cfg = self.config
        return beta_schedule(self.rounds, cfg.beta_start, cfg.beta_decay, cfg.beta_min)

    def mixture_actions(
        self, obs: Observation, expert_actions: Tensor, beta: float, learner: Tensor | None = None
    ) -> Tensor:
        """The expert's action with probability beta per environment or per robot, else the learner's
        (`learner`, or the policy's actions on `obs`)."""
        b, n = expert_actions.shape[:2]
        shape = (b, 1) if self.config.mixture == "env" else (b, n)
        use_expert = (torch.rand(shape, generator=self.generator) < beta).to(expert_actions.device).expand(b, n)
        if beta >= 1.0:
            return expert_actions
        if learner is None:
            learner = self.policy_actions(obs)
        while use_expert.dim() < expert_actions.dim():
            use_expert = use_expert.unsqueeze(-1)
        return torch.where(use_expert, expert_actions, learner.to(expert_actions.dtype))

    def iterate(self) -> IterationStats:
        """One batched step of the beta-mixture, its states labelled; at a round's end, the round's
        gradient steps. Its stats hold the beta it acted with."""
        if self.obs is None:
            raise RuntimeError("call start(seed) first")
        beta = self.beta
        learner = None
        with torch.no_grad():
            if isinstance(self.expert, RespondingExpert):  # labels that answer the learner's own team
                learner = self.policy_actions(self.obs)
                labels = self.expert.respond(self.env.state(), learner)
            else:
                labels = self.expert.act(self.env.state())
        actions = self.mixture_actions(self.obs, labels, beta, learner)
        self.buffer.add(self.obs, labels)
        self.expert_labels += self.env.num_envs
        result = self.env.step(actions)
        self.obs = result.obs
        self.transitions += self.env.num_envs
        self.round_step += 1

        trained: dict[str, float] = {}
        if self.round_step >= self.round_length:
            trained = self.train_steps(self.config.updates_per_round)
            self.rounds += 1
            self.round_step = 0
        return self._stats(result, trained, beta=beta)

    def state_dict(self) -> dict[str, object]:
        return {**self._common_state(), "rounds": self.rounds, "round_step": self.round_step}

    def load_state_dict(self, state: dict[str, object]) -> None:
        self._load_common(state)
        self.rounds = int(state["rounds"])  # type: ignore[arg-type]
        self.round_step = int(state["round_step"])  # type: ignore[arg-type]
