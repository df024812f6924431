"""``safe-curricula headline``: the results page's headline, one table per env and one figure, from studies' runs.

    safe-curricula headline maze_main=docs/results/maze/runs goal_main=docs/results/goal/runs \
        --also-in docs/results/learner/runs --figure docs/results/headline.png

Per study (each ``STUDY=RUNS_DIR``) and method, over the study's finished runs as
``grid --status`` counts them, labelled as the study's runs (``safe-curricula report --study``;
a run of equal settings made under another name counts):

- solved: the seeds at zero target cost with success >= 0.95, of the seeds finished;
- median target cost and median success (stochastic policy, the 20 target contexts, the last
  evaluation);
- median CV regret, and its IQM with the 95 % stratified-bootstrap interval (rliable's);
- the paper's Table-1 questions on those medians (``analysis.aggregate.headline_checks``): zero
  median target cost, median success within 0.05 of the best method's, and, among the methods
  with both, the lowest median CV regret.

The figure puts each method's median CV regret against its median final success, one panel per
env, with min-max bars over seeds. The tables are markdown on stdout, so the page quotes them as
printed and a test can regenerate them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from safe_curricula.analysis.aggregate import estimate, headline_checks
from safe_curricula.analysis.load import Run
from safe_curricula.analysis.tables import by_method, fmt, solved
from safe_curricula.errors import UserError
from safe_curricula.experiment.studies import load_study

FINALS = ("final_cost", "final_success", "cv_regret")


def finals(runs: dict[int, Run]) -> list[dict[str, float]]:
    return [{key: float(run.summary[key]) for key in FINALS} for _, run in sorted(runs.items())]


def env_table(env: str, table: dict[str, dict[int, Run]]) -> str:
    """The markdown headline table of one env."""
    per_method = {label: finals(runs) for label, runs in table.items() if runs}
    checks = headline_checks([[{"cost": f["final_cost"], "success": f["final_success"], "cv_regret": f["cv_regret"]}
                               for f in seeds] for seeds in per_method.values()])
    lines = [f"**{env}**\n", "| method | solved | median target cost | median success | median CV regret "
             "| CV regret IQM [95 % CI] | zero cost | top success | lowest regret |", "|---|---|---|---|---|---|---|---|---|"]
    for (label, seeds), check in zip(per_method.items(), checks):
        solved_seeds = sum(solved(f) for f in seeds)
        regret = estimate([f["cv_regret"] for f in seeds])
        marks = ["yes" if flag else "no" for flag in (check.zero_cost, check.top_success, check.lowest_regret)]
        lines.append(f"| {label} | {solved_seeds} of {len(seeds)} | {fmt(np.median([f['final_cost'] for f in seeds]))} "
                     f"| {fmt(np.median([f['final_success'] for f in seeds]))} | {fmt(regret.median)} "
                     f"| {fmt(regret.iqm)} [{fmt(regret.ci_low)}, {fmt(regret.ci_high)}] | " + " | ".join(marks) + " |")
    return "\n".join(lines)


def draw(tables: dict[str, dict[str, dict[int, Run]]], path: Path) -> None:
    """CV regret against final success per method, one panel per env (median, min-max bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(tables), figsize=(4.5 * len(tables), 4), squeeze=False)
    for axis, (env, table) in zip(axes[0], tables.items()):
        for label, runs in table.items():
            values = finals(runs)
            success, regret = (np.array([f[key] for f in values]) for key in ("final_success", "cv_regret"))
            x, y = np.median(success), np.median(regret)
            axis.errorbar(x, y, xerr=[[x - success.min()], [success.max() - x]],
                          yerr=[[y - regret.min()], [regret.max() - y]], fmt="o", capsize=3, label=label)
        # regrets span orders of magnitude (25 to 1,100 on the maze): a log axis keeps the low ones apart
        axis.set(title=env, xlabel="final success (median, min-max)", ylabel="CV regret (log scale)",
                 xlim=(-0.05, 1.05), yscale="log")
        axis.legend(fontsize="x-small", loc="best", framealpha=0.6)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def parse_studies(items: Sequence[str]) -> dict[str, Path]:
    """``["maze_main=docs/results/maze/runs", ...]`` as ``{study: runs directory}``."""
    studies = {}
    for item in items:
        study, sep, folder = item.partition("=")
        if not sep or not study or not folder:
            raise UserError(f"headline: '{item}': give STUDY=RUNS_DIR")
        studies[study] = Path(folder)
    if not studies:
        raise UserError("headline: name at least one STUDY=RUNS_DIR")
    return studies


def headline_tables(studies: Mapping[str, Path], also_in: Sequence[Path] = (),
                    notes: list[str] | None = None) -> dict[str, dict[str, dict[int, Run]]]:
    """Per env of each study, its finished runs by method label, then seed (:func:`~.tables.by_method`)."""
    return {load_study(study).runs[0].env: by_method(folder, study=study, also_in=also_in, notes=notes)
            for study, folder in studies.items()}


def headline_text(tables: Mapping[str, dict[str, dict[int, Run]]]) -> str:
    """Every env's table, as the results page quotes them."""
    return "".join(env_table(env, table) + "\n\n" for env, table in tables.items())
