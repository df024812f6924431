"""Runs group into methods by everything but the seed; paper labels and colours."""

import re

import pytest
import yaml
from analysis_support import write_run

from safe_curricula.analysis.load import load_run
from safe_curricula.analysis.methods import assign_methods, select_methods
from safe_curricula.errors import UserError


def test_paper_labels_colours_and_seed_grouping(tmp_path):
    runs = [load_run(write_run(tmp_path, name, seed)) for name in ("default", "scg", "uniform") for seed in (1, 2)]
    methods = assign_methods(runs)
    by_label = {m.label: m for m in methods.values()}
    assert set(by_label) == {"SCG", "DEF", "Uniform"}
    assert by_label["SCG"].colour == "red" and by_label["DEF"].colour == "maroon"
    assert sorted(by_label, key=lambda label: by_label[label].order) == ["SCG", "DEF", "Uniform"]


def test_a_setting_that_differs_makes_its_own_labelled_method(tmp_path):
    runs = [load_run(write_run(tmp_path, "scg", seed, curriculum_params=params))
            for seed in (1, 2) for params in ({}, {"alpha": 0.5})]
    labels = sorted({m.label for m in assign_methods(runs).values()})
    assert labels == ["SCG", "SCG (alpha=0.5)"]


def test_a_study_label_names_the_method_and_lists_are_settings(tmp_path):
    runs = []
    for seed, sizes in ((1, [64, 64]), (2, [256, 256])):
        path = write_run(tmp_path, "scg", seed, curriculum_params={"hidden": sizes})
        config = yaml.safe_load((path / "config.yaml").read_text())
        (path / "config.yaml").write_text(yaml.safe_dump({**config, "label": f"SCG wide={seed}"}))
        runs.append(load_run(path))
    methods = assign_methods(runs)
    assert sorted(m.label for m in methods.values()) == ["SCG wide=1", "SCG wide=2"]
    assert len({m.key for m in methods.values()}) == 2


def test_a_method_keeps_its_colour_in_every_env(tmp_path):
    runs = [load_run(write_run(tmp_path, "scg", 1, env=env)) for env in ("maze", "goal")]
    methods = assign_methods(runs).values()
    assert {m.colour for m in methods} == {"red"} and len({m.key for m in methods}) == 2


def test_a_run_made_before_its_preset_was_revised_is_labelled_with_its_revision(tmp_path):
    path = write_run(tmp_path, "scg", 1)
    config = yaml.safe_load((path / "config.yaml").read_text())
    assert config["curriculum_revision"] >= 1  # scg was revised
    (path / "config.yaml").write_text(yaml.safe_dump({**config, "curriculum_revision": 0}))
    old = load_run(path)
    assert [m.label for m in assign_methods([old]).values()] == ["SCG r0"]
    current = load_run(write_run(tmp_path, "scg", 2))
    assert sorted(m.label for m in assign_methods([old, current]).values()) == ["SCG", "SCG r0"]


def test_revision_zero_recorded_or_not_is_one_unlabelled_method(tmp_path):
    """Configs from before revisions were recorded lack the key; later ones say 0: same method."""
    recorded = write_run(tmp_path, "currot", 1)
    unrecorded = write_run(tmp_path, "currot", 2)
    config = yaml.safe_load((unrecorded / "config.yaml").read_text())
    config.pop("curriculum_revision")
    (unrecorded / "config.yaml").write_text(yaml.safe_dump(config))
    methods = assign_methods([load_run(recorded), load_run(unrecorded)]).values()
    assert [m.label for m in methods] == ["CRT", "CRT"] and len({m.key for m in methods}) == 1


def test_merge_joins_or_renames_methods_per_env_and_keep_selects_them(tmp_path):
    runs = [load_run(write_run(tmp_path, name, seed, env=env))
            for env in ("maze", "goal") for name in ("scg_gated", "scg_exact", "currot", "uniform") for seed in (1, 2)]
    methods = select_methods(assign_methods(runs), keep=["SCG", "CRT", "SCG-Exact"],
                             merge={"SCG-Gated": "SCG", "Uniform": "SCG-Exact"})
    by_env_label: dict[tuple, set] = {}
    for path, method in methods.items():
        by_env_label.setdefault((method.key[0], method.label), set()).add(method.key)
    # one method per label and env; a renamed method takes the free paper colour and the first place
    assert sorted(by_env_label) == sorted((env, label) for env in ("maze", "goal") for label in ("SCG", "CRT", "SCG-Exact"))
    assert all(len(keys) == 1 for keys in by_env_label.values())
    scg = next(m for m in methods.values() if m.label == "SCG")
    assert scg.colour == "red" and scg.order < min(m.order for m in methods.values() if m.label != "SCG")
    assert sum(m.label == "SCG-Exact" for m in methods.values()) == 8  # its own 4 runs and Uniform's 4


@pytest.mark.parametrize("keep, merge, fragment", [
    (["SCG", "Nope"], None, "--methods: no method labelled 'Nope' (found: CRT, SCG)"),
    (None, {"Nope": "SCG"}, "--merge: no method labelled 'Nope' (found: CRT, SCG)"),
])
def test_an_unknown_label_names_the_labels_found(tmp_path, keep, merge, fragment):
    runs = [load_run(write_run(tmp_path, name, 1)) for name in ("scg", "currot")]
    with pytest.raises(UserError, match=re.escape(fragment)):
        select_methods(assign_methods(runs), keep, merge)
