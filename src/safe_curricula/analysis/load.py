"""Reading run directories written by ``experiment/train.py``.

A report over a grid must survive the grid's casualties: a run that is still going (no
``summary.json``), a CSV cut short by a crash, a file deleted by hand. Such a run is skipped with
a one-line reason naming it, and everything else is still reported; only a directory with no
usable run at all is an error.

A run that looks usable but cannot be trusted is another matter: logs that repeat or miss
iterations (two writers on one run), files that differ from the run's manifest (a copy or a merge
gone wrong), or a finished run another process is writing again (a resume, a sweep). Skipping it
quietly would hide the damage, so it is refused by name unless the caller asks to skip such runs.
A run that is still training is only unfinished, and skipped.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Collection, Sequence

import numpy as np
import pandas as pd
import yaml

from safe_curricula.errors import BadRunError, SnapshotError, StorageError, UserError
from safe_curricula.experiment.integrity import log_problem
from safe_curricula.experiment.io import LOG_BUNDLE, log_exists, read_log_text
from safe_curricula.experiment.lock import live_holder
from safe_curricula.experiment.manifest import check_manifest
from safe_curricula.experiment.snapshots import Snapshot, run_snapshots

#: The files a finished run must have, and the CSV columns the analysis reads from each.
METRICS_COLUMNS = ("iteration", "env_steps", "episodes", "train_discounted_return", "train_discounted_cost",
                   "train_success", "cv_regret", "cv_regret_reference")
EVAL_COLUMNS = ("iteration", "env_steps", "mode", "success", "return", "cost", "cv_regret_eval")
SWEEP_COLUMNS = ("success", "return", "cost")
EVAL_CONTEXT_COLUMNS = ("iteration", "mode", "context_index", "target", "return", "cost", "success", "length")
CONFIG_KEYS = ("env", "curriculum", "learner", "seed")
SCHEDULE_KEYS = ("total_steps", "steps_per_iteration", "eval_every")  # what the logged iterations must be
RUN_MARKERS = ("config.yaml", "metrics.csv", "metrics.csv.gz", LOG_BUNDLE, "eval.csv", "summary.json")
PAPER_EVAL_MODE = "stochastic"  # the paper evaluates with sampled actions (experiments.md §4)
#: libyaml's safe loader when PyYAML has it: the pure-Python one takes 13 ms a config, and a
#: report reads every run's config twice (choosing the methods, then loading the chosen runs).
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class RunDataError(Exception):
    """One run's files are missing or malformed; the message says which file and where."""


@dataclass(frozen=True)
class Run:
    """One finished run: its resolved config, its logs as tables, and where its snapshots are (either layout)."""

    path: Path
    config: dict[str, Any]
    metrics: pd.DataFrame
    evaluation: pd.DataFrame
    summary: dict[str, Any]
    snapshots: dict[int, Snapshot]

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def env(self) -> str:
        return str(self.config["env"])

    @property
    def curriculum(self) -> str:
        return str(self.config["curriculum"])

    @property
    def learner(self) -> str:
        return str(self.config["learner"])

    @property
    def seed(self) -> int:
        return int(self.config["seed"])


@dataclass
class LoadedRuns:
    """The usable runs under a directory and a one-line reason for every run left out."""

    runs: list[Run]
    skipped: list[str] = field(default_factory=list)


