"""The closed-form interpolation against a general-purpose solver (scipy SLSQP)."""

import numpy as np
import pytest
from scipy.optimize import minimize

from safe_curricula.curricula.particles.interpolation import (
    axis_subsets,
    choose_directions,
    frontier_fractions,
    grid_sizes,
    interpolate,
    walk_frontiers,
    water_fill,
)


def slsqp_fractions(weights, budget, constraints, n):
    """Generic solve of min sum a (1-x)^2 s.t. sum a x^2 <= b, per-particle constraints, from x=0."""
    scale = np.sum(weights)  # normalised objective and budget keep SLSQP's line search healthy
    cons = [{"type": "ineq", "fun": lambda x: (budget - np.sum(weights * x**2)) / scale}] + constraints
    res = minimize(
        lambda x: np.sum(weights * (1 - x) ** 2) / scale,
        np.zeros(n),
        jac=lambda x: -2 * weights * (1 - x) / scale,
        bounds=[(0.0, 1.0)] * n,
        constraints=cons,
        method="SLSQP",
        options={"ftol": 1e-10, "maxiter": 500},
    )
    assert res.success, res.message
    return res.x


def objective(weights, x):
    return np.sum(weights * (1 - x) ** 2)


@pytest.mark.parametrize("seed", range(40))
def test_water_fill_matches_slsqp_on_box_feasible_sets(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    weights = rng.uniform(0.1, 5.0, n)
    caps = np.where(rng.random(n) < 0.3, 1.0, rng.uniform(0.0, 1.0, n))
    budget = rng.uniform(0.05, 1.2) * np.sum(weights * caps**2)
    box = [{"type": "ineq", "fun": lambda x, i=i: caps[i] - x[i]} for i in range(n)]
    reference = slsqp_fractions(weights, budget, box, n)
    closed = water_fill(weights, caps, budget)
    assert objective(weights, closed) == pytest.approx(objective(weights, reference), abs=1e-6)
    assert np.all(closed <= caps + 1e-12) and np.all(closed >= 0)
    used = np.sum(weights * closed**2)
    assert used <= budget * (1 + 1e-12)
    if np.sum(weights * caps**2) > budget:
        assert used == pytest.approx(budget, rel=1e-10)  # budget tight when G(1) > b
    else:
        np.testing.assert_array_equal(closed, caps)


def ball_margin(center, radius):
    """Feasible inside a ball: a convex set, so the feasible part of every path is one interval."""
    return lambda p: radius**2 - np.sum((p - center) ** 2, axis=-1)


def halfspace_margin(normal, offset):
    return lambda p: offset - p @ normal


@pytest.mark.parametrize("seed", range(12))
def test_interpolation_matches_slsqp_with_nonlinear_constraints(seed):
    rng = np.random.default_rng(100 + seed)
    n, eps = 6, float(rng.uniform(0.05, 1.0))
    ball, half = ball_margin(np.zeros(3), 2.0), halfspace_margin(rng.normal(size=3), 1.0)
    margin = lambda p: np.minimum(ball(p), half(p))  # noqa: E731
    particles = rng.uniform(-0.6, 0.6, size=(n, 3))
    movable = margin(particles) > 0
    displacement = rng.normal(scale=2.0, size=(n, 3))
    moved = interpolate(particles, displacement, movable, margin, eps)
    x = np.zeros(n)
    idx = np.flatnonzero(movable)
    x[idx] = np.linalg.norm(moved[idx] - particles[idx], axis=1) / np.linalg.norm(displacement[idx], axis=1)
    weights = np.sum(displacement**2, axis=1)
    # budget counts all particles; constraints hold at the new positions; non-movable stay put
    assert 0.5 * np.mean(np.sum((moved - particles) ** 2, axis=1)) <= eps * (1 + 1e-9)
    assert np.all(margin(moved[idx]) >= -1e-9)
    np.testing.assert_array_equal(moved[~movable], particles[~movable])
    cons = [
        {"type": "ineq", "fun": lambda z, k=k, i=i: margin(particles[i] + z[k] * displacement[i])}
        for k, i in enumerate(idx)
    ]
    ref = slsqp_fractions(weights[idx], 2 * n * eps, cons, idx.size)
    assert objective(weights[idx], x[idx]) == pytest.approx(objective(weights[idx], ref), abs=1e-5)


def test_frontier_stops_at_the_first_infeasible_gap():
    # feasible |p| <= 1 or |p| >= 2 along the x axis: the frontier is the first boundary (A1)
    margin = lambda p: np.maximum(1.0 - np.abs(p[:, 0]), np.abs(p[:, 0]) - 2.0)  # noqa: E731
    caps = frontier_fractions(margin, np.zeros((1, 3)), np.array([[4.0, 0.0, 0.0]]))
    assert caps[0] == pytest.approx(0.25, abs=1e-6)
    assert margin(np.array([[4.0 * caps[0], 0, 0]]))[0] >= 0


def test_early_stop_gives_the_same_steps_as_a_full_scan():
    rng = np.random.default_rng(7)
    starts, directions = rng.uniform(-0.5, 0.5, (50, 3)), rng.normal(scale=3.0, size=(50, 3))
    margin = ball_margin(np.zeros(3), 2.5)
    weights = np.sum(directions**2, axis=1)
    budget = 0.05 * np.sum(weights)
    full = frontier_fractions(margin, starts, directions)
    early = frontier_fractions(margin, starts, directions, weights, budget)
    np.testing.assert_allclose(water_fill(weights, early, budget), water_fill(weights, full, budget))
    assert np.any(early != full)  # the budget bound did cut the scan short


def test_lengthscale_relative_grid_finds_the_same_frontiers_on_smooth_sets():
    rng = np.random.default_rng(8)
    starts, directions = rng.uniform(-0.5, 0.5, (40, 3)), rng.normal(scale=2.0, size=(40, 3))
    margin = ball_margin(np.zeros(3), 1.5)
    full = frontier_fractions(margin, starts, directions)
    coarse = frontier_fractions(margin, starts, directions, max_spacing=0.5)
    np.testing.assert_allclose(coarse, full, atol=1e-5)
    assert np.all(grid_sizes(directions, 64, 0.5) < 64)


def test_no_movable_particle_means_no_movement():
    particles = np.ones((4, 3))
    moved = interpolate(particles, np.ones((4, 3)), np.zeros(4, bool), lambda p: np.ones(len(p)), 1.0)
    np.testing.assert_array_equal(moved, particles)


def test_unconstrained_large_budget_reaches_the_partners():
    particles, displacement = np.zeros((5, 3)), np.eye(5, 3)
    moved = interpolate(particles, displacement, np.ones(5, bool), lambda p: np.ones(len(p)), 10.0)
    np.testing.assert_allclose(moved, displacement)


def exhaustive_directions(margin, particles, displacement, grid_size, bisection_steps):
    """Every candidate walked to its frontier with the full bisection; the earliest best one wins."""
    masks = axis_subsets(particles.shape[1])
    remaining = np.stack([np.sum((displacement - frontier_fractions(
        margin, particles, mask * displacement, None, np.inf, grid_size, bisection_steps)[:, None]
        * mask * displacement) ** 2, axis=1) for mask in masks])
    return displacement * masks[np.argmin(remaining, axis=0)]  # argmin takes the first of equal ones


@pytest.mark.parametrize("seed", range(4))
def test_choosing_directions_from_coarse_brackets_picks_what_the_full_search_picks(seed):
    """The ranking refines only the candidates that may still win; the steps must be those of
    walking every candidate with every bisection step, bit for bit. The winners' walks then give
    the budgeted walk along the chosen steps without a margin evaluation (more bisections: from
    their brackets), as a fresh walk would end."""
    rng = np.random.default_rng(seed)
    centres, radii = rng.uniform(-4, 4, (6, 3)), rng.uniform(0.5, 2.0, 6)

    def margin(points):  # feasible outside a few balls: walls a straight path may meet, a detour may not
        return np.min(np.linalg.norm(points[:, None, :] - centres[None], axis=2) - radii[None], axis=1)

    particles = rng.uniform(-5, 5, (60, 3))
    particles = particles[margin(particles) > 0]
    displacement = rng.uniform(-6, 6, particles.shape)
    chosen, walks = choose_directions(margin, particles, displacement, 16, 20, None)
    assert np.array_equal(chosen, exhaustive_directions(margin, particles, displacement, 16, 20))
    assert not np.array_equal(chosen, displacement)  # some particle took a detour
    weights = np.sum(chosen**2, axis=1)
    for budget, steps in ((np.inf, 20), (0.3 * np.sum(weights), 20), (0.3 * np.sum(weights), 26)):
        fresh = walk_frontiers(margin, particles, chosen, weights, budget, 16, steps)
        replayed = walk_frontiers(lambda points: pytest.fail("asked the margin"), particles, chosen, weights,
                                  budget, 16, steps, known=walks) if steps == 20 else walk_frontiers(
                                  margin, particles, chosen, weights, budget, 16, steps, known=walks)
        assert np.array_equal(fresh.lo, replayed.lo) and np.array_equal(fresh.hi, replayed.hi)
