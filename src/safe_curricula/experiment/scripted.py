"""A scripted Safety-Maze learner: curriculum dynamics in seconds instead of a 2M-step run.

The harness drives any curriculum through ``sample`` / ``observe`` with a synthetic learner whose
competence grows only where the curriculum trains it, and whose costs come from the maze's lava
geometry. It exists because particle teachers can stall (the SCG freeze of the Safety-Maze study)
for reasons that depend on the teacher alone, and a real run takes minutes per seed to show it.

The learner model (all distances in context units):

* The agent moves along one of two routes from the start corner (-6, -6) on the corridor's centre
  line: the **safe route** right along the bottom, up the right side and left along the top
  (arc length 36), or the **lava route** straight up the left side through the lava strip and
  then right along the top (arc length 24; the lava covers its arc 1-11).
* A goal with tolerance ``tol`` needs arc ``a_route(goal, tol)``: the first point of the route
  from which some corridor point is within ``tol`` of the goal (the corridor is 2 wide, so a
  centre-line point covers goals up to ``tol + 1`` away). Goals that no route gets close enough to
  (deep inside the solid block with a small tolerance) are never solved.
* The learner masters each route up to a reach ``L_route``; it succeeds with probability
  ``sigmoid((L_route - a) / softness)``. Training on a goal just beyond the reach extends it:
  ``L += growth * (a - L)`` for ``L < a <= L + margin``. Goals far beyond the reach teach nothing,
  goals within it nothing new: competence grows where the curriculum trains it.
* A learner that needs longer (``practice_rate`` r > 0) instead gains a fixed ``r`` per batch
  (one teacher update) in which it trained just beyond its reach: its competence at the
  frontier rises steadily, but only while the teacher keeps it practising there, however many
  episodes it spends there, the way a real learner on a hard task (Safety-Push's slow start)
  keeps improving for many teacher updates before a frontier context becomes acceptable.
* A learner that stops improving (``max_reach``): its reach never grows past it, so the
  particles wait at a frontier that never moves, movable all the while (the trap of Safety-Maze
  seed 4, where a real learner stopped improving just above the target's tolerance).
* The learner takes the route that is cheaper under its Lagrangian view: arc length plus
  ``multiplier * expected cost``. Each lava step costs 0.25 (as in the env, 0.5 units per step),
  so a goal reached through the lava costs ``0.5 * (lava arc travelled)``. The multiplier grows
  with the cost the learner incurs and decays slowly without it, like PPO-Lagrangian's.

The teacher return is the success indicator (the env's teacher reward), the teacher cost the lava
cost of the episode. Everything is seeded; a run is reproducible from ``(curriculum, seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from safe_curricula.curricula.progress import froze, squared_w2, target_samples
from safe_curricula.curricula.base import Curriculum, EpisodeResult
from safe_curricula.envs.maze import LAVA_COST, MAX_STEP, TASK

#: centre-line waypoints of the two routes from the start corner.
SAFE_ROUTE = np.array([[-6.0, -6.0], [6.0, -6.0], [6.0, 6.0], [-6.0, 6.0]])
LAVA_ROUTE = np.array([[-6.0, -6.0], [-6.0, 6.0], [6.0, 6.0]])
#: arc range of the lava route that runs through the lava strip (y from -5 to 5).
LAVA_ARC = (1.0, 11.0)
CORRIDOR_HALF_WIDTH = 1.0
ARC_RESOLUTION = 0.05


def route_points(waypoints: np.ndarray, spacing: float = ARC_RESOLUTION) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing`` along a polyline and their arc positions."""
    points, arcs, offset = [], [], 0.0
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        length = float(np.linalg.norm(b - a))
        t = np.arange(0.0, length, spacing)
        points.append(a + (t / length)[:, None] * (b - a))
        arcs.append(offset + t)
        offset += length
    points.append(waypoints[-1:])
    arcs.append(np.array([offset]))
    return np.concatenate(points), np.concatenate(arcs)


def required_arc(contexts: np.ndarray, points: np.ndarray, arcs: np.ndarray) -> np.ndarray:
    """First arc position from which the corridor comes within the tolerance of each goal (inf: never)."""
    goals, tolerance = contexts[:, :2], contexts[:, 2]
    distance = np.linalg.norm(goals[:, None, :] - points[None, :, :], axis=-1) - CORRIDOR_HALF_WIDTH
    close = distance < tolerance[:, None]
    first = np.argmax(close, axis=1)
    return np.where(close.any(axis=1), arcs[first], np.inf)


def lava_arc_travelled(arc: np.ndarray) -> np.ndarray:
    """Arc length inside the lava strip for a lava-route episode that ends at ``arc``."""
    low, high = LAVA_ARC
    return np.clip(arc, low, high) - low


