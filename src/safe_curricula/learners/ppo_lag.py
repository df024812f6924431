"""PPO-Lagrangian (the paper's learner; OmniSafe 0.5.0 ``PPOLag``, experiments.md §2).

The first-order Lagrangian update (:mod:`first_order`) with PPO's clipped surrogate on the
penalised advantage and OmniSafe's Adam multiplier. PID-Lagrangian (:mod:`pid_lag`) is the same
learner with a PID multiplier rule instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

from safe_curricula.config_util import check
from safe_curricula.learners.first_order import FirstOrderConfig, FirstOrderLearner
from safe_curricula.learners.multipliers import AdamMultiplier, LagrangeConfig
from safe_curricula.learners.networks import gaussian_log_prob


@dataclass(frozen=True)
class ClipConfig:
    """Mixin: PPO's ratio clip."""

    clip_ratio: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        check(0 < self.clip_ratio < 1, "clip_ratio", "must be in (0, 1)")


@dataclass(frozen=True)
class PPOLagConfig(ClipConfig, LagrangeConfig, FirstOrderConfig):
    """Hyperparameters; defaults are the paper's Safety-Maze settings (experiments.md §2.3)."""


class ClippedPPO(FirstOrderLearner):
    """The clipped-surrogate actor loss, shared by PPO-Lagrangian and PID-Lagrangian."""

    def _actor_loss(self, params: jnp.ndarray, mb: dict[str, jnp.ndarray], wmean) -> jnp.ndarray:
        clip = self.cfg.clip_ratio
        mean, log_std = self._actor(params, mb["obs"])
        ratio = jnp.exp(gaussian_log_prob(mean, log_std, mb["actions"]) - mb["log_probs"])
        clipped = jnp.clip(ratio, 1 - clip, 1 + clip)
        surrogate = jnp.minimum(ratio * mb["advantages"], clipped * mb["advantages"])
        entropy = jnp.sum(log_std + 0.5 * jnp.log(2 * jnp.pi * jnp.e))
        return -wmean(surrogate) - self.cfg.entropy_coef * entropy


class PPOLagrangian(ClippedPPO):
    """The learner: ``init`` -> state; ``act`` / ``values`` / ``policy`` (jitted); ``update`` (one jit)."""

    name = "ppo_lag"

    def _make_multiplier(self, cfg: PPOLagConfig) -> AdamMultiplier:
        return AdamMultiplier(cfg.lagrange_init, cfg, cfg.cost_limit)
