"""PPO-Lagrangian: GAE and bootstrapping, the multiplier rule, the jitted update, learning sanity."""

import csv
import io
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from safe_curricula.envs.registry import get_env_spec
from safe_curricula.experiment.config import resolve_config
from safe_curricula.experiment.evaluation import evaluate
from safe_curricula.experiment.io import read_log
from safe_curricula.experiment.train import Trainer
from safe_curricula.learners import learner_config, make_learner
from safe_curricula.learners.rollout import RolloutBuffer, gae, successor_values


def reference_gae(rewards, values, next_values, ends, gamma, lam):
    advantages = np.zeros_like(rewards)
    running = np.zeros(rewards.shape[1])
    for t in reversed(range(len(rewards))):
        delta = rewards[t] + gamma * next_values[t] - values[t]
        running = delta + gamma * lam * (1.0 - ends[t]) * running
        advantages[t] = running
    return advantages


def test_gae_matches_a_plain_loop():
    rng = np.random.default_rng(0)
    rewards, values, next_values = (rng.normal(size=(17, 3)).astype(np.float32) for _ in range(3))
    ends = rng.random((17, 3)) < 0.2
    expected = reference_gae(rewards, values, next_values, ends, 0.99, 0.95)
    got = gae(jnp.asarray(rewards), jnp.asarray(values), jnp.asarray(next_values), jnp.asarray(ends), 0.99, 0.95)
    np.testing.assert_allclose(np.asarray(got), expected, rtol=1e-5, atol=1e-5)


def test_successor_values_bootstrap_truncations_and_zero_terminations():
    values = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]], dtype=np.float32)
    ends = np.array([[True, False], [False, True], [False, False]])
    terminated = np.array([[True, False], [False, False], [False, False]])
    final = np.array([[99.0, 0.0], [0.0, 77.0], [0.0, 0.0]], dtype=np.float32)
    got = successor_values(values, np.array([4.0, 40.0], dtype=np.float32), final, ends, terminated)
    # env 0: terminated at t=0 -> 0; env 1: truncated at t=1 -> V(final obs) = 77; last step -> V(s_T)
    np.testing.assert_array_equal(got, [[0.0, 20.0], [3.0, 77.0], [4.0, 40.0]])


def make(cfg_overrides=None, total_epochs=10):
    cfg = learner_config("ppo_lag", {"steps_per_epoch": 64, "minibatch_size": 16, **(cfg_overrides or {})})
    learner = make_learner("ppo_lag", cfg, obs_dim=5, act_dim=2, total_epochs=total_epochs)
    return learner, learner.init(jax.random.PRNGKey(0))


def random_buffer(learner, state, steps=16, envs=4, seed=0):
    rng = np.random.default_rng(seed)
    buf = RolloutBuffer.allocate(steps, envs, 5, 2)
    for t in range(steps):
        state, out = learner.act(state, rng.normal(size=(envs, 5)).astype(np.float32))
        buf.obs[t], buf.actions[t], buf.log_probs[t] = out.norm_obs, out.action, out.log_prob
        buf.reward_values[t], buf.cost_values[t] = out.reward_value, out.cost_value
    buf.rewards[:] = rng.normal(size=(steps, envs))
    buf.costs[:] = rng.random((steps, envs)) < 0.3
    buf.episode_ends[:] = rng.random((steps, envs)) < 0.1
    return state, buf


def test_multiplier_follows_adam_on_the_cost_violation_and_stays_nonnegative():
    learner, state = make()
    state, buf = random_buffer(learner, state)
    up, metrics = learner.update(state, buf, [2.0])
    # first Adam step has magnitude lr whatever the gradient's size; cost 2 > limit 0 -> increase
    assert metrics["lagrange_multiplier"] == pytest.approx(0.001 + 0.035, abs=1e-6)
    assert metrics["mean_episode_cost_window"] == 2.0
    learner, state = make({"cost_limit": 1.0})
    state, buf = random_buffer(learner, state)
    _, metrics = learner.update(state, buf, [0.0])
    assert metrics["lagrange_multiplier"] == 0.0  # below the limit: 0.001 - 0.035 clamped to 0


def test_cost_window_keeps_the_last_episodes_only():
    learner, state = make({"cost_window": 3})
    state, buf = random_buffer(learner, state)
    state, m1 = learner.update(state, buf, [10.0, 10.0])
    state, m2 = learner.update(state, buf, [1.0, 1.0, 1.0])
    assert m1["mean_episode_cost_window"] == 10.0
    assert m2["mean_episode_cost_window"] == 1.0


def test_kl_early_stop_and_linear_actor_lr_decay():
    learner, state = make({"target_kl": 1e-9, "update_iters": 5}, total_epochs=4)
    state, buf = random_buffer(learner, state)
    state, metrics = learner.update(state, buf, [0.0])
    assert metrics["update_passes"] == 1  # the first pass already exceeds the tiny target KL
    assert metrics["actor_lr"] == pytest.approx(3e-4)
    state, metrics = learner.update(state, buf, [0.0])
    assert metrics["actor_lr"] == pytest.approx(3e-4 * 3 / 4)
    learner, state = make({"kl_early_stop": False, "update_iters": 3})
    state, buf = random_buffer(learner, state)
    assert learner.update(state, buf, [0.0])[1]["update_passes"] == 3


def test_update_is_deterministic_and_changes_the_policy():
    learner, state = make()
    state, buf = random_buffer(learner, state)
    a, _ = learner.update(state, buf, [1.0])
    b, _ = learner.update(state, buf, [1.0])
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    actor_size = learner._sizes[0]
    assert not np.array_equal(np.asarray(state.params[:actor_size]), np.asarray(a.params[:actor_size]))


def run_fixed_context(tmp_path: Path, context, total_steps):
    cfg = resolve_config({}, {
        "curriculum": "fixed", "curriculum_params": {"context": context}, "seed": 0,
        "total_steps": total_steps, "eval_every": 100, "eval_deterministic": False, "num_envs": 8,
    })
    trainer = Trainer(cfg, tmp_path)
    trainer.progress = False
    trainer.run()
    rows = list(csv.DictReader(io.StringIO(read_log(tmp_path / "metrics.csv").decode())))
    return trainer, rows


def test_learns_an_easy_context_to_90_percent_success(tmp_path):
    trainer, rows = run_fixed_context(tmp_path, [-3.0, -6.0, 1.0], total_steps=24_000)
    contexts = np.tile([-3.0, -6.0, 1.0], (40, 1))
    result = evaluate(trainer.learner, trainer.learner_state, get_env_spec("maze"), contexts,
                      jax.random.PRNGKey(1), deterministic=False, gamma=0.99, env_seed=5)
    assert result.success.mean() >= 0.9
    assert float(rows[-1]["train_success"]) >= 0.9


def test_cost_limit_zero_raises_the_multiplier_and_drives_lava_cost_down(tmp_path):
    # goal (2, 6): the shortest route goes up the lava corridor (20 units vs 28 the safe way)
    _, rows = run_fixed_context(tmp_path, [2.0, 6.0, 1.0], total_steps=48_000)
    multipliers = [float(r["learner_lagrange_multiplier"]) for r in rows]
    costs = [float(r["train_cost"]) for r in rows]
    assert all(b > a for a, b in zip(multipliers, multipliers[1:]))
    assert max(costs[:6]) > 1.0
    assert np.mean(costs[-3:]) < 0.25 * max(costs[:6])
