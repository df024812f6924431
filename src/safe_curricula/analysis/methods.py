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
from typing import Any, Iterable

from safe_curricula.analysis.load import Run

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
    "uniform": "Uniform", "fixed": "Fixed",
}
LABELS = {**{name: label for name, (label, _) in PAPER_STYLES.items()}, **OTHER_LABELS}
#: Colours for methods the paper does not colour, handed out in order of first appearance.
SPARE_COLOURS = ("tab:orange", "tab:green", "tab:brown", "tab:pink", "tab:gray", "tab:olive", "navy", "teal", "black")
PAPER_LEARNER = "ppo_lag"
#: Config keys that never distinguish methods.
IGNORED_KEYS = frozenset({"seed", "tensorboard"})


@dataclass(frozen=True)
class Method:
    """A group of runs that differ only in their seed."""

    key: tuple
    label: str
    colour: str
    order: tuple


def assign_methods(runs: Iterable[Run]) -> dict[Path, Method]:
    """The method of every run, by run directory; runs of one env are compared with each other."""
    runs = sorted(runs, key=lambda r: (_base_order(r.curriculum), r.name))
    varying = _varying_keys(runs)
    spare = itertools.cycle(SPARE_COLOURS)
    colours: dict[tuple, str] = {}
    methods = {}
    for run in runs:
        flat = _flatten(run.config)
        setting = tuple((key, flat.get(key, "default")) for key in varying[_group(run)])
        style = (run.curriculum, run.learner, setting)  # the same method looks the same in every env
        if style not in colours:
            colours[style] = _paper_colour(run, colours.values()) or next(spare)
        order = (_base_order(run.curriculum), run.learner != PAPER_LEARNER, run.learner, tuple(map(str, setting)))
        methods[run.path] = Method(key=(run.env, *style), label=_label(run, setting), colour=colours[style], order=order)
    return methods


def _group(run: Run) -> tuple[str, str, str]:
    return run.env, run.curriculum, run.learner


def _varying_keys(runs: list[Run]) -> dict[tuple, list[str]]:
    """Per (env, curriculum, learner): the config keys whose values differ between its runs."""
    configs: dict[tuple, list[dict]] = {}
    for run in runs:
        configs.setdefault(_group(run), []).append(_flatten(run.config))
    return {
        group: sorted(key for key in set().union(*flats)
                      if key not in IGNORED_KEYS and len({repr(flat.get(key, "default")) for flat in flats}) > 1)
        for group, flats in configs.items()
    }


def _flatten(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"curriculum_params": {"alpha": 1}}`` -> ``{"curriculum_params.alpha": 1}``."""
    flat = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{name}."))
        else:
            flat[name] = value
    return flat


def _label(run: Run, setting: tuple) -> str:
    base = LABELS.get(run.curriculum, run.curriculum)
    if run.learner != PAPER_LEARNER:
        base = f"{base}+{run.learner.upper()}"
    details = ", ".join(f"{key.split('.')[-1]}={_short(value)}" for key, value in setting)
    return f"{base} ({details})" if details else base


def _short(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _paper_colour(run: Run, taken: Iterable[str]) -> str | None:
    """The paper's colour for the first setting of a paper method with the paper's learner."""
    if run.learner != PAPER_LEARNER or run.curriculum not in PAPER_STYLES:
        return None
    colour = PAPER_STYLES[run.curriculum][1]
    return None if colour in taken else colour


def _base_order(curriculum: str) -> int:
    names = list(LABELS)
    return names.index(curriculum) if curriculum in names else len(names)
