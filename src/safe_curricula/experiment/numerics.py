"""Stop a run at the first NaN or inf, before it reaches a log row or a checkpoint.

A non-finite value spreads: one NaN in a parameter makes every later action, metric and
checkpoint NaN, and a run that "finishes" that way reports garbage as results. The training loop
checks what each epoch produced (the learner's losses and multiplier, a few scalars it already
has; its whole state, one jitted reduction per update) and what the curriculum holds at each
iteration's end (its sampled contexts and its diagnostic arrays: particles, GP hyper-parameters,
...). Scalar curriculum diagnostics are not checked: NaN is how they say "not applicable".
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import jax
import jax.numpy as jnp
import numpy as np

from safe_curricula.errors import NumericError


@jax.jit
def _all_finite(tree: Any) -> jax.Array:
    leaves = [jnp.isfinite(leaf).all() for leaf in jax.tree.leaves(tree) if jnp.issubdtype(leaf.dtype, jnp.inexact)]
    return jnp.stack(leaves).all() if leaves else jnp.array(True)


def first_nonfinite_metric(metrics: Mapping[str, float]) -> tuple[str, float] | None:
    """The first learner metric (a loss, the multiplier, ...) that is NaN or inf."""
    for name, value in metrics.items():
        if not math.isfinite(value):
            return f"learner {name}", value
    return None


def first_nonfinite_leaf(state: Any) -> tuple[str, float] | None:
    """The first floating leaf of a learner state (parameters, optimiser, multiplier) with a NaN or inf.

    One device reduction in the common case; leaves are only walked once something is wrong.
    """
    if bool(_all_finite(state)):
        return None
    for path, leaf in jax.tree_util.tree_flatten_with_path(state)[0]:
        values = np.asarray(leaf)
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            return f"learner state {jax.tree_util.keystr(path)}", float(values[~np.isfinite(values)].flat[0])
    return None


def first_nonfinite_array(arrays: Mapping[str, Any], prefix: str) -> tuple[str, float] | None:
    """The first floating array among ``arrays`` holding a NaN or inf (scalars are skipped)."""
    for name, value in arrays.items():
        if isinstance(value, np.ndarray) and value.dtype.kind == "f" and not np.isfinite(value).all():
            return f"{prefix} {name}", float(value[~np.isfinite(value)].flat[0])
    return None


def stop_if(found: tuple[str, float] | None, run: str, iteration: int, epoch: int, checkpoint: int) -> None:
    """Raise the run's one-line :class:`NumericError` if a check ``found`` something.

    ``checkpoint`` is the iteration of the run's last (good) checkpoint, 0 if it has none yet.
    """
    if found is not None:
        quantity, value = found
        kept = f"its checkpoint of iteration {checkpoint} is kept" if checkpoint else "before its first checkpoint"
        raise NumericError(f"run '{run}': {quantity} is {value} at iteration {iteration}, epoch {epoch}; stopped, {kept}")
