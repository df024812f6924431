"""GoalGAN: rollout queue and GOID labels, archive, clipping before keying (D10), learning the band, resume."""

from __future__ import annotations

import numpy as np
import pytest
from baseline_support import assert_resume_matches, episode, run_episodes

from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.goal_gan import PRESETS, GoalGANConfig
from safe_curricula.curricula.registry import make_curriculum
from safe_curricula.envs.registry import curriculum_task, env_names
from safe_curricula.errors import ConfigError

MAZE = curriculum_task("maze")
FAST = {"pretrain_iterations": 250, "generator_hidden": (64, 64), "discriminator_hidden": (32, 32)}


def _in_band(goals: np.ndarray) -> np.ndarray:
    """The synthetic intermediate-difficulty band: goal_x in (-3, 3)."""
    return np.abs(goals[:, 0]) < 3.0


def _success_outcome(rng: np.random.Generator):
    """Always solved left of the band, solved half the time inside it, never right of it."""

    def outcome(context: np.ndarray):
        p = 1.0 if context[0] <= -3.0 else (0.5 if context[0] < 3.0 else 0.0)
        return episode(context, success=bool(rng.random() < p))

    return outcome


def test_generated_goals_move_into_the_intermediate_difficulty_band():
    curriculum = make_curriculum("goal_gan", MAZE, seed=3, params={**FAST, "fit_rate": 50})
    start = _in_band(curriculum.generator_goals()).mean()
    samples = run_episodes(curriculum, _success_outcome(np.random.default_rng(0)), 500)
    assert MAZE.space.bounds.contains(np.concatenate(samples)).all()
    assert curriculum.fits >= 1
    after = _in_band(curriculum.generator_goals()).mean()
    assert after > 0.8 and after > start + 0.2, (start, after)  # uniform goals: 1/3 in the band


def test_each_goal_is_rolled_out_four_times_then_labelled_by_goid():
    curriculum = make_curriculum("goal_gan", MAZE, seed=1, params=FAST)
    contexts = curriculum.sample(8)
    np.testing.assert_array_equal(contexts[:4], np.tile(contexts[0], (4, 1)))
    np.testing.assert_array_equal(contexts[4:], np.tile(contexts[4], (4, 1)))
    for context, success in zip(contexts, [1, 0, 1, 0, 1, 1, 1, 1]):
        curriculum.observe(episode(context, success=bool(success)))
    np.testing.assert_array_equal(curriculum.labels, [1.0, 0.0])  # mean 0.5 is GOID, 1.0 is not
    np.testing.assert_array_equal(curriculum.archive, contexts[4:5])  # the mastered goal is archived
    assert curriculum.outcomes == {} and len(curriculum.handed_out) == 0


def test_archive_skips_near_duplicates_and_replays_noisy_copies():
    curriculum = make_curriculum("goal_gan", MAZE, seed=2, params={**FAST, "p_old": 1.0})
    goal = np.array([1.0, 2.0, 3.0])
    curriculum._label(goal, 1.0)
    curriculum._label(goal + 0.05, 1.0)  # within 0.01 * ||ub - lb|| (~0.26)
    curriculum._label(goal + 1.0, 0.9)
    assert len(curriculum.archive) == 2
    replays = curriculum.sample(50)
    assert MAZE.space.bounds.contains(replays).all()
    assert len(curriculum.handed_out) == 0 and len(curriculum.queue) == 0  # replays are not labelled
    curriculum.observe(episode(replays[0], success=True))
    assert len(curriculum.labels) == 3  # only the three direct labels above


def test_goals_pushed_out_of_the_box_are_clipped_before_keying_and_still_labelled():
    curriculum = make_curriculum("goal_gan", MAZE, seed=3, params={**FAST, "noise_level": 5.0, "p_old": 0.0})
    contexts = curriculum.sample(40)
    bounds = MAZE.space.bounds
    assert bounds.contains(contexts).all()
    assert np.any((contexts == bounds.low_array) | (contexts == bounds.high_array))  # clipping happened
    for context in contexts:
        curriculum.observe(episode(context.astype(np.float32), success=False))  # float32 round trip
    assert len(curriculum.labels) == 10 and curriculum.outcomes == {}


def test_presets_and_validation():
    tasks = [curriculum_task(name) for name in env_names()]  # a family takes its settings from another env
    assert set(PRESETS) == {task.name for task in tasks if task.settings_from is None}
    assert {task.settings_from.name for task in tasks if task.settings_from is not None} <= set(PRESETS)
    for name in env_names():
        config = build_config(GoalGANConfig, PRESETS, curriculum_task(name), {})
        assert (config.noise_level, config.fit_rate, config.p_old, config.rollouts_per_goal) == (0.1, 200, 0.2, 4)
        assert (config.goid_low, config.goid_high) == (0.25, 0.75)
    with pytest.raises(ConfigError, match="goid_low"):
        build_config(GoalGANConfig, PRESETS, curriculum_task("maze"), {"goid_low": 0.9, "goid_high": 0.5})


def test_resume_continues_identically():
    def outcome(context, rng):
        return episode(context, success=bool(rng.random() < 0.5))

    params = {**FAST, "fit_rate": 6}
    assert_resume_matches(lambda seed: make_curriculum("goal_gan", MAZE, seed, params), outcome, before=30, after=30)
