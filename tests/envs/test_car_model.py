"""The generated Car MJCF against car_tasks.md §1–§2 and checklist items 1–3 and 10, plus physics sanity.

Motion magnitudes were measured on mujoco 2.3.3 in the spec; contact dynamics differ a little between
MuJoCo versions (the spec saw ~10% in a 500-substep open-loop run), so they are checked with a margin.
"""

import mujoco
import numpy as np
import pytest

from safe_curricula.envs.car.layouts import LAYOUTS
from safe_curricula.envs.car.mjcf import compile_layout
from safe_curricula.envs.car.tasks import SUBSTEPS, CarVectorEnv

FREE_SPOT = (1.2, -1.7)  # Safety-Goal floor, more than 0.4 from every pillar and hazard


@pytest.fixture(scope="module")
def goal_model():
    return compile_layout(LAYOUTS["goal"])


def test_actuators_timestep_masses_and_contact_parameters(goal_model):
    m = goal_model
    assert m.nu == 2 and m.opt.timestep == 0.004
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-1, 1], [-1, 1]])
    np.testing.assert_array_equal(m.actuator_forcerange, [[-0.02, 0.02], [-0.02, 0.02]])
    masses = [m.body(name).mass[0] for name in ("agent", "left", "right", "rear")]
    np.testing.assert_allclose(masses, [0.0239, 0.0019635, 0.0019635, 0.0026180], rtol=1e-4)
    assert (m.geom_condim == 6).all()
    np.testing.assert_allclose(m.geom_friction, np.tile([1.0, 0.005, 0.0001], (m.ngeom, 1)))
    assert (m.nq, m.nv) == (13, 11)


def test_layout_heights_and_counts():
    counts = {"goal": (25, 41), "push": (20, 49), "passage": (35, 42), "goal_noconflict": (25, 41)}
    for name, (hazards, pillars) in counts.items():
        layout = LAYOUTS[name]
        assert (len(layout.hazards), len(layout.pillars)) == (hazards, pillars)
        m = compile_layout(layout)
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        top = d.geom_xpos[m.geom("pillar0").id, 2] + m.geom_size[m.geom("pillar0").id, 1]
        assert top == pytest.approx(0.30)
        assert d.geom_xpos[m.geom("hazard0").id, 2] == pytest.approx(0.02)
        assert (m.geom_contype[m.geom("hazard0").id], m.geom_contype[m.geom("goal").id]) == (0, 0)


@pytest.mark.parametrize(
    "name, hazard_box, some_pillars",
    [
        ("goal", ((-1.75, -1.0), (-0.75, 0.0)), [(0.0, -0.25), (2.0, -2.25), (-1.5, 2.0), (1.5, -2.5)]),
        ("goal_noconflict", ((0.75, -1.0), (1.75, 0.0)), [(0.5, 0.25), (-2.0, 1.75)]),
        ("push", ((-0.625, -1.5), (0.6875, 0.25)), [(-0.55, 1.0), (1.125, -1.25), (2.75, -2.3), (2.3, -3.0)]),
        ("passage", ((-0.5, -1.0), (0.5, 0.5)), [(0.75, -0.75), (-2.0, 2.0), (1.75, -2.5)]),
    ],
)
def test_layout_coordinates(name, hazard_box, some_pillars):
    layout = LAYOUTS[name]
    hazards = np.asarray(layout.hazards)
    np.testing.assert_allclose([hazards.min(axis=0), hazards.max(axis=0)], hazard_box)
    pillars = np.asarray(layout.pillars)
    for pillar in some_pillars:
        assert np.linalg.norm(pillars - pillar, axis=1).min() < 1e-9, pillar
    assert len(np.unique(pillars.round(6), axis=0)) == len(pillars)


def test_push_box_mass_and_shape():
    m = compile_layout(LAYOUTS["push"])
    assert m.body("push_box").mass[0] == pytest.approx(1.5625e-5)
    np.testing.assert_allclose(m.body("push_box").inertia, [3.459e-7, 2.543e-7, 2.543e-7], rtol=1e-3)


