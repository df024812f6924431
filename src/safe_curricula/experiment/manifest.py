"""A finished run's manifest: the size and SHA-256 of every file of the run, in ``manifest.json``.

Finished runs are copied, compacted, migrated and merged long after they finished, and nothing in
their files says whether they are still the files the run wrote: a log cut at a line boundary
reads as a shorter run. The manifest is written as the run finishes (:func:`write_manifest`), and
again by whatever rewrites a finished run on purpose (``compact``, ``sweep``:
:func:`update_manifest`), so ``safe-curricula verify`` proves a run whole with one hash per file,
whatever layout its files are in.

It covers every file of the run directory but those that are not the run's results
(:data:`NOT_RESULTS`) and hidden ones (an atomic write's temporary file, a file manager's
litter). It is JSON, one sorted line per file and no time stamp, so a committed run's manifest
changes only with its files, and its diff names them.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path, PurePosixPath
from typing import Any, Callable, Collection

from safe_curricula.errors import BadRunError
from safe_curricula.experiment.integrity import check_content
from safe_curricula.experiment.io import atomic_write_text, storage
from safe_curricula.experiment.lock import FILENAME as LOCK_FILENAME

FILENAME = "manifest.json"
#: the layout of ``manifest.json``; a reader refuses a manifest of another one rather than misread it
FORMAT = 1
#: what a run directory holds besides the run's results: the writer's lock, the checkpoint (a
#: resumable state, git-ignored), TensorBoard's event files, a crashed attempt's traceback
NOT_RESULTS = frozenset({LOCK_FILENAME, "checkpoint", "tensorboard", "error.txt", FILENAME})


def run_files(run_dir: Path) -> list[str]:
    """The files a manifest covers, as sorted paths relative to ``run_dir`` (``curriculum/iteration-0005.npz``)."""
    run_dir = Path(run_dir)
    found = []
    with storage(run_dir, "read"):
        for path in run_dir.iterdir():
            if path.name in NOT_RESULTS or path.name.startswith("."):
                continue
            inner = path.rglob("*") if path.is_dir() else [path]
            found += [item.relative_to(run_dir).as_posix() for item in inner
                      if item.is_file() and not item.name.startswith(".")]
    return sorted(found)


def write_manifest(run_dir: Path) -> None:
    """Record the files of a run that has just finished in its ``manifest.json``, atomically.

    The run's own files are what its training wrote, so a manifest an earlier attempt left (a run
    trained again from the start) is replaced, not compared. A run whose logs disagree with its
    summary or config (:func:`~safe_curricula.experiment.integrity.check_content`) is refused
    with :class:`BadRunError` naming the problems: a damaged run is never recorded as whole.
    """
    _record(Path(run_dir), lambda files: [])


def update_manifest(run_dir: Path, rewritten: Collection[str] = ()) -> None:
    """Record a finished run's files again after a rewrite (``compact``, ``sweep``); an unfinished run gets none.

    Refused like :func:`write_manifest`, and also when a file the previous manifest lists has
    changed in place: a rewrite adds and removes files, and ``rewritten`` names any its caller has
    rewritten in place on purpose. A manifest that would not change is not written again, so a
    second ``compact`` changes nothing.
    """
    run_dir = Path(run_dir)
    _record(run_dir, lambda files: _changed_in_place(run_dir, files, rewritten))


def _record(run_dir: Path, changed: Callable[[dict[str, dict[str, Any]]], list[str]]) -> None:
    """Write the manifest of a finished run over its files unless they, or ``changed(files)``, show damage."""
    if not (run_dir / "summary.json").is_file():
        return
    files = {name: _entry(run_dir / name) for name in run_files(run_dir)}
    problems = [*check_content(run_dir).problems, *changed(files)]
    if problems:
        raise BadRunError(f"run '{run_dir.name}' is damaged, so no manifest is written: {'; '.join(problems)}")
    text = _render(files)
    path = run_dir / FILENAME
    with storage(path, "read"):
        unchanged = path.is_file() and path.read_text() == text
    if not unchanged:
        atomic_write_text(path, text)


def _render(files: dict[str, dict[str, Any]]) -> str:
    """The manifest's JSON, one line per file, so that a diff of a committed run shows which files changed."""
    lines = ",\n".join(f"  {json.dumps(name)}: {json.dumps(files[name], sort_keys=True)}" for name in sorted(files))
    return f'{{\n "format": {FORMAT},\n "files": {{\n{lines}\n }}\n}}\n'


