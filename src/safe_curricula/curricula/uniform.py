"""Uniform random contexts over the whole context box ``[lb, ub]``."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from safe_curricula.curricula.base import Curriculum, CurriculumTask, reject_params
from safe_curricula.curricula.registry import register_builtin


class UniformCurriculum(Curriculum):
    def sample(self, n: int) -> np.ndarray:
        return self.task.space.bounds.sample(self.rng, n)


@register_builtin("uniform")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> UniformCurriculum:
    reject_params("uniform", params)
    return UniformCurriculum(task, seed)
