"""Learner revision 1 (OmniSafe 0.5.0's PPOLag) and revision 0 kept as ``ppo_lag@0``, bit for bit.

``data/ppo_lag_r0_fingerprint.json`` holds the metrics and evaluation rows of two tiny runs
(Safety-Maze and Safety-Goal, three iterations each) made with the package *before* revision 1
existed. ``ppo_lag@0`` (once ``ppo_lag_r0``) must reproduce them exactly; the new default must not.
Rows to the last digit belong to a numeric environment too: a fresh install (jax 0.10.2, mujoco
4.2.0, numpy 2.4.6) moved the Goal rows' physics and the learner's float32 loss diagnostics, so
they were recorded again from commit 03f15599, whose ``ppo_lag@0`` had reproduced the old rows,
and today's code gives the same ones. Re-record them the same way, never from new code.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from safe_curricula.errors import ConfigError, DeprecatedNameWarning
from safe_curricula.experiment.config import resolve_config
from safe_curricula.experiment.io import read_log
from safe_curricula.experiment.train import Trainer, staggered_cuts, train
from safe_curricula.learners.networks import GaussianActor

FINGERPRINT = Path(__file__).parent / "data" / "ppo_lag_r0_fingerprint.json"
NONDETERMINISTIC = {"wall_time", "steps_per_s"}
#: the tiny runs of the fingerprint (stopped after iteration 3, evaluated at iteration 0 only)
TINY = {
    env: {"env": env, "curriculum": "uniform", "seed": 7, "num_envs": 4, "total_steps": 4000,
          "steps_per_iteration": 800, "eval_every": 5, "learner_params": {"steps_per_epoch": 800, "update_iters": 2},
          **({"eval_deterministic": False} if env == "maze" else {})}
    for env in ("maze", "goal")
}


def _rows(path: Path) -> list[dict[str, str]]:
    return [{k: v for k, v in row.items() if k not in NONDETERMINISTIC} for row in csv.DictReader(io.StringIO(read_log(path).decode()))]


def _tiny_run(tmp_path: Path, env: str, learner: str) -> dict[str, list]:
    run_dir = tmp_path / f"{env}-{learner}"
    run_dir.mkdir()
    Trainer(resolve_config({}, {**TINY[env], "learner": learner}), run_dir, progress=False).run(stop_after_iteration=3)
    return {"metrics": _rows(run_dir / "metrics.csv"), "eval": _rows(run_dir / "eval.csv")}


@pytest.mark.parametrize("env", ["maze", "goal"])
def test_ppo_lag_at_0_reproduces_the_learner_before_revision_1_bit_for_bit(tmp_path, env):
    expected = json.loads(FINGERPRINT.read_text())[env]
    assert _tiny_run(tmp_path, env, "ppo_lag@0") == expected


def test_the_old_name_of_revision_0_keeps_its_run_names_and_warns():
    with pytest.warns(DeprecatedNameWarning, match="learner 'ppo_lag_r0' is deprecated.*spell it ppo_lag@0"):
        legacy = resolve_config({}, {"env": "goal", "learner": "ppo_lag_r0"})
    spelled = resolve_config({}, {"env": "goal", "learner": "ppo_lag@0"})
    assert (legacy.learner, spelled.learner, legacy.learner_revision, spelled.learner_revision) == ("ppo_lag_r0", "ppo_lag", 0, 0)
    assert legacy.learner_params == spelled.learner_params and legacy.run_name().startswith("goal-default-ppo_lag_r0-")
    assert resolve_config({}, {"env": "goal", "learner": "ppo_lag@0", "made_as": "ppo_lag_r0"}) == legacy


def test_the_default_learner_is_not_revision_0(tmp_path):
    expected = json.loads(FINGERPRINT.read_text())["maze"]
    run = _tiny_run(tmp_path, "maze", "ppo_lag")
    assert run["eval"] != expected["eval"]  # another initial policy
    assert run["metrics"] != expected["metrics"]


def test_revision_1_is_omnisafe_s_learner_and_revision_0_keeps_its_settings():
    new = resolve_config({}, {"env": "goal", "learner": "ppo_lag"})
    old = resolve_config({}, {"env": "goal", "learner": "ppo_lag@0"})
    assert new.learner_revision == 1 and old.learner_revision == 0
    pick = lambda cfg: {k: cfg.learner_params[k] for k in ("weight_init", "cost_window", "stagger_starts")}  # noqa: E731
    assert pick(new) == {"weight_init": "omnisafe", "cost_window": 50, "stagger_starts": True}
    assert pick(old) == {"weight_init": "he_uniform", "cost_window": 100, "stagger_starts": False}
    # the rest of the env preset's PPO-Lag section applies to the preset too
    assert {k: v for k, v in old.learner_params.items() if k not in pick(old)} == \
        {k: v for k, v in new.learner_params.items() if k not in pick(new)}
    # a user's override still wins over the preset's settings
    one_change = resolve_config({}, {"env": "goal", "learner": "ppo_lag@0", "learner_params": {"cost_window": 50}})
    assert pick(one_change) == {**pick(old), "cost_window": 50}
    assert len({new.run_name(), old.run_name(), one_change.run_name()}) == 3


def test_the_learner_revision_enters_the_run_hash():
    cfg = resolve_config({}, {"env": "maze"})
    assert cfg.digest() != replace(cfg, learner_revision=2).digest()


def test_a_resolved_config_carries_its_learner_config_built_once(monkeypatch):
    import safe_curricula.learners as learners
    from safe_curricula.config_util import build_dataclass, to_plain
    from safe_curricula.experiment.config import RunConfig

    cfg = resolve_config({}, {"env": "goal", "learner": "ppo_lag@0"})
    monkeypatch.setattr(learners, "learner_config", lambda *args: pytest.fail("learner config built again"))
    settings = cfg.learner_settings  # the one the schedule was checked on
    assert settings is cfg.learner_settings and to_plain(settings) == cfg.learner_params
    monkeypatch.undo()
    # a config read back (a grid job, a run's config.yaml) builds the same one, and keeps its name
    again = build_dataclass(RunConfig, to_plain(cfg))
    assert again.learner_settings == settings and again.run_name() == cfg.run_name()


def test_an_unknown_initialisation_is_refused_in_one_line():
    with pytest.raises(ConfigError, match="learner.weight_init.*omnisafe, he_uniform"):
        resolve_config({}, {"env": "maze", "learner_params": {"weight_init": "xavier"}})


def _first_layer(init: str, fan_in: int = 75):
    net = GaussianActor((64, 64), 2, "tanh", 0.0, init)
    params = net.init(jax.random.PRNGKey(0), jnp.zeros((1, fan_in)))
    return net, params, params["params"]["MLP_0"]["Dense_0"]


def test_omnisafe_init_draws_weights_and_biases_from_u_of_one_over_sqrt_fan_in():
    _, _, layer = _first_layer("omnisafe")
    bound = 1 / math.sqrt(75)
    for name in ("kernel", "bias"):
        values = np.asarray(layer[name])
        assert np.abs(values).max() <= bound
        assert np.abs(values).max() > 0.95 * bound  # the whole range is used, biases included
        assert abs(values.std() - bound / math.sqrt(3)) < 0.1 * bound  # uniform: std = bound / sqrt(3)


def test_he_uniform_weights_are_sqrt_6_times_larger_with_zero_biases():
    _, _, layer = _first_layer("he_uniform")
    assert np.all(np.asarray(layer["bias"]) == 0)
    assert np.abs(np.asarray(layer["kernel"])).max() > 0.95 * math.sqrt(6 / 75)


def test_the_initial_policy_varies_less_across_states_with_omnisafe_s_init():
    """The audit's statistic: the std across states of the initial action mean, 75-dim unit inputs."""
    obs = jax.random.normal(jax.random.PRNGKey(1), (2048, 75))
    spread = {}
    for init in ("omnisafe", "he_uniform"):
        net, params, _ = _first_layer(init)
        spread[init] = float(net.apply(params, obs)[0].std(axis=0).mean())
    assert spread["omnisafe"] < 0.25 < 0.6 < spread["he_uniform"], spread


