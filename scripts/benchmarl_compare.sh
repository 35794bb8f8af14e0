#!/usr/bin/env bash
# swarmgnn's PPO against BenchMARL 1.5.2's MAPPO, measured in one run (scripts/benchmarl_compare.py).
#
# Installs BenchMARL in a virtualenv of its own, outside the package (.venv-benchmarl by default,
# gitignored; BENCHMARL_VENV=DIR for another), with swarmgnn installed into it from this checkout,
# then runs the comparison there: `bash scripts/benchmarl_compare.sh [speed|train|all] [ARGS...]`
# (arguments go to benchmarl_compare.py; `--help` lists them). A re-run with nothing changed only
# compares a stamp before it measures.
#
# Versions: torch 2.13.0 first (so pip keeps the CPU build), BenchMARL 1.5.2 without its declared
# dependencies (they name torchvision and av, which pull a multi-GB CUDA build and which the code
# paths run here never import), torchrl 0.11.1 + tensordict 0.11.0 (BenchMARL 1.5.2 asks for
# torchrl >= 0.10, < 0.12), hydra-core (BenchMARL reads its YAML defaults through it), VMAS 1.5.2.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${BENCHMARL_VENV:-.venv-benchmarl}"
PY="${PYTHON:-python3}"
stamp="$VENV/.benchmarl-installed"
want="$(cat scripts/benchmarl_compare.sh pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
  pins="$VENV/constraints.txt"
  printf 'torch==2.13.0\ntorchrl==0.11.1\ntensordict==0.11.0\nvmas==1.5.2\n' > "$pins"
  pip=("$VENV/bin/python" -m pip install --quiet -c "$pins")
  "${pip[@]}" --upgrade pip
  "${pip[@]}" "torch==2.13.0"
  "${pip[@]}" "torchrl==0.11.1" "tensordict==0.11.0" hydra-core omegaconf tqdm "vmas==1.5.2"
  "${pip[@]}" --no-deps "benchmarl==1.5.2"
  "${pip[@]}" -e .
  "$VENV/bin/python" -c "import benchmarl, torchrl, tensordict, vmas, swarmgnn, torch; \
print('benchmarl', benchmarl.__version__, 'torchrl', torchrl.__version__, 'tensordict', tensordict.__version__, \
'vmas', vmas.__version__, 'torch', torch.__version__)"
  echo "$want" > "$stamp"
fi
exec "$VENV/bin/python" scripts/benchmarl_compare.py "$@"
