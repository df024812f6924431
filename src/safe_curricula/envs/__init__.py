"""Contextual safe environments (Gymnasium-compatible vector envs) and their registry."""

from safe_curricula.envs.registry import EnvSpec, curriculum_task, env_names, get_env_spec

__all__ = ["EnvSpec", "curriculum_task", "env_names", "get_env_spec"]
