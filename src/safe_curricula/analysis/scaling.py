"""``safe-curricula scaling``: a study over one task at several context dimensions, by method and d.

    safe-curricula scaling highdim_main docs/results/highdim/runs --also-in docs/results/maze/runs \
        --figure docs/results/highdim/scaling.png

The question of such a study is how each method's outcome changes with the context dimension d,
so its tables are method × d. Over the study's finished runs as ``grid --status`` counts them (its
own directories, or runs of equal settings in ``--also-in``: a ``highdim_d3`` run is the maze
run of its settings), per method and d:

- solved: the seeds at zero target cost with success >= 0.95, of the seeds finished;
- final success and target cost (stochastic policy, the target contexts, the last evaluation) and
  CV regret: median, and IQM with its 95 % stratified-bootstrap interval (rliable's).

The figure has a panel per metric, d on the x axis, one line per method through the IQMs, and
the interval as a band. d is read from the env of the study's run (its context space), so a
family member built on demand (``highdim_d7``) joins like the presets.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Sequence

from safe_curricula.analysis.aggregate import Estimate, estimate
from safe_curricula.analysis.load import Run
from safe_curricula.analysis.methods import methods_of_configs
from safe_curricula.analysis.study import loaded_study_runs
from safe_curricula.analysis.tables import fmt, solved
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import UserError

#: summary key -> what the tables and the figure call it
METRICS = {"final_success": "final success", "final_cost": "target cost", "cv_regret": "CV regret"}

#: method label -> context dimension -> seed -> run
ScalingTable = dict[str, dict[int, dict[int, Run]]]


def scaling_table(study: str, runs_dir: Path, also_in: Sequence[Path] = (), notes: list[str] | None = None) -> ScalingTable:
    """The finished runs of ``study`` by method, context dimension and seed, labelled as the study's runs."""
    runs, configs, skipped = loaded_study_runs(study, runs_dir, also_in)
    if not runs:
        raise UserError(f"scaling: no finished run of study '{study}' under '{runs_dir}' (or --also-in)"
                        + (f"; {skipped[0]}" if skipped else f"; train it with: safe-curricula grid {study} --out {runs_dir}"))
    if notes is not None:
        notes.extend(skipped)
    methods = methods_of_configs(configs)
    table: ScalingTable = defaultdict(lambda: defaultdict(dict))
    for run in sorted(runs, key=lambda r: (methods[r.path].order, r.seed)):
        dim = curriculum_task(configs[run.path]["env"]).space.dim
        table[methods[run.path].label][dim][run.seed] = run
    return {label: dict(sorted(by_dim.items())) for label, by_dim in table.items()}


def dimensions(table: ScalingTable) -> list[int]:
    return sorted({dim for by_dim in table.values() for dim in by_dim})


def metric_estimate(runs: dict[int, Run], key: str) -> Estimate:
    return estimate([float(run.summary[key]) for _, run in sorted(runs.items())])


def solved_seeds(runs: dict[int, Run]) -> int:
    return sum(solved(run.summary) for run in runs.values())


def scaling_text(table: ScalingTable) -> str:
    """The study's tables as markdown: solved seeds, then one table per metric (median, IQM [95 % CI])."""
    dims = dimensions(table)
    header = "| method | " + " | ".join(f"d = {dim}" for dim in dims) + " |\n|---|" + "---|" * len(dims) + "\n"

    def rows(cell) -> str:
        return "".join(f"| {label} | " + " | ".join(cell(by_dim[dim]) if dim in by_dim else "-" for dim in dims)
                       + " |\n" for label, by_dim in table.items())

    parts = ["**solved** (of the seeds finished)\n\n" + header + rows(lambda runs: f"{solved_seeds(runs)} of {len(runs)}")]
    for key, title in METRICS.items():
        def cell(runs: dict[int, Run], key: str = key) -> str:
            value = metric_estimate(runs, key)
            return f"{fmt(value.median)} ({fmt(value.iqm)} [{fmt(value.ci_low)}, {fmt(value.ci_high)}])"
        parts.append(f"**{title}**: median (IQM [95 % CI])\n\n" + header + rows(cell))
    return "\n".join(parts)


def draw(table: ScalingTable, path: Path) -> None:
    """Each metric against d: one line per method through the IQMs, the 95 % interval as a band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = dimensions(table)
    figure, axes = plt.subplots(1, len(METRICS), figsize=(4.5 * len(METRICS), 3.8), squeeze=False)
    for axis, (key, title) in zip(axes[0], METRICS.items()):
        for label, by_dim in table.items():
            at = [dim for dim in dims if dim in by_dim]
            values = [metric_estimate(by_dim[dim], key) for dim in at]
            line, = axis.plot(at, [v.iqm for v in values], marker="o", label=label)
            axis.fill_between(at, [v.ci_low for v in values], [v.ci_high for v in values],
                              color=line.get_color(), alpha=0.15, linewidth=0)
        axis.set(title=title, xlabel="context dimension d", ylabel=f"{title} (IQM, 95 % CI)", xscale="log")
        axis.set_xticks(dims, [str(dim) for dim in dims])
        axis.minorticks_off()
        if key == "cv_regret":
            axis.set_yscale("log")  # regrets span orders of magnitude across methods
        axis.legend(fontsize="x-small", loc="best", framealpha=0.6)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
