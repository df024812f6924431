"""A user's single Gymnasium env behind the vector protocol the experiment loop speaks.

The loop resets finished sub-envs by mask with fresh contexts (autoreset disabled), reads
``info["cost"]``, ``info["success"]``, ``info["teacher_reward"]`` and ``info["teacher_cost"]`` as
arrays, and checkpoints the envs with ``get_state`` / ``set_state``. :class:`GymVectorEnv` gives any
env that keeps the contract of :mod:`safe_curricula.envs.contract` exactly that: it steps its
sub-envs in turn, ends an episode at the task's horizon (a truncation), and saves each sub-env with
its own ``get_state()`` / ``set_state()`` when it has them, else by pickling it (so a resumed run
continues bit-exactly with the env's RNG).
"""

from __future__ import annotations

import pickle
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from safe_curricula.envs.contract import SIGNALS, checked_context, env_label, reset_with_context, step_signals
from safe_curricula.envs.single import masked_reset_request
from safe_curricula.errors import EnvContractError
from safe_curricula.rng import rng_state, set_rng_state
from safe_curricula.task import CurriculumTask


def flat_size(env: gym.Env) -> int:
    """The length of the env's (flat Box) observation; other spaces get one clear error."""
    space = env.observation_space
    if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
        raise EnvContractError(f"env {env_label(env)}: the learner needs a flat Box observation space, got {space}")
    if not isinstance(env.action_space, gym.spaces.Box) or len(env.action_space.shape) != 1:
        raise EnvContractError(f"env {env_label(env)}: the learner needs a flat Box action space, got {env.action_space}")
    return int(space.shape[0])


def observation_size(make_env: Callable[..., gym.Env], task: CurriculumTask, observe_context: bool) -> int:
    """What the learner sees per step: the env's observation, plus the context if appended."""
    env = make_env()
    try:
        return flat_size(env) + (task.space.dim if observe_context else 0)
    finally:
        env.close()


class GymVectorEnv(VectorEnv):
    """``num_envs`` copies of ``make_env(**env_params)``, stepped in turn, autoreset disabled."""

    metadata = {"autoreset_mode": AutoresetMode.DISABLED, "render_modes": []}

    def __init__(self, make_env: Callable[..., gym.Env], task: CurriculumTask, num_envs: int = 1,
                 seed: int | None = None, observe_context: bool = False, **env_params: Any) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.envs = [make_env(**env_params) for _ in range(num_envs)]
        self.task = task
        self.num_envs = num_envs
        self.observe_context = observe_context
        self.label = env_label(self.envs[0])
        size = flat_size(self.envs[0]) + (task.space.dim if observe_context else 0)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.single_action_space = self.envs[0].action_space
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self.rng = np.random.default_rng(seed)
        self.obs = np.zeros((num_envs, size), dtype=np.float32)
        self.context = np.zeros((num_envs, task.space.dim))
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.done = np.ones(num_envs, dtype=bool)
        self.seeded = np.zeros(num_envs, dtype=bool)  # a sub-env is seeded at its first reset only
        self.checked = False
        _env_state(self.envs[0], self.label)  # cannot be checkpointed: say so now, not at the first checkpoint

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
            self.seeded[:] = False
        indices, contexts = masked_reset_request(options, self.num_envs, self.rng, self.task.target)
        for i, context in zip(indices, contexts):
            context = checked_context(context, self.task.space, "the reset request")
            env_seed = None if self.seeded[i] else int(self.rng.integers(2**31))
            obs, _ = reset_with_context(self.envs[i].reset, context, self.label, not self.checked, env_seed)
            self.checked = self.seeded[i] = True
            self.context[i], self.t[i], self.done[i] = context, 0, False
            self.obs[i] = self._observation(obs, i)
        return self.obs.copy(), {}

    def step(self, actions: np.ndarray):
        if self.done.any():
            raise RuntimeError("step() on a finished sub-env: reset it by mask first (autoreset is off)")
        reward = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        info = {key: np.zeros(self.num_envs, dtype=bool if key == "success" else np.float64) for key in SIGNALS}
        for i, env in enumerate(self.envs):
            obs, reward[i], terminated[i], truncated[i], step_info = env.step(actions[i])
            for key, value in step_signals(step_info, self.label).items():
                info[key][i] = value
            self.obs[i] = self._observation(obs, i)
        self.t += 1
        truncated |= (self.t >= self.task.horizon) & ~terminated
        self.done = terminated | truncated
        return self.obs.copy(), reward, terminated, truncated, info

    def _observation(self, obs: Any, i: int) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32).reshape(-1)
        return np.concatenate([obs, self.context[i].astype(np.float32)]) if self.observe_context else obs

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit-exactly after a checkpoint."""
        return {
            "envs": [_env_state(env, self.label) for env in self.envs],
            "obs": self.obs.copy(), "context": self.context.copy(), "t": self.t.copy(), "done": self.done.copy(),
            "seeded": self.seeded.copy(), "rng": rng_state(self.rng),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        for i, saved in enumerate(state["envs"]):
            self.envs[i] = _restore_env(self.envs[i], saved)
        self.obs = np.asarray(state["obs"], dtype=np.float32).copy()
        self.context = np.asarray(state["context"], dtype=np.float64).copy()
        self.t = np.asarray(state["t"], dtype=np.int64).copy()
        self.done = np.asarray(state["done"], dtype=bool).copy()
        self.seeded = np.asarray(state["seeded"], dtype=bool).copy()
        self.checked = True
        set_rng_state(self.rng, state["rng"])

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()


def _env_state(env: gym.Env, label: str) -> dict[str, Any]:
    """``{"state": env.unwrapped.get_state()}`` if the env has one, else ``{"pickle": bytes}``."""
    if hasattr(env.unwrapped, "get_state") and hasattr(env.unwrapped, "set_state"):
        return {"state": env.unwrapped.get_state()}
    try:
        return {"pickle": pickle.dumps(env)}
    except Exception as exc:  # noqa: BLE001 - any pickling failure means the same thing here
        raise EnvContractError(f"env {label} cannot be checkpointed: it has no get_state()/set_state() and "
                               f"pickling it failed ({type(exc).__name__}: {exc})") from None


def _restore_env(env: gym.Env, saved: dict[str, Any]) -> gym.Env:
    if "state" in saved:
        env.unwrapped.set_state(saved["state"])
        return env
    return pickle.loads(saved["pickle"])  # our own checksummed checkpoint, written by this run
