"""PLR: rank/staleness replay distribution, MaxMC scoring, level replacement, value targets, resume."""

from __future__ import annotations

import numpy as np
import pytest
from baseline_support import assert_resume_matches, episode, run_episodes

from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.plr import PRESETS, PLRConfig, PLRCurriculum, gae_value_targets, replay_distribution
from safe_curricula.curricula.registry import make_curriculum
from safe_curricula.envs.registry import curriculum_task, env_names
from safe_curricula.errors import UserError

MAZE = curriculum_task("maze")


def trajectory_episode(context: np.ndarray, discounted_return: float, length: int = 5, truncated: bool = False):
    """A short Maze episode with the context appended to every observation, as the loop records it."""
    positions = np.linspace(-7.0, -6.0, length + 1)[:, None].repeat(2, axis=1)
    observations = np.concatenate([positions, np.tile(context, (length + 1, 1))], axis=1)
    return episode(context, observations=observations, rewards=-np.ones(length), length=length,
                   learner_discounted_return=discounted_return, truncated=truncated)


def test_replay_distribution_matches_the_rank_and_staleness_formula():
    scores, staleness = np.array([3.0, 1.0, 2.0]), np.array([0.0, 2.0, 1.0])
    rank_p = np.array([1.0, 3.0**-2, 2.0**-2])  # ranks 1, 3, 2 with 1/beta = 2
    expected = 0.75 * rank_p / rank_p.sum() + 0.25 * staleness / staleness.sum()
    np.testing.assert_allclose(replay_distribution(scores, staleness, beta=0.5, rho=0.25), expected)
    uniform_staleness = replay_distribution(scores, np.zeros(3), beta=0.5, rho=1.0)
    np.testing.assert_allclose(uniform_staleness, np.full(3, 1 / 3))


def _filled_buffer(returns: list[float]) -> PLRCurriculum:
    """A PLR whose buffer holds one level per return (inserted in order, no replays)."""
    params = {"replay_rate": 0.0, "buffer_size": len(returns), "value_hidden": (16,)}
    filler = make_curriculum("plr", MAZE, seed=0, params=params)
    for discounted_return in returns:
        context = filler.sample(1)[0]
        filler.observe(trajectory_episode(context, discounted_return))
    return filler


def test_high_score_levels_are_replayed_in_the_implied_proportion():
    filler = _filled_buffer([10.0, 20.0, 30.0, 40.0, 50.0])
    assert np.all(np.diff(filler.scores) > 0)  # MaxMC score follows the return (value net ~ 0)
    params = {"replay_rate": 1.0, "buffer_size": 5, "value_hidden": (16,)}
    replayer = make_curriculum("plr", MAZE, seed=1, params=params)
    replayer.load_state_dict(filler.state_dict())
    draws = 20_000
    contexts = replayer.sample(draws)
    slot_of = {tuple(level): k for k, level in enumerate(replayer.levels)}
    counts = np.bincount([slot_of[tuple(c)] for c in contexts], minlength=5)
    expected = replay_distribution(replayer.scores, replayer.staleness, beta=0.15, rho=0.45)
    sigma = np.sqrt(draws * expected * (1 - expected))
    assert np.all(np.abs(counts - draws * expected) < 4 * sigma + 1), (counts, draws * expected)
    assert counts.argmax() == 4 and counts[4] > 2 * counts[0]  # best level dominates the worst one


def test_new_level_replaces_the_lowest_score_level_only_if_it_scores_higher():
    curriculum = _filled_buffer([10.0, 20.0, 30.0])
    levels_before = curriculum.levels.copy()
    low = curriculum.sample(1)[0]
    curriculum.observe(trajectory_episode(low, discounted_return=1.0))
    np.testing.assert_array_equal(curriculum.levels, levels_before)
    high = curriculum.sample(1)[0]
    curriculum.observe(trajectory_episode(high, discounted_return=100.0))
    np.testing.assert_array_equal(curriculum.levels[0], high)
    assert curriculum.max_returns[0] == 100.0 and curriculum.staleness[0] == 0
    np.testing.assert_array_equal(curriculum.staleness[1:], [3.0, 2.0])


