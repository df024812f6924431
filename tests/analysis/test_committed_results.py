"""The committed Safety-Maze study report agrees with the committed run summaries.

The median table is recomputed here from ``summary.json`` files alone (json + numpy, none of the
report code), so a report regenerated from other runs, or edited by hand, fails this test.
"""

import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from safe_curricula.analysis.methods import LABELS

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "docs" / "results" / "maze"
MAIN_STUDY = ROOT / "src" / "safe_curricula" / "experiment" / "studies" / "maze_main.yaml"
SUMMARY_KEYS = {  # report column -> summary.json entry
    "success": ("final_eval", "stochastic", "success"),
    "return": ("final_eval", "stochastic", "return"),
    "cost": ("final_eval", "stochastic", "cost"),
    "CV regret": ("cv_regret",),
    "CV regret (every-5)": ("cv_regret_reference",),
    "CV regret (eval)": ("cv_regret_eval",),
}


def _report_seeds() -> list[int]:
    """The seeds the committed report covers, from its scope line."""
    match = re.search(r"finished runs; seeds ([\d, ]+)", (STUDY / "report" / "report.md").read_text())
    assert match, "report.md does not state its seeds"
    return [int(seed) for seed in match.group(1).split(",")]


def _summaries() -> dict[str, list[dict]]:
    """The committed summaries of the report's seeds, per curriculum of ``maze_main``.

    Runs of the other studies committed beside them (the SCG-freeze candidates, revised presets:
    configs with a ``curriculum_revision``) are not part of the report.
    """
    seeds = _report_seeds()
    main = set(yaml.safe_load(MAIN_STUDY.read_text())["curricula"])
    by_curriculum: dict[str, list[dict]] = {}
    for path in sorted((STUDY / "runs").glob("*/summary.json")):
        summary = json.loads(path.read_text())
        config = yaml.safe_load((path.parent / "config.yaml").read_text())
        if summary["seed"] in seeds and summary["curriculum"] in main and not config.get("curriculum_revision"):
            by_curriculum.setdefault(summary["curriculum"], []).append(summary)
    return by_curriculum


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


def test_the_median_table_matches_the_committed_summaries():
    by_curriculum = _summaries()
    assert len(by_curriculum) == 10, sorted(by_curriculum)
    header, rows = _median_table((STUDY / "report" / "report.md").read_text())
    assert set(rows) == {LABELS[name] for name in by_curriculum}
    for curriculum, summaries in by_curriculum.items():
        row = dict(zip(header, rows[LABELS[curriculum]]))
        zero_cost = sum(_lookup(s, SUMMARY_KEYS["cost"]) == 0 for s in summaries)
        assert row["seeds"] == f"{len(summaries)} ({zero_cost} at zero cost)", curriculum
        for column, keys in SUMMARY_KEYS.items():
            values = np.array([_lookup(s, keys) for s in summaries])
            expected = f"{_fmt(np.median(values))} [{_fmt(values.min())}, {_fmt(values.max())}]"
            assert row[column] == expected, (curriculum, column)


def test_every_curriculum_has_every_reported_seed_and_the_full_budget():
    by_curriculum, expected = _summaries(), _report_seeds()
    seeds = {name: sorted(s["seed"] for s in summaries) for name, summaries in by_curriculum.items()}
    assert all(found == expected for found in seeds.values()), seeds
    assert all(s["env_steps"] == 2_000_000 for summaries in by_curriculum.values() for s in summaries)


@pytest.mark.parametrize("name", ["report.html", "report.md", "final_metrics.csv"])
def test_the_report_files_are_committed(name):
    assert (STUDY / "report" / name).is_file()


def test_the_page_embeds_every_committed_figure():
    figures = sorted((STUDY / "report").glob("*.png"))
    expected = {f"maze-{m}.png" for m in ("success", "return", "cost", "cv_regret", "cv_regret_reference",
                                          "cv_regret_eval", "final", "progression", "generalisation")}
    assert expected <= {f.name for f in figures}
    assert all(f.stat().st_size > 10_000 for f in figures)
    page = (STUDY / "report" / "report.html").read_text()
    assert len(re.findall(r"data:image/png;base64,", page)) == len(figures)
