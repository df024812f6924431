"""A report directory that cannot be written (read-only, full) is one line naming it, exit status 2."""

from analysis_support import write_run
from fault_support import disk  # noqa: F401 - a fixture

from safe_curricula.cli import main


def test_a_read_only_report_directory_is_one_line(disk, tmp_path, capsys):
    write_run(tmp_path / "runs", "scg", 1)
    disk.read_only()
    try:
        assert main(["report", str(tmp_path / "runs"), "--out", str(disk.path / "report"), "--reps", "20"]) == 2
    finally:
        disk.read_only(False)
    assert capsys.readouterr().err.strip() == f"safe-curricula: error: cannot write '{disk.path / 'report'}': Read-only file system"


def test_a_full_report_directory_is_one_line(disk, tmp_path, capsys):
    write_run(tmp_path / "runs", "scg", 1)
    disk.fill()
    assert main(["report", str(tmp_path / "runs"), "--out", str(disk.path), "--reps", "20"]) == 2
    assert capsys.readouterr().err.strip() == f"safe-curricula: error: cannot write '{disk.path}': No space left on device"
