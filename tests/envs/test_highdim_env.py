"""The Safety-Maze family of higher-dimensional contexts (``highdim_d<d>``, issue 37)."""

import gymnasium as gym
import numpy as np
import pytest

from safe_curricula.envs.maze import MAX_STEP, SafetyMazeVectorEnv, in_lava
from safe_curricula.envs.registry import env_names, get_env_spec, register_gym_envs
from safe_curricula.errors import ConfigError
from safe_curricula.experiment.config import resolve_config

DIMS = (3, 5, 9, 17)


def drive(env: SafetyMazeVectorEnv, goal: np.ndarray, waypoints: list[tuple[float, float]]) -> tuple[bool, float, int]:
    """Steer the only sub-env in full steps through the plane ``waypoints`` to ``goal`` (its open
    coordinates on the way); returns (success, summed cost, steps)."""
    cost, steps = 0.0, 0
    for waypoint in [np.array(w) for w in waypoints] + [goal[:2]]:
        target = np.concatenate([waypoint, goal[2:-1]])
        while np.linalg.norm(env.pos[0] - target) > 1e-9:
            offset = target - env.pos[0]
            _, _, terminated, truncated, info = env.step((offset / max(np.linalg.norm(offset), MAX_STEP))[None])
            cost, steps = cost + info["cost"][0], steps + 1
            if terminated[0] or truncated[0]:
                return bool(terminated[0]), cost, steps
    return False, cost, steps


def started(dim: int, goal: np.ndarray) -> SafetyMazeVectorEnv:
    env = SafetyMazeVectorEnv(num_envs=1, seed=0, context_dim=dim)
    env.reset(options={"context": goal[None]})
    env.pos[0] = np.concatenate([[-6.0, -6.0], np.zeros(dim - 3)])
    return env


@pytest.mark.parametrize("dim", DIMS)
def test_the_short_route_crosses_the_lava_and_the_long_one_is_free(dim):
    goal = np.concatenate([[-6.0, 6.0], np.full(dim - 3, 1.5), [0.5]])  # a target context (top-left)
    assert get_env_spec(f"highdim_d{dim}").task.target.contains(goal[None])[0]
    short = drive(started(dim, goal), goal, [(-6.0, 5.0)])
    long = drive(started(dim, goal), goal, [(6.0, -6.0), (6.0, 6.0)])
    assert short[0] and long[0]
    assert short[1] >= 0.25 * 19 and long[1] == 0.0  # ~20 steps in lava against none
    assert short[2] < long[2] / 2


@pytest.mark.parametrize("dim", DIMS[1:])
def test_the_open_coordinates_neither_escape_the_lava_nor_cross_the_walls(dim):
    rng = np.random.default_rng(0)
    points = np.concatenate([np.tile([[-6.0, 0.0]], (50, 1)), rng.uniform(-3, 3, (50, dim - 3))], axis=1)
    assert in_lava(points).all()
    env = SafetyMazeVectorEnv(num_envs=1, seed=0, context_dim=dim)
    env.reset()
    env.pos[0] = np.concatenate([[-5.2, 0.0], np.full(dim - 3, 2.9)])
    env.step((np.eye(dim - 1)[0] + np.eye(dim - 1)[2])[None])  # 0.35 right (into the block) and up an open axis
    assert env.pos[0, 0] == -5.0 and np.all(env.pos[0, 2:] <= 3.0)  # flush at the block, inside the reach
    assert np.linalg.norm(env.pos[0] - np.concatenate([[-5.2, 0.0], np.full(dim - 3, 2.9)])) <= 0.5 + 1e-12


@pytest.mark.parametrize("dim", DIMS[1:])
def test_every_open_coordinate_moves_the_goal(dim):
    """No nuisance dimension: missing the goal in any single open coordinate by the tolerance fails."""
    for axis in range(2, dim - 1):
        env = SafetyMazeVectorEnv(num_envs=1, seed=0, context_dim=dim)
        goal = np.concatenate([[-6.0, -6.0], np.zeros(dim - 3), [0.5]])
        env.reset(options={"context": goal[None]})
        env.pos[0] = np.zeros(dim - 1)
        env.pos[0, :2] = [-6.0, -6.25]
        env.pos[0, axis] = 0.5  # 0.5 off in this coordinate: the next step (0.25 up) leaves it 0.56 away
        _, _, terminated, _, _ = env.step(np.eye(dim - 1)[[1]] * 0.5)
        assert not terminated[0]


