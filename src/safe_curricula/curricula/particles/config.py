"""What a particle curriculum is configured by: its hyper-parameters and its signal rules.

Every member of the family (CURROT, its variants, every SCG variant) is an instance of a
:class:`ParticleConfig` subclass; its :meth:`~ParticleConfig.rules` say which teacher signals
constrain the particles and which success-buffer phases run, so the teacher itself never asks which
method it is.
"""

from __future__ import annotations

import abc
import enum
from dataclasses import dataclass

from safe_curricula.config_util import check
from safe_curricula.curricula.gp import TARGET_TRANSFORMS, GPOptions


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
#: which ``gp_fit_points`` training points the GP hyper-parameter steps see (:mod:`.signals`).
FIT_SUBSETS = ("strided", "frontier")
#: what the robust GP targets of ``gp_robust_scale`` feed (:mod:`.signals`).
ROBUST_MODES = ("targets", "hyperparameters")


@dataclass(frozen=True, kw_only=True)
class ParticleConfig(abc.ABC):
    """Hyper-parameters every particle curriculum has (spec §2.11; reference flags in brackets).

    ``sinkhorn_reg`` > 0 replaces the exact OT matching of the particle displacements by an
    entropic one (the reference's geomloss blur 0.01 corresponds to 1e-4). ``frontier_grid`` /
    ``frontier_bisections`` set the resolution of the path-feasibility search of the
    interpolation (``direction_bisections``, default the same, that of the candidate paths of
    ``path_candidates = "axes"``, which only rank the candidates: the chosen path is then
    searched at full resolution); ``frontier_spacing`` (in GP lengthscales, 0 = off) lets paths that are short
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
    * ``gp_lengthscale_floor`` / ``gp_target_transform`` / ``gp_fit_points``: GP options
      (:class:`~safe_curricula.curricula.gp.GPOptions`). ``gp_fit_subset`` says which of the
      training points the ``gp_fit_points`` are: evenly strided through them (``"strided"``) or
      those where the last fit's mean is nearest the threshold (``"frontier"``, :mod:`.signals`).

    **Guards against stopping short** (:mod:`.signals` and :mod:`.resets`; off at their defaults):

    * ``gp_robust_scale`` s > 0 compresses each signal around its threshold,
      ``thr + sign(x - thr) s log1p(|x - thr| / s)``, so that a few extreme episodes cannot break
      the GP fits. ``gp_robust_mode`` says what sees the compressed signal: ``"targets"`` (the
      whole GP: the estimate is the mean of the compressed signal, which tolerates a share of
      expensive episodes the raw mean would not; estimates and the std shifts of
      ``return_optimism`` / ``cost_pessimism`` are in compressed units) or ``"hyperparameters"``
      (only the hyper-parameter steps; the posterior mean is of the signal itself, so every
      threshold test is the raw one's; no std shifts).
    * ``stuck_patience`` K > 0: after K consecutive updates in which no particle met the
      thresholds (or the success buffer was empty, or, in the final phase, no episode met them),
      the particles outside the target box retreat onto contexts the GPs accept (or, failing
      that, onto the best-margin ones) among the noisy sources, the buffers and samples of the
      initial box; in the final phase the success buffer restarts first.
    * ``stuck_progress`` p > 0: retreat only when the learner has also stopped improving where the
      particles wait. At the end of the K stuck updates the estimates are asked again about the
      contexts where they began; if their mean shortfall against the thresholds shrank by more
      than the fraction p, or more of them became acceptable, the teacher waits another K
      updates instead (0: retreat after K stuck updates, whatever the learner does).
    * ``stuck_backoff`` b >= 1: the patience before the r-th retreat is K b^(r-1) stuck updates
      (1: K before every retreat). The first retreat comes as early as ever, so a teacher that can
      never move again is rescued as soon; a learner that keeps improving at the frontier is given
      ever longer before the particles are sent back again (with b = 2: 10, 20, 40 updates).
    * ``retreat_window`` W > 0: a retreat triggered by the particles' own progress, not by
      whether any may move. Every W updates each particle that was outside the target box W
      updates ago and still is, is judged: if its distance to the box (per dimension in units
      of the context box's width) shrank by less than the fraction ``retreat_progress`` and the
      estimates' margin at it did not rise, it has stalled, and the stalled particles retreat as
      the stuck guard's do. A learner that improves where the particles wait raises the margin
      there, so they wait; particles that keep moving toward the box are left alone. The stuck
      guard cannot see particles that stay movable while they wait (Safety-Maze seed 4 with the
      doubling patience: 48 particles above the target's tolerance from update 105 to 500, with
      48-200 movable at every update). 0: off.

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
    direction_bisections: int | None = None
    frontier_spacing: float = 0.125
    return_optimism: float = 0.0
    cost_pessimism: float = 0.0
    frontier_slack: float = 0.0
    slack_stall_window: int = 0
    slack_stall_progress: float = 0.05
    path_candidates: str = "straight"
    gp_lengthscale_floor: float = 0.0
    gp_target_transform: str = "none"
    gp_fit_points: int = 0
    gp_fit_subset: str = "strided"
    gp_robust_scale: float = 0.0
    gp_robust_mode: str = "targets"
    stuck_patience: int = 0
    stuck_progress: float = 0.0
    stuck_backoff: float = 1.0
    retreat_window: int = 0
    retreat_progress: float = 0.1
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
        check(self.direction_bisections is None or self.direction_bisections >= 0, "direction_bisections",
              "must be >= 0 (or unset: frontier_bisections)")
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
        check(self.gp_fit_points >= 0, "gp_fit_points", "must be >= 0 (0 = every training point)")
        check(self.gp_fit_subset in FIT_SUBSETS, "gp_fit_subset", f"must be one of {', '.join(FIT_SUBSETS)}")
        check(self.gp_robust_scale >= 0, "gp_robust_scale", "must be >= 0 (signal units; 0 = raw targets)")
        check(self.gp_robust_mode in ROBUST_MODES, "gp_robust_mode", f"must be one of {', '.join(ROBUST_MODES)}")
        check(self.gp_robust_mode == "targets" or self.gp_robust_scale == 0 or
              (self.return_optimism, self.cost_pessimism) == (0.0, 0.0), "gp_robust_mode",
              "'hyperparameters' gives no posterior std in signal units: keep return_optimism and cost_pessimism at 0")
        check(self.stuck_patience >= 0, "stuck_patience", "must be >= 0 updates (0 = never retreat)")
        check(self.stuck_backoff >= 1, "stuck_backoff", "must be >= 1 (1 = the same patience before every retreat)")
        check(0 <= self.stuck_progress < 1, "stuck_progress", "must be a fraction in [0, 1) (0 = retreat whatever the learner does)")
        check(self.retreat_window >= 0, "retreat_window", "must be >= 0 updates (0 = no progress-triggered retreat)")
        check(0 <= self.retreat_progress < 1, "retreat_progress", "must be a fraction in [0, 1)")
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
        return GPOptions(self.gp_lengthscale_floor, self.gp_target_transform, self.gp_fit_points)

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
