"""Run a study's grid of runs: locally in a process pool (default) or on a Ray cluster.

Every job is one run directory. Finished runs (``summary.json``) are skipped, interrupted ones
resume from their checkpoint, a run that crashes is recorded with its error (``error.txt`` and
``grid.json``) and retried up to ``max_retries`` times without stopping the others (a NaN is not
retried: it would recur). A finished run that fails ``verify`` is not finished: its files are
deleted and it trains again from the start, unless its ``config.yaml`` is another run's; then
whose results they are is in doubt, and the run fails with that one line instead. A run another
process is writing (its ``run.lock``) is left to that process and shown as running elsewhere:
neither complete nor failed here. Each worker runs single-threaded (XLA/BLAS pinned to one
thread) so runs do not fight over cores.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import signal
import traceback
import warnings
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from tqdm import tqdm

from safe_curricula.config_util import build_dataclass, to_plain
from safe_curricula.errors import NumericError, RunLockedError, RunWarning, StorageError
from safe_curricula.experiment.config import RunConfig
from safe_curricula.experiment.equivalents import EquivalentRuns, describe
from safe_curricula.experiment.io import LOG_READ_ERRORS, atomic_write_text, log_path, read_log
from safe_curricula.experiment.lock import FILENAME as LOCK_FILENAME
from safe_curricula.experiment.lock import RunLock, live_holder, locked_message
from safe_curricula.experiment.manifest import FILENAME as MANIFEST
from safe_curricula.experiment.manifest import run_files
from safe_curricula.experiment.verify import RunCheck, check_run

#: environment of a single-threaded worker; set before JAX / numpy load in the worker process
SINGLE_THREAD_ENV = {
    "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def pin_single_thread() -> None:
    """Worker initializer: one thread per run (and ignore Ctrl-C; the parent stops the workers)."""
    os.environ.update(SINGLE_THREAD_ENV)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_job(config: dict[str, Any], out: str) -> dict[str, Any]:
    """Train (or resume, or just read back) one run; never raises for a failing run.

    The result says whether it finished (``ok``), why not (``error``; ``elsewhere`` if another
    process holds the run, ``retry`` False for a fault that would recur) and carries the run's
    warnings, so the driver can show them whichever backend ran the job.
    """
    from safe_curricula.experiment.train import train

    cfg = build_dataclass(RunConfig, config)
    run_dir = Path(out) / cfg.run_name()
    result: dict[str, Any] = {"run": cfg.run_name(), "ok": False}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RunWarning)
        try:
            _, summary = train(cfg, Path(out), resume=True, progress=False)
        except RunLockedError as exc:
            result["elsewhere"] = str(exc)  # not ours: leave its directory alone
        except Exception as exc:  # noqa: BLE001 - a crashed run is recorded, the grid goes on
            result.update(error=f"{type(exc).__name__}: {exc}", retry=not isinstance(exc, NumericError))
            _write_error(run_dir, traceback.format_exc())
        else:
            (run_dir / "error.txt").unlink(missing_ok=True)
            result.update(ok=True, wall_time_s=summary.get("wall_time_s"))
    result["warnings"] = [str(w.message) for w in caught if issubclass(w.category, RunWarning)]
    return result


def _write_error(run_dir: Path, text: str) -> None:
    """``error.txt`` for the report; a disk too full (or read-only) for it still leaves the grid's record."""
    with suppress(StorageError):
        atomic_write_text(run_dir / "error.txt", text)


