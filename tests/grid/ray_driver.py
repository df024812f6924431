"""Run inside a private network namespace (only loopback up): a tiny grid on a real Ray cluster.

Usage: ray_driver.py STUDY_YAML OUT [--kill-one-worker] [--after-lock]. Prints one JSON line with
the outcome. With --kill-one-worker a thread SIGKILLs one Ray worker process executing a run as
soon as any run has written its first checkpoint. The killed run may be mid-checkpoint or before its
first one (even during that first snapshot's evaluation); the grid must still finish every run
exactly once. With --after-lock the grid starts only once another driver holds a run's lock (a
second driver on the same output directory).
"""

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

os.environ["RAY_USAGE_STATS_ENABLED"] = "0"

from safe_curricula.experiment.grid import run_grid  # noqa: E402
from safe_curricula.experiment.ray_backend import connect  # noqa: E402
from safe_curricula.experiment.studies import load_study  # noqa: E402


def run_job_worker_pids() -> list[int]:
    """PIDs of Ray workers currently executing ``run_job`` (Ray sets the process title)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            if b"ray::run_job" in cmdline:
                pids.append(int(entry.name))
    return pids


def kill_one_worker_after_checkpoint(out: Path, killed: list) -> None:
    deadline = time.monotonic() + 600  # Ray start and jit compiles are slow on a loaded machine
    while time.monotonic() < deadline and not killed:
        if list(out.glob("*/checkpoint/state.msgpack")):
            pids = run_job_worker_pids()
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
                return
        time.sleep(0.2)


def wait_for_a_lock(out: Path) -> None:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not list(out.glob("*/run.lock")):
        time.sleep(0.1)


def main() -> None:
    study_file, out = sys.argv[1], Path(sys.argv[2])
    ray = connect(None, num_cpus=2)
    node_ip = ray.util.get_node_ip_address()
    gcs_address = ray.get_runtime_context().gcs_address
    killed: list[int] = []
    if "--kill-one-worker" in sys.argv:
        threading.Thread(target=kill_one_worker_after_checkpoint, args=(out, killed), daemon=True).start()
    study = load_study(study_file)
    if "--after-lock" in sys.argv:
        wait_for_a_lock(out)
    state = run_grid(list(study.runs), out, backend="ray", max_retries=2, progress=False)
    print(json.dumps({"node_ip": node_ip, "gcs_address": gcs_address, "killed": killed, "status": state.status,
                      "attempts": state.attempts, "errors": state.errors, "elsewhere": state.elsewhere,
                      "finished_elsewhere": sorted(state.finished_elsewhere)}))
    ray.shutdown()


if __name__ == "__main__":
    main()
