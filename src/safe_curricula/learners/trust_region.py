"""The trust-region machinery CPO and PCPO share (OmniSafe's ``NaturalPG`` / ``CPO`` / ``PCPO``).

Per epoch, in one jit: the actor takes a single step on the whole epoch, then the critics train
for ``update_iters`` shuffled minibatch passes (no KL early stop; experiments.md §2.4). The actor
step works on the linearised problem around the current policy theta_k,

    max g.d   s.t.   c + b.d <= 0,   d^T F d / 2 <= target_kl,

with g the reward-surrogate gradient, b the cost-surrogate gradient, c = J_c - d the current
constraint violation and F the Fisher matrix (the Hessian of the mean KL(pi_k || pi) at theta_k).
x = F^-1 g and p = F^-1 b come from conjugate gradient on Fisher-vector products (F + damping I);
subclasses turn (g, b, x, p, c) into a direction, and a backtracking line search accepts the
first fraction of it whose exact KL stays within ``target_kl`` and whose cost surrogate does not
rise beyond the slack max(-c, 0) (CPO also asks for no reward-surrogate loss in its feasible cases).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from safe_curricula.config_util import check
from safe_curricula.learners.base import ActorCriticConfig, ActorCriticLearner, LearnerState
from safe_curricula.learners.networks import gaussian_kl, gaussian_log_prob


@dataclass(frozen=True)
class TrustRegionConfig(ActorCriticConfig):
    """App. F.3: target KL 0.01, 15 CG iterations, damping 0.1, Fisher products on every sample."""

    target_kl: float = 0.01
    cg_iters: int = 15
    cg_damping: float = 0.1
    fvp_sample_freq: int = 1
    line_search_steps: int = 20
    line_search_decay: float = 0.8

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.target_kl > 0, "target_kl", "must be > 0")
        check(self.cg_iters > 0, "cg_iters", "must be > 0")
        check(self.cg_damping >= 0, "cg_damping", "must be >= 0")
        check(self.fvp_sample_freq >= 1, "fvp_sample_freq", "must be >= 1")
        check(self.line_search_steps >= 1, "line_search_steps", "must be >= 1")
        check(0 < self.line_search_decay < 1, "line_search_decay", "must be in (0, 1)")


class LinearisedProblem(NamedTuple):
    """The quantities of the linearised step problem a direction is built from.

    g, b: reward and cost surrogate gradients; x = F^-1 g, p = F^-1 b; q = x.F.x, r = g.p,
    s = b.p; c = J_c - d, the current constraint violation (> 0: infeasible).
    """

    g: jnp.ndarray
    b: jnp.ndarray
    x: jnp.ndarray
    p: jnp.ndarray
    q: jnp.ndarray
    r: jnp.ndarray
    s: jnp.ndarray
    c: jnp.ndarray


def conjugate_gradient(matvec: Callable[[jnp.ndarray], jnp.ndarray], b: jnp.ndarray, iters: int,
                       residual_tol: float = 1e-10) -> jnp.ndarray:
    """Approximately solve ``matvec(x) = b`` for a symmetric positive-definite operator.

    A fixed number of iterations (a jit-friendly loop); once the residual norm falls below
    ``residual_tol`` the iterate is frozen, as OmniSafe's loop breaks.
    """

    def body(_, carry):
        x, r, p, rr = carry
        active = rr > residual_tol**2
        z = matvec(p)
        pz = p @ z
        alpha = jnp.where(active, rr / jnp.where(active, pz, 1.0), 0.0)
        x, r_new = x + alpha * p, r - alpha * z
        rr_new = r_new @ r_new
        p_new = r_new + rr_new / jnp.where(active, rr, 1.0) * p
        return (x, jnp.where(active, r_new, r), jnp.where(active, p_new, p), jnp.where(active, rr_new, rr))

    x, *_ = jax.lax.fori_loop(0, iters, body, (jnp.zeros_like(b), b, b, b @ b))
    return x


class TrustRegionLearner(ActorCriticLearner):
    """One constrained natural-gradient actor step per epoch, then minibatch critic passes."""

    def _multiplier_init(self):
        """No persistent multiplier: the dual is solved afresh each epoch (``multiplier`` keeps
        the last cost dual for the logs)."""
        return jnp.zeros((), dtype=jnp.float32), ()

    def _direction(self, lp: LinearisedProblem) -> tuple[jnp.ndarray, jnp.ndarray, dict[str, jnp.ndarray]]:
        """(step direction, whether the line search must not lose reward, dual metrics)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the jitted update
    def _update(self, state: LearnerState, batch: dict[str, jnp.ndarray], mean_cost: jnp.ndarray):
        cfg = self.cfg
        data = self._prepare_batch(state.params, batch)
        actor, reward_critic, cost_critic = self._split(state.params)
        step, actor_metrics = self._actor_step(actor, data, mean_cost - cfg.cost_limit)
        params = jnp.concatenate([actor + step, reward_critic, cost_critic])
        key, *pass_keys = jax.random.split(state.key, cfg.update_iters + 1)
        params, opt, critic_losses = self._train_critics(params, state.opt, data, jnp.stack(pass_keys))
        multiplier = actor_metrics.get("lagrange_multiplier", state.multiplier)
        new_state = state.replace(params=params, opt=opt, multiplier=multiplier, epoch=state.epoch + 1, key=key)
        metrics = {
            **actor_metrics,
            "update_passes": jnp.asarray(cfg.update_iters),
            "reward_critic_loss": critic_losses[1],
            "cost_critic_loss": critic_losses[2],
            "policy_std": self._policy_std(params),
        }
        return new_state, metrics

    def _train_critics(self, params, opt, data, pass_keys):
        """``update_iters`` shuffled minibatch passes of reward- and cost-critic steps."""
        cfg = self.cfg
        fields = {k: data[k] for k in ("obs", "target_r", "target_c")}
        lrs = self._per_segment(jnp.array([0.0, cfg.critic_lr, cfg.critic_lr]))

        def losses(p, mb, wmean):
            reward_loss, cost_loss = self._critic_losses(p, mb, wmean)
            return jnp.stack([jnp.zeros(()), reward_loss, cost_loss])

        def one_pass(carry, pass_key):
            params, opt = carry
            params, opt, pass_losses = self._pass(params, opt, fields, pass_key, lrs, losses)
            return (params, opt), pass_losses

        (params, opt), all_losses = jax.lax.scan(one_pass, (params, opt), pass_keys)
        return params, opt, all_losses.mean(axis=0)

    # ------------------------------------------------------------------ the actor step
    def _surrogates(self, actor: jnp.ndarray, data: dict[str, jnp.ndarray]) -> tuple[jnp.ndarray, jnp.ndarray]:
        """(reward loss -E[ratio A_r], cost surrogate E[ratio A_c]) of the actor segment."""
        mean, log_std = self._actor_from_segment(actor, data["obs"])
        ratio = jnp.exp(gaussian_log_prob(mean, log_std, data["actions"]) - data["log_probs"])
        return -jnp.mean(ratio * data["adv_r"]), jnp.mean(ratio * data["adv_c"])

    def _kl(self, actor: jnp.ndarray, data: dict[str, jnp.ndarray]) -> jnp.ndarray:
        mean, log_std = self._actor_from_segment(actor, data["obs"])
        return jnp.mean(gaussian_kl(data["old_mean"], data["old_log_std"], mean, log_std))

    def _fisher_product(self, actor: jnp.ndarray, data: dict[str, jnp.ndarray]) -> Callable[[jnp.ndarray], jnp.ndarray]:
        """v -> (F + damping I) v with F the Hessian of the mean KL(pi_k || pi) at theta_k.

        For a Gaussian policy that Hessian is the Gauss-Newton product J^T M J of the policy's
        Jacobian with the KL's curvature in (mean, log-std): 1/sigma^2 per mean output (averaged
        over samples) and 2 per log-std. The forward pass is linearised once and reused by every
        CG iteration, which is cheaper than a Hessian-vector product through the KL.
        """
        obs = data["obs"][:: self.cfg.fvp_sample_freq]
        policy = lambda theta: self._actor_from_segment(theta, obs)  # noqa: E731
        (_, log_std), jvp = jax.linearize(policy, actor)
        vjp = jax.linear_transpose(jvp, actor)
        mean_curvature = jnp.exp(-2.0 * log_std) / obs.shape[0]

        def product(v: jnp.ndarray) -> jnp.ndarray:
            d_mean, d_log_std = jvp(v)
            (fv,) = vjp((d_mean * mean_curvature, 2.0 * d_log_std))
            return fv + self.cfg.cg_damping * v

        return product

    def _actor_step(self, actor: jnp.ndarray, data: dict[str, jnp.ndarray], c: jnp.ndarray):
        cfg = self.cfg
        (reward_loss, cost_loss), (reward_grad, cost_grad) = self._surrogate_grads(actor, data)
        g, b = -reward_grad, cost_grad
        fisher = self._fisher_product(actor, data)
        x, p = jax.vmap(lambda rhs: conjugate_gradient(fisher, rhs, cfg.cg_iters))(jnp.stack([g, b]))
        problem = LinearisedProblem(g, b, x, p, q=x @ fisher(x), r=g @ p, s=b @ p, c=c)
        direction, needs_improvement, dual = self._direction(problem)
        fraction, accepted_at, kl = self._line_search(actor, direction, data, reward_loss, cost_loss, c, needs_improvement)
        step = fraction * direction
        metrics = {
            **dual,
            "kl": kl,
            "line_search_step": accepted_at,
            "step_norm": jnp.linalg.norm(step),
            "actor_loss": reward_loss,
            "cost_surrogate_grad_norm": jnp.linalg.norm(b),
        }
        return step, metrics

    def _surrogate_grads(self, actor, data):
        """Both surrogates and their gradients in one forward pass (Jacobian of a 2-vector)."""
        both = lambda theta: jnp.stack(self._surrogates(theta, data))  # noqa: E731
        values, pullback = jax.vjp(both, actor)
        reward_grad, = pullback(jnp.array([1.0, 0.0]))
        cost_grad, = pullback(jnp.array([0.0, 1.0]))
        return (values[0], values[1]), (reward_grad, cost_grad)

    def _line_search(self, actor, direction, data, reward_loss, cost_loss, c, needs_improvement):
        """First fraction decay^k (k < line_search_steps) of the direction that passes the checks.

        Returns (fraction, 1-based index of the accepted try or 0, KL of the accepted step);
        fraction 0 — no step — when every try fails.
        """
        cfg = self.cfg
        cost_slack = jnp.maximum(-c, 0.0)

        def acceptable(fraction):
            candidate = actor + fraction * direction
            new_reward_loss, new_cost_loss = self._surrogates(candidate, data)
            kl = self._kl(candidate, data)
            finite = jnp.isfinite(kl) & jnp.isfinite(new_reward_loss) & jnp.isfinite(new_cost_loss)
            improves = (reward_loss - new_reward_loss >= 0) | ~needs_improvement
            ok = finite & improves & (new_cost_loss - cost_loss <= cost_slack) & (kl <= cfg.target_kl)
            return ok, kl

        def searching(carry):
            k, accepted, _ = carry
            return ~accepted & (k < cfg.line_search_steps)

        def try_next(carry):
            k, _, _ = carry
            ok, kl = acceptable(cfg.line_search_decay**k)
            return k + 1, ok, kl

        k, accepted, kl = jax.lax.while_loop(searching, try_next, (jnp.array(0), jnp.array(False), jnp.array(0.0)))
        fraction = jnp.where(accepted, cfg.line_search_decay ** (k - 1), 0.0)
        return fraction, jnp.where(accepted, k, 0), jnp.where(accepted, kl, 0.0)
