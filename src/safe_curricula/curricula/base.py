"""The curriculum protocol every method implements, and the episode record it learns from.

A curriculum proposes contexts (``sample``) and learns from finished episodes (``observe``). It knows
nothing about the learner: the experiment loop calls ``observe`` for every finished training episode,
in the order episodes finish, and the curriculum decides itself when it has enough to update.

The task description (:class:`~safe_curricula.task.CurriculumTask`) and the rng state helpers live
on the floor below, beside the context spaces, so that envs need not import the curricula; they
are re-exported here for code that imports them from this module.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from safe_curricula.errors import ConfigError
from safe_curricula.rng import rng_state, set_rng_state
from safe_curricula.task import CurriculumTask, SettingsSource

__all__ = ["Curriculum", "CurriculumTask", "EpisodeResult", "SettingsSource", "reject_params", "rng_state",
           "set_rng_state"]


@dataclass(frozen=True, kw_only=True)
class EpisodeResult:
    """Everything a curriculum may learn from one finished training episode.

    Only ``context``, ``success``, ``learner_return`` and ``learner_cost`` (the episode's
    undiscounted return and cost) are required; the rest default to what they are in every task of
    the paper (spec curricula.md §1.3): the teacher return is the success indicator, the teacher
    cost is the learner cost, and without a discount the discounted sums equal the plain ones.
    ``length`` 0 means "not recorded".

    ``teacher_return`` / ``teacher_cost`` are the undiscounted sums of the env's teacher signals
    (``info["teacher_reward"]`` / ``info["teacher_cost"]``). ``observations`` (T+1 rows, context
    appended, the final one included) and ``rewards`` (T learner rewards) are only filled for
    curricula that set ``needs_trajectories`` (PLR), because recording them costs time on every step.
    """

    context: np.ndarray
    success: bool
    learner_return: float
    learner_cost: float
    teacher_return: float | None = None
    teacher_cost: float | None = None
    learner_discounted_return: float | None = None
    learner_discounted_cost: float | None = None
    length: int = 0
    truncated: bool = False
    observations: np.ndarray | None = field(default=None, repr=False)
    rewards: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        context = np.asarray(self.context, dtype=np.float64)
        if context.ndim != 1:
            raise ValueError(f"EpisodeResult.context must be one context (a 1-D vector), got shape {context.shape}")
        derived = {
            "context": context,
            "teacher_return": float(self.success) if self.teacher_return is None else self.teacher_return,
            "teacher_cost": self.learner_cost if self.teacher_cost is None else self.teacher_cost,
            "learner_discounted_return": _default(self.learner_discounted_return, self.learner_return),
            "learner_discounted_cost": _default(self.learner_discounted_cost, self.learner_cost),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)


def _default(value: float | None, fallback: float) -> float:
    return fallback if value is None else value


class Curriculum(abc.ABC):
    """Protocol: ``sample`` / ``observe`` / ``state_dict`` / ``load_state_dict`` / ``diagnostics``.

    Subclasses keep *all* mutable state (including their ``numpy.random.Generator``) reachable from
    ``state_dict`` so that a run resumed from a checkpoint continues bit-exactly.
    """

    #: set by curricula that need per-step observations and rewards in :class:`EpisodeResult`.
    needs_trajectories: ClassVar[bool] = False

    def __init__(self, task: CurriculumTask, seed: int) -> None:
        self.task = task
        self.rng = np.random.default_rng(seed)

    @abc.abstractmethod
    def sample(self, n: int) -> np.ndarray:
        """Return ``n`` contexts, shape (n, d), each inside the context space."""

    def observe(self, episode: EpisodeResult) -> None:
        """Learn from one finished episode (default: nothing to learn)."""

    def state_dict(self) -> dict[str, Any]:
        """Full mutable state as plain arrays / numbers / nested dicts (subclasses extend it)."""
        return {"rng": rng_state(self.rng)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        set_rng_state(self.rng, state["rng"])

    def diagnostics(self) -> dict[str, Any]:
        """Small values worth logging (phase, thresholds, buffer fill, ...)."""
        return {}


def reject_params(name: str, params: dict[str, Any]) -> None:
    """For methods without parameters: refuse overrides instead of silently ignoring them."""
    if params:
        raise ConfigError(f"curriculum '{name}' takes no parameters, got: {', '.join(params)}")
