"""How far a particle curriculum's particles are from the target, and the freeze test on that record.

A particle teacher has *frozen* when its particles stop approaching the target distribution while
most of them are still outside the target box. The same test serves the scripted-learner harness
(per curriculum update, :mod:`safe_curricula.experiment.scripted`) and finished runs (per curriculum
snapshot, :mod:`safe_curricula.analysis.progress`), so a freeze means one thing; it lives below both.

Distance: the exact squared 2-Wasserstein distance between the particles and as many fixed target
samples (uniform weights, Euclidean ground cost on raw contexts). Numpy/scipy only.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from safe_curricula.contexts import Box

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
