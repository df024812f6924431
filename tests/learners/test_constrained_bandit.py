"""Every constrained learner on a one-step bandit whose constrained optimum is known in closed form.

The problem: one constant observation, a 1-D Gaussian action a ~ N(mu, sigma^2), an episode of one
step with reward -(a - 2)^2 + 2 eps (eps ~ N(0, 1), action-independent noise) and cost a + 1,
cost limit d = 1.5. Then J_c = mu + 1 and J_r = -(mu - 2)^2 - sigma^2, so the constraint binds
(the unconstrained optimum mu = 2 costs 3) and the constrained optimum is mu* = d - 1 = 0.5, with
reward -(mu* - 2)^2 = -2.25 at the mean action. (The -sigma^2 part is exploration noise that the
constraint does not touch, so reward is compared at the mean action.) The reward noise keeps the
standardised reward advantage's scale, and so the optimal multiplier, nearly independent of sigma.

"Converged" is judged on the average of the last 50 epochs' batches, the usual sense for primal-dual
methods, whose iterates circle the saddle point: mean cost within ``COST_TOL`` of the limit from
above, and reward at the mean action within ``REWARD_TOL`` of -2.25.

Budgets are tiny (512 one-step episodes per epoch, an 8-unit hidden layer) and the settings are
the spec's except: a faster actor (lr 1e-3, no decay) and multiplier (lr 0.05) for the first-order
learners so they converge in 300 epochs (multiplier lr 0.02 for FOCOPS, whose per-sample KL term
slows the actor's response), PID gains sized to this cost scale, and the cost window set to one
epoch. FOCOPS keeps the spec's multiplier bound of 2 (the optimum here is about 1.5).
"""

from __future__ import annotations

import numpy as np
import pytest

import jax

from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.learners import learner_config, make_learner
from safe_curricula.learners.rollout import RolloutBuffer

N = 512
LIMIT = 1.5
OPTIMAL_MEAN = LIMIT - 1.0
OPTIMAL_REWARD = -((OPTIMAL_MEAN - 2.0) ** 2)
COST_TOL = 0.15
REWARD_TOL = 0.6  # |mu - 0.5| <~ 0.2
COMMON = {"hidden_sizes": [8], "steps_per_epoch": N, "minibatch_size": 128, "update_iters": 4,
          "cost_window": N, "cost_limit": LIMIT}
FIRST_ORDER = {"actor_lr": 1e-3, "actor_lr_decay": False}
SETTINGS = {
    "ppo_lag": ("ppo_lag", {**FIRST_ORDER, "lagrange_lr": 0.05}, 300),
    "pid_lag": ("pid_lag", {**FIRST_ORDER, "pid_kp": 2.0, "pid_ki": 0.1, "pid_kd": 0.0, "pid_p_ema": 0.0, "pid_d_ema": 0.0}, 300),
    "focops": ("focops", {**FIRST_ORDER, "lagrange_lr": 0.02}, 300),
    "cpo": ("cpo", {}, 60),
    "pcpo": ("pcpo", {}, 60),
    # unconstrained PPO: PPO-Lag whose limit is never reached, so lambda stays clamped at 0
    "ppo": ("ppo_lag", {**FIRST_ORDER, "cost_limit": 100.0}, 60),
}


def bandit_epoch(learner, state, rng, cost_offset=1.0):
    """One epoch of N one-step episodes; returns the new state, the update's metrics, mean cost."""
    state, out = learner.act(state, np.zeros((N, 1), np.float32))
    action = out.action[:, 0]
    cost = action + cost_offset
    buf = RolloutBuffer.allocate(1, N, 1, 1)
    buf.obs[0], buf.actions[0], buf.log_probs[0] = out.norm_obs, out.action, out.log_prob
    buf.reward_values[0], buf.cost_values[0] = out.reward_value, out.cost_value
    buf.rewards[0] = -((action - 2.0) ** 2) + 2.0 * rng.normal(size=N)
    buf.costs[0] = cost
    buf.episode_ends[0] = True  # terminated: successor values stay 0
    state, metrics = learner.update(state, buf, cost.tolist())
    return state, metrics, float(cost.mean())


