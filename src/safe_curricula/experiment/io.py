"""Atomic file writes, append-only CSV logs that can be rolled back to a checkpoint, a finished run's logs in one archive.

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
import zipfile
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


#: A finished run keeps its logs in one deflated archive, :data:`LOG_BUNDLE`: nothing appends to
#: them any more, and a study of hundreds of runs tracks one file a run instead of four (a maze
#: run's metrics.csv is 240 kB plain, 80 kB deflated). Readers find a log wherever it is kept
#: through :func:`read_log`; ``unzip -p logs.zip eval.csv`` shows one to a person.
FINISHED_LOGS = ("metrics.csv", "eval.csv", "eval_contexts.csv", "sweep.csv")
LOG_BUNDLE = "logs.zip"
#: what reading a damaged log can raise besides a missing file (a torn archive or gzip stream)
LOG_READ_ERRORS = (OSError, EOFError, zlib.error, zipfile.BadZipFile)
#: the archive members' time stamp: fixed, so that a committed run's archive changes only with its logs
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def bundle_logs(run_dir: Path) -> int:
    """Move a finished run's plain (or gzipped) logs into its :data:`LOG_BUNDLE`; how many it moved.

    A log already in the archive is replaced by a plain one beside it (``sweep`` writes a new
    sweep that way). The archive is deterministic (fixed time stamps and member order), written
    atomically and read back before a source file is deleted, so a crash leaves the sources, or
    both, never a log that is lost or torn.
    """
    run_dir = Path(run_dir)
    bundle = run_dir / LOG_BUNDLE
    moved = [name for name in FINISHED_LOGS if _loose_log(run_dir / name) is not None]
    if not moved:
        return 0
    logs = {name: read_log(run_dir / name) for name in FINISHED_LOGS if log_exists(run_dir / name)}
    atomic_write_bytes(bundle, _zipped(logs))
    with storage(bundle, "read"), zipfile.ZipFile(bundle) as archive:
        same = all(archive.read(name) == data for name, data in logs.items())
    if not same:
        raise UserError(f"'{bundle}' did not read back as the logs it was written from; kept them as they were")
    for name in moved:  # both forms, should a crash have left a plain log beside its gzipped copy
        for kept in (run_dir / name, run_dir / f"{name}.gz"):
            with storage(kept):
                kept.unlink(missing_ok=True)
    return len(moved)


def _zipped(logs: Mapping[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, data in logs.items():
            member = zipfile.ZipInfo(name, date_time=_ZIP_EPOCH)
            member.compress_type, member.external_attr = zipfile.ZIP_DEFLATED, 0o644 << 16
            archive.writestr(member, data, compresslevel=6)
    return buffer.getvalue()


def _loose_log(path: Path) -> Path | None:
    """The file log ``path`` is kept in outside the archive: itself, or ``<name>.gz`` (how runs
    finished before the archive kept their two large logs), or None."""
    gzipped = path.with_name(path.name + ".gz")
    return path if path.exists() else gzipped if gzipped.exists() else None


def finished_logs(run_dir: Path) -> list[Path]:
    """The files that hold logs of a finished run: its archive, and gzipped logs of the former layout."""
    kept = [Path(run_dir) / LOG_BUNDLE, *(Path(run_dir) / f"{name}.gz" for name in FINISHED_LOGS)]
    return [path for path in kept if path.exists()]


def log_path(path: Path) -> Path:
    """The file log ``path`` is kept in: ``path`` while it is written, the run's :data:`LOG_BUNDLE`
    once it finished (``<name>.gz`` in the former layout); ``path`` if there is none."""
    loose = _loose_log(path)
    bundle = path.with_name(LOG_BUNDLE)
    return loose if loose is not None else bundle if bundle.exists() else path


def log_exists(path: Path) -> bool:
    """Whether log ``path`` is kept anywhere: plain, gzipped, or in the run's archive. Reads only."""
    if _loose_log(path) is not None:
        return True
    try:
        with zipfile.ZipFile(path.with_name(LOG_BUNDLE)) as archive:
            return path.name in archive.namelist()
    except LOG_READ_ERRORS:
        return False


def logged_rows(path: Path) -> int:
    """Rows (after the header) of a CSV log wherever it is kept; 0 if it does not exist or cannot be
    read (a status probe: the readers of the log's content name its damage). Reads only."""
    try:
        return max(len(read_log(path).splitlines()) - 1, 0)
    except LOG_READ_ERRORS:
        return 0


def read_log(path: Path) -> bytes:
    """The bytes of log ``path`` wherever it is kept (:func:`log_path`); a log that is nowhere raises
    ``FileNotFoundError``, a damaged one what reading it raises (:data:`LOG_READ_ERRORS`)."""
    kept = log_path(path)
    if kept.name == LOG_BUNDLE:
        with zipfile.ZipFile(kept) as archive:
            if path.name not in archive.namelist():
                raise FileNotFoundError(f"{path.name} is not in {kept}")
            return archive.read(path.name)
    data = kept.read_bytes()
    return gzip.decompress(data) if kept != path else data


def read_log_text(path: Path, error: type[Exception]) -> str:
    """The text of log ``path`` wherever it is kept; a missing or unreadable one raises ``error``
    with a one-line message naming the file (readers of a run's files each have their own error)."""
    try:
        return read_log(path).decode()
    except FileNotFoundError:
        raise error(f"{path.name} is missing") from None
    except (*LOG_READ_ERRORS, UnicodeDecodeError) as exc:
        kept = log_path(path)
        where = f"{path.name} in {kept.name}" if kept.name == LOG_BUNDLE else kept.name
        raise error(f"cannot read {where} ({exc})") from None


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    return value
