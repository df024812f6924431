"""Shared by the probes that re-train a committed run: re-run it to an iteration, then check it.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

A re-run from the committed config must reproduce the committed ``metrics.csv`` row for row (runs
are reproducible from config and seed); the probes print that check before they look inside.
"""

import csv
import io
from dataclasses import replace
from pathlib import Path

from safe_curricula.experiment.config import RunConfig
from safe_curricula.experiment.io import read_log
from safe_curricula.experiment.train import Trainer

#: runs of curricula revised since (the maze study's learner-revision-0 runs, at commit 8a650f21):
#: their revision-0 behaviour is this preset, bit for bit.
PRE_REVISION = {"scg": "scg_exact", "naive_safe_currot": "naive_safe_currot_exact"}

NONDETERMINISTIC = ("wall_time", "steps_per_s")


def rerun_to(cfg: RunConfig, out: Path, stop: int, progress: bool = False) -> Trainer:
    """Train ``cfg`` in ``out`` up to iteration ``stop``; the trainer keeps its teacher and learner."""
    out.mkdir(parents=True, exist_ok=True)
    if cfg.curriculum_revision == 0 and cfg.curriculum in PRE_REVISION:
        cfg = replace(cfg, curriculum=PRE_REVISION[cfg.curriculum])
    trainer = Trainer(cfg, out, progress=progress)
    trainer.run(stop_after_iteration=stop)
    return trainer


def metrics_rows(run_dir: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(read_log(run_dir / "metrics.csv").decode())))  # wherever the run keeps it


def print_reproduction_check(source: Path, out: Path, stop: int) -> None:
    committed, rerun = metrics_rows(source)[:stop], metrics_rows(out)
    same = len(committed) == len(rerun) and all(
        a[k] == b[k] for a, b in zip(committed, rerun) for k in a if k not in NONDETERMINISTIC)
    print(f"re-run reproduces the committed metrics.csv row for row up to iteration {stop}: {same}")
