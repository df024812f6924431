"""Resets: where particles go that the estimates do not accept, or that no longer move at all.

**Reset onto the sources** (spec §2.8). Every update, the particles where the estimates break a
threshold jump to their OT partners among the noisy sources (:func:`reset_onto_sources`); the
others stay for the interpolation to move.

**Retreat when no particle may move** (``stuck_patience`` K > 0; issue 25, cause 1). When no
particle meets the thresholds, the interpolation has nothing to move and resets land on buffer
contexts that are just as unsatisfied, so the particles stay where they are for good. An update is
*stuck* when no particle may move, the success buffer is empty, or (in the final phase) no episode
of the batch met the thresholds: successes the learner no longer repeats can keep a few particles
movable where every episode fails. Particles in the target box have arrived; they neither count
nor move. After K stuck updates in a row, :func:`retreat` places the particles on contexts the GPs
accept, chosen among the noisy sources, the success and fail buffers and samples of the initial
particle box (a retreat toward the easy contexts), by an optimal assignment that moves them as
little as possible. If the GPs accept none of these, the particles go to the candidates with the
best margin: the teacher then gathers data where the learner is closest to the thresholds, and the
easy contexts are among the candidates, so the retreat never pushes further into unsafe ones. In
the final phase the success buffer restarts from its placeholder and the GPs are refitted without
it before they judge the candidates (its successes are ones the learner no longer repeats, and
would make the contexts around them look acceptable). Off by default (K = 0: never retreat).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from safe_curricula.curricula.gp import squared_distances
from safe_curricula.curricula.ot import ot_displacement


def reset_onto_sources(
    particles: np.ndarray, sources: np.ndarray, unsatisfied: np.ndarray, sinkhorn_reg: float
) -> np.ndarray:
    """The particles with the ``unsatisfied`` ones moved onto their OT partners among ``sources``.

    The partners come from one OT plan between the whole particle set (satisfied ones included)
    and the sources, not from each particle's nearest source, so resets spread over the sources.
    """
    reset = particles.copy()
    if unsatisfied.any():
        shift = ot_displacement(particles, sources, sinkhorn_reg)
        reset[unsatisfied] += shift[unsatisfied]
    return reset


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
