"""Name -> builder registry of curricula (methods register themselves on import)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from safe_curricula.curricula.base import Curriculum, CurriculumTask
from safe_curricula.errors import ConfigError

Builder = Callable[[CurriculumTask, int, Mapping[str, Any]], Curriculum]


@dataclass(frozen=True)
class CurriculumEntry:
    """A registered method. ``revision`` counts changes of its default behaviour (it enters run hashes);
    ``former`` names, per earlier revision, the preset that still runs it bit for bit."""

    name: str
    summary: str
    build: Builder
    revision: int = 0
    former: Mapping[int, str] = field(default_factory=dict)


_REGISTRY: dict[str, CurriculumEntry] = {}
#: The behaviour revision of every built-in method, known without importing the method modules:
#: readers of runs (the report's labels) need only this, and importing the methods costs seconds
#: (JAX, POT, scikit-learn). The modules register the same numbers; a test keeps the two equal.
BUILTIN_REVISIONS: dict[str, int] = {
    "alp_gmm": 0, "currot": 0, "currot4cost": 0, "currot4cost_detour": 0, "currot4cost_guarded": 1,
    "currot_detour": 0, "currot_guarded": 1, "default": 0, "fixed": 0, "goal_gan": 0,
    "naive_safe_currot": 3, "naive_safe_currot_detour": 0, "naive_safe_currot_exact": 0,
    "naive_safe_currot_gated": 0, "naive_safe_currot_guarded": 0, "naive_safe_currot_guarded_mean": 0, "plr": 0,
    "scg": 5, "scg_axes": 0, "scg_detour": 0, "scg_exact": 0, "scg_frontier_fit": 0, "scg_gated": 0, "scg_guarded": 0,
    "scg_guarded_mean": 0, "scg_noann": 5, "scg_nopp": 5, "scg_noppps": 5, "scg_nops": 5,
    "scg_reference": 0, "scg_slack": 0, "scg_ucb": 0, "spdl": 0, "uniform": 0,
}
#: installed packages name modules here whose import registers their curricula (``register_curriculum``)
ENTRY_POINT_GROUP = "safe_curricula.curricula"
_plugins_loaded = False


def register_curriculum(
    name: str, summary: str, revision: int = 0, former: Mapping[int, str] | None = None
) -> Callable[[Builder], Builder]:
    """Decorator: register ``build(task, seed, params) -> Curriculum`` under ``name``.

    Bump ``revision`` whenever the method's default behaviour changes, so that its new runs do not
    share a config hash (and a run directory) with runs of the old behaviour; ``former`` maps the
    earlier revisions to the presets that reproduce them (a refused old run names its preset).
    """

    def decorator(build: Builder) -> Builder:
        if name in _REGISTRY:
            raise RuntimeError(f"curriculum '{name}' registered twice")
        _REGISTRY[name] = CurriculumEntry(name, summary, build, revision, dict(former or {}))
        return build

    return decorator


def curriculum_names() -> list[str]:
    _load_builtin()
    return sorted(_REGISTRY)


def curriculum_entries() -> list[CurriculumEntry]:
    _load_builtin()
    return [_REGISTRY[n] for n in sorted(_REGISTRY)]


def curriculum_revision(name: str) -> int:
    """The behaviour revision of curriculum ``name`` (0 for unknown names; those fail elsewhere).

    A built-in's comes from :data:`BUILTIN_REVISIONS`; only other names import the methods and plugins.
    """
    if name in BUILTIN_REVISIONS:
        return BUILTIN_REVISIONS[name]
    _load_builtin()
    entry = _REGISTRY.get(name)
    return entry.revision if entry else 0


def former_revision_preset(name: str, revision: int) -> str | None:
    """The preset that reproduces revision ``revision`` of ``name`` bit for bit, if one does."""
    _load_builtin()
    entry = _REGISTRY.get(name)
    return entry.former.get(revision) if entry else None


def make_curriculum(
    name: str, task: CurriculumTask, seed: int, params: Mapping[str, Any] | None = None
) -> Curriculum:
    _load_builtin()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown curriculum '{name}' (known: {', '.join(sorted(_REGISTRY))})")
    return _REGISTRY[name].build(task, seed, dict(params or {}))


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