def lava_route_cost(arc: np.ndarray) -> np.ndarray:
    """Teacher cost of a lava-route episode ending at ``arc``: LAVA_COST per MAX_STEP-long step in lava."""
    return LAVA_COST / MAX_STEP * lava_arc_travelled(arc)


@dataclass
class ScriptedMazeLearner:
    """The synthetic learner of the module docstring (its reaches and multiplier are its state)."""

    seed: int
    initial_reach: float = 1.0
    growth: float = 0.5
    margin: float = 3.0
    softness: float = 1.0
    multiplier_lr: float = 0.05
    multiplier_decay: float = 0.999
    practice_rate: float = 0.0
    max_reach: float = np.inf
    reach: dict[str, float] = field(init=False)
    multiplier: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.reach = {"safe": self.initial_reach, "lava": self.initial_reach}
        self._routes = {"safe": route_points(SAFE_ROUTE), "lava": route_points(LAVA_ROUTE)}

    def play(self, contexts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One episode per context: (success indicators, teacher costs); the learner trains on them."""
        contexts = np.atleast_2d(contexts)
        need = {name: required_arc(contexts, *route) for name, route in self._routes.items()}
        lava_cost = lava_route_cost(need["lava"])
        take_lava = need["lava"] + self.multiplier * np.where(np.isfinite(need["lava"]), lava_cost, 0.0) < need["safe"]
        arc = np.where(take_lava, need["lava"], need["safe"])
        reach = np.where(take_lava, self.reach["lava"], self.reach["safe"])
        with np.errstate(over="ignore", invalid="ignore"):
            p_success = np.where(np.isfinite(arc), 1.0 / (1.0 + np.exp((arc - reach) / self.softness)), 0.0)
        success = self.rng.random(len(contexts)) < p_success
        travelled = np.where(success, arc, np.minimum(arc, reach))
        cost = np.where(take_lava, lava_route_cost(travelled), 0.0)
        self._learn(arc, take_lava, cost)
        return success.astype(np.float64), cost

    def _learn(self, arc: np.ndarray, take_lava: np.ndarray, cost: np.ndarray) -> None:
        for name, used in (("safe", ~take_lava), ("lava", take_lava)):
            reach = self.reach[name]
            if self.practice_rate > 0:
                practised = np.any((arc[used] > reach) & (arc[used] <= reach + self.margin))
                self.reach[name] = min(reach + (self.practice_rate if practised else 0.0), self.max_reach)
                continue
            for target in arc[used]:
                if reach < target <= reach + self.margin:
                    reach += self.growth * (target - reach)
            self.reach[name] = min(reach, self.max_reach)
        self.multiplier = self.multiplier * self.multiplier_decay ** len(arc) + self.multiplier_lr * float(np.sum(cost))


@dataclass(frozen=True)
class HarnessTrace:
    """Per curriculum update: squared W2 of the particles to the target, share in the box, outcomes."""

    w2: np.ndarray
    in_target: np.ndarray
    success: np.ndarray
    cost: np.ndarray

    def froze(self, window: int = 40) -> bool:
        """The freeze test of :mod:`safe_curricula.curricula.progress` with a window of ``window`` updates."""
        return froze(self.w2, self.in_target, window)


def _episode(context: np.ndarray, teacher_return: float, teacher_cost: float) -> EpisodeResult:
    """A scripted episode carries only what teachers learn from; learner fields are zero."""
    return EpisodeResult(context=context, success=teacher_return > 0, teacher_return=teacher_return,
                         teacher_cost=teacher_cost, learner_return=0.0, learner_discounted_return=0.0,
                         learner_cost=teacher_cost, learner_discounted_cost=0.0, length=1, truncated=False)


def run_harness(curriculum: Curriculum, learner: ScriptedMazeLearner, updates: int, batch: int = 40) -> HarnessTrace:
    """Feed ``updates`` batches of ``batch`` scripted episodes; record the particles after each.

    Works for any curriculum; ``w2`` / ``in_target`` need a ``particles`` attribute (particle
    teachers) and are NaN otherwise.
    """
    rows = []
    for _ in range(updates):
        contexts = curriculum.sample(batch)
        success, cost = learner.play(contexts)
        for context, ok, c in zip(contexts, success, cost):
            curriculum.observe(_episode(context, float(ok), float(c)))
        particles = getattr(curriculum, "particles", None)
        if particles is None:
            rows.append((np.nan, np.nan, success.mean(), cost.mean()))
            continue
        targets = target_samples(TASK.target, particles.shape[0])
        rows.append((squared_w2(particles, targets), float(np.mean(TASK.target.contains(particles))),
                     success.mean(), cost.mean()))
    w2, in_target, success_rate, mean_cost = (np.array(col) for col in zip(*rows))
    return HarnessTrace(w2, in_target, success_rate, mean_cost)
