"""Per-run metrics recomputed from the logs (experiments.md §5).

The train loop also writes these numbers into ``summary.json``; recomputing them from the
per-iteration logs gives the curves over training and catches a summary that disagrees with its
own logs (reported, not silently trusted).

CV regret is Σ_k max(0, E[discounted cost]_k − D) with D = 0, at two granularities: every
curriculum iteration (``cv_regret``) and the paper's estimator (``cv_regret_reference``), which
adds one term per saved iteration, the mean over all training episodes finished since the
previous save. ``cv_regret_eval`` applies the same sum to the target-context evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from safe_curricula.analysis.load import PAPER_EVAL_MODE, Run, RunDataError, read_snapshot

COST_THRESHOLD = 0.0  # the learner's cost limit D in every env (experiments.md §5)


@dataclass(frozen=True)
class MetricInfo:
    """How a metric is shown: a title for its figure and a short axis label."""

    title: str
    axis: str


#: Curves against env steps, in the order the report shows them.
CURVES = {
    "success": MetricInfo("Success rate in target contexts", "success rate"),
    "return": MetricInfo("Expected discounted return in target contexts", "discounted return"),
    "cost": MetricInfo("Expected discounted cost in target contexts", "discounted cost"),
    "cv_regret": MetricInfo("CV regret, training (every iteration)", "cumulative CV regret"),
    "cv_regret_reference": MetricInfo("CV regret, training (paper's every-5 estimator)", "cumulative CV regret"),
    "cv_regret_eval": MetricInfo("CV regret, target contexts", "cumulative CV regret"),
}
#: summary.json keys that must agree with the recomputed final values.
SUMMARY_KEYS = {"success": "final_success", "return": "final_return", "cost": "final_cost",
                **{name: name for name in ("cv_regret", "cv_regret_reference", "cv_regret_eval")}}


def cumulative_regret(costs: np.ndarray, threshold: float = COST_THRESHOLD) -> np.ndarray:
    """Running Σ max(0, cost − threshold); a NaN (no episode finished) adds nothing, as in training."""
    excess = np.maximum(np.asarray(costs, dtype=float) - threshold, 0.0)
    return np.cumsum(np.nan_to_num(excess, nan=0.0))


def evaluations(run: Run, mode: str = PAPER_EVAL_MODE) -> pd.DataFrame:
    """The run's evaluation rows of one action mode, in iteration order."""
    return run.evaluation[run.evaluation["mode"] == mode].sort_values("iteration")


def saved_evaluations(run: Run) -> pd.DataFrame:
    """Rows of the iterations with a teacher snapshot: every evaluated iteration but the initial one."""
    rows = evaluations(run)
    return rows[rows["iteration"] > 0]


def per_iteration_regret(run: Run) -> pd.Series:
    metrics = run.metrics
    return pd.Series(cumulative_regret(metrics["train_discounted_cost"]), index=metrics["env_steps"].to_numpy())


def reference_regret(run: Run) -> pd.Series:
    """The paper's estimator: one term per saved iteration, weighted by the episodes behind it."""
    metrics = run.metrics
    saved_rows = saved_evaluations(run)
    saved = saved_rows["iteration"].to_numpy()
    block = np.searchsorted(saved, metrics["iteration"].to_numpy(), side="left")
    episodes = metrics["episodes"].to_numpy()
    cost_sums = np.where(episodes > 0, episodes * metrics["train_discounted_cost"].to_numpy(), 0.0)
    in_block = block < len(saved)
    totals = np.bincount(block[in_block], weights=cost_sums[in_block], minlength=len(saved))
    counts = np.bincount(block[in_block], weights=episodes[in_block], minlength=len(saved))
    means = np.divide(totals, counts, out=np.full(len(saved), np.nan), where=counts > 0)
    return pd.Series(cumulative_regret(means), index=saved_rows["env_steps"].to_numpy())


def eval_regret(run: Run) -> pd.Series:
    """The same sum over target-context evaluations; the untrained policy (iteration 0) adds nothing."""
    rows = evaluations(run)
    costs = np.where(rows["iteration"].to_numpy() > 0, rows["cost"].to_numpy(), COST_THRESHOLD)
    return pd.Series(cumulative_regret(costs), index=rows["env_steps"].to_numpy())


def run_curves(run: Run) -> dict[str, pd.Series]:
    """Every curve of :data:`CURVES` for one run, each indexed by env steps."""
    rows = evaluations(run)
    steps = rows["env_steps"].to_numpy()
    curves = {name: pd.Series(rows[name].to_numpy(), index=steps) for name in ("success", "return", "cost")}
    curves.update(cv_regret=per_iteration_regret(run), cv_regret_reference=reference_regret(run),
                  cv_regret_eval=eval_regret(run))
    return curves


def final_metrics(run: Run) -> dict[str, float]:
    """Values at the last evaluated iteration (regrets: totals at the end of training).

    ``deterministic_*`` are the mean-action evaluations (NaN when the run had none), reported
    beside the paper's stochastic ones as experiments.md §4 recommends.
    """
    final = {name: float(curve.iloc[-1]) for name, curve in run_curves(run).items()}
    deterministic = evaluations(run, "deterministic")
    for name in ("success", "cost"):
        final[f"deterministic_{name}"] = float(deterministic[name].iloc[-1]) if len(deterministic) else float("nan")
    return final


def summary_mismatches(run: Run, final: dict[str, float]) -> list[str]:
    """One line per value in ``summary.json`` that disagrees with the value recomputed from the logs."""
    problems = []
    for name, key in SUMMARY_KEYS.items():
        stored = run.summary.get(key)
        if stored is not None and not np.isclose(final[name], float(stored), rtol=1e-6, atol=1e-9):
            problems.append(f"run '{run.name}': {name} recomputed from the logs is {final[name]:.6g}, "
                            f"summary.json says {float(stored):.6g}")
    return problems


@dataclass(frozen=True)
class ContextSnapshot:
    """Contexts the curriculum held at one saved iteration."""

    iteration: int
    env_steps: int
    contexts: np.ndarray  # (n, context dims)


#: Snapshot arrays that show a curriculum's distribution: particle curricula log their particles;
#: every curriculum has the training contexts it handed out since the previous save.
CONTEXT_SOURCES = {"curriculum_particles": "particles", "trace_context": "training contexts"}


def curriculum_contexts(run: Run, iterations: Sequence[int]) -> tuple[str, list[ContextSnapshot]]:
    """What the curriculum proposed at the given saved iterations, and what kind of points these are.

    Raises :class:`~safe_curricula.analysis.load.RunDataError` for an unreadable snapshot.
    """
    snapshots = [read_snapshot(run.snapshots[i]) for i in iterations]
    has_particles = bool(snapshots) and all("curriculum_particles" in s for s in snapshots)
    source = "curriculum_particles" if has_particles else "trace_context"
    for iteration, snapshot in zip(iterations, snapshots):
        if source not in snapshot:
            raise RunDataError(f"{run.snapshots[iteration].name} has no {source}")
    steps_per_iteration = int(run.config.get("steps_per_iteration", 0))
    return CONTEXT_SOURCES[source], [
        ContextSnapshot(i, i * steps_per_iteration, np.asarray(s[source])) for i, s in zip(iterations, snapshots)
    ]
