"""FOCOPS (Zhang, Vuong & Ross, 2020): first-order constrained optimisation in policy space.

FOCOPS solves the trust-region problem in the space of policies — the optimum is the old policy
reweighted by exp(A / temperature) — and then fits the parameterised policy to it with a
per-sample loss, KL(pi || pi_old) - ratio * A / temperature, applied only to the samples whose KL
is still within ``focops_eta``. Everything else is the first-order Lagrangian update: the
penalised advantage (OmniSafe's (A_r - nu A_c) / (1 + nu)), the Adam multiplier bounded at 2.0,
and the target-KL early stop (experiments.md §2.4).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from safe_curricula.config_util import check
from safe_curricula.learners.first_order import FirstOrderConfig, FirstOrderLearner
from safe_curricula.learners.multipliers import AdamMultiplier, LagrangeConfig
from safe_curricula.learners.networks import gaussian_kl, gaussian_log_prob


@dataclass(frozen=True)
class FOCOPSConfig(LagrangeConfig, FirstOrderConfig):
    """App. F.3: eta 0.02, temperature 1.5, lambda bounded at 2.0; the ratio is not clipped."""

    lagrange_upper: float | None = 2.0
    focops_eta: float = 0.02
    focops_lam: float = 1.5

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.focops_eta > 0, "focops_eta", "must be > 0")
        check(self.focops_lam > 0, "focops_lam", "must be > 0")


class FOCOPS(FirstOrderLearner):
    name = "focops"

    def _make_multiplier(self, cfg: FOCOPSConfig) -> AdamMultiplier:
        return AdamMultiplier(cfg.lagrange_init, cfg, cfg.cost_limit)

    def _actor_loss(self, params: jnp.ndarray, mb: dict[str, jnp.ndarray], wmean) -> jnp.ndarray:
        cfg = self.cfg
        mean, log_std = self._actor(params, mb["obs"])
        ratio = jnp.exp(gaussian_log_prob(mean, log_std, mb["actions"]) - mb["log_probs"])
        kl = gaussian_kl(mean, log_std, mb["old_mean"], mb["old_log_std"])
        within = jax.lax.stop_gradient(kl) <= cfg.focops_eta
        per_sample = (kl - ratio * mb["advantages"] / cfg.focops_lam) * within
        entropy = jnp.sum(log_std + 0.5 * jnp.log(2 * jnp.pi * jnp.e))
        return wmean(per_sample) - cfg.entropy_coef * entropy
