"""Constrained RL learners behind one interface (``init`` / ``act`` / ``values`` / ``policy`` / ``update``).

The registry maps a learner name to its config dataclass and class, so the experiment loop builds
any learner from a name plus a mapping of overrides.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

from safe_curricula.config_util import build_dataclass
from safe_curricula.errors import ConfigError
from safe_curricula.learners.cpo import CPO, CPOConfig
from safe_curricula.learners.focops import FOCOPS, FOCOPSConfig
from safe_curricula.learners.pcpo import PCPO, PCPOConfig
from safe_curricula.learners.pid_lag import PIDLagConfig, PIDLagrangian
from safe_curricula.learners.ppo_lag import PPOLagConfig, PPOLagrangian


@dataclass(frozen=True)
class LearnerEntry:
    name: str
    summary: str
    config_cls: type
    learner_cls: type


LEARNERS: dict[str, LearnerEntry] = {
    "ppo_lag": LearnerEntry("ppo_lag", "PPO-Lagrangian (the paper's learner; OmniSafe PPOLag)", PPOLagConfig, PPOLagrangian),
    "pid_lag": LearnerEntry("pid_lag", "PID-Lagrangian (Stooke et al. 2020): PPO-Lag with a PID multiplier", PIDLagConfig, PIDLagrangian),
    "focops": LearnerEntry("focops", "FOCOPS (Zhang et al. 2020): first-order fit to the policy-space optimum", FOCOPSConfig, FOCOPS),
    "cpo": LearnerEntry("cpo", "CPO (Achiam et al. 2017): trust-region step from the CMDP dual", CPOConfig, CPO),
    "pcpo": LearnerEntry("pcpo", "PCPO (Yang et al. 2020): reward trust-region step, then projection", PCPOConfig, PCPO),
}


def learner_entry(name: str) -> LearnerEntry:
    if name not in LEARNERS:
        raise ConfigError(f"unknown learner '{name}' (known: {', '.join(sorted(LEARNERS))})")
    return LEARNERS[name]


def learner_config(name: str, values: Mapping[str, Any]) -> Any:
    return build_dataclass(learner_entry(name).config_cls, values, prefix="learner.")


@functools.lru_cache(maxsize=16)
def make_learner(name: str, cfg: Any, obs_dim: int, act_dim: int, total_epochs: int) -> Any:
    """Build (or reuse) a learner. Learners are stateless — their state is the pytree ``init``
    returns — so identical arguments share one instance and its compiled functions."""
    return learner_entry(name).learner_cls(cfg, obs_dim, act_dim, total_epochs)
