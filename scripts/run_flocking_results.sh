#!/usr/bin/env bash
# Flocking with delayed communication (CoRL'19): train, evaluate, plot — docs/results/flocking_delayed.md.
#
#   bash scripts/run_flocking_results.sh [STAGE ...]   stages: k-sweep-a k-sweep-b original others
#                                                       k-sweep-short longer-a longer-b wide-a wide-b
#                                                       k-sweep-vel k-sweep-vel-long vel-long-more-a vel-long-more-b
#                                                       cohesive cohesive-long-a cohesive-long-b cohesive-sizes
#                                                       cohesive-no-floor vel-long-no-floor vel-long-more-seeds
#                                                       vel-long-continued
#                                                       beyond eval figures
#                                                       (none given: all, in that order)
#
# The cost-vs-K runs (k-sweep-a: r = 1.0, k-sweep-b: r = 0.5; K = 1..4, seeds 0 and 1) train in the
# original regime with its episodes run 8 side by side: configs/flocking_corl19.yaml (400 DAgger
# episodes of 1000 steps, beta 0.993 per episode with floor 0.5, a 10k-state buffer, 200 Adam updates
# of batch 20 at lr 5e-5 per episode) with 8 environments per round, 1600 updates per round and beta
# 0.993^8 = 0.9454 per round: the same states visited (400,000), updates (80,000) and beta per visited
# episode, updates after every 8 episodes instead of after each. Stage `original` trains K = 3, seed 0
# at both radii exactly as the original did (one environment), to compare. The other tables use the
# shorter regime of configs/flocking_k3.yaml (8 environments, 200-step episodes, 19,200 transitions);
# k-sweep-short is cost vs K in that regime at r = 1.0 (2 seeds); stages longer-a/b run its learner on
# 1000-step episodes for 20 rounds (K = 1, 3, 4, seed 0); wide-a/b (seeds 0, 1) train K = 3 at r = 1.0
# in the shorter regime with a wider network, for 12 and for 36 rounds. Stage `beyond` (not in the default
# list) tries what imitation cannot reach: PPO from the imitated K = 3 policy (seed 0 of k-sweep-short) on
# each robot's own share of the cost (configs/flocking_k3_ppo.yaml, and a variant with a larger step,
# longer discount and a critic warm-up), and the shorter regime with an unbounded (linear) action mean.
# Stage `k-sweep-vel` is cost vs K (1..4, seeds 0 and 1, r = 1.0 and 0.5) in the shorter regime with
# `velocity_feature` (each level also carries the robot's velocity relative to the aggregated mean
# velocity), the experts evaluated in its K = 3, seed 0 runs. Stage `k-sweep-vel-long` (not in the default list)
# trains the velocity levels in the original regime: r = 0.5 with K = 4 and 1 (seeds 0, 1), r = 1.0 with K = 6;
# `vel-long-more-a` and `-b` (not in the default list either; one per core) add r = 1.0 with K = 3 and 4 and
# r = 0.5 with K = 2 and 3 (seeds 0, 1).
# Stage `cohesive` is cost vs K (1..4, seeds 0 and 1, r = 1.0 and 0.5; velocity levels, and plain
# features at r = 1.0) in the shorter regime with the cohesive teacher (`flocking_cohesive`: the
# centralized expert with its potential's minimum at 0.7 r), the teacher itself evaluated in every
# K = 3, seed 0 run; `cohesive-long-a` (K = 3, 4) and `-b` (K = 1, 2; one per core) train it with
# velocity levels at r = 1.0 in the original regime (seeds 0, 1); `cohesive-sizes` runs its K = 3,
# seed 0 policy (shorter regime), the centralized expert and the cohesive teacher at 50-1,000 robots
# under both reset scalings. `cohesive-no-floor`: the original regime's K = 3 runs again with beta
# decaying to 0 (no floor at 0.5), seeds 0 and 1; `vel-long-no-floor` the same for gym-flock's expert
# with velocity levels at r = 0.5, K = 1 and 4; `vel-long-more-seeds` (not in the default list) adds seeds 2 and 3
# to k-sweep-vel-long's r = 0.5 runs of K = 1 and 4, and `vel-long-continued` (not in the default list either)
# trains those runs (seeds 0-3) for another 400 episodes from their last checkpoints, beta at its floor.
# Every run is `swarmgnn train`, resumed where it stopped; every evaluation is `swarmgnn eval` on
# full 1000-step episodes from the same seeds for every policy. Run the two k-sweep stages side by
# side (one per core). Run folders: runs/flocking/NAME-seedS.
set -euo pipefail
cd "$(dirname "$0")/.."
SG=".venv/bin/swarmgnn"
PY=".venv/bin/python"
RUNS=runs/flocking
EVAL=(--no-baselines --set task.max_steps=1000)
mkdir -p "$RUNS"
# `swarmgnn eval` runs on torch's default thread count; one thread per process is much faster on
# this 2-core machine (a 200-step evaluation took 6 s with 1 thread, 105 s with 2).
export OMP_NUM_THREADS=1

