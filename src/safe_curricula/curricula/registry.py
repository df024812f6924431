"""Name -> builder registry of curricula (methods register themselves on import).

A curriculum is spelled ``NAME`` (its current revision) or ``NAME@REVISION`` (a former one, e.g.
``scg@2``). The built-ins' names, groups and revisions are declared in :mod:`.catalogue`, which is
light: :func:`curriculum_revision` and :func:`resolve_curriculum` answer from it without importing
the methods. A name of :data:`~.catalogue.LEGACY` still works, with a deprecation warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from safe_curricula.curricula.base import Curriculum, CurriculumTask
from safe_curricula.config_util import split_spelling
from safe_curricula.curricula.catalogue import BUILTIN, LEGACY, Declared, Group, legacy_spelling
from safe_curricula.errors import ConfigError, DeprecatedNameWarning

Builder = Callable[[CurriculumTask, int, Mapping[str, Any]], Curriculum]


@dataclass(frozen=True)
class FormerRevision:
    """An earlier behaviour of a curriculum that still runs bit for bit as ``NAME@REVISION``."""

    summary: str
    build: Builder


@dataclass(frozen=True)
class CurriculumEntry:
    """A registered method. ``revision`` counts changes of its default behaviour (it enters run hashes);
    ``former`` holds, per earlier revision, the builder that still runs it bit for bit."""

    name: str
    summary: str
    build: Builder
    revision: int = 0
    former: Mapping[int, FormerRevision] = field(default_factory=dict)
    group: Group = Group.OTHER


_REGISTRY: dict[str, CurriculumEntry] = {}
#: installed packages name modules here whose import registers their curricula (``register_curriculum``)
ENTRY_POINT_GROUP = "safe_curricula.curricula"
_plugins_loaded = False


def register_curriculum(
    name: str, summary: str, revision: int = 0, former: Mapping[int, FormerRevision] | None = None,
    group: Group = Group.OTHER,
) -> Callable[[Builder], Builder]:
    """Decorator: register ``build(task, seed, params) -> Curriculum`` under ``name``.

    Bump ``revision`` whenever the method's default behaviour changes, so that its new runs do not
    share a config hash (and a run directory) with runs of the old behaviour; ``former`` keeps the
    earlier revisions runnable as ``name@revision`` (a refused old run names that spelling).
    """

    def decorator(build: Builder) -> Builder:
        if name in _REGISTRY or name in LEGACY or "@" in name:
            raise RuntimeError(f"curriculum '{name}' registered twice, or under a reserved name")
        _REGISTRY[name] = CurriculumEntry(name, summary, build, revision, dict(former or {}), group)
        return build

    return decorator


def register_builtin(name: str) -> Callable[[Builder], Builder]:
    """:func:`register_curriculum` with the summary, group and revision the catalogue declares."""
    declared = BUILTIN[name]
    return register_curriculum(name, declared.summary, declared.revision, group=declared.group)


def curriculum_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def curriculum_entries() -> list[CurriculumEntry]:
    _load_builtin()
    return [_REGISTRY[n] for n in sorted(_REGISTRY)]


def curriculum_revision(name: str) -> int:
    """The current behaviour revision of curriculum ``name`` (0 for a legacy or unknown name).

    A built-in's comes from the catalogue; only other names import the methods and plugins.
    """
    if name in BUILTIN:
        return BUILTIN[name].revision
    if name in LEGACY:
        return 0
    entry = _plugin(name)
    return entry.revision if entry else 0


def resolve_curriculum(spelling: str) -> tuple[str, int]:
    """The curriculum name and revision a run of ``spelling`` records (they enter its run name).

    ``scg`` -> ``("scg", 5)``, ``scg@2`` -> ``("scg", 2)``. A legacy name keeps its own name and
    revision 0, so its runs keep their run directories (a deprecation warning names the new spelling).
    An unknown name passes through (building it reports it); an unknown revision is refused here.
    """
    name, revision = split_spelling(spelling)
    if name in LEGACY and revision is None:
        _warn_legacy(name)
        return name, 0
    declared = BUILTIN.get(name) or _plugin(name)
    if declared is None:
        return name, revision or 0
    if revision is not None and revision != declared.revision and revision not in declared.former:
        raise ConfigError(f"curriculum '{spelling}': '{name}' has no revision {revision} ({_revisions(name, declared)})")
    return name, declared.revision if revision is None else revision


def spelling(name: str, revision: int) -> str:
    """How to spell the curriculum a run of ``name`` at ``revision`` ran: ``scg``, ``scg@2``, ``scg_gated``."""
    return name if name in LEGACY or revision == curriculum_revision(name) else f"{name}@{revision}"


def make_curriculum(
    spelling: str, task: CurriculumTask, seed: int, params: Mapping[str, Any] | None = None
) -> Curriculum:
    """Build the curriculum ``spelling`` names (``NAME`` or ``NAME@REVISION``) for ``task``."""
    name, revision = split_spelling(spelling)
    if name in LEGACY and revision is None:
        _warn_legacy(name)
    return build_curriculum(name, revision, task, seed, params)


def build_curriculum(
    name: str, revision: int | None, task: CurriculumTask, seed: int, params: Mapping[str, Any] | None = None
) -> Curriculum:
    """Build revision ``revision`` (None: the current one) of ``name``; a legacy name builds its spelling."""
    settings: Mapping[str, Any] = {}
    if name in LEGACY:
        (name, revision), settings = split_spelling(LEGACY[name][0]), LEGACY[name][1]
    _load_builtin()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown curriculum '{name}' (known: {', '.join(sorted(_REGISTRY))})")
    entry = _REGISTRY[name]
    if revision is None or revision == entry.revision:
        build = entry.build
    elif revision in entry.former:
        build = entry.former[revision].build
    else:
        raise ConfigError(f"curriculum '{name}@{revision}': '{name}' has no revision {revision} ({_revisions(name, entry)})")
    return build(task, seed, {**settings, **(params or {})})


def _warn_legacy(name: str) -> None:
    """One line: legacy ``name`` still works, and how it is spelled now."""
    warnings.warn(DeprecatedNameWarning(
        f"curriculum '{name}' is deprecated and goes in the next release: spell it {legacy_spelling(name)} "
        "(runs made under the old name keep it)"), stacklevel=3)


def _revisions(name: str, declared: Declared | CurriculumEntry) -> str:
    former = ", ".join(f"{name}@{rev}" for rev in sorted(declared.former))
    return f"it is revision {declared.revision}" + (f"; former: {former}" if former else "; no former revision runs")


def _plugin(name: str) -> CurriculumEntry | None:
    """The registered entry of a name the catalogue does not declare (a plugin's, or a test's)."""
    _load_builtin()
    return _REGISTRY.get(name)


def _load_builtin() -> None:
    """Import the built-in method modules, then once the modules that installed packages name in the
    ``safe_curricula.curricula`` entry-point group, so their ``register_curriculum`` calls run."""
    from importlib.metadata import entry_points

    from safe_curricula.curricula import builtin  # noqa: F401

    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            point.load()
        except Exception as exc:  # noqa: BLE001 - the user's module failed: say which, in one line
            raise ConfigError(f"curriculum entry point '{point.name} = {point.value}' failed to load: "
                              f"{type(exc).__name__}: {exc}") from None
