"""`safe-curricula scaling`: a study at several context dimensions, by method and d."""

import dataclasses

import numpy as np
import yaml
from analysis_support import EXPECTED, STEPS, write_study_run

from safe_curricula.analysis.tables import fmt
from safe_curricula.cli import main
from safe_curricula.experiment.studies import load_study

#: (curriculum, d, seed) -> the scale of its hand-written run (success = 0.75 * scale, capped at 1)
SCALES = {("scg", 3, 1): 1.0, ("scg", 3, 2): 2.0, ("scg", 5, 1): 0.5, ("scg", 5, 2): 1.0,
          ("default", 5, 1): 0.2, ("default", 5, 2): 0.4}


def write_study(tmp_path):
    """SCG at d = 3 and 5, DEFAULT at d = 5, seeds 1-2; the d = 3 runs are written as the maze's runs
    of their settings, in another folder (as maze_main's are for highdim_main)."""
    study_file = tmp_path / "tiny_scaling.yaml"
    study_file.write_text(yaml.safe_dump({
        "description": "hand-written runs at two dimensions", "env": "highdim_d3", "seeds": [1, 2],
        "runs": [{"env": "highdim_d3", "curriculum": "scg"}, {"env": "highdim_d5", "curriculum": "scg"},
                 {"env": "highdim_d5", "curriculum": "default"}],
        "overrides": {"total_steps": 4 * STEPS, "steps_per_iteration": STEPS, "eval_every": 2, "num_envs": 4,
                      "learner_params": {"steps_per_epoch": STEPS}}}))
    for cfg in load_study(str(study_file)).runs:
        dim = int(cfg.env.removeprefix("highdim_d"))
        scale = SCALES[cfg.curriculum, dim, cfg.seed]
        if dim == 3:
            as_maze = dataclasses.replace(cfg, env="maze")
            write_study_run(tmp_path / "maze", as_maze, scale, particles=False)
        else:
            write_study_run(tmp_path / "runs", cfg, scale, particles=False)
    return study_file


def cells(text: str, title: str) -> dict[str, list[str]]:
    """The rows of the table under ``title``, by method, as cells after the label."""
    block = text.split(f"**{title}**")[1].split("\n\n")[1]
    rows = [line.strip().strip("|").split("|") for line in block.splitlines()[2:]]
    return {row[0].strip(): [cell.strip() for cell in row[1:]] for row in rows}


def test_each_metric_by_method_and_dimension_with_the_d3_runs_found_as_maze_runs(tmp_path, capsys):
    study_file = write_study(tmp_path)
    figure = tmp_path / "scaling.png"
    argv = ["scaling", str(study_file), str(tmp_path / "runs"), "--also-in", str(tmp_path / "maze"),
            "--figure", str(figure)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| method | d = 3 | d = 5 |" in out
    assert cells(out, "solved") == {"SCG": ["1 of 2", "0 of 2"], "DEF": ["-", "0 of 2"]}  # success >= 0.95 at cost 0
    success = cells(out, "final success")
    for label, dim, column in (("SCG", 3, 0), ("SCG", 5, 1), ("DEF", 5, 1)):
        curriculum = {"SCG": "scg", "DEF": "default"}[label]
        values = [min(EXPECTED["success"] * SCALES[curriculum, dim, seed], 1.0) for seed in (1, 2)]
        assert success[label][column].startswith(f"{np.median(values):.3g} ("), (label, dim)
    # SCG at d = 5: CV regrets 3.5 * (0.5, 1.0); the IQM of two seeds is their mean, and the bootstrap's
    # 95 % interval spans both (each resample of two is low-low, mixed or high-high)
    regret = [EXPECTED["cv_regret"] * SCALES["scg", 5, seed] for seed in (1, 2)]
    assert cells(out, "CV regret")["SCG"][1] == (f"{fmt(np.median(regret))} ({fmt(np.mean(regret))} "
                                                 f"[{fmt(min(regret))}, {fmt(max(regret))}])")
    assert cells(out, "target cost") == {"SCG": ["0 (0 [0, 0])"] * 2, "DEF": ["-", "0 (0 [0, 0])"]}
    assert figure.stat().st_size > 10_000


def test_a_study_without_finished_runs_says_how_to_train_it(tmp_path, capsys):
    study_file = write_study(tmp_path)
    (tmp_path / "empty").mkdir()
    assert main(["scaling", str(study_file), str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("safe-curricula: error: scaling: no finished run of study") and "safe-curricula grid" in err
    assert len(err.splitlines()) == 1


def test_without_the_folder_of_the_maze_runs_only_d5_is_tabulated(tmp_path, capsys):
    study_file = write_study(tmp_path)
    assert main(["scaling", str(study_file), str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    assert "| method | d = 5 |" in out and "d = 3" not in out
