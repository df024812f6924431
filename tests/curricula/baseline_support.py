"""Shared helpers for the baseline-curriculum tests (SPDL, PLR, ALP-GMM, GoalGAN)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from safe_curricula.curricula.base import Curriculum, EpisodeResult
from safe_curricula.envs.registry import curriculum_task

#: Safety-Goal's context description, for presets keyed on a Car task.
GOAL_TASK = curriculum_task("goal")


def episode(context: np.ndarray, **fields: Any) -> EpisodeResult:
    """An :class:`EpisodeResult` with neutral defaults for every field a test does not care about."""
    success = bool(fields.pop("success", False))
    defaults: dict[str, Any] = {
        "success": success,
        "teacher_return": float(success),
        "teacher_cost": 0.0,
        "learner_return": 0.0,
        "learner_discounted_return": 0.0,
        "learner_cost": 0.0,
        "learner_discounted_cost": 0.0,
        "length": 1,
        "truncated": False,
    }
    return EpisodeResult(context=np.asarray(context, dtype=np.float64), **{**defaults, **fields})


def assert_same_state(a: Any, b: Any, path: str = "state") -> None:
    """Deep equality of two ``state_dict`` trees (arrays compared exactly)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys differ"
        for key in a:
            assert_same_state(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_state(x, y, f"{path}[{i}]")
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=path)
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


def run_episodes(
    curriculum: Curriculum, outcome: Callable[[np.ndarray], EpisodeResult], num_episodes: int, batch: int = 4
) -> list[np.ndarray]:
    """Drive ``curriculum`` like a vector env: sample ``batch`` contexts, observe them in order."""
    samples = []
    while num_episodes > 0:
        contexts = curriculum.sample(min(batch, num_episodes))
        samples.append(contexts)
        for context in contexts:
            curriculum.observe(outcome(context))
        num_episodes -= len(contexts)
    return samples


def assert_resume_matches(
    make: Callable[[int], Curriculum],
    outcome: Callable[[np.ndarray, np.random.Generator], EpisodeResult],
    before: int,
    after: int,
    batch: int = 4,
) -> None:
    """A fresh curriculum (other seed) loaded from a mid-run snapshot continues exactly like the original.

    The snapshot is taken before the original continues, so state that aliases live buffers shows up
    as a mismatch too. Also checks that the scalar diagnostics keep the columns they start with.
    """
    original = make(0)
    fresh_columns = scalar_diagnostics(original)
    setup_rng = np.random.default_rng(123)
    run_episodes(original, lambda c: outcome(c, setup_rng), before, batch)
    snapshot = original.state_dict()
    rng_a = np.random.default_rng(7)
    tail_a = run_episodes(original, lambda c: outcome(c, rng_a), after, batch)
    resumed = make(99)
    resumed.load_state_dict(snapshot)
    assert_same_state(resumed.state_dict(), snapshot)
    rng_b = np.random.default_rng(7)
    tail_b = run_episodes(resumed, lambda c: outcome(c, rng_b), after, batch)
    for x, y in zip(tail_a, tail_b):
        np.testing.assert_array_equal(x, y)
    assert_same_state(original.state_dict(), resumed.state_dict())
    assert scalar_diagnostics(original) == fresh_columns  # the metrics CSV needs fixed columns


def scalar_diagnostics(curriculum: Curriculum) -> set[str]:
    """Names of the scalar diagnostics (the experiment loop writes them as CSV columns)."""
    return {k for k, v in curriculum.diagnostics().items() if not isinstance(v, np.ndarray)}
