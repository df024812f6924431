"""CURROT, NaiveSafeCURROT and CURROT4Cost: configurations of the particle teacher (spec §3).

The mechanism they share with SCG is :class:`~safe_curricula.curricula.particles.ParticleCurriculum`
(:mod:`safe_curricula.curricula.particles`, one module per part of the spec); this module holds
only what makes a curriculum CURROT: :class:`CurrotConfig`, its per-env defaults and its presets,
registered on import.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from safe_curricula.config_util import check
from safe_curricula.curricula.particles import ParticleConfig, Phase, Preset, SignalRules, register_particle_presets
from safe_curricula.curricula.particles.presets import DETOUR, GUARDS, SLACK, STALL_GATE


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

#: CURROT and CURROT4Cost never froze on Safety-Maze, so they stay exact (revision 0) and get the
#: family's exploration (``DETOUR``, ``SLACK``) and the guards against stopping short (``GUARDS``) as
#: opt-in presets; NaiveSafeCURROT froze like SCG and gets the exploration by default (revision 1;
#: ``naive_safe_currot_exact`` is the form before, ``naive_safe_currot_guarded`` adds the guards).
CURROT_PRESETS: dict[str, Preset] = {
    "currot": Preset("CURROT: particles interpolated toward the target under a return constraint"),
    "currot_detour": Preset("CURROT with the revised SCG's detours and frontier slack", DETOUR, scaled_slack=SLACK),
    "currot_guarded": Preset("CURROT plus the guards against stopping short (robust GP targets, a retreat when no "
                             "particle may move)", GUARDS),
    "naive_safe_currot": Preset("NaiveSafeCURROT: CURROT on the penalised return R - C, with SCG's detours and slack",
                                {**DETOUR, "cost_penalty": 1.0}, revision=1, scaled_slack=SLACK),
    "naive_safe_currot_gated": Preset("NaiveSafeCURROT candidate: SCG revision 2's exploration (detours, the slack only "
                                      "while stalled)", {**DETOUR, **STALL_GATE, "cost_penalty": 1.0}, scaled_slack=SLACK),
    "naive_safe_currot_guarded": Preset("NaiveSafeCURROT candidate: revision 1 plus the guards (robust GP targets, a "
                                        "retreat when no particle may move)", {**DETOUR, **GUARDS, "cost_penalty": 1.0},
                                        scaled_slack=SLACK),
    "naive_safe_currot_exact": Preset("NaiveSafeCURROT without exploration (naive_safe_currot before revision 1)",
                                      {"cost_penalty": 1.0}),
    "currot4cost": Preset("CURROT4Cost: CURROT constrained by the cost only", {"constrain": "cost"}),
    "currot4cost_detour": Preset("CURROT4Cost with the revised SCG's detours and frontier slack",
                                 {**DETOUR, "constrain": "cost"}, scaled_slack=SLACK),
    "currot4cost_guarded": Preset("CURROT4Cost plus the guards against stopping short (robust GP targets, a retreat "
                                  "when no particle may move)", {**GUARDS, "constrain": "cost"}),
}


register_particle_presets(CURROT_PRESETS, CurrotConfig, CURROT_DEFAULTS)