def test_gae_targets_bootstrap_only_on_truncation():
    rewards, values = np.array([1.0, 2.0]), np.array([0.5, 1.0, 4.0])
    gamma, lam = 0.9, 0.5
    terminal = gae_value_targets(rewards, values, truncated=False, gamma=gamma, lam=lam)
    delta1 = 2.0 - 1.0  # V(s_T) replaced by 0 at termination (fix D9)
    delta0 = 1.0 + gamma * 1.0 - 0.5
    np.testing.assert_allclose(terminal, [delta0 + gamma * lam * delta1 + 0.5, delta1 + 1.0])
    truncated = gae_value_targets(rewards, values, truncated=True, gamma=gamma, lam=lam)
    np.testing.assert_allclose(truncated[1], 2.0 + gamma * 4.0)


def test_value_network_trains_on_schedule_and_fits_its_targets():
    curriculum = make_curriculum("plr", MAZE, seed=3, params={"value_train_interval": 60, "value_hidden": (32, 32)})
    probe = trajectory_episode(np.array([0.0, 6.0, 0.75]), -4.0).observations
    error_before = np.abs(curriculum.value.predict(probe[:-1]) - (-4.0)).mean()
    for _ in range(40):
        context = curriculum.sample(1)[0]
        curriculum.observe(trajectory_episode(context, -4.0, length=5))
    assert curriculum.value_trainings == 3  # 200 steps: trained after steps 65, 125 and 185
    targets = gae_value_targets(-np.ones(5), np.zeros(6), False, 0.99, 0.95)
    error_after = np.abs(curriculum.value.predict(probe[:-1]) - targets).mean()
    assert error_after < error_before


def test_samples_stay_in_bounds_and_trajectory_curricula_say_so():
    curriculum = make_curriculum("plr", MAZE, seed=4, params={"value_hidden": (16,)})
    assert PLRCurriculum.needs_trajectories
    samples = run_episodes(curriculum, lambda c: trajectory_episode(c, -10.0 * c[2]), 60, batch=6)
    assert MAZE.space.bounds.contains(np.concatenate(samples)).all()


@pytest.mark.parametrize("fields, got", [
    ({}, "observations None and rewards None"),
    ({"observations": np.zeros((5, 5)), "rewards": np.zeros(5)}, "observations (5, 5) and rewards (5,)"),
    ({"observations": np.zeros((6, 2)), "rewards": np.zeros(5)}, "observations (6, 2) and rewards (5,)"),
])
def test_an_episode_without_its_steps_is_one_line_naming_what_to_pass(fields, got):
    """A user's own loop that ignores ``needs_trajectories``: the guide promises one line for bad input."""
    curriculum = make_curriculum("plr", MAZE, seed=4, params={"value_hidden": (16,)})
    with pytest.raises(UserError) as refused:
        curriculum.observe(episode(curriculum.sample(1)[0], **fields))
    assert str(refused.value) == (
        "curriculum 'plr' learns from every step: pass EpisodeResult(observations=..., rewards=...) with "
        "observations of shape (T+1, 5) (context appended, final observation included) and rewards of shape (T,), "
        f"got {got}; a loop records them when curriculum.needs_trajectories is True")
    assert curriculum.size == 0  # nothing learnt from it


def test_presets_follow_the_spec_tables():
    tasks = [curriculum_task(name) for name in env_names()]  # a family takes its settings from another env
    assert set(PRESETS) == {task.name for task in tasks if task.settings_from is None}
    assert {task.settings_from.name for task in tasks if task.settings_from is not None} <= set(PRESETS)
    assert build_config(PLRConfig, PRESETS, curriculum_task("push"), {}).value_hidden == (256, 256)
    goal = build_config(PLRConfig, PRESETS, curriculum_task("goal"), {})
    assert (goal.replay_rate, goal.buffer_size, goal.beta, goal.rho) == (0.55, 100, 0.15, 0.45)
    assert goal.value_hidden == (128, 128, 128)


def test_resume_continues_identically():
    def outcome(context, rng):
        return trajectory_episode(context, float(rng.normal()), length=int(rng.integers(2, 8)))

    params = {"buffer_size": 8, "value_train_interval": 40, "value_hidden": (16,)}
    assert_resume_matches(lambda seed: make_curriculum("plr", MAZE, seed, params), outcome, before=30, after=30)
