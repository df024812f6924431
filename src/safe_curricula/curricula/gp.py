"""A small exact Gaussian-process regressor: the return and cost estimators of the particle teachers.

Zero mean, ``k(x, x') = s2 exp(-||x - x'||^2 / (2 l^2))`` with one isotropic lengthscale on raw
(unnormalised) contexts, Gaussian noise ``sn2 >= 1e-4``. Hyper-parameters live as softplus-raw
values that are warm-started across fits; every fit takes a few Adam steps on the mean negative
marginal log-likelihood with analytic gradients (spec curricula.md §2.7, §10.2). This replaces the
reference's gpytorch model with the same parameterisation, in float64.

:class:`GPOptions` holds optional departures from the reference model (all off by default, which
reproduces it bit for bit): a lengthscale floor, and centring or standardising the targets (a
constant mean equal to the data mean, so far from the data the estimate reverts to the average
outcome rather than to 0). They exist because the reference's lengthscale collapses to a few
hundredths of the context range on Safety-Maze, which freezes the particle curricula.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Callable, TypeVar

import numpy as np
from scipy.linalg import LinAlgError, blas, lapack, solve_triangular
from threadpoolctl import ThreadpoolController

#: noise-variance floor of the Gaussian likelihood (gpytorch's GreaterThan(1e-4) constraint).
NOISE_FLOOR = 1e-4
#: diagonal jitter retried when a Cholesky factorisation fails (gpytorch's schedule from 0.1).
JITTER_SCHEDULE = (0.0, 0.1, 1.0, 10.0)
#: kernel values below exp(-UNDERFLOW_EXPONENT) are set to 0: they are far below the precision of
#: any sum they enter, and as subnormal floats they slow the factorisation down up to 10x.
UNDERFLOW_EXPONENT = 300.0
UNDERFLOW_VALUE = float(np.exp(-UNDERFLOW_EXPONENT))
#: block size below which LAPACK inverts a triangular block directly.
TRIANGULAR_LEAF = 64


F = TypeVar("F", bound=Callable[..., Any])


@functools.cache
def _blas_controller() -> ThreadpoolController:
    return ThreadpoolController()


def single_threaded_blas(func: F) -> F:
    """Run ``func`` with one BLAS thread.

    The matrices here are at most a few hundred rows: threading never pays off, and when the
    learner keeps the other cores busy a multi-threaded OpenBLAS runs them ~100x slower.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with _blas_controller().limit(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def softplus(raw: np.ndarray) -> np.ndarray:
    return np.logaddexp(0.0, raw)


def sigmoid(raw: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * raw))


