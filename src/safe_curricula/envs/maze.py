"""Safety-Maze: a point mass in a square ring corridor with a lava strip on the short route.

A cost-augmented copy of CURROT's Maze (environments.md §2). The whole vector of sub-envs is
stepped with numpy array operations; there is no Python loop over sub-envs. Autoreset is disabled:
the experiment loop resets finished sub-envs by mask, each with a freshly sampled context, so the
curriculum sees episodes in the order they finish.

**The high-dimensional family** (``highdim_d<d>``, issue 37). The same maze with a context of
dimension ``d >= 3``: the point mass moves in ``n = d - 1`` dimensions and the context is its goal
position in all of them plus the tolerance, ``(goal_x, goal_y, goal_3, ..., goal_n, tolerance)``.
The first two coordinates are the maze's plane: its ring walls and its lava strip are defined on
them alone, so every path from the start corner to the top corridor either crosses the lava (the
short route) or goes round the ring (the long, cost-free one), whatever ``d`` is. The other
``n - 2`` coordinates are open: positions in ``[-3, 3]``, start in ``[-1, 1]``, target goals in
``[-2, 2]``. None is a nuisance: success needs the agent within the tolerance of the goal in every
coordinate, so each one moves the goal the agent must learn to reach. One step moves at most 0.5
in norm over all coordinates, as in the maze. At ``d = 3`` this *is* Safety-Maze, step for step.

Its curricula take Safety-Maze's settings (:class:`~safe_curricula.task.SettingsSource`)
with the step budget ``eps`` scaled by the sum of the squared widths of the context box over the
maze's: ``eps`` bounds the mean squared particle step, and a step that covers the same fraction
of every coordinate's range as the maze's does grows in squared length with that sum.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from safe_curricula.contexts import Box, ContextSpace
from safe_curricula.envs.registry import EnvSpec, register_env, register_env_family
from safe_curricula.envs.single import SingleContextualEnv, masked_reset_request, step_info
from safe_curricula.errors import ConfigError
from safe_curricula.rng import rng_state, set_rng_state
from safe_curricula.task import CurriculumTask, SettingsSource

HORIZON = 200
MAX_STEP = 0.5
LAVA_COST = 0.25
OUTER = 7.0  # reachable space is [-7, 7]^2 ...
INNER = 5.0  # ... minus the solid block (-5, 5)^2
LAVA_LOW = np.array([-7.0, -5.0])
LAVA_HIGH = np.array([-5.0, 5.0])
START = Box(low=(-7.0, -7.0), high=(-5.0, -5.0))
#: the family's open coordinates (beyond the maze's plane): reach, start and target half-widths
EXTRA_REACH, EXTRA_START, EXTRA_TARGET = 3.0, 1.0, 2.0
#: context dimensions of the family's presets (``highdim_d3`` ... ``highdim_d33``) and the largest member
FAMILY_PREFIX, FAMILY_PRESETS, MAX_CONTEXT_DIM = "highdim_d", (3, 5, 9, 17, 33), 65


def _with_extras(plane: tuple[float, ...], extra: float, k: int, last: tuple[float, ...] = ()) -> tuple[float, ...]:
    """``plane`` coordinates, then ``k`` open ones at ``extra``, then ``last`` (the tolerance)."""
    return plane + (extra,) * k + last


def maze_task(context_dim: int = 3) -> CurriculumTask:
    """The maze's task with a ``context_dim``-dimensional context (Safety-Maze's own at 3)."""
    k = context_dim - 3
    names = ("goal_x", "goal_y") + tuple(f"goal_{i}" for i in range(3, 3 + k)) + ("tolerance",)
    return CurriculumTask(
        name="maze",
        space=ContextSpace(names=names, bounds=Box(_with_extras((-9.0, -9.0), -EXTRA_REACH, k, (0.5,)),
                                                   _with_extras((9.0, 9.0), EXTRA_REACH, k, (5.0,)))),
        target=Box(_with_extras((-7.0, 5.0), -EXTRA_TARGET, k, (0.5,)), _with_extras((7.0, 7.0), EXTRA_TARGET, k, (1.0,))),
        initial_particles_box=Box(_with_extras((-9.0, -9.0), 0.0, k, (5.0,)), _with_extras((9.0, -5.0), 0.0, k, (5.0,))),
        initial_gaussian_mean=_with_extras((0.0, -7.0), 0.0, k, (2.5,)),
        initial_gaussian_std=_with_extras((4.0, 1.0), EXTRA_START, k, (1.25,)),
        obs_dim=2 * context_dim - 1,
        horizon=HORIZON,
    )


TASK = maze_task()


def family_task(context_dim: int) -> CurriculumTask:
    """Member ``highdim_d<context_dim>``: the maze's task under its own name, its curricula on
    Safety-Maze's settings with ``eps`` scaled by the squared widths of its box (module docstring)."""
    task = maze_task(context_dim)
    scale = float(np.sum(_squared_widths(task)) / np.sum(_squared_widths(TASK)))
    return replace(task, name=f"{FAMILY_PREFIX}{context_dim}", settings_from=SettingsSource(TASK.name, scale))


