"""The committed study reports (Safety-Maze, Safety-Goal) agree with the committed run summaries.

The median table is recomputed here from ``summary.json`` files alone (json + numpy, none of the
report code), so a report regenerated from other runs, or edited by hand, fails this test. A
study still running has more runs committed than its report covers: the report's scope line
says which seeds it covers, and only those are compared.
"""

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from safe_curricula.analysis.study import study_runs
from safe_curricula.cli import main


ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Study:
    """A committed study: its directory, its report's methods and every run's env-step budget.

    ``reported``: label -> the (curriculum, revision) pairs whose runs the report aggregates,
    written out by hand. ``study`` is its ``grid`` study and ``also_in`` the folders where some of
    its runs sit (under docs/results): its runs are the ones ``grid --status`` counts, each by the
    study's config (a run made as ``scg_guarded_mean`` counts as ``scg`` revision 6).
    """

    name: str
    reported: dict[str, list[tuple[str, int]]]
    budget: int
    study: str
    also_in: tuple[str, ...] = ()

    @property
    def path(self) -> Path:
        return ROOT / "docs" / "results" / self.name


#: Maze, Goal and NoConflict (``report --study``, learner revision 1): SCG is ``scg`` revision 6 (on
#: the maze and Goal its runs are revision 3's, made as ``scg_guarded_mean``), NaiveSafeCURROT
#: revision 4; Goal's and NoConflict's DEFAULT runs are the learner study's, Goal's NaiveSafeCURROT
#: runs revision 2's evidence.
TODAY = {"SCG": [("scg", 6)], "CRT": [("currot", 0)], "NSCRT": [("naive_safe_currot", 4)],
         "CRT4C": [("currot4cost", 0)], "DEF": [("default", 0)], "ALP": [("alp_gmm", 0)], "PLR": [("plr", 0)],
         "SPDL": [("spdl", 0)], "GoalGAN": [("goal_gan", 0)]}
MAZE = Study("maze", {**TODAY, "Uniform": [("uniform", 0)]}, budget=2_000_000, study="maze_main")
GOAL = Study("goal", TODAY, budget=1_500_000, study="goal_main", also_in=("learner/runs", "scg_r3/goal_nscrt_runs"))
GOAL_NOCONFLICT = Study("goal_noconflict", TODAY, budget=1_500_000, study="goal_noconflict_main",
                        also_in=("learner/runs",))
STUDIES = pytest.mark.parametrize("study", [MAZE, GOAL, GOAL_NOCONFLICT], ids=lambda study: study.name)
SUMMARY_KEYS = {  # report column -> summary.json entry
    "success": ("final_eval", "stochastic", "success"),
    "return": ("final_eval", "stochastic", "return"),
    "cost": ("final_eval", "stochastic", "cost"),
    "CV regret": ("cv_regret",),
    "CV regret (every-5)": ("cv_regret_reference",),
    "CV regret (eval)": ("cv_regret_eval",),
}


def _report_seeds(study: Study) -> list[int]:
    """The seeds the committed report covers, from its scope line."""
    match = re.search(r"finished runs; seeds ([\d, ]+)", (study.path / "report" / "report.md").read_text())
    assert match, "report.md does not state its seeds"
    return [int(seed) for seed in match.group(1).split(",")]


def _run_configs(study: Study) -> dict[Path, dict]:
    """Each run directory the report aggregates, with the config it is labelled by."""
    also_in = [ROOT / "docs" / "results" / folder for folder in study.also_in]
    return study_runs(study.study, study.path / "runs", also_in).configs


def _summaries(study: Study) -> dict[str, list[dict]]:
    """The committed summaries of the report's seeds, per reported method (``study.reported``)."""
    seeds = _report_seeds(study)
    method_of = {pair: label for label, pairs in study.reported.items() for pair in pairs}
    by_method: dict[str, list[dict]] = {}
    for path, config in sorted(_run_configs(study).items()):
        summary = json.loads((path / "summary.json").read_text())
        label = method_of.get((config["curriculum"], int(config.get("curriculum_revision") or 0)))
        if summary["seed"] in seeds and label:
            by_method.setdefault(label, []).append(summary)
    return by_method


def _median_table(markdown: str) -> tuple[list[str], dict[str, list[str]]]:
    section = markdown.split("Median [min, max] over seeds", 1)[1].split("\n\n", 2)[1]
    lines = [line.strip("|").split(" | ") for line in section.strip().splitlines()]
    header, rows = [cell.strip() for cell in lines[0]], lines[2:]
    return header, {row[0].strip(): [cell.strip() for cell in row] for row in rows}


