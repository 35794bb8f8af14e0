"""Coverage episodes rendered through `swarmgnn render` (the waypoint graph, the robots and their
routes), and `swarmgnn bench coverage --quick` (its tables, their keys and ratios)."""

import json

import imageio.v3 as iio
import numpy as np
import pytest
import yaml

from swarmgnn.cli import main
from swarmgnn.envs.registry import make_task
from swarmgnn.experiment.render import waypoint_view

RED, GREEN, LIGHT_BLUE = (214, 39, 40), (44, 160, 44), (135, 206, 250)  # tab:red, tab:green, lightskyblue


def _pixels_near(frame: np.ndarray, colour: tuple[int, int, int], tolerance: int = 24) -> int:
    """How many pixels of `frame` `[H, W, 3]` are within `tolerance` of `colour` in every channel."""
    return int((np.abs(frame.astype(int) - np.array(colour)).max(axis=-1) <= tolerance).sum())


def _coverage_run(tmp_path, steps: int, **options):
    run = tmp_path / "run"
    run.mkdir()
    config = {
        "name": "coverage_render",
        "task": {"name": "coverage", "n_agents": 3, "num_envs": 1, "max_steps": steps, "options": options},
        "model": {"name": "actor_critic"},
        "learner": {"name": "ppo"},
    }
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    return run


def test_render_draws_the_waypoint_graph_robots_and_routes(tmp_path):
    steps = 6
    run, gif = _coverage_run(tmp_path, steps), tmp_path / "coverage.gif"
    assert main(["render", str(run), "-o", str(gif), "--policy", "coverage_greedy"]) == 0
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] == steps and frames.shape[-1] == 3
    first, last = frames[0], frames[-1]
    assert _pixels_near(first, RED) > 100  # the unvisited points of interest
    assert _pixels_near(first, LIGHT_BLUE) > 100  # the other waypoints
    assert _pixels_near(first, GREEN) > 20  # the robots
    assert _pixels_near(last, RED) < _pixels_near(first, RED)  # the greedy team visits some
    # The view holds the window's waypoints (hundreds of metres), not the VMAS arena: the drawing
    # fills the frame rather than one dot.
    drawn = (first.astype(int).sum(-1) < 600).nonzero()
    assert np.ptp(drawn[0]) > 0.6 * first.shape[0] and np.ptp(drawn[1]) > 0.6 * first.shape[1]


def test_waypoint_view_holds_each_motion_edge_once_between_known_waypoints():
    options = {"map": "lattice", "map_size": (6, 7), "window": 1.0, "perimeter": None, "cell_size": 2.0}
    env = make_task("coverage", num_envs=2, n_agents=2, seed=0, **options)
    env.reset(seed=0)
    state = env.state()
    view = waypoint_view(state)
    assert view is not None and view.pos.shape == (42, 2) and view.known.all()
    assert len(view.edges) == 6 * 6 + 5 * 7 and (view.edges[:, 0] < view.edges[:, 1]).all()
    assert view.spacing() == pytest.approx(2.0)
    assert (view.unvisited == state["unvisited"][0].numpy()[state["node_valid"][0].numpy()]).all()
    hidden = dict(state, known=state["known"].clone())
    hidden["known"][0, 0] = False  # a corner waypoint: its two edges go
    assert len(waypoint_view(hidden).edges) == len(view.edges) - 2 and waypoint_view(hidden).known.sum() == 41
    assert waypoint_view({"pos": state["pos"]}) is None  # no waypoint graph: the VMAS tasks' scenes


ROW_KEYS = {
    "env": {"num_envs", "n_robots", "graph", "ms_per_step", "steps_per_s", "vs_bare_env"},
    "policy": {
        "model",
        "K",
        "n_robots",
        "nodes",
        "edges",
        "params",
        "act_ms",
        "ms_per_step",
        "faster_than_coverage_greedy",
        "faster_than_vrp_ortools",
        "faster_than_vrp_pyvrp",
    },
    "episodes": {
        "model",
        "K",
        "num_envs",
        "n_robots",
        "max_steps",
        "nodes_per_env",
        "ms_per_episode",
        "whole_graph_ms_per_episode",
        "vs_whole_graph",
        "faster_than_vrp_ortools",
        "faster_than_vrp_pyvrp",
    },
    "experts": {
        "expert",
        "setting",
        "num_envs",
        "n_robots",
        "horizon",
        "steps",
        "ms_per_step",
        "ms_per_env_step",
        "solves",
        "failures",
        "solve_ms_per_solve",
        "solve_share",
        "vs_greedy",
    },
}


def test_quick_bench_writes_the_tables_and_ratios(tmp_path, capsys):
    out = tmp_path / "bench_coverage.json"
    assert main(["bench", "coverage", "--quick", "--seconds", "0.02", "--out", str(out)]) == 0
    assert f"written {out.with_suffix('.png')}" in capsys.readouterr().out
    results = json.loads(out.read_text())
    assert set(results) == {"machine", "threads", "seconds", "full_map", *ROW_KEYS}
    for table, keys in ROW_KEYS.items():
        assert all(set(row) == keys for row in results[table]), table
    assert [(r["num_envs"], r["graph"]) for r in results["env"]] == [(64, False), (64, True), (256, False), (256, True)]
    assert [(r["model"], r["K"]) for r in results["policy"]] == [
        ("GN-MLP", 3),
        ("GN-MLP", 5),
        ("GN-Linear", 3),
        ("GN-Linear", 5),
    ]
    policy = results["policy"][0]
    assert policy["n_robots"] == 100 and policy["nodes"] == 5_659 + 100
    assert policy["faster_than_vrp_ortools"] is None  # --quick runs no VRP expert on the full map
    episodes = {(r["model"], r["K"]): r for r in results["episodes"]}
    assert list(episodes) == [(r["model"], r["K"]) for r in results["policy"]]
    assert all(r["num_envs"] == 8 and r["max_steps"] == 50 and 200 <= r["nodes_per_env"] for r in episodes.values())
    ortools_ms = next(r["ms_per_env_step"] for r in results["experts"] if r["expert"] == "vrp_ortools")
    at_5 = episodes[("GN-MLP", 5)]
    assert at_5["faster_than_vrp_ortools"] == pytest.approx(ortools_ms * 50 / at_5["ms_per_episode"])
    assert episodes[("GN-MLP", 3)]["faster_than_vrp_ortools"] is None  # no expert measured at horizon 3
    settings = [(r["expert"], r["setting"], r["horizon"]) for r in results["experts"]]
    assert settings == [
        ("coverage_greedy", "windows", 5),
        ("vrp_ortools", "windows", 5),
        ("vrp_pyvrp", "windows", 5),
        ("coverage_greedy", "full map", 19),
    ]
    ortools = results["experts"][1]
    assert ortools["solves"] >= ortools["num_envs"] and ortools["failures"] == 0 and 0 < ortools["solve_share"] <= 1
    assert results["experts"][0]["vs_greedy"] == 1.0 and results["experts"][0]["solves"] is None
    page = out.with_suffix(".md").read_text()
    assert page.startswith("# `swarmgnn bench coverage`") and "| GN-Linear | 5 |" in page and "not run" in page


@pytest.mark.parametrize("option", ["--full-map-vrp-steps=-1", "--episode-envs=0"])
def test_bad_bench_options_are_one_line_errors(capsys, option):
    assert main(["bench", "coverage", option]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {option.split('=')[0]}: ") and err.count("\n") == 1
