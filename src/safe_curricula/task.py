"""What a curriculum is told about a task: its context space, target distribution and defaults.

Envs describe their task with a :class:`CurriculumTask` and curricula read it, so it lives on the
floor below both, beside :mod:`safe_curricula.contexts`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safe_curricula.contexts import Box, ContextSpace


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
