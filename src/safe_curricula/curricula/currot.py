"""The CURROT family of particle curricula, and the mechanism SCG shares with it.

A particle curriculum keeps ``n`` particles (the current context distribution), a success buffer of
episodes that met the thresholds, a FIFO buffer of failures, and GP estimates of the teacher
return and/or cost. Every ``B`` finished episodes it (spec curricula.md §2.3)

1. updates the success buffer (phased admission, then assignment / replacement, §2.4-2.5),
2. refits the GPs on failures ∪ successes (§2.7),
3. draws noisy source contexts from the buffer (§2.6),
4. resets particles the GPs deem unsatisfactory onto their OT partners among the sources (§2.8),
5. moves the satisfactory ones toward fresh target samples as far as the step budget ``eps`` and
   the estimated constraints allow (§2.9, solved exactly by :mod:`.interpolation`).

Which signals constrain the particles and which buffer phases run is described by
:class:`SignalRules`; CURROT (return only), NaiveSafeCURROT (return minus cost), CURROT4Cost (cost
only) and every SCG variant (:mod:`.scg`) are configurations of :class:`ParticleCurriculum`.

Deviations from the reference code follow the spec's "known defects": plain running cost maximum
(D1), the initial dummy entry is never trained on or resampled from (D2), exact interpolation (D3),
P3 removal only of bad entries, worst first (D4, D6), cost rows without lower bound (D5) and
truncated successes reported as failures (D7).
"""

from __future__ import annotations

import abc
import dataclasses
import enum
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from safe_curricula.config_util import check
from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.gp import TARGET_TRANSFORMS, ExactGP, GPOptions, single_threaded_blas
from safe_curricula.curricula.guards import compress, expand, retreat
from safe_curricula.curricula.interpolation import Estimate, SolverReport, interpolate, reference_interpolate
from safe_curricula.curricula.ot import assign_sources, ot_displacement
from safe_curricula.curricula.registry import register_curriculum

#: redraws of out-of-bounds noisy sources before clipping (spec §2.6).
RESAMPLE_ATTEMPTS = 10
#: guard added to the cost-noise denominator and floor below which the noise scale is 0 (§2.13).
COST_DENOMINATOR_GUARD = 1e-4
DENOMINATOR_FLOOR = 1e-8


class Phase(enum.IntEnum):
    """Success-buffer phases: cost-prioritising (P1), performance-prioritising (P2), final (P3)."""

    COST = 1
    RETURN = 2
    FINAL = 3


#: reference-code defects (curricula.md §9) that ``legacy_defects`` can switch back on.
#: (D7, truncated P3 successes not reported, cannot arise here: new successes enter the buffer first
#: and a batch is smaller than the buffer, so the truncation only ever cuts old entries.)
LEGACY_DEFECTS = ("D1", "D2", "D4")
PATH_CANDIDATES = ("straight", "axes")
INTERPOLATIONS = ("exact", "reference")


