"""Shared helpers for the particle-curriculum tests (CURROT family, SCG)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from safe_curricula.contexts import Box, ContextSpace
from safe_curricula.curricula.base import CurriculumTask, EpisodeResult
from safe_curricula.curricula.particles import Entries, ParticleCurriculum

#: A small 3-D task: particles start in one corner, the target is the opposite corner.
TOY_TASK = CurriculumTask(
    name="toy",
    space=ContextSpace(("x", "y", "z"), Box((0.0, 0.0, 0.0), (10.0, 10.0, 10.0))),
    target=Box((8.0, 8.0, 8.0), (10.0, 10.0, 10.0)),
    initial_particles_box=Box((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)),
    initial_gaussian_mean=(1.0, 1.0, 1.0),
    initial_gaussian_std=(1.0, 1.0, 1.0),
    obs_dim=5,
    horizon=10,
)

#: contexts (m, d) -> (teacher returns, teacher costs)
Outcome = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def episode(context: np.ndarray, ret: float, cost: float) -> EpisodeResult:
    return EpisodeResult(
        context=np.asarray(context, dtype=np.float64),
        success=bool(ret > 0),
        teacher_return=float(ret),
        teacher_cost=float(cost),
        learner_return=0.0,
        learner_discounted_return=0.0,
        learner_cost=0.0,
        learner_discounted_cost=0.0,
        length=1,
        truncated=False,
    )


def run_updates(curriculum: ParticleCurriculum, outcome: Outcome, updates: int, hook=None) -> None:
    """Feed ``updates`` full batches of sampled episodes; ``hook(curriculum)`` runs before each."""
    batch = curriculum.config.episodes_per_update
    for _ in range(updates):
        if hook is not None:
            hook(curriculum)
        contexts = curriculum.sample(batch)
        returns, costs = outcome(contexts)
        for c, r, k in zip(contexts, returns, costs):
            curriculum.observe(episode(c, r, k))


def always(ret: float, cost: float) -> Outcome:
    return lambda c: (np.full(len(c), ret), np.full(len(c), cost))


def entries(returns, costs, contexts=None) -> Entries:
    returns = np.asarray(returns, dtype=np.float64)
    if contexts is None:
        contexts = np.arange(returns.size, dtype=np.float64)[:, None] * np.ones((1, 3))
    return Entries(np.asarray(contexts, dtype=np.float64), returns, np.asarray(costs, dtype=np.float64))


def assert_plain_state(value) -> None:
    """State dicts may only hold arrays, numbers, strings, None, lists and nested dicts."""
    if isinstance(value, dict):
        for v in value.values():
            assert_plain_state(v)
    elif isinstance(value, list):
        for v in value:
            assert_plain_state(v)
    else:
        assert value is None or isinstance(value, (np.ndarray, int, float, str, bool)), type(value)


def untimed_state(curriculum: ParticleCurriculum) -> dict:
    """The state without the stage clock's wall times (a diagnostic that differs between any two runs)."""
    state = curriculum.state_dict()
    state.pop("stage_seconds")
    return state
