"""`safe-curricula report`: writes the report, warns about damaged runs, one-line errors with exit 2."""

import subprocess
import sys

import pytest
from analysis_support import write_run

from safe_curricula.analysis.load import load_runs
from safe_curricula.analysis.report import build_report
from safe_curricula.cli import main
from safe_curricula.errors import UserError


#: Imports of a report that would mean it loaded the curriculum methods (seconds of JAX, POT, scikit-learn).
METHOD_IMPORTS = ("jax", "ot", "sklearn", *(f"safe_curricula.curricula.{name}" for name in (
    "alp_gmm", "builtin", "currot", "default", "fixed", "goal_gan", "plr", "scg", "spdl", "uniform")))


def test_a_report_labels_built_in_methods_without_importing_them(tmp_path):
    for curriculum in ("scg", "naive_safe_currot", "plr"):  # revisions 2, 1 and 0
        write_run(tmp_path / "runs", curriculum, 1)
    probe = (f"import sys; from safe_curricula.cli import main; "
             f"code = main(['report', {str(tmp_path / 'runs')!r}, '--out', {str(tmp_path / 'out')!r}, '--reps', '20']); "
             f"print(code, [name for name in {METHOD_IMPORTS!r} if name in sys.modules])")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.stdout.splitlines()[-1] == "0 []", done.stderr
    assert "| SCG | 1 " in (tmp_path / "out" / "report.md").read_text()  # current revisions: no "rN"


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


def test_methods_and_merge_choose_and_rename_what_the_report_shows(tmp_path, capsys):
    for name in ("scg_gated", "currot", "uniform"):
        write_run(tmp_path / "runs", name, 1)
    assert main(["report", str(tmp_path / "runs"), "--out", str(tmp_path / "out"), "--reps", "20",
                 "--merge", "SCG-Gated=SCG", "--methods", "SCG,CRT"]) == 0
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert "2 finished runs; seeds 1; methods SCG, CRT (selected); runs of SCG-Gated counted as SCG" in markdown
    assert "| SCG | 1 " in markdown and "| CRT | 1 " in markdown and "| Uniform |" not in markdown and "| SCG-Gated |" not in markdown


@pytest.mark.parametrize("args, fragment", [
    (["--methods", "SCG,Nope"], "--methods: no method labelled 'Nope' (found: SCG)"),
    (["--merge", "SCG"], "--merge takes A=B (two method labels), got 'SCG'"),
    (["--merge", "Nope=SCG"], "--merge: no method labelled 'Nope' (found: SCG)"),
    (["--merge", "=SCG"], "--merge takes A=B (two method labels), got '=SCG'"),
    (["--methods", ","], "--methods: the selection is empty"),
])
def test_a_bad_method_selection_is_one_line_with_exit_status_2(tmp_path, capsys, args, fragment):
    write_run(tmp_path, "scg", 1)
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert not (tmp_path / "out").exists()  # nothing written for a report that was not made


def test_report_of_a_study_reads_exactly_its_finished_runs_and_says_so(tmp_path, capsys):
    from analysis_support import write_study_run, write_tiny_study

    from safe_curricula.experiment.studies import load_study

    study_file = write_tiny_study(tmp_path / "tiny_main.yaml", ["scg", "default"], [1, 2])
    for cfg in load_study(str(study_file)).runs:
        if (cfg.curriculum, cfg.seed) != ("default", 2):  # not finished yet
            write_study_run(tmp_path / "runs", cfg, particles=cfg.curriculum == "scg")
    write_run(tmp_path / "runs", "uniform", 1)  # in the folder, not in the study
    assert main(["report", str(tmp_path / "runs"), "--study", str(study_file), "--out", str(tmp_path / "out"),
                 "--reps", "20"]) == 0
    assert "report of 3 runs" in capsys.readouterr().out
    report = (tmp_path / "out" / "report.md").read_text()
    assert "3 finished runs; seeds 1, 2; the runs of study tiny_main" in report
    assert "| SCG | 2 " in report and "| DEF | 1 " in report and "Uniform" not in report
    (late,) = [cfg for cfg in load_study(str(study_file)).runs if (cfg.curriculum, cfg.seed) == ("default", 2)]
    write_study_run(tmp_path / "elsewhere", late, particles=False)  # in another study's folder
    assert main(["report", str(tmp_path / "runs"), "--study", str(study_file), "--also-in", str(tmp_path / "elsewhere"),
                 "--out", str(tmp_path / "all"), "--reps", "20"]) == 0
    assert "| DEF | 2 " in (tmp_path / "all" / "report.md").read_text()
    other = write_tiny_study(tmp_path / "other.yaml", ["plr"], [1])
    assert main(["report", str(tmp_path / "runs"), "--study", str(other), "--out", str(tmp_path / "o2")]) == 2
    assert "no finished run of study 'other'" in capsys.readouterr().err
