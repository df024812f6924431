"""The SCG-freeze tables of the study README, recomputed from the committed run data.

Usage: python docs/results/maze/scg_progress_numbers.py [--seeds 1,...,10]

Per seed and method: final success and target cost (stochastic evaluation on the 20 targets),
total CV regret, CV regret over iterations 1-100, and whether the particles froze
(``safe_curricula.analysis.progress``: during some 200 consecutive iterations, 40 % of the run,
their squared W2 to the target fell by less than 10 % while fewer than half of them were in the
target box). Runs of ``scg`` made before curriculum revisions existed (revision 0) are
``scg_exact``: that preset reproduces them bit for bit. For ``scg_reference`` also the share of
solves stopped by the iteration cap and the GP-mean threshold breaks of the moved particles.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import yaml

from safe_curricula.analysis.progress import run_progress
from safe_curricula.envs.registry import curriculum_task

RUNS = Path(__file__).resolve().parent / "runs"
EARLY = 100
#: method key -> label; a key is ``curriculum`` or ``curriculum@rN`` for revision N > 0.
METHODS = {
    "scg_exact": "scg_exact (pre-revision scg)",
    "scg_reference": "scg_reference",
    "scg@r1": "scg (revision 1: detours and slack)",
    "scg_detour": "scg_detour (= scg revision 1 on the maze)",
    "scg_slack": "scg_slack",
    "scg_ucb": "scg_ucb",
    "scg_axes": "scg_axes (detours, no slack)",
    "scg_gated": "scg_gated (detours, slack only while stalled)",
    "naive_safe_currot_exact": "naive_safe_currot_exact (pre-revision)",
    "naive_safe_currot@r1": "naive_safe_currot (revision 1: detours and slack)",
    "naive_safe_currot_gated": "naive_safe_currot_gated (detours, slack only while stalled)",
}
#: committed runs whose curriculum was revised later: revision-0 runs are the "_exact" preset.
PRE_REVISION = {"scg": "scg_exact", "naive_safe_currot": "naive_safe_currot_exact"}


def method_key(config: dict) -> str:
    name, revision = config["curriculum"], int(config.get("curriculum_revision", 0))
    if revision:
        return f"{name}@r{revision}"
    return PRE_REVISION.get(name, name)


def load(seeds: list[int]) -> dict[str, dict[int, dict]]:
    target = curriculum_task("maze").target
    table: dict[str, dict[int, dict]] = {}
    for summary_path in sorted(RUNS.glob("*/summary.json")):
        run = summary_path.parent
        config = yaml.safe_load((run / "config.yaml").read_text())
        key = method_key(config)
        if key not in METHODS or config["seed"] not in seeds:
            continue
        summary = json.loads(summary_path.read_text())
        with (run / "metrics.csv").open() as handle:
            rows = list(csv.DictReader(handle))
        progress = run_progress(run, target)
        table.setdefault(key, {})[config["seed"]] = {
            "success": summary["final_success"], "cost": summary["final_cost"], "regret": summary["cv_regret"],
            "early": float(rows[EARLY - 1]["cv_regret"]), "froze": progress.froze(),
            "w2": progress.w2[-1], "in_target": progress.in_target[-1], "rows": rows,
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
    for seed, run in sorted(table.get("scg_reference", {}).items()):
        rows = [r for r in run["rows"] if float(r["curriculum_move_movable"]) > 0]
        capped, solves = float(run["rows"][-1]["curriculum_solver_capped_updates"]), float(run["rows"][-1]["curriculum_solver_updates"])
        def spread(column: str) -> str:
            values = np.array([float(r[column]) for r in rows])
            return f"{np.median(values):.0f} [{values.min():.0f}, {values.max():.0f}]"
        print(f"- seed {seed}: iteration cap in {capped:.0f} of {solves:.0f} solves; per update, movable "
              f"{spread('curriculum_move_movable')}, return breaks {spread('curriculum_move_return_violations')}, "
              f"cost breaks {spread('curriculum_move_cost_violations')} (median [min, max]); largest breaks "
              f"{max(float(r['curriculum_move_max_return_violation']) for r in rows):.2f} in return, "
              f"{max(float(r['curriculum_move_max_cost_violation']) for r in rows):.2f} in cost")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9,10")
    seeds = [int(s) for s in parser.parse_args().seeds.split(",")]
    table = load(seeds)
    per_seed(table, seeds)
    reference_solver(table)


if __name__ == "__main__":
    main()
