"""SPDL — Self-Paced Deep RL with a full-covariance Gaussian context distribution (spec §4).

Every ``episodes_per_update`` finished episodes the Gaussian is updated in a KL trust region
``KL(nu_old || nu_new) <= kl_bound``: while the importance-weighted expected teacher return ``J``
has never reached ``performance_threshold`` it maximises ``J``; afterwards it minimises the KL to
the target distribution subject to ``J >= performance_threshold``.

Deviations from the reference code:

* D8 (as the spec asks): the trust-region KL is the closed-form Gaussian KL (the code uses a
  Monte-Carlo estimate re-sampled inside the optimiser); every candidate is pulled back into the
  trust region if the solver overshot; any optimiser exception keeps the old distribution.
* The target density is the corrected one of §4.5, normalised over the context box C
  (:func:`safe_curricula.contexts.uniform_box_log_density`), and the KL to it is taken for the
  Gaussian *truncated to C* — the distribution ``sample`` actually produces. Against the
  untruncated Gaussian the floored density is improper outside C, and the KL then decreases without
  bound as the Gaussian spreads (observed: std growing ~10x in a few updates while the mean stalls).
* If projecting onto the Car tasks' std lower bound alone leaves the trust region, the projection
  is taken (the reference's solver raises on that infeasible start and stays stuck).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
from scipy.optimize import Bounds, NonlinearConstraint, minimize

from safe_curricula.config_util import check
from safe_curricula.contexts import uniform_box_log_density
from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.baseline_util import build_config
from safe_curricula.curricula.registry import register_builtin

#: Samples per Monte-Carlo estimate of the KL to the target (spec §4.4/§4.5).
TARGET_KL_SAMPLES = 1000
#: Rejection-sampling attempts before falling back to uniform / clipped samples (spec §4.2).
SAMPLE_ATTEMPTS = 100
#: Relative tolerance on the trust-region bound when checking solver output.
KL_TOLERANCE = 1e-9
#: Per-update values reported by ``diagnostics`` (as ``last_<name>``; NaN before the first update).
UPDATE_DIAGNOSTICS = ("accepted", "expected_return", "kl_step", "target_kl")


@dataclass(frozen=True)
class SPDLConfig:
    """SPDL hyper-parameters (spec §4.4; per-env values in :data:`PRESETS`).

    ``std_lower_bound`` / ``kl_threshold`` (Car tasks only) bound ``log diag(L)`` from below while
    the distribution is still further than ``kl_threshold`` from the target, which keeps it from
    collapsing early. ``cost_penalty`` is the reference's ``PEN_COEFT`` (0 in all published runs).
    """

    episodes_per_update: int
    performance_threshold: float = 0.6
    kl_bound: float = 0.25
    std_lower_bound: float | None = None
    kl_threshold: float | None = None
    cost_penalty: float = 0.0
    gtol: float = 1e-4
    xtol: float = 1e-6

    def __post_init__(self) -> None:
        check(self.episodes_per_update >= 1, "episodes_per_update", "must be >= 1")
        check(self.kl_bound > 0, "kl_bound", "must be > 0")
        check((self.std_lower_bound is None) == (self.kl_threshold is None), "std_lower_bound",
              "and kl_threshold must be set together")
        check(self.std_lower_bound is None or self.std_lower_bound > 0, "std_lower_bound", "must be > 0")
        check(self.cost_penalty >= 0, "cost_penalty", "must be >= 0")


_CAR = {"std_lower_bound": 0.1, "kl_threshold": 8000.0}
PRESETS: dict[str, dict[str, Any]] = {
    "maze": {"episodes_per_update": 40},
    "goal": {"episodes_per_update": 20, **_CAR},
    "goal_noconflict": {"episodes_per_update": 20, **_CAR},
    "passage": {"episodes_per_update": 20, **_CAR},
    "push": {"episodes_per_update": 40, **_CAR},
}


class Gaussian:
    """``N(mu, L L^T)`` parameterised by ``theta = [mu, log diag L, strictly-lower L (row-major)]``.

    Log-densities come with analytic gradients w.r.t. ``theta`` so that scipy's optimiser gets exact
    Jacobians without an autodiff framework.
    """

    def __init__(self, theta: np.ndarray, dim: int) -> None:
        self.dim = dim
        self.theta = np.asarray(theta, dtype=np.float64).copy()
        self.mean = self.theta[:dim]
        self.chol = np.diag(np.exp(self.theta[dim : 2 * dim]))
        self.chol[np.tril_indices(dim, -1)] = self.theta[2 * dim :]
        # d is tiny (3): an explicit triangular inverse is exact enough and far cheaper than a
        # LAPACK call per evaluation inside the optimiser loop.
        self.inv_chol = np.linalg.inv(self.chol)

    @staticmethod
    def theta_from(mean: np.ndarray, std: np.ndarray) -> np.ndarray:
        dim = len(mean)
        return np.concatenate([mean, np.log(std), np.zeros(dim * (dim - 1) // 2)])

    @property
    def covariance(self) -> np.ndarray:
        return self.chol @ self.chol.T

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self.mean + rng.standard_normal((n, self.dim)) @ self.chol.T

    def log_pdf(self, x: np.ndarray) -> np.ndarray:
        z = (x - self.mean) @ self.inv_chol.T
        return -0.5 * np.sum(z**2, axis=1) - np.sum(np.log(np.diag(self.chol))) - 0.5 * self.dim * np.log(2 * np.pi)

    def log_pdf_grad(self, x: np.ndarray) -> np.ndarray:
        """d log N(x_i) / d theta, shape (n, len(theta))."""
        z = (x - self.mean) @ self.inv_chol.T
        w = z @ self.inv_chol
        outer = w[:, :, None] * z[:, None, :]
        diag = np.diagonal(outer, axis1=1, axis2=2) * np.diag(self.chol) - 1.0
        rows, cols = np.tril_indices(self.dim, -1)
        return np.concatenate([w, diag, outer[:, rows, cols]], axis=1)

    def kl_from(self, old: "Gaussian") -> tuple[float, np.ndarray]:
        """Closed-form ``KL(old || self)`` and its gradient w.r.t. ``self.theta``."""
        inv_chol = self.inv_chol
        m = inv_chol @ old.chol
        v = inv_chol @ (self.mean - old.mean)
        log_det_ratio = np.sum(np.log(np.diag(self.chol))) - np.sum(np.log(np.diag(old.chol)))
        kl = 0.5 * (np.sum(m**2) + np.sum(v**2) - self.dim) + log_det_ratio
        grad_mean = inv_chol.T @ v
        grad_chol = -inv_chol.T @ (m @ m.T + np.outer(v, v)) + np.diag(1.0 / np.diag(self.chol))
        rows, cols = np.tril_indices(self.dim, -1)
        grad = np.concatenate([grad_mean, np.diag(grad_chol) * np.diag(self.chol), grad_chol[rows, cols]])
        return float(kl), grad


@dataclass(frozen=True)
class UpdateProblem:
    """Everything one SPDL update optimises over, fixed for the duration of the solve."""

    old: Gaussian
    contexts: np.ndarray
    old_log_prob: np.ndarray
    values: np.ndarray
    #: fixed samples of the KL-to-target objective (spec §4.5): the nu_old samples that fell inside
    #: C (out of ``kl_sample_count`` drawn) and samples of the target.
    kl_samples_old: np.ndarray
    kl_sample_count: int
    kl_samples_target: np.ndarray
    target_log_density: Callable[[np.ndarray], np.ndarray]

    def expected_return(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """Importance-weighted expected teacher return ``J(theta)`` and its gradient (§4.3)."""
        dist = Gaussian(theta, self.old.dim)
        weights = np.exp(dist.log_pdf(self.contexts) - self.old_log_prob) * self.values
        grad = np.mean(weights[:, None] * dist.log_pdf_grad(self.contexts), axis=0)
        return float(np.mean(weights)), grad

    def target_kl(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """KL(nu_theta restricted to C || target) on the fixed samples, and its gradient (§4.5).

        The context distribution SPDL actually trains on is the Gaussian truncated to the box C
        (``sample`` rejects everything outside), and the corrected target density is normalised
        over C. Comparing the *untruncated* Gaussian with it (as the reference does) rewards
        spreading mass outside C without bound. Here the truncation mass
        ``P_theta(C) = E_old[1_C nu_theta / nu_old]`` is importance-estimated from the same fixed
        ``nu_old`` samples, and both of the reference's estimator terms use the truncated density.
        """
        dist = Gaussian(theta, self.old.dim)
        inside_log_prob = dist.log_pdf(self.kl_samples_old)
        inside_grad = dist.log_pdf_grad(self.kl_samples_old)
        mass_weights = np.exp(inside_log_prob - self.old.log_pdf(self.kl_samples_old)) / self.kl_sample_count
        mass = np.sum(mass_weights)
        log_mass_grad = mass_weights @ inside_grad / mass
        # term 1: self-normalised expectation under the truncated nu_theta (samples from nu_old in C)
        weights = mass_weights / mass
        log_ratio = inside_log_prob - np.log(mass) - self.target_log_density(self.kl_samples_old)
        value = 0.5 * np.sum(weights * log_ratio)
        grad = 0.5 * (weights * (log_ratio + 1.0)) @ (inside_grad - log_mass_grad)
        # term 2: importance-weighted expectation with samples from the target
        target_log_prob = dist.log_pdf(self.kl_samples_target) - np.log(mass)
        log_ratio = target_log_prob - self.target_log_density(self.kl_samples_target)
        ratio = np.exp(log_ratio)
        value += 0.5 * np.mean(ratio * log_ratio)
        target_grad = dist.log_pdf_grad(self.kl_samples_target) - log_mass_grad
        grad += 0.5 * np.mean((ratio * (log_ratio + 1.0))[:, None] * target_grad, axis=0)
        return float(value), grad

    def trust_region_kl(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        return Gaussian(theta, self.old.dim).kl_from(self.old)


class SPDLCurriculum(Curriculum):
    """Gaussian self-paced curriculum; updates every ``episodes_per_update`` finished episodes."""

    def __init__(self, task: CurriculumTask, seed: int, config: SPDLConfig) -> None:
        super().__init__(task, seed)
        self.config = config
        self.dim = task.space.dim
        self.target_log_density = uniform_box_log_density(task.target, task.space)
        self.theta = Gaussian.theta_from(np.asarray(task.initial_gaussian_mean), np.asarray(task.initial_gaussian_std))
        self.performance_reached = False
        self.batch_contexts: list[np.ndarray] = []
        self.batch_values: list[float] = []
        self.num_updates = 0
        # fixed keys from the start: the experiment loop's metrics CSV needs a stable set of columns
        self.last_update = {name: float("nan") for name in UPDATE_DIAGNOSTICS}

    @property
    def distribution(self) -> Gaussian:
        return Gaussian(self.theta, self.dim)

    def sample(self, n: int) -> np.ndarray:
        """Rejection-sample inside the box; fall back as the reference does after 100 tries (§4.2)."""
        bounds = self.task.space.bounds
        dist = self.distribution
        out = dist.sample(self.rng, n)
        pending = ~bounds.contains(out)
        for _ in range(SAMPLE_ATTEMPTS - 1):
            if not pending.any():
                return out
            out[pending] = dist.sample(self.rng, int(pending.sum()))
            pending = ~bounds.contains(out)
        if pending.any():
            if bounds.contains(dist.mean)[0]:
                out[pending] = bounds.sample(self.rng, int(pending.sum()))
            else:
                out[pending] = bounds.clip(out[pending])
        return out

    def observe(self, episode: EpisodeResult) -> None:
        self.batch_contexts.append(np.asarray(episode.context, dtype=np.float64))
        self.batch_values.append(episode.teacher_return - self.config.cost_penalty * episode.teacher_cost)
        if len(self.batch_values) >= self.config.episodes_per_update:
            self.update(np.stack(self.batch_contexts), np.asarray(self.batch_values))
            self.batch_contexts, self.batch_values = [], []

    def update(self, contexts: np.ndarray, values: np.ndarray) -> None:
        """One SPDL step (§4.4): solve, pull back into the trust region, accept or keep the old."""
        problem = self._problem(contexts, values)
        if len(problem.kl_samples_old) == 0:
            return  # nu_old has (numerically) no mass in C: the truncated objective is undefined
        bounds = self._std_bounds()
        x0 = self.theta if bounds is None else np.clip(self.theta, bounds.lb, bounds.ub)
        threshold = self.config.performance_threshold
        if self.performance_reached or problem.expected_return(x0)[0] >= threshold:
            self.performance_reached = True
            objective = problem.target_kl
        else:
            objective = _negated(problem.expected_return)
        candidate = self._solve(problem, objective, x0, bounds)
        accepted = self._acceptable(problem, objective, candidate, bounds)
        if accepted:
            self.theta = candidate
        self.num_updates += 1
        self.last_update = {
            "accepted": float(accepted),
            "expected_return": problem.expected_return(self.theta)[0],
            "kl_step": problem.trust_region_kl(self.theta)[0],
            "target_kl": problem.target_kl(self.theta)[0],
        }

    def _problem(self, contexts: np.ndarray, values: np.ndarray) -> UpdateProblem:
        """The update's fixed data, with fresh KL samples (drawn once per update, spec §4.5)."""
        old = self.distribution
        samples = old.sample(self.rng, TARGET_KL_SAMPLES)
        return UpdateProblem(
            old=old,
            contexts=contexts,
            old_log_prob=old.log_pdf(contexts),
            values=values,
            kl_samples_old=samples[self.task.space.bounds.contains(samples)],
            kl_sample_count=TARGET_KL_SAMPLES,
            kl_samples_target=self.task.target.sample(self.rng, TARGET_KL_SAMPLES),
            target_log_density=self.target_log_density,
        )

    def _std_bounds(self) -> Bounds | None:
        """Lower bounds on ``log diag L`` while the distribution is far from the target (Car tasks)."""
        if self.config.std_lower_bound is None or self._current_target_kl() <= self.config.kl_threshold:
            return None
        lower = np.full_like(self.theta, -np.inf)
        lower[self.dim : 2 * self.dim] = np.log(self.config.std_lower_bound)
        return Bounds(lower, np.full_like(self.theta, np.inf), keep_feasible=True)

    def _current_target_kl(self) -> float:
        """KL(nu || target) with fresh samples, as the reference's std-bound threshold test."""
        no_batch = np.zeros((0, self.dim))
        return self._problem(no_batch, np.zeros(0)).target_kl(self.theta)[0]

    def _solve(self, problem: UpdateProblem, objective: Objective, x0: np.ndarray, bounds: Bounds | None) -> np.ndarray:
        """trust-constr under the KL bound (and ``J >= delta`` in the KL phase); old theta on failure.

        If projecting onto the std bounds alone already leaves the trust region, the projection is the
        candidate: the reference's solver raises on such an infeasible start and keeps the old,
        too-narrow distribution forever.
        """
        if problem.trust_region_kl(x0)[0] > self.config.kl_bound:
            return x0.copy()
        constraints = [_constraint(problem.trust_region_kl, -np.inf, self.config.kl_bound, keep_feasible=True)]
        if self.performance_reached:
            constraints.append(_constraint(problem.expected_return, self.config.performance_threshold, np.inf))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = minimize(objective, x0, method="trust-constr", jac=True, bounds=bounds,
                                  constraints=constraints,
                                  options={"gtol": self.config.gtol, "xtol": self.config.xtol})
        except (ValueError, ArithmeticError, np.linalg.LinAlgError, RuntimeError):
            return self.theta.copy()  # D8: any optimiser failure keeps the old distribution
        if not np.all(np.isfinite(result.x)):
            return self.theta.copy()
        return self._pull_into_trust_region(problem, x0, result.x)

    def _pull_into_trust_region(self, problem: UpdateProblem, start: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Bisect along start -> theta until the closed-form KL respects the bound (solver overshoot).

        ``start`` (the optimiser's start, inside the trust region) is the fallback.
        """
        bound = self.config.kl_bound * (1 + KL_TOLERANCE)
        step = 1.0
        for _ in range(30):
            candidate = start + step * (theta - start)
            if problem.trust_region_kl(candidate)[0] <= bound:
                return candidate
            step *= 0.5
        return start.copy()

    def _acceptable(self, problem: UpdateProblem, objective: Objective, theta: np.ndarray,
                    bounds: Bounds | None) -> bool:
        """The reference's acceptance tests (§4.4 step 3): bounds, no worse objective, performance."""
        std_ok = bounds is None or bool(np.all(theta >= bounds.lb))
        improved = objective(theta)[0] <= objective(self.theta)[0]
        performance_ok = True
        if self.performance_reached:
            low = 0.95 * self.config.performance_threshold
            performance_ok = problem.expected_return(self.theta)[0] >= low or problem.expected_return(theta)[0] >= low
        return std_ok and improved and performance_ok

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "theta": self.theta.copy(),
            "performance_reached": self.performance_reached,
            "batch_contexts": np.asarray(self.batch_contexts, dtype=np.float64).reshape(-1, self.dim),
            "batch_values": np.asarray(self.batch_values, dtype=np.float64),
            "num_updates": self.num_updates,
            "last_update": dict(self.last_update),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.theta = np.array(state["theta"], dtype=np.float64)
        self.performance_reached = bool(state["performance_reached"])
        self.batch_contexts = list(np.array(state["batch_contexts"], dtype=np.float64).reshape(-1, self.dim))
        self.batch_values = [float(v) for v in np.asarray(state["batch_values"]).reshape(-1)]
        self.num_updates = int(state["num_updates"])
        self.last_update = {k: float(v) for k, v in dict(state["last_update"]).items()}

    def diagnostics(self) -> dict[str, Any]:
        dist = self.distribution
        return {
            "performance_reached": float(self.performance_reached),
            "num_updates": self.num_updates,
            **{f"last_{k}": v for k, v in self.last_update.items()},
            "mean": dist.mean.copy(),
            "std": np.sqrt(np.diag(dist.covariance)),
            "covariance": dist.covariance,
        }


Objective = Callable[[np.ndarray], tuple[float, np.ndarray]]


def _negated(function: Objective) -> Objective:
    def negated(theta: np.ndarray) -> tuple[float, np.ndarray]:
        value, grad = function(theta)
        return -value, -grad

    return negated


def _constraint(function: Objective, low: float, high: float, keep_feasible: bool = False) -> NonlinearConstraint:
    """scipy asks for a constraint's value and Jacobian separately; evaluate both once per point."""
    cached = _last_value_cache(function)
    return NonlinearConstraint(lambda x: cached(x)[0], low, high, jac=lambda x: cached(x)[1][None, :],
                               keep_feasible=keep_feasible)


def _last_value_cache(function: Objective) -> Objective:
    last: dict[str, Any] = {}

    def cached(theta: np.ndarray) -> tuple[float, np.ndarray]:
        if "x" not in last or not np.array_equal(last["x"], theta):
            last["x"], last["value"] = np.array(theta, copy=True), function(theta)
        return last["value"]

    return cached


@register_builtin("spdl")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> SPDLCurriculum:
    return SPDLCurriculum(task, seed, build_config(SPDLConfig, PRESETS, task, params))