train() {  # NAME SEED CONFIG [overrides...]: new, resumed, or skipped when finished
  local name=$1 seed=$2 config=$3; shift 3
  local run="$RUNS/$name-seed$seed"
  if [ -f "$run/train_summary.json" ]; then return 0; fi
  if [ -f "$run/checkpoints/last.pt" ]; then
    $SG train --resume "$run" --no-progress
  else
    $SG train --config "$config" --out "$run" --force --no-progress name="$name" seed="$seed" "$@"
  fi
}

evaluate() {  # RUN [experts]: the trained policy (best checkpoint), and the experts at the run's settings
  local run=$1
  [ -f "$run/eval/trained.json" ] && [ "${2:-}" != experts -o -f "$run/eval/flocking_local.json" ] && return 0
  $SG eval "$run" --policy trained --checkpoint "$run/checkpoints/best.pt" --episodes 8 "${EVAL[@]}" --name trained
  if [ "${2:-}" = experts ]; then
    for expert in flocking_central flocking_local; do
      $SG eval "$run" --policy "$expert" --episodes 8 "${EVAL[@]}" --name "$expert"
    done
  fi
}

SIDE_BY_SIDE=(task.num_envs=8 learner.options.updates_per_round=1600 learner.options.beta_decay=0.9454)

k_sweep() {  # RADIUS: K = 1..4, seeds 0 and 1, the original regime with 8 episodes side by side
  local r=$1
  for k in 3 4 1 2; do
    for seed in 0 1; do
      train "corl19x8_k${k}_r$r" "$seed" configs/flocking_corl19.yaml task.options.levels="$k" \
        task.comm_range="$r" "${SIDE_BY_SIDE[@]}"
    done
  done
}

original() {  # K = 3, seed 0, r = 1.0 and 0.5, one environment as the original code ran it
  train corl19_k3_r1.0 0 configs/flocking_corl19.yaml task.options.levels=3 task.comm_range=1.0 &
  train corl19_k3_r0.5 0 configs/flocking_corl19.yaml task.options.levels=3 task.comm_range=0.5
  wait
}

others() {  # K = 3 at other radii and velocity bounds, and the paper-era acceleration limit (shorter regime)
  train flocking_k3 0 configs/flocking_k3.yaml
  for r in 0.5 2.0 4.0; do train "flocking_k3_r$r" 0 configs/flocking_k3.yaml task.comm_range="$r"; done
  for v in 0.5 1.5 4.5; do train "flocking_k3_v$v" 0 configs/flocking_k3.yaml task.options.v_max="$v"; done
  train flocking_k3_a100 0 configs/flocking_k3.yaml task.options.accel_scale=100
}

LONGER=(task.max_steps=1000 train.total_transitions=160000 train.validate_every=16000
  learner.options.buffer_size=20000 learner.options.updates_per_round=500)

longer() {  # RADIUS: the shorter regime's learner on 1000-step episodes, 20 rounds; K = 1, 3, 4, seed 0
  local r=$1
  for k in 3 4 1; do
    train "longer_k${k}_r$r" 0 configs/flocking_k3.yaml task.options.levels="$k" task.comm_range="$r" "${LONGER[@]}"
  done
}

k_sweep_short() {  # K = 1..4, seeds 0 and 1, r = 1.0, the shorter regime
  for k in 1 2 3 4; do
    for seed in 0 1; do
      train "short_k${k}_r1.0" "$seed" configs/flocking_k3.yaml task.options.levels="$k"
    done
  done
}

WIDE=(model.options.actor.filter_width=64 "model.options.actor.hidden=[64, 64]")
WIDE_LONG=("${WIDE[@]}" train.total_transitions=57600 learner.options.buffer_size=20000)

