"""One writer per run directory: a second writer is refused in one line naming the holder, a dead
holder's lock is taken over with a warning, another host's is left alone."""

import json
import os
import re
import shutil
import socket
import subprocess

import pytest
from fault_support import SMALL_RUN, reference  # noqa: F401 - a fixture
from layout_support import to_plain_logs
from test_resume import assert_same_run

from safe_curricula.cli import main
from safe_curricula.errors import RunLockedError
from safe_curricula.experiment.lock import RunLock, live_holder
from safe_curricula.experiment.train import Trainer


def run_dir_of(out, reference):
    return out / reference.name


def dead_pid() -> int:
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def write_record(run_dir, pid, host=None):
    run_dir.mkdir(parents=True, exist_ok=True)
    record = {"pid": pid, "host": host or socket.gethostname(), "since": "2026-01-02T03:04:05Z"}
    (run_dir / "run.lock").write_text(json.dumps(record))


def interrupt_after_first_checkpoint(monkeypatch, out, capsys):
    save = Trainer._save_checkpoint

    def save_then_interrupt(self):
        save(self)
        raise KeyboardInterrupt

    monkeypatch.setattr(Trainer, "_save_checkpoint", save_then_interrupt)
    assert main([*SMALL_RUN, "--out", str(out)]) == 130
    monkeypatch.undo()
    capsys.readouterr()


@pytest.mark.parametrize("resume", [[], ["--resume"]])
def test_a_second_writer_is_refused_in_one_line_naming_the_holder(resume, tmp_path, reference, capsys):
    run_dir = run_dir_of(tmp_path, reference)
    run_dir.mkdir()
    with RunLock(run_dir):
        assert live_holder(run_dir).pid == os.getpid()
        assert main([*SMALL_RUN, "--out", str(tmp_path), *resume]) == 2
        err = capsys.readouterr().err.strip()
        assert re.fullmatch(rf"safe-curricula: error: run '{run_dir}' is being written by pid {os.getpid()} on "
                            rf"{re.escape(socket.gethostname())} since \d{{4}}-\d\d-\d\dT\d\d:\d\d:\d\dZ; "
                            r"wait for it to finish or stop it", err), err
        assert [path.name for path in run_dir.iterdir()] == ["run.lock"]  # the refused writer wrote nothing
    assert not (run_dir / "run.lock").exists() and live_holder(run_dir) is None


def test_a_dead_holders_lock_is_taken_over_with_a_warning(tmp_path, reference, monkeypatch, capsys):
    # a run killed after its first checkpoint, so hard that its lock record stayed behind
    interrupt_after_first_checkpoint(monkeypatch, tmp_path, capsys)
    run_dir = run_dir_of(tmp_path, reference)
    pid = dead_pid()
    write_record(run_dir, pid)
    assert live_holder(run_dir) is None  # readers see no writer either
    assert main([*SMALL_RUN, "--out", str(tmp_path), "--resume"]) == 0
    err = capsys.readouterr().err
    assert (f"safe-curricula: warning: run '{run_dir}': taking over the lock left by pid {pid} on "
            f"{socket.gethostname()} since 2026-01-02T03:04:05Z, which no longer runs") in err
    assert not (run_dir / "run.lock").exists()
    assert_same_run(run_dir, reference)


def test_another_hosts_lock_record_is_left_alone(tmp_path, reference, capsys):
    run_dir = run_dir_of(tmp_path, reference)
    write_record(run_dir, 4242, host="node-17.cluster")
    assert live_holder(run_dir).host == "node-17.cluster"
    assert main([*SMALL_RUN, "--out", str(tmp_path), "--resume"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"safe-curricula: error: run '{run_dir}' has the lock record of pid 4242 on node-17.cluster since "
        f"2026-01-02T03:04:05Z, which this host cannot check; if that process is gone, delete '{run_dir}/run.lock'")
    assert json.loads((run_dir / "run.lock").read_text())["host"] == "node-17.cluster"


def test_a_lock_is_released_when_its_holder_fails(tmp_path):
    with pytest.raises(RuntimeError), RunLock(tmp_path):
        raise RuntimeError("a run that crashed")
    assert not (tmp_path / "run.lock").exists()
    with RunLock(tmp_path), pytest.raises(RunLockedError, match=f"pid {os.getpid()}"):
        RunLock(tmp_path).acquire()


def test_sweep_refuses_a_run_being_written_unless_told_to_skip_it(train_tiny, tmp_path, capsys):
    run_dir = shutil.copytree(train_tiny(4), tmp_path / "runs" / train_tiny(4).name)
    to_plain_logs(run_dir)  # as a run finished before the sweep existed: plain logs, no sweep
    (run_dir / "sweep.csv").unlink()
    with RunLock(run_dir):
        assert main(["sweep", str(run_dir.parent), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"safe-curricula: error: run '{run_dir}' is being written by pid {os.getpid()}")
        assert err.endswith("; pass --skip-bad-runs to leave it out") and len(err.splitlines()) == 1
        assert main(["sweep", str(run_dir.parent), "--quiet", "--skip-bad-runs"]) == 1
        assert f"warning: run '{run_dir.name}' not swept: run '{run_dir}' is being written" in capsys.readouterr().err
    assert not (run_dir / "sweep.csv").exists()
    assert main(["sweep", str(run_dir.parent), "--quiet"]) == 0 and (run_dir / "sweep.csv").is_file()
