"""PLR — Prioritized Level Replay over continuous contexts (spec §5).

A buffer of up to ``buffer_size`` contexts ("levels") is scored by the positive value loss
``mean_t max(G_max - V(s_t), 0)`` ("MaxMC"), where ``V`` is PLR's *own* state-value network
(the PPO-Lagrangian learner's critic is not exposed to curricula). With probability
``replay_rate`` a level is replayed from a rank-based score distribution (temperature ``beta``)
mixed with a staleness distribution (weight ``rho``); otherwise a new context is drawn uniformly
from the whole context box. Costs are ignored.

The value network's GAE targets bootstrap from ``V(s_T)`` only when the episode was truncated and
use 0 at true termination (fix of defect D9).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

import jax
import jax.numpy as jnp
import numpy as np
import optax
from scipy.signal import lfilter

from safe_curricula.config_util import check
from safe_curricula.curricula import nets
from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.baseline_util import TASK_NAMES, PendingContexts, build_config
from safe_curricula.curricula.registry import register_builtin
from safe_curricula.errors import ConfigError, UserError

#: Tag of a handed-out context that is a new level rather than a replayed buffer slot.
NEW_LEVEL = -1


@dataclass(frozen=True)
class PLRConfig:
    """PLR hyper-parameters (spec §5.4–5.5) including the value network's training schedule."""

    replay_rate: float = 0.55
    buffer_size: int = 100
    beta: float = 0.15
    rho: float = 0.45
    value_hidden: tuple[int, ...] = (128, 128, 128)
    value_lr: float = 3e-4
    value_adam_eps: float = 1e-5
    value_epochs: int = 10
    value_minibatches: int = 32
    value_train_interval: int = 2048
    gae_lambda: float = 0.95

    def __post_init__(self) -> None:
        check(0.0 <= self.replay_rate <= 1.0, "replay_rate", "must be in [0, 1]")
        check(self.buffer_size >= 1, "buffer_size", "must be >= 1")
        check(self.beta > 0, "beta", "must be > 0")
        check(0.0 <= self.rho <= 1.0, "rho", "must be in [0, 1]")
        check(len(self.value_hidden) >= 1 and min(self.value_hidden) >= 1, "value_hidden", "needs positive widths")
        check(self.value_lr > 0, "value_lr", "must be > 0")
        check(self.value_epochs >= 1, "value_epochs", "must be >= 1")
        check(self.value_minibatches >= 1, "value_minibatches", "must be >= 1")
        check(self.value_train_interval >= 1, "value_train_interval", "must be >= 1")
        check(0.0 <= self.gae_lambda <= 1.0, "gae_lambda", "must be in [0, 1]")


PRESETS: dict[str, dict[str, Any]] = {name: {} for name in TASK_NAMES} | {"push": {"value_hidden": (256, 256)}}


def replay_distribution(scores: np.ndarray, staleness: np.ndarray, beta: float, rho: float) -> np.ndarray:
    """``(1 - rho) * P_rank + rho * P_staleness`` over the occupied slots (spec §5.2).

    The level of rank r (1 = highest score) gets ``P_rank ∝ (1/r)^(1/beta)``, computed in log space
    because ``1/beta`` is large (6.7 for beta = 0.15).
    """
    ranks = np.empty(len(scores))
    ranks[np.argsort(-scores, kind="stable")] = np.arange(1, len(scores) + 1)
    log_rank = -np.log(ranks) / beta
    rank_p = np.exp(log_rank - log_rank.max())
    rank_p /= rank_p.sum()
    total_staleness = staleness.sum()
    stale_p = staleness / total_staleness if total_staleness > 0 else np.full(len(scores), 1.0 / len(scores))
    return (1.0 - rho) * rank_p + rho * stale_p


def gae_value_targets(
    rewards: np.ndarray, values: np.ndarray, truncated: bool, gamma: float, lam: float
) -> np.ndarray:
    """GAE(lambda) advantages plus values for states ``s_0..s_{T-1}`` (D9: 0 bootstrap at termination)."""
    next_values = values[1:].copy()
    if not truncated:
        next_values[-1] = 0.0
    deltas = rewards + gamma * next_values - values[:-1]
    advantages = lfilter([1.0], [1.0, -gamma * lam], deltas[::-1])[::-1]
    return advantages + values[:-1]


@functools.partial(jax.jit, static_argnames=("model",))
def _predict(model: nets.MLP, params: Any, states: jax.Array) -> jax.Array:
    return model.apply(params, states)[:, 0]


