"""Counterfactual steps of the data-distribution protocol: the team's summed buffer timestamps
after this step when one robot's action is replaced, for every robot and several replacements at
once, batched over B environments. What a best-response expert and a difference reward are made of.

A replay keeps sums, not tables: what robot j learns from s in the first phase is
`sum_e max(0, ts_se - ts_je)` for every pair at once (`[C, N, N]`), and only the second phase's
receipts (a few per replay) read rows. Replay (e, i, m) is robot i on replacement m, every other
robot on the team's action. Its first phase's SINR tests are those of one of two teams, i silent or
i sending, so they are computed for the two (`[C, i, 2, k, j]`, the largest tensors; C environments
at a time, `CHUNK_ELEMENTS`). Its answers are those of the same team with i addressing nobody, plus
at most the one robot that answers i. Each receiver's test is taken on the strongest signal, the
only one that can pass (`radio.check_one_sender_per_receiver`); `radio.transmit` tests every pair,
the same inequality.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from swarmgnn.envs.data_distribution.buffers import HALF_STEP
from swarmgnn.envs.data_distribution.radio import check_one_sender_per_receiver, receive, signal_share

# Elements of the largest tensor of a chunk (`[C, N, 2, N, N]` float64): 64 MB.
CHUNK_ELEMENTS = 2**23


@dataclass(frozen=True)
class Air:
    """The radio and protocol a replay follows: N0 (mW), the linear SINR threshold, and the
    protocol's flags (`two_way`: requests are answered; eavesdropping; half duplex)."""

    noise_mw: float
    threshold: float
    two_way: bool = True
    eavesdropping: bool = True
    half_duplex: bool = False


@dataclass(frozen=True)
class Team:
    """One step's setting `[B, ...]`: `stamps [B, N, N]` (float64) every buffer's timestamps as the
    step sends them (own entries at `time`), `time [B]` the first phase's time, `gain [B, N, N]`,
    and the team's action: `target [B, N]` (-1 silent) at `power [B, N]` (mW)."""

    stamps: Tensor
    time: Tensor
    gain: Tensor
    target: Tensor
    power: Tensor

    def rows(self, envs: slice) -> Team:
        return Team(*(getattr(self, f)[envs] for f in ("stamps", "time", "gain", "target", "power")))


