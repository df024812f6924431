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
from safe_curricula.curricula.particles.presets import DETOUR, GUARDS, MEAN_GUARDS, PATIENT_RETREAT, SLACK, STALL_GATE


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
#: opt-in presets. NaiveSafeCURROT froze like SCG and took the exploration by default (revision 1,
#: now ``naive_safe_currot_detour``); its penalised returns R - C are where heavy tails hit hardest
#: (down to -977 on Safety-Goal), so revision 2 adds the guards as SCG revision 3 does (the
#: compression feeding only the GP hyper-parameter steps). The opt-in ``currot_guarded`` and
#: ``currot4cost_guarded`` took the same form in their revision 1 (revision 0 compressed the GP
#: targets, which loosens the constraint: ``gp_robust_mode=targets`` still runs it). Revision 3 takes
#: SCG's retreat (revisions 4 and 5), which waits while the learner improves (``PATIENT_RETREAT``).
NAIVE = {**DETOUR, "cost_penalty": 1.0}
CURROT_PRESETS: dict[str, Preset] = {
    "currot": Preset("CURROT: particles interpolated toward the target under a return constraint"),
    "currot_detour": Preset("CURROT with the revised SCG's detours and frontier slack", DETOUR, scaled_slack=SLACK),
    "currot_guarded": Preset("CURROT plus the guards against stopping short (GP hyper-parameters robust to extreme "
                             "episodes, a retreat when no particle may move)", MEAN_GUARDS, revision=1),
    "naive_safe_currot": Preset("NaiveSafeCURROT: CURROT on the penalised return R - C, with SCG's detours and slack, "
                                "a GP fit robust to extreme episodes and a retreat when no particle may move and the "
                                "learner stopped improving there", {**NAIVE, **MEAN_GUARDS, **PATIENT_RETREAT},
                                revision=3, scaled_slack=SLACK,
                                former={0: "naive_safe_currot_exact", 1: "naive_safe_currot_detour",
                                        2: "naive_safe_currot_guarded_mean"}),
    "naive_safe_currot_guarded_mean": Preset("NaiveSafeCURROT revision 2: revision 1 plus the guards, the retreat "
                                             "after 10 updates without a movable particle",
                                             {**NAIVE, **MEAN_GUARDS}, scaled_slack=SLACK),
    "naive_safe_currot_detour": Preset("NaiveSafeCURROT revision 1: SCG's detours and slack, no guards", NAIVE,
                                       scaled_slack=SLACK),
    "naive_safe_currot_gated": Preset("NaiveSafeCURROT candidate: SCG revision 2's exploration (detours, the slack only "
                                      "while stalled)", {**NAIVE, **STALL_GATE}, scaled_slack=SLACK),
    "naive_safe_currot_guarded": Preset("NaiveSafeCURROT candidate: revision 1 plus the guards with compressed GP "
                                        "targets (which loosen the constraint), a retreat when no particle may move",
                                        {**NAIVE, **GUARDS}, scaled_slack=SLACK),
    "naive_safe_currot_exact": Preset("NaiveSafeCURROT without exploration (naive_safe_currot before revision 1)",
                                      {"cost_penalty": 1.0}),
    "currot4cost": Preset("CURROT4Cost: CURROT constrained by the cost only", {"constrain": "cost"}),
    "currot4cost_detour": Preset("CURROT4Cost with the revised SCG's detours and frontier slack",
                                 {**DETOUR, "constrain": "cost"}, scaled_slack=SLACK),
    "currot4cost_guarded": Preset("CURROT4Cost plus the guards against stopping short (GP hyper-parameters robust to "
                                  "extreme episodes, a retreat when no particle may move)",
                                  {**MEAN_GUARDS, "constrain": "cost"}, revision=1),
}


register_particle_presets(CURROT_PRESETS, CurrotConfig, CURROT_DEFAULTS)
