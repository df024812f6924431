"""Environment registry: name -> vector-env factory plus the task's context description.

The task description (:class:`~safe_curricula.task.CurriculumTask`) carries the context
space, the target distribution and the initial curriculum distribution, so curricula receive them
from here and never import an environment.

Besides the built-in envs, :func:`get_env_spec` finds a user's env by

* an entry point of the group ``safe_curricula.envs`` in an installed package's metadata
  (``[project.entry-points."safe_curricula.envs"] my_env = "my_pkg.envs:make_spec"``), or
* a ``module:attribute`` string (``--env my_envs:make_spec``; the current directory is searched first,
  as ``python -m`` does),

whose target is an :class:`EnvSpec` or a function returning one (usually built by
:meth:`EnvSpec.from_env`). Registering the Gymnasium ids (:func:`register_gym_envs`) uses string entry
points only, so it imports neither MuJoCo nor an env module.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, Callable

import numpy as np

from safe_curricula.errors import ConfigError
from safe_curricula.task import CurriculumTask

VectorEnvFactory = Callable[..., "object"]
ENTRY_POINT_GROUP = "safe_curricula.envs"
MAZE_GYM_ID = "safe_curricula/SafetyMaze-v0"
#: the maze family of higher-dimensional contexts; ``gymnasium.make(id, context_dim=d)`` picks d
MAZE_FAMILY_GYM_ID = "safe_curricula/SafetyMazeHighDim-v0"
MAZE_FAMILY_GYM_DIM = 17


def accept_all(contexts: np.ndarray) -> np.ndarray:
    """The feasibility test of a task without infeasible contexts."""
    return np.ones(len(np.atleast_2d(contexts)), dtype=bool)


@dataclass(frozen=True)
class EnvSpec:
    """A registered contextual task.

    ``make_vector(num_envs, seed, **env_kwargs)`` builds its vector env. ``feasible(contexts)``
    is the eval/default sampler's feasibility test (goal reachable by the agent). ``preset`` names
    the env preset (``experiment/presets/<preset>.yaml``) its runs start from; empty means its own
    name (the members of an env family share one). ``same_as`` names the env this one is step for
    step under another name (``highdim_d3`` is the maze): a run of it counts as that env's run of
    equal settings (:func:`env_identity`); empty means none.
    """

    name: str
    summary: str
    task: CurriculumTask
    make_vector: VectorEnvFactory
    feasible: Callable[[np.ndarray], np.ndarray]
    #: fixed seed of the published set of evaluation target contexts (same for every run).
    eval_context_seed: int = 20250101
    num_eval_contexts: int = 20
    preset: str = ""
    same_as: str = ""

    @classmethod
    def from_env(
        cls, name: str, make_env: Callable[..., Any], task: CurriculumTask, summary: str = "",
        feasible: Callable[[np.ndarray], np.ndarray] = accept_all, observe_context: bool = False,
    ) -> "EnvSpec":
        """The spec of a user's single Gymnasium env, ready for train, evaluation, grid and report.

        ``make_env(**env_params)`` builds one env taking ``reset(options={"context": c})`` and
        reporting ``info["cost"]`` and ``info["success"]`` (see :mod:`safe_curricula.envs.contract`).
        ``observe_context`` appends the context to the env's observation (leave it off if the env
        observes its context itself). One env is built here to read the observation size into
        ``task.obs_dim``.
        """
        from safe_curricula.envs.gym_adapter import GymVectorEnv, observation_size

        obs_dim = observation_size(make_env, task, observe_context)
        if task.obs_dim not in (None, obs_dim):
            raise ConfigError(f"env '{name}': task.obs_dim is {task.obs_dim} but the env observes {obs_dim} values")
        task = replace(task, obs_dim=obs_dim)
        make_vector = partial(GymVectorEnv, make_env, task, observe_context=observe_context)
        return cls(name=name, summary=summary, task=task, make_vector=make_vector, feasible=feasible)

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
_USER_ENVS: dict[str, EnvSpec] = {}  # loaded by entry point or module:attribute, keyed by that name
#: env families: name prefix -> the spec of member ``<prefix><k>`` for an integer k
_FAMILIES: dict[str, Callable[[int], EnvSpec]] = {}


def register_env(spec: EnvSpec) -> None:
    """Make ``spec`` known under ``spec.name`` in this process (e.g. an env defined in a script)."""
    if spec.name in _ENVS:
        raise RuntimeError(f"environment '{spec.name}' registered twice")
    _ENVS[spec.name] = spec


def register_env_family(prefix: str, member: Callable[[int], EnvSpec]) -> None:
    """Make every ``<prefix><k>`` (k an integer) an env: ``member(k)`` builds its spec on first use.

    A family's presets are registered by name (so ``list`` shows them); other members exist once
    asked for, e.g. ``--env highdim_d7``. ``member`` raises a ConfigError for a k it does not take.
    """
    if prefix in _FAMILIES:
        raise RuntimeError(f"environment family '{prefix}' registered twice")
    _FAMILIES[prefix] = member


def _family_member(name: str) -> EnvSpec | None:
    """The spec of family member ``name`` (registered now), or None if no family has that name."""
    for prefix, member in _FAMILIES.items():
        suffix = name[len(prefix):]
        if name.startswith(prefix) and suffix.isdigit() and str(int(suffix)) == suffix:
            spec = member(int(suffix))
            register_env(spec)
            return spec
    return None


def env_names() -> list[str]:
    """Built-in and registered envs, and the envs installed packages declare by entry point."""
    _load_builtin()
    return sorted(set(_ENVS) | {point.name for point in _entry_points()})


def get_env_spec(name: str) -> EnvSpec:
    """The spec of env ``name``: built-in, registered in this process, an entry point or ``module:factory``."""
    _load_builtin()
    if name in _ENVS:
        return _ENVS[name]
    member = _family_member(name)
    if member is not None:
        return member
    if name not in _USER_ENVS:
        _USER_ENVS[name] = _load_user_env(name)
    return _USER_ENVS[name]


def env_identity(name: str) -> str:
    """What a run of env ``name`` is, for run identity: the env it runs step for step under another
    name (:attr:`EnvSpec.same_as`), else ``name``. Built-in, registered and family specs are read, so
    a user's env module is not imported for it."""
    _load_builtin()
    spec = _ENVS.get(name) or _family_member(name)
    return spec.same_as if spec is not None and spec.same_as else name


