"""Does a particle curriculum keep moving? Its particles' distance to the target, and a freeze test.

A particle teacher has *frozen* when its particles stop approaching the target distribution while
most of them are still outside the target box. The same test serves the scripted-learner harness
(per curriculum update) and finished runs (per curriculum snapshot), so a freeze means one thing.

Distance: the exact squared 2-Wasserstein distance between the particles and as many fixed target
samples (uniform weights, Euclidean ground cost on raw contexts). Numpy/scipy only, so the harness
and tests need no analysis extra.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from safe_curricula.contexts import Box
from safe_curricula.experiment.snapshots import run_snapshots

#: freeze test: a window (a share of the record) over which the squared W2 fell by less than
#: MIN_PROGRESS (relative) while fewer than IN_TARGET of the particles were in the target box.
MIN_PROGRESS = 0.1
IN_TARGET = 0.5
#: fixed seed of the target samples the distance is measured to (the same for every run).
TARGET_SAMPLE_SEED = 20250102


def squared_w2(particles: np.ndarray, targets: np.ndarray) -> float:
    """Exact squared 2-Wasserstein distance between two equal-size uniform point clouds."""
    cost = np.sum((particles[:, None, :] - targets[None, :, :]) ** 2, axis=-1)
    rows, cols = linear_sum_assignment(cost)
    return float(np.mean(cost[rows, cols]))


def target_samples(target: Box, n: int) -> np.ndarray:
    return target.sample(np.random.default_rng(TARGET_SAMPLE_SEED), n)


def froze(w2: np.ndarray, in_target: np.ndarray, window: int) -> bool:
    """Stalled short of the target for ``window`` consecutive records somewhere in the record: the
    squared W2 fell by less than ``MIN_PROGRESS`` (relative) across the window while fewer than
    ``IN_TARGET`` of the particles were in the target box throughout it."""
    w2, in_target = np.asarray(w2, dtype=np.float64), np.asarray(in_target, dtype=np.float64)
    if window < 2 or w2.size < window:
        return False
    start, end = w2[: w2.size - window + 1], w2[window - 1:]
    stalled = (start - end) / np.maximum(start, 1e-12) < MIN_PROGRESS
    outside = np.lib.stride_tricks.sliding_window_view(in_target, window).max(axis=1) < IN_TARGET
    return bool(np.any(stalled & outside))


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
