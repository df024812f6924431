"""Per-sub-env accumulators of the episodes in progress, updated with array operations."""

from __future__ import annotations

from typing import Any

import numpy as np

from safe_curricula.curricula.base import EpisodeResult

SUMS = ("return", "discounted_return", "cost", "discounted_cost", "teacher_return", "teacher_cost")


class EpisodeTracker:
    """Running sums for ``num_envs`` episodes; ``pop(i)`` returns and clears sub-env ``i``'s record.

    With ``keep_trajectories`` it also records every observation and reward (for PLR).
    """

    def __init__(self, num_envs: int, gamma: float, keep_trajectories: bool) -> None:
        self.gamma = gamma
        self.keep_trajectories = keep_trajectories
        self.sums = {name: np.zeros(num_envs) for name in SUMS}
        self.discount = np.ones(num_envs)
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.success = np.zeros(num_envs, dtype=bool)
        self.observations: list[list[np.ndarray]] = [[] for _ in range(num_envs)]
        self.rewards: list[list[float]] = [[] for _ in range(num_envs)]

    def start(self, obs: np.ndarray, mask: np.ndarray) -> None:
        """Begin new episodes in the masked sub-envs, whose first observation is ``obs[mask]``."""
        for name in SUMS:
            self.sums[name][mask] = 0.0
        self.discount[mask] = 1.0
        self.length[mask] = 0
        self.success[mask] = False
        if self.keep_trajectories:
            for i in np.flatnonzero(mask):
                self.observations[i] = [obs[i].copy()]
                self.rewards[i] = []

    def step(self, obs: np.ndarray, reward: np.ndarray, info: dict[str, np.ndarray]) -> None:
        cost = info["cost"]
        self.sums["return"] += reward
        self.sums["discounted_return"] += self.discount * reward
        self.sums["cost"] += cost
        self.sums["discounted_cost"] += self.discount * cost
        self.sums["teacher_return"] += info["teacher_reward"]
        self.sums["teacher_cost"] += info["teacher_cost"]
        self.discount *= self.gamma
        self.length += 1
        self.success |= info["success"]
        if self.keep_trajectories:
            for i in range(len(reward)):
                self.observations[i].append(obs[i].copy())
                self.rewards[i].append(float(reward[i]))

    def pop(self, i: int) -> dict[str, Any]:
        record: dict[str, Any] = {name: float(values[i]) for name, values in self.sums.items()}
        record["length"] = int(self.length[i])
        record["success"] = bool(self.success[i])
        if self.keep_trajectories:
            record["observations"] = np.stack(self.observations[i])
            record["rewards"] = np.asarray(self.rewards[i])
        return record

    def state_dict(self) -> dict[str, Any]:
        state: dict[str, Any] = {"sums": dict(self.sums), "discount": self.discount, "length": self.length, "success": self.success}
        if self.keep_trajectories:
            state["observations"] = [np.stack(o) if o else np.zeros((0, 0)) for o in self.observations]
            state["rewards"] = [np.asarray(r, dtype=np.float64) for r in self.rewards]
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.sums = {name: np.asarray(state["sums"][name]).copy() for name in SUMS}
        self.discount = np.asarray(state["discount"]).copy()
        self.length = np.asarray(state["length"]).copy()
        self.success = np.asarray(state["success"]).copy()
        if self.keep_trajectories:
            self.observations = [list(o) for o in state["observations"]]
            self.rewards = [list(map(float, r)) for r in state["rewards"]]


def episode_result(record: dict[str, Any]) -> EpisodeResult:
    """The :class:`EpisodeResult` of a popped record, once its ``context`` and ``truncated`` are set."""
    return EpisodeResult(
        context=record["context"],
        success=record["success"],
        teacher_return=record["teacher_return"],
        teacher_cost=record["teacher_cost"],
        learner_return=record["return"],
        learner_discounted_return=record["discounted_return"],
        learner_cost=record["cost"],
        learner_discounted_cost=record["discounted_cost"],
        length=record["length"],
        truncated=record["truncated"],
        observations=record.get("observations"),
        rewards=record.get("rewards"),
    )
