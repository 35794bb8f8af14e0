"""The robots' data buffers: for every robot i and teammate j one entry
`[timestamp, parent, x, y, vx, vy, last_contact]`, batched `[B, N, N, 7]`.

The entries of robot i form a tree rooted at i: entry j's `parent` is the robot from which i's copy
of j came (i itself for a direct contact), -1 for i's own entry and for entries never received.
"""

from __future__ import annotations

import torch
from torch import Tensor

TIMESTAMP, PARENT, X, Y, VX, VY, LAST_CONTACT = range(7)
FIELDS = 7
COPIED = 6  # fields a receipt copies: timestamp, parent, position, velocity (not last_contact)
HALF_STEP = 0.5  # time units of one transmission phase (the original's TIMESTEP)


def empty_buffers(pos: Tensor, vel: Tensor) -> Tensor:
    """`[B, N, N, 7]` buffers at an episode start: each robot knows its own position and velocity
    (timestamp 0); every other entry is unknown (timestamp 0, position and velocity 0, parent -1)."""
    b, n, _ = pos.shape
    buf = torch.zeros(b, n, n, FIELDS, dtype=pos.dtype, device=pos.device)
    buf[..., PARENT] = -1.0
    eye = torch.arange(n, device=pos.device)
    buf[:, eye, eye, X : Y + 1] = pos
    buf[:, eye, eye, VX : VY + 1] = vel
    return buf


def merge(buf: Tensor, sender: Tensor) -> Tensor:
    """Each robot j with `sender[j] = s >= 0` takes from s's buffer every entry newer than its own,
    with that entry's parent field, and then sets the parent of its entry of s to itself.

    Only the receiving robots' rows are read and written (O(receivers x N), not O(B N^2)); every
    sender's row is read as it was before the phase.

    Args:
        buf: `[B, N, N, 7]` the buffers before the phase; updated in place and returned.
        sender: `[B, N]` long, -1 where the robot received nothing.
    Returns:
        `buf`, merged.
    """
    envs, robots = (sender >= 0).nonzero(as_tuple=True)
    if not envs.numel():
        return buf
    senders = sender[envs, robots]
    src = buf[envs, senders]  # [R, N, 7], copies taken before any write
    own = buf[envs, robots]
    newer = (src[..., TIMESTAMP] > own[..., TIMESTAMP]).unsqueeze(-1)
    own[..., :COPIED] = torch.where(newer, src[..., :COPIED], own[..., :COPIED])
    own[torch.arange(envs.numel(), device=buf.device), senders, PARENT] = robots.to(buf.dtype)
    buf[envs, robots] = own
    return buf


def robot_age_of_information(buf: Tensor, time: Tensor) -> Tensor:
    """`[B, N]` each robot's AoI: the mean over its entries j of `time - timestamp_ij` (`time` `[B]`)."""
    return time.to(buf.dtype).unsqueeze(1) - buf[..., TIMESTAMP].mean(dim=2)


def age_of_information(buf: Tensor, time: Tensor) -> Tensor:
    """`[B]` AoI: the mean over robots i and entries j of `time - timestamp_ij` (`time` `[B]`)."""
    return time.to(buf.dtype) - buf[..., TIMESTAMP].mean(dim=(1, 2))


def tree_depth(buf: Tensor) -> Tensor:
    """`[B, N, N]` hops from robot i to entry j along the parent fields (0 for i's own entry and for
    entries never received). Follows parents N times at most (loops over hops, not robots)."""
    b, n = buf.shape[:2]
    parent = buf[..., PARENT].long()  # [B, i, e]
    depth = torch.zeros(b, n, n, dtype=torch.long, device=buf.device)
    node = parent.clone()
    for _ in range(n):
        live = node >= 0
        if not bool(live.any()):
            break
        depth += live.long()
        node = torch.where(live, parent.gather(2, node.clamp_min(0)), node)
        # The root's own entry has parent -1, so a chain ends there; i's own parent stays -1.
    return depth
