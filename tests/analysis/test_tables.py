"""`safe-curricula tables` and `safe-curricula headline`: a study's tables and the results page's headline."""

import warnings

import numpy as np
from analysis_support import EXPECTED, write_run, write_study_run, write_tiny_study

from safe_curricula.cli import main
from safe_curricula.config_util import to_plain
from safe_curricula.experiment.config import resolve_config
from safe_curricula.experiment.studies import load_study


def table_rows(stdout: str) -> dict[str, list[str]]:
    """The first markdown table's rows by method label, as cells after the label."""
    rows = [line.strip().strip("|").split("|") for line in stdout.splitlines() if line.startswith("| ")]
    return {cells[0].strip(): [cell.strip() for cell in cells[1:]] for cells in rows[1:]}


def _tiny_study_runs(tmp_path, scales):
    study_file = write_tiny_study(tmp_path / "tiny_main.yaml", ["scg", "default"], [1, 2])
    for cfg in load_study(str(study_file)).runs:
        write_study_run(tmp_path / "maze", cfg, scales[cfg.curriculum, cfg.seed], particles=cfg.curriculum == "scg")
    write_run(tmp_path / "maze", "uniform", 1)  # not the study's: left out
    return study_file


def test_the_headline_table_and_figure_come_from_the_studys_runs(tmp_path, capsys):
    scales = {("scg", 1): 1.0, ("scg", 2): 2.0, ("default", 1): 3.0, ("default", 2): 5.0}
    study_file = _tiny_study_runs(tmp_path, scales)
    figure = tmp_path / "headline.png"
    assert main(["headline", f"{study_file}={tmp_path / 'maze'}", "--figure", str(figure)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("**maze**\n") and out.endswith("|\n\n")
    rows = table_rows(out)
    assert set(rows) == {"SCG", "DEF"}
    success = {label: [min(EXPECTED["success"] * s, 1.0) for s in scales]
               for label, scales in (("SCG", (1.0, 2.0)), ("DEF", (3.0, 5.0)))}
    for label, seed_scales in (("SCG", (1.0, 2.0)), ("DEF", (3.0, 5.0))):
        solved = sum(value >= 0.95 for value in success[label])  # every run is at zero target cost
        assert rows[label][0] == f"{solved} of 2"
        assert rows[label][3] == f"{EXPECTED['cv_regret'] * np.median(seed_scales):.3g}"
    # Table 1 on the medians: both at zero cost; DEF's success (1.0) is the best, SCG's (0.875) more than
    # 0.05 below it, so DEF alone qualifies for the lowest regret
    assert rows["SCG"][-3:] == ["yes", "no", "no"] and rows["DEF"][-3:] == ["yes", "yes", "yes"]
    assert figure.stat().st_size > 10_000
    assert main(["headline", "maze"]) == 2
    assert capsys.readouterr().err.strip() == "safe-curricula: error: headline: 'maze': give STUDY=RUNS_DIR"


def test_a_run_of_equal_settings_under_a_legacy_name_is_labelled_as_the_studys_run(tmp_path, capsys):
    study_file = write_tiny_study(tmp_path / "tiny_main.yaml", ["scg"], [1])
    (job,) = load_study(str(study_file)).runs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the legacy name's deprecation
        legacy = resolve_config({**to_plain(job), "curriculum": "scg_guarded_mean", "curriculum_revision": 0,
                                 "label": "SCG-GuardedMean"})
    write_study_run(tmp_path / "maze", legacy)
    assert main(["headline", f"{study_file}={tmp_path / 'maze'}"]) == 0
    assert set(table_rows(capsys.readouterr().out)) == {"SCG"}


def test_tables_of_a_study_cover_the_seeds_every_method_finished(tmp_path, capsys):
    scales = {("scg", 1): 1.0, ("scg", 2): 2.0, ("default", 1): 3.0, ("default", 2): 5.0}
    study_file = _tiny_study_runs(tmp_path, scales)
    assert main(["tables", str(tmp_path / "maze"), "--study", str(study_file)]) == 0
    out = capsys.readouterr().out
    assert "| SCG | 2: 1, 2 |" in out and "| DEF | 2: 1, 2 |" in out and "Uniform" not in out
    assert "seeds every method has finished: [1, 2]" in out and "over seeds [1, 2]:" in out
    assert "| SCG | 0.75 / 0.00 / 4 | 1.00 / 0.00 / 7 |" in out  # per seed: success / cost / CV regret 3.5 x scale
    assert main(["tables", str(tmp_path / "maze"), "--study", str(study_file), "--seeds", "1,3"]) == 2
    assert "method 'SCG' has not finished seed 3" in capsys.readouterr().err
    assert main(["tables", str(tmp_path / "maze"), "--learner-revision", "1", "--methods", "SCG"]) == 0
    out = capsys.readouterr().out
    assert "| SCG | 2: 1, 2 |" in out and "DEF" not in out and "Uniform" not in out  # uniform's run is revision 0's
