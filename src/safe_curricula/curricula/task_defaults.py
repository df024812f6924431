"""Curriculum hyper-parameters for a user's task, derived from its context box.

The built-in envs keep the paper's per-env tables (``CURROT_DEFAULTS``, ``SCG_DEFAULTS`` and the
baselines' ``PRESETS``). A task those tables do not name gets the values below instead, each derived
from the paper's per-env values (spec curricula.md §2.11) so that it scales with the context box
``C = [lb, ub]`` of dimension ``d``:

* ``eps`` (step budget: particles move at most ``sqrt(2 eps)`` RMS per update) =
  ``sum((ub - lb)^2) / 128``, i.e. an RMS step of 1/8 of the box's diagonal. The paper's three
  envs allow 0.061 (Maze), 0.234 (Goal) and 0.124 (Push) of the diagonal; their geometric mean is
  0.121 ≈ 1/8, and Safety-Push (the main benchmark) gets exactly its eps 0.25 back.
* the noise floors follow: the sampling jitter is 1e-3 of the box width, the resampling noise has
  standard deviations from ``min_std = 0.005 eps`` up to a quarter of the box width (these are
  computed from the box and eps by every particle curriculum, built-in env or not).
* ``num_particles`` = 100 per three context dimensions, at least 100 (the Car tasks' 100 particles
  in 3-D); ``episodes_per_update`` B = ``num_particles / 5`` (Safety-Maze 40 of 200 and Safety-Goal
  20 of 100); SPDL uses the same B, as it does in every env of the paper.
* ``delta_c`` = 1.0: at most one unsafe step of unit cost per context (the Car tasks' threshold);
  scale it with your env's cost of one unsafe step (``curriculum.delta_c=...``).
* ``alpha`` = 0.75: SCG with annealing (the constructor default of the reference and the value of
  Safety-Push and Safety-Passage).

PLR, ALP-GMM and GoalGAN use the same values in every env of the paper (their noise and archive
distances are already relative to the box), so a user task gets their class defaults; SPDL's
absolute std lower bound of the Car tasks is left off (as for Safety-Maze).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from safe_curricula.curricula.base import CurriculumTask

#: particles move at most an RMS of 1/STEP_FRACTION of the box diagonal per update
STEP_FRACTION = 8
PARTICLES_PER_THREE_DIMS = 100
BATCH_SHARE = 5  # episodes per update = particles / BATCH_SHARE
COST_THRESHOLD = 1.0
ANNEALING_TARGET = 0.75


def scaled_defaults(task: CurriculumTask) -> dict[str, Any]:
    """Every box-derived hyper-parameter of this module for ``task`` (see the module docstring)."""
    width = task.space.bounds.high_array - task.space.bounds.low_array
    particles = PARTICLES_PER_THREE_DIMS * max(1, math.ceil(task.space.dim / 3))
    return {
        "eps": float((width**2).sum()) / (2 * STEP_FRACTION**2),
        "num_particles": particles,
        "episodes_per_update": particles // BATCH_SHARE,
        "delta_c": COST_THRESHOLD,
        "alpha": ANNEALING_TARGET,
    }


def task_defaults(config_cls: type, task: CurriculumTask) -> dict[str, Any]:
    """The scaled defaults for the fields ``config_cls`` has (a method takes only what it knows)."""
    fields = {field.name for field in dataclasses.fields(config_cls)}
    return {key: value for key, value in scaled_defaults(task).items() if key in fields}
