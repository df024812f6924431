"""The experiment loop as one call: ``safe_curricula.train(env, curriculum, ...)``."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def train(env: str, curriculum: str = "scg", *, out: str | Path = "runs", resume: bool = False, progress: bool = True,
          **fields: Any) -> tuple[Path, dict[str, Any]]:
    """Train one run, exactly as ``safe-curricula train`` does; returns its directory and summary.

    ``env`` is a built-in or registered env name (:func:`~safe_curricula.envs.registry.register_env`),
    an entry-point name or ``module:factory``. ``fields`` are run-config fields (``seed``,
    ``total_steps``, ``num_envs``, ``learner_params={...}``, ``curriculum_params={...}``, ...) on
    top of the env's preset. The run lives in ``out/<run name>``; with ``resume`` an interrupted
    run continues from its checkpoint and a finished one is read back.
    """
    from safe_curricula.experiment.config import resolve_config
    from safe_curricula.experiment.train import train as train_run

    cfg = resolve_config(overrides={"env": env, "curriculum": curriculum, **fields})
    return train_run(cfg, Path(out), resume=resume, progress=progress)
