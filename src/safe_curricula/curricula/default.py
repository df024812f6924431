"""DEFAULT: no curriculum, every episode trains on a sample of the target distribution."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from safe_curricula.curricula.base import Curriculum, CurriculumTask, reject_params
from safe_curricula.curricula.registry import register_builtin


class DefaultCurriculum(Curriculum):
    """Samples the target box exactly (the reference Push sampler's inverted bounds are not kept)."""

    def sample(self, n: int) -> np.ndarray:
        return self.task.target.sample(self.rng, n)


@register_builtin("default")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> DefaultCurriculum:
    reject_params("default", params)
    return DefaultCurriculum(task, seed)
