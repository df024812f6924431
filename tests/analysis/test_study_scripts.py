"""The study scripts under docs/results run on the committed runs and agree with their summaries."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GOAL_RUNS = ROOT / "docs" / "results" / "goal" / "runs"
COMPARISON = ROOT / "docs" / "results" / "conflict_comparison.py"


def run_script(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(COMPARISON), *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=600)


def regrets(curriculum: str, seeds: list[int]) -> list[float]:
    found = {}
    for path in GOAL_RUNS.glob(f"goal-{curriculum}-ppo_lag-s*/summary.json"):
        summary = json.loads(path.read_text())
        found[summary["seed"]] = summary["cv_regret"]
    return [found[seed] for seed in seeds]


def test_the_conflict_comparison_pairs_scg_and_currot_by_seed():
    seeds = [1, 2, 3]
    result = run_script(str(GOAL_RUNS), str(GOAL_RUNS), "--seeds", "1,2,3")
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [line for line in result.stdout.splitlines() if line.startswith("| goal |")]
    assert len(rows) == 2 and rows[0] == rows[1]
    cells = [cell.strip() for cell in rows[0].strip("|").split("|")]
    scg, currot = np.array(regrets("scg", seeds)), np.array(regrets("currot", seeds))
    assert cells[1] == f"{np.median(scg):.0f} [{scg.min():.0f}, {scg.max():.0f}]"
    assert cells[2] == f"{np.median(currot):.0f} [{currot.min():.0f}, {currot.max():.0f}]"
    difference = currot - scg
    assert cells[7] == f"{np.median(difference):.0f} [{difference.min():.0f}, {difference.max():.0f}]"
    assert cells[8] == f"{int((difference > 0).sum())} of 3"


def test_the_conflict_comparison_needs_two_known_labels():
    result = run_script(str(GOAL_RUNS), str(GOAL_RUNS), "--methods", "SCG")
    assert result.returncode == 2 and "--methods: give exactly two labels, got 1" in result.stderr
    result = run_script(str(GOAL_RUNS), str(GOAL_RUNS), "--methods", "SCG,Nope")
    assert result.returncode == 2 and "no method labelled 'Nope'" in result.stderr
