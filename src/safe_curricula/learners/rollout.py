"""Rollout storage and generalised advantage estimation for reward and cost alike."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np


@dataclass
class RolloutBuffer:
    """One epoch of transitions as (T, N, ...) arrays, filled step by step by the experiment loop.

    ``next_reward_value`` / ``next_cost_value`` hold the bootstrap value of the step's successor:
    ``V(s_{t+1})`` while an episode continues or was truncated (time-out or cut at the epoch end),
    and 0 after a true termination. The loop fills them once the successor's value is known.
    """

    obs: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    rewards: np.ndarray
    costs: np.ndarray
    reward_values: np.ndarray
    cost_values: np.ndarray
    next_reward_value: np.ndarray
    next_cost_value: np.ndarray
    episode_ends: np.ndarray

    @classmethod
    def allocate(cls, steps: int, num_envs: int, obs_dim: int, act_dim: int) -> "RolloutBuffer":
        def zeros(*shape: int, dtype=np.float32) -> np.ndarray:
            return np.zeros((steps, num_envs, *shape), dtype=dtype)

        return cls(
            obs=zeros(obs_dim),
            actions=zeros(act_dim),
            log_probs=zeros(),
            rewards=zeros(),
            costs=zeros(),
            reward_values=zeros(),
            cost_values=zeros(),
            next_reward_value=zeros(),
            next_cost_value=zeros(),
            episode_ends=zeros(dtype=bool),
        )


def gae(
    rewards: jnp.ndarray,
    values: jnp.ndarray,
    next_values: jnp.ndarray,
    episode_ends: jnp.ndarray,
    gamma: float,
    lam: float,
) -> jnp.ndarray:
    """GAE over (T, N) arrays; the trace is cut at episode ends, bootstrapping via ``next_values``."""
    deltas = rewards + gamma * next_values - values
    carry_on = gamma * lam * (1.0 - episode_ends.astype(jnp.float32))

    def backward(advantage, inputs):
        delta, cont = inputs
        advantage = delta + cont * advantage
        return advantage, advantage

    _, advantages = jax.lax.scan(backward, jnp.zeros_like(rewards[0]), (deltas, carry_on), reverse=True)
    return advantages


def successor_values(
    values: np.ndarray, last_values: np.ndarray, final_values: np.ndarray, episode_ends: np.ndarray, terminated: np.ndarray
) -> np.ndarray:
    """Bootstrap value of each step's successor state, (T, N).

    The next step's value while an episode goes on; ``last_values`` (of the observation after the
    epoch) where the epoch cuts an episode; ``final_values`` (V of the final observation) where an
    episode is truncated by the time limit; 0 where it truly terminated.
    """
    successor = np.concatenate([values[1:], last_values[None]], axis=0)
    successor = np.where(episode_ends, final_values, successor)
    return np.where(terminated, 0.0, successor).astype(values.dtype)
