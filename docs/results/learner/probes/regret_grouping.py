"""Is a condition's CV regret an artefact of how its episodes group into iterations?

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

CV regret sums, over iterations, the mean discounted cost of the training episodes that ended in
each iteration. With 20 sub-envs in lockstep, the long (timed-out) episodes end together in a
few iterations, while staggered starts spread them out, so the same episodes could give a
different sum. This probe sets each run's CV regret beside an estimate that does not depend on
the grouping: the mean over all of its training episodes, times the number of iterations. A ratio
near 1 means the grouping does not matter for that run.

    python docs/results/learner/probes/regret_grouping.py docs/results/goal/runs docs/results/learner/runs
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import pandas as pd
import yaml

from safe_curricula.experiment.io import read_log


def condition(config: dict) -> str:
    learner = config["learner_params"]
    return (f'{config["learner"]}, {config["num_envs"]} env(s), init {learner.get("weight_init", "he_uniform")}, '
            f'window {learner.get("cost_window", 100)}, stagger {learner.get("stagger_starts", False)}')


def row(run: Path) -> dict:
    config = yaml.safe_load((run / "config.yaml").read_text())
    metrics = pd.read_csv(io.BytesIO(read_log(run / "metrics.csv")))  # wherever the run keeps it
    cost = metrics["train_discounted_cost"].fillna(0.0).clip(lower=0.0)  # as the regret: max(0, mean - 0)
    episodes = metrics["episodes"].fillna(0)
    weighted = float((cost * episodes).sum() / episodes.sum() * len(metrics))
    return {"condition": condition(config), "seed": config["seed"], "cv_regret": float(cost.sum()),
            "episode_weighted": weighted, "ratio": float(cost.sum()) / weighted,
            "episodes_per_iteration": f"{episodes.median():.0f} (max {episodes.max():.0f})"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs_dirs", nargs="+", type=Path)
    parser.add_argument("--curriculum", default="default")
    args = parser.parse_args()
    runs = [run for d in args.runs_dirs for run in sorted(d.glob(f"goal-{args.curriculum}-*"))
            if (run / "summary.json").is_file()]
    table = pd.DataFrame([row(run) for run in runs]).sort_values(["condition", "seed"])
    print(table.round(2).to_string(index=False))
    print()
    print(table.groupby("condition")[["cv_regret", "episode_weighted", "ratio"]].median().round(2).to_string())


if __name__ == "__main__":
    main()
