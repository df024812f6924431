"""Issue 25's evidence tables: SCG revision 2 against the revision-3 candidate, per seed, and how each run stopped short.

One study's tables as its README quotes them, kept to regenerate them; not a diagnostic (on your
own runs: ``safe-curricula diagnose``, ``tables``, ``report``), so it may break when internals move.

Usage:
    python docs/results/scg_r3/stop_short.py docs/results/scg_r3/maze_runs --env maze \
        --also docs/results/maze/runs=SCG-GuardedMean
    python docs/results/scg_r3/stop_short.py docs/results/scg_r3/goal_runs --env goal \
        --also docs/results/goal/runs=SCG-GuardedMean --baseline docs/results/learner/runs --baseline-label "r1 (all three)"

Revision 3's runs on the seeds of the main studies (maze 1-10, Goal 1-5) are those studies' SCG runs
(``scg`` revision 6 is revision 3's teacher), so they sit in the study folders; ``--also`` brings them back.

The stop-short tests are :mod:`safe_curricula.analysis.diagnose`'s (``safe-curricula diagnose`` runs
them on any runs); this script lays them out as issue 25's tables. A method is a run's ``label`` (the
study names each). Only finished runs at the env's full budget
count. Per seed: final success / target cost (stochastic policy on the target contexts) / CV regret
/ CV regret over iterations 1-100, and the ways the run stopped short:

- ``froze``: the particles' freeze test of ``safe_curricula.analysis.progress`` (over 40 % of the
  snapshots their squared W2 to the target fell by less than 10 % while fewer than half of them
  were in the target box);
- ``unmovable N``: N >= 50 consecutive iterations whose last teacher update had no movable
  particle while some particle was outside the target box (the metrics log one update per
  iteration, the last, so this is read at iteration resolution);
- ``outside k/n``: the particles did not all end in the target box: some were outside it at every
  one of the last ``END`` = 10 snapshots, k of the n at the last. "At the end" reads this window,
  not the last iteration alone: once the particles have arrived, the share in the box flickers
  between 0.995 and 1 in nearly every run of every method (a particle leaves the box by at most
  0.04 context units and is back within an update or two), which is not stopping short. The runs
  with a particle outside at the last snapshot are listed below the tables all the same.

``--baseline`` adds the runs of another directory under ``--baseline-label`` (DEFAULT with the same
learner, from the learner ablation) to the summary, for the criterion "below DEFAULT's".
``--retreats`` adds each run's retreats to its cell: the stuck guard's, then the progress
trigger's (``retreat_window``), as ``stuck+progress``.
``--method M --revision R --as NAME`` keeps only the runs of method M at curriculum revision R in
``runs`` (a study folder holding several revisions of one method) and names them NAME:

    python docs/results/scg_r3/stop_short.py docs/results/maze/runs --env maze --method scg --revision 4 \
        --as "SCG r4" --baseline docs/results/scg_r3/maze_runs --baseline docs/results/maze/runs \
        --baseline-label SCG-GuardedMean
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safe_curricula.analysis.diagnose import END, finished_runs, last_count, method_of, stop_short
from safe_curricula.analysis.load import Run

EARLY = 100
SOLVED_SUCCESS = 0.95


@dataclass(frozen=True)
class Outcome:
    method: str
    seed: int
    success: float
    cost: float
    regret: float
    early_regret: float
    stops: tuple[str, ...]
    outside_last: int
    retreats: tuple[int, int] = (0, 0)  # the stuck guard's, the progress trigger's

    @property
    def solved(self) -> bool:
        return self.cost == 0 and self.success >= SOLVED_SUCCESS

    def cell(self, retreats: bool = False) -> str:
        figures = f"{self.success:.2f} / {self.cost:.2f} / {self.regret:.0f} / {self.early_regret:.0f}"
        if retreats:
            figures += f" / {self.retreats[0]}+{self.retreats[1]}"
        return f"{figures} / {', '.join(self.stops) or 'none'}"


def retreats_of(run: Run) -> tuple[int, int]:
    """The retreats of the stuck guard and of the progress trigger by the run's end (0 where not logged)."""
    return (last_count(run, "curriculum_stuck_resets") or 0, last_count(run, "curriculum_progress_retreats") or 0)


