"""Trust-region pieces against direct computations: CG vs a dense solve of the Fisher system, the
CPO dual vs a generic constrained solver, the PCPO projection onto the linearised constraint."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize

from safe_curricula.learners import learner_config, make_learner
from safe_curricula.learners.cpo import cpo_case
from safe_curricula.learners.networks import gaussian_kl
from safe_curricula.learners.trust_region import LinearisedProblem, conjugate_gradient

TARGET_KL = 0.01


def small_cpo():
    cfg = learner_config("cpo", {"hidden_sizes": [4], "steps_per_epoch": 32, "minibatch_size": 32, "cg_iters": 60})
    return make_learner("cpo", cfg, obs_dim=3, act_dim=2, total_epochs=1)


def test_fisher_product_is_the_kl_hessian_and_cg_matches_a_direct_solve():
    learner = small_cpo()
    state = learner.init(jax.random.PRNGKey(0))
    actor = learner._split(state.params)[0]
    obs = jax.random.normal(jax.random.PRNGKey(1), (32, 3))
    old_mean, old_log_std = learner._actor_from_segment(actor, obs)
    data = {"obs": obs, "old_mean": old_mean, "old_log_std": jnp.broadcast_to(old_log_std, old_mean.shape)}

    def mean_kl(theta):
        mean, log_std = learner._actor_from_segment(theta, obs)
        return jnp.mean(gaussian_kl(data["old_mean"], data["old_log_std"], mean, log_std))

    damping = learner.cfg.cg_damping
    fisher = np.asarray(jax.jit(jax.hessian(mean_kl))(actor)) + damping * np.eye(actor.size)
    product = learner._fisher_product(actor, data)
    v = jax.random.normal(jax.random.PRNGKey(2), actor.shape)
    np.testing.assert_allclose(np.asarray(jax.jit(product)(v)), fisher @ np.asarray(v), rtol=1e-4, atol=1e-5)

    rhs = jax.random.normal(jax.random.PRNGKey(3), actor.shape)
    direct = np.linalg.solve(fisher.astype(np.float64), np.asarray(rhs, dtype=np.float64))
    solved = np.asarray(jax.jit(lambda r: conjugate_gradient(product, r, iters=learner.cfg.cg_iters))(rhs))
    # CG in float32 with as many iterations as parameters (30): relative error below 1e-3
    assert np.linalg.norm(solved - direct) <= 1e-3 * np.linalg.norm(direct)


def random_problem(rng, n=5):
    m = rng.normal(size=(n, n))
    fisher = m @ m.T + 0.5 * np.eye(n)
    g, b = rng.normal(size=n), rng.normal(size=n)
    c = 0.1 * rng.normal()
    inv = np.linalg.inv(fisher)
    x, p = inv @ g, inv @ b
    lp = LinearisedProblem(*(jnp.asarray(v, jnp.float32) for v in (g, b, x, p, x @ fisher @ x, g @ p, b @ p, c)))
    return fisher, g, b, c, lp


def solve_generic(fisher, g, b, c):
    constraints = [{"type": "ineq", "fun": lambda d: -(c + b @ d)},
                   {"type": "ineq", "fun": lambda d: TARGET_KL - 0.5 * d @ fisher @ d}]
    return minimize(lambda d: -(g @ d), np.zeros(len(g)), constraints=constraints, method="SLSQP",
                    options={"ftol": 1e-12, "maxiter": 500})


def test_cpo_step_solves_the_linearised_problem_in_every_feasible_case():
    learner = make_learner("cpo", learner_config("cpo", {}), obs_dim=1, act_dim=1, total_epochs=1)
    direction = jax.jit(learner._direction)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        fisher, g, b, c, lp = random_problem(rng)
        case = int(cpo_case(lp, TARGET_KL))
        if case == 0:  # infeasible: no solution to compare with (recovery is tested on the bandit)
            continue
        seen.add(case)
        step = np.asarray(direction(lp)[0])
        reference = solve_generic(fisher, g, b, c)
        assert reference.success
        np.testing.assert_allclose(g @ step, g @ reference.x, rtol=1e-3, atol=1e-5)
        assert c + b @ step <= 1e-4
        assert 0.5 * step @ fisher @ step <= TARGET_KL * (1 + 1e-3)
    assert {1, 2, 3} <= seen


@pytest.mark.parametrize("projection", ["kl", "l2"])
def test_pcpo_projection_lands_on_the_linearised_constraint(projection):
    learner = make_learner("pcpo", learner_config("pcpo", {"projection": projection}), obs_dim=1, act_dim=1, total_epochs=1)
    direction = jax.jit(learner._direction)
    rng = np.random.default_rng(1)
    for _ in range(20):
        fisher, g, b, c, lp = random_problem(rng)
        step = np.asarray(direction(lp)[0])
        reward_step = np.sqrt(2 * TARGET_KL / float(lp.q)) * np.asarray(lp.x)
        if c + b @ reward_step <= 0:
            np.testing.assert_allclose(step, reward_step, rtol=1e-5, atol=1e-6)  # already feasible: untouched
        else:
            assert c + b @ step == pytest.approx(0.0, abs=1e-4)  # projected onto the constraint plane
