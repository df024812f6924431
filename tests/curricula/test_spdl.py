"""SPDL: Gaussian parameterisation, KL-bounded updates toward the target, sampling, presets, resume."""

from __future__ import annotations

import numpy as np
import pytest
from baseline_support import GOAL_TASK, assert_resume_matches, episode, run_episodes

from safe_curricula.contexts import uniform_box_log_density
from safe_curricula.curricula.registry import make_curriculum
from safe_curricula.curricula.spdl import PRESETS, Gaussian, SPDLCurriculum
from safe_curricula.envs.registry import curriculum_task, env_names
from safe_curricula.errors import ConfigError

MAZE = curriculum_task("maze")


def _finite_difference(function, theta: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = [(function(theta + e) - function(theta - e)) / (2 * step) for e in np.eye(len(theta)) * step]
    return np.stack(columns, axis=-1)


def test_log_density_and_kl_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    theta, old_theta = rng.normal(scale=0.3, size=(2, 9))
    points = rng.normal(size=(6, 3))
    dist = Gaussian(theta, 3)
    numeric = _finite_difference(lambda t: Gaussian(t, 3).log_pdf(points), theta)
    np.testing.assert_allclose(dist.log_pdf_grad(points), numeric, atol=1e-6)
    old = Gaussian(old_theta, 3)
    kl, grad = dist.kl_from(old)
    np.testing.assert_allclose(grad, _finite_difference(lambda t: Gaussian(t, 3).kl_from(old)[0], theta), atol=1e-6)
    samples = old.sample(rng, 400_000)
    assert kl == pytest.approx(np.mean(old.log_pdf(samples) - dist.log_pdf(samples)), rel=0.02)


def test_truncated_target_kl_gradient_matches_finite_differences():
    curriculum = make_curriculum("spdl", MAZE, seed=0)
    curriculum.theta = Gaussian.theta_from(np.array([0.0, 2.0, 2.0]), np.array([6.0, 6.0, 2.0]))
    problem = curriculum._problem(np.zeros((0, 3)), np.zeros(0))
    theta = curriculum.theta + np.random.default_rng(1).normal(scale=0.1, size=9)
    value, grad = problem.target_kl(theta)
    assert np.isfinite(value)
    np.testing.assert_allclose(grad, _finite_difference(lambda t: problem.target_kl(t)[0], theta), atol=1e-6)


def test_target_density_is_normalised_over_the_context_box_with_a_floor():
    log_density = uniform_box_log_density(MAZE.target, MAZE.space)
    inside, edge, outside = np.exp(log_density(np.array([[0.0, 6.0, 0.5], [7.0, 7.0, 1.0], [0.0, 6.0, 1.01]])))
    assert edge == inside and outside == pytest.approx(1e-4 * inside)  # box ends are inclusive
    target, space = MAZE.target.volume, MAZE.space.bounds.volume
    assert inside * target + outside * (space - target) == pytest.approx(1.0)  # piecewise constant on C


def _distance_to_target(curriculum: SPDLCurriculum) -> float:
    center = (MAZE.target.low_array + MAZE.target.high_array) / 2
    return float(np.linalg.norm(curriculum.distribution.mean - center))


def test_mean_moves_toward_target_within_the_kl_bound_every_update():
    """With every episode a success the performance constraint holds, so SPDL chases the target."""
    curriculum = make_curriculum("spdl", MAZE, seed=0, params={"episodes_per_update": 20})
    distances, steps = [_distance_to_target(curriculum)], []
    for _ in range(4):
        before = curriculum.distribution
        run_episodes(curriculum, lambda c: episode(c, success=True), 20)
        steps.append(curriculum.distribution.kl_from(before)[0])
        distances.append(_distance_to_target(curriculum))
    assert curriculum.performance_reached
    assert all(kl <= 0.25 * (1 + 1e-8) for kl in steps), steps
    assert max(steps) > 0.2  # the trust region is actually used, not a no-op
    assert all(b < a for a, b in zip(distances, distances[1:])), distances
    assert curriculum.diagnostics()["last_accepted"] == 1.0


def test_performance_phase_raises_expected_return_within_the_kl_bound():
    """Successes only near the start region: SPDL first maximises J under the same KL bound."""
    curriculum = make_curriculum("spdl", MAZE, seed=1, params={"episodes_per_update": 40})
    before = curriculum.distribution
    run_episodes(curriculum, lambda c: episode(c, success=c[1] < -8.0), 40)
    assert not curriculum.performance_reached
    assert curriculum.distribution.kl_from(before)[0] <= 0.25 * (1 + 1e-8)
    assert curriculum.distribution.mean[1] < before.mean[1]  # moved toward the successful region
    assert curriculum.diagnostics()["last_expected_return"] > 0.0


def test_std_lower_bound_lifts_a_collapsed_distribution_while_far_from_the_target():
    """Car tasks: while KL-to-target > kl_threshold (0 here: always), log diag L >= log 0.1."""
    curriculum = make_curriculum("spdl", GOAL_TASK, seed=3, params={"kl_threshold": 0.0})
    curriculum.theta = Gaussian.theta_from(np.array([-0.25, 0.0, 0.5]), np.full(3, 0.05))
    run_episodes(curriculum, lambda c: episode(c, success=True), 20)
    assert curriculum.diagnostics()["last_accepted"] == 1.0
    assert np.all(np.diag(curriculum.distribution.chol) >= 0.1 * (1 - 1e-9))


def test_samples_stay_in_bounds_including_both_fallbacks():
    curriculum = make_curriculum("spdl", MAZE, seed=2)
    bounds = MAZE.space.bounds
    assert bounds.contains(curriculum.sample(500)).all()
    wide = Gaussian.theta_from(np.zeros(3), np.full(3, 1e4))  # mean inside: uniform fallback
    curriculum.theta = wide
    uniform = curriculum.sample(200)
    assert bounds.contains(uniform).all() and np.ptp(uniform[:, 0]) > 10
    curriculum.theta = Gaussian.theta_from(np.array([50.0, 0.0, 2.0]), np.full(3, 0.1))  # mean outside
    clipped = curriculum.sample(50)
    assert bounds.contains(clipped).all() and np.all(clipped[:, 0] == 9.0)


def test_presets_follow_the_spec_tables():
    tasks = [curriculum_task(name) for name in env_names()]
    assert set(PRESETS) == {task.name for task in tasks if task.settings_from is None}
    assert {task.settings_from.name for task in tasks if task.settings_from is not None} <= set(PRESETS)
    assert PRESETS["push"] == {"episodes_per_update": 40, "std_lower_bound": 0.1, "kl_threshold": 8000.0}
    maze = make_curriculum("spdl", MAZE, seed=0)
    goal = make_curriculum("spdl", GOAL_TASK, seed=0)
    assert maze.config.episodes_per_update == 40 and maze.config.std_lower_bound is None
    assert goal.config.episodes_per_update == 20
    assert (goal.config.std_lower_bound, goal.config.kl_threshold) == (0.1, 8000.0)
    np.testing.assert_allclose(goal.distribution.mean, (-0.25, 0.0, 0.5))
    with pytest.raises(ConfigError, match="curriculum.kl_bnd"):
        make_curriculum("spdl", MAZE, seed=0, params={"kl_bnd": 0.1})
    with pytest.raises(ConfigError, match="kl_bound"):
        make_curriculum("spdl", MAZE, seed=0, params={"kl_bound": -1})


def test_resume_continues_identically():
    def outcome(context, rng):
        return episode(context, success=bool(rng.random() < 0.8))

    assert_resume_matches(
        lambda seed: make_curriculum("spdl", MAZE, seed, {"episodes_per_update": 12}), outcome, before=18, after=12
    )