wide() {  # SEED: K = 3, r = 1.0 in the shorter regime with a 64-wide filter and two 64-unit layers, then the
  # same for 36 rounds (57,600 transitions; beta is below 0.01 after 13) with a 20k-state buffer
  local seed=$1
  train "wide_k3_r1.0" "$seed" configs/flocking_k3.yaml "${WIDE[@]}"
  evaluate "$RUNS/wide_k3_r1.0-seed$seed"
  train "wide_long_k3_r1.0" "$seed" configs/flocking_k3.yaml "${WIDE_LONG[@]}"
  evaluate "$RUNS/wide_long_k3_r1.0-seed$seed"
}

VEL=(task.options.velocity_feature=true model.options.actor.level_features=8)

k_sweep_vel() {  # K = 1..4, seeds 0 and 1, r = 1.0 and 0.5, the shorter regime with the relative velocity levels
  for r in 1.0 0.5; do
    for k in 1 2 3 4; do
      for seed in 0 1; do
        local run="$RUNS/vel_k${k}_r$r-seed$seed"
        train "vel_k${k}_r$r" "$seed" configs/flocking_k3.yaml task.options.levels="$k" task.comm_range="$r" "${VEL[@]}"
        if [ "$k$seed" = 30 ]; then evaluate "$run" experts; else evaluate "$run"; fi
      done
    done
  done
}

long_vel_runs() {  # TAG RADIUS "KS" [overrides...]: the original regime (8 episodes side by side) with velocity
  # levels at RADIUS, each K of KS, seeds $SEEDS (0 and 1 unless set), each run evaluated; runs
  # corl19x8_TAG_k{K}_r{RADIUS}-seed{S}
  local tag=$1 r=$2 ks=$3 k seed
  shift 3
  for k in $ks; do
    for seed in ${SEEDS:-0 1}; do
      train "corl19x8_${tag}_k${k}_r$r" "$seed" configs/flocking_corl19.yaml task.options.levels="$k" \
        task.comm_range="$r" "${SIDE_BY_SIDE[@]}" "${VEL[@]}" "$@"
      evaluate "$RUNS/corl19x8_${tag}_k${k}_r$r-seed$seed"
    done
  done
}

k_sweep_vel_long() {  # the velocity levels in the original regime: r = 0.5, K = 4 and 1, seeds 0 and 1; r = 1.0, K = 6, seed 0
  long_vel_runs vel 0.5 "4 1"
  train corl19x8_vel_k6_r1.0 0 configs/flocking_corl19.yaml task.options.levels=6 task.comm_range=1.0 \
    "${SIDE_BY_SIDE[@]}" "${VEL[@]}"
  evaluate "$RUNS/corl19x8_vel_k6_r1.0-seed0"
}

k_sweep_vel_long_more() {  # RADIUS: the rest of cost vs K with velocity levels in the original regime, seeds 0 and 1
  # (r = 0.5: K = 2 and 3 beside k-sweep-vel-long's 1 and 4; r = 1.0: K = 3 and 4 beside its 6)
  local r=$1 ks="3 4"
  [ "$r" = 0.5 ] && ks="2 3"
  long_vel_runs vel "$r" "$ks"
}

PPO_BIGGER=(learner.options.lr=3e-4 learner.options.clip=0.2 learner.options.gamma=0.995
  learner.options.critic_warmup=40000)

beyond() {  # PPO from the imitated K = 3, r = 1.0 policy of seed 0; the linear-mean head (seeds 0, 1)
  train "short_k3_r1.0" 0 configs/flocking_k3.yaml task.options.levels=3
  train "ppo_own_k3_r1.0" 0 configs/flocking_k3_ppo.yaml
  train "ppo_own_b_k3_r1.0" 0 configs/flocking_k3_ppo.yaml "${PPO_BIGGER[@]}"
  for seed in 0 1; do
    train "short_lin_k3_r1.0" "$seed" configs/flocking_k3.yaml "model.options.head={mean: linear}"
  done
  for run in short_k3_r1.0-seed0 ppo_own_k3_r1.0-seed0 ppo_own_b_k3_r1.0-seed0 short_lin_k3_r1.0-seed0 \
    short_lin_k3_r1.0-seed1; do
    evaluate "$RUNS/$run"
  done
}

