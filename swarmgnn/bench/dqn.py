"""`swarmgnn bench dqn`: swarmgnn's batched DQN against a reference loop written like the
thesis code, both in this process, on T1 (go to position) with the same GAT network.

The reference steps one VMAS environment, builds the edge list with a Python double loop
every step, stores one PyG `Data` graph per step in a deque and merges sampled graphs with
`Batch.from_data_list` for every update.
"""

from __future__ import annotations

import random
import time
from collections import deque
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn
from torch_geometric.data import Batch, Data

from swarmgnn.algos.dqn import DQN, DQNConfig
from swarmgnn.bench import machine, settings
from swarmgnn.bench.results import ResultFiles, heading, write_results
from swarmgnn.core.graph import GraphBatch
from swarmgnn.envs import make_task
from swarmgnn.experiment.stats import normalized
from swarmgnn.experiment.timing import timed_calls
from swarmgnn.models import build_model

N_AGENTS = 5
FULL = settings.FULL["dqn"]


class ThesisStyleReference:
    """One environment, per-step Python edge lists and a deque of PyG graphs."""

    def __init__(self, net: nn.Module, capacity: int = 6000, seed: int = 0) -> None:
        self.env = make_task("go_to_position", num_envs=1, n_agents=N_AGENTS, seed=seed)
        self.net = net
        self.target = build_model("gat_q", self.env.graph_builder.node_dim, 3, 9, {})
        self.target.load_state_dict(net.state_dict())
        self.optimizer = torch.optim.RMSprop(net.parameters(), lr=1e-4)
        self.memory: deque[tuple[Data, Data]] = deque(maxlen=capacity)
        self.obs = self.env.reset(seed=seed)
        self.epsilon = 0.1

    def graph(self, obs: dict[str, torch.Tensor]) -> Data:
        agent_x = obs["agent_x"][0]
        pos = obs["agent_pos"][0]
        n = agent_x.shape[0]
        x = torch.cat([agent_x, torch.ones(n, 1), torch.zeros(n, 1)], dim=-1)
        src, dst, attr = [], [], []
        for i in range(n):
            for j in range(n):
                if i != j:
                    rel = (pos[j] - pos[i]).tolist()
                    src.append(j)
                    dst.append(i)
                    attr.append([rel[0], rel[1], (rel[0] ** 2 + rel[1] ** 2) ** 0.5])
        return Data(x=x, edge_index=torch.tensor([src, dst], dtype=torch.long), edge_attr=torch.tensor(attr))

    @staticmethod
    def as_graph_batch(batch: Batch) -> GraphBatch:
        b = batch.num_graphs
        n = batch.num_nodes // b
        return GraphBatch(
            x=batch.x,
            edge_index=batch.edge_index,
            edge_attr=batch.edge_attr,
            pos=torch.zeros(batch.num_nodes, 2),
            batch=batch.batch,
            node_type=torch.zeros(batch.num_nodes, dtype=torch.long),
            agent_index=torch.arange(b * n).view(b, n),
        )

    def collect_step(self) -> None:
        graph = self.graph(self.obs)
        with torch.no_grad():
            q = self.net(self.as_graph_batch(Batch.from_data_list([graph])))
        actions = q.argmax(dim=-1)
        if random.random() < self.epsilon:
            actions = torch.randint(0, 9, actions.shape)
        result = self.env.step(actions)
        next_graph = self.graph(result.final_obs)
        next_graph.reward = result.reward[0].clone()
        next_graph.action = actions[0].clone()
        self.memory.append((graph, next_graph))
        self.obs = result.obs

    def update(self, batch_size: int = 256) -> None:
        sample = random.sample(self.memory, min(batch_size, len(self.memory)))
        obs = Batch.from_data_list([s[0] for s in sample])
        nxt = Batch.from_data_list([s[1] for s in sample])
        q = self.net(self.as_graph_batch(obs)).gather(-1, nxt.action.view(len(sample), -1, 1)).squeeze(-1)
        with torch.no_grad():
            target = nxt.reward.view(len(sample), -1) + 0.99 * self.target(self.as_graph_batch(nxt)).max(-1).values
        loss = F.smooth_l1_loss(q, target)
        self.optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(self.net.parameters(), 10.0)
        self.optimizer.step()


