"""Communication baselines of the data-distribution task (the original's three), batched.

Each maps the task's state (`pos [B, N, 2]`, `step [B]`, `power_levels [L]`) to candidate slots
`[B, N]` (`envs/data_distribution/slots.py`: slot 0 is silence). All of them transmit at the
highest power level.

- `RoundRobinExpert`: at step t, robot `t mod (N - 1)` (skipping the robot nearest the origin)
  exchanges with the robot nearest the origin; the others are silent (two-way protocol).
- `MSTExpert`: each robot exchanges with its parent in the minimum spanning tree of the distances
  with probability p (two-way). The tree is rooted where the original's leaf peeling ends: leaves
  are removed in rounds, each taking the neighbour left as its parent; the root stays silent (the
  original's root addresses robot N - 1 through a -1 index: a quirk not kept).
- `RandomFloodingExpert`: each robot pushes to a uniformly random robot (itself: silence) with
  probability p (the original runs it on the push protocol).
- `SchedulerExpert` (not one of the original's): a centralized scheduler that sees every buffer and
  the radio. Each step it picks, greedily by the age of information they remove, a set of two-way
  exchanges that all pass the SINR test in both phases. An upper reference, and an expert to imitate.
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace
from swarmgnn.envs.data_distribution.buffers import TIMESTAMP
from swarmgnn.envs.data_distribution.env import HALF_STEP
from swarmgnn.envs.data_distribution.slots import slot_of_target

DEFAULT_MST_P = 0.08  # the original's tuned values at 40 stationary robots (tuned-power.csv, 250 m)
DEFAULT_FLOODING_P = 0.06


def _full_power(state: dict[str, Tensor]) -> tuple[int, int]:
    levels = state["power_levels"]
    return int(levels.numel()), int(levels.argmax())


def minimum_spanning_tree(pos: Tensor) -> Tensor:
    """`[B, N, N]` bool adjacency of the Euclidean minimum spanning tree of `pos [B, N, 2]` (Prim's
    algorithm, batched over environments; N - 1 growth steps)."""
    b, n, _ = pos.shape
    dist = torch.cdist(pos.double(), pos.double())
    tree = torch.zeros(b, n, n, dtype=torch.bool, device=pos.device)
    inside = torch.zeros(b, n, dtype=torch.bool, device=pos.device)
    inside[:, 0] = True
    best = dist[:, 0].clone()  # distance of each outside node to the tree
    link = torch.zeros(b, n, dtype=torch.long, device=pos.device)  # its nearest tree node
    envs = torch.arange(b, device=pos.device)
    for _ in range(n - 1):
        nxt = best.masked_fill(inside, float("inf")).argmin(dim=1)
        tree[envs, nxt, link[envs, nxt]] = True
        tree[envs, link[envs, nxt], nxt] = True
        inside[envs, nxt] = True
        closer = dist[envs, nxt] < best
        link = torch.where(closer, nxt.unsqueeze(1), link)
        best = torch.minimum(best, dist[envs, nxt])
    return tree


def peel_parents(tree: Tensor) -> Tensor:
    """`[B, N]` parent of every node of trees `[B, N, N]` by leaf peeling: in each round every
    current leaf takes its one remaining neighbour as parent and is removed; of the last two nodes
    the lower index takes the other as parent. The last node is the root (-1)."""
    b, n, _ = tree.shape
    adj = tree.clone()
    parent = torch.full((b, n), -1, dtype=torch.long, device=tree.device)
    removed = torch.zeros(b, n, dtype=torch.bool, device=tree.device)
    idx = torch.arange(n, device=tree.device)
    for _ in range(n):
        degree = adj.sum(2)
        leaf = (degree == 1) & ~removed
        if not bool(leaf.any()):
            break
        neighbour = adj.to(torch.uint8).argmax(2)  # the one neighbour of a leaf
        # Two leaves joined to each other (the last edge): only the lower index peels.
        pair = leaf & leaf.gather(1, neighbour) & (neighbour < idx)
        peel = leaf & ~pair
        parent = torch.where(peel, neighbour, parent)
        removed |= peel
        adj &= ~(peel.unsqueeze(2) | peel.unsqueeze(1))
    return parent


class RoundRobinExpert:
    def __init__(self, action_space: ActionSpace) -> None:
        self.action_space = action_space

    def act(self, state: dict[str, Tensor]) -> Tensor:
        pos = state["pos"]
        b, n, _ = pos.shape
        levels, level = _full_power(state)
        centre = pos.pow(2).sum(-1).argmin(dim=1)  # [B]
        turn = state["step"].long() % (n - 1)
        turn = torch.where(turn < centre, turn, turn + 1)
        target = torch.arange(n, device=pos.device).expand(b, n).clone()
        target[torch.arange(b, device=pos.device), turn] = centre
        return slot_of_target(target, levels, level)


def _speak_with_probability(wanted: Tensor, p: float, generator: torch.Generator, levels: int, level: int) -> Tensor:
    """Slots `[B, N]`: each robot addresses `wanted [B, N]` (-1: nobody) with probability p, else is silent."""
    talk = torch.rand(wanted.shape, generator=generator).to(wanted.device) < p
    return slot_of_target(torch.where(talk, wanted, -1), levels, level)


class MSTExpert:
    """The tree is recomputed only when the positions change (stationary robots: once per episode)."""

    def __init__(self, action_space: ActionSpace, p: float = DEFAULT_MST_P, seed: int = 0) -> None:
        self.action_space, self.p = action_space, float(p)
        self.generator = torch.Generator().manual_seed(seed)
        self._pos: Tensor | None = None
        self._parent: Tensor | None = None

    def parents(self, pos: Tensor) -> Tensor:
        """`[B, N]` MST parent of every robot (-1 for the root) of positions `[B, N, 2]`."""
        if self._pos is None or self._pos.shape != pos.shape or not torch.equal(self._pos, pos):
            self._pos, self._parent = pos.clone(), peel_parents(minimum_spanning_tree(pos))
        assert self._parent is not None
        return self._parent

    def act(self, state: dict[str, Tensor]) -> Tensor:
        levels, level = _full_power(state)
        return _speak_with_probability(self.parents(state["pos"]), self.p, self.generator, levels, level)


class RandomFloodingExpert:
    def __init__(self, action_space: ActionSpace, p: float = DEFAULT_FLOODING_P, seed: int = 0) -> None:
        self.action_space, self.p = action_space, float(p)
        self.generator = torch.Generator().manual_seed(seed)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        pos = state["pos"]
        b, n, _ = pos.shape
        levels, level = _full_power(state)
        pick = torch.randint(0, n, (b, n), generator=self.generator).to(pos.device)  # itself: silence
        return _speak_with_probability(pick, self.p, self.generator, levels, level)


SINR_MARGIN = 1e-9  # relative: an exchange the scheduler keeps passes the env's own test despite rounding


class SchedulerExpert:
    """Centralized: every step, the exchanges {i, j} in decreasing order of the age of information
    they remove, `sum_k |ts_ik - ts_jk|` (what i and j learn from each other's buffers, their own
    entries stamped as the step sends them), each kept when both robots are still free and every
    kept exchange still passes the SINR test (`radio.reaches`) with all requests on the air, and
    then with all answers on the air. Only pairs that pass over the noise alone are tried. The
    robot with the larger x coordinate sends, the other answers: a rule both robots of a pair can
    apply from their own buffers. Full power; deterministic.

    The power each robot hears in either phase is kept as a running sum, so trying a pair costs
    O(B N); the pairs tried are those within range (about N x degree / 2).
    """

    def __init__(self, action_space: ActionSpace) -> None:
        self.action_space = action_space

    def act(self, state: dict[str, Tensor]) -> Tensor:
        gain, pos = state["gain"], state["pos"]
        b, n, _ = pos.shape
        levels, level = _full_power(state)
        power = float(state["level_mw"][level])
        noise, threshold = float(state["noise_mw"]), float(state["sinr_threshold"])
        share = threshold / (1.0 + threshold) * (1.0 + SINR_MARGIN)  # s >= share (N0 + all heard), radio.reaches
        stamps = state["buffer"][..., TIMESTAMP].double().clone()
        own = torch.arange(n, device=pos.device)
        stamps[:, own, own] = state["time"].double().unsqueeze(1) + HALF_STEP  # stamped as the step sends
        value = torch.cdist(stamps, stamps, p=1)  # [B, i, j]: sum_k |ts_ik - ts_jk|
        received = gain * power  # [B, i, j]: i's full power at j
        upper = torch.ones(n, n, dtype=torch.bool, device=pos.device).triu(1)
        in_range = received >= share * (noise + received)
        score = value.masked_fill(~(upper & in_range & (value > 0)), float("-inf")).flatten(1)
        order = score.argsort(dim=1, descending=True)  # [B, N*N]
        tries = int(torch.isfinite(score).sum(dim=1).max())
        envs = torch.arange(b, device=pos.device)
        target = torch.full((b, n), -1, dtype=torch.long, device=pos.device)
        busy = torch.zeros(b, n, dtype=torch.bool, device=pos.device)
        # Per phase (requests, answers): the power every robot hears, and the signal each of its
        # receivers must pick out (inf: not a receiver, nothing to pass).
        heard = [torch.zeros(b, n, dtype=torch.float64, device=pos.device) for _ in range(2)]
        signal = [torch.full((b, n), float("inf"), dtype=torch.float64, device=pos.device) for _ in range(2)]
        x = pos[..., 0]
        for t in range(tries):
            pair = order[:, t]
            first, second = pair // n, pair % n
            open_pair = torch.isfinite(score[envs, pair]) & ~busy[envs, first] & ~busy[envs, second]
            if not bool(open_pair.any()):
                continue
            east = x[envs, first] >= x[envs, second]
            sender = torch.where(east, first, second)
            receiver = torch.where(east, second, first)
            trials = []
            keep = open_pair
            for phase, (src, dst) in enumerate(((sender, receiver), (receiver, sender))):
                heard_trial = heard[phase] + received[envs, src]
                signal_trial = signal[phase].clone()
                signal_trial[envs, dst] = received[envs, src, dst]
                keep = keep & (signal_trial >= share * (noise + heard_trial)).all(dim=1)
                trials.append((heard_trial, signal_trial))
            kept = keep.unsqueeze(1)
            for phase, (heard_trial, signal_trial) in enumerate(trials):
                heard[phase] = torch.where(kept, heard_trial, heard[phase])
                signal[phase] = torch.where(kept, signal_trial, signal[phase])
            target[envs, sender] = torch.where(keep, receiver, target[envs, sender])
            busy[envs, sender] |= keep
            busy[envs, receiver] |= keep
        return slot_of_target(target, levels, level)
