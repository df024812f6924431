"""The grid never counts a damaged run as done: ``--status`` shows it, ``grid`` trains it again or refuses it.

Hand-written finished runs (``verify_support``) stand for a study's committed runs; only the run
that the grid trains again is trained for real.
"""

import json

from verify_support import cut_lines, edit_summary, finished_run, swap_config

from safe_curricula.cli import main
from safe_curricula.experiment.grid_status import format_status, grid_status
from safe_curricula.experiment.studies import load_study
from safe_curricula.experiment.verify import check_run


def test_status_shows_each_kind_of_damage_as_damaged_not_done(tiny_study, tmp_path):
    study = load_study(str(tiny_study("damage", ["default"], seeds=(1, 2, 3, 4, 5))))
    out = tmp_path / "runs"
    whole, cut, edited, missing, swapped = (finished_run(cfg, out) for cfg in study.runs)
    cut_lines(cut / "metrics.csv", keep=1)
    edit_summary(edited, final_success=1.0)
    (missing / "eval.csv").unlink()
    swap_config(swapped, whole)
    statuses = grid_status(list(study.runs), out)
    assert [s.state for s in statuses] == ["complete", "damaged", "damaged", "damaged", "damaged"]
    text = format_status(statuses)
    assert text.splitlines()[1].split() == ["default", "done", "1m", "BAD", "BAD", "BAD", "BAD"]
    assert "complete: 1, damaged: 4 (of 5)" in text
    assert "BAD: finished, but fails safe-curricula verify: the grid trains it again" in text
    assert f"{cut.name}: metrics.csv lacks 2 of the run's 3 iterations (first: 2); metrics.csv differs" in text
    assert f"{edited.name}: summary.json's final_success is 1, eval.csv's last stochastic row says 0.5" in text
    assert f"{missing.name}: eval.csv is missing" in text
    assert f"{swapped.name}: config.yaml is the config of run '{whole.name}', not of this directory" in text
    assert "left: 4 runs" in text  # a damaged run is work left


def test_grid_trains_a_damaged_run_again_and_refuses_one_whose_identity_is_in_doubt(tiny_study, tmp_path, capsys):
    study_file = str(tiny_study("retrain", ["default"], seeds=(1, 2), total_steps=1600))
    damaged_cfg, doubtful_cfg = load_study(study_file).runs
    out = tmp_path / "runs"
    damaged, doubtful = finished_run(damaged_cfg, out), finished_run(doubtful_cfg, out)
    own_config = (doubtful / "config.yaml").read_bytes()
    cut_lines(damaged / "metrics.csv", keep=1)
    swap_config(doubtful, damaged)
    grid = ["grid", study_file, "--out", str(out), "--workers", "1", "--quiet"]
    assert main([*grid, "--status"]) == 0
    assert "BAD  BAD" in capsys.readouterr().out

    assert main(grid) == 1
    printed, warned = capsys.readouterr()
    assert (f"safe-curricula: warning: run '{damaged.name}' is damaged (metrics.csv lacks 1 of the run's 2 iterations "
            "(first: 2); metrics.csv differs from the manifest") in warned
    assert "its files are deleted and it trains again from the start" in warned
    assert "complete: 1/2, failed: 1" in printed
    assert (f"  failed {doubtful.name}: config.yaml is the config of run '{damaged.name}', not of this directory; "
            "config.yaml differs from the manifest (same size, other bytes); its identity is in doubt, so no grid "
            f"trains over it: restore it from git (git checkout -- {doubtful}) or delete it\n") in printed
    assert check_run(damaged).state == "ok" and json.loads((damaged / "summary.json").read_text())["env_steps"] == 1600
    assert (doubtful / "summary.json").exists() and not (doubtful / "error.txt").exists()  # left exactly as it was
    assert json.loads((out / "grid.json").read_text())[doubtful.name]["status"] == "failed"

    (doubtful / "config.yaml").write_bytes(own_config)  # restored, as from git: the run is whole again
    assert main(grid) == 0
    assert "complete: 2/2" in capsys.readouterr().out
