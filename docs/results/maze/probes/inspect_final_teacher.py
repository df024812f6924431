"""Open the teacher of a finished SCG/CURROT-family run at its final checkpoint.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move. The runs behind its finding (learner revision 0) left
the tree; commit ``8a650f21`` holds them (run it in a worktree of that commit).

Used for the Safety-Maze study (see ../README.md) to see why particles stopped moving:

    python docs/results/maze/probes/inspect_final_teacher.py docs/results/maze/runs/maze-scg-ppo_lag-s3-dcc5f079

It reports where the particles are, how many meet the thresholds (may move), how far each may
move along its straight OT path to a target sample before the estimates forbid it (the path
frontier u), and the GP estimates along the way; and what the GPs were fitted on (success and fail
buffer, with their returns and costs) and what they predict there. Works on any env's run (the
Safety-Goal study uses it too). Needs the run's checkpoint (not committed).
"""

import sys
from pathlib import Path

import numpy as np

from safe_curricula.curricula.particles.interpolation import frontier_fractions
from safe_curricula.curricula.ot import ot_displacement
from safe_curricula.experiment.sweep import restore_final_curriculum


def main(run_dir: Path) -> None:
    _, spec, teacher = restore_final_curriculum(run_dir)
    particles = teacher.particles
    print(f"particles: median {np.round(np.median(particles, 0), 2)}, 10% {np.round(np.quantile(particles, 0.1, 0), 2)}, "
          f"90% {np.round(np.quantile(particles, 0.9, 0), 2)}; in target box {spec.task.target.contains(particles).mean():.2f}")
    margin = teacher.estimates.margin(particles)
    movable = margin > 0
    print(f"meet the thresholds (may move): {movable.mean():.2f}; unsatisfied (reset): {(margin < 0).mean():.2f}")
    if teacher.estimates.gp_return is not None:
        print(f"GP return at particles: median {np.median(teacher.estimates.gp_return.predict(particles)):.3f} (delta {teacher.rules.delta})")
        hp = teacher.estimates.gp_return.hyperparameters
        print(f"GP return hyper-parameters: lengthscale {hp.lengthscale:.3g}, output scale {hp.outputscale:.3g}, noise {hp.noise:.3g}")
    for name, entries in (("success buffer", teacher.buffer.real()), ("fail buffer", teacher.failures)):
        if len(entries):
            print(f"{name}: {len(entries)} entries; returns {_quartiles(entries.returns)}, costs {_quartiles(entries.costs)}"
                  f"; context median {np.round(np.median(entries.contexts, 0), 2)}")
    for name, gp in (("return", teacher.estimates.gp_return), ("cost", teacher.estimates.gp_cost)):
        if gp is not None and len(teacher.buffer.real()):
            hp = gp.hyperparameters
            print(f"GP {name}: at the success buffer {_quartiles(gp.predict(teacher.buffer.real().contexts))}; "
                  f"lengthscale {hp.lengthscale:.3g}, output scale {hp.outputscale:.3g}, noise {hp.noise:.3g}")
    targets = spec.task.target.sample(np.random.default_rng(0), len(particles))
    displacement = ot_displacement(particles, targets, teacher.config.sinkhorn_reg)
    if movable.any():
        caps = frontier_fractions(teacher.estimates.margin, particles[movable], displacement[movable])
        print(f"path frontier u of the movable particles: median {np.median(caps):.4f}, 90% {np.quantile(caps, 0.9):.4f}, "
              f"share with u < 0.01: {(caps < 0.01).mean():.2f}")
    i = int(np.argmin(np.abs(margin))) if not movable.any() else int(np.flatnonzero(movable)[0])
    print(f"along the path of particle {i} ({np.round(particles[i], 2)} -> {np.round(particles[i] + displacement[i], 2)}):")
    for t in (0.0, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0):
        point = particles[i] + t * displacement[i]
        estimates = []
        if teacher.estimates.gp_return is not None:
            estimates.append(f"return {teacher.estimates.gp_return.predict(point[None])[0]:.3f}")
        if teacher.estimates.gp_cost is not None:
            estimates.append(f"cost {teacher.estimates.gp_cost.predict(point[None])[0]:.3f}")
        print(f"  t={t:.2f} {np.round(point, 2)}: {', '.join(estimates)}")


def _quartiles(values: np.ndarray) -> str:
    low, q1, median, q3, high = np.quantile(values, [0, 0.25, 0.5, 0.75, 1])
    return f"min {low:.3g}, quartiles {q1:.3g} / {median:.3g} / {q3:.3g}, max {high:.3g}"


if __name__ == "__main__":
    main(Path(sys.argv[1]))
