"""Constrained RL learners behind one interface (``init`` / ``act`` / ``values`` / ``policy`` / ``update``).

The registry maps a learner name to its config dataclass and class, so the experiment loop builds
any learner from a name plus a mapping of overrides.

A learner's *revision* versions its default behaviour, as a curriculum preset's does: it enters
the run's config hash (``learner_revision``), so a run of changed defaults never takes an old run
directory for its own. Revision 1 is OmniSafe 0.5.0's learner (its initialisation, a J_c window of
50, sub-envs out of lockstep; :class:`~safe_curricula.learners.base.ActorCriticConfig`).
``ppo_lag_r0`` is PPO-Lagrangian as it was before (He-uniform, window 100, lockstep): a *preset*
of ``ppo_lag`` whose ``fixed`` settings apply over the env preset's, below the user's overrides.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Mapping

from safe_curricula.config_util import build_dataclass
from safe_curricula.errors import ConfigError
from safe_curricula.learners.cpo import CPO, CPOConfig
from safe_curricula.learners.focops import FOCOPS, FOCOPSConfig
from safe_curricula.learners.pcpo import PCPO, PCPOConfig
from safe_curricula.learners.pid_lag import PIDLagConfig, PIDLagrangian
from safe_curricula.learners.ppo_lag import PPOLagConfig, PPOLagrangian


#: the settings of revision 0, before the learner matched OmniSafe's (see the module doc)
REVISION_0 = {"weight_init": "he_uniform", "cost_window": 100, "stagger_starts": False}


@dataclass(frozen=True)
class LearnerEntry:
    """A learner name: its config and class, its revision and, for a preset, its base and settings.

    ``base``: the learner whose section of an env preset (``learner_defaults``) the preset uses;
    ``fixed``: the settings that make the preset, applied over that section.
    """

    name: str
    summary: str
    config_cls: type
    learner_cls: type
    revision: int = 1
    base: str = ""
    fixed: Mapping[str, Any] = field(default_factory=dict)

    @property
    def preset_section(self) -> str:
        return self.base or self.name


LEARNERS: dict[str, LearnerEntry] = {
    "ppo_lag": LearnerEntry("ppo_lag", "PPO-Lagrangian (the paper's learner; OmniSafe PPOLag)", PPOLagConfig, PPOLagrangian),
    "pid_lag": LearnerEntry("pid_lag", "PID-Lagrangian (Stooke et al. 2020): PPO-Lag with a PID multiplier", PIDLagConfig, PIDLagrangian),
    "focops": LearnerEntry("focops", "FOCOPS (Zhang et al. 2020): first-order fit to the policy-space optimum", FOCOPSConfig, FOCOPS),
    "cpo": LearnerEntry("cpo", "CPO (Achiam et al. 2017): trust-region step from the CMDP dual", CPOConfig, CPO),
    "pcpo": LearnerEntry("pcpo", "PCPO (Yang et al. 2020): reward trust-region step, then projection", PCPOConfig, PCPO),
    "ppo_lag_r0": LearnerEntry("ppo_lag_r0", "PPO-Lagrangian revision 0: He-uniform init, J_c window 100, lockstep sub-envs",
                               PPOLagConfig, PPOLagrangian, revision=0, base="ppo_lag", fixed=REVISION_0),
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
