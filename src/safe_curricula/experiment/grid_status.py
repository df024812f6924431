"""Where a study's grid stands, read from its run directories without running or locking anything.

A long study spans sessions and drivers: some runs are finished, some are being written by a driver
(maybe another one), some were stopped part-way and resume from their checkpoint, and some stopped
with their logs but without the checkpoint (e.g. a fresh clone of a repository that commits runs
without checkpoints), which ``grid`` retrains only when asked (``--restart-lost``), and some finished
but are damaged (``safe-curricula verify``), which ``grid`` trains again. ``grid STUDY --status``
shows each run's state as a method x seed table, and the work left in core-hours at the pace of the
finished runs, so one can decide what to run next before starting anything.

The run directories are the truth here, not ``grid.json``: that file is only as fresh as the last
driver's save.
"""

from __future__ import annotations

import json
import shutil
import statistics
from dataclasses import dataclass
from pathlib import Path

from safe_curricula.experiment.checkpoint import FILENAME as CHECKPOINT_FILENAME
from safe_curricula.experiment.config import RunConfig
from safe_curricula.experiment.equivalents import EquivalentRuns, describe
from safe_curricula.experiment.grid import last_env_steps
from safe_curricula.experiment.lock import live_holder
from safe_curricula.experiment.run_dir import checkpoint_lost
from safe_curricula.experiment.verify import check_run

#: each state, the word its table cell starts with, and what it means
STATES = {
    "complete": ("done", "finished (summary.json) and whole"),
    "damaged": ("BAD", "finished, but fails safe-curricula verify: the grid trains it again, unless its config.yaml "
                       "is another run's (then restore it from git or delete it)"),
    "running": ("run", "a live process writes it (its run.lock)"),
    "interrupted": ("stop", "stopped part-way; the grid resumes it from its checkpoint"),
    "no checkpoint": ("lost", "stopped part-way without its checkpoint; the grid refuses it: --restart-lost trains it again"),
    "failed": ("FAIL", "its last attempt crashed (error.txt)"),
    "not started": ("-", "nothing to continue: no run directory, or stopped before its first checkpoint"),
}


@dataclass(frozen=True)
class RunStatus:
    """One run of the grid as its directory shows it."""

    cfg: RunConfig
    state: str
    env_steps: int = 0
    wall_time_s: float | None = None
    detail: str = ""
    #: the finished run of equal settings under another name that counts for this one
    counted_as: str = ""

    @property
    def fraction(self) -> float:
        return min(1.0, self.env_steps / self.cfg.total_steps)

    def cell(self) -> str:
        word = STATES[self.state][0]
        if self.state == "complete":
            return f"{word} {self.wall_time_s / 60:.0f}m" if self.wall_time_s else word
        if self.state in ("running", "interrupted", "no checkpoint"):
            return f"{word} {self.fraction:.0%}"
        return word


def run_status(cfg: RunConfig, out: Path, equivalents: EquivalentRuns | None = None) -> RunStatus:
    """The run's state from its own directory; a finished run of equal settings under another name
    (``equivalents``) makes it complete, whatever its own directory holds."""
    run_dir = Path(out) / cfg.run_name()
    check = check_run(run_dir)
    if check.whole:
        return RunStatus(cfg, "complete", cfg.total_steps, _wall_time(run_dir / "summary.json"))
    equal = equivalents.find(cfg) if equivalents is not None else None
    if equal is not None:
        return RunStatus(cfg, "complete", cfg.total_steps, _wall_time(equal / "summary.json"),
                         counted_as=describe(equal, Path(out)))
    if check.state == "damaged":
        return RunStatus(cfg, "damaged", detail=check.describe())
    if not run_dir.is_dir():
        return RunStatus(cfg, "not started")
    steps = last_env_steps(run_dir / "metrics.csv")
    holder = live_holder(run_dir)
    if holder is not None:
        return RunStatus(cfg, "running", steps, detail=holder.describe())
    if checkpoint_lost(run_dir, cfg):  # before "failed": the grid's retries fail on exactly this
        return RunStatus(cfg, "no checkpoint", steps)
    error = run_dir / "error.txt"
    if error.exists():
        lines = error.read_text(errors="replace").strip().splitlines()
        return RunStatus(cfg, "failed", steps, detail=lines[-1] if lines else "")
    if not (run_dir / "checkpoint" / CHECKPOINT_FILENAME).exists():
        return RunStatus(cfg, "not started")  # stopped before its first checkpoint: it starts over
    return RunStatus(cfg, "interrupted", steps)


