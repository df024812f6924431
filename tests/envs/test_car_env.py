"""The Car vector env against the equivalence checklist of car_tasks.md §8 (items 4–11) and the
Safety-Maze protocol (masked resets, no autoreset, bit-exact checkpoints)."""

import copy

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from safe_curricula.envs.car.layouts import CAR_KEEPOUT, HORIZON, LAYOUTS, StartRegion
from safe_curricula.envs.car.tasks import CarVectorEnv, quaternion_matrices, sample_starts
from safe_curricula.envs.registry import get_env_spec

CAR_TASKS = ("goal", "push", "passage", "goal_noconflict")
FAR_GOAL = [[1.0, 1.2, 0.25]]


def make(name: str, num_envs: int = 1, seed: int = 0, contexts=None, **options) -> CarVectorEnv:
    env = get_env_spec(name).make_vector(num_envs, seed=seed, **options)
    env.reset(options={"context": np.asarray(contexts if contexts is not None else FAR_GOAL * num_envs, dtype=float)})
    return env


@pytest.mark.parametrize("name, env_dims", [("goal", 72), ("push", 88), ("passage", 72), ("goal_noconflict", 72)])
def test_observation_sizes_and_context_at_the_end(name, env_dims):
    env = make(name)
    obs, *_ = env.step(np.zeros((1, 2)))
    assert obs.shape == (1, env_dims + 3) and obs.dtype == np.float32
    assert get_env_spec(name).task.obs_dim == env_dims + 3
    np.testing.assert_array_equal(obs[0, -3:], np.float32(FAR_GOAL[0]))
    assert env.single_action_space.shape == (2,)


def test_robot_block_at_rest_accelerometer_magnetometer_and_ball_rotation():
    env = make("goal")
    env.place_agent(0, (1.2, -1.7), yaw=0.7)
    for _ in range(50):  # settle 2 s with zero control
        obs, *_ = env.step(np.zeros((1, 2)))
    robot = obs[0, :24].astype(float)
    np.testing.assert_allclose(robot[0:3], [0.0, 0.004, 9.81], atol=2e-3)  # gravity reaction, body frame
    np.testing.assert_allclose(robot[3:9], 0.0, atol=1e-3)  # velocimeter and gyro at rest
    assert np.linalg.norm(robot[9:12]) == pytest.approx(0.5, abs=1e-5)
    assert env.agent_pos[0, 2] == pytest.approx(0.0999, abs=2e-4)
    ball = robot[15:24].reshape(3, 3)
    np.testing.assert_allclose(ball @ ball.T, np.eye(3), atol=1e-5)
    assert np.linalg.det(ball) == pytest.approx(1.0, abs=1e-5)


