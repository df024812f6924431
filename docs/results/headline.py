"""The results page's headline: one table per env and one figure, from the main studies' runs.

Usage:
    python docs/results/headline.py [--figure docs/results/headline.png] \
        [--study maze_main=docs/results/maze/runs ...] [--also-in docs/results/learner/runs ...]

Per study (default: the three main studies, ``maze_main``, ``goal_main`` and
``goal_noconflict_main``, each in its folder) and method, over the study's finished runs as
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

import argparse
import sys
from pathlib import Path

import numpy as np

from safe_curricula.analysis.aggregate import estimate, headline_checks
from safe_curricula.analysis.load import Run
from safe_curricula.errors import UserError
from safe_curricula.experiment.studies import load_study
from study_numbers import SOLVED, by_method, fmt

RESULTS = Path(__file__).resolve().parent
STUDIES = {"maze_main": RESULTS / "maze" / "runs", "goal_main": RESULTS / "goal" / "runs",
           "goal_noconflict_main": RESULTS / "goal_noconflict" / "runs"}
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
        solved = sum(f["final_cost"] == 0 and f["final_success"] >= SOLVED for f in seeds)
        regret = estimate([f["cv_regret"] for f in seeds])
        marks = ["yes" if flag else "no" for flag in (check.zero_cost, check.top_success, check.lowest_regret)]
        lines.append(f"| {label} | {solved} of {len(seeds)} | {fmt(np.median([f['final_cost'] for f in seeds]))} "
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
        axis.set(title=env, xlabel="final success (median, min-max)", ylabel="CV regret", xlim=(-0.05, 1.05))
        axis.legend(fontsize="x-small")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def parse_studies(items: list[str]) -> dict[str, Path]:
    studies = {}
    for item in items:
        study, sep, folder = item.partition("=")
        if not sep or not study or not folder:
            raise UserError(f"--study '{item}': give STUDY=RUNS_DIR")
        studies[study] = Path(folder)
    return studies or dict(STUDIES)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", action="append", default=[], metavar="STUDY=RUNS_DIR",
                        help="a study and its folder (repeatable; default: the three main studies)")
    parser.add_argument("--also-in", action="append", default=[], type=Path, metavar="DIR",
                        help="a folder where some studies' runs sit (repeatable; every study looks there)")
    parser.add_argument("--figure", type=Path, help="where to draw the figure (PNG); none by default")
    args = parser.parse_args()
    try:
        studies = parse_studies(args.study)
        tables = {load_study(study).runs[0].env: by_method(folder, None, {}, study=study, also_in=args.also_in)
                  for study, folder in studies.items()}
    except UserError as exc:
        sys.exit(f"error: {exc}")
    for env, table in tables.items():
        print(env_table(env, table) + "\n")
    if args.figure:
        draw(tables, args.figure)


if __name__ == "__main__":
    main()