def _swarmgnn_dqn(num_envs: int, seed: int = 0) -> DQN:
    env = make_task("go_to_position", num_envs=num_envs, n_agents=N_AGENTS, seed=seed)
    net = build_model("gat_q", env.graph_builder.node_dim, env.graph_builder.edge_dim, 9, {})
    dqn = DQN(
        env,
        net,
        DQNConfig(buffer_size=100_000, learning_starts=10**9, eps_schedule="linear", eps_start=0.1, eps_end=0.1),
    )
    dqn.start(seed)
    return dqn


def run_bench(
    seconds: float = FULL["seconds"],
    time_to_target: bool = False,
    cap_minutes: float = 30.0,
    replay_fill: int = 1000,
) -> dict[str, Any]:
    """Collection and update speed of both sides and the graph build time, on one torch thread;
    with `time_to_target` also the training race of `_race`.

    Updates are timed once both replay memories hold `replay_fill` transitions."""
    torch.set_num_threads(1)
    torch.manual_seed(0)
    random.seed(0)
    results: dict[str, Any] = {
        "machine": machine.machine_info(),
        "task": "go_to_position",
        "n_agents": N_AGENTS,
    }
    ref = ThesisStyleReference(build_model("gat_q", 8, 3, 9, {}))
    calls, elapsed = timed_calls(ref.collect_step, seconds)
    ref_collect = calls * N_AGENTS / elapsed
    collection = {"reference_robot_steps_per_s": ref_collect}
    for b in (32, 256):
        dqn = _swarmgnn_dqn(b)
        calls, elapsed = timed_calls(lambda d=dqn: d.iterate(), seconds)
        rate = calls * b * N_AGENTS / elapsed
        collection[f"swarmgnn_B{b}_robot_steps_per_s"] = rate
        collection[f"ratio_B{b}"] = rate / ref_collect
    results["collection"] = collection

    while len(ref.memory) < replay_fill:
        ref.collect_step()
    calls, elapsed = timed_calls(ref.update, seconds)
    ref_updates = calls * 256 / elapsed
    dqn = _swarmgnn_dqn(32)
    while len(dqn.buffer) < replay_fill:
        dqn.iterate()
    calls, elapsed = timed_calls(dqn.update, seconds)
    ours = calls * 256 / elapsed
    results["updates"] = {
        "batch_size": 256,
        "reference_transitions_per_s": ref_updates,
        "swarmgnn_transitions_per_s": ours,
        "ratio": ours / ref_updates,
    }

    env = make_task("go_to_position", num_envs=256, n_agents=12, seed=0)
    obs = env.reset(seed=0)
    calls, elapsed = timed_calls(lambda: env.graph_builder(obs), seconds / 2, min_iters=100)
    results["graph_build_B256_N12_ms"] = 1000 * elapsed / calls
    if time_to_target:
        results["time_to_target"] = _race(cap_minutes)
    machine.finish(results["machine"])
    return results


def markdown(results: dict[str, Any], files: ResultFiles, command: str) -> str:
    """The page `files.markdown`: collection, update and graph-build speeds against the reference."""
    c, u = results["collection"], results["updates"]
    lines = [
        *heading("dqn", command, files),
        f"T1 (go to position), {results['n_agents']} robots, the `gat_q` network, 1 torch thread. The reference is",
        "written like the thesis code: one VMAS environment, edge lists from a Python double loop every step,",
        "one PyG `Data` graph per step in a deque, `Batch.from_data_list` for every update.",
        machine.describe(results["machine"]),
        "",
        "| measure | reference | swarmgnn | ratio |",
        "|---|---|---|---|",
    ]
    for key in c:
        if key.startswith("swarmgnn_B"):
            b = key.removeprefix("swarmgnn_B").split("_")[0]
            lines.append(
                f"| collection robot-steps/s, B = {b} | {c['reference_robot_steps_per_s']:,.0f} | "
                f"{c[key]:,.0f} | {c[f'ratio_B{b}']:.1f}x |"
            )
    lines += [
        f"| update transitions/s (batch {u['batch_size']}) | {u['reference_transitions_per_s']:,.0f} | "
        f"{u['swarmgnn_transitions_per_s']:,.0f} | {u['ratio']:.2f}x |",
        "",
        f"Graph build of B = 256 environments of 12 robots: {results['graph_build_B256_N12_ms']:.3f} ms.",
    ]
    race = results.get("time_to_target")
    if race:
        lines += [
            "",
            f"Training time to normalized return 0.8 (cap {race['cap_s']:.0f} s per side, scored every "
            f"{race['check_every_s']:.0f} s on {race['score_episodes']} episodes):",
            "",
            "| side | seconds to 0.8 | best normalized return |",
            "|---|---|---|",
        ]
        for side in ("swarmgnn", "reference"):
            r = race[side]
            reached = "not reached" if r["seconds_to_0.8"] is None else f"{r['seconds_to_0.8']:.0f}"
            lines.append(f"| {side} | {reached} | {r['best_normalized']:.3f} |")
    lines.append("")
    return "\n".join(lines)


