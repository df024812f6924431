"""Does SCG's CV-regret advantage over CURROT come from the safety/performance conflict?

Usage: python docs/results/conflict_comparison.py docs/results/goal/runs docs/results/goal_noconflict/runs
       [--methods SCG,CRT] [--seeds 1,2,3] [--merge "SCG r2=SCG"]

(The committed studies ran SCG revision 2, labelled "SCG r2" since revision 3 became the default;
the merge reports them as "SCG".)

The NoConflict layouts move the hazards off the short route, so a curriculum that follows the
return (CURROT) no longer trains on hazardous routes. If SCG's lower regret comes from the
conflict the paper describes, the gap should shrink there. Per study, over the seeds both methods
have finished in *both* studies (or ``--seeds``): each method's CV regret, success and target
cost as median [min, max], and the paired (same seed) regret difference ``second - first``:
median [min, max] and in how many seeds the first method's regret was the lower one. Five seeds
do not support a confidence interval on a median difference, so none is given.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from safe_curricula.analysis.methods import parse_merges
from safe_curricula.analysis.tables import by_method
from safe_curricula.errors import UserError


def spread(values: list[float], digits: int = 0) -> str:
    return f"{np.median(values):.{digits}f} [{min(values):.{digits}f}, {max(values):.{digits}f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", type=Path, nargs=2, metavar="RUNS", help="the conflict study, then its control")
    parser.add_argument("--methods", default="SCG,CRT", help="the two method labels, e.g. SCG,CRT (the default)")
    parser.add_argument("--seeds", help="comma-separated seeds (default: those both methods finished in both studies)")
    parser.add_argument("--merge", action="append", default=[], metavar="A=B", help="as in safe-curricula tables")
    parser.add_argument("--learner-revision", type=int, help="only the runs of this learner revision (as in safe-curricula tables)")
    args = parser.parse_args()
    labels = [m.strip() for m in args.methods.split(",") if m.strip()]
    if len(labels) != 2:
        parser.error(f"--methods: give exactly two labels, got {len(labels)}")
    try:
        tables = [by_method(root, labels, parse_merges(args.merge), args.learner_revision) for root in args.studies]
    except UserError as exc:
        parser.error(str(exc))
    finished = set.intersection(*(set(table[label]) for table in tables for label in labels))
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else sorted(finished)
    missing = sorted(set(seeds) - finished)
    if missing or not seeds:
        parser.error(f"seeds {missing or 'none'} are not finished by both methods in both studies")
    first, second = labels
    print(f"seeds {', '.join(map(str, seeds))}; columns per method: CV regret, success, target cost as median [min, max]\n")
    print(f"| study | {first} regret | {second} regret | {first} success | {second} success | {first} target cost "
          f"| {second} target cost | {second} − {first} regret, paired: median [min, max] | seeds where {first} is lower |")
    print("|---|---|---|---|---|---|---|---|---|")
    for root, table in zip(args.studies, tables):
        summaries = {label: [table[label][s].summary for s in seeds] for label in labels}
        column = {key: {label: [r[key] for r in summaries[label]] for label in labels}
                  for key in ("cv_regret", "final_success", "final_cost")}
        difference = [b - a for a, b in zip(column["cv_regret"][first], column["cv_regret"][second])]
        lower = sum(d > 0 for d in difference)
        print(f"| {root.parent.name} | {spread(column['cv_regret'][first])} | {spread(column['cv_regret'][second])} "
              f"| {spread(column['final_success'][first], 2)} | {spread(column['final_success'][second], 2)} "
              f"| {spread(column['final_cost'][first], 2)} | {spread(column['final_cost'][second], 2)} "
              f"| {spread(difference)} | {lower} of {len(seeds)} |")


if __name__ == "__main__":
    main()
