#!/usr/bin/env bash
# Flocking with delayed communication (CoRL'19): train, evaluate, plot.
# Every training run is `swarmgnn train` (DAgger against the centralized expert, 8 envs x 100 robots,
# 200-step training episodes); every evaluation is `swarmgnn eval` on full 1000-step episodes.
# At most two runs at a time (the CPU is shared). Run folders: runs/flocking/NAME-seedS.
set -euo pipefail
cd "$(dirname "$0")/.."
SG=".venv/bin/swarmgnn"
PY=".venv/bin/python"
RUNS=runs/flocking
EVAL=(--no-baselines --set task.max_steps=1000)
mkdir -p "$RUNS"
# `swarmgnn eval` runs on torch's default thread count; one thread per process is much faster on
# this shared 2-core machine (a 200-step evaluation took 6 s with 1 thread, 105 s with 2).
export OMP_NUM_THREADS=1

train() {  # NAME SEED CONFIG [overrides...]
  local name=$1 seed=$2 config=$3; shift 3
  [ -f "$RUNS/$name-seed$seed/checkpoints/last.pt" ] && return 0
  $SG train --config "$config" --out "$RUNS/$name-seed$seed" --no-progress name="$name" seed="$seed" "$@"
}

evaluate() {  # RUN [experts]: the trained policy (best checkpoint), and the experts at the run's settings, N = 100
  local run=$1
  [ -f "$run/eval/trained.json" ] && [ "${2:-}" != experts -o -f "$run/eval/flocking_local.json" ] && return 0
  $SG eval "$run" --policy trained --checkpoint "$run/checkpoints/best.pt" --episodes 8 "${EVAL[@]}" --name trained
  if [ "${2:-}" = experts ]; then
    for expert in flocking_central flocking_local; do
      $SG eval "$run" --policy "$expert" --episodes 8 "${EVAL[@]}" --name "$expert"
    done
  fi
}

# 1. cost vs K = 1..4 at N = 100, r = 1.0, v_max = 3.0, two seeds each (two runs at a time)
for k in 1 2 3 4; do
  train "flocking_k$k" 0 "configs/flocking_k$k.yaml" &
  train "flocking_k$k" 1 "configs/flocking_k$k.yaml"
  wait
done

# 2. K = 3 retrained at other communication radii and initial-velocity bounds (one seed each)
train flocking_k3_r0.5 0 configs/flocking_k3.yaml task.comm_range=0.5 &
train flocking_k3_r2.0 0 configs/flocking_k3.yaml task.comm_range=2.0
wait
train flocking_k3_r4.0 0 configs/flocking_k3.yaml task.comm_range=4.0 &
train flocking_k3_v0.5 0 configs/flocking_k3.yaml task.options.v_max=0.5
wait
train flocking_k3_v1.5 0 configs/flocking_k3.yaml task.options.v_max=1.5 &
train flocking_k3_v4.5 0 configs/flocking_k3.yaml task.options.v_max=4.5
wait

# 2b. cost vs K where communication is scarce: r = 0.5 (about 2.5 neighbours per robot), two seeds
# per K (flocking_k3_r0.5-seed0 is the r = 0.5 run of section 2)
for k in 1 2 3 4; do
  train "flocking_k${k}_r0.5" 0 "configs/flocking_k$k.yaml" task.comm_range=0.5 &
  train "flocking_k${k}_r0.5" 1 "configs/flocking_k$k.yaml" task.comm_range=0.5
  wait
done

# 3. evaluation on 1000-step episodes, 8 episodes each, the same seeds for every policy; the experts
# once per setting (the K runs share one: the experts do not read the delayed levels)
for k in 1 2 3 4; do
  if [ $k = 3 ]; then evaluate "$RUNS/flocking_k3-seed0" experts & else evaluate "$RUNS/flocking_k$k-seed0" & fi
  evaluate "$RUNS/flocking_k$k-seed1"
  wait
done
for pair in "r0.5 r2.0" "r4.0 v0.5" "v1.5 v4.5"; do
  set -- $pair
  evaluate "$RUNS/flocking_k3_$1-seed0" experts &
  evaluate "$RUNS/flocking_k3_$2-seed0" experts
  wait
done

for k in 1 2 3 4; do
  evaluate "$RUNS/flocking_k${k}_r0.5-seed0" &
  evaluate "$RUNS/flocking_k${k}_r0.5-seed1"
  wait
done

# 4. zero-shot across team sizes: the N = 100 K = 3 policy (seed 0) at 50, 150, 500, 1000 robots
K3="$RUNS/flocking_k3-seed0"
$SG eval "$K3" --policy trained --checkpoint "$K3/checkpoints/best.pt" --agents 50,150,500,1000 --episodes 4 \
  "${EVAL[@]}" --name trained_sizes &
$SG eval "$K3" --policy flocking_central --agents 50,150,500,1000 --episodes 4 "${EVAL[@]}" --name flocking_central_sizes
wait
$SG eval "$K3" --policy flocking_local --agents 50,150,500,1000 --episodes 4 "${EVAL[@]}" --name flocking_local_sizes

# 5. figures, GIF (learned K = 3 vs the local controller, same start) and the speed benchmark
$PY scripts/flocking_figures.py plots "$RUNS" docs/results
$PY scripts/flocking_figures.py gif "$K3" docs/results/flocking_learned_vs_local.gif --steps 400 --every 8
$SG bench flocking --seconds 3 --out docs/results/bench_flocking.json
$PY scripts/flocking_figures.py table "$RUNS" > docs/results/flocking_delayed_tables.md
