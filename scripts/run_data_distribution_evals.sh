#!/bin/bash
# Evaluations of a data_distribution run for docs/results/data_distribution.md (seed 10000, the
# baselines' test episodes): 40 robots (32 episodes), zero-shot team sizes, random-walk robots,
# other transmit powers, flocking robots. Usage: bash scripts/run_data_distribution_evals.sh RUN [quick]
set -euo pipefail
cd "$(dirname "$0")/.."
RUN=$1
E=".venv/bin/swarmgnn eval $RUN --no-baselines --checkpoint $RUN/checkpoints/last.pt"
$E --episodes 32 --name n40
$E --episodes 16 --agents 20,80 --name sizes
[ "${2:-}" = quick ] && exit 0
$E --episodes 4 --agents 160 --name n160
$E --episodes 16 --name random_walk --set task.options.mobility=random_walk
$E --episodes 16 --name power_4 --set task.options.power=4.0
$E --episodes 16 --name power_0.64 --set task.options.power=0.64
$E --episodes 16 --name flocking --set task.options.mobility=flocking --set task.options.max_speed=5.0
