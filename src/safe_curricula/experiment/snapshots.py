"""A run's curriculum snapshots in one append-only file, ``curriculum.snapshots``.

Every ``eval_every`` iterations the loop saves a snapshot: the training episodes since the last
one and the curriculum's arrays (particles, ...), as the bytes of an ``.npz`` file. One file per
snapshot made a 500-iteration run 100 files and a study tens of thousands, so a run appends each
snapshot to one file as a record::

    magic (8 bytes) | iteration (uint32) | payload length (uint64) | CRC-32 of the payload (uint32) | payload

little-endian, where the payload is exactly the ``.npz`` file's bytes. A record is flushed and
fsynced before the checkpoint that counts it is written, so a crash can only tear the last
record: readers stop at the first record whose header or CRC is bad, and the next append first
cuts such a torn tail off. A bad record followed by a good one is damage, not a crash, and is
reported as such.

Runs written before this file existed keep one ``curriculum/iteration-NNNN.npz`` per snapshot
(the *legacy* layout). A finished run packs its snapshots into one small ``curriculum.npz``
(:mod:`~safe_curricula.experiment.packed`, :func:`pack`). :func:`run_snapshots` reads any of the
three layouts, and :func:`migrate` moves the legacy files into the record file (when such a run
resumes, and ``safe-curricula compact``).
"""

from __future__ import annotations

import io
import os
import struct
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Mapping

import numpy as np

from safe_curricula.errors import SnapshotError
from safe_curricula.experiment import packed
from safe_curricula.experiment.io import atomic_write_bytes, storage

FILENAME = "curriculum.snapshots"
LEGACY_DIR = "curriculum"
MAGIC = b"SCSNAP\x00\x01"
_HEADER = struct.Struct("<8sIQI")  # magic, iteration, payload length, CRC-32 of the payload


@dataclass(frozen=True)
class Record:
    """Where one snapshot's payload lies in the record file."""

    iteration: int
    offset: int
    length: int

    @property
    def end(self) -> int:
        return self.offset + self.length


# ---------------------------------------------------------------------------------------------- payloads
def encode(arrays: Mapping[str, np.ndarray]) -> bytes:
    """A snapshot's ``.npz`` bytes, as ``np.savez_compressed`` writes them (its zip entries carry no
    time stamp, so equal arrays give equal bytes: a resumed run's file equals an uninterrupted one's)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def decode(payload: bytes, where: str) -> dict[str, np.ndarray]:
    """The arrays of one snapshot's ``.npz`` bytes; ``where`` names the snapshot in the error."""
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise SnapshotError(f"cannot read {where} ({exc})") from None


# ---------------------------------------------------------------------------------------------- the record file
def scan(path: Path) -> list[Record]:
    """The good records of ``path`` in order (none if there is no file); a torn last record is left out.

    Raises :class:`SnapshotError` when a bad record is followed by a good one, or when the
    iterations do not increase: neither can a crash leave behind.
    """
    return _records(_read(path), path)


def read_records(path: Path) -> dict[int, bytes]:
    """Every good record's payload (``.npz`` bytes) by iteration."""
    data = _read(path)
    return {r.iteration: data[r.offset:r.end] for r in _records(data, path)}


def count(path: Path) -> int:
    """How many good records ``path`` holds: what a checkpoint records, to cut the file back on resume."""
    return len(scan(path))


def append(path: Path, iteration: int, payload: bytes) -> int:
    """Append one snapshot; it is on disk (flushed, fsynced) on return. Returns the records now in the file."""
    return _append(path, [(iteration, payload)])


def truncate(path: Path, records: int) -> None:
    """Keep the first ``records`` records, as a resume from the checkpoint that counted them must."""
    found = scan(path)
    if len(found) < records:
        raise SnapshotError(f"'{path}' holds {len(found)} snapshots, fewer than the {records} its checkpoint counts")
    if path.exists():
        _cut(path, found[records - 1].end if records else 0)


