"""Constrained interpolation of particles toward their OT partners (spec curricula.md §2.9, §10.3).

The reference solves, with IPOPT from ``x = 0``,

    minimise   sum_{i in M} a_i (1 - x_i)^2
    subject to sum_i a_i x_i^2 <= b,   estimate constraints at P_i + x_i D_i,   0 <= x_i <= 1,

with ``a_i = ||D_i||^2``, ``b = 2 n eps`` and ``M`` the particles that currently meet the
thresholds. Each particle may only advance inside the feasible interval ``[0, u_i]`` of its own
path that contains 0 (assumption A1), so the problem is convex and separable up to the budget.
Its exact solution is ``x_i = min(s, u_i)`` with one common fraction ``s`` found by water-filling.
The path frontiers ``u_i`` are found on a grid with bisection refinement (spec: 64 points; fewer on
paths short relative to the estimate's lengthscale), and the scan stops as soon as the budget
alone already binds, since frontiers beyond ``s`` cannot change the answer.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

#: ``margin(points) -> (m,)``: feasible iff ``>= 0`` (e.g. ``min(r(p) - delta, delta_c - c(p))``).
Margin = Callable[[np.ndarray], np.ndarray]

#: grid points evaluated per scan chunk before the budget is checked.
SCAN_CHUNK = 8


def water_fill(weights: np.ndarray, caps: np.ndarray, budget: float) -> np.ndarray:
    """Exact minimiser of ``sum a (1-x)^2`` s.t. ``sum a x^2 <= budget``, ``0 <= x <= caps``.

    KKT: ``x_i = min(s, u_i)`` with the largest ``s <= 1`` meeting the budget. With the caps sorted
    ascending, ``G(s) = A_k + s^2 B_k`` on ``[u_(k), u_(k+1)]`` (``A_k`` = budget used by the
    capped particles, ``B_k`` = weight of the rest), so ``s`` comes from one ``searchsorted``.
    """
    weights = np.asarray(weights, dtype=np.float64)
    caps = np.clip(np.asarray(caps, dtype=np.float64), 0.0, 1.0)
    if np.sum(weights * caps**2) <= budget:
        return caps
    order = np.argsort(caps, kind="stable")
    sorted_caps, sorted_weights = caps[order], weights[order]
    capped_use = np.concatenate(([0.0], np.cumsum(sorted_weights * sorted_caps**2)))
    free_weight = np.concatenate((np.cumsum(sorted_weights[::-1])[::-1], [0.0]))
    knots = np.concatenate(([0.0], sorted_caps))
    use_at_knots = capped_use + knots**2 * free_weight
    k = int(np.searchsorted(use_at_knots, budget, side="right")) - 1
    common = np.sqrt((budget - capped_use[k]) / free_weight[k])
    return np.minimum(common, caps)


def _budget_binds(weights: np.ndarray, caps: np.ndarray, alive: np.ndarray, t: float, budget: float) -> bool:
    """Whether ``G(t) >= budget``: then ``s <= t`` and unexplored frontiers beyond ``t`` are irrelevant."""
    use = np.sum(weights[~alive] * np.minimum(caps[~alive], t) ** 2) + t**2 * np.sum(weights[alive])
    return bool(use >= budget)


def _refine_crossings(
    margin: Margin, starts: np.ndarray, directions: np.ndarray, lo: np.ndarray, hi: np.ndarray, steps: int
) -> np.ndarray:
    """Bisect between feasible ``lo`` and infeasible ``hi`` fractions; returns the feasible side."""
    for _ in range(steps if lo.size else 0):
        mid = 0.5 * (lo + hi)
        feasible = margin(starts + mid[:, None] * directions) >= 0.0
        lo = np.where(feasible, mid, lo)
        hi = np.where(feasible, hi, mid)
    return lo


def grid_sizes(directions: np.ndarray, grid_size: int, max_spacing: float | None) -> np.ndarray:
    """Grid points per path: ``grid_size``, or fewer where that is finer than ``max_spacing``.

    A smooth estimate (a GP mean with lengthscale ``l``) has no feature much narrower than ``l``,
    so a spacing of a fraction of ``l`` resolves it; short paths then need only a few points.
    """
    if max_spacing is None:
        return np.full(directions.shape[0], grid_size)
    needed = np.ceil(np.linalg.norm(directions, axis=1) / max_spacing).astype(int)
    return np.clip(needed, 1, grid_size)


def frontier_fractions(
    margin: Margin,
    starts: np.ndarray,
    directions: np.ndarray,
    weights: np.ndarray | None = None,
    budget: float = np.inf,
    grid_size: int = 64,
    bisection_steps: int = 20,
    max_spacing: float | None = None,
) -> np.ndarray:
    """``u_i``: end of the feasible interval of ``starts_i + t directions_i`` that contains ``t = 0``.

    Path ``i`` is scanned on ``t_k = k / T_i`` (``T_i`` from :func:`grid_sizes`) in chunks of grid
    indices; the first violated grid point is refined by bisection. When ``weights``/``budget``
    are given, the scan stops once the budget binds at the smallest fraction scanned on every
    still-unblocked path; those keep ``u_i = 1``, which is exact for ``water_fill`` because their
    step is then the common fraction anyway.
    """
    n, dim = starts.shape
    weights = np.zeros(n) if weights is None else weights
    sizes = grid_sizes(directions, grid_size, max_spacing)
    caps = np.ones(n)
    alive = np.ones(n, dtype=bool)
    for first_k in range(1, int(sizes.max()) + 1, SCAN_CHUNK):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        ks = np.arange(first_k, min(first_k + SCAN_CHUNK, int(sizes.max()) + 1))
        fractions = ks[None, :] / sizes[idx, None]
        on_grid = ks[None, :] <= sizes[idx, None]
        points = starts[idx, None, :] + fractions[..., None] * directions[idx, None, :]
        violated = np.zeros(on_grid.shape, dtype=bool)
        violated[on_grid] = margin(points[on_grid].reshape(-1, dim)) < 0.0
        hit = np.any(violated, axis=1)
        hit_idx = idx[hit]
        hi = fractions[hit, np.argmax(violated[hit], axis=1)]
        lo = hi - 1.0 / sizes[hit_idx]
        caps[hit_idx] = _refine_crossings(
            margin, starts[hit_idx], directions[hit_idx], lo, hi, bisection_steps
        )
        alive[hit_idx] = False
        alive[idx[~hit & (sizes[idx] <= ks[-1])]] = False  # scanned to t = 1 without violation
        if alive.any() and _budget_binds(weights, caps, alive, float(np.min(ks[-1] / sizes[alive])), budget):
            break
    return caps


def interpolate(
    particles: np.ndarray,
    displacement: np.ndarray,
    movable: np.ndarray,
    margin: Margin,
    eps: float,
    grid_size: int = 64,
    bisection_steps: int = 20,
    max_spacing: float | None = None,
) -> np.ndarray:
    """New particles ``P + x D`` for the exact step fractions of the eps-budgeted problem.

    ``movable`` is the strict-threshold mask M; the budget ``0.5 mean ||x_i D_i||^2 <= eps`` counts
    all particles, but only movable ones ever take a step (the others would only consume budget).
    """
    fractions = np.zeros(particles.shape[0])
    idx = np.flatnonzero(movable)
    if idx.size == 0:
        return particles.copy()
    weights = np.sum(displacement[idx] ** 2, axis=1)
    budget = 2.0 * particles.shape[0] * eps
    caps = frontier_fractions(
        margin, particles[idx], displacement[idx], weights, budget, grid_size, bisection_steps, max_spacing
    )
    fractions[idx] = water_fill(weights, caps, budget)
    return particles + fractions[:, None] * displacement
