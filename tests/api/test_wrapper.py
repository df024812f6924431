"""CurriculumWrapper and its vector form on a toy env, in every autoreset mode, and their errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from safe_curricula import (Box, ContextSpace, Curriculum, CurriculumTask, CurriculumWrapper, EnvContractError,
                            VectorCurriculumWrapper, get_env_spec, make_curriculum)

TASK = CurriculumTask(space=ContextSpace(("length", "cost"), Box((1.0, 0.0), (9.0, 1.0))), target=Box((8.0, 0.0), (9.0, 0.1)))


class Countdown(gym.Env):
    """Episodes of ``round(length)`` steps with reward 1 and cost ``cost`` per step; success at the end
    if ``length`` < 5, otherwise a time-out (truncation)."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(3,))
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.context = np.asarray(options["context"]) if options and "context" in options else np.array([3.0, 0.5])
        self.left = int(round(self.context[0]))
        return self._obs(), {}

    def step(self, action):
        self.left -= 1
        over = self.left == 0
        success = over and self.context[0] < 5
        return self._obs(), 1.0, success, over and not success, {"cost": float(self.context[1]), "success": success}

    def _obs(self):
        return np.array([self.left, *self.context], dtype=np.float32)


class Recorder(Curriculum):
    """Hands out a fixed cycle of contexts and keeps every episode it is shown."""

    def __init__(self, contexts):
        super().__init__(TASK, 0)
        self.cycle, self.handed, self.episodes = [np.asarray(c, float) for c in contexts], [], []

    def sample(self, n):
        rows = [self.cycle[(len(self.handed) + k) % len(self.cycle)] for k in range(n)]
        self.handed.extend(rows)
        return np.stack(rows)

    def observe(self, episode):
        self.episodes.append(episode)


def run(env, steps):
    env.reset(seed=0)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if np.ndim(terminated) == 0 and (terminated or truncated):
            env.reset()


def test_single_wrapper_reports_each_episode_with_its_context_return_and_cost():
    curriculum = Recorder([(2, 0.5), (6, 0.25)])
    run(CurriculumWrapper(Countdown(), curriculum), steps=2 + 6 + 2)
    first, second, third = curriculum.episodes
    assert first.context.tolist() == [2, 0.5] and first.success and not first.truncated
    assert (first.learner_return, first.learner_cost, first.length) == (2.0, 1.0, 2)
    assert first.learner_discounted_return == pytest.approx(1 + TASK.gamma)
    assert second.context.tolist() == [6, 0.25] and second.truncated and not second.success
    assert (second.learner_return, second.teacher_return, second.teacher_cost) == (6.0, 0.0, 1.5)
    assert third.context.tolist() == [2, 0.5]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_vector_wrapper_gives_every_sub_env_episode_a_curriculum_context(mode):
    curriculum = Recorder([(2, 0.5), (3, 0.0), (4, 0.25)])
    env = VectorCurriculumWrapper(SyncVectorEnv([Countdown, Countdown], autoreset_mode=mode), curriculum)
    obs, _ = env.reset(seed=0)
    assert obs[:, 1:].tolist() == [[2, 0.5], [3, 0.0]]
    finished = 0
    for _ in range(12):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        ended = terminated | truncated
        finished += int(ended.sum())
        if mode == AutoresetMode.DISABLED and ended.any():
            obs, _ = env.reset(options={"reset_mask": ended})
        assert np.allclose(obs[:, 1:], env.contexts)  # each sub-env runs the context it was handed
    assert len(curriculum.episodes) == finished >= 4  # every finished episode reported, once
    for episode in curriculum.episodes:  # ... after running exactly its own context's length and cost
        assert episode.length == round(episode.context[0]) == episode.learner_return
        assert episode.learner_cost == pytest.approx(episode.length * episode.context[1])


class NoContext(Countdown):
    def reset(self, *, seed=None, options=None):
        gym.Env.reset(self, seed=seed)
        self.context, self.left = np.array([3.0, 0.5]), 3
        return self._obs(), {}


class OldReset(Countdown):
    def reset(self, *, seed=None):
        return NoContext.reset(self, seed=seed)


class NoCost(Countdown):
    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, {"success": info["success"]}


@pytest.mark.parametrize("env_class, curriculum_contexts, message", [
    (NoContext, [(2, 0.5)], "env NoContext: reset() ignored options={'context': ...}"),
    (OldReset, [(2, 0.5)], "env OldReset: reset() does not accept options"),
    (Countdown, [(12, 0.5)], "gave a context outside the context space: length = 12 is not in [1, 9]"),
    (Countdown, [(2, 0.5, 1.0)], "gave a context of 3 values; the context space (length, cost) has 2"),
    (NoCost, [(2, 0.5)], "env NoCost: step() info has no 'cost'"),
])
def test_bad_input_gets_one_clear_error(env_class, curriculum_contexts, message):
    env = CurriculumWrapper(env_class(), Recorder(curriculum_contexts))
    with pytest.raises(EnvContractError) as error:
        env.reset()
        env.step(env.action_space.sample())
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_vector_wrapper_names_the_sub_env_without_info_keys_and_refuses_a_given_context():
    env = VectorCurriculumWrapper(SyncVectorEnv([Countdown, NoCost]), Recorder([(2, 0.5)]))
    env.reset()
    with pytest.raises(EnvContractError, match=r"\(sub-env 1\): step\(\) info has no 'cost'"):
        env.step(env.action_space.sample())
    with pytest.raises(EnvContractError, match="the curriculum chooses the context"):
        env.reset(options={"context": (2, 0.5)})


def test_scg_drives_the_registered_maze_through_gymnasium_make():
    curriculum = make_curriculum("scg", get_env_spec("maze").task, seed=0, params={"episodes_per_update": 5})
    env = CurriculumWrapper(gym.make("safe_curricula/SafetyMaze-v0"), curriculum)
    obs, _ = env.reset(seed=0)
    assert get_env_spec("maze").task.initial_particles_box.contains(env.context)[0]  # SCG starts there
    for _ in range(1200):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
            assert obs[2:].tolist() == pytest.approx(env.context.tolist(), abs=1e-6)
    assert curriculum.num_updates >= 1  # six episodes of 200 steps: the teacher updated on them


def test_vector_wrapper_over_subprocess_envs():
    curriculum = Recorder([(2, 0.5), (3, 0.0)])
    env = VectorCurriculumWrapper(gym.vector.AsyncVectorEnv([Countdown, Countdown], context="spawn"), curriculum)
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(8):
            obs, *_ = env.step(env.action_space.sample())
            assert np.allclose(obs[:, 1:], env.contexts)
    finally:
        env.close()
    assert len(curriculum.episodes) >= 4