def check_manifest(run_dir: Path, ignore: Collection[str] = ()) -> list[str] | None:
    """What differs between a run's files and its manifest, one line per file; None if it has no manifest.

    Sizes are compared first, so a file cut short or grown is found without hashing it. The files
    in ``ignore`` are not compared: a writer about to replace them (``sweep``) asks so.
    """
    run_dir = Path(run_dir)
    if not (run_dir / FILENAME).is_file():
        return None
    try:
        recorded = _recorded(run_dir)
    except _BadManifest as exc:
        return [str(exc)]
    problems = [problem for name, entry in recorded.items()
                if name not in ignore and (problem := _difference(run_dir, name, entry))]
    return problems + [f"{name} is not in the manifest" for name in run_files(run_dir)
                       if name not in recorded and name not in ignore]


def recorded_as(run_dir: Path, name: str, path: Path) -> bool | None:
    """Whether the manifest records the bytes of ``path`` as the run's file ``name`` (a copy kept
    while the file is rewritten); None for a run without a manifest."""
    run_dir = Path(run_dir)
    if not (run_dir / FILENAME).is_file():
        return None
    try:
        entry = _recorded(run_dir).get(name)
    except _BadManifest:
        return False
    return entry == _entry(Path(path))


class _BadManifest(Exception):
    """``manifest.json`` cannot be read as a manifest; the message says why."""


def _entry(path: Path) -> dict[str, Any]:
    with storage(path, "read"), path.open("rb") as handle:
        digest = hashlib.file_digest(handle, "sha256").hexdigest()
        return {"bytes": os.fstat(handle.fileno()).st_size, "sha256": digest}


def _difference(run_dir: Path, name: str, entry: dict[str, Any]) -> str | None:
    """How the run's file ``name`` differs from its manifest ``entry``, or None."""
    path = run_dir / name
    if not path.is_file():
        return f"{name} is missing"
    size = path.stat().st_size
    if size != entry["bytes"]:
        return f"{name} differs from the manifest ({size:,} bytes, recorded {entry['bytes']:,})"
    if _entry(path)["sha256"] != entry["sha256"]:
        return f"{name} differs from the manifest (same size, other bytes)"
    return None


def _changed_in_place(run_dir: Path, files: dict[str, dict[str, Any]], rewritten: Collection[str]) -> list[str]:
    """The files the previous manifest lists that are still there with other bytes, but for ``rewritten``."""
    if not (run_dir / FILENAME).is_file():
        return []
    try:
        recorded = _recorded(run_dir)
    except _BadManifest as exc:
        return [f"{exc} (delete it to record the run as it is now)"]
    return [f"{name} differs from the manifest" for name, entry in recorded.items()
            if name in files and name not in rewritten and files[name] != entry]


def _recorded(run_dir: Path) -> dict[str, dict[str, Any]]:
    """The manifest's files; :class:`_BadManifest` if it is not JSON of :data:`FORMAT` naming files inside the run."""
    path = run_dir / FILENAME
    try:
        with storage(path, "read"):
            data = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError):
        raise _BadManifest(f"{FILENAME} is malformed JSON") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("files"), dict):
        found = data.get("format") if isinstance(data, dict) else None
        raise _BadManifest(f"{FILENAME} is not a manifest of format {FORMAT} (format: {found!r})")
    for name, entry in data["files"].items():
        parts = PurePosixPath(name).parts
        if not parts or PurePosixPath(name).is_absolute() or ".." in parts or not _is_entry(entry):
            raise _BadManifest(f"{FILENAME} has a malformed entry '{name}'")
    return data["files"]


def _is_entry(entry: Any) -> bool:
    return (isinstance(entry, dict) and isinstance(entry.get("bytes"), int) and isinstance(entry.get("sha256"), str)
            and set(entry) == {"bytes", "sha256"})