def _append(path: Path, items: Iterable[tuple[int, bytes]]) -> int:
    """Append records in one write, after cutting a torn tail off."""
    records = scan(path)
    last = records[-1].iteration if records else -1
    chunks = []
    for iteration, payload in items:
        if iteration <= last:
            raise SnapshotError(f"cannot append the snapshot of iteration {iteration} to '{path}': "
                                f"it already ends at iteration {last}")
        chunks.append(_HEADER.pack(MAGIC, iteration, len(payload), zlib.crc32(payload)) + payload)
        last = iteration
    with storage(path), path.open("ab") as handle:
        handle.truncate(records[-1].end if records else 0)
        handle.write(b"".join(chunks))
        handle.flush()
        os.fsync(handle.fileno())
    return len(records) + len(chunks)


def _cut(path: Path, size: int) -> None:
    with storage(path), path.open("r+b") as handle:
        handle.truncate(size)
        os.fsync(handle.fileno())


def _read(path: Path) -> bytes:
    with storage(path, "read"):
        try:
            return path.read_bytes()
        except FileNotFoundError:
            return b""


def _records(data: bytes, path: Path) -> list[Record]:
    records: list[Record] = []
    offset = 0
    while offset < len(data):
        record = _record_at(data, offset)
        if record is None:
            _check_torn_tail(data, offset, path, len(records))
            break
        if records and record.iteration <= records[-1].iteration:
            raise SnapshotError(f"'{path}' is corrupt: its record {len(records) + 1} is of iteration "
                                f"{record.iteration}, after iteration {records[-1].iteration}")
        records.append(record)
        offset = record.end
    return records


def _record_at(data: bytes, offset: int) -> Record | None:
    """The record at ``offset`` if its header and CRC are good, else None."""
    if len(data) - offset < _HEADER.size:
        return None
    magic, iteration, length, crc = _HEADER.unpack_from(data, offset)
    start = offset + _HEADER.size
    if magic != MAGIC or start + length > len(data) or zlib.crc32(memoryview(data)[start:start + length]) != crc:
        return None
    return Record(iteration, start, length)


def _check_torn_tail(data: bytes, offset: int, path: Path, good: int) -> None:
    """The bad bytes from ``offset`` on are a torn last append, unless a good record follows them."""
    later = data.find(MAGIC, offset + 1)
    while later != -1:
        if _record_at(data, later) is not None:
            raise SnapshotError(f"'{path}' is corrupt: its record {good + 1} (byte {offset}) is damaged, "
                                f"but a good record follows at byte {later}")
        later = data.find(MAGIC, later + 1)


# ---------------------------------------------------------------------------------------------- either layout
@dataclass(frozen=True)
class Snapshot:
    """One snapshot of a run in any layout; its bytes are read only when asked for."""

    iteration: int
    path: Path
    record: Record | None = None  # None: a legacy ``.npz`` file, or a packed one
    pack: packed.PackedSnapshots | None = None  # the packed file that holds it

    @property
    def name(self) -> str:
        """How messages name it: ``curriculum/iteration-0005.npz`` or ``curriculum.snapshots (iteration 5)``."""
        if self.record is None and self.pack is None:
            return f"{LEGACY_DIR}/{self.path.name}"
        return f"{self.path.name} (iteration {self.iteration})"

    def read_bytes(self) -> bytes:
        """The snapshot's own ``.npz`` bytes (a packed snapshot shares its file with the others)."""
        if self.pack is not None:
            raise SnapshotError(f"{self.name} is packed with the run's other snapshots: read its arrays")
        with storage(self.path, "read"), self.path.open("rb") as handle:
            if self.record is None:
                return handle.read()
            handle.seek(self.record.offset)
            return handle.read(self.record.length)

    def arrays(self) -> dict[str, np.ndarray]:
        if self.pack is not None:
            return self.pack.arrays(self.iteration)
        return decode(self.read_bytes(), self.name)


