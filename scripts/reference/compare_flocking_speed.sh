#!/usr/bin/env bash
# Env + centralized expert speed, swarmgnn against gym-flock, interleaved (gym-flock, swarmgnn,
# gym-flock, ...) on one thread each: gym-flock at N = 100 and 1,000 (one environment, numpy),
# swarmgnn at 64 x 100, 1 x 1,000 and 16 x 1,000. Prints one JSON line per measurement and the
# load before and after. Usage: scripts/reference/compare_flocking_speed.sh [ROUNDS] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-3}"
seconds="${2:-5}"
venv="${GYM_FLOCK_VENV:-/tmp/gym-flock-venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet "numpy<2" gym gymnasium matplotlib
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for round in $(seq "$rounds"); do
  (cd scripts/reference && "$venv/bin/python" gym_flock_speed.py --reference ../../../shared/reference/gym-flock \
    --sizes 100,1000 --seconds "$seconds" 2>/dev/null)
  .venv/bin/python -c "
import json, torch
from swarmgnn.bench.flocking import expert_speed
torch.set_num_threads(1)
for b, n in ((64, 100), (1, 1000), (16, 1000)):
    print(json.dumps({'side': 'swarmgnn', 'round': $round, **expert_speed(b, n, $seconds)}), flush=True)
"
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
