"""Does a finished run's particle curriculum keep moving? Its particles' distance to the target per
curriculum snapshot, and the freeze test (the measures are :mod:`safe_curricula.curricula.progress`,
shared with the scripted-learner harness; re-exported here).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safe_curricula.contexts import Box
from safe_curricula.curricula.progress import IN_TARGET, froze, squared_w2, target_samples
from safe_curricula.experiment.snapshots import run_snapshots

__all__ = ["IN_TARGET", "ParticleProgress", "froze", "run_progress", "squared_w2", "target_samples"]


@dataclass(frozen=True)
class ParticleProgress:
    """Per curriculum snapshot of a run: iteration, squared W2 to the target, share in the box."""

    iterations: np.ndarray
    w2: np.ndarray
    in_target: np.ndarray

    def froze(self, share: float = 0.4) -> bool:
        """The freeze test with a window of ``share`` of the snapshots (default: 200 of 500 iterations)."""
        return froze(self.w2, self.in_target, max(2, int(round(share * len(self.w2)))))


def run_progress(run_dir: Path, target: Box) -> ParticleProgress | None:
    """Particle progress of a finished run from its curriculum snapshots (None for curricula without particles)."""
    rows = []
    for iteration, snapshot in run_snapshots(run_dir).items():
        arrays = snapshot.arrays()
        if "curriculum_particles" not in arrays:
            return None
        particles = arrays["curriculum_particles"]
        targets = target_samples(target, particles.shape[0])
        rows.append((iteration, squared_w2(particles, targets), float(np.mean(target.contains(particles)))))
    if not rows:
        return None
    iterations, w2, in_target = (np.array(col) for col in zip(*rows))
    return ParticleProgress(iterations.astype(int), w2, in_target)
