"""The particle teacher: one update loop that wires the family's mechanisms together.

A particle curriculum keeps ``n`` particles (the current context distribution), a success buffer of
episodes that met the thresholds, a FIFO buffer of failures, and GP estimates of the teacher
return and/or cost. Every ``B`` finished episodes it (spec curricula.md §2.3)

1. updates the success buffer (phased admission, then assignment / replacement, §2.4-2.5) and
   the fail buffer (:mod:`.buffers`),
2. refits the GPs on failures ∪ successes (§2.7, :mod:`.signals`),
3. draws noisy source contexts from the buffer (§2.6, :mod:`.exploration`),
4. resets particles the GPs deem unsatisfactory onto their OT partners among the sources (§2.8,
   :mod:`.resets`),
5. moves the satisfactory ones toward fresh target samples as far as the step budget ``eps`` and
   the estimated constraints allow (§2.9, solved exactly by :mod:`.interpolation`).

Which signals constrain the particles and which buffer phases run is described by
:class:`~.config.SignalRules`; CURROT (return only), NaiveSafeCURROT (return minus cost),
CURROT4Cost (cost only) and every SCG variant are configurations of :class:`ParticleCurriculum`
(:mod:`safe_curricula.curricula.currot`, :mod:`safe_curricula.curricula.scg`).

Deviations from the reference code follow the spec's "known defects": plain running cost maximum
(D1), the initial dummy entry is never trained on or resampled from (D2), exact interpolation (D3),
P3 removal only of bad entries, worst first (D4, D6), cost rows without lower bound (D5) and
truncated successes reported as failures (D7).
"""

from __future__ import annotations

import dataclasses
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.gp import single_threaded_blas
from safe_curricula.curricula.ot import ot_displacement
from safe_curricula.curricula.particles.buffers import (
    BufferUpdate,
    Entries,
    final_update,
    is_success,
    keep_newest_failures,
    median_admission,
)
from safe_curricula.curricula.particles.config import ParticleConfig, Phase
from safe_curricula.curricula.particles.exploration import (
    COST_DENOMINATOR_GUARD,
    base_probabilities,
    noise_scales,
    perturb,
    primary_weight,
    stall_gated_slack,
    target_box_distance,
)
from safe_curricula.curricula.particles.interpolation import SolverReport, interpolate, reference_interpolate
from safe_curricula.curricula.particles.resets import reset_onto_sources, retreat
from safe_curricula.curricula.particles.signals import SignalEstimates


#: the stages of an update, in order, as :class:`StageClock` times them
STAGES = ("buffer", "fit", "sources", "resets", "move")


class StageClock:
    """Wall-clock seconds per update stage since the run started, and the margin points evaluated.

    A diagnostic, never an input of the update: it shows where a real run's teacher time goes
    (``curriculum_time_<stage>_s`` and ``curriculum_margin_points`` in ``metrics.csv``, cumulative,
    so a resumed run keeps counting; a run's per-update time is the growth over its updates).
    ``margin_points`` counts the contexts the estimates were asked about: the frontier scans of
    the interpolation are nearly all of them.
    """

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(STAGES, 0.0)
        self.margin_points = 0

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] += time.perf_counter() - start

    def counted(self, margin: Any) -> Any:
        """``margin`` counting the points it is asked about."""
        def counting(points: np.ndarray) -> np.ndarray:
            self.margin_points += len(points)
            return margin(points)
        return counting

    def state_dict(self) -> dict[str, Any]:
        return {"stage_seconds": np.array([self.seconds[name] for name in STAGES]), "margin_points": self.margin_points}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        seconds = np.asarray(state.get("stage_seconds", np.zeros(len(STAGES))), dtype=np.float64)
        self.seconds = dict(zip(STAGES, (float(s) for s in seconds)))
        self.margin_points = int(state.get("margin_points", 0))  # 0 in checkpoints from before the clock

    def diagnostics(self) -> dict[str, float]:
        return {**{f"time_{name}_s": seconds for name, seconds in self.seconds.items()},
                "margin_points": self.margin_points}


