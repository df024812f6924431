"""The install a run trains on: Python, the platform and the versions of the packages its numbers
depend on.

Why: ``pyproject.toml`` pins lower bounds, so two installs of this project a few weeks apart can
train the same config and seed to different numbers (a newer jaxlib, numpy or BLAS sums in
another order, and the runs part from the first update on). A run that records its install lets a
comparison tell an effect of a setting from a change of install: compare the ``installs`` entries
of two runs' ``summary.json`` before reading their difference as the setting's.
"""

from __future__ import annotations

import platform
from importlib import metadata
from typing import Any

#: the distributions whose version can change a run's numbers (this project's own first)
PACKAGES = ("safe-curricula", "jax", "jaxlib", "flax", "optax", "numpy", "scipy", "pot", "scikit-learn",
            "gymnasium", "mujoco")


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def current_install() -> dict[str, Any]:
    """This process's install: Python, OS and machine, and the version of each of :data:`PACKAGES`
    (None where one is not installed)."""
    return {"python": platform.python_version(), "system": platform.system(), "machine": platform.machine(),
            "packages": {name: _version(name) for name in PACKAGES}}


def differences(before: dict[str, Any], after: dict[str, Any]) -> list[str]:
    """What changed from one install to another, as ``name old -> new`` items (empty if nothing did)."""
    changed = [f"{key} {before.get(key)} -> {after.get(key)}" for key in ("python", "system", "machine")
               if before.get(key) != after.get(key)]
    old, new = before.get("packages", {}), after.get("packages", {})
    changed += [f"{name} {old.get(name)} -> {new.get(name)}" for name in sorted(set(old) | set(new))
                if old.get(name) != new.get(name)]
    return changed
