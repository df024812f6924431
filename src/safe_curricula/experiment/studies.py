"""Experiment presets ("studies"): named grids of runs, e.g. the paper's main comparison per env.

A study YAML names an env, seeds, optional ``overrides`` for every run, and its runs either as
``curricula: [a, b]`` or as ``runs: [{curriculum: .., learner: .., label: .., curriculum_params: ..}]``.
A ``runs`` entry may carry its own ``seeds`` (a subset of the study's, e.g. only the seeds where a
method needs checking); ``--seeds`` on the command line still selects among them, and ``--curricula``
selects among its curricula (e.g. to run the cheap baselines of a long study first).
It resolves to one validated :class:`RunConfig` per (run entry, seed). Built-in studies live in
``experiment/studies/``; a path to a YAML file works the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from safe_curricula.errors import ConfigError
from safe_curricula.experiment.config import RunConfig, _merge, load_yaml, resolve_config

STUDY_KEYS = {"description", "env", "seeds", "overrides", "curricula", "runs"}


@dataclass(frozen=True)
class Study:
    name: str
    description: str
    runs: tuple[RunConfig, ...]


def study_names() -> list[str]:
    folder = resources.files(__package__).joinpath("studies")
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def study_description(name: str) -> str:
    return str(_read_study(name)[1].get("description", ""))


def load_study(name_or_path: str, overrides: Mapping[str, Any] | None = None, seeds: list[int] | None = None,
               curricula: list[str] | None = None) -> Study:
    """Resolve a study into run configs; ``overrides`` apply to every run, ``seeds`` replace its seeds,
    ``curricula`` keeps only the runs of those curricula (each must be in the study)."""
    name, spec = _read_study(name_or_path)
    unknown = set(spec) - STUDY_KEYS
    if unknown:
        raise ConfigError(f"study '{name}': unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(STUDY_KEYS))})")
    entries = _select_curricula(name, _entries(name, spec), curricula)
    seeds = seeds if seeds is not None else spec.get("seeds", [1])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) for s in seeds):
        raise ConfigError(f"study '{name}': 'seeds' must be a non-empty list of integers")
    shared = _merge({"env": spec.get("env", "maze")}, spec.get("overrides") or {})
    entry_seeds = [_entry_seeds(name, entry.pop("seeds", None), seeds) for entry in entries]
    # seed-major order: a grid stopped part-way leaves every method with the same finished seeds
    runs = [resolve_config(_merge(shared, entry), _merge(dict(overrides or {}), {"seed": seed}))
            for seed in seeds for entry, own in zip(entries, entry_seeds) if seed in own]
    names = [run.run_name() for run in runs]
    duplicates = {n for n in names if names.count(n) > 1}
    if duplicates:
        raise ConfigError(f"study '{name}' lists the same run twice: {sorted(duplicates)[0]}")
    return Study(name, str(spec.get("description", "")), tuple(runs))


def _select_curricula(name: str, entries: list[dict[str, Any]], curricula: list[str] | None) -> list[dict[str, Any]]:
    """The entries of the named curricula, in the study's order; a name the study lacks is an error."""
    if curricula is None:
        return entries
    present = [str(entry.get("curriculum")) for entry in entries]
    missing = [c for c in curricula if c not in present]
    if missing:
        raise ConfigError(f"study '{name}' has no run of curriculum '{missing[0]}' (its curricula: {', '.join(dict.fromkeys(present))})")
    return [entry for entry in entries if entry.get("curriculum") in curricula]


def _entry_seeds(name: str, own: Any, seeds: list[int]) -> list[int]:
    """A run entry's own seeds (default: all of the study's)."""
    if own is None:
        return seeds
    if not isinstance(own, list) or not all(isinstance(s, int) for s in own):
        raise ConfigError(f"study '{name}': a run's 'seeds' must be a list of integers")
    return own


def _read_study(name_or_path: str) -> tuple[str, dict[str, Any]]:
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        return path.stem, load_yaml(path, "study file")
    builtin = resources.files(__package__).joinpath("studies").joinpath(f"{name_or_path}.yaml")
    if not builtin.is_file():
        raise ConfigError(f"unknown study '{name_or_path}' (known: {', '.join(study_names())}; or pass a .yaml file)")
    return name_or_path, load_yaml(Path(str(builtin)), f"study '{name_or_path}'")


def _entries(name: str, spec: dict[str, Any]) -> list[dict[str, Any]]:
    curricula = spec.get("curricula") or []
    runs = spec.get("runs") or []
    if not isinstance(curricula, list) or not isinstance(runs, list):
        raise ConfigError(f"study '{name}': 'curricula' and 'runs' must be lists")
    entries = [{"curriculum": c} for c in curricula] + [dict(r) for r in runs if isinstance(r, Mapping)]
    if len(entries) != len(curricula) + len(runs):
        raise ConfigError(f"study '{name}': every item of 'runs' must be a mapping")
    if not entries:
        raise ConfigError(f"study '{name}' has no runs: give 'curricula' or 'runs'")
    return entries
