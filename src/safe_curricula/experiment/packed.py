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
  context figures plot) and the particles as float16 wherever that keeps them on their side of
  every bound of the target box and the context space (:func:`task_bounds`); the particles that
  half precision would move across one (or onto it) stay float32. So every test of a particle
  against those bounds (in the target box, in the space) answers as on the float32 particles;
  plain float16 moved 189 of 2.37 M committed particle positions across the target box's
  boundary. What else reads particles reads them to the figures' 3 significant digits: the
  squared W2 distance to the target moved by up to 9e-4 of itself on the committed maze runs,
  which changed no run's freeze or stopped-short verdict. Half precision halves a run's particles
  (a d = 17 run: 1.25 MB -> 0.62 MB, its whole file 1.9 -> 1.3 MB). A packer that does not know
  the task keeps them float32, and such a file is not revisited.
- integers and flags as they are.

An array packed to half precision with exceptions is stored as float16 (``<name>``) plus the
exceptions' flat positions and float32 values (``<name>.exact_at``, ``<name>.exact``).
``packing`` records the file's packing: 2 is this one; a file without it is packing 1 (every
float32 kept whole), which ``safe-curricula compact`` repacks
(:func:`~safe_curricula.experiment.snapshots.repack`).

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
from safe_curricula.task import CurriculumTask

FILENAME = "curriculum.npz"
#: trace fields a packed run keeps (saved as ``trace_<field>``)
KEPT_TRACE = ("context", "success", "cost", "discounted_cost", "teacher_return", "teacher_cost")
#: arrays kept to half precision
HALF_PRECISION = ("trace_context",)
#: arrays kept to half precision wherever that keeps them on their side of the task's bounds
HALF_WITHIN_BOUNDS = ("curriculum_particles",)
ROWS = ".rows"
EXACT_AT, EXACT = ".exact_at", ".exact"
ITERATIONS = "iterations"
PACKING_KEY = "packing"
#: this module's packing (a file without ``packing`` is packing 1: float32 particles)
PACKING = 2
#: float16 plus exceptions (a flat int64 position and a float32 value: 12 bytes) is stored only
#: when it is the smaller: fewer than one element in six an exception
MAX_EXCEPTION_SHARE = 1 / 6


def task_bounds(task: CurriculumTask) -> np.ndarray:
    """The bounds, per context dimension, that packed particles keep their side of: the target
    box's and the context space's, shape (4, d)."""
    target, space = task.target, task.space.bounds
    return np.stack([target.low_array, target.high_array, space.low_array, space.high_array])


