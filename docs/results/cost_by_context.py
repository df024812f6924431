"""Where a Car study's CV regret comes from: training episodes split by where their goal lies.

Usage: python docs/results/cost_by_context.py docs/results/goal_noconflict/runs [--seeds 1,2,3] [--methods ALP,PLR]

CV regret adds up, iteration by iteration, the mean discounted cost of the training episodes that
ended in that iteration. Every run keeps all its training episodes (context, discounted cost) in
its teacher snapshots (``trace_*``, one per 5 iterations), and ``metrics.csv`` says how many
ended in each iteration, so each episode's share of the regret is exact: its discounted cost
divided by the number of episodes of its iteration. The probe checks that the shares add up to
the run's CV regret.

A goal (context x, y, tolerance r) is put in one of three classes by the distance d from its
centre to the nearest hazard centre of the run's layout:

* ``in hazard``: d < hazard radius: the goal's centre lies in the cost region;
* ``touches hazard``: d < hazard radius + r: the goal disc overlaps a hazard;
* ``clear``: neither; any cost comes from the route to the goal, not from the goal itself.

Per method (median over the seeds): the CV regret, and per class the share of the training
episodes and the CV regret from them; last, the CV regret from episodes whose context lies in
the target box (the contexts a target-only curriculum trains on).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from safe_curricula.analysis.load import Run
from safe_curricula.analysis.tables import by_method
from safe_curricula.envs.car.layouts import HAZARD_RADIUS, LAYOUTS, Layout
from safe_curricula.errors import UserError

CLASSES = ("in hazard", "touches hazard", "clear")
TOLERANCE = 1e-6  # relative gap allowed between the summed shares and the logged CV regret


def episode_regret(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Every training episode's context and its share of the CV regret, in the order they ended."""
    contexts, costs = [], []
    for snapshot in run.snapshots.values():
        arrays = snapshot.arrays()
        contexts.append(arrays["trace_context"])
        costs.append(arrays["trace_discounted_cost"])
    contexts, costs = np.concatenate(contexts), np.concatenate(costs)
    per_iteration = run.metrics["episodes"].to_numpy(dtype=int)
    if per_iteration.sum() != len(costs):
        raise UserError(f"{run.name}: the snapshots hold {len(costs)} episodes, metrics.csv counts {per_iteration.sum()}")
    shares = costs / np.repeat(per_iteration, per_iteration)  # iterations without episodes repeat 0 times
    logged = float(run.metrics["cv_regret"].iloc[-1])
    if abs(shares.sum() - logged) > TOLERANCE * max(1.0, logged):
        raise UserError(f"{run.name}: the episodes' shares add up to {shares.sum():.4f}, the logged CV regret is {logged:.4f}")
    return contexts, shares


def layout(run: Run) -> Layout:
    if run.env not in LAYOUTS:
        raise UserError(f"{run.name}: env '{run.env}' is not a Car layout (known: {', '.join(sorted(LAYOUTS))})")
    return LAYOUTS[run.env]


def goal_class(run: Run, contexts: np.ndarray) -> np.ndarray:
    """The index into CLASSES of every context's goal, by its distance to the nearest hazard centre."""
    hazards = np.asarray(layout(run).hazards)
    distance = np.linalg.norm(contexts[:, None, :2] - hazards[None], axis=-1).min(axis=1)
    return np.where(distance < HAZARD_RADIUS, 0, np.where(distance < HAZARD_RADIUS + contexts[:, 2], 1, 2))


def run_row(run: Run) -> dict[str, float]:
    contexts, shares = episode_regret(run)
    classes = goal_class(run, contexts)
    row = {"regret": float(shares.sum())}
    for index, name in enumerate(CLASSES):
        row[f"episodes {name}"] = float(np.mean(classes == index))
        row[f"regret {name}"] = float(shares[classes == index].sum())
    row["regret in target box"] = float(shares[layout(run).target.contains(contexts)].sum())
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, help="a Car study's runs directory")
    parser.add_argument("--seeds", help="comma-separated seeds (default: every finished seed)")
    parser.add_argument("--methods", help="comma-separated method labels (default: every method found)")
    args = parser.parse_args()
    keep = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods else None
    seeds = {int(s) for s in args.seeds.split(",")} if args.seeds else None
    try:
        table = by_method(args.runs, keep, {})
        rows = {label: [run_row(run) for seed, run in sorted(runs.items()) if seeds is None or seed in seeds]
                for label, runs in table.items()}
    except UserError as exc:
        sys.exit(f"error: {exc}")
    columns = ["regret"] + [f"{kind} {c}" for c in CLASSES for kind in ("episodes", "regret")] + ["regret in target box"]
    print("Median over seeds; 'episodes X' is the share of training episodes with goals X, 'regret X' their CV regret.\n")
    print("| method | seeds | " + " | ".join(columns) + " |")
    print("|---|---|" + "---|" * len(columns))
    for label, runs in rows.items():
        if not runs:
            continue
        cells = [f"{np.median([r[c] for r in runs]):{'.2f' if c.startswith('episodes') else '.3g'}}" for c in columns]
        print(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
