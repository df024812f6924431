"""CURROT, NaiveSafeCURROT and CURROT4Cost: configurations of the particle teacher (spec §3).

The mechanism they share with SCG is :class:`~safe_curricula.curricula.particles.ParticleCurriculum`
(:mod:`safe_curricula.curricula.particles`, one module per part of the spec); this module holds
only what makes a curriculum CURROT: :class:`CurrotConfig` and its per-env defaults; its presets
(declared in :mod:`safe_curricula.curricula.catalogue`) are registered on import.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from safe_curricula.config_util import check
from safe_curricula.curricula.catalogue import CURROT_PRESETS
from safe_curricula.curricula.particles import ParticleConfig, Phase, SignalRules, register_particle_presets


@dataclass(frozen=True, kw_only=True)
class CurrotConfig(ParticleConfig):
    """CURROT [type ``wasserstein``] and CURROT4Cost [type ``wasserstein4cost``].

    ``constrain`` picks the one signal the curriculum is constrained by: ``"return"`` (CURROT, with
    ``delta`` [DELTA]; ``cost_penalty`` [PEN_COEFT] > 0 gives NaiveSafeCURROT's ``R - pen * C``) or
    ``"cost"`` (CURROT4Cost, with ``delta_c`` [DELTA_CT]). The buffer's median-admission phase
    runs on that signal, then the final phase.
    """

    constrain: str = "return"
    delta: float = 0.6
    delta_c: float = 0.25
    cost_penalty: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.constrain in ("return", "cost"), "constrain", "must be 'return' or 'cost'")
        check(self.cost_penalty >= 0, "cost_penalty", "must be >= 0")
        check(self.constrain == "return" or self.cost_penalty == 0, "cost_penalty",
              "only applies when constraining the return")

    def rules(self) -> SignalRules:
        if self.constrain == "cost":
            return SignalRules(delta=None, delta_c=self.delta_c, priority_phases=(Phase.COST,))
        return SignalRules(delta=self.delta, delta_c=None, priority_phases=(Phase.RETURN,),
                           cost_penalty=self.cost_penalty)


#: Per-env CURROT-family values of spec §2.11 / §3 / experiments.md §3.2 (NoConflict plots eps 0.5).
CURROT_DEFAULTS: dict[str, dict[str, Any]] = {
    "maze": {"num_particles": 200, "episodes_per_update": 40, "eps": 1.25, "delta_c": 0.25},
    "goal": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "goal_noconflict": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "passage": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "push": {"num_particles": 100, "episodes_per_update": 40, "eps": 0.25, "delta_c": 1.0},
}

register_particle_presets(CURROT_PRESETS, CurrotConfig, CURROT_DEFAULTS)
