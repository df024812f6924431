"""Named configurations of the particle teacher: presets, and how they become registry entries.

A preset is a summary, a few settings over the per-env defaults of its config class and a behaviour
revision; :func:`register_particle_presets` turns a table of them into registered curricula.
CURROT's table is in :mod:`safe_curricula.curricula.currot`, SCG's in
:mod:`safe_curricula.curricula.scg`; the setting blocks both tables share are here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from safe_curricula.curricula.base import CurriculumTask
from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.particles.config import ParticleConfig
from safe_curricula.curricula.particles.teacher import ParticleCurriculum
from safe_curricula.curricula.registry import register_curriculum

#: The family's exploration (the evidence for it: ``GATED`` in scg.py): detours (``DETOUR``), and
#: a frontier slack of ``SLACK`` = 0.5 context units at the maze's budget, taken every update
#: (NaiveSafeCURROT revision 1, SCG revision 1) or only while the particles have stalled
#: (``STALL_GATE``: SCG revision 2).
DETOUR, SLACK, STALL_GATE = {"path_candidates": "axes"}, 0.5, {"slack_stall_window": 10}
#: The guards against stopping short (:mod:`.signals`, :mod:`.resets`; issue 25 causes 1 and 2): GP
#: signals compressed beyond about 0.25 signal units from their threshold (of 0.1, 0.25 and 1 the
#: best on the scripted maze's seeds 1-3), and a retreat after 10 stuck updates in a row. ``GUARDS``
#: fits the GPs on the compressed signal (the first candidates, ``scg_guarded`` and
#: ``naive_safe_currot_guarded``, kept as the record).
GUARDS = {"gp_robust_scale": 0.25, "stuck_patience": 10}
#: The same guards with the compression feeding only the GP hyper-parameter steps, so that the
#: estimates stay means of the raw signals (:mod:`.signals`): compressed targets turned out to make
#: the mean-cost constraint tolerate a share of expensive episodes the raw mean does not. On by
#: default in SCG (revision 3) and NaiveSafeCURROT (revision 2); opt-in presets for CURROT and
#: CURROT4Cost. The evidence: docs/results/scg_r3/README.md.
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
PATIENT_RETREAT = {"stuck_progress": 0.1}
FRONTIER_FIT = {"gp_fit_subset": "frontier"}
FAST_SCAN = {"direction_bisections": 6, "frontier_bisections": 12}

#: the step budget at which a preset's ``scaled_slack`` is given (Safety-Maze's eps).
SLACK_REFERENCE_EPS = 1.25


@dataclass(frozen=True)
class Preset:
    """A named particle-curriculum configuration: its summary, its settings over the per-env
    defaults, and its behaviour ``revision`` (bumped whenever the settings change what it does).

    ``scaled_slack`` sets ``frontier_slack`` relative to the task's step budget: the value is the
    slack in context units at eps = 1.25 (Safety-Maze) and scales with the RMS step bound
    ``sqrt(2 eps)``, so one preset suits context spaces of any size (0.5 on the maze is 0.32 on
    Safety-Goal, 0.22 on Safety-Push). An explicit ``frontier_slack`` of the user wins.
    ``former`` names the presets that reproduce earlier revisions (see ``register_curriculum``).
    """

    summary: str
    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    revision: int = 0
    scaled_slack: float = 0.0
    former: Mapping[int, str] = dataclasses.field(default_factory=dict)


def register_particle_presets(
    presets: Mapping[str, Preset],
    config_cls: type[ParticleConfig],
    defaults: Mapping[str, Mapping[str, Any]],
) -> None:
    """Register one builder per preset of ``config_cls``.

    A build merges the task's per-env ``defaults``, then the preset's settings, then the user's
    ``params`` (so users may override any field, including a preset's switches).
    """
    for name, preset in presets.items():
        register_curriculum(name, preset.summary, preset.revision, preset.former)(_preset_builder(config_cls, defaults, preset))


def _preset_builder(
    config_cls: type[ParticleConfig], defaults: Mapping[str, Mapping[str, Any]], preset: Preset
) -> Callable[[CurriculumTask, int, Mapping[str, Any]], ParticleCurriculum]:
    def build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> ParticleCurriculum:
        config = build_config(config_cls, defaults, task, {**preset.settings, **params})
        if preset.scaled_slack and "frontier_slack" not in params:
            slack = preset.scaled_slack * float(np.sqrt(config.eps / SLACK_REFERENCE_EPS))
            config = dataclasses.replace(config, frontier_slack=slack)
        return ParticleCurriculum(task, seed, config)

    return build
