"""Checkpoints written by earlier versions of swarmgnn still load and evaluate to the same returns.

`tests/data/pre_typed_config_runs/` holds three tiny runs trained before the configs became typed
(DQN + gat_q on go_to_position, PPO + actor_critic MAPPO on go_to_position, DAgger +
delayed_filter on point_flocking): each run's `config.yaml`, its `checkpoints/last.pt` (payload
trimmed to the acting network; the metadata as written) and `eval/expected.json`, the output of
`swarmgnn eval RUN --no-baselines` at the time. The flocking run was trained on neighbour features
averaged over the neighbours, so its config.yaml says `features: mean` (point_flocking's default
is gym-flock's sum).
"""

import json
import shutil
from pathlib import Path

import pytest

from swarmgnn.cli import main

DATA = Path(__file__).parent / "data" / "pre_typed_config_runs"
CASES = {"dqn": ("8", "5,7"), "ppo": ("8", "5,7"), "flock": ("2", "20")}


@pytest.mark.parametrize("run", sorted(CASES))
def test_old_checkpoint_evaluates_to_recorded_returns(run: str, tmp_path: Path) -> None:
    folder = tmp_path / run
    shutil.copytree(DATA / run, folder)
    episodes, agents = CASES[run]
    code = main(["eval", str(folder), "--episodes", episodes, "--agents", agents, "--no-baselines", "--name", "now"])
    assert code == 0
    expected = json.loads((folder / "eval" / "expected.json").read_text())
    got = json.loads((folder / "eval" / "now.json").read_text())
    assert got["sizes"].keys() == expected["sizes"].keys()
    # rel 1e-4: the float32 episodes round differently from one CPU to another (on an AMD EPYC
    # min_spacing came out 1e-6 off the recorded value); a change of behaviour moves them by far more.
    for size, per_policy in expected["sizes"].items():
        for key, stats in per_policy["trained"].items():
            assert got["sizes"][size]["trained"][key]["mean"] == pytest.approx(stats["mean"], rel=1e-4, abs=1e-6), key
