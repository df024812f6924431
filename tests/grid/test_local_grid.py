"""The local grid: runs in a process pool, survives an interrupt, and a rerun completes it."""

import json
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from fault_support import disk  # noqa: F401 - a fixture
from verify_support import cut_lines, finished_run, log_text

from safe_curricula.config_util import to_plain
from safe_curricula.experiment.config import write_config
from safe_curricula.experiment.grid import GridState, record_result, run_grid, run_job
from safe_curricula.experiment.studies import load_study


def test_grid_runs_every_job_records_crashes_and_skips_finished_runs(tiny_study, tmp_path):
    study = load_study(str(tiny_study("g", ["default", "uniform"], total_steps=1600)))
    out = tmp_path / "runs"
    # a run whose directory holds a corrupt checkpoint crashes on resume; the grid records it and goes on
    broken = study.runs[1]
    (out / broken.run_name() / "checkpoint").mkdir(parents=True)
    write_config(broken, out / broken.run_name() / "config.yaml")
    (out / broken.run_name() / "metrics.csv").write_text("iteration,env_steps\n")
    (out / broken.run_name() / "checkpoint" / "state.msgpack").write_bytes(b"garbage")
    state = run_grid(list(study.runs), out, workers=2, max_retries=1, progress=False)
    good = study.runs[0].run_name()
    assert state.status == {good: "complete", broken.run_name(): "failed"}
    assert state.attempts[broken.run_name()] == 2  # first attempt + one retry
    assert "corrupt" in state.errors[broken.run_name()]
    assert "corrupt" in (out / broken.run_name() / "error.txt").read_text()
    recorded = json.loads((out / "grid.json").read_text())
    assert recorded[good]["status"] == "complete" and recorded[broken.run_name()]["status"] == "failed"
    finished = (out / good / "summary.json").stat().st_mtime_ns
    again = run_grid([study.runs[0]], out, progress=False)
    assert again.attempts[good] == 0 and (out / good / "summary.json").stat().st_mtime_ns == finished
    # a grid of one run into the directory keeps the other run's entry, as the last driver left it
    recorded = json.loads((out / "grid.json").read_text())
    assert recorded[broken.run_name()]["status"] == "failed" and "corrupt" in recorded[broken.run_name()]["error"]


def wait_for(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.5)
    return False


def test_interrupted_grid_resumes_partial_runs_and_reuses_finished_ones(tiny_study, tmp_path):
    study_file = tiny_study("interrupt", ["default", "uniform"], total_steps=3200)
    out = tmp_path / "runs"
    cmd = [sys.executable, "-m", "safe_curricula.cli", "grid", str(study_file), "--out", str(out), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    checkpoints = lambda: list(out.glob("*/checkpoint/state.msgpack"))  # noqa: E731
    assert wait_for(lambda: len(checkpoints()) >= 1, timeout=240), proc.communicate()[0] if proc.poll() else "no checkpoint"
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    before = {p.parent.parent.name: p.read_bytes() for p in checkpoints()}
    first_rows = {name: log_text(out / name / "metrics.csv").splitlines()[:2] for name in before}
    complete_before = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/summary.json")}
    assert len(complete_before) < 2, "the grid finished before it was interrupted; nothing was tested"
    assert not any("running" in line for line in (out / "grid.json").read_text().splitlines())
    files = lambda: {p: p.stat().st_mtime_ns for p in out.rglob("*")}  # noqa: E731
    untouched = files()
    stopped = subprocess.run([*cmd, "--status"], capture_output=True, text=True, timeout=120)
    assert stopped.returncode == 0, stopped.stderr
    assert re.search(r"^(default|uniform) +stop \d+%", stopped.stdout, re.MULTILINE), stopped.stdout
    assert "the grid resumes it from its checkpoint" in stopped.stdout
    assert files() == untouched, "--status must not write, lock or delete anything"

    result = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    done = subprocess.run([*cmd, "--status"], capture_output=True, text=True, timeout=120)
    assert "complete: 2 (of 2)" in done.stdout and "nothing left to run" in done.stdout, done.stdout
    summaries = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("*/summary.json")}
    assert len(summaries) == 2
    for name, mtime in complete_before.items():
        assert summaries[name] == mtime  # finished runs were not retrained
    for name, rows in first_rows.items():
        if name not in complete_before:
            # resumed, not restarted: the rows logged before the interrupt are kept as they were
            assert log_text(out / name / "metrics.csv").splitlines()[:2] == rows
            iterations = [line.split(",")[0] for line in log_text(out / name / "metrics.csv").splitlines()[1:]]
            assert iterations == [str(i) for i in range(1, 5)]  # no iteration lost or duplicated
    status = json.loads((out / "grid.json").read_text())
    assert all(entry["status"] == "complete" for entry in status.values())