def load_runs(root: Path, seeds: Sequence[int] | None = None, skip_bad: bool = False,
              select: Callable[[dict[Path, dict[str, Any]]], Collection[Path]] | None = None,
              also_in: Sequence[Path] = ()) -> LoadedRuns:
    """Every finished run below ``root`` (searched recursively, so grid layouts work too).

    With ``seeds``, runs of other seeds are left out silently (a selection, not a problem); a run
    whose config cannot be read is still loaded so that its problem is reported. ``select`` gets
    the readable configs of the rest and returns the run directories to keep: the others are left
    out the same way, before their lock or logs are looked at, so a report of some methods is not
    stopped by a run of another method that is still being written. ``also_in`` adds the run
    directories of more folders (a study's runs that sit in another study's folder).

    Raises :class:`UserError` when ``root`` is not a directory, holds no run directory, or holds
    no run that can be read; a single damaged run only adds to ``skipped``. A run that cannot be
    trusted raises :class:`BadRunError` naming it, or with ``skip_bad`` adds to ``skipped`` too.
    """
    root = Path(root)
    if not root.is_dir():
        raise UserError(f"runs directory '{root}' does not exist or is not a directory")
    for folder in also_in:
        if not Path(folder).is_dir():
            raise UserError(f"runs directory '{folder}' does not exist or is not a directory")
    candidates = sorted({*find_run_dirs(root), *(path for folder in also_in for path in find_run_dirs(Path(folder)))})
    if not candidates:
        raise UserError(f"no run directories under '{root}' (a run directory holds config.yaml and metrics.csv)")
    if seeds is not None:
        candidates = [path for path in candidates if _seed_of(path) in (*seeds, None)]
    if select is not None:
        candidates = _selected(candidates, select)
    loaded = LoadedRuns(runs=[])
    for path in candidates:
        try:
            loaded.runs.append(load_run(path))
        except BadRunError as exc:
            if not skip_bad:
                raise BadRunError(f"run '{path.name}' refused: {exc}; pass --skip-bad-runs to leave it out") from None
            loaded.skipped.append(f"run '{path.name}' skipped: {exc}")
        except RunDataError as exc:
            loaded.skipped.append(f"run '{path.name}' skipped: {exc}")
    if not loaded.runs:
        if not candidates:
            raise UserError(f"no run under '{root}' has seed {', '.join(map(str, seeds or ()))}")
        raise UserError(f"no finished runs under '{root}' ({len(candidates)} run directories, none usable; "
                        f"first problem: {loaded.skipped[0]})")
    return loaded


def _seed_of(path: Path) -> int | None:
    """The run's seed from its config, or None if the config cannot be read."""
    try:
        return int(_read_config(path / "config.yaml")["seed"])
    except (RunDataError, TypeError, ValueError):
        return None


def _selected(candidates: list[Path], select: Callable[[dict[Path, dict[str, Any]]], Collection[Path]]) -> list[Path]:
    """The candidates ``select`` keeps by their configs, and those whose config cannot be read."""
    configs = {}
    for path in candidates:
        try:
            configs[path] = _read_config(path / "config.yaml")
        except RunDataError:
            pass  # loaded, so that its problem is reported
    kept = set(select(configs)) if configs else set()
    return [path for path in candidates if path in kept or path not in configs]


def find_run_dirs(root: Path) -> list[Path]:
    """Directories holding any of a run's own files, sorted by path."""
    found = {marker.parent for name in RUN_MARKERS for marker in root.rglob(name) if marker.is_file()}
    return sorted(found)


def load_run(path: Path) -> Run:
    """Read one run directory; raises :class:`RunDataError` naming the first problem.

    :class:`BadRunError` (a live writer on a run with a summary, files that differ from the run's
    manifest, logs that repeat or miss iterations) is raised instead when the run looks usable but
    is not. A live writer on a run without a summary is a run in progress: an ordinary unfinished
    run, skipped.
    """
    holder = live_holder(path)
    summary_path = path / "summary.json"
    if holder is not None:
        if not summary_path.is_file():  # a run in progress, as in a grid that is still going
            raise RunDataError(f"still running ({holder.describe()})")
        raise BadRunError(f"another process is still writing it ({holder.describe()})")
    damage = check_manifest(path)
    if damage:
        raise BadRunError("; ".join(damage))
    config = _read_config(path / "config.yaml")
    if not summary_path.is_file():
        raise RunDataError(_unfinished_reason(path))
    evaluation = read_table(path / "eval.csv", EVAL_COLUMNS, text_columns=("mode",))
    if not (evaluation["mode"] == PAPER_EVAL_MODE).any():
        raise RunDataError(f"eval.csv has no {PAPER_EVAL_MODE} evaluation")
    metrics = read_table(path / "metrics.csv", METRICS_COLUMNS)
    _check_iterations(config, metrics, evaluation)
    return Run(
        path=path,
        config=config,
        metrics=metrics,
        evaluation=evaluation,
        summary=_read_json(summary_path),
        snapshots=_snapshots(path),
    )


