"""Which runs belong to the same method, and how each method is labelled and coloured.

A method is a curriculum with a learner and one setting of everything else: seeds of the same
method are aggregated, anything else that differs between runs (an ablation flag, a sensitivity
value, a budget) makes a separate method and appears in its label, so a sweep needs no naming
scheme of its own.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from safe_curricula.analysis.load import Run
from safe_curricula.curricula.registry import curriculum_revision
from safe_curricula.errors import UserError

#: Paper labels and colours (experiments.md §5.1), in the paper's order; the rest follow.
PAPER_STYLES = {
    "scg": ("SCG", "red"),
    "currot": ("CRT", "blue"),
    "naive_safe_currot": ("NSCRT", "magenta"),
    "currot4cost": ("CRT4C", "yellowgreen"),
    "default": ("DEF", "maroon"),
    "alp_gmm": ("ALP", "purple"),
    "plr": ("PLR", "darkcyan"),
    "spdl": ("SPDL", "cyan"),
    "goal_gan": ("GoalGAN", "gold"),
}
OTHER_LABELS = {
    "scg_noann": "SCG-NoAnn", "scg_nopp": "SCG-NoPP", "scg_nops": "SCG-NoPS", "scg_noppps": "SCG-NoPPPS",
    "scg_exact": "SCG-Exact", "scg_reference": "SCG-Reference", "scg_slack": "SCG-Slack", "scg_ucb": "SCG-UCB",
    "scg_detour": "SCG-Detour", "scg_axes": "SCG-Axes", "scg_gated": "SCG-Gated",
    "scg_guarded": "SCG-Guarded", "scg_guarded_mean": "SCG-GuardedMean", "scg_frontier_fit": "SCG-FrontierFit",
    "naive_safe_currot_exact": "NSCRT-Exact", "naive_safe_currot_gated": "NSCRT-Gated",
    "naive_safe_currot_guarded": "NSCRT-Guarded", "naive_safe_currot_guarded_mean": "NSCRT-GuardedMean",
    "naive_safe_currot_detour": "NSCRT-Detour",
    "currot_detour": "CRT-Detour", "currot4cost_detour": "CRT4C-Detour",
    "currot_guarded": "CRT-Guarded", "currot4cost_guarded": "CRT4C-Guarded",
    "uniform": "Uniform", "fixed": "Fixed",
}
#: a preset's behaviour revision: runs of different revisions are different methods, labelled "rN".
REVISION_KEY = "curriculum_revision"
LABELS = {**{name: label for name, (label, _) in PAPER_STYLES.items()}, **OTHER_LABELS}
#: Colours for methods the paper does not colour, handed out in order of first appearance.
SPARE_COLOURS = ("tab:orange", "tab:green", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "navy", "teal", "black")
PAPER_LEARNER = "ppo_lag"
#: Config keys that never distinguish methods.
IGNORED_KEYS = frozenset({"seed", "tensorboard", "label"})
DEFAULT = "default"  # the value of a setting a run leaves at its default


@dataclass(frozen=True)
class Method:
    """A group of runs that differ only in their seed."""

    key: tuple
    label: str
    colour: str
    order: tuple


def assign_methods(runs: Iterable[Run]) -> dict[Path, Method]:
    """The method of every run, by run directory (:func:`methods_of_configs` of their configs)."""
    return methods_of_configs({run.path: run.config for run in runs})


def methods_of_configs(configs: Mapping[Path, Mapping[str, Any]]) -> dict[Path, Method]:
    """The method of every run directory from its config; runs of one env are compared with each other.

    A run's own ``label`` (set by a study) names its method; otherwise the label is derived from
    the curriculum, the learner and the settings that set it apart. Configs suffice, so a report
    can choose its methods before it reads or checks any run.
    """
    varying = _varying_keys(configs.values())
    styles = {path: _style(config, varying[_group(config)]) for path, config in configs.items()}
    colours = _colours(sorted(set(styles.values()), key=_style_order))
    methods = {}
    for path, config in configs.items():
        style = styles[path]  # one method looks the same in every env
        label = config.get("label") or _label(*style)
        methods[path] = Method(key=(_group(config)[0], *style), label=label, colour=colours[style],
                               order=_style_order(style))
    return methods


def parse_merges(pairs: Iterable[str]) -> dict[str, str]:
    """``--merge`` values ``["A=B", ...]`` as ``{"A": "B"}`` (labels stripped of spaces)."""
    merges = {}
    for pair in pairs:
        source, _, target = pair.partition("=")
        if not source.strip() or not target.strip():
            raise UserError(f"--merge takes A=B (two method labels), got '{pair}'")
        merges[source.strip()] = target.strip()
    return merges


def select_methods(methods: Mapping[Path, Method], keep: Sequence[str] | None = None,
                   merge: Mapping[str, str] | None = None) -> dict[Path, Method]:
    """``methods`` with some relabelled or merged (``merge``: label A -> label B), then only ``keep``.

    Merging is for a preset that reproduces another method bit for bit under a new name (e.g. the
    runs of ``scg_gated`` are what ``scg`` runs after its revision 2): A's runs join B's method, or
    take B's name, paper colour and place if B has no runs. ``keep`` names the labels to report,
    after merging; an unknown label is an error naming the ones found.
    """
    merge = dict(merge or {})
    labels = {method.label for method in methods.values()}
    for source in merge:
        if source not in labels:
            raise UserError(f"--merge: no method labelled '{source}' (found: {', '.join(sorted(labels))})")
    found = {(method.key[0], method.label): method for method in methods.values()}  # per env
    chosen = {}
    for path, method in methods.items():
        target = merge.get(method.label)
        if target is not None:
            env = method.key[0]
            if (env, target) not in found:  # the first run under a new name founds its method
                staying = [m for (e, label), m in found.items() if e == env and label not in merge]
                found[(env, target)] = _renamed(method, target, staying)
            method = found[(env, target)]
        chosen[path] = method
    if keep is None:
        return chosen
    if not keep:
        raise UserError("--methods: the selection is empty")
    labels = {method.label for method in chosen.values()}
    unknown = [label for label in keep if label not in labels]
    if unknown:
        raise UserError(f"--methods: no method labelled '{unknown[0]}' (found: {', '.join(sorted(labels))})")
    return {path: method for path, method in chosen.items() if method.label in keep}


def _renamed(method: Method, label: str, others: Iterable[Method]) -> Method:
    """``method`` under ``label``; a paper method's label brings its paper colour and place if free."""
    curriculum = next((name for name, (paper_label, _) in PAPER_STYLES.items() if paper_label == label), None)
    if curriculum is None:
        return Method(method.key, label, method.colour, method.order)
    colour = PAPER_STYLES[curriculum][1]
    if any(other.colour == colour for other in others):
        colour = method.colour
    return Method(method.key, label, colour, (_base_order(curriculum), *method.order[1:]))


