"""`safe-curricula report`: writes the report, warns about damaged runs, one-line errors with exit 2."""

import pytest
from analysis_support import write_run

from safe_curricula.analysis.load import load_runs
from safe_curricula.analysis.report import build_report
from safe_curricula.cli import main
from safe_curricula.errors import UserError


def test_report_command_writes_the_page_and_warns_about_a_damaged_run(tmp_path, capsys):
    write_run(tmp_path / "runs", "scg", 1)
    bad = write_run(tmp_path / "runs", "scg", 2)
    (bad / "metrics.csv").write_text((bad / "metrics.csv").read_text()[:-9])
    assert main(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "out"), "--reps", "50"]) == 0
    out, err = capsys.readouterr()
    assert str(tmp_path / "out" / "report.html") in out
    assert f"warning: run '{bad.name}' skipped: metrics.csv is truncated" in err
    assert (tmp_path / "out" / "report.md").is_file()


def test_default_output_is_inside_the_runs_directory_and_is_no_run(tmp_path, capsys):
    write_run(tmp_path, "default", 1)
    assert main(["report", str(tmp_path), "--reps", "20"]) == 0
    assert (tmp_path / "report" / "report.html").is_file()
    loaded = load_runs(tmp_path)  # a second report would read the same runs and nothing else
    assert len(loaded.runs) == 1 and loaded.skipped == []


def test_a_seed_selection_reports_only_those_seeds_without_warnings(tmp_path, capsys):
    for seed in (1, 2, 3):
        write_run(tmp_path / "runs", "scg", seed)
    unfinished = write_run(tmp_path / "runs", "scg", 4)
    (unfinished / "summary.json").unlink()
    assert main(["report", str(tmp_path / "runs"), "--seeds", "1,3", "--out", str(tmp_path / "out"), "--reps", "20"]) == 0
    assert capsys.readouterr().err == ""  # the unfinished seed-4 run is outside the selection
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert "2 finished runs; seeds 1, 3 (selected)." in markdown and "| SCG | 2 (2 at zero cost) |" in markdown


@pytest.mark.parametrize("setup, args, fragment", [
    (lambda root: None, [], "no run directories under"),
    (lambda root: write_run(root), ["--seeds", "7,8"], "no run under"),
    (lambda root: write_run(root), ["--seeds", "one"], "--seeds takes comma-separated integers, got 'one'"),
    (lambda root: (write_run(root) / "summary.json").unlink(), [], "no finished runs under"),
    (lambda root: write_run(root), ["--reps", "0"], "bootstrap resamples must be >= 1"),
    (lambda root: (write_run(root), (root / "taken").write_text("")), ["--out", "{root}/taken"], "is not a directory"),
])
def test_bad_input_is_one_line_with_exit_status_2(tmp_path, capsys, setup, args, fragment):
    setup(tmp_path)
    assert main(["report", str(tmp_path), *(arg.format(root=tmp_path) for arg in args)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err


def test_a_missing_runs_directory(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_unknown_band_is_refused_by_the_library_too(tmp_path):
    with pytest.raises(UserError, match="unknown curve band 'iqr'"):
        build_report(tmp_path, tmp_path / "out", band="iqr")


def test_unknown_band_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["report", str(tmp_path), "--band", "iqr"])
    assert stop.value.code == 2 and "invalid choice: 'iqr'" in capsys.readouterr().err
