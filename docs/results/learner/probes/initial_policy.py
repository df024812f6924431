"""The initial policy under both weight initialisations: how much its action mean varies across states.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Safety-Goal's actor (75 observation dims -> 64 -> 64 -> 2, tanh) on 4096 unit-variance inputs, for
10 initialisation seeds: the std across states of the initial action mean (averaged over the two
action dims) and the share of first-layer units whose pre-activation exceeds 2 in magnitude
(tanh > 0.96: saturated, with a gradient below 0.08).

    .venv/bin/python docs/results/learner/probes/initial_policy.py
"""

import jax
import jax.numpy as jnp
import numpy as np

from safe_curricula.learners.networks import INITS, GaussianActor

OBS_DIM, SEEDS = 75, 10


def statistics(weight_init: str, obs: jnp.ndarray) -> np.ndarray:
    """Per seed: (action-mean std across states, saturated share of the first layer)."""
    net = GaussianActor((64, 64), 2, "tanh", 0.0, weight_init)
    rows = []
    for seed in range(SEEDS):
        params = net.init(jax.random.PRNGKey(seed), obs[:1])
        mean, _ = net.apply(params, obs)
        first = params["params"]["MLP_0"]["Dense_0"]
        pre_activation = obs @ first["kernel"] + first["bias"]
        rows.append((float(mean.std(axis=0).mean()), float((jnp.abs(pre_activation) > 2).mean())))
    return np.asarray(rows)


def main() -> None:
    obs = jax.random.normal(jax.random.PRNGKey(1), (4096, OBS_DIM))
    for weight_init in INITS:
        spread, saturated = statistics(weight_init, obs).T
        print(f"{weight_init:>10}: action-mean std across states {spread.mean():.3f} [{spread.min():.3f}, {spread.max():.3f}], "
              f"first-layer units saturated {100 * saturated.mean():.1f} %")


if __name__ == "__main__":
    main()
