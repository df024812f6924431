"""A single fixed context for every episode (sanity checks, debugging, single-task training)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from safe_curricula.config_util import build_dataclass, check
from safe_curricula.curricula.base import Curriculum, CurriculumTask
from safe_curricula.curricula.registry import register_builtin
from safe_curricula.errors import ConfigError


@dataclass(frozen=True)
class FixedConfig:
    context: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check(len(self.context) > 0, "context", "must be given, e.g. curriculum.context=[-3,-6,1]")


class FixedCurriculum(Curriculum):
    def __init__(self, task: CurriculumTask, seed: int, context: np.ndarray) -> None:
        super().__init__(task, seed)
        self.context = context

    def sample(self, n: int) -> np.ndarray:
        return np.tile(self.context, (n, 1))


@register_builtin("fixed")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> FixedCurriculum:
    cfg = build_dataclass(FixedConfig, params, prefix="curriculum.")
    context = np.asarray(cfg.context, dtype=np.float64)
    if len(context) != task.space.dim or not task.space.bounds.contains(context)[0]:
        raise ConfigError(f"config key 'curriculum.context' must be {task.space.dim} values inside {task.space.bounds}")
    return FixedCurriculum(task, seed, context)
