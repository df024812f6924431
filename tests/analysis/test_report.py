"""The report renders every figure at its size, the tables and the self-contained page."""

import csv
import re
import struct

import numpy as np
import pytest
from analysis_support import write_run
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection

from safe_curricula.analysis import plots
from safe_curricula.analysis.methods import Method
from safe_curricula.analysis.metrics import CURVES, ContextSnapshot
from safe_curricula.analysis.report import build_report, progression_iterations, snapshot_selection
from safe_curricula.envs.registry import curriculum_task

METHODS = {"scg": (1.0, 0.5), "currot": (2.0, 3.0), "default": (4.0,)}  # per method: one scale per seed


def png_size(path):
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", header[16:24])


def pixels(figsize):
    return tuple(round(side * plots.DPI) for side in figsize)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    runs = tmp_path_factory.mktemp("runs")
    for curriculum, scales in METHODS.items():
        for seed, scale in enumerate(scales, start=1):
            write_run(runs, curriculum, seed, scale=scale, particles=curriculum != "default")
    return build_report(runs, tmp_path_factory.mktemp("report"), reps=200)


def test_every_figure_is_written_at_its_size(report):
    names = {path.name: path for path in report.figures}
    expected = {**{f"maze-{metric}.png": pixels(plots.CURVE_SIZE) for metric in CURVES},
                "maze-final.png": pixels(plots.box_figsize(len(METHODS))),
                "maze-progression.png": pixels(plots.progression_figsize(len(METHODS), 2))}
    assert set(names) == set(expected)
    for name, size in expected.items():
        assert names[name].stat().st_size > 10_000, name  # drawn, not blank
        assert png_size(names[name]) == size, name


def test_tables_hold_every_method_with_hand_computed_values(report):
    markdown = report.markdown.read_text()
    for label in ("SCG", "CRT", "DEF"):
        assert f"| {label} |" in markdown
    # SCG seeds: CV regret 3.5 and 1.75 -> mean 2.62 ± 0.875; DEF has one seed, no error bar
    assert "| SCG | 2 (2 at zero cost) | 0.562 ± 0.187 | -20 ± 0 | 0 ± 0 | 2.62 ± 0.875 |" in markdown
    assert "| DEF | 1 (1 at zero cost) | 1 | -20 | 0 | 14 |" in markdown
    assert "| SCG | 2 (2 at zero cost) | 0.562 [0.375, 0.75] | -20 [-20, -20] | 0 [0, 0] | 2.62 [1.75, 3.5] |" in markdown
    assert "IQM [95% stratified-bootstrap CI]" in markdown and report.warnings == []
    # all at zero cost; CRT and DEF reach success 1, and CRT has the lower CV regret of the two
    assert "| CRT | ✓ | ✓ | ✓ |" in markdown and "| DEF | ✓ | ✓ | – |" in markdown and "| SCG | ✓ | – | – |" in markdown


def test_the_page_embeds_every_figure(report):
    page = report.html.read_text()
    assert page.count("data:image/png;base64,") == len(report.figures)
    assert "src=\"maze-" not in page  # nothing links to a file beside it


def test_a_linked_page_shows_every_figure_from_beside_it(tmp_path):
    runs = tmp_path / "runs"
    for seed in (1, 2):
        write_run(runs, "scg", seed, scale=1.0, particles=True)
    linked = build_report(runs, tmp_path / "report", reps=50, link_figures=True)
    page = linked.html.read_text()
    assert "base64" not in page
    assert sorted(re.findall(r'src="([^"]+)"', page)) == sorted(path.name for path in linked.figures)
    assert all((linked.out_dir / path.name).is_file() for path in linked.figures)


def test_per_run_csv(report):
    with report.csv.open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 5 and {row["method"] for row in rows} == {"SCG", "CRT", "DEF"}
    scg_seed_2 = next(row for row in rows if row["method"] == "SCG" and row["seed"] == "2")
    assert float(scg_seed_2["cv_regret"]) == pytest.approx(1.75)


def test_damaged_snapshots_and_unknown_envs_only_cost_their_figure(tmp_path):
    write_run(tmp_path / "runs", "scg", 1)
    broken = write_run(tmp_path / "runs", "currot", 1)
    (broken / "curriculum" / "iteration-0004.npz").write_bytes(b"not a zip")
    write_run(tmp_path / "runs", "scg", 1, env="hopscotch")
    report = build_report(tmp_path / "runs", tmp_path / "report", band="se", reps=50)
    assert any(broken.name in w and "iteration-0004.npz" in w for w in report.warnings), report.warnings
    assert any("env 'hopscotch' is not registered" in w for w in report.warnings), report.warnings
    names = {path.name for path in report.figures}
    assert {"maze-progression.png", "hopscotch-final.png"} <= names and "hopscotch-progression.png" not in names


