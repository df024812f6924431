"""Exploration past the estimated frontier, the reference's solve, and the GP options behind them."""

import numpy as np
import pytest
from particle_support import TOY_TASK, always, run_updates

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.gp import ExactGP, GPOptions
from safe_curricula.curricula.particles.interpolation import Estimate, axis_subsets, interpolate, reference_interpolate
from safe_curricula.errors import ConfigError


def wall_margin(p):
    """Feasible for x <= 1: a wall across the first coordinate."""
    return 1.0 - p[:, 0]


def test_slack_steps_past_the_frontier_within_the_budget():
    particles, displacement = np.zeros((4, 3)), np.tile([4.0, 0.0, 0.0], (4, 1))
    exact = interpolate(particles, displacement, np.ones(4, bool), wall_margin, eps=100.0)
    slack = interpolate(particles, displacement, np.ones(4, bool), wall_margin, eps=100.0, slack=0.5)
    np.testing.assert_allclose(exact[:, 0], 1.0, atol=1e-5)
    np.testing.assert_allclose(slack[:, 0], 1.5, atol=1e-5)  # 0.5 context units past the wall
    tight = interpolate(particles, displacement, np.ones(4, bool), wall_margin, eps=0.5, slack=0.5)
    assert 0.5 * np.mean(np.sum(tight**2, axis=1)) <= 0.5 * (1 + 1e-9)  # the eps budget still binds


def test_axis_candidates_go_around_a_wall_in_one_coordinate():
    particles, displacement = np.zeros((1, 3)), np.array([[4.0, 3.0, 0.0]])
    near_wall = lambda p: 0.2 - p[:, 0]  # noqa: E731
    straight = interpolate(particles, displacement, np.ones(1, bool), near_wall, eps=100.0)
    around = interpolate(particles, displacement, np.ones(1, bool), near_wall, eps=100.0, axis_candidates=True)
    assert straight[0, 1] == pytest.approx(0.15, abs=1e-4)  # stopped at x = 0.2, 5 % of the way
    np.testing.assert_allclose(around[0], [0.0, 3.0, 0.0], atol=1e-6)  # only y: reaches y fully
    assert axis_subsets(3)[0].tolist() == [1, 1, 1] and len(axis_subsets(3)) == 7
    wide = axis_subsets(10)  # 2d + 1 candidates, not 2^d - 1
    assert wide.shape == (21, 10) and wide[0].sum() == 10 and len({tuple(m) for m in wide}) == 21


def test_gp_std_matches_the_textbook_posterior_and_is_the_prior_far_away():
    x = np.random.default_rng(0).uniform(-1, 1, size=(30, 3))
    gp = ExactGP()
    gp.fit(x, np.sin(x[:, 0]))
    hp = gp.hyperparameters
    queries = np.random.default_rng(1).uniform(-1.5, 1.5, size=(10, 3))
    kernel = lambda a, b: hp.outputscale * np.exp(-np.sum((a[:, None] - b[None]) ** 2, -1) / (2 * hp.lengthscale**2))  # noqa: E731
    cross = kernel(queries, x)
    variance = hp.outputscale - np.sum(cross @ np.linalg.inv(kernel(x, x) + hp.noise * np.eye(30)) * cross, axis=1)
    np.testing.assert_allclose(gp.std(queries), np.sqrt(variance), rtol=1e-8)
    assert gp.std(np.full((1, 3), 50.0))[0] == pytest.approx(gp.prior_std)


def test_gp_options_floor_and_constant_mean():
    x = np.random.default_rng(1).uniform(-1, 1, size=(30, 3))
    y = 0.8 + 0.1 * x[:, 0]
    floored = ExactGP(options=GPOptions(lengthscale_floor=2.0))
    floored.fit(x, y)
    assert floored.hyperparameters.lengthscale >= 2.0
    centred = ExactGP(options=GPOptions(target_transform="center"))
    centred.fit(x, y)
    far = np.full((1, 3), 50.0)
    assert centred.predict(far)[0] == pytest.approx(np.mean(y))  # the data mean, not the zero prior
    standardised = ExactGP(options=GPOptions(target_transform="standardise"))
    standardised.fit(x, y)
    np.testing.assert_allclose(standardised.predict(x), y, atol=0.05)
    with pytest.raises(ValueError, match="target_transform"):
        GPOptions(target_transform="log")


