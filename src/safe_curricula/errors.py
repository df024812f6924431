"""User-facing errors: the CLI prints these as one line and exits with status 2."""

from __future__ import annotations

import os
from pathlib import Path


class UserError(Exception):
    """Something the user must act on (bad input, a busy run, a full disk); the message says what and how."""


class ConfigError(UserError):
    """A config field is unknown, mistyped or out of range; the message names the field."""


class CheckpointError(UserError):
    """A checkpoint is missing, corrupt or belongs to another config."""


class RunLockedError(UserError):
    """Another process is writing the run directory (its lock names the holder)."""


class BadRunError(UserError):
    """A run whose logs repeat or miss iterations, or that another process still writes: readers refuse it."""


class SnapshotError(UserError):
    """A run's curriculum snapshots are damaged or do not match its checkpoint; the message names the file."""


class StorageError(UserError):
    """A file could not be written or read: no space, permission denied, read-only filesystem.

    Raised from the ``OSError`` at the place that knows which file it was about, because the
    ``OSError`` of a failed ``write()`` names no file at all.
    """

    def __init__(self, path: Path | str, exc: OSError, action: str = "write") -> None:
        cause = exc.strerror or (os.strerror(exc.errno) if exc.errno else str(exc))
        super().__init__(f"cannot {action} '{path}': {cause}")


class NumericError(UserError):
    """Training produced a NaN or inf (a loss, a parameter, the multiplier, the curriculum's state)."""


class RunWarning(UserWarning):
    """Worth telling the user, but the work goes on (e.g. a dead writer's lock taken over)."""


class EnvContractError(UserError):
    """An env does not keep the contextual-env contract (context option, info keys, context space)."""


class DeprecatedNameWarning(RunWarning):
    """A name that still works for one release: the message names its new spelling."""
