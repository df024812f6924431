"""A ``numpy.random.Generator``'s state as plain JSON-safe data, and back (for checkpoints).

Curricula and envs both checkpoint their generators, so this lives on the floor below both.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A ``numpy.random.Generator`` state as a JSON-safe dict (128-bit integers as strings)."""
    return _stringify_ints(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, state: dict[str, Any]) -> None:
    rng.bit_generator.state = _parse_ints(state)


def _stringify_ints(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _stringify_ints(v) for k, v in value.items()}
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return f"int:{value}"
    return value


def _parse_ints(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _parse_ints(v) for k, v in value.items()}
    if isinstance(value, str) and value.startswith("int:"):
        return int(value[4:])
    return value
