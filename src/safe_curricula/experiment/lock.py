"""One writer per run directory: ``run.lock``, held by whoever writes the run for as long as it does.

Two drivers on one output directory (a second terminal, a rerun before the first stopped, two Ray
drivers on a shared filesystem) otherwise both train the same run and interleave its logs, and
every curve computed from them is wrong. So every writer (``train`` and ``--resume``, each grid
worker, ``sweep``) holds the lock:

- the OS lock (``flock``) on ``run.lock`` is what excludes; the kernel drops it when its holder
  dies, however it dies;
- a JSON record in the file (pid, host, since) names the holder to whoever is refused.

A clean release deletes the file, so a record whose ``flock`` is free was left by a holder that
died. On this host that is certain (the kernel would still hold the lock of a live process), so
the lock is taken over with a warning. A record from another host is not taken over: if the
filesystem does not share ``flock`` between hosts, the record is the only sign that the holder
still runs there (the README's section on run directories says which filesystems do).

Readers (``report``, a grid deciding what to run) never take the lock, so they cannot make a
writer fail; they read the record and check the pid (:func:`live_holder`).
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
import time
import warnings
from contextlib import suppress
from dataclasses import asdict, dataclass
from pathlib import Path

from safe_curricula.errors import RunLockedError, RunWarning
from safe_curricula.experiment.io import storage

FILENAME = "run.lock"


@dataclass(frozen=True)
class Holder:
    """Who holds (or held) a run's lock."""

    pid: int
    host: str
    since: str  # UTC, ISO 8601

    @classmethod
    def this_process(cls) -> "Holder":
        return cls(os.getpid(), socket.gethostname(), time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))

    def describe(self) -> str:
        return f"pid {self.pid} on {self.host} since {self.since}"

    def on_this_host(self) -> bool:
        return self.host == socket.gethostname()

    def alive(self) -> bool:
        """True unless it is on this host and no process has its pid (another host's: unknowable)."""
        if not self.on_this_host():
            return True
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # exists, owned by someone else
            return True
        return True


class RunLock:
    """The exclusive lock of one run directory; ``with RunLock(run_dir):`` around every write to it."""

    def __init__(self, run_dir: Path) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / FILENAME
        self._fd: int | None = None

    def __enter__(self) -> "RunLock":
        self.acquire()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()

    def acquire(self) -> None:
        """Take the lock or raise :class:`RunLockedError` naming the holder; never waits."""
        fd = self._open_locked()
        previous = _read_record(fd)
        if previous is not None and not previous.on_this_host():
            os.close(fd)  # the record stays: it is the other host's
            raise RunLockedError(f"run '{self.run_dir}' has the lock record of {previous.describe()}, which this "
                                 f"host cannot check; if that process is gone, delete '{self.path}'")
        self._fd = fd
        try:
            if previous is not None:
                warnings.warn(f"run '{self.run_dir}': taking over the lock left by {previous.describe()}, "
                              f"which no longer runs", RunWarning, stacklevel=3)
            with storage(self.path):
                os.ftruncate(fd, 0)
                os.pwrite(fd, json.dumps(asdict(Holder.this_process())).encode(), 0)
                os.fsync(fd)
        except BaseException:
            self.release()
            raise

    def release(self) -> None:
        """Delete the file while still holding it (the next writer creates a fresh one), then unlock."""
        if self._fd is None:
            return
        with suppress(OSError):  # gone or undeletable: the next writer then finds a dead holder's record
            self.path.unlink()
        os.close(self._fd)
        self._fd = None

    def _open_locked(self) -> int:
        """An fd of ``run.lock`` holding its ``flock``, retried if a releasing holder deleted the file meanwhile."""
        while True:
            with storage(self.path):
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_record(fd)
                os.close(fd)
                raise RunLockedError(locked_message(self.run_dir, holder)) from None
            if _still_linked(fd, self.path):
                return fd
            os.close(fd)


def live_holder(run_dir: Path) -> Holder | None:
    """The process writing ``run_dir`` as far as its lock record tells, or None (without locking)."""
    path = Path(run_dir) / FILENAME
    with storage(path, "read"):
        try:
            fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
        except FileNotFoundError:
            return None
    try:
        holder = _read_record(fd)
    finally:
        os.close(fd)
    return holder if holder is not None and holder.alive() else None


def locked_message(run_dir: Path, holder: Holder | None) -> str:
    """What a second writer is told: which run, and who writes it since when."""
    who = holder.describe() if holder else "another process (which has not recorded itself yet)"
    return f"run '{run_dir}' is being written by {who}; wait for it to finish or stop it"


def _read_record(fd: int) -> Holder | None:
    """The record in an open lock file; None if it is empty or not a record (a holder that died while writing it)."""
    try:
        data = json.loads(os.pread(fd, 4096, 0) or b"null")
        return Holder(int(data["pid"]), str(data["host"]), str(data["since"]))
    except (OSError, ValueError, TypeError, KeyError):
        return None


def _still_linked(fd: int, path: Path) -> bool:
    try:
        mine, current = os.fstat(fd), os.stat(path)
    except FileNotFoundError:
        return False
    return (mine.st_dev, mine.st_ino) == (current.st_dev, current.st_ino)