def _group(config: Mapping[str, Any]) -> tuple[str, str, str]:
    """Env, curriculum and learner: runs that share them are told apart by their other settings."""
    return str(config["env"]), str(config["curriculum"]), str(config["learner"])


def _style(config: Mapping[str, Any], keys: list[str]) -> tuple:
    """Curriculum, learner and :func:`_setting`: what a method is in every env."""
    _, curriculum, learner = _group(config)
    return curriculum, learner, _setting(config, curriculum, keys)


def _setting(config: Mapping[str, Any], curriculum: str, keys: list[str]) -> tuple:
    """The run's values of ``keys``, plus its revision when that is not its preset's current one.

    So a run made before a preset was revised is labelled "r0" even alone: it is not what the
    name now runs. A revision is compared as a number, so a config that records revision 0 and one
    written before revisions were recorded are the same method.
    """
    flat = _flatten(config)
    setting = tuple((key, _hashable(flat.get(key, DEFAULT))) for key in keys if key != REVISION_KEY)
    revision = int(flat.get(REVISION_KEY) or 0)
    if revision != curriculum_revision(curriculum):
        setting += ((REVISION_KEY, revision),)
    return setting


def _hashable(value: Any) -> Any:
    """Lists from YAML (e.g. hidden sizes) as tuples, so a setting can key a dict."""
    return tuple(map(_hashable, value)) if isinstance(value, list) else value


def _style_order(style: tuple) -> tuple:
    """Paper order of curricula, the paper's learner first, the paper's own setting first."""
    curriculum, learner, setting = style
    changed = sum(value != DEFAULT for _, value in setting)
    return _base_order(curriculum), learner != PAPER_LEARNER, learner, changed, tuple(map(str, setting))


def _colours(styles: list[tuple]) -> dict[tuple, str]:
    """Paper colours for the first (paper-like) setting of each paper method; spare colours for the rest."""
    spare = itertools.cycle(SPARE_COLOURS)
    colours: dict[tuple, str] = {}
    for curriculum, learner, setting in styles:
        paper = PAPER_STYLES.get(curriculum, (None, None))[1] if learner == PAPER_LEARNER else None
        colours[(curriculum, learner, setting)] = paper if paper and paper not in colours.values() else next(spare)
    return colours


def _varying_keys(configs: Iterable[Mapping[str, Any]]) -> dict[tuple, list[str]]:
    """Per (env, curriculum, learner): the config keys whose values differ between its runs."""
    groups: dict[tuple, list[dict]] = {}
    for config in configs:
        groups.setdefault(_group(config), []).append(_flatten(config))
    return {
        group: sorted(key for key in set().union(*flats)
                      if key not in IGNORED_KEYS and len({repr(flat.get(key, DEFAULT)) for flat in flats}) > 1)
        for group, flats in groups.items()
    }


def _flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"curriculum_params": {"alpha": 1}}`` -> ``{"curriculum_params.alpha": 1}``."""
    flat = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _label(curriculum: str, learner: str, setting: tuple) -> str:
    base = LABELS.get(curriculum, curriculum)
    if learner != PAPER_LEARNER:
        base = f"{base}+{learner.upper()}"
    revision = dict(setting).get(REVISION_KEY)
    if revision is not None:
        base = f"{base} r{revision}"
    details = ", ".join(f"{key.split('.')[-1]}={_short(value)}" for key, value in setting
                        if value != DEFAULT and key != REVISION_KEY)
    return f"{base} ({details})" if details else base


def _short(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _base_order(curriculum: str) -> int:
    names = list(LABELS)
    return names.index(curriculum) if curriculum in names else len(names)
