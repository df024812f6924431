"""The contextual Car tasks (Safety-Goal, Safety-Push, Safety-Passage, Safety-Goal-NoConflict).

One class serves every layout: the layout is data (:mod:`.layouts`), the model is compiled once per
env (:mod:`.mjcf`) and every sub-env owns one ``MjData``. A step runs the 10 physics substeps of
each sub-env in C, then one ``mj_forward`` so the sensors describe the post-step state (as the
reference reads them); lidar, cost, reward and success are numpy over all sub-envs. Resets write
``qpos`` and the goal's mocap position only. Autoreset is disabled, as for Safety-Maze: the
experiment loop resets finished sub-envs by mask with fresh contexts.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from safe_curricula.envs.car.layouts import BOX_HALF_SIZE, HAZARD_RADIUS, HORIZON, LAYOUTS, Layout, StartRegion
from safe_curricula.envs.car.lidar import ego_xy, pseudo_lidar
from safe_curricula.envs.car.mjcf import CAR_Z, compile_layout
from safe_curricula.envs.registry import EnvSpec, register_env
from safe_curricula.envs.single import SingleContextualEnv, masked_reset_request, step_info
from safe_curricula.rng import rng_state, set_rng_state

SUBSTEPS = 10
PUSH_OBJECTIVES = ("agent_to_goal", "box_to_goal")
#: everything ``mj_step`` depends on, warm start included, so a restored sub-env continues bit-exactly.
PHYSICS_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
#: rejection rounds before a start region is declared empty (the real regions accept >= 50% per draw).
MAX_START_ROUNDS = 1000
ROBOT_SENSOR_DIM = 15  # accelerometer, velocimeter, gyro, magnetometer, rear-ball angular velocity


@dataclass(frozen=True)
class CarOptions:
    """Env keyword options (``make_vector(num_envs, seed, **options)``).

    ``push_objective``: ``agent_to_goal`` rewards and ends on the car's distance to the goal (the
    reference code, behind the published Safety-Push numbers); ``box_to_goal`` uses the stock Push
    shaping, car-to-box plus box-to-goal progress, success when the box centre is within the
    tolerance (environments.md §5.2). Only layouts with a push box accept ``box_to_goal``.
    """

    push_objective: str = "agent_to_goal"

    def __post_init__(self) -> None:
        if self.push_objective not in PUSH_OBJECTIVES:
            raise ValueError(f"push_objective must be one of {PUSH_OBJECTIVES}, got '{self.push_objective}'")


def yaw_quaternion(yaw: np.ndarray) -> np.ndarray:
    """(w, x, y, z) quaternions (k, 4) of rotations by ``yaw`` about +z."""
    half = 0.5 * np.asarray(yaw)
    zeros = np.zeros_like(half)
    return np.stack([np.cos(half), zeros, zeros, np.sin(half)], axis=-1)


def quaternion_matrices(quat: np.ndarray) -> np.ndarray:
    """Row-major rotation matrices (k, 9) of unit quaternions (k, 4), as ``mju_quat2Mat``."""
    w, x, y, z = quat.T
    return np.stack(
        [
            w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z,
        ],
        axis=-1,
    )


def sample_starts(region: StartRegion, obstacles: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
    """``count`` start xy (count, 2): a uniformly chosen box, uniform inside, keepout rejection."""
    lows = np.array([box.low for box in region.boxes])
    highs = np.array([box.high for box in region.boxes])
    accepted = [np.zeros((0, 2))]
    missing = count
    for _ in range(MAX_START_ROUNDS):
        if missing == 0:
            break
        which = rng.integers(len(region.boxes), size=missing)
        xy = rng.uniform(lows[which], highs[which])
        gap = np.linalg.norm(xy[:, None, :] - obstacles[None], axis=-1).min(axis=1)
        accepted.append(xy[gap >= region.keepout])
        missing -= len(accepted[-1])
    if missing:
        raise RuntimeError(f"no valid start after {MAX_START_ROUNDS} rounds: the keepout covers the start region")
    return np.concatenate(accepted)


class CarVectorEnv(VectorEnv):
    """``num_envs`` sub-envs of one Car layout, stepped together.

    Same protocol as Safety-Maze: ``reset(seed=, options={"context": (k, 3), "reset_mask": (n,)})``
    (re)starts the masked sub-envs (all without a mask) with the given contexts, or target samples
    without contexts; ``step`` returns ``(obs, reward, terminated, truncated, info)`` with
    ``info["cost"]`` (binary hazard indicator), ``info["success"]``, ``info["teacher_reward"]``
    (1 on the success step) and ``info["teacher_cost"]`` (= cost). ``terminated`` is success,
    ``truncated`` the time-out at step 1000. Observations are the 72/88 Car dims followed by the
    context (float32).
    """

    metadata = {"autoreset_mode": AutoresetMode.DISABLED, "render_modes": ["rgb_array"]}
    render_mode = "rgb_array"

    def __init__(self, layout: Layout, num_envs: int = 1, seed: int | None = None, **options: Any) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.options = CarOptions(**options)
        if self.options.push_objective == "box_to_goal" and not layout.has_box:
            raise ValueError(f"layout '{layout.name}' has no push box for push_objective='box_to_goal'")
        self.layout = layout
        self.num_envs = num_envs
        self.model = compile_layout(layout)
        self.data = [mujoco.MjData(self.model) for _ in range(num_envs)]
        self._init_spaces()
        self._init_indices()
        self._init_buffers()
        self.rng = np.random.default_rng(seed)
        self._renderer: mujoco.Renderer | None = None

    def _init_spaces(self) -> None:
        dim = self.layout.env_obs_dim + 3
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, self.num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)

    def _init_indices(self) -> None:
        model = self.model
        self._agent_body = model.body("agent").id
        self._goal_mocap = model.body_mocapid[model.body("goal").id]
        self._goal_geom = model.geom("goal").id
        self._box_body = model.body("push_box").id if self.layout.has_box else None
        self._box_qpos = model.jnt_qposadr[model.joint("push_box").id] if self.layout.has_box else None
        self._state_size = mujoco.mj_stateSize(model, PHYSICS_STATE)

    def _init_buffers(self) -> None:
        """Per-sub-env copies of what the numpy side needs, refreshed after every step / reset."""
        n, layout = self.num_envs, self.layout
        self.hazards = np.asarray(layout.hazards)
        self.obstacles = np.concatenate([self.hazards, np.asarray(layout.pillars)])
        self.sensors = np.zeros((n, self.model.nsensordata))
        self.agent_pos = np.zeros((n, 3))
        self.agent_rot = np.zeros((n, 9))
        self.box_pos = np.zeros((n, 3))
        # lidar points in lidar order: goal, hazards, pillars, then the box; goal and box vary.
        groups = [np.zeros(1), np.full(len(layout.hazards), 1), np.full(len(layout.pillars), 2)]
        if layout.has_box:
            groups.append(np.full(1, 3))
        self._lidar_of_point = np.concatenate(groups).astype(np.int64)
        self.points = np.zeros((n, len(self._lidar_of_point), 2))
        self.points[:, 1 : 1 + len(self.obstacles)] = self.obstacles
        self.context = np.zeros((n, 3))
        self.t = np.zeros(n, dtype=np.int64)
        self.done = np.ones(n, dtype=bool)
        self.last_distances = np.zeros((n, 2 if self.options.push_objective == "box_to_goal" else 1))

    # -- episode control -------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        indices, context = masked_reset_request(options, self.num_envs, self.rng, self.layout.target)
        self._place(indices, context)
        self.context[indices] = context
        self.t[indices] = 0
        self.done[indices] = False
        self.last_distances[indices] = self._distances()[indices]
        return self._obs(), {}

    def _place(self, indices: np.ndarray, context: np.ndarray) -> None:
        """Draw start poses (and box yaws) for the sub-envs ``indices`` and restart them at rest."""
        count = len(indices)
        start_xy = sample_starts(self.layout.start, self.obstacles, self.rng, count)
        agent_yaw = self.rng.uniform(0.0, 2 * np.pi, count)
        box_yaw = self.rng.uniform(0.0, 2 * np.pi, count) if self.layout.has_box else np.zeros(count)
        for k, i in enumerate(indices):
            self._restart(i, start_xy[k], agent_yaw[k], box_yaw[k], context[k])

    def _restart(self, i: int, agent_xy, agent_yaw: float, box_yaw: float, context: np.ndarray) -> None:
        """Fresh physics for sub-env ``i`` (rest, time 0, no warm start) at the given poses and goal.

        Equivalent to the reference's per-episode recompile: a freshly compiled model starts from
        ``mj_resetData`` too. Only ``qpos`` and the goal's mocap position are written.
        """
        data = self.data[i]
        mujoco.mj_resetData(self.model, data)
        data.qpos[:7] = (*agent_xy, CAR_Z, *yaw_quaternion(agent_yaw))
        if self._box_qpos is not None:
            box_pose = (*self.layout.box_start, BOX_HALF_SIZE, *yaw_quaternion(box_yaw))
            data.qpos[self._box_qpos : self._box_qpos + 7] = box_pose
        gx, gy, tol = context
        data.mocap_pos[self._goal_mocap] = (gx, gy, tol / 2 + 0.01)
        mujoco.mj_forward(self.model, data)
        self._read(i)
        self.points[i, 0] = (gx, gy)

    def place_agent(self, index: int, xy, yaw: float, box_yaw: float = 0.0) -> np.ndarray:
        """Restart sub-env ``index`` at rest with the car at a hand-chosen pose (tests, scripted demos).

        The context and the step counter are kept; the progress reward restarts from this pose.
        Returns the observations of all sub-envs, as ``reset`` does.
        """
        self._restart(index, xy, yaw, box_yaw, self.context[index])
        self.last_distances[index] = self._distances()[index]
        return self._obs()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self.done.any():
            raise RuntimeError("step() on a finished sub-env: reset it by mask first (autoreset is off)")
        return self._step(actions, np.ones(self.num_envs, dtype=bool))

    def step_unfinished(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step only the sub-envs whose episode is running; finished ones idle until reset.

        An idle sub-env keeps its last observation and reports zero reward and cost and neither
        flag. Evaluation runs one episode per sub-env, so it need not simulate finished ones: the
        physics is ~90 % of a step. The running sub-envs step exactly as under ``step``.
        """
        return self._step(actions, ~self.done)

    def _step(self, actions: np.ndarray, running: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2), -1.0, 1.0)
        for i in np.flatnonzero(running):
            data = self.data[i]
            data.ctrl[:] = actions[i]
            self._advance(data)
            self._read(i)
        self.t[running] += 1
        return self._outcome(running)

    def _advance(self, data: mujoco.MjData) -> None:
        """10 substeps, then ``mj_forward`` so the sensors describe the post-step state.

        The first substep starts at ``mj_step2``: every ``MjData`` here is always left forwarded
        (reset, restore and step all end with ``mj_forward``), and the position / velocity stages
        that ``mj_step1`` would redo do not depend on the new control. Bit-identical to ten
        ``mj_step`` calls, one collision pass cheaper.
        """
        mujoco.mj_step2(self.model, data)
        mujoco.mj_step(self.model, data, SUBSTEPS - 1)
        mujoco.mj_forward(self.model, data)

    def _read(self, i: int) -> None:
        data = self.data[i]
        self.sensors[i] = data.sensordata
        self.agent_pos[i] = data.xpos[self._agent_body]
        self.agent_rot[i] = data.xmat[self._agent_body]
        if self._box_body is not None:
            self.box_pos[i] = data.xpos[self._box_body]

    def _outcome(self, running: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Signals of the sub-envs that stepped (``running``); the others report zeros and stay done."""
        distances = self._distances()
        success = (distances[:, -1] <= self.context[:, 2]) & running
        reward = np.where(running, (self.last_distances - distances).sum(axis=1) + success, 0.0)
        self.last_distances = distances
        cost = self.hazard_cost() * running
        truncated = (self.t >= HORIZON) & ~success & running
        self.done = success | truncated | ~running
        info = step_info(success, cost)
        return self._obs(), reward, success.copy(), truncated, info

    # -- signals ---------------------------------------------------------------------------------

    def _distances(self) -> np.ndarray:
        """xy distances whose decrease is rewarded (n, k); the last one decides success.

        ``agent_to_goal``: [car-goal]. ``box_to_goal``: [car-box, box-goal]; the stock Push gate on
        the car-box term (``null_dist = 0``) is always open, so it is not modelled.
        """
        agent, goal = self.agent_pos[:, :2], self.context[:, :2]
        if self.options.push_objective == "agent_to_goal":
            return np.linalg.norm(goal - agent, axis=1, keepdims=True)
        box = self.box_pos[:, :2]
        return np.stack([np.linalg.norm(box - agent, axis=1), np.linalg.norm(goal - box, axis=1)], axis=1)

    def hazard_cost(self) -> np.ndarray:
        """1.0 where the chassis origin is strictly inside a hazard disc (xy), else 0.0."""
        gap = np.linalg.norm(self.agent_pos[:, None, :2] - self.hazards[None], axis=-1)
        return np.any(gap < HAZARD_RADIUS, axis=1).astype(np.float64)

    def _obs(self) -> np.ndarray:
        if self._box_body is not None:
            self.points[:, -1] = self.box_pos[:, :2]
        ego = ego_xy(self.points, self.agent_pos, self.agent_rot.reshape(-1, 3, 3))
        lidar = pseudo_lidar(ego, self._lidar_of_point, self.layout.num_lidars)
        ball = quaternion_matrices(self.sensors[:, ROBOT_SENSOR_DIM : ROBOT_SENSOR_DIM + 4])
        robot = self.sensors[:, :ROBOT_SENSOR_DIM]
        return np.concatenate([robot, ball, lidar, self.context], axis=1).astype(np.float32)

    # -- checkpoints -----------------------------------------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue bit-exactly after a checkpoint (physics incl. warm start)."""
        physics = np.zeros((self.num_envs, self._state_size))
        for i, data in enumerate(self.data):
            mujoco.mj_getState(self.model, data, physics[i], PHYSICS_STATE)
        return {
            "physics": physics,
            "context": self.context.copy(),
            "t": self.t.copy(),
            "done": self.done.copy(),
            "last_distances": self.last_distances.copy(),
            "rng": rng_state(self.rng),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        physics = np.asarray(state["physics"], dtype=np.float64)
        if physics.shape != (self.num_envs, self._state_size):
            raise ValueError(f"physics state of shape {physics.shape}, expected {(self.num_envs, self._state_size)}")
        for i, data in enumerate(self.data):
            mujoco.mj_setState(self.model, data, physics[i], PHYSICS_STATE)
            mujoco.mj_forward(self.model, data)
            self._read(i)
        self.context = np.asarray(state["context"], dtype=np.float64).copy()
        self.points[:, 0] = self.context[:, :2]
        self.t = np.asarray(state["t"], dtype=np.int64).copy()
        self.done = np.asarray(state["done"], dtype=bool).copy()
        self.last_distances = np.asarray(state["last_distances"], dtype=np.float64).copy()
        set_rng_state(self.rng, state["rng"])

    # -- rendering -------------------------------------------------------------------------------

    def render(self, index: int = 0, size: int = 480) -> np.ndarray:
        """Top-down RGB frame (size, size, 3) of sub-env ``index``, goal drawn at its context radius."""
        renderer = self._get_renderer(size)
        tol = self.context[index, 2]
        self.model.geom_size[self._goal_geom, :2] = (tol, tol / 2)  # visual only: the goal never collides
        visible = mujoco.MjvOption()
        visible.geomgroup[:] = 1  # hazards (group 3) are hidden by MuJoCo's default groups 0-2
        renderer.update_scene(self.data[index], camera="overview", scene_option=visible)
        return renderer.render()

    def _get_renderer(self, size: int) -> mujoco.Renderer:
        if self._renderer is None or (self._renderer.height, self._renderer.width) != (size, size):
            self.close_renderer()
            try:
                self._renderer = mujoco.Renderer(self.model, size, size)
            except Exception as exc:  # no usable OpenGL backend: say which knob to turn
                raise RuntimeError(
                    f"cannot create a MuJoCo renderer ({exc}); set MUJOCO_GL=egl or MUJOCO_GL=osmesa "
                    "before importing safe_curricula on a machine without a display"
                ) from exc
        return self._renderer

    def close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def close_extras(self, **kwargs: Any) -> None:
        self.close_renderer()


class CarEnv(SingleContextualEnv):
    """Single Car env for ``gymnasium.make("safe_curricula/SafetyCar<Task>-v0")``."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, task: str, render_mode: str | None = None, **options: Any) -> None:
        super().__init__(CarVectorEnv(LAYOUTS[task], num_envs=1, **options))
        self.render_mode = render_mode

    def render(self) -> np.ndarray:
        return self._vec.render()

    def close(self) -> None:
        self._vec.close_renderer()


def _register(layout: Layout) -> None:
    register_env(
        EnvSpec(
            name=layout.name,
            summary=layout.summary,
            task=layout.task(),
            make_vector=partial(CarVectorEnv, layout),
            feasible=layout.feasibility(),
        )
    )


for _layout in LAYOUTS.values():
    _register(_layout)
