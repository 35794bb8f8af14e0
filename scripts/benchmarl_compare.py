"""swarmgnn's PPO against BenchMARL 1.5.2's MAPPO, measured in one run; run it through
scripts/benchmarl_compare.sh, which installs BenchMARL in a virtualenv of its own.

`speed`: frames/s of collection, update and the whole iteration on VMAS's navigation (4 robots,
collisions off, 100-step episodes), both sides in fresh processes, interleaved (A B, then B A, ...,
for several rounds), one torch thread each, the same frames per batch (25 steps x B environments),
epochs (4), minibatch size (800 frames) and count, evaluation and loggers off, and models of the
same sizes: (a) MLP 256 x 256 actor and critic, (b) a 2-layer GAT actor with the MLP critic.
A frame is BenchMARL's: one step of one environment (all 4 robots), so a batch is 25 x B frames.

`train`: BenchMARL's MAPPO on swarmgnn's go_to_position scenario (`swarmgnn.envs.vmas.swarm.
GoToPosition`, handed to BenchMARL's `VmasEnv` by a small task class), next to swarmgnn's own PPO
(configs/ppo_t1_mappo.yaml) on the same task with the same budget of frames.

Both write their part of docs/results/ppo_vs_benchmarl.json and re-render ppo_vs_benchmarl.md (and
the return curves, ppo_vs_benchmarl.png). `all` runs both; `page` only re-renders.
"""

from __future__ import annotations

import argparse
import copy
import csv
import importlib.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results" / "ppo_vs_benchmarl.json"
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")

# --- what both sides run ------------------------------------------------------------------------------

N_AGENTS = 4
ROLLOUT_STEPS = 25  # frames per batch = ROLLOUT_STEPS x B
EPOCHS = 4
MINIBATCH = 800  # frames (env-steps of all robots) per gradient step
MAX_STEPS = 100
GAT_WIDTH = 64
# MAPPO's critic as BenchMARL's, one value per environment from the whole team, but permutation invariant and
# team-size agnostic (a DeepSets critic): Linear(8, 24) + tanh per robot, the team's mean, then the 256 x 256 MLP
# once per environment: Linear(24, 256) + tanh + Linear(256, 256) + tanh + Linear(256, 1). BenchMARL: Linear(4 x 6,
# 256) + tanh + Linear(256, 256) + tanh + Linear(256, 1) on the concatenated observations. The per-robot width 24 is
# the width of BenchMARL's concatenated input, so both 256 x 256 MLPs read 24 numbers per environment.
TEAM_CRITIC: dict[str, Any] = {
    "critic": {"backbone": "mlp", "hidden": [24], "activation": "tanh"},
    "critic_mode": "mappo_team",
    "value_hidden": [256, 256],
}
SWARMGNN_MODELS: dict[str, dict[str, Any]] = {
    "mlp": {
        "actor": {"backbone": "mlp", "hidden": [256, 256], "activation": "tanh"},
        **TEAM_CRITIC,
        "head": {"hidden": []},
    },
    "gat": {
        "actor": {
            "backbone": "gnn",
            "conv": "gat",
            "hidden": [GAT_WIDTH, GAT_WIDTH],
            "edge_features": False,
            "self_loops": True,
            "residual": False,
        },
        **TEAM_CRITIC,
        "head": {"hidden": []},
    },
}
SWARMGNN_MODELS["mlp-ippo"] = {
    **SWARMGNN_MODELS["mlp"],
    "critic": {"backbone": "mlp", "hidden": [256, 256], "activation": "tanh"},
    "critic_mode": "ippo",
    "value_hidden": [],
}
MODELS = tuple(SWARMGNN_MODELS)  # "mlp" and "gat" run MAPPO; "mlp-ippo" the MLPs with IPPO on both sides
LABELS = {"mlp": "MLP, MAPPO", "gat": "GAT, MAPPO", "mlp-ippo": "MLP, IPPO"}
DESCRIPTIONS = {
    "mlp": {
        "swarmgnn": "actor `{backbone: mlp, hidden: [256, 256], activation: tanh}` + Linear(256, 9) logits; critic "
        "`critic_mode: mappo_team` with its own `{backbone: mlp, hidden: [24], activation: tanh}` per robot, the "
        "team's mean embedding, then `value_hidden: [256, 256]` (Linear(24, 256) + tanh + Linear(256, 256) + tanh + "
        "Linear(256, 1)) once per environment: one value for the team",
        "benchmarl": "actor `MlpConfig(num_cells=[256, 256], activation_class=Tanh)` (shared by the robots) -> 9 "
        "logits; critic the same `MlpConfig`, centralised (`share_param_critic`: one value per environment from "
        "the 4 robots' concatenated observations)",
    },
    "gat": {
        "swarmgnn": f"actor `{{backbone: gnn, conv: gat, hidden: [{GAT_WIDTH}, {GAT_WIDTH}], edge_features: false, "
        "self_loops: true, residual: false}` (GATConv, 1 head, ReLU after each) + Linear(64, 9) logits on the full "
        "graph, the GATConv layers computed per environment by `dense_gat` (the graph is a complete team); critic "
        "as in MLP",
        "benchmarl": f"actor `SequenceModelConfig([GnnConfig(GATConv), GnnConfig(GATConv), MlpConfig(num_cells=[])], "
        f"intermediate_sizes=[{GAT_WIDTH}, {GAT_WIDTH}])` (topology full, GATConv's own self-loops, 1 head, no "
        "edge features, no activation between) -> 9 logits; critic as in MLP",
    },
    "mlp-ippo": {
        "swarmgnn": "IPPO: the MLP actor, and a critic `{backbone: mlp, hidden: [256, 256], activation: tanh}` per "
        "robot on its own features with value Linear(256, 1) (`critic_mode: ippo`)",
        "benchmarl": "IPPO (`IppoConfig`): the MLP actor, and the same `MlpConfig` as a decentralised critic "
        "(shared parameters, one value per robot from its own observation)",
    },
}


