"""What a reader checks before trusting a finished run's logs: every iteration logged exactly once.

Two writers on one run (before run locks, or on a filesystem whose locks are not shared between
hosts) leave ``metrics.csv`` with iterations repeated, interleaved or missing, and the run may
still have a ``summary.json``. CV regret and every curve computed from such logs are silently
wrong, so ``report`` and ``sweep`` refuse the run by name (or skip it, when told to).

A run copied, merged or migrated can lose more than that: a log cut short, a summary edited or
taken from another run, another run's ``config.yaml``. :func:`check_content` holds a finished
run's logs against its summary and its config against its directory's name; it is what proves a
run made before manifests whole, and what a manifest is written over
(:mod:`~safe_curricula.experiment.manifest`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from safe_curricula.errors import UserError
from safe_curricula.experiment.config import RunConfig, read_run_config
from safe_curricula.experiment.io import read_log_text

#: summary.json's values that metrics.csv's last row logs too
SUMMARY_OF_METRICS = ("env_steps", "cv_regret", "cv_regret_reference")
#: summary.json's values and the columns of the run's last stochastic evaluation in eval.csv that hold them
SUMMARY_OF_EVAL = {"final_success": "success", "final_return": "return", "final_cost": "cost",
                   "cv_regret_eval": "cv_regret_eval"}


def expected_iterations(config: Mapping[str, Any]) -> tuple[list[int], list[int]]:
    """The iterations a finished run logs in ``metrics.csv`` and, per mode, in ``eval.csv``.

    Evaluations are at iteration 0, every ``eval_every`` iterations and at the last one.
    """
    count = int(config["total_steps"]) // int(config["steps_per_iteration"])
    every = int(config["eval_every"])
    evaluated = sorted({0, *range(every, count + 1, every), count})
    return list(range(1, count + 1)), evaluated


def sequence_problem(filename: str, found: Sequence[int], expected: Sequence[int]) -> str | None:
    """What is wrong with the iterations ``found`` in a log, or None if they are exactly ``expected``."""
    if list(found) == list(expected):
        return None
    counts = Counter(found)
    repeated = sorted(i for i, n in counts.items() if n > 1)
    missing = sorted(set(expected) - set(counts))
    extra = sorted(set(counts) - set(expected))
    if repeated:
        many = f"{len(repeated)} iterations" if len(repeated) > 1 else "an iteration"
        return f"{filename} logs {many} more than once (first: {repeated[0]})"
    if missing:
        return f"{filename} lacks {len(missing)} of the run's {len(expected)} iterations (first: {missing[0]})"
    if extra:
        return f"{filename} logs iterations the run does not have (first: {extra[0]})"
    return f"{filename} logs its iterations out of order"


def log_problem(config: Mapping[str, Any], metrics: Sequence[int], evaluations: Sequence[tuple[int, str]]) -> str | None:
    """The first problem with a finished run's logged iterations (``evaluations``: iteration and mode)."""
    logged, evaluated = expected_iterations(config)
    problem = sequence_problem("metrics.csv", metrics, logged)
    for mode in dict.fromkeys(mode for _, mode in evaluations):
        problem = problem or sequence_problem(f"eval.csv ({mode})", [i for i, m in evaluations if m == mode], evaluated)
    return problem


@dataclass(frozen=True)
class ContentCheck:
    """What disagrees in a finished run's files, one line per problem (none: the files agree)."""

    problems: tuple[str, ...] = ()
    #: config.yaml is there but is not this directory's run: whose results these are is unknown, so
    #: nothing may train over them
    identity_in_doubt: bool = False


class _Unreadable(Exception):
    """A file a finished run needs is missing or not what it should be; the message names it."""


@dataclass(frozen=True)
class _Log:
    """A CSV log as text cells: its header and rows."""

    name: str
    header: list[str]
    rows: list[list[str]]

    def column(self, name: str) -> list[str]:
        index = self._index(name)
        return [row[index] for row in self.rows]

    def numbers(self, name: str) -> list[float]:
        return [self._float(cell, name) for cell in self.column(name)]

    def integers(self, name: str) -> list[int]:
        numbers = self.numbers(name)
        if not all(number.is_integer() for number in numbers):
            raise _Unreadable(f"{self.name} column '{name}' holds a non-integer")
        return [int(number) for number in numbers]

    def number(self, name: str, row: int) -> float:
        return self._float(self.rows[row][self._index(name)], name)

    def _index(self, name: str) -> int:
        if name not in self.header:
            raise _Unreadable(f"{self.name} has no column '{name}'")
        return self.header.index(name)

    def _float(self, cell: str, name: str) -> float:
        try:
            return float(cell)
        except ValueError:
            raise _Unreadable(f"{self.name} column '{name}' holds a non-number") from None


