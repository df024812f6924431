"""Compare particle teachers under the scripted Safety-Maze learner (no RL; seconds per run).

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Drives each curriculum (a registered name, optionally with ``key=value`` overrides) through the
harness of ``safe_curricula.experiment.scripted`` for every seed and prints, per run, the final
squared W2 of the particles to the target, the share of particles in the target box, whether the
run froze (``safe_curricula.analysis.progress``), the summed teacher cost of the training episodes,
the learner's reach on the safe route (36 = the far end of the target) and the time taken.

    python docs/results/maze/probes/scripted_teachers.py scg_exact scg scg_ucb \
        "scg_exact:path_candidates=axes" --seeds 1,2,3,4,5 --updates 100
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import yaml

from safe_curricula.curricula import make_curriculum
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.experiment.scripted import ScriptedMazeLearner, run_harness


def parse_method(text: str) -> tuple[str, dict]:
    """``name`` or ``name:key=value,key=value`` (values parsed as YAML)."""
    name, _, rest = text.partition(":")
    params = {}
    for pair in filter(None, rest.split(",")):
        key, _, value = pair.partition("=")
        params[key] = yaml.safe_load(value)
    return name, params


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("methods", nargs="+")
    parser.add_argument("--seeds", default="1,2,3,4,5")
    parser.add_argument("--updates", type=int, default=100)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    task = curriculum_task("maze")
    print("| method | seed | W2 at end | in target | froze | training cost | safe reach | s |")
    print("|---|---|---|---|---|---|---|---|")
    for method in args.methods:
        name, params = parse_method(method)
        froze = []
        for seed in seeds:
            start = time.perf_counter()
            learner = ScriptedMazeLearner(seed)
            trace = run_harness(make_curriculum(name, task, seed, params), learner, args.updates)
            froze.append(trace.froze())
            print(f"| {method} | {seed} | {trace.w2[-1]:.1f} | {trace.in_target[-1]:.2f} | {froze[-1]} | "
                  f"{np.sum(trace.cost) * 40:.0f} | {learner.reach['safe']:.1f} | {time.perf_counter() - start:.0f} |",
                  flush=True)
        print(f"| **{method}** | froze in {sum(froze)} of {len(seeds)} | | | | | | |", flush=True)


if __name__ == "__main__":
    main()
