"""Name -> builder registry of curricula (methods register themselves on import)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

from safe_curricula.curricula.base import Curriculum, CurriculumTask
from safe_curricula.errors import ConfigError

Builder = Callable[[CurriculumTask, int, Mapping[str, Any]], Curriculum]


@dataclass(frozen=True)
class CurriculumEntry:
    name: str
    summary: str
    build: Builder


_REGISTRY: dict[str, CurriculumEntry] = {}


def register_curriculum(name: str, summary: str) -> Callable[[Builder], Builder]:
    """Decorator: register ``build(task, seed, params) -> Curriculum`` under ``name``."""

    def decorator(build: Builder) -> Builder:
        if name in _REGISTRY:
            raise RuntimeError(f"curriculum '{name}' registered twice")
        _REGISTRY[name] = CurriculumEntry(name, summary, build)
        return build

    return decorator


def curriculum_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def curriculum_entries() -> list[CurriculumEntry]:
    _load_builtin()
    return [_REGISTRY[n] for n in sorted(_REGISTRY)]


def make_curriculum(
    name: str, task: CurriculumTask, seed: int, params: Mapping[str, Any] | None = None
) -> Curriculum:
    _load_builtin()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown curriculum '{name}' (known: {', '.join(sorted(_REGISTRY))})")
    return _REGISTRY[name].build(task, seed, dict(params or {}))


def _load_builtin() -> None:
    """Import the built-in method modules so their ``register_curriculum`` calls run."""
    from safe_curricula.curricula import builtin  # noqa: F401


