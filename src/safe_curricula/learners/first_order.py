"""The first-order Lagrangian update shared by PPO-Lagrangian, PID-Lagrangian and FOCOPS.

Per epoch, in one jit (experiments.md §2.1): the multiplier rule turns J_c into lambda *before*
the policy update; the penalised advantage is (A_r - lambda A_c) / (1 + lambda); then up to
``update_iters`` shuffled passes over the epoch, each minibatch taking one reward-critic, one
cost-critic and one actor step, with an early stop once the mean KL(pi_old || pi) over the epoch
exceeds ``target_kl``. The actor lr decays linearly to 0 over the run. Learners differ only in
their actor loss (``_actor_loss``) and multiplier rule (``_make_multiplier``).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp

from safe_curricula.config_util import check
from safe_curricula.learners.base import ActorCriticConfig, ActorCriticLearner, LearnerState


@dataclass(frozen=True)
class FirstOrderConfig(ActorCriticConfig):
    """Actor optimisation and early-stop settings of the first-order learners (§2.3)."""

    actor_lr: float = 3e-4
    actor_lr_decay: bool = True
    target_kl: float = 0.02
    kl_early_stop: bool = True
    entropy_coef: float = 0.0
    lagrange_init: float = 1e-3

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.actor_lr > 0, "actor_lr", "must be > 0")
        check(self.target_kl > 0, "target_kl", "must be > 0")
        check(self.entropy_coef >= 0, "entropy_coef", "must be >= 0")
        check(self.lagrange_init >= 0, "lagrange_init", "must be >= 0")


class FirstOrderLearner(ActorCriticLearner):
    """Minibatch Lagrangian learner; subclasses give the actor loss and the multiplier rule."""

    def __init__(self, cfg: FirstOrderConfig, obs_dim: int, act_dim: int, total_epochs: int) -> None:
        self.multiplier_rule = self._make_multiplier(cfg)
        super().__init__(cfg, obs_dim, act_dim, total_epochs)

    def _make_multiplier(self, cfg: FirstOrderConfig):
        raise NotImplementedError

    def _actor_loss(self, params: jnp.ndarray, mb: dict[str, jnp.ndarray], wmean) -> jnp.ndarray:
        raise NotImplementedError

    def _multiplier_init(self):
        return self.multiplier_rule.init()

    def _minibatch_fields(self, data: dict[str, jnp.ndarray], multiplier: jnp.ndarray) -> dict[str, jnp.ndarray]:
        """What a minibatch step reads: the epoch data with the penalised advantage."""
        fields = {k: data[k] for k in ("obs", "actions", "log_probs", "target_r", "target_c", "old_mean", "old_log_std")}
        fields["advantages"] = (data["adv_r"] - multiplier * data["adv_c"]) / (1.0 + multiplier)
        return fields

    def _losses(self, params: jnp.ndarray, mb: dict[str, jnp.ndarray], wmean) -> jnp.ndarray:
        """[actor, reward-critic, cost-critic] losses; each depends on its own segment only."""
        reward_loss, cost_loss = self._critic_losses(params, mb, wmean)
        return jnp.stack([self._actor_loss(params, mb, wmean), reward_loss, cost_loss])

    def _update(self, state: LearnerState, batch: dict[str, jnp.ndarray], mean_cost: jnp.ndarray):
        cfg = self.cfg
        multiplier, multiplier_opt = self.multiplier_rule.step(state.multiplier, state.multiplier_opt, mean_cost)
        data = self._minibatch_fields(self._prepare_batch(state.params, batch), multiplier)
        actor_lr = cfg.actor_lr * (1.0 - state.epoch / self.total_epochs if cfg.actor_lr_decay else 1.0)
        lrs = self._per_segment(jnp.stack([actor_lr, cfg.critic_lr, cfg.critic_lr]))
        key, *pass_keys = jax.random.split(state.key, cfg.update_iters + 1)

        def one_pass(carry, pass_key):
            params, opt, stopped, passes, last_kl = carry

            def run(operand):
                params, opt = operand
                params, opt, losses = self._pass(params, opt, data, pass_key, lrs, self._losses)
                return params, opt, self._mean_kl(params, data), losses

            def skip(operand):
                return (*operand, last_kl, jnp.zeros(3))

            params, opt, kl, losses = jax.lax.cond(stopped, skip, run, (params, opt))
            passes = passes + jnp.where(stopped, 0, 1)
            stopped = stopped | (cfg.kl_early_stop & (kl > cfg.target_kl))
            return (params, opt, stopped, passes, kl), losses

        init = (state.params, state.opt, jnp.array(False), jnp.array(0), jnp.array(0.0))
        (params, opt, _, passes, kl), losses = jax.lax.scan(one_pass, init, jnp.stack(pass_keys))
        mean_losses = losses.sum(axis=0) / jnp.maximum(passes, 1)
        new_state = state.replace(params=params, opt=opt, multiplier=multiplier, multiplier_opt=multiplier_opt,
                                  epoch=state.epoch + 1, key=key)
        metrics = {
            "lagrange_multiplier": multiplier,
            "kl": kl,
            "update_passes": passes,
            "actor_loss": mean_losses[0],
            "reward_critic_loss": mean_losses[1],
            "cost_critic_loss": mean_losses[2],
            "actor_lr": actor_lr,
            "policy_std": self._policy_std(params),
        }
        return new_state, metrics
