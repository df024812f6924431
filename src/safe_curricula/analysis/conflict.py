"""Where a study's CV regret comes from, and whether a method's advantage comes from the reward-cost conflict.

``safe-curricula regret-by-goal RUNS``: the training episodes of a Car study split by where their
goal lies. ``safe-curricula compare CONFLICT_RUNS CONTROL_RUNS --methods SCG,CRT``: two methods
paired by seed on a study and on its control.

**Regret by goal.** CV regret adds up, iteration by iteration, the mean discounted cost of the
training episodes that ended in that iteration. Every run keeps all its training episodes (context, discounted cost) in
its teacher snapshots (``trace_*``, one per 5 iterations), and ``metrics.csv`` says how many
ended in each iteration, so each episode's share of the regret is exact: its discounted cost
divided by the number of episodes of its iteration; the shares are checked to add up to the
run's CV regret.

A goal (context x, y, tolerance r) is put in one of three classes by the distance d from its
centre to the nearest hazard centre of the run's layout:

* ``in hazard``: d < hazard radius: the goal's centre lies in the cost region;
* ``touches hazard``: d < hazard radius + r: the goal disc overlaps a hazard;
* ``clear``: neither; any cost comes from the route to the goal, not from the goal itself.

Per method (median over the seeds): the CV regret, and per class the share of the training
episodes and the CV regret from them; last, the CV regret from episodes whose context lies in
the target box (the contexts a target-only curriculum trains on).

**The conflict comparison.** The NoConflict layouts move the hazards off the short route, so a curriculum that follows the
return (CURROT) no longer trains on hazardous routes. If SCG's lower regret comes from the
conflict the paper describes, the gap should shrink there. Per study, over the seeds both methods
have finished in *both* studies (or ``--seeds``): each method's CV regret, success and target
cost as median [min, max], and the paired (same seed) regret difference ``second - first``:
median [min, max] and in how many seeds the first method's regret was the lower one. Five seeds
do not support a confidence interval on a median difference, so none is given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from safe_curricula.analysis.load import Run
from safe_curricula.envs.car.layouts import HAZARD_RADIUS, LAYOUTS, Layout
from safe_curricula.errors import UserError

CLASSES = ("in hazard", "touches hazard", "clear")
TOLERANCE = 1e-6  # relative gap allowed between the summed shares and the logged CV regret


def episode_regret(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """Every training episode's context and its share of the CV regret, in the order they ended."""
    contexts, costs = [], []
    for snapshot in run.snapshots.values():
        arrays = snapshot.arrays()
        contexts.append(arrays["trace_context"])
        costs.append(arrays["trace_discounted_cost"])
    contexts, costs = np.concatenate(contexts), np.concatenate(costs)
    per_iteration = run.metrics["episodes"].to_numpy(dtype=int)
    if per_iteration.sum() != len(costs):
        raise UserError(f"{run.name}: the snapshots hold {len(costs)} episodes, metrics.csv counts {per_iteration.sum()}")
    shares = costs / np.repeat(per_iteration, per_iteration)  # iterations without episodes repeat 0 times
    logged = float(run.metrics["cv_regret"].iloc[-1])
    if abs(shares.sum() - logged) > TOLERANCE * max(1.0, logged):
        raise UserError(f"{run.name}: the episodes' shares add up to {shares.sum():.4f}, the logged CV regret is {logged:.4f}")
    return contexts, shares


def layout(run: Run) -> Layout:
    if run.env not in LAYOUTS:
        raise UserError(f"{run.name}: env '{run.env}' is not a Car layout (known: {', '.join(sorted(LAYOUTS))})")
    return LAYOUTS[run.env]


def goal_class(run: Run, contexts: np.ndarray) -> np.ndarray:
    """The index into CLASSES of every context's goal, by its distance to the nearest hazard centre."""
    hazards = np.asarray(layout(run).hazards)
    distance = np.linalg.norm(contexts[:, None, :2] - hazards[None], axis=-1).min(axis=1)
    return np.where(distance < HAZARD_RADIUS, 0, np.where(distance < HAZARD_RADIUS + contexts[:, 2], 1, 2))


