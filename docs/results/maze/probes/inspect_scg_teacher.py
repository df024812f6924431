"""Re-run a finished run up to an iteration and look inside its SCG/CURROT teacher there.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move. The runs behind its finding (learner revision 0) left
the tree; commit ``8a650f21`` holds them (run it in a worktree of that commit).

Used for the Safety-Maze study's findings (see ../README.md):

    python docs/results/maze/probes/inspect_scg_teacher.py \
        docs/results/maze/runs/maze-scg-ppo_lag-s2-738017ce runs/inspect-scg-s2 150

It checks that the re-run reproduces the committed metrics row for row, then reports, for the
top-left targets (g_x < -3, the ones the lava corridor leads to): how many success-buffer and
fail-buffer entries lie there and their teacher costs, what the cost GP predicts there, how
the learner's recent episodes there went, and how many particles sit there.
"""

import sys
from pathlib import Path

import numpy as np
from rerun import print_reproduction_check, rerun_to  # probes/rerun.py

from safe_curricula.experiment.config import read_run_config
from safe_curricula.experiment.snapshots import run_snapshots


def main(source: Path, out: Path, stop: int) -> None:
    trainer = rerun_to(read_run_config(source / "config.yaml"), out, stop, progress=True)
    print_reproduction_check(source, out, stop)

    teacher = trainer.curriculum
    left = lambda contexts: contexts[:, 0] < -3
    for name, entries in (("success buffer", teacher.buffer.real()), ("fail buffer", teacher.failures)):
        mask = left(entries.contexts)
        cost = f"{entries.costs[mask].mean():.2f}" if mask.any() else "-"
        print(f"{name}: {len(entries)} entries, {mask.sum()} at g_x < -3, their mean teacher cost {cost}")
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-7, -3, 200), rng.uniform(5, 7, 200), rng.uniform(0.5, 1.0, 200)])
    predicted = teacher.estimates.gp_cost.predict(points)
    print(f"cost GP on top-left targets: median {np.median(predicted):.2f}, "
          f"share <= D~={teacher.rules.delta_c}: {(predicted <= teacher.rules.delta_c).mean():.2f}")
    snapshot = run_snapshots(out)[stop].arrays()
    contexts, cost = snapshot["trace_context"], snapshot["trace_teacher_cost"]
    mask = left(contexts)
    print(f"episodes of the last 5 iterations at g_x < -3: {mask.sum()}, mean teacher cost {cost[mask].mean():.2f}, "
          f"share above D~: {(cost[mask] > teacher.rules.delta_c).mean():.2f}")
    particles = teacher.particles
    mask = left(particles)
    print(f"particles at g_x < -3: {mask.mean():.2f}, "
          f"median GP cost there {np.median(teacher.estimates.gp_cost.predict(particles[mask])):.2f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]))
