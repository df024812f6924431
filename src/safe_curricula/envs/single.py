"""The reset protocol shared by the contextual vector envs, and their single-env adapter.

The vector envs are the fast path the experiment loop uses; the adapter serves users who want
``gymnasium.make(...)``. The context goes in at reset (``options={"context": (gx, gy, tol)}``); without
one it is drawn from the target distribution. ``info["cost"]`` carries the per-step cost.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from safe_curricula.contexts import Box


def masked_reset_request(
    options: dict[str, Any] | None, num_envs: int, rng: np.random.Generator, target: Box
) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the sub-envs to reset and their contexts, from ``reset(options=...)``.

    ``options["reset_mask"]`` selects sub-envs (default: all); ``options["context"]`` gives one
    context per selected sub-env (default: samples of the target distribution).
    """
    options = options or {}
    mask = np.asarray(options.get("reset_mask", np.ones(num_envs, dtype=bool)), dtype=bool)
    indices = np.flatnonzero(mask)
    context = options.get("context")
    if context is None:
        context = target.sample(rng, len(indices))
    context = np.asarray(context, dtype=np.float64).reshape(-1, target.dim)
    if len(context) != len(indices):
        raise ValueError(f"reset got {len(context)} contexts for {len(indices)} sub-envs to reset")
    return indices, context


def step_info(success: np.ndarray, cost: np.ndarray) -> dict[str, np.ndarray]:
    """The ``info`` of a vector step. In every task here the teacher's signals are the success
    indicator and the learner's own cost (environments.md §1)."""
    return {"cost": cost, "success": success, "teacher_reward": success.astype(np.float64), "teacher_cost": cost}


class SingleContextualEnv(gym.Env):
    def __init__(self, vector_env: Any) -> None:
        if vector_env.num_envs != 1:
            raise ValueError(f"a single env wraps a vector env of 1 sub-env, got {vector_env.num_envs}")
        self._vec = vector_env
        self.observation_space = vector_env.single_observation_space
        self.action_space = vector_env.single_action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        if "context" in options:
            options["context"] = np.asarray(options["context"], dtype=np.float64).reshape(1, -1)
        obs, info = self._vec.reset(seed=seed, options=options)
        return obs[0], info

    def step(self, action):
        obs, reward, terminated, truncated, info = self._vec.step(np.asarray(action).reshape(1, -1))
        single = {key: value[0].item() for key, value in info.items()}
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), single