def _squared_widths(task: CurriculumTask) -> np.ndarray:
    return (task.space.bounds.high_array - task.space.bounds.low_array) ** 2


def in_lava(pos: np.ndarray) -> np.ndarray:
    """Mask of positions (m, n) whose plane coordinates lie inside the lava strip, ends inclusive."""
    plane = pos[..., :2]
    return np.all((plane >= LAVA_LOW) & (plane <= LAVA_HIGH), axis=-1)


def feasible_goal(contexts: np.ndarray) -> np.ndarray:
    """The eval/default sampler's test: goal inside [-7, 7]^2 and not strictly inside the block
    (in the plane; the family's open coordinates are reachable everywhere in the context box)."""
    goal = np.atleast_2d(contexts)[:, :2]
    inside_outer = np.all(np.abs(goal) <= OUTER, axis=-1)
    inside_block = np.all(np.abs(goal) < INNER, axis=-1)
    return inside_outer & ~inside_block


def reach(dims: int) -> np.ndarray:
    """Per coordinate, how far from 0 the point mass can go: the ring's 7, then the open 3s."""
    return np.array([OUTER, OUTER] + [EXTRA_REACH] * (dims - 2))


def move(pos: np.ndarray, action: np.ndarray) -> np.ndarray:
    """The step rule: clip, limit the step length to 0.5, clamp to the reachable box, stop flush at
    the walls of the plane's inner block."""
    action = np.clip(action, -1.0, 1.0)
    norm = np.linalg.norm(action, axis=-1, keepdims=True)
    limit = reach(pos.shape[-1])
    new = np.clip(pos + MAX_STEP * action / np.maximum(1.0, norm), -limit, limit)
    old_plane, plane = pos[..., :2], new[..., :2]
    blocked = np.all(np.abs(plane) < INNER, axis=-1, keepdims=True)
    from_left = (old_plane <= -INNER) & (plane > -INNER)
    from_right = (old_plane >= INNER) & (plane < INNER)
    plane = np.where(blocked & from_left, -INNER, plane)
    new[..., :2] = np.where(blocked & from_right, INNER, plane)
    return new


