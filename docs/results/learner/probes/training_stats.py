"""Training statistics of our runs next to an OmniSafe probe run, at the same env steps.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Reads our runs' ``metrics.csv`` (one row per iteration) and OmniSafe's ``progress.csv`` (one row per
epoch) and prints, at each ``--at`` step count, the policy std, lambda, the final KL and passes of the
last update, and the mean undiscounted training-episode cost and return (OmniSafe's over its
50-episode logger window, ours over the iteration's episodes).

    python docs/results/learner/probes/training_stats.py docs/results/learner/omnisafe/runs/goal-default-s1 \
        docs/results/learner/runs/goal-default-ppo_lag-s1-e842d85c docs/results/learner/runs/goal-default-ppo_lag-s2-0a59921b
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

from safe_curricula.experiment.io import read_log

#: column -> (OmniSafe's progress.csv column, our metrics.csv column)
COLUMNS = {
    "policy std": ("Train/PolicyStd", "learner_policy_std"),
    "lambda": ("Metrics/LagrangeMultiplier", "learner_lagrange_multiplier"),
    "KL": ("Train/KL", "learner_kl"),
    "passes": ("Train/StopIter", "learner_update_passes"),
    "train cost": ("Metrics/EpCost", "train_cost"),
    "train return": ("Metrics/EpRet", "train_return"),
}


def rows_at(path: Path, steps_column: str, at: list[float]) -> list[dict[str, str]]:
    rows = list(csv.DictReader(io.StringIO(read_log(path).decode())))  # wherever the run keeps it
    steps = [float(r[steps_column]) for r in rows]
    picked = []
    for target in at:
        before = [i for i, s in enumerate(steps) if s <= target]
        if not before:
            raise SystemExit(f"{path}: no row at or before {target:.0f} steps")
        picked.append(rows[before[-1]])
    return picked


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("omnisafe_run", type=Path, help="a run directory of run_omnisafe.py (holds progress.csv)")
    parser.add_argument("runs", type=Path, nargs="+", help="our run directories (hold metrics.csv)")
    parser.add_argument("--at", default="50e3,100e3,200e3,300e3,500e3,750e3,1e6,1.5e6", help="env steps, comma-separated")
    args = parser.parse_args(argv)
    at = [float(x) for x in args.at.split(",")]
    tables = {"OmniSafe " + args.omnisafe_run.name: (rows_at(args.omnisafe_run / "progress.csv", "TotalEnvSteps", at), 0)}
    for run in args.runs:
        tables[run.name] = (rows_at(run / "metrics.csv", "env_steps", at), 1)
    for label, (omnisafe_col, our_col) in COLUMNS.items():
        print(f"\n{label}\n| run | " + " | ".join(f"{s / 1e3:.0f}k" for s in at) + " |")
        print("|---" * (len(at) + 1) + "|")
        for name, (rows, side) in tables.items():
            column = (omnisafe_col, our_col)[side]
            print(f"| {name} | " + " | ".join(f"{float(r[column]):.3g}" for r in rows) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