@dataclass(frozen=True, kw_only=True)
class ParticleConfig(abc.ABC):
    """Hyper-parameters every particle curriculum has (spec §2.11; reference flags in brackets).

    ``sinkhorn_reg`` > 0 replaces the exact OT matching of the particle displacements by an
    entropic one (the reference's geomloss blur 0.01 corresponds to 1e-4). ``frontier_grid`` /
    ``frontier_bisections`` set the resolution of the path-feasibility search of the
    interpolation; ``frontier_spacing`` (in GP lengthscales, 0 = off) lets paths that are short
    relative to the estimates' smoothness use fewer grid points.

    **Exploration past the estimated frontier.** The exact solution of the stated problem only
    moves a particle where the GP *means* already meet the thresholds; once the fitted lengthscale
    collapses (a few hundredths of the context range on Safety-Maze) that region ends next to the
    data and the particles freeze. The published SCG moves anyway because its solver accepts
    infeasible points (D3). These fields make that exploration explicit and deterministic; at their
    defaults the curriculum is the exact method, bit for bit:

    * ``return_optimism`` beta: the return estimate is ``mean + beta * std`` (an upper confidence
      bound: unexplored contexts count as possibly good until data says otherwise).
    * ``cost_pessimism`` beta_c: the cost estimate is ``mean + beta_c * std`` (unexplored contexts
      count as possibly unsafe). Both estimates serve the reset test, the movable mask and the path
      constraints alike.
    * ``frontier_slack``: a blocked particle may step up to this distance (context units) past the
      first violation on its path, within the eps budget.
    * ``slack_stall_window`` K > 0 applies that slack only while the particles are stalled: when
      their mean squared distance to the target box fell by less than ``slack_stall_progress`` (a
      fraction) over the last K updates. A slack taken every update keeps the particles a step
      ahead of the learner even while the exact step still makes progress; gated, the curriculum
      is the exact one until it stops moving.
    * ``path_candidates``: ``"axes"`` also tries the OT step restricted to each subset of the
      context coordinates and takes the one that ends closest to the partner.
    * ``gp_lengthscale_floor`` / ``gp_target_transform``: GP options (:class:`~.gp.GPOptions`).

    **Guards against stopping short** (:mod:`.guards`; off at their defaults):

    * ``gp_robust_scale`` s > 0 fits both GPs on their signal compressed around its threshold,
      ``thr + sign(x - thr) s log1p(|x - thr| / s)``, so that a few extreme episodes cannot break
      the fits. Threshold tests keep their meaning; the estimates (and the std shifts of
      ``return_optimism`` / ``cost_pessimism``) are in compressed units, the move diagnostics in
      signal units.
    * ``stuck_patience`` K > 0: after K consecutive updates in which no particle met the
      thresholds (or the success buffer was empty, or, in the final phase, no episode met them),
      the particles outside the target box retreat onto contexts the GPs accept (or, failing
      that, onto the best-margin ones) among the noisy sources, the buffers and samples of the
      initial box; in the final phase the success buffer restarts first.

    ``interpolation = "reference"`` reproduces what the reference code computes instead (spec §2.9
    and the correction under D3): constraints along the pre-reset positions, cost lower bound 0
    (D5), and a general-purpose solver from ``x = 0`` stopped after ``solver_iterations``
    iterations. ``legacy_defects`` switches the named reference defects back on (D1 cost-maximum
    drift, D2 particle updates from the dummy entry, D4 P3 removal by return only).
    """

    num_particles: int  # [INIT_CONTEXT_NUM] = success-buffer capacity n
    episodes_per_update: int  # [EP_PER_UPDATE] B
    eps: float  # [METRIC_EPS] step budget: 0.5 mean ||step||^2 <= eps
    max_reuse: int = 1  # [wb_max_reuse]
    sinkhorn_reg: float = 0.0
    frontier_grid: int = 64
    frontier_bisections: int = 20
    frontier_spacing: float = 0.125
    return_optimism: float = 0.0
    cost_pessimism: float = 0.0
    frontier_slack: float = 0.0
    slack_stall_window: int = 0
    slack_stall_progress: float = 0.05
    path_candidates: str = "straight"
    gp_lengthscale_floor: float = 0.0
    gp_target_transform: str = "none"
    gp_robust_scale: float = 0.0
    stuck_patience: int = 0
    interpolation: str = "exact"
    solver_iterations: int = 14
    legacy_defects: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check(self.num_particles >= 2, "num_particles", "must be >= 2")
        check(1 <= self.episodes_per_update < self.num_particles, "episodes_per_update",
              "must be >= 1 and below num_particles (the buffer must outgrow one batch)")
        check(self.eps > 0, "eps", "must be > 0")
        check(self.max_reuse >= 1, "max_reuse", "must be >= 1")
        check(self.sinkhorn_reg >= 0, "sinkhorn_reg", "must be >= 0 (0 = exact OT)")
        check(self.frontier_grid >= 1, "frontier_grid", "must be >= 1")
        check(self.frontier_bisections >= 0, "frontier_bisections", "must be >= 0")
        check(self.frontier_spacing >= 0, "frontier_spacing", "must be >= 0 (0 = full grid)")
        check(self.return_optimism >= 0, "return_optimism", "must be >= 0 (0 = the GP mean)")
        check(self.cost_pessimism >= 0, "cost_pessimism", "must be >= 0 (0 = the GP mean)")
        check(self.frontier_slack >= 0, "frontier_slack", "must be >= 0 (context units)")
        check(self.slack_stall_window >= 0, "slack_stall_window", "must be >= 0 updates (0 = slack every update)")
        check(0 < self.slack_stall_progress < 1, "slack_stall_progress", "must be a fraction in (0, 1)")
        check(self.path_candidates in PATH_CANDIDATES, "path_candidates", f"must be one of {', '.join(PATH_CANDIDATES)}")
        check(self.gp_lengthscale_floor >= 0, "gp_lengthscale_floor", "must be >= 0")
        check(self.gp_target_transform in TARGET_TRANSFORMS, "gp_target_transform",
              f"must be one of {', '.join(TARGET_TRANSFORMS)}")
        check(self.gp_robust_scale >= 0, "gp_robust_scale", "must be >= 0 (signal units; 0 = raw targets)")
        check(self.stuck_patience >= 0, "stuck_patience", "must be >= 0 updates (0 = never retreat)")
        check(self.interpolation in INTERPOLATIONS, "interpolation", f"must be one of {', '.join(INTERPOLATIONS)}")
        check(self.solver_iterations >= 1, "solver_iterations", "must be >= 1")
        unknown = sorted(set(self.legacy_defects) - set(LEGACY_DEFECTS))
        check(not unknown, "legacy_defects", f"knows only {', '.join(LEGACY_DEFECTS)}, got {', '.join(unknown)}")
        explores = (self.return_optimism, self.cost_pessimism, self.frontier_slack) != (0.0, 0.0, 0.0) or \
            self.path_candidates != "straight"
        check(self.interpolation == "exact" or not explores, "interpolation",
              "'reference' reproduces the reference solve; the exploration fields apply to 'exact' only")
        check(self.interpolation == "exact" or self.gp_robust_scale == 0, "gp_robust_scale",
              "applies to interpolation 'exact' only (the reference solve bounds the raw cost below by 0)")

    @property
    def gp_options(self) -> GPOptions:
        return GPOptions(self.gp_lengthscale_floor, self.gp_target_transform)

    @abc.abstractmethod
    def rules(self) -> "SignalRules":
        """The signals, thresholds and buffer phases this configuration runs with."""


