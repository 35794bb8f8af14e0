#!/usr/bin/env bash
# Imitation on T2 (flocking, 5 robots) with the potential-field expert, behind docs/results/imitation.md:
# DAgger (configs/dagger_t2.yaml: 8 rounds of 1600 expert labels, 300 Adam steps each) and BC
# (configs/bc_t2.yaml: 2400 Adam steps) on expert datasets of 1600, 4800 and 12800 states, 3 seeds;
# two runs at a time, one torch thread each. Then evaluation (100 episodes, with the baselines and the
# expert) and the page's JSON and plot. A run whose folder holds train_summary.json is not redone.
# "long": BC on the 12800-state datasets with 4x the Adam steps (9600), and DAgger with 4x (seed 0).
# Usage: bash scripts/run_imitation_results.sh [train|long|eval|report|all]   (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
OUT=runs/imitation
SEEDS="0 1 2"
SIZES="1600 4800 12800"
mkdir -p "$OUT"
if [ "$what" = train ] || [ "$what" = all ]; then
  for s in $SEEDS; do  # expert datasets: the first L states of the expert's episodes, seed s
    for L in $SIZES; do
      [ -f "$OUT/expert-$L-seed$s.pt" ] || .venv/bin/swarmgnn record-expert --config configs/bc_t2.yaml \
        --expert potential_field --transitions "$L" --seed "$((100 + s))" -o "$OUT/expert-$L-seed$s.pt"
    done
  done
  jobs=""
  for s in $SEEDS; do
    jobs="$jobs
dagger 0 $s"
    for L in $SIZES; do jobs="$jobs
bc $L $s"; done
  done
  echo "$jobs" | grep . | xargs -P 2 -L 1 sh -c '
    if [ "$0" = dagger ]; then run="'$OUT'/dagger-seed$2"; extra=""; else
      run="'$OUT'/bc-$1-seed$2"; extra="learner.options.dataset='$OUT'/expert-$1-seed$2.pt"; fi
    [ -f "$run/train_summary.json" ] && exit 0
    .venv/bin/swarmgnn train --config "configs/$0_t2.yaml" "seed=$2" $extra --out "$run" --no-progress \
      > "$run.log" 2>&1 || echo "failed: $run"'
fi
if [ "$what" = long ] || [ "$what" = all ]; then  # BC on the largest dataset with 4x the Adam steps
  for s in $SEEDS; do echo "$s"; done | xargs -P 2 -I{} sh -c '
    run="'$OUT'/bclong-12800-seed{}"
    [ -f "$run/train_summary.json" ] && exit 0
    .venv/bin/swarmgnn train --config configs/bc_t2.yaml "seed={}" train.total_transitions=19200 \
      train.validate_every=4800 "learner.options.dataset='$OUT'/expert-12800-seed{}.pt" --out "$run" --no-progress \
      > "$run.log" 2>&1 || echo "failed: $run"'
  run="$OUT/daggerlong-seed0"  # ... and DAgger with 4x the Adam steps (1200 per round), seed 0 only
  [ -f "$run/train_summary.json" ] || .venv/bin/swarmgnn train --config configs/dagger_t2.yaml seed=0 \
    learner.options.updates_per_round=1200 --out "$run" --no-progress > "$run.log" 2>&1 || echo "failed: $run"
fi
if [ "$what" = eval ] || [ "$what" = all ]; then
  for run in "$OUT"/dagger-seed* "$OUT"/daggerlong-seed* "$OUT"/bc-*-seed* "$OUT"/bclong-*-seed*; do
    [ -f "$run/train_summary.json" ] || continue
    [ -f "$run/eval/trained.json" ] || .venv/bin/swarmgnn eval "$run" --episodes 100 --no-baselines > /dev/null
  done
  run="$OUT/dagger-seed0"  # the expert and the baselines on the same 100 episodes
  [ -f "$run/eval/potential_field.json" ] || .venv/bin/swarmgnn eval "$run" --episodes 100 --policy potential_field
  for s in $SEEDS; do  # ... and on each seed's 32 validation episodes (seed + 1,000,000), for the curves
    run="$OUT/dagger-seed$s"
    [ -f "$run/eval/validation_episodes.json" ] || .venv/bin/swarmgnn eval "$run" --episodes 32 \
      --seed "$((1000000 + s))" --policy potential_field --name validation_episodes > /dev/null
  done
fi
if [ "$what" = report ] || [ "$what" = all ]; then
  .venv/bin/python scripts/imitation_report.py "$OUT" docs/results
fi
