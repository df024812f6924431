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

:func:`reference_interpolate` instead reproduces what the reference code computes (a capped
general-purpose solve with constraints at the pre-reset positions); see curricula.md §9, D3.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy import optimize, sparse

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
) -> tuple[np.ndarray, np.ndarray]:
    """Bisect between feasible ``lo`` and infeasible ``hi`` fractions; returns the bracket ``(lo, hi)``.

    Each path's bracket depends on that path alone, and ``k`` steps then ``m`` more give what
    ``k + m`` steps give, bit for bit: a search may refine a coarse bracket later, where it matters.
    """
    for _ in range(steps if lo.size else 0):
        mid = 0.5 * (lo + hi)
        feasible = margin(starts + mid[:, None] * directions) >= 0.0
        lo = np.where(feasible, mid, lo)
        hi = np.where(feasible, hi, mid)
    return lo, hi


def grid_sizes(directions: np.ndarray, grid_size: int, max_spacing: float | None) -> np.ndarray:
    """Grid points per path: ``grid_size``, or fewer where that is finer than ``max_spacing``.

    A smooth estimate (a GP mean with lengthscale ``l``) has no feature much narrower than ``l``,
    so a spacing of a fraction of ``l`` resolves it; short paths then need only a few points.
    """
    if max_spacing is None:
        return np.full(directions.shape[0], grid_size)
    needed = np.ceil(np.linalg.norm(directions, axis=1) / max_spacing).astype(int)
    return np.clip(needed, 1, grid_size)


@dataclass(frozen=True)
class Frontiers:
    """What a walk found per path: the grid index of its first violated point (0: none, the path is
    free up to ``t = 1``, or was still being scanned when a budget stopped the walk) and its frontier
    bracket ``[lo, hi)`` after ``steps`` bisections (``lo = hi = 1`` where nothing was violated)."""

    first_violation: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    steps: int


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
    return walk_frontiers(margin, starts, directions, weights, budget, grid_size, bisection_steps, max_spacing).lo


def walk_frontiers(
    margin: Margin,
    starts: np.ndarray,
    directions: np.ndarray,
    weights: np.ndarray | None = None,
    budget: float = np.inf,
    grid_size: int = 64,
    bisection_steps: int = 20,
    max_spacing: float | None = None,
    known: Frontiers | None = None,
) -> Frontiers:
    """The walk of :func:`frontier_fractions`, with what it found on each path.

    ``known``: an unbudgeted walk of the same paths with at most ``bisection_steps`` bisections.
    The walk then asks the margin nothing: the scan's violations are known, and the brackets are
    refined from where that walk left them, which ends where a fresh walk ends, bit for bit.
    """
    n, dim = starts.shape
    weights = np.zeros(n) if weights is None else weights
    sizes = grid_sizes(directions, grid_size, max_spacing)
    first_violation = np.zeros(n, dtype=int)
    caps = np.ones(n)
    upper = np.ones(n)
    alive = np.ones(n, dtype=bool)
    for first_k in range(1, int(sizes.max(initial=0)) + 1, SCAN_CHUNK):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        ks = np.arange(first_k, min(first_k + SCAN_CHUNK, int(sizes.max()) + 1))
        fractions = ks[None, :] / sizes[idx, None]
        on_grid = ks[None, :] <= sizes[idx, None]
        if known is None:
            points = starts[idx, None, :] + fractions[..., None] * directions[idx, None, :]
            violated = np.zeros(on_grid.shape, dtype=bool)
            violated[on_grid] = margin(points[on_grid].reshape(-1, dim)) < 0.0
        else:
            violated = ks[None, :] == known.first_violation[idx, None]
        hit = np.any(violated, axis=1)
        hit_idx = idx[hit]
        first = np.argmax(violated[hit], axis=1)
        first_violation[hit_idx] = ks[first]
        hi = fractions[hit, first]
        lo = hi - 1.0 / sizes[hit_idx]
        if known is not None:
            lo, hi, steps = known.lo[hit_idx], known.hi[hit_idx], bisection_steps - known.steps
        else:
            steps = bisection_steps
        caps[hit_idx], upper[hit_idx] = _refine_crossings(margin, starts[hit_idx], directions[hit_idx], lo, hi, steps)
        alive[hit_idx] = False
        alive[idx[~hit & (sizes[idx] <= ks[-1])]] = False  # scanned to t = 1 without violation
        if alive.any() and _budget_binds(weights, caps, alive, float(np.min(ks[-1] / sizes[alive])), budget):
            break
    return Frontiers(first_violation, caps, upper, bisection_steps)


#: context dimensions up to which every coordinate subset is a candidate (2^d - 1 of them).
ALL_SUBSETS_UP_TO = 4


