"""A report names every run it left out, and why, in the report itself: a skipped run changes its tables.

A run whose files differ from its manifest is refused, like one whose logs repeat or miss
iterations, unless ``--skip-bad-runs``; then it is one of the runs left out.
"""

import shutil

import pytest
from analysis_support import write_run
from verify_support import cut_lines

from safe_curricula.analysis.report import build_report
from safe_curricula.cli import main


@pytest.fixture(scope="module")
def real_run(train_tiny):
    """A real finished run, with its manifest."""
    return train_tiny(1)


def test_the_report_lists_each_run_left_out_with_its_reason(tmp_path):
    runs = tmp_path / "runs"
    write_run(runs, "scg", 1)
    bad, unfinished = write_run(runs, "scg", 2), write_run(runs, "scg", 3)
    cut_lines(bad / "metrics.csv", keep=3)
    (unfinished / "summary.json").unlink()
    report = build_report(runs, tmp_path / "out", reps=20, skip_bad=True)
    left_out = [f"run '{bad.name}' skipped: metrics.csv lacks 1 of the run's 4 iterations (first: 4)",
                f"run '{unfinished.name}' skipped: unfinished (no summary.json)"]
    assert report.warnings[:2] == left_out and report.num_runs == 1
    markdown = report.markdown.read_text()
    assert "1 finished runs; seeds 1; 2 more runs left out (each listed at the end with its reason)." in markdown
    assert markdown.endswith("## Runs left out\n\n" + "".join(f"- {line}\n" for line in left_out))
    page = report.html.read_text()
    items = "".join(f"<li>{line}</li>" for line in left_out).replace("'", "&#x27;")
    assert f"<h2>Runs left out</h2><ul>{items}</ul>" in page


def test_a_run_that_differs_from_its_manifest_is_refused_or_left_out_by_name(real_run, tmp_path, capsys):
    runs = tmp_path / "runs"
    write_run(runs, "default", 2)
    damaged = shutil.copytree(real_run, runs / real_run.name)
    cut_lines(damaged / "metrics.csv", keep=1)
    command = ["report", str(runs), "--out", str(tmp_path / "out"), "--reps", "20"]
    assert main(command) == 2
    assert capsys.readouterr().err.startswith(f"safe-curricula: error: run '{damaged.name}' refused: logs.zip "
                                              "differs from the manifest (")
    assert main([*command, "--skip-bad-runs"]) == 0
    assert f"warning: run '{damaged.name}' skipped: logs.zip differs from the manifest" in capsys.readouterr().err
    markdown = (tmp_path / "out" / "report.md").read_text()
    assert "; 1 more run left out (each listed at the end with its reason)." in markdown
    assert "## Runs left out" in markdown and f"- run '{damaged.name}' skipped: logs.zip differs" in markdown
