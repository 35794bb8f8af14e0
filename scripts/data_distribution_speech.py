"""Where a data_distribution policy's probability of speaking goes, by what the robot's buffer says
of each addressee: heard of within a range, heard of beyond it, or never heard of.

    .venv/bin/python scripts/data_distribution_speech.py runs/dd/dagger_sched_K3_s1 --agents 40,80

Runs `--envs` episodes per team size (episode seed `--seed`), sampling the policy as evaluation
does (torch seeded with `--seed`), and averages each robot's probabilities over steps `--skip` to `--steps`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from swarmgnn.core.parsing import int_list
from swarmgnn.envs.data_distribution.buffers import PARENT, X
from swarmgnn.experiment.build import build_task
from swarmgnn.experiment.evaluate import load_trained_net
from swarmgnn.experiment.run import load_run_config


def speech_shares(run: Path, n: int, envs: int, steps: int, skip: int, seed: int, near: float) -> dict[str, float]:
    """Mean probability per robot and step of silence and of each kind of addressee."""
    config = load_run_config(run)
    env = build_task(config.task, seed=seed, n_agents=n, num_envs=envs)
    net = load_trained_net(config, run, env)
    obs = env.reset(seed=seed)
    torch.manual_seed(seed)  # the policy's samples
    own = torch.arange(n)
    in_slot_order = ((own[:, None] + own[None, :]) % n).expand(envs, n, n)  # slot m -> robot (i + m) mod N
    totals = torch.zeros(4)
    for t in range(steps):
        with torch.no_grad():
            dist = net.distribution(env.graph_builder(obs))
        probs = dist.probs  # [B, N, N]: one power level, so slot = m
        buf = obs["buffer"]
        heard = (buf[..., PARENT] >= 0).gather(2, in_slot_order)
        distance = (buf[..., X : X + 2] - obs["pos"].unsqueeze(2)).norm(dim=-1).gather(2, in_slot_order)
        unknown = ~heard
        unknown[..., 0] = False  # slot 0 is silence
        if t >= skip:
            parts = [probs[..., 0], probs * (heard & (distance <= near)), probs * (heard & (distance > near))]
            parts.append(probs * unknown)
            totals += torch.stack([p.sum() for p in parts]) / (envs * n)
        obs = env.step(dist.sample()).obs
    unknown_entries = float((obs["buffer"][..., PARENT] < 0).float().mean())
    names = ("silence", "heard, within range", "heard, beyond", "never heard")
    return {**dict(zip(names, (totals / (steps - skip)).tolist(), strict=True)), "unknown entries": unknown_entries}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--agents", default="40,80", help="team sizes, comma-separated")
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--skip", type=int, default=100)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--range", type=float, default=250.0, dest="near", help="m")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for n in int_list(args.agents, "--agents"):
        shares = speech_shares(args.run, n, args.envs, args.steps, args.skip, args.seed, args.near)
        print(n, "robots:", ", ".join(f"{k} {v:.3f}" for k, v in shares.items()))


if __name__ == "__main__":
    main()
