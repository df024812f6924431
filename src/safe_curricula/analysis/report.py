"""The report over a directory of runs: PNG figures, a markdown table and one self-contained HTML page.

Every env gets its own section (scores of different envs are never pooled). The HTML embeds
its figures, so the page can be mailed or archived on its own; the PNGs and ``report.md`` sit
beside it for slides and notes, and ``final_metrics.csv`` holds the per-run numbers behind the
tables for a user's own tools. A report kept with its PNGs (a committed study's) can link them
instead (``link_figures``): embedded, each figure is stored twice, once in base64.
"""

from __future__ import annotations

import base64
import csv
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from safe_curricula.analysis.aggregate import (
    BANDS,
    BOOTSTRAP_REPS,
    SUCCESS_TOLERANCE,
    Estimate,
    estimate,
    headline_checks,
)
from safe_curricula.analysis.load import LoadedRuns, Run, RunDataError, load_runs, read_sweep
from safe_curricula.analysis.methods import Method, methods_of_configs, select_methods
from safe_curricula.analysis.study import StudyRuns
from safe_curricula.analysis.metrics import CURVES, curriculum_contexts, final_metrics, run_curves, summary_mismatches
from safe_curricula.analysis.plots import (
    ProgressionRow,
    box_figure,
    context_traces_figure,
    curve_figure,
    maze_progression_figure,
    save,
    sweep_figure,
)
from safe_curricula.envs.registry import get_env_spec
from safe_curricula.errors import UserError
from safe_curricula.experiment.io import storage

PAPER_ENVS = ("maze", "goal", "push")
MAP_ENV = "maze"  # the env whose progression is drawn on its map
PROGRESSION_COLUMNS = 4  # snapshots per method on the maze map, as in the paper's Fig. 3
PAPER_PROGRESSION = (10, 50, 100, 450)  # the iterations of the paper's Safety-Maze progression figure
#: Table columns: metric key and heading, shown as median [range], mean ± SE and IQM [95% CI].
TABLE_METRICS = (
    ("success", "success"), ("return", "return"), ("cost", "cost"), ("cv_regret", "CV regret"),
    ("cv_regret_reference", "CV regret (every-5)"), ("cv_regret_eval", "CV regret (eval)"),
)

METRIC_NOTE = ("Values at the last evaluation on the fixed target contexts (stochastic policy, discounted return and "
               "cost); CV regret is the total at the end of training: every iteration, the paper's every-5 "
               "estimator, and over target-context evaluations. \"seeds\" counts runs and those with exactly "
               "zero final target cost.")
CSS = """body{font-family:system-ui,sans-serif;margin:2em auto;padding:0 24px;max-width:1500px;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:14px}th,td{padding:4px 10px;border-bottom:1px solid #ddd;
text-align:right}th:first-child,td:first-child{text-align:left}thead th{background:#f3f3f3}
.curves{display:grid;grid-template-columns:repeat(auto-fill,minmax(560px,1fr));gap:8px}figure{margin:0 0 12px}
img{max-width:100%;height:auto}.meta{color:#666}
li{color:#8a5a00}"""


@dataclass
class MethodRuns:
    """The runs of one method in one env, with their curves and final values."""

    method: Method
    runs: list[Run]
    curves: list[dict] = field(default_factory=list)
    finals: list[dict] = field(default_factory=list)


@dataclass(frozen=True)
class Table:
    """A table as text cells, rendered both as markdown and as HTML."""

    title: str
    header: list[str]
    rows: list[list[str]]


@dataclass
class EnvSection:
    """One env's tables and figures: (title, PNG) pairs of curves and of wide summary figures."""

    env: str
    curves: list[tuple[str, Path]]
    wide: list[tuple[str, Path]]
    tables: list[Table]

    @property
    def figures(self) -> list[tuple[str, Path]]:
        return [self.wide[0], *self.curves, *self.wide[1:]]