def axis_subsets(dim: int) -> np.ndarray:
    """Coordinate masks of the candidate steps, the full one first (it wins ties).

    Every non-empty subset for ``dim <= 4`` (7 in the paper's 3-D contexts); beyond that the count
    would grow as 2^d, so only each single coordinate and each "all but one" (2d + 1 masks).
    """
    if dim <= ALL_SUBSETS_UP_TO:
        masks = [[(k >> j) & 1 for j in range(dim)] for k in range(2**dim - 1, 0, -1)]
        return np.array(masks, dtype=np.float64)
    eye = np.eye(dim)
    return np.concatenate([np.ones((1, dim)), 1.0 - eye, eye])


#: bisection steps every candidate direction's frontier gets before the candidates are ranked.
RANKING_BISECTIONS = 6
#: relative slack on the best remaining distance below which a coarse candidate may still win
#: (round-off in the distances is some 1e-16 of them).
RANKING_TOLERANCE = 1e-9


def _remaining(displacement: np.ndarray, steps: np.ndarray, caps: np.ndarray) -> np.ndarray:
    """Squared distance to the partner left after taking ``caps`` of each step."""
    return np.sum((displacement - caps[:, None] * steps) ** 2, axis=1)


def choose_directions(
    margin: Margin, particles: np.ndarray, displacement: np.ndarray, grid_size: int,
    bisection_steps: int, max_spacing: float | None,
) -> tuple[np.ndarray, Frontiers]:
    """Per particle, the candidate step that ends closest to its OT partner, and its walk.

    Candidates are the OT displacement restricted to each non-empty subset of the coordinates
    (e.g. "only move the goal sideways"). Each is walked to its own frontier; the one whose
    frontier point leaves the smallest distance to the partner wins (the earlier mask on ties).
    A particle whose straight path is blocked by an estimated wall in one coordinate can so
    still advance in the others.

    The answer is that of walking every candidate to its frontier with ``bisection_steps``, for a
    fraction of the margin evaluations (the path searches were most of a real run's teacher
    time). A candidate that leaves out coordinates leaves at least their share of the distance,
    however far it gets, so it is walked only where that share is below the best distance found
    so far. The walked ones first get ``RANKING_BISECTIONS`` steps: a bracket ``[lo, hi)`` of the
    frontier bounds the distance the candidate leaves, and only the candidates whose bound can
    still beat the best candidate's get the remaining steps. Bisection is deterministic per path,
    so those end exactly where the full search ends. The winners' walks are returned, so that
    the budgeted walk along the chosen steps need not ask the margin again.
    """
    masks = axis_subsets(particles.shape[1])
    coarse = min(RANKING_BISECTIONS, bisection_steps)
    bound = np.full(particles.shape[0], np.inf)  # at least the best candidate's remaining distance
    walked = []
    for mask in masks:
        floor = np.sum((displacement * (1.0 - mask)) ** 2, axis=1)  # what the candidate leaves at best
        idx = np.flatnonzero(floor < bound)
        steps = mask * displacement[idx]
        found = walk_frontiers(margin, particles[idx], steps, None, np.inf, grid_size, coarse, max_spacing)
        bound[idx] = np.minimum(bound[idx], _remaining(displacement[idx], steps, found.lo))
        walked.append((idx, steps, found))
    best = np.zeros(particles.shape[0], dtype=int)
    best_remaining = np.full(particles.shape[0], np.inf)
    winners = Frontiers(np.zeros(particles.shape[0], dtype=int), np.ones(particles.shape[0]),
                        np.ones(particles.shape[0]), bisection_steps)
    for index, (idx, steps, found) in enumerate(walked):
        lo, hi = found.lo, found.hi
        may_win = _remaining(displacement[idx], steps, hi) <= bound[idx] * (1.0 + RANKING_TOLERANCE)
        refine = np.flatnonzero(may_win & (lo < hi))  # unblocked paths (lo = hi = 1) are exact already
        lo[refine], hi[refine] = _refine_crossings(margin, particles[idx[refine]], steps[refine], lo[refine],
                                                   hi[refine], bisection_steps - coarse)
        remaining = _remaining(displacement[idx], steps, lo)
        better = may_win & (remaining < best_remaining[idx])
        best[idx[better]], best_remaining[idx[better]] = index, remaining[better]
        for mine, theirs in ((winners.first_violation, found.first_violation), (winners.lo, lo), (winners.hi, hi)):
            mine[idx[better]] = theirs[better]
    return displacement * masks[best], winners


