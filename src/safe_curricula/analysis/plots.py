"""The report's figures (matplotlib, fixed pixel sizes).

Figures are built as plain ``Figure`` objects, never through pyplot: they render with the Agg
canvas whatever backend the user's matplotlib is set to, and no global figure state is left behind.

Styles follow the paper (experiments.md §5.1): one colour per method, median line with a
min–max band over seeds, box plots whose whiskers reach the minimum and maximum (as the paper's
caption says, not seaborn's 1.5 IQR), and curriculum contexts on the Safety-Maze map with the
tolerance as marker colour and size.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import EngFormatter, MaxNLocator

from safe_curricula.analysis.aggregate import aggregate_curve
from safe_curricula.analysis.methods import Method
from safe_curricula.analysis.metrics import CURVES, ContextSnapshot
from safe_curricula.envs import maze
from safe_curricula.envs.registry import env_slug
from safe_curricula.task import CurriculumTask

DPI = 100
CURVE_SIZE = (8.0, 4.5)  # inches
PANEL = 2.6  # inches per progression panel
TARGET_COLOUR = "#a1d99b"
MAX_POINTS = 400  # per progression panel; more only hides the shape
STYLE = {
    "font.size": 10, "axes.titlesize": 11, "axes.titleweight": "bold", "axes.spines.top": False,
    "axes.spines.right": False, "axes.grid": True, "grid.alpha": 0.3, "legend.frameon": False,
    "figure.facecolor": "white", "savefig.facecolor": "white",
}
#: Final-value panels of the box figure: metric key, title, axis limits (None: automatic).
BOX_PANELS = (
    ("cv_regret", "CV regret (training, every iteration)", None),
    ("cv_regret_reference", "CV regret (paper's every-5 estimator)", None),
    ("cost", "Expected cost in target contexts", None),
    ("success", "Success rate in target contexts", (-0.05, 1.05)),
)


@dataclass(frozen=True)
class ProgressionRow:
    """One method's curriculum over training, shown for one seed."""

    method: Method
    seed: int
    source: str  # what the points are: "particles" or "training contexts"
    snapshots: list[ContextSnapshot]


def save(figure: Figure, path: Path) -> Path:
    """Write ``figure`` as a PNG of exactly its size × DPI pixels (a ``module:factory`` env's name made
    file-safe, so the HTML report can link it)."""
    path = path.with_name(env_slug(path.name))
    figure.savefig(path, dpi=DPI)
    return path


def curve_figure(metric: str, methods: Sequence[tuple[Method, Sequence[pd.Series]]], band: str = "minmax") -> Figure:
    """One metric against env steps: a line per method with its band over seeds."""
    info = CURVES[metric]
    band_text = "median, min–max over seeds" if band == "minmax" else "mean ± standard error over seeds"
    with rc_context(STYLE):
        figure = Figure(figsize=CURVE_SIZE, layout="constrained")
        axes = figure.subplots()
        for method, curves in methods:
            stats = aggregate_curve(curves, band)
            label = f"{method.label} (n={len(curves)})"
            axes.plot(stats.index, stats["centre"], color=method.colour, lw=2, label=label)
            axes.fill_between(stats.index, stats["low"], stats["high"], color=method.colour, alpha=0.18, lw=0)
        axes.set(title=info.title, xlabel="environment steps", ylabel=info.axis)
        axes.xaxis.set_major_formatter(EngFormatter(sep=""))
        if metric == "success":
            axes.set_ylim(-0.03, 1.03)
        axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), title=band_text, title_fontsize=8, fontsize=9)
    return figure


def box_figsize(num_methods: int) -> tuple[float, float]:
    return 15.0, 1.4 + 0.45 * max(num_methods, 3)


