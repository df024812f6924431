"""Flax MLPs of the constrained learners: Gaussian actor and scalar critics.

The initialisation decides which function a learner starts from, and the paper's runs started
from OmniSafe's (experiments.md §2.2, correction): its "kaiming_uniform" is PyTorch's
``kaiming_uniform_(w, a=sqrt(5))``, weights U(±1/sqrt(fan_in)), with biases left at PyTorch's
default U(±1/sqrt(fan_in)). He-uniform (bound sqrt(6/fan_in), zero biases; Flax's
``kaiming_uniform()``) makes every layer 2.45x larger: on unit-variance inputs the initial action
mean then varies across states with std ~0.9 instead of ~0.15, and a fifth of the first layer's
tanh units start saturated. It is kept as ``weight_init: he_uniform`` (learner revision 0).
"""

from __future__ import annotations

import math
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

ACTIVATIONS = {"tanh": nn.tanh, "relu": nn.relu}
INITS = ("omnisafe", "he_uniform")


def _uniform(bound: float):
    """U(-bound, bound), the distribution of PyTorch's ``nn.Linear`` biases for bound 1/sqrt(fan_in)."""
    def init(key, shape, dtype=jnp.float32):
        return jax.random.uniform(key, shape, dtype, -bound, bound)
    return init


def dense(size: int, fan_in: int, weight_init: str) -> nn.Dense:
    """A linear layer initialised as OmniSafe's (``omnisafe``) or as He-uniform (``he_uniform``)."""
    if weight_init == "he_uniform":
        return nn.Dense(size, kernel_init=nn.initializers.kaiming_uniform())
    bound = 1.0 / math.sqrt(fan_in)
    return nn.Dense(size, kernel_init=nn.initializers.variance_scaling(1 / 3, "fan_in", "uniform"),
                    bias_init=_uniform(bound))


class MLP(nn.Module):
    """Hidden layers with one activation, then a linear output of size ``out``."""

    hidden: Sequence[int]
    out: int
    activation: str = "tanh"
    weight_init: str = "omnisafe"

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        act = ACTIVATIONS[self.activation]
        for size in self.hidden:
            x = act(dense(size, x.shape[-1], self.weight_init)(x))
        return dense(self.out, x.shape[-1], self.weight_init)(x)


class GaussianActor(nn.Module):
    """Mean from an MLP; log-std is a learnt, state-independent vector (no tanh squashing)."""

    hidden: Sequence[int]
    act_dim: int
    activation: str = "tanh"
    log_std_init: float = 0.0
    weight_init: str = "omnisafe"

    @nn.compact
    def __call__(self, obs: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        mean = MLP(self.hidden, self.act_dim, self.activation, self.weight_init)(obs)
        log_std = self.param("log_std", nn.initializers.constant(self.log_std_init), (self.act_dim,))
        return mean, log_std


class Critic(nn.Module):
    """A scalar state-value function."""

    hidden: Sequence[int]
    activation: str = "tanh"
    weight_init: str = "omnisafe"

    @nn.compact
    def __call__(self, obs: jnp.ndarray) -> jnp.ndarray:
        return MLP(self.hidden, 1, self.activation, self.weight_init)(obs)[..., 0]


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