evaluations() {
  for r in 1.0 0.5; do
    for k in 1 2 3 4; do
      if [ $k = 3 ]; then evaluate "$RUNS/corl19x8_k${k}_r$r-seed0" experts & else evaluate "$RUNS/corl19x8_k${k}_r$r-seed0" & fi
      evaluate "$RUNS/corl19x8_k${k}_r$r-seed1"
      wait
    done
  done
  evaluate "$RUNS/corl19_k3_r1.0-seed0" &
  evaluate "$RUNS/corl19_k3_r0.5-seed0"
  wait
  for pair in "r0.5 r2.0" "r4.0 v0.5" "v1.5 v4.5"; do
    set -- $pair
    evaluate "$RUNS/flocking_k3_$1-seed0" experts &
    evaluate "$RUNS/flocking_k3_$2-seed0" experts
    wait
  done
  for r in 1.0 0.5; do
    evaluate "$RUNS/longer_k3_r$r-seed0" &
    evaluate "$RUNS/longer_k4_r$r-seed0"
    wait
    evaluate "$RUNS/longer_k1_r$r-seed0"
  done
  for k in 1 2 3 4; do
    evaluate "$RUNS/short_k${k}_r1.0-seed0" &
    evaluate "$RUNS/short_k${k}_r1.0-seed1"
    wait
  done
  evaluate "$RUNS/flocking_k3-seed0" experts &
  evaluate "$RUNS/flocking_k3_a100-seed0" experts
  wait
  # zero-shot across team sizes: the N = 100, K = 3, r = 1.0 policy (seed 0) at 50-1000 robots, under
  # both reset scalings (fixed density; gym-flock's N^(1/4) disc)
  local k3="$RUNS/corl19x8_k3_r1.0-seed0"
  for scaling in density reference; do
    local sizes=(--agents 50,150,500,1000 --episodes 4 "${EVAL[@]}" --set task.options.reset_scaling=$scaling)
    [ -f "$k3/eval/flocking_local_sizes_$scaling.json" ] && continue
    $SG eval "$k3" --policy trained --checkpoint "$k3/checkpoints/best.pt" "${sizes[@]}" --name "trained_sizes_$scaling" &
    $SG eval "$k3" --policy flocking_central "${sizes[@]}" --name "flocking_central_sizes_$scaling"
    wait
    $SG eval "$k3" --policy flocking_local "${sizes[@]}" --name "flocking_local_sizes_$scaling"
  done
}

figures() {
  local k3="$RUNS/corl19x8_k3_r1.0-seed0"
  $PY scripts/flocking_figures.py plots "$RUNS" docs/results
  $PY scripts/flocking_figures.py gif "$k3" docs/results/flocking_learned_vs_local.gif --steps 400 --every 8
  $PY scripts/flocking_figures.py table "$RUNS" > docs/results/flocking_delayed_tables.md
}

COHESIVE=(learner.options.expert=flocking_cohesive)