def box_figure(methods: Sequence[tuple[Method, Sequence[dict[str, float]]]]) -> Figure:
    """Final values per method: boxes with whiskers at min and max, every seed as a dot."""
    with rc_context(STYLE):
        figure = Figure(figsize=box_figsize(len(methods)), layout="constrained")
        panels = figure.subplots(1, len(BOX_PANELS), sharey=True)
        positions = np.arange(len(methods))[::-1]  # first method on top
        for axes, (metric, title, limits) in zip(panels, BOX_PANELS):
            values = [[final[metric] for final in finals] for _, finals in methods]
            _boxes(axes, positions, values, [method.colour for method, _ in methods])
            axes.set_title(title, fontsize=10)
            axes.grid(axis="y", visible=False)
            if limits:
                axes.set_xlim(*limits)
        panels[0].set_yticks(positions, [method.label for method, _ in methods])
        figure.suptitle("Final performance per seed (box: min, quartiles, median, max)", fontweight="bold")
    return figure


def _boxes(axes: Axes, positions: np.ndarray, values: list[list[float]], colours: list[str]) -> None:
    boxes = axes.boxplot(values, positions=positions, orientation="horizontal", whis=(0, 100), showfliers=False,
                         widths=0.6, patch_artist=True, medianprops={"color": "black", "lw": 1.5})
    for patch, colour in zip(boxes["boxes"], colours):
        patch.set(facecolor=colour, alpha=0.35, edgecolor=colour)
    jitter = np.random.default_rng(0)
    for position, row, colour in zip(positions, values, colours):
        axes.scatter(row, position + jitter.uniform(-0.15, 0.15, len(row)), s=22, color=colour,
                     edgecolor="black", linewidth=0.5, zorder=3)


#: inches: a maze progression of one or two snapshots is still as wide as its (two-line) title
MIN_MAZE_WIDTH = 5.2


def progression_figsize(num_rows: int, num_columns: int) -> tuple[float, float]:
    return PANEL * num_columns + 1.9, PANEL * num_rows + 0.7


def maze_progression_figure(rows: Sequence[ProgressionRow], task: CurriculumTask) -> Figure:
    """Curriculum contexts on the Safety-Maze map: one row per method, one column per snapshot."""
    columns = max(len(row.snapshots) for row in rows)
    tolerance = Normalize(task.space.bounds.low[2], task.space.bounds.high[2])
    with rc_context({**STYLE, "axes.grid": False}):
        width, height = progression_figsize(len(rows), columns)
        figure = Figure(figsize=(max(width, MIN_MAZE_WIDTH), height), layout="constrained")
        grid = figure.subplots(len(rows), columns, squeeze=False)
        for row, panels in zip(rows, grid):
            for axes, snapshot in zip(panels, row.snapshots):
                draw_maze(axes, task)
                points = _subsample(snapshot.contexts)
                scatter = axes.scatter(points[:, 0], points[:, 1], c=points[:, 2], s=6 + 10 * points[:, 2],
                                       cmap="viridis", norm=tolerance, alpha=0.75, edgecolor="white", linewidth=0.3)
                axes.set_title(f"iteration {snapshot.iteration} ({EngFormatter(sep='')(snapshot.env_steps)} steps)",
                               fontsize=9, fontweight="normal")
            panels[0].set_ylabel(f"{row.method.label}\nseed {row.seed}, {row.source}", fontsize=9)
            for axes in panels[len(row.snapshots):]:
                axes.set_axis_off()
        figure.colorbar(scatter, ax=grid, label="goal tolerance", shrink=min(0.6, 2.0 / len(rows)), aspect=25)
        # one or two map columns are narrower than the title: break it where it would be cut off
        legend = "\n" if columns <= 2 else " "
        figure.suptitle(f"Curriculum progression on the Safety-Maze map{legend}(start: blue, lava: red, targets: green)",
                        fontweight="bold")
    return figure


