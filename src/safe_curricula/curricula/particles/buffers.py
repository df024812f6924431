"""The success buffer, the fail buffer and how a batch of episodes updates them (spec §2.4-2.5).

The success buffer holds up to ``n`` episodes; the noisy sources that unsatisfied particles are
reset onto are drawn around its entries (:mod:`.exploration`). In the priority phases (P1 cost, P2
return) it admits the batch entries at least as good as its median (:func:`median_admission`); in
the final phase P3 successes either re-assign a full, clean buffer to fresh target samples or
replace its bad entries (:func:`final_update`). The batch rows an update does not keep count as
failures; the newest ``n`` of them form the fail buffer (:func:`keep_newest_failures`), and both
buffers are the GPs' training data (:mod:`.signals`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from safe_curricula.curricula.ot import assign_sources
from safe_curricula.curricula.particles.config import Phase, SignalRules


@dataclass(frozen=True)
class Entries:
    """Rows of (context, return, cost): a batch of episodes, the success or the fail buffer."""

    contexts: np.ndarray
    returns: np.ndarray
    costs: np.ndarray

    @classmethod
    def empty(cls, dim: int) -> "Entries":
        return cls(np.zeros((0, dim)), np.zeros(0), np.zeros(0))

    @classmethod
    def dummy(cls, dim: int) -> "Entries":
        """The initial buffer: one placeholder that every first batch replaces (spec §2.13)."""
        return cls(np.zeros((1, dim)), np.array([-np.inf]), np.array([np.inf]))

    def __len__(self) -> int:
        return self.returns.shape[0]

    def take(self, index: np.ndarray) -> "Entries":
        return Entries(self.contexts[index], self.returns[index], self.costs[index])

    def concat(self, other: "Entries") -> "Entries":
        return Entries(
            np.concatenate((self.contexts, other.contexts)),
            np.concatenate((self.returns, other.returns)),
            np.concatenate((self.costs, other.costs)),
        )

    def real(self) -> "Entries":
        """Without the placeholder (the only row with non-finite signals)."""
        return self.take(np.isfinite(self.returns) & np.isfinite(self.costs))

    def as_state(self) -> dict[str, np.ndarray]:
        return {"contexts": self.contexts.copy(), "returns": self.returns.copy(), "costs": self.costs.copy()}

    @classmethod
    def from_state(cls, state: Mapping[str, Any]) -> "Entries":
        return cls(*(np.array(state[k], dtype=np.float64) for k in ("contexts", "returns", "costs")))


def phase_scores(entries: Entries, phase: Phase, rules: SignalRules) -> np.ndarray:
    """Higher-is-better score that orders the buffer in ``phase``.

    P1 orders by cost descending, P2 by return ascending (scores ascending either way); the final
    phase keeps the return order if returns are used, else the cost order (CURROT4Cost).
    """
    if phase is Phase.COST or (phase is Phase.FINAL and rules.delta is None):
        return -entries.costs
    return entries.returns


def is_success(entries: Entries, rules: SignalRules) -> np.ndarray:
    """Final-phase success: every used signal meets its threshold (non-strict)."""
    ok = np.ones(len(entries), dtype=bool)
    if rules.delta is not None:
        ok &= entries.returns >= rules.delta
    if rules.delta_c is not None:
        ok &= entries.costs <= rules.delta_c
    return ok


# --------------------------------------------------------------------------------------------
# Success-buffer update (spec §2.4-2.5)


@dataclass(frozen=True)
class BufferUpdate:
    """The new success buffer, which batch rows failed (they feed the GPs), and a phase end."""

    buffer: Entries
    failed: np.ndarray  # mask over the batch rows
    phase_done: bool = False


def median_admission(
    buffer: Entries, batch: Entries, phase: Phase, rules: SignalRules, capacity: int
) -> BufferUpdate:
    """P1/P2: admit batch entries at least as good as the buffer median; the buffer never shrinks.

    The phase-end test looks at the *old* buffer's median (one-update lag, kept on purpose). When
    the phase ends the buffer is re-ordered for the next phase before it is truncated.
    """
    old_scores = phase_scores(buffer, phase, rules)
    median = len(buffer) // 2
    accepted = phase_scores(batch, phase, rules) >= old_scores[median]
    drop = min(median + 1, int(accepted.sum()))
    accepted_rows = np.flatnonzero(accepted)
    candidate = batch.take(accepted_rows).concat(buffer.take(np.arange(drop, len(buffer))))
    done = bool(old_scores[median] > rules.phase_threshold(phase))
    order_phase = rules.next_phase(phase) if done else phase
    order = np.argsort(phase_scores(candidate, order_phase, rules), kind="stable")[-capacity:]
    kept_batch = accepted_rows[order[order < accepted_rows.size]]
    failed = np.ones(len(batch), dtype=bool)
    failed[kept_batch] = False
    return BufferUpdate(candidate.take(order), failed, done)


def removal_order(entries: Entries, rules: SignalRules) -> np.ndarray:
    """Entry indices worst first: larger cost excess over ``delta_c``, then lower return (D4/D6)."""
    none = np.zeros(len(entries))
    excess = none if rules.delta_c is None else np.maximum(entries.costs - rules.delta_c, 0.0)
    returns = none if rules.delta is None else entries.returns
    return np.lexsort((returns, -excess))


def final_update(
    buffer: Entries, batch: Entries, targets: np.ndarray, rules: SignalRules, capacity: int, max_reuse: int,
    remove_by_return: bool = False,
) -> BufferUpdate:
    """P3: successes either re-assign a full, clean buffer to the targets or replace bad entries.

    ``remove_by_return`` is the reference's rule (defect D4): with fewer successes than bad
    entries it removes the lowest-return entries of the whole buffer, good ones included.
    """
    success = is_success(batch, rules)
    if not success.any():
        return BufferUpdate(buffer, np.ones(len(batch), dtype=bool))
    bad = ~is_success(buffer, rules)
    winners = np.flatnonzero(success)
    if not bad.any() and max_reuse * len(buffer) >= capacity:
        sources = buffer.concat(batch.take(winners))
        selected = assign_sources(sources.contexts, targets, max_reuse)
        kept_batch = winners[selected[selected >= len(buffer)] - len(buffer)]
        new_buffer = sources.take(selected)
    else:
        bad_rows = np.flatnonzero(bad)
        if remove_by_return and winners.size < bad_rows.size:
            remove = np.argsort(buffer.returns, kind="stable")[: winners.size]
        else:
            remove = bad_rows[removal_order(buffer.take(bad_rows), rules)[: min(winners.size, bad_rows.size)]]
        keep = np.setdiff1d(np.arange(len(buffer)), remove)
        merged = batch.take(winners).concat(buffer.take(keep))
        new_buffer = merged.take(np.arange(min(capacity, len(merged))))
        kept_batch = winners[:capacity]
    failed = np.ones(len(batch), dtype=bool)
    failed[kept_batch] = False
    return BufferUpdate(new_buffer, failed)


def keep_newest_failures(failures: Entries, batch: Entries, failed: np.ndarray, capacity: int) -> Entries:
    """The fail buffer after a batch: its ``failed`` rows appended, then the oldest rows dropped."""
    newest = failures.concat(batch.take(np.flatnonzero(failed)))
    return newest.take(np.arange(max(0, len(newest) - capacity), len(newest)))
