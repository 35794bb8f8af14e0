"""(Log-)softmax over a last dim of a few entries (actions, team mates), by elementwise ops and one
max and one sum over that dim: torch's CPU `softmax`/`log_softmax`/`logsumexp` kernels over a last
dim of about ten run 5-7x slower than these. The same values to float rounding; the gradients are
autograd's through the same formula (the max is a constant shift, so it is detached)."""

from __future__ import annotations

from torch import Tensor


def log_softmax_few(x: Tensor) -> Tensor:
    """`x.log_softmax(-1)` `[..., k]`; -inf entries stay -inf (a row of only -inf gives NaN, as torch's)."""
    shifted = x - x.detach().amax(dim=-1, keepdim=True)
    return shifted - shifted.exp().sum(dim=-1, keepdim=True).log()


def softmax_few(x: Tensor) -> Tensor:
    """`x.softmax(-1)` `[..., k]`; -inf entries get weight 0."""
    weights = (x - x.detach().amax(dim=-1, keepdim=True)).exp()
    return weights / weights.sum(dim=-1, keepdim=True)