def run_snapshots(run_dir: Path) -> dict[int, Snapshot]:
    """Every snapshot of a run by iteration, from its packed file, or else from its record file and
    any legacy ``.npz`` files.

    The packed file is written whole (atomically) and checked before the files it replaces are
    deleted, so where it exists it holds every snapshot. A record wins over a legacy file of the
    same iteration: that file was moved into the record file by a migration stopped before it
    deleted the file (and the two hold the same arrays).
    """
    packed_path = Path(run_dir) / packed.FILENAME
    if packed_path.is_file():
        store = packed.PackedSnapshots(packed_path)
        return {iteration: Snapshot(iteration, packed_path, pack=store) for iteration in store.iterations}
    return _unpacked_snapshots(run_dir)


def _unpacked_snapshots(run_dir: Path) -> dict[int, Snapshot]:
    path = Path(run_dir) / FILENAME
    found = {iteration: Snapshot(iteration, npz) for iteration, npz in legacy_files(run_dir).items()}
    found.update({r.iteration: Snapshot(r.iteration, path, r) for r in scan(path)})
    return dict(sorted(found.items()))


def legacy_files(run_dir: Path) -> dict[int, Path]:
    """``curriculum/iteration-NNNN.npz`` by iteration (temporary files of an interrupted save ignored)."""
    paths = {}
    for path in (Path(run_dir) / LEGACY_DIR).glob("iteration-*.npz"):
        number = path.name[len("iteration-"):-len(".npz")]
        if number.isdigit():
            paths[int(number)] = path
    return dict(sorted(paths.items()))


def migrate(run_dir: Path) -> int:
    """Move a run's legacy ``.npz`` snapshots into its record file, byte for byte; returns how many.

    Every legacy file is read before anything is written, and deleted only once its record has
    been read back and every array compared with the file's (dtype, shape and bits). A migration
    stopped at any point loses nothing: the next one finds the record of a file not yet deleted,
    compares it and deletes the file. The caller holds the run's lock.
    """
    legacy = legacy_files(run_dir)
    if not legacy:
        return 0
    path = Path(run_dir) / FILENAME
    payloads = {iteration: Snapshot(iteration, npz).read_bytes() for iteration, npz in legacy.items()}
    originals = {iteration: decode(data, f"{LEGACY_DIR}/{legacy[iteration].name}") for iteration, data in payloads.items()}
    present = {r.iteration for r in scan(path)}
    _append(path, [(iteration, data) for iteration, data in payloads.items() if iteration not in present])
    stored = read_records(path)
    for iteration, npz in legacy.items():
        _check_same(originals[iteration], decode(stored[iteration], f"{FILENAME} (iteration {iteration})"), npz, path)
        with storage(npz):
            npz.unlink()
    _remove_legacy_dir(Path(run_dir) / LEGACY_DIR)
    return len(legacy)


def pack(run_dir: Path, bounds: np.ndarray | None = None) -> int:
    """Pack a finished run's snapshots into ``curriculum.npz``; returns how many it packed (0: none left).

    ``bounds`` (:func:`~safe_curricula.experiment.packed.task_bounds` of the run's task) are what
    the particles keep their side of at half precision; None keeps them float32. Every snapshot is
    read before anything is written; the record file and legacy files are deleted only once the
    packed file has been read back and every snapshot compared with its packed form (names, and
    bits after the rounding). A packing stopped at any point loses nothing: the next one compares
    the packed file with what is left and deletes that (a file packed without the bounds, by an
    earlier packing or a packer that did not know the task, counts too). Only a finished run may
    be packed (nothing appends to it any more); the caller holds its lock.
    """
    run_dir = Path(run_dir)
    unpacked = {iteration: s.arrays() for iteration, s in _unpacked_snapshots(run_dir).items()}
    if not unpacked:
        return 0
    originals = {iteration: packed.packed_form(arrays, bounds) for iteration, arrays in unpacked.items()}
    path = run_dir / packed.FILENAME
    if not path.is_file():
        packed.write(path, originals)
    store = packed.PackedSnapshots(path)
    if bounds is not None and not _holds(store, originals):
        originals = {iteration: packed.packed_form(arrays) for iteration, arrays in unpacked.items()}
    _check_packed(store, originals, "the unpacked snapshots are kept")
    with storage(run_dir):
        (run_dir / FILENAME).unlink(missing_ok=True)
        for npz in legacy_files(run_dir).values():
            npz.unlink()
    if (run_dir / LEGACY_DIR).is_dir():
        _remove_legacy_dir(run_dir / LEGACY_DIR)
    return len(originals)


