"""Readers check what they read: a run whose logs repeat or miss iterations, or that another process
is still writing, is refused by name unless the caller asks to skip such runs."""

import contextlib
import os
import socket

import pytest
from analysis_support import write_run

from safe_curricula.analysis.load import load_runs
from safe_curricula.cli import main
from safe_curricula.errors import BadRunError
from safe_curricula.experiment.lock import RunLock


def metrics_lines(run_dir):
    return (run_dir / "metrics.csv").read_text().splitlines(keepends=True)


def interleave(run_dir):
    """Two writers on one run: rows 1-2 twice, interleaved (as two drivers left them)."""
    header, *rows = metrics_lines(run_dir)
    (run_dir / "metrics.csv").write_text("".join([header, rows[0], rows[0], rows[1], rows[1], *rows[2:]]))


def cut(run_dir):
    """A run marked complete with only its first 3 of 4 iterations logged."""
    (run_dir / "metrics.csv").write_text("".join(metrics_lines(run_dir)[:4]))


def eval_twice(run_dir):
    text = (run_dir / "eval.csv").read_text()
    (run_dir / "eval.csv").write_text(text + text.splitlines(keepends=True)[-1])


@pytest.mark.parametrize("damage, problem", [
    (interleave, "metrics.csv logs 2 iterations more than once (first: 1)"),
    (cut, "metrics.csv lacks 1 of the run's 4 iterations (first: 4)"),
    (eval_twice, "eval.csv (deterministic) logs an iteration more than once (first: 4)"),
])
def test_a_run_with_repeated_or_missing_iterations_is_refused_by_name(tmp_path, damage, problem):
    write_run(tmp_path, "scg", 1)
    bad = write_run(tmp_path, "scg", 2)
    damage(bad)
    with pytest.raises(BadRunError) as refused:
        load_runs(tmp_path)
    assert str(refused.value) == f"run '{bad.name}' refused: {problem}; pass --skip-bad-runs to leave it out"
    loaded = load_runs(tmp_path, skip_bad=True)
    assert len(loaded.runs) == 1 and loaded.skipped == [f"run '{bad.name}' skipped: {problem}"]


def test_a_finished_run_being_written_again_is_refused(tmp_path):
    write_run(tmp_path, "scg", 1)
    busy = write_run(tmp_path, "scg", 2)
    with RunLock(busy):
        with pytest.raises(BadRunError, match=rf"run '{busy.name}' refused: another process is still writing it "
                                              rf"\(pid {os.getpid()} on "):
            load_runs(tmp_path)
        assert len(load_runs(tmp_path, skip_bad=True).runs) == 1
    assert len(load_runs(tmp_path).runs) == 2


def test_a_run_still_training_is_skipped_as_running_not_refused(tmp_path):
    write_run(tmp_path, "scg", 1)
    busy = write_run(tmp_path, "scg", 2)
    (busy / "summary.json").unlink()
    with RunLock(busy):
        loaded = load_runs(tmp_path)
    assert len(loaded.runs) == 1 and len(loaded.skipped) == 1
    assert loaded.skipped[0].startswith(f"run '{busy.name}' skipped: still running (pid {os.getpid()} on "
                                        f"{socket.gethostname()} since ")


def damaged(run_dir):
    """Logs two writers left (see :func:`interleave`); nothing to hold while the test runs."""
    interleave(run_dir)
    return contextlib.nullcontext()


@pytest.mark.parametrize("trouble", [RunLock, damaged], ids=["being written", "repeated iterations"])
def test_a_method_selection_never_looks_at_the_runs_of_other_methods(tmp_path, capsys, trouble):
    write_run(tmp_path / "runs", "scg", 1)
    other = write_run(tmp_path / "runs", "currot", 1)
    argv = ["report", str(tmp_path / "runs"), "--out", str(tmp_path / "out"), "--reps", "20"]
    with trouble(other):
        assert main([*argv, "--methods", "CRT"]) == 2  # a selected run is still refused
        assert f"error: run '{other.name}' refused: " in capsys.readouterr().err
        assert main([*argv, "--methods", "SCG"]) == 0
        assert capsys.readouterr().err == ""
    assert "1 finished runs; seeds 1; methods SCG (selected)." in (tmp_path / "out" / "report.md").read_text()


def test_the_report_command_refuses_in_one_line_or_skips_when_told(tmp_path, capsys):
    write_run(tmp_path / "runs", "scg", 1)
    bad = write_run(tmp_path / "runs", "scg", 2)
    interleave(bad)
    argv = ["report", str(tmp_path / "runs"), "--out", str(tmp_path / "out"), "--reps", "20"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"safe-curricula: error: run '{bad.name}' refused: metrics.csv logs 2 iterations more than once "
                   f"(first: 1); pass --skip-bad-runs to leave it out")
    assert not (tmp_path / "out").exists()
    assert main([*argv, "--skip-bad-runs"]) == 0
    assert f"warning: run '{bad.name}' skipped: metrics.csv logs 2 iterations" in capsys.readouterr().err
