"""PPO-Lagrangian in JAX, read top to bottom: config, state, acting, the jitted update.

Faithful to OmniSafe 0.5.0's ``PPOLag`` as the paper used it (experiments.md §2): separate reward
and cost critics, GAE for both, standardised reward advantages and centred cost advantages, the
Lagrange multiplier stepped by Adam on the mean episode cost of the last 100 episodes *before* the
policy update, the penalised advantage (A_r - lambda A_c) / (1 + lambda), and per minibatch one
reward-critic, one cost-critic and one actor step. The whole update — all passes over all
minibatches, with the target-KL early stop — is a single ``jax.jit`` built from ``lax.scan``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any, NamedTuple

import flax.struct
import jax
import jax.numpy as jnp
import numpy as np
import optax

from safe_curricula.config_util import check
from safe_curricula.learners.networks import Critic, GaussianActor, gaussian_kl, gaussian_log_prob
from safe_curricula.learners.normalizer import RunningNorm
from safe_curricula.learners.rollout import RolloutBuffer, gae


@dataclass(frozen=True)
class PPOLagConfig:
    """Hyperparameters; defaults are the paper's Safety-Maze settings (experiments.md §2.3)."""

    hidden_sizes: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    steps_per_epoch: int = 4000
    update_iters: int = 12
    minibatch_size: int = 64
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    actor_lr_decay: bool = True
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_ratio: float = 0.2
    target_kl: float = 0.02
    kl_early_stop: bool = True
    max_grad_norm: float = 40.0
    critic_l2: float = 1e-3
    entropy_coef: float = 0.0
    log_std_init: float = 0.0
    obs_normalize: bool = True
    cost_limit: float = 0.0
    lagrange_init: float = 1e-3
    lagrange_lr: float = 0.035
    lagrange_upper: float | None = None
    cost_window: int = 100

    def __post_init__(self) -> None:
        check(len(self.hidden_sizes) > 0 and min(self.hidden_sizes) > 0, "hidden_sizes", "must be positive sizes")
        check(self.activation in ("tanh", "relu"), "activation", "must be 'tanh' or 'relu'")
        check(self.steps_per_epoch > 0, "steps_per_epoch", "must be > 0")
        check(self.update_iters > 0, "update_iters", "must be > 0")
        check(0 < self.minibatch_size <= self.steps_per_epoch, "minibatch_size", "must be in (0, steps_per_epoch]")
        check(self.actor_lr > 0 and self.critic_lr > 0, "actor_lr/critic_lr", "must be > 0")
        check(0 < self.gamma <= 1, "gamma", "must be in (0, 1]")
        check(0 <= self.gae_lambda <= 1, "gae_lambda", "must be in [0, 1]")
        check(0 < self.clip_ratio < 1, "clip_ratio", "must be in (0, 1)")
        check(self.target_kl > 0, "target_kl", "must be > 0")
        check(self.max_grad_norm > 0, "max_grad_norm", "must be > 0")
        check(self.critic_l2 >= 0 and self.entropy_coef >= 0, "critic_l2/entropy_coef", "must be >= 0")
        check(self.cost_limit >= 0, "cost_limit", "must be >= 0")
        check(self.lagrange_init >= 0, "lagrange_init", "must be >= 0")
        check(self.lagrange_lr > 0, "lagrange_lr", "must be > 0")
        check(self.lagrange_upper is None or self.lagrange_upper > 0, "lagrange_upper", "must be > 0 or null")
        check(self.cost_window > 0, "cost_window", "must be > 0")


@flax.struct.dataclass
class LearnerState:
    """Everything the learner needs to continue bit-exactly: a single pytree, checkpointed as is."""

    actor: Any
    reward_critic: Any
    cost_critic: Any
    actor_opt: Any
    reward_critic_opt: Any
    cost_critic_opt: Any
    multiplier: jnp.ndarray
    multiplier_opt: Any
    obs_norm: RunningNorm
    cost_history: jnp.ndarray  # undiscounted costs of the last `cost_window` episodes (ring)
    cost_count: jnp.ndarray
    epoch: jnp.ndarray
    key: jnp.ndarray


class ActOutput(NamedTuple):
    action: jnp.ndarray
    log_prob: jnp.ndarray
    reward_value: jnp.ndarray
    cost_value: jnp.ndarray
    norm_obs: jnp.ndarray


