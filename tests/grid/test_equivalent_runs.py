"""A finished run of equal settings under another name counts for a study's run: identity is what a run does.

``scg`` revision 6 is revision 3's teacher, whose evidence runs were made as ``scg_guarded_mean``;
their directories keep their names, and ``grid`` / ``grid --status`` count them for ``scg``.
"""

import json
import warnings
from pathlib import Path

import pytest
from verify_support import edit_summary, finished_run

from safe_curricula.curricula.catalogue import curriculum_identity
from safe_curricula.experiment.config import read_run_config, resolve_config
from safe_curricula.experiment.grid import run_grid
from safe_curricula.experiment.grid_status import format_status, grid_status
from safe_curricula.experiment.studies import load_study

from conftest import TINY

ROOT = Path(__file__).resolve().parents[2]


def tiny(curriculum: str, seed: int = 1, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a legacy name's deprecation
        return resolve_config({**TINY, "env": "maze", "curriculum": curriculum, "seed": seed,
                               "curriculum_params": params})


@pytest.mark.parametrize("spellings", [
    ("scg", "scg@3", "scg_guarded_mean"),
    ("scg_exact", "scg@0"),
    ("naive_safe_currot", "naive_safe_currot@2", "naive_safe_currot_guarded_mean"),
    ("scg@2", "scg_gated"),
])
def test_spellings_of_one_teacher_share_their_settings_digest_and_keep_their_own_names(spellings):
    configs = [tiny(spelling) for spelling in spellings]
    assert len({cfg.settings_digest() for cfg in configs}) == 1
    assert len({cfg.run_name() for cfg in configs}) == len(configs)


@pytest.mark.parametrize("first, second, params", [
    ("scg", "scg@2", {}),  # revision 3 added the guards
    ("scg", "scg_noann", {}),  # an ablation is another method
    ("scg", "scg@5", {}),  # the patient retreat
    ("currot", "currot_guarded", {}),
    ("currot", "naive_safe_currot@0", {}),  # another table's config class, whatever the settings
    ("scg", "scg", {"alpha": 0.5}),  # a user's setting
    ("default", "uniform", {}),
])
def test_different_teachers_have_different_settings_digests(first, second, params):
    assert tiny(first).settings_digest() != tiny(second, **params).settings_digest()


def test_the_seed_and_the_learner_enter_it_and_a_legacy_learner_name_is_the_learner_it_is():
    assert tiny("scg", seed=1).settings_digest() != tiny("scg", seed=2).settings_digest()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        legacy = resolve_config({**TINY, "env": "maze", "learner": "ppo_lag_r0", "seed": 1})
    spelled = resolve_config({**TINY, "env": "maze", "learner": "ppo_lag@0", "seed": 1})
    assert legacy.settings_digest() == spelled.settings_digest() != tiny("default").settings_digest()


def test_a_run_of_highdim_d3_is_a_maze_run_and_no_other_member_is():
    """d = 3 runs the maze step for step (tests/envs/test_highdim_env.py trains both), so
    ``highdim_main``'s d = 3 runs are the maze study's runs of equal settings."""
    def on(env, curriculum="scg"):
        return resolve_config({**TINY, "env": env, "curriculum": curriculum, "seed": 1})

    for curriculum in ("scg", "currot", "default"):
        assert on("highdim_d3", curriculum).settings_digest() == on("maze", curriculum).settings_digest()
        assert on("highdim_d3", curriculum).run_name() != on("maze", curriculum).run_name()
    assert len({on(env).settings_digest() for env in ("maze", "highdim_d5", "highdim_d7", "goal")}) == 4


def test_an_explicit_frontier_slack_replaces_the_scaled_one_and_plugins_are_their_own_name():
    scaled = curriculum_identity("scg", 6, {})
    assert scaled["scaled_slack"] == 0.5 and curriculum_identity("scg", 6, {"frontier_slack": 1.0})["scaled_slack"] == 0
    assert curriculum_identity("my_plugin", 0, {"x": 1}) == {"curriculum": "my_plugin", "revision": 0, "params": {"x": 1}}


def test_the_committed_revision_3_evidence_runs_are_the_maze_studys_scg_runs():
    committed = ROOT / "docs/results/maze/runs/maze-scg_guarded_mean-ppo_lag-s1-beef1c59/config.yaml"
    if not committed.exists():
        pytest.skip("the revision-3 evidence runs are not in this checkout")
    study = load_study("maze_main", seeds=[1], curricula=["scg"])
    (job,) = study.runs
    stored = read_run_config(committed)
    assert stored.run_name() == committed.parent.name  # a committed run keeps its identity
    assert job.settings_digest() == stored.settings_digest() and job.run_name() != stored.run_name()


def _study_and_equal_run(tiny_study, tmp_path, where):
    study = load_study(str(tiny_study("eq", ["scg", "default"], seeds=(1, 2))))
    finished = finished_run(tiny("scg_guarded_mean"), where, wall_time_s=120.0)
    return study, finished


def test_status_counts_a_run_of_equal_settings_in_the_output_directory_or_an_also_in_one(tiny_study, tmp_path):
    out = tmp_path / "runs"
    study, finished = _study_and_equal_run(tiny_study, tmp_path, out)
    states = {(s.cfg.curriculum, s.cfg.seed): s for s in grid_status(list(study.runs), out)}
    assert states["scg", 1].state == "complete" and states["scg", 1].counted_as == finished.name
    assert states["scg", 2].state == "not started" and states["default", 1].state == "not started"
    text = format_status(list(states.values()))
    assert text.splitlines()[1].split() == ["scg", "done", "2m", "-"]
    assert "1 of the complete runs are finished runs of equal settings under another name or in another" in text

    elsewhere = tmp_path / "evidence"
    elsewhere.mkdir()
    finished.rename(elsewhere / finished.name)
    assert {s.state for s in grid_status(list(study.runs), out)} == {"not started"}
    states = {(s.cfg.curriculum, s.cfg.seed): s for s in grid_status(list(study.runs), out, [elsewhere])}
    assert states["scg", 1].state == "complete" and states["scg", 1].counted_as == str(elsewhere / finished.name)


def test_a_damaged_run_of_equal_settings_does_not_count(tiny_study, tmp_path):
    out = tmp_path / "runs"
    study, finished = _study_and_equal_run(tiny_study, tmp_path, out)
    edit_summary(finished, final_success=0.75)  # differs from its manifest: verify fails it
    states = {(s.cfg.curriculum, s.cfg.seed): s.state for s in grid_status(list(study.runs), out)}
    assert states["scg", 1] == "not started"


def test_the_grid_does_not_train_a_run_whose_equal_is_finished_and_records_where_it_is(tiny_study, tmp_path):
    out = tmp_path / "runs"
    study = load_study(str(tiny_study("eq", ["scg"], seeds=(1,))))
    evidence = tmp_path / "evidence"
    finished = finished_run(tiny("scg_guarded_mean"), evidence)
    state = run_grid(list(study.runs), out, workers=1, progress=False, also_in=(evidence,))
    (job,) = study.runs
    assert state.status == {job.run_name(): "complete"}
    assert not (out / job.run_name()).exists()  # nothing trained, nothing written for it
    record = json.loads((out / "grid.json").read_text())[job.run_name()]
    assert record["status"] == "complete" and record["as"] == str(finished.resolve())
