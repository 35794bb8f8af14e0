"""The observation graph of the data-distribution task: every robot's own buffer as a tree.

Per environment: N robot nodes, then N x N entry nodes (robot i's entry of teammate j at
`N + i * N + j`). Node features (9): `[is_robot, is_entry, is_own_entry, age, dx, dy, dvx, dvy,
contact_age]` — for an entry: its age `(t - timestamp) / 500`, its position and velocity relative to
robot i (`/ 1000` m, `/ 10` m/s), and the age of i's last attempt to reach j; a robot node carries
`t / 500` in the age slot and zeros elsewhere. Edges (features `[is_candidate, power]`):
- tree edges parent entry -> child entry inside each robot's buffer (what relayed what);
- candidate edges entry (i, j) -> robot i, one per power level, in slot order (`slots.py`: j =
  (i + m) mod N for m = 0 .. N - 1, then level): robot i's action picks one of them
  (`EdgeChoiceActions`); its own entry (slot 0) is silence.
No padding: only the entries that have a parent get a tree edge. With a `candidate_range`, the
candidate edges of teammates that robot i's buffer places farther away than it are blocked
(`GraphBatch.blocked`): they keep their slots, with probability 0. Teammates i has never heard of
(parent -1, position unknown) stay open, as does silence.
"""

from __future__ import annotations

import torch

from swarmgnn.core.env import Observation
from swarmgnn.core.graph import GraphBatch
from swarmgnn.envs.data_distribution.buffers import LAST_CONTACT, PARENT, TIMESTAMP, VX, X

TIME_SCALE = 500.0  # time units (the original's episode_length)
DISTANCE_SCALE = 1000.0  # metres (the original's distance_scale)
SPEED_SCALE = 10.0  # m/s
NODE_DIM = 9
EDGE_DIM = 2


class BufferGraphBuilder:
    """Batched observation `{buffer [B, N, N, 7], pos, vel [B, N, 2], time [B]}` -> `GraphBatch`."""

    node_dim = NODE_DIM
    edge_dim = EDGE_DIM

    def __init__(self, power_levels: tuple[float, ...], candidate_range: float | None = None) -> None:
        self.power_levels = tuple(float(p) for p in power_levels)
        self.candidate_range = candidate_range

    def __call__(self, obs: Observation) -> GraphBatch:
        buf, pos, vel, time = obs["buffer"], obs["pos"], obs["vel"], obs["time"]
        b, n = pos.shape[:2]
        dev, dtype = pos.device, pos.dtype
        per_env = n + n * n
        base = torch.arange(b, device=dev) * per_env  # [B]
        t = time.to(dtype)[:, None, None]

        entry = torch.zeros(b, n, n, NODE_DIM, dtype=dtype, device=dev)
        entry[..., 1] = 1.0
        own = torch.arange(n, device=dev)
        entry[:, own, own, 2] = 1.0
        entry[..., 3] = (t - buf[..., TIMESTAMP]) / TIME_SCALE
        entry[..., 4:6] = (buf[..., X : X + 2] - pos.unsqueeze(2)) / DISTANCE_SCALE
        entry[..., 6:8] = (buf[..., VX : VX + 2] - vel.unsqueeze(2)) / SPEED_SCALE
        entry[..., 8] = (t - buf[..., LAST_CONTACT]) / TIME_SCALE
        robot = torch.zeros(b, n, NODE_DIM, dtype=dtype, device=dev)
        robot[..., 0] = 1.0
        robot[..., 3] = time.to(dtype).unsqueeze(1) / TIME_SCALE
        x = torch.cat([robot, entry.reshape(b, n * n, NODE_DIM)], dim=1).reshape(b * per_env, NODE_DIM)
        node_pos = torch.cat([pos, buf[..., X : X + 2].reshape(b, n * n, 2)], dim=1).reshape(-1, 2)

        entry_id = base[:, None, None] + n + own[None, :, None] * n + own[None, None, :]  # [B, i, j]
        robot_id = base[:, None] + own[None, :]  # [B, i]
        # Tree edges: parent entry -> child entry.
        parent = buf[..., PARENT].long()
        has = parent >= 0
        envs, rows, cols = has.nonzero(as_tuple=True)
        tree_src = base[envs] + n + rows * n + parent[envs, rows, cols]
        tree_dst = entry_id[envs, rows, cols]
        # Candidate edges: every entry -> its robot, once per power level.
        levels = len(self.power_levels)
        rotated = (own[:, None] + own[None, :]) % n  # [i, m]: the robot of robot i's m-th candidate
        in_slot_order = entry_id.gather(2, rotated.expand(b, n, n))
        cand_src = in_slot_order.unsqueeze(-1).expand(b, n, n, levels).reshape(-1)
        cand_dst = robot_id[:, :, None, None].expand(b, n, n, levels).reshape(-1)
        edge_index = torch.stack([torch.cat([tree_src, cand_src]), torch.cat([tree_dst, cand_dst])])
        num_tree, num_cand = tree_src.numel(), cand_src.numel()
        edge_attr = torch.zeros(num_tree + num_cand, EDGE_DIM, dtype=dtype, device=dev)
        edge_attr[num_tree:, 0] = 1.0
        power = torch.tensor(self.power_levels, dtype=dtype, device=dev)
        edge_attr[num_tree:, 1] = power.repeat(b * n * n)
        candidate = torch.zeros(num_tree + num_cand, dtype=torch.bool, device=dev)
        candidate[num_tree:] = True
        blocked = None
        if self.candidate_range is not None:
            offset = buf[..., X : X + 2] - pos.unsqueeze(2)  # [B, i, j, 2]: where i believes j is
            far = offset.square().sum(-1) > self.candidate_range**2
            heard = buf[..., PARENT] >= 0  # never-heard entries (and the own) have parent -1
            far_in_slots = (far & heard).gather(2, rotated.expand(b, n, n))
            blocked = torch.zeros(num_tree + num_cand, dtype=torch.bool, device=dev)
            blocked[num_tree:] = far_in_slots.unsqueeze(-1).expand(b, n, n, levels).reshape(-1)
        node_type = torch.ones(b, per_env, dtype=torch.long, device=dev)
        node_type[:, :n] = 0
        return GraphBatch(
            x=x,
            edge_index=edge_index,
            edge_attr=edge_attr,
            pos=node_pos,
            batch=torch.arange(b, device=dev).repeat_interleave(per_env),
            node_type=node_type.reshape(-1),
            agent_index=robot_id,
            candidate=candidate,
            blocked=blocked,
        )
