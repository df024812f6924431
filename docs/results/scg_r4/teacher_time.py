"""Issue 36's teacher-time table: the SCG teacher's time per update inside real runs, per seed.

One study's tables as its README quotes them, kept to regenerate them; not a diagnostic (on your
own runs: ``safe-curricula diagnose``, ``tables``, ``report``), so it may break when internals move.

Usage:
    python docs/results/scg_r4/teacher_time.py docs/results/maze/runs [--env maze] --method scg --revision 4 \
        [--baseline docs/results/scg_r3/maze_runs --baseline docs/results/maze/runs --baseline-label SCG-GuardedMean]

Per finished run of the method (label or curriculum) at that curriculum revision: the median and
mean time of its teacher updates, the median per stage and the median number of contexts its
estimates were asked about per update, read from the stage clock it logged
(``safe_curricula.analysis.teacher_time``), and its retreats (the stuck guard's, ``+`` the progress
trigger's where it ran) and waits. Runs older than the clock
(``--baseline``, e.g. revision 3's) show only their mean: the curriculum time of their summary over
their update count. Means include the heavy updates the medians leave out; both are wall times of a
run that shared the machine.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from safe_curricula.analysis.diagnose import finished_runs, last_count
from safe_curricula.analysis.load import Run
from safe_curricula.analysis.teacher_time import margin_points, mean_update_ms, per_update_times
from safe_curricula.errors import UserError

STAGES = ("buffer", "fit", "sources", "resets", "move")


def runs_of(root: Path, label: str | None, revision: int | None, env: str | None = None) -> list[Run]:
    """Finished runs under ``root`` of method ``label`` at curriculum ``revision`` (and of ``env``, when given), by seed."""
    return sorted(finished_runs(root, env, label, revision), key=lambda run: run.seed)


def retreats(run: Run) -> str:
    """The stuck guard's retreats, then ``+`` the progress trigger's where the run logged them (``retreat_window``)."""
    stuck, progress = last_count(run, "curriculum_stuck_resets"), last_count(run, "curriculum_progress_retreats")
    return f"{stuck}" if progress is None else f"{stuck}+{progress}"


def row(name: str, run: Run) -> str:
    times = per_update_times(run)
    cells = [name, str(run.seed), f"{mean_update_ms(run):.1f}"]
    if times is None:
        return "| " + " | ".join(cells + ["-"] * (len(STAGES) + 4)) + " |"
    metrics = run.metrics
    cells += [f"{np.median(times['update']):.1f}", *(f"{np.median(times[stage]):.1f}" for stage in STAGES),
              f"{np.median(margin_points(run)):.0f}", retreats(run),
              f"{metrics['curriculum_stuck_waits'].iloc[-1]:.0f}" if "curriculum_stuck_waits" in metrics else "-"]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("--method", help="only the runs of this method (label or curriculum)")
    parser.add_argument("--revision", type=int, help="only the runs of this curriculum revision")
    parser.add_argument("--as", dest="name", help="the name the runs go by (default: the method)")
    parser.add_argument("--env", help="only the runs of this env (a folder may hold several)")
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="runs of an earlier revision, shown by their mean alone; repeatable")
    parser.add_argument("--baseline-label", help="the baseline runs' label (required with --baseline)")
    args = parser.parse_args()
    if args.baseline and not args.baseline_label:
        parser.error("--baseline needs --baseline-label")
    try:
        main_runs = runs_of(args.runs, args.method, args.revision, args.env)
        baseline = sorted((run for root in args.baseline for run in runs_of(root, args.baseline_label, None, args.env)),
                          key=lambda run: run.seed)
    except UserError as exc:
        sys.exit(f"error: {exc}")
    name = args.name or args.method or "runs"
    print("Teacher time per update (ms) inside each run; median over the run's iterations with an update\n")
    print("| method | seed | mean | median | " + " | ".join(STAGES) + " | margin points | retreats | waits |")
    print("|---|---|---|---|" + "---|" * (len(STAGES) + 3))
    for run in main_runs:
        print(row(name, run))
    for run in baseline:
        print(row(args.baseline_label, run))
    if main_runs:
        clocked = [times for times in map(per_update_times, main_runs) if times is not None]
        medians = [np.median(times["update"]) for times in clocked]
        print(f"\n{name}: median over runs of the median update {np.median(medians):.1f} ms "
              f"({len(medians)} runs); mean update {np.median([mean_update_ms(r) for r in main_runs]):.1f} ms "
              f"(median over runs)")
    if baseline:
        print(f"{args.baseline_label}: mean update {np.median([mean_update_ms(r) for r in baseline]):.1f} ms "
              f"(median over {len(baseline)} runs)")


if __name__ == "__main__":
    main()