@functools.partial(jax.jit, static_argnames=("model", "optimizer"))
def _train_step(model: nets.MLP, optimizer: optax.GradientTransformation, params: Any, opt_state: Any,
                states: jax.Array, targets: jax.Array) -> tuple[Any, Any, jax.Array]:
    def mse(p: Any) -> jax.Array:
        return jnp.mean((model.apply(p, states)[:, 0] - targets) ** 2)

    loss, grads = jax.value_and_grad(mse)(params)
    updates, opt_state = optimizer.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state, loss


class ValueFunction:
    """PLR's own state-value MLP, trained on the stored GAE targets when the curriculum says so.

    Inputs are padded to power-of-two row counts before prediction so that episodes of every length
    reuse a handful of compiled shapes.
    """

    def __init__(self, obs_dim: int, config: PLRConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.model = nets.MLP(hidden=config.value_hidden, out_dim=1)
        self.optimizer = nets.adam(config.value_lr, config.value_adam_eps)
        self.params = nets.init_params(self.model, rng, obs_dim)
        self.opt_state = self.optimizer.init(self.params)
        self.states: list[np.ndarray] = []
        self.targets: list[np.ndarray] = []
        self.last_loss = float("nan")

    def predict(self, states: np.ndarray) -> np.ndarray:
        rows = len(states)
        padded = np.zeros((max(64, 1 << (rows - 1).bit_length()), states.shape[1]), np.float32)
        padded[:rows] = states
        return np.asarray(_predict(self.model, self.params, padded), dtype=np.float64)[:rows]

    def store(self, states: np.ndarray, targets: np.ndarray) -> None:
        self.states.append(np.asarray(states, np.float32))
        self.targets.append(np.asarray(targets, np.float32))

    def train(self, rng: np.random.Generator) -> None:
        """``epochs`` passes of ``minibatches`` shuffled minibatches over the stored data, then clear it."""
        states, targets = np.concatenate(self.states), np.concatenate(self.targets)
        batch = len(states) // self.config.value_minibatches
        if batch > 0:
            for _ in range(self.config.value_epochs):
                order = rng.permutation(len(states))
                for k in range(self.config.value_minibatches):
                    rows = order[k * batch : (k + 1) * batch]
                    self.params, self.opt_state, loss = _train_step(
                        self.model, self.optimizer, self.params, self.opt_state, states[rows], targets[rows]
                    )
            self.last_loss = float(loss)
        self.states, self.targets = [], []

    def state_dict(self) -> dict[str, Any]:
        return {
            "params": nets.to_plain(self.params),
            "opt_state": nets.to_plain(self.opt_state),
            "states": [s.copy() for s in self.states],
            "targets": [t.copy() for t in self.targets],
            "last_loss": self.last_loss,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.params = nets.from_plain(self.params, state["params"])
        self.opt_state = nets.from_plain(self.opt_state, state["opt_state"])
        self.states = [np.asarray(s, np.float32) for s in state["states"]]
        self.targets = [np.asarray(t, np.float32) for t in state["targets"]]
        self.last_loss = float(state["last_loss"])


class PLRCurriculum(Curriculum):
    """Prioritized Level Replay with MaxMC scores from its own value network."""

    needs_trajectories = True

    def __init__(self, task: CurriculumTask, seed: int, config: PLRConfig) -> None:
        super().__init__(task, seed)
        self.config = config
        dim = task.space.dim
        self.levels = np.zeros((config.buffer_size, dim))
        self.scores = np.zeros(config.buffer_size)
        self.max_returns = np.zeros(config.buffer_size)
        self.staleness = np.zeros(config.buffer_size)
        self.size = 0
        self.pending = PendingContexts(dim)
        self.value = ValueFunction(task.obs_dim, config, self.rng)
        self.steps_seen = 0
        self.next_training = config.value_train_interval
        self.value_trainings = 0

    def sample(self, n: int) -> np.ndarray:
        replay = (self.rng.random(n) < self.config.replay_rate) & (self.size > 0)
        tags = np.full(n, NEW_LEVEL)
        contexts = np.empty((n, self.task.space.dim))
        contexts[~replay] = self.task.space.bounds.sample(self.rng, int((~replay).sum()))
        if replay.any():
            tags[replay] = self._replay_slots(int(replay.sum()))
            contexts[replay] = self.levels[tags[replay]]
        self.pending.add(contexts, tags)
        return contexts

    def _replay_slots(self, count: int) -> np.ndarray:
        if self.size == 1:
            return np.zeros(count, dtype=np.int64)
        probabilities = replay_distribution(
            self.scores[: self.size], self.staleness[: self.size], self.config.beta, self.config.rho
        )
        return self.rng.choice(self.size, size=count, p=probabilities)

    def observe(self, episode: EpisodeResult) -> None:
        observations, rewards = self._trajectory(episode)
        values = self.value.predict(observations)
        self.value.store(observations[:-1], gae_value_targets(
            rewards, values, episode.truncated, self.task.gamma, self.config.gae_lambda
        ))
        self.steps_seen += len(rewards)
        if self.steps_seen > self.next_training:
            self.value.train(self.rng)
            self.next_training += self.config.value_train_interval
            self.value_trainings += 1
            values = self.value.predict(observations)
        self._update_level(np.asarray(episode.context, np.float64), episode.learner_discounted_return, values)

    def _trajectory(self, episode: EpisodeResult) -> tuple[np.ndarray, np.ndarray]:
        """The episode's observations and rewards, refused in one line when missing or misshapen: a user's
        own loop records them only if it honours ``needs_trajectories``, and the value network would
        otherwise fail with an error about arrays instead of naming what to pass."""
        observations = None if episode.observations is None else np.asarray(episode.observations)
        rewards = None if episode.rewards is None else np.asarray(episode.rewards, np.float64)
        obs_dim = self.task.obs_dim
        if (observations is None or rewards is None or rewards.ndim != 1 or len(rewards) < 1
                or observations.shape != (len(rewards) + 1, obs_dim)):
            raise UserError(
                f"curriculum 'plr' learns from every step: pass EpisodeResult(observations=..., rewards=...) with "
                f"observations of shape (T+1, {obs_dim}) (context appended, final observation included) and "
                f"rewards of shape (T,), got observations {_shape(observations)} and rewards {_shape(rewards)}; "
                f"a loop records them when curriculum.needs_trajectories is True")
        return observations, rewards

    def _update_level(self, context: np.ndarray, discounted_return: float, values: np.ndarray) -> None:
        """Score the episode's level and insert / refresh it in the buffer (spec §5.3)."""
        slot = self.pending.pop(context)
        if slot is None or (slot != NEW_LEVEL and not np.allclose(self.levels[slot], context)):
            slot = NEW_LEVEL  # unknown, or its slot was overwritten while the episode ran
        if slot != NEW_LEVEL:
            self.max_returns[slot] = max(self.max_returns[slot], discounted_return)
            score = _positive_value_loss(self.max_returns[slot], values)
        else:
            score = _positive_value_loss(discounted_return, values)
            slot = self._insert(context, discounted_return, score)
        self.staleness[: self.size] += 1
        if slot != NEW_LEVEL:
            self.scores[slot] = score
            self.staleness[slot] = 0

    def _insert(self, context: np.ndarray, discounted_return: float, score: float) -> int:
        """Slot for a new level: append, replace the lowest-score level if beaten, or NEW_LEVEL."""
        if self.size < self.config.buffer_size:
            slot = self.size
            self.size += 1
        else:
            slot = int(np.argmin(self.scores))
            if score <= self.scores[slot]:
                return NEW_LEVEL
        self.levels[slot] = context
        self.max_returns[slot] = discounted_return
        return slot

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "levels": self.levels.copy(),
            "scores": self.scores.copy(),
            "max_returns": self.max_returns.copy(),
            "staleness": self.staleness.copy(),
            "size": self.size,
            "pending": self.pending.state_dict(),
            "value": self.value.state_dict(),
            "steps_seen": self.steps_seen,
            "next_training": self.next_training,
            "value_trainings": self.value_trainings,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        for name in ("levels", "scores", "max_returns", "staleness"):
            setattr(self, name, np.array(state[name], dtype=np.float64))
        self.size = int(state["size"])
        self.pending.load_state_dict(state["pending"])
        self.value.load_state_dict(state["value"])
        self.steps_seen = int(state["steps_seen"])
        self.next_training = int(state["next_training"])
        self.value_trainings = int(state["value_trainings"])

    def diagnostics(self) -> dict[str, Any]:
        occupied = self.scores[: self.size]
        return {
            "buffer_size": self.size,
            "mean_score": float(occupied.mean()) if self.size else 0.0,
            "max_score": float(occupied.max()) if self.size else 0.0,
            "value_trainings": self.value_trainings,
            "value_loss": self.value.last_loss,
            "levels": self.levels[: self.size].copy(),
            "level_scores": occupied.copy(),
        }


def _shape(array: np.ndarray | None) -> str:
    return "None" if array is None else str(tuple(array.shape))


def _positive_value_loss(target_return: float, values: np.ndarray) -> float:
    return float(np.mean(np.maximum(target_return - values, 0.0)))


@register_builtin("plr")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> PLRCurriculum:
    if task.obs_dim is None:
        raise ConfigError("curriculum 'plr' needs the task's obs_dim (observation size, context included) "
                          "for its own value network: set CurriculumTask(obs_dim=...)")
    return PLRCurriculum(task, seed, build_config(PLRConfig, PRESETS, task, params))
