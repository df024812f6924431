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


@dataclass(frozen=True)
class SettingsSource:
    """The curriculum settings of a task that generalises a built-in one (a member of an env family).

    Methods take the per-env preset of the built-in task ``name`` (e.g. Safety-Maze's 200 particles,
    ``delta_c`` 0.25) instead of the box-scaled defaults of a user's task, with one change: the step
    budget ``eps`` (a bound on the mean squared particle step) is multiplied by ``eps_scale``, which
    the family derives from its own context box (see :mod:`safe_curricula.envs.maze`).
    """

    name: str
    eps_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.eps_scale > 0:
            raise ValueError(f"SettingsSource.eps_scale must be > 0, got {self.eps_scale}")


@dataclass(frozen=True, kw_only=True)
class CurriculumTask:
    """What a curriculum is told about the task: its context space and target distribution.

    Only ``space`` and ``target`` are required; every other field has a default derived from them:

    * ``initial_particles_box`` (where particle teachers start): the whole context box, as in the
      CURROT paper's point-mass task (spec curricula.md §3.5) — without knowing which contexts are
      easy, a teacher must start everywhere.
    * ``initial_gaussian_mean`` / ``initial_gaussian_std`` (SPDL's initial distribution): the centre
      of ``initial_particles_box`` and a quarter of the context box's width per dimension — exactly
      the CURROT paper's point-mass setting (mean (0, 4.25), std (2, 1.875) on (-4, 0.5)-(4, 8)).
    * ``obs_dim`` (observation size with the context appended; PLR's value network and the learner
      need it): ``None`` (unknown) until an env is attached, e.g. by ``EnvSpec.from_env``.
    * ``horizon`` (longest episode; evaluation and the env adapter stop an episode there): 1000,
      Gymnasium's usual time limit and the Car tasks' horizon.
    * ``gamma`` 0.99 (the paper's discount); ``name`` ``"custom"`` (the built-in envs' names select
      their presets, see :mod:`safe_curricula.curricula.task_defaults`).
    * ``settings_from`` (:class:`SettingsSource`): ``None``, or the built-in task whose presets a
      family member's curricula take when its own ``name`` has none.
    """

    name: str = "custom"
    space: ContextSpace
    target: Box
    initial_particles_box: Box | None = None
    initial_gaussian_mean: tuple[float, ...] | None = None
    initial_gaussian_std: tuple[float, ...] | None = None
    obs_dim: int | None = None
    horizon: int = 1000
    gamma: float = 0.99
    settings_from: SettingsSource | None = None

    def __post_init__(self) -> None:
        bounds = self.space.bounds
        width = bounds.high_array - bounds.low_array
        if not np.all(width > 0):
            raise ValueError(f"CurriculumTask.space {bounds} must have a positive width in every dimension")
        for name in ("target", "initial_particles_box"):
            box = getattr(self, name)
            if box is not None and (box.dim != bounds.dim or not _inside(box, bounds)):
                raise ValueError(f"CurriculumTask.{name} {box} must be a box inside the context space {bounds}")
        initial = self.initial_particles_box or bounds
        mean = (initial.low_array + initial.high_array) / 2 if self.initial_gaussian_mean is None else self.initial_gaussian_mean
        std = width / 4 if self.initial_gaussian_std is None else self.initial_gaussian_std
        object.__setattr__(self, "initial_particles_box", initial)
        object.__setattr__(self, "initial_gaussian_mean", tuple(float(v) for v in mean))
        object.__setattr__(self, "initial_gaussian_std", tuple(float(v) for v in std))
        for name in ("initial_gaussian_mean", "initial_gaussian_std"):
            if len(getattr(self, name)) != bounds.dim:
                raise ValueError(f"CurriculumTask.{name} must have {bounds.dim} values, one per context dimension")
        if not all(std > 0 for std in self.initial_gaussian_std):
            raise ValueError("CurriculumTask.initial_gaussian_std must be > 0 in every dimension")
        if self.horizon < 1 or (self.obs_dim is not None and self.obs_dim < 1):
            raise ValueError("CurriculumTask.horizon and obs_dim must be >= 1")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"CurriculumTask.gamma must be in (0, 1], got {self.gamma}")


def _inside(inner: Box, outer: Box) -> bool:
    return bool(np.all(inner.low_array >= outer.low_array) and np.all(inner.high_array <= outer.high_array))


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
