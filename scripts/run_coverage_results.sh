#!/usr/bin/env bash
# Coverage and exploration on the original's real map: record, train, evaluate — docs/results/coverage.md.
#
#   bash scripts/run_coverage_results.sh [STAGE ...]   stages: record train eval after explore zero-shot timing
#                                                       seeds (none given: all, in that order), after-linear
#   KS="3 5 9 13 19" (default): the receptive fields / expert horizons compared.
#
# record:    per K, 16,000 expert states (320 episodes of 16 windows, 4 robots, 50 steps) of the OR-Tools
#            VRP expert planning K hops ahead (configs/cov_gn_bc.yaml's task), to runs/coverage/data/.
#            Recorded once; every model of that K learns from the same file.
# train:     per K, GN-MLP and GN-Linear with K core steps cloned from that dataset (configs/cov_gn_bc.yaml,
#            6,400 transitions = 3,200 Adam steps of 32 states, lr 1e-3), runs/coverage/bc_{mlp,linear}_K<K>.
# eval:      per run, `swarmgnn eval` of its best checkpoint on 100 episodes (seed 10000) beside random, idle
#            and greedy within K hops, and the VRP expert at horizon K on OR-Tools and on PyVRP (same episodes).
# after:     from the K = 13 and 19 GN-MLP policies: DAgger against the same expert (configs/cov_gn_dagger.yaml,
#            9,600 transitions; at K = 19 a second round of 12,800), and from K = 13 PPO fine-tuning
#            (configs/cov_gn_ppo.yaml, 16,000), evaluated alike.
# after-linear: the same two DAgger rounds at K = 19 from the cloned GN-Linear of each seed in SEEDS (default
#            "0"; seed S starts from bc_linear_K19_s<S> and trains with seed S; not in the default list), then a
#            third (beta from 0.15, lr 2e-4, 16,000 transitions) from the second's best.
# explore:   exploration (waypoints hidden until sensed, frontier flags, the experts plan over discovered
#            waypoints): the same record + train + eval for GN-MLP at K = EXPLORE_K (default 9).
# zero-shot: the K = ZERO_K (default 9) GN-MLP policies with 100 robots on the whole map (perimeter 12: 5,659
#            waypoints), coverage and exploration, 10 episodes, beside greedy and the PyVRP expert at the same K.
# mixed:     GN-MLP at K = ZERO_K cloned from teams of 4, 6, 8 and 10 robots at once (4,000 expert states of each,
#            runs/coverage/data/vrp_ortools_K<K>_n<N>.pt; 16,000 in all, as the 4-robot dataset), beside the same
#            model cloned from the 16,000 4-robot states; both on the 4-robot windows and zero-shot with 100
#            robots on the whole map, for each training seed in SEEDS (default "0"; not in the default list).
# timing:    scripts/coverage_timing.py: seconds per episode alone (one environment) of each policy vs K.
# seeds:     for each seed in SEEDS (default "1"), the train stage again with that training seed (the same
#            datasets: only the initialization and the order of the Adam batches change), to
#            runs/coverage/bc_{mlp,linear}_K<K>_s<SEED>, each evaluated on the same 100 episodes (policy only).
# Every run is `swarmgnn train`, resumed where it stopped; finished files are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
SG=".venv/bin/swarmgnn"
RUNS=runs/coverage
KS=${KS:-"3 5 9 13 19"}
EXPLORE_K=${EXPLORE_K:-9}
ZERO_K=${ZERO_K:-9}
CONFIG=configs/cov_gn_bc.yaml
EXPLORE=(task.options.exploration=true)
mkdir -p "$RUNS/data"
export OMP_NUM_THREADS=1

record() {  # FILE K [overrides...]
  local file=$1 k=$2; shift 2
  [ -f "$file" ] || $SG record-expert --config $CONFIG --expert vrp_ortools --transitions 16000 -o "$file" \
    task.options.horizon="$k" "$@"
}