def check_content(run_dir: Path) -> ContentCheck:
    """Hold a finished run's logs against its summary and its config against its directory's name.

    The config must be the run's own (its hash names the directory); the logs must hold every
    iteration of its schedule exactly once and end with a whole line; the summary must be this
    run's, count the env steps and episodes the logs count and hold their final values. Reads
    only the config and the two small logs (CSV parsing, no tables), so hundreds of runs take a
    second.
    """
    run_dir = Path(run_dir)
    try:
        config = _config(run_dir)
    except _Unreadable as exc:
        return ContentCheck((str(exc),), identity_in_doubt=(run_dir / "config.yaml").is_file())
    name = config.run_name()
    if name != run_dir.name:
        return ContentCheck((f"config.yaml is the config of run '{name}', not of this directory",), True)
    try:
        summary = _summary(run_dir)
        metrics, evaluation = _log(run_dir / "metrics.csv"), _log(run_dir / "eval.csv")
        return ContentCheck(tuple(_log_problems(vars(config), summary, metrics, evaluation, name)))
    except _Unreadable as exc:
        return ContentCheck((str(exc),))


def _log_problems(config: Mapping[str, Any], summary: Mapping[str, Any], metrics: _Log, evaluation: _Log,
                  name: str) -> list[str]:
    problems = [] if summary.get("run", name) == name else [f"summary.json is the summary of run '{summary['run']}'"]
    modes = evaluation.column("mode")
    logged = log_problem(config, metrics.integers("iteration"), list(zip(evaluation.integers("iteration"), modes)))
    if logged:
        return [*problems, logged]  # the values below would come from rows that are not the run's
    found = {"episodes": (sum(metrics.numbers("episodes")), "metrics.csv"),
             **{key: (metrics.number(key, -1), "metrics.csv's last row") for key in SUMMARY_OF_METRICS}}
    if "stochastic" in modes:
        last = len(modes) - 1 - modes[::-1].index("stochastic")
        found.update({key: (evaluation.number(column, last), "eval.csv's last stochastic row")
                      for key, column in SUMMARY_OF_EVAL.items()})
    return problems + [problem for key, (value, source) in found.items()
                       if (problem := _disagreement(summary, key, value, source))]


def _disagreement(summary: Mapping[str, Any], key: str, logged: float, source: str) -> str | None:
    """Why ``summary[key]`` is not the value the logs hold, or None (also when the summary has no such key)."""
    if key not in summary:
        return None
    stored = summary[key]
    if isinstance(stored, bool) or not isinstance(stored, (int, float)):
        return f"summary.json's {key} is not a number"
    if math.isclose(stored, logged, rel_tol=1e-9, abs_tol=1e-12) or (math.isnan(stored) and math.isnan(logged)):
        return None
    return f"summary.json's {key} is {stored:.6g}, {source} says {logged:.6g}"


def _config(run_dir: Path) -> RunConfig:
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise _Unreadable("config.yaml is missing")
    try:
        return read_run_config(path)
    except UserError as exc:
        raise _Unreadable(f"config.yaml is not a run config ({exc})") from None


def _summary(run_dir: Path) -> dict[str, Any]:
    try:
        summary = json.loads(_text(run_dir / "summary.json"))
    except json.JSONDecodeError:
        raise _Unreadable("summary.json is malformed JSON") from None
    if not isinstance(summary, dict):
        raise _Unreadable("summary.json is not a JSON object")
    return summary


def _log(path: Path) -> _Log:
    """A log as written: a header and whole rows of its width (a log cut short ends mid-line)."""
    text = _text(path)
    if not text.endswith("\n"):
        raise _Unreadable(f"{path.name} is truncated (its last line is incomplete)")
    header, *rows = csv.reader(io.StringIO(text))
    for line, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise _Unreadable(f"{path.name} line {line} has {len(row)} fields, the header has {len(header)}")
    if not rows:
        raise _Unreadable(f"{path.name} has no rows")
    return _Log(path.name, header, rows)


def _text(path: Path) -> str:
    """A file's text, a log a finished run archived (or gzipped, in the former layout) read as well."""
    return read_log_text(path, _Unreadable)