def progression_row(task, iterations):
    """SCG seed 1 with 50 uniform contexts at each of ``iterations`` (100 env steps an iteration)."""
    rng = np.random.default_rng(0)
    snapshots = [ContextSnapshot(i, 100 * i, rng.uniform(task.space.bounds.low, task.space.bounds.high, (50, 3)))
                 for i in iterations]
    return plots.ProgressionRow(Method(("maze", "scg"), "SCG", "red", (0,)), 1, "particles", snapshots)


def test_context_traces_for_envs_without_a_map(tmp_path):
    task = curriculum_task("maze")
    row = progression_row(task, (2, 4, 6))
    path = plots.save(plots.context_traces_figure([row], task), tmp_path / "traces.png")
    assert png_size(path) == pixels(plots.context_traces_figsize(3))


def test_a_single_snapshot_shows_as_its_median_with_its_range(tmp_path):
    """A short run with one snapshot: a line through one point would leave every panel empty."""
    task = curriculum_task("maze")
    row = progression_row(task, (200,))
    figure = plots.context_traces_figure([row], task)
    contexts = row.snapshots[0].contexts
    for dim, axes in enumerate(figure.axes):
        [marker] = [line for line in axes.lines if line.get_marker() == "o"]
        low, median, high = np.quantile(contexts[:, dim], (0.1, 0.5, 0.9))
        assert (marker.get_xdata()[0], marker.get_ydata()[0]) == (20_000, pytest.approx(median))
        [bar] = [c for c in axes.collections if isinstance(c, LineCollection)]
        assert np.asarray(bar.get_segments()[0])[:, 1] == pytest.approx([low, high])
    assert png_size(plots.save(figure, tmp_path / "one.png")) == pixels(plots.context_traces_figsize(3))


def test_the_maze_progression_of_a_single_snapshot_keeps_its_title_inside_the_figure():
    """One map panel is narrower than the one-line title: the title would be cut at both ends."""
    task = curriculum_task("maze")
    figure = plots.maze_progression_figure([progression_row(task, (200,))], task)
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    title = figure._suptitle.get_window_extent(canvas.get_renderer())
    assert 0 <= title.x0 and title.x1 <= figure.bbox.width


def test_snapshot_selection_favours_early_training():
    assert snapshot_selection(list(range(5, 505, 5)), 4) == [5, 25, 110, 500]
    assert snapshot_selection([5, 10], 4) == [5, 10]
    assert snapshot_selection([], 4) == []


def test_progression_uses_the_papers_iterations_when_the_run_has_them():
    assert progression_iterations(list(range(5, 505, 5))) == [10, 50, 100, 450]
    assert progression_iterations(list(range(5, 105, 5))) == snapshot_selection(list(range(5, 105, 5)), 4)


def write_sweep(run_dir, success_left, success_right):
    """A sweep.csv whose success is ``success_left`` for g_x < 0 and ``success_right`` elsewhere."""
    lines = ["goal_x,goal_y,tolerance,success,return,cost,length"]
    for x in np.linspace(-7, 7, 25):
        for y in np.linspace(5, 7, 5):
            success = success_left if x < 0 else success_right
            lines.append(f"{x},{y},1.0,{success},{-50.0 if success else -86.6},{0.0 if x < 0 else 0.25},100")
    (run_dir / "sweep.csv").write_text("\n".join(lines) + "\n")


def test_generalisation_maps_take_the_per_point_median_over_seeds(tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr("safe_curricula.analysis.report.sweep_figure",
                        lambda rows, task: drawn.extend(rows) or plots.sweep_figure(rows, task))
    for seed, (left, right) in enumerate([(1, 0), (1, 1), (0, 1)], start=1):
        write_sweep(write_run(tmp_path / "runs", "scg", seed), left, right)
    write_run(tmp_path / "runs", "currot", 1)  # no sweep: left out of the figure, not an error
    broken = write_run(tmp_path / "runs", "default", 1)
    (broken / "sweep.csv").write_text("goal_x,goal_y,success\n1,2")
    report = build_report(tmp_path / "runs", tmp_path / "report", reps=20)
    [(method, seeds, table)] = drawn
    assert method.label == "SCG" and seeds == 3 and len(table) == 125
    assert (table["success"] == 1).all() and (table.loc[table["goal_x"] < 0, "cost"] == 0).all()
    assert [w for w in report.warnings if "generalisation" in w] == [
        f"run '{broken.name}': sweep.csv is truncated (its last line is incomplete); left out of the generalisation figure"]
    [figure] = [p for p in report.figures if p.name == "maze-generalisation.png"]
    assert png_size(figure) == pixels(plots.sweep_figsize(1, 4.0))