def pin_threads() -> None:
    """One thread for torch and the libraries under it (the env variables are set before torch loads)."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    import torch

    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)


# --- one side, one setting, in this process -------------------------------------------------------------


class Turns:
    """The child's side of the lock-step protocol: before each iteration it waits for a `go` line on stdin,
    after it prints `RESULT {seconds}`; so two children, one per side, run their iterations in turns."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0

    def wait(self) -> None:
        if sys.stdin.readline().strip() != "go":
            raise SystemExit("driver closed the pipe")

    def report(self, row: dict[str, float]) -> None:
        self.done += 1
        print("RESULT " + json.dumps(row), flush=True)
        if self.done < self.total:
            self.wait()


def measure_swarmgnn(model: str, num_envs: int, turns: Turns) -> None:
    """swarmgnn's `PPO.iterate()`, timed per iteration: collection (`collect`), update (the rest), the whole call."""
    import torch

    import swarmgnn.algos.ppo as ppo_module
    from swarmgnn.algos.ppo import PPO, PPOConfig
    from swarmgnn.envs import make_task
    from swarmgnn.models.actor_critic import build_actor_critic

    torch.manual_seed(0)
    env = make_task(
        "navigation",
        num_envs=num_envs,
        n_agents=N_AGENTS,
        max_steps=MAX_STEPS,
        seed=0,
        collisions=False,
        shared_rew=False,
    )
    builder = env.graph_builder
    policy = build_actor_critic(env.action_space, builder.node_dim, builder.edge_dim, SWARMGNN_MODELS[model])
    config = PPOConfig(rollout_steps=ROLLOUT_STEPS, epochs=EPOCHS, minibatch_size=MINIBATCH, lr_schedule="constant")
    learner = PPO(env, policy, config)
    learner.start(0)
    collect, spent = ppo_module.collect, [0.0]

    def timed_collect(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return collect(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - start

    ppo_module.collect = timed_collect
    turns.wait()
    for _ in range(turns.total):
        spent[0] = 0.0
        start = time.perf_counter()
        learner.iterate()
        total = time.perf_counter() - start
        turns.report({"collection_s": spent[0], "update_s": total - spent[0], "iteration_s": total})


def benchmarl_experiment_config(num_envs: int, iters: int, folder: str) -> Any:
    """BenchMARL's experiment defaults with the shared settings: frames per batch, epochs, minibatch,
    CPU, evaluation, loggers, checkpoints and rendering off."""
    from benchmarl.experiment import ExperimentConfig

    cfg = ExperimentConfig.get_from_yaml()
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"
    cfg.on_policy_collected_frames_per_batch = ROLLOUT_STEPS * num_envs
    cfg.on_policy_n_envs_per_worker = num_envs
    cfg.on_policy_n_minibatch_iters = EPOCHS
    cfg.on_policy_minibatch_size = MINIBATCH
    cfg.evaluation = False
    cfg.render = False
    cfg.loggers = []
    cfg.create_json = False
    cfg.checkpoint_interval = 0
    cfg.checkpoint_at_end = False
    cfg.max_n_iters = iters
    cfg.max_n_frames = None
    cfg.save_folder = folder
    return cfg


def benchmarl_models(model: str) -> tuple[Any, Any]:
    """(actor, critic) model configs of BenchMARL for `model`."""
    import torch_geometric
    from benchmarl.models import GnnConfig, MlpConfig, SequenceModelConfig
    from torch import nn

    mlp = MlpConfig(num_cells=[256, 256], activation_class=nn.Tanh, layer_class=nn.Linear)
    if model in ("mlp", "mlp-ippo"):
        return mlp, copy.deepcopy(mlp)

    def gat() -> Any:
        return GnnConfig(topology="full", self_loops=False, gnn_class=torch_geometric.nn.conv.GATConv, gnn_kwargs={})

    actor = SequenceModelConfig(
        model_configs=[gat(), gat(), MlpConfig(num_cells=[], activation_class=nn.Tanh, layer_class=nn.Linear)],
        intermediate_sizes=[GAT_WIDTH, GAT_WIDTH],
    )
    return actor, mlp


class IterationTimes:
    """Catches the timers BenchMARL's own loop logs after every iteration (`timers/collection_time`,
    `timers/training_time`, `timers/iteration_time`) with the loggers off, and hands them to `turns`."""

    def __init__(self, experiment: Any, turns: Turns, frames: int) -> None:
        self.turns, self.frames = turns, frames
        self._log = experiment.logger.log
        experiment.logger.log = self.log

    def log(self, values: dict[str, Any], step: int | None = None) -> Any:
        out = self._log(values, step=step)
        if "timers/collection_time" in values:
            if int(values["counters/current_frames"]) != self.frames:
                raise RuntimeError(f"BenchMARL collected other than {self.frames} frames per batch")
            self.turns.report(
                {
                    "collection_s": float(values["timers/collection_time"]),
                    "update_s": float(values["timers/training_time"]),
                    "iteration_s": float(values["timers/iteration_time"]),
                }
            )
        return out


def measure_benchmarl(model: str, num_envs: int, turns: Turns) -> None:
    """BenchMARL's MAPPO (IPPO for `mlp-ippo`), timed by its own loop (discrete actions, as swarmgnn's)."""
    from benchmarl.algorithms import IppoConfig, MappoConfig
    from benchmarl.environments import VmasTask
    from benchmarl.experiment import Experiment

    task = VmasTask.NAVIGATION.get_from_yaml()
    task.config.update(n_agents=N_AGENTS, collisions=False, shared_rew=False, max_steps=MAX_STEPS)
    actor, critic = benchmarl_models(model)
    with tempfile.TemporaryDirectory() as folder:
        cfg = benchmarl_experiment_config(num_envs, turns.total, folder)
        cfg.prefer_continuous_actions = False
        experiment = Experiment(
            task=task,
            algorithm_config=(IppoConfig if model == "mlp-ippo" else MappoConfig).get_from_yaml(),
            model_config=actor,
            critic_model_config=critic,
            seed=0,
            config=cfg,
        )
        IterationTimes(experiment, turns, ROLLOUT_STEPS * num_envs)
        turns.wait()
        experiment.run()


def measure(args: argparse.Namespace) -> None:
    pin_threads()
    run = measure_swarmgnn if args.side == "swarmgnn" else measure_benchmarl
    print("READY", flush=True)
    run(args.model, args.envs, Turns(args.iters))


# --- the interleaved speed comparison ---------------------------------------------------------------------


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()


class Child:
    """One side's measuring process (`measure SIDE MODEL B`), driven one iteration at a time."""

    def __init__(self, side: str, model: str, num_envs: int, iters: int) -> None:
        self.side = side
        env = {**os.environ, **{var: "1" for var in THREAD_VARS}}
        command = [sys.executable, __file__, "measure", side, model, str(num_envs), f"--iters={iters}"]
        self.log = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen(
            command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, text=True, env=env
        )
        self.expect("READY")

    def expect(self, prefix: str) -> str:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith(prefix):
                return line[len(prefix) :].strip()
        self.log.seek(0)
        sys.stderr.write(self.log.read()[-6000:])
        raise SystemExit(f"{self.side} measuring process ended (exit {self.proc.wait()})")

    def iteration(self) -> dict[str, float]:
        """Let the child run one iteration; its seconds and the 1-minute load when it started."""
        assert self.proc.stdin is not None
        load = os.getloadavg()[0]
        self.proc.stdin.write("go\n")
        self.proc.stdin.flush()
        row = json.loads(self.expect("RESULT "))
        row["load_1min"] = round(load, 2)
        return row

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait()
        self.log.close()


def rates(rows: list[dict[str, float]], frames: int) -> dict[str, float]:
    """Median frames/s over the iterations in `rows`."""
    return {
        f"{part}_frames_per_s": frames / statistics.median(row[f"{part}_s"] for row in rows)
        for part in ("collection", "update", "iteration")
    }


def speed(args: argparse.Namespace) -> dict[str, Any]:
    """Both sides at every (model, B): per round one process per side, run in turns one iteration at a time."""
    import benchmarl
    import tensordict
    import torch
    import torchrl
    import vmas

    settings = [(model, b) for model in args.models for b in args.envs]
    load_before, uptime_before = os.getloadavg(), uptime()
    print(f"uptime before: {uptime_before}", flush=True)
    for model in args.models:
        for side, ran in DESCRIPTIONS[model].items():
            print(f"{LABELS[model]}, {side}: {ran}", flush=True)
    samples: dict[str, dict[str, list[dict[str, float]]]] = {}
    for r in range(args.rounds):
        for model, b in settings:
            order = ("swarmgnn", "benchmarl") if r % 2 == 0 else ("benchmarl", "swarmgnn")
            children = [Child(side, model, b, args.warmup + args.iters) for side in order]
            try:
                for i in range(args.warmup + args.iters):
                    for child in children:
                        row = child.iteration()
                        if i >= args.warmup:
                            row["round"] = r
                            samples.setdefault(f"{model}/{b}", {}).setdefault(child.side, []).append(row)
            finally:
                for child in children:
                    child.close()
            got = samples[f"{model}/{b}"]
            this = {side: [row for row in got[side] if row["round"] == r] for side in order}
            line = " | ".join(
                f"{side} " + " ".join(f"{v:6.0f}" for v in rates(this[side], ROLLOUT_STEPS * b).values())
                for side in ("swarmgnn", "benchmarl")
            )
            print(f"round {r + 1} {model:8s} B={b:4d} collection/update/iteration frames/s: {line}", flush=True)
    load_after, uptime_after = os.getloadavg(), uptime()
    print(f"uptime after: {uptime_after}", flush=True)
    table = []
    for model, b in settings:
        frames = ROLLOUT_STEPS * b
        row: dict[str, Any] = {"model": model, "label": LABELS[model], "num_envs": b, "frames_per_batch": frames}
        got = samples[f"{model}/{b}"]
        for side in ("swarmgnn", "benchmarl"):
            row[side] = rates(got[side], frames)
            loads = [it["load_1min"] for it in got[side]]
            row[side]["load_1min_range"] = [min(loads), max(loads)]
        for part in ("collection", "update", "iteration"):
            key = f"{part}_frames_per_s"
            row[f"{part}_ratio"] = row["swarmgnn"][key] / row["benchmarl"][key]
        row["iteration_ratio_per_round"] = [
            statistics.median(it["iteration_s"] for it in got["benchmarl"] if it["round"] == r)
            / statistics.median(it["iteration_s"] for it in got["swarmgnn"] if it["round"] == r)
            for r in range(args.rounds)
        ]
        table.append(row)
    return {
        "frames": "env-steps (one step of one environment, all its robots), as BenchMARL counts frames; "
        "25 x B per batch",
        "settings": {
            "task": f"VMAS navigation, {N_AGENTS} robots, collisions off, shared_rew off, {MAX_STEPS}-step episodes",
            "actions": "discrete, 9 (VMAS's 3 x 3 grid of moves) on both sides",
            "frames_per_batch": f"{ROLLOUT_STEPS} x B",
            "epochs": EPOCHS,
            "minibatch_frames": MINIBATCH,
            "threads": "1 (torch.set_num_threads(1), set_num_interop_threads(1), " + ", ".join(THREAD_VARS) + "=1)",
            "rounds": args.rounds,
            "iterations_per_run": args.iters,
            "warmup_iterations": args.warmup,
            "order": "per round and setting one fresh process per side, both started, then run in turns one "
            "iteration at a time (the other process waits on its pipe, using no CPU); swarmgnn goes first in odd "
            "rounds, BenchMARL in even ones",
            "benchmarl_timers": "its own timers/collection_time, timers/training_time (GAE with the critic over "
            "the batch, the buffer, the epochs) and timers/iteration_time",
            "swarmgnn_timers": "PPO.iterate(): collection = collect() (env, graphs, actor and critic), update = "
            "the rest (GAE, the epochs), iteration = the whole call",
            "models": DESCRIPTIONS,
            "swarmgnn_model_options": SWARMGNN_MODELS,
        },
        "versions": {
            "benchmarl": benchmarl.__version__,
            "torchrl": torchrl.__version__,
            "tensordict": tensordict.__version__,
            "vmas": vmas.__version__,
            "torch": torch.__version__,
            "python": sys.version.split()[0],
        },
        "machine": {"cpu_count": os.cpu_count(), "platform": sys.platform},
        "load_before": [round(x, 2) for x in load_before],
        "load_after": [round(x, 2) for x in load_after],
        "uptime_before": uptime_before,
        "uptime_after": uptime_after,
        "note": args.note,
        "rows": table,
        "samples": samples,
    }


# --- BenchMARL on swarmgnn's go_to_position -----------------------------------------------------------------

TRAIN_ENVS = 256
TRAIN_REWARD_SCALE = 0.02  # configs/ppo_t1_mappo.yaml's reward_scale; BenchMARL gets it as a RewardScaling transform
T1_CONFIG = "configs/ppo_t1_mappo.yaml"
T1_AGENTS = 5


if importlib.util.find_spec("benchmarl") is not None:
    from benchmarl.environments.vmas.common import VmasClass
    from benchmarl.experiment import Callback

    class GoToPositionTask(VmasClass):
        """BenchMARL's VMAS task class with swarmgnn's `GoToPosition` scenario object in place of a VMAS
        scenario name (at module level: BenchMARL pickles its task), and the rewards scaled by `reward_scale`."""

        reward_scale = TRAIN_REWARD_SCALE

        def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any) -> Any:
            from torchrl.envs.libs.vmas import VmasEnv

            from swarmgnn.envs.vmas.swarm import GoToPosition

            config = copy.deepcopy(self.config)
            return lambda: VmasEnv(
                scenario=GoToPosition(),
                num_envs=num_envs,
                continuous_actions=continuous_actions,
                seed=seed,
                device=device,
                categorical_actions=True,
                clamp_actions=True,
                **config,
            )

        def get_env_transforms(self, env: Any) -> list[Any]:
            from torchrl.envs import RewardScaling

            keys = [(group, "reward") for group in self.group_map(env)]
            return [RewardScaling(loc=0.0, scale=self.reward_scale, in_keys=keys)]

    class TeamReturn(Callback):
        """Mean team return (the robots' episode rewards summed, unscaled) of the episodes that ended in each
        batch, with the frames and seconds so far (at module level: BenchMARL pickles its callbacks)."""

        def __init__(self) -> None:
            super().__init__()
            self.curve: list[dict[str, float]] = []
            self.start = time.perf_counter()

        def on_batch_collected(self, batch: Any) -> None:
            done = batch.get(("next", "done")).squeeze(-1)
            episode = batch.get(("next", "agents", "episode_reward"))[done]  # [episodes, robots, 1]
            returns = episode.sum(dim=(-2, -1)) / GoToPositionTask.reward_scale
            self.curve.append(
                {
                    "frames": (len(self.curve) + 1) * batch.numel(),
                    "team_return": float(returns.mean()) if returns.numel() else math.nan,
                    "episodes": int(returns.numel()),
                    "wall_s": time.perf_counter() - self.start,
                }
            )


def go_to_position_task() -> Any:
    """The BenchMARL task of swarmgnn's T1 with per-robot rewards."""
    return GoToPositionTask("go_to_position", {"max_steps": MAX_STEPS, "n_agents": T1_AGENTS, "shared_reward": False})


def train_benchmarl(frames: int, seed: int) -> dict[str, Any]:
    """BenchMARL's MAPPO (its MLP 256 x 256 models, continuous actions, tanh-normal policy) on T1 with the
    PPO settings of configs/ppo_t1_mappo.yaml that BenchMARL has; the team return of every batch."""
    import torch
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment
    from benchmarl.models import MlpConfig
    from torch import nn

    team_return = TeamReturn()
    iters = frames // (ROLLOUT_STEPS * TRAIN_ENVS)
    with tempfile.TemporaryDirectory() as folder:
        cfg = benchmarl_experiment_config(TRAIN_ENVS, iters, folder)
        cfg.lr = 1e-3
        cfg.gamma = 0.99
        cfg.clip_grad_val = 0.5
        algorithm = MappoConfig.get_from_yaml()
        algorithm.lmbda = 0.95
        algorithm.clip_epsilon = 0.2
        algorithm.entropy_coef = 0.0
        mlp = MlpConfig(num_cells=[256, 256], activation_class=nn.Tanh, layer_class=nn.Linear)
        torch.manual_seed(seed)
        experiment = Experiment(
            task=go_to_position_task(),
            algorithm_config=algorithm,
            model_config=mlp,
            critic_model_config=copy.deepcopy(mlp),
            seed=seed,
            config=cfg,
            callbacks=[team_return],
        )
        actions = "continuous" if experiment.continuous_actions else "discrete"
        experiment.run()
    return {
        "curve": team_return.curve,
        "actions": f"{actions} (2-D force in [-1, 1]^2, tanh-normal policy; BenchMARL's default)",
        "settings": f"MAPPO, MlpConfig 256 x 256 tanh actor and centralised critic, {TRAIN_ENVS} envs x "
        f"{ROLLOUT_STEPS} steps per batch, {EPOCHS} epochs, minibatch {MINIBATCH}, lr 1e-3 (constant), gamma 0.99, "
        f"lambda 0.95, clip 0.2, no entropy bonus, grad norm 0.5, rewards x {TRAIN_REWARD_SCALE} (RewardScaling)",
        "seed": seed,
    }


def train_swarmgnn(frames: int, seed: int) -> dict[str, Any]:
    """swarmgnn's own PPO: `swarmgnn train -c configs/ppo_t1_mappo.yaml` with the frame budget; its metrics.csv."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run"
        command = [
            sys.executable,
            "-m",
            "swarmgnn.cli",
            "train",
            "-c",
            str(ROOT / T1_CONFIG),
            "--out",
            str(out),
            "--no-progress",
            f"seed={seed}",
            f"train.total_transitions={frames}",
            f"train.log_every={ROLLOUT_STEPS * TRAIN_ENVS}",
        ]
        start = time.perf_counter()
        subprocess.run(command, check=True, cwd=ROOT, env={**os.environ, **{var: "1" for var in THREAD_VARS}})
        wall = time.perf_counter() - start
        with open(out / "metrics.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
    curve = []
    for row in rows:
        value = row.get("episode_return") or ""
        curve.append({"frames": int(float(row["transitions"])), "team_return": float(value) if value else float("nan")})
    return {
        "curve": curve,
        "actions": "discrete (9: VMAS's 3 x 3 grid of moves)",
        "settings": f"{T1_CONFIG}: MAPPO, GAT actor 2 x 32 + critic GAT 2 x 32 (per-robot value with the team's "
        f"mean embedding), {TRAIN_ENVS} envs x {ROLLOUT_STEPS} steps per iteration, 4 epochs, minibatch 800, lr "
        "1e-3 decayed linearly, gamma 0.99, lambda 0.95, clip 0.2, rewards x 0.02",
        "wall_s": wall,
        "seed": seed,
    }


def train(args: argparse.Namespace) -> dict[str, Any]:
    pin_threads()
    load_before, uptime_before = os.getloadavg(), uptime()
    print(f"uptime before: {uptime_before}", flush=True)
    start = time.perf_counter()
    bench = train_benchmarl(args.frames, args.seed)
    bench["wall_s"] = time.perf_counter() - start
    print(f"BenchMARL: {bench['wall_s']:.0f} s, last team return {bench['curve'][-1]['team_return']:.1f}", flush=True)
    own = train_swarmgnn(args.frames, args.seed)
    print(f"swarmgnn: {own['wall_s']:.0f} s, last team return {own['curve'][-1]['team_return']:.1f}", flush=True)
    print(f"uptime after: {uptime()}", flush=True)
    return {
        "task": f"swarmgnn go_to_position (T1), {T1_AGENTS} robots, per-robot rewards, {MAX_STEPS}-step episodes",
        "frames": args.frames,
        "benchmarl": bench,
        "swarmgnn": own,
        "load_before": [round(x, 2) for x in load_before],
        "load_after": [round(x, 2) for x in os.getloadavg()],
        "uptime_before": uptime_before,
    }


# --- the page --------------------------------------------------------------------------------------------------


def _load_list(values: list[float], sep: str = ", ") -> str:
    return sep.join(f"{v:.2f}" for v in values)


def speed_lines(result: dict[str, Any]) -> list[str]:
    s = result["settings"]
    v = result["versions"]
    lines = [
        "## Speed on VMAS navigation",
        "",
        f"Task: {s['task']}; actions: {s['actions']}. Frames: {result['frames']}. Each side: {s['frames_per_batch']} "
        f"frames per batch, {s['epochs']} epochs over it in minibatches of {s['minibatch_frames']} frames (so the "
        f"same number of gradient steps), evaluation, loggers and checkpoints off, threads: {s['threads']}.",
        f"Versions: BenchMARL {v['benchmarl']}, torchrl {v['torchrl']}, tensordict {v['tensordict']}, "
        f"VMAS {v['vmas']}, torch {v['torch']}, Python {v['python']}; {result['machine']['cpu_count']} CPU cores.",
        "",
        f"Measured: {s['rounds']} rounds; {s['order']}; each run {s['warmup_iterations']} warm-up iteration(s), "
        f"then {s['iterations_per_run']} timed; figures are medians over all timed iterations. BenchMARL: "
        f"{s['benchmarl_timers']}. swarmgnn: {s['swarmgnn_timers']}.",
        "",
        f"Load (`uptime`) before: {result['uptime_before']}",
        f"after: {result['uptime_after']} (the measuring processes themselves count about 1 of it).",
        *([f"Circumstances: {result['note']}"] if result.get("note") else []),
        "",
        "| model | B | frames/batch | side | collection frames/s | update frames/s | iteration frames/s "
        "| load (1 min), lowest - highest |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        for side in ("swarmgnn", "benchmarl"):
            r = row[side]
            lines.append(
                f"| {LABELS[row['model']]} | {row['num_envs']} | {row['frames_per_batch']} | {side} "
                f"| {r['collection_frames_per_s']:.0f} | {r['update_frames_per_s']:.0f} "
                f"| {r['iteration_frames_per_s']:.0f} | {_load_list(r['load_1min_range'], ' - ')} |"
            )
    lines += [
        "",
        "Ratios swarmgnn / BenchMARL (frames/s; above 1: swarmgnn faster):",
        "",
        "| model | B | collection | update | iteration | iteration, per round |",
        "|---|---|---|---|---|---|",
    ]
    for row in result["rows"]:
        per_round = ", ".join(f"{x:.2f}" for x in row["iteration_ratio_per_round"])
        lines.append(
            f"| {LABELS[row['model']]} | {row['num_envs']} | {row['collection_ratio']:.2f} | {row['update_ratio']:.2f} "
            f"| **{row['iteration_ratio']:.2f}** | {per_round} |"
        )
    summary = []
    for label, keep in (("MAPPO", lambda m: m != "mlp-ippo"), ("IPPO", lambda m: m == "mlp-ippo")):
        ratios = [row["iteration_ratio"] for row in result["rows"] if keep(row["model"])]
        if ratios:
            summary.append(f"{label} {min(ratios):.2f}-{max(ratios):.2f}")
    lines += ["", f"Iteration frames/s of swarmgnn against BenchMARL's: {'; '.join(summary)}."]
    lines += ["", "What each side ran:", ""]
    for model, sides in s["models"].items():
        if model in {row["model"] for row in result["rows"]}:
            lines.append(f"- {LABELS[model]}: swarmgnn: {sides['swarmgnn']}. BenchMARL: {sides['benchmarl']}.")
    lines += ["", *WORK_NOTE, ""]
    return lines


# Multiply-adds of one forward pass per robot and frame (the Linear layers; GAT's attention and messages are small).
WORK_NOTE = [
    "**The work each side does.** Both MAPPO critics give the team one value per environment. BenchMARL's "
    "(`share_param_critic`) is an MLP on the 4 robots' concatenated observations (800 rows per minibatch of 800 "
    "frames); swarmgnn's (`critic_mode: mappo_team`) is a DeepSets critic: each robot's features through one "
    "24-wide layer (3,200 rows; 24 = the width of BenchMARL's concatenated input, 4 robots x 6), the team's mean, "
    "then the 256 x 256 MLP once per environment (800 rows), so it does not depend on the team's size or order. "
    "Per frame the critics' forward pass is about 72,700 multiply-adds for swarmgnn against 71,900 for BenchMARL; "
    "per robot and frame, actor and critic together about 88,000 against 87,400 with the MLP actor (swarmgnn's "
    "robots have 8 features, BenchMARL's 6), and about 23,500 against 23,300 with the GAT actor. The IPPO rows give "
    "both sides a critic per robot on the robot's own features.",
    "",
    "**Where swarmgnn's time goes.** The MLP rows are the same matrix products on both sides (profiled: matmuls "
    "and tanh's backward are about 80% of swarmgnn's update at B = 256, near this core's single-thread GEMM peak), "
    "so the ratio there is the rest: a categorical distribution normalized without torch's softmax kernels (slow "
    "over 9 actions), torch's fused Adam step, graphs built once per minibatch from cached index tensors, the "
    "critic's and actor's robot rows as views. On the GAT rows BenchMARL runs PyG's `GATConv` on the edge list "
    "(gathers, scatters and per-edge products over 16 edges per environment); swarmgnn runs the same layer and "
    "weights on the complete team as one `[B, 1, 4, 4]` attention and a batched matmul (`models.gnn.dense_gat`, "
    "equal to the edge-list layer to float rounding, tested), which is most of the GAT rows' margin.",
]


def train_lines(result: dict[str, Any], png: str | None) -> list[str]:
    bench, own = result["benchmarl"], result["swarmgnn"]
    lines = [
        "## BenchMARL's MAPPO on swarmgnn's go_to_position",
        "",
        f"Task: {result['task']}: the scenario class `swarmgnn.envs.vmas.swarm.GoToPosition` handed to BenchMARL's "
        "VMAS task (torchrl's `VmasEnv` with the scenario object; the task class is in scripts/benchmarl_compare.py), "
        f"and swarmgnn's own PPO on the same scenario; {result['frames']:,} frames (env-steps) each, seed "
        f"{bench['seed']}. Team return: the 5 robots' rewards summed over an episode (unscaled), mean over the "
        "episodes that ended in each batch.",
        "",
        f"- BenchMARL: {bench['settings']}; actions {bench['actions']}; {bench['wall_s']:.0f} s.",
        f"- swarmgnn: {own['settings']}; actions {own['actions']}; {own['wall_s']:.0f} s.",
        "",
        f"Load before: {result['uptime_before']}; after: {_load_list(result['load_after'])}.",
        "",
    ]
    if png:
        lines += [f"![team return vs frames]({png})", ""]
    lines += [
        "Episodes end every 100 steps, so every fourth batch of 25 steps has returns to show.",
        "",
        "| frames | BenchMARL team return | swarmgnn team return |",
        "|---|---|---|",
    ]
    own_by_frames = {point["frames"]: point["team_return"] for point in own["curve"]}
    for point in bench["curve"]:
        theirs = own_by_frames.get(point["frames"], math.nan)
        if not (math.isnan(point["team_return"]) and math.isnan(theirs)):
            lines.append(f"| {point['frames']} | {point['team_return']:.1f} | {theirs:.1f} |")
    lines.append("")
    return lines


def render(results: dict[str, Any]) -> None:
    """ppo_vs_benchmarl.md (and .png when there is a training part) from the JSON's parts."""
    page = [
        "# swarmgnn's PPO against BenchMARL's MAPPO",
        "",
        "    bash scripts/benchmarl_compare.sh all   # installs BenchMARL 1.5.2 in .venv-benchmarl, writes "
        "ppo_vs_benchmarl.json, .png and this page",
        "",
        "`speed` and `train` run one part each. [bench_ppo.md](bench_ppo.md) has `swarmgnn bench ppo`'s figures.",
        "",
    ]
    png = None
    if "train" in results:
        png = RESULTS.with_suffix(".png")
        plot(results["train"], png)
    if "speed" in results:
        page += speed_lines(results["speed"])
    if "train" in results:
        page += train_lines(results["train"], png.name if png else None)
    RESULTS.with_suffix(".md").write_text("\n".join(page))


def plot(result: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    for side, label in (
        ("swarmgnn", "swarmgnn PPO (MAPPO, GAT, discrete)"),
        ("benchmarl", "BenchMARL MAPPO (MLP, continuous)"),
    ):
        curve = [p for p in result[side]["curve"] if not math.isnan(p["team_return"])]
        ax.plot([p["frames"] for p in curve], [p["team_return"] for p in curve], marker="o", ms=3, label=label)
    ax.set_xlabel("frames (env-steps)")
    ax.set_ylabel("team return per episode")
    ax.set_title("go_to_position (T1), 5 robots")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def save(part: str, value: dict[str, Any]) -> None:
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results[part] = value
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_name(f".{RESULTS.name}.tmp")
    tmp.write_text(json.dumps(results, indent=1) + "\n")
    os.replace(tmp, RESULTS)
    render(results)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("speed", "all"):
        p = sub.add_parser(name, help="interleaved frames/s" if name == "speed" else "speed, then train")
        p.add_argument("--rounds", type=int, default=3, help="rounds of every (model, B), both sides each")
        p.add_argument("--iters", type=int, default=4, help="timed iterations per run")
        p.add_argument("--warmup", type=int, default=1, help="untimed iterations first")
        p.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
        p.add_argument("--envs", nargs="+", type=int, default=[64, 256], help="B")
        p.add_argument("--note", default="", help="what else the machine was doing, for the page")
    for name in ("train", "all"):
        p = sub.choices[name] if name in sub.choices else sub.add_parser(name, help="BenchMARL on go_to_position")
        p.add_argument("--frames", type=int, default=256_000, help="frames (env-steps) per side")
        p.add_argument("--seed", type=int, default=0)
    sub.add_parser("page", help="re-render the page from the JSON")
    p = sub.add_parser("measure", help="(internal) one side, one setting, in this process")
    p.add_argument("side", choices=["swarmgnn", "benchmarl"])
    p.add_argument("model", choices=MODELS)
    p.add_argument("envs", type=int)
    p.add_argument("--iters", type=int, default=4, help="iterations in all (the driver drops the warm-up ones)")
    args = parser.parse_args(argv)
    if args.command == "measure":
        measure(args)
    elif args.command == "page":
        render(json.loads(RESULTS.read_text()))
    else:
        if args.command in ("speed", "all"):
            save("speed", speed(args))
        if args.command in ("train", "all"):
            save("train", train(args))
        print(f"wrote {RESULTS.with_suffix('.md').relative_to(ROOT)}")


if __name__ == "__main__":
    main()
