"""A study's runs as ``grid --status`` counts them, for the analyses that compare its methods.

A study folder holds more than the study: earlier learner or curriculum revisions, evidence for a
revision, candidates. Reading "every run in the folder" mixes them; choosing labels by hand
(``--methods``, ``--merge``) has to be redone whenever a run moves in. ``--study NAME`` instead
reads exactly one finished run per run of the study: its own directory, or a finished run of equal
settings under another name (:mod:`safe_curricula.experiment.equivalents`), and labels it as the
study's run, so a run made as ``scg_guarded_mean`` reports as SCG in ``maze_main``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from safe_curricula.analysis.load import Run, load_runs
from safe_curricula.config_util import to_plain
from safe_curricula.experiment.equivalents import EquivalentRuns
from safe_curricula.experiment.studies import load_study
from safe_curricula.experiment.verify import check_run


@dataclass(frozen=True)
class StudyRuns:
    """The finished runs of study ``name``: per run directory (resolved), the study's config of that run.

    The config is what the run is labelled and grouped by; its logs and summary are the directory's.
    """

    name: str
    configs: dict[Path, dict[str, Any]]


def study_runs(study: str, runs_dir: Path, also_in: Sequence[Path] = ()) -> StudyRuns:
    """The runs of ``study`` finished in ``runs_dir``: each run's own directory, or one of equal settings
    there or in ``also_in`` (``grid --also-in``).

    A run of the study that has not finished is simply absent (a report states the seeds it covers).
    """
    runs_dir = Path(runs_dir)
    equivalents = EquivalentRuns([runs_dir, *map(Path, also_in)])
    loaded = load_study(study)
    found: dict[Path, dict[str, Any]] = {}
    for cfg in loaded.runs:
        own = runs_dir / cfg.run_name()
        path = own if check_run(own).whole else equivalents.find(cfg)
        if path is not None:
            found[path.resolve()] = to_plain(cfg)
    return StudyRuns(loaded.name, found)


def loaded_study_runs(study: str, runs_dir: Path, also_in: Sequence[Path] = ()
                      ) -> tuple[list[Run], dict[Path, dict[str, Any]], list[str]]:
    """The finished runs of ``study`` (:func:`study_runs`) loaded, the study's config of each (by the
    run's path as loaded), and a line per run found but left out (damaged, still written); none if
    the study has no finished run there."""
    chosen = study_runs(study, runs_dir, also_in)
    if not chosen.configs:
        return [], {}, []
    loaded = load_runs(runs_dir, None, skip_bad=True, also_in=also_in,
                       select=lambda configs: [path for path in configs if path.resolve() in chosen.configs])
    runs = [run for run in loaded.runs if run.summary]
    return runs, {run.path: chosen.configs[run.path.resolve()] for run in runs}, loaded.skipped
