"""Rules that set the cost multiplier lambda of the first-order learners, once per epoch, from J_c.

Both rules see the same signal, J_c = mean undiscounted episode cost over the last ``cost_window``
episodes, and run inside the jitted update before the policy steps (experiments.md §2.1.4):

- :class:`AdamMultiplier` — OmniSafe's Lagrange: an Adam step on the loss -lambda (J_c - d), then
  lambda clamped to [0, upper]. Being pure integral control with momentum, it overshoots the
  limit and oscillates around it.
- :class:`PIDMultiplier` — PID-Lagrangian (Stooke et al., 2020; OmniSafe's ``PIDLagrangian``):
  lambda = max(0, Kp e_p + I + Kd max(0, J_d - J_d[t - delay])), with the integral clamped at 0
  (anti-windup) and optional EMAs on the error (e_p) and on the cost (J_d). The proportional and
  derivative terms react to a cost that is still rising before the integral has caught up, which
  damps the overshoot.

Their configs are dataclass mixins, so a learner's config is flat (``lagrange_lr=...`` or
``pid_kp=...`` on the command line) and holds only the fields its rule reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import flax.struct
import jax.numpy as jnp
import optax

from safe_curricula.config_util import check


@dataclass(frozen=True)
class LagrangeConfig:
    """Mixin: the Adam multiplier's settings (§2.3; FOCOPS bounds lambda at 2.0)."""

    lagrange_lr: float = 0.035
    lagrange_upper: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check(self.lagrange_lr > 0, "lagrange_lr", "must be > 0")
        check(self.lagrange_upper is None or self.lagrange_upper > 0, "lagrange_upper", "must be > 0 or null")


@dataclass(frozen=True)
class PIDConfig:
    """Mixin: PID gains and filters; defaults are OmniSafe's CPPOPID settings.

    ``pid_p_ema`` / ``pid_d_ema`` are the EMA coefficients on the cost error and on the cost (0
    turns a filter off); the derivative compares the filtered cost with its value
    ``pid_d_delay`` epochs ago. ``pid_penalty_max`` caps lambda.
    """

    pid_kp: float = 0.1
    pid_ki: float = 0.01
    pid_kd: float = 0.01
    pid_d_delay: int = 10
    pid_p_ema: float = 0.95
    pid_d_ema: float = 0.95
    pid_penalty_max: float = 100.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check(min(self.pid_kp, self.pid_ki, self.pid_kd) >= 0, "pid_kp/pid_ki/pid_kd", "must be >= 0")
        check(self.pid_d_delay >= 1, "pid_d_delay", "must be >= 1")
        check(0 <= self.pid_p_ema < 1 and 0 <= self.pid_d_ema < 1, "pid_p_ema/pid_d_ema", "must be in [0, 1)")
        check(self.pid_penalty_max > 0, "pid_penalty_max", "must be > 0")


class AdamMultiplier:
    """lambda <- clip(lambda + Adam(-(J_c - d)), 0, upper)."""

    def __init__(self, init: float, cfg: LagrangeConfig, cost_limit: float) -> None:
        self.start, self.cost_limit = init, cost_limit
        self.upper = jnp.inf if cfg.lagrange_upper is None else cfg.lagrange_upper
        self.tx = optax.adam(cfg.lagrange_lr)

    def init(self):
        multiplier = jnp.asarray(self.start, dtype=jnp.float32)
        return multiplier, self.tx.init(multiplier)

    def step(self, multiplier: jnp.ndarray, opt, mean_cost: jnp.ndarray):
        grad = -(mean_cost - self.cost_limit)
        updates, opt = self.tx.update(grad, opt, multiplier)
        return jnp.clip(multiplier + updates, 0.0, self.upper), opt


@flax.struct.dataclass
class PIDMemory:
    """The controller's state: integral, filtered error and cost, and the filtered-cost history."""

    integral: jnp.ndarray
    error: jnp.ndarray
    cost: jnp.ndarray
    past_costs: jnp.ndarray  # filtered cost of the last `pid_d_delay` epochs, oldest first


class PIDMultiplier:
    """lambda = clip(Kp e_p + I + Kd max(0, J_d - J_d[t - delay]), 0, penalty_max)."""

    def __init__(self, init: float, cfg: PIDConfig, cost_limit: float) -> None:
        self.start, self.cfg, self.cost_limit = init, cfg, cost_limit

    def init(self):
        zero = jnp.zeros((), dtype=jnp.float32)
        memory = PIDMemory(jnp.asarray(self.start, dtype=jnp.float32), zero, zero, jnp.zeros(self.cfg.pid_d_delay))
        return jnp.asarray(self.start, dtype=jnp.float32), memory

    def step(self, multiplier: jnp.ndarray, memory: PIDMemory, mean_cost: jnp.ndarray):
        cfg = self.cfg
        error = mean_cost - self.cost_limit
        integral = jnp.maximum(0.0, memory.integral + cfg.pid_ki * error)
        filtered_error = cfg.pid_p_ema * memory.error + (1 - cfg.pid_p_ema) * error
        filtered_cost = cfg.pid_d_ema * memory.cost + (1 - cfg.pid_d_ema) * mean_cost
        derivative = jnp.maximum(0.0, filtered_cost - memory.past_costs[0])
        output = cfg.pid_kp * filtered_error + integral + cfg.pid_kd * derivative
        past = jnp.concatenate([memory.past_costs[1:], filtered_cost[None]])
        memory = PIDMemory(integral, filtered_error, filtered_cost, past)
        return jnp.clip(output, 0.0, cfg.pid_penalty_max).astype(jnp.float32), memory
