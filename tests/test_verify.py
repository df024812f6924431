"""``safe-curricula verify`` and the manifest: a finished run proves it is whole, or is named with what is wrong.

The damage a copied, merged or migrated run suffers, one test each: a log truncated (at a line
boundary or mid-line), a file missing, a summary edited, another run's config. A real tiny run
shows that a run records its manifest as it finishes; hand-written runs (``verify_support``)
cover the rest in milliseconds. The last test verifies the committed results.
"""

import json
import shutil
from pathlib import Path

import pytest
from verify_support import cut_lines, cut_mid_line, edit_summary, finished_run, swap_config

from safe_curricula.cli import main
from safe_curricula.errors import BadRunError
from safe_curricula.experiment.compact import compact_runs
from safe_curricula.experiment.config import resolve_config
from safe_curricula.experiment.lock import RunLock
from safe_curricula.experiment.manifest import FILENAME, check_manifest, update_manifest, write_manifest
from safe_curricula.experiment.verify import check_run, verify_runs

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
TINY = {"env": "maze", "curriculum": "default", "total_steps": 2400, "steps_per_iteration": 800, "eval_every": 2,
        "num_envs": 4, "learner_params": {"steps_per_epoch": 800}}


@pytest.fixture(scope="module")
def configs():
    """Two runs' resolved configs (seeds 1 and 2)."""
    return [resolve_config(overrides={**TINY, "seed": seed}) for seed in (1, 2)]


@pytest.fixture
def runs(tmp_path, configs):
    """Two whole hand-written finished runs with their manifests."""
    return [finished_run(cfg, tmp_path / "runs") for cfg in configs]


@pytest.fixture(scope="module")
def real_run(train_tiny):
    return train_tiny(1)


def test_a_finished_run_records_its_manifest_and_verifies(real_run, tmp_path):
    recorded = json.loads((real_run / FILENAME).read_text())["files"]
    assert {"config.yaml", "logs.zip", "curriculum.npz", "summary.json"} <= set(recorded)
    assert not any(name.startswith(("checkpoint", "run.lock")) for name in recorded)
    assert check_manifest(real_run) == [] and check_run(real_run).state == "ok"
    copy = tmp_path / real_run.name
    shutil.copytree(real_run, copy)
    cut_lines(copy / "metrics.csv", keep=1)
    check = check_run(copy)
    assert check.state == "damaged" and "metrics.csv lacks 1 of the run's 2 iterations (first: 2)" in check.problems
    assert any(problem.startswith("logs.zip differs from the manifest (") for problem in check.problems)


def test_a_log_cut_at_a_line_boundary_is_damage_with_or_without_a_manifest(runs):
    whole, old = runs
    (old / FILENAME).unlink()  # a run made before manifests
    assert check_run(old).state == "no manifest"
    for run_dir in runs:
        cut_lines(run_dir / "metrics.csv", keep=2)
    assert check_run(whole).problems == ("metrics.csv lacks 1 of the run's 3 iterations (first: 3)",
                                         "metrics.csv differs from the manifest (93 bytes, recorded 111)")
    assert check_run(old).problems == ("metrics.csv lacks 1 of the run's 3 iterations (first: 3)",)


def test_a_log_cut_mid_line_is_named_truncated(runs):
    cut_mid_line(runs[0] / "eval.csv")
    check = check_run(runs[0])
    assert check.state == "damaged" and check.problems[0] == "eval.csv is truncated (its last line is incomplete)"


def test_a_missing_file_is_named_by_the_manifest(runs):
    (runs[0] / "sweep.csv").unlink()  # nothing but the manifest knows that a run has one
    (runs[1] / "summary.json").unlink()  # without a summary the run would pass for an unfinished one
    assert check_run(runs[0]).problems == ("sweep.csv is missing",)
    assert check_run(runs[1]).state == "damaged" and "summary.json is missing" in check_run(runs[1]).problems


def test_an_edited_summary_disagrees_with_the_logs_and_the_manifest(runs):
    edit_summary(runs[0], final_success=0.9, episodes=7)
    assert check_run(runs[0]).problems == (
        "summary.json's episodes is 7, metrics.csv says 6",
        "summary.json's final_success is 0.9, eval.csv's last stochastic row says 0.5",
        "summary.json differs from the manifest (same size, other bytes)")
    edit_summary(runs[1], run=runs[0].name)  # another run's summary
    assert f"summary.json is the summary of run '{runs[0].name}'" in check_run(runs[1]).problems


