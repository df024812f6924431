"""Atomic writes leave no half file and give the file the mode a plain ``open()`` would."""

import os
import stat
import subprocess
import sys

from safe_curricula.experiment.io import atomic_write_text


def mode_of(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_an_atomic_write_replaces_the_file_and_leaves_no_temp_file(tmp_path):
    path = tmp_path / "summary.json"
    atomic_write_text(path, "old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_an_atomic_write_follows_the_umask_not_mkstemps_private_mode(tmp_path):
    """Run files used to be 0600 (mkstemp's mode): unreadable by a colleague's report or a web server."""
    for umask, expected in ((0o022, 0o644), (0o002, 0o664), (0o077, 0o600)):
        path = tmp_path / f"umask-{umask:03o}.csv"
        code = (f"import os; os.umask({umask}); from pathlib import Path; "
                f"from safe_curricula.experiment.io import atomic_write_text; atomic_write_text(Path({str(path)!r}), 'x')")
        subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "JAX_PLATFORMS": "cpu"})
        plain = tmp_path / f"plain-{umask:03o}"
        subprocess.run([sys.executable, "-c", f"import os; os.umask({umask}); open({str(plain)!r}, 'w').close()"], check=True)
        assert mode_of(path) == mode_of(plain) == expected