@dataclass
class Notes:
    """What the report says beside its tables: each run it left out and why, then every other warning.

    The runs left out get a section of their own, named in the scope line: a damaged run skipped
    with ``--skip-bad-runs`` changes the tables, and a reader of the report must see which.
    """

    left_out: list[str]
    warnings: list[str] = field(default_factory=list)

    def sections(self) -> list[tuple[str, list[str]]]:
        """(title, lines) of each non-empty section, in the order the report shows them."""
        named = (("Runs left out", self.left_out), ("Warnings", self.warnings))
        return [(title, lines) for title, lines in named if lines]


@dataclass(frozen=True)
class Report:
    """Where the report went, and what was left out of it and why (``warnings``: the runs left out first)."""

    out_dir: Path
    html: Path
    markdown: Path
    csv: Path
    figures: list[Path]
    warnings: list[str]
    num_runs: int


def build_report(runs_dir: Path, out_dir: Path, band: str = "minmax", reps: int = BOOTSTRAP_REPS,
                 seeds: Sequence[int] | None = None, skip_bad: bool = False,
                 methods: Sequence[str] | None = None, merge: Mapping[str, str] | None = None,
                 study: StudyRuns | None = None, also_in: Sequence[Path] = (),
                 learner_revision: int | None = None, link_figures: bool = False) -> Report:
    """Analyse every finished run under ``runs_dir`` (only ``seeds``, if given) into ``out_dir``.

    A seed selection keeps a comparison balanced while a grid is still running, and gives the
    paper's per-env seed sets (e.g. Safety-Push {1, 3, 4, 5, 6}). ``methods`` (labels) keeps a
    study directory that also holds probes and candidates to the methods being compared, and
    ``merge`` counts one label's runs as another's (:func:`select_methods`). A run that cannot be
    trusted (see :func:`load_runs`) stops the report unless ``skip_bad``. ``study``
    (:func:`~safe_curricula.analysis.study.study_runs`) keeps only a study's runs, each labelled by
    the study's config of it; ``also_in`` adds the runs of more folders (where some of a study's runs sit);
    ``learner_revision`` keeps only the runs of that learner revision (a folder re-run under a new
    learner holds both). ``link_figures``: the page refers to the PNGs beside it rather than
    embedding them.
    """
    if seeds is not None and not seeds:
        raise UserError("the seed selection is empty")
    if reps < 1:
        raise UserError(f"bootstrap resamples must be >= 1, got {reps}")
    if band not in BANDS:
        raise UserError(f"unknown curve band '{band}' (known: {', '.join(BANDS)})")
    loaded, chosen = _load_chosen(Path(runs_dir), seeds, skip_bad, methods, merge, study, also_in, learner_revision)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"report output '{out_dir}' exists and is not a directory")
    notes = Notes(left_out=loaded.skipped)
    runs = loaded.runs
    with storage(out_dir):  # a full or read-only report directory: one line naming it
        out_dir.mkdir(parents=True, exist_ok=True)
        groups = _group_by_env(runs, chosen, notes.warnings)
        sections = [_env_section(env, entries, out_dir, band, reps, notes.warnings) for env, entries in groups.items()]
        figures = [path for section in sections for _, path in section.figures]
        markdown = out_dir / "report.md"
        scope = _scope_text(runs, seeds, methods, merge, notes.left_out, study, learner_revision)
        markdown.write_text(_markdown(sections, notes, scope))
        page = out_dir / "report.html"
        page.write_text(_html(sections, notes, Path(runs_dir), scope, band, link_figures))
        table = _write_final_csv(out_dir / "final_metrics.csv", groups)
    return Report(out_dir, page, markdown, table, figures, [*notes.left_out, *notes.warnings], len(runs))


