"""Names a newcomer can read: the catalogue declares every built-in once, ``NAME@REVISION`` selects a
former revision, legacy names map to their new spelling with a deprecation warning."""

import subprocess
import sys

import pytest

from safe_curricula.cli import main
from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.catalogue import BUILTIN, LEGACY, Group
from safe_curricula.curricula.registry import curriculum_entries, curriculum_revision, resolve_curriculum
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import ConfigError, DeprecatedNameWarning

BUILTIN_PACKAGE = "safe_curricula.curricula."


def test_every_builtin_is_registered_as_the_catalogue_declares_it():
    registered = {entry.name: (entry.summary, entry.group, entry.revision, sorted(entry.former))
                  for entry in curriculum_entries()
                  if (entry.build.__module__ or "").startswith(BUILTIN_PACKAGE)}  # not a test's or a plugin's
    declared = {name: (d.summary, d.group, d.revision, sorted(d.former)) for name, d in BUILTIN.items()}
    assert registered == declared
    assert not set(LEGACY) & set(registered)


def test_revisions_are_known_without_importing_the_methods():
    code = ("import sys; from safe_curricula.curricula.registry import curriculum_revision as r; "
            "print(r('scg'), r('naive_safe_currot'), r('plr'), r('scg_gated'), 'jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["6", "4", "0", "0", "False"]


def test_a_spelling_records_its_name_and_revision():
    assert resolve_curriculum("scg") == ("scg", 6) and resolve_curriculum("scg@2") == ("scg", 2)
    assert resolve_curriculum("scg@6") == ("scg", 6) and resolve_curriculum("scg@5") == ("scg", 5)
    with pytest.raises(ConfigError, match=r"'scg' has no revision 9 \(it is revision 6; former: scg@0, .*scg@5\)"):
        resolve_curriculum("scg@9")
    with pytest.raises(ConfigError, match="the revision after '@' must be a number"):
        resolve_curriculum("scg@two")
    with pytest.raises(ConfigError, match="'default' has no revision 1 .*no former revision runs"):
        make_curriculum("default@1", curriculum_task("maze"), 0)


@pytest.mark.parametrize("name", sorted(LEGACY))
def test_a_legacy_name_warns_with_its_spelling_and_keeps_its_run_names(name):
    spelling = LEGACY[name][0]
    with pytest.warns(DeprecatedNameWarning, match=f"curriculum '{name}' is deprecated.*spell it {spelling}"):
        assert resolve_curriculum(name) == (name, 0)  # its runs' names, as they were made
    assert curriculum_revision(name) == 0


def test_a_legacy_name_builds_its_spelling():
    task = curriculum_task("goal")
    with pytest.warns(DeprecatedNameWarning, match="spell it scg@0 with curriculum.path_candidates=axes"):
        legacy = make_curriculum("scg_axes", task, 0).config
    assert legacy == make_curriculum("scg@0", task, 0, {"path_candidates": "axes"}).config


def test_list_groups_the_curricula_and_spells_the_former_revisions(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    sections = [line[:-1] for line in out.splitlines() if line.endswith(":")]
    groups = [f"curricula: {group.value}" for group in (Group.METHOD, Group.ABLATION, Group.VARIANT)]
    assert sections[1:5] == [*groups, "curricula: former revisions (NAME@REVISION runs one bit for bit)"]
    assert "  scg@2 " in out and "  naive_safe_currot@1 " in out and "  ppo_lag@0 " in out
    names = {line.split()[0] for line in out.splitlines() if line.startswith("  ")}
    assert not names & {*LEGACY, "ppo_lag_r0"}
