"""A curriculum around any contextual Gymnasium env: the env side of "use it as a library".

:class:`CurriculumWrapper` (one env) and :class:`VectorCurriculumWrapper` (a ``gymnasium.vector``
env) sample a context from the curriculum at every reset, hand it to the env as
``reset(options={"context": c})``, add up each episode's return and cost (``reward`` and
``info["cost"]``; discounted with the task's gamma as well) and call ``curriculum.observe`` once the
episode ends, by termination or truncation. Your training loop stays as it is.

An episode cut short by a ``reset()`` of your own is not reported: the curriculum never learns from
a cut episode (the experiment loop does the same). The contract the env must keep is described in
:mod:`safe_curricula.envs.contract`; breaking it raises one :class:`~safe_curricula.errors.EnvContractError`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, VectorEnv, VectorWrapper

from safe_curricula.curricula.base import Curriculum
from safe_curricula.envs.contract import batched_signals, checked_context, env_label, reset_with_context, step_signals
from safe_curricula.errors import EnvContractError
from safe_curricula.experiment.episodes import EpisodeTracker, episode_result


class _Reporter:
    """The curriculum side shared by both wrappers: sample checked contexts, report finished episodes."""

    def __init__(self, curriculum: Curriculum, num_envs: int) -> None:
        self.curriculum = curriculum
        self.space = curriculum.task.space
        self.tracker = EpisodeTracker(num_envs, curriculum.task.gamma, curriculum.needs_trajectories)
        self.contexts = np.zeros((num_envs, self.space.dim))
        self.source = f"curriculum {type(curriculum).__name__}"

    def next_context(self, i: int) -> np.ndarray:
        self.contexts[i] = checked_context(self.curriculum.sample(1)[0], self.space, self.source)
        return self.contexts[i].copy()

    def report(self, i: int, truncated: bool) -> None:
        record = self.tracker.pop(i)
        record["context"], record["truncated"] = self.contexts[i].copy(), bool(truncated)
        self.curriculum.observe(episode_result(record))


def _refuse_context(options: dict[str, Any] | None) -> dict[str, Any]:
    options = dict(options or {})
    if "context" in options:
        raise EnvContractError("the curriculum chooses the context: reset the wrapper without options['context'] "
                               "(evaluate on given contexts with the unwrapped env, wrapper.env)")
    return options


class CurriculumWrapper(gym.Wrapper):
    """``CurriculumWrapper(env, curriculum)``: every episode of ``env`` gets a context from ``curriculum``
    and is reported to it when it ends.

    ``env`` must take ``reset(options={"context": c})`` and report ``info["cost"]`` and
    ``info["success"]`` at every step (optionally ``info["teacher_reward"]`` / ``["teacher_cost"]``).
    ``wrapper.context`` is the current episode's context.
    """

    def __init__(self, env: gym.Env, curriculum: Curriculum) -> None:
        super().__init__(env)
        self._reporter = _Reporter(curriculum, 1)
        self._label = env_label(env)
        self._checked = False
        self._running = False

    @property
    def curriculum(self) -> Curriculum:
        return self._reporter.curriculum

    @property
    def context(self) -> np.ndarray:
        return self._reporter.contexts[0].copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        extra = _refuse_context(options)
        context = self._reporter.next_context(0)
        obs, info = reset_with_context(self.env.reset, context, self._label, not self._checked, seed, extra)
        self._checked = self._running = True
        self._reporter.tracker.start(_row(obs), np.ones(1, dtype=bool))
        return obs, info

    def step(self, action: Any):
        if not self._running:
            raise EnvContractError("step() before reset() or after the episode ended: reset the CurriculumWrapper first")
        obs, reward, terminated, truncated, info = self.env.step(action)
        signals = step_signals(info, self._label)
        self._reporter.tracker.step(_row(obs), np.array([float(reward)]), {k: np.array([v]) for k, v in signals.items()})
        if terminated or truncated:
            self._running = False
            self._reporter.report(0, truncated)
        return obs, reward, terminated, truncated, info


class VectorCurriculumWrapper(VectorWrapper):
    """The vector form: each sub-env of a ``gymnasium.vector`` env gets its own curriculum context.

    Works in every autoreset mode of the vector env (``metadata["autoreset_mode"]``):

    * ``NEXT_STEP`` (Gymnasium's default): the env resets a finished sub-env during the next
      ``step`` without options; the wrapper then resets that sub-env again with a fresh context, so
      the observation you get for it starts the curriculum's episode (the env must accept a reset
      without a context, e.g. by drawing one itself).
    * ``SAME_STEP``: the same re-reset happens right after the finishing step; ``info["final_obs"]``
      and ``info["final_info"]`` are the env's, untouched.
    * ``DISABLED``: you reset finished sub-envs with ``reset(options={"reset_mask": mask})``; each
      masked sub-env gets a fresh context.

    Each sub-env is reset on its own (``reset_mask`` with one entry), because Gymnasium hands the
    same options to every sub-env a reset reaches.
    """

    def __init__(self, env: VectorEnv, curriculum: Curriculum) -> None:
        super().__init__(env)
        self.autoreset_mode = AutoresetMode(env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP))
        self._reporter = _Reporter(curriculum, self.num_envs)
        self._label = env_label(env)
        # options cross a process boundary in AsyncVectorEnv, so whether they were read cannot be seen
        self._watch = not isinstance(env.unwrapped, AsyncVectorEnv)
        self._pending = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: to be re-reset at the next step
        self._running = np.zeros(self.num_envs, dtype=bool)

    @property
    def curriculum(self) -> Curriculum:
        return self._reporter.curriculum

    @property
    def contexts(self) -> np.ndarray:
        """The context of every sub-env's current episode, shape (num_envs, d)."""
        return self._reporter.contexts.copy()

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        extra = _refuse_context(options)
        mask = extra.pop("reset_mask", None)
        if mask is not None:
            return self._reset_each(np.flatnonzero(mask), extra)
        context = self._reporter.next_context(0)
        obs, info = reset_with_context(self.env.reset, context, self._label, self._watch, seed, extra)
        self._watch = False
        self._started(np.array([0]), obs)
        if self.num_envs == 1:
            return obs, info
        obs, rest = self._reset_each(np.arange(1, self.num_envs), extra)
        return obs, _merge_infos(info, rest)

    def step(self, actions: Any):
        if not np.all(self._running | self._pending):
            raise EnvContractError("step() before reset() or with a finished sub-env (autoreset DISABLED): "
                                   "reset it first with reset(options={'reset_mask': mask})")
        obs, reward, terminated, truncated, info = self.env.step(actions)
        stepped = ~self._pending
        signals = batched_signals(info, stepped, self._label)
        self._reporter.tracker.step(_final_obs(obs, info), np.where(stepped, reward, 0.0), signals)
        if self._pending.any():
            obs, reset_info = self._reset_each(np.flatnonzero(self._pending), {})
            info = _merge_infos(info, reset_info)
        ended = (np.asarray(terminated) | np.asarray(truncated)) & stepped
        for i in np.flatnonzero(ended):
            self._reporter.report(i, truncated[i])
        self._running &= ~ended
        if ended.any() and self.autoreset_mode == AutoresetMode.SAME_STEP:
            obs, reset_info = self._reset_each(np.flatnonzero(ended), {})
            info = _merge_infos(info, reset_info)
        elif self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._pending = ended
        return obs, reward, terminated, truncated, info

    def _reset_each(self, indices: np.ndarray, extra: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
        """Reset the sub-envs ``indices`` one by one, each with its own fresh context."""
        obs, infos = None, {}
        for i in indices:
            one = np.zeros(self.num_envs, dtype=bool)
            one[i] = True
            context = self._reporter.next_context(i)
            obs, info = reset_with_context(self.env.reset, context, self._label, False, None, {**extra, "reset_mask": one})
            infos = _merge_infos(infos, info)
        self._started(indices, obs)
        return obs, infos

    def _started(self, indices: np.ndarray, obs: Any) -> None:
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[indices] = True
        self._reporter.tracker.start(np.asarray(obs), mask)
        self._running |= mask
        self._pending &= ~mask


def _row(obs: Any) -> np.ndarray:
    """One observation as a (1, k) row (the tracker keeps trajectories for curricula that want them)."""
    return np.asarray(obs, dtype=np.float64).reshape(1, -1)


def _merge_infos(first: dict[str, Any], second: dict[str, Any]) -> dict[str, Any]:
    """Vector infos of two partial resets/steps: each key's entries from whichever reported them."""
    merged = dict(first)
    for key, value in second.items():
        mask = second.get(f"_{key}")
        if key not in merged:
            merged[key] = value
        elif key.startswith("_"):
            merged[key] = np.asarray(merged[key]) | np.asarray(value)
        elif isinstance(value, dict):
            merged[key] = _merge_infos(merged[key], value)
        elif mask is not None:
            value = np.asarray(value)
            merged[key] = np.where(np.reshape(mask, (-1,) + (1,) * (value.ndim - 1)), value, merged[key])
        else:
            merged[key] = value
    return merged


def _final_obs(obs: Any, info: dict[str, Any]) -> np.ndarray:
    """The observations that end this step's episodes (SAME_STEP puts them in ``info["final_obs"]``)."""
    obs = np.asarray(obs)
    if "_final_obs" not in info:
        return obs
    final = np.array(obs, copy=True)
    for i in np.flatnonzero(info["_final_obs"]):
        final[i] = info["final_obs"][i]
    return final
