"""What every constrained learner shares: the flat-parameter actor-critic, acting, batch preparation
and the critic steps (experiments.md §2.1-2.2).

All parameters (actor, reward critic, cost critic) live in one flat vector. A jitted call then
passes one array instead of a pytree of dozens (per-leaf dispatch dominated the cost of acting),
and a minibatch step is a single gradient of the sum of the per-network losses followed by one
Adam step on the vector. That is exactly OmniSafe's sequential per-network steps: the losses
depend on disjoint parameters, Adam is elementwise, and the gradient-norm clipping and learning
rate are applied per network segment.

A learner subclasses :class:`ActorCriticLearner` and provides the jitted ``_update(state, batch,
mean_cost)`` plus its multiplier rule; everything the experiment loop calls lives here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.flatten_util import ravel_pytree

from safe_curricula.config_util import check
from safe_curricula.learners.networks import INITS, Critic, GaussianActor, gaussian_kl, gaussian_log_prob
from safe_curricula.learners.normalizer import RunningNorm
from safe_curricula.learners.rollout import RolloutBuffer, gae


@dataclass(frozen=True)
class ActorCriticConfig:
    """Settings every learner shares; defaults are the paper's Safety-Maze values (§2.3).

    ``update_iters`` passes over the epoch in minibatches of ``minibatch_size`` train the critics
    (and, for the first-order learners, the actor too).

    Three settings decide how close the learner is to OmniSafe 0.5.0's, the paper's
    (experiments.md §2.2-2.3, corrections); their defaults are OmniSafe's (learner revision 1):

    - ``weight_init``: ``omnisafe`` (PyTorch's ``kaiming_uniform_(a=sqrt(5))`` weights and default
      biases) or ``he_uniform`` (2.45x larger weights, zero biases; revision 0);
    - ``cost_window``: J_c is the mean cost of the last ``cost_window`` episodes; OmniSafe
      hard-codes 50 (revision 0: 100, the reference config's ignored ``window_lens``);
    - ``stagger_starts``: the experiment loop cuts sub-env i's first episode short by i/N of the
      horizon, so N sub-envs stepped together do not stay in lockstep (every epoch holding the same
      phase of every episode, all episodes ending in one burst). The cut fragments are learnt from,
      bootstrapped like any truncation, but are not episodes: the curriculum, J_c and the episode
      statistics never see them. With ``num_envs=1`` (the paper's protocol) it changes nothing.
    """

    hidden_sizes: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    steps_per_epoch: int = 4000
    update_iters: int = 12
    minibatch_size: int = 64
    critic_lr: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    max_grad_norm: float = 40.0
    critic_l2: float = 1e-3
    log_std_init: float = 0.0
    obs_normalize: bool = True
    cost_limit: float = 0.0
    cost_window: int = 50
    weight_init: str = "omnisafe"
    stagger_starts: bool = True

    def __post_init__(self) -> None:
        check(len(self.hidden_sizes) > 0 and min(self.hidden_sizes) > 0, "hidden_sizes", "must be positive sizes")
        check(self.activation in ("tanh", "relu"), "activation", "must be 'tanh' or 'relu'")
        check(self.steps_per_epoch > 0, "steps_per_epoch", "must be > 0")
        check(self.update_iters > 0, "update_iters", "must be > 0")
        check(0 < self.minibatch_size <= self.steps_per_epoch, "minibatch_size", "must be in (0, steps_per_epoch]")
        check(self.critic_lr > 0, "critic_lr", "must be > 0")
        check(0 < self.gamma <= 1, "gamma", "must be in (0, 1]")
        check(0 <= self.gae_lambda <= 1, "gae_lambda", "must be in [0, 1]")
        check(self.max_grad_norm > 0, "max_grad_norm", "must be > 0")
        check(self.critic_l2 >= 0, "critic_l2", "must be >= 0")
        check(self.cost_limit >= 0, "cost_limit", "must be >= 0")
        check(self.cost_window > 0, "cost_window", "must be > 0")
        check(self.weight_init in INITS, "weight_init", f"must be one of {', '.join(INITS)}")


@flax.struct.dataclass
class LearnerState:
    """Everything a learner needs to continue bit-exactly: a single pytree, checkpointed as is.

    ``params`` is the flat vector [actor | reward critic | cost critic] (see the module doc).
    ``multiplier`` is the cost multiplier the last update used and ``multiplier_opt`` the state of
    the rule that sets it (Adam for the Lagrangian, the PID controller's memory for PID-Lagrangian,
    empty for the trust-region learners, whose dual is solved afresh every update).
    """

    params: jnp.ndarray
    opt: Any
    multiplier: jnp.ndarray
    multiplier_opt: Any
    obs_norm: RunningNorm
    cost_history: jnp.ndarray  # undiscounted costs of the last `cost_window` episodes (ring)
    cost_count: jnp.ndarray
    epoch: jnp.ndarray
    key: jnp.ndarray


class ActOutput(NamedTuple):
    """Host-side (numpy) results of one acting call."""

    action: np.ndarray
    log_prob: np.ndarray
    reward_value: np.ndarray
    cost_value: np.ndarray
    norm_obs: np.ndarray


class ActorCriticLearner:
    """Acting, values, evaluation policy and the host side of ``update`` for every learner.

    Subclasses set ``name``, implement ``_update`` (jitted here) and ``_multiplier_init``.
    """

    name = "actor_critic"

    def __init__(self, cfg: ActorCriticConfig, obs_dim: int, act_dim: int, total_epochs: int) -> None:
        self.cfg = cfg
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.total_epochs = max(1, total_epochs)
        self.actor_net = GaussianActor(cfg.hidden_sizes, act_dim, cfg.activation, cfg.log_std_init, cfg.weight_init)
        self.critic_net = Critic(cfg.hidden_sizes, cfg.activation, cfg.weight_init)
        dummy = jnp.zeros((1, obs_dim))
        actor_flat, self._unravel_actor = ravel_pytree(self.actor_net.init(jax.random.PRNGKey(0), dummy))
        critic_flat, self._unravel_critic = ravel_pytree(self.critic_net.init(jax.random.PRNGKey(0), dummy))
        self._sizes = (actor_flat.size, critic_flat.size, critic_flat.size)
        self.adam = optax.scale_by_adam()  # learning rates and clipping are applied per segment
        self._act_core = jax.jit(self._act)
        self._values_core = jax.jit(self._values)
        self._policy_core = jax.jit(self._policy, static_argnames="deterministic")
        self._update_core = jax.jit(self._update)

    # ------------------------------------------------------------------ state
    def init(self, key: jax.Array) -> LearnerState:
        key, k_actor, k_reward, k_cost = jax.random.split(key, 4)
        dummy = jnp.zeros((1, self.obs_dim))
        params = jnp.concatenate([
            ravel_pytree(self.actor_net.init(k_actor, dummy))[0],
            ravel_pytree(self.critic_net.init(k_reward, dummy))[0],
            ravel_pytree(self.critic_net.init(k_cost, dummy))[0],
        ])
        multiplier, multiplier_opt = self._multiplier_init()
        return LearnerState(
            params=params,
            opt=self.adam.init(params),
            multiplier=multiplier,
            multiplier_opt=multiplier_opt,
            obs_norm=RunningNorm.create(self.obs_dim),
            cost_history=jnp.zeros(self.cfg.cost_window),
            cost_count=jnp.zeros((), dtype=jnp.int32),
            epoch=jnp.zeros((), dtype=jnp.int32),
            key=key,
        )

    def _multiplier_init(self) -> tuple[jnp.ndarray, Any]:
        """The initial multiplier and the state of the rule that updates it."""
        raise NotImplementedError

    def _split(self, params: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
        a, r, _ = self._sizes
        return params[:a], params[a : a + r], params[a + r :]

    def _actor(self, params: jnp.ndarray, x: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        return self._actor_from_segment(self._split(params)[0], x)

    def _actor_from_segment(self, actor_params: jnp.ndarray, x: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        """The policy from the actor's own segment (what the trust-region steps differentiate)."""
        return self.actor_net.apply(self._unravel_actor(actor_params), x)

    def _critics(self, params: jnp.ndarray, x: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        _, reward, cost = self._split(params)
        return self.critic_net.apply(self._unravel_critic(reward), x), self.critic_net.apply(self._unravel_critic(cost), x)

    def _normalize(self, norm: RunningNorm, obs: jnp.ndarray) -> jnp.ndarray:
        return norm.normalize(obs) if self.cfg.obs_normalize else obs

    # ------------------------------------------------------------------ acting
    def act(self, state: LearnerState, obs: np.ndarray) -> tuple[LearnerState, ActOutput]:
        """Training-time step: fold ``obs`` into the normaliser, then sample an action.

        Only the pieces acting needs cross the jit boundary, and the results come back as one
        packed array: every extra array in or out of a jitted call costs dispatch time per env step.
        """
        norm, key, packed = self._act_core(state.params, state.obs_norm, state.key, obs)
        packed = np.asarray(packed)
        a = self.act_dim
        out = ActOutput(packed[:, :a], packed[:, a], packed[:, a + 1], packed[:, a + 2], packed[:, a + 3 :])
        return state.replace(obs_norm=norm, key=key), out

    def _act(self, params: jnp.ndarray, norm: RunningNorm, key: jax.Array, obs: jnp.ndarray):
        norm = norm.update(obs) if self.cfg.obs_normalize else norm
        x = self._normalize(norm, obs)
        key, sub = jax.random.split(key)
        mean, log_std = self._actor(params, x)
        action = mean + jnp.exp(log_std) * jax.random.normal(sub, mean.shape)
        reward_value, cost_value = self._critics(params, x)
        columns = [action, gaussian_log_prob(mean, log_std, action)[:, None], reward_value[:, None], cost_value[:, None], x]
        return norm, key, jnp.concatenate(columns, axis=1)

    def values(self, state: LearnerState, obs: np.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Reward and cost values with frozen normaliser statistics (for bootstrapping)."""
        return self._values_core(state.params, state.obs_norm, obs)

    def policy(self, state: LearnerState, obs: np.ndarray, key: jax.Array, deterministic: bool = False) -> jnp.ndarray:
        """Evaluation actions with frozen normaliser statistics; stochastic unless ``deterministic``."""
        return self._policy_core(state.params, state.obs_norm, obs, key, deterministic=deterministic)

    def _values(self, params: jnp.ndarray, norm: RunningNorm, obs: jnp.ndarray):
        return self._critics(params, self._normalize(norm, obs))

    def _policy(self, params: jnp.ndarray, norm: RunningNorm, obs: jnp.ndarray, key: jax.Array, deterministic: bool):
        mean, log_std = self._actor(params, self._normalize(norm, obs))
        if deterministic:
            return mean
        return mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)

    # ------------------------------------------------------------------ update (host side)
    def update(self, state: LearnerState, rollout: RolloutBuffer, episode_costs: list[float]) -> tuple[LearnerState, dict[str, float]]:
        """One epoch's update. ``episode_costs``: undiscounted costs of episodes finished this epoch.

        The episode-cost window (J_c over the last ``cost_window`` episodes, which may reach into
        earlier epochs, as OmniSafe's logger window does) is kept on the host; the rest is one jit.
        """
        history, count = np.array(state.cost_history), int(state.cost_count)
        for cost in episode_costs:
            history[count % len(history)] = cost
            count += 1
        filled = min(count, len(history))
        mean_cost = float(history[:filled].mean()) if filled else 0.0
        state = state.replace(cost_history=jnp.asarray(history), cost_count=jnp.asarray(count, dtype=jnp.int32))
        batch = {name: jnp.asarray(value) for name, value in vars(rollout).items()}
        state, metrics = self._update_core(state, batch, jnp.asarray(mean_cost, dtype=jnp.float32))
        metrics = {name: float(value) for name, value in jax.device_get(metrics).items()}
        metrics["mean_episode_cost_window"] = mean_cost
        return state, metrics

    def _update(self, state: LearnerState, batch: dict[str, jnp.ndarray], mean_cost: jnp.ndarray):
        raise NotImplementedError

    # ------------------------------------------------------------------ shared update pieces
    def _prepare_batch(self, params: jnp.ndarray, batch: dict[str, jnp.ndarray]) -> dict[str, jnp.ndarray]:
        """GAE for reward and cost, advantage processing (§2.1.3), flattening, old policy statistics.

        Reward advantages are standardised, cost advantages only centred.
        """
        cfg = self.cfg
        adv_r = gae(batch["rewards"], batch["reward_values"], batch["next_reward_value"], batch["episode_ends"], cfg.gamma, cfg.gae_lambda)
        adv_c = gae(batch["costs"], batch["cost_values"], batch["next_cost_value"], batch["episode_ends"], cfg.gamma, cfg.gae_lambda)
        flat = lambda x: x.reshape(-1, *x.shape[2:])  # noqa: E731
        target_r = flat(adv_r + batch["reward_values"])
        target_c = flat(adv_c + batch["cost_values"])
        adv_r, adv_c = flat(adv_r), flat(adv_c)
        obs = flat(batch["obs"])
        old_mean, old_log_std = self._actor(params, obs)
        return {
            "obs": obs,
            "actions": flat(batch["actions"]),
            "log_probs": flat(batch["log_probs"]),
            "adv_r": (adv_r - adv_r.mean()) / (adv_r.std() + 1e-8),
            "adv_c": adv_c - adv_c.mean(),
            "target_r": target_r,
            "target_c": target_c,
            "old_mean": old_mean,
            "old_log_std": jnp.broadcast_to(old_log_std, old_mean.shape),  # per sample, so minibatches can be cut
        }

    def _critic_losses(self, params: jnp.ndarray, mb: dict[str, jnp.ndarray], wmean: Callable) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Reward- and cost-critic losses: MSE to the GAE targets plus L2 on the critic's weights."""
        l2 = self.cfg.critic_l2
        _, reward_params, cost_params = self._split(params)
        reward_value, cost_value = self._critics(params, mb["obs"])
        reward_loss = wmean((reward_value - mb["target_r"]) ** 2) + l2 * jnp.sum(reward_params**2)
        cost_loss = wmean((cost_value - mb["target_c"]) ** 2) + l2 * jnp.sum(cost_params**2)
        return reward_loss, cost_loss

    def _mean_kl(self, params: jnp.ndarray, data: dict[str, jnp.ndarray]) -> jnp.ndarray:
        """Mean KL(pi_old || pi) over the whole epoch batch."""
        mean, log_std = self._actor(params, data["obs"])
        return jnp.mean(gaussian_kl(data["old_mean"], data["old_log_std"], mean, log_std))

    def _pass(self, params, opt, data, key, lrs, losses_fn):
        """One shuffled pass over the epoch in minibatches; the last, short one is masked.

        ``losses_fn(params, minibatch, wmean)`` returns the stacked per-network losses, each
        depending on its own parameter segment only. The epoch is permuted once per pass and cut
        into minibatches, so the scan reads contiguous slices instead of gathering rows for every
        minibatch.
        """
        n = data["obs"].shape[0]
        mb = self.cfg.minibatch_size
        num_batches = math.ceil(n / mb)
        pad = num_batches * mb - n
        order = jnp.concatenate([jax.random.permutation(key, n), jnp.zeros(pad, dtype=jnp.int32)])
        weight = jnp.concatenate([jnp.ones(n), jnp.zeros(pad)]).reshape(num_batches, mb)
        shuffled = jax.tree.map(lambda x: x[order].reshape(num_batches, mb, *x.shape[1:]), data)

        def minibatch(carry, inputs):
            params, opt = carry
            mb_data, w = inputs
            params, opt, losses = self._minibatch_step(params, opt, mb_data, w, lrs, losses_fn)
            return (params, opt), losses

        (params, opt), losses = jax.lax.scan(minibatch, (params, opt), (shuffled, weight))
        return params, opt, losses.mean(axis=0)

    def _minibatch_step(self, params, opt, mb, weight, lrs, losses_fn):
        """The per-network steps of one minibatch, as one gradient and one Adam step."""
        wmean = lambda x: jnp.sum(weight * x) / jnp.sum(weight)  # noqa: E731

        def total(p):
            losses = losses_fn(p, mb, wmean)
            return losses.sum(), losses

        (_, losses), grads = jax.value_and_grad(total, has_aux=True)(params)
        grads = self._clip_per_network(grads)
        updates, opt = self.adam.update(grads, opt, params)
        return params - lrs * updates, opt, losses

    def _per_segment(self, values: jnp.ndarray) -> jnp.ndarray:
        """Broadcast one value per network (actor, reward critic, cost critic) over its parameters."""
        return jnp.concatenate([jnp.broadcast_to(values[i], (size,)) for i, size in enumerate(self._sizes)])

    def _clip_per_network(self, grads: jnp.ndarray) -> jnp.ndarray:
        """torch's ``clip_grad_norm_`` applied to each network's gradient separately."""
        norms = jnp.sqrt(jnp.stack([jnp.sum(g**2) for g in self._split(grads)]))
        scale = jnp.minimum(1.0, self.cfg.max_grad_norm / (norms + 1e-6))
        return grads * self._per_segment(scale)

    def _policy_std(self, params: jnp.ndarray) -> jnp.ndarray:
        log_std = self._unravel_actor(self._split(params)[0])["params"]["log_std"]
        return jnp.mean(jnp.exp(log_std))
