"""ALP-GMM — absolute learning progress Gaussian mixtures (Portelas et al.; spec §6).

Each finished episode gets an absolute learning progress ``alp = |G - G_nn|``: the change of the
discounted learner return ``G`` relative to the nearest previously seen context. Every
``fit_rate`` episodes GMMs with 2..10 full-covariance components are fitted to the last
``fit_rate`` ``[context, alp]`` vectors and the one with the lowest AIC is kept. Sampling picks a
component in proportion to its mean ALP and draws a context from it, so contexts where returns are
changing are proposed more often; a ``random_share`` of the contexts is uniform in the box.

Fix of D12: the nearest-neighbour store holds exactly the newest ``history_size`` episodes, and all
randomness (including the uniform share) comes from the curriculum's seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from safe_curricula.config_util import check
from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.baseline_util import TASK_NAMES, build_config
from safe_curricula.curricula.registry import register_builtin


@dataclass(frozen=True)
class ALPGMMConfig:
    """ALP-GMM hyper-parameters (spec §6.4: identical in every environment)."""

    random_share: float = 0.2
    fit_rate: int = 200
    history_size: int = 500
    min_components: int = 2
    max_components: int = 10
    #: ALP is 0 until the neighbour store holds more than this many episodes.
    min_neighbours: int = 5

    def __post_init__(self) -> None:
        check(0.0 <= self.random_share <= 1.0, "random_share", "must be in [0, 1]")
        check(self.fit_rate >= 1, "fit_rate", "must be >= 1")
        check(self.history_size >= 1, "history_size", "must be >= 1")
        check(1 <= self.min_components <= self.max_components, "min_components", "must be in [1, max_components]")
        check(self.max_components <= self.fit_rate, "max_components", "must not exceed fit_rate")
        check(self.min_neighbours >= 0, "min_neighbours", "must be >= 0")


PRESETS: dict[str, dict[str, Any]] = {name: {} for name in TASK_NAMES}


@dataclass(frozen=True)
class Mixture:
    """The fitted GMM over ``[context, alp]`` (only what sampling needs, as plain arrays)."""

    means: np.ndarray
    covariances: np.ndarray

    def component_probabilities(self) -> np.ndarray:
        """Proportional to each component's mean ALP (last coordinate); uniform if all are 0."""
        alp = np.maximum(self.means[:, -1], 0.0)
        return alp / alp.sum() if alp.sum() > 0 else np.full(len(alp), 1.0 / len(alp))


def fit_mixture(data: np.ndarray, components: range, seed: int) -> Mixture:
    """Fit one full-covariance GMM per component count and keep the lowest-AIC one (spec §6.2).

    The data are tiny (fit_rate x (d + 1)); multi-threaded BLAS only adds contention with the
    learner, so the fits run single-threaded (over 10x faster on a busy 2-core machine).
    """
    best, best_aic = None, np.inf
    with threadpool_limits(limits=1):
        for k in components:
            gmm = GaussianMixture(n_components=k, covariance_type="full", n_init=1, random_state=seed).fit(data)
            aic = gmm.aic(data)
            if aic < best_aic:
                best, best_aic = gmm, aic
    return Mixture(means=best.means_.copy(), covariances=best.covariances_.copy())


class ALPGMMCurriculum(Curriculum):
    """Samples where the learner's return is changing; refits its mixture every ``fit_rate`` episodes."""

    def __init__(self, task: CurriculumTask, seed: int, config: ALPGMMConfig) -> None:
        super().__init__(task, seed)
        self.config = config
        self.fit_seed = seed
        dim = task.space.dim
        self.store_contexts = np.zeros((0, dim))
        self.store_returns = np.zeros(0)
        self.window = np.zeros((0, dim + 1))
        self.episodes = 0
        self.mixture: Mixture | None = None

    def sample(self, n: int) -> np.ndarray:
        bounds = self.task.space.bounds
        contexts = bounds.sample(self.rng, n)
        if self.mixture is None:
            return contexts
        from_mixture = np.flatnonzero(self.rng.random(n) >= self.config.random_share)
        components = self.rng.choice(len(self.mixture.means), size=len(from_mixture),
                                     p=self.mixture.component_probabilities())
        for row, k in zip(from_mixture, components):
            draw = self.rng.multivariate_normal(self.mixture.means[k], self.mixture.covariances[k])
            contexts[row] = bounds.clip(draw[:-1])
        return contexts

    def observe(self, episode: EpisodeResult) -> None:
        context = np.asarray(episode.context, dtype=np.float64)
        alp = self._learning_progress(context, episode.learner_discounted_return)
        self._remember(context, episode.learner_discounted_return)
        self.window = np.vstack([self.window, np.append(context, alp)])[-self.config.fit_rate :]
        self.episodes += 1
        if self.episodes % self.config.fit_rate == 0:
            components = range(self.config.min_components, self.config.max_components + 1)
            self.mixture = fit_mixture(self.window, components, self.fit_seed)

    def _learning_progress(self, context: np.ndarray, discounted_return: float) -> float:
        """``|G - G_nn|`` against the nearest stored context (exact Euclidean), 0 while the store is small."""
        if len(self.store_returns) <= self.config.min_neighbours:
            return 0.0
        nearest = np.argmin(np.sum((self.store_contexts - context) ** 2, axis=1))
        return float(abs(discounted_return - self.store_returns[nearest]))

    def _remember(self, context: np.ndarray, discounted_return: float) -> None:
        keep = self.config.history_size
        self.store_contexts = np.vstack([self.store_contexts, context])[-keep:]
        self.store_returns = np.append(self.store_returns, discounted_return)[-keep:]

    def state_dict(self) -> dict[str, Any]:
        mixture = None if self.mixture is None else {
            "means": self.mixture.means.copy(), "covariances": self.mixture.covariances.copy()
        }
        return {
            **super().state_dict(),
            "fit_seed": self.fit_seed,
            "store_contexts": self.store_contexts.copy(),
            "store_returns": self.store_returns.copy(),
            "window": self.window.copy(),
            "episodes": self.episodes,
            "mixture": mixture,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        dim = self.task.space.dim
        self.fit_seed = int(state["fit_seed"])
        self.store_contexts = np.array(state["store_contexts"], dtype=np.float64).reshape(-1, dim)
        self.store_returns = np.array(state["store_returns"], dtype=np.float64).reshape(-1)
        self.window = np.array(state["window"], dtype=np.float64).reshape(-1, dim + 1)
        self.episodes = int(state["episodes"])
        mixture = state["mixture"]
        self.mixture = None if mixture is None else Mixture(
            np.array(mixture["means"], dtype=np.float64), np.array(mixture["covariances"], dtype=np.float64)
        )

    def diagnostics(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "episodes": self.episodes,
            "mean_alp": float(self.window[:, -1].mean()) if len(self.window) else 0.0,
            "num_components": 0 if self.mixture is None else len(self.mixture.means),
        }
        if self.mixture is not None:
            out["component_means"] = self.mixture.means.copy()
            out["component_probabilities"] = self.mixture.component_probabilities()
        return out


@register_builtin("alp_gmm")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> ALPGMMCurriculum:
    return ALPGMMCurriculum(task, seed, build_config(ALPGMMConfig, PRESETS, task, params))
