"""The learner study's tables with OmniSafe's own PPOLag beside ours (``--omnisafe``).

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (the tables
of the learner conditions are ``safe-curricula conditions``), so it may break when internals move.

    python docs/results/learner/ablation.py docs/results/goal/runs docs/results/learner/runs \
        --env goal --curriculum default --figure docs/results/learner/goal-ablation.png \
        --omnisafe docs/results/learner/omnisafe/runs/*

``--omnisafe`` adds finished runs of the OmniSafe probe (``omnisafe/run_omnisafe.py``) as the
condition "OmniSafe PPOLag, 1 env". The probe logs training episodes per evaluation window (25
epochs, 125k steps), not per iteration, so its CV regret is the window means of the discounted
training cost times the 10k-step iterations in each window: the same total when episodes are
spread evenly over a window.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from safe_curricula.analysis.conditions import Finished, curve_of, figure, finished_runs, stochastic_rows, tables

OMNISAFE = "OmniSafe PPOLag, 1 env"
ITERATION_STEPS = 10_000  # env steps of one iteration of our loop on Goal (CV regret sums over them)


def omnisafe_runs(run_dirs: list[Path]) -> list[Finished]:
    """Finished OmniSafe probe runs (those with a ``summary.json``), regret as the module docstring says."""
    runs = []
    for run_dir in sorted(run_dirs):
        if not (run_dir / "summary.json").exists():
            continue
        summary = json.loads((run_dir / "summary.json").read_text())
        rows = stochastic_rows(run_dir)
        steps = np.array([float(row["env_steps"]) for row in rows])
        window_cost = np.array([float(row["train_discounted_cost"] or "nan") for row in rows])
        regret = float(np.nansum(window_cost[1:] * np.diff(steps) / ITERATION_STEPS))
        runs.append(Finished(OMNISAFE, int(summary["seed"]), summary["final_success"], summary["final_cost"],
                             regret, summary["wall_time_s"], curve_of(rows)))
    return runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("roots", type=Path, nargs="+", help="runs directories")
    parser.add_argument("--env", default="goal")
    parser.add_argument("--curriculum", default="default")
    parser.add_argument("--figure", type=Path, help="where to write the learning curves (PNG)")
    parser.add_argument("--omnisafe", type=Path, nargs="*", default=[], help="OmniSafe probe run directories")
    args = parser.parse_args()
    runs = finished_runs(args.roots, args.env, args.curriculum) + omnisafe_runs(args.omnisafe)
    if not runs:
        raise SystemExit(f"no finished {args.env} / {args.curriculum} run under {', '.join(map(str, args.roots))}")
    print(tables(runs))
    if args.figure:
        figure(runs, args.figure)
        print(f"\nlearning curves: {args.figure}")


if __name__ == "__main__":
    main()