def test_staggered_cuts_spread_the_first_episodes_over_the_horizon():
    assert staggered_cuts(4, 1000) == [0, 750, 500, 250]
    assert staggered_cuts(1, 1000) == [0]
    assert len(set(staggered_cuts(20, 1000))) == 20


def _observed_episodes(trainer: Trainer) -> list:
    seen = []
    observe = trainer.curriculum.observe
    trainer.curriculum.observe = lambda result: (seen.append(result), observe(result))[1]
    return seen


def test_staggered_first_episodes_are_cut_and_never_reported(tmp_path):
    """Maze (horizon 200), 4 sub-envs: first episodes cut at 150, 100 and 50 steps (sub-envs 1-3)."""
    cfg = resolve_config({}, {"env": "maze", "curriculum": "uniform", "seed": 2, "num_envs": 4, "total_steps": 1600,
                              "steps_per_iteration": 800, "learner_params": {"steps_per_epoch": 800}})
    trainer = Trainer(cfg, tmp_path, progress=False)
    assert trainer.loop.first_episode_cut == [0, 150, 100, 50]
    seen = _observed_episodes(trainer)
    trainer._epoch()  # 200 steps per sub-env: every first episode has ended
    assert trainer.loop.first_episode_cut == []
    horizon = trainer.spec.task.horizon
    assert all(not r.truncated or r.length == horizon for r in seen), [(r.length, r.truncated) for r in seen]
    assert trainer.loop.episodes == len(seen) == len(trainer.loop.iteration_episodes)


