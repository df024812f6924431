"""Constrained RL learners behind one interface (``init`` / ``act`` / ``values`` / ``policy`` / ``update``).

The registry maps a learner name to its config dataclass and class, so the experiment loop builds
any learner from a name plus a mapping of overrides.

A learner's *revision* versions its default behaviour, as a curriculum preset's does: it enters
the run's config hash (``learner_revision``), so a run of changed defaults never takes an old run
directory for its own. Revision 1 is OmniSafe 0.5.0's learner (its initialisation, a J_c window of
50, sub-envs out of lockstep; :class:`~safe_curricula.learners.base.ActorCriticConfig`).
``ppo_lag@0`` is PPO-Lagrangian as it was before (He-uniform, window 100, lockstep): a former
revision whose ``fixed`` settings apply over the env preset's, below the user's overrides. Its
runs were once made as ``ppo_lag_r0``, a name that still works for one release.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping

from safe_curricula.config_util import build_dataclass, split_spelling
from safe_curricula.errors import ConfigError, DeprecatedNameWarning
from safe_curricula.learners.cpo import CPO, CPOConfig
from safe_curricula.learners.focops import FOCOPS, FOCOPSConfig
from safe_curricula.learners.pcpo import PCPO, PCPOConfig
from safe_curricula.learners.pid_lag import PIDLagConfig, PIDLagrangian
from safe_curricula.learners.ppo_lag import PPOLagConfig, PPOLagrangian


#: the settings of revision 0, before the learner matched OmniSafe's (see the module doc)
REVISION_0 = {"weight_init": "he_uniform", "cost_window": 100, "stagger_starts": False}


@dataclass(frozen=True)
class LearnerEntry:
    """A learner name: its config and class, its revision, and its former revisions.

    ``fixed``: the settings that make a former revision, applied over the env preset's section of
    the learner (``learner_defaults``); ``former`` holds those revisions' entries (``NAME@REVISION``).
    """

    name: str
    summary: str
    config_cls: type
    learner_cls: type
    revision: int = 1
    fixed: Mapping[str, Any] = field(default_factory=dict)
    former: Mapping[int, "LearnerEntry"] = field(default_factory=dict)

    def config(self, values: Mapping[str, Any]) -> Any:
        """The learner's config from a mapping of its fields (errors name the bad ``learner.`` key)."""
        return build_dataclass(self.config_cls, values, prefix="learner.")


LEARNERS: dict[str, LearnerEntry] = {
    "ppo_lag": LearnerEntry("ppo_lag", "PPO-Lagrangian (the paper's learner; OmniSafe PPOLag)", PPOLagConfig, PPOLagrangian,
                            former={0: LearnerEntry("ppo_lag", "PPO-Lagrangian revision 0: He-uniform init, J_c window "
                                                    "100, lockstep sub-envs", PPOLagConfig, PPOLagrangian, revision=0,
                                                    fixed=REVISION_0)}),
    "pid_lag": LearnerEntry("pid_lag", "PID-Lagrangian (Stooke et al. 2020): PPO-Lag with a PID multiplier", PIDLagConfig, PIDLagrangian),
    "focops": LearnerEntry("focops", "FOCOPS (Zhang et al. 2020): first-order fit to the policy-space optimum", FOCOPSConfig, FOCOPS),
    "cpo": LearnerEntry("cpo", "CPO (Achiam et al. 2017): trust-region step from the CMDP dual", CPOConfig, CPO),
    "pcpo": LearnerEntry("pcpo", "PCPO (Yang et al. 2020): reward trust-region step, then projection", PCPOConfig, PCPO),
}
#: names runs were made under that no learner has now, and their spelling (deprecated for one release)
LEGACY_LEARNERS = {"ppo_lag_r0": "ppo_lag@0"}


def learner_entry(spelling: str) -> LearnerEntry:
    """The entry ``spelling`` names: ``ppo_lag``, ``ppo_lag@0``, or a legacy name (with a warning)."""
    name, revision = split_spelling(LEGACY_LEARNERS.get(spelling, spelling), "learner")
    if spelling in LEGACY_LEARNERS:
        warnings.warn(DeprecatedNameWarning(
            f"learner '{spelling}' is deprecated and goes in the next release: spell it {LEGACY_LEARNERS[spelling]} "
            "(runs made under the old name keep it)"), stacklevel=2)
    if name not in LEARNERS:
        raise ConfigError(f"unknown learner '{name}' (known: {', '.join(sorted(LEARNERS))})")
    entry = LEARNERS[name]
    if revision is None or revision == entry.revision:
        return entry
    if revision not in entry.former:
        former = ", ".join(f"{name}@{rev}" for rev in sorted(entry.former)) or "none"
        raise ConfigError(f"learner '{spelling}': '{name}' has no revision {revision} (it is revision "
                          f"{entry.revision}; former: {former})")
    return entry.former[revision]


def learner_config(name: str, values: Mapping[str, Any]) -> Any:
    return learner_entry(name).config(values)


@functools.lru_cache(maxsize=16)
def make_learner(name: str, cfg: Any, obs_dim: int, act_dim: int, total_epochs: int) -> Any:
    """Build (or reuse) a learner. Learners are stateless — their state is the pytree ``init``
    returns — so identical arguments share one instance and its compiled functions."""
    return learner_entry(name).learner_cls(cfg, obs_dim, act_dim, total_epochs)