# ---------------------------------------------------------------------------------------------- data
def _load_chosen(runs_dir: Path, seeds: Sequence[int] | None, skip_bad: bool, methods: Sequence[str] | None,
                 merge: Mapping[str, str] | None,
                 study: StudyRuns | None = None, also_in: Sequence[Path] = (),
                 learner_revision: int | None = None) -> tuple[LoadedRuns, dict[Path, Method]]:
    """The runs of the chosen methods, and their methods.

    The methods come from the configs alone, so the runs of the others are never read: not their
    logs, not even the lock of one that another process is still writing. With ``study``, only its
    runs are candidates, and the study's configs name their methods.
    """
    chosen: dict[Path, Method] = {}

    def choose(configs: dict[Path, dict[str, Any]]) -> Collection[Path]:
        if learner_revision is not None:
            configs = {path: config for path, config in configs.items()
                       if int(config.get("learner_revision") or 0) == learner_revision}
        if study is not None:
            configs = {path: study.configs[path.resolve()] for path in configs if path.resolve() in study.configs}
            if not configs:
                raise UserError(f"no finished run of study '{study.name}' under '{runs_dir}'")
        chosen.update(select_methods(methods_of_configs(configs), methods, merge))
        return chosen.keys()

    return load_runs(runs_dir, seeds, skip_bad, select=choose, also_in=also_in), chosen


def _group_by_env(runs: Sequence[Run], methods: Mapping[Path, Method], warnings: list[str]) -> dict[str, list[MethodRuns]]:
    """Runs per env and method (methods in the paper's order), with curves and final values."""
    groups: dict[str, dict[tuple, MethodRuns]] = {}
    for run in sorted(runs, key=lambda r: (r.env, methods[r.path].order, r.seed)):
        method = methods[run.path]
        entry = groups.setdefault(run.env, {}).setdefault(method.key, MethodRuns(method, []))
        if any(other.seed == run.seed for other in entry.runs):
            warnings.append(f"run '{run.name}' repeats seed {run.seed} of {method.label}; both are counted")
        final = final_metrics(run)
        warnings.extend(summary_mismatches(run, final))
        entry.runs.append(run)
        entry.curves.append(run_curves(run))
        entry.finals.append(final)
    return {env: list(groups[env].values()) for env in sorted(groups, key=_env_order)}


def _env_order(env: str) -> tuple[int, str]:
    """The paper's envs in its order, then any others by name."""
    return (PAPER_ENVS.index(env) if env in PAPER_ENVS else len(PAPER_ENVS)), env


def _env_section(env: str, methods: list[MethodRuns], out_dir: Path, band: str, reps: int,
                 warnings: list[str]) -> EnvSection:
    curves = []
    for metric, info in CURVES.items():
        figure = curve_figure(metric, [(m.method, [c[metric] for c in m.curves]) for m in methods], band)
        curves.append((info.title, save(figure, out_dir / f"{env}-{metric}.png")))
    boxes = box_figure([(m.method, m.finals) for m in methods])
    wide = [("Final performance", save(boxes, out_dir / f"{env}-final.png"))]
    progression = _progression_figure(env, methods, warnings)
    if progression is not None:
        wide.append(("Curriculum progression", save(progression, out_dir / f"{env}-progression.png")))
    generalisation = _sweep_figure(env, methods, warnings)
    if generalisation is not None:
        wide.append(("Generalisation over the target box", save(generalisation, out_dir / f"{env}-generalisation.png")))
    return EnvSection(env, curves, wide, _tables(methods, reps))


def _sweep_figure(env: str, methods: list[MethodRuns], warnings: list[str]) -> Figure | None:
    """Per-point median over seeds of each method's ``sweep.csv``; runs without one are left out."""
    try:
        task = get_env_spec(env).task
    except UserError:
        return None
    keys = list(task.space.names[:2])
    rows = []
    for entry in methods:
        tables = []
        for run in entry.runs:
            try:
                table = read_sweep(run.path)
            except RunDataError as exc:
                warnings.append(f"run '{run.name}': {exc}; left out of the generalisation figure")
                continue
            if table is not None:
                tables.append(table)
        if tables:
            median = pd.concat(tables).groupby(keys, as_index=False)[["success", "return", "cost"]].median()
            rows.append((entry.method, len(tables), median))
    return sweep_figure(rows, task) if rows else None