@dataclass(frozen=True)
class StuckWindow:
    """Where a run of stuck updates began, and how far the estimates there fell short then.

    ``shortfall`` is the mean of ``max(0, -margin)`` over ``contexts`` (the particles outside the
    target box at the window's first update), ``accepted`` how many of them the estimates accepted.
    """

    contexts: np.ndarray
    shortfall: float
    accepted: int

    @classmethod
    def opened(cls, contexts: np.ndarray, margin: Any) -> "StuckWindow":
        return cls(contexts.copy(), *cls._judged(contexts, margin))

    @staticmethod
    def _judged(contexts: np.ndarray, margin: Any) -> tuple[float, int]:
        if len(contexts) == 0:
            return 0.0, 0
        margins = margin(contexts)
        return float(np.mean(np.maximum(-margins, 0.0))), int(np.sum(margins >= 0.0))

    def improved(self, margin: Any, progress: float) -> bool:
        """Whether today's estimates at the window's contexts beat its first ones: the shortfall
        shrank by more than the fraction ``progress``, or more contexts are accepted."""
        shortfall, accepted = self._judged(self.contexts, margin)
        return shortfall < (1.0 - progress) * self.shortfall or accepted > self.accepted

    def state_dict(self) -> dict[str, Any]:
        return {"stuck_window_contexts": self.contexts.copy(), "stuck_window_shortfall": self.shortfall,
                "stuck_window_accepted": self.accepted}

    @classmethod
    def from_state(cls, state: dict[str, Any], dim: int) -> "StuckWindow":
        """The window of a checkpoint (an empty one in checkpoints from before it existed)."""
        contexts = np.asarray(state.get("stuck_window_contexts", np.zeros((0, dim))), dtype=np.float64).reshape(-1, dim)
        return cls(contexts, float(state.get("stuck_window_shortfall", 0.0)), int(state.get("stuck_window_accepted", 0)))


@dataclass(frozen=True)
class ProgressWindow:
    """Where the particles were when the window opened (at update ``opened``), their distances to
    the target box and the estimates' margins there, for the progress-triggered retreat
    (``retreat_window``)."""

    opened: int
    contexts: np.ndarray
    distances: np.ndarray
    margins: np.ndarray

    @classmethod
    def open(cls, update: int, particles: np.ndarray, task: CurriculumTask, margin: Any) -> "ProgressWindow":
        return cls(update, particles.copy(), box_distances(particles, task), np.asarray(margin(particles), dtype=np.float64))

    def stalled(self, particles: np.ndarray, task: CurriculumTask, margin: Any, progress: float) -> np.ndarray:
        """The particles outside the box then and now that came less than ``progress`` of their
        distance closer while the estimates where they were did not rise (a learner improving
        there raises them: the particles wait for it)."""
        distances = box_distances(particles, task)
        outside = (self.distances > 0) & (distances > 0)
        return outside & (distances > (1.0 - progress) * self.distances) & (margin(self.contexts) <= self.margins)

    def state_dict(self) -> dict[str, Any]:
        return {"progress_window_opened": self.opened, "progress_window_contexts": self.contexts.copy(),
                "progress_window_distances": self.distances.copy(), "progress_window_margins": self.margins.copy()}

    @classmethod
    def from_state(cls, state: dict[str, Any], dim: int) -> "ProgressWindow":
        """The window of a checkpoint (none yet, as at the start, in checkpoints from before it existed)."""
        contexts = np.asarray(state.get("progress_window_contexts", np.zeros((0, dim))), dtype=np.float64)
        return cls(int(state.get("progress_window_opened", 0)), contexts.reshape(-1, dim),
                   np.asarray(state.get("progress_window_distances", np.zeros(0)), dtype=np.float64),
                   np.asarray(state.get("progress_window_margins", np.zeros(0)), dtype=np.float64))


