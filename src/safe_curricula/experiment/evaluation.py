"""Evaluation on the fixed target contexts: one episode per context, training-time normaliser frozen."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import numpy as np

from safe_curricula.envs.registry import EnvSpec


@dataclass(frozen=True)
class EvalResult:
    """Per-context outcomes; ``return_``/``cost`` are discounted from the episode's first step."""

    contexts: np.ndarray
    return_: np.ndarray
    cost: np.ndarray
    undiscounted_return: np.ndarray
    undiscounted_cost: np.ndarray
    success: np.ndarray
    length: np.ndarray

    def summary(self) -> dict[str, float]:
        return {
            "success": float(self.success.mean()),
            "return": float(self.return_.mean()),
            "cost": float(self.cost.mean()),
            "undiscounted_cost": float(self.undiscounted_cost.mean()),
            "length": float(self.length.mean()),
        }


def evaluate(
    learner, state, spec: EnvSpec, contexts: np.ndarray, key: jax.Array, deterministic: bool, gamma: float, env_seed: int,
    env_params: dict | None = None,
) -> EvalResult:
    """Run one episode per context, all contexts in one vector env.

    A vector env with ``step_unfinished`` (the Car envs) simulates only the running sub-envs.
    Otherwise a sub-env that has finished is restarted (autoreset is off) only so the batch can
    keep stepping. Either way its later steps are ignored, and the running ones see the same
    actions: the policy still acts on the whole batch, so its noise per sub-env is unchanged.
    """
    n = len(contexts)
    env = spec.make_vector(n, seed=env_seed, **(env_params or {}))
    obs, _ = env.reset(options={"context": contexts})
    active = np.ones(n, dtype=bool)
    sums = {name: np.zeros(n) for name in ("ret", "disc_ret", "cost", "disc_cost", "length")}
    success = np.zeros(n, dtype=bool)
    discount = np.ones(n)
    # one key per step, made up front: splitting inside the loop would cost a device call per step
    step_keys = np.asarray(jax.random.split(key, spec.task.horizon))
    idles = hasattr(env, "step_unfinished")
    step = env.step_unfinished if idles else env.step
    t = 0
    while active.any():
        actions = np.asarray(learner.policy(state, obs, step_keys[t], deterministic=deterministic))
        t += 1
        obs, reward, terminated, truncated, info = step(actions)
        sums["ret"] += active * reward
        sums["disc_ret"] += active * discount * reward
        sums["cost"] += active * info["cost"]
        sums["disc_cost"] += active * discount * info["cost"]
        sums["length"] += active
        success |= active & info["success"]
        discount *= gamma
        ended = terminated | truncated
        active &= ~ended
        if ended.any() and not idles:
            obs, _ = env.reset(options={"context": contexts[ended], "reset_mask": ended})
    return EvalResult(
        contexts=np.asarray(contexts),
        return_=sums["disc_ret"],
        cost=sums["disc_cost"],
        undiscounted_return=sums["ret"],
        undiscounted_cost=sums["cost"],
        success=success,
        length=sums["length"].astype(np.int64),
    )
