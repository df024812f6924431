"""`safe-curricula compare` and `regret-by-goal` on the committed runs of goal_main agree with their summaries."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from safe_curricula.analysis.study import study_runs
from safe_curricula.experiment import packed, snapshots
from safe_curricula.experiment.compact import compact_runs

ROOT = Path(__file__).resolve().parents[2]
GOAL_RUNS = ROOT / "docs" / "results" / "goal" / "runs"


def run_command(*args: str) -> subprocess.CompletedProcess:
    """``safe-curricula ARGS`` in a subprocess, from the repository's root (its one-line errors exit 2)."""
    code = "import sys; from safe_curricula.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT, timeout=600)


def table_rows(stdout: str) -> dict[str, list[str]]:
    """The markdown table's rows by method label, as cells after the label."""
    rows = [line.strip().strip("|").split("|") for line in stdout.splitlines() if line.startswith("| ")]
    return {cells[0].strip(): [cell.strip() for cell in cells[1:]] for cells in rows[1:]}


def copy_run(source: Path, parent: Path) -> Path:
    """A committed run copied under ``parent`` (its checkpoint, if any, left out)."""
    return Path(shutil.copytree(source, parent / source.name, ignore=shutil.ignore_patterns("checkpoint")))


GOAL_ALSO_IN = [ROOT / "docs" / "results" / folder for folder in ("learner/runs", "scg_r3/goal_nscrt_runs")]
ALSO_IN = [arg for folder in GOAL_ALSO_IN for arg in ("--also-in", str(folder))]
GOAL_MAIN = f"goal_main={GOAL_RUNS}"


def regrets(curriculum: str, seeds: list[int]) -> np.ndarray:
    """The CV regrets of goal_main's runs (its SCG is scg revision 6, whose runs were made as scg_guarded_mean)."""
    chosen = study_runs("goal_main", GOAL_RUNS, GOAL_ALSO_IN).configs
    found = {config["seed"]: json.loads((path / "summary.json").read_text())["cv_regret"]
             for path, config in chosen.items() if config["curriculum"] == curriculum}
    return np.array([found[seed] for seed in seeds])


def test_the_conflict_comparison_pairs_two_studies_methods_by_seed():
    result = run_command("compare", GOAL_MAIN, GOAL_MAIN, "--seeds", "1,2,3", *ALSO_IN)
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [line for line in result.stdout.splitlines() if line.startswith("| goal |")]
    assert len(rows) == 2 and rows[0] == rows[1]
    cells = [cell.strip() for cell in rows[0].strip("|").split("|")]
    scg, currot = regrets("scg", [1, 2, 3]), regrets("currot", [1, 2, 3])
    assert cells[1] == f"{np.median(scg):.0f} [{scg.min():.0f}, {scg.max():.0f}]"
    assert cells[2] == f"{np.median(currot):.0f} [{currot.min():.0f}, {currot.max():.0f}]"
    difference = currot - scg
    assert cells[7] == f"{np.median(difference):.0f} [{difference.min():.0f}, {difference.max():.0f}]"
    assert cells[8] == f"{int((difference > 0).sum())} of 3"


def test_the_conflict_comparison_needs_two_known_labels():
    result = run_command("compare", GOAL_MAIN, GOAL_MAIN, "--methods", "SCG", *ALSO_IN)
    assert result.returncode == 2 and "--methods: give exactly two labels, got 1" in result.stderr
    result = run_command("compare", GOAL_MAIN, GOAL_MAIN, "--methods", "SCG,Nope", *ALSO_IN)
    assert result.returncode == 2 and "no method labelled 'Nope'" in result.stderr


def test_a_runs_folder_whose_name_holds_an_equals_sign_is_a_runs_dir(tmp_path):
    folder = tmp_path / "lr=3e-4"
    for source in (next(GOAL_RUNS.glob("goal-default-ppo_lag-s1-*")), next(GOAL_RUNS.glob("goal-currot-ppo_lag-s1-*"))):
        copy_run(source, folder)
    result = run_command("compare", str(folder), str(folder), "--methods", "DEF,CRT")
    assert result.returncode == 0, result.stderr[-2000:]
    assert len([line for line in result.stdout.splitlines() if line.startswith("| lr=3e-4 |")]) == 2


def test_regret_by_goal_splits_each_runs_regret_exactly_and_default_trains_only_on_targets():
    result = run_command("regret-by-goal", str(GOAL_RUNS), "--study", "goal_main", *ALSO_IN, "--seeds", "1",
                         "--methods", "DEF,CRT")
    assert result.returncode == 0, result.stderr[-2000:]
    rows = table_rows(result.stdout)
    default, currot = rows["DEF"], rows["CRT"]
    # columns: seeds, regret, then episodes/regret for in hazard, touches hazard, clear, then regret in target box
    assert default[0] == "1" and default[1] == f"{regrets('default', [1])[0]:.3g}"
    assert default[2:7] == ["0.00", "0", "0.00", "0", "1.00"] and default[7] == default[8] == default[1]
    assert currot[1] == f"{regrets('currot', [1])[0]:.3g}"
    split = sum(float(currot[i]) for i in (3, 5, 7))
    assert abs(split - float(currot[1])) <= 0.01 * float(currot[1])


def test_regret_by_goal_refuses_a_run_whose_snapshots_miss_episodes(tmp_path):
    source = next(GOAL_RUNS.glob("goal-default-ppo_lag-s1-*"))
    copy = copy_run(source, tmp_path)
    compact_runs(tmp_path)  # the copy in the packed layout, whichever the committed run has
    kept = {i: packed.packed_form(s.arrays()) for i, s in list(snapshots.run_snapshots(copy).items())[:-1]}
    packed.write(copy / packed.FILENAME, kept)
    (copy / "manifest.json").unlink(missing_ok=True)  # else the manifest refuses the run before the script's check
    result = run_command("regret-by-goal", str(tmp_path))
    assert result.returncode == 2
    assert f"{source.name}: the snapshots hold" in result.stderr and "metrics.csv counts" in result.stderr


def test_regret_by_goal_refuses_a_run_on_an_env_without_a_car_layout(tmp_path):
    source = next((ROOT / "docs" / "results" / "maze" / "runs").glob("maze-default-ppo_lag-s1-*"))
    copy_run(source, tmp_path)
    result = run_command("regret-by-goal", str(tmp_path))
    assert result.returncode == 2
    assert f"{source.name}: env 'maze' is not a Car layout" in result.stderr
