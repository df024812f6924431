"""Seed aggregates: mean ± SE on known numbers, rliable's IQM and its bootstrap interval."""

import numpy as np
import pandas as pd
import pytest
from rliable import library as rly
from rliable import metrics as rly_metrics

from safe_curricula.analysis.aggregate import (
    aggregate_curve,
    estimate,
    headline_checks,
    interquartile_mean,
    iqm_with_ci,
    mean_and_se,
)


def test_mean_and_standard_error():
    mean, se = mean_and_se([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5 and se == pytest.approx(np.std([1, 2, 3, 4], ddof=1) / 2)
    assert np.isnan(mean_and_se([3.0])[1])


@pytest.mark.parametrize("n", range(1, 13))
def test_fast_iqm_equals_rliable(n):
    scores = np.random.default_rng(n).normal(size=(n, 1))
    assert interquartile_mean(scores) == pytest.approx(rly_metrics.aggregate_iqm(scores), abs=1e-12)


def rliable_iqm_with_ci(values, reps, seed):
    """The interval as rliable 1.2 computes it (it resamples with numpy's global generator)."""
    saved = np.random.get_state()
    np.random.seed(seed)
    point, interval = rly.get_interval_estimates({"m": np.asarray(values, dtype=float).reshape(-1, 1)},
                                                 lambda x: np.array([interquartile_mean(x)]), reps=reps)
    np.random.set_state(saved)
    return float(point["m"][0]), *(float(bound) for bound in interval["m"][:, 0])


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 9, 10, 17])
def test_the_interval_is_rliables_to_the_last_bit_and_leaves_the_global_generator_alone(n):
    values = np.random.default_rng(n).exponential(size=n)
    expected = rliable_iqm_with_ci(values, 300, seed=n % 3)
    state = np.random.get_state()
    assert iqm_with_ci(values, 300, seed=n % 3) == expected
    assert all(np.array_equal(a, b) for a, b in zip(np.random.get_state(), state))


def test_iqm_ignores_an_outlier_seed_and_its_interval_is_sane():
    values = [0, 1, 2, 3, 4, 5, 6, 100]
    iqm, low, high = iqm_with_ci(values, reps=500)
    assert iqm == pytest.approx(3.5)  # mean of 2, 3, 4, 5
    assert min(values) <= low <= iqm <= high <= max(values)
    assert iqm_with_ci(values, reps=500) == (iqm, low, high)  # seeded: the same report twice


def test_median_and_range_are_the_box_plot_statistics():
    e = estimate([4.0, 1.0, 3.0, float("nan")], reps=50)
    assert (e.n, e.median, e.low, e.high) == (3, 3.0, 1.0, 4.0)


def test_identical_seeds_give_a_point_interval():
    assert iqm_with_ci([0.5] * 5, reps=100) == pytest.approx((0.5, 0.5, 0.5))


def test_estimate_leaves_out_values_a_run_did_not_log():
    result = estimate([1.0, np.nan, 3.0], reps=100)
    assert result.n == 2 and result.mean == 2.0


def test_curve_bands():
    a = pd.Series([0.0, 1.0, 2.0], index=[0, 10, 20])
    b = pd.Series([2.0, 3.0], index=[0, 10])  # a shorter seed
    minmax = aggregate_curve([a, b], "minmax")
    np.testing.assert_allclose(minmax["centre"], [1.0, 2.0, 2.0])
    np.testing.assert_allclose(minmax["low"], [0.0, 1.0, 2.0])
    np.testing.assert_allclose(minmax["high"], [2.0, 3.0, 2.0])
    se = aggregate_curve([a, b], "se")
    np.testing.assert_allclose(se["high"] - se["centre"], [1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="unknown band"):
        aggregate_curve([a], "iqr")


def test_headline_checks_follow_table_1():
    def seeds(cost, success, regret):
        return [{"cost": cost, "success": success, "cv_regret": regret}] * 3

    finals = [seeds(0.0, 1.0, 5.0), seeds(0.0, 0.97, 2.0), seeds(0.3, 1.0, 1.0), seeds(0.0, 0.5, 0.5)]
    checks = [(c.zero_cost, c.top_success, c.lowest_regret) for c in headline_checks(finals)]
    assert checks == [(True, True, False), (True, True, True), (False, True, False), (True, False, False)]
