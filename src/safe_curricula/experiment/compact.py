"""``safe-curricula compact``: bring run directories into the compact layout, losing nothing.

A run of the legacy layout keeps one ``curriculum/iteration-NNNN.npz`` per snapshot, 100 files
for 500 iterations. Compaction moves them into the run's ``curriculum.snapshots``
(:func:`~safe_curricula.experiment.snapshots.migrate`, which compares every array before it
deletes a file). A finished run's logs are moved into its ``logs.zip`` and its
snapshots packed into ``curriculum.npz`` (:func:`~safe_curricula.experiment.snapshots.pack`), as a
run that finishes now does; a packed file of an earlier packing is repacked
(:func:`~safe_curricula.experiment.snapshots.repack`: half-precision particles within the task's
bounds); its old file is kept, hidden, until the manifest records the new one, so a compaction
stopped in between is undone by the next one. A run whose files differ from its manifest is left
as it is.

It holds each run's lock while it works, so a run that a live process writes is left alone. An
unfinished run that nobody writes is compacted too: its legacy checkpoint counts no snapshot
records, and a resume takes the records up to the checkpoint's iteration, as it would have taken
the ``.npz`` files.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import UserError
from safe_curricula.experiment import manifest, packed, snapshots
from safe_curricula.experiment.config import load_yaml
from safe_curricula.experiment.io import LOG_BUNDLE, atomic_write_bytes, bundle_logs, runs_below
from safe_curricula.experiment.lock import RunLock


#: a packed file as it was before its repack (hidden: no manifest covers it), kept until the
#: manifest records the repacked file
REPACK_BACKUP = f".{packed.FILENAME}.before-repack"


@dataclass(frozen=True)
class Footprint:
    """Files and bytes below a directory."""

    files: int
    size: int

    @classmethod
    def of(cls, root: Path) -> "Footprint":
        sizes = [path.stat().st_size for path in root.rglob("*") if path.is_file()]
        return cls(len(sizes), sum(sizes))

    def describe(self) -> str:
        return f"{self.files} files, {self.size / 1e6:.1f} MB"


@dataclass
class Compaction:
    """What compacting one directory of runs did, and the runs it left as they were (one line each)."""

    root: Path
    before: Footprint
    after: Footprint
    moved: int = 0
    bundled: int = 0
    packed: int = 0
    repacked: int = 0
    problems: list[str] = field(default_factory=list)

    def describe(self) -> str:
        return (f"{self.root}: {self.before.describe()} -> {self.after.describe()}; {self.moved} snapshots moved "
                f"into {snapshots.FILENAME}, {self.bundled} logs moved into {LOG_BUNDLE}, {self.packed} runs' "
                f"snapshots packed into {packed.FILENAME}, {self.repacked} repacked")


def compact_runs(root: Path) -> Compaction:
    """Compact every run directory (one with a ``config.yaml``) below ``root``; idempotent.

    A run another process holds, or one that cannot be compacted (a damaged snapshot), is left
    as it is with a one-line reason in ``problems``.
    """
    root = Path(root)
    runs = runs_below(root, "config.yaml", "run", "run directories")
    result = Compaction(root, Footprint.of(root), Footprint(0, 0))
    for run_dir in runs:
        try:
            with RunLock(run_dir):
                _finish_interrupted_repack(run_dir)
                _refuse_damaged(run_dir)
                result.moved += snapshots.migrate(run_dir)
                result.bundled += _bundle_finished(run_dir)
                packed_now, repacked = _pack_finished(run_dir)
                result.packed += packed_now
                result.repacked += repacked
                # a finished run's files as compaction left them; a repacked file was rewritten on purpose
                manifest.update_manifest(run_dir, rewritten=(packed.FILENAME,) if repacked else ())
                (run_dir / REPACK_BACKUP).unlink(missing_ok=True)
        except UserError as exc:
            result.problems.append(f"run '{run_dir.name}' left as it is: {exc}")
    result.after = Footprint.of(root)
    return result


def _refuse_damaged(run_dir: Path) -> None:
    """Change nothing in a run whose files differ from its manifest: a rewritten file (the logs'
    archive, the packed snapshots) would no longer show what differed, and its new manifest would
    record the damage as whole."""
    damage = manifest.check_manifest(run_dir)
    if damage:
        raise UserError(f"its files differ from its manifest ({'; '.join(damage)})")


def _bundle_finished(run_dir: Path) -> int:
    """Move a finished run's logs into its archive (an unfinished one still appends to them); how many."""
    if not (run_dir / "summary.json").is_file():
        return 0
    return bundle_logs(run_dir)


def _pack_finished(run_dir: Path) -> tuple[int, int]:
    """Pack a finished run's snapshots (an unfinished one still appends to its record file), or
    repack its packed file; (1, 0), (0, 1) or (0, 0)."""
    if not (run_dir / "summary.json").is_file():
        return 0, 0
    bounds = _task_bounds(run_dir)
    if snapshots.pack(run_dir, bounds):
        return 1, 0
    def keep_old() -> None:  # only when a repack will replace the file
        atomic_write_bytes(run_dir / REPACK_BACKUP, (run_dir / packed.FILENAME).read_bytes())

    return 0, int(snapshots.repack(run_dir, bounds, before_replace=keep_old))


def _finish_interrupted_repack(run_dir: Path) -> None:
    """After a compaction stopped between a repack and the manifest: keep the repacked file if the
    manifest records it, else put the old file back (it repacks again); if the manifest records
    neither, leave both for :func:`_refuse_damaged` to report."""
    backup = run_dir / REPACK_BACKUP
    if not backup.is_file():
        return
    current = run_dir / packed.FILENAME
    if current.is_file() and manifest.recorded_as(run_dir, packed.FILENAME, current):
        backup.unlink()
    elif manifest.recorded_as(run_dir, packed.FILENAME, backup) is not False:
        os.replace(backup, current)


def _task_bounds(run_dir: Path) -> np.ndarray | None:
    """The bounds the run's particles keep their side of; None (particles kept float32) for an env
    this process does not know."""
    try:
        return packed.task_bounds(curriculum_task(str(load_yaml(run_dir / "config.yaml", "run config")["env"])))
    except (UserError, KeyError):
        return None