def packed_form(arrays: Mapping[str, np.ndarray], bounds: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """One snapshot's arrays as the packed file keeps them: kept names only, at their storage dtype
    and rounding; ``bounds`` (:func:`task_bounds`, or None: particles kept float32) are what the
    particles keep their side of.

    A 0-d array is kept as one row. This is also what a reader of the packed file gets, up to the
    dtype (see :func:`_widened`), so a packing is checked by comparing against it.
    """
    kept = {}
    for name, value in arrays.items():
        if name.startswith("trace_") and name[len("trace_"):] not in KEPT_TRACE:
            continue
        kept[name] = _narrowed(name, np.atleast_1d(np.asarray(value)), bounds)
    return kept


def half_within_bounds(values: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """``values`` (n, d) rounded to float16 wherever that keeps every element on the same side of
    (or on) each of its column's ``bounds`` (k, d), and kept float32 elsewhere; as float32."""
    exact = values.astype(np.float32)
    with np.errstate(over="ignore"):  # beyond float16's range: inf, which keeps no side, so stays float32
        half = exact.astype(np.float16).astype(np.float32)
    wide_exact, wide_half = exact.astype(np.float64), half.astype(np.float64)
    keeps_side = np.isfinite(half) | ~np.isfinite(exact)
    for bound in np.asarray(bounds, dtype=np.float64):
        keeps_side &= np.sign(wide_half - bound) == np.sign(wide_exact - bound)
    return np.where(keeps_side, half, exact)


def write(path: Path, snapshots: Mapping[int, Mapping[str, np.ndarray]]) -> None:
    """Pack the snapshots (by iteration, each already in :func:`packed_form`) into ``path``, atomically."""
    atomic_write_bytes(path, encode(snapshots))


def encode(snapshots: Mapping[int, Mapping[str, np.ndarray]]) -> bytes:
    """The packed file's bytes for the snapshots (by iteration, each already in :func:`packed_form`)."""
    iterations = sorted(snapshots)
    names = list(dict.fromkeys(name for it in iterations for name in snapshots[it]))
    packed: dict[str, np.ndarray] = {ITERATIONS: np.asarray(iterations, dtype=np.int32),
                                     PACKING_KEY: np.asarray([PACKING], dtype=np.int32)}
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
        if name in HALF_WITHIN_BOUNDS:
            packed.update(_as_half_with_exceptions(name, packed[name]))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **packed)
    return buffer.getvalue()


def _as_half_with_exceptions(name: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """``values`` as float16 plus the elements float16 does not hold exactly, if that is the smaller."""
    if values.dtype != np.float32 or not values.size:
        return {}
    with np.errstate(over="ignore"):  # beyond float16's range: inf, an exception
        half = values.astype(np.float16)
    inexact = np.flatnonzero(half.astype(np.float32) != values)  # NaN too: it is never equal
    if len(inexact) >= MAX_EXCEPTION_SHARE * values.size:
        return {}
    return {name: half, name + EXACT_AT: inexact.astype(np.int64), name + EXACT: values.reshape(-1)[inexact]}


class PackedSnapshots:
    """The snapshots of one packed file; the file is read once, on first use (or given as ``content``:
    its bytes, before they are written)."""

    def __init__(self, path: Path, content: bytes | None = None) -> None:
        self.path = Path(path)
        self.content = content

    @cached_property
    def _data(self) -> dict[str, np.ndarray]:
        source = self.path if self.content is None else io.BytesIO(self.content)
        try:
            with storage(self.path, "read"), np.load(source, allow_pickle=False) as data:
                found = {name: data[name] for name in data.files}
        except (ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise SnapshotError(f"cannot read '{self.path}' ({exc})") from None
        if ITERATIONS not in found:
            raise SnapshotError(f"'{self.path}' is not a packed snapshot file: it has no '{ITERATIONS}'")
        return {name: self._with_exceptions(name, value, found[name + EXACT_AT], found.get(name + EXACT))
                if name + EXACT_AT in found else value
                for name, value in found.items() if not name.endswith((EXACT_AT, EXACT))}

    def _with_exceptions(self, name: str, half: np.ndarray, at: np.ndarray, exact: np.ndarray | None) -> np.ndarray:
        if (exact is None or half.dtype != np.float16 or exact.dtype != np.float32 or at.shape != exact.shape
                or (at.size and (at.min() < 0 or at.max() >= half.size))):
            raise SnapshotError(f"'{self.path}' is corrupt: the exceptions of '{name}' do not fit it")
        values = half.astype(np.float32)
        values.reshape(-1)[at] = exact
        return values

    @cached_property
    def packing(self) -> int:
        """The file's packing (:data:`PACKING`; 1 for a file of before it was recorded)."""
        return int(self._data[PACKING_KEY][0]) if PACKING_KEY in self._data else 1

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


def _narrowed(name: str, value: np.ndarray, bounds: np.ndarray | None) -> np.ndarray:
    if value.dtype.kind != "f":
        return value
    if name in HALF_PRECISION:
        return value.astype(np.float16)
    if name in HALF_WITHIN_BOUNDS and bounds is not None and value.ndim == 2 and value.shape[1] == bounds.shape[1]:
        return half_within_bounds(value, bounds)
    return value.astype(np.float32)


def _widened(value: np.ndarray) -> np.ndarray:
    return value.astype(np.float64) if value.dtype.kind == "f" else value
