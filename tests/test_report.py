"""`swarmgnn report` on tiny runs: a self-contained page whose images decode and whose tables hold the
eval JSON's numbers, the same tables in Markdown, the comparison of several runs, and its errors."""

import base64
import io
import json
import math
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml
from PIL import Image
from tiny_runs import TINY_DQN
from typer.testing import CliRunner

from swarmgnn.cli import app
from swarmgnn.experiment.layout import REPORT, REPORT_FILES, REPORT_MARKDOWN, RunLayout
from swarmgnn.report.command import ReportPaths


def invoke(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    text = result.stderr.strip() if result.stderr else result.output.strip()
    assert "Traceback" not in result.output
    assert len(text.splitlines()) == 1, text
    for fragment in fragments:
        assert fragment in text, text


class PageParser(HTMLParser):
    """The page's image sources, every other link or source, and its tables as rows of cell texts."""

    def __init__(self):
        super().__init__()
        self.images, self.links, self.tables = [], [], []
        self._cell = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        elif "href" in attrs or "src" in attrs:
            self.links.append(attrs.get("href") or attrs.get("src"))
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def parse_page(path: Path) -> PageParser:
    parser = PageParser()
    parser.feed(path.read_text())
    return parser


def markdown_tables(text: str) -> list[list[list[str]]]:
    """Each Markdown table as rows of cells (header first, the separator row dropped, bold removed)."""
    tables, current = [], None
    for line in text.splitlines():
        if re.fullmatch(r"\|(-+:?\|)+", line.strip()):
            continue
        if line.startswith("|"):
            cells = [c.strip().strip("*").replace("\\|", "|") for c in line.strip().strip("|").split(" | ")]
            if current is None:
                current = []
                tables.append(current)
            current.append(cells)
        else:
            current = None
    return tables


def decode_image(uri: str, mime: str) -> Image.Image:
    prefix = f"data:{mime};base64,"
    assert uri.startswith(prefix), uri[:40]
    data = base64.b64decode(uri[len(prefix) :], validate=True)
    image = Image.open(io.BytesIO(data))
    image.load()
    assert image.width > 0 and image.height > 0
    return image


def parse_mean_ci(cell: str) -> tuple[float, float, int]:
    mean, ci = cell.split(" ± ")
    return float(mean), float(ci), len(mean.partition(".")[2])


def shown_as(cell: str, stats: dict) -> bool:
    """Whether `mean ± ci` in `cell` is the JSON's mean and CI to the decimals shown."""
    mean, ci, places = parse_mean_ci(cell)
    tolerance = 0.5 * 10**-places + 1e-9
    return math.isclose(mean, stats["mean"], abs_tol=tolerance) and math.isclose(ci, stats["ci95"], abs_tol=tolerance)


def train(tmp: Path, name: str, seed: int) -> Path:
    config = tmp / f"{name}.yaml"
    config.write_text(yaml.safe_dump({**TINY_DQN, "seed": seed, "train": {**TINY_DQN["train"], "validate_every": 160}}))
    run = tmp / name
    result = invoke("train", "--config", config, "--out", run, "--no-progress")
    assert result.exit_code == 0, result.output
    return run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two tiny trained runs (seeds 0 and 1); the first evaluated at 2 and 3 robots, the second at 2."""
    tmp = tmp_path_factory.mktemp("report_runs")
    first, second = train(tmp, "first", 0), train(tmp, "second", 1)
    assert invoke("eval", first, "--episodes", 3, "--agents", "2,3").exit_code == 0
    assert invoke("eval", second, "--episodes", 3).exit_code == 0
    return first, second


def copy_run(run: Path, tmp_path: Path) -> Path:
    copy = tmp_path / run.name
    shutil.copytree(run, copy)
    return copy


def test_report_of_one_run(runs, tmp_path):
    run = copy_run(runs[0], tmp_path)
    result = invoke("report", run)
    assert result.exit_code == 0, result.output
    paths = ReportPaths(run / REPORT)
    assert paths.markdown == run / REPORT_MARKDOWN and paths.files == run / REPORT_FILES
    assert RunLayout(run).foreign_entries() == []  # the run-folder layout allows the report

    page = parse_page(paths.html)
    assert page.links == []  # nothing outside the page
    assert len(page.images) == 2
    curves, episode = decode_image(page.images[1], "image/png"), decode_image(page.images[0], "image/gif")
    assert curves.format == "PNG" and episode.format == "GIF" and episode.n_frames == 10
    assert sorted(p.name for p in paths.files.iterdir()) == ["curves.png", "episode.gif"]

    results = json.loads((run / "eval" / "trained_n2-3.json").read_text())
    eval_rows = next(t for t in page.tables if t[0][:3] == ["robots", "policy", "team return"])
    header, rows = eval_rows[0], eval_rows[1:]
    assert len(rows) == sum(len(per_policy) for per_policy in results["sizes"].values()) == 8
    for row in rows:
        stats = results["sizes"][row[0]][row[1]]
        assert shown_as(row[header.index("team return")], stats["team_return"])
        assert float(row[header.index("normalized")]) == pytest.approx(stats["normalized_return"], abs=5e-4)
        for metric in ("on_goal", "final_goal_distance", "obstacle_collisions"):
            assert shown_as(row[header.index(metric)], stats[f"metric/{metric}"])
    by_size = next(t for t in page.tables if t[0] == ["policy", "N = 2", "N = 3"])
    assert shown_as(by_size[1][2], results["sizes"]["3"]["trained"]["team_return"])

    html_tables = [t for t in page.tables if t[0][0] != "folder"]  # the facts table is a list in Markdown
    markdown = paths.markdown.read_text()
    assert markdown_tables(markdown) == html_tables
    assert "](report_files/curves.png)" in markdown and "](report_files/episode.gif)" in markdown
    assert (run / "config.yaml").read_text().strip() in markdown
    assert "task:\n  name: obstacle_avoidance" in paths.html.read_text()


def test_report_uses_the_runs_own_gif_or_none(runs, tmp_path):
    run = copy_run(runs[1], tmp_path)
    result = invoke("report", run, "--no-gif")
    assert result.exit_code == 0, result.output
    page = parse_page(run / REPORT)
    assert len(page.images) == 1  # the curves only
    decode_image(page.images[0], "image/png")
    assert not (run / REPORT_FILES / "episode.gif").exists()

    assert invoke("render", run, "-o", run / "plots" / "episode.gif").exit_code == 0
    result = invoke("report", run, "--no-gif")
    assert result.exit_code == 0, result.output
    page = parse_page(run / REPORT)
    assert decode_image(page.images[0], "image/gif").n_frames == 10
    assert "plots/episode.gif (the run&#39;s own)" in (run / REPORT).read_text()
    assert (run / REPORT_FILES / "episode.gif").read_bytes() == (run / "plots" / "episode.gif").read_bytes()


def test_report_of_two_runs_and_of_a_sweep(runs, tmp_path):
    out = tmp_path / "out" / "both.html"
    result = invoke("report", *runs, "-o", out)
    assert result.exit_code == 0, result.output
    page = parse_page(out)
    comparison = page.tables[0]
    header = comparison[0]
    assert header[:5] == ["run", "task", "model", "learner", "seed"]  # seed is the setting that differs
    assert [row[0] for row in comparison[1:]] == ["first", "second"]
    for row, run in zip(comparison[1:], runs, strict=True):
        name = "trained_n2-3" if run == runs[0] else "trained"
        stats = json.loads((run / "eval" / f"{name}.json").read_text())["sizes"]["2"]["trained"]
        assert shown_as(row[header.index("eval return")], stats["team_return"])
        assert row[header.index("eval file")] == f"{name} (N = 2)"
        assert row[header.index("transitions")] == "320"
    assert len(page.images) == 1
    decode_image(page.images[0], "image/png")
    markdown = (out.with_suffix(".md")).read_text()
    assert markdown_tables(markdown)[0] == comparison
    assert (tmp_path / "out" / "both_files" / "curves.png").is_file()

    sweep = tmp_path / "sweep"
    for run in runs:
        shutil.copytree(run, sweep / "trials" / run.name)
    (sweep / "sweep.yaml").write_text("name: tiny\n")
    result = invoke("report", sweep, "-o", tmp_path / "sweep.html")
    assert result.exit_code == 0, result.output
    sweep_page = (tmp_path / "sweep.html").read_text()
    assert "<h1>swarmgnn report: sweep (2 runs)</h1>" in sweep_page
    assert [row[0] for row in parse_page(tmp_path / "sweep.html").tables[0][1:]] == ["first", "second"]
    one_line_error(invoke("report", sweep), "--out", "several runs")


def test_bad_out_is_one_line_and_writes_nothing(runs, tmp_path):
    run = runs[0]
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    (tmp_path / "a_file").write_text("x")
    for out, fragment in [
        (tmp_path / "report.txt", "'.txt'"),
        (tmp_path, "is a folder"),
        (tmp_path / "a_file" / "r.html", "is a file"),
        (run / "other.html", "inside the run folder"),
        (run / "plots" / "report.html", "inside the run folder"),
    ]:
        one_line_error(invoke("report", run, "-o", out), "--out", fragment)
    one_line_error(invoke("report", run, "--gif-steps", 0), "--gif-steps")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before


def test_a_folder_that_is_not_a_run_is_one_line(tmp_path):
    (tmp_path / "empty").mkdir()
    one_line_error(invoke("report", tmp_path / "empty", "-o", tmp_path / "r.html"), "not a run folder")
    one_line_error(invoke("report", tmp_path / "missing", "-o", tmp_path / "r.html"), "no such folder")
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "config.yaml").write_text("name: x\n")
    one_line_error(invoke("report", tmp_path / "half", "-o", tmp_path / "r.html"), "run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "half"]


def test_the_run_layout_knows_the_report_files(tmp_path):
    layout = RunLayout(tmp_path)
    (tmp_path / REPORT).write_text("<html></html>")
    (tmp_path / REPORT_MARKDOWN).write_text("# report")
    (tmp_path / REPORT_FILES).mkdir()
    (tmp_path / REPORT_FILES / "curves.png").write_bytes(b"png")
    assert layout.foreign_entries() == []
    assert set(layout.entries()) == {tmp_path / REPORT, tmp_path / REPORT_MARKDOWN, tmp_path / REPORT_FILES}
    (tmp_path / REPORT_FILES / "notes.txt").write_text("mine")
    assert layout.foreign_entries() == [tmp_path / REPORT_FILES / "notes.txt"]


def test_a_broken_eval_file_or_checkpoint_is_one_line(runs, tmp_path):
    run = copy_run(runs[1], tmp_path)
    one_line_error(invoke("report", run, "--checkpoint", tmp_path / "none.pt"), "--checkpoint", "none.pt")
    (run / "eval" / "broken.json").write_text('{"sizes": {"2": {"trained": {}}}}')
    one_line_error(invoke("report", run), "broken.json", "not a swarmgnn eval summary")
    assert not (run / REPORT).exists()


def test_normalized_return_names_the_tasks_normalizing_expert() -> None:
    from swarmgnn.report.collect import _normalizing_expert

    assert _normalizing_expert("go_to_position") == "goal_seeking"
    assert _normalizing_expert("data_distribution") == "mst"
    assert _normalizing_expert("coverage") == "coverage_greedy"
    assert _normalizing_expert("no_such_task") == "goal_seeking"


def test_over_seeds_formats_one_two_and_more_seeds():
    from swarmgnn.report.tables import over_seeds

    assert over_seeds([]) == "-"
    assert over_seeds([2.0]) == "2.00"
    assert over_seeds([2.0, 3.0]) == "2.50 (2.00, 3.00)"  # no interval on one degree of freedom
    # mean 2, std 1, t(0.975, 2) = 4.303: half-width 4.303 / sqrt(3) = 2.48
    assert over_seeds([1.0, 2.0, 3.0], places=1, each=False) == "2.0 ± 2.5"
    assert over_seeds([1.0, 2.0, 3.0], places=1) == "2.0 ± 2.5 (1.0, 2.0, 3.0)"
