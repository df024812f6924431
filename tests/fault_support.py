"""Real faults for the fault tests: a small tmpfs that can be filled up or remounted read-only, and
the uninterrupted run that a run resumed after a fault must equal."""

from __future__ import annotations

import errno
import os
import subprocess
from pathlib import Path

import pytest

#: A Safety-Maze run of 4 iterations of 2 epochs, checkpointed after iterations 2 and 4, through the CLI.
SMALL_RUN = ["train", "--env", "maze", "--curriculum", "default", "--seed", "5", "--total-steps", "3200",
             "--num-envs", "4", "steps_per_iteration=800", "eval_every=2", "learner.steps_per_epoch=400",
             "learner.update_iters=1", "learner.hidden_sizes=[8]", "--quiet"]


class Disk:
    """A tmpfs mounted at ``path``: ``fill()`` takes every free block, ``read_only()`` remounts it."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.filler = path / "filler"

    def fill(self) -> None:
        with self.filler.open("ab", buffering=0) as handle:
            try:
                while handle.write(b"\0" * 4096):
                    pass
            except OSError as exc:
                assert exc.errno == errno.ENOSPC, exc

    def free(self) -> None:
        self.filler.unlink(missing_ok=True)

    def read_only(self, on: bool = True) -> None:
        _mount("-o", f"remount,{'ro' if on else 'rw'}", str(self.path))


def _mount(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["mount", *args], capture_output=True, text=True)


@pytest.fixture
def disk(tmp_path):
    """A 4 MB tmpfs of the test's own; skipped where tests cannot mount (not root, no mount)."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    path = tmp_path / "disk"
    path.mkdir()
    mounted = _mount("-t", "tmpfs", "-o", "size=4m", "tmpfs", str(path))
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    yield Disk(path)
    subprocess.run(["umount", "-l", str(path)], check=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The ``SMALL_RUN``, never interrupted."""
    from safe_curricula.cli import main

    out = tmp_path_factory.mktemp("reference")
    assert main([*SMALL_RUN, "--out", str(out)]) == 0
    [run_dir] = out.iterdir()
    return run_dir


def leftovers(run_dir: Path) -> list[str]:
    """Temporary files of an atomic write that did not complete (there must never be any)."""
    return sorted(str(path.relative_to(run_dir)) for path in run_dir.rglob("*.tmp"))