def stamp_totals(team: Team, candidates: Tensor, send_power: Tensor, air: Air) -> Tensor:
    """`[B, N, M]` (float64) the sum of all buffer timestamps after the step in which robot i
    addresses `candidates[b, i, m]` (-1: silent) at `send_power[b, i]` mW and every other robot
    plays the team's action."""
    check_one_sender_per_receiver(air.threshold)
    b, n = team.target.shape
    per_chunk = max(1, CHUNK_ELEMENTS // (2 * n**3))
    chunks = [slice(e, e + per_chunk) for e in range(0, b, per_chunk)]
    return torch.cat([_totals(team.rows(c), candidates[c], send_power[c], air) for c in chunks])


def _rows_after(stamps: Tensor, env: Tensor, robot: Tensor, sender: Tensor) -> Tensor:
    """`[R, N]` the timestamp rows of robots `robot` `[R]` of environments `env` `[R]` after a phase
    in which each got the buffer of `sender` `[R]` (-1: nothing): entry by entry the newer
    (`buffers.merge` on the timestamps). `stamps`: `[C, N, N]` before the phase."""
    own = stamps[env, robot]
    return torch.where((sender >= 0).unsqueeze(1), torch.maximum(own, stamps[env, sender.clamp_min(0)]), own)


def _totals(team: Team, candidates: Tensor, send_power: Tensor, air: Air) -> Tensor:
    """`stamp_totals` for one chunk of C environments: `[C, N, M]`."""
    stamps, gain, target = team.stamps, team.gain, team.target
    c, n = target.shape
    m = candidates.shape[2]
    dev = target.device
    share = signal_share(air.threshold)
    robots = torch.arange(n, device=dev)
    is_i = torch.eye(n, dtype=torch.bool, device=dev).unsqueeze(1)  # [i, 1, k]: robot k is the replaced one

    def by_variant(values: Tensor) -> Tensor:  # [C, i, 2, N] -> [C, i, M, N], each replay's team
        variant = (candidates >= 0).long().unsqueeze(-1).expand(c, n, m, n)
        return values.gather(2, variant)

    def strongest(signal: Tensor) -> tuple[Tensor, Tensor, Tensor]:  # [..., k, j] -> 3 x [..., j]
        value, sender = signal.max(dim=-2)
        return value, sender, signal.sum(dim=-2)

    # The first phase: both teams' tests, then each replay's receipts.
    zero = torch.zeros((), dtype=torch.float64, device=dev)
    sending_power = torch.where(target >= 0, team.power.double(), zero)
    own_power = torch.stack([torch.zeros_like(send_power), send_power], dim=2).double()  # [C, i, 2]
    team_power = torch.where(is_i, own_power.unsqueeze(-1), sending_power[:, None, None])  # [C, i, 2, k]
    value, sender, heard_power = strongest(gain[:, None, None] * team_power.unsqueeze(-1))  # [C, i, 2, j]
    heard = value >= share * (air.noise_mw + heard_power)
    targets = torch.where(is_i, candidates.unsqueeze(-1), target[:, None, None, :])  # [C, i, M, k]
    first = receive(by_variant(heard), by_variant(sender), targets, air.eavesdropping, air.half_duplex)
    # learned[e, j, s]: what robot j gains from s's buffer, sum_x max(0, ts_sx - ts_jx).
    learned = (stamps.unsqueeze(1) - stamps.unsqueeze(2)).clamp_min(0).sum(-1)  # [C, j, s]
    got = learned.flatten(1).gather(1, (robots * n + first.sender.clamp_min(0)).flatten(1))
    total = stamps.sum(dim=(1, 2))[:, None, None] + (got.view(c, n, m, n) * (first.sender >= 0)).sum(-1)
    if not air.two_way:
        return total
    total = total + n * HALF_STEP  # every robot's own entry is stamped again before the answers

    # The answers: each team's with i addressing nobody (target i itself), then the one answer to i.
    nobody = torch.stack([torch.full_like(robots, -1), robots], dim=1).unsqueeze(-1)  # [i, 2, 1]
    no_one = torch.where(is_i, nobody, target[:, None, None, :])
    answering = receive(heard, sender, no_one, air.eavesdropping, air.half_duplex)
    answer_power = torch.where(answering.direct, team_power.gather(-1, answering.sender.clamp_min(0)), zero)
    value, sender, heard_power = (by_variant(x) for x in strongest(gain[:, None, None] * answer_power.unsqueeze(-1)))
    answers_i = torch.where(first.direct, first.sender, -1) == robots.view(1, n, 1, 1)  # [C, i, M, k]
    to_i = answers_i.to(torch.uint8).argmax(-1)  # [C, i, M]: the robot answering i, if any
    extra = gain.gather(1, to_i.view(c, n * m, 1).expand(c, n * m, n)).view(c, n, m, n)
    extra = extra * send_power.double()[:, :, None, None] * answers_i.any(-1, keepdim=True)  # [C, i, M, j]
    louder = extra > value
    heard = torch.maximum(value, extra) >= share * (air.noise_mw + heard_power + extra)
    sender = torch.where(louder, to_i.unsqueeze(-1), sender)
    second = receive(heard, sender, torch.where(first.direct, first.sender, -1), air.eavesdropping, air.half_duplex)

    replay, receiver = (second.sender >= 0).flatten(0, 2).nonzero(as_tuple=True)  # the replays' receipts
    if not receiver.numel():
        return total
    env = replay // (n * m)
    answerer = second.sender.flatten(0, 2)[replay, receiver]
    before = first.sender.flatten(0, 2)[replay]  # [R, N] whom each robot heard in the first phase
    restamped = team.time.double()[env].unsqueeze(1) + HALF_STEP
    rows = []
    for robot in (receiver, answerer):
        row = _rows_after(stamps, env, robot, before.gather(1, robot.unsqueeze(1)).squeeze(1))
        rows.append(row.scatter(1, robot.unsqueeze(1), restamped))
    gained = (rows[1] - rows[0]).clamp_min(0).sum(1)
    return total.flatten().index_add(0, replay, gained).view(c, n, m)
