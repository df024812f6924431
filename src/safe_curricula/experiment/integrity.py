"""What a reader checks before trusting a finished run's logs: every iteration logged exactly once.

Two writers on one run (before run locks, or on a filesystem whose locks are not shared between
hosts) leave ``metrics.csv`` with iterations repeated, interleaved or missing, and the run may
still have a ``summary.json``. CV regret and every curve computed from such logs are silently
wrong, so ``report`` and ``sweep`` refuse the run by name (or skip it, when told to).
"""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path
from typing import Any, Mapping, Sequence

from safe_curricula.experiment.io import storage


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


def read_logged_iterations(run_dir: Path) -> tuple[list[int], list[tuple[int, str]]]:
    """The iterations of ``metrics.csv`` and the (iteration, mode) pairs of ``eval.csv``, as logged."""
    return ([int(row["iteration"]) for row in _rows(run_dir / "metrics.csv")],
            [(int(row["iteration"]), row["mode"]) for row in _rows(run_dir / "eval.csv")])


def _rows(path: Path) -> list[dict[str, str]]:
    with storage(path, "read"), path.open(newline="") as handle:
        return list(csv.DictReader(handle))