def test_reference_solve_uses_the_pre_reset_positions_and_stops_on_its_cap():
    # constraints satisfied at the pre-reset positions (x <= 1 around 0), violated where the reset
    # particles are (x = 3): the reference's solve still moves them, as the reference code does
    before, after = np.zeros((3, 3)), np.tile([3.0, 0.0, 0.0], (3, 1))
    displacement = np.tile([2.0, 0.0, 0.0], (3, 1))
    estimate = Estimate(lambda p: 1.0 - p[:, 0], lambda p: np.tile([-1.0, 0.0, 0.0], (len(p), 1)), 0.0, np.inf)
    moved, report = reference_interpolate(before, after, displacement, np.ones(3, bool), [estimate], 10.0, 2)
    assert report.capped and report.iterations == 2
    assert np.all(moved[:, 0] > 3.0) and np.all(moved[:, 0] <= 5.0 + 1e-12)
    assert np.all(1.0 - moved[:, 0] < 0)  # the returned particles break the constraint (D3)


def test_reference_preset_runs_and_logs_its_solver():
    cur = make_curriculum("scg_reference", TOY_TASK, 0, {"num_particles": 20, "episodes_per_update": 5, "eps": 2.0})
    run_updates(cur, always(1.0, 0.0), 6)
    info = cur.diagnostics()
    assert info["solver_updates"] >= 1 and info["solver_capped_updates"] <= info["solver_updates"]
    assert {"move_movable", "move_return_violations", "move_cost_violations", "move_mean_step"} <= set(info)
    assert cur.config.legacy_defects == ("D1", "D2", "D4") and cur.config.interpolation == "reference"


@pytest.mark.parametrize("params, field", [
    ({"return_optimism": -1.0}, "return_optimism"),
    ({"frontier_slack": -0.1}, "frontier_slack"),
    ({"slack_stall_window": -1}, "slack_stall_window"),
    ({"slack_stall_progress": 1.5}, "slack_stall_progress"),
    ({"path_candidates": "curved"}, "path_candidates"),
    ({"legacy_defects": ["D3"]}, "legacy_defects"),
    ({"interpolation": "reference", "frontier_slack": 0.5}, "interpolation"),
    ({"gp_target_transform": "log"}, "gp_target_transform"),
])
def test_bad_exploration_settings_name_the_field(params, field):
    with pytest.raises(ConfigError, match=field):
        make_curriculum("scg_exact", TOY_TASK, 0, {"num_particles": 20, "episodes_per_update": 5, "eps": 1.0, **params})


def test_scaled_slack_follows_the_step_budget():
    maze_like = make_curriculum("scg", TOY_TASK, 0, {"num_particles": 20, "episodes_per_update": 5, "eps": 1.25})
    small = make_curriculum("scg", TOY_TASK, 0, {"num_particles": 20, "episodes_per_update": 5, "eps": 0.25})
    assert maze_like.config.frontier_slack == 0.5
    assert small.config.frontier_slack == pytest.approx(0.5 * np.sqrt(0.2))
    explicit = make_curriculum("scg", TOY_TASK, 0, {"num_particles": 20, "episodes_per_update": 5, "eps": 1.25,
                                                    "frontier_slack": 0.1})
    assert explicit.config.frontier_slack == 0.1


def test_stall_gated_slack_applies_only_once_the_particles_stop_progressing():
    params = {"num_particles": 20, "episodes_per_update": 5, "eps": 1.0, "frontier_slack": 0.5,
              "slack_stall_window": 3, "slack_stall_progress": 0.05}
    cur = make_curriculum("scg_exact", TOY_TASK, 0, params)
    for history, slack in [([10.0, 9.0], 0.0),                  # too short to judge: exact
                           ([10.0, 9.0, 8.0, 7.0], 0.0),        # 30 % closer in 3 updates: exact
                           ([10.0, 10.0, 9.9, 9.8], 0.5),       # 2 %: stalled, the slack applies
                           ([1.0, 0.0, 0.0, 0.0], 0.0)]:        # all in the target: nothing to explore
        cur.target_distances = history
        assert cur._slack() == slack
    run_updates(cur, always(1.0, 0.0), 6)
    assert len(cur.target_distances) == 4 and "stalled" in cur.diagnostics()
    restored = make_curriculum("scg_exact", TOY_TASK, 1, params)
    restored.load_state_dict(cur.state_dict())
    assert restored.target_distances == cur.target_distances
    assert "stalled" not in make_curriculum("scg_exact", TOY_TASK, 0, {**params, "slack_stall_window": 0}).diagnostics()
