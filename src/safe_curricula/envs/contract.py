"""What the package needs from a user's Gymnasium env, checked where it is used, one line per problem.

A contextual env takes its context at reset, ``env.reset(options={"context": c})``, and reports in
every step's ``info`` a per-step ``"cost"`` and a ``"success"`` flag. ``"teacher_reward"`` and
``"teacher_cost"`` are optional and default to the success indicator and the cost, as in every task
of the paper (spec curricula.md §1.3). The checks here serve both :mod:`safe_curricula.wrappers`
and the env adapter the experiment loop uses (:mod:`safe_curricula.envs.gym_adapter`).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from safe_curricula.contexts import ContextSpace
from safe_curricula.errors import EnvContractError

REQUIRED_INFO = ("cost", "success")
SIGNALS = ("cost", "success", "teacher_reward", "teacher_cost")
#: the key Gymnasium vector envs read themselves; looking at it says nothing about the context
VECTOR_KEY = "reset_mask"


class WatchedOptions(dict):
    """Reset options that record whether the env looked at them at all.

    An env that never reads, tests or copies its reset options cannot be using the context, which
    is the one way to tell a context-less env from a contextual one without false alarms.
    """

    looked = False

    def _look(self, key: Any = None) -> None:
        if key != VECTOR_KEY:
            self.looked = True

    def __getitem__(self, key: Any) -> Any:
        self._look(key)
        return super().__getitem__(key)

    def __contains__(self, key: Any) -> bool:
        self._look(key)
        return super().__contains__(key)

    def get(self, key: Any, default: Any = None) -> Any:
        self._look(key)
        return super().get(key, default)

    def pop(self, key: Any, *default: Any) -> Any:
        self._look(key)
        return super().pop(key, *default)

    def setdefault(self, key: Any, default: Any = None) -> Any:
        self._look(key)
        return super().setdefault(key, default)

    def __iter__(self):
        self._look()
        return super().__iter__()

    def __len__(self) -> int:
        self._look()
        return super().__len__()

    def keys(self):
        self._look()
        return super().keys()

    def items(self):
        self._look()
        return super().items()

    def values(self):
        self._look()
        return super().values()

    def copy(self) -> dict:
        self._look()
        return dict(super().items())


def env_label(env: Any) -> str:
    """The env's class name (of the innermost env), for messages."""
    return type(getattr(env, "unwrapped", env)).__name__


def checked_context(context: Any, space: ContextSpace, source: str) -> np.ndarray:
    """``context`` as a float vector, or one clear error if it does not fit the context space."""
    values = np.asarray(context, dtype=np.float64).reshape(-1)
    if values.size != space.dim:
        raise EnvContractError(f"{source} gave a context of {values.size} values; the context space "
                               f"({', '.join(space.names)}) has {space.dim}")
    if not space.bounds.contains(values[None])[0]:  # NaN included: it compares false to both bounds
        low, high = space.bounds.low_array, space.bounds.high_array
        bad = int(np.flatnonzero(~((values >= low) & (values <= high)))[0])
        raise EnvContractError(f"{source} gave a context outside the context space: {space.names[bad]} = "
                               f"{values[bad]:g} is not in [{low[bad]:g}, {high[bad]:g}]")
    return values


def reset_with_context(
    reset: Callable[..., Any], context: np.ndarray, label: str, watch: bool, seed: Any = None,
    extra: dict[str, Any] | None = None,
) -> Any:
    """``reset(seed=seed, options={**extra, "context": context})``; with ``watch``, make sure the env
    looked at the options (an env that ignores them gets one clear error instead of silently training
    on its own contexts)."""
    options = WatchedOptions({**(extra or {}), "context": context})
    try:
        result = reset(seed=seed, options=options)
    except TypeError as exc:
        if "options" not in str(exc):
            raise
        raise EnvContractError(f"env {label}: reset() does not accept options, so it cannot take a context; "
                               "a contextual env reads it in reset(seed=None, options=None) as options['context']") from None
    if watch and not options.looked:
        raise EnvContractError(f"env {label}: reset() ignored options={{'context': ...}}; a contextual env reads "
                               "its context there as options['context']")
    return result


def step_signals(info: dict[str, Any], label: str) -> dict[str, float]:
    """The per-step curriculum signals of one env step (teacher signals defaulted)."""
    missing = [key for key in REQUIRED_INFO if key not in info]
    if missing:
        raise EnvContractError(_missing_message(label, missing))
    signals = {"cost": float(info["cost"]), "success": bool(info["success"])}
    signals["teacher_reward"] = float(info.get("teacher_reward", signals["success"]))
    signals["teacher_cost"] = float(info.get("teacher_cost", signals["cost"]))
    return signals


def batched_signals(info: dict[str, Any], stepped: np.ndarray, label: str) -> dict[str, np.ndarray]:
    """The per-step signals of a vector step (Gymnasium's ``info[key]`` / ``info["_" + key]`` layout).

    Sub-envs that were not stepped (reset by NEXT_STEP autoreset) get zeros. In SAME_STEP mode
    the finished sub-envs' step info sits in ``info["final_info"]``, so that is read for them.
    """
    n = len(stepped)
    columns = {key: _column(info, key, n) for key in SIGNALS}
    final = np.asarray(info.get("_final_info", np.zeros(n, dtype=bool)), dtype=bool)
    if final.any():
        for key, (values, present) in columns.items():
            final_values, final_present = _column(info["final_info"], key, n)
            columns[key] = (np.where(final, final_values, values), np.where(final, final_present, present))
    for key in REQUIRED_INFO:
        lacking = np.flatnonzero(stepped & ~columns[key][1])
        if len(lacking):
            raise EnvContractError(_missing_message(f"{label} (sub-env {lacking[0]})", [key]))
    cost, success = columns["cost"][0], columns["success"][0].astype(bool)
    signals = {
        "cost": cost,
        "success": success,
        "teacher_reward": np.where(columns["teacher_reward"][1], columns["teacher_reward"][0], success),
        "teacher_cost": np.where(columns["teacher_cost"][1], columns["teacher_cost"][0], cost),
    }
    return {key: np.where(stepped, value, 0).astype(bool if key == "success" else np.float64)
            for key, value in signals.items()}


def _column(info: dict[str, Any], key: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``info[key]`` as an (n,) float array and the mask of the sub-envs that reported it."""
    if key not in info:
        return np.zeros(n), np.zeros(n, dtype=bool)
    present = np.asarray(info.get("_" + key, np.ones(n, dtype=bool)), dtype=bool)
    return np.where(present, np.asarray(info[key]), 0).astype(np.float64), present


def _missing_message(label: str, missing: list[str]) -> str:
    return (f"env {label}: step() info has no {', '.join(repr(key) for key in missing)}; a contextual env reports "
            "info['cost'] (per-step cost) and info['success'] (goal reached) at every step")