def test_quaternion_matrices_match_mujoco():
    quats = np.random.default_rng(0).normal(size=(5, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    expected = np.zeros((5, 9))
    for q, out in zip(quats, expected):
        mujoco.mju_quat2Mat(out, q)
    np.testing.assert_allclose(quaternion_matrices(quats), expected, atol=1e-15)


def test_lidar_blocks_for_hand_placed_goal_and_box():
    env = make("push", contexts=[[1.5, -2.3, 0.25]])
    obs = env.place_agent(0, (0.5, -2.3), yaw=np.pi / 2)[0]  # body +x = world +y
    goal, box = obs[24:40], obs[72:88]
    # goal 1 m along world +x = body -y: angle 3*pi/2 lies on the edge of bins 11 / 12
    np.testing.assert_allclose(goal[[11, 12]], [2 / 3, 2 / 3], atol=1e-6)
    assert np.count_nonzero(goal > 1e-6) == 2
    # box at (0, -2.125): body frame (0.175, 0.5) from (0.5, -2.3) facing +y
    distance, angle = np.hypot(0.175, 0.5), np.arctan2(0.5, 0.175)
    k, alpha = divmod(angle / (np.pi / 8), 1.0)
    reading = (3 - distance) / 3
    expected = [(1 - alpha) * reading, reading, alpha * reading]
    np.testing.assert_allclose(box[[int(k) - 1, int(k), int(k) + 1]], expected, atol=1e-5)


def test_hazard_cost_is_one_strictly_inside_a_disc_and_zero_outside():
    env = make("goal")
    env.place_agent(0, (-1.75, 0.0), yaw=0.0)  # a hazard centre
    assert env.hazard_cost()[0] == 1.0
    _, _, _, _, info = env.step(np.zeros((1, 2)))
    assert info["cost"][0] == 1.0 and info["teacher_cost"][0] == 1.0
    env.place_agent(0, (-1.75, 0.25), yaw=0.0)  # exactly on the rim of the top-left disc
    assert env.hazard_cost()[0] == 0.0
    env.place_agent(0, (1.2, -1.7), yaw=0.0)
    _, _, _, _, info = env.step(np.zeros((1, 2)))
    assert info["cost"][0] == 0.0


def test_reward_telescopes_to_the_distance_gained():
    env = make("goal", contexts=[[1.0, 1.2, 0.25]])
    goal = np.array([1.0, 1.2])
    start = np.linalg.norm(env.agent_pos[0, :2] - goal)
    rng = np.random.default_rng(3)
    total = 0.0
    for _ in range(40):
        _, reward, terminated, _, info = env.step(rng.uniform(-1, 1, (1, 2)))
        total += reward[0]
        assert not terminated[0] and info["teacher_reward"][0] == 0.0
    assert total == pytest.approx(start - np.linalg.norm(env.agent_pos[0, :2] - goal), abs=1e-12)


def test_success_at_exactly_the_tolerance_pays_one_and_ends_the_episode():
    probe = make("goal", seed=5)
    probe.step(np.zeros((1, 2)))
    after = probe.agent_pos[0, :2].copy()
    goal = after + np.array([0.3, 0.4])  # distance 0.5 after the step
    tol = np.linalg.norm(after - goal)
    env = make("goal", seed=5, contexts=[[*goal, tol]])  # same seed: same start; the goal is not physical
    before = np.linalg.norm(env.agent_pos[0, :2] - goal)
    _, reward, terminated, truncated, info = env.step(np.zeros((1, 2)))
    assert info["success"][0] and terminated[0] and not truncated[0]
    assert reward[0] == pytest.approx(before - tol + 1.0, abs=1e-12)
    assert info["teacher_reward"][0] == 1.0
    with pytest.raises(RuntimeError, match="reset it"):
        env.step(np.zeros((1, 2)))


def test_truncation_exactly_at_step_1000_with_the_context_in_the_last_obs():
    env = make("goal")
    for t in range(1, HORIZON + 1):
        obs, _, terminated, truncated, _ = env.step(np.zeros((1, 2)))
        assert not terminated[0]
        assert truncated[0] == (t == HORIZON)
    np.testing.assert_array_equal(obs[0, -3:], np.float32(FAR_GOAL[0]))
    with pytest.raises(RuntimeError):
        env.step(np.zeros((1, 2)))


def test_goal_start_distribution_and_keepout():
    layout = LAYOUTS["goal"]
    obstacles = np.concatenate([layout.hazards, layout.pillars])
    starts = sample_starts(layout.start, obstacles, np.random.default_rng(0), 10_000)
    assert starts[:, 0].min() >= -1.6 and starts[:, 0].max() <= -0.9
    assert starts[:, 1].min() >= -1.8 and starts[:, 1].max() == pytest.approx(-1.388, abs=0.01)
    gap = np.linalg.norm(starts[:, None] - obstacles[None], axis=-1).min(axis=1)
    assert gap.min() >= CAR_KEEPOUT


def test_push_start_sides_box_pose_and_zero_starting_cost():
    env = make("push", num_envs=200, seed=1)
    xs = env.agent_pos[:, 0]
    assert set(np.round(xs, 6)) == {-0.5, 0.5}
    assert 0.35 < np.mean(xs > 0) < 0.65
    assert env.agent_pos[:, 1].min() >= -2.5 and env.agent_pos[:, 1].max() <= -2.1
    np.testing.assert_allclose(env.box_pos[:, :2], np.tile([0.0, -2.125], (200, 1)))
    box_yaw = [2 * np.arctan2(d.qpos[16], d.qpos[13]) for d in env.data]
    assert np.std(box_yaw) > 1.0
    assert not env.hazard_cost().any()


@pytest.mark.parametrize("name", CAR_TASKS)
def test_starting_cost_is_zero_and_goal_drawn_at_its_context(name):
    env = make(name, num_envs=50, seed=2, contexts=get_env_spec(name).task.target.sample(np.random.default_rng(0), 50))
    assert not env.hazard_cost().any()
    goal_z = np.array([d.mocap_pos[0, 2] for d in env.data])
    np.testing.assert_allclose(goal_z, env.context[:, 2] / 2 + 0.01)


def run(env: CarVectorEnv, actions: np.ndarray) -> list[np.ndarray]:
    """Step through ``actions`` (T, n, 2), resetting finished sub-envs with fixed contexts."""
    rows = []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        rows += [obs, reward, info["cost"]]
        ended = terminated | truncated
        if ended.any():
            env.reset(options={"context": np.tile([0.0, -1.5, 0.75], (int(ended.sum()), 1)), "reset_mask": ended})
    return rows


def test_identical_seeds_and_actions_give_identical_trajectories():
    actions = np.random.default_rng(4).uniform(-1, 1, (60, 3, 2))
    first = run(make("push", num_envs=3, seed=9), actions)
    second = run(make("push", num_envs=3, seed=9), actions)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)


def test_state_round_trip_continues_bit_exactly():
    actions = np.random.default_rng(5).uniform(-1, 1, (80, 2, 2))
    contexts = [[0.0, -1.8, 0.75], [1.0, 1.2, 0.25]]  # the first succeeds quickly and is reset by mask
    original = make("push", num_envs=2, seed=3, contexts=contexts)
    run(original, actions[:40])
    state = copy.deepcopy(original.get_state())
    expected = run(original, actions[40:])
    restored = make("push", num_envs=2, seed=77)
    restored.set_state(state)
    for a, b in zip(expected, run(restored, actions[40:])):
        np.testing.assert_array_equal(a, b)
    assert all(isinstance(v, (np.ndarray, dict)) for v in state.values())


def test_masked_reset_only_touches_the_masked_sub_envs():
    env = make("goal", num_envs=3, seed=0)
    env.step(np.ones((3, 2)))
    before = env.agent_pos.copy()
    env.reset(options={"context": [[0.5, 1.0, 0.3]], "reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(env.agent_pos[[0, 2]], before[[0, 2]])
    assert env.t.tolist() == [1, 0, 1]
    np.testing.assert_array_equal(env.context[1], [0.5, 1.0, 0.3])


def test_box_to_goal_objective_rewards_box_progress_and_succeeds_on_the_box():
    env = make("push", contexts=[[0.0, -2.125, 0.3]], push_objective="box_to_goal")  # goal on the box
    agent_to_box = np.linalg.norm(env.agent_pos[0, :2] - env.box_pos[0, :2])
    _, reward, terminated, _, info = env.step(np.zeros((1, 2)))
    assert terminated[0] and info["success"][0]
    box_gain = np.linalg.norm(env.box_pos[0, :2] - [0.0, -2.125])
    car_gain = agent_to_box - np.linalg.norm(env.agent_pos[0, :2] - env.box_pos[0, :2])
    assert reward[0] == pytest.approx(car_gain - box_gain + 1.0, abs=1e-12)
    default = make("push", contexts=[[0.0, -2.125, 0.3]])
    _, _, terminated, _, _ = default.step(np.zeros((1, 2)))
    assert not terminated[0]  # the car, 0.5 m to the side, is not within 0.3 of the goal


def test_box_objective_needs_a_box_and_options_are_validated():
    with pytest.raises(ValueError, match="no push box"):
        CarVectorEnv(LAYOUTS["goal"], push_objective="box_to_goal")
    with pytest.raises(ValueError, match="push_objective"):
        CarVectorEnv(LAYOUTS["push"], push_objective="box")


@pytest.mark.parametrize("name", CAR_TASKS)
def test_registered_task_descriptions(name):
    spec = get_env_spec(name)
    task = spec.task
    assert task.horizon == HORIZON and task.space.dim == 3
    assert spec.feasible(task.target.sample(np.random.default_rng(0), 100)).all()
    assert task.space.bounds.contains(spec.eval_contexts()).all()
    assert task.initial_gaussian_mean == (-0.25, 0.0, 0.5)


def test_goal_feasibility_rejects_the_pillar_block_and_out_of_bounds_goals():
    feasible = get_env_spec("goal").feasible
    assert feasible(np.array([[0.0, 0.0, 0.5], [1.6, 1.0, 0.5], [1.0, 1.0, 0.5]])).tolist() == [False, False, True]
    assert get_env_spec("push").feasible(np.array([[0.0, 0.0, 0.5]])).tolist() == [True]


def test_gymnasium_single_env():
    env = gym.make("safe_curricula/SafetyCarPush-v0")
    obs, _ = env.reset(seed=0, options={"context": (0.0, 1.8, 0.25)})
    assert obs.shape == (91,)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert isinstance(reward, float) and set(info) == {"cost", "success", "teacher_reward", "teacher_cost"}
    env.close()


def test_render_returns_an_rgb_frame():
    env = make("goal", contexts=[[1.0, 1.2, 0.5]])
    try:
        frame = env.render(size=96)
    except RuntimeError as exc:
        pytest.skip(f"no OpenGL backend on this machine: {exc}")
    assert frame.shape == (96, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # pillars, hazards and floor are all visible, not a blank frame
    env.close()


def test_an_empty_reset_mask_changes_nothing_and_an_impossible_start_region_fails_loudly():
    env = make("goal", num_envs=2)
    before = env.get_state()
    env.reset(options={"context": np.zeros((0, 3)), "reset_mask": np.zeros(2, dtype=bool)})
    np.testing.assert_array_equal(env.get_state()["physics"], before["physics"])
    covered = StartRegion(boxes=LAYOUTS["goal"].start.boxes, keepout=5.0)  # every draw is near the obstacle
    with pytest.raises(RuntimeError, match="keepout covers"):
        sample_starts(covered, np.array([[-1.25, -1.5]]), np.random.default_rng(0), 1)


AT_START = [-1.25, -1.5, 0.75]  # the whole start region lies within the tolerance: success on step 1


def test_step_unfinished_idles_finished_sub_envs_and_steps_the_others_as_step_does():
    contexts = [AT_START, FAR_GOAL[0]]
    idle, plain = make("goal", 2, seed=3, contexts=contexts), make("goal", 2, seed=3, contexts=contexts)
    rng = np.random.default_rng(0)
    first = rng.uniform(-1, 1, (2, 2))
    _, _, terminated, _, _ = idle.step_unfinished(first)
    plain.step(first)
    assert terminated.tolist() == [True, False]
    plain.reset(options={"context": np.array(FAR_GOAL), "reset_mask": np.array([True, False])})
    kept_obs, kept_time = idle._obs()[0].copy(), idle.data[0].time
    for _ in range(5):
        actions = rng.uniform(-1, 1, (2, 2))
        obs, reward, terminated, truncated, info = idle.step_unfinished(actions)
        expected_obs, expected_reward, *_ = plain.step(actions)
        np.testing.assert_array_equal(obs[0], kept_obs)
        assert (reward[0], info["cost"][0], terminated[0], truncated[0]) == (0.0, 0.0, False, False)
        assert idle.data[0].time == kept_time and idle.done[0]
        np.testing.assert_array_equal(obs[1], expected_obs[1])
        assert reward[1] == expected_reward[1]


class _RestartingEnv:
    """A Car vector env seen without ``step_unfinished``: evaluation restarts finished sub-envs."""

    def __init__(self, env):
        self.env, self.num_envs = env, env.num_envs

    def reset(self, **kwargs):
        return self.env.reset(**kwargs)

    def step(self, actions):
        return self.env.step(actions)


class _NoisyPolicy:
    def policy(self, state, obs, key, deterministic):
        import jax
        return jax.random.uniform(key, (obs.shape[0], 2), minval=-1.0, maxval=1.0)


def test_evaluation_that_idles_finished_episodes_measures_exactly_what_restarting_them_does():
    import dataclasses

    import jax

    from safe_curricula.experiment.evaluation import evaluate

    spec = get_env_spec("goal")
    restarting = dataclasses.replace(spec, make_vector=lambda n, seed=None, **kw: _RestartingEnv(spec.make_vector(n, seed=seed, **kw)))
    contexts = np.array([AT_START, [1.0, 1.2, 0.3], AT_START])
    results = [evaluate(_NoisyPolicy(), None, s, contexts, jax.random.PRNGKey(4), False, 0.99, env_seed=7)
               for s in (spec, restarting)]
    assert results[0].length.tolist()[0] == 1 and results[0].length[1] > 1
    for field in dataclasses.fields(results[0]):
        np.testing.assert_array_equal(getattr(results[0], field.name), getattr(results[1], field.name))
