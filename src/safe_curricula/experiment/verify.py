"""``safe-curricula verify``: prove that finished runs are the runs that finished, or say which are not.

Every run directory below the given paths is checked three ways: its files against its manifest
(:mod:`~safe_curricula.experiment.manifest`), its logs against its summary, and its config
against its directory's name (:func:`~safe_curricula.experiment.integrity.check_content`). A run
made before manifests existed is proved by the last two alone and counted as "no manifest", not
as damaged; ``compact`` adds its manifest. A run still being written, or one that never finished,
is counted as unfinished and not judged.

Nothing is locked or written, so it is safe on a results tree a grid is still writing into.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Collection, Sequence

from safe_curricula.errors import UserError
from safe_curricula.experiment.integrity import check_content
from safe_curricula.experiment.io import runs_below
from safe_curricula.experiment.lock import live_holder
from safe_curricula.experiment.manifest import FILENAME as MANIFEST, check_manifest

#: the verdicts, in the order of the closing count: ``ok`` (its files are those its manifest records,
#: and they agree), ``no manifest`` (made before manifests; its logs, summary and config agree),
#: ``damaged`` (a file differs from its manifest, or its files disagree), ``unfinished`` (no
#: summary.json and no manifest, or a live process writes it: not judged)
STATES = ("ok", "no manifest", "damaged", "unfinished")
#: the end of a run directory's name: the seed and the config hash (``maze-scg-ppo_lag-s1-0f3a9c2e``)
RUN_NAME_END = re.compile(r"-s\d+-[0-9a-f]{8}$")


@dataclass(frozen=True)
class RunCheck:
    """One run directory's verdict, and the problems behind it."""

    run_dir: Path
    state: str
    problems: tuple[str, ...] = ()
    #: its config.yaml is another run's, or no run's at all: nothing may train over it
    identity_in_doubt: bool = False

    @property
    def whole(self) -> bool:
        return self.state in ("ok", "no manifest")

    def describe(self) -> str:
        return "; ".join(self.problems)

    def advice(self) -> str:
        """What to do about a damaged run: only a run whose identity is sure may be trained again."""
        restore = f"restore it from git (git checkout -- {self.run_dir})"
        if self.identity_in_doubt:
            return f"its identity is in doubt, so no grid trains over it: {restore} or delete it"
        return f"{restore} if it is committed, or rerun its study's grid, which trains it again from the start"

    def line(self) -> str:
        return f"damaged {self.run_dir}: {self.describe()}; {self.advice()}"


@dataclass(frozen=True)
class Verification:
    """The checks of every run found, and the time they took."""

    checks: list[RunCheck]
    seconds: float

    @property
    def damaged(self) -> list[RunCheck]:
        return [check for check in self.checks if check.state == "damaged"]

    def describe(self) -> str:
        """The closing count, e.g. ``363 runs checked in 2.1 s: 0 ok, 361 no manifest, 0 damaged, 2 unfinished``."""
        counts = ", ".join(f"{sum(c.state == state for c in self.checks)} {state}" for state in STATES)
        runs = f"{len(self.checks)} run{'' if len(self.checks) == 1 else 's'}"
        text = f"{runs} checked in {self.seconds:.1f} s: {counts}"
        if any(check.state == "no manifest" for check in self.checks):
            text += " (safe-curricula compact RUNS_DIR adds the missing manifests)"
        return text


def check_run(run_dir: Path) -> RunCheck:
    """The verdict on one run directory (see :data:`STATES`); one that a live process writes is not judged."""
    run_dir = Path(run_dir)
    holder = live_holder(run_dir)
    if holder is not None:
        return RunCheck(run_dir, "unfinished", (f"a live process writes it ({holder.describe()})",))
    return check_files(run_dir)


def check_files(run_dir: Path, ignore: Collection[str] = ()) -> RunCheck:
    """The verdict on a run directory's files, whoever holds its lock, for a writer about to rewrite it.

    The manifest's entries of the files in ``ignore`` (those the writer replaces) are not compared.
    """
    run_dir = Path(run_dir)
    manifest = check_manifest(run_dir, ignore)
    if manifest is None and not (run_dir / "summary.json").is_file():
        return RunCheck(run_dir, "unfinished")
    content = check_content(run_dir)
    problems = tuple(dict.fromkeys((*content.problems, *(manifest or ()))))  # "summary.json is missing" once
    if problems:
        return RunCheck(run_dir, "damaged", problems, content.identity_in_doubt)
    return RunCheck(run_dir, "ok" if manifest is not None else "no manifest")


def verify_runs(paths: Sequence[Path]) -> Verification:
    """Check every run directory below ``paths`` (each a run directory or a tree of them)."""
    start = time.perf_counter()
    found = dict.fromkeys(run_dir for path in paths for run_dir in run_dirs(Path(path)))
    checks = [check_run(run_dir) for run_dir in found]
    return Verification(checks, time.perf_counter() - start)


def run_dirs(root: Path) -> list[Path]:
    """The run directories below ``root``: those holding a config or a manifest, or a summary under a run's name.

    A directory with only a summary under another name is some other program's result (the
    learner study keeps OmniSafe's runs beside its own) and is not a run of this package.
    """
    markers = ("config.yaml", MANIFEST, "summary.json")
    found = [path for path in runs_below(root, markers, "run", "run directories")
             if RUN_NAME_END.search(path.name) or any((path / name).is_file() for name in markers[:2])]
    if not found:
        raise UserError(f"no run directories under '{root}' (a run directory holds config.yaml or {MANIFEST})")
    return found
