"""Initial states of the point-mass flocking task, drawn for many environments at once.

Positions are uniform in a disc of radius sqrt(N / 10) (`scaling="density"`: the density stays
fixed as N grows) or N^(1/4) (`scaling="reference"`, gym-flock's: the two agree at N = 100);
velocities are uniform in [-v_max, v_max] per axis plus one random bias per
environment, shared by its robots (also uniform in [-v_max, v_max]).

A robot is *bad* when it is closer than `min_dist` to another robot or has fewer than
`min_neighbours` neighbours within the communication radius. Instead of redrawing the
whole swarm until no robot is bad (the original rejection loop, which never finishes at
N = 1,000), only the bad robots are redrawn, round after round, in all environments at
once. In a round each bad robot gets a fresh position; of a too-close pair only the robot
with the larger index counts as bad, so the pair is broken up by moving one of them. A
redraw can make another robot bad (it may lose a neighbour), which the next round fixes.
About 10% of robots are bad after the first draw at the default density, and the share
falls geometrically, so a handful of rounds suffice; the number of rounds is bounded by
`max_rounds` and a swarm that is still bad then raises an error (the settings ask for a
density that cannot be met). Each round is one radius-graph query: O(B * (N + E)) with the
cell-list builder.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import Tensor

from swarmgnn.envs.flocking.features import degrees

EdgeFn = Callable[[Tensor, float], Tensor]


RESET_SCALINGS = ("density", "reference")


def disc_radius(n_agents: int, scaling: str = "density") -> float:
    """Radius of the start disc of N robots: sqrt(N / 10) (fixed density) or N^(1/4) (gym-flock's)."""
    return n_agents**0.25 if scaling == "reference" else math.sqrt(n_agents / 10.0)


def uniform_disc(
    shape: tuple[int, ...],
    radius: float,
    generator: torch.Generator,
    device: torch.device,
    dtype: torch.dtype = torch.float32,
) -> Tensor:
    """Points `[*shape, 2]` uniform in the disc of `radius` around the origin."""
    r = radius * torch.rand(shape, generator=generator, device=device, dtype=dtype).sqrt()
    theta = 2 * math.pi * torch.rand(shape, generator=generator, device=device, dtype=dtype)
    return torch.stack([r * torch.cos(theta), r * torch.sin(theta)], dim=-1)


def bad_robots(pos: Tensor, edges: EdgeFn, comm_radius: float, min_dist: float, min_neighbours: int) -> Tensor:
    """`[B, N]` bool: robots to redraw (later member of a too-close pair, or too few neighbours)."""
    b, n, _ = pos.shape
    edge_index = edges(pos, comm_radius)
    src, dst = edge_index[0], edge_index[1]
    flat = pos.reshape(b * n, 2)
    close = (flat[src] - flat[dst]).norm(dim=-1) < min_dist
    bad = degrees(edge_index, b * n) < min_neighbours
    later = dst[close & (dst > src)]
    bad[later] = True
    if min_dist > comm_radius:  # too-close pairs the comm graph does not hold
        extra = edges(pos, min_dist)
        s, d = extra[0], extra[1]
        bad[d[((flat[s] - flat[d]).norm(dim=-1) < min_dist) & (d > s)]] = True
    return bad.view(b, n)


def sample_initial_state(
    num_envs: int,
    n_agents: int,
    v_max: float,
    comm_radius: float,
    edges: EdgeFn,
    generator: torch.Generator,
    device: torch.device,
    min_dist: float = 0.1,
    min_neighbours: int = 2,
    max_rounds: int = 200,
    scaling: str = "density",
    dtype: torch.dtype = torch.float32,
) -> tuple[Tensor, Tensor]:
    """`(pos, vel)`, each `[B, N, 2]` of `dtype`, meeting the spacing and neighbour conditions."""
    radius = disc_radius(n_agents, scaling)
    pos = uniform_disc((num_envs, n_agents), radius, generator, device, dtype)
    bias = (2 * torch.rand(num_envs, 1, 2, generator=generator, device=device, dtype=dtype) - 1) * v_max
    vel = (2 * torch.rand(num_envs, n_agents, 2, generator=generator, device=device, dtype=dtype) - 1) * v_max + bias
    if n_agents <= min_neighbours:
        return pos, vel
    for _ in range(max_rounds):
        bad = bad_robots(pos, edges, comm_radius, min_dist, min_neighbours)
        count = int(bad.sum())
        if count == 0:
            return pos, vel
        pos[bad] = uniform_disc((count,), radius, generator, device, dtype)
    raise RuntimeError(
        f"flocking reset: robots still too close or with fewer than {min_neighbours} neighbours after "
        f"{max_rounds} redraw rounds (N={n_agents}, comm radius {comm_radius}); use a larger radius"
    )