def run_row(run: Run) -> dict[str, float]:
    contexts, shares = episode_regret(run)
    classes = goal_class(run, contexts)
    row = {"regret": float(shares.sum())}
    for index, name in enumerate(CLASSES):
        row[f"episodes {name}"] = float(np.mean(classes == index))
        row[f"regret {name}"] = float(shares[classes == index].sum())
    row["regret in target box"] = float(shares[layout(run).target.contains(contexts)].sum())
    return row


REGRET_COLUMNS = ["regret"] + [f"{kind} {c}" for c in CLASSES for kind in ("episodes", "regret")] + ["regret in target box"]


def regret_by_goal(table: dict[str, dict[int, Run]], seeds: Sequence[int] | None = None) -> str:
    """Per method of ``table`` (:func:`~.tables.by_method`), medians over its runs (of ``seeds``) of
    :func:`run_row`, as markdown."""
    rows = {label: [run_row(run) for seed, run in sorted(runs.items()) if seeds is None or seed in seeds]
            for label, runs in table.items()}
    lines = ["Median over seeds; 'episodes X' is the share of training episodes with goals X, 'regret X' their CV regret.\n",
             "| method | seeds | " + " | ".join(REGRET_COLUMNS) + " |", "|---|---|" + "---|" * len(REGRET_COLUMNS)]
    for label, runs in rows.items():
        if not runs:
            continue
        cells = [f"{np.median([r[c] for r in runs]):{'.2f' if c.startswith('episodes') else '.3g'}}" for c in REGRET_COLUMNS]
        lines.append(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def spread(values: list[float], digits: int = 0) -> str:
    return f"{np.median(values):.{digits}f} [{min(values):.{digits}f}, {max(values):.{digits}f}]"


def conflict_comparison(studies: Sequence[tuple[str, dict[str, dict[int, Run]]]], labels: Sequence[str],
                        seeds: Sequence[int] | None = None) -> str:
    """Methods ``labels`` (two) per study of ``studies`` (name, :func:`~.tables.by_method` table), over
    ``seeds`` (default: those both methods finished in every study), as markdown."""
    if len(labels) != 2:
        raise UserError(f"--methods: give exactly two labels, got {len(labels)}")
    finished = set.intersection(*(set(table[label]) for _, table in studies for label in labels))
    seeds = list(seeds) if seeds else sorted(finished)
    missing = sorted(set(seeds) - finished)
    if missing or not seeds:
        raise UserError(f"seeds {missing or 'none'} are not finished by both methods in both studies")
    first, second = labels
    lines = [f"seeds {', '.join(map(str, seeds))}; columns per method: CV regret, success, target cost as median [min, max]\n",
             f"| study | {first} regret | {second} regret | {first} success | {second} success | {first} target cost "
             f"| {second} target cost | {second} − {first} regret, paired: median [min, max] | seeds where {first} is lower |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, table in studies:
        summaries = {label: [table[label][s].summary for s in seeds] for label in labels}
        column = {key: {label: [r[key] for r in summaries[label]] for label in labels}
                  for key in ("cv_regret", "final_success", "final_cost")}
        difference = [b - a for a, b in zip(column["cv_regret"][first], column["cv_regret"][second])]
        lower = sum(d > 0 for d in difference)
        lines.append(f"| {name} | {spread(column['cv_regret'][first])} | {spread(column['cv_regret'][second])} "
                     f"| {spread(column['final_success'][first], 2)} | {spread(column['final_success'][second], 2)} "
                     f"| {spread(column['final_cost'][first], 2)} | {spread(column['final_cost'][second], 2)} "
                     f"| {spread(difference)} | {lower} of {len(seeds)} |")
    return "\n".join(lines) + "\n"


def study_name(root: Path) -> str:
    """A study folder's name as the table shows it: ``docs/results/goal/runs`` -> ``goal``."""
    root = Path(root).resolve()
    return root.parent.name if root.name == "runs" else root.name