def test_another_runs_config_puts_the_runs_identity_in_doubt(runs):
    swap_config(runs[0], runs[1])
    check = check_run(runs[0])
    assert check.state == "damaged" and check.identity_in_doubt
    assert check.problems[0] == f"config.yaml is the config of run '{runs[1].name}', not of this directory"
    assert "its identity is in doubt, so no grid trains over it" in check.line()
    (runs[1] / "config.yaml").write_text("env: [unclosed\n")
    assert check_run(runs[1]).identity_in_doubt and "config.yaml is not a run config" in check_run(runs[1]).problems[0]


def test_files_the_manifest_does_not_know_and_a_malformed_manifest_are_damage(runs):
    (runs[0] / "notes.txt").write_text("a file merged in\n")
    (runs[0] / ".notes.txt.swp").write_text("hidden: not the run's")
    (runs[0] / "error.txt").write_text("a crashed attempt's traceback: not the run's results\n")
    assert check_run(runs[0]).problems == ("notes.txt is not in the manifest",)
    (runs[1] / FILENAME).write_text('{"format": 1, "files": {"../config.yaml": {"bytes": 1, "sha256": "0"}}}')
    assert check_run(runs[1]).problems == (f"{FILENAME} has a malformed entry '../config.yaml'",)


def test_a_manifest_is_never_written_over_a_damaged_run(runs, configs, tmp_path):
    cut_lines(runs[0] / "metrics.csv", keep=2)
    with pytest.raises(BadRunError, match="is damaged, so no manifest is written: metrics.csv lacks 1"):
        write_manifest(runs[0])
    (runs[1] / "sweep.csv").write_text("edited\n")  # the logs still agree; only the manifest knew the old bytes
    with pytest.raises(BadRunError, match="sweep.csv differs from the manifest"):
        update_manifest(runs[1])
    update_manifest(runs[1], rewritten=("sweep.csv",))  # a sweep rewrites it on purpose
    assert check_run(runs[1]).state == "ok"
    unfinished = tmp_path / "unfinished"
    finished_run(configs[0], unfinished, manifest=False)
    (unfinished / configs[0].run_name() / "summary.json").unlink()
    update_manifest(unfinished / configs[0].run_name())
    assert not (unfinished / configs[0].run_name() / FILENAME).exists()


def test_a_run_trained_again_replaces_the_manifest_of_its_earlier_attempt(runs):
    (runs[0] / "sweep.csv").write_text("the new attempt's sweep\n")
    edit_summary(runs[0], wall_time_s=99.0)
    write_manifest(runs[0])
    assert check_run(runs[0]).state == "ok"


def test_compact_adds_the_manifest_to_runs_made_before_it(runs):
    for run_dir in runs:
        (run_dir / FILENAME).unlink()
    cut_lines(runs[1] / "metrics.csv", keep=1)
    result = compact_runs(runs[0].parent)
    assert check_run(runs[0]).state == "ok"
    assert not (runs[1] / FILENAME).exists() and len(result.problems) == 1
    assert "is damaged, so no manifest is written" in result.problems[0]
    manifest = (runs[0] / FILENAME).stat().st_mtime_ns
    compact_runs(runs[0].parent)
    assert (runs[0] / FILENAME).stat().st_mtime_ns == manifest  # a second pass changes nothing


def test_the_command_names_each_damaged_run_and_counts_them(runs, configs, capsys):
    root = runs[0].parent
    (runs[1] / FILENAME).unlink()
    unfinished = finished_run(resolve_config(overrides={**TINY, "seed": 3}), root, manifest=False)
    (unfinished / "summary.json").unlink()
    assert main(["verify", str(root)]) == 0
    assert capsys.readouterr().out.startswith("3 runs checked in ")
    cut_lines(runs[0] / "metrics.csv", keep=2)
    with RunLock(runs[1]):  # a live writer: not judged
        assert main(["verify", str(root)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and lines[0].startswith(f"damaged {runs[0]}: metrics.csv lacks 1 of the run's 3 iterations")
    assert lines[0].endswith("or rerun its study's grid, which trains it again from the start")
    assert ": 0 ok, 0 no manifest, 1 damaged, 2 unfinished" in lines[1]
    assert main(["verify", str(runs[1])]) == 0  # one run directory
    assert "1 run checked in " in capsys.readouterr().out


def test_a_path_without_runs_is_one_line_with_status_2(tmp_path, capsys):
    assert main(["verify", str(tmp_path / "nowhere")]) == 2
    assert capsys.readouterr().err == (f"safe-curricula: error: runs directory '{tmp_path / 'nowhere'}' does not "
                                       "exist or is not a directory\n")
    (tmp_path / "empty").mkdir()
    assert main(["verify", str(tmp_path / "empty")]) == 2
    assert "no run directories under" in capsys.readouterr().err


def test_the_committed_results_are_whole():
    result = verify_runs([RESULTS])
    assert len(result.checks) > 300
    assert [check.line() for check in result.damaged] == []