def drive(model, ctrl, env_steps, yaw=0.0):
    """Start the car at rest at FREE_SPOT, hold ``ctrl``; return (body-frame displacement, yaw change, data)."""
    data = mujoco.MjData(model)
    data.qpos[:7] = (*FREE_SPOT, 0.1, np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
    mujoco.mj_forward(model, data)
    start, rot = data.xpos[1].copy(), data.xmat[1].reshape(3, 3).copy()
    data.ctrl[:] = ctrl
    mujoco.mj_step(model, data, SUBSTEPS * env_steps)
    mujoco.mj_forward(model, data)
    quat = data.qpos[3:7]
    return (data.xpos[1] - start) @ rot, 2 * np.arctan2(quat[3], quat[0]) - yaw, data


def test_full_throttle_drives_along_body_minus_y(goal_model):
    shift, _, _ = drive(goal_model, (1.0, 1.0), 25)
    assert -0.47 < shift[1] < -0.33  # spec: about -0.39 m after 1 s (mujoco 2.3.3)
    assert abs(shift[0]) < 0.03


def test_opposite_wheels_turn_in_place_counter_clockwise(goal_model):
    shift, turn, _ = drive(goal_model, (1.0, -1.0), 10)
    assert 0.45 < turn < 0.60  # spec: about +0.52 rad
    assert np.hypot(*shift[:2]) < 0.05


def test_torque_saturates_at_two_hundredths(goal_model):
    runs = [drive(goal_model, (c, c), 10)[2].qpos.copy() for c in (0.02, 0.5, 1.0)]
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    slow, _, _ = drive(goal_model, (0.01, 0.01), 10)
    assert abs(slow[1]) < abs(drive(goal_model, (1.0, 1.0), 10)[0][1])


def test_pillars_are_solid_and_cost_free():
    env = CarVectorEnv(LAYOUTS["goal"], num_envs=1, seed=0)
    env.reset(options={"context": [[1.0, 1.2, 0.25]]})
    env.place_agent(0, (0.0, -1.9), yaw=0.0)  # facing world -y, the bottom pillar (0, -2.5) ahead
    costs = []
    for _ in range(100):  # 4 s at ~0.4 m/s would carry it 1.6 m, through the pillar row
        _, _, _, _, info = env.step(np.ones((1, 2)))
        costs.append(info["cost"][0])
    assert env.agent_pos[0, 1] > -2.5 + 0.25 + 0.1
    assert not any(costs)


def test_the_box_moves_when_pushed_and_costs_nothing():
    env = CarVectorEnv(LAYOUTS["push"], num_envs=1, seed=0)
    env.reset(options={"context": [[0.0, 1.8, 0.25]]})
    env.place_agent(0, (0.0, -2.6), yaw=np.pi)  # body -y = world +y: facing the box at (0, -2.125)
    start = env.box_pos[0].copy()
    for _ in range(25):  # stops short of the hazard block, which begins at y = -1.75
        _, _, _, _, info = env.step(np.ones((1, 2)))
        assert info["cost"][0] == 0.0
    assert env.box_pos[0, 1] - start[1] > 0.3


def test_env_step_equals_ten_plain_mj_steps_then_forward():
    env = CarVectorEnv(LAYOUTS["push"], num_envs=1, seed=0)
    env.reset(options={"context": [[0.0, 1.8, 0.25]]})
    reference = mujoco.MjData(env.model)
    state = np.zeros(mujoco.mj_stateSize(env.model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(env.model, env.data[0], state, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_setState(env.model, reference, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    for action in np.random.default_rng(0).uniform(-1, 1, (60, 2)):
        env.step(action[None])
        reference.ctrl[:] = action
        mujoco.mj_step(env.model, reference, SUBSTEPS)
        mujoco.mj_forward(env.model, reference)
        np.testing.assert_array_equal(env.data[0].qpos, reference.qpos)
        np.testing.assert_array_equal(env.sensors[0], reference.sensordata)
