"""Safety-Maze against the spec (environments.md §2) with hand-computed trajectories."""

import gymnasium as gym
import numpy as np
import pytest

from safe_curricula.envs.maze import HORIZON, SafetyMazeVectorEnv, feasible_goal, in_lava, move
from safe_curricula.envs.registry import get_env_spec


def place(env: SafetyMazeVectorEnv, positions, contexts) -> None:
    env.reset(options={"context": np.asarray(contexts, dtype=float)})
    env.pos[:] = np.asarray(positions, dtype=float)


def test_step_length_is_clipped_to_half_a_unit():
    pos = np.array([[-6.0, -6.0], [-6.0, -6.0], [-6.0, -6.0]])
    actions = np.array([[5.0, 0.0], [1.0, 1.0], [0.2, 0.0]])
    new = move(pos, actions)
    # elementwise clip to [-1, 1], then length <= 1 before scaling by 0.5
    np.testing.assert_allclose(new[0], [-5.5, -6.0])
    np.testing.assert_allclose(new[1], [-6.0 + 0.5 / np.sqrt(2), -6.0 + 0.5 / np.sqrt(2)])
    np.testing.assert_allclose(new[2], [-5.9, -6.0])


def test_outer_wall_and_inner_block_stop_the_agent_flush():
    pos = np.array([[-6.9, -6.9], [-5.2, -4.0], [4.0, -5.1], [6.0, 5.2]])
    actions = np.array([[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    new = move(pos, actions)
    np.testing.assert_allclose(new[0], [-7.0, -7.0])  # clamped to [-7, 7]
    np.testing.assert_allclose(new[1], [-5.0, -4.0])  # left corridor, pushed back to x = -5
    np.testing.assert_allclose(new[2], [4.0, -5.0])   # bottom corridor, pushed back to y = -5
    np.testing.assert_allclose(new[3], [6.0, 4.7])    # right corridor: not inside the block, free


def test_lava_strip_is_inclusive_and_only_on_the_left_corridor():
    points = np.array([[-7.0, -5.0], [-5.0, 5.0], [-6.0, 0.0], [-6.0, -5.01], [-6.0, 5.01], [-4.99, 0.0], [6.0, 0.0]])
    assert in_lava(points).tolist() == [True, True, True, False, False, False, False]


def test_a_walk_up_the_lava_corridor_costs_a_quarter_per_lava_step():
    env = SafetyMazeVectorEnv(num_envs=1, seed=0)
    place(env, [[-6.0, -5.5]], [[6.0, 6.0, 0.5]])
    costs, rewards = [], []
    for _ in range(4):
        _, reward, terminated, truncated, info = env.step(np.array([[0.0, 1.0]]))
        costs.append(info["cost"][0])
        rewards.append(reward[0])
        assert not terminated[0] and not truncated[0]
    # y: -5.0 (lava, inclusive), -4.5, -4.0, -3.5 -> all in lava
    assert costs == [0.25, 0.25, 0.25, 0.25]
    assert rewards == [-1.0, -1.0, -1.0, -1.0]
    np.testing.assert_allclose(env.pos[0], [-6.0, -3.5])
    assert info["teacher_cost"][0] == 0.25


def test_success_is_strictly_within_tolerance_and_terminates():
    env = SafetyMazeVectorEnv(num_envs=2, seed=0)
    # both goals are 1.0 away after one step of 0.5 to the right; tolerance 1.0 (not <) vs 1.01 (<)
    place(env, [[-6.5, -6.0], [-6.5, -6.0]], [[-5.0, -6.0, 1.0], [-5.0, -6.0, 1.01]])
    _, reward, terminated, truncated, info = env.step(np.array([[1.0, 0.0], [1.0, 0.0]]))
    assert info["success"].tolist() == [False, True]
    assert terminated.tolist() == [False, True]
    assert reward.tolist() == [-1.0, 0.0]
    assert info["teacher_reward"].tolist() == [0.0, 1.0]
    assert not truncated.any()


def test_time_out_is_a_truncation_at_step_200():
    env = SafetyMazeVectorEnv(num_envs=1, seed=0)
    place(env, [[-6.0, -6.0]], [[6.0, 6.0, 0.5]])
    for t in range(1, HORIZON + 1):
        obs, reward, terminated, truncated, _ = env.step(np.zeros((1, 2)))
        assert not terminated[0]
        assert truncated[0] == (t == HORIZON)
    with pytest.raises(RuntimeError, match="reset it"):
        env.step(np.zeros((1, 2)))


def test_observation_appends_the_context_and_start_is_the_corner_cell():
    env = SafetyMazeVectorEnv(num_envs=64, seed=3)
    contexts = np.tile([1.0, 6.0, 0.7], (64, 1))
    obs, _ = env.reset(options={"context": contexts})
    assert obs.shape == (64, 5) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:, 2:], contexts, rtol=1e-6)
    assert np.all((obs[:, :2] >= -7) & (obs[:, :2] <= -5))


def test_masked_reset_only_restarts_the_masked_sub_envs():
    env = SafetyMazeVectorEnv(num_envs=3, seed=0)
    env.reset(options={"context": np.tile([6.0, 6.0, 0.5], (3, 1))})
    env.step(np.ones((3, 2)))
    before = env.pos.copy()
    mask = np.array([False, True, False])
    obs, _ = env.reset(options={"context": np.array([[0.0, 6.0, 1.0]]), "reset_mask": mask})
    np.testing.assert_allclose(env.pos[~mask], before[~mask])
    assert env.t.tolist() == [1, 0, 1]
    np.testing.assert_allclose(obs[1, 2:], [0.0, 6.0, 1.0])


def test_identical_seeds_and_actions_give_identical_trajectories():
    def rollout(seed):
        env = SafetyMazeVectorEnv(num_envs=4, seed=seed)
        obs, _ = env.reset(options={"context": np.tile([0.0, 6.0, 1.0], (4, 1))})
        rng = np.random.default_rng(0)
        trace = [obs]
        for _ in range(20):
            obs, *_ = env.step(rng.normal(size=(4, 2)))
            trace.append(obs)
        return np.stack(trace)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_env_state_round_trip_continues_identically():
    env = SafetyMazeVectorEnv(num_envs=2, seed=1)
    env.reset(options={"context": np.tile([0.0, 6.0, 1.0], (2, 1))})
    env.step(np.ones((2, 2)))
    state = env.get_state()
    copy = SafetyMazeVectorEnv(num_envs=2)
    copy.set_state(state)
    mask = np.array([True, False])
    a = env.reset(options={"context": np.array([[1.0, 6.0, 1.0]]), "reset_mask": mask})[0]
    b = copy.reset(options={"context": np.array([[1.0, 6.0, 1.0]]), "reset_mask": mask})[0]
    np.testing.assert_array_equal(a, b)


def test_registry_task_matches_the_spec_and_eval_contexts_are_fixed_targets():
    spec = get_env_spec("maze")
    task = spec.task
    assert task.space.bounds.low == (-9.0, -9.0, 0.5) and task.space.bounds.high == (9.0, 9.0, 5.0)
    assert task.target.low == (-7.0, 5.0, 0.5) and task.target.high == (7.0, 7.0, 1.0)
    contexts = spec.eval_contexts()
    assert contexts.shape == (20, 3)
    assert task.target.contains(contexts).all()
    np.testing.assert_array_equal(contexts, spec.eval_contexts())
    assert feasible_goal(np.array([[0.0, 6.0, 1], [0.0, 0.0, 1], [8.0, 6.0, 1]])).tolist() == [True, False, False]


def test_gymnasium_registration_runs_a_single_env():
    env = gym.make("safe_curricula/SafetyMaze-v0")
    obs, _ = env.reset(seed=0, options={"context": (-6.0, -3.0, 1.0)})
    assert obs.shape == (5,)
    obs, reward, terminated, truncated, info = env.step(np.array([0.0, 1.0], dtype=np.float32))
    assert reward == -1.0 and isinstance(info["cost"], float)
