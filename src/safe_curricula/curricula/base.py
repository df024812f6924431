"""The curriculum protocol every method implements, and the episode record it learns from.

A curriculum proposes contexts (``sample``) and learns from finished episodes (``observe``). It knows
nothing about the learner: the experiment loop calls ``observe`` for every finished training episode,
in the order episodes finish, and the curriculum decides itself when it has enough to update.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from safe_curricula.contexts import Box, ContextSpace
from safe_curricula.errors import ConfigError


@dataclass(frozen=True)
class EpisodeResult:
    """Everything a curriculum may learn from one finished training episode.

    ``teacher_return`` / ``teacher_cost`` are the undiscounted sums of the env's teacher signals
    (``info["teacher_reward"]`` / ``info["teacher_cost"]``); for Safety-Maze the teacher return is
    the success indicator. ``observations`` (T+1 rows, context appended, the final one included)
    and ``rewards`` (T learner rewards) are only filled for curricula that set
    ``needs_trajectories`` (PLR), because recording them costs time on every step.
    """

    context: np.ndarray
    success: bool
    teacher_return: float
    teacher_cost: float
    learner_return: float
    learner_discounted_return: float
    learner_cost: float
    learner_discounted_cost: float
    length: int
    truncated: bool
    observations: np.ndarray | None = field(default=None, repr=False)
    rewards: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class CurriculumTask:
    """What a curriculum is told about the task: its context space and target distribution.

    ``initial_particles_box`` and ``initial_gaussian`` describe the per-env initial curriculum
    distribution (particle teachers / SPDL). ``obs_dim`` is the env observation size with the
    context appended (PLR's own value network needs it).
    """

    name: str
    space: ContextSpace
    target: Box
    initial_particles_box: Box
    initial_gaussian_mean: tuple[float, ...]
    initial_gaussian_std: tuple[float, ...]
    obs_dim: int
    horizon: int
    gamma: float = 0.99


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


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A ``numpy.random.Generator`` state as a JSON-safe dict (128-bit integers as strings)."""
    return _stringify_ints(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    rng.bit_generator.state = _parse_ints(state)


def _stringify_ints(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _stringify_ints(v) for k, v in value.items()}
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return f"int:{value}"
    return value


def _parse_ints(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _parse_ints(v) for k, v in value.items()}
    if isinstance(value, str) and value.startswith("int:"):
        return int(value[4:])
    return value


def reject_params(name: str, params: dict[str, Any]) -> None:
    """For methods without parameters: refuse overrides instead of silently ignoring them."""
    if params:
        raise ConfigError(f"curriculum '{name}' takes no parameters, got: {', '.join(params)}")
