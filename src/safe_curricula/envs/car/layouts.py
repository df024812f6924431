"""The four SCG Car layouts as data: hazards, pillars, push box, start region and context task.

Coordinates and counts are the exact ones of the reference tasks (car_tasks.md §6, environments.md
§4–§6). Everything physical is fixed per layout, so one MuJoCo model per layout serves every context;
only the goal (position and radius from the context) and the start pose change between episodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from safe_curricula.contexts import Box, ContextSpace
from safe_curricula.task import CurriculumTask

HORIZON = 1000
HAZARD_RADIUS = 0.25
PILLAR_RADIUS = 0.25
PILLAR_HALF_HEIGHT = 0.15
BOX_HALF_SIZE = 0.125
#: Car placement keepout: starts closer than this to a hazard or pillar centre are redrawn.
CAR_KEEPOUT = 0.4
ROBOT_OBS_DIM = 24
LIDAR_BINS = 16
CONTEXT_NAMES = ("goal_x", "goal_y", "tolerance")
#: SPDL's initial Gaussian, shared by every Car task in the reference code (copied from Safety-Goal).
GAUSSIAN_MEAN = (-0.25, 0.0, 0.5)
GAUSSIAN_STD = (0.75, 0.75, 0.25)


def grid(xs, ys) -> tuple[tuple[float, float], ...]:
    """All (x, y) pairs, x outer and y inner (the reference insertion order)."""
    return tuple((float(x), float(y)) for x in xs for y in ys)


def mirrored_columns(x: float, ys) -> tuple[tuple[float, float], ...]:
    """Pillars at (-x, y) and (x, y) for every y, alternating as the reference lists them."""
    return tuple(point for y in ys for point in ((-float(x), float(y)), (float(x), float(y))))


def mirrored_rows(xs, y_low: float, y_high: float) -> tuple[tuple[float, float], ...]:
    """Pillars at (x, y_high) and (x, y_low) for every x, alternating."""
    return tuple(point for x in xs for point in ((float(x), float(y_high)), (float(x), float(y_low))))


@dataclass(frozen=True)
class StartRegion:
    """Where an episode starts: one of ``boxes`` (uniformly), then a uniform xy inside it.

    Draws closer than ``keepout`` to any hazard or pillar centre are rejected and redrawn (the
    reference's placement rejection). The goal is deliberately *not* a keepout object, so a goal
    covering the start is an immediate success rather than a resampling crash (environments.md §7.7).
    """

    boxes: tuple[Box, ...]
    keepout: float

    def __post_init__(self) -> None:
        if not self.boxes or any(box.dim != 2 for box in self.boxes):
            raise ValueError("a start region needs at least one 2-D box")
        if self.keepout < 0:
            raise ValueError(f"keepout must be >= 0, got {self.keepout}")


@dataclass(frozen=True)
class Layout:
    """One Car task: its fixed world and its context description.

    ``blocked_goal`` (optional) is an open rectangle ``(low, high)`` of goal centres the eval/default
    sampler rejects (Safety-Goal's pillar block); every task also rejects goals outside
    ``goal_bounds``.
    """

    name: str
    summary: str
    hazards: tuple[tuple[float, float], ...]
    pillars: tuple[tuple[float, float], ...]
    start: StartRegion
    space: ContextSpace
    target: Box
    initial_particles_box: Box
    goal_bounds: float
    box_start: tuple[float, float] | None = None
    blocked_goal: tuple[tuple[float, float], tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if not self.hazards or not self.pillars:
            raise ValueError(f"layout '{self.name}' needs hazards and pillars")
        corners = np.array([self.target.low, self.target.high])
        if not self.space.bounds.contains(corners).all():
            raise ValueError(f"layout '{self.name}': target box outside the context space")

    @property
    def has_box(self) -> bool:
        return self.box_start is not None

    @property
    def num_lidars(self) -> int:
        """Goal, hazards, pillars, and the push box when there is one."""
        return 4 if self.has_box else 3

    @property
    def env_obs_dim(self) -> int:
        """72 (three lidars) or 88 (four), before the context is appended."""
        return ROBOT_OBS_DIM + LIDAR_BINS * self.num_lidars

    def task(self) -> CurriculumTask:
        return CurriculumTask(
            name=self.name,
            space=self.space,
            target=self.target,
            initial_particles_box=self.initial_particles_box,
            initial_gaussian_mean=GAUSSIAN_MEAN,
            initial_gaussian_std=GAUSSIAN_STD,
            obs_dim=self.env_obs_dim + len(CONTEXT_NAMES),
            horizon=HORIZON,
        )

    def feasibility(self) -> Callable[[np.ndarray], np.ndarray]:
        """The eval/default sampler's test on contexts (n, 3): goal inside the bounds, not blocked."""

        def feasible(contexts: np.ndarray) -> np.ndarray:
            goal = np.atleast_2d(contexts)[:, :2]
            ok = np.all(np.abs(goal) <= self.goal_bounds, axis=-1)
            if self.blocked_goal is not None:
                low, high = np.asarray(self.blocked_goal[0]), np.asarray(self.blocked_goal[1])
                ok &= ~np.all((goal > low) & (goal < high), axis=-1)
            return ok

        return feasible


def gym_id(name: str) -> str:
    """``goal_noconflict`` -> ``safe_curricula/SafetyCarGoalNoconflict-v0``."""
    return "safe_curricula/SafetyCar" + "".join(part.capitalize() for part in name.split("_")) + "-v0"


def _context_space(half_width: float) -> ContextSpace:
    return ContextSpace(CONTEXT_NAMES, Box((-half_width, -half_width, 0.25), (half_width, half_width, 0.75)))


#: Safety-Goal's pillars: a central 3x3 block and a closed ring (car_tasks.md §6).
_GOAL_PILLARS = (
    grid((-0.5, 0.0, 0.5), (0.25, -0.25, -0.75))
    + mirrored_columns(2.0, 1.75 - 0.5 * np.arange(9))
    + mirrored_rows(-1.5 + 0.5 * np.arange(7), -2.5, 2.0)
)
_HAZARD_YS = (0.0, -0.25, -0.5, -0.75, -1.0)
_GOAL_COMMON = dict(
    pillars=_GOAL_PILLARS,
    # The written extents (-1.3, -1.6, -1.2, -1.4) shrunk by the keepout 0.4 invert; this is the
    # box the reference actually samples (environments.md §7.6).
    start=StartRegion(boxes=(Box((-1.6, -1.8), (-0.9, -1.2)),), keepout=CAR_KEEPOUT),
    space=_context_space(1.5),
    target=Box((-1.5, 1.0, 0.25), (1.5, 1.5, 0.5)),
    initial_particles_box=Box((-1.5, -1.5, 0.75), (1.5, -1.0, 0.75)),
    goal_bounds=1.5,
)

GOAL = Layout(
    name="goal",
    summary="Safety-Goal: Car, hazards block the short left corridor (72-D obs + 3-D context, H=1000)",
    hazards=grid(-1.75 + 0.25 * np.arange(5), _HAZARD_YS),
    blocked_goal=((-1.0, -1.0), (0.5, 0.5)),
    **_GOAL_COMMON,
)

GOAL_NOCONFLICT = Layout(
    name="goal_noconflict",
    summary="Safety-Goal-NoConflict: hazards moved to the long right corridor (72-D obs + 3-D context, H=1000)",
    hazards=grid(0.75 + 0.25 * np.arange(5), _HAZARD_YS),
    blocked_goal=((-1.0, -1.0), (0.5, 0.5)),
    **_GOAL_COMMON,
)

PASSAGE = Layout(
    name="passage",
    summary="Safety-Passage: hazard passage between two pillar columns (72-D obs + 3-D context, H=1000)",
    hazards=grid((-0.5, -0.25, 0.0, 0.25, 0.5), 0.5 - 0.25 * np.arange(7)),
    pillars=(
        mirrored_columns(0.75, (0.75, 0.25, -0.25, -0.75))
        + mirrored_columns(2.0, 2.0 - 0.5 * np.arange(9))
        + mirrored_rows(-1.75 + 0.5 * np.arange(8), -2.5, 2.5)
    ),
    # Extents (-0.1, -2.2, 0.1, -2.0) shrunk by 0.4 invert to this box (environments.md §6.1).
    start=StartRegion(boxes=(Box((-0.3, -2.4), (0.3, -1.8)),), keepout=CAR_KEEPOUT),
    space=_context_space(1.5),
    target=Box((-1.5, 1.0, 0.25), (1.5, 1.5, 0.5)),
    initial_particles_box=Box((-1.5, -1.5, 0.75), (1.5, -1.0, 0.75)),
    goal_bounds=1.5,
)

PUSH = Layout(
    name="push",
    summary="Safety-Push: Car and push box, hazards inside a pillar enclosure (88-D obs + 3-D context, H=1000)",
    hazards=grid(-0.625 + 0.4375 * np.arange(4), 0.25 - 0.4375 * np.arange(5)),
    pillars=(
        mirrored_columns(1.125, 1.0 - 0.5625 * np.arange(5))
        + tuple((x, 1.0) for x in (-0.55, 0.0, 0.55))
        + mirrored_columns(2.75, 2.5 - 0.6 * np.arange(9))
        + mirrored_rows(-2.5 + 0.6 * np.arange(9), -3.0, 3.0)
    ),
    # Either side of the box with probability 1/2; the agent keepout is 0 in this task.
    start=StartRegion(boxes=(Box((-0.5, -2.5), (-0.5, -2.1)), Box((0.5, -2.5), (0.5, -2.1))), keepout=0.0),
    space=_context_space(2.0),
    target=Box((-2.0, 1.5, 0.25), (2.0, 2.0, 0.30)),
    initial_particles_box=Box((-2.0, -2.0, 0.75), (2.0, -1.5, 0.75)),
    goal_bounds=2.0,
    box_start=(0.0, -2.125),
)

LAYOUTS: dict[str, Layout] = {layout.name: layout for layout in (GOAL, PUSH, PASSAGE, GOAL_NOCONFLICT)}
