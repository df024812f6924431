"""PID-Lagrangian (Stooke, Achiam & Abbeel, 2020): PPO-Lagrangian with a PID multiplier.

Plain Lagrangian updates integrate the cost error only, so lambda keeps growing until the cost is
already below the limit and the cost then oscillates around it; the proportional and derivative
terms of :class:`~safe_curricula.learners.multipliers.PIDMultiplier` damp that. The actor loss,
critics and schedule are PPO-Lagrangian's.
"""

from __future__ import annotations

from dataclasses import dataclass

from safe_curricula.learners.first_order import FirstOrderConfig
from safe_curricula.learners.multipliers import PIDConfig, PIDMultiplier
from safe_curricula.learners.ppo_lag import ClipConfig, ClippedPPO


@dataclass(frozen=True)
class PIDLagConfig(ClipConfig, PIDConfig, FirstOrderConfig):
    """PPO-Lagrangian's settings with PID gains in place of the multiplier's Adam lr and bound."""


class PIDLagrangian(ClippedPPO):
    name = "pid_lag"

    def _make_multiplier(self, cfg: PIDLagConfig) -> PIDMultiplier:
        return PIDMultiplier(cfg.lagrange_init, cfg, cfg.cost_limit)