def _wall_time(summary: Path) -> float | None:
    try:
        value = json.loads(summary.read_text()).get("wall_time_s")
    except (OSError, ValueError, AttributeError):
        return None
    return float(value) if isinstance(value, (int, float)) else None


def grid_status(jobs: list[RunConfig], out: Path, also_in: list[Path] | tuple[Path, ...] = ()) -> list[RunStatus]:
    """Every job's state; finished runs of equal settings in ``out`` or ``also_in`` count (see :mod:`.equivalents`)."""
    equivalents = EquivalentRuns([Path(out), *map(Path, also_in)])
    return [run_status(cfg, out, equivalents) for cfg in jobs]


def delete_lost_runs(statuses: list[RunStatus], out: Path) -> list[str]:
    """Delete the directories of runs stopped without their checkpoint, so the grid trains them again.

    Their logs cannot be continued (the learner's state is gone), and ``grid`` refuses to retrain over
    them on its own. Only on request (``grid --restart-lost``): it deletes logs.
    """
    lost = [s.cfg.run_name() for s in statuses if s.state == "no checkpoint"]
    for name in lost:
        shutil.rmtree(Path(out) / name)
    return lost


def format_status(statuses: list[RunStatus]) -> str:
    """The method x seed table, a count per state, what each word means, and the work left."""
    rows, seeds = _table(statuses)
    header = ["method", *(f"s{seed}" for seed in seeds)]
    body = [[label, *(cells.get(seed, "") for seed in seeds)] for label, cells in rows.items()]
    widths = [max(len(line[i]) for line in [header, *body]) for i in range(len(header))]
    lines = ["  ".join(text.ljust(width) for text, width in zip(line, widths)).rstrip() for line in [header, *body]]
    counts = {state: sum(s.state == state for s in statuses) for state in STATES}
    lines.append("")
    lines.append(", ".join(f"{state}: {count}" for state, count in counts.items() if count) + f" (of {len(statuses)})")
    counted = [s for s in statuses if s.counted_as]
    if counted:
        lines.append(f"  {len(counted)} of the complete runs are finished runs of equal settings under another name or in "
                     f"another directory, "
                     f"e.g. {counted[0].cfg.run_name()} as {counted[0].counted_as}")
    for state, (word, meaning) in STATES.items():
        if counts[state] and state != "complete":
            lines.append(f"  {word}: {meaning}")
    lines.extend(f"  {s.cfg.run_name()}: {s.detail}" for s in statuses
                 if s.state in ("running", "failed", "damaged") and s.detail)
    left = _work_left(statuses)
    if left:
        lines.append(left)
    return "\n".join(lines)


def _table(statuses: list[RunStatus]) -> tuple[dict[str, dict[int, str]], list[int]]:
    """Rows by method (label, env and learner where the study varies them), columns by seed."""
    envs = {s.cfg.env for s in statuses}
    learners = {s.cfg.learner for s in statuses}
    rows: dict[str, dict[int, str]] = {}
    for status in statuses:
        cfg = status.cfg
        label = cfg.label or cfg.curriculum
        if len(learners) > 1:
            label = f"{label}+{cfg.learner}"
        if len(envs) > 1:
            label = f"{cfg.env}: {label}"
        cells = rows.setdefault(label, {})
        # two configs with one label and seed (an unlabelled sweep) share the cell rather than hide one
        cells[cfg.seed] = f"{cells[cfg.seed]} | {status.cell()}" if cfg.seed in cells else status.cell()
    return rows, sorted({s.cfg.seed for s in statuses})


def _work_left(statuses: list[RunStatus]) -> str:
    """Runs and env steps left, in core-hours at the finished runs' median pace (if any finished).

    A failed run counts in full: whether its retry can resume is known only when it is retried.
    """
    unfinished = [s for s in statuses if s.state != "complete"]
    if not unfinished:
        return "nothing left to run"
    steps = sum(s.cfg.total_steps - (s.env_steps if s.state in ("running", "interrupted") else 0) for s in unfinished)
    text = f"left: {len(unfinished)} runs, {steps / 1e6:.2f}M env steps"
    paces = [s.cfg.total_steps / s.wall_time_s for s in statuses if s.state == "complete" and s.wall_time_s]
    if paces:
        pace = statistics.median(paces)
        text += f", about {steps / pace / 3600:.1f} core-hours at the finished runs' median {pace:,.0f} steps/s"
    return text