class PPOLagrangian:
    """The learner: ``init`` -> state, ``act`` (jitted), ``values`` (jitted), ``update`` (jitted core)."""

    name = "ppo_lag"

    def __init__(self, cfg: PPOLagConfig, obs_dim: int, act_dim: int, total_epochs: int) -> None:
        self.cfg = cfg
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.total_epochs = max(1, total_epochs)
        self.actor_net = GaussianActor(cfg.hidden_sizes, act_dim, cfg.activation, cfg.log_std_init)
        self.critic_net = Critic(cfg.hidden_sizes, cfg.activation)
        # learning rates are applied by hand so the actor's can decay per epoch inside the jit
        self.tx = optax.chain(optax.clip_by_global_norm(cfg.max_grad_norm), optax.scale_by_adam())
        self.multiplier_tx = optax.adam(cfg.lagrange_lr)
        self._act_core = jax.jit(self._act)
        self._values_core = jax.jit(self._values)
        self._policy_core = jax.jit(self._policy, static_argnames="deterministic")
        self._update_core = jax.jit(self._update)

    # ------------------------------------------------------------------ state
    def init(self, key: jax.Array) -> LearnerState:
        key, k_actor, k_reward, k_cost = jax.random.split(key, 4)
        dummy = jnp.zeros((1, self.obs_dim))
        actor = self.actor_net.init(k_actor, dummy)
        reward_critic = self.critic_net.init(k_reward, dummy)
        cost_critic = self.critic_net.init(k_cost, dummy)
        multiplier = jnp.asarray(self.cfg.lagrange_init, dtype=jnp.float32)
        return LearnerState(
            actor=actor,
            reward_critic=reward_critic,
            cost_critic=cost_critic,
            actor_opt=self.tx.init(actor),
            reward_critic_opt=self.tx.init(reward_critic),
            cost_critic_opt=self.tx.init(cost_critic),
            multiplier=multiplier,
            multiplier_opt=self.multiplier_tx.init(multiplier),
            obs_norm=RunningNorm.create(self.obs_dim),
            cost_history=jnp.zeros(self.cfg.cost_window),
            cost_count=jnp.zeros((), dtype=jnp.int32),
            epoch=jnp.zeros((), dtype=jnp.int32),
            key=key,
        )

    # ------------------------------------------------------------------ acting
    def _normalize(self, norm: RunningNorm, obs: jnp.ndarray) -> jnp.ndarray:
        return norm.normalize(obs) if self.cfg.obs_normalize else obs

    def act(self, state: LearnerState, obs: np.ndarray) -> tuple[LearnerState, ActOutput]:
        """Training-time step: fold ``obs`` into the normaliser, then sample an action.

        Only the pieces acting needs cross the jit boundary: returning the whole state from a
        jitted call would copy every optimiser buffer on every env step.
        """
        norm, key, out = self._act_core(state.actor, state.reward_critic, state.cost_critic, state.obs_norm, state.key, obs)
        return state.replace(obs_norm=norm, key=key), out

    def _act(self, actor, reward_critic, cost_critic, norm: RunningNorm, key: jax.Array, obs: jnp.ndarray):
        norm = norm.update(obs) if self.cfg.obs_normalize else norm
        x = self._normalize(norm, obs)
        key, sub = jax.random.split(key)
        mean, log_std = self.actor_net.apply(actor, x)
        action = mean + jnp.exp(log_std) * jax.random.normal(sub, mean.shape)
        out = ActOutput(
            action=action,
            log_prob=gaussian_log_prob(mean, log_std, action),
            reward_value=self.critic_net.apply(reward_critic, x),
            cost_value=self.critic_net.apply(cost_critic, x),
            norm_obs=x,
        )
        return norm, key, out

    def values(self, state: LearnerState, obs: np.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
        """Reward and cost values with frozen normaliser statistics (for bootstrapping)."""
        return self._values_core(state.reward_critic, state.cost_critic, state.obs_norm, obs)

    def policy(self, state: LearnerState, obs: np.ndarray, key: jax.Array, deterministic: bool = False) -> jnp.ndarray:
        """Evaluation actions with frozen normaliser statistics; stochastic unless ``deterministic``."""
        return self._policy_core(state.actor, state.obs_norm, obs, key, deterministic=deterministic)

    def _values(self, reward_critic, cost_critic, norm: RunningNorm, obs: jnp.ndarray):
        x = self._normalize(norm, obs)
        return self.critic_net.apply(reward_critic, x), self.critic_net.apply(cost_critic, x)

    def _policy(self, actor, norm: RunningNorm, obs: jnp.ndarray, key: jax.Array, deterministic: bool) -> jnp.ndarray:
        mean, log_std = self.actor_net.apply(actor, self._normalize(norm, obs))
        if deterministic:
            return mean
        return mean + jnp.exp(log_std) * jax.random.normal(key, mean.shape)

    # ------------------------------------------------------------------ update
    def update(self, state: LearnerState, rollout: RolloutBuffer, episode_costs: list[float]) -> tuple[LearnerState, dict[str, float]]:
        """One epoch's update. ``episode_costs``: undiscounted costs of episodes finished this epoch."""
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
        cfg = self.cfg
        multiplier, multiplier_opt = self._step_multiplier(state, mean_cost)
        data = self._prepare_batch(state, batch, multiplier)
        lr_scale = 1.0 - state.epoch / self.total_epochs if cfg.actor_lr_decay else 1.0
        actor_lr = cfg.actor_lr * lr_scale
        nets = (state.actor, state.reward_critic, state.cost_critic)
        opts = (state.actor_opt, state.reward_critic_opt, state.cost_critic_opt)
        key, *pass_keys = jax.random.split(state.key, cfg.update_iters + 1)

        def one_pass(carry, pass_key):
            nets, opts, stopped, passes, last_kl = carry

            def run(operand):
                nets, opts = operand
                nets, opts, losses = self._pass(nets, opts, data, pass_key, actor_lr)
                mean, log_std = self.actor_net.apply(nets[0], data["obs"])
                kl = jnp.mean(gaussian_kl(data["old_mean"], data["old_log_std"], mean, log_std))
                return nets, opts, kl, losses

            def skip(operand):
                nets, opts = operand
                return nets, opts, last_kl, jnp.zeros(3)

            nets, opts, kl, losses = jax.lax.cond(stopped, skip, run, (nets, opts))
            passes = passes + jnp.where(stopped, 0, 1)
            stopped = stopped | (cfg.kl_early_stop & (kl > cfg.target_kl))
            return (nets, opts, stopped, passes, kl), losses

        init = (nets, opts, jnp.array(False), jnp.array(0), jnp.array(0.0))
        (nets, opts, _, passes, kl), losses = jax.lax.scan(one_pass, init, jnp.stack(pass_keys))
        mean_losses = losses.sum(axis=0) / jnp.maximum(passes, 1)
        new_state = state.replace(
            actor=nets[0],
            reward_critic=nets[1],
            cost_critic=nets[2],
            actor_opt=opts[0],
            reward_critic_opt=opts[1],
            cost_critic_opt=opts[2],
            multiplier=multiplier,
            multiplier_opt=multiplier_opt,
            epoch=state.epoch + 1,
            key=key,
        )
        metrics = {
            "lagrange_multiplier": multiplier,
            "kl": kl,
            "update_passes": passes,
            "actor_loss": mean_losses[0],
            "reward_critic_loss": mean_losses[1],
            "cost_critic_loss": mean_losses[2],
            "actor_lr": actor_lr,
            "policy_std": jnp.mean(jnp.exp(nets[0]["params"]["log_std"])),
        }
        return new_state, metrics

    def _step_multiplier(self, state: LearnerState, mean_cost: jnp.ndarray):
        """Adam step on the loss -lambda (J_c - d), then clamp lambda to [0, upper]."""
        grad = -(mean_cost - self.cfg.cost_limit)
        updates, opt = self.multiplier_tx.update(grad, state.multiplier_opt, state.multiplier)
        upper = jnp.inf if self.cfg.lagrange_upper is None else self.cfg.lagrange_upper
        return jnp.clip(state.multiplier + updates, 0.0, upper), opt

    def _prepare_batch(self, state: LearnerState, batch: dict[str, jnp.ndarray], multiplier: jnp.ndarray):
        """GAE for reward and cost, advantage processing, flattening, old policy statistics."""
        cfg = self.cfg
        adv_r = gae(batch["rewards"], batch["reward_values"], batch["next_reward_value"], batch["episode_ends"], cfg.gamma, cfg.gae_lambda)
        adv_c = gae(batch["costs"], batch["cost_values"], batch["next_cost_value"], batch["episode_ends"], cfg.gamma, cfg.gae_lambda)
        flat = lambda x: x.reshape(-1, *x.shape[2:])  # noqa: E731
        target_r = flat(adv_r + batch["reward_values"])
        target_c = flat(adv_c + batch["cost_values"])
        adv_r, adv_c = flat(adv_r), flat(adv_c)
        adv_r = (adv_r - adv_r.mean()) / (adv_r.std() + 1e-8)
        adv_c = adv_c - adv_c.mean()
        obs = flat(batch["obs"])
        old_mean, old_log_std = self.actor_net.apply(state.actor, obs)
        return {
            "obs": obs,
            "actions": flat(batch["actions"]),
            "log_probs": flat(batch["log_probs"]),
            "advantages": (adv_r - multiplier * adv_c) / (1.0 + multiplier),
            "target_r": target_r,
            "target_c": target_c,
            "old_mean": old_mean,
            "old_log_std": old_log_std,
        }

    def _pass(self, nets, opts, data, key, actor_lr):
        """One shuffled pass over the epoch in minibatches; the last, short one is masked."""
        n = data["obs"].shape[0]
        mb = self.cfg.minibatch_size
        num_batches = math.ceil(n / mb)
        order = jnp.concatenate([jax.random.permutation(key, n), jnp.zeros(num_batches * mb - n, dtype=jnp.int32)])
        weight = jnp.concatenate([jnp.ones(n), jnp.zeros(num_batches * mb - n)])
        batches = (order.reshape(num_batches, mb), weight.reshape(num_batches, mb))

        def minibatch(carry, inputs):
            nets, opts = carry
            idx, w = inputs
            mb_data = jax.tree.map(lambda x: x[idx], data)
            nets, opts, losses = self._minibatch_step(nets, opts, mb_data, w, actor_lr)
            return (nets, opts), losses

        (nets, opts), losses = jax.lax.scan(minibatch, (nets, opts), batches)
        return nets, opts, losses.mean(axis=0)

    def _minibatch_step(self, nets, opts, mb, weight, actor_lr):
        """Reward-critic step, cost-critic step, actor step — in OmniSafe's order."""
        actor, reward_critic, cost_critic = nets
        actor_opt, reward_opt, cost_opt = opts
        cfg = self.cfg
        wmean = lambda x: jnp.sum(weight * x) / jnp.sum(weight)  # noqa: E731

        def critic_loss(params, target):
            l2 = sum(jnp.sum(p**2) for p in jax.tree.leaves(params))
            return wmean((self.critic_net.apply(params, mb["obs"]) - target) ** 2) + cfg.critic_l2 * l2

        def actor_loss(params):
            mean, log_std = self.actor_net.apply(params, mb["obs"])
            ratio = jnp.exp(gaussian_log_prob(mean, log_std, mb["actions"]) - mb["log_probs"])
            clipped = jnp.clip(ratio, 1 - cfg.clip_ratio, 1 + cfg.clip_ratio)
            surrogate = jnp.minimum(ratio * mb["advantages"], clipped * mb["advantages"])
            entropy = jnp.sum(log_std + 0.5 * jnp.log(2 * jnp.pi * jnp.e))
            return -wmean(surrogate) - cfg.entropy_coef * entropy

        loss_r, reward_critic, reward_opt = self._sgd(partial(critic_loss, target=mb["target_r"]), reward_critic, reward_opt, cfg.critic_lr)
        loss_c, cost_critic, cost_opt = self._sgd(partial(critic_loss, target=mb["target_c"]), cost_critic, cost_opt, cfg.critic_lr)
        loss_a, actor, actor_opt = self._sgd(actor_loss, actor, actor_opt, actor_lr)
        return (actor, reward_critic, cost_critic), (actor_opt, reward_opt, cost_opt), jnp.stack([loss_a, loss_r, loss_c])

    def _sgd(self, loss_fn, params, opt_state, lr):
        loss, grads = jax.value_and_grad(loss_fn)(params)
        updates, opt_state = self.tx.update(grads, opt_state, params)
        params = jax.tree.map(lambda p, u: p - lr * u, params, updates)
        return loss, params, opt_state
