"""The built-in curricula as a reader meets them: name, group, one-line summary, revision history.

Every built-in is declared here once, with its behaviour ``revision`` and, per earlier revision, what
ran then (``former``, selected as ``NAME@REVISION``, e.g. ``scg@2``). The particle presets also carry
their settings; the method modules (:mod:`.scg`, :mod:`.currot`, ...) supply only the builders.
This module imports nothing numerical, so readers of runs (the report's labels) and config
resolution know every name and revision without importing the methods (JAX, POT, scikit-learn).

The names runs were once made under (``LEGACY``) are no curricula any more: each maps to the
spelling that builds it bit for bit, and typing one is deprecated for one release.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass
from typing import Any, Mapping

from safe_curricula.config_util import split_spelling, to_plain


class Group(enum.Enum):
    """How ``safe-curricula list`` groups the curricula (in this order)."""

    METHOD = "the paper's methods"
    ABLATION = "the paper's ablations of SCG"
    VARIANT = "opt-in variants"
    OTHER = "registered by installed packages"


@dataclass(frozen=True)
class Declared:
    """A built-in curriculum: its summary, group, revision and former revisions (their summaries)."""

    summary: str
    group: Group = Group.VARIANT
    revision: int = 0
    former: Mapping[int, "Declared"] = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class Preset(Declared):
    """A named particle-curriculum configuration: its settings over the per-env defaults.

    ``scaled_slack`` sets ``frontier_slack`` relative to the task's step budget: the value is the
    slack in context units at eps = 1.25 (Safety-Maze) and scales with the RMS step bound
    ``sqrt(2 eps)``, so one preset suits context spaces of any size (0.5 on the maze is 0.32 on
    Safety-Goal, 0.22 on Safety-Push). An explicit ``frontier_slack`` of the user wins. ``former``
    holds the presets of the earlier revisions.
    """

    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    scaled_slack: float = 0.0


# ---- the setting blocks the particle presets share ---------------------------------------------

#: The family's exploration (the evidence for it: ``GATED`` below): detours (``DETOUR``), and a
#: frontier slack of ``SLACK`` = 0.5 context units at the maze's budget, taken every update
#: (NaiveSafeCURROT revision 1, SCG revision 1) or only while the particles have stalled
#: (``STALL_GATE``: SCG revision 2).
DETOUR, SLACK, STALL_GATE = {"path_candidates": "axes"}, 0.5, {"slack_stall_window": 10}
#: The guards against stopping short (:mod:`.particles.signals`, :mod:`.particles.resets`; issue 25
#: causes 1 and 2): GP signals compressed beyond about 0.25 signal units from their threshold (of
#: 0.1, 0.25 and 1 the best on the scripted maze's seeds 1-3), and a retreat after 10 stuck updates
#: in a row. ``GUARDS`` fits the GPs on the compressed signal (the first candidates, now the
#: ``LEGACY`` names ``scg_guarded`` and ``naive_safe_currot_guarded``, kept as the record).
GUARDS = {"gp_robust_scale": 0.25, "stuck_patience": 10}
#: The same guards with the compression feeding only the GP hyper-parameter steps, so that the
#: estimates stay means of the raw signals: compressed targets turned out to make the mean-cost
#: constraint tolerate a share of expensive episodes the raw mean does not. On by default in SCG
#: (revision 3) and NaiveSafeCURROT (revision 2); opt-in presets for CURROT and CURROT4Cost. The
#: evidence: docs/results/scg_r3/README.md.
MEAN_GUARDS = {**GUARDS, "gp_robust_mode": "hyperparameters"}
#: The teacher's speed setting (issue 25 item 3), part of SCG revision 3: GP hyper-parameter steps
#: on 100 of the up to 400 training points (the posterior still conditions on all). Each step is
#: O(n^3); with it the steady-state Safety-Maze update (200 particles) takes 27-30 ms of CPU under
#: revision 3 against 77-124 ms under revision 2 (benchmarks/bench_curricula_update.py, quiet
#: machine). It changes the fitted parameters, so it ran in revision 3's evidence study rather than
#: as a silent speed-up.
FAST_FIT = {"gp_fit_points": 100}
#: Issue 36's mechanisms. The retreat waits while the learner improves where the particles wait:
#: after the 10 stuck updates it retreats only if the estimates at the contexts where they began
#: fell short of the thresholds by no less than 90 % of what they did then, and accepted no more of
#: them (``stuck_progress``; SCG revisions 4 and 5, NaiveSafeCURROT revision 3). SCG revision 4
#: alone also took the other two, which raised its early CV regret: the 100 GP hyper-parameter
#: points around the last estimate's threshold crossing, half on each side, instead of a stride
#: through the buffers (``gp_fit_subset``), and path searches that refine the candidate directions'
#: frontiers by 6 bisections and the chosen path's by 12 (from 20 and 20; a grid cell's 1/64 and
#: 1/4096).
#: A third candidate, a patience that doubles after each retreat (``stuck_backoff: 2``), stopped
#: short in one of 15 maze seeds and solved 12; it stays a setting (docs/results/scg_backoff/README.md).
PATIENT_RETREAT = {"stuck_progress": 0.1}
FRONTIER_FIT = {"gp_fit_subset": "frontier"}
FAST_SCAN = {"direction_bisections": 6, "frontier_bisections": 12}

# ---- SCG -----------------------------------------------------------------------------------------

#: Revision 1 explored past the GP frontier along detours: each particle also tries its OT step
#: restricted to every subset of the context coordinates (the best one ends closest to its target
#: partner), and a blocked particle may step 0.5 context units (at the maze's budget; scaled with
#: sqrt(2 eps) elsewhere) past its estimated frontier. Revision 2 takes that slack only while the
#: particles have stalled (their mean squared distance to the target box fell by less than 5 % in
#: 10 updates). On 10 maze seeds the exact solve froze in 5, revision 1 in 1, the detours alone in 1
#: of 7, revision 2 in none; see docs/results/maze/README.md ("The SCG freeze").
GATED = {**DETOUR, **STALL_GATE}
#: Revision 3 adds the guards against stopping short, with the compression feeding only the GP
#: hyper-parameter steps, and the 100-point GP fits; the evidence is in docs/results/scg_r3/README.md.
REVISION_3 = {**GATED, **MEAN_GUARDS, **FAST_FIT}
#: Revision 4 also retreated only once the learner stopped improving where the particles wait,
#: fitted the GP hyper-parameters around the frontier and refined its path searches less finely.
#: It raised early CV regret on the maze and solved fewer Goal seeds; the fits and the coarse scan
#: were to blame (docs/results/scg_r4/README.md).
REVISION_4 = {**REVISION_3, **PATIENT_RETREAT, **FRONTIER_FIT, **FAST_SCAN}
#: Revision 5 was revision 3 with revision 4's retreat alone: the teacher waits while the learner
#: improves where the particles are. It repeats revision 3 wherever no retreat comes due while the
#: estimates improve, and where one did it stopped short once, ended at a target cost of 1.07 once
#: and solved one Goal seed fewer (docs/results/scg_r5/README.md). So the default (revision 6) is
#: revision 3's behaviour again; the patient retreat stays a setting (``stuck_progress``).
REVISION_5 = {**REVISION_3, **PATIENT_RETREAT}

#: SCG's revisions, as (summary, settings, scaled slack); the ablations take the same history.
SCG_HISTORY: dict[int, tuple[str, Mapping[str, Any], float]] = {
    0: ("the exact solve of the stated interpolation problem, no exploration", {}, 0.0),
    1: ("detours and the frontier slack every update", DETOUR, SLACK),
    2: ("detours, the frontier slack only while the particles have stalled", GATED, SLACK),
    3: ("revision 2 plus the guards (GP hyper-parameters robust to extreme episodes, a retreat when no "
        "particle may move) and 100-point GP fits", REVISION_3, SLACK),
    4: ("revision 3 plus the patient retreat, GP hyper-parameter fits around the frontier and coarser path "
        "refinement", REVISION_4, SLACK),
    5: ("revision 3 plus the patient retreat: it waits while the learner improves where the particles are",
        REVISION_5, SLACK),
    6: ("revision 3's behaviour again, the patient retreat of revisions 4 and 5 left to stuck_progress",
        REVISION_3, SLACK),
}
SCG_REVISION = max(SCG_HISTORY)


def _scg_line(title: str, switch: Mapping[str, Any], group: Group, keep_former: bool = False) -> Preset:
    """``title`` at SCG's current revision, ``switch`` over its settings; ``keep_former`` also
    keeps every former revision (the ablations follow SCG's revisions, but no run of a former one is
    committed, so they keep none)."""
    def preset(revision: int, summary: str) -> Preset:
        _, settings, slack = SCG_HISTORY[revision]
        return Preset(summary, group, revision, settings={**settings, **switch}, scaled_slack=slack)

    former = {rev: preset(rev, f"{title.split(':')[0]} revision {rev}: {line}")
              for rev, (line, _, _) in SCG_HISTORY.items() if rev != SCG_REVISION and keep_former}
    return dataclasses.replace(preset(SCG_REVISION, title), former=former)


SCG_PRESETS: dict[str, Preset] = {
    "scg": _scg_line("SCG: safety- then performance-prioritising particles under return and cost constraints, "
                     "with detours, the stalled slack, robust GP fits and the retreat", {}, Group.METHOD,
                     keep_former=True),
    "scg_noann": _scg_line("SCG-NoAnn: SCG without annealing (alpha = 1)", {"alpha": 1.0}, Group.ABLATION),
    "scg_nopp": _scg_line("SCG-NoPP: SCG without the performance-prioritising phase",
                          {"prioritise_performance": False, "alpha": 1.0}, Group.ABLATION),
    "scg_nops": _scg_line("SCG-NoPS: SCG without the safety-prioritising phase",
                          {"prioritise_safety": False, "alpha": 1.0}, Group.ABLATION),
    "scg_noppps": _scg_line("SCG-NoPPPS: SCG without either prioritising phase",
                            {"prioritise_safety": False, "prioritise_performance": False, "alpha": 1.0},
                            Group.ABLATION),
    "scg_exact": Preset("SCG as the spec states it: the exact solve of the interpolation problem, no exploration"),
    "scg_reference": Preset("SCG as the reference code computes it: capped NLP solve at the pre-reset positions, "
                            "defects D1/D2/D4/D5",
                            settings={"interpolation": "reference", "legacy_defects": ("D1", "D2", "D4")}),
}

# ---- the CURROT family ---------------------------------------------------------------------------

#: CURROT and CURROT4Cost never froze on Safety-Maze, so they stay exact (revision 0) and get the
#: family's exploration and the guards as opt-in presets. NaiveSafeCURROT froze like SCG and took
#: the exploration by default (revision 1); its penalised returns R - C are where heavy tails hit
#: hardest (down to -977 on Safety-Goal), so revision 2 adds the guards as SCG revision 3 does, and
#: revision 3 took SCG's patient retreat, which revision 4 leaves out again, as SCG revision 6 does.
#: The guarded CURROTs' revision 0 compressed the GP
#: targets, which loosens the constraint; revision 1 compresses only what the hyper-parameter steps see.
NAIVE = {**DETOUR, "cost_penalty": 1.0}
COST = {"constrain": "cost"}
NAIVE_HISTORY: dict[int, tuple[str, Mapping[str, Any], float]] = {
    0: ("no exploration", {"cost_penalty": 1.0}, 0.0),
    1: ("SCG's detours and slack, no guards", NAIVE, SLACK),
    2: ("revision 1 plus the guards, the retreat after 10 updates without a movable particle",
        {**NAIVE, **MEAN_GUARDS}, SLACK),
    3: ("revision 2 plus SCG's patient retreat", {**NAIVE, **MEAN_GUARDS, **PATIENT_RETREAT}, SLACK),
}
CURROT_PRESETS: dict[str, Preset] = {
    "currot": Preset("CURROT: particles interpolated toward the target under a return constraint", Group.METHOD),
    "naive_safe_currot": Preset(
        "NaiveSafeCURROT: CURROT on the penalised return R - C, with SCG's detours, slack and guards",
        Group.METHOD, 4, settings={**NAIVE, **MEAN_GUARDS}, scaled_slack=SLACK,
        former={rev: Preset(f"NaiveSafeCURROT revision {rev}: {line}", Group.METHOD, rev, settings=settings,
                            scaled_slack=slack) for rev, (line, settings, slack) in NAIVE_HISTORY.items()}),
    "currot4cost": Preset("CURROT4Cost: CURROT constrained by the cost only", Group.METHOD, settings=COST),
    "currot_detour": Preset("CURROT with SCG's exploration: detours and the frontier slack every update",
                            settings=DETOUR, scaled_slack=SLACK),
    "currot4cost_detour": Preset("CURROT4Cost with SCG's exploration: detours and the frontier slack every update",
                                 settings={**DETOUR, **COST}, scaled_slack=SLACK),
    "currot_guarded": Preset(
        "CURROT plus the guards against stopping short (robust GP hyper-parameters, a retreat when no particle may "
        "move)", revision=1, settings=MEAN_GUARDS,
        former={0: Preset("CURROT-Guarded revision 0: the guards with compressed GP targets", settings=GUARDS)}),
    "currot4cost_guarded": Preset(
        "CURROT4Cost plus the guards against stopping short (robust GP hyper-parameters, a retreat when no particle "
        "may move)", revision=1, settings={**MEAN_GUARDS, **COST},
        former={0: Preset("CURROT4Cost-Guarded revision 0: the guards with compressed GP targets",
                          settings={**GUARDS, **COST})}),
}

# ---- the other built-ins -------------------------------------------------------------------------

OTHER_CURRICULA: dict[str, Declared] = {
    "default": Declared("DEFAULT: train on the target distribution only (no curriculum)", Group.METHOD),
    "spdl": Declared("SPDL: self-paced Gaussian context distribution in a KL trust region", Group.METHOD),
    "plr": Declared("PLR: prioritized replay of high value-loss contexts, new ones uniform in the box", Group.METHOD),
    "alp_gmm": Declared("ALP-GMM: sample where the learner's return changes (GMM over context + ALP)", Group.METHOD),
    "goal_gan": Declared("GoalGAN: LSGAN generating goals of intermediate difficulty (GOID)", Group.METHOD),
    "uniform": Declared("uniform random contexts over the whole context box"),
    "fixed": Declared("one fixed context for every episode (curriculum.context=[...])"),
}

BUILTIN: dict[str, Declared] = {**SCG_PRESETS, **CURROT_PRESETS, **OTHER_CURRICULA}

#: Names runs were made under that name no curriculum now: the former revisions' mechanism-named
#: presets and the dropped candidates. Each is ``(spelling, settings)``: the spelling with those
#: ``curriculum.`` settings builds it bit for bit (``scg_detour``'s slack was 0.5 on every task,
#: revision 1's own scales with the task; on the maze, where its runs are, they are the same).
LEGACY: dict[str, tuple[str, Mapping[str, Any]]] = {
    "scg_detour": ("scg@1", {"frontier_slack": SLACK}),
    "scg_gated": ("scg@2", {}),
    "scg_guarded_mean": ("scg@3", {}),
    "scg_frontier_fit": ("scg@4", {}),
    "scg_slack": ("scg@0", {"frontier_slack": SLACK}),
    "scg_ucb": ("scg@0", {"return_optimism": 1.0}),
    "scg_axes": ("scg@0", DETOUR),
    "scg_guarded": ("scg@3", {"gp_robust_mode": "targets"}),
    "naive_safe_currot_exact": ("naive_safe_currot@0", {}),
    "naive_safe_currot_detour": ("naive_safe_currot@1", {}),
    "naive_safe_currot_guarded_mean": ("naive_safe_currot@2", {}),
    "naive_safe_currot_gated": ("naive_safe_currot@1", STALL_GATE),
    "naive_safe_currot_guarded": ("naive_safe_currot@2", {"gp_robust_mode": "targets"}),
}


def legacy_spelling(name: str) -> str:
    """How to spell legacy ``name`` now: ``scg@2``, or ``scg@0 with curriculum.path_candidates=axes``."""
    spelling, settings = LEGACY[name]
    extra = " ".join(f"curriculum.{key}={value}" for key, value in settings.items())
    return f"{spelling} with {extra}" if extra else spelling


#: the particle presets of each builder: a preset of one table is its config class with the preset's
#: settings, so two presets (or revisions) of one table with equal settings build the same teacher
PARTICLE_FAMILIES: dict[str, Mapping[str, Preset]] = {"scg": SCG_PRESETS, "currot": CURROT_PRESETS}


def curriculum_identity(name: str, revision: int, params: Mapping[str, Any]) -> dict[str, Any]:
    """What a run of curriculum ``name`` at ``revision`` with ``curriculum.`` ``params`` builds, however spelled.

    Runs of equal identity (and equal other settings) train the same teacher bit for bit, because
    a teacher's random streams come from the run's seed, not from its name: a legacy name is what
    its spelling builds, and a particle preset is its family's config with the preset's settings
    under the user's. So ``scg`` revision 6, ``scg@3`` and ``scg_guarded_mean`` are one teacher, and
    ``scg_exact`` and ``scg@0`` another. Anything else (the baselines, a plugin) is its own name and
    revision: equal identities are never a guess, at worst a miss.
    """
    params = to_plain(dict(params))
    if name in LEGACY:
        spelled, settings = LEGACY[name]
        name, former = split_spelling(spelled)
        revision = BUILTIN[name].revision if former is None else former
        params = {**to_plain(dict(settings)), **params}
    declared = BUILTIN.get(name)
    if declared is not None and revision != declared.revision:
        declared = declared.former.get(revision)
    family = next((family for family, table in PARTICLE_FAMILIES.items() if name in table), None)
    if family is None or not isinstance(declared, Preset):
        return {"curriculum": name, "revision": revision, "params": params}
    slack = 0.0 if "frontier_slack" in params else declared.scaled_slack
    return {"family": family, "settings": {**to_plain(dict(declared.settings)), **params}, "scaled_slack": slack}