def interpolate(
    particles: np.ndarray,
    displacement: np.ndarray,
    movable: np.ndarray,
    margin: Margin,
    eps: float,
    grid_size: int = 64,
    bisection_steps: int = 20,
    max_spacing: float | None = None,
    slack: float = 0.0,
    axis_candidates: bool = False,
    candidate_bisection_steps: int | None = None,
) -> np.ndarray:
    """New particles ``P + x D`` for the exact step fractions of the eps-budgeted problem.

    ``movable`` is the strict-threshold mask M; the budget ``0.5 mean ||x_i D_i||^2 <= eps`` counts
    all particles, but only movable ones ever take a step (the others would only consume budget).

    Two explicit ways past the estimated frontier (both off by default, which is the exact
    solution): ``slack`` lets a blocked particle step up to that distance (context units) beyond
    its first violation, and ``axis_candidates`` replaces a particle's straight path by the best
    coordinate-restricted one (:func:`choose_directions`, its candidates' frontiers refined by
    ``candidate_bisection_steps``, default ``bisection_steps``). The budget holds either way.
    """
    fractions = np.zeros(particles.shape[0])
    idx = np.flatnonzero(movable)
    if idx.size == 0:
        return particles.copy()
    steps = displacement.copy()
    known = None
    if axis_candidates:
        ranking_steps = bisection_steps if candidate_bisection_steps is None else candidate_bisection_steps
        steps[idx], known = choose_directions(margin, particles[idx], displacement[idx], grid_size, ranking_steps,
                                              max_spacing)
        known = known if known.steps <= bisection_steps else None  # a finer walk cannot be made coarser
    weights = np.sum(steps[idx] ** 2, axis=1)
    budget = 2.0 * particles.shape[0] * eps
    caps = walk_frontiers(
        margin, particles[idx], steps[idx], weights, budget, grid_size, bisection_steps, max_spacing, known
    ).lo
    if slack > 0:
        blocked = caps < 1.0
        extra = slack / np.maximum(np.sqrt(weights[blocked]), 1e-12)
        caps[blocked] = np.minimum(caps[blocked] + extra, 1.0)
    fractions[idx] = water_fill(weights, caps, budget)
    return particles + fractions[:, None] * steps


# --------------------------------------------------------------------------------------------
# The reference's solve (spec §2.9 as the code runs it), for reproducing the published SCG


@dataclass(frozen=True)
class Estimate:
    """One GP constraint ``lower <= f(point) <= upper`` with its value and input gradient."""

    value: Callable[[np.ndarray], np.ndarray]
    gradient: Callable[[np.ndarray], np.ndarray]
    lower: float
    upper: float


@dataclass(frozen=True)
class SolverReport:
    """What one reference solve did (scipy ``trust-constr`` status: 0 = stopped on the iteration cap)."""

    status: int
    iterations: int

    @property
    def capped(self) -> bool:
        return self.status == 0


def reference_interpolate(
    planned_from: np.ndarray,
    particles: np.ndarray,
    displacement: np.ndarray,
    movable: np.ndarray,
    estimates: Sequence[Estimate],
    eps: float,
    max_iterations: int,
) -> tuple[np.ndarray, SolverReport]:
    """The reference's interpolation: a general NLP solver from ``x = 0``, stopped early.

    As in the reference code the constraints are evaluated along ``planned_from + x D`` (the
    particles *before* their reset) while the plan ``D``, the mask and the result use the reset
    ``particles``; the solver is stopped after ``max_iterations`` iterations (the reference stops
    IPOPT on a 2 s CPU cap, 11-16 iterations there) and its status is not acted on. Deterministic:
    scipy's ``trust-constr`` with exact objective and budget Hessians (GP rows' curvature ignored).
    """
    idx = np.flatnonzero(movable)
    n = particles.shape[0]
    if idx.size == 0:
        return particles.copy(), SolverReport(status=1, iterations=0)
    weights = np.sum(displacement[idx] ** 2, axis=1)
    starts, steps, m = planned_from[idx], displacement[idx], idx.size

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        return float(np.sum(weights * (1 - x) ** 2) / (2 * n)), -weights * (1 - x) / n

    def rows(x: np.ndarray) -> np.ndarray:
        points = starts + x[:, None] * steps
        return np.concatenate([[np.sum(weights * x**2) / (2 * n)]] + [e.value(points) for e in estimates])

    def jacobian(x: np.ndarray) -> sparse.csr_matrix:
        points = starts + x[:, None] * steps
        blocks = [sparse.csr_matrix(weights * x / n)]
        blocks += [sparse.diags(np.sum(e.gradient(points) * steps, axis=1)) for e in estimates]
        return sparse.vstack(blocks, format="csr")

    def constraint_hessian(x: np.ndarray, v: np.ndarray) -> sparse.dia_matrix:
        return sparse.diags(v[0] * weights / n)

    lower = np.concatenate([[-np.inf]] + [np.full(m, e.lower) for e in estimates])
    upper = np.concatenate([[eps]] + [np.full(m, e.upper) for e in estimates])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # infeasible starts and capped runs are the expected case
        result = optimize.minimize(
            objective, np.zeros(m), jac=True, hess=lambda x: sparse.diags(weights / n),
            method="trust-constr", bounds=optimize.Bounds(0.0, 1.0),
            constraints=[optimize.NonlinearConstraint(rows, lower, upper, jac=jacobian, hess=constraint_hessian)],
            options={"maxiter": max_iterations, "gtol": 1e-3, "xtol": 1e-8, "verbose": 0},
        )
    fractions = np.zeros(n)
    fractions[idx] = np.clip(result.x, 0.0, 1.0)
    return particles + fractions[:, None] * displacement, SolverReport(int(result.status), int(result.nit))