train() {  # RUN K CORE DATASET [overrides...]: new, resumed, or skipped when finished
  local run=$1 k=$2 core=$3 data=$4; shift 4
  if [ -f "$run/train_summary.json" ]; then return 0; fi
  if [ -f "$run/checkpoints/last.pt" ]; then
    $SG train --resume "$run" --no-progress
  else
    $SG train --config $CONFIG --out "$run" --force --no-progress learner.options.dataset="$data" \
      task.options.horizon="$k" model.options.actor.steps="$k" model.options.actor.core="$core" "$@"
  fi
}

evaluate() {  # RUN NAME [eval options...]
  local run=$1 name=$2; shift 2
  [ -f "$run/eval/$name.json" ] || $SG eval "$run" --episodes 100 --checkpoint "$run/checkpoints/best.pt" --name "$name" "$@"
}

stage_record() {
  for k in $KS; do record "$RUNS/data/vrp_ortools_K$k.pt" "$k"; done
}

stage_train() {
  for k in $KS; do
    for core in mlp linear; do train "$RUNS/bc_${core}_K$k" "$k" "$core" "$RUNS/data/vrp_ortools_K$k.pt"; done
  done
}

stage_eval() {
  for k in $KS; do
    for core in mlp linear; do evaluate "$RUNS/bc_${core}_K$k" best; done
    evaluate "$RUNS/bc_mlp_K$k" vrp_ortools --policy vrp_ortools --no-baselines
    evaluate "$RUNS/bc_mlp_K$k" vrp_pyvrp --policy vrp_pyvrp --no-baselines
  done
}

seeded() {  # RUN SEED: the run folder of RUN trained with SEED (RUN itself for seed 0)
  if [ "$2" = 0 ]; then echo "$1"; else echo "$1_s$2"; fi
}
dagger() {  # CORE K FROM [SEED]: one DAgger round of the CORE policy at K from checkpoint FROM, evaluated
  local core=$1 k=$2 from=$3 seed=${4:-0}
  local run
  run=$(seeded "$RUNS/dagger_${core}_K$k" "$seed")
  [ -f "$run/train_summary.json" ] || $SG train --config configs/cov_gn_dagger.yaml --out "$run" --force \
    --no-progress task.options.horizon="$k" model.options.actor.steps="$k" model.options.actor.core="$core" \
    train.init_from="$from" seed="$seed"
  evaluate "$run" best
}
later_dagger() {  # CORE SEED ROUND BETA LR TRANSITIONS: DAgger round ROUND (2, 3) at K = 19 from round ROUND-1's best
  local core=$1 seed=$2 round=$3 beta=$4 lr=$5 transitions=$6
  local run from=dagger
  run=$(seeded "$RUNS/dagger${round}_${core}_K19" "$seed")
  [ "$round" -gt 2 ] && from="dagger$((round - 1))"
  [ -f "$run/train_summary.json" ] || $SG train --config configs/cov_gn_dagger.yaml --out "$run" --force \
    --no-progress task.options.horizon=19 model.options.actor.steps=19 model.options.actor.core="$core" \
    train.init_from="$(seeded "$RUNS/${from}_${core}_K19" "$seed")/checkpoints/best.pt" \
    learner.options.beta_start="$beta" learner.options.lr="$lr" train.total_transitions="$transitions" seed="$seed"
  evaluate "$run" best
}
second_dagger() {  # CORE [SEED]: the second round at K = 19: beta from 0.3, lr 3e-4, 12,800 transitions
  later_dagger "$1" "${2:-0}" 2 0.3 0.0003 12800
}
stage_after() {  # DAgger (K = 13, 19) and PPO (K = 13) from the cloned GN-MLP's best checkpoint
  for k in 13 19; do dagger mlp "$k" "$RUNS/bc_mlp_K$k/checkpoints/best.pt"; done
  second_dagger mlp
  local run="$RUNS/ppo_mlp_K13"
  [ -f "$run/train_summary.json" ] || $SG train --config configs/cov_gn_ppo.yaml --out "$run" --force \
    --no-progress task.options.horizon=13 model.options.actor.steps=13 \
    train.init_from="$RUNS/bc_mlp_K13/checkpoints/best.pt"
  evaluate "$run" best
}
stage_after-linear() {  # the same two DAgger rounds at K = 19 for the cloned GN-Linear of each seed in SEEDS, and a third
  for seed in ${SEEDS:-0}; do
    dagger linear 19 "$(seeded "$RUNS/bc_linear_K19" "$seed")/checkpoints/best.pt" "$seed"
    second_dagger linear "$seed"
    later_dagger linear "$seed" 3 0.15 0.0002 16000  # beta from 0.15, lr 2e-4, 16,000 transitions
  done
}
stage_explore() {
  local k=$EXPLORE_K run="$RUNS/explore_mlp_K$EXPLORE_K"
  record "$RUNS/data/explore_vrp_ortools_K$k.pt" "$k" "${EXPLORE[@]}"
  train "$run" "$k" mlp "$RUNS/data/explore_vrp_ortools_K$k.pt" "${EXPLORE[@]}"
  evaluate "$run" best
  evaluate "$run" vrp_ortools --policy vrp_ortools --no-baselines
  evaluate "$run" vrp_ortools_omniscient --policy vrp_ortools --no-baselines --set task.options.plan_targets=all
}

