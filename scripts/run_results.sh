#!/usr/bin/env bash
# Trains every run behind docs/results (two at a time, one torch thread each): first the
# lines that start a run (--config), then the lines that continue one (--resume).
# Usage: bash scripts/run_results.sh [runs-file]
set -euo pipefail
cd "$(dirname "$0")/.."
list="${1:-scripts/results_runs.txt}"
for kind in --config --resume; do
  grep -e "^$kind" "$list" | xargs -P 2 -I{} sh -c '.venv/bin/swarmgnn train {} --no-progress > /dev/null 2>&1 || echo "failed: {}"' || true
done
