"""The teacher's estimates of its signals: GPs of the return and the cost, and their threshold tests.

After each buffer update the GPs are refitted on the fail buffer and the real success-buffer
entries (spec §2.7). A context *satisfies* the estimates when every used signal's estimate meets
its threshold (:meth:`SignalEstimates.margin`): the particles that do not are reset, the ones that
do may move, and the interpolation keeps them where the estimates stay satisfied. The estimate is
the GP mean, shifted by ``return_optimism`` / ``cost_pessimism`` posterior standard deviations when
those are set (exploration past the frontier, :class:`~.config.ParticleConfig`).

**Robust GP targets** (``gp_robust_scale`` s > 0; issue 25, cause 2). A few episodes parked in a
hazard (teacher costs in the hundreds where most cost 0-30, or penalised returns down to -977)
drive the GP hyper-parameters into a flat fit (the tail's mean everywhere) or a spike fit (a
lengthscale far below the context range, the prior mean between the data): signals that large are
far outside the range the hyper-parameters start from and can follow in a few Adam steps per
update. The compressed signal ``t(x) = thr + sign(x - thr) s log1p(|x - thr| / s)`` is monotone,
the identity to first order within about s of the threshold ``thr``, logarithmic beyond, and maps
``thr`` to itself (with s = 0.25 and a threshold of 1, costs of 0, 5, 30 and 1000 count as 0.6,
1.7, 2.2 and 3.1). What sees it is ``gp_robust_mode``:

* ``"targets"``: the whole GP. Every single episode stays on its side of the threshold, but the
  estimate becomes the mean of ``t(x)``, and the mean of a concave compression tolerates expensive
  episodes: with the values above, a context where a quarter of the episodes cost 30 and the rest
  0 (mean cost 7.6) counts as safe against D~ = 1; the raw mean tolerates a share of 1/30.
  :func:`expand` maps such estimates back to signal units for reporting.
* ``"hyperparameters"``: only the hyper-parameter steps; the posterior then conditions on the
  signal itself (:meth:`ExactGP.fit`'s ``fit_targets``). The extremes cannot set the smoothness,
  and the estimate is the raw signal's mean, so every threshold test means what it did.

Off by default (s = 0: the raw signals).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from safe_curricula.curricula.gp import ExactGP, squared_distances
from safe_curricula.curricula.particles.buffers import Entries
from safe_curricula.curricula.particles.config import ParticleConfig, SignalRules
from safe_curricula.curricula.particles.interpolation import Estimate


def compress(values: np.ndarray, threshold: float, scale: float) -> np.ndarray:
    """``t(x)`` of the module docstring; ``scale`` 0 returns ``values`` itself (no transform)."""
    if scale == 0.0:
        return values
    offset = values - threshold
    return threshold + np.sign(offset) * scale * np.log1p(np.abs(offset) / scale)


def expand(values: np.ndarray, threshold: float, scale: float) -> np.ndarray:
    """Inverse of :func:`compress`: an estimate of the compressed signal back in signal units."""
    if scale == 0.0:
        return values
    offset = values - threshold
    return threshold + np.sign(offset) * scale * np.expm1(np.abs(offset) / scale)


def _shifted_margin(
    gp: ExactGP, points: np.ndarray, sq_dist: np.ndarray | None, stds: float, threshold: float, upper: bool
) -> np.ndarray:
    """Margin of ``mean + stds * std`` against ``threshold`` (``<=`` if ``upper``, else ``>=``).

    The std (a triangular solve per point) is only computed where it can flip the sign: the shift
    is at most ``stds * prior_std``, so points that clear the threshold by more keep the plain
    mean's margin sign. Callers use only the sign; it is exact everywhere. ``sq_dist``: see
    :meth:`ExactGP.predict`.
    """
    mean = gp.predict(points, sq_dist)
    margin = threshold - mean if upper else mean - threshold
    if stds == 0.0:
        return margin
    sign = -1.0 if upper else 1.0
    undecided = np.flatnonzero(np.abs(margin) <= stds * gp.prior_std)
    margin[undecided] += sign * stds * gp.std(points[undecided], None if sq_dist is None else sq_dist[undecided])
    return margin


@dataclass(frozen=True)
class SignalEstimates:
    """One GP per signal the rules use (``None`` for an ignored one), and the tests against them.

    With ``robust_scale`` > 0 the GPs are fitted as ``robust_mode`` says (module docstring); margins
    are in the units the GPs estimate (only their sign matters), :meth:`threshold_breaches` reports
    in signal units.
    """

    rules: SignalRules
    gp_return: ExactGP | None
    gp_cost: ExactGP | None
    robust_scale: float = 0.0
    robust_mode: str = "targets"
    return_optimism: float = 0.0
    cost_pessimism: float = 0.0
    fit_subset: str = "strided"

    @classmethod
    def for_config(cls, config: ParticleConfig, rules: SignalRules) -> "SignalEstimates":
        options = config.gp_options
        return cls(
            rules,
            gp_return=ExactGP(options=options) if rules.delta is not None else None,
            gp_cost=ExactGP(options=options) if rules.delta_c is not None else None,
            robust_scale=config.gp_robust_scale,
            robust_mode=config.gp_robust_mode,
            return_optimism=config.return_optimism,
            cost_pessimism=config.cost_pessimism,
            fit_subset=config.gp_fit_subset,
        )

    def fit(self, data: Entries) -> None:
        """Refit the GPs on ``data`` (kept as they are while there is none)."""
        if len(data) == 0:
            return
        contexts = np.asarray(data.contexts, dtype=np.float64)
        # both GPs train on the same contexts, and before this fit both conditioned on the same ones:
        # the distances among the new contexts, and to the old ones (for the frontier subsets), serve both
        among = squared_distances(contexts, contexts)
        to_old = self._shared_squared_distances(contexts) if self.fit_subset == "frontier" else None
        if self.gp_return is not None:
            self._fit(self.gp_return, contexts, data.returns, self.rules.delta, among, to_old)
        if self.gp_cost is not None:
            self._fit(self.gp_cost, contexts, data.costs, self.rules.delta_c, among, to_old)

    def _fit(self, gp: ExactGP, contexts: np.ndarray, signal: np.ndarray, threshold: float,
             among: np.ndarray, to_old: np.ndarray | None) -> None:
        robust = compress(signal, threshold, self.robust_scale)
        subset = self._frontier_subset(gp, contexts, threshold, to_old)
        if self.robust_mode == "hyperparameters":
            gp.fit(contexts, signal, fit_targets=robust, subset=subset, sq_dist=among)
        else:
            gp.fit(contexts, robust, subset=subset, sq_dist=among)

    def _frontier_subset(self, gp: ExactGP, contexts: np.ndarray, threshold: float,
                         sq_dist: np.ndarray | None = None) -> np.ndarray | None:
        """With ``gp_fit_subset = "frontier"``: ``gp_fit_points`` training contexts around the last
        fit's threshold crossing, in their order (None: the GP's evenly strided ones).

        The particles stop where the estimate crosses its threshold, so the hyper-parameters should
        be learned where it does: a stride through the fail and success buffers spends most of its
        points far from the frontier (long-mastered contexts, long-failed ones). Half the points
        are the nearest to the threshold on each side of it (the other side fills in when one runs
        short): with a 0/1 signal and a threshold of 0.6, the nearest points overall would all be
        successes, and a fit on one side of the frontier cannot place it. The first fit has no
        estimate to rank by and takes the stride.
        """
        limit = gp.options.fit_points
        if self.fit_subset != "frontier" or limit == 0 or len(contexts) <= limit or not gp.is_fitted:
            return None
        offset = self.in_signal_units(gp.predict(contexts, sq_dist), threshold) - threshold
        above, below = (np.flatnonzero(side)[np.argsort(np.abs(offset[side]), kind="stable")]
                        for side in (offset >= 0, offset < 0))
        half = max(limit // 2, limit - len(below))
        return np.sort(np.concatenate((above[:half], below[:limit - min(half, len(above))])))

    def in_signal_units(self, estimate: np.ndarray, threshold: float) -> np.ndarray:
        """A GP mean in signal units: only ``"targets"`` mode estimates the compressed signal."""
        return expand(estimate, threshold, self.robust_scale if self.robust_mode == "targets" else 0.0)

    def margin(self, points: np.ndarray) -> np.ndarray:
        """``>= 0`` iff the estimates meet every used threshold at ``points`` (non-strict)."""
        return self._margin(points, lazy=False)

    def sign_margin(self, points: np.ndarray) -> np.ndarray:
        """:meth:`margin` where it is ``>= 0``; where it is negative, some negative number.

        The frontier scans and the particle tests compare margins with 0 only. A point whose cost
        estimate already breaks its threshold fails whatever the return estimate says, so the
        return GP is asked about the other points only: every comparison with 0 comes out as with
        :meth:`margin`, for a fraction of the kernel evaluations (they are most of the teacher's
        time). The cost goes first because it fails more often in the scans (47 % of a maze run's
        margin points against 22 % for the return). Anything that uses the values below 0 (means
        of shortfalls) calls :meth:`margin`.
        """
        return self._margin(points, lazy=True)

    def _margin(self, points: np.ndarray, lazy: bool) -> np.ndarray:
        margin = np.full(points.shape[0], np.inf)
        sq_dist = self._shared_squared_distances(points)
        for gp, stds, threshold, upper in ((self.gp_cost, self.cost_pessimism, self.rules.delta_c, True),
                                           (self.gp_return, self.return_optimism, self.rules.delta, False)):
            if gp is None:
                continue
            ask = np.flatnonzero(margin >= 0.0) if lazy else slice(None)
            margin[ask] = np.minimum(margin[ask], _shifted_margin(
                gp, points[ask], None if sq_dist is None else sq_dist[ask], stds, threshold, upper))
        return margin

    def _shared_squared_distances(self, points: np.ndarray) -> np.ndarray | None:
        """Distances from ``points`` to the training contexts when both GPs were fitted on the same ones.

        :meth:`fit` gives both the same contexts, so the margin computes the distances once (the
        interpolation asks for thousands of margins per update). ``None``: each GP computes its own.
        """
        gps = [gp for gp in (self.gp_return, self.gp_cost) if gp is not None and gp.is_fitted]
        if len(gps) < 2 or not np.array_equal(gps[0].inputs, gps[1].inputs):
            return None
        return squared_distances(np.atleast_2d(points), gps[0].inputs)

    def threshold_breaches(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """How far the GP means at ``points`` fall below delta / exceed delta_c, in signal units (>= 0)."""
        return_short = cost_excess = np.zeros(points.shape[0])
        if self.gp_return is not None:
            estimate = self.in_signal_units(self.gp_return.predict(points), self.rules.delta)
            return_short = np.maximum(self.rules.delta - estimate, 0.0)
        if self.gp_cost is not None:
            estimate = self.in_signal_units(self.gp_cost.predict(points), self.rules.delta_c)
            cost_excess = np.maximum(estimate - self.rules.delta_c, 0.0)
        return return_short, cost_excess

    def reference_rows(self) -> list[Estimate]:
        """The GP-mean constraint rows of the reference's solve, cost rows with lower bound 0 (D5)."""
        rows = []
        if self.gp_return is not None:
            rows.append(Estimate(self.gp_return.predict, self.gp_return.gradient, self.rules.delta, np.inf))
        if self.gp_cost is not None:
            rows.append(Estimate(self.gp_cost.predict, self.gp_cost.gradient, 0.0, self.rules.delta_c))
        return rows

    def shortest_lengthscale(self) -> float:
        """The smoothness the path search must resolve: the shorter of the GPs' lengthscales."""
        return min(gp.hyperparameters.lengthscale for gp in self._named().values() if gp is not None)

    def state_dict(self) -> dict[str, Any]:
        return {key: None if gp is None else gp.state_dict() for key, gp in self._named().items()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        for key, gp in self._named().items():
            if gp is not None:
                gp.load_state_dict(state[key])

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Each fitted GP's (lengthscale, output scale, noise): they show when it degenerates.

        A degenerate GP freezes the particles. As arrays they go to the curriculum snapshots only,
        so a run's metrics-CSV columns stay fixed.
        """
        info = {}
        for key, gp in self._named().items():
            if gp is not None and gp.is_fitted:
                hp = gp.hyperparameters
                info[f"{key}_hyperparameters"] = np.array([hp.lengthscale, hp.outputscale, hp.noise])
        return info

    def _named(self) -> dict[str, ExactGP | None]:
        return {"gp_return": self.gp_return, "gp_cost": self.gp_cost}