@dataclass(frozen=True)
class SignalRules:
    """Which teacher signals constrain the curriculum and in which phases the buffer runs.

    ``delta`` (return, kept if ``>= delta``) and ``delta_c`` (cost, kept if ``<= delta_c``) are
    ``None`` when that signal is ignored. ``priority_phases`` lists the median-admission phases run
    before the final phase, in order. ``alpha`` is the annealing target of the primary resampling
    weight, reached after ``cost_annealing_steps`` / ``return_annealing_steps`` updates of P1 / P2.
    ``cost_penalty`` turns the return signal into ``R - cost_penalty * C`` (NaiveSafeCURROT).
    """

    delta: float | None
    delta_c: float | None
    priority_phases: tuple[Phase, ...]
    alpha: float = 1.0
    cost_annealing_steps: int = 10
    return_annealing_steps: int = 10
    cost_penalty: float = 0.0

    @property
    def initial_phase(self) -> Phase:
        return self.priority_phases[0] if self.priority_phases else Phase.FINAL

    def next_phase(self, phase: Phase) -> Phase:
        later = self.priority_phases[self.priority_phases.index(phase) + 1:]
        return later[0] if later else Phase.FINAL

    def phase_threshold(self, phase: Phase) -> float:
        """The phase ends once the old buffer's median score exceeds this (strictly)."""
        return -self.delta_c if phase is Phase.COST else self.delta  # type: ignore[operator]


# --------------------------------------------------------------------------------------------
# Episode tables


@dataclass(frozen=True)
class Entries:
    """Rows of (context, return, cost): a batch of episodes, the success or the fail buffer."""

    contexts: np.ndarray
    returns: np.ndarray
    costs: np.ndarray

    @classmethod
    def empty(cls, dim: int) -> "Entries":
        return cls(np.zeros((0, dim)), np.zeros(0), np.zeros(0))

    @classmethod
    def dummy(cls, dim: int) -> "Entries":
        """The initial buffer: one placeholder that every first batch replaces (spec §2.13)."""
        return cls(np.zeros((1, dim)), np.array([-np.inf]), np.array([np.inf]))

    def __len__(self) -> int:
        return self.returns.shape[0]

    def take(self, index: np.ndarray) -> "Entries":
        return Entries(self.contexts[index], self.returns[index], self.costs[index])

    def concat(self, other: "Entries") -> "Entries":
        return Entries(
            np.concatenate((self.contexts, other.contexts)),
            np.concatenate((self.returns, other.returns)),
            np.concatenate((self.costs, other.costs)),
        )

    def real(self) -> "Entries":
        """Without the placeholder (the only row with non-finite signals)."""
        return self.take(np.isfinite(self.returns) & np.isfinite(self.costs))

    def as_state(self) -> dict[str, np.ndarray]:
        return {"contexts": self.contexts.copy(), "returns": self.returns.copy(), "costs": self.costs.copy()}

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> "Entries":
        return cls(*(np.array(state[k], dtype=np.float64) for k in ("contexts", "returns", "costs")))


def phase_scores(entries: Entries, phase: Phase, rules: SignalRules) -> np.ndarray:
    """Higher-is-better score that orders the buffer in ``phase``.

    P1 orders by cost descending, P2 by return ascending (scores ascending either way); the final
    phase keeps the return order if returns are used, else the cost order (CURROT4Cost).
    """
    if phase is Phase.COST or (phase is Phase.FINAL and rules.delta is None):
        return -entries.costs
    return entries.returns


def is_success(entries: Entries, rules: SignalRules) -> np.ndarray:
    """Final-phase success: every used signal meets its threshold (non-strict)."""
    ok = np.ones(len(entries), dtype=bool)
    if rules.delta is not None:
        ok &= entries.returns >= rules.delta
    if rules.delta_c is not None:
        ok &= entries.costs <= rules.delta_c
    return ok


# --------------------------------------------------------------------------------------------
# Success-buffer update (spec §2.4)


@dataclass(frozen=True)
class BufferUpdate:
    """The new success buffer, which batch rows failed (they feed the GPs), and a phase end."""

    buffer: Entries
    failed: np.ndarray  # mask over the batch rows
    phase_done: bool = False


