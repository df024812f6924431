"""Did a run's curriculum get where it should, and was its teacher healthy on the way? Per finished run.

These are the checks a user runs on their own runs (``safe-curricula diagnose RUNS...``) and the
study scripts under ``docs/results`` build their tables from, so "stopped short" means one thing:

- ``froze``: the particles' freeze test of :mod:`safe_curricula.analysis.progress` (over 40 % of
  the snapshots their squared W2 to the target fell by less than 10 % while fewer than half of them
  were in the target box);
- ``unmovable N``: N >= ``UNMOVABLE_RUN`` consecutive iterations whose last teacher update had no
  movable particle while some particle was outside the target box (the metrics log the last update
  of each iteration, so this is read at iteration resolution);
- ``outside k/n``: some particle was outside the target box at every one of the last ``END``
  snapshots, k of the n at the last. A window, not the last snapshot alone: particles that have
  arrived flicker in and out of the box's edge by a few hundredths, which is not stopping short.

Beside it: the particles' distance to the target at the last snapshot, the GP fits' health (their
hyper-parameters as the snapshots hold them), the teacher's retreats and waits, and its median time
per update (:mod:`safe_curricula.analysis.teacher_time`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safe_curricula.analysis.load import Run, load_runs
from safe_curricula.analysis.progress import run_progress
from safe_curricula.analysis.teacher_time import per_update_times
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import UserError

#: the last snapshots the ``outside`` test reads
END = 10
#: consecutive iterations without a movable particle that count as stopping short
UNMOVABLE_RUN = 50
#: the GPs a particle teacher fits, as its snapshots name them (``curriculum_gp_<name>_hyperparameters``)
GP_NAMES = ("return", "cost")
#: what ``diagnose`` can report (``--fields``), in its columns' order, with each column's header
HEADERS = {"stopped": "stopped short", "distance": "particles to target (last snapshot)", "gp": "GP fits",
           "stuck": "retreats / waits", "time": "teacher ms per update (median)"}
FIELDS = tuple(HEADERS)


def method_of(run: Run) -> str:
    """A run's method: its study label, or its curriculum where it has none."""
    return str(run.config.get("label") or run.curriculum)


def finished_runs(root: Path, env: str | None = None, method: str | None = None,
                  revision: int | None = None) -> list[Run]:
    """The runs under ``root`` that finished their full budget (only of ``env``, of ``method`` at
    curriculum ``revision`` when given), in path order: a study's tables compare like with like."""
    found = []
    for run in load_runs(root, skip_bad=True).runs:
        if not run.summary or run.summary["env_steps"] != run.config["total_steps"]:
            continue
        if env is not None and run.env != env:
            continue
        if method is not None and method_of(run) != method:
            continue
        if revision is not None and int(run.config.get("curriculum_revision") or 0) != revision:
            continue
        found.append(run)
    return found


def longest_unmovable(run: Run) -> int:
    """The longest run of iterations whose last update had no movable particle, some particle outside the box."""
    columns = ("curriculum_move_movable", "curriculum_particles_in_target")  # the latter a share of the particles
    if not all(column in run.metrics for column in columns):
        return 0
    movable, share_in_box = (run.metrics[column].to_numpy() for column in columns)
    longest = current = 0
    for flag in (movable == 0) & (share_in_box < 1):
        current = current + 1 if flag else 0
        longest = max(longest, current)
    return longest


@dataclass(frozen=True)
class StopShort:
    """How a particle curriculum ended: the three tests' readings (see the module's docstring) and
    where its particles were at the last snapshot."""

    froze: bool
    unmovable: int
    outside: tuple[int, ...]  # particles outside the target box at each of the last END snapshots
    particles: int
    w2: float  # squared W2 of the particles to the target
    in_target: float  # share of the particles in the target box

    @property
    def stops(self) -> tuple[str, ...]:
        """The ways the run stopped short; empty for a run that did not."""
        stops = ["froze"] if self.froze else []
        if self.unmovable >= UNMOVABLE_RUN:
            stops.append(f"unmovable {self.unmovable}")
        if min(self.outside) > 0:
            stops.append(f"outside {self.outside[-1]}/{self.particles}")
        return tuple(stops)

    @property
    def outside_last(self) -> int:
        return self.outside[-1]


def stop_short(run: Run) -> StopShort | None:
    """The stop-short readings of a run (None for a curriculum without particles)."""
    target = curriculum_task(run.env).target
    progress = run_progress(run.path, target)
    if progress is None:
        return None
    last = [run.snapshots[it].arrays()["curriculum_particles"] for it in sorted(run.snapshots)[-END:]]
    outside = tuple(int(np.sum(~target.contains(particles))) for particles in last)
    return StopShort(progress.froze(), longest_unmovable(run), outside, len(last[-1]), float(progress.w2[-1]),
                     float(progress.in_target[-1]))


