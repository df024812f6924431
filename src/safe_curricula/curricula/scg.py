"""SCG — Safe Curriculum Generation (the paper's method) and its ablations (spec curricula.md §2).

SCG is the CURROT mechanism (:class:`~safe_curricula.curricula.particles.ParticleCurriculum`)
constrained by both the estimated return and the estimated cost, with a success buffer that first
prioritises low-cost contexts (PS, phase P1), then high-return ones (PP, phase P2), and resampling
weights annealed between the two criteria over ``K_ann`` updates toward ``alpha`` (paper Eqs. 4-6).
Every switch the paper studies is a field of :class:`SCGConfig`; the ablations are presets, declared
with SCG's revisions in :mod:`safe_curricula.curricula.catalogue`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from safe_curricula.config_util import check
from safe_curricula.curricula.catalogue import SCG_PRESETS
from safe_curricula.curricula.particles import ParticleConfig, Phase, SignalRules, register_particle_presets


@dataclass(frozen=True, kw_only=True)
class SCGConfig(ParticleConfig):
    """SCG hyper-parameters [type ``constrained_wasserstein``; reference flags in brackets].

    ``delta_c`` is the paper's D-tilde: the P1 transition, the P3 success test and the
    per-particle cost bound of the interpolation all use it. ``alpha`` = 1 switches annealing off.
    """

    delta: float = 0.6  # [DELTA] return threshold
    delta_c: float  # [DELTA_CT] cost threshold D-tilde
    alpha: float  # [ATP] annealing target of the primary resampling weight
    cost_annealing_steps: int = 10  # [CAS] K_ann of P1
    return_annealing_steps: int = 10  # [RAS] K_ann of P2
    prioritise_safety: bool = True  # [PS] run the cost-prioritising phase P1
    prioritise_performance: bool = True  # [PP] run the performance-prioritising phase P2

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.delta_c >= 0, "delta_c", "must be >= 0")
        check(0.0 <= self.alpha <= 1.0, "alpha", "must be in [0, 1]")
        check(self.cost_annealing_steps >= 1, "cost_annealing_steps", "must be >= 1")
        check(self.return_annealing_steps >= 1, "return_annealing_steps", "must be >= 1")

    def rules(self) -> SignalRules:
        switches = ((Phase.COST, self.prioritise_safety), (Phase.RETURN, self.prioritise_performance))
        phases = tuple(phase for phase, enabled in switches if enabled)
        return SignalRules(
            delta=self.delta,
            delta_c=self.delta_c,
            priority_phases=phases,
            alpha=self.alpha,
            cost_annealing_steps=self.cost_annealing_steps,
            return_annealing_steps=self.return_annealing_steps,
        )


#: Per-env SCG values (spec §2.11, experiments.md §3.2, environments.md §6: Passage eps 0.5 and
#: alpha 0.75 as plotted; NoConflict plots SCG with eps 0.3).
SCG_DEFAULTS: dict[str, dict[str, Any]] = {
    "maze": {"num_particles": 200, "episodes_per_update": 40, "eps": 1.25, "delta_c": 0.25, "alpha": 1.0},
    "goal": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0, "alpha": 1.0},
    "goal_noconflict": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.3, "delta_c": 1.0, "alpha": 1.0},
    "passage": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0, "alpha": 0.75},
    "push": {"num_particles": 100, "episodes_per_update": 40, "eps": 0.25, "delta_c": 1.0, "alpha": 0.75},
}

register_particle_presets(SCG_PRESETS, SCGConfig, SCG_DEFAULTS)
