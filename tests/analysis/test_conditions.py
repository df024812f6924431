"""`safe-curricula conditions`: one env and curriculum under learner conditions, from the committed runs."""

import json
from pathlib import Path

import numpy as np
import yaml

from safe_curricula.cli import main

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"


def _finals(root: Path, env: str, curriculum: str, learner_revision: int) -> list[dict]:
    found = []
    for path in sorted(root.glob(f"{env}-{curriculum}-*/summary.json")):
        config = yaml.safe_load((path.parent / "config.yaml").read_text())
        if int(config.get("learner_revision") or 0) == learner_revision and not config.get("label"):
            found.append(json.loads(path.read_text()))
    return found


def test_the_maze_default_conditions_agree_with_the_committed_summaries(capsys, tmp_path):
    figure = tmp_path / "curves.png"
    assert main(["conditions", str(RESULTS / "maze" / "runs"), "--env", "maze", "--curriculum", "default",
                 "--figure", str(figure)]) == 0
    out = capsys.readouterr().out
    rows = {line.split("|")[1].strip(): [cell.strip() for cell in line.split("|")[2:-1]]
            for line in out.split("\n\n")[0].splitlines()[2:]}
    assert set(rows) == {"ppo_lag r0", "ppo_lag r1"}
    for revision in (0, 1):
        finals = _finals(RESULTS / "maze" / "runs", "maze", "default", revision)
        regret = np.array([s["cv_regret"] for s in finals])
        solved = sum(s["final_eval"]["stochastic"]["cost"] == 0 and s["final_eval"]["stochastic"]["success"] >= 0.95
                     for s in finals)
        row = rows[f"ppo_lag r{revision}"]
        assert row[0] == ",".join(str(seed) for seed in range(1, 11))
        assert row[3] == f"{np.median(regret):.3g} [{regret.min():.3g}, {regret.max():.3g}]"
        assert row[4] == f"{solved} of {len(finals)}"
    assert f"learning curves: {figure}" in out and figure.stat().st_size > 10_000


def test_no_run_of_the_condition_is_one_line(capsys, tmp_path):
    assert main(["conditions", str(tmp_path), "--env", "maze", "--curriculum", "default"]) == 2
    assert capsys.readouterr().err.strip() == f"safe-curricula: error: no finished maze / default run under {tmp_path}"
