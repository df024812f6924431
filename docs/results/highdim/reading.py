"""Where the particle teachers of `highdim_main` stop, per method and d: the tables of the README's reading.

One study's tables as its README quotes them, kept to regenerate them; not a diagnostic (on your
own runs: ``safe-curricula diagnose``), so it may break when internals move.

Usage:
    python docs/results/highdim/reading.py docs/results/highdim/runs --also-in docs/results/maze/runs

The runs are ``highdim_main``'s finished ones (at d = 3 the maze study's runs of the same settings,
as ``grid --also-in`` finds them). Per particle method and d, medians over the seeds of:

- ``in box``: the share of the particles in the target box at the last snapshot, and split by the
  context's parts: the plane goal (goal_x, goal_y) and the tolerance. A part in its box for few
  particles is the part the teacher did not get to;
- ``particle tolerance``: the particles' median tolerance (the target's is 0.5-1): how far from the
  target's precision the teacher got;
- ``open spread``: the particles' standard deviation along the open goals (goal_3 ... goal_n), as a
  share of the target's (uniform on [-2, 2]). The particles start at 0, inside the target's range,
  so being in the box says nothing there; spreading out as the target does is the progress;
- ``teacher success``: the success of the teacher's own episodes over the last 10 snapshots (the
  learner's competence where the curriculum trains it);
- ``first half in``: the first iteration at which half the particles were in the target box
  ("-" when that never happened in a seed; the median over the seeds where it did, with their count);
- ``return GP noise`` and ``cost GP noise``: the share of the snapshots whose GP fit had a signal
  variance below its noise variance (it explains next to nothing: a teacher steering by it steers
  by noise; ``safe-curricula diagnose``'s GP column). Only SCG keeps a cost GP in its snapshots;
- ``stopped short``: the seeds ``safe-curricula diagnose`` finds stopped short, of those run.

A second table gives, per method (DEFAULT too) and d, the runs' wall time in minutes (median and
range) and, for the particle teachers, the median over the seeds of each run's median update time
and its largest stage (the stage clock the run logged, ``safe_curricula.analysis.teacher_time``);
for runs made before the stage clock, the mean of their curriculum time over their updates, marked
"(mean)".
Wall and teacher times were measured with another run on the machine's other core.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from safe_curricula.analysis.diagnose import gp_fits, stop_short
from safe_curricula.analysis.study import loaded_study_runs
from safe_curricula.analysis.teacher_time import UPDATES_COLUMN, mean_update_ms, per_update_times
from safe_curricula.contexts import Box
from safe_curricula.envs.registry import curriculum_task

#: the last snapshots read for the teacher's success
END = 10
STUDY = "highdim_main"
METHODS = ("scg", "naive_safe_currot", "currot")
ORDER = (*METHODS, "default")


def part_boxes(target: Box) -> dict[str, tuple[Box, list[int]]]:
    """The target box restricted to each part of the context, with the part's coordinates."""
    d = target.dim
    parts = {"plane": [0, 1], "tolerance": [d - 1]}
    return {name: (Box(tuple(target.low[i] for i in idx), tuple(target.high[i] for i in idx)), idx)
            for name, idx in parts.items()}


def open_spread(particles: np.ndarray, target: Box) -> float:
    """The particles' std along the open goals over the target's (uniform: width / sqrt(12)); nan at d = 3."""
    open_idx = list(range(2, target.dim - 1))
    if not open_idx:
        return np.nan
    target_std = (target.high_array[open_idx] - target.low_array[open_idx]) / np.sqrt(12.0)
    return float(np.mean(particles[:, open_idx].std(axis=0) / target_std))


