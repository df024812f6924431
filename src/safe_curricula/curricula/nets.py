"""Small flax MLPs and checkpoint helpers shared by the neural baselines (PLR, GoalGAN).

Both baselines keep their networks tiny (a few hundred units) and run them on the CPU next to the
learner. Parameters and optimiser states are exported as nested dicts of numpy arrays so a
curriculum ``state_dict`` stays plain data and a resumed run restores them bit-exactly.
"""

from __future__ import annotations

import functools
from typing import Any, Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import serialization

Activation = Callable[[jax.Array], jax.Array]


class MLP(nn.Module):
    """Fully connected network: ``hidden`` layers with ``activation``, then a linear output.

    ``output_activation`` (e.g. ``tanh`` for GoalGAN's generator) is applied to the last layer;
    ``xavier`` switches weights to Xavier-uniform with zero biases (GoalGAN's init), otherwise the
    flax defaults are used. Modules are passed to jitted functions as static arguments, so
    activations must be module-level functions (hashable, equal across instances), not lambdas.
    """

    hidden: Sequence[int]
    out_dim: int
    activation: Activation = nn.relu
    output_activation: Activation | None = None
    xavier: bool = False

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        dense_kwargs: dict[str, Any] = {}
        if self.xavier:
            dense_kwargs = {"kernel_init": nn.initializers.xavier_uniform(), "bias_init": nn.initializers.zeros}
        for width in self.hidden:
            x = self.activation(nn.Dense(width, **dense_kwargs)(x))
        x = nn.Dense(self.out_dim, **dense_kwargs)(x)
        return x if self.output_activation is None else self.output_activation(x)


def init_params(model: nn.Module, rng: np.random.Generator, in_dim: int) -> Any:
    """Initialise ``model`` with a jax key drawn from the curriculum's own numpy generator.

    Drawing the key from ``rng`` keeps one seeded source of randomness per curriculum (spec §0).
    """
    key = jax.random.PRNGKey(int(rng.integers(0, 2**31 - 1)))
    return _jitted_init(model)(key, jnp.zeros((1, in_dim), jnp.float32))


@functools.lru_cache(maxsize=None)
def _jitted_init(model: nn.Module) -> Callable[..., Any]:
    """One compiled initialiser per architecture (eager init dispatches and compiles op by op)."""
    return jax.jit(model.init)


def to_plain(tree: Any) -> dict[str, Any]:
    """A pytree (flax params, optax state) as nested dicts of numpy arrays."""
    return jax.device_get(serialization.to_state_dict(tree))


def from_plain(template: Any, state: dict[str, Any]) -> Any:
    """Inverse of :func:`to_plain`, restoring the pytree structure of ``template``."""
    restored = serialization.from_state_dict(template, state)
    return jax.tree_util.tree_map(jnp.asarray, restored)


@functools.lru_cache(maxsize=None)
def adam(learning_rate: float, eps: float) -> optax.GradientTransformation:
    """One optimiser object per setting: jitted steps take it as a static argument and compile once."""
    return optax.adam(learning_rate, eps=eps)


@functools.lru_cache(maxsize=None)
def torch_rmsprop(learning_rate: float) -> optax.GradientTransformation:
    """``torch.optim.RMSprop`` defaults (alpha 0.99, eps 1e-8 added outside the square root)."""
    return optax.rmsprop(learning_rate, decay=0.99, eps=1e-8, eps_in_sqrt=False)
