"""The exact GP: analytic MLL gradients, warm start, interpolation of data, prior far away."""

import numpy as np
import pytest

from safe_curricula.curricula.gp import ExactGP, GPOptions, Hyperparameters, _neg_mll_gradient, squared_distances


def neg_mll(raw, inputs, targets):
    hp = Hyperparameters.from_raw(raw)
    k = hp.outputscale * np.exp(-squared_distances(inputs, inputs) / (2 * hp.lengthscale**2))
    k += hp.noise * np.eye(len(targets))
    _, logdet = np.linalg.slogdet(k)
    n = len(targets)
    return (0.5 * targets @ np.linalg.solve(k, targets) + 0.5 * logdet + 0.5 * n * np.log(2 * np.pi)) / n


def data(seed=0, n=30):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-2, 2, size=(n, 3))
    return x, np.sin(x[:, 0]) + 0.5 * x[:, 1]


def test_gradient_matches_finite_differences():
    x, y = data()
    raw = np.array([0.3, -0.2, -1.0])
    grad = _neg_mll_gradient(raw, squared_distances(x, x), y)
    h = 1e-6
    numeric = [(neg_mll(raw + h * e, x, y) - neg_mll(raw - h * e, x, y)) / (2 * h) for e in np.eye(3)]
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-8)


def test_initial_hyperparameters_are_the_gpytorch_defaults():
    hp = ExactGP().hyperparameters
    assert hp.lengthscale == pytest.approx(np.log(2))
    assert hp.outputscale == pytest.approx(np.log(2))
    assert hp.noise == pytest.approx(np.log(2) + 1e-4)


def test_five_adam_steps_lower_the_loss_and_warm_start_continues():
    x, y = data()
    gp = ExactGP()
    before = neg_mll(gp.raw, x, y)
    gp.fit(x, y)
    after_one_fit = gp.raw.copy()
    assert neg_mll(after_one_fit, x, y) < before
    gp.fit(x, y)
    assert neg_mll(gp.raw, x, y) < neg_mll(after_one_fit, x, y)
    assert not np.allclose(gp.raw, after_one_fit)


def test_posterior_mean_fits_data_and_reverts_to_zero_far_away():
    x, y = data(n=60)
    gp = ExactGP(adam_steps=100)
    gp.fit(x, y)
    assert np.sqrt(np.mean((gp.predict(x) - y) ** 2)) < 0.1
    assert np.all(np.abs(gp.predict(np.full((2, 3), 100.0))) < 1e-12)
    assert np.all(ExactGP().predict(x) == 0.0)


def test_state_round_trip_predicts_bit_exactly():
    x, y = data()
    gp = ExactGP()
    gp.fit(x, y)
    clone = ExactGP()
    clone.load_state_dict(gp.state_dict())
    query = np.random.default_rng(1).uniform(-2, 2, size=(20, 3))
    assert np.array_equal(clone.predict(query), gp.predict(query))
    gp.fit(x, y)
    clone.fit(x, y)
    assert np.array_equal(clone.raw, gp.raw)


def test_adam_steps_match_optax_adam_on_the_same_gradients():
    import optax

    x, y = data(seed=3)
    sq = squared_distances(x, x)
    raw = np.array([0.2, 0.1, -0.3])
    optimiser = optax.adam(0.1, b1=0.9, b2=0.999, eps=1e-8)
    state = optimiser.init(raw)
    expected = raw.copy()
    for _ in range(5):
        updates, state = optimiser.update(_neg_mll_gradient(expected, sq, y), state)
        expected = expected + np.asarray(updates)
    gp = ExactGP()
    gp.raw = raw.copy()
    gp.fit(x, y)
    np.testing.assert_allclose(gp.raw, expected, atol=2e-5)  # optax works in float32


def test_fit_points_takes_the_steps_on_a_strided_subset_and_conditions_on_all():
    x, y = data(n=40)
    limited = ExactGP(options=GPOptions(fit_points=10))
    limited.fit(x, y)
    subset = np.unique(np.linspace(0, 39, 10).round().astype(int))
    on_subset = ExactGP()
    on_subset.fit(x[subset], y[subset])
    assert np.array_equal(limited.raw, on_subset.raw)  # the same Adam steps, on those 10 points
    conditioned = ExactGP()
    conditioned.raw = limited.raw.copy()
    conditioned._condition(x, y, squared_distances(x, x))
    query = np.random.default_rng(2).uniform(-2, 2, size=(15, 3))
    assert np.array_equal(limited.predict(query), conditioned.predict(query))  # posterior on all 40
    assert not np.array_equal(limited.predict(query), on_subset.predict(query))


def test_fit_points_at_or_above_the_data_size_changes_nothing():
    x, y = data(n=30)
    reference, roomy = ExactGP(), ExactGP(options=GPOptions(fit_points=30))
    for _ in range(2):
        reference.fit(x, y)
        roomy.fit(x, y)
    assert np.array_equal(reference.raw, roomy.raw)
    with pytest.raises(ValueError, match="fit_points"):
        GPOptions(fit_points=-1)


def test_fit_targets_set_the_hyperparameters_and_the_posterior_is_of_the_targets():
    x, y = data(n=40)
    squashed = np.tanh(y)  # any other signal: here a compressed copy
    split = ExactGP()
    split.fit(x, y, fit_targets=squashed)
    on_squashed = ExactGP()
    on_squashed.fit(x, squashed)
    assert np.array_equal(split.raw, on_squashed.raw)  # the steps saw only the compressed copy
    conditioned = ExactGP()
    conditioned.raw = split.raw.copy()
    conditioned._condition(x, y, squared_distances(x, x))
    query = np.random.default_rng(3).uniform(-2, 2, size=(15, 3))
    assert np.array_equal(split.predict(query), conditioned.predict(query))  # the mean is of y
    same = ExactGP()
    same.fit(x, y, fit_targets=y)
    plain = ExactGP()
    plain.fit(x, y)
    assert np.array_equal(same.raw, plain.raw) and np.array_equal(same.predict(query), plain.predict(query))