@dataclass
class GridState:
    """What the grid knows about each run; written to ``<out>/grid.json`` whenever it changes."""

    out: Path
    jobs: dict[str, RunConfig]
    status: dict[str, str] = field(default_factory=dict)
    attempts: dict[str, int] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    #: why a run is "elsewhere": the message naming the process that writes it
    elsewhere: dict[str, str] = field(default_factory=dict)
    #: runs another driver finished while this one ran (they count as complete)
    finished_elsewhere: set[str] = field(default_factory=set)
    warnings: list[str] = field(default_factory=list)
    #: finished runs of equal settings under other names (:mod:`.equivalents`); None: only the runs' own
    equivalents: EquivalentRuns | None = None
    #: per run counted through one of them, where it is (relative to ``out`` when inside it)
    counted_as: dict[str, str] = field(default_factory=dict)
    #: per run, the last :func:`check_run` and the state of the files it was made on
    _checks: dict[str, tuple[tuple, RunCheck]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for name in self.jobs:
            self.status.setdefault(name, self._initial_status(name))
            self.attempts.setdefault(name, 0)

    def _initial_status(self, name: str) -> str:
        check = self.check(name)
        if check.whole:
            return "complete"
        equal = self.equivalents.find(self.jobs[name]) if self.equivalents is not None else None
        if equal is not None:
            self.counted_as[name] = describe(equal, self.out)
            return "complete"
        holder = live_holder(self.out / name)
        if holder is not None:
            self.elsewhere[name] = locked_message(self.out / name, holder)
            return "elsewhere"
        return self._damaged(name, check) if check.state == "damaged" else "pending"

    def _damaged(self, name: str, check: RunCheck) -> str:
        """Train a damaged run again from the start; refuse one whose identity is in doubt (it fails)."""
        if check.identity_in_doubt:
            self.errors[name] = f"{check.describe()}; {check.advice()}"
            return "failed"
        try:
            clear_run(self.out / name)
        except RunLockedError as exc:  # taken up since it was checked
            self.elsewhere[name] = str(exc)
            return "elsewhere"
        warnings.warn(f"run '{name}' is damaged ({check.describe()}): its files are deleted and it trains again "
                      f"from the start", RunWarning, stacklevel=2)
        return "pending"

    def check(self, name: str) -> RunCheck:
        """The run's :func:`check_run`, made again only when its files change (``save`` asks every few seconds)."""
        run_dir = self.out / name
        key = _file_states(run_dir)
        if name not in self._checks or self._checks[name][0] != key:
            self._checks[name] = (key, check_run(run_dir))
        return self._checks[name][1]

    def refresh_others(self) -> None:
        """Re-read the status of runs that wait here or are written elsewhere: another driver may have moved them."""
        for name, status in self.status.items():
            if status in ("pending", "elsewhere") and not self.errors.get(name):
                self.elsewhere.pop(name, None)
                self.status[name] = self._initial_status(name)
                if self.status[name] == "complete":
                    self.finished_elsewhere.add(name)

    def is_complete(self, name: str) -> bool:
        """Finished and whole: a damaged run is not complete, whatever its summary says."""
        return self.check(name).whole

    def todo(self) -> list[str]:
        """The runs this driver still has to train: not finished, not another's, not failed for good."""
        return [n for n, s in self.status.items() if s not in ("complete", "elsewhere", "failed")]

    def count(self, status: str) -> int:
        return sum(1 for s in self.status.values() if s == status)

    def steps_done(self) -> int:
        return sum(self._steps(name) for name in self.jobs)

    def _steps(self, name: str) -> int:
        if self.status[name] == "complete":
            return self.jobs[name].total_steps
        return last_env_steps(self.out / name / "metrics.csv")

    def save(self) -> None:
        """Write ``grid.json``; runs this driver is not running are first re-read from disk.

        Several drivers may share one output directory, and each rewrites the whole file. Re-reading
        what the others did (a run finished, a run taken up or let go) keeps the file true whichever
        driver wrote it last.
        """
        self.refresh_others()
        payload = {name: {"status": self.status[name], "attempts": self.attempts[name], "label": cfg.label or cfg.curriculum,
                          **({"error": self.errors[name]} if name in self.errors else {}),
                          **({"as": self.counted_as[name]} if name in self.counted_as else {}),
                          **({"holder": self._relative(self.elsewhere[name])} if self.status[name] == "elsewhere" else {})}
                   for name, cfg in self.jobs.items()}
        atomic_write_text(self.out / "grid.json", json.dumps({**self._other_selections(), **payload}, indent=2) + "\n")

    def _relative(self, message: str) -> str:
        """``message`` with the output directory's path taken out of it.

        grid.json sits in that directory, so run names alone are enough there, and a committed
        study's file then names no machine path.
        """
        for prefix in {str(self.out.resolve()), str(self.out)}:
            message = message.replace(prefix + os.sep, "")
        return message

    def _other_selections(self) -> dict[str, dict]:
        """The entries ``grid.json`` holds for runs outside this driver's jobs, brought up to date.

        A grid run on some seeds or curricula of a study (``--seeds 1,3``) into a directory that holds
        the others must not drop them from the file. Their run directories decide: finished and whole
        is ``complete``, held by a live process ``elsewhere``; a stale ``running``, or a ``complete`` run
        that is no longer whole (damaged), becomes ``pending``, and any other status (``failed`` with its
        error) stays as the last driver left it.
        """
        try:
            previous = json.loads((self.out / "grid.json").read_text())
        except (OSError, ValueError):
            return {}
        kept: dict[str, dict] = {}
        for name, entry in previous.items() if isinstance(previous, dict) else ():
            if name in self.jobs or not isinstance(entry, dict) or not (self.out / name).is_dir():
                continue
            entry = {key: value for key, value in entry.items() if key != "holder"}
            if self.is_complete(name):
                entry["status"] = "complete"
                entry.pop("error", None)
            elif (holder := live_holder(self.out / name)) is not None:
                entry.update(status="elsewhere", holder=locked_message(Path(name), holder))
            elif entry.get("status") in ("running", "elsewhere", "complete"):
                entry["status"] = "pending"
            kept[name] = entry
        return kept


def clear_run(run_dir: Path) -> None:
    """Delete everything in a run directory, holding its lock, so the run trains again from the start."""
    with RunLock(run_dir):
        for path in run_dir.iterdir():
            if path.name == LOCK_FILENAME:
                continue
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()


def _file_states(run_dir: Path) -> tuple:
    """Size and modification time of each of a run's files, its manifest and its lock: what a check depends on."""
    if not run_dir.is_dir():
        return ()
    names = [*run_files(run_dir), MANIFEST, LOCK_FILENAME]
    return tuple((name, stat.st_size, stat.st_mtime_ns) for name in names if (stat := _stat(run_dir / name)))


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except FileNotFoundError:
        return None


def last_env_steps(metrics: Path) -> int:
    """Env steps of a run's last logged iteration (cheap while it is written: reads the file's tail;
    a log archived at a run's finish is read whole)."""
    try:
        if log_path(metrics) != metrics:
            lines = read_log(metrics).decode(errors="replace").strip().splitlines()
        else:
            with metrics.open("rb") as handle:
                handle.seek(0, os.SEEK_END)
                handle.seek(max(0, handle.tell() - 4096))
                lines = handle.read().decode(errors="replace").strip().splitlines()
        return int(lines[-1].split(",")[1]) if len(lines) > 1 else 0
    except (*LOG_READ_ERRORS, ValueError, IndexError):
        return 0


class Progress:
    """Live view of a grid: runs done / running / failed, overall steps/s and ETA."""

    def __init__(self, state: GridState, enabled: bool) -> None:
        self.state = state
        total = sum(cfg.total_steps for cfg in state.jobs.values())
        self.bar = tqdm(total=total, initial=state.steps_done(), unit="step", unit_scale=True,
                        disable=not enabled, desc="grid", dynamic_ncols=True)

    def refresh(self) -> None:
        done = self.state.steps_done()
        self.bar.update(max(0, done - self.bar.n))
        s = self.state
        self.bar.set_postfix(done=f"{s.count('complete')}/{len(s.jobs)}", running=s.count("running"), failed=s.count("failed"),
                             elsewhere=s.count("elsewhere"), refresh=True)

    def close(self) -> None:
        self.refresh()
        self.bar.close()


def run_grid(
    jobs: list[RunConfig], out: Path, backend: str = "local", workers: int | None = None,
    max_retries: int = 2, address: str | None = None, progress: bool = True, also_in: tuple[Path, ...] = (),
) -> GridState:
    """Run every job not yet complete; returns the final state (also in ``<out>/grid.json``).

    A job with a finished run of equal settings under another name, in ``out`` or in a read-only
    ``also_in`` directory, is complete (:mod:`.equivalents`): it is not trained again.
    """
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    equivalents = EquivalentRuns([out, *(Path(d).resolve() for d in also_in)])
    state = GridState(out, {cfg.run_name(): cfg for cfg in jobs}, equivalents=equivalents)
    state.save()
    view = Progress(state, progress)
    runner: Callable[..., None]
    if backend == "local":
        runner = _run_local
    elif backend == "ray":
        from safe_curricula.experiment.ray_backend import run_ray as runner
    else:
        raise ValueError(f"unknown backend {backend!r}")
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        runner(state, view, workers=workers, max_retries=max_retries, address=address)
    finally:
        signal.signal(signal.SIGTERM, previous)
        for name in state.todo():
            if state.status[name] == "running":
                state.status[name] = "pending"
        state.save()
        view.close()
    return state


def _raise_interrupt(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
    raise KeyboardInterrupt


def record_result(state: GridState, result: dict[str, Any], max_retries: int) -> bool:
    """Book a finished attempt; True if the run should be submitted again."""
    name = result["run"]
    state.warnings.extend(result.get("warnings", ()))
    if result["ok"]:
        state.status[name] = "complete"
        state.errors.pop(name, None)
        return False
    if "elsewhere" in result:
        state.status[name] = "elsewhere"
        state.elsewhere[name] = result["elsewhere"]
        return False
    state.errors[name] = result["error"]
    retry = result.get("retry", True) and state.attempts[name] <= max_retries
    state.status[name] = "pending" if retry else "failed"
    return retry


def _run_local(state: GridState, view: Progress, workers: int | None, max_retries: int, address: str | None) -> None:
    workers = workers or max(1, min(len(os.sched_getaffinity(0)), len(state.todo()) or 1))
    queue = list(state.todo())
    context = multiprocessing.get_context("spawn")
    while queue:
        # a fresh pool per round: if a worker dies, the pool is broken and is replaced
        with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=pin_single_thread) as executor:
            try:
                queue = _drain(executor, queue, workers, state, view, max_retries)
            except KeyboardInterrupt:
                for child in multiprocessing.active_children():
                    child.terminate()
                executor.shutdown(wait=False, cancel_futures=True)
                raise


def _drain(executor: ProcessPoolExecutor, queue: list[str], workers: int, state: GridState, view: Progress,
           max_retries: int) -> list[str]:
    """Keep ``workers`` runs in flight until the queue is empty or the pool breaks; returns what is left."""
    futures: dict[Future, str] = {}
    while queue or futures:
        while queue and len(futures) < workers:
            name = queue.pop(0)
            state.attempts[name] += 1
            state.status[name] = "running"
            futures[executor.submit(run_job, to_plain(state.jobs[name]), str(state.out))] = name
        state.save()
        finished, _ = wait(futures, timeout=2.0, return_when=FIRST_COMPLETED)
        broken = False
        for future in finished:
            name = futures.pop(future)
            try:
                result = future.result()
            except BrokenProcessPool:
                broken = True
                result = {"run": name, "ok": False, "error": "worker process died"}
            if record_result(state, result, max_retries):
                queue.append(name)
        view.refresh()
        if broken:
            # every run still in flight died with the pool: each counts as a failed attempt
            for name in futures.values():
                if record_result(state, {"run": name, "ok": False, "error": "worker process died"}, max_retries):
                    queue.append(name)
            return queue
    return queue
