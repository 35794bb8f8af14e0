"""Headless episode videos: robots, goal, obstacle and communication edges, drawn with matplotlib."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from swarmgnn.core.errors import ConfigError  # noqa: E402
from swarmgnn.experiment.build import build_task  # noqa: E402
from swarmgnn.experiment.config import ExperimentConfig  # noqa: E402
from swarmgnn.experiment.evaluate import TRAINED, expert_policy, greedy_policy, load_trained_net  # noqa: E402

FORMATS = (".gif", ".mp4")


def _frame(state: dict[str, torch.Tensor], edges: np.ndarray, step: int, robot_radius: float) -> np.ndarray:
    fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
    pos = state["pos"][0].numpy()
    if len(edges):
        ax.add_collection(LineCollection(pos[edges], colors="0.7", linewidths=0.6, zorder=1))
    goal = state["goal"][0].numpy()
    ax.add_patch(plt.Circle(tuple(goal), 0.05, color="tab:green", alpha=0.6, zorder=2))
    if "obstacle" in state:
        radius = float(state["obstacle_radius"][0])
        ax.add_patch(plt.Circle(tuple(state["obstacle"][0].numpy()), radius, color="tab:red", zorder=2))
    for p in pos:
        ax.add_patch(plt.Circle(tuple(p), robot_radius, color="tab:blue", zorder=3))
    lo = min(-1.2, float(pos.min()) - 0.1)
    hi = max(1.2, float(pos.max()) + 0.1)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"step {step}", fontsize=9)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


@torch.no_grad()
def render_episode(
    config: ExperimentConfig, run_dir: Path, out: Path, policy_name: str, n_agents: int, seed: int, fps: int
) -> Path:
    if out.suffix not in FORMATS:
        raise ConfigError("--out", f"unknown video format {out.suffix!r}; allowed: {', '.join(FORMATS)}")
    if out.suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            message = "MP4 needs imageio[ffmpeg] (pip install imageio-ffmpeg); .gif works as is"
            raise ConfigError("--out", message) from None
    torch.set_num_threads(config.threads)
    env = build_task(config.task, seed=seed, n_agents=n_agents, num_envs=1)
    if policy_name == TRAINED:
        policy = greedy_policy(load_trained_net(config, run_dir, env))
    else:
        policy = expert_policy(policy_name, seed)
    obs = env.reset(seed=seed)
    radius = float(getattr(getattr(env, "scenario", None), "agent_radius", 0.05))
    frames = []
    for step in range(env.max_steps):
        graph = env.graph_builder(obs)
        robot_edges = graph.edge_index[:, (graph.node_type[graph.edge_index] == 0).all(dim=0)]
        frames.append(_frame(env.state(), robot_edges.t().numpy(), step, radius))
        obs = env.step(policy(obs, env)).obs
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".gif":
        imageio.mimsave(out, frames, duration=1.0 / fps, loop=0)
    else:
        imageio.mimsave(out, frames, fps=fps)
    return out