def build(setting):
    name, overrides, epochs = SETTINGS[setting]
    cfg = learner_config(name, {**COMMON, **overrides})
    learner = make_learner(name, cfg, 1, 1, epochs)
    return learner, learner.init(jax.random.PRNGKey(0)), epochs


@pytest.fixture(scope="module")
def runs():
    """Each learner's training history on the bandit, computed once for all tests."""
    histories = {}
    for setting in SETTINGS:
        learner, state, epochs = build(setting)
        rng = np.random.default_rng(0)
        costs, metrics = [], []
        for _ in range(epochs):
            state, m, cost = bandit_epoch(learner, state, rng)
            costs.append(cost)
            metrics.append(m)
        histories[setting] = {"costs": np.array(costs), "metrics": metrics, "learner": learner, "state": state}
    return histories


@pytest.mark.parametrize("setting", ["ppo_lag", "pid_lag", "focops", "cpo", "pcpo"])
def test_learner_converges_to_the_constrained_optimum(runs, setting):
    late_cost = runs[setting]["costs"][-50:].mean()
    late_reward = -((late_cost - 1.0 - 2.0) ** 2)  # reward at the mean action, mean action = cost - 1
    assert late_cost <= LIMIT + COST_TOL
    assert abs(late_reward - OPTIMAL_REWARD) <= REWARD_TOL


def test_unconstrained_ppo_exceeds_the_limit(runs):
    assert runs["ppo"]["costs"][-10:].mean() > LIMIT + 0.5


def test_pid_overshoots_less_than_the_plain_lagrangian(runs):
    """Same problem, seeds and actor: PID's peak violation is well below PPO-Lag's."""
    pid_overshoot = runs["pid_lag"]["costs"].max() - LIMIT
    lag_overshoot = runs["ppo_lag"]["costs"].max() - LIMIT
    assert pid_overshoot < 0.6 * lag_overshoot


@pytest.mark.parametrize("setting", ["cpo", "pcpo"])
def test_trust_region_steps_stay_within_the_target_kl(runs, setting):
    target = runs[setting]["learner"].cfg.target_kl
    kls = np.array([m["kl"] for m in runs[setting]["metrics"]])
    accepted = np.array([m["line_search_step"] for m in runs[setting]["metrics"]])
    assert kls.max() <= target + 1e-6
    assert (accepted > 0).mean() > 0.8  # the search does find steps, and not only tiny ones
    assert kls[accepted == 1].size == 0 or kls[accepted == 1].max() > 0.3 * target


def test_cpo_recovery_step_reduces_cost_when_infeasible(runs):
    """Shift the cost by +2 so the trained policy (mu ~ 0.5, cost ~ 3.5 > 1.5) is far outside the
    constraint: CPO must take the pure cost-reducing recovery step (case 0) until cost falls."""
    learner, state = runs["cpo"]["learner"], runs["cpo"]["state"]
    rng = np.random.default_rng(1)
    costs, cases = [], []
    for _ in range(6):
        state, metrics, cost = bandit_epoch(learner, state, rng, cost_offset=3.0)
        costs.append(cost)
        cases.append(metrics["optim_case"])
    assert set(cases) == {0}
    # each recovery step moves the mean by about sqrt(2 target_kl) sigma (~0.02 here): a steady fall,
    # well above the batch mean's noise (~0.007)
    assert all(b < a + 0.01 for a, b in zip(costs, costs[1:]))
    assert costs[-1] < costs[0] - 0.05


@pytest.mark.parametrize("setting", ["pid_lag", "focops", "cpo", "pcpo"])
def test_state_survives_a_checkpoint_round_trip_bit_exactly(runs, setting):
    """The loop checkpoints the state as a state dict and restores it into a fresh ``init``: the
    restored learner must continue exactly as the original (multiplier memory included)."""
    learner, state = runs[setting]["learner"], runs[setting]["state"]
    restored = ckpt.pytree_from_plain(learner.init(jax.random.PRNGKey(7)), ckpt.pytree_to_plain(state))
    a, _, _ = bandit_epoch(learner, state, np.random.default_rng(2))
    b, _, _ = bandit_epoch(learner, restored, np.random.default_rng(2))
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