def test_two_drivers_on_one_output_directory_train_each_run_once(tiny_study, tmp_path):
    study_file = tiny_study("two", ["default", "uniform"], total_steps=1600)
    out = tmp_path / "runs"
    cmd = [sys.executable, "-m", "safe_curricula.cli", "grid", str(study_file), "--out", str(out), "--workers", "1", "--quiet"]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert wait_for(lambda: list(out.glob("*/run.lock")), timeout=240), "the first driver never locked a run"
    second = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    first_output = first.communicate(timeout=600)[0]
    assert first.returncode == 0 and second.returncode == 0, first_output + second.stdout + second.stderr
    # the second driver started while the first was writing a run: it left that run alone
    # (and says so: still being written there, or finished there while the second driver ran)
    if not re.search(r"complete: 2/2 \([12] by another driver\)", second.stdout):
        assert re.search(r"running elsewhere: [1-9]", second.stdout), second.stdout
        assert re.search(r"running elsewhere maze-\S+: run '.*' is being written by pid \d+ on \S+ since ", second.stdout)
    runs = sorted(p.parent for p in out.glob("*/summary.json"))
    assert len(runs) == 2
    for run_dir in runs:
        iterations = [line.split(",")[0] for line in log_text(run_dir / "metrics.csv").splitlines()[1:]]
        assert iterations == ["1", "2"], run_dir.name  # one writer per run: no iteration twice
    # whichever driver wrote grid.json last, it re-read the other's runs: every run is complete there
    assert {entry["status"] for entry in json.loads((out / "grid.json").read_text()).values()} == {"complete"}


def test_a_run_on_a_read_only_disk_fails_alone_and_the_grid_goes_on(disk, tiny_study, tmp_path):
    study = load_study(str(tiny_study("ro", ["default", "uniform"], total_steps=1600)))
    out = tmp_path / "runs"
    out.mkdir()
    stuck, free = (cfg.run_name() for cfg in study.runs)
    (out / stuck).symlink_to(disk.path, target_is_directory=True)
    disk.read_only()
    try:
        state = run_grid(list(study.runs), out, workers=1, max_retries=0, progress=False)
    finally:
        disk.read_only(False)
    assert state.status == {stuck: "failed", free: "complete"}
    assert state.errors[stuck] == f"StorageError: cannot write '{out / stuck}/run.lock': Read-only file system"
    assert json.loads((out / "grid.json").read_text())[stuck]["status"] == "failed"
    # (that the run resumes once the disk is writable again: tests/test_faults.py)


def test_a_nan_is_not_retried_and_a_run_written_elsewhere_is_neither_complete_nor_failed(tiny_study):
    study = load_study(str(tiny_study("book", ["default", "uniform"])))
    names = [cfg.run_name() for cfg in study.runs]
    state = GridState(Path("/nonexistent"), {cfg.run_name(): cfg for cfg in study.runs})
    state.attempts = dict.fromkeys(names, 1)
    assert not record_result(state, {"run": names[0], "ok": False, "error": "NumericError: nan", "retry": False}, 2)
    assert not record_result(state, {"run": names[1], "ok": False, "elsewhere": "run 'x' is being written by pid 1"}, 2)
    assert state.status == {names[0]: "failed", names[1]: "elsewhere"} and state.todo() == []  # nothing left here


def test_a_worker_taking_over_a_dead_writers_lock_tells_the_driver(tiny_study, tmp_path):
    # a finished run whose writer died before it could remove its lock record
    [cfg] = load_study(str(tiny_study("stale", ["default"]))).runs
    run_dir = tmp_path / cfg.run_name()
    run_dir.mkdir()
    (run_dir / "summary.json").write_text('{"wall_time_s": 1.0}')
    dead = subprocess.Popen(["true"])
    dead.wait()
    (run_dir / "run.lock").write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "since": "then"}))
    result = run_job(to_plain(cfg), str(tmp_path))
    assert result["ok"] and not (run_dir / "run.lock").exists(), result
    assert result["warnings"] == [f"run '{run_dir}': taking over the lock left by pid {dead.pid} on "
                                  f"{socket.gethostname()} since then, which no longer runs"]


def test_grid_json_keeps_other_selections_up_to_date_from_their_run_directories(tiny_study, tmp_path):
    out = tmp_path / "runs"
    whole, damaged = load_study(str(tiny_study("others", ["default"], seeds=(1, 2)))).runs
    finished = finished_run(whole, out).name
    cut_lines(finished_run(damaged, out) / "metrics.csv", keep=1)
    for name in ("stopped", "failed"):
        (out / name).mkdir(parents=True)
    previous = {finished: {"status": "running", "attempts": 1, "label": "a"},
                damaged.run_name(): {"status": "complete", "attempts": 1, "label": "a"},
                "stopped": {"status": "running", "attempts": 1, "label": "b"},
                "failed": {"status": "failed", "attempts": 2, "label": "c", "error": "boom"},
                "deleted": {"status": "complete", "attempts": 1, "label": "d"}}
    (out / "grid.json").write_text(json.dumps(previous))
    GridState(out, {}).save()
    recorded = json.loads((out / "grid.json").read_text())
    assert {name: entry["status"] for name, entry in recorded.items()} == {  # a deleted run directory drops out
        finished: "complete", damaged.run_name(): "pending", "stopped": "pending", "failed": "failed"}
    assert recorded["failed"]["error"] == "boom" and recorded["stopped"]["attempts"] == 1


def test_grid_json_names_runs_relative_to_its_directory(tiny_study, tmp_path):
    from safe_curricula.experiment.lock import RunLock

    study = load_study(str(tiny_study("rel", ["default"], total_steps=1600)))
    out = tmp_path / "runs"
    name = study.runs[0].run_name()
    (out / name).mkdir(parents=True)
    with RunLock(out / name):  # the run is written "elsewhere" (here: by this process)
        GridState(out.resolve(), {name: study.runs[0]}).save()
        holder = json.loads((out / "grid.json").read_text())[name]["holder"]
    assert holder.startswith(f"run '{name}' is being written by pid ") and str(tmp_path) not in holder
