"""Running mean/variance observation normaliser (a pytree, updated inside jitted acting)."""

from __future__ import annotations

import flax.struct
import jax.numpy as jnp

STD_FLOOR = 1e-2
CLIP = 5.0


@flax.struct.dataclass
class RunningNorm:
    """Statistics over every observation seen in training (parallel Welford / Chan merge)."""

    mean: jnp.ndarray
    m2: jnp.ndarray
    count: jnp.ndarray

    @classmethod
    def create(cls, dim: int) -> "RunningNorm":
        return cls(jnp.zeros(dim), jnp.zeros(dim), jnp.zeros(()))

    def update(self, batch: jnp.ndarray) -> "RunningNorm":
        n = batch.shape[0]
        batch_mean = batch.mean(axis=0)
        batch_m2 = ((batch - batch_mean) ** 2).sum(axis=0)
        total = self.count + n
        delta = batch_mean - self.mean
        mean = self.mean + delta * n / total
        m2 = self.m2 + batch_m2 + delta**2 * self.count * n / total
        return RunningNorm(mean, m2, total)

    def normalize(self, obs: jnp.ndarray) -> jnp.ndarray:
        std = jnp.sqrt(self.m2 / jnp.maximum(self.count, 1.0))
        return jnp.clip((obs - self.mean) / jnp.maximum(std, STD_FLOOR), -CLIP, CLIP)
