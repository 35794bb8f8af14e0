"""Radius graphs: edges j -> i for every pair of one environment within the communication range,
for B environments in one call.

Every builder here returns `edge_index [2, E]` (long) over flattened node ids `b * N + i`; row 0
is the source j, row 1 the target i (messages flow j -> i), and edges are sorted by target, then
source, so the result is deterministic and CSR-ready. Edges never cross environments. An edge
exists iff `sum((p_j - p_i)^2) <= r^2` in the dtype of `pos` (`distance`); every backend uses
that formula, so all return the same edges, in the same order, bit for bit.

Backends, picked by `method`:

- "dense" (`radius_dense`): all pairs, O(B N^2); the fastest for small teams.
- "cells_compiled" (`radius_compiled`): the cell list compiled with numba; CPU, float32 or
  float64, D <= 3.
- "cells_torch" (`radius_cells`): the vectorized torch cell list, any device and dtype.
- "cells": "cells_compiled" where it takes the positions, else "cells_torch". O(N + E).
- "auto": "dense" where `use_dense(B, N)`, else "cells".
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

from torch import Tensor

from swarmgnn.core.errors import ConfigError
from swarmgnn.graphs.checks import check_pos, check_radius, method_error
from swarmgnn.graphs.nearest import nearest_per_target
from swarmgnn.graphs.radius_cells import torch_cell_pairs
from swarmgnn.graphs.radius_compiled import compiled_pairs, compiled_supports
from swarmgnn.graphs.radius_dense import dense_pairs

RADIUS_METHODS = ("auto", "dense", "cells", "cells_compiled", "cells_torch")


def radius_edges(
    pos: Tensor,
    radius: float,
    *,
    loop: bool = False,
    max_neighbours: int | None = None,
    method: str = "auto",
) -> Tensor:
    """Edges j -> i for every pair of one environment with `|p_j - p_i| <= radius`.

    Args:
        pos: `[B, N, D]` positions, D = 2 or 3 (any D >= 1 works).
        radius: communication range r > 0 (inclusive).
        loop: also add i -> i for every node.
        max_neighbours: keep each target's nearest `max_neighbours` sources (a self-loop is at
            distance 0; ties are broken by the lower source id). When the cap drops edges this
            warns (`UserWarning`, once per call site under Python's default filter); use
            `radius_edges_with_stats` to get the dropped count instead.
        method: one of `RADIUS_METHODS` (see the module docstring): "auto" (the default),
            "dense", "cells", "cells_compiled" or "cells_torch".
    Returns:
        `edge_index [2, E]`, sorted by target then source.
    """
    edge_index, dropped = radius_edges_with_stats(pos, radius, loop=loop, max_neighbours=max_neighbours, method=method)
    if dropped:
        warn_dropped(dropped, max_neighbours)
    return edge_index


def radius_edges_with_stats(
    pos: Tensor,
    radius: float,
    *,
    loop: bool = False,
    max_neighbours: int | None = None,
    method: str = "auto",
    strict: bool = False,
) -> tuple[Tensor, int]:
    """`radius_edges` without the warning: returns `(edge_index [2, E], n_dropped)`, where
    `n_dropped` is how many edges within the radius the `max_neighbours` cap removed. With
    `strict` only the pairs with `sum((p_j - p_i)^2) < r^2` (strictly inside) count."""
    check_pos(pos)
    pos = pos.detach()
    check_radius(radius, "radius")
    b, n, _ = pos.shape
    if method == "auto":
        backend = dense_pairs if use_dense(b, n) else _cells
    else:
        backend = _BACKENDS.get(method)
        if backend is None:
            raise method_error(method, RADIUS_METHODS)
    if max_neighbours is not None and max_neighbours < 1:
        raise ConfigError("max_neighbours", f"must be >= 1 or None, got {max_neighbours}")
    want_d2 = max_neighbours is not None
    edge_index, d2 = backend(pos, radius, loop=loop, want_d2=want_d2, strict=strict)
    dropped = 0
    if max_neighbours is not None:
        keep = nearest_per_target(edge_index[1], edge_index[0], d2, max_neighbours, b * n)
        dropped = int(keep.numel() - keep.sum())
        if dropped:
            edge_index = edge_index[:, keep]
    return edge_index, dropped


def open_radius_edges(pos: Tensor, radius: float, *, method: str = "auto") -> Tensor:
    """Edges j -> i with `sum((p_j - p_i)^2) < r^2`, strictly inside the radius (gym-flock's test);
    `radius_edges` less the pairs at exactly r. Same order, same rounding."""
    return radius_edges_with_stats(pos, radius, method=method, strict=True)[0]


def warn_dropped(dropped: int, max_neighbours: int | None, stacklevel: int = 2) -> None:
    """The warning `radius_edges` gives when the `max_neighbours` cap removed edges."""
    warnings.warn(
        f"max_neighbours={max_neighbours} dropped {dropped} edges within the radius "
        "(use radius_edges_with_stats to get the count without this warning)",
        UserWarning,
        stacklevel=stacklevel + 1,
    )


def use_dense(batch: int, n: int) -> bool:
    """The `auto` choice: dense while B N^2 <= 12,500 + 30 B N. Measured on 1 CPU thread, dense
    costs about 6 ns per pair and the compiled cell list about 0.075 ms plus 0.18 us per node,
    so dense wins for one environment up to N of about 130 and for batches of teams up to
    about N = 35 (64 environments) or 25 (256); see docs/results/bench_graphs.md."""
    return batch * n * n <= 12_500 + 30 * batch * n


def _cells(pos: Tensor, radius: float, *, loop: bool, want_d2: bool, strict: bool) -> tuple[Tensor, Tensor | None]:
    """The "cells" backend: compiled where `compiled_supports(pos)`, vectorized elsewhere."""
    if compiled_supports(pos):
        return compiled_pairs(pos, radius, loop=loop, want_d2=want_d2, strict=strict)
    return torch_cell_pairs(pos, radius, loop=loop, want_d2=want_d2, strict=strict)


def _cells_compiled(
    pos: Tensor, radius: float, *, loop: bool, want_d2: bool, strict: bool
) -> tuple[Tensor, Tensor | None]:
    """The "cells_compiled" backend: the compiled cell list, or an error where it cannot run."""
    if not compiled_supports(pos):
        raise ConfigError(
            "method",
            "'cells_compiled' needs CPU float32/float64 positions with D <= 3, "
            f"got {pos.device.type} {pos.dtype} D = {pos.shape[-1]}",
        )
    return compiled_pairs(pos, radius, loop=loop, want_d2=want_d2, strict=strict)


# method -> backend `(pos [B, N, D], radius, *, loop, want_d2, strict) -> (edge_index [2, E], d2 [E] or None)`;
# "auto" picks "dense" or "cells" per call from B and N.
_BACKENDS: dict[str, Callable[..., tuple[Tensor, Tensor | None]]] = {
    "dense": dense_pairs,
    "cells": _cells,
    "cells_compiled": _cells_compiled,
    "cells_torch": torch_cell_pairs,
}