def curriculum_task(name: str) -> CurriculumTask:
    """The context description of env ``name`` (what curricula are built from)."""
    return get_env_spec(name).task


def env_slug(name: str) -> str:
    """``name`` as a file-name part: a ``module:attribute`` env becomes ``module_attribute``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def builtin_gym_ids() -> dict[str, tuple[str, dict[str, Any]]]:
    """Gymnasium id -> (entry point ``module:Class``, kwargs) of every built-in env."""
    from safe_curricula.envs.car.layouts import LAYOUTS, gym_id

    maze = "safe_curricula.envs.maze:SafetyMazeEnv"
    ids: dict[str, tuple[str, dict[str, Any]]] = {
        MAZE_GYM_ID: (maze, {}), MAZE_FAMILY_GYM_ID: (maze, {"context_dim": MAZE_FAMILY_GYM_DIM}),
    }
    for layout in LAYOUTS:
        ids[gym_id(layout)] = ("safe_curricula.envs.car.tasks:CarEnv", {"task": layout})
    return ids


def register_gym_envs() -> None:
    """Register every built-in env id with Gymnasium (string entry points: nothing is imported)."""
    import gymnasium as gym

    for env_id, (entry_point, kwargs) in builtin_gym_ids().items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=kwargs)


def _load_user_env(name: str) -> EnvSpec:
    """The spec behind an entry point or ``module:attribute`` ``name``; one ConfigError if there is none."""
    if ":" in name:
        target, where = _import_attribute(name), f"'{name}'"
    else:
        points = [point for point in _entry_points() if point.name == name]
        if not points:
            known = ", ".join(env_names())
            raise ConfigError(f"unknown env '{name}' (known: {known}; or a '{ENTRY_POINT_GROUP}' entry point, "
                              "or module:factory)")
        if len(points) > 1:
            raise ConfigError(f"env '{name}' is declared by more than one installed package ({ENTRY_POINT_GROUP})")
        [point] = points
        where = f"entry point '{name} = {point.value}'"
        target = _guarded(where, point.load)
    spec = _guarded(where, target) if callable(target) else target
    if not isinstance(spec, EnvSpec):
        raise ConfigError(f"env {where} gave a {type(spec).__name__}, not an EnvSpec (build one with EnvSpec.from_env)")
    if ":" not in name and spec.name != name:
        raise ConfigError(f"env {where} returned the env '{spec.name}'; name the entry point '{spec.name}'")
    return spec


def _entry_points() -> list[Any]:
    """The ``safe_curricula.envs`` entry points of the installed packages (imported here: the metadata
    machinery costs a third of the package's import time)."""
    from importlib.metadata import entry_points

    return list(entry_points(group=ENTRY_POINT_GROUP))


def _import_attribute(name: str) -> Any:
    module_name, _, attribute = name.partition(":")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ConfigError(f"env '{name}': cannot import module '{module_name}' ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - the user's module failed: say where, in one line
        raise ConfigError(f"env '{name}': importing '{module_name}' failed: {type(exc).__name__}: {exc}") from None
    if not hasattr(module, attribute):
        raise ConfigError(f"env '{name}': module '{module_name}' has no attribute '{attribute}'")
    return getattr(module, attribute)


def _guarded(where: str, call: Callable[[], Any]) -> Any:
    """``call()``; an exception of the user's code becomes one ConfigError naming ``where``."""
    try:
        return call()
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's factory failed: say where, in one line
        raise ConfigError(f"env {where} failed: {type(exc).__name__}: {exc}") from None


def _load_builtin() -> None:
    from safe_curricula.envs import maze  # noqa: F401
    from safe_curricula.envs.car import tasks  # noqa: F401