def _tables(methods: list[MethodRuns], reps: int) -> list[Table]:
    """Final metrics as median [range], mean ± SE and IQM [CI], then the paper's Table 1 questions."""
    estimates = [{key: estimate([f[key] for f in m.finals], reps) for key, _ in TABLE_METRICS} for m in methods]
    header = ["method", "seeds", *(title for _, title in TABLE_METRICS)]
    checks = headline_checks([m.finals for m in methods])
    return [
        Table("Median [min, max] over seeds", header, _metric_rows(methods, estimates, _median_text)),
        Table("Mean ± standard error over seeds", header, _metric_rows(methods, estimates, _mean_text)),
        Table("IQM [95% stratified-bootstrap CI]", header, _metric_rows(methods, estimates, _iqm_text)),
        Table(f"Table 1 questions (seed medians; top success = within {SUCCESS_TOLERANCE:g} of the best)",
              ["method", "zero target cost", "top success", "lowest CV regret of those with both"],
              [[m.method.label, *(_tick(flag) for flag in (c.zero_cost, c.top_success, c.lowest_regret))]
               for m, c in zip(methods, checks)]),
    ]


def _metric_rows(methods: list[MethodRuns], estimates: list[dict[str, Estimate]],
                 text: Callable[[Estimate], str]) -> list[list[str]]:
    return [[m.method.label, _seed_text(m), *(text(e[key]) for key, _ in TABLE_METRICS)]
            for m, e in zip(methods, estimates)]


def _tick(flag: bool) -> str:
    return "✓" if flag else "–"


def _progression_figure(env: str, methods: list[MethodRuns], warnings: list[str]) -> Figure | None:
    """Maze: contexts on the map at a few snapshots; other envs: context traces over all snapshots."""
    try:
        task = get_env_spec(env).task
    except UserError:
        warnings.append(f"env '{env}' is not registered here: no curriculum-progression figure")
        return None
    on_map = env == MAP_ENV
    rows = [row for row in (_progression_row(m, on_map, warnings) for m in methods) if row is not None]
    if not rows:
        return None
    return maze_progression_figure(rows, task) if on_map else context_traces_figure(rows, task)


def _progression_row(entry: MethodRuns, few: bool, warnings: list[str]) -> ProgressionRow | None:
    """The lowest seed's snapshots (the paper shows seed 1); ``few`` picks a handful of them."""
    run = min(entry.runs, key=lambda r: r.seed)
    available = list(run.snapshots)
    iterations = progression_iterations(available) if few else available
    if not iterations:
        warnings.append(f"run '{run.name}': no curriculum snapshots, left out of the progression figure")
        return None
    try:
        source, snapshots = curriculum_contexts(run, iterations)
    except RunDataError as exc:
        warnings.append(f"run '{run.name}': {exc}; left out of the progression figure")
        return None
    return ProgressionRow(entry.method, run.seed, source, snapshots)


def progression_iterations(available: Sequence[int]) -> list[int]:
    """The paper's iterations when the run has snapshots of all of them, else a geometric pick."""
    if set(PAPER_PROGRESSION) <= set(available):
        return list(PAPER_PROGRESSION)
    return snapshot_selection(available, PROGRESSION_COLUMNS)


def snapshot_selection(available: Sequence[int], count: int) -> list[int]:
    """``count`` snapshot iterations spaced geometrically, as curricula move most early on.

    With 100 snapshots every 5 iterations this would pick iterations 5, 25, 110, 500; used for
    runs too short for the paper's iterations.
    """
    if not available:
        return []
    positions = np.unique(np.round(np.geomspace(1, len(available), min(count, len(available)))).astype(int) - 1)
    return [available[p] for p in positions]


# ---------------------------------------------------------------------------------------------- text
def _fmt(value: float) -> str:
    return "–" if not np.isfinite(value) else f"{value:.3g}"


def _mean_text(e: Estimate) -> str:
    return _fmt(e.mean) if not np.isfinite(e.se) else f"{_fmt(e.mean)} ± {_fmt(e.se)}"


def _median_text(e: Estimate) -> str:
    return f"{_fmt(e.median)} [{_fmt(e.low)}, {_fmt(e.high)}]"


def _iqm_text(e: Estimate) -> str:
    return f"{_fmt(e.iqm)} [{_fmt(e.ci_low)}, {_fmt(e.ci_high)}]"


def _seed_text(entry: MethodRuns) -> str:
    zero = sum(final["cost"] == 0 for final in entry.finals)
    return f"{len(entry.runs)} ({zero} at zero cost)"