@dataclass(frozen=True)
class GPFit:
    """One GP's fit over a run's snapshots: its last hyper-parameters and how often it explained nothing.

    A fit whose signal variance is below its noise variance predicts little more than its mean; a
    teacher steering by it steers by noise. Non-finite values mean the fit broke.
    """

    name: str
    lengthscale: float
    outputscale: float
    noise: float
    noise_dominated: float  # share of the snapshots with outputscale < noise

    @property
    def healthy(self) -> bool:
        finite = bool(np.all(np.isfinite([self.lengthscale, self.outputscale, self.noise])))
        return finite and self.outputscale >= self.noise

    def describe(self) -> str:
        state = "ok" if self.healthy else "unhealthy"
        return (f"{state} (l {self.lengthscale:.3g}, s2 {self.outputscale:.3g}, sn2 {self.noise:.3g}; "
                f"noise-dominated in {self.noise_dominated:.0%} of snapshots)")


def gp_fits(run: Run) -> tuple[GPFit, ...]:
    """The fits of the GPs the run's snapshots hold hyper-parameters of (none for other curricula)."""
    snapshots = [run.snapshots[it].arrays() for it in sorted(run.snapshots)]
    fits = []
    for name in GP_NAMES:
        key = f"curriculum_gp_{name}_hyperparameters"
        rows = np.array([arrays[key] for arrays in snapshots if key in arrays], dtype=float)
        if rows.size:
            fits.append(GPFit(name, *map(float, rows[-1]), float(np.mean(rows[:, 1] < rows[:, 2]))))
    return tuple(fits)


def last_count(run: Run, column: str) -> int | None:
    """A cumulative counter's final value (None for a run whose teacher does not log it)."""
    return int(run.metrics[column].iloc[-1]) if column in run.metrics else None


@dataclass(frozen=True)
class Diagnosis:
    """What ``diagnose`` reports of one run; None where the run's curriculum has no such thing."""

    run: str
    method: str
    seed: int
    stop: StopShort | None
    gp: tuple[GPFit, ...]
    retreats: int | None
    waits: int | None
    update_ms: float | None  # median teacher time per update

    def cells(self, fields: tuple[str, ...]) -> list[str]:
        """The row's cells of ``fields`` (of ``FIELDS``), '-' where there is nothing to report."""
        cells = {"stopped": self._stopped, "distance": self._distance, "gp": self._gp,
                 "stuck": self._stuck, "time": self._time}
        return [self.run, self.method, str(self.seed), *(cells[field]() for field in fields)]

    def _stopped(self) -> str:
        if self.stop is None:
            return "-"
        return ("yes: " + ", ".join(self.stop.stops)) if self.stop.stops else "no"

    def _distance(self) -> str:
        return "-" if self.stop is None else f"W2^2 {self.stop.w2:.3g}, {self.stop.in_target:.0%} in target"

    def _gp(self) -> str:
        return "; ".join(f"{fit.name} {fit.describe()}" for fit in self.gp) or "-"

    def _stuck(self) -> str:
        counts = (self.retreats, self.waits)
        return "-" if counts == (None, None) else " / ".join("-" if n is None else str(n) for n in counts)

    def _time(self) -> str:
        return "-" if self.update_ms is None else f"{self.update_ms:.1f}"


def diagnose(run: Run) -> Diagnosis:
    """Every reading of one run."""
    times = per_update_times(run)
    return Diagnosis(
        run=run.name, method=method_of(run), seed=run.seed, stop=stop_short(run), gp=gp_fits(run),
        retreats=last_count(run, "curriculum_stuck_resets"), waits=last_count(run, "curriculum_stuck_waits"),
        update_ms=None if times is None else float(np.median(times["update"])),
    )


def parse_fields(text: str | None) -> tuple[str, ...]:
    """``--fields`` as a tuple of ``FIELDS`` (all of them by default); an unknown one is a user error."""
    if not text:
        return FIELDS
    fields = tuple(item.strip() for item in text.split(",") if item.strip())
    unknown = [field for field in fields if field not in FIELDS]
    if unknown:
        raise UserError(f"unknown field '{unknown[0]}' (diagnose reports: {', '.join(FIELDS)})")
    return fields


def format_table(diagnoses: list[Diagnosis], fields: tuple[str, ...]) -> str:
    """A markdown table: one row per run."""
    headers = ["run", "method", "seed", *(HEADERS[field] for field in fields)]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(diagnosis.cells(fields)) + " |" for diagnosis in diagnoses]
    return "\n".join(lines)


def stopped_line(diagnoses: list[Diagnosis]) -> str:
    """How many of the runs stopped short, and which: the line a user reads first."""
    stopped = [diagnosis.run for diagnosis in diagnoses if diagnosis.stop is not None and diagnosis.stop.stops]
    return f"{len(stopped)} of {len(diagnoses)} runs stopped short" + (f": {', '.join(stopped)}" if stopped else "")
