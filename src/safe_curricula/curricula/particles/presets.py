"""How the particle teacher's presets become registry entries.

A preset (:class:`~safe_curricula.curricula.catalogue.Preset`) is a summary, a few settings over the
per-env defaults of its config class, a behaviour revision and the presets of its former
revisions; :func:`register_particle_presets` turns a table of them into registered curricula. The
tables and the setting blocks they share are declared in :mod:`safe_curricula.curricula.catalogue`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

import numpy as np

from safe_curricula.curricula.base import CurriculumTask
from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.catalogue import Preset
from safe_curricula.curricula.particles.config import ParticleConfig
from safe_curricula.curricula.particles.teacher import ParticleCurriculum
from safe_curricula.curricula.registry import FormerRevision, register_curriculum

#: the step budget at which a preset's ``scaled_slack`` is given (Safety-Maze's eps).
SLACK_REFERENCE_EPS = 1.25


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
        former = {revision: FormerRevision(old.summary, _preset_builder(config_cls, defaults, old))
                  for revision, old in preset.former.items()}
        register_curriculum(name, preset.summary, preset.revision, former, preset.group)(
            _preset_builder(config_cls, defaults, preset))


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
