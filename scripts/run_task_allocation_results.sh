#!/usr/bin/env bash
# Task allocation in clutter: train, evaluate — docs/results/task_allocation.md.
#
#   bash scripts/run_task_allocation_results.sh [STAGE ...]   stages: experts gnn-imitation cnn gnn-ppo hybrid
#                                                              team eval wide sensed
#                                                              (none given: all, in that order)
#
# experts:        the experts and baselines at step limits 40, 50 and 60 (the calibration of max_steps).
# gnn-imitation:  per seed 0, 1, 2: the GNN of configs/ta_gnn_ippo.yaml imitating the assignment expert by
#                 DAgger (configs/ta_gnn_dagger.yaml, 96k transitions), then PPO fine-tuning from its best
#                 checkpoint (configs/ta_gnn_ippo.yaml, lr 1e-4, 320k transitions). Run folders
#                 runs/ta/gnn_dagger_sS and runs/ta/gnn_dagger_ppo_sS; the three seeds can run side by side.
# cnn:            the base CNN policy by MAPPO from scratch (configs/ta_cnn_mappo.yaml, 96k transitions), per seed
#                 in CNN_SEEDS (default "0").
# gnn-ppo:        the base GNN policy by IPPO from scratch (configs/ta_gnn_ippo.yaml, 320k transitions, then
#                 resumed to 640k).
# hybrid:         the hybrid CNN + GNN policy by DAgger (configs/ta_hybrid_dagger.yaml, 96k transitions).
# team:           seed 0's DAgger + PPO policy fine-tuned further with the team's summed reward (320k).
# eval:           `swarmgnn eval` of every run's best checkpoint on 100 episodes (seed 10000) beside random,
#                 idle, nearest_task and assignment; zero-shot at 5 and 10 robots with 17 and 33 tasks.
# wide:           per seed in WIDE_SEEDS (default "0 1 2"): gnn-imitation with a wider policy head (two
#                 64-unit ReLU layers instead of one of 8 tanh units), 300 Adam steps per DAgger round and
#                 192k DAgger transitions, then the same PPO fine-tuning (320k, lr 1e-4); each evaluated like
#                 the others (runs/ta/gnn_dagger_h64_sS, runs/ta/gnn_dagger_ppo_h64_sS), the PPO policy also
#                 zero-shot at 5 and 10 robots.
# sensed:         per seed in SENSED_SEEDS (default "0 1 2"): the base GNN by IPPO from scratch (320k) on the
#                 graph with typed edges (task.typed_edges: each kind of neighbour's offset in its own block of
#                 the edge features) and tasks and boxes sensed within 0.5 (task.landmark_range, the reach of
#                 the CNN's 1.0-wide crop); evaluated like the others, and zero-shot at 5 and 10 robots
#                 (runs/ta/gnn_ippo_sensed_sS).
# Every run is `swarmgnn train`, resumed where it stopped.
set -euo pipefail
cd "$(dirname "$0")/.."
SG=".venv/bin/swarmgnn"
RUNS=runs/ta
mkdir -p "$RUNS"
export OMP_NUM_THREADS=1

train() {  # RUN CONFIG [overrides...]: new, resumed, or skipped when finished
  local run=$1 config=$2; shift 2
  if [ -f "$run/train_summary.json" ]; then return 0; fi
  if [ -f "$run/checkpoints/last.pt" ]; then
    $SG train --resume "$run" --no-progress
  else
    $SG train --config "$config" --out "$run" --force --no-progress "$@"
  fi
}

stage_experts() {
  .venv/bin/python - <<'PY'
import torch
from swarmgnn.envs import make_task
from swarmgnn.experiment.evaluate import expert_policy, run_episodes
torch.set_num_threads(1)
for steps in (40, 50, 60):
    for name in ("assignment", "nearest_task", "random"):
        env = make_task("task_allocation", num_envs=128, max_steps=steps, seed=0)
        out = run_episodes(env, expert_policy(name, 0), seed=1)
        mean = {k: sum(v) / len(v) for k, v in out.items()}
        print(f"{steps} steps, {name}: tasks {mean['metric/tasks_completed']:.2f}, return {mean['episode_return']:.1f},"
              f" duplicate approaches {mean['metric/duplicate_approaches']:.1f}")
PY
}

stage_gnn-imitation() {
  for seed in 0 1 2; do
    train "$RUNS/gnn_dagger_s$seed" configs/ta_gnn_dagger.yaml seed=$seed
    train "$RUNS/gnn_dagger_ppo_s$seed" configs/ta_gnn_ippo.yaml seed=$seed \
      train.init_from="$RUNS/gnn_dagger_s$seed/checkpoints/best.pt" learner.options.lr=0.0001 \
      train.total_transitions=320000 train.validate_every=16000
  done
}