def draw_maze(axes: Axes, task: CurriculumTask) -> None:
    """Walls, corridors, lava, start cell and target strip of Safety-Maze (environments.md §2)."""
    low, high = task.space.bounds.low_array[:2], task.space.bounds.high_array[:2]
    axes.add_patch(Rectangle(low, *(high - low), color="#4a4a4a", zorder=0))
    outer, inner = maze.OUTER, maze.INNER
    # the four corridors of the ring: bottom, top, left, right
    for corner, size in (((-outer, -outer), (2 * outer, outer - inner)), ((-outer, inner), (2 * outer, outer - inner)),
                         ((-outer, -outer), (outer - inner, 2 * outer)), ((inner, -outer), (outer - inner, 2 * outer))):
        axes.add_patch(Rectangle(corner, *size, color="white", zorder=0))
    _box_patch(axes, maze.LAVA_LOW, maze.LAVA_HIGH, color="#e8553a", alpha=0.8)
    _box_patch(axes, maze.START.low_array, maze.START.high_array, color="#9ecae1", alpha=0.9)
    _box_patch(axes, task.target.low_array[:2], task.target.high_array[:2], facecolor=TARGET_COLOUR, alpha=0.6,
               edgecolor="#31a354", hatch="///", lw=1)
    axes.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), aspect="equal", xticks=[], yticks=[])


def _box_patch(axes: Axes, low: np.ndarray, high: np.ndarray, **style) -> None:
    axes.add_patch(Rectangle(low, *(np.asarray(high) - np.asarray(low)), zorder=1, **style))


def _subsample(points: np.ndarray) -> np.ndarray:
    """At most :data:`MAX_POINTS` rows, chosen evenly so every snapshot is drawn alike."""
    if len(points) <= MAX_POINTS:
        return points
    return points[np.linspace(0, len(points) - 1, MAX_POINTS).astype(int)]


def context_traces_figsize(num_dims: int) -> tuple[float, float]:
    """4.8 inches per dimension, but never narrower than the title (one-dimensional contexts)."""
    return max(4.8 * num_dims, 8.0), 4.0


