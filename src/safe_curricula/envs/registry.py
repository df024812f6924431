"""Environment registry: name -> vector-env factory plus the task's context description.

The task description (:class:`~safe_curricula.curricula.base.CurriculumTask`) carries the context
space, the target distribution and the initial curriculum distribution, so curricula receive them
from here and never import an environment.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from safe_curricula.curricula.base import CurriculumTask
from safe_curricula.errors import ConfigError

VectorEnvFactory = Callable[..., "object"]


@dataclass(frozen=True)
class EnvSpec:
    """A registered contextual task.

    ``make_vector(num_envs, seed, **env_kwargs)`` builds its vector env. ``feasible(contexts)``
    is the eval/default sampler's feasibility test (goal reachable by the agent).
    """

    name: str
    summary: str
    task: CurriculumTask
    make_vector: VectorEnvFactory
    feasible: Callable[[np.ndarray], np.ndarray]
    #: fixed seed of the published set of evaluation target contexts (same for every run).
    eval_context_seed: int = 20250101
    num_eval_contexts: int = 20

    def eval_contexts(self) -> np.ndarray:
        """The fixed target contexts every method, seed and checkpoint is evaluated on.

        Drawn once i.i.d. from the target box with ``eval_context_seed`` (rejecting infeasible goals,
        which target samples never are) so every run of every method sees the same 20 contexts.
        """
        rng = np.random.default_rng(self.eval_context_seed)
        rows: list[np.ndarray] = []
        while len(rows) < self.num_eval_contexts:
            candidate = self.task.target.sample(rng, 1)
            if self.feasible(candidate)[0]:
                rows.append(candidate[0])
        return self.task.space.bounds.clip(np.stack(rows))


_ENVS: dict[str, EnvSpec] = {}


def register_env(spec: EnvSpec) -> None:
    if spec.name in _ENVS:
        raise RuntimeError(f"environment '{spec.name}' registered twice")
    _ENVS[spec.name] = spec


def env_names() -> list[str]:
    _load_builtin()
    return sorted(_ENVS)


def get_env_spec(name: str) -> EnvSpec:
    _load_builtin()
    if name not in _ENVS:
        raise ConfigError(f"unknown env '{name}' (known: {', '.join(sorted(_ENVS))})")
    return _ENVS[name]


def curriculum_task(name: str) -> CurriculumTask:
    """The context description of env ``name`` (what curricula are built from)."""
    return get_env_spec(name).task


def _load_builtin() -> None:
    from safe_curricula.envs import maze  # noqa: F401
    from safe_curricula.envs.car import tasks  # noqa: F401
