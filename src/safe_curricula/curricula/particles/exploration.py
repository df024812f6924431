"""Exploration: the noisy sources around the success buffer, and the gate of the frontier slack.

**Noisy sources** (spec §2.6). Each update draws ``n`` source contexts around success-buffer
entries, the noisier the further an entry misses its threshold (:func:`noise_scales`); unsatisfied
particles are reset onto their OT partners among them (:mod:`.resets`). In the priority phases the
entries come from the buffer's better half, weighted by the phase's own criterion annealed against
the other one (:func:`primary_weight`, :func:`base_probabilities`, paper Eqs. 5-6); in the final
phase each entry once and the rest uniformly. Out-of-bounds draws are redrawn, then clipped
(:func:`perturb`).

**Past the estimated frontier.** ``frontier_slack`` lets a blocked particle step past the first
violation on its path (the interpolation, :mod:`.interpolation`, takes the step); with
``slack_stall_window`` it applies only while the particles have stalled on their way to the target
box (:func:`stall_gated_slack`, on the history of :func:`target_box_distance`).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from safe_curricula.contexts import Box
from safe_curricula.curricula.particles.buffers import Entries, phase_scores
from safe_curricula.curricula.particles.config import Phase, SignalRules

#: redraws of out-of-bounds noisy sources before clipping (spec §2.6).
RESAMPLE_ATTEMPTS = 10
#: guard added to the cost-noise denominator and floor below which the noise scale is 0 (§2.13).
COST_DENOMINATOR_GUARD = 1e-4
DENOMINATOR_FLOOR = 1e-8


# --------------------------------------------------------------------------------------------
# Noisy sources (spec §2.6)


def _normalised(weights: np.ndarray) -> np.ndarray:
    total = np.sum(weights)
    return np.full(weights.size, 1.0 / weights.size) if total <= 0 else weights / total


def _safe_ratio(numerator: np.ndarray, denominator: float) -> np.ndarray:
    return numerator / denominator if denominator > DENOMINATOR_FLOOR else np.zeros_like(numerator)


def noise_scales(
    buffer: Entries, phase: Phase, rules: SignalRules, min_ret: float, max_cost: float,
    cost_guard: float = COST_DENOMINATOR_GUARD,
) -> np.ndarray:
    """Per-entry exploration scale in [0, 1]: how far the entry is from meeting the threshold.

    ``cost_guard`` is added to the cost maximum in the denominator (0 under legacy D1, where the
    running maximum itself has drifted by 1e-4 per update instead).
    """
    if phase is Phase.COST or rules.delta is None:
        delta_c: float = rules.delta_c  # type: ignore[assignment]
        return _safe_ratio(np.maximum(buffer.costs - delta_c, 0.0), max_cost + cost_guard - delta_c)
    shortfall = np.maximum(rules.delta - buffer.returns, 0.0)
    return _safe_ratio(shortfall, rules.delta - min_ret)


def primary_weight(phase: Phase, rules: SignalRules, updates_in_phase: int) -> float:
    """Annealed weight of the phase's own criterion (paper Eq. 6): P1 1 -> alpha, P2 alpha -> 1."""
    if phase is Phase.COST:
        progress = updates_in_phase / rules.cost_annealing_steps
        return max(1.0 - (1.0 - rules.alpha) * progress, rules.alpha)
    progress = updates_in_phase / rules.return_annealing_steps
    return min(rules.alpha + (1.0 - rules.alpha) * progress, 1.0)


def base_probabilities(buffer: Entries, phase: Phase, rules: SignalRules, weight: float) -> np.ndarray:
    """Resampling probabilities over the better half of the buffer (paper Eq. 5).

    The primary criterion favours entries by how much they beat the worst-half boundary, the
    secondary one (return in P1, low cost in P2) by how much they beat the half's minimum.
    """
    half = len(buffer) // 2
    primary = phase_scores(buffer, phase, rules)
    secondary = buffer.returns if phase is Phase.COST else -buffer.costs
    p_primary = _normalised(primary[half:] - primary[half - 1])
    p_secondary = _normalised(secondary[half:] - np.min(secondary[half:]))
    return weight * p_primary + (1.0 - weight) * p_secondary


def perturb(
    bases: np.ndarray, stds: np.ndarray, low: np.ndarray, high: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Gaussian noise around ``bases``; out-of-bounds rows are redrawn a few times, then clipped."""
    points = bases + rng.normal(0.0, stds)
    for _ in range(RESAMPLE_ATTEMPTS):
        outside = np.any((points < low) | (points > high), axis=1)
        if not outside.any():
            break
        points[outside] = bases[outside] + rng.normal(0.0, stds[outside])
    return np.clip(points, low, high)


# --------------------------------------------------------------------------------------------
# Frontier slack, gated on a stall


def target_box_distance(particles: np.ndarray, target: Box) -> float:
    """The particles' mean squared distance to the target box (0 once all are inside)."""
    nearest = np.clip(particles, target.low_array, target.high_array)
    return float(np.mean(np.sum((particles - nearest) ** 2, axis=1)))


def stall_gated_slack(slack: float, window: int, progress: float, history: Sequence[float]) -> float:
    """``slack`` while the particles have stalled, else 0 (always ``slack`` for ``window`` 0).

    ``history`` holds the last ``window + 1`` target-box distances. Stalled: the distance fell by
    less than the fraction ``progress`` over the window. A shorter history is no stall yet, and
    particles all in the target have nothing left to explore.
    """
    if window == 0:
        return slack
    if len(history) <= window or history[-1] == 0.0:
        return 0.0
    stalled = history[0] - history[-1] < progress * history[0]
    return slack if stalled else 0.0