def squared_distances(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Pairwise ``||x_i - y_j||^2`` (clamped at 0 against round-off of the expanded form)."""
    sq = np.sum(x * x, axis=1)[:, None] + np.sum(y * y, axis=1)[None, :]
    sq -= 2.0 * x @ y.T  # in place: the same operations in the same order, two temporaries fewer
    return np.maximum(sq, 0.0, out=sq)


def unit_kernel(sq_dist: np.ndarray, lengthscale: float) -> np.ndarray:
    """``exp(-sq_dist / (2 l^2))`` with negligible (would-be subnormal) values flushed to zero.

    The flush costs two passes over the matrix; when no exponent reaches the underflow range
    (lengthscales long against the data's spread, as the fits on Safety-Maze end up) it would
    change nothing, so one pass that finds the smallest exponent decides whether to take them.
    """
    kernel = sq_dist * (-0.5 / lengthscale**2)
    if kernel.size and kernel.min() > 1.0 - UNDERFLOW_EXPONENT:
        return np.exp(kernel, out=kernel)  # every value is at least exp(-299): nothing to flush
    np.maximum(kernel, -UNDERFLOW_EXPONENT, out=kernel)
    np.exp(kernel, out=kernel)
    kernel *= kernel > UNDERFLOW_VALUE  # x * 1 = x, x * 0 = 0: 5x faster than a boolean-mask assignment
    return kernel


#: target transforms of :class:`GPOptions`.
TARGET_TRANSFORMS = ("none", "center", "standardise")


@dataclass(frozen=True)
class GPOptions:
    """Optional changes to the reference GP; the defaults are the reference model.

    ``lengthscale_floor`` > 0 parameterises ``l = floor + softplus(raw)`` so the fitted estimate
    cannot become narrower than the floor. ``target_transform``: ``"center"`` subtracts the data
    mean (a constant prior mean), ``"standardise"`` also divides by the data's standard deviation.
    ``fit_points`` > 0 takes the hyper-parameter steps on at most that many of the training points,
    evenly strided through them (deterministic, and spread over every buffer the data joins); the
    posterior still conditions on all of them. Each step costs O(n^3), so at 400 points a limit of
    200 makes the steps about 5x cheaper (a speed revision: it changes the fitted parameters).
    """

    lengthscale_floor: float = 0.0
    target_transform: str = "none"
    fit_points: int = 0

    def __post_init__(self) -> None:
        if self.lengthscale_floor < 0:
            raise ValueError("lengthscale_floor must be >= 0")
        if self.fit_points < 0:
            raise ValueError("fit_points must be >= 0")
        if self.target_transform not in TARGET_TRANSFORMS:
            raise ValueError(f"target_transform must be one of {', '.join(TARGET_TRANSFORMS)}")

    def normalise(self, targets: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(normalised, offset, scale)`` with ``targets = offset + scale * normalised``.

        Without a transform the targets come back as they are (not divided by 1), so the reference
        model stays bit for bit.
        """
        if self.target_transform == "none" or targets.size == 0:
            return targets, 0.0, 1.0
        offset = float(np.mean(targets))
        spread = float(np.std(targets)) if self.target_transform == "standardise" else 1.0
        scale = spread if spread > 1e-12 else 1.0
        return (targets - offset) / scale, offset, scale


@dataclass(frozen=True)
class Hyperparameters:
    """Constrained values of the raw parameter vector ``(raw lengthscale, raw scale, raw noise)``."""

    lengthscale: float
    outputscale: float
    noise: float

    @classmethod
    def from_raw(cls, raw: np.ndarray, lengthscale_floor: float = 0.0) -> "Hyperparameters":
        length, scale, noise = softplus(raw)
        return cls(float(lengthscale_floor + length), float(scale), float(NOISE_FLOOR + noise))


def kernel_matrix(unit: np.ndarray, hp: Hyperparameters) -> np.ndarray:
    """``K = s2 E + sn2 I`` from the unit kernel ``E`` of the training inputs."""
    kernel = unit * hp.outputscale
    kernel.flat[:: kernel.shape[0] + 1] += hp.noise
    return kernel


def _cholesky(k: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor of ``k + jitter I`` with the smallest jitter of the schedule that works."""
    for jitter in JITTER_SCHEDULE:
        jittered = k if jitter == 0.0 else k + jitter * np.eye(k.shape[0])
        factor, info = lapack.dpotrf(jittered, lower=1, clean=1)
        if info == 0:
            return factor
    raise LinAlgError("GP kernel matrix is not positive definite even with jitter 10")


def _triangular_inverse(lower: np.ndarray) -> np.ndarray:
    """Inverse of a lower-triangular matrix by 2x2 block recursion.

    ``[[A, 0], [C, B]]^-1 = [[A^-1, 0], [-B^-1 C A^-1, B^-1]]`` puts nearly all the work in matrix
    products; LAPACK's ``trtri`` / ``potri`` run 4-6x slower at the sizes used here (<= 400).
    """
    n = lower.shape[0]
    if n <= TRIANGULAR_LEAF:
        inverse, info = lapack.dtrtri(lower, lower=1)
        if info != 0:
            raise LinAlgError("singular Cholesky factor")
        return inverse
    half = n // 2
    top, bottom = _triangular_inverse(lower[:half, :half]), _triangular_inverse(lower[half:, half:])
    inverse = np.zeros_like(lower)
    inverse[:half, :half] = top
    inverse[half:, half:] = bottom
    inverse[half:, :half] = -(bottom @ (lower[half:, :half] @ top))
    return inverse


def _trace_of_product(inv_lower: np.ndarray, sym: np.ndarray) -> float:
    """``tr(K^-1 S)`` for symmetric ``S`` from the lower triangle of ``K^-1`` (upper part zero).

    Both matrices are read in memory order without copies; pairing an entry with its mirror
    image when the layouts differ is harmless because ``S`` is symmetric.
    """
    total = np.dot(inv_lower.ravel(order="K"), sym.ravel(order="K"))
    return float(2.0 * total - np.dot(np.diag(inv_lower), np.diag(sym)))


def _neg_mll_gradient(raw: np.ndarray, sq_dist: np.ndarray, y: np.ndarray, lengthscale_floor: float = 0.0) -> np.ndarray:
    """Gradient of the mean negative marginal log-likelihood w.r.t. the raw parameters.

    With ``W = K^-1 - a a^T`` (``a = K^-1 y``), ``dL/dtheta = tr(W dK/dtheta) / (2N)``. Forming
    ``K^-1`` from the Cholesky factor is the dominant cost of a fit.
    """
    hp = Hyperparameters.from_raw(raw, lengthscale_floor)
    n = y.shape[0]
    unit = unit_kernel(sq_dist, hp.lengthscale)
    factor = _cholesky(kernel_matrix(unit, hp))
    inv_lower = blas.dsyrk(1.0, _triangular_inverse(factor), trans=1, lower=1)  # K^-1 = L^-T L^-1
    weights, _ = lapack.dpotrs(factor, y, lower=1)
    unit_dist = unit * sq_dist
    w_unit = _trace_of_product(inv_lower, unit) - weights @ unit @ weights
    w_length = _trace_of_product(inv_lower, unit_dist) - weights @ unit_dist @ weights
    w_noise = np.trace(inv_lower) - weights @ weights
    grad = np.array(
        [hp.outputscale * w_length / hp.lengthscale**3, w_unit, w_noise]
    ) / (2.0 * n)
    return grad * sigmoid(raw)


class ExactGP:
    """Exact GP posterior with warm-started, Adam-trained hyper-parameters.

    ``fit`` keeps the raw parameters of the previous fit as the starting point (warm start) and
    resets the Adam moments, as the reference does with a fresh optimiser per update.
    """

    def __init__(self, adam_steps: int = 5, learning_rate: float = 0.1, options: GPOptions = GPOptions()) -> None:
        self.adam_steps = adam_steps
        self.learning_rate = learning_rate
        self.options = options
        self.raw = np.zeros(3)
        self._inputs = np.zeros((0, 0))
        self._targets = np.zeros(0)
        self._weights = np.zeros(0)
        self._factor = np.zeros((0, 0))
        self._offset, self._scale = 0.0, 1.0

    @property
    def hyperparameters(self) -> Hyperparameters:
        return Hyperparameters.from_raw(self.raw, self.options.lengthscale_floor)

    @property
    def is_fitted(self) -> bool:
        return self._targets.shape[0] > 0

    @single_threaded_blas
    def fit(self, inputs: np.ndarray, targets: np.ndarray, fit_targets: np.ndarray | None = None,
            subset: np.ndarray | None = None, sq_dist: np.ndarray | None = None) -> None:
        """Train the hyper-parameters for ``adam_steps`` steps, then condition on the data.

        ``fit_targets`` (default ``targets``): the values the hyper-parameter steps see. The
        posterior mean depends on the hyper-parameters only through the lengthscale and the ratio
        of noise to output scale, so parameters learned on a monotonically compressed copy of the
        signal still give a mean of the signal itself, with a smoothness its extremes cannot set.
        ``subset``: indices of the points the hyper-parameter steps use, chosen by the caller
        (default: ``fit_points`` of them evenly strided, see :class:`GPOptions`). ``sq_dist``:
        ``squared_distances(inputs, inputs)`` if the caller has it (two GPs fitted on the same contexts).
        """
        inputs = np.asarray(inputs, dtype=np.float64)
        targets = np.asarray(targets, dtype=np.float64)
        seen = targets if fit_targets is None else np.asarray(fit_targets, dtype=np.float64)
        normalised, _, _ = self.options.normalise(seen)
        sq_dist = squared_distances(inputs, inputs) if sq_dist is None else sq_dist
        subset = self._fit_subset(len(targets)) if subset is None else subset
        if subset is None:
            self.raw = self._adam(self.raw, sq_dist, normalised)
        else:
            self.raw = self._adam(self.raw, sq_dist[np.ix_(subset, subset)], normalised[subset])
        self._condition(inputs, targets, sq_dist)

    def _fit_subset(self, n: int) -> np.ndarray | None:
        """Indices of the points the hyper-parameter steps use (``None``: all of them)."""
        limit = self.options.fit_points
        if limit == 0 or n <= limit:
            return None
        return np.unique(np.linspace(0, n - 1, limit).round().astype(int))

    def _adam(self, raw: np.ndarray, sq_dist: np.ndarray, y: np.ndarray) -> np.ndarray:
        beta1, beta2, eps = 0.9, 0.999, 1e-8
        first, second = np.zeros_like(raw), np.zeros_like(raw)
        for step in range(1, self.adam_steps + 1):
            grad = _neg_mll_gradient(raw, sq_dist, y, self.options.lengthscale_floor)
            first = beta1 * first + (1 - beta1) * grad
            second = beta2 * second + (1 - beta2) * grad**2
            first_hat = first / (1 - beta1**step)
            second_hat = second / (1 - beta2**step)
            raw = raw - self.learning_rate * first_hat / (np.sqrt(second_hat) + eps)
        return raw

    def _condition(self, inputs: np.ndarray, targets: np.ndarray, sq_dist: np.ndarray) -> None:
        hp = self.hyperparameters
        normalised, self._offset, self._scale = self.options.normalise(targets)
        self._factor = _cholesky(kernel_matrix(unit_kernel(sq_dist, hp.lengthscale), hp))
        self._weights, _ = lapack.dpotrs(self._factor, normalised, lower=1)
        self._inputs, self._targets = inputs, targets

    @property
    def inputs(self) -> np.ndarray:
        """The training contexts of the last fit (n, d)."""
        return self._inputs

    def predict(self, points: np.ndarray, sq_dist: np.ndarray | None = None) -> np.ndarray:
        """Posterior mean at ``points`` (m, d); the prior mean before any fit.

        ``sq_dist``: ``squared_distances(points, self.inputs)`` if the caller has it already (two
        GPs trained on the same contexts share it).
        """
        points = np.atleast_2d(points)
        if not self.is_fitted:
            return np.zeros(points.shape[0])
        hp = self.hyperparameters
        if sq_dist is None:
            sq_dist = squared_distances(points, self._inputs)
        cross = unit_kernel(sq_dist, hp.lengthscale)
        return self._offset + self._scale * hp.outputscale * (cross @ self._weights)

    def std(self, points: np.ndarray, sq_dist: np.ndarray | None = None) -> np.ndarray:
        """Posterior standard deviation of the latent function (noise excluded) at ``points``.

        ``var = s2 - s2^2 e^T K^-1 e``: one triangular solve with the stored Cholesky factor per
        point, so callers ask only where the answer matters. Before any fit: the prior's.
        ``sq_dist`` as in :meth:`predict`.
        """
        points = np.atleast_2d(points)
        hp = self.hyperparameters
        if not self.is_fitted:
            return np.full(points.shape[0], np.sqrt(hp.outputscale))
        if sq_dist is None:
            sq_dist = squared_distances(points, self._inputs)
        cross = hp.outputscale * unit_kernel(sq_dist, hp.lengthscale)
        solved = solve_triangular(self._factor, cross.T, lower=True, check_finite=False)
        variance = np.maximum(hp.outputscale - np.einsum("ij,ij->j", solved, solved), 0.0)
        return self._scale * np.sqrt(variance)

    @property
    def prior_std(self) -> float:
        """Upper bound of :meth:`std` anywhere (the prior's standard deviation)."""
        return self._scale * float(np.sqrt(self.hyperparameters.outputscale))

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Input gradient of the posterior mean, ``s2 sum_j w_j e_j (x_j - x) / l^2`` (m, d)."""
        points = np.atleast_2d(points)
        if not self.is_fitted:
            return np.zeros_like(points)
        hp = self.hyperparameters
        weighted = unit_kernel(squared_distances(points, self._inputs), hp.lengthscale) * self._weights[None, :]
        toward = weighted @ self._inputs - np.sum(weighted, axis=1, keepdims=True) * points
        return self._scale * hp.outputscale * toward / hp.lengthscale**2

    def state_dict(self) -> dict[str, Any]:
        return {"raw": self.raw.copy(), "inputs": self._inputs.copy(), "targets": self._targets.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore parameters and data; the posterior is recomputed (deterministically) from them."""
        self.raw = np.asarray(state["raw"], dtype=np.float64).copy()
        inputs = np.asarray(state["inputs"], dtype=np.float64)
        targets = np.asarray(state["targets"], dtype=np.float64)
        if targets.shape[0] == 0:
            self._inputs, self._targets, self._weights = inputs, targets, np.zeros(0)
            self._factor = np.zeros((0, 0))
            return
        self._condition(inputs.copy(), targets.copy(), squared_distances(inputs, inputs))
