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
from safe_curricula.experiment.io import FINISHED_LOGS_GZIPPED


def to_record_layout(run_dir: Path) -> None:
    """A packed run's snapshots back in ``curriculum.snapshots`` (a no-op for a run that is not packed)."""
    (run_dir / manifest.FILENAME).unlink(missing_ok=True)
    packed_path = run_dir / packed.FILENAME
    if not packed_path.exists():
        return
    for iteration, snapshot in snapshots.run_snapshots(run_dir).items():
        snapshots.append(run_dir / snapshots.FILENAME, iteration, snapshots.encode(snapshot.arrays()))
    packed_path.unlink()


def to_legacy_layout(run_dir: Path) -> None:
    to_record_layout(run_dir)
    folder = run_dir / snapshots.LEGACY_DIR
    folder.mkdir()
    for iteration, payload in snapshots.read_records(run_dir / snapshots.FILENAME).items():
        (folder / f"iteration-{iteration:04d}.npz").write_bytes(payload)
    (run_dir / snapshots.FILENAME).unlink()
    for name in FINISHED_LOGS_GZIPPED:  # plain, as before the finished logs were gzipped
        gzipped = run_dir / f"{name}.gz"
        if gzipped.exists():
            (run_dir / name).write_bytes(gzip.decompress(gzipped.read_bytes()))
            gzipped.unlink()
    if (run_dir / "checkpoint" / ckpt.FILENAME).exists():
        payload = ckpt.load_checkpoint(run_dir / "checkpoint")
        del payload["logs"]["snapshots"]
        ckpt.save_checkpoint(run_dir / "checkpoint", payload)
