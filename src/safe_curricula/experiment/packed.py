"""A finished run's curriculum snapshots packed into one small file, ``curriculum.npz``.

While a run trains, each snapshot is one record of ``curriculum.snapshots`` (append-only, so a
crash tears at most the last one). That layout costs: every record is an ``.npz`` of its own,
with a zip entry per array (about 250 bytes each, 12 arrays, 100 snapshots a maze run), float64
throughout, and trace fields that no figure or diagnostic reads. A finished maze run's file was
1.8 MB, and the committed studies' snapshots were most of the repository.

A finished run never appends again, so its snapshots are packed once: one ``.npz`` that holds,
per array name, every snapshot's rows concatenated (``<name>``) and how many rows each snapshot
gave (``<name>.rows``, -1 where a snapshot lacks the array), plus the snapshots' ``iterations``.
What is kept, and how finely:

- the training-episode trace fields in :data:`KEPT_TRACE`, the ones the figures and
  diagnostics read (the CV-regret split by context reads the discounted cost, the GP replays
  read the teacher's signals); the others are in ``metrics.csv`` as per-iteration means;
- every curriculum array (particles, GP hyper-parameters, ...);
- floats as float32, except the training contexts as float16 (3 significant digits: what the
  context figures plot). Particles stay float32: the diagnostics test them against the target
  box, and float16 moved 189 of 2.37 M committed particle positions across its boundary,
  float32 none; integers and flags as they are.

Readers get float64 back, the dtype of the running layout, so code that reads a
snapshot cannot tell which layout it came from, except by the rounding.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from functools import cached_property
from pathlib import Path
from typing import Mapping

import numpy as np

from safe_curricula.errors import SnapshotError
from safe_curricula.experiment.io import atomic_write_bytes, storage

FILENAME = "curriculum.npz"
#: trace fields a packed run keeps (saved as ``trace_<field>``)
KEPT_TRACE = ("context", "success", "cost", "discounted_cost", "teacher_return", "teacher_cost")
#: arrays kept to half precision
HALF_PRECISION = ("trace_context",)
ROWS = ".rows"
ITERATIONS = "iterations"


def packed_form(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One snapshot's arrays as the packed file keeps them: kept names only, at their storage dtype.

    A 0-d array is kept as one row. This is also what a reader of the packed file gets, up to the
    dtype (see :func:`_widened`), so a packing is checked by comparing against it.
    """
    kept = {}
    for name, value in arrays.items():
        if name.startswith("trace_") and name[len("trace_"):] not in KEPT_TRACE:
            continue
        kept[name] = _narrowed(name, np.atleast_1d(np.asarray(value)))
    return kept


def write(path: Path, snapshots: Mapping[int, Mapping[str, np.ndarray]]) -> None:
    """Pack the snapshots (by iteration, each already in :func:`packed_form`) into ``path``, atomically."""
    iterations = sorted(snapshots)
    names = list(dict.fromkeys(name for it in iterations for name in snapshots[it]))
    packed: dict[str, np.ndarray] = {ITERATIONS: np.asarray(iterations, dtype=np.int32)}
    for name in names:
        present = [snapshots[it][name] for it in iterations if name in snapshots[it]]
        filled = [a for a in present if a.size] or present
        if len({(a.dtype, a.shape[1:]) for a in filled}) > 1:
            raise SnapshotError(f"cannot pack '{name}': its snapshots differ in dtype or row shape")
        # a snapshot without episodes saved its trace as empty float arrays: as rows of the others' kind
        like = filled[0]
        packed[name] = np.concatenate([a if a.size else np.zeros((0, *like.shape[1:]), like.dtype) for a in present])
        packed[name + ROWS] = np.asarray([len(snapshots[it][name]) if name in snapshots[it] else -1
                                          for it in iterations], dtype=np.int32)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **packed)
    atomic_write_bytes(path, buffer.getvalue())


class PackedSnapshots:
    """The snapshots of one packed file; the file is read once, on first use."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    @cached_property
    def _data(self) -> dict[str, np.ndarray]:
        try:
            with storage(self.path, "read"), np.load(self.path, allow_pickle=False) as data:
                found = {name: data[name] for name in data.files}
        except (ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise SnapshotError(f"cannot read '{self.path}' ({exc})") from None
        if ITERATIONS not in found:
            raise SnapshotError(f"'{self.path}' is not a packed snapshot file: it has no '{ITERATIONS}'")
        return found

    @cached_property
    def iterations(self) -> list[int]:
        return [int(i) for i in self._data[ITERATIONS]]

    @cached_property
    def _slices(self) -> dict[str, list[slice | None]]:
        """Each array's rows of each snapshot (None where the snapshot lacks it)."""
        slices = {}
        for name in (n for n in self._data if n + ROWS in self._data):
            rows = self._data[name + ROWS]
            ends = np.cumsum(np.maximum(rows, 0))
            if len(rows) != len(self.iterations) or (len(ends) and ends[-1] != len(self._data[name])):
                raise SnapshotError(f"'{self.path}' is corrupt: the rows of '{name}' do not add up")
            slices[name] = [slice(int(end - n), int(end)) if n >= 0 else None for n, end in zip(rows, ends)]
        return slices

    def arrays(self, iteration: int) -> dict[str, np.ndarray]:
        """One snapshot's arrays, floats widened to float64 as in the running layout."""
        index = self.iterations.index(iteration)
        return {name: _widened(self._data[name][rows[index]])
                for name, rows in self._slices.items() if rows[index] is not None}


def _narrowed(name: str, value: np.ndarray) -> np.ndarray:
    if value.dtype.kind == "f":
        return value.astype(np.float16 if name in HALF_PRECISION else np.float32)
    return value


def _widened(value: np.ndarray) -> np.ndarray:
    return value.astype(np.float64) if value.dtype.kind == "f" else value