def write(results: dict[str, Any], out: Path, command: str | None = None) -> list[Path]:
    """Write `out` (JSON) and the Markdown table beside it.

    The page shows `command`, by default `swarmgnn bench dqn --out OUT`.
    """
    return write_results(results, out, markdown, command or f"swarmgnn bench dqn --out {out}")


def _race(cap_minutes: float, check_every_s: float = 20.0) -> dict[str, Any]:
    """Training wall-clock seconds until the greedy T1 return reaches normalized 0.8.

    swarmgnn trains with `configs/t1_go_to_position.yaml`; the reference with the thesis's
    settings (one environment, team reward, buffer 6000, RMSprop 1e-4, epsilon x0.9 per
    episode, hard target update every 1000 transitions, one update per step). Every
    `check_every_s` seconds of training both are scored on the same 50 episodes; scoring
    time is not counted.
    """
    from swarmgnn.experiment.config import load_config
    from swarmgnn.experiment.evaluate import expert_policy, run_episodes, trained_policy

    def mean_return(policy: Any) -> float:
        env = make_task("go_to_position", num_envs=50, n_agents=N_AGENTS, seed=1)
        values = run_episodes(env, policy, seed=1)["episode_return"]
        return sum(values) / len(values)

    zero, one = mean_return(expert_policy("idle", 0)), mean_return(expert_policy("goal_seeking", 0))
    out: dict[str, Any] = {"cap_s": cap_minutes * 60, "check_every_s": check_every_s, "score_episodes": 50}
    for side in ("swarmgnn", "reference"):
        torch.manual_seed(0)
        random.seed(0)
        if side == "swarmgnn":
            cfg = load_config("configs/t1_go_to_position.yaml")
            env = cfg.task.build(seed=0)
            net = build_model("gat_q", env.graph_builder.node_dim, 3, 9, cfg.model.options)
            learner = DQN(env, net, DQNConfig(**cfg.learner.options))
            learner.start(0)

            def train_step(learner: DQN = learner) -> None:
                learner.iterate()
        else:
            net = build_model("gat_q", 8, 3, 9, {})
            reference = ThesisStyleReference(net)
            counter = {"t": 0}

            def train_step(reference: ThesisStyleReference = reference, counter: dict = counter) -> None:
                reference.epsilon = max(0.05, 0.99 * 0.9 ** (counter["t"] / 100))
                reference.collect_step()
                counter["t"] += 1
                if len(reference.memory) >= 256:
                    reference.update()
                if counter["t"] % 1000 == 0:
                    reference.target.load_state_dict(reference.net.state_dict())

        trained_s, reached, best, curve = 0.0, None, float("-inf"), []
        while trained_s < cap_minutes * 60:
            chunk_start = time.perf_counter()
            while time.perf_counter() - chunk_start < check_every_s:
                train_step()
            trained_s += time.perf_counter() - chunk_start
            net.eval()
            value = normalized(mean_return(trained_policy(net)), zero, one)
            net.train()
            curve.append([round(trained_s, 1), round(value, 4)])
            best = max(best, value)
            if value >= 0.8:
                reached = trained_s
                break
        out[side] = {"seconds_to_0.8": reached, "best_normalized": best, "curve": curve}
    return out
