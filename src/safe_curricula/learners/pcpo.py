"""PCPO (Yang, Rosca, Narasimhan & Ramadge, 2020): projection-based constrained policy optimisation.

Two stages on the linearised problem of :mod:`trust_region`: the plain reward trust-region step
alpha x with alpha = sqrt(2 delta / q), then a projection of the result onto the linearised cost
constraint set {d : c + b.d <= 0}. The projection is in the KL metric by default (F^-1 b, as
OmniSafe's ``PCPO``), or in the L2 metric (b) with ``projection: l2``; either is a no-op when the
reward step already satisfies the constraint.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

from safe_curricula.config_util import check
from safe_curricula.learners.trust_region import LinearisedProblem, TrustRegionConfig, TrustRegionLearner

EPS = 1e-8


@dataclass(frozen=True)
class PCPOConfig(TrustRegionConfig):
    """The shared trust-region settings (App. F.3) plus the projection metric."""

    projection: str = "kl"

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.projection in ("kl", "l2"), "projection", "must be 'kl' or 'l2'")


class PCPO(TrustRegionLearner):
    name = "pcpo"

    def _direction(self, lp: LinearisedProblem):
        alpha = jnp.sqrt(2 * self.cfg.target_kl / (lp.q + EPS))
        if self.cfg.projection == "kl":
            towards, metric_norm = lp.p, lp.s  # F^-1 b and b.F^-1.b
        else:
            towards, metric_norm = lp.b, lp.b @ lp.b
        violation_after_reward_step = lp.c + alpha * (lp.b @ lp.x)
        coefficient = jnp.maximum(0.0, violation_after_reward_step / (metric_norm + EPS))
        direction = alpha * lp.x - coefficient * towards
        return direction, jnp.array(False), {"projection_coef": coefficient}
