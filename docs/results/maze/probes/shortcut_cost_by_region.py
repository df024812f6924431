"""When does a run's learner stop taking the lava shortcut to the top-left targets? (finding 2)

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move. The runs behind its finding (learner revision 0) left
the tree; commit ``8a650f21`` holds them (run it in a worktree of that commit).

Usage: python docs/results/maze/probes/shortcut_cost_by_region.py [CURRICULUM]   (default: scg)

Reads only committed data: the training episodes stored in each curriculum snapshot
(``trace_context``, ``trace_cost``) and ``metrics.csv``. For every seed and snapshot iteration it
prints the share of training episodes that incurred cost, left of g_x = -3 (where the shortcut
through the lava corridor is the short way to the goal) / right of it, then the share of particles
on the left, the multiplier, and how the run's CV regret splits over iteration windows.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pandas as pd

from safe_curricula.experiment.io import read_log
from safe_curricula.experiment.snapshots import run_snapshots

RUNS = Path(__file__).resolve().parents[1] / "runs"
LEFT = -3.0
ITERATIONS = (50, 100, 125, 150, 175, 200, 250, 300, 350, 400, 500)
WINDOWS = ((1, 100), (101, 300), (301, 500))


def cost_shares(run_dir: Path, iteration: int) -> tuple[float, float, float]:
    snapshot = run_snapshots(run_dir)[iteration].arrays()
    left = snapshot["trace_context"][:, 0] < LEFT
    costly = snapshot["trace_cost"] > 0
    particles_left = float((snapshot["curriculum_particles"][:, 0] < LEFT).mean())
    return float(costly[left].mean()), float(costly[~left].mean()), particles_left


def main() -> None:
    curriculum = sys.argv[1] if len(sys.argv) > 1 else "scg"
    finished = [path.parent for path in RUNS.glob(f"maze-{curriculum}-ppo_lag-s*/summary.json")]
    print("iteration: costly share of training episodes left/right of g_x = -3 [particle share left] multiplier")
    for run_dir in sorted(finished, key=lambda d: json.loads((d / "summary.json").read_text())["seed"]):
        metrics = pd.read_csv(io.BytesIO(read_log(run_dir / "metrics.csv"))).set_index("iteration")  # wherever the run keeps it
        cells = []
        for iteration in ITERATIONS:
            left, right, particles = cost_shares(run_dir, iteration)
            cells.append(f"{iteration}: {left:.2f}/{right:.2f} [{particles:.2f}] {metrics.learner_lagrange_multiplier[iteration]:.1f}")
        regret = metrics.cv_regret  # cumulative over training
        split = ", ".join(f"{lo}-{hi}: {regret[hi] - regret.get(lo - 1, 0.0):.0f}" for lo, hi in WINDOWS)
        print(f"{run_dir.name}\n  " + "\n  ".join(cells) + f"\n  CV regret by iterations {split}; total {regret.iloc[-1]:.0f}")


if __name__ == "__main__":
    main()