def stops_of(run: Run) -> tuple[tuple[str, ...], int]:
    """The ways the run stopped short, and how many particles were outside the box at its last snapshot."""
    found = stop_short(run)
    return ((), 0) if found is None else (found.stops, found.outside_last)


def outcomes(root: Path, env: str, label: str | None = None, revision: int | None = None,
             name: str | None = None) -> list[Outcome]:
    """The finished runs of ``env`` under ``root`` (only method ``label`` at curriculum ``revision``
    when given), each named by its method or by ``name``."""
    found = []
    for run in finished_runs(root, env, label, revision):
        final = run.summary["final_eval"]["stochastic"]
        found.append(Outcome(name or method_of(run), run.seed, final["success"], final["cost"], run.summary["cv_regret"],
                             float(run.metrics["cv_regret"].iloc[min(EARLY, len(run.metrics)) - 1]), *stops_of(run),
                             retreats_of(run)))
    return found


def per_seed_table(found: list[Outcome], retreats: bool = False) -> str:
    methods = sorted({o.method for o in found})
    seeds = sorted({o.seed for o in found})
    cells = {(o.method, o.seed): o.cell(retreats) for o in found}
    lines = ["| seed | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for seed in seeds:
        lines.append(f"| {seed} | " + " | ".join(cells.get((m, seed), "-") for m in methods) + " |")
    return "\n".join(lines)


def summary_table(found: list[Outcome]) -> str:
    lines = ["| method | seeds | solved | stopped short | median target cost | median CV regret | "
             "median CV regret, iterations 1-100 |", "|---|---|---|---|---|---|---|"]
    for method in sorted({o.method for o in found}):
        mine = [o for o in found if o.method == method]
        stopped = sum(bool(o.stops) for o in mine)
        lines.append(f"| {method} | {len(mine)} | {sum(o.solved for o in mine)} | {stopped} | "
                     f"{np.median([o.cost for o in mine]):.2f} | {np.median([o.regret for o in mine]):.0f} | "
                     f"{np.median([o.early_regret for o in mine]):.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path)
    parser.add_argument("--env", required=True, choices=["maze", "goal"])
    parser.add_argument("--also", action="append", default=[], metavar="DIR=LABEL",
                        help="also the runs labelled LABEL in DIR (a study folder they moved to); repeatable")
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="runs directory of the baseline; repeatable (its runs may sit in several folders)")
    parser.add_argument("--baseline-label", help="the baseline runs' label (required with --baseline)")
    parser.add_argument("--method", help="only the runs of this method (label or curriculum) in RUNS")
    parser.add_argument("--revision", type=int, help="only the runs of this curriculum revision in RUNS")
    parser.add_argument("--as", dest="name", help="the name the kept runs of RUNS go by")
    parser.add_argument("--retreats", action="store_true", help="also each run's retreats (stuck guard + progress trigger)")
    args = parser.parse_args()
    if args.baseline and not args.baseline_label:
        parser.error("--baseline needs --baseline-label")
    found = outcomes(args.runs, args.env, args.method, args.revision, args.name)
    for also in args.also:
        directory, _, label = also.partition("=")
        if not label:
            parser.error(f"--also takes DIR=LABEL, got '{also}'")
        found += outcomes(Path(directory), args.env, label)
    baseline = [o for root in args.baseline for o in outcomes(root, args.env, args.baseline_label)]
    seeds = {o.seed for o in found}
    baseline = [o for o in baseline if o.seed in seeds]
    columns = "CV regret over iterations 1-100 / " + ("retreats / " if args.retreats else "")
    print(f"Per seed: success / target cost / CV regret / {columns}stopped short\n")
    print(per_seed_table(found + baseline, args.retreats))
    print()
    print(summary_table(found + baseline))
    last = [f"{o.method} seed {o.seed} ({o.outside_last})" for o in found if o.outside_last]
    print(f"\nA particle outside the box at the last snapshot (counted as stopped short only if so over the "
          f"last {END} snapshots): {', '.join(last) or 'none'}")


if __name__ == "__main__":
    main()
