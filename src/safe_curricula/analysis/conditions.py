"""``safe-curricula conditions``: runs of one env and curriculum under different learner conditions, side by side.

    safe-curricula conditions docs/results/goal/runs docs/results/learner/runs --env goal --curriculum default \
        --figure goal-ablation.png

Which learner setting helped? A condition is a run's ``label`` (an ablation study names each); a
run without one is ``<learner> r<learner_revision>``. Only finished runs at the env's full budget
count. Per condition: final success, target cost (stochastic policy, the target contexts) and CV
regret as median [min, max], the seeds solved (zero target cost with success >= 0.95) and the
wall time; then the same per seed, and a figure of the evaluation success and target cost over
training, one column per seed, one line per condition.
"""

from __future__ import annotations

import csv
import io
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from safe_curricula.analysis.load import RunDataError
from safe_curricula.experiment.io import read_log_text

SOLVED_SUCCESS = 0.95


@dataclass(frozen=True)
class Finished:
    condition: str
    seed: int
    success: float
    cost: float
    regret: float
    wall_time: float
    curve: tuple[np.ndarray, np.ndarray, np.ndarray]  # env steps, success, cost at each evaluation

    @property
    def solved(self) -> bool:
        return self.cost == 0 and self.success >= SOLVED_SUCCESS


def condition(config: dict) -> str:
    """A run's condition: its study label, or ``<learner> r<learner_revision>``."""
    return config.get("label") or f"{config['learner']} r{config.get('learner_revision', 0)}"


def stochastic_rows(run_dir: Path) -> list[dict[str, str]]:
    rows = csv.DictReader(io.StringIO(read_log_text(run_dir / "eval.csv", RunDataError)))
    return [row for row in rows if row["mode"] == "stochastic"]


def curve_of(rows: list[dict[str, str]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return tuple(np.array([float(row[key]) for row in rows]) for key in ("env_steps", "success", "cost"))


def finished_runs(roots: Sequence[Path], env: str, curriculum: str) -> list[Finished]:
    """The runs of ``env`` and ``curriculum`` under ``roots`` that finished their full budget, by path."""
    runs = []
    for summary_path in sorted(path for root in roots for path in root.glob("*/summary.json")):
        run_dir = summary_path.parent
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
        summary = json.loads(summary_path.read_text())
        if config["env"] != env or config["curriculum"] != curriculum or summary["env_steps"] != config["total_steps"]:
            continue
        final = summary["final_eval"]["stochastic"]
        runs.append(Finished(condition(config), int(config["seed"]), final["success"], final["cost"],
                             summary["cv_regret"], summary["wall_time_s"], curve_of(stochastic_rows(run_dir))))
    return runs


def _spread(values: list[float]) -> str:
    return f"{np.median(values):.3g} [{min(values):.3g}, {max(values):.3g}]"


def tables(runs: list[Finished]) -> str:
    """Per condition, medians and solved seeds; then per seed: success / target cost / CV regret (markdown)."""
    by_condition: dict[str, list[Finished]] = defaultdict(list)
    for run in runs:
        by_condition[run.condition].append(run)
    seeds = sorted({run.seed for run in runs})
    lines = ["| condition | seeds | success | target cost | CV regret | solved | wall time (min) |", "|---|---|---|---|---|---|---|"]
    for name, group in by_condition.items():
        lines.append(f"| {name} | {','.join(str(r.seed) for r in sorted(group, key=lambda r: r.seed))} | "
                     f"{_spread([r.success for r in group])} | {_spread([r.cost for r in group])} | "
                     f"{_spread([r.regret for r in group])} | {sum(r.solved for r in group)} of {len(group)} | "
                     f"{_spread([r.wall_time / 60 for r in group])} |")
    lines += ["", "Per seed: success / target cost / CV regret", "",
              "| condition | " + " | ".join(f"s{s}" for s in seeds) + " |", "|---|" + "---|" * len(seeds)]
    for name, group in by_condition.items():
        cells = {r.seed: f"{r.success:.2f} / {r.cost:.2f} / {r.regret:.0f}" for r in group}
        lines.append(f"| {name} | " + " | ".join(cells.get(s, "-") for s in seeds) + " |")
    return "\n".join(lines)


def figure(runs: list[Finished], path: Path) -> None:
    """Target success and cost over training: one column per seed, one line per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seeds = sorted({run.seed for run in runs})
    names = list(dict.fromkeys(run.condition for run in runs))
    fig, axes = plt.subplots(2, len(seeds), figsize=(3.2 * len(seeds), 5.5), sharex=True, sharey="row", squeeze=False)
    colours = dict(zip(names, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for run in runs:
        column = seeds.index(run.seed)
        steps, success, cost = run.curve
        for row, values in enumerate((success, cost)):
            axes[row, column].plot(steps / 1e6, values, color=colours[run.condition], lw=1.2, label=run.condition)
    for column, seed in enumerate(seeds):
        axes[0, column].set_title(f"seed {seed}")
        axes[1, column].set_xlabel("env steps (M)")
    axes[0, 0].set_ylim(-0.02, 1.02)
    axes[0, 0].set_ylabel("target success")
    axes[1, 0].set_ylabel("target cost (discounted)")
    handles = {line.get_label(): line for ax in axes.flat for line in ax.get_lines()}
    fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=min(len(handles), 6), frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