def _markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def _scope_text(runs: Sequence[Run], seeds: Sequence[int] | None, methods: Sequence[str] | None,
                merge: Mapping[str, str] | None, left_out: Sequence[str], study: StudyRuns | None = None,
                learner_revision: int | None = None) -> str:
    """What the report covers, e.g. ``30 finished runs; seeds 1, 2, 3 (selected); runs of SCG-Gated counted as SCG``."""
    found = ", ".join(str(seed) for seed in sorted({run.seed for run in runs}))
    parts = [f"{len(runs)} finished runs", f"seeds {found}" + (" (selected)" if seeds is not None else "")]
    if learner_revision is not None:
        parts.append(f"learner revision {learner_revision} (selected)")
    if study is not None:
        parts.append(f"the runs of study {study.name} (grid --status counts them; a run of equal settings under "
                     "another name is labelled as the study's)")
    if left_out:
        runs_left_out = f"{len(left_out)} more run{'s' if len(left_out) > 1 else ''}"
        parts.append(f"{runs_left_out} left out (each listed at the end with its reason)")
    if methods is not None:
        parts.append(f"methods {', '.join(methods)} (selected)")
    parts += [f"runs of {source} counted as {target}" for source, target in (merge or {}).items()]
    return "; ".join(parts)


def _markdown(sections: list[EnvSection], notes: Notes, scope: str) -> str:
    parts = ["# Final metrics per method", "", f"{scope}.", "", METRIC_NOTE, ""]
    for section in sections:
        parts += [f"## {section.env}", ""]
        for table in section.tables:
            parts += [f"{table.title}:", "", _markdown_table(table.header, table.rows), ""]
        parts += [*(f"![{title}]({path.name})" for title, path in section.figures), ""]
    listed = "\n\n".join(f"## {title}\n\n" + "\n".join(f"- {text}" for text in lines)
                         for title, lines in notes.sections())
    return "\n".join(parts) + "\n" + (listed + "\n" if listed else "")


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(cell)}</th>" for cell in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(cell)}</td>" for cell in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _figure(title: str, path: Path, link: bool) -> str:
    """The figure as the page shows it: embedded as base64, or (``link``) the PNG beside the page."""
    source = html.escape(path.name) if link else f"data:image/png;base64,{base64.b64encode(path.read_bytes()).decode()}"
    return f'<figure><img alt="{html.escape(title)}" src="{source}"></figure>'


def _html(sections: list[EnvSection], notes: Notes, runs_dir: Path, scope: str, band: str, link: bool) -> str:
    band_text = "median with min–max band" if band == "minmax" else "mean ± standard error band"
    body = [f"<h1>safe-curricula report</h1><p class=meta>{html.escape(scope)} from "
            f"<code>{html.escape(str(runs_dir))}</code>; curves: {band_text} over seeds.</p>",
            f"<p>{html.escape(METRIC_NOTE)}</p>"]
    for section in sections:
        body += [f"<h2>{html.escape(section.env)}</h2>",
                 *(f"<h3>{html.escape(t.title)}</h3>{_html_table(t.header, t.rows)}" for t in section.tables),
                 _figure(*section.wide[0], link),
                 '<div class="curves">', *(_figure(*figure, link) for figure in section.curves), "</div>",
                 *(_figure(*figure, link) for figure in section.wide[1:])]
    for title, lines in notes.sections():
        body += [f"<h2>{title}</h2><ul>", *(f"<li>{html.escape(text)}</li>" for text in lines), "</ul>"]
    return f"<!doctype html><html><head><meta charset=utf-8><title>safe-curricula report</title>" \
           f"<style>{CSS}</style></head><body>{''.join(body)}</body></html>\n"


def _write_final_csv(path: Path, groups: dict[str, list[MethodRuns]]) -> Path:
    """One row per run: its identity and every recomputed final value."""
    rows = [{"run": run.name, "env": env, "method": entry.method.label, "seed": run.seed, **final}
            for env, methods in groups.items() for entry in methods for run, final in zip(entry.runs, entry.finals)]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path