def median_admission(
    buffer: Entries, batch: Entries, phase: Phase, rules: SignalRules, capacity: int
) -> BufferUpdate:
    """P1/P2: admit batch entries at least as good as the buffer median; the buffer never shrinks.

    The phase-end test looks at the *old* buffer's median (one-update lag, kept on purpose). When
    the phase ends the buffer is re-ordered for the next phase before it is truncated.
    """
    old_scores = phase_scores(buffer, phase, rules)
    median = len(buffer) // 2
    accepted = phase_scores(batch, phase, rules) >= old_scores[median]
    drop = min(median + 1, int(accepted.sum()))
    accepted_rows = np.flatnonzero(accepted)
    candidate = batch.take(accepted_rows).concat(buffer.take(np.arange(drop, len(buffer))))
    done = bool(old_scores[median] > rules.phase_threshold(phase))
    order_phase = rules.next_phase(phase) if done else phase
    order = np.argsort(phase_scores(candidate, order_phase, rules), kind="stable")[-capacity:]
    kept_batch = accepted_rows[order[order < accepted_rows.size]]
    failed = np.ones(len(batch), dtype=bool)
    failed[kept_batch] = False
    return BufferUpdate(candidate.take(order), failed, done)


def removal_order(entries: Entries, rules: SignalRules) -> np.ndarray:
    """Entry indices worst first: larger cost excess over ``delta_c``, then lower return (D4/D6)."""
    none = np.zeros(len(entries))
    excess = none if rules.delta_c is None else np.maximum(entries.costs - rules.delta_c, 0.0)
    returns = none if rules.delta is None else entries.returns
    return np.lexsort((returns, -excess))


def final_update(
    buffer: Entries, batch: Entries, targets: np.ndarray, rules: SignalRules, capacity: int, max_reuse: int,
    remove_by_return: bool = False,
) -> BufferUpdate:
    """P3: successes either re-assign a full, clean buffer to the targets or replace bad entries.

    ``remove_by_return`` is the reference's rule (defect D4): with fewer successes than bad
    entries it removes the lowest-return entries of the whole buffer, good ones included.
    """
    success = is_success(batch, rules)
    if not success.any():
        return BufferUpdate(buffer, np.ones(len(batch), dtype=bool))
    bad = ~is_success(buffer, rules)
    winners = np.flatnonzero(success)
    if not bad.any() and max_reuse * len(buffer) >= capacity:
        sources = buffer.concat(batch.take(winners))
        selected = assign_sources(sources.contexts, targets, max_reuse)
        kept_batch = winners[selected[selected >= len(buffer)] - len(buffer)]
        new_buffer = sources.take(selected)
    else:
        bad_rows = np.flatnonzero(bad)
        if remove_by_return and winners.size < bad_rows.size:
            remove = np.argsort(buffer.returns, kind="stable")[: winners.size]
        else:
            remove = bad_rows[removal_order(buffer.take(bad_rows), rules)[: min(winners.size, bad_rows.size)]]
        keep = np.setdiff1d(np.arange(len(buffer)), remove)
        merged = batch.take(winners).concat(buffer.take(keep))
        new_buffer = merged.take(np.arange(min(capacity, len(merged))))
        kept_batch = winners[:capacity]
    failed = np.ones(len(batch), dtype=bool)
    failed[kept_batch] = False
    return BufferUpdate(new_buffer, failed)


# --------------------------------------------------------------------------------------------
# Noisy sources (spec §2.6)


def _normalised(weights: np.ndarray) -> np.ndarray:
    total = np.sum(weights)
    return np.full(weights.size, 1.0 / weights.size) if total <= 0 else weights / total


def _safe_ratio(numerator: np.ndarray, denominator: float) -> np.ndarray:
    return numerator / denominator if denominator > DENOMINATOR_FLOOR else np.zeros_like(numerator)


def noise_scales(
    buffer: Entries, phase: Phase, rules: SignalRules, min_ret: float, max_cost: float,
    cost_guard: float = COST_DENOMINATOR_GUARD,
) -> np.ndarray:
    """Per-entry exploration scale in [0, 1]: how far the entry is from meeting the threshold.

    ``cost_guard`` is added to the cost maximum in the denominator (0 under legacy D1, where the
    running maximum itself has drifted by 1e-4 per update instead).
    """
    if phase is Phase.COST or rules.delta is None:
        delta_c: float = rules.delta_c  # type: ignore[assignment]
        return _safe_ratio(np.maximum(buffer.costs - delta_c, 0.0), max_cost + cost_guard - delta_c)
    shortfall = np.maximum(rules.delta - buffer.returns, 0.0)
    return _safe_ratio(shortfall, rules.delta - min_ret)


