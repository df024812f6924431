"""Helpers shared by the baseline curricula (SPDL, PLR, ALP-GMM, GoalGAN).

* :func:`build_config` turns a per-environment preset (or box-scaled defaults for a user's task) plus
  user overrides into a validated config.
* :class:`PendingContexts` remembers what a curriculum handed out so that a finished episode (which
  only carries its context) can be matched back to it, e.g. PLR's buffer slot or GoalGAN's goal.
"""

from __future__ import annotations

from typing import Any, Mapping, TypeVar

import numpy as np

from safe_curricula.config_util import build_dataclass
from safe_curricula.curricula.base import CurriculumTask
from safe_curricula.curricula.task_defaults import task_defaults

T = TypeVar("T")

#: Task names of the paper's environments (and the two extra variants) that presets are keyed on.
TASK_NAMES = ("maze", "goal", "goal_noconflict", "passage", "push")


def build_config(cls: type[T], presets: Mapping[str, Mapping[str, Any]], task: CurriculumTask, params: Mapping[str, Any]) -> T:
    """``cls`` from the preset of ``task`` overridden by ``params`` (errors name the bad key).

    A family member (``task.settings_from``) takes the preset of the built-in task it generalises,
    its ``eps`` scaled by the source's ``eps_scale``. A task without a preset (a user's env) gets
    defaults scaled to its context box instead
    (:func:`~safe_curricula.curricula.task_defaults.task_defaults`).
    """
    return build_dataclass(cls, {**task_preset(presets, task, cls), **params}, prefix="curriculum.")


def task_preset(presets: Mapping[str, Mapping[str, Any]], task: CurriculumTask, cls: type) -> dict[str, Any]:
    """The preset ``task`` starts from (see :func:`build_config`)."""
    if task.name in presets:
        return dict(presets[task.name])
    source = task.settings_from
    if source is None or source.name not in presets:
        return task_defaults(cls, task)
    preset = dict(presets[source.name])
    if "eps" in preset:
        preset["eps"] = preset["eps"] * source.eps_scale
    return preset


class PendingContexts:
    """Contexts handed out and not yet observed, each with an integer tag (FIFO per context).

    Matching uses a small tolerance instead of exact bytes so that a context that went through a
    float32 round trip in the experiment loop still finds its entry.
    """

    def __init__(self, dim: int) -> None:
        self.contexts = np.zeros((0, dim))
        self.tags = np.zeros(0, dtype=np.int64)

    def add(self, contexts: np.ndarray, tags: np.ndarray) -> None:
        self.contexts = np.concatenate([self.contexts, np.atleast_2d(contexts)])
        self.tags = np.concatenate([self.tags, np.asarray(tags, dtype=np.int64).reshape(-1)])

    def pop(self, context: np.ndarray) -> int | None:
        """Remove and return the tag of the oldest entry equal to ``context``, or None."""
        if len(self.tags) == 0:
            return None
        scale = np.maximum(np.abs(self.contexts), 1.0)
        hits = np.flatnonzero(np.all(np.abs(self.contexts - context) <= 1e-5 * scale, axis=1))
        if len(hits) == 0:
            return None
        index = hits[0]
        tag = int(self.tags[index])
        self.contexts = np.delete(self.contexts, index, axis=0)
        self.tags = np.delete(self.tags, index)
        return tag

    def __len__(self) -> int:
        return len(self.tags)

    def state_dict(self) -> dict[str, Any]:
        return {"contexts": self.contexts.copy(), "tags": self.tags.copy()}

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.contexts = np.array(state["contexts"], dtype=np.float64).reshape(-1, self.contexts.shape[1])
        self.tags = np.array(state["tags"], dtype=np.int64).reshape(-1)