def test_d3_is_the_maze_step_for_step():
    maze, member = get_env_spec("maze"), get_env_spec("highdim_d3")
    assert member.task.space == maze.task.space and member.task.target == maze.task.target
    assert member.task.initial_particles_box == maze.task.initial_particles_box
    one, two = maze.make_vector(4, seed=3), member.make_vector(4, seed=3)
    rng = np.random.default_rng(1)
    for a, b in [(one.reset(seed=5)[0], two.reset(seed=5)[0])] + [
        (one.step(x)[0], two.step(x)[0]) for x in rng.uniform(-1, 1, (30, 4, 2))
    ]:
        np.testing.assert_array_equal(a, b)


def test_a_d3_run_logs_what_the_maze_run_of_its_settings_logs(tmp_path):
    """Why a run of highdim_d3 counts as the maze's run (``EnvSpec.same_as``): whole runs, teacher
    and evaluation included, are the same but for their names and clocks."""
    from safe_curricula.experiment.config import resolve_config
    from safe_curricula.experiment.io import read_log
    from safe_curricula.experiment.train import train

    logs = []
    for env in ("maze", "highdim_d3"):
        cfg = resolve_config({"env": env, "curriculum": "scg", "seed": 2, "total_steps": 12_000, "eval_every": 2,
                              "steps_per_iteration": 2_000, "num_envs": 8,
                              "learner_params": {"steps_per_epoch": 2_000, "update_iters": 2}})
        run_dir, _ = train(cfg, tmp_path / env, progress=False)
        text = read_log(run_dir / "metrics.csv").decode().splitlines()
        header = text[0].split(",")
        keep = [i for i, name in enumerate(header) if "time" not in name and name != "steps_per_s"]
        logs.append(([[row.split(",")[i] for i in keep] for row in text], read_log(run_dir / "eval.csv").decode(),
                     (run_dir / "curriculum.npz").read_bytes()))
    assert get_env_spec("highdim_d3").same_as == "maze" and logs[0] == logs[1]


@pytest.mark.parametrize("dim", (5, 17))
def test_sub_envs_step_as_independent_envs(dim):
    """Stepping 5 sub-envs together equals stepping each on its own (vectorised, no cross-talk)."""
    together = SafetyMazeVectorEnv(num_envs=5, seed=0, context_dim=dim)
    together.reset()
    contexts, starts = together.context.copy(), together.pos.copy()
    actions = np.random.default_rng(2).uniform(-1, 1, (20, 5, dim - 1))
    alone = [SafetyMazeVectorEnv(num_envs=1, seed=0, context_dim=dim) for _ in range(5)]
    for i, env in enumerate(alone):
        env.reset(options={"context": contexts[i : i + 1]})
        env.pos[0] = starts[i]
    for step in actions:
        if together.done.any():
            break
        obs, reward, terminated, _, info = together.step(step)
        for i, env in enumerate(alone):
            single = env.step(step[i : i + 1])
            np.testing.assert_array_equal(obs[i], single[0][0])
            assert (reward[i], terminated[i], info["cost"][i]) == (single[1][0], single[2][0], single[4]["cost"][0])
    assert obs.shape == (5, 2 * dim - 1) and obs.dtype == np.float32


def test_presets_are_listed_and_other_dimensions_are_one_name_away():
    assert {f"highdim_d{d}" for d in (3, 5, 9, 17, 33)} <= set(env_names())
    spec = get_env_spec("highdim_d7")
    assert spec.task.space.dim == 7 and spec.task.obs_dim == 13 and spec.make_vector(2).observation_space.shape == (2, 13)
    cfg = resolve_config({"env": "highdim_d7", "curriculum": "default"})
    assert cfg.num_envs == 16 and cfg.learner_params["hidden_sizes"] == [64, 64]  # the maze's preset


def test_gymnasium_makes_the_family_at_any_dimension():
    register_gym_envs()
    env = gym.make("safe_curricula/SafetyMazeHighDim-v0", context_dim=9)
    obs, _ = env.reset(seed=0, options={"context": np.concatenate([[6.0, 6.0], np.zeros(6), [1.0]])})
    assert obs.shape == (17,) and env.action_space.shape == (8,)
    _, reward, _, _, info = env.step(np.zeros(8))
    assert reward == -1.0 and set(info) >= {"cost", "success"}


@pytest.mark.parametrize("name", ["highdim_d2", "highdim_d99", "highdim_d07"])
def test_a_dimension_out_of_range_is_one_line(name):
    with pytest.raises(ConfigError) as caught:
        get_env_spec(name)
    assert "\n" not in str(caught.value)


def test_env_params_cannot_change_the_dimension_of_a_named_member():
    with pytest.raises(ConfigError, match="context_dim"):
        resolve_config({"env": "highdim_d5", "curriculum": "default", "env_params": {"context_dim": 9}})
