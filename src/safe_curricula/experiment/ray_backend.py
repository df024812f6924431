"""Ray backend of the grid: the same jobs as Ray tasks, one CPU each (extra ``[ray]``).

``address=None`` starts a local Ray instance; ``"auto"`` or ``"HOST:PORT"`` joins a running cluster.
A task whose worker dies is retried by Ray (``max_retries``); a run that fails inside the task is
resubmitted by the grid up to ``max_retries`` times. Runs write to the same run directories as the
local backend (a shared filesystem on a multi-node cluster), so a grid can move between them; each
task holds its run's lock, so two drivers on one directory never train the same run twice.
"""

from __future__ import annotations

import os
from typing import Any

from safe_curricula.config_util import to_plain
from safe_curricula.errors import UserError
from safe_curricula.experiment.grid import SINGLE_THREAD_ENV, GridState, Progress, record_result, run_job


def connect(address: str | None, num_cpus: int | None = None) -> Any:
    try:
        import ray
    except ImportError:
        raise UserError("the Ray backend needs the extra: pip install 'safe-curricula[ray]'") from None
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    if not ray.is_initialized():
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                   "runtime_env": {"env_vars": dict(SINGLE_THREAD_ENV)}}
        if address:
            options["address"] = address
        else:
            options["num_cpus"] = num_cpus or len(os.sched_getaffinity(0))
        try:
            ray.init(**options)
        except ConnectionError as exc:
            raise UserError(f"cannot reach a Ray cluster at '{address}': {exc}") from None
    return ray


def run_ray(state: GridState, view: Progress, workers: int | None, max_retries: int, address: str | None) -> None:
    ray = connect(address, workers)
    task = ray.remote(num_cpus=1, max_retries=max_retries)(run_job)
    pending: dict[Any, str] = {}

    def submit(name: str) -> None:
        state.attempts[name] += 1
        state.status[name] = "running"
        pending[task.remote(to_plain(state.jobs[name]), str(state.out))] = name

    for name in state.todo():
        submit(name)
    state.save()
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=2.0)
            for ref in done:
                name = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:  # worker died more often than Ray retries
                    result = {"run": name, "ok": False, "error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
                if record_result(state, result, max_retries):
                    submit(name)
                state.save()
            view.refresh()
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
