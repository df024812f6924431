"""Re-run a finished SCG/CURROT-family run to an iteration and print its return GP's timeline (finding 3).

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move. The runs behind its finding (learner revision 0) left
the tree; commit ``8a650f21`` holds them (run it in a worktree of that commit).

    python docs/results/maze/probes/gp_timeline.py docs/results/maze/runs/maze-scg-ppo_lag-s7-52660b61 /tmp/scg-s7 60 [NUM_ENVS]

Runs committed before the curriculum snapshots carried the GPs' hyper-parameters lack them, so
this re-trains the run from its config (checking that the re-run reproduces the committed
metrics row for row) and reads them from the new snapshots: per snapshot the return GP's
lengthscale, output scale and noise, the particles' spread and share in the target box, and the
training success. With NUM_ENVS the run is re-trained with that many sub-envs instead (the
paper's protocol is 1), which changes its stream of randomness, so it is not compared row by row.
"""

import dataclasses
import sys
from pathlib import Path

import numpy as np
from rerun import metrics_rows, print_reproduction_check, rerun_to  # probes/rerun.py

from safe_curricula.experiment.config import read_run_config
from safe_curricula.experiment.snapshots import run_snapshots


def main(source: Path, out: Path, stop: int, num_envs: int | None) -> None:
    cfg = read_run_config(source / "config.yaml")
    if num_envs is not None:
        cfg = dataclasses.replace(cfg, num_envs=num_envs)
    rerun_to(cfg, out, stop)
    if num_envs is None:
        print_reproduction_check(source, out, stop)
    rerun = metrics_rows(out)
    print("iteration | return GP lengthscale, output scale, noise | particle std (g_x, g_y, tol) | in target | train success")
    for iteration, snapshot in run_snapshots(out).items():
        arrays = snapshot.arrays()
        hp = arrays.get("curriculum_gp_return_hyperparameters", [np.nan] * 3)
        particles = arrays["curriculum_particles"]
        row = rerun[iteration - 1]
        print(f"{iteration:4d} | {hp[0]:8.3g} {hp[1]:8.3g} {hp[2]:8.3g} | {np.round(particles.std(0), 3)} "
              f"| {float(row['curriculum_particles_in_target']):.2f} | {float(row['train_success']):.2f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]) if len(sys.argv) > 4 else None)