stage_zero-shot() {
  local map=(--agents 100 --episodes 10 --set task.options.window=1.0 --set task.options.perimeter=12)
  evaluate "$RUNS/bc_mlp_K$ZERO_K" full_map_n100 "${map[@]}"
  evaluate "$RUNS/explore_mlp_K$EXPLORE_K" full_map_n100 "${map[@]}"
  # The VRP expert on the whole map: PyVRP only (OR-Tools takes about 25 s a step there with 100 robots).
  evaluate "$RUNS/bc_mlp_K$ZERO_K" full_map_n100_vrp_pyvrp --policy vrp_pyvrp --no-baselines "${map[@]}"
  evaluate "$RUNS/explore_mlp_K$EXPLORE_K" full_map_n100_vrp_pyvrp --policy vrp_pyvrp --no-baselines "${map[@]}"
}

stage_mixed() {
  local k=$ZERO_K files=() map=(--agents 100 --episodes 10 --set task.options.window=1.0 --set task.options.perimeter=12)
  record "$RUNS/data/vrp_ortools_K$k.pt" "$k"
  for n in 4 6 8 10; do
    local file="$RUNS/data/vrp_ortools_K${k}_n$n.pt"
    [ -f "$file" ] || $SG record-expert --config $CONFIG --expert vrp_ortools --transitions 4000 -o "$file" \
      task.options.horizon="$k" task.n_agents="$n"
    files+=("$file")
  done
  for seed in ${SEEDS:-0}; do
    local single mixed
    single=$(seeded "$RUNS/bc_mlp_K$k" "$seed")
    mixed=$(seeded "$RUNS/bc_mlp_K${k}_n4-10" "$seed")
    train "$single" "$k" mlp "$RUNS/data/vrp_ortools_K$k.pt" seed="$seed"
    train "$mixed" "$k" mlp "[$(IFS=,; echo "${files[*]}")]" seed="$seed"
    for run in "$single" "$mixed"; do
      evaluate "$run" best
      evaluate "$run" full_map_n100 "${map[@]}"
    done
  done
}

stage_seeds() {
  for seed in ${SEEDS:-1}; do
    for k in $KS; do
      for core in mlp linear; do
        local run
        run=$(seeded "$RUNS/bc_${core}_K$k" "$seed")
        train "$run" "$k" "$core" "$RUNS/data/vrp_ortools_K$k.pt" seed="$seed"
        evaluate "$run" best --no-baselines
      done
    done
  done
}

stage_timing() {
  [ -f "$RUNS/timing.json" ] || .venv/bin/python scripts/coverage_timing.py "$RUNS" 5
}

stages=("$@")
[ ${#stages[@]} -eq 0 ] && stages=(record train eval after explore zero-shot timing seeds)
for stage in "${stages[@]}"; do "stage_$stage"; done
