"""The benchmarks in `swarmgnn.bench`: each one run with the smallest settings gives the keys of
its full run (the committed docs/results/bench_NAME.json) and writes decodable result files;
the machine helper, the result writer, the integer-list parser and the command's errors."""

from __future__ import annotations

import copy
import functools
import importlib
import json
from pathlib import Path

import pytest

from swarmgnn.bench import machine
from swarmgnn.bench.results import heading, result_files, write_results
from swarmgnn.cli import main
from swarmgnn.core.errors import ConfigError
from swarmgnn.core.parsing import int_list

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# The smallest settings of each benchmark's `run_bench`: one size, budgets of 0.05 s.
TINY = {
    "dqn": {"seconds": 0.05, "replay_fill": 260},
    "ppo": {"sizes": (4,), "rollout_steps": 4, "minibatch_size": 8, "seconds": 0.05},
    "graphs": {"repeats": 1, "single": (60,), "batched": ((2, 12),), "crossover": ((1, 50),)},
    "models": {"sizes": (10,), "depths": (1,), "overhead_sizes": (20,), "seconds": 0.0},
    "flocking": {"seconds": 0.05, "rollout_sizes": ((2, 10),), "aggregation_sizes": (50,), "expert_sizes": ((2, 10),)},
    "render": {"sizes": (2,), "seconds": 0.05},
    "task_allocation": {"sizes": (2,), "seconds": 0.05},
    "coverage": {
        "sizes": (2,),
        "seconds": 0.02,
        "depths": (3,),
        "horizons": (5,),
        "full_map_vrp_steps": 0,
        "episode_envs": 2,
        "window_expert_steps": 2,
    },
    "data_distribution": {"sizes": (5,), "num_envs": 2, "seconds": 0.02},
}
PLOTS = {"graphs", "models", "coverage", "data_distribution"}


@functools.cache
def _tiny_run(bench: str) -> dict:
    return importlib.import_module(f"swarmgnn.bench.{bench}").run_bench(**TINY[bench])


def _row_keys(results: dict) -> dict[str, set[str]]:
    """Top-level key -> the keys of its rows, for every list of dicts (the tables)."""
    return {
        key: set().union(*(set(row) for row in value))
        for key, value in results.items()
        if isinstance(value, list) and value and isinstance(value[0], dict)
    }


def _nested_keys(results: dict) -> dict[str, set[str]]:
    """Top-level key -> its keys, for every dict but the machine's."""
    return {key: set(value) for key, value in results.items() if isinstance(value, dict) and key != "machine"}


@pytest.mark.parametrize(
    "bench",
    [
        pytest.param("dqn", marks=pytest.mark.slow),
        "ppo",
        "graphs",
        "models",
        "flocking",
        "render",
        "task_allocation",
        "coverage",
        "data_distribution",
    ],
)
def test_tiny_run_has_the_full_runs_keys_and_writes_its_files(bench, tmp_path):
    module = importlib.import_module(f"swarmgnn.bench.{bench}")
    results = _tiny_run(bench)
    committed = json.loads((RESULTS / f"bench_{bench}.json").read_text())
    assert set(results) == set(committed)
    assert _row_keys(results) == _row_keys(committed)
    assert _nested_keys(results) == _nested_keys(committed)
    assert set(results["machine"]) >= set(machine.machine_info())
    assert results["machine"]["load_average_after"] is not None or machine.load_average() is None

    paths = module.write(results, tmp_path / f"bench_{bench}.json")
    suffixes = [".json", ".md", ".png"] if bench in PLOTS else [".json", ".md"]
    assert [p.suffix for p in paths] == suffixes and all(p.parent == tmp_path for p in paths)
    assert json.loads(paths[0].read_text()) == json.loads(json.dumps(results))
    page = paths[1].read_text()
    assert page.startswith(f"# `swarmgnn bench {bench}`") and "Machine: " in page and "|---|" in page
    if bench in PLOTS:
        assert paths[2].read_bytes()[:8] == PNG_MAGIC
        assert f"]({paths[2].name})" in page
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)  # no temporary files


def test_graph_references_agree_with_swarmgnn():
    from swarmgnn.bench import graphs
    from swarmgnn.graphs import radius_edges

    def as_set(edge_index):
        pairs = list(map(tuple, edge_index.t().tolist()))
        assert len(pairs) == len(set(pairs)), "duplicate edges"
        return set(pairs)

    pos = graphs.positions(3, 40)
    ours = as_set(radius_edges(pos, 1.0))
    assert as_set(graphs.dense_reference(pos, 1.0)) == ours
    assert as_set(graphs.kdtree_reference(pos, 1.0)) == ours
    case = graphs._case(1, 60, repeats=1)
    assert case["edge_counts_agree"] and case["identical_to_dense"]


def test_graph_page_on_a_busy_machine_shows_cpu_times(tmp_path):
    from swarmgnn.bench import graphs

    results = copy.deepcopy(_tiny_run("graphs"))
    results["machine"]["load_average_before"] = [3.0, 0.0, 0.0]
    paths = graphs.write(results, tmp_path / "bench.json", command="swarmgnn bench graphs --repeats 1")
    page = paths[1].read_text()
    assert "    swarmgnn bench graphs --repeats 1   # writes bench.json, bench.png and this page" in page
    assert "| 1 x 60 |" in page and "other processes were running" in page.lower() and "cpu ms" in page


