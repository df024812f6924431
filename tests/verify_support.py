"""Finished runs written by hand in milliseconds, whole or damaged in each of the ways ``verify`` tells apart.

A hand-written run has what a finished run has (config, both logs, summary, sweep, snapshots),
and its files agree: every iteration of its schedule logged once, the summary counting the steps
and episodes the logs count and holding their final values. Its snapshot file is opaque bytes:
nothing here reads it, only the manifest covers it.
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np

from safe_curricula.experiment import packed
from safe_curricula.experiment.config import RunConfig, write_config
from safe_curricula.experiment.integrity import expected_iterations
from safe_curricula.experiment.io import LOG_BUNDLE, bundle_logs, log_path, read_log
from safe_curricula.experiment.manifest import write_manifest

EPISODES_PER_ITERATION = 2


def finished_run(cfg: RunConfig, out: Path, wall_time_s: float = 60.0, manifest: bool = True) -> Path:
    """``out/<run name>`` as ``cfg``'s run leaves it when it finishes (without ``manifest``: as before manifests).

    Its logs are plain, as runs finished before their logs were archived keep them: readers take
    every form, and a plain log is what the damage below is easiest to read in.
    """
    run_dir = Path(out) / cfg.run_name()
    run_dir.mkdir(parents=True, exist_ok=True)
    write_config(cfg, run_dir / "config.yaml")
    logged, evaluated = expected_iterations(vars(cfg))
    steps = cfg.steps_per_iteration
    metrics = ["iteration,env_steps,episodes,cv_regret,cv_regret_reference"]
    metrics += [f"{i},{i * steps},{EPISODES_PER_ITERATION},{0.5 * i},{0.25 * i}" for i in logged]
    evaluation = ["iteration,env_steps,mode,success,return,cost,cv_regret_eval"]
    evaluation += [f"{i},{i * steps},stochastic,0.5,-1.0,0.125,{0.125 * k}" for k, i in enumerate(evaluated)]
    (run_dir / "metrics.csv").write_text("\n".join(metrics) + "\n")
    (run_dir / "eval.csv").write_text("\n".join(evaluation) + "\n")
    (run_dir / "sweep.csv").write_text("g_x,g_y,success\n0.0,0.0,1\n")
    packed.write(run_dir / packed.FILENAME, {1: packed.packed_form({"trace_success": np.array([True, False])})})
    summary = {"run": cfg.run_name(), "env_steps": logged[-1] * steps, "episodes": EPISODES_PER_ITERATION * len(logged),
               "final_success": 0.5, "final_return": -1.0, "final_cost": 0.125, "cv_regret": 0.5 * logged[-1],
               "cv_regret_reference": 0.25 * logged[-1], "cv_regret_eval": 0.125 * (len(evaluated) - 1),
               "wall_time_s": wall_time_s}
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if manifest:
        write_manifest(run_dir)
    return run_dir


def log_text(path: Path) -> str:
    """The text of log ``path`` wherever it is kept (a real finished run's logs are in its logs.zip)."""
    return read_log(path).decode()


def log_lines(path: Path) -> list[str]:
    """The lines of log ``path`` with their ends, wherever it is kept."""
    return log_text(path).splitlines(keepends=True)


def rewrite_log(path: Path, text: str) -> None:
    """Replace the content of log ``path`` where it is kept (plain, ``<name>.gz`` or the run's logs.zip)."""
    kept = log_path(path)
    if kept.name == LOG_BUNDLE:
        path.write_text(text)
        bundle_logs(path.parent)  # the plain log replaces the archived one
        return
    kept.write_bytes(gzip.compress(text.encode(), mtime=0) if kept != path else text.encode())


def cut_lines(path: Path, keep: int) -> None:
    """Keep the header and ``keep`` rows of a log: cut at a line boundary, it reads as a shorter run."""
    rewrite_log(path, "".join(log_lines(path)[: keep + 1]))


def cut_mid_line(path: Path) -> None:
    """Cut a log in the middle of its last line, as a full disk or a killed copy does."""
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 3])


def edit_summary(run_dir: Path, **values: object) -> None:
    """Set ``values`` in the run's summary, as a hand edit or a merge of two summaries does."""
    summary = json.loads((run_dir / "summary.json").read_text())
    (run_dir / "summary.json").write_text(json.dumps({**summary, **values}, indent=2) + "\n")


def swap_config(run_dir: Path, other: Path) -> None:
    """Put another run's config in the run directory, as a copy into the wrong directory does."""
    shutil.copyfile(other / "config.yaml", run_dir / "config.yaml")
