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
  the radio. Each step it picks, greedily by the age of information they remove (`score="aoi"`) or
  by the velocity disagreement they settle (`score="velocity"`, for flocking on relayed
  velocities), a set of two-way exchanges that all pass the SINR test in both phases. An upper
  reference, and an expert to imitate.
- `BestResponseExpert` (not one of the original's): each robot's best one-step answer to what its
  teammates do (`respond(state, actions)`), by the AoI the step leaves: labels a robot that
  decides alone can follow, for DAgger against the learner's own team.
"""

from __future__ import annotations

import torch
from torch import Tensor

from swarmgnn.core.spaces import ActionSpace
from swarmgnn.envs.data_distribution.buffers import HALF_STEP, TIMESTAMP, VX, VY
from swarmgnn.envs.data_distribution.radio import signal_share
from swarmgnn.envs.data_distribution.replay import Air, Team, stamp_totals
from swarmgnn.envs.data_distribution.slots import slot_of_target, target_of_slot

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


SCHEDULER_SCORES = ("aoi", "velocity")
SINR_MARGIN = 1e-9  # relative: an exchange the scheduler keeps passes the env's own test despite rounding


def _put(values: Tensor, index: Tensor, new: Tensor, mask: Tensor) -> None:
    """In place: `values[b, index[b]] = new[b]` where `mask[b]` (`index`, `new`, `mask`: `[B, 1]`)."""
    values.scatter_(1, index, torch.where(mask, new, values.gather(1, index)))


class SchedulerExpert:
    """Centralized: every step, the exchanges {i, j} in decreasing order of their score, each kept
    when both robots are still free and every kept exchange still passes the SINR test
    (`radio.reaches`) with all requests on the air, and then with all answers on the air. Only
    pairs that pass over the noise alone are candidates. The robot with the larger x coordinate
    sends, the other answers: a rule both robots of a pair can apply from their own buffers. Full
    power; deterministic.

    Scores (`[B, i, j]`, from the buffers, each robot's own entry as the step sends it):
    - `aoi`: the age of information the exchange removes, `sum_k |ts_ik - ts_jk|`: what i and j
      learn from each other's buffers.
    - `velocity`: how far apart their velocity tables are, `sqrt(sum_k |v_ik - v_jk|^2)`: what the
      exchange changes in the velocities a flock on relayed information aligns with. Robots whose
      tables agree (all, when nothing moves) are not candidates.

    Each round tests every candidate against the exchanges kept so far, `[B, C, N]` at once, and
    keeps the best that passes. A candidate that fails once fails in every later round (the kept
    set only adds interference), so this is the greedy pass in score order, with one round per
    kept exchange (about 2-3 at 40 robots) instead of one per candidate.
    """

    def __init__(self, action_space: ActionSpace, score: str = "aoi") -> None:
        if score not in SCHEDULER_SCORES:
            raise ValueError(f"score: unknown {score!r}; allowed: {', '.join(SCHEDULER_SCORES)}")
        self.action_space = action_space
        self.score = score

    def exchange_value(self, state: dict[str, Tensor]) -> Tensor:
        """`[B, i, j]` (float64): the score of an exchange between robots i and j (class docstring)."""
        buffer = state["buffer"]
        own = torch.arange(buffer.shape[1], device=buffer.device)
        if self.score == "velocity":
            vel = buffer[..., VX : VY + 1].double().clone()  # [B, i, k, 2]
            vel[:, own, own] = state["vel"].double()
            flat = vel.flatten(2)  # exact distances: tables that agree score 0, not rounding noise
            return torch.cdist(flat, flat, compute_mode="donot_use_mm_for_euclid_dist")
        stamps = buffer[..., TIMESTAMP].double().clone()
        stamps[:, own, own] = state["time"].double().unsqueeze(1) + HALF_STEP  # stamped as the step sends
        return torch.cdist(stamps, stamps, p=1)

    def act(self, state: dict[str, Tensor]) -> Tensor:
        gain, pos = state["gain"], state["pos"]
        b, n, _ = pos.shape
        dev = pos.device
        levels, level = _full_power(state)
        noise = float(state["noise_mw"])
        share = signal_share(float(state["sinr_threshold"])) * (1.0 + SINR_MARGIN)
        value = self.exchange_value(state)
        received = gain * float(state["level_mw"][level])  # [B, i, j]: i's full power at j
        upper = torch.ones(n, n, dtype=torch.bool, device=dev).triu(1)
        in_range = received >= share * (noise + received)
        score = value.masked_fill(~(upper & in_range & (value > 0)), float("-inf")).flatten(1)
        count = int(torch.isfinite(score).sum(dim=1).max())
        order = score.argsort(dim=1, descending=True)[:, :count]  # [B, C] candidates, best first
        valid = torch.isfinite(score.gather(1, order))
        first, second = order // n, order % n
        east = pos[..., 0].gather(1, first) >= pos[..., 0].gather(1, second)
        sender, receiver = torch.where(east, first, second), torch.where(east, second, first)
        rows = torch.arange(b, device=dev).unsqueeze(1)
        # Per phase (requests, answers): who transmits and to whom, the power each candidate adds at
        # every robot [B, C, N], and its own signal at its addressee [B, C].
        phases = [(sender, receiver), (receiver, sender)]
        added = [received[rows, src] for src, _ in phases]
        wanted = [received[rows, src, dst] for src, dst in phases]
        # The power every robot hears, and the signal each receiver must pick out (inf: no receiver).
        heard = [torch.zeros(b, n, dtype=torch.float64, device=dev) for _ in phases]
        signal = [torch.full((b, n), float("inf"), dtype=torch.float64, device=dev) for _ in phases]
        target = torch.full((b, n), -1, dtype=torch.long, device=dev)
        busy = torch.zeros(b, n, dtype=torch.bool, device=dev)
        while True:
            passes = valid & ~busy.gather(1, sender) & ~busy.gather(1, receiver)
            for k, (_, dst) in enumerate(phases):
                total = noise + (heard[k].unsqueeze(1) + added[k])  # [B, C, N]: all the power heard, noise included
                kept_still_pass = (signal[k].unsqueeze(1) >= share * total).all(dim=2)
                passes &= kept_still_pass & (wanted[k] >= share * total.gather(2, dst.unsqueeze(2)).squeeze(2))
            chosen = passes.any(dim=1)  # [B]
            if not bool(chosen.any()):
                return slot_of_target(target, levels, level)
            pick = passes.to(torch.uint8).argmax(dim=1, keepdim=True)  # the best candidate that passes
            picked = chosen.unsqueeze(1)
            for k, (_, dst) in enumerate(phases):
                heard[k] = torch.where(picked, heard[k] + added[k][rows, pick].squeeze(1), heard[k])
                _put(signal[k], dst.gather(1, pick), wanted[k].gather(1, pick), picked)
            s_pick, r_pick = sender.gather(1, pick), receiver.gather(1, pick)
            _put(target, s_pick, r_pick, picked)
            _put(busy, s_pick, picked, picked)
            _put(busy, r_pick, picked, picked)


class BestResponseExpert:
    """Each robot's best answer, this step, to what its teammates do (`respond(state, actions)`).

    For every robot i and each of its candidates (silence, or addressing at full power a teammate
    that i's full power reaches over the noise alone), the env's step is replayed with i on that
    candidate and every other robot on its slot in `actions`: the SINR tests of both phases (those
    of `radio.transmit`), eavesdropping, half duplex and the two-way answers, on the buffers'
    timestamps alone (the AoI reads nothing else). Robot i's label is the candidate whose step leaves
    the team the least AoI; ties go to silence, then to the lowest-numbered teammate. The count is the team's, so
    a robot is charged for the receptions its signal spoils as well as credited with the exchange it
    makes. Addressing a robot out of range is never a label (no answer can come back). The radio is
    the state's (before this step's motion, for mobile robots).

    The replays are `envs/data_distribution/replay.py`'s, on timestamp sums. `act(state)` answers a
    silent team.
    """

    def __init__(self, action_space: ActionSpace) -> None:
        self.action_space = action_space

    def act(self, state: dict[str, Tensor]) -> Tensor:
        return self.respond(state, torch.zeros(state["pos"].shape[:2], dtype=torch.long, device=state["pos"].device))

    def respond(self, state: dict[str, Tensor], actions: Tensor) -> Tensor:
        """`[B, N]` slots: each robot's best response to its teammates' `actions` `[B, N]` (slots)."""
        levels, level = _full_power(state)
        totals, candidates = self.stamps_after(state, actions)
        best = candidates.gather(2, totals.argmax(dim=2, keepdim=True)).squeeze(2)  # the first maximum
        return slot_of_target(best, levels, level)

    def candidates(self, state: dict[str, Tensor]) -> Tensor:
        """`[B, N, M]` robot i's candidate addressees: -1 (silence) first, then the teammates its full
        power reaches over the noise alone, by index; padded with -1."""
        _, level = _full_power(state)
        received = state["gain"] * state["level_mw"][level]  # [B, i, j]
        share = signal_share(float(state["sinr_threshold"]))
        in_range = received >= share * (float(state["noise_mw"]) + received)
        reach = max(1, int(in_range.sum(dim=2).max()))
        reached = torch.argsort((~in_range).to(torch.uint8), dim=2, stable=True)[..., :reach]  # in range first
        teammates = torch.where(in_range.gather(2, reached), reached, -1)
        return torch.cat([torch.full_like(teammates[..., :1], -1), teammates], dim=2)

    def stamps_after(self, state: dict[str, Tensor], actions: Tensor) -> tuple[Tensor, Tensor]:
        """`(totals [B, N, M] float64, candidates [B, N, M])`: the sum of all buffer timestamps after
        the step in which robot i addresses `candidates[b, i, m]` (`candidates()`; -1: silence) at
        full power and the others play `actions` `[B, N]` (slots); `replay.stamp_totals`."""
        buffer = state["buffer"]
        b, n = buffer.shape[:2]
        levels, level = _full_power(state)
        slots = actions.to(buffer.device).long().clamp(0, n * levels - 1)
        robots = torch.arange(n, device=buffer.device)
        time = state["time"].double() + HALF_STEP  # the first phase's: own entries are sent stamped so
        stamps = buffer[..., TIMESTAMP].double().clone()
        stamps[:, robots, robots] = time.unsqueeze(1)
        target, power = target_of_slot(slots, levels), state["level_mw"][slots % levels]
        team = Team(stamps=stamps, time=time, gain=state["gain"], target=target, power=power)
        air = Air(
            noise_mw=float(state["noise_mw"]),
            threshold=float(state["sinr_threshold"]),
            two_way=bool(state["two_way"]),
            eavesdropping=bool(state["eavesdropping"]),
            half_duplex=bool(state["half_duplex"]),
        )
        candidates = self.candidates(state)
        full = state["level_mw"][level].expand(b, n)
        return stamp_totals(team, candidates, full, air), candidates
