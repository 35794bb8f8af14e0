"""Action heads and value heads: per-robot features `[B, N, H]` -> a distribution over actions, or values.

Every action head maps robot features `[B, N, H]` to a `torch.distributions.Distribution`
whose batch shape is `[B, N]`: `log_prob(actions)` and `entropy()` are `[B, N]`, and
`head.mode(dist)` is the deterministic action (argmax, or the bounded mean).

- `DiscreteActions(n)` -> `CategoricalHead`: `Categorical` over n logits (`FewCategorical`, torch's
  `Categorical` normalized without torch's softmax kernels, which are slow over a few actions).
- `ContinuousActions(dim, low, high)` -> `GaussianHead`: `Independent(Normal)` with the mean
  bounded into the box by tanh and a state-independent learned log-std; with `squash: true`
  a `SquashedNormal` (a Gaussian pushed through tanh and scaled into the box, with the
  Jacobian-corrected log-prob).
- `MultiDiscreteActions(nvec)` -> `MultiCategoricalHead`: `MultiCategorical`, independent
  categoricals whose log-probs and entropies are summed.
- `EdgeChoiceActions(K)` -> `EdgeChoiceHead`: `Categorical` over each robot's candidate
  edges, padded to K with -inf.

Candidate edges (edge choice): `GraphBatch.candidate` is an optional `[E]` bool flag; the
candidates of a robot are the flagged edges whose target is the robot's node, in edge
order, and action k picks the k-th of them. `candidate_table` turns the flag into an
`[B, N, K]` table of edge ids (-1 where padded). `GraphBatch.blocked` (optional) marks candidates
that keep their slot but get probability 0 (a task's action mask).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torch.distributions import Categorical, Distribution, Independent, Normal, constraints
from torch.distributions.utils import lazy_property

from swarmgnn.core.config import Config, parse_config, setting
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.graph import GraphBatch
from swarmgnn.core.spaces import (
    ActionSpace,
    ContinuousActions,
    DiscreteActions,
    EdgeChoiceActions,
    MultiDiscreteActions,
)
from swarmgnn.models.few import log_softmax_few
from swarmgnn.models.mlp import ACTIVATION_NAMES, activation, make_mlp

_SCALAR = torch.Size()  # the default sample shape: one sample
MEANS = ("tanh", "linear")  # how a Gaussian head's mean is bounded


@dataclass
class HeadConfig(Config):
    """Options of an action head (and of the value heads).

    - `hidden`: widths of an MLP applied before the output layer (empty: the output layer only).
    - `activation`: of that MLP.
    - `log_std_init`: initial log standard deviation of the Gaussian heads (one per action dim).
    - `squash`: continuous actions from a tanh-squashed Gaussian instead of a Gaussian with a
      tanh-bounded mean.
    - `min_log_std`, `max_log_std`: clamp of the learned log-std.
    - `state_std`: the Gaussian heads output each dimension's log-std too, tanh-bounded into
      `[min_log_std, max_log_std]` (the policies of the CNN-vs-GNN task-allocation paper output
      mean and std per action dimension), instead of one learned log-std per dimension.
    - `mean`: the Gaussian's mean tanh-bounded into the action box (`tanh`), or the output layer's
      value as it is (`linear`; what reaches the env is clipped into the box, as gym-flock's
      policy is clipped by its env): a linear mean reaches the box's edge, where a saturating
      expert acts, without the vanishing gradient of tanh there.
    """

    hidden: tuple[int, ...] = setting((), "widths of the MLP before the output layer (empty: none)", ge=1)
    activation: str = setting("relu", "activation of that MLP", choices=ACTIVATION_NAMES)
    log_std_init: float = setting(-0.5, "initial log standard deviation of the Gaussian heads")
    squash: bool = setting(False, "tanh-squashed Gaussian instead of a Gaussian with a tanh-bounded mean")
    min_log_std: float = setting(-5.0, "lower clamp of the learned log-std")
    max_log_std: float = setting(2.0, "upper clamp of the learned log-std")
    state_std: bool = setting(False, "Gaussian heads output the log-std per state (tanh-bounded), not one learned")
    mean: str = setting("tanh", "Gaussian mean tanh-bounded into the box, or linear (clipped when sent)", choices=MEANS)

    def check(self, path: str) -> None:
        if self.squash and self.mean != "tanh":
            raise ConfigError(f"{path}.mean", "squash bounds the samples themselves; allowed with squash: tanh")
        if not self.min_log_std <= self.log_std_init <= self.max_log_std:
            raise ConfigError(f"{path}.log_std_init", "must lie in [min_log_std, max_log_std]")
        if self.state_std and not self.min_log_std < self.max_log_std:
            raise ConfigError(f"{path}.max_log_std", "must exceed min_log_std with state_std")


def head_config(options: dict | HeadConfig | None, prefix: str = "model.options.head") -> HeadConfig:
    """A checked `HeadConfig` from a mapping (or one already built)."""
    return parse_config(HeadConfig, options, prefix)


def _trunk(in_dim: int, config: HeadConfig) -> tuple[nn.Module, int]:
    """The optional MLP before an output layer, and its output width."""
    trunk = make_mlp(in_dim, config.hidden, activation(config.activation), last_activation=True)
    return trunk, (config.hidden[-1] if config.hidden else in_dim)


class SquashedNormal(Distribution):
    """`a = low + (high - low) * (tanh(u) + 1) / 2` with `u ~ Normal(loc, scale)`, independent per dim.

    Batch shape `loc.shape[:-1]`, event shape `[dim]`. `log_prob` is the change of variables
    `log N(u) - sum_d log|da_d/du_d|` with `da/du = (high - low) / 2 * (1 - tanh(u)^2)`.
    `entropy()` has no closed form; it is estimated from one reparameterized sample as
    `H(u) + sum_d log|da_d/du_d|` (unbiased for `H(a) = H(u) + E[log|da/du|]`, and
    differentiable in `loc` and `scale`).
    """

    arg_constraints = {"loc": constraints.real, "scale": constraints.positive}
    has_rsample = True

    def __init__(self, loc: Tensor, scale: Tensor, low: float, high: float, validate_args: bool | None = None) -> None:
        self.base = Normal(loc, scale)
        self.low, self.high = low, high
        self.half_range = (high - low) / 2.0
        super().__init__(loc.shape[:-1], loc.shape[-1:], validate_args=validate_args)

    @property
    def loc(self) -> Tensor:
        return self.base.loc

    @property
    def scale(self) -> Tensor:
        return self.base.scale

    def _squash(self, u: Tensor) -> Tensor:
        return self.low + self.half_range * (torch.tanh(u) + 1.0)

    def _log_abs_det(self, u: Tensor) -> Tensor:
        # log(1 - tanh(u)^2) = 2 * (log 2 - u - softplus(-2u)), stable for large |u|.
        log_dtanh = 2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))
        return (math.log(self.half_range) + log_dtanh).sum(-1)

    def rsample(self, sample_shape: torch.Size = _SCALAR) -> Tensor:
        return self._squash(self.base.rsample(sample_shape))

    def sample(self, sample_shape: torch.Size = _SCALAR) -> Tensor:
        with torch.no_grad():
            return self.rsample(sample_shape)

    def log_prob(self, value: Tensor) -> Tensor:
        # Invert the squash; actions on the box's edge are pulled in by 1e-6 so atanh stays finite.
        y = ((value - self.low) / self.half_range - 1.0).clamp(-1.0 + 1e-6, 1.0 - 1e-6)
        u = torch.atanh(y)
        return self.base.log_prob(u).sum(-1) - self._log_abs_det(u)

    def entropy(self) -> Tensor:
        u = self.base.rsample()
        return self.base.entropy().sum(-1) + self._log_abs_det(u)

    @property
    def mode(self) -> Tensor:
        return self._squash(self.base.loc)

    @property
    def mean(self) -> Tensor:  # the mean of the squashed variable has no closed form; the mode stands in
        return self.mode


class FewCategorical(Categorical):
    """torch's `Categorical` over logits `[..., n]` for a few actions n, normalized by
    `models.few.log_softmax_few` and with `probs = exp(logits)` (torch's softmax kernels are slow
    over a few actions, and PPO's update normalizes one per minibatch). The same values to float
    rounding; sampling, log_prob, entropy and mode are torch's. The arguments are not validated
    (an action out of range fails in log_prob's gather)."""

    def __init__(self, logits: Tensor) -> None:
        self.logits = log_softmax_few(logits)
        self._param = self.logits
        self._num_events = logits.shape[-1]
        Distribution.__init__(self, logits.shape[:-1], validate_args=False)

    @lazy_property
    def probs(self) -> Tensor:
        return self.logits.exp()


class MultiCategorical(Distribution):
    """Independent categoricals, one per component: batch shape `[B, N]`, event shape `[C]`.

    `logits` is a list of C tensors `[B, N, nvec[c]]`; `log_prob(a [B, N, C])` and `entropy()`
    sum over the components.
    """

    arg_constraints: dict = {}

    def __init__(self, logits: list[Tensor], validate_args: bool | None = None) -> None:
        self.parts = [FewCategorical(chunk) for chunk in logits]
        super().__init__(logits[0].shape[:-1], torch.Size([len(logits)]), validate_args=validate_args)

    def sample(self, sample_shape: torch.Size = _SCALAR) -> Tensor:
        return torch.stack([part.sample(sample_shape) for part in self.parts], dim=-1)

    def log_prob(self, value: Tensor) -> Tensor:
        return torch.stack([part.log_prob(value[..., c]) for c, part in enumerate(self.parts)], dim=-1).sum(-1)

    def entropy(self) -> Tensor:
        return torch.stack([part.entropy() for part in self.parts], dim=-1).sum(-1)

    @property
    def mode(self) -> Tensor:
        return torch.stack([part.logits.argmax(dim=-1) for part in self.parts], dim=-1)


class ActionHead(nn.Module):
    """Base of the action heads: `forward(h [B, N, H], graph, node_h [V, H]) -> Distribution [B, N]`.

    `graph` and `node_h` (the backbone's node outputs, exact at least at `read_nodes(graph)`) are
    needed only by heads with `needs_graph` (edge choice); the others use `h` alone.
    """

    needs_graph = False

    def read_nodes(self, graph: GraphBatch) -> Tensor:
        """`[M]` ids of the nodes whose backbone outputs this head reads: the robots' here."""
        return graph.agent_index.reshape(-1)

    def mode(self, dist: Distribution) -> Tensor:
        """The deterministic action of `dist`."""
        return dist.mode


class CategoricalHead(ActionHead):
    """`DiscreteActions(n)`: logits `[B, N, n]` -> `Categorical`; mode = argmax."""

    def __init__(self, space: DiscreteActions, in_dim: int, config: HeadConfig) -> None:
        super().__init__()
        self.trunk, width = _trunk(in_dim, config)
        self.out = nn.Linear(width, space.n)

    def forward(self, h: Tensor, graph: GraphBatch | None = None, node_h: Tensor | None = None) -> Distribution:
        return FewCategorical(self.out(self.trunk(h)))

    def mode(self, dist: Distribution) -> Tensor:
        return dist.logits.argmax(dim=-1)


class GaussianHead(ActionHead):
    """`ContinuousActions(dim, low, high)`: a Gaussian per robot with a learned, state-independent
    log-std, or (`state_std`) a log-std output per robot `min + (max - min) * (tanh(s) + 1) / 2`,
    its output starting at `log_std_init` (the output layer's bias).

    Without `squash`: mean `low + (high - low) * (tanh(z) + 1) / 2` (inside the box; with `mean:
    linear`, z itself), samples from `Independent(Normal(mean, std), 1)` may leave the box (the
    rollout clips what it sends to the env, the log-prob is of the unclipped sample); mode = the
    mean. With `squash`: a
    `SquashedNormal`, samples always inside the box; mode = the squashed mean.
    """

    def __init__(self, space: ContinuousActions, in_dim: int, config: HeadConfig) -> None:
        super().__init__()
        self.low, self.high, self.squash = float(space.low), float(space.high), config.squash
        self.min_log_std, self.max_log_std = config.min_log_std, config.max_log_std
        self.trunk, width = _trunk(in_dim, config)
        self.dim, self.state_std, self.linear_mean = space.dim, config.state_std, config.mean == "linear"
        if config.state_std:
            self.out = nn.Linear(width, 2 * space.dim)
            with torch.no_grad():  # tanh(s) at the bias gives log_std_init
                fraction = (config.log_std_init - config.min_log_std) / (config.max_log_std - config.min_log_std)
                self.out.bias[space.dim :] = math.atanh(min(max(2 * fraction - 1, -0.999), 0.999))
        else:
            self.out = nn.Linear(width, space.dim)
            self.log_std = nn.Parameter(torch.full((space.dim,), float(config.log_std_init)))

    def forward(self, h: Tensor, graph: GraphBatch | None = None, node_h: Tensor | None = None) -> Distribution:
        out = self.out(self.trunk(h))
        if self.state_std:
            z, s = out[..., : self.dim], out[..., self.dim :]
            span = self.max_log_std - self.min_log_std
            std = (self.min_log_std + span * (torch.tanh(s) + 1.0) / 2.0).exp()
        else:
            z = out
            std = self.log_std.clamp(self.min_log_std, self.max_log_std).exp().expand_as(z)
        if self.squash:
            return SquashedNormal(z, std, self.low, self.high)
        mean = z if self.linear_mean else self.low + (self.high - self.low) * (torch.tanh(z) + 1.0) / 2.0
        return Independent(Normal(mean, std), 1)

    def mode(self, dist: Distribution) -> Tensor:
        return dist.mode if self.squash else dist.mean


class MultiCategoricalHead(ActionHead):
    """`MultiDiscreteActions(nvec)`: `sum(nvec)` logits split per component -> `MultiCategorical`."""

    def __init__(self, space: MultiDiscreteActions, in_dim: int, config: HeadConfig) -> None:
        super().__init__()
        self.nvec = tuple(int(n) for n in space.nvec)
        self.trunk, width = _trunk(in_dim, config)
        self.out = nn.Linear(width, sum(self.nvec))

    def forward(self, h: Tensor, graph: GraphBatch | None = None, node_h: Tensor | None = None) -> Distribution:
        return MultiCategorical(list(self.out(self.trunk(h)).split(self.nvec, dim=-1)))


def candidate_table(graph: GraphBatch, max_candidates: int, grow: bool = False) -> Tensor:
    """`[B, N, K]` edge ids of each robot's candidate edges in edge order, -1 where padded.

    A candidate is an edge with `graph.candidate` set whose target is a robot node. K is
    `max_candidates`; with `grow`, the largest count in the graph where that is more (a policy
    run on a larger team than it was built for), else a robot with more than `max_candidates`
    raises ValueError (nothing is dropped silently).
    """
    if graph.candidate is None:
        raise ValueError("edge-choice actions need GraphBatch.candidate (an [E] bool flag of candidate edges)")
    b, n = graph.agent_index.shape
    device = graph.edge_index.device
    slot_of_node = torch.full((graph.num_nodes,), -1, dtype=torch.long, device=device)
    slot_of_node[graph.agent_index.reshape(-1)] = torch.arange(b * n, device=device)
    edge_ids = graph.candidate.nonzero().flatten()
    slot = slot_of_node[graph.edge_index[1, edge_ids]]
    edge_ids, slot = edge_ids[slot >= 0], slot[slot >= 0]
    # Rank of each candidate among its robot's: sort by robot (stable keeps edge order).
    slot, order = torch.sort(slot, stable=True)
    edge_ids = edge_ids[order]
    counts = torch.bincount(slot, minlength=b * n)
    most = int(counts.max()) if counts.numel() else 0
    if grow:
        max_candidates = max(max_candidates, most)
    elif most > max_candidates:
        raise ValueError(f"a robot has {int(counts.max())} candidate edges, more than max_candidates={max_candidates}")
    first = torch.cumsum(counts, 0) - counts
    rank = torch.arange(slot.numel(), device=device) - first[slot]
    table = torch.full((b * n, max_candidates), -1, dtype=torch.long, device=device)
    table[slot, rank] = edge_ids
    return table.view(b, n, max_candidates)


class EdgeChoiceHead(ActionHead):
    """`EdgeChoiceActions(K)`: a score per candidate edge, softmax over each robot's candidates.

    Score of edge (s -> t): `MLP([node_h[s], node_h[t], edge_attr])`; logits `[B, N, K]` hold the
    scores in candidate order and -inf in the padding and at blocked candidates. K is the action
    space's `max_candidates`, or more where the graph's robots have more (the same weights on a
    larger team). A robot without candidates, or with all of them blocked, gets one dummy choice
    (logit 0 in slot 0): its action is 0, with log-prob 0 and entropy 0.
    """

    needs_graph = True

    def __init__(self, space: EdgeChoiceActions, in_dim: int, config: HeadConfig, edge_dim: int = 0) -> None:
        super().__init__()
        self.max_candidates = int(space.max_candidates)
        self.edge_dim = edge_dim
        self.trunk, width = _trunk(2 * in_dim + edge_dim, config)
        self.out = nn.Linear(width, 1)

    def read_nodes(self, graph: GraphBatch) -> Tensor:
        """The robots and both ends of every candidate edge."""
        if graph.candidate is None:
            return super().read_nodes(graph)
        ends = graph.edge_index[:, graph.candidate].reshape(-1)
        return torch.cat([graph.agent_index.reshape(-1), ends])

    def forward(self, h: Tensor, graph: GraphBatch | None = None, node_h: Tensor | None = None) -> Distribution:
        if graph is None or node_h is None:
            raise ValueError("EdgeChoiceHead needs the graph and the node embeddings")
        table = candidate_table(graph, self.max_candidates, grow=True)
        width = table.shape[-1]
        valid = table >= 0
        ids = table.clamp_min(0)
        if graph.blocked is not None:
            valid = valid & ~graph.blocked[ids]
        src, dst = graph.edge_index[0, ids], graph.edge_index[1, ids]
        parts = [node_h[src], node_h[dst]]
        if self.edge_dim:
            parts.append(graph.edge_attr[ids])
        scores = self.out(self.trunk(torch.cat(parts, dim=-1))).squeeze(-1)
        empty = ~valid.any(dim=-1, keepdim=True)
        valid = valid | (empty & (torch.arange(width, device=ids.device) == 0))
        scores = torch.where(empty, torch.zeros_like(scores), scores)
        return FewCategorical(scores.masked_fill(~valid, float("-inf")))

    def mode(self, dist: Distribution) -> Tensor:
        return dist.logits.argmax(dim=-1)


def build_head(
    action_space: ActionSpace, in_dim: int, options: dict | HeadConfig | None, edge_dim: int = 0
) -> ActionHead:
    """The action head for `action_space` over features of width `in_dim` (`edge_dim`: edge choice only)."""
    config = head_config(options)
    if isinstance(action_space, DiscreteActions):
        return CategoricalHead(action_space, in_dim, config)
    if isinstance(action_space, ContinuousActions):
        if not action_space.high > action_space.low:
            raise ConfigError("action_space", f"needs high > low, got [{action_space.low}, {action_space.high}]")
        return GaussianHead(action_space, in_dim, config)
    if isinstance(action_space, MultiDiscreteActions):
        if not action_space.nvec or min(action_space.nvec) < 1:
            raise ConfigError("action_space", f"needs nvec of counts >= 1, got {action_space.nvec}")
        return MultiCategoricalHead(action_space, in_dim, config)
    if isinstance(action_space, EdgeChoiceActions):
        return EdgeChoiceHead(action_space, in_dim, config, edge_dim=edge_dim)
    raise ConfigError("action_space", f"no head for {type(action_space).__name__}")


class ValueHead(nn.Module):
    """Per-robot values: `[B, N, H] -> [B, N]`."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...] = (64,), act: str = "tanh") -> None:
        super().__init__()
        self.trunk = make_mlp(in_dim, hidden, activation(act), last_activation=True)
        self.out = nn.Linear(hidden[-1] if hidden else in_dim, 1)

    def forward(self, h: Tensor) -> Tensor:
        return self.out(self.trunk(h)).squeeze(-1)


class TeamContextValueHead(nn.Module):
    """Centralized per-robot values from an agent-specific global state: each robot's embedding
    next to the team's mean-pooled embedding, `[B, N, H] -> [B, N, 2H] -> [B, N]`."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...] = (64,), act: str = "tanh") -> None:
        super().__init__()
        self.in_dim = in_dim
        self.value = ValueHead(2 * in_dim, hidden, act)

    def forward(self, h: Tensor) -> Tensor:
        # The first layer's `W [h_i, mean_j h_j] + b` as `W_a h_i + mean_j (W_b h_j) + b`: one matmul of h by
        # [W_a; W_b] and a mean of its second half, without the [B, N, 2H] input (same function, other rounding).
        trunk, out = self.value.trunk, self.value.out
        first = trunk[0] if len(trunk) else out
        w, width = first.weight, first.weight.shape[0]
        u = nn.functional.linear(h, torch.cat([w[:, : self.in_dim], w[:, self.in_dim :]]))  # [B, N, 2 * width]
        z = u[..., :width] + u[..., width:].mean(dim=1, keepdim=True) + first.bias
        if not len(trunk):
            return z.squeeze(-1)
        return out(trunk[1:](z)).squeeze(-1)


class PooledValueHead(nn.Module):
    """Team value: mean-pool the robots' embeddings `[B, N, H] -> [B, H]`, then an MLP -> `[B]`."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...] = (64,), act: str = "tanh") -> None:
        super().__init__()
        self.value = ValueHead(in_dim, hidden, act)

    def forward(self, h: Tensor) -> Tensor:
        return self.value(h.mean(dim=1))