def box_distances(particles: np.ndarray, task: CurriculumTask) -> np.ndarray:
    """Each particle's distance to the target box, per dimension in units of the context box's width."""
    width = task.space.bounds.high_array - task.space.bounds.low_array
    return np.linalg.norm((particles - task.target.clip(particles)) / width, axis=1)


@dataclass(frozen=True)
class MoveReport:
    """The last particle update: movable particles, their mean step, and GP-mean threshold breaks.

    ``*_violations`` count movable particles whose new position the GP *means* put below delta /
    above delta_c (0 for the exact solve without exploration; the exploration fields and the
    reference's solve produce them on purpose). ``solver_*`` describe the reference solve (NaN
    otherwise); status 0 means it stopped on its iteration cap.
    """

    movable: int = 0
    mean_step: float = 0.0
    return_violations: int = 0
    cost_violations: int = 0
    max_return_violation: float = 0.0
    max_cost_violation: float = 0.0
    solver_status: float = np.nan
    solver_iterations: float = np.nan


class ParticleCurriculum(Curriculum):
    """Particles + success buffer + GP estimates: CURROT, its variants and SCG (see module doc).

    ``config`` (a :class:`~.config.ParticleConfig` subclass) says which method this is; the class
    itself only wires the mechanisms of this package together, in the order of the update.
    """

    def __init__(self, task: CurriculumTask, seed: int, config: ParticleConfig) -> None:
        super().__init__(task, seed)
        self.config = config
        self.rules = config.rules()
        bounds = task.space.bounds
        self._low, self._high = bounds.low_array, bounds.high_array
        self._jitter = 1e-3 * (self._high - self._low)
        self._delta_std = (self._high - self._low) / 4.0
        self._min_std = 0.005 * config.eps
        self.particles = task.initial_particles_box.sample(self.rng, config.num_particles)
        self.buffer = Entries.dummy(task.space.dim)
        self.failures = Entries.empty(task.space.dim)
        self.pending = Entries.empty(task.space.dim)
        self.phase = self.rules.initial_phase
        self.min_ret, self.max_cost = np.inf, -np.inf
        self.updates_in_phase = {Phase.COST: 0, Phase.RETURN: 0}
        self.num_updates = 0
        self.legacy = frozenset(config.legacy_defects)
        self.estimates = SignalEstimates.for_config(config, self.rules)
        self.last_move = MoveReport()
        self.solves = self.capped_solves = 0
        self.target_distances: list[float] = []  # after each move, the last slack_stall_window + 1
        self.stuck_updates = 0  # consecutive stuck updates (see _stuck)
        self.stuck_resets = 0  # retreats of the stuck guard so far
        self.stuck_waits = 0  # windows of stuck updates in which the learner improved (no retreat)
        self.stuck_window = StuckWindow.opened(np.zeros((0, task.space.dim)), self.estimates.margin)
        self.progress_window = ProgressWindow(0, np.zeros((0, task.space.dim)), np.zeros(0), np.zeros(0))  # opened at the first update
        self.progress_retreats = 0  # retreats of the progress trigger so far
        self.clock = StageClock()

    # ---- protocol ----------------------------------------------------------------------------

    def sample(self, n: int) -> np.ndarray:
        """Uniformly chosen particles with a tiny uniform jitter, clipped to the context box."""
        chosen = self.particles[self.rng.integers(0, self.particles.shape[0], size=n)]
        jitter = self.rng.uniform(-self._jitter, self._jitter, size=chosen.shape)
        return np.clip(chosen + jitter, self._low, self._high)

    def observe(self, episode: EpisodeResult) -> None:
        signal = episode.teacher_return - self.rules.cost_penalty * episode.teacher_cost
        context = np.asarray(episode.context, dtype=np.float64)[None, :]
        row = Entries(context, np.array([float(signal)]), np.array([float(episode.teacher_cost)]))
        self.pending = self.pending.concat(row)
        if len(self.pending) == self.config.episodes_per_update:
            batch, self.pending = self.pending, Entries.empty(self.task.space.dim)
            self.update(batch)

    # ---- update ------------------------------------------------------------------------------

    @single_threaded_blas
    def update(self, batch: Entries) -> None:
        """One curriculum update from ``B`` episodes, in the order of spec §2.3."""
        with self.clock.stage("buffer"):
            assignment_targets = self.task.target.sample(self.rng, self.config.num_particles)
            self.min_ret = min(self.min_ret, float(np.min(batch.returns)))
            drift = COST_DENOMINATOR_GUARD if "D1" in self.legacy else 0.0
            self.max_cost = max(self.max_cost, float(np.max(batch.costs))) + drift
            result = self._update_buffer(batch, assignment_targets)
            self.failures = keep_newest_failures(self.failures, batch, result.failed, self.config.num_particles)
        with self.clock.stage("fit"):
            self._fit_estimates()
        self.num_updates += 1
        if len(self.buffer.real()) == 0 and "D2" not in self.legacy:
            self._idle()
            return
        with self.clock.stage("sources"):
            sources = self._noisy_sources()
        self.particles = self._move_particles(sources, bool(is_success(batch, self.rules).any()))
        if self.config.retreat_window:
            self.particles = self._retreat_stalled(self.particles, sources)
        self._record_target_distance()

    def _retreat_stalled(self, particles: np.ndarray, sources: np.ndarray) -> np.ndarray:
        """At the end of each ``retreat_window``: retreat the particles that stalled outside the
        box (:meth:`ProgressWindow.stalled`), then open the next window."""
        window = self.progress_window
        opened = len(window.distances) > 0  # none before the first update
        if opened and self.num_updates - window.opened < self.config.retreat_window:
            return particles
        if opened:
            stalled = window.stalled(particles, self.task, self.estimates.margin, self.config.retreat_progress)
            if stalled.any():
                particles = self._retreat(particles, sources, stalled)
                self.progress_retreats += 1
        self.progress_window = ProgressWindow.open(self.num_updates, particles, self.task, self.estimates.margin)
        return particles

    def _record_target_distance(self) -> None:
        """Keep the particles' mean squared distance to the target box for the stall test."""
        window = self.config.slack_stall_window
        if window == 0:
            return
        distance = target_box_distance(self.particles, self.task.target)
        self.target_distances = [*self.target_distances, distance][-(window + 1):]

    def _slack(self) -> float:
        """``frontier_slack``, or 0 while a stall-gated slack finds the particles still progressing."""
        cfg = self.config
        return stall_gated_slack(cfg.frontier_slack, cfg.slack_stall_window, cfg.slack_stall_progress,
                                 self.target_distances)

    def _update_buffer(self, batch: Entries, targets: np.ndarray) -> BufferUpdate:
        n = self.config.num_particles
        if self.phase is Phase.FINAL:
            result = final_update(self.buffer, batch, targets, self.rules, n, self.config.max_reuse,
                                  remove_by_return="D4" in self.legacy)
        else:
            result = median_admission(self.buffer, batch, self.phase, self.rules, n)
            if result.phase_done:
                self.phase = self.rules.next_phase(self.phase)
        self.buffer = result.buffer
        return result

    def _fit_estimates(self) -> None:
        """Refit the GPs on the fail buffer and the real success-buffer entries (spec §2.7)."""
        self.estimates.fit(self.failures.concat(self.buffer.real()))

    def _noisy_sources(self) -> np.ndarray:
        """``n`` contexts around buffer entries, noisier the further an entry misses its threshold."""
        n, buffer = self.config.num_particles, self.buffer
        guard = 0.0 if "D1" in self.legacy else COST_DENOMINATOR_GUARD
        scales = noise_scales(buffer, self.phase, self.rules, self.min_ret, self.max_cost, guard)
        stds = self._min_std + scales[:, None] * self._delta_std[None, :]
        if self.phase is Phase.FINAL:
            refill = self.rng.integers(0, len(buffer), size=n - len(buffer))
            rows = np.concatenate((np.arange(len(buffer)), refill))
        else:
            weight = primary_weight(self.phase, self.rules, self.updates_in_phase[self.phase])
            self.updates_in_phase[self.phase] += 1
            probs = base_probabilities(buffer, self.phase, self.rules, weight)
            rows = len(buffer) // 2 + self.rng.choice(probs.size, size=n, p=probs)
        return perturb(buffer.contexts[rows], stds[rows], self._low, self._high, self.rng)

    def _move_particles(self, sources: np.ndarray, batch_succeeded: bool) -> np.ndarray:
        """Reset unsatisfied particles onto sources, then interpolate satisfied ones to the target.

        ``batch_succeeded``: some episode of the update's batch met the thresholds (for the stuck
        guard, :meth:`_stuck`).
        """
        margin = self.clock.counted(self.estimates.sign_margin)  # compared with 0 only
        with self.clock.stage("resets"):
            unsatisfied = margin(self.particles) < 0.0
            particles = reset_onto_sources(self.particles, sources, unsatisfied, self.config.sinkhorn_reg)
            targets = self.task.target.sample(self.rng, self.config.num_particles)
            movable = margin(particles) > 0.0
            if self._stuck(particles, movable, batch_succeeded):
                self.last_move = MoveReport()
                return self._retreat(particles, sources)
        if not movable.any():
            self.last_move = MoveReport()
            return particles
        with self.clock.stage("move"):
            return self._interpolate(particles, targets, movable, margin)

    def _interpolate(self, particles: np.ndarray, targets: np.ndarray, movable: np.ndarray, margin: Any) -> np.ndarray:
        """Move the movable particles toward their OT partners among ``targets`` (exact or reference solve)."""
        displacement = ot_displacement(particles, targets, self.config.sinkhorn_reg)
        cfg = self.config
        if cfg.interpolation == "reference":
            moved, report = reference_interpolate(
                self.particles, particles, displacement, movable, self.estimates.reference_rows(), cfg.eps,
                cfg.solver_iterations,
            )
            self.solves += 1
            self.capped_solves += int(report.capped)
        else:
            moved, report = interpolate(
                particles, displacement, movable, margin, cfg.eps, cfg.frontier_grid,
                cfg.frontier_bisections, self._frontier_spacing(), self._slack(),
                cfg.path_candidates == "axes", cfg.direction_bisections,
            ), None
        self.last_move = self._move_report(particles, moved, movable, report)
        return moved

    def _stuck(self, particles: np.ndarray, movable: np.ndarray, batch_succeeded: bool) -> bool:
        """Count a stuck update; True once ``stuck_patience`` of them came in a row and the learner
        has stopped improving where the particles wait (then retreat).

        An update is stuck while some particle is outside the target box (those inside have
        arrived) and no particle may move: nothing would ever move them again, and their resets
        land on buffer contexts just as unsatisfied. In the final phase an update in which no
        episode met the thresholds is stuck too: successes the learner no longer repeats keep the
        estimates around them acceptable, so a few particles stay movable and keep being reset
        onto contexts where every episode fails. (An update with an empty success buffer moves
        nothing and counts as stuck as well, see :meth:`_idle`.)

        A learner that keeps improving at the frontier also leaves the particles unmovable for a
        while, and a retreat then undoes their progress. So with ``stuck_progress`` p > 0 the
        window of stuck updates is judged by the estimates at the contexts where it began
        (:class:`StuckWindow`): if their shortfall against the thresholds shrank by more than p,
        or more of them became acceptable, the learner is improving there, and the teacher waits
        another window instead of retreating.
        """
        arrived = bool(self.task.target.contains(particles).all())
        failing = self.phase is Phase.FINAL and not batch_succeeded
        stuck = not arrived and (not movable.any() or failing)
        self.stuck_updates = self.stuck_updates + 1 if stuck else 0
        if self.config.stuck_patience == 0 or not stuck:
            return False
        if self.stuck_updates == 1 and self.config.stuck_progress > 0:
            self.stuck_window = StuckWindow.opened(particles[~self.task.target.contains(particles)], self.estimates.margin)
        if self.stuck_updates < self._patience():
            return False
        if self.config.stuck_progress > 0 and self.stuck_window.improved(self.estimates.margin, self.config.stuck_progress):
            self.stuck_updates, self.stuck_waits = 0, self.stuck_waits + 1
            return False
        self.stuck_updates, self.stuck_resets = 0, self.stuck_resets + 1
        return True

    def _patience(self) -> int:
        """Stuck updates in a row before the next retreat: ``stuck_patience`` times ``stuck_backoff``
        to the power of the retreats so far."""
        return round(self.config.stuck_patience * self.config.stuck_backoff ** self.stuck_resets)

    def _idle(self) -> None:
        """An update with an empty success buffer moves nothing: for the stuck guard it is stuck."""
        if self._stuck(self.particles, np.zeros(len(self.particles), dtype=bool), False):
            self.particles = self._retreat(self.particles, np.zeros((0, self.task.space.dim)))

    def _retreat(self, particles: np.ndarray, sources: np.ndarray, which: np.ndarray | None = None) -> np.ndarray:
        """Move the particles outside the target box (or those ``which`` marks) onto contexts the
        GPs accept (:mod:`.resets`).

        In the final phase the success buffer restarts from its placeholder and the GPs are refitted
        without it before they judge the candidates: its entries are successes the learner no
        longer repeats (or the particles would have moved), they would make the contexts around
        them look acceptable, and the next resets would pull the particles straight back onto
        them. The stall history of the gated slack restarts too, so that the particles first take
        exact steps from where they retreated.
        """
        real = self.buffer.real()
        easy = self.task.initial_particles_box.sample(self.rng, self.config.num_particles)
        candidates = np.concatenate((real.contexts, sources, self.failures.contexts, easy))
        if self.phase is Phase.FINAL:
            self.buffer = Entries.dummy(self.task.space.dim)
            self._fit_estimates()
        margins = self.estimates.margin(candidates)
        self.target_distances = []
        outside = ~self.task.target.contains(particles) if which is None else which
        particles = particles.copy()
        particles[outside] = retreat(particles[outside], candidates, margins)
        return particles

    def _move_report(
        self, before: np.ndarray, after: np.ndarray, movable: np.ndarray, solver: SolverReport | None
    ) -> "MoveReport":
        """How far the movable particles went and how many end where the GP means break a threshold."""
        return_short, cost_excess = self.estimates.threshold_breaches(after[movable])
        return MoveReport(
            movable=int(movable.sum()),
            mean_step=float(np.mean(np.linalg.norm(after[movable] - before[movable], axis=1))),
            return_violations=int(np.sum(return_short > 0)),
            cost_violations=int(np.sum(cost_excess > 0)),
            max_return_violation=float(np.max(return_short, initial=0.0)),
            max_cost_violation=float(np.max(cost_excess, initial=0.0)),
            solver_status=np.nan if solver is None else float(solver.status),
            solver_iterations=np.nan if solver is None else float(solver.iterations),
        )

    def _frontier_spacing(self) -> float | None:
        """Largest grid spacing the path search needs: a fraction of the shortest GP lengthscale."""
        if self.config.frontier_spacing == 0:
            return None
        return self.config.frontier_spacing * self.estimates.shortest_lengthscale()

    # ---- state -------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state.update(
            particles=self.particles.copy(),
            buffer=self.buffer.as_state(),
            failures=self.failures.as_state(),
            pending=self.pending.as_state(),
            phase=int(self.phase),
            min_ret=self.min_ret,
            max_cost=self.max_cost,
            updates_in_cost_phase=self.updates_in_phase[Phase.COST],
            updates_in_return_phase=self.updates_in_phase[Phase.RETURN],
            num_updates=self.num_updates,
            last_move=dataclasses.asdict(self.last_move),
            solves=self.solves,
            capped_solves=self.capped_solves,
            target_distances=np.array(self.target_distances),
            stuck_updates=self.stuck_updates,
            stuck_resets=self.stuck_resets,
            stuck_waits=self.stuck_waits,
            **self.stuck_window.state_dict(),
            **self.progress_window.state_dict(),
            progress_retreats=self.progress_retreats,
            **self.clock.state_dict(),
            **self.estimates.state_dict(),
        )
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.particles = np.array(state["particles"], dtype=np.float64)
        self.buffer = Entries.from_state(state["buffer"])
        self.failures = Entries.from_state(state["failures"])
        self.pending = Entries.from_state(state["pending"])
        self.phase = Phase(int(state["phase"]))
        self.min_ret, self.max_cost = float(state["min_ret"]), float(state["max_cost"])
        self.updates_in_phase = {Phase.COST: int(state["updates_in_cost_phase"]),
                                 Phase.RETURN: int(state["updates_in_return_phase"])}
        self.num_updates = int(state["num_updates"])
        self.last_move = MoveReport(**state["last_move"])
        self.solves, self.capped_solves = int(state["solves"]), int(state["capped_solves"])
        self.target_distances = [float(d) for d in np.asarray(state.get("target_distances", ()))]
        self.stuck_updates = int(state.get("stuck_updates", 0))  # 0 in checkpoints from before the guard
        self.stuck_resets = int(state.get("stuck_resets", 0))
        self.stuck_waits = int(state.get("stuck_waits", 0))
        self.stuck_window = StuckWindow.from_state(state, self.task.space.dim)
        self.progress_window = ProgressWindow.from_state(state, self.task.space.dim)
        self.progress_retreats = int(state.get("progress_retreats", 0))
        self.clock.load_state_dict(state)
        self.estimates.load_state_dict(state)

    def diagnostics(self) -> dict[str, Any]:
        real = self.buffer.real()
        info: dict[str, Any] = {
            "phase": int(self.phase),
            "num_updates": self.num_updates,
            "buffer_size": len(real),
            "buffer_fill": len(real) / self.config.num_particles,
            "fail_buffer_size": len(self.failures),
            "particles_in_target": float(np.mean(self.task.target.contains(self.particles))),
            "particles": self.particles.copy(),
        }
        if self.rules.delta is not None:
            info.update(delta=self.rules.delta, min_return=self.min_ret,
                        buffer_mean_return=float(np.mean(real.returns)) if len(real) else np.nan)
        if self.rules.delta_c is not None:
            info.update(delta_c=self.rules.delta_c, max_cost=self.max_cost,
                        buffer_mean_cost=float(np.mean(real.costs)) if len(real) else np.nan)
        info.update(self.estimates.diagnostics())
        info.update(self.clock.diagnostics())
        info.update({f"move_{key}": value for key, value in dataclasses.asdict(self.last_move).items()
                     if not key.startswith("solver_")})
        if self.config.slack_stall_window:  # 1 when the next update takes the slack
            info["stalled"] = float(self._slack() > 0)
        if self.config.stuck_patience:  # retreats so far, and the current run of stuck updates
            info.update(stuck_resets=self.stuck_resets, stuck_updates=self.stuck_updates)
        if self.config.stuck_progress:  # windows in which the teacher waited for an improving learner
            info["stuck_waits"] = self.stuck_waits
        if self.config.retreat_window:  # retreats of the particles that stalled outside the box
            info["progress_retreats"] = self.progress_retreats
        if self.config.interpolation == "reference":
            info.update(solver_status=self.last_move.solver_status, solver_iterations=self.last_move.solver_iterations,
                        solver_updates=self.solves, solver_capped_updates=self.capped_solves)
        # fixed keys for the whole run (they become metrics-CSV columns): NaN once no mixing applies
        info["annealing_weight"] = (
            np.nan if self.phase is Phase.FINAL
            else primary_weight(self.phase, self.rules, self.updates_in_phase[self.phase])
        )
        return info