stage_cnn() {  # seeds CNN_SEEDS (default "0"), each evaluated like the others
  for seed in ${CNN_SEEDS:-0}; do
    train "$RUNS/cnn_mappo_s$seed" configs/ta_cnn_mappo.yaml seed=$seed train.total_transitions=96000 \
      train.validate_every=16000
    evaluate "$RUNS/cnn_mappo_s$seed" best
  done
}

stage_gnn-ppo() {  # 320k, then continued to 640k
  train "$RUNS/gnn_ippo_s0" configs/ta_gnn_ippo.yaml train.total_transitions=320000 train.validate_every=16000
  local done
  done=$(.venv/bin/python -c "import json; print(json.load(open('$RUNS/gnn_ippo_s0/train_summary.json'))['transitions'])")
  [ "$done" -ge 640000 ] || $SG train --resume "$RUNS/gnn_ippo_s0" --no-progress train.total_transitions=640000
}

evaluate() {  # RUN NAME [eval options...]
  local run=$1 name=$2; shift 2
  [ -f "$run/eval/$name.json" ] || $SG eval "$run" --episodes 100 --checkpoint "$run/checkpoints/best.pt" --name "$name" "$@"
}

stage_hybrid() {
  train "$RUNS/hybrid_dagger_s0" configs/ta_hybrid_dagger.yaml
}

stage_team() {
  train "$RUNS/gnn_dagger_ppo_team_s0" configs/ta_gnn_ippo.yaml \
    train.init_from="$RUNS/gnn_dagger_ppo_s0/checkpoints/best.pt" learner.options.lr=0.0001 \
    train.total_transitions=320000 train.validate_every=16000 task.options.shared_reward=true
}

stage_eval() {
  for run in "$RUNS"/gnn_dagger_s? "$RUNS"/gnn_dagger_ppo_s? "$RUNS"/cnn_mappo_s? "$RUNS"/gnn_ippo_s0 \
    "$RUNS"/hybrid_dagger_s0 "$RUNS"/gnn_dagger_ppo_team_s0; do
    [ -d "$run" ] && evaluate "$run" best
  done
  for seed in 0 1 2; do
    local run="$RUNS/gnn_dagger_ppo_s$seed"
    evaluate "$run" best_n5 --agents 5 --set task.options.num_tasks=17
    evaluate "$run" best_n10 --agents 10 --set task.options.num_tasks=33
  done
}

stage_wide() {
  local head='model.options.head={hidden: [64, 64], activation: relu, state_std: true, log_std_init: -0.5, min_log_std: -3.0, max_log_std: 0.5}'
  for seed in ${WIDE_SEEDS:-0 1 2}; do
    train "$RUNS/gnn_dagger_h64_s$seed" configs/ta_gnn_dagger.yaml seed=$seed "$head" \
      learner.options.updates_per_round=300 train.total_transitions=192000
    evaluate "$RUNS/gnn_dagger_h64_s$seed" best
    train "$RUNS/gnn_dagger_ppo_h64_s$seed" configs/ta_gnn_ippo.yaml seed=$seed "$head" \
      train.init_from="$RUNS/gnn_dagger_h64_s$seed/checkpoints/best.pt" learner.options.lr=0.0001 \
      train.total_transitions=320000 train.validate_every=16000
    evaluate "$RUNS/gnn_dagger_ppo_h64_s$seed" best
    evaluate "$RUNS/gnn_dagger_ppo_h64_s$seed" best_n5 --agents 5 --set task.options.num_tasks=17
    evaluate "$RUNS/gnn_dagger_ppo_h64_s$seed" best_n10 --agents 10 --set task.options.num_tasks=33
  done
}

stage_sensed() {
  for seed in ${SENSED_SEEDS:-0 1 2}; do
    local run="$RUNS/gnn_ippo_sensed_s$seed"
    train "$run" configs/ta_gnn_ippo.yaml seed=$seed train.total_transitions=320000 train.validate_every=16000 \
      task.typed_edges=true task.landmark_range=0.5
    evaluate "$run" best
    evaluate "$run" best_n5 --agents 5 --set task.options.num_tasks=17
    evaluate "$run" best_n10 --agents 10 --set task.options.num_tasks=33
  done
}

stages=("$@")
[ ${#stages[@]} -eq 0 ] && stages=(experts gnn-imitation cnn gnn-ppo hybrid team eval wide sensed)
for stage in "${stages[@]}"; do "stage_$stage"; done
