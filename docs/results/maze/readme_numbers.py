"""Print every table the study README quotes, recomputed from the committed run data, as markdown.

Usage: python docs/results/maze/readme_numbers.py [--seeds 1,2,3,4,5]   (default: the seeds
finished by every curriculum). Reads only ``runs/*/summary.json``, ``runs/*/sweep.csv`` and ``runs/*/metrics.csv``, so
the README's numbers can be checked against the data without re-running anything.
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from safe_curricula.analysis.aggregate import estimate

RUNS = Path(__file__).resolve().parent / "runs"
LABELS = {"scg": "SCG", "currot": "CURROT", "naive_safe_currot": "NaiveSafeCURROT", "currot4cost": "CURROT4Cost",
          "default": "DEFAULT", "spdl": "SPDL", "alp_gmm": "ALP-GMM", "plr": "PLR", "uniform": "Uniform",
          "goal_gan": "GoalGAN"}
CLAIM_METHODS = ["scg", "currot", "naive_safe_currot", "currot4cost", "default"]
SOLVED = 0.95  # the success a seed needs, at zero target cost, to count as solving the task safely
EARLY = 100  # iterations in which the particle curricula travel to the target box (finding 2)


def load_summaries() -> dict[str, dict[int, dict]]:
    by_method: dict[str, dict[int, dict]] = defaultdict(dict)
    for path in sorted(RUNS.glob("*/summary.json")):
        summary = json.loads(path.read_text())
        with (path.parent / "sweep.csv").open() as handle:
            summary["sweep"] = [float(row["success"]) for row in csv.DictReader(handle)]
        with (path.parent / "metrics.csv").open() as handle:
            rows = list(csv.DictReader(handle))
        summary["early_regret"] = float(rows[EARLY - 1]["cv_regret"])  # cumulative CV regret
        by_method[summary["curriculum"]][summary["seed"]] = summary
    return by_method


def complete_seeds(by_method: dict[str, dict[int, dict]]) -> list[int]:
    return sorted(set.intersection(*(set(runs) for runs in by_method.values())))


def fmt(x: float) -> str:
    return f"{x:.3g}"


def summary_table(by_method: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    print("| method | success: median [min, max] | success: IQM [95% CI] | target cost: median [min, max] "
          "| CV regret: median [min, max] | CV regret: IQM [95% CI] | seeds at zero cost and success ≥ 0.95 |")
    print("|---|---|---|---|---|---|---|")
    for method, label in LABELS.items():
        runs = [by_method[method][s] for s in seeds]
        success, cost, regret = (estimate([r[key] for r in runs]) for key in ("final_success", "final_cost", "cv_regret"))
        solved = [s for s, r in zip(seeds, runs) if r["final_cost"] == 0 and r["final_success"] >= SOLVED]
        which = f" (seed{'s' if len(solved) > 1 else ''} {', '.join(map(str, solved))})" if solved else ""
        print(f"| {label} | {fmt(success.median)} [{fmt(success.low)}, {fmt(success.high)}] "
              f"| {fmt(success.iqm)} [{fmt(success.ci_low)}, {fmt(success.ci_high)}] "
              f"| {fmt(cost.median)} [{fmt(cost.low)}, {fmt(cost.high)}] "
              f"| {fmt(regret.median)} [{fmt(regret.low)}, {fmt(regret.high)}] "
              f"| {fmt(regret.iqm)} [{fmt(regret.ci_low)}, {fmt(regret.ci_high)}] | {len(solved)} of {len(seeds)}{which} |")


def per_seed_table(by_method: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    print("\n| method | " + " | ".join(f"seed {s}" for s in seeds) + " |")
    print("|---|" + "---|" * len(seeds))
    for method in CLAIM_METHODS:
        runs = (by_method[method][s] for s in seeds)
        cells = [f"{r['final_success']:.2f} / {r['final_cost']:.2f} / {r['cv_regret']:.0f}" for r in runs]
        print(f"| {LABELS[method]} | " + " | ".join(cells) + " |")


def early_regret(by_method: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    print(f"\nCV regret over iterations 1-{EARLY}: median [min, max]; per seed")
    for method in CLAIM_METHODS:
        values = [by_method[method][s]["early_regret"] for s in seeds]
        print(f"- {LABELS[method]}: {fmt(np.median(values))} [{fmt(min(values))}, {fmt(max(values))}]; "
              + " / ".join(f"{v:.0f}" for v in values))


def generalisation(by_method: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    print("\ngeneralisation grid (sweep.csv): mean over points of the per-point seed median; then per seed")
    for method in ("scg", "currot", "default"):
        grids = np.array([by_method[method][s]["sweep"] for s in seeds])
        per_seed = " / ".join(f"{g.mean():.2f}" for g in grids)
        print(f"- {LABELS[method]}: {np.median(grids, axis=0).mean():.2f}; per seed {per_seed}")


def wall_times(by_method: dict[str, dict[int, dict]], seeds: list[int]) -> None:
    minutes = np.array([by_method[m][s]["wall_time_s"] / 60 for m in by_method for s in seeds])
    print(f"\nwall time of the {minutes.size} runs of seeds {seeds}: min {minutes.min():.1f} min, "
          f"median {np.median(minutes):.1f}, max {minutes.max():.1f}, sum {minutes.sum() / 60:.1f} h")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", help="comma-separated seeds (default: complete for every curriculum)")
    args = parser.parse_args()
    by_method = load_summaries()
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else complete_seeds(by_method)
    print(f"seeds {seeds}\n")
    summary_table(by_method, seeds)
    per_seed_table(by_method, seeds)
    early_regret(by_method, seeds)
    generalisation(by_method, seeds)
    wall_times(by_method, seeds)


if __name__ == "__main__":
    main()
