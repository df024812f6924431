"""A run directory's lifecycle, apart from the training loop that fills it.

One writer at a time (its ``run.lock``); a finished run (``summary.json``) is never retrained; an
existing directory is only continued when asked (``resume``), from a checkpoint of the same config;
a run stopped before its first checkpoint starts over, one stopped after it without the checkpoint
(a lost checkpoint) is refused; a finished run's manifest lists the files that prove it whole.
It imports neither the learners nor JAX: readers of run directories (``grid --status``) need it too.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from safe_curricula.errors import CheckpointError, UserError
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment import manifest, packed, snapshots
from safe_curricula.experiment.config import RunConfig, read_run_config, write_config
from safe_curricula.experiment.io import FINISHED_LOGS, finished_logs, logged_rows, storage
from safe_curricula.experiment.lock import FILENAME as LOCK_FILENAME
from safe_curricula.experiment.lock import RunLock


@dataclass(frozen=True)
class Start:
    """How a locked run directory is to be trained: already finished (its ``summary``), or from the
    start or from its checkpoint (``resume``)."""

    resume: bool = False
    summary: dict[str, Any] | None = None


@contextmanager
def locked(run_dir: Path) -> Iterator[None]:
    """Create ``run_dir`` if needed and hold its lock: a second writer is refused (RunLockedError)."""
    with storage(run_dir):
        run_dir.mkdir(parents=True, exist_ok=True)
    with RunLock(run_dir):
        yield


def start(cfg: RunConfig, run_dir: Path, resume: bool) -> Start:
    """Check a locked ``run_dir`` against the request and leave it ready for the trainer.

    Never overwrites finished work: an existing run directory needs ``resume``; a finished run is
    returned as it is; a resumed run must have been written by the same config.
    """
    summary_path = run_dir / "summary.json"
    if summary_path.exists():
        if not resume:
            raise UserError(f"run '{run_dir}' is already complete (summary.json exists); choose another --out")
        return Start(summary=json.loads(summary_path.read_text()))
    if any(path.name != LOCK_FILENAME for path in run_dir.iterdir()) and not resume:
        raise UserError(f"run directory '{run_dir}' already exists: pass --resume to continue it")
    if resume and not (run_dir / "checkpoint" / ckpt.FILENAME).exists():
        _restart_before_first_checkpoint(run_dir, cfg)
        resume = False
    if resume:
        stored = read_run_config(run_dir / "config.yaml")
        if stored.digest() != cfg.digest():
            raise CheckpointError(f"'{run_dir}/config.yaml' differs from the requested config")
        finished = finished_logs(run_dir)
        if finished:  # appending to a new plain log would lose the archived rows at the next finish
            raise CheckpointError(f"cannot resume '{run_dir}': it finished ({finished[0].name}) but its summary.json "
                                  "is missing; restore it, or delete the directory to retrain")
    else:
        write_config(cfg, run_dir / "config.yaml")
    return Start(resume=resume)


def finish(run_dir: Path) -> None:
    """The files as they finished, beside their config: ``verify`` proves them whole."""
    manifest.write_manifest(run_dir)


def checkpoint_lost(run_dir: Path, cfg: RunConfig) -> bool:
    """True if the run logged past its first checkpoint but the checkpoint is not there.

    The first checkpoint follows the evaluation of iteration ``eval_every``, whose metrics row is
    already written, so a run killed during that evaluation has ``eval_every`` rows and no
    checkpoint yet. A run that logged more must have written one.
    """
    if (run_dir / "checkpoint" / ckpt.FILENAME).exists():
        return False
    return logged_rows(run_dir / "metrics.csv") > cfg.eval_every


def _restart_before_first_checkpoint(run_dir: Path, cfg: RunConfig) -> None:
    """Resume of a run without checkpoint: fine if it never reached one (nothing to lose, start over).

    If it did (:func:`checkpoint_lost`), refuse rather than silently retrain over checkpointed work.
    """
    if checkpoint_lost(run_dir, cfg):
        raise CheckpointError(f"cannot resume '{run_dir}': its checkpoint is missing; "
                              "delete the directory to restart (in a grid: --restart-lost)")
    for name in FINISHED_LOGS:
        (run_dir / name).unlink(missing_ok=True)
    for kept in finished_logs(run_dir):  # an earlier attempt's, had it finished
        kept.unlink()
    (run_dir / snapshots.FILENAME).unlink(missing_ok=True)
    (run_dir / packed.FILENAME).unlink(missing_ok=True)  # an earlier attempt's, had it finished
    for snapshot in snapshots.legacy_files(run_dir).values():
        snapshot.unlink()
