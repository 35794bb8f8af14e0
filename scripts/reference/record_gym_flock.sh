#!/usr/bin/env bash
# Records tests/data/gym_flock_reference.npz from gym-flock itself, in a virtualenv of its own
# (numpy<2 and gym, which swarmgnn does not use). The reference code lies in ../shared/reference/.
set -euo pipefail
cd "$(dirname "$0")/../.."
venv="${GYM_FLOCK_VENV:-/tmp/gym-flock-venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet "numpy<2" gym gymnasium matplotlib
"$venv/bin/python" scripts/reference/record_gym_flock.py \
  --reference ../shared/reference/gym-flock --out tests/data/gym_flock_reference.npz
