"""safe-curricula: safe curriculum learning for constrained RL.

``import safe_curricula`` registers every built-in env id with Gymnasium (``gymnasium.make(
"safe_curricula/SafetyMaze-v0")``) and imports neither JAX nor MuJoCo: the public names below are
loaded when first used.

Curricula: :func:`make_curriculum`, :func:`curriculum_names`, :func:`register_curriculum`,
:class:`Curriculum` (the protocol), :class:`EpisodeResult`, :class:`CurriculumTask`, :class:`Box`,
:class:`ContextSpace`. Envs: :class:`CurriculumWrapper` / :class:`VectorCurriculumWrapper` (a
curriculum around any contextual Gymnasium env), :class:`EnvSpec`, :func:`register_env` and
:func:`get_env_spec` (envs of the experiment loop, built-in or yours; ``get_env_spec("maze").task``
is Safety-Maze's task), :func:`train` (one run of the experiment loop), :class:`EnvContractError`.
See ``docs/guide.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

from safe_curricula.envs.registry import register_gym_envs

__version__ = "0.1.0"

#: public name -> the module that defines it (imported on first use)
_PUBLIC = {
    "Box": "safe_curricula.contexts",
    "ContextSpace": "safe_curricula.contexts",
    "Curriculum": "safe_curricula.curricula.base",
    "CurriculumTask": "safe_curricula.task",
    "EpisodeResult": "safe_curricula.curricula.base",
    "curriculum_names": "safe_curricula.curricula.registry",
    "make_curriculum": "safe_curricula.curricula.registry",
    "register_curriculum": "safe_curricula.curricula.registry",
    "CurriculumWrapper": "safe_curricula.wrappers",
    "VectorCurriculumWrapper": "safe_curricula.wrappers",
    "EnvSpec": "safe_curricula.envs.registry",
    "register_env": "safe_curricula.envs.registry",
    "get_env_spec": "safe_curricula.envs.registry",
    "EnvContractError": "safe_curricula.errors",
    "train": "safe_curricula.api",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(f"module 'safe_curricula' has no attribute '{name}'")
    value = getattr(importlib.import_module(_PUBLIC[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))


register_gym_envs()