def primary_weight(phase: Phase, rules: SignalRules, updates_in_phase: int) -> float:
    """Annealed weight of the phase's own criterion (paper Eq. 6): P1 1 -> alpha, P2 alpha -> 1."""
    if phase is Phase.COST:
        progress = updates_in_phase / rules.cost_annealing_steps
        return max(1.0 - (1.0 - rules.alpha) * progress, rules.alpha)
    progress = updates_in_phase / rules.return_annealing_steps
    return min(rules.alpha + (1.0 - rules.alpha) * progress, 1.0)


def base_probabilities(buffer: Entries, phase: Phase, rules: SignalRules, weight: float) -> np.ndarray:
    """Resampling probabilities over the better half of the buffer (paper Eq. 5).

    The primary criterion favours entries by how much they beat the worst-half boundary, the
    secondary one (return in P1, low cost in P2) by how much they beat the half's minimum.
    """
    half = len(buffer) // 2
    primary = phase_scores(buffer, phase, rules)
    secondary = buffer.returns if phase is Phase.COST else -buffer.costs
    p_primary = _normalised(primary[half:] - primary[half - 1])
    p_secondary = _normalised(secondary[half:] - np.min(secondary[half:]))
    return weight * p_primary + (1.0 - weight) * p_secondary


def perturb(
    bases: np.ndarray, stds: np.ndarray, low: np.ndarray, high: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Gaussian noise around ``bases``; out-of-bounds rows are redrawn a few times, then clipped."""
    points = bases + rng.normal(0.0, stds)
    for _ in range(RESAMPLE_ATTEMPTS):
        outside = np.any((points < low) | (points > high), axis=1)
        if not outside.any():
            break
        points[outside] = bases[outside] + rng.normal(0.0, stds[outside])
    return np.clip(points, low, high)


# --------------------------------------------------------------------------------------------
# The curriculum


def _shifted_margin(gp: ExactGP, points: np.ndarray, stds: float, threshold: float, upper: bool) -> np.ndarray:
    """Margin of ``mean + stds * std`` against ``threshold`` (``<=`` if ``upper``, else ``>=``).

    The std (a triangular solve per point) is only computed where it can flip the sign: the shift
    is at most ``stds * prior_std``, so points that clear the threshold by more keep the plain
    mean's margin sign. Callers use only the sign; it is exact everywhere.
    """
    mean = gp.predict(points)
    margin = threshold - mean if upper else mean - threshold
    if stds == 0.0:
        return margin
    sign = -1.0 if upper else 1.0
    undecided = np.flatnonzero(np.abs(margin) <= stds * gp.prior_std)
    margin[undecided] += sign * stds * gp.std(points[undecided])
    return margin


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
    """Particles + success buffer + GP estimates: CURROT, its variants and SCG (see module doc)."""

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
        options = config.gp_options
        self.gp_return = ExactGP(options=options) if self.rules.delta is not None else None
        self.gp_cost = ExactGP(options=options) if self.rules.delta_c is not None else None
        self.last_move = MoveReport()
        self.solves = self.capped_solves = 0
        self.target_distances: list[float] = []  # after each move, the last slack_stall_window + 1
        self.stuck_updates = 0  # consecutive stuck updates (see _stuck)
        self.stuck_resets = 0  # retreats of the stuck guard so far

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
        assignment_targets = self.task.target.sample(self.rng, self.config.num_particles)
        self.min_ret = min(self.min_ret, float(np.min(batch.returns)))
        drift = COST_DENOMINATOR_GUARD if "D1" in self.legacy else 0.0
        self.max_cost = max(self.max_cost, float(np.max(batch.costs))) + drift
        result = self._update_buffer(batch, assignment_targets)
        newest = self.failures.concat(batch.take(np.flatnonzero(result.failed)))
        self.failures = newest.take(np.arange(max(0, len(newest) - self.config.num_particles), len(newest)))
        self._fit_estimates()
        self.num_updates += 1
        if len(self.buffer.real()) == 0 and "D2" not in self.legacy:
            self._idle()
            return
        sources = self._noisy_sources()
        self.particles = self._move_particles(sources, bool(is_success(batch, self.rules).any()))
        self._record_target_distance()

    def _record_target_distance(self) -> None:
        """Keep the particles' mean squared distance to the target box for the stall test."""
        window = self.config.slack_stall_window
        if window == 0:
            return
        target = self.task.target
        nearest = np.clip(self.particles, target.low_array, target.high_array)
        self.target_distances = [*self.target_distances, float(np.mean(np.sum((self.particles - nearest) ** 2, axis=1)))]
        self.target_distances = self.target_distances[-(window + 1):]

    def _slack(self) -> float:
        """``frontier_slack``, or 0 while a stall-gated slack finds the particles still progressing."""
        cfg = self.config
        if cfg.slack_stall_window == 0:
            return cfg.frontier_slack
        history = self.target_distances
        if len(history) <= cfg.slack_stall_window or history[-1] == 0.0:
            return 0.0
        stalled = history[0] - history[-1] < cfg.slack_stall_progress * history[0]
        return cfg.frontier_slack if stalled else 0.0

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
        data = self.failures.concat(self.buffer.real())
        if len(data) == 0:
            return
        scale = self.config.gp_robust_scale
        if self.gp_return is not None:
            self.gp_return.fit(data.contexts, compress(data.returns, self.rules.delta, scale))
        if self.gp_cost is not None:
            self.gp_cost.fit(data.contexts, compress(data.costs, self.rules.delta_c, scale))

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

    def _margin(self, points: np.ndarray) -> np.ndarray:
        """``>= 0`` iff the estimates meet every used threshold at ``points`` (non-strict).

        The estimates are the GP means, shifted by ``return_optimism`` / ``cost_pessimism``
        posterior standard deviations when those are set.
        """
        margin = np.full(points.shape[0], np.inf)
        if self.gp_return is not None:
            margin = np.minimum(margin, _shifted_margin(
                self.gp_return, points, self.config.return_optimism, self.rules.delta, upper=False))
        if self.gp_cost is not None:
            margin = np.minimum(margin, _shifted_margin(
                self.gp_cost, points, self.config.cost_pessimism, self.rules.delta_c, upper=True))
        return margin

    def _move_particles(self, sources: np.ndarray, batch_succeeded: bool) -> np.ndarray:
        """Reset unsatisfied particles onto sources, then interpolate satisfied ones to the target.

        ``batch_succeeded``: some episode of the update's batch met the thresholds (for the stuck
        guard, :meth:`_stuck`).
        """
        particles = self.particles.copy()
        unsatisfied = self._margin(particles) < 0.0
        if unsatisfied.any():
            shift = ot_displacement(particles, sources, self.config.sinkhorn_reg)
            particles[unsatisfied] += shift[unsatisfied]
        targets = self.task.target.sample(self.rng, self.config.num_particles)
        movable = self._margin(particles) > 0.0
        if self._stuck(particles, movable, batch_succeeded):
            self.last_move = MoveReport()
            return self._retreat(particles, sources)
        if not movable.any():
            self.last_move = MoveReport()
            return particles
        displacement = ot_displacement(particles, targets, self.config.sinkhorn_reg)
        cfg = self.config
        if cfg.interpolation == "reference":
            moved, report = reference_interpolate(
                self.particles, particles, displacement, movable, self._reference_estimates(), cfg.eps,
                cfg.solver_iterations,
            )
            self.solves += 1
            self.capped_solves += int(report.capped)
        else:
            moved, report = interpolate(
                particles, displacement, movable, self._margin, cfg.eps, cfg.frontier_grid,
                cfg.frontier_bisections, self._frontier_spacing(), self._slack(),
                cfg.path_candidates == "axes",
            ), None
        self.last_move = self._move_report(particles, moved, movable, report)
        return moved

    def _stuck(self, particles: np.ndarray, movable: np.ndarray, batch_succeeded: bool) -> bool:
        """Count a stuck update; True once ``stuck_patience`` of them came in a row (then retreat).

        An update is stuck while some particle is outside the target box (those inside have
        arrived) and no particle may move: nothing would ever move them again, and their resets
        land on buffer contexts just as unsatisfied. In the final phase an update in which no
        episode met the thresholds is stuck too: successes the learner no longer repeats keep the
        estimates around them acceptable, so a few particles stay movable and keep being reset
        onto contexts where every episode fails. (An update with an empty success buffer moves
        nothing and counts as stuck as well, see :meth:`_idle`.)
        """
        arrived = bool(self.task.target.contains(particles).all())
        failing = self.phase is Phase.FINAL and not batch_succeeded
        stuck = not arrived and (not movable.any() or failing)
        self.stuck_updates = self.stuck_updates + 1 if stuck else 0
        if self.config.stuck_patience == 0 or self.stuck_updates < self.config.stuck_patience:
            return False
        self.stuck_updates, self.stuck_resets = 0, self.stuck_resets + 1
        return True

    def _idle(self) -> None:
        """An update with an empty success buffer moves nothing: for the stuck guard it is stuck."""
        if self._stuck(self.particles, np.zeros(len(self.particles), dtype=bool), False):
            self.particles = self._retreat(self.particles, np.zeros((0, self.task.space.dim)))

    def _retreat(self, particles: np.ndarray, sources: np.ndarray) -> np.ndarray:
        """Move the particles outside the target box onto contexts the GPs accept (:mod:`.guards`).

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
        margins = self._margin(candidates)
        self.target_distances = []
        outside = ~self.task.target.contains(particles)
        particles = particles.copy()
        particles[outside] = retreat(particles[outside], candidates, margins)
        return particles

    def _reference_estimates(self) -> list[Estimate]:
        """The GP-mean constraint rows of the reference's solve, cost rows with lower bound 0 (D5)."""
        rows = []
        if self.gp_return is not None:
            rows.append(Estimate(self.gp_return.predict, self.gp_return.gradient, self.rules.delta, np.inf))
        if self.gp_cost is not None:
            rows.append(Estimate(self.gp_cost.predict, self.gp_cost.gradient, 0.0, self.rules.delta_c))
        return rows

    def _move_report(
        self, before: np.ndarray, after: np.ndarray, movable: np.ndarray, solver: SolverReport | None
    ) -> "MoveReport":
        """How far the movable particles went and how many end where the GP means break a threshold."""
        moved, scale = after[movable], self.config.gp_robust_scale
        return_short = cost_excess = np.zeros(moved.shape[0])
        if self.gp_return is not None:
            estimate = expand(self.gp_return.predict(moved), self.rules.delta, scale)
            return_short = np.maximum(self.rules.delta - estimate, 0.0)
        if self.gp_cost is not None:
            estimate = expand(self.gp_cost.predict(moved), self.rules.delta_c, scale)
            cost_excess = np.maximum(estimate - self.rules.delta_c, 0.0)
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
        scales = [gp.hyperparameters.lengthscale for gp in (self.gp_return, self.gp_cost) if gp is not None]
        return self.config.frontier_spacing * min(scales)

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
            gp_return=None if self.gp_return is None else self.gp_return.state_dict(),
            gp_cost=None if self.gp_cost is None else self.gp_cost.state_dict(),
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
        for gp, key in ((self.gp_return, "gp_return"), (self.gp_cost, "gp_cost")):
            if gp is not None:
                gp.load_state_dict(state[key])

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
        # (lengthscale, output scale, noise) show when a GP degenerates and freezes the particles; as
        # arrays they go to the curriculum snapshots only, so a run's metrics-CSV columns stay fixed
        for key, gp in (("gp_return", self.gp_return), ("gp_cost", self.gp_cost)):
            if gp is not None and gp.is_fitted:
                hp = gp.hyperparameters
                info[f"{key}_hyperparameters"] = np.array([hp.lengthscale, hp.outputscale, hp.noise])
        info.update({f"move_{key}": value for key, value in dataclasses.asdict(self.last_move).items()
                     if not key.startswith("solver_")})
        if self.config.slack_stall_window:  # 1 when the next update takes the slack
            info["stalled"] = float(self._slack() > 0)
        if self.config.stuck_patience:  # retreats so far, and the current run of stuck updates
            info.update(stuck_resets=self.stuck_resets, stuck_updates=self.stuck_updates)
        if self.config.interpolation == "reference":
            info.update(solver_status=self.last_move.solver_status, solver_iterations=self.last_move.solver_iterations,
                        solver_updates=self.solves, solver_capped_updates=self.capped_solves)
        # fixed keys for the whole run (they become metrics-CSV columns): NaN once no mixing applies
        info["annealing_weight"] = (
            np.nan if self.phase is Phase.FINAL
            else primary_weight(self.phase, self.rules, self.updates_in_phase[self.phase])
        )
        return info


#: the step budget at which a preset's ``scaled_slack`` is given (Safety-Maze's eps).
SLACK_REFERENCE_EPS = 1.25


@dataclass(frozen=True)
class Preset:
    """A named particle-curriculum configuration: its summary, its settings over the per-env
    defaults, and its behaviour ``revision`` (bumped whenever the settings change what it does).

    ``scaled_slack`` sets ``frontier_slack`` relative to the task's step budget: the value is the
    slack in context units at eps = 1.25 (Safety-Maze) and scales with the RMS step bound
    ``sqrt(2 eps)``, so one preset suits context spaces of any size (0.5 on the maze is 0.32 on
    Safety-Goal, 0.22 on Safety-Push). An explicit ``frontier_slack`` of the user wins.
    """

    summary: str
    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    revision: int = 0
    scaled_slack: float = 0.0


def register_particle_presets(
    presets: Mapping[str, Preset],
    config_cls: type[ParticleConfig],
    defaults: Mapping[str, Mapping[str, Any]],
) -> None:
    """Register one builder per preset of ``config_cls``.

    A build merges the task's per-env ``defaults``, then the preset's settings, then the user's
    ``params`` (so users may override any field, including a preset's switches).
    """
    for name, preset in presets.items():
        register_curriculum(name, preset.summary, preset.revision)(_preset_builder(config_cls, defaults, preset))


def _preset_builder(
    config_cls: type[ParticleConfig], defaults: Mapping[str, Mapping[str, Any]], preset: Preset
) -> Callable[[CurriculumTask, int, Mapping[str, Any]], ParticleCurriculum]:
    def build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> ParticleCurriculum:
        config = build_config(config_cls, defaults, task, {**preset.settings, **params})
        if preset.scaled_slack and "frontier_slack" not in params:
            slack = preset.scaled_slack * float(np.sqrt(config.eps / SLACK_REFERENCE_EPS))
            config = dataclasses.replace(config, frontier_slack=slack)
        return ParticleCurriculum(task, seed, config)

    return build


# --------------------------------------------------------------------------------------------
# CURROT and its variants (spec §3)


@dataclass(frozen=True, kw_only=True)
class CurrotConfig(ParticleConfig):
    """CURROT [type ``wasserstein``] and CURROT4Cost [type ``wasserstein4cost``].

    ``constrain`` picks the one signal the curriculum is constrained by: ``"return"`` (CURROT, with
    ``delta`` [DELTA]; ``cost_penalty`` [PEN_COEFT] > 0 gives NaiveSafeCURROT's ``R - pen * C``) or
    ``"cost"`` (CURROT4Cost, with ``delta_c`` [DELTA_CT]). The buffer's median-admission phase
    runs on that signal, then the final phase.
    """

    constrain: str = "return"
    delta: float = 0.6
    delta_c: float = 0.25
    cost_penalty: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.constrain in ("return", "cost"), "constrain", "must be 'return' or 'cost'")
        check(self.cost_penalty >= 0, "cost_penalty", "must be >= 0")
        check(self.constrain == "return" or self.cost_penalty == 0, "cost_penalty",
              "only applies when constraining the return")

    def rules(self) -> SignalRules:
        if self.constrain == "cost":
            return SignalRules(delta=None, delta_c=self.delta_c, priority_phases=(Phase.COST,))
        return SignalRules(delta=self.delta, delta_c=None, priority_phases=(Phase.RETURN,),
                           cost_penalty=self.cost_penalty)


