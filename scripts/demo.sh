#!/usr/bin/env bash
# The main job: train GAT + DQN on go-to-position with 5 robots, then evaluate it
# against the random, idle and goal-seeking baselines and print the table. The policy
# evaluated is the best one training validated (checkpoints/best.pt), as in docs/results.
# Last, the run's report (runs/demo-t1/report.html, report.md beside it): config, eval table,
# training curves and an episode GIF of the same policy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
run="runs/demo-t1"
if [ -f "$run/checkpoints/last.pt" ]; then
  .venv/bin/swarmgnn train --resume "$run"
else
  .venv/bin/swarmgnn train --config configs/t1_go_to_position.yaml --out "$run"
fi
checkpoint="$run/checkpoints/best.pt"
[ -f "$checkpoint" ] || checkpoint="$run/checkpoints/last.pt"
.venv/bin/swarmgnn eval "$run" --episodes 100 --checkpoint "$checkpoint"
.venv/bin/swarmgnn report "$run" --checkpoint "$checkpoint"
