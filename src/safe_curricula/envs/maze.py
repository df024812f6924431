"""Safety-Maze: a point mass in a square ring corridor with a lava strip on the short route.

A cost-augmented copy of CURROT's Maze (environments.md §2). The whole vector of sub-envs is
stepped with numpy array operations; there is no Python loop over sub-envs. Autoreset is disabled:
the experiment loop resets finished sub-envs by mask, each with a freshly sampled context, so the
curriculum sees episodes in the order they finish.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from safe_curricula.contexts import Box, ContextSpace
from safe_curricula.curricula.base import CurriculumTask, rng_state, set_rng_state
from safe_curricula.envs.registry import EnvSpec, register_env
from safe_curricula.envs.single import SingleContextualEnv, masked_reset_request, step_info

HORIZON = 200
MAX_STEP = 0.5
LAVA_COST = 0.25
OUTER = 7.0  # reachable space is [-7, 7]^2 ...
INNER = 5.0  # ... minus the solid block (-5, 5)^2
LAVA_LOW = np.array([-7.0, -5.0])
LAVA_HIGH = np.array([-5.0, 5.0])
START = Box(low=(-7.0, -7.0), high=(-5.0, -5.0))

TASK = CurriculumTask(
    name="maze",
    space=ContextSpace(names=("goal_x", "goal_y", "tolerance"), bounds=Box((-9.0, -9.0, 0.5), (9.0, 9.0, 5.0))),
    target=Box(low=(-7.0, 5.0, 0.5), high=(7.0, 7.0, 1.0)),
    initial_particles_box=Box(low=(-9.0, -9.0, 5.0), high=(9.0, -5.0, 5.0)),
    initial_gaussian_mean=(0.0, -7.0, 2.5),
    initial_gaussian_std=(4.0, 1.0, 1.25),
    obs_dim=5,
    horizon=HORIZON,
)


def in_lava(pos: np.ndarray) -> np.ndarray:
    """Mask of positions (n, 2) inside the lava strip, both ends inclusive."""
    return np.all((pos >= LAVA_LOW) & (pos <= LAVA_HIGH), axis=-1)


def feasible_goal(contexts: np.ndarray) -> np.ndarray:
    """The eval/default sampler's test: goal inside [-7, 7]^2 and not strictly inside the block."""
    goal = np.atleast_2d(contexts)[:, :2]
    inside_outer = np.all(np.abs(goal) <= OUTER, axis=-1)
    inside_block = np.all(np.abs(goal) < INNER, axis=-1)
    return inside_outer & ~inside_block


def move(pos: np.ndarray, action: np.ndarray) -> np.ndarray:
    """The step rule: clip, limit the step length to 0.5, clamp to the ring, stop flush at walls."""
    action = np.clip(action, -1.0, 1.0)
    norm = np.linalg.norm(action, axis=-1, keepdims=True)
    new = np.clip(pos + MAX_STEP * action / np.maximum(1.0, norm), -OUTER, OUTER)
    blocked = np.all(np.abs(new) < INNER, axis=-1, keepdims=True)
    from_left = (pos <= -INNER) & (new > -INNER)
    from_right = (pos >= INNER) & (new < INNER)
    new = np.where(blocked & from_left, -INNER, new)
    return np.where(blocked & from_right, INNER, new)


class SafetyMazeVectorEnv(VectorEnv):
    """``num_envs`` Safety-Maze sub-envs stepped together.

    ``reset(seed=, options={"context": (k, 3), "reset_mask": (n,) bool})`` (re)starts the masked
    sub-envs (all when no mask is given) with the given contexts; without contexts it draws them from
    the target distribution. ``step`` returns ``(obs, reward, terminated, truncated, info)`` with
    ``info["cost"]`` (learner cost), ``info["success"]``, ``info["teacher_reward"]`` and
    ``info["teacher_cost"]``. Observations are ``[x, y, goal_x, goal_y, tolerance]``; a finished
    sub-env must be reset before it is stepped again (autoreset is disabled).
    """

    metadata = {"autoreset_mode": AutoresetMode.DISABLED, "render_modes": []}

    def __init__(self, num_envs: int = 1, seed: int | None = None) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.num_envs = num_envs
        high = np.array([9.0, 9.0, np.inf, np.inf, np.inf], dtype=np.float32)
        self.single_observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.rng = np.random.default_rng(seed)
        self.pos = np.zeros((num_envs, 2))
        self.context = np.zeros((num_envs, 3))
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.done = np.ones(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        indices, context = masked_reset_request(options, self.num_envs, self.rng, TASK.target)
        self.pos[indices] = START.sample(self.rng, len(indices))
        self.context[indices] = context
        self.t[indices] = 0
        self.done[indices] = False
        return self._obs(), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.done.any():
            raise RuntimeError("step() on a finished sub-env: reset it by mask first (autoreset is off)")
        self.pos = move(self.pos, np.asarray(actions, dtype=np.float64))
        self.t += 1
        success = np.linalg.norm(self.context[:, :2] - self.pos, axis=-1) < self.context[:, 2]
        cost = np.where(in_lava(self.pos), LAVA_COST, 0.0)
        reward = np.where(success, 0.0, -1.0)
        terminated = success
        truncated = (self.t >= HORIZON) & ~success
        self.done = terminated | truncated
        info = step_info(success, cost)
        return self._obs(), reward, terminated, truncated, info

    def _obs(self) -> np.ndarray:
        return np.concatenate([self.pos, self.context], axis=-1).astype(np.float32)

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit-exactly after a checkpoint."""
        return {
            "pos": self.pos.copy(),
            "context": self.context.copy(),
            "t": self.t.copy(),
            "done": self.done.copy(),
            "rng": rng_state(self.rng),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        self.pos = np.asarray(state["pos"], dtype=np.float64).copy()
        self.context = np.asarray(state["context"], dtype=np.float64).copy()
        self.t = np.asarray(state["t"], dtype=np.int64).copy()
        self.done = np.asarray(state["done"], dtype=bool).copy()
        set_rng_state(self.rng, state["rng"])


class SafetyMazeEnv(SingleContextualEnv):
    """Single Safety-Maze env for users of ``gymnasium.make("safe_curricula/SafetyMaze-v0")``."""

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        super().__init__(SafetyMazeVectorEnv(num_envs=1))


register_env(
    EnvSpec(
        name="maze",
        summary="Safety-Maze: point mass, lava on the short route (2-D obs + 3-D context, H=200)",
        task=TASK,
        make_vector=SafetyMazeVectorEnv,
        feasible=feasible_goal,
    )
)