def _check_iterations(config: dict[str, Any], metrics: pd.DataFrame, evaluation: pd.DataFrame) -> None:
    missing = [key for key in SCHEDULE_KEYS if key not in config]
    if missing:
        raise RunDataError(f"config.yaml lacks {', '.join(missing)}")
    if metrics["iteration"].isna().any() or evaluation["iteration"].isna().any():
        raise RunDataError("metrics.csv or eval.csv has a row without its iteration")
    problem = log_problem(config, metrics["iteration"].astype(int).tolist(),
                          list(zip(evaluation["iteration"].astype(int), evaluation["mode"])))
    if problem:
        raise BadRunError(problem)


def _unfinished_reason(path: Path) -> str:
    """A run without a summary is still going, or crashed: the grid leaves ``error.txt`` then."""
    error = path / "error.txt"
    if error.is_file():
        lines = error.read_text(errors="replace").strip().splitlines()
        return f"crashed ({lines[-1] if lines else 'see error.txt'})"
    return "unfinished (no summary.json)"


def read_table(path: Path, required: Sequence[str], text_columns: Sequence[str] = ()) -> pd.DataFrame:
    """A complete CSV log as a table; every cell must be a number except in ``text_columns``.

    The train loop writes whole lines, so a file not ending in a newline or a row with the
    wrong number of fields means the file was cut short.
    """
    text = _read_text(path)
    if not text.endswith("\n"):
        raise RunDataError(f"{path.name} is truncated (its last line is incomplete)")
    header, *rows = list(csv.reader(io.StringIO(text)))
    missing = [column for column in required if column not in header]
    if missing:
        raise RunDataError(f"{path.name} lacks the columns {', '.join(missing)}")
    for line, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise RunDataError(f"{path.name} line {line} has {len(row)} fields, the header has {len(header)}")
    if not rows:
        raise RunDataError(f"{path.name} has no rows")
    table = pd.DataFrame(rows, columns=header)
    for column in header:
        if column not in text_columns:
            table[column] = _numbers(table[column], path.name)
    return table


def read_sweep(run_dir: Path) -> pd.DataFrame | None:
    """The run's generalisation sweep (``sweep.csv``), or None if it has none."""
    path = Path(run_dir) / "sweep.csv"
    return read_table(path, SWEEP_COLUMNS) if log_exists(path) else None


def read_eval_contexts(run_dir: Path) -> pd.DataFrame:
    """The per-context evaluation table (``eval_contexts.csv``, archived once the run finished)."""
    flags = ("target", "success")  # logged as True / False
    table = read_table(Path(run_dir) / "eval_contexts.csv", EVAL_CONTEXT_COLUMNS, text_columns=("mode", *flags))
    for column in flags:
        table[column] = table[column] == "True"
    return table


def read_snapshot(snapshot: Snapshot) -> dict[str, np.ndarray]:
    """The arrays of one curriculum snapshot, from either layout."""
    try:
        return snapshot.arrays()
    except (SnapshotError, StorageError) as exc:
        raise RunDataError(str(exc)) from None


def _numbers(column: pd.Series, filename: str) -> pd.Series:
    """Cells as floats; an empty cell (a value that was not logged that row) becomes NaN."""
    try:
        return column.map(lambda cell: float(cell) if cell != "" else np.nan)
    except ValueError:
        raise RunDataError(f"{filename} column '{column.name}' holds a non-number") from None


def _read_text(path: Path) -> str:
    """A file's text; a log a finished run archived (or gzipped, in the former layout) is read as well."""
    return read_log_text(path, RunDataError)


def _read_config(path: Path) -> dict[str, Any]:
    try:
        config = yaml.load(_read_text(path), Loader=YAML_LOADER)
    except yaml.YAMLError:
        raise RunDataError(f"{path.name} is malformed YAML") from None
    if not isinstance(config, dict) or any(key not in config for key in CONFIG_KEYS):
        raise RunDataError(f"{path.name} does not name the run's {', '.join(CONFIG_KEYS)}")
    return config


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(_read_text(path))
    except json.JSONDecodeError:
        raise RunDataError(f"{path.name} is malformed JSON") from None
    if not isinstance(data, dict):
        raise RunDataError(f"{path.name} is not a JSON object")
    return data


def _snapshots(path: Path) -> dict[int, Snapshot]:
    try:
        return run_snapshots(path)
    except (SnapshotError, StorageError) as exc:
        raise RunDataError(str(exc)) from None
