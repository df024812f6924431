"""Context spaces and the distributions curricula sample from.

A context is a fixed-length float vector (for every task here: goal x, goal y, goal tolerance).
Environments declare a :class:`ContextSpace` (a box) and a target distribution; curricula only ever
see these objects, never the environment itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[low, high]`` in context space (both ends inclusive)."""

    low: tuple[float, ...]
    high: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.low) != len(self.high):
            raise ValueError(f"box bounds differ in length: {len(self.low)} vs {len(self.high)}")
        if any(lo > hi for lo, hi in zip(self.low, self.high)):
            raise ValueError(f"box lower bound {self.low} exceeds upper bound {self.high}")

    @property
    def dim(self) -> int:
        return len(self.low)

    @property
    def low_array(self) -> np.ndarray:
        return np.asarray(self.low, dtype=np.float64)

    @property
    def high_array(self) -> np.ndarray:
        return np.asarray(self.high, dtype=np.float64)

    @property
    def volume(self) -> float:
        return float(np.prod(self.high_array - self.low_array))

    def contains(self, x: np.ndarray) -> np.ndarray:
        """Boolean mask of the rows of ``x`` (n, d) inside the box, ends inclusive."""
        x = np.atleast_2d(x)
        return np.all((x >= self.low_array) & (x <= self.high_array), axis=-1)

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.low_array, self.high_array)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` i.i.d. uniform samples, shape (n, d)."""
        return rng.uniform(self.low_array, self.high_array, size=(n, self.dim))


@dataclass(frozen=True)
class ContextSpace:
    """The box ``C = [lb, ub]`` of all contexts a curriculum may propose, with dimension names."""

    names: tuple[str, ...]
    bounds: Box

    def __post_init__(self) -> None:
        if len(self.names) != self.bounds.dim:
            raise ValueError(f"{len(self.names)} names for a {self.bounds.dim}-D context box")

    @property
    def dim(self) -> int:
        return self.bounds.dim


def uniform_box_log_density(
    box: Box, space: ContextSpace, floor: float = 1e-4
) -> Callable[[np.ndarray], np.ndarray]:
    """Log-density of "uniform on ``box``, with a floor elsewhere in ``space``", normalised over C.

    Inside the target box the unnormalised density is ``1/vol(box)``; elsewhere in C it is
    ``floor/vol(box)``. This is the corrected target density used by SPDL (the reference code's
    version is mis-normalised).
    """
    inner = 1.0 / box.volume
    outer = floor * inner
    total = inner * box.volume + outer * (space.bounds.volume - box.volume)

    def log_density(x: np.ndarray) -> np.ndarray:
        inside = box.contains(x)
        return np.log(np.where(inside, inner, outer) / total)

    return log_density