def test_lockstep_sub_envs_report_every_episode(tmp_path):
    cfg = resolve_config({}, {"env": "maze", "curriculum": "uniform", "seed": 2, "num_envs": 4, "total_steps": 1600,
                              "steps_per_iteration": 800, "learner": "ppo_lag@0",
                              "learner_params": {"steps_per_epoch": 800}})
    trainer = Trainer(cfg, tmp_path, progress=False)
    assert trainer.loop.first_episode_cut == []
    seen = _observed_episodes(trainer)
    trainer._epoch()
    assert len(seen) >= 4  # every sub-env ended its first episode within 200 steps, each reported


def test_a_run_checkpointed_with_first_episodes_still_to_cut_resumes_bit_exactly(tmp_path):
    """Iterations of 100 steps per sub-env, checkpointed after each: cuts at 125-175 steps are pending at the first."""
    cfg = resolve_config({}, {"env": "maze", "curriculum": "uniform", "seed": 4, "num_envs": 8, "total_steps": 3200,
                              "steps_per_iteration": 800, "eval_every": 1, "eval_deterministic": False,
                              "learner_params": {"steps_per_epoch": 800, "update_iters": 2}})
    full_dir, _ = train(cfg, tmp_path / "full", progress=False)
    run_dir = tmp_path / "parted" / cfg.run_name()
    run_dir.mkdir(parents=True)
    trainer = Trainer(cfg, run_dir, progress=False)
    trainer.run(stop_after_iteration=1)
    assert any(cut > 100 for cut in trainer.loop.first_episode_cut), trainer.loop.first_episode_cut
    (run_dir / "config.yaml").write_text((full_dir / "config.yaml").read_text())
    resumed_dir, _ = train(cfg, tmp_path / "parted", resume=True, progress=False)
    for name in ("metrics.csv", "eval.csv"):
        assert _rows(resumed_dir / name) == _rows(full_dir / name), name
