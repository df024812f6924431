"""Optimal-transport pieces of the particle teachers: displacements and the buffer assignment.

* Particle displacement (spec curricula.md §2.10): for two equal-size uniform point clouds the exact
  OT plan under squared Euclidean cost is a permutation, found by ``linear_sum_assignment``
  (identical to POT's ``ot.emd``). An entropic alternative (POT Sinkhorn with barycentric
  projection) stands in for the reference's geomloss gradient when ``sinkhorn_reg > 0``.
* Success-buffer assignment (§2.5): each target gets one distinct source copy, each source is used
  at most ``max_reuse`` times, cost = *Euclidean* (not squared) distance. The constraint matrix is
  totally unimodular, so a rectangular linear assignment solves the reference's MIP exactly.
"""

from __future__ import annotations

import warnings

import numpy as np
import ot
from scipy.optimize import linear_sum_assignment

from safe_curricula.curricula.gp import squared_distances


def exact_ot_partners(sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Permutation ``sigma`` minimising ``sum_i ||sources_i - targets_sigma(i)||^2`` (equal sizes)."""
    _, columns = linear_sum_assignment(squared_distances(sources, targets))
    return columns


def exact_ot_plan(sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Exact OT plan between uniform clouds (POT ``emd``) under the cost ``||x - y||^2 / 2``."""
    uniform_s = np.full(sources.shape[0], 1.0 / sources.shape[0])
    uniform_t = np.full(targets.shape[0], 1.0 / targets.shape[0])
    return ot.emd(uniform_s, uniform_t, 0.5 * squared_distances(sources, targets))


def sinkhorn_projection(sources: np.ndarray, targets: np.ndarray, reg: float) -> np.ndarray:
    """Entropic barycentric projection ``n * pi @ targets`` of each source.

    Epsilon scaling (as geomloss's ``scaling``) makes the reference's tiny regularisation
    (``blur^2 = 1e-4`` on ``||x - y||^2 / 2``) converge on context-scale costs without underflow.
    POT's inner loop warns about non-convergence even when the marginals are met to ~1e-9, so
    that warning is silenced here (the tests check the marginals).
    """
    n = sources.shape[0]
    uniform_s = np.full(n, 1.0 / n)
    uniform_t = np.full(targets.shape[0], 1.0 / targets.shape[0])
    cost = 0.5 * squared_distances(sources, targets)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Sinkhorn did not converge")
        plan = ot.sinkhorn(uniform_s, uniform_t, cost, reg, method="sinkhorn_epsilon_scaling")
    return n * plan @ targets


def ot_displacement(sources: np.ndarray, targets: np.ndarray, sinkhorn_reg: float = 0.0) -> np.ndarray:
    """Displacement ``D_i`` moving each source particle onto its OT partner among ``targets``.

    ``sinkhorn_reg == 0`` uses the exact permutation; a positive value the entropic projection.
    """
    if sinkhorn_reg > 0.0:
        return sinkhorn_projection(sources, targets, sinkhorn_reg) - sources
    return targets[exact_ot_partners(sources, targets)] - sources


def assign_sources(sources: np.ndarray, targets: np.ndarray, max_reuse: int) -> np.ndarray:
    """Sorted indices of the sources that the optimal capacitated assignment to ``targets`` uses.

    Rows are tiled ``max_reuse`` times so that one source may serve several targets; needs
    ``max_reuse * len(sources) >= len(targets)``.
    """
    n_sources = sources.shape[0]
    if max_reuse * n_sources < targets.shape[0]:
        raise ValueError(f"{n_sources} sources x {max_reuse} reuses cannot cover {targets.shape[0]} targets")
    distances = np.sqrt(squared_distances(sources, targets))
    rows, _ = linear_sum_assignment(np.tile(distances, (max_reuse, 1)))
    return np.unique(rows % n_sources)
