"""The particle teacher behind CURROT, its variants and SCG: one class, one module per mechanism.

Where each part of the spec (curricula.md §2) lives:

* §2.3 the update loop, :class:`ParticleCurriculum` and its diagnostics: :mod:`.teacher`
* §2.4-2.5 the success and fail buffers, phases and the final-phase update: :mod:`.buffers`
* §2.6 noisy sources, annealed resampling weights; the stall gate of the frontier slack:
  :mod:`.exploration`
* §2.7 GP estimates of the signals, their threshold margins, robust targets: :mod:`.signals`
  (the GP itself is :mod:`safe_curricula.curricula.gp`)
* §2.8 resets onto the sources, and the retreat when no particle may move: :mod:`.resets`
* §2.9 interpolation toward the target, exact and the reference's solve: :mod:`.interpolation`
  (§2.10 OT displacements: :mod:`safe_curricula.curricula.ot`)
* §2.11 hyper-parameters, signal rules, the reference defects of §9: :mod:`.config`
* presets and their registration: :mod:`.presets`; the methods' own configurations are
  :mod:`safe_curricula.curricula.currot` (§3) and :mod:`safe_curricula.curricula.scg`
"""

from safe_curricula.curricula.particles.buffers import Entries
from safe_curricula.curricula.particles.config import ParticleConfig, Phase, SignalRules
from safe_curricula.curricula.particles.presets import Preset, register_particle_presets
from safe_curricula.curricula.particles.signals import SignalEstimates
from safe_curricula.curricula.particles.teacher import MoveReport, ParticleCurriculum

__all__ = [
    "Entries",
    "MoveReport",
    "ParticleConfig",
    "ParticleCurriculum",
    "Phase",
    "Preset",
    "SignalEstimates",
    "SignalRules",
    "register_particle_presets",
]