k_sweep_cohesive() {  # K = 1..4, seeds 0 and 1, the shorter regime with the cohesive teacher: velocity levels at
  # r = 1.0 and 0.5, plain features at r = 1.0
  local r k seed run
  for variant in vel_r1.0 vel_r0.5 plain_r1.0; do
    r=${variant#*_r}
    local features=("${VEL[@]}")
    [ "${variant%%_*}" = plain ] && features=()
    for k in 1 2 3 4; do
      for seed in 0 1; do
        run="$RUNS/coh_${variant%%_*}_k${k}_r$r-seed$seed"
        train "coh_${variant%%_*}_k${k}_r$r" "$seed" configs/flocking_k3.yaml task.options.levels="$k" \
          task.comm_range="$r" "${features[@]}" "${COHESIVE[@]}"
        evaluate "$run"
        if [ "$k$seed" = 30 ] && [ ! -f "$run/eval/flocking_cohesive.json" ]; then
          $SG eval "$run" --policy flocking_cohesive --episodes 8 "${EVAL[@]}" --name flocking_cohesive
        fi
      done
    done
  done
}

k_sweep_cohesive_long() {  # KS: the cohesive teacher with velocity levels in the original regime, r = 1.0, seeds 0 and 1
  long_vel_runs coh_vel 1.0 "$*" "${COHESIVE[@]}"
}

cohesive_no_floor() {  # the original regime (cohesive teacher, velocity levels, K = 3, r = 1.0) with beta's floor at 0
  long_vel_runs coh_vel_nofloor 1.0 3 "${COHESIVE[@]}" learner.options.beta_min=0
}

vel_long_no_floor() {  # the original regime with velocity levels at r = 0.5, K = 4 and 1, beta's floor at 0
  long_vel_runs vel_nofloor 0.5 "4 1" learner.options.beta_min=0
}

vel_long_more_seeds() {  # k-sweep-vel-long's r = 0.5 runs of K = 4 and 1 (beta's floor kept) on seeds 2 and 3
  SEEDS="2 3" long_vel_runs vel 0.5 "4 1"
}

vel_long_continued() {  # the r = 0.5 runs of K = 4 and 1 (seeds 0-3) trained for another 400
  # episodes from their last checkpoints, beta at its floor (0.5) throughout: 800 episodes in all. The first
  # 400 episodes are trained here where they are missing; KS and SEEDS pick a subset (one chain per core)
  local k seed
  for k in ${KS:-4 1}; do
    for seed in ${SEEDS:-0 1 2 3}; do
      SEEDS=$seed long_vel_runs vel 0.5 "$k"
      train "corl19x8_vel_cont_k${k}_r0.5" "$seed" configs/flocking_corl19.yaml task.options.levels="$k" \
        task.comm_range=0.5 "${SIDE_BY_SIDE[@]}" "${VEL[@]}" learner.options.beta_start=0.5 \
        train.init_from="$RUNS/corl19x8_vel_k${k}_r0.5-seed$seed/checkpoints/last.pt"
      evaluate "$RUNS/corl19x8_vel_cont_k${k}_r0.5-seed$seed"
    done
  done
}

cohesive_sizes() {  # the cohesive teacher's K = 3 policy (shorter regime, seed 0) and the teacher at 50-1,000 robots
  local run="$RUNS/coh_vel_k3_r1.0-seed0" scaling
  for scaling in density reference; do
    local sizes=(--agents 50,150,500,1000 --episodes 4 "${EVAL[@]}" --set task.options.reset_scaling=$scaling)
    [ -f "$run/eval/flocking_cohesive_sizes_$scaling.json" ] && continue
    $SG eval "$run" --policy trained --checkpoint "$run/checkpoints/best.pt" "${sizes[@]}" --name "trained_sizes_$scaling"
    $SG eval "$run" --policy flocking_central "${sizes[@]}" --name "flocking_central_sizes_$scaling"
    $SG eval "$run" --policy flocking_cohesive "${sizes[@]}" --name "flocking_cohesive_sizes_$scaling"
  done
}

stages=("$@")
[ ${#stages[@]} -eq 0 ] && stages=(k-sweep-a k-sweep-b original others k-sweep-short longer-a longer-b wide-a wide-b eval figures)
for stage in "${stages[@]}"; do
  case $stage in
    k-sweep-a) k_sweep 1.0 ;;
    k-sweep-b) k_sweep 0.5 ;;
    original) original ;;
    k-sweep-short) k_sweep_short ;;
    longer-a) longer 1.0 ;;
    longer-b) longer 0.5 ;;
    wide-a) wide 0 ;;
    wide-b) wide 1 ;;
    beyond) beyond ;;
    k-sweep-vel) k_sweep_vel ;;
    k-sweep-vel-long) k_sweep_vel_long ;;
    vel-long-more-a) k_sweep_vel_long_more 1.0 ;;
    vel-long-more-b) k_sweep_vel_long_more 0.5 ;;
    cohesive) k_sweep_cohesive ;;
    cohesive-long-a) k_sweep_cohesive_long 3 4 ;;
    cohesive-long-b) k_sweep_cohesive_long 1 2 ;;
    cohesive-sizes) cohesive_sizes ;;
    cohesive-no-floor) cohesive_no_floor ;;
    vel-long-no-floor) vel_long_no_floor ;;
    vel-long-more-seeds) vel_long_more_seeds ;;
    vel-long-continued) vel_long_continued ;;
    others) others ;;
    eval) evaluations ;;
    figures) figures ;;
    *) echo "error: stage: unknown '$stage'; allowed: k-sweep-a k-sweep-b original others k-sweep-short longer-a longer-b wide-a wide-b k-sweep-vel k-sweep-vel-long vel-long-more-a vel-long-more-b cohesive cohesive-long-a cohesive-long-b cohesive-sizes cohesive-no-floor vel-long-no-floor vel-long-more-seeds vel-long-continued beyond eval figures" >&2; exit 2 ;;
  esac
done
