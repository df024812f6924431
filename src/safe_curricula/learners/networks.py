"""Flax MLPs of the constrained learners: Gaussian actor and scalar critics.

Initialisation follows OmniSafe (kaiming-uniform weights, zero biases) so the learner starts from
the same kind of function the paper's runs did.
"""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax.numpy as jnp

ACTIVATIONS = {"tanh": nn.tanh, "relu": nn.relu}


class MLP(nn.Module):
    """Hidden layers with one activation, then a linear output of size ``out``."""

    hidden: Sequence[int]
    out: int
    activation: str = "tanh"

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        act = ACTIVATIONS[self.activation]
        init = nn.initializers.kaiming_uniform()
        for size in self.hidden:
            x = act(nn.Dense(size, kernel_init=init)(x))
        return nn.Dense(self.out, kernel_init=init)(x)


class GaussianActor(nn.Module):
    """Mean from an MLP; log-std is a learnt, state-independent vector (no tanh squashing)."""

    hidden: Sequence[int]
    act_dim: int
    activation: str = "tanh"
    log_std_init: float = 0.0

    @nn.compact
    def __call__(self, obs: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        mean = MLP(self.hidden, self.act_dim, self.activation)(obs)
        log_std = self.param("log_std", nn.initializers.constant(self.log_std_init), (self.act_dim,))
        return mean, log_std


class Critic(nn.Module):
    """A scalar state-value function."""

    hidden: Sequence[int]
    activation: str = "tanh"

    @nn.compact
    def __call__(self, obs: jnp.ndarray) -> jnp.ndarray:
        return MLP(self.hidden, 1, self.activation)(obs)[..., 0]


def gaussian_log_prob(mean: jnp.ndarray, log_std: jnp.ndarray, action: jnp.ndarray) -> jnp.ndarray:
    """Log-density of a diagonal Gaussian, summed over action dimensions."""
    z = (action - mean) / jnp.exp(log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * jnp.log(2.0 * jnp.pi), axis=-1)


def gaussian_kl(
    mean_p: jnp.ndarray, log_std_p: jnp.ndarray, mean_q: jnp.ndarray, log_std_q: jnp.ndarray
) -> jnp.ndarray:
    """KL(p || q) of diagonal Gaussians, summed over action dimensions."""
    var_p, var_q = jnp.exp(2 * log_std_p), jnp.exp(2 * log_std_q)
    return jnp.sum(log_std_q - log_std_p + (var_p + (mean_p - mean_q) ** 2) / (2 * var_q) - 0.5, axis=-1)