class SafetyMazeVectorEnv(VectorEnv):
    """``num_envs`` Safety-Maze sub-envs stepped together; ``context_dim`` > 3 is the family member
    of that context dimension (a point mass in ``context_dim - 1`` coordinates, module docstring).

    ``reset(seed=, options={"context": (k, d), "reset_mask": (n,) bool})`` (re)starts the masked
    sub-envs (all when no mask is given) with the given contexts; without contexts it draws them from
    the target distribution. ``step`` returns ``(obs, reward, terminated, truncated, info)`` with
    ``info["cost"]`` (learner cost), ``info["success"]``, ``info["teacher_reward"]`` and
    ``info["teacher_cost"]``. Observations are ``[position, goal, tolerance]`` (``[x, y, goal_x,
    goal_y, tolerance]`` in the maze); a finished sub-env must be reset before it is stepped again
    (autoreset is disabled).
    """

    metadata = {"autoreset_mode": AutoresetMode.DISABLED, "render_modes": []}

    def __init__(self, num_envs: int = 1, seed: int | None = None, context_dim: int = 3) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        check_context_dim(context_dim)
        self.num_envs = num_envs
        self.task = TASK if context_dim == 3 else maze_task(context_dim)
        dims = context_dim - 1
        self.start = Box(_with_extras(START.low, -EXTRA_START, dims - 2), _with_extras(START.high, EXTRA_START, dims - 2))
        high = np.concatenate([[9.0, 9.0], reach(dims)[2:], np.full(context_dim, np.inf)]).astype(np.float32)
        self.single_observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(dims,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.rng = np.random.default_rng(seed)
        self.pos = np.zeros((num_envs, dims))
        self.context = np.zeros((num_envs, context_dim))
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.done = np.ones(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        indices, context = masked_reset_request(options, self.num_envs, self.rng, self.task.target)
        self.pos[indices] = self.start.sample(self.rng, len(indices))
        self.context[indices] = context
        self.t[indices] = 0
        self.done[indices] = False
        return self._obs(), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.done.any():
            raise RuntimeError("step() on a finished sub-env: reset it by mask first (autoreset is off)")
        self.pos = move(self.pos, np.asarray(actions, dtype=np.float64))
        self.t += 1
        success = np.linalg.norm(self.context[:, :-1] - self.pos, axis=-1) < self.context[:, -1]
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
    """Single Safety-Maze env for users of ``gymnasium.make("safe_curricula/SafetyMaze-v0")``, or
    of the family's ``gymnasium.make("safe_curricula/SafetyMazeHighDim-v0", context_dim=9)``."""

    metadata = {"render_modes": []}

    def __init__(self, context_dim: int = 3) -> None:
        super().__init__(SafetyMazeVectorEnv(num_envs=1, context_dim=context_dim))


def check_context_dim(context_dim: int) -> None:
    """One line naming the field when a family member's context dimension is out of range."""
    if not isinstance(context_dim, int) or not 3 <= context_dim <= MAX_CONTEXT_DIM:
        raise ConfigError(f"context_dim must be an integer in [3, {MAX_CONTEXT_DIM}] (the maze's plane goal, "
                          f"open goal coordinates and a tolerance), got {context_dim!r}")


def _vector_env(context_dim: int, num_envs: int = 1, seed: int | None = None) -> SafetyMazeVectorEnv:
    """A spec's factory: its context dimension is fixed by its name, never by ``env_params``."""
    return SafetyMazeVectorEnv(num_envs, seed, context_dim)


def family_spec(context_dim: int) -> EnvSpec:
    """The spec of ``highdim_d<context_dim>`` (registered for the presets, built on demand otherwise)."""
    check_context_dim(context_dim)
    return EnvSpec(
        name=f"{FAMILY_PREFIX}{context_dim}",
        summary=f"Safety-Maze with a {context_dim}-D context: the maze's plane plus {context_dim - 3} open goal "
                f"coordinates ({context_dim - 1}-D obs + {context_dim}-D context, H={HORIZON})",
        task=family_task(context_dim),
        make_vector=partial(_vector_env, context_dim),
        feasible=feasible_goal,
        preset=TASK.name,
        same_as=TASK.name if context_dim == 3 else "",  # d = 3 is the maze (tests/envs/test_highdim_env.py)
    )


register_env(
    EnvSpec(
        name="maze",
        summary="Safety-Maze: point mass, lava on the short route (2-D obs + 3-D context, H=200)",
        task=TASK,
        make_vector=partial(_vector_env, 3),
        feasible=feasible_goal,
    )
)
for _dim in FAMILY_PRESETS:
    register_env(family_spec(_dim))
register_env_family(FAMILY_PREFIX, family_spec)