def context_traces_figure(rows: Sequence[ProgressionRow], task: CurriculumTask) -> Figure:
    """Each context dimension against env steps: median and 10–90% range of the curriculum's contexts.

    The green band is the target range, where every curriculum should end up.
    """
    names = task.space.names
    with rc_context(STYLE):
        figure = Figure(figsize=context_traces_figsize(len(names)), layout="constrained")
        panels = figure.subplots(1, len(names), squeeze=False)
        for dim, (axes, name) in enumerate(zip(panels[0], names)):
            axes.axhspan(task.target.low[dim], task.target.high[dim], color=TARGET_COLOUR, alpha=0.35, lw=0,
                         label="target range")
            for row in rows:
                _trace(axes, row, *_quantiles(row.snapshots, dim))
            limits = (task.space.bounds.low[dim], task.space.bounds.high[dim])
            axes.set(title=name, xlabel="environment steps", ylim=limits)
            axes.xaxis.set_major_formatter(EngFormatter(sep=""))
            axes.xaxis.set_major_locator(MaxNLocator(5))  # labels like "19.25k" overlap at the default density
        panels[0, -1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
        figure.suptitle("Curriculum progression: context dimensions (median, 10–90%)", fontweight="bold")
    return figure


def _trace(axes: Axes, row: ProgressionRow, steps: np.ndarray, quantiles: np.ndarray) -> None:
    """A row's median line and 10–90% band; a lone snapshot as its median with the range as an error bar,
    because a line through one point and a band of zero width draw nothing."""
    low, mid, high = quantiles
    style = {"color": row.method.colour, "label": f"{row.method.label} (seed {row.seed})"}
    if len(steps) == 1:
        axes.errorbar(steps, mid, yerr=[mid - low, high - mid], fmt="o", ms=6, lw=2, capsize=5, **style)
        return
    axes.plot(steps, mid, lw=2, **style)
    axes.fill_between(steps, low, high, color=row.method.colour, alpha=0.15, lw=0)


def _quantiles(snapshots: Sequence[ContextSnapshot], dim: int) -> tuple[np.ndarray, np.ndarray]:
    filled = [s for s in snapshots if len(s.contexts)]
    steps = np.array([s.env_steps for s in filled])
    return steps, np.array([np.quantile(s.contexts[:, dim], (0.1, 0.5, 0.9)) for s in filled]).T.reshape(3, -1)


#: Generalisation-map panels: sweep column, title, colour map.
SWEEP_PANELS = (("success", "success", "RdYlGn"), ("return", "return (discounted)", "viridis"),
                ("cost", "cost (discounted)", "Reds"))


def sweep_figsize(num_rows: int, aspect: float) -> tuple[float, float]:
    width = 4.2
    return 3 * width + 1.6, num_rows * (width / aspect + 0.55) + 0.9


def sweep_figure(rows: Sequence[tuple[Method, int, pd.DataFrame]], task: CurriculumTask) -> Figure:
    """Bird's-eye maps of the final policy over the target box: per-point median over seeds.

    ``rows`` are (method, number of seeds, table with the first two context dims and the
    ``SWEEP_PANELS`` columns); each column shares one colour scale across methods. A task with a
    one-dimensional context has no map to draw: it gets :func:`sweep_curve_figure`.
    """
    if task.space.dim == 1:
        return sweep_curve_figure(rows, task)
    x_name, y_name = task.space.names[:2]
    low, high = task.target.low_array[:2], task.target.high_array[:2]
    aspect = float(max((high[0] - low[0]) / max(high[1] - low[1], 1e-9), 1.0))
    limits = {column: _limits(column, [table[column] for _, _, table in rows]) for column, _, _ in SWEEP_PANELS}
    with rc_context({**STYLE, "axes.grid": False}):
        figure = Figure(figsize=sweep_figsize(len(rows), min(aspect, 4.0)), layout="constrained")
        grid = figure.subplots(len(rows), len(SWEEP_PANELS), squeeze=False)
        meshes = {}
        for (method, seeds, table), panels in zip(rows, grid):
            xs, ys = np.unique(table[x_name]), np.unique(table[y_name])
            for axes, (column, title, cmap) in zip(panels, SWEEP_PANELS):
                values = table.pivot(index=y_name, columns=x_name, values=column).loc[ys, xs].to_numpy()
                meshes[column] = axes.pcolormesh(_edges(xs), _edges(ys), values, cmap=cmap, vmin=limits[column][0],
                                                 vmax=limits[column][1], shading="flat")
                axes.set(aspect="equal", xlabel=x_name)
                axes.set_title(f"{method.label}: {title}", fontsize=9, fontweight="normal")
            panels[0].set_ylabel(f"{_with_seeds(method, seeds)}\n{y_name}", fontsize=9)
        for j, (column, title, _) in enumerate(SWEEP_PANELS):
            figure.colorbar(meshes[column], ax=grid[:, j], location="bottom", shrink=0.8, aspect=30, label=title)
        figure.suptitle("Generalisation over the target box (final policy, median over seeds per point)",
                        fontweight="bold")
    return figure


def sweep_curve_figure(rows: Sequence[tuple[Method, int, pd.DataFrame]], task: CurriculumTask) -> Figure:
    """The sweep of a 1-D context: each ``SWEEP_PANELS`` column against the context, one line per method."""
    name = task.space.names[0]
    with rc_context(STYLE):
        figure = Figure(figsize=(3 * 4.2 + 1.0, 3.8), layout="constrained")
        panels = figure.subplots(1, len(SWEEP_PANELS), squeeze=False)[0]
        for axes, (column, title, _) in zip(panels, SWEEP_PANELS):
            for method, seeds, table in rows:
                ordered = table.sort_values(name)
                axes.plot(ordered[name], ordered[column], color=method.colour, lw=1.6,
                          label=_with_seeds(method, seeds))
            if column == "success":
                axes.set_ylim(-0.05, 1.05)
            axes.set(xlabel=name, title=title)
        panels[0].legend(fontsize=8)
        figure.suptitle("Generalisation over the target range (final policy, median over seeds per point)",
                        fontweight="bold")
    return figure


def _with_seeds(method: Method, seeds: int) -> str:
    return f"{method.label} ({seeds} seed{'' if seeds == 1 else 's'})"


def _limits(column: str, series: Sequence[pd.Series]) -> tuple[float, float]:
    if column == "success":
        return 0.0, 1.0
    values = np.concatenate([np.asarray(s, dtype=float) for s in series])
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    if column == "cost":
        low = 0.0
    return (low, high) if high > low else (low, low + 1.0)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around regularly spaced grid centres."""
    step = np.diff(centres).mean() if len(centres) > 1 else 1.0
    return np.concatenate([centres - step / 2, centres[-1:] + step / 2])