def _fmt(value: float) -> str:
    return f"{value:.3g}"


def _lookup(summary: dict, keys: tuple[str, ...]) -> float:
    for key in keys:
        summary = summary[key]
    return float(summary)


@STUDIES
def test_the_median_table_matches_the_committed_summaries(study):
    by_method = _summaries(study)
    assert set(by_method) == set(study.reported), sorted(by_method)
    header, rows = _median_table((study.path / "report" / "report.md").read_text())
    assert set(rows) == set(study.reported)
    for label, summaries in by_method.items():
        row = dict(zip(header, rows[label]))
        zero_cost = sum(_lookup(s, SUMMARY_KEYS["cost"]) == 0 for s in summaries)
        assert row["seeds"] == f"{len(summaries)} ({zero_cost} at zero cost)", label
        for column, keys in SUMMARY_KEYS.items():
            values = np.array([_lookup(s, keys) for s in summaries])
            expected = f"{_fmt(np.median(values))} [{_fmt(values.min())}, {_fmt(values.max())}]"
            assert row[column] == expected, (label, column)


@STUDIES
def test_every_method_has_every_reported_seed_once_and_the_full_budget(study):
    by_method, expected = _summaries(study), _report_seeds(study)
    seeds = {name: sorted(s["seed"] for s in summaries) for name, summaries in by_method.items()}
    assert all(found == expected for found in seeds.values()), seeds
    assert all(s["env_steps"] == study.budget for summaries in by_method.values() for s in summaries)


@STUDIES
@pytest.mark.parametrize("name", ["report.html", "report.md", "final_metrics.csv"])
def test_the_report_files_are_committed(study, name):
    assert (study.path / "report" / name).is_file()


@STUDIES
def test_the_page_shows_every_committed_figure_from_beside_it(study):
    """A committed report links its PNGs (``report --link-figures``): embedded, each would be committed twice."""
    figures = sorted((study.path / "report").glob("*.png"))
    expected = {f"{study.name}-{m}.png" for m in ("success", "return", "cost", "cv_regret", "cv_regret_reference",
                                          "cv_regret_eval", "final", "progression", "generalisation")}
    assert expected <= {f.name for f in figures}
    assert all(f.stat().st_size > 10_000 for f in figures)
    page = (study.path / "report" / "report.html").read_text()
    assert sorted(re.findall(r'<img alt="[^"]*" src="([^"]+)"', page)) == [f.name for f in figures]


#: the results page's headline command, as the page gives it; the page must quote what it prints
HEADLINE = ["headline", "maze_main=docs/results/maze/runs", "goal_main=docs/results/goal/runs",
            "goal_noconflict_main=docs/results/goal_noconflict/runs",
            "--also-in", "docs/results/learner/runs", "--also-in", "docs/results/scg_r3/goal_nscrt_runs"]


def test_the_results_page_quotes_the_headline_tables_as_they_regenerate(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(HEADLINE) == 0
    tables = capsys.readouterr().out.strip().split("\n\n")
    page = (ROOT / "docs" / "results" / "README.md").read_text()
    assert len(tables) == 6  # a title and a table per env
    for block in tables:
        assert block in page, block.splitlines()[0]
    assert (ROOT / "docs" / "results" / "headline.png").stat().st_size > 10_000


@STUDIES
def test_a_report_of_today_regenerates_identically_from_the_committed_runs(study, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    also_in = [arg for folder in study.also_in for arg in ("--also-in", f"docs/results/{folder}")]
    command = ["report", f"docs/results/{study.name}/runs", "--study", study.study, *also_in, "--out", str(tmp_path)]
    assert main(command) == 0
    for name in ("report.md", "final_metrics.csv"):
        assert (tmp_path / name).read_text() == (study.path / "report" / name).read_text(), name


#: the highdim README's scaling command, as it gives it; the README must quote what it prints
SCALING = ["scaling", "highdim_main", "docs/results/highdim/runs", "--also-in", "docs/results/maze/runs"]


def test_the_highdim_readme_quotes_the_scaling_tables_as_they_regenerate(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(SCALING) == 0
    blocks = capsys.readouterr().out.strip().split("\n\n")
    readme = (ROOT / "docs" / "results" / "highdim" / "README.md").read_text()
    assert len(blocks) == 8  # a title and a table per metric: solved, success, target cost, CV regret
    for block in blocks:
        assert block in readme, block.splitlines()[0]
    assert (ROOT / "docs" / "results" / "highdim" / "scaling.png").stat().st_size > 10_000
