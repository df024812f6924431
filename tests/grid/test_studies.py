"""Studies resolve to validated run lists; bad studies fail with a clear message."""

import pytest

from safe_curricula.errors import ConfigError, DeprecatedNameWarning
from safe_curricula.experiment.studies import load_study, study_names


def test_every_builtin_study_is_listed_and_the_maze_main_grid_is_the_papers():
    names = study_names()
    for expected in ("maze_main", "goal_main", "push_main", "push_ablation", "push_sensitivity", "push_learners"):
        assert expected in names
    study = load_study("maze_main")
    assert len(study.runs) == 10 * 10
    assert {r.curriculum for r in study.runs} == {
        "scg", "currot", "naive_safe_currot", "currot4cost", "default", "spdl", "plr", "alp_gmm", "goal_gan", "uniform"}
    assert {r.seed for r in study.runs} == set(range(1, 11))
    assert all(r.total_steps == 2_000_000 and r.learner == "ppo_lag" for r in study.runs)


def test_overrides_and_seeds_apply_to_every_run(tiny_study):
    study = load_study(str(tiny_study("s", ["default", "uniform"], seeds=(1, 2, 3))), {"num_envs": 8}, seeds=[7])
    assert [(r.curriculum, r.seed, r.num_envs) for r in study.runs] == [("default", 7, 8), ("uniform", 7, 8)]


def test_sweep_entries_carry_labels_and_parameters():
    pytest.importorskip("safe_curricula.envs.car", reason="Safety-Push is not available yet")
    study = load_study("push_sensitivity", seeds=[1])
    labels = {r.label: r.curriculum_params for r in study.runs}
    assert labels["SCG alpha=0.5"] == {"alpha": 0.5}


@pytest.mark.parametrize("text, fragment", [
    ("env: maze\n", "has no runs"),
    ("env: maze\ncurricula: [nope]\n", "unknown curriculum 'nope'"),
    ("env: maze\ncurricula: [default]\nseeds: one\n", "'seeds' must be"),
    ("env: maze\ncurricula: [default]\nbogus: 1\n", "unknown key(s) bogus"),
    ("env: maze\ncurricula: [default, default]\n", "same run twice"),
    ("env: [1\n", "malformed YAML"),
])
def test_bad_studies_are_rejected_with_the_reason(tmp_path, text, fragment):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=None) as info:
        load_study(str(path))
    assert fragment in str(info.value)


def test_unknown_study_name():
    with pytest.raises(ConfigError, match="unknown study 'nope'"):
        load_study("nope")


def test_runs_are_seed_major_so_a_partial_grid_is_balanced(tiny_study):
    study = load_study(str(tiny_study("s", ["default", "uniform"], seeds=(1, 2))))
    assert [(r.seed, r.curriculum) for r in study.runs] == [(1, "default"), (1, "uniform"), (2, "default"), (2, "uniform")]


def test_a_run_entry_may_name_its_own_seeds(tmp_path):
    path = tmp_path / "own.yaml"
    path.write_text("env: maze\nseeds: [3, 1, 2]\nruns:\n  - {curriculum: default, seeds: [1]}\n  - {curriculum: uniform}\n")
    study = load_study(str(path), {"total_steps": 4000})
    assert [(r.curriculum, r.seed) for r in study.runs] == [("uniform", 3), ("default", 1), ("uniform", 1), ("uniform", 2)]
    path.write_text("env: maze\nseeds: [1]\nruns:\n  - {curriculum: default, seeds: one}\n")
    with pytest.raises(ConfigError, match="a run's 'seeds'"):
        load_study(str(path))


def test_curricula_selects_runs_in_the_study_order_and_names_a_missing_one(tiny_study):
    path = str(tiny_study("s", ["default", "uniform", "currot"], seeds=(1, 2)))
    study = load_study(path, curricula=["currot", "default"])
    assert [(r.seed, r.curriculum) for r in study.runs] == [(1, "default"), (1, "currot"), (2, "default"), (2, "currot")]
    with pytest.raises(ConfigError, match="study 's' has no run of curriculum 'spdl' \\(its curricula: default, uniform, currot\\)"):
        load_study(path, curricula=["spdl"])


def test_a_study_builds_each_curriculum_once_to_validate_it_not_once_per_seed(tiny_study, monkeypatch):
    """Validation builds the curriculum and an env; a 45-run Car study did that 45 times per start."""
    from safe_curricula.curricula import registry
    from safe_curricula.experiment import config

    built = []
    real_build = registry.build_curriculum
    monkeypatch.setattr(config, "_BUILT_OK", set())
    monkeypatch.setattr(registry, "build_curriculum", lambda name, *a: built.append(name) or real_build(name, *a))
    study = load_study(str(tiny_study("s", ["default", "uniform"], seeds=(1, 2, 3))))
    assert len(study.runs) == 6
    assert sorted(built) == ["default", "uniform"]
    # a failed check is not remembered: the same bad parameter fails again, for every seed
    for seed in (1, 2):
        with pytest.raises(ConfigError, match="bogus"):
            config.resolve_config({"curriculum": "uniform", "seed": seed, "curriculum_params": {"bogus": 1}})


def test_an_entry_made_as_a_legacy_name_keeps_its_runs_names_without_a_warning(recwarn):
    """``made_as`` names the legacy name the entry's committed runs carry; the entry must spell what it ran."""
    from safe_curricula.experiment.config import resolve_config

    made = resolve_config({"env": "maze", "curriculum": "scg@0", "curriculum_params": {"path_candidates": "axes"},
                           "made_as": "scg_axes"})
    assert not recwarn.list
    with pytest.warns(DeprecatedNameWarning, match="spell it scg@0 with curriculum.path_candidates=axes"):
        legacy = resolve_config({"env": "maze", "curriculum": "scg_axes"})
    assert made == legacy and made.run_name().startswith("maze-scg_axes-ppo_lag-s0-")
    with pytest.raises(ConfigError, match="made_as: 'scg_axes' ran scg@0 curriculum.path_candidates=axes, not what"):
        resolve_config({"env": "maze", "curriculum": "scg@0", "made_as": "scg_axes"})
    with pytest.raises(ConfigError, match="made_as: 'scg' is no legacy name"):
        resolve_config({"env": "maze", "curriculum": "scg", "made_as": "scg"})
