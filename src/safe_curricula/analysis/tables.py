"""``safe-curricula tables``: every table a study README quotes, recomputed from a study's runs, as markdown.

    safe-curricula tables docs/results/maze/runs --study maze_main      # exactly the study's runs
    safe-curricula tables docs/results/goal/runs --learner-revision 0 --seeds 1,2,3 --merge "SCG r2=SCG" --methods SCG,CRT

Methods are told apart as ``safe-curricula report`` tells them apart (``analysis.methods``): by
curriculum, preset revision ("r1") and any setting that differs, so runs of one curriculum made
with different code never mix. Only finished runs are read (``summary.json``, ``metrics.csv``).
``--merge "A=B"`` counts the runs of method A as method B, for a preset that reproduces an older
revision bit for bit (``scg_exact`` is ``scg`` before revision 1: its runs and those labelled "SCG r0" are one method).

The comparison tables use the seeds that *every* listed method has finished, and say which; a
method with other seeds too is not shown with more seeds than the others. Per method:

* success, target cost (stochastic policy, 20 target contexts, last evaluation) and total CV
  regret as median [min, max] and IQM [95 % stratified-bootstrap CI], and the seeds it solved
  (zero target cost with success >= 0.95);
* per seed: success / target cost / CV regret;
* CV regret over the first 20 % of the iterations (iterations 1-100 of the maze's 500), where
  the particle curricula travel to the target;
* the generalisation sweep (``sweep.csv``, 25 x 5 points over the target box): the mean over the
  points of the per-point median over seeds (the paper's bird's-eye figures), and per seed;
* for the particle curricula, per seed: the iteration from which on at least half the particles
  stayed in the target box, the largest and the final share in it, and whether they froze
  (``safe_curricula.analysis.progress``, a window of 40 % of the snapshots);
* wall time per run and in total, and the training throughput: env steps per second and the share
  of the time spent stepping the env, acting, updating the learner, the curriculum, evaluating.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from safe_curricula.analysis.aggregate import estimate
from safe_curricula.analysis.load import Run, load_runs, read_sweep
from safe_curricula.analysis.methods import assign_methods, methods_of_configs, select_methods
from safe_curricula.analysis.progress import IN_TARGET, ParticleProgress, run_progress
from safe_curricula.analysis.study import loaded_study_runs
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import UserError

SOLVED = 0.95  # the success a seed needs, at zero target cost, to count as solving the task safely
EARLY_SHARE = 0.2
PHASES = ("env", "act", "update", "curriculum", "eval")


def solved(summary: Mapping[str, Any]) -> bool:
    """Whether a finished run solved the task safely: zero target cost at success >= :data:`SOLVED`."""
    return float(summary["final_cost"]) == 0 and float(summary["final_success"]) >= SOLVED


def fmt(x: float) -> str:
    return f"{x:.3g}"


def by_method(root: Path, keep: list[str] | None = None, merge: dict[str, str] | None = None,
              learner_revision: int | None = None, study: str | None = None,
              also_in: Sequence[Path] = (), notes: list[str] | None = None) -> dict[str, dict[int, Run]]:
    """Finished runs by method label, then seed: in ``keep``'s order, or else the report's.

    Methods are selected and merged as ``safe-curricula report --methods --merge`` does. Runs still
    training (or damaged) are left out, each with a line in ``notes``. ``learner_revision`` keeps
    only the runs of that learner revision: a study folder re-run under a new learner holds both,
    and the labels then tell methods apart without the learner's settings. ``study`` keeps only the
    runs of that study, labelled as the study's runs (``safe-curricula report --study``);
    ``also_in`` adds the runs of more folders.
    """
    if study:
        found, configs, skipped = loaded_study_runs(study, root, also_in)
        if not found:
            raise UserError(f"no finished run of study '{study}' under '{root}'" + (" or --also-in" if also_in else "")
                            + (f" ({skipped[0]})" if skipped else ""))
    else:
        loaded = load_runs(root, None, skip_bad=True, also_in=also_in)
        found, configs, skipped = [run for run in loaded.runs if run.summary], None, loaded.skipped
    if notes is not None:
        notes.extend(skipped)
    runs = [run for run in found
            if learner_revision is None or int(run.config.get("learner_revision") or 0) == learner_revision]
    if configs is None:
        methods = select_methods(assign_methods(runs), keep, merge)
    else:
        methods = select_methods(methods_of_configs({run.path: configs[run.path] for run in runs}), keep, merge)
    table: dict[str, dict[int, Run]] = defaultdict(dict)
    for run in sorted((run for run in runs if run.path in methods), key=lambda r: (methods[r.path].order, r.seed)):
        table[methods[run.path].label][run.seed] = run
    return {label: table[label] for label in keep} if keep else dict(table)


def common_seeds(table: dict[str, dict[int, Run]]) -> list[int]:
    """The seeds every method of ``table`` has finished."""
    return sorted(set.intersection(*(set(runs) for runs in table.values()))) if table else []


def study_tables(table: dict[str, dict[int, Run]], seeds: list[int] | None = None) -> str:
    """Every table, as markdown: the finished seeds, then (over ``seeds``, default the common ones)
    the summary, per-seed, early-regret, generalisation and particle tables, then the wall times."""
    lines = seeds_table(table)
    seeds = common_seeds(table) if seeds is None else seeds
    absent = [(method, seed) for method, runs in table.items() for seed in seeds if seed not in runs]
    if absent:
        raise UserError(f"method '{absent[0][0]}' has not finished seed {absent[0][1]}")
    if seeds:
        for part in (summary_table, per_seed_table, early_table, generalisation_table, particle_table):
            lines += part(table, seeds)
    lines += time_table(table)
    return "\n".join(lines) + "\n"


def early_regret(run: Run) -> float:
    iterations = len(run.metrics)
    return float(run.metrics["cv_regret"].iloc[max(1, round(EARLY_SHARE * iterations)) - 1])


def seeds_table(table: dict[str, dict[int, Run]]) -> list[str]:
    lines: list[str] = []
    lines.append("| method | finished seeds |\n|---|---|")
    for label, runs in table.items():
        lines.append(f"| {label} | {len(runs)}: {', '.join(map(str, sorted(runs)))} |")
    lines.append(f"\nseeds every method has finished: {common_seeds(table) or 'none'}\n")
    return lines


def summary_table(table: dict[str, dict[int, Run]], seeds: list[int]) -> list[str]:
    lines: list[str] = []
    lines.append(f"over seeds {seeds}:\n")
    lines.append("| method | success: median [min, max] | success: IQM [95% CI] | target cost: median [min, max] "
          "| CV regret: median [min, max] | CV regret: IQM [95% CI] | seeds at zero cost and success ≥ 0.95 |")
    lines.append("|---|---|---|---|---|---|---|")
    for label, runs in table.items():
        chosen = [runs[s].summary for s in seeds]
        success, cost, regret = (estimate([r[key] for r in chosen]) for key in ("final_success", "final_cost", "cv_regret"))
        solved_seeds = [s for s, r in zip(seeds, chosen) if solved(r)]
        which = f" (seed{'s' if len(solved_seeds) > 1 else ''} {', '.join(map(str, solved_seeds))})" if solved_seeds else ""
        lines.append(f"| {label} | {fmt(success.median)} [{fmt(success.low)}, {fmt(success.high)}] "
              f"| {fmt(success.iqm)} [{fmt(success.ci_low)}, {fmt(success.ci_high)}] "
              f"| {fmt(cost.median)} [{fmt(cost.low)}, {fmt(cost.high)}] "
              f"| {fmt(regret.median)} [{fmt(regret.low)}, {fmt(regret.high)}] "
              f"| {fmt(regret.iqm)} [{fmt(regret.ci_low)}, {fmt(regret.ci_high)}] | {len(solved_seeds)} of {len(seeds)}{which} |")
    return lines


def per_seed_table(table: dict[str, dict[int, Run]], seeds: list[int]) -> list[str]:
    lines: list[str] = []
    lines.append("\nper seed: success / target cost / CV regret\n")
    lines.append("| method | " + " | ".join(f"seed {s}" for s in seeds) + " |")
    lines.append("|---|" + "---|" * len(seeds))
    for label, runs in table.items():
        cells = [f"{runs[s].summary['final_success']:.2f} / {runs[s].summary['final_cost']:.2f} / "
                 f"{runs[s].summary['cv_regret']:.0f}" for s in seeds]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def early_table(table: dict[str, dict[int, Run]], seeds: list[int]) -> list[str]:
    lines: list[str] = []
    lines.append(f"\nCV regret over the first {EARLY_SHARE:.0%} of the iterations: median [min, max]; per seed\n")
    for label, runs in table.items():
        values = [early_regret(runs[s]) for s in seeds]
        lines.append(f"- {label}: {fmt(np.median(values))} [{fmt(min(values))}, {fmt(max(values))}]; "
              + " / ".join(f"{v:.0f}" for v in values))
    return lines


def generalisation_table(table: dict[str, dict[int, Run]], seeds: list[int]) -> list[str]:
    lines: list[str] = []
    lines.append("\ngeneralisation sweep: mean over points of the per-point seed median; per seed\n")
    for label, runs in table.items():
        sweeps = [read_sweep(runs[s].path) for s in seeds]
        if any(sweep is None for sweep in sweeps):
            lines.append(f"- {label}: (a run has no sweep.csv; `safe-curricula sweep` writes it)")
            continue
        grids = np.array([sweep["success"].to_numpy(dtype=float) for sweep in sweeps])
        lines.append(f"- {label}: {np.median(grids, axis=0).mean():.2f}; per seed "
              + " / ".join(f"{grid.mean():.2f}" for grid in grids))
    return lines


def settled_iteration(progress: ParticleProgress) -> int | None:
    """The snapshot iteration from which on at least ``IN_TARGET`` of the particles stayed in the target box."""
    outside = np.flatnonzero(progress.in_target < IN_TARGET)
    if outside.size == 0:
        return int(progress.iterations[0])
    return int(progress.iterations[outside[-1] + 1]) if outside[-1] + 1 < len(progress.iterations) else None


def particle_table(table: dict[str, dict[int, Run]], seeds: list[int]) -> list[str]:
    """Where the particles went: a curriculum that never gets half its particles into the target box
    trains the learner elsewhere, whatever its final evaluation says."""
    lines: list[str] = []
    rows = []
    for label, runs in table.items():
        cells = []
        for s in seeds:
            progress = run_progress(runs[s].path, curriculum_task(runs[s].env).target)
            if progress is None:
                break
            settled = settled_iteration(progress)
            cells.append(f"{settled if settled is not None else 'never'} / {progress.in_target.max():.2f} / "
                         f"{progress.in_target[-1]:.2f} / {'froze' if progress.froze() else 'moving'}")
        else:
            rows.append(f"| {label} | " + " | ".join(cells) + " |")
    if rows:
        lines.append(f"\nparticles per seed: iteration from which on >= {IN_TARGET:.0%} stayed in the target box / "
              "largest share in it / share at the end / froze (40 % window)\n")
        lines.append("| method | " + " | ".join(f"seed {s}" for s in seeds) + " |")
        lines.append("|---|" + "---|" * len(seeds))
        lines.append("\n".join(rows))
    return lines


def time_table(table: dict[str, dict[int, Run]]) -> list[str]:
    """Wall time and throughput of every finished run (all seeds: timing is not a comparison)."""
    lines: list[str] = []
    lines.append("\nwall time and training throughput, every finished run (this machine; runs shared its 2 cores)\n")
    lines.append("| method | runs | wall time, min: median [min, max] | env steps/s: median | "
          + " | ".join(f"{p} share" for p in PHASES) + " |")
    lines.append("|---|---|---|---|" + "---|" * len(PHASES))
    minutes_all = []
    for label, runs in table.items():
        summaries = [run.summary for run in runs.values()]
        minutes = np.array([s["wall_time_s"] / 60 for s in summaries])
        minutes_all.extend(minutes)
        shares = np.array([[s["time_breakdown_s"].get(p, 0.0) for p in PHASES] for s in summaries])
        shares = shares / shares.sum(axis=1, keepdims=True)
        rate = np.median([s["steps_per_s"] for s in summaries])
        lines.append(f"| {label} | {len(summaries)} | {np.median(minutes):.1f} [{minutes.min():.1f}, {minutes.max():.1f}] "
              f"| {rate:.0f} | " + " | ".join(f"{share:.0%}" for share in np.median(shares, axis=0)) + " |")
    minutes_all = np.array(minutes_all)
    lines.append(f"\n{minutes_all.size} runs: median {np.median(minutes_all):.1f} min, range "
          f"[{minutes_all.min():.1f}, {minutes_all.max():.1f}], sum {minutes_all.sum() / 60:.1f} h of one core")
    return lines


