"""ALP-GMM: learning progress, exact history size, AIC model choice, focus on changing regions, resume."""

from __future__ import annotations

import numpy as np
from baseline_support import assert_resume_matches, episode, run_episodes
from sklearn.mixture import GaussianMixture

from safe_curricula.curricula.alp_gmm import PRESETS, ALPGMMConfig
from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.registry import make_curriculum
from safe_curricula.envs.registry import curriculum_task, env_names

MAZE = curriculum_task("maze")


def test_learning_progress_is_the_return_change_to_the_nearest_stored_context():
    curriculum = make_curriculum("alp_gmm", MAZE, seed=0)
    contexts = np.array([[x, 0.0, 1.0] for x in range(7)], dtype=float)
    for k, context in enumerate(contexts[:6]):
        curriculum.observe(episode(context, learner_discounted_return=float(k)))
    np.testing.assert_array_equal(curriculum.window[:, -1], 0.0)  # store held <= 5 entries
    curriculum.observe(episode([4.2, 0.0, 1.0], learner_discounted_return=10.0))  # nearest: x = 4, G = 4
    assert curriculum.window[-1, -1] == 6.0


def test_history_keeps_exactly_the_newest_entries():
    curriculum = make_curriculum("alp_gmm", MAZE, seed=0, params={"history_size": 7, "fit_rate": 50})
    for k in range(20):
        curriculum.observe(episode([k * 0.1, 0.0, 1.0], learner_discounted_return=float(k)))
    np.testing.assert_array_equal(curriculum.store_returns, np.arange(13, 20))


def _progress_outcome(t: list[int]):
    """Returns grow over time where goal_x < 0 (learning progress) and are flat elsewhere."""

    def outcome(context: np.ndarray) -> object:
        t[0] += 1
        return episode(context, learner_discounted_return=0.05 * t[0] if context[0] < 0 else 1.0)

    return outcome


def test_samples_concentrate_where_returns_change():
    curriculum = make_curriculum("alp_gmm", MAZE, seed=1)
    run_episodes(curriculum, _progress_outcome([0]), 400, batch=8)
    assert curriculum.diagnostics()["num_components"] >= 2
    contexts = curriculum.sample(4000)
    assert MAZE.space.bounds.contains(contexts).all()
    changing = np.mean(contexts[:, 0] < 0)
    assert changing > 0.75, changing  # uniform sampling alone would give 0.5


def test_model_choice_is_the_lowest_aic_mixture_on_the_last_window():
    curriculum = make_curriculum("alp_gmm", MAZE, seed=2, params={"fit_rate": 60, "max_components": 4})
    run_episodes(curriculum, _progress_outcome([0]), 120, batch=6)
    aic = {k: GaussianMixture(k, covariance_type="full", random_state=2).fit(curriculum.window)
           for k in range(2, 5)}
    best = min(aic, key=lambda k: aic[k].aic(curriculum.window))
    np.testing.assert_allclose(curriculum.mixture.means, aic[best].means_)


def test_uniform_until_the_first_fit():
    curriculum = make_curriculum("alp_gmm", MAZE, seed=3, params={"fit_rate": 20, "max_components": 3})
    run_episodes(curriculum, _progress_outcome([0]), 19)
    assert curriculum.mixture is None
    run_episodes(curriculum, _progress_outcome([0]), 1)
    assert curriculum.mixture is not None


def test_presets_are_the_spec_values_for_every_env():
    tasks = [curriculum_task(name) for name in env_names()]  # a family takes its settings from another env
    assert set(PRESETS) == {task.name for task in tasks if task.settings_from is None}
    assert {task.settings_from.name for task in tasks if task.settings_from is not None} <= set(PRESETS)
    config = build_config(ALPGMMConfig, PRESETS, curriculum_task("push"), {})
    assert (config.random_share, config.fit_rate, config.history_size) == (0.2, 200, 500)
    assert (config.min_components, config.max_components) == (2, 10)


def test_resume_continues_identically():
    def outcome(context, rng):
        return episode(context, learner_discounted_return=float(rng.normal() * (context[0] < 0)))

    params = {"fit_rate": 30, "max_components": 3, "history_size": 40}
    assert_resume_matches(lambda seed: make_curriculum("alp_gmm", MAZE, seed, params), outcome, before=45, after=40)
