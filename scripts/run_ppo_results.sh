#!/usr/bin/env bash
# Trains the PPO runs behind docs/results/ppo.md, two at a time (one torch thread each), then
# evaluates them and writes the page's tables, JSON and plots. A run whose folder already holds
# train_summary.json is not trained again.
# Usage: bash scripts/run_ppo_results.sh [train|report|all]   (default: all)
set -euo pipefail
cd "$(dirname "$0")/.."
what="${1:-all}"
# Order = priority: seed 0 of every (task, mode) first, then more seeds.
RUNS="
t1 ippo 0
t1 mappo 0
t2 ippo 0
t2 mappo 0
nav ippo 0
nav mappo 0
t1 ippo 1
t2 ippo 1
nav ippo 1
t1 ippo 2
t2 ippo 2
nav ippo 2
t1 mappo 1
t2 mappo 1
nav mappo 1
t1 mappo 2
t2 mappo 2
nav mappo 2
t1 mappo_team 0
"
if [ "$what" != report ]; then
  echo "$RUNS" | grep . | xargs -P 2 -L 1 sh -c '
    run="runs/ppo-$0-$1-seed$2"
    [ -f "$run/train_summary.json" ] && exit 0
    .venv/bin/swarmgnn train --config "configs/ppo_$0_$1.yaml" "seed=$2" --out "$run" --no-progress \
      > /dev/null 2>&1 || echo "failed: $run"'
fi
if [ "$what" != train ]; then
  .venv/bin/python scripts/make_ppo_results.py
fi