def repack(run_dir: Path, bounds: np.ndarray | None = None, before_replace: Callable[[], None] = lambda: None) -> bool:
    """Bring a packed file of an earlier packing into today's (:data:`~safe_curricula.experiment.packed.PACKING`);
    True if it did. A file whose arrays today's packing would keep as they are is left alone (a
    run without particles: rewriting it would change its bytes, not what it holds). The new bytes are read back and compared, snapshot by snapshot, with the packed
    form of the old file's arrays before they replace it (atomically), so a failure leaves the old
    file as it was. The rounding is for good: the float32 particles that half precision holds
    within their bounds are kept at half precision from then on.
    """
    path = Path(run_dir) / packed.FILENAME
    if not path.is_file():
        return False
    old = packed.PackedSnapshots(path)
    if old.packing >= packed.PACKING:
        return False
    originals = {iteration: packed.packed_form(old.arrays(iteration), bounds) for iteration in old.iterations}
    if all(_same(original, old.arrays(iteration), widen=True) for iteration, original in originals.items()):
        return False
    content = packed.encode(originals)
    _check_packed(packed.PackedSnapshots(path, content), originals, "the earlier packing is kept")
    before_replace()  # e.g. keep the old file until the run's manifest records the new one
    atomic_write_bytes(path, content)
    return True


def _holds(store: packed.PackedSnapshots, originals: dict[int, dict[str, np.ndarray]]) -> bool:
    return all(iteration in store.iterations and _same(original, store.arrays(iteration), widen=True)
               for iteration, original in originals.items())


def _check_packed(store: packed.PackedSnapshots, originals: dict[int, dict[str, np.ndarray]], kept: str) -> None:
    for iteration, original in originals.items():
        if iteration not in store.iterations or not _same(original, store.arrays(iteration), widen=True):
            raise SnapshotError(f"'{store.path}' does not hold iteration {iteration} of the run's snapshots as "
                                f"packed; {kept}")


def _same(original: dict[str, np.ndarray], stored: dict[str, np.ndarray], widen: bool = False) -> bool:
    """Same names, shapes and bits (``widen``: ``original`` as stored, ``stored`` as read back widened)."""
    if list(original) != list(stored):
        return False
    for a, b in zip(original.values(), stored.values()):
        if widen and a.size == 0 == b.size:
            continue  # an empty trace is stored as rows of its kind in the other snapshots
        a = a.astype(np.float64) if widen and a.dtype.kind == "f" else a
        if a.dtype != b.dtype or a.shape != b.shape or a.tobytes() != b.tobytes():
            return False
    return True


def _check_same(original: dict[str, np.ndarray], moved: dict[str, np.ndarray], npz: Path, path: Path) -> None:
    if not _same(original, moved):
        raise SnapshotError(f"'{npz}' and its record in '{path}' hold different arrays; both are kept")


def _remove_legacy_dir(folder: Path) -> None:
    """Drop the emptied ``curriculum/`` with the temporary files of saves a crash interrupted."""
    with storage(folder):
        for leftover in folder.glob(".iteration-*.tmp"):
            leftover.unlink()
        if not any(folder.iterdir()):
            folder.rmdir()
