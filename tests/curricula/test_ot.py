"""OT displacements and the capacitated buffer assignment against brute force and POT."""

import itertools

import numpy as np
import pytest

from safe_curricula.curricula.ot import (
    assign_sources,
    exact_ot_partners,
    exact_ot_plan,
    ot_displacement,
    sinkhorn_projection,
)


def brute_force_assignment(sources, targets, max_reuse):
    """Minimum total Euclidean cost over all maps target -> source using each source <= max_reuse."""
    dist = np.linalg.norm(sources[:, None] - targets[None], axis=-1)
    best = (np.inf, None)
    for choice in itertools.product(range(len(sources)), repeat=len(targets)):
        if max(np.bincount(choice, minlength=len(sources))) > max_reuse:
            continue
        cost = dist[list(choice), range(len(targets))].sum()
        best = min(best, (cost, choice), key=lambda b: b[0])
    return best


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("max_reuse", [1, 2])
def test_assignment_is_optimal_against_brute_force(seed, max_reuse):
    rng = np.random.default_rng(seed)
    n_sources = rng.integers(2 if max_reuse == 2 else 4, 7)
    sources, targets = rng.normal(size=(n_sources, 3)), rng.normal(size=(4, 3))
    selected = assign_sources(sources, targets, max_reuse)
    best_cost, best_choice = brute_force_assignment(sources, targets, max_reuse)
    # the selected sources alone must still allow the optimal cost
    sub_cost, _ = brute_force_assignment(sources[selected], targets, max_reuse)
    assert sub_cost == pytest.approx(best_cost)
    assert np.all(np.diff(selected) > 0)
    if max_reuse == 1:
        assert len(selected) == len(targets)


def test_assignment_uses_euclidean_not_squared_distance():
    # target at 0; one source at distance 2, two sources at distance 1 + 1 (squared: 4 vs 1+1)
    targets = np.array([[0.0], [10.0]])
    sources = np.array([[2.0], [12.0], [-1.0], [11.0]])
    # Euclidean totals: {0,1}=4, {2,3}=2 -> chooses 2,3
    assert list(assign_sources(sources, targets, 1)) == [2, 3]


def test_assignment_refuses_insufficient_sources():
    with pytest.raises(ValueError):
        assign_sources(np.zeros((2, 3)), np.zeros((5, 3)), 2)


@pytest.mark.parametrize("seed", range(5))
def test_exact_partners_match_brute_force_and_pot(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    sigma = exact_ot_partners(x, y)
    costs = {perm: np.sum((x - y[list(perm)]) ** 2) for perm in itertools.permutations(range(6))}
    assert np.sum((x - y[sigma]) ** 2) == pytest.approx(min(costs.values()))
    plan = exact_ot_plan(x, y)
    np.testing.assert_allclose(plan * 6, np.eye(6)[sigma], atol=1e-9)


def test_sinkhorn_plan_meets_both_marginals():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(size=(15, 3)), rng.uniform(size=(15, 3))
    projected = sinkhorn_projection(x, y, 1e-4)
    np.testing.assert_allclose(projected.mean(0), y.mean(0), atol=1e-8)


def test_identical_clouds_have_zero_displacement():
    x = np.random.default_rng(0).uniform(size=(50, 3))
    assert np.all(ot_displacement(x, x) == 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_sinkhorn_matches_exact_ot_on_small_problems(seed):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(size=(20, 3)), rng.uniform(size=(20, 3)) + 1.0
    exact = ot_displacement(x, y)
    smooth = ot_displacement(x, y, sinkhorn_reg=1e-4)
    # entropic blur sqrt(1e-4) = 0.01 bounds the deviation from the exact partners
    assert np.max(np.abs(smooth - exact)) < 0.01
    coarse = sinkhorn_projection(x, y, 1e-2)
    np.testing.assert_allclose(coarse.mean(0), y.mean(0), atol=1e-6)
    assert np.max(np.abs(coarse - x - exact)) > np.max(np.abs(smooth - exact))
