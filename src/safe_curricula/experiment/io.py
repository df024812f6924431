"""Atomic file writes, append-only CSV logs that can be rolled back to a checkpoint, gzipped finished logs.

Every write names its file when the OS refuses it (:class:`StorageError`): the ``OSError`` of a
``write()`` on a full disk carries no file name, and "No space left on device" alone does not
say which run is stuck.
"""

from __future__ import annotations

import csv
import gzip
import io
import os
import tempfile
import zlib
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping

from safe_curricula.errors import StorageError, UserError

#: The process umask, read once (``os.umask`` can only be read by setting it). Atomic writes give
#: their file the mode ``open()`` would, not mkstemp's private 0600: run directories are shared
#: (a report by a colleague, a Ray worker under another user, a web server over the results).
_UMASK = os.umask(0o022)
os.umask(_UMASK)
FILE_MODE = 0o666 & ~_UMASK


@contextmanager
def storage(path: Path, action: str = "write") -> Iterator[None]:
    """Turn an ``OSError`` while touching ``path`` into a one-line :class:`StorageError` naming it."""
    try:
        yield
    except OSError as exc:
        raise StorageError(path, exc, action) from exc


def runs_below(root: Path, marker: str | tuple[str, ...], kind: str, plural: str) -> list[Path]:
    """The directories below ``root`` that hold ``marker`` (e.g. a run's ``config.yaml``), or any of several, sorted.

    A missing ``root`` or one without such a directory is a one-line :class:`UserError`, e.g.
    "no finished runs under 'x' (a finished run directory holds summary.json)".
    """
    root = Path(root)
    markers = (marker,) if isinstance(marker, str) else marker
    if not root.is_dir():
        raise UserError(f"runs directory '{root}' does not exist or is not a directory")
    found = sorted({path.parent for name in markers for path in root.rglob(name)})
    if not found:
        named = " or ".join((", ".join(markers[:-1]), markers[-1])) if len(markers) > 1 else markers[0]
        raise UserError(f"no {plural} under '{root}' (a {kind} directory holds {named})")
    return found


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write via a temp file in the same directory and ``os.replace``: readers never see half a file.

    On any failure (a full disk mid-write included) the temp file is removed and ``path`` keeps
    its previous content, so a checkpoint is either the old one or the new one, never a torn one.
    """
    with storage(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                os.fchmod(handle.fileno(), FILE_MODE)
                handle.write(data)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


class CsvLog:
    """A CSV file written row by row; ``truncate(n)`` drops rows written after a checkpoint.

    A row cut short by a full disk is dropped by that ``truncate`` on resume, like any row
    written after the checkpoint.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.fields: list[str] | None = None
        self.rows = 0
        if path.exists():
            with storage(path, "read"), path.open(newline="") as handle:
                reader = csv.reader(handle)
                header = next(reader, None)
                self.fields = header
                self.rows = sum(1 for _ in reader)

    def write(self, row: Mapping[str, Any]) -> None:
        if self.fields is None:
            self.fields = list(row)
            atomic_write_text(self.path, ",".join(self.fields) + "\n")
        missing = [key for key in row if key not in self.fields]
        if missing:
            raise RuntimeError(f"{self.path.name}: new columns {missing} after the header was written")
        buffer = io.StringIO()
        csv.DictWriter(buffer, self.fields, restval="").writerow({k: _fmt(v) for k, v in row.items()})
        self._append(buffer.getvalue())
        self.rows += 1

    def _append(self, line: str) -> None:
        with storage(self.path), self.path.open("a", newline="") as handle:
            handle.write(line)

    def truncate(self, rows: int) -> None:
        """Keep the header and the first ``rows`` rows (used when resuming from a checkpoint).

        Line endings are kept as written (rows end in ``\\r\\n``), so a resumed log is byte for
        byte the uninterrupted run's, and so is its gzipped copy.
        """
        if not self.path.exists():
            self.rows = 0
            return
        with storage(self.path, "read"), self.path.open(newline="") as handle:
            lines = handle.read().splitlines(keepends=True)
        kept = lines[: rows + 1]
        atomic_write_text(self.path, "".join(kept))
        self.rows = max(len(kept) - 1, 0)


#: The logs a finished run keeps gzipped (``<name>.gz``): its two large ones. Readers find either
#: form through :func:`log_path`; ``eval.csv`` stays plain (a few kB, read by people too).
FINISHED_LOGS_GZIPPED = ("metrics.csv", "eval_contexts.csv")


def gzip_log(path: Path) -> Path:
    """Replace a log no one appends to any more by ``<name>.gz``; returns the new file.

    The gzip is deterministic (mtime 0, no file name in its header), so a committed run's file
    changes only with its content. It is written atomically and read back before the plain file
    is deleted, so a crash leaves the plain file, or both, never a log that is lost or torn.
    """
    target = path.with_name(path.name + ".gz")
    with storage(path, "read"):
        data = path.read_bytes()
    atomic_write_bytes(target, gzip.compress(data, mtime=0))
    with storage(target, "read"):
        same = gzip.decompress(target.read_bytes()) == data
    if not same:
        target.unlink()
        raise UserError(f"'{target}' did not decompress to the bytes of '{path}'; kept '{path}'")
    with storage(path):
        path.unlink()
    return target


def logged_rows(path: Path) -> int:
    """Rows (after the header) of a CSV log kept plain or gzipped; 0 if it does not exist or cannot be
    read (a status probe: the readers of the log's content name its damage). Reads only."""
    try:
        return max(len(read_log(path).splitlines()) - 1, 0)
    except (OSError, EOFError, zlib.error):
        return 0


def log_path(path: Path) -> Path:
    """The file a log is kept in: ``path`` while it is written, ``<name>.gz`` once :func:`gzip_log` ran."""
    gzipped = path.with_name(path.name + ".gz")
    return gzipped if not path.exists() and gzipped.exists() else path


def read_log(path: Path) -> bytes:
    """The bytes of log ``path``, kept plain or gzipped (OS and decompression errors raised as they are)."""
    kept = log_path(path)
    data = kept.read_bytes()
    return gzip.decompress(data) if kept != path else data


def read_log_text(path: Path, error: type[Exception]) -> str:
    """The text of log ``path``, kept plain or gzipped; a missing or unreadable one raises ``error``
    with a one-line message naming the file (readers of a run's files each have their own error)."""
    try:
        return read_log(path).decode()
    except FileNotFoundError:
        raise error(f"{path.name} is missing") from None
    except (OSError, EOFError, zlib.error, UnicodeDecodeError) as exc:
        raise error(f"cannot read {log_path(path).name} ({exc})") from None


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    return value