def test_machine_info_records_the_load_before_and_after():
    info = machine.machine_info(["scipy"])
    for key in ("platform", "processor", "cpu_count", "python", "torch", "numpy", "numba", "scipy", "torch_threads"):
        assert info[key], key
    assert info["load_average_after"] is None
    assert machine.finish(info) is info
    if machine.load_average() is not None:
        assert len(info["load_average_before"]) == len(info["load_average_after"]) == 3
    text = machine.describe(info, ["scipy"])
    assert text.startswith(f"Machine: {info['cpu_count']} CPU cores") and "scipy" in text and "\n" not in text
    assert machine.busy({**info, "load_average_before": [99.0, 0, 0]})
    assert not machine.busy({**info, "load_average_before": None, "load_average_after": None})
    # The load after a run counts the bench's own threads: one busy thread on 2 cores is not "busy".
    quiet = {**info, "cpu_count": 2, "torch_threads": 1, "load_average_before": [0.2, 0, 0]}
    assert not machine.busy({**quiet, "load_average_after": [1.05, 0, 0]})
    assert machine.busy({**quiet, "load_average_after": [2.2, 0, 0]})


def _page(results, files, command):
    return "\n".join([*heading("demo", command, files), str(results["x"])])


def _figure(results):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2), dpi=50)
    fig.subplots().plot([0, 1], [0, results["x"]])
    return fig


def test_writer_replaces_all_files_or_none(tmp_path):
    out = tmp_path / "sub" / "r.json"
    paths = write_results({"x": 1}, out, _page, "swarmgnn bench demo", _figure)
    assert paths == list(result_files(out, with_figure=True))
    assert json.loads(out.read_text()) == {"x": 1} and paths[2].read_bytes()[:8] == PNG_MAGIC
    assert "    swarmgnn bench demo   # writes r.json, r.png and this page" in paths[1].read_text()

    def broken_figure(results):
        raise RuntimeError("no figure")

    with pytest.raises(RuntimeError):
        write_results({"x": 2}, out, _page, "swarmgnn bench demo", broken_figure)
    assert json.loads(out.read_text()) == {"x": 1} and paths[1].read_text().endswith("1")
    assert sorted(p.name for p in out.parent.iterdir()) == ["r.json", "r.md", "r.png"]
    assert write_results({"x": 3}, out, _page, "c") == paths[:2]


def test_int_list():
    assert int_list("10,100,", "--sizes") == [10, 100]
    assert int_list(" 0, 3", "--n", low=0) == [0, 3]
    for text, words in (("x", "integers"), ("", "at least one"), ("1,0", ">= 1"), ("2.5", "integers")):
        with pytest.raises(ConfigError, match=words) as err:
            int_list(text, "--sizes")
        assert err.value.field == "--sizes" and str(err.value).startswith("--sizes: ") and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "args,field",
    [
        (["ppo", "--seconds", "0"], "--seconds"),
        (["ppo", "--sizes", "x"], "--sizes"),
        (["graphs", "--threads", "0"], "--threads"),
        (["graphs", "--repeats", "0"], "--repeats"),
        (["models", "--depths", "1,-2"], "--depths"),
        (["flocking", "--seconds", "-1"], "--seconds"),
        (["render", "--sizes", "0"], "--sizes"),
        (["task_allocation", "--threads", "0"], "--threads"),
        (["dqn", "--out", "results.md"], "--out"),
    ],
)
def test_bad_options_are_one_line_errors(args, field, capsys):
    assert main(["bench", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {field}: ") and err.count("\n") == 1 and "Traceback" not in err


def test_command_writes_the_files_and_names_itself(tmp_path, capsys):
    out = tmp_path / "m.json"
    args = ["models", "--sizes", "10", "--depths", "1", "--overhead-sizes", "20", "--seconds", "0.01"]
    assert main(["bench", *args, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"written {out}" in printed and f"written {out.with_suffix('.png')}" in printed
    page = out.with_suffix(".md").read_text()
    assert f"swarmgnn bench {' '.join(args)} --threads 1 --out {out}" in page
    assert json.loads(out.read_text())["latency"][0]["N"] == 10


def test_render_reference_crops_are_centred_on_their_robots():
    from swarmgnn.bench import render

    reference = render.VmasCrops(render.MATCHED_FRAME)
    crops = reference.crops()
    assert crops.shape == (render.N_ROBOTS, 3, render.SIZE, render.SIZE) and crops.dtype.name == "float32"
    centre = crops[:, :, render.SIZE // 2 - 1 : render.SIZE // 2 + 1, render.SIZE // 2 - 1 : render.SIZE // 2 + 1]
    # VMAS draws robots blue at half opacity: blue stays ahead of red over any background here.
    assert (centre[:, 2] >= centre[:, 0] + 0.1).all()


def test_ppo_page_shows_the_benchmarl_comparison_beside_it(tmp_path):
    """bench ppo's page carries the iteration figures of ppo_vs_benchmarl.json when it lies beside the page."""
    from swarmgnn.bench import ppo

    results = json.loads((RESULTS / "bench_ppo.json").read_text())
    alone = ppo.write(results, tmp_path / "bench_ppo.json")[1].read_text()
    assert "swarmgnn / BenchMARL" not in alone
    comparison = json.loads((RESULTS / "ppo_vs_benchmarl.json").read_text())
    (tmp_path / "ppo_vs_benchmarl.json").write_text(json.dumps(comparison))
    page = ppo.write(results, tmp_path / "bench_ppo.json")[1].read_text()
    for row in comparison["speed"]["rows"]:
        assert f"| {row['label']} | {row['num_envs']} |" in page
        assert f"**{row['iteration_ratio']:.2f}**" in page
