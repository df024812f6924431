"""SCG — Safe Curriculum Generation (the paper's method) and its ablations (spec curricula.md §2).

SCG is the CURROT mechanism (:class:`~safe_curricula.curricula.particles.ParticleCurriculum`)
constrained by both the estimated return and the estimated cost, with a success buffer that first
prioritises low-cost contexts (PS, phase P1), then high-return ones (PP, phase P2), and resampling
weights annealed between the two criteria over ``K_ann`` updates toward ``alpha`` (paper Eqs. 4-6).
Every switch the paper studies is a field of :class:`SCGConfig`; the ablations are presets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from safe_curricula.config_util import check
from safe_curricula.curricula.particles import ParticleConfig, Phase, Preset, SignalRules, register_particle_presets
from safe_curricula.curricula.particles.presets import (
    DETOUR,
    FAST_FIT,
    FAST_SCAN,
    FRONTIER_FIT,
    GUARDS,
    MEAN_GUARDS,
    PATIENT_RETREAT,
    SLACK,
    STALL_GATE,
)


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

#: Revision 2 explores past the GP frontier along detours: each particle also tries its OT step
#: restricted to every subset of the context coordinates (the best one ends closest to its target
#: partner); and while the particles have stalled (their mean squared distance to the target box
#: fell by less than 5 % in 10 updates) a blocked particle may step 0.5 context units (at the maze's
#: budget; scaled with sqrt(2 eps) elsewhere) past its estimated frontier. On 10 maze seeds the exact
#: solve froze in 5, revision 1 (the slack every update) in 1, the detours alone in 1 of 7, the gated
#: slack in none; see docs/results/maze/README.md ("The SCG freeze"). ``DETOUR``, ``SLACK`` and
#: ``STALL_GATE`` live in :mod:`.particles.presets`.
GATED = {**DETOUR, **STALL_GATE}
#: Revision 3 adds the guards against stopping short, with the compression feeding only the GP
#: hyper-parameter steps, and the 100-point GP fits (``MEAN_GUARDS``, ``FAST_FIT``); the evidence
#: is in docs/results/scg_r3/README.md.
REVISION_3 = {**GATED, **MEAN_GUARDS, **FAST_FIT}
#: Revision 4 also retreated only once the learner stopped improving where the particles wait,
#: fitted the GP hyper-parameters around the frontier and refined its path searches less finely
#: (``PATIENT_RETREAT``, ``FRONTIER_FIT``, ``FAST_SCAN``). It raised early CV regret on the maze and
#: solved fewer Goal seeds; the fits and the coarse scan were to blame (docs/results/scg_r4/README.md).
REVISION_4 = {**REVISION_3, **PATIENT_RETREAT, **FRONTIER_FIT, **FAST_SCAN}
#: The default (revision 5) is revision 3 with revision 4's retreat alone: the teacher waits while
#: the learner improves where the particles are (docs/results/scg_r5/README.md). The ablations take
#: the same mechanisms, so that each differs from ``scg`` in its one switch.
REVISION_5 = {**REVISION_3, **PATIENT_RETREAT}

SCG_PRESETS: dict[str, Preset] = {
    "scg": Preset("SCG: safety- then performance-prioritising particle curriculum under return and cost "
                  "constraints, exploring along detours and past the estimated frontier while stalled, with GP "
                  "fits robust to extreme episodes, and a retreat when no particle may move and the learner stopped "
                  "improving there", REVISION_5, revision=5, scaled_slack=SLACK,
                  former={0: "scg_exact", 2: "scg_gated", 3: "scg_guarded_mean", 4: "scg_frontier_fit"}),
    "scg_exact": Preset("SCG, exact solve of the stated interpolation problem, no exploration (scg before revision 1)"),
    "scg_reference": Preset(
        "SCG as the reference code computes it: capped NLP solve at the pre-reset positions, defects D1/D2/D4/D5",
        {"interpolation": "reference", "legacy_defects": ("D1", "D2", "D4")},
    ),
    "scg_slack": Preset("SCG candidate: blocked particles step 0.5 context units past their frontier",
                        {"frontier_slack": 0.5}),
    "scg_detour": Preset("SCG candidate: coordinate-restricted paths plus 0.5 frontier slack (scg revision 1 on the maze)",
                         {**DETOUR, "frontier_slack": SLACK}),
    "scg_axes": Preset("SCG candidate: coordinate-restricted paths only, never past the estimated frontier", DETOUR),
    "scg_gated": Preset("SCG revision 2: coordinate-restricted paths, plus the frontier slack only while the "
                        "particles have stalled (under 5 % progress to the target in 10 updates)",
                        GATED, scaled_slack=SLACK),
    "scg_guarded": Preset("SCG candidate: revision 2 plus the guards against stopping short with compressed GP "
                          "targets (the estimate is the mean of the compressed signal, which loosens the cost "
                          "constraint), a retreat after 10 updates without a movable particle, GP fits on 100 points",
                          {**GATED, **GUARDS, **FAST_FIT}, scaled_slack=SLACK),
    "scg_guarded_mean": Preset("SCG revision 3 (its evidence study's name): scg_guarded with the compression "
                               "feeding only the GP hyper-parameter steps, so that every estimate stays a mean of "
                               "the raw signal", REVISION_3, scaled_slack=SLACK),
    "scg_frontier_fit": Preset("SCG revision 4: revision 5 with GP hyper-parameter fits around the frontier and "
                               "coarser path refinement", REVISION_4, scaled_slack=SLACK),
    "scg_ucb": Preset("SCG candidate: optimistic return constraint, GP mean + 1 std >= delta", {"return_optimism": 1.0}),
    "scg_noann": Preset("SCG-NoAnn: SCG without annealing (alpha = 1)", {**REVISION_5, "alpha": 1.0}, 5, SLACK),
    "scg_nopp": Preset("SCG-NoPP: SCG without the performance-prioritising phase",
                       {**REVISION_5, "prioritise_performance": False, "alpha": 1.0}, 5, SLACK),
    "scg_nops": Preset("SCG-NoPS: SCG without the safety-prioritising phase",
                       {**REVISION_5, "prioritise_safety": False, "alpha": 1.0}, 5, SLACK),
    "scg_noppps": Preset("SCG-NoPPPS: SCG without either prioritising phase",
                         {**REVISION_5, "prioritise_safety": False, "prioritise_performance": False, "alpha": 1.0},
                         5, SLACK),
}


register_particle_presets(SCG_PRESETS, SCGConfig, SCG_DEFAULTS)
