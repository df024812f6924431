"""Aggregates over seeds: median with min–max, mean ± standard error, and the IQM with rliable's bootstrap CIs.

Few seeds and heavy-tailed outcomes (a run either solves the maze or not) make the mean
fragile; the interquartile mean with a 95% stratified-bootstrap interval (Agarwal et al., 2021)
is the robust companion. Each env is one task: scores of different envs are on different scales
and are never pooled, so the stratified bootstrap resamples the seeds of one method in one env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

CONFIDENCE = 0.95
BOOTSTRAP_REPS = 2000
BANDS = ("minmax", "se")  # curve bands: the paper's median with min-max, or mean ± standard error


@dataclass(frozen=True)
class Estimate:
    """One metric of one method over its seeds."""

    n: int
    mean: float
    se: float
    iqm: float
    ci_low: float
    ci_high: float
    median: float  # median and range: the paper's box-plot statistics
    low: float
    high: float


def mean_and_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error of the mean (NaN error for a single value)."""
    values = np.asarray(values, dtype=float)
    se = values.std(ddof=1) / np.sqrt(len(values)) if len(values) > 1 else float("nan")
    return float(values.mean()), float(se)


def interquartile_mean(scores: np.ndarray) -> float:
    """rliable's ``aggregate_iqm`` (scipy's 25% trimmed mean over all scores), without scipy's
    per-call overhead."""
    return float(_trimmed_means(np.asarray(scores, dtype=float).reshape(1, -1))[0])


def _trimmed_means(samples: np.ndarray) -> np.ndarray:
    """The interquartile mean of every row of ``samples``."""
    size = samples.shape[1]
    cut = int(0.25 * size)
    return np.sort(samples, axis=1)[:, cut:size - cut].mean(axis=1)


def iqm_with_ci(values: Sequence[float], reps: int = BOOTSTRAP_REPS, seed: int = 0) -> tuple[float, float, float]:
    """Interquartile mean and its stratified-bootstrap percentile interval, bit for bit as rliable 1.2
    computes them with numpy's global generator seeded with ``seed`` (a test compares the two).

    rliable draws each of the ``reps`` resamples in a Python loop and takes 0.1 s a number, most
    of a report's time; here the same draws come from one call on a generator of the same seed
    (the global one is left alone), and all resamples are averaged at once.
    """
    scores = np.asarray(values, dtype=float)
    resamples = scores[np.random.RandomState(seed).choice(len(scores), (reps, len(scores)), replace=True)]
    alpha = (1.0 - CONFIDENCE) / 2  # two-sided, as arch's percentile interval
    low, high = np.percentile(_trimmed_means(resamples), [100 * alpha, 100 * (1.0 - alpha)])
    return interquartile_mean(scores), float(low), float(high)


def estimate(values: Sequence[float], reps: int = BOOTSTRAP_REPS, seed: int = 0) -> Estimate:
    """Both summaries of the finite ``values`` (a metric a run did not log is left out)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if not len(values):
        nan = float("nan")
        return Estimate(0, nan, nan, nan, nan, nan, nan, nan, nan)
    mean, se = mean_and_se(values)
    return Estimate(len(values), mean, se, *iqm_with_ci(values, reps, seed),
                    float(np.median(values)), float(values.min()), float(values.max()))


def aggregate_curve(curves: Sequence[pd.Series], band: str = "minmax") -> pd.DataFrame:
    """Centre line and band over seeds at every env-step count any seed logged.

    ``minmax``: median with min and max (the paper's style); ``se``: mean ± standard error.
    """
    if band not in BANDS:
        raise ValueError(f"unknown band '{band}' (known: {', '.join(BANDS)})")
    table = pd.concat(list(curves), axis=1).sort_index()
    if band == "minmax":
        return pd.DataFrame({"centre": table.median(axis=1), "low": table.min(axis=1), "high": table.max(axis=1)})
    mean = table.mean(axis=1)
    se = (table.std(axis=1, ddof=1) / np.sqrt(table.count(axis=1))).fillna(0.0)
    return pd.DataFrame({"centre": mean, "low": mean - se, "high": mean + se})


#: A method has the "highest success" when its median success is this close to the best median.
SUCCESS_TOLERANCE = 0.05


@dataclass(frozen=True)
class HeadlineCheck:
    """The paper's Table 1 questions for one method in one env (experiments.md §6–§7), on seed medians."""

    zero_cost: bool  # median final cost in the target contexts is exactly 0
    top_success: bool  # median final success within SUCCESS_TOLERANCE of the best method's
    lowest_regret: bool  # lowest median CV regret among the methods with both of the above


def headline_checks(finals: Sequence[Sequence[dict[str, float]]]) -> list[HeadlineCheck]:
    """Table 1 per method (same order as ``finals``: one list of per-seed final values per method)."""
    medians = [{key: float(np.median([f[key] for f in seeds])) for key in ("cost", "success", "cv_regret")}
               for seeds in finals]
    best_success = max(m["success"] for m in medians)
    zero = [m["cost"] == 0 for m in medians]
    top = [m["success"] >= best_success - SUCCESS_TOLERANCE for m in medians]
    both = [i for i in range(len(medians)) if zero[i] and top[i]]
    lowest = min(both, key=lambda i: medians[i]["cv_regret"]) if both else None
    return [HeadlineCheck(zero[i], top[i], i == lowest) for i in range(len(medians))]
