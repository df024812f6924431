"""CPO (Achiam, Held, Tamar & Abbeel, 2017): constrained policy optimisation.

The step solves the linearised problem of :mod:`trust_region` through its dual (Achiam et al.,
App. 10.2; OmniSafe's ``CPO._determine_case`` / ``_step_direction``):

- case 4: no cost gradient and feasible, or case 3: the whole trust region is feasible — the plain
  natural-gradient step sqrt(2 delta / q) x;
- cases 2 and 1: the constraint cuts the trust region — step (x - nu p) / lambda with the dual
  optimum (lambda, nu), lambda taken from whichever of the two dual branches scores higher;
- case 0: the linearised constraint cannot be met inside the trust region (infeasible) — the
  recovery step -sqrt(2 delta / s) p, which only reduces cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp

from safe_curricula.learners.trust_region import LinearisedProblem, TrustRegionConfig, TrustRegionLearner

EPS = 1e-8


@dataclass(frozen=True)
class CPOConfig(TrustRegionConfig):
    """CPO's settings are the shared trust-region ones (App. F.3)."""


def cpo_case(lp: LinearisedProblem, target_kl: float) -> jnp.ndarray:
    """OmniSafe's optimisation case 0-4 (see the module doc)."""
    trust_region_slack = 2 * target_kl - lp.c**2 / (lp.s + EPS)  # B: > 0 iff the constraint plane cuts the region
    feasible = lp.c < 0
    return jnp.select(
        [(lp.b @ lp.b <= 1e-6) & feasible, feasible & (trust_region_slack < 0), feasible, trust_region_slack >= 0],
        [4, 3, 2, 1], 0)


def cpo_dual(lp: LinearisedProblem, target_kl: float) -> tuple[jnp.ndarray, jnp.ndarray]:
    """The dual optimum (lambda, nu) of cases 1-2, projecting each branch's maximiser onto its range.

    The branch formulas are the textbook ones (Achiam et al., App. 10.2), which are written for the
    opposite sign of r: with the ascent gradient g and the step (x - nu p) / lambda used here they
    need r = -g.F^-1.b, otherwise the step misses the constraint. The tests check the step against
    a generic constrained solver in every feasible case.
    """
    q, r, s, c = lp.q, -lp.r, lp.s, lp.c
    a_term = q - r**2 / (s + EPS)
    b_term = 2 * target_kl - c**2 / (s + EPS)
    boundary = r / (c + EPS)
    feasible = c < 0
    low_a, high_a = jnp.where(feasible, 0.0, boundary), jnp.where(feasible, boundary, jnp.inf)
    low_b, high_b = jnp.where(feasible, boundary, 0.0), jnp.where(feasible, jnp.inf, boundary)
    project = lambda v, low, high: jnp.maximum(low, jnp.minimum(high, v))  # noqa: E731
    lam_a = project(jnp.sqrt(jnp.maximum(a_term / jnp.maximum(b_term, EPS), 0.0)), low_a, high_a)
    lam_b = project(jnp.sqrt(q / (2 * target_kl)), low_b, high_b)
    f_a = -0.5 * (a_term / (lam_a + EPS) + b_term * lam_a) - r * c / (s + EPS)
    f_b = -0.5 * (q / (lam_b + EPS) + 2 * target_kl * lam_b)
    lam = jnp.where(f_a >= f_b, lam_a, lam_b)
    return lam, jnp.maximum(0.0, lam * c - r) / (s + EPS)


class CPO(TrustRegionLearner):
    name = "cpo"

    def _direction(self, lp: LinearisedProblem):
        delta = self.cfg.target_kl
        case = cpo_case(lp, delta)
        lam_dual, nu_dual = cpo_dual(lp, delta)
        unconstrained = case >= 3
        lam = jnp.where(unconstrained, jnp.sqrt(lp.q / (2 * delta)), jnp.where(case >= 1, lam_dual, 0.0))
        nu = jnp.where(unconstrained, 0.0, jnp.where(case >= 1, nu_dual, jnp.sqrt(2 * delta / (lp.s + EPS))))
        direction = jnp.where(case >= 1, (lp.x - nu * lp.p) / (lam + EPS), -nu * lp.p)
        dual = {"optim_case": case, "lagrange_multiplier": nu, "trust_region_dual": lam}
        return direction, case >= 2, dual
