#!/usr/bin/env bash
# The main job: train GAT + DQN on go-to-position with 5 robots, then evaluate it
# against the random, idle and goal-seeking baselines and print the table.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup_env.sh
run="runs/demo-t1"
if [ -f "$run/checkpoints/last.pt" ]; then
  .venv/bin/swarmgnn train --resume "$run"
else
  .venv/bin/swarmgnn train --config configs/t1_go_to_position.yaml --out "$run"
fi
.venv/bin/swarmgnn eval "$run" --episodes 100