#: Per-env CURROT-family values of spec §2.11 / §3 / experiments.md §3.2 (NoConflict plots eps 0.5).
CURROT_DEFAULTS: dict[str, dict[str, Any]] = {
    "maze": {"num_particles": 200, "episodes_per_update": 40, "eps": 1.25, "delta_c": 0.25},
    "goal": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "goal_noconflict": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "passage": {"num_particles": 100, "episodes_per_update": 20, "eps": 0.5, "delta_c": 1.0},
    "push": {"num_particles": 100, "episodes_per_update": 40, "eps": 0.25, "delta_c": 1.0},
}

#: The particle family's exploration (see scg.py): detours (``DETOUR``), and a frontier slack of
#: ``SLACK`` = 0.5 context units at the maze's budget, taken every update (NaiveSafeCURROT revision 1,
#: SCG revision 1) or only while the particles have stalled (``STALL_GATE``: SCG revision 2).
#: CURROT and CURROT4Cost never froze on Safety-Maze, so they stay exact (revision 0) and get the
#: exploration as opt-in presets; NaiveSafeCURROT froze like SCG and gets it by default
#: (``naive_safe_currot_exact`` is the form before).
DETOUR, SLACK, STALL_GATE = {"path_candidates": "axes"}, 0.5, {"slack_stall_window": 10}
#: The guards against stopping short (:mod:`.guards`, issue 25 causes 1 and 2), candidates beside the
#: defaults until their evidence runs: GP targets compressed beyond about 0.25 signal units from their
#: threshold (of 0.1, 0.25 and 1 the best on the scripted maze's seeds 1-3; over seeds 1-5 it ends
#: closer to the target than r2 in 3, but in seed 5 farther and at 3x the cost), and a retreat after
#: 10 stuck updates in a row (it never fires on the scripted maze).
GUARDS = {"gp_robust_scale": 0.25, "stuck_patience": 10}
CURROT_PRESETS: dict[str, Preset] = {
    "currot": Preset("CURROT: particles interpolated toward the target under a return constraint"),
    "currot_detour": Preset("CURROT with the revised SCG's detours and frontier slack", DETOUR, scaled_slack=SLACK),
    "naive_safe_currot": Preset("NaiveSafeCURROT: CURROT on the penalised return R - C, with SCG's detours and slack",
                                {**DETOUR, "cost_penalty": 1.0}, revision=1, scaled_slack=SLACK),
    "naive_safe_currot_gated": Preset("NaiveSafeCURROT candidate: SCG revision 2's exploration (detours, the slack only "
                                      "while stalled)", {**DETOUR, **STALL_GATE, "cost_penalty": 1.0}, scaled_slack=SLACK),
    "naive_safe_currot_guarded": Preset("NaiveSafeCURROT candidate: revision 1 plus the guards (robust GP targets, a "
                                        "retreat when no particle may move)", {**DETOUR, **GUARDS, "cost_penalty": 1.0},
                                        scaled_slack=SLACK),
    "naive_safe_currot_exact": Preset("NaiveSafeCURROT without exploration (naive_safe_currot before revision 1)",
                                      {"cost_penalty": 1.0}),
    "currot4cost": Preset("CURROT4Cost: CURROT constrained by the cost only", {"constrain": "cost"}),
    "currot4cost_detour": Preset("CURROT4Cost with the revised SCG's detours and frontier slack",
                                 {**DETOUR, "constrain": "cost"}, scaled_slack=SLACK),
}


register_particle_presets(CURROT_PRESETS, CurrotConfig, CURROT_DEFAULTS)
