"""Run directories in the earlier layouts, made from runs the train loop writes now.

Before ``curriculum.npz`` a finished run kept its snapshots in ``curriculum.snapshots``, one
``.npz`` record each: :func:`to_record_layout` turns a packed run into that, with the packed
arrays. Before ``curriculum.snapshots`` the loop wrote each snapshot's same ``.npz`` bytes to
``curriculum/iteration-NNNN.npz``, kept ``eval_contexts.csv`` plain and checkpointed no snapshot
count; :func:`to_legacy_layout` turns a run of today into exactly that. Both layouts are older
than manifests, so the run's ``manifest.json`` goes too.
"""

from __future__ import annotations

import gzip
from pathlib import Path

from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment import manifest, packed, snapshots
from safe_curricula.experiment.io import FINISHED_LOGS, LOG_BUNDLE, log_exists, read_log

#: the logs a finished run gzipped (``<name>.gz``) before its logs went into one archive
GZIPPED_BEFORE_THE_ARCHIVE = ("metrics.csv", "eval_contexts.csv")


def to_record_layout(run_dir: Path) -> None:
    """A packed run's snapshots back in ``curriculum.snapshots`` (a no-op for a run that is not packed)."""
    (run_dir / manifest.FILENAME).unlink(missing_ok=True)
    packed_path = run_dir / packed.FILENAME
    if not packed_path.exists():
        return
    for iteration, snapshot in snapshots.run_snapshots(run_dir).items():
        snapshots.append(run_dir / snapshots.FILENAME, iteration, snapshots.encode(snapshot.arrays()))
    packed_path.unlink()


def to_plain_logs(run_dir: Path) -> None:
    """A finished run's logs plain again, as runs finished before their logs were archived kept them."""
    for name in FINISHED_LOGS:
        if log_exists(run_dir / name):
            (run_dir / name).write_bytes(read_log(run_dir / name))
    (run_dir / LOG_BUNDLE).unlink(missing_ok=True)
    (run_dir / manifest.FILENAME).unlink(missing_ok=True)


def to_gzipped_logs(run_dir: Path) -> None:
    """A finished run's two large logs gzipped, the others plain: the layout before the archive."""
    to_plain_logs(run_dir)
    for name in GZIPPED_BEFORE_THE_ARCHIVE:
        (run_dir / f"{name}.gz").write_bytes(gzip.compress((run_dir / name).read_bytes(), mtime=0))
        (run_dir / name).unlink()


def to_legacy_layout(run_dir: Path) -> None:
    to_record_layout(run_dir)
    folder = run_dir / snapshots.LEGACY_DIR
    folder.mkdir()
    for iteration, payload in snapshots.read_records(run_dir / snapshots.FILENAME).items():
        (folder / f"iteration-{iteration:04d}.npz").write_bytes(payload)
    (run_dir / snapshots.FILENAME).unlink()
    to_plain_logs(run_dir)
    if (run_dir / "checkpoint" / ckpt.FILENAME).exists():
        payload = ckpt.load_checkpoint(run_dir / "checkpoint")
        del payload["logs"]["snapshots"]
        ckpt.save_checkpoint(run_dir / "checkpoint", payload)
