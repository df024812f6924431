"""Damaged or unfinished runs are skipped with a reason naming them; nothing usable is an error."""

import pytest
from analysis_support import write_run

from safe_curricula.analysis.load import load_runs
from safe_curricula.errors import UserError


def _damage(path, name, text):
    (path / name).write_text(text)


@pytest.mark.parametrize("name, damage, reason", [
    ("metrics.csv", lambda text: text[:-15], "metrics.csv is truncated"),
    ("metrics.csv", lambda text: text.rsplit("\n", 2)[0] + "\n4,400\n", "metrics.csv line 5 has 2 fields"),
    ("eval.csv", lambda text: text.replace("0.25", "lots", 1), "eval.csv column 'cost' holds a non-number"),
    ("eval.csv", lambda text: text.split("\n", 1)[0] + "\n", "eval.csv has no rows"),
    ("eval.csv", lambda text: "\n".join(line for line in text.split("\n") if "stochastic" not in line),
     "eval.csv has no stochastic evaluation"),
    ("metrics.csv", lambda text: text.replace("cv_regret,", "regret,", 1), "lacks the columns cv_regret"),
    ("config.yaml", lambda text: "env: [", "config.yaml is malformed YAML"),
    ("config.yaml", lambda text: "env: maze\n", "does not name the run's"),
    ("summary.json", lambda text: text[:5], "summary.json is malformed JSON"),
])
def test_a_damaged_run_is_skipped_and_named(tmp_path, name, damage, reason):
    good = write_run(tmp_path, "scg", 1)
    bad = write_run(tmp_path, "scg", 2)
    _damage(bad, name, damage((bad / name).read_text()))
    loaded = load_runs(tmp_path)
    assert [run.name for run in loaded.runs] == [good.name]
    [message] = loaded.skipped
    assert bad.name in message and reason in message, message


@pytest.mark.parametrize("missing, reason", [("summary.json", "unfinished"), ("eval.csv", "eval.csv is missing")])
def test_missing_files(tmp_path, missing, reason):
    write_run(tmp_path, "scg", 1)
    bad = write_run(tmp_path, "scg", 2)
    (bad / missing).unlink()
    [message] = load_runs(tmp_path).skipped
    assert bad.name in message and reason in message


def test_a_crashed_grid_run_says_why(tmp_path):
    write_run(tmp_path, "scg", 1)
    bad = write_run(tmp_path, "scg", 2)
    (bad / "summary.json").unlink()
    (bad / "error.txt").write_text("Traceback (most recent call last):\n  ...\nFloatingPointError: nan in GP fit\n")
    [message] = load_runs(tmp_path).skipped
    assert message == f"run '{bad.name}' skipped: crashed (FloatingPointError: nan in GP fit)"


def test_runs_are_found_at_any_depth(tmp_path):
    write_run(tmp_path / "study-a", "scg", 1)
    write_run(tmp_path / "study-b" / "nested", "default", 1)
    assert len(load_runs(tmp_path).runs) == 2
    assert len(load_runs(next((tmp_path / "study-a").iterdir())).runs) == 1  # a run directory itself


@pytest.mark.parametrize("layout, message", [
    (lambda root: None, "no run directories under"),
    (lambda root: (root / "notes.txt").write_text("hi"), "no run directories under"),
    (lambda root: (write_run(root) / "summary.json").unlink(), "no finished runs under"),
])
def test_nothing_usable_is_a_user_error(tmp_path, layout, message):
    layout(tmp_path)
    with pytest.raises(UserError, match=message):
        load_runs(tmp_path)


def test_a_missing_directory_is_a_user_error(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        load_runs(tmp_path / "nope")
