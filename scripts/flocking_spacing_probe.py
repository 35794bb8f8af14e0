"""Run the swarmgnn CLI with cohesive flocking experts of other spacings registered beside
`flocking_cohesive` (spacing 0.7): `flocking_cohesive_s{S}` for each S given, the centralized expert
with its potential's minimum at S times the communication radius.

    .venv/bin/python scripts/flocking_spacing_probe.py 0.5,0.6 -- train --config configs/flocking_k3.yaml \
        learner.options.expert=flocking_cohesive_s0.5 ...

docs/results/flocking_delayed.md, "A cohesive teacher", chose the spacing with it.
"""

from __future__ import annotations

import sys
from functools import partial

from swarmgnn.cli import main
from swarmgnn.experts import EXPERTS
from swarmgnn.experts.flocking import CentralizedFlockingExpert


def register(spacings: list[float]) -> None:
    for spacing in spacings:
        expert = partial(CentralizedFlockingExpert, spacing=spacing)
        EXPERTS.register(f"flocking_cohesive_s{spacing:g}", f"flocking_central, potential minimum at {spacing:g} r")(
            lambda action_space, seed, make=expert: make(action_space)
        )


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[2] != "--":
        sys.exit("usage: flocking_spacing_probe.py S1,S2,... -- SWARMGNN_ARGS...")
    try:
        spacings = [float(s) for s in sys.argv[1].split(",")]
    except ValueError:
        sys.exit(f"error: spacings: a comma-separated list of numbers in (0, 1], got {sys.argv[1]!r}")
    register(spacings)
    sys.exit(main(sys.argv[3:]))
