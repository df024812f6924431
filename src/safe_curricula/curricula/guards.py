"""Guards of the particle curricula against two ways of stopping short (issue 25, causes 1 and 2).

Both are off by default (every preset that does not set them is unchanged bit for bit):

* **Robust GP targets** (``gp_robust_scale`` s > 0). A few episodes parked in a hazard (teacher
  costs in the hundreds where most cost 0-30, or penalised returns down to -977) drive the GP
  hyper-parameters into a flat fit (the tail's mean everywhere) or a spike fit (a lengthscale far
  below the context range, the prior mean between the data): signals that large are far outside
  the range the hyper-parameters start from and can follow in a few Adam steps per update. The
  GPs are therefore fitted on ``t(x) = thr + sign(x - thr) s log1p(|x - thr| / s)``: monotone,
  the identity to first order within about s of the threshold ``thr``, logarithmic beyond. It
  maps ``thr`` to itself, so every episode stays on its side of the threshold and every threshold
  test on the estimate keeps its meaning; the GPs' zero prior stays on the side of the threshold
  that 0 is on (an unexplored context still counts as failed and safe). With s = 0.25 and a
  threshold of 1, costs of 0, 5, 30 and 1000 count as 0.6, 1.7, 2.2 and 3.1. :func:`expand` is
  the inverse, for reporting estimates in signal units.
* **Retreat when no particle may move** (``stuck_patience`` K > 0). When no particle meets the
  thresholds, the interpolation has nothing to move and resets land on buffer contexts that are
  just as unsatisfied, so the particles stay where they are for good. An update is *stuck* when
  no particle may move, the success buffer is empty, or (in the final phase) no episode of the
  batch met the thresholds: successes the learner no longer repeats can keep a few particles
  movable where every episode fails. Particles in the target box have arrived; they neither count
  nor move. After K stuck updates in a row, :func:`retreat` places the particles on contexts the
  GPs accept, chosen among the noisy sources, the success and fail buffers and samples of the
  initial particle box (a retreat toward the easy contexts), by an optimal assignment that moves
  them as little as possible. If the GPs accept none of these, the particles go to the
  candidates with the best margin: the teacher then gathers data where the learner is closest to
  the thresholds, and the easy contexts are among the candidates, so the retreat never pushes
  further into unsafe ones. In the final phase the success buffer restarts from its placeholder
  and the GPs are refitted without it before they judge the candidates (its successes are ones
  the learner no longer repeats, and would make the contexts around them look acceptable).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from safe_curricula.curricula.gp import squared_distances


def compress(values: np.ndarray, threshold: float, scale: float) -> np.ndarray:
    """``t(x)`` of the module docstring; ``scale`` 0 returns ``values`` itself (no transform)."""
    if scale == 0.0:
        return values
    offset = values - threshold
    return threshold + np.sign(offset) * scale * np.log1p(np.abs(offset) / scale)


def expand(values: np.ndarray, threshold: float, scale: float) -> np.ndarray:
    """Inverse of :func:`compress`: an estimate of the compressed signal back in signal units."""
    if scale == 0.0:
        return values
    offset = values - threshold
    return threshold + np.sign(offset) * scale * np.expm1(np.abs(offset) / scale)


def retreat(particles: np.ndarray, candidates: np.ndarray, margins: np.ndarray) -> np.ndarray:
    """New particle positions among ``candidates``: the accepted ones, else the best-margin ones.

    ``margins`` are the estimates' margins at the candidates (``> 0``: every threshold is met
    strictly, so the particles are movable at the next update). The pool is the accepted
    candidates, or if there are none the ``len(particles)`` candidates of highest margin. Each
    particle goes to its partner in the minimum-total-squared-distance assignment to the pool, a
    pool point serving several particles only when the pool is smaller than the particle set.
    Deterministic: ties fall to the lower index.
    """
    n = particles.shape[0]
    accepted = np.flatnonzero(margins > 0.0)
    pool = accepted if accepted.size else np.argsort(-margins, kind="stable")[:n]
    reuse = -(-n // pool.size)  # ceil(n / pool size)
    cost = np.tile(squared_distances(particles, candidates[pool]), (1, reuse))
    _, columns = linear_sum_assignment(cost)
    return candidates[pool[columns % pool.size]].copy()
