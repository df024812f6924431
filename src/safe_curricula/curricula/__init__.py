"""Curriculum generators behind one protocol, and the registry that names them.

Variants of one mechanism (e.g. SCG ablations) are separate registry *entries* that configure the
same class, never copies of it.
"""

from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.registry import (
    curriculum_entries,
    curriculum_names,
    make_curriculum,
    register_curriculum,
)

__all__ = [
    "Curriculum",
    "CurriculumTask",
    "EpisodeResult",
    "curriculum_entries",
    "curriculum_names",
    "make_curriculum",
    "register_curriculum",
]
