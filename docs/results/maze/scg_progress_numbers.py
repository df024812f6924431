"""The SCG-freeze tables of the study README, recomputed from the committed run data.

One study's tables as its README quotes them, kept to regenerate them; not a diagnostic (on your
own runs: ``safe-curricula diagnose``, ``tables``, ``report``), so it may break when internals move.

Usage: python docs/results/maze/scg_progress_numbers.py [--seeds 1,...,10]

Per seed and method: final success and target cost (stochastic evaluation on the 20 targets),
total CV regret, CV regret over iterations 1-100, and whether the particles froze
(``safe_curricula.analysis.progress``: during some 200 consecutive iterations, 40 % of the run,
their squared W2 to the target fell by less than 10 % while fewer than half of them were in the
target box). Methods are told apart and labelled as ``safe-curricula report`` does; runs of
``scg`` and ``naive_safe_currot`` made before their first revision ("SCG r0", "NSCRT r0") count
as the ``_exact`` presets, which reproduce them bit for bit, and revision 1's ("NSCRT r1", since
revision 2) as "NSCRT". For ``scg_reference`` also the share
of solves stopped by the iteration cap and the GP-mean threshold breaks of the moved particles.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from safe_curricula.analysis.load import load_runs
from safe_curricula.analysis.methods import assign_methods, select_methods
from safe_curricula.analysis.progress import run_progress
from safe_curricula.envs.registry import curriculum_task

RUNS = Path(__file__).resolve().parent / "runs"
EARLY = 100
#: report label -> what the method is, in table order
METHODS = {
    "SCG-Exact": "scg_exact (pre-revision scg)",
    "SCG-Reference": "scg_reference",
    "SCG-Detour": "scg_detour (= scg revision 1 on the maze)",
    "SCG-Slack": "scg_slack",
    "SCG-UCB": "scg_ucb",
    "SCG-Axes": "scg_axes (detours, no slack)",
    "SCG-Gated": "scg_gated (= scg revision 2: detours, slack only while stalled)",
    "NSCRT-Exact": "naive_safe_currot_exact (pre-revision)",
    "NSCRT": "naive_safe_currot (revision 1: detours and slack)",
    "NSCRT-Gated": "naive_safe_currot_gated (detours, slack only while stalled)",
    "CRT": "currot (never revised)",
    "CRT4C": "currot4cost (never revised)",
}
MERGE = {"SCG r0": "SCG-Exact", "NSCRT r0": "NSCRT-Exact", "NSCRT r1": "NSCRT"}


def load(seeds: list[int]) -> dict[str, dict[int, dict]]:
    target = curriculum_task("maze").target
    loaded = load_runs(RUNS, seeds, skip_bad=True)
    # the freeze study ran with learner revision 0; the folder also holds the re-run's revision-1 runs
    runs = [run for run in loaded.runs if run.summary and not run.config.get("learner_revision")]
    methods = select_methods(assign_methods(runs), merge=MERGE)
    table: dict[str, dict[int, dict]] = {}
    for run in runs:
        label = methods[run.path].label
        if label not in METHODS:
            continue
        progress = run_progress(run.path, target)
        table.setdefault(label, {})[run.seed] = {
            "success": run.summary["final_success"], "cost": run.summary["final_cost"],
            "regret": run.summary["cv_regret"], "early": float(run.metrics["cv_regret"].iloc[EARLY - 1]),
            "froze": progress.froze(), "w2": progress.w2[-1], "in_target": progress.in_target[-1], "rows": run.metrics,
        }
    return table


def per_seed(table: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    print("| method | seed | success | target cost | CV regret | CV regret, it. 1-100 | W2 at end | in target | froze |")
    print("|---|---|---|---|---|---|---|---|---|")
    for key, label in METHODS.items():
        runs = table.get(key, {})
        for seed in seeds:
            if seed in runs:
                r = runs[seed]
                print(f"| {label} | {seed} | {r['success']:.2f} | {r['cost']:.2f} | {r['regret']:.0f} | {r['early']:.0f} "
                      f"| {r['w2']:.1f} | {r['in_target']:.2f} | {'yes' if r['froze'] else 'no'} |")
        if runs:
            done = sorted(runs)
            solved = sum(runs[s]["cost"] == 0 and runs[s]["success"] >= 0.95 for s in done)
            early = np.median([runs[s]["early"] for s in done])
            print(f"| **{label}** | {len(done)} seeds | | | median {np.median([runs[s]['regret'] for s in done]):.0f} "
                  f"| median {early:.0f} | | | froze {sum(runs[s]['froze'] for s in done)} of {len(done)}; "
                  f"solved at zero cost {solved} of {len(done)} |")


def reference_solver(table: dict[str, dict[int, dict]]) -> None:
    print("\nscg_reference's solve (metrics rows are per iteration: each shows that iteration's last update)")
    for seed, run in sorted(table.get("SCG-Reference", {}).items()):
        rows = run["rows"][run["rows"]["curriculum_move_movable"] > 0]
        last = run["rows"].iloc[-1]
        capped, solves = float(last["curriculum_solver_capped_updates"]), float(last["curriculum_solver_updates"])

        def spread(column: str) -> str:
            values = rows[column].to_numpy(dtype=float)
            return f"{np.median(values):.0f} [{values.min():.0f}, {values.max():.0f}]"
        print(f"- seed {seed}: iteration cap in {capped:.0f} of {solves:.0f} solves; per update, movable "
              f"{spread('curriculum_move_movable')}, return breaks {spread('curriculum_move_return_violations')}, "
              f"cost breaks {spread('curriculum_move_cost_violations')} (median [min, max]); largest breaks "
              f"{rows['curriculum_move_max_return_violation'].max():.2f} in return, "
              f"{rows['curriculum_move_max_cost_violation'].max():.2f} in cost")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9,10")
    seeds = [int(s) for s in parser.parse_args().seeds.split(",")]
    table = load(seeds)
    per_seed(table, seeds)
    reference_solver(table)


if __name__ == "__main__":
    main()
