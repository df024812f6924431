"""The registry knows the built-in methods' revisions without importing them, and knows them right."""

from safe_curricula.curricula.registry import BUILTIN_REVISIONS, curriculum_entries

BUILTIN_PACKAGE = "safe_curricula.curricula."


def test_the_builtin_revision_table_is_what_the_method_modules_register():
    registered = {entry.name: entry.revision for entry in curriculum_entries()
                  if (entry.build.__module__ or "").startswith(BUILTIN_PACKAGE)}  # not a test's or a plugin's
    # (a builder defined in exec'd code, as the guide's examples are in tests/api, has no module)
    assert BUILTIN_REVISIONS == registered