def read_run(run) -> dict[str, float]:
    """One particle run's row of the first table (its columns, as the module docstring names them)."""
    target = curriculum_task(run.env).target
    snapshots = run.snapshots
    iterations = sorted(snapshots)
    last = snapshots[iterations[-1]].arrays()["curriculum_particles"].astype(np.float64)
    row = {"in box": float(np.mean(target.contains(last)))}
    for name, (box, idx) in part_boxes(target).items():
        row[name] = float(np.mean(box.contains(last[:, idx])))
    row["particle tolerance"] = float(np.median(last[:, -1]))
    row["open spread"] = open_spread(last, target)
    recent = [snapshots[it].arrays()["trace_success"] for it in iterations[-END:]]
    row["teacher success"] = float(np.mean(np.concatenate(recent)))
    first = next((it for it in iterations
                  if np.mean(target.contains(snapshots[it].arrays()["curriculum_particles"].astype(np.float64))) >= 0.5),
                 None)
    row["first half in"] = np.nan if first is None else float(first)
    fits = {fit.name: fit for fit in gp_fits(run)}
    for name in ("return", "cost"):
        row[f"{name} GP noise"] = fits[name].noise_dominated if name in fits else np.nan
    stop = stop_short(run)
    row["stopped short"] = float(stop is not None and bool(stop.stops))
    return row


def run_times(run) -> dict[str, float | str]:
    """The run's wall minutes, and for a particle teacher its median update ms and largest stage."""
    row: dict[str, float | str] = {"wall min": run.summary["wall_time_s"] / 60.0}
    times = per_update_times(run)
    if times is not None:
        stages = {stage: float(np.median(values)) for stage, values in times.items() if stage != "update"}
        row["update ms"] = float(np.median(times["update"]))
        row["largest stage"] = max(stages, key=stages.get)
    elif UPDATES_COLUMN in run.metrics:
        row["mean update ms"] = mean_update_ms(run)
    return row


def time_table(times: dict[tuple[str, int], list[dict]]) -> None:
    print("| method | d | seeds | wall min (median, range) | teacher ms per update (median) | largest stage |")
    print("|---|---|---|---|---|---|")
    for (method, d), found in sorted(times.items(), key=lambda item: (ORDER.index(item[0][0]), item[0][1])):
        wall = [r["wall min"] for r in found]
        updates = [r["update ms"] for r in found if "update ms" in r]
        stages = [r["largest stage"] for r in found if "largest stage" in r]
        means = [r["mean update ms"] for r in found if "mean update ms" in r]
        update = f"{np.median(updates):.1f}" if updates else f"{np.median(means):.1f} (mean)" if means else "-"
        stage = max(set(stages), key=stages.count) if stages else "-"
        print(f"| {method} | {d} | {len(found)} | {np.median(wall):.1f} ({min(wall):.1f}-{max(wall):.1f}) | "
              f"{update} | {stage} |")


def median_cell(values: list[float], key: str) -> str:
    """The median over the seeds ("-" where the quantity does not exist at this d)."""
    if key in ("open spread", "return GP noise", "cost GP noise") and all(np.isnan(values)):
        return "-"
    if key == "stopped short":
        return f"{int(sum(values))} of {len(values)}"
    if key == "first half in":
        reached = [v for v in values if not np.isnan(v)]
        return "-" if not reached else f"{np.median(reached):.0f} ({len(reached)} of {len(values)})"
    return f"{np.median(values):.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("--also-in", action="append", type=Path, default=[])
    args = parser.parse_args()
    runs, configs, _ = loaded_study_runs(STUDY, args.runs, args.also_in)
    rows: dict[tuple[str, int], list[dict[str, float]]] = defaultdict(list)
    times: dict[tuple[str, int], list[dict]] = defaultdict(list)
    for run in runs:
        config = configs[run.path]
        key = (config["curriculum"], curriculum_task(config["env"]).target.dim)
        times[key].append(run_times(run))
        if "curriculum_particles" in run.snapshots[min(run.snapshots)].arrays():  # DEFAULT has none
            rows[key].append(read_run(run))
    keys = ("in box", "plane", "tolerance", "particle tolerance", "open spread", "teacher success", "first half in",
            "return GP noise", "cost GP noise", "stopped short")
    print("| method | d | seeds | " + " | ".join(keys) + " |")
    print("|---|---|---|" + "---|" * len(keys))
    for method, d in sorted(rows, key=lambda key: (ORDER.index(key[0]), key[1])):
        found = rows[(method, d)]
        cells = [median_cell([r[k] for r in found], k) for k in keys]
        print(f"| {method} | {d} | {len(found)} | " + " | ".join(cells) + " |")
    print()
    time_table(times)


if __name__ == "__main__":
    main()
