"""What one image costs each CNN of the paper's kernel x channels grid (sweeps/ta_paper_cnn_arch.yaml):
the forward and backward pass of `CNNBackbone.encode` on a batch of random 64 x 64 uint8 crops, one
torch thread, in microseconds per image, and the updates of one PPO trial at that cost.

    .venv/bin/python scripts/task_allocation_cnn_cost.py [IMAGES] [TRANSITIONS] [EPOCHS]

IMAGES (768: a minibatch of 256 robot samples x 3 robots) is the batch; a CNN MAPPO trial passes
`6 * EPOCHS * TRANSITIONS` images forward and backward in its updates (3 robots' images through the
actor, the same 3 through the critic's CNN), which gives the hours of the last column.
"""

from __future__ import annotations

import sys

import torch

from swarmgnn.experiment.timing import timed_calls
from swarmgnn.models.cnn import CNNBackbone, CNNConfig

CHANNELS = ([8, 8, 8], [16, 16, 16], [16, 16, 8], [64, 32, 16])
KERNELS = (3, 5, 7)
SECONDS = 2.0  # timed per cell, after one untimed pass (experiment/timing.py)


def seconds_per_image(net: CNNBackbone, images: torch.Tensor) -> float:
    """Mean wall time of one forward + backward pass over `images [M, 3, 64, 64]`, divided by M."""

    def step() -> None:
        net.zero_grad()
        net.encode(images).sum().backward()

    passes, elapsed = timed_calls(step, SECONDS)
    return elapsed / passes / images.shape[0]


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 768
    transitions = int(sys.argv[2]) if len(sys.argv) > 2 else 32_000
    epochs = int(sys.argv[3]) if len(sys.argv) > 3 else 8
    torch.set_num_threads(1)
    torch.manual_seed(0)
    images = (torch.rand(count, 3, 64, 64) * 255).to(torch.uint8)
    passes = 6 * epochs * transitions
    costs = {}
    for channels in CHANNELS:
        for kernel in KERNELS:
            net = CNNBackbone(0, 0, CNNConfig(channels=channels, kernel=kernel))
            costs[(tuple(channels), kernel)] = seconds_per_image(net, images)
    base = costs[((8, 8, 8), 3)]
    print(f"{count} images a pass, one thread; updates of {transitions} transitions x {epochs} epochs")
    print("| channels | kernel | us per image | / [8, 8, 8] kernel 3 | hours of updates a trial |")
    print("|---|---|---|---|---|")
    for (channels, kernel), cost in costs.items():
        print(f"| {list(channels)} | {kernel} | {cost * 1e6:.0f} | {cost / base:.1f}x | {cost * passes / 3600:.2f} |")
    total = sum(costs.values()) * passes / 3600
    print(f"all 12 cells: {total:.1f} hours of updates a seed")


if __name__ == "__main__":
    main()
