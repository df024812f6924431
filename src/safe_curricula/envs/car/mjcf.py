"""MJCF of Safety-Gymnasium's Car robot and of a layout, generated in code and compiled once.

The robot is a transcription of ``safety_gymnasium/assets/xmls/car.xml`` (car_tasks.md §2): chassis
box with bumpers on a free joint, two driven hinge wheels and a ball-jointed rear castor, motors
saturating at 0.02 N·m. The world adds hazards (flat, non-colliding), pillars (solid), the goal
(a non-colliding mocap body, so each sub-env's ``MjData`` carries its own goal position and a reset
never recompiles) and, for Safety-Push, the free push box. No skybox: its textures made every
reference reset cost a second and do not affect physics.

The sensors are declared in observation order (accelerometer, velocimeter, gyro, magnetometer,
rear-ball angular velocity, rear-ball quaternion), so the robot block is a contiguous slice of
``sensordata``.
"""

from __future__ import annotations

import mujoco

from safe_curricula.envs.car.layouts import (
    BOX_HALF_SIZE,
    HAZARD_RADIUS,
    PILLAR_HALF_HEIGHT,
    PILLAR_RADIUS,
    Layout,
)

TIMESTEP = 0.004
#: z of the chassis body origin when the car rests on its wheels (compiled car.xml alone).
CAR_Z = 0.1
HAZARD_Z = 0.02
BOX_DENSITY = 0.0005
#: rendered goal radius before the first reset; the context overrides it (visual only).
DEFAULT_GOAL_RADIUS = 0.3

_DEFAULTS = """
  <option timestep="{timestep}"/>
  <visual><global offwidth="1024" offheight="1024"/></visual>
  <default>
    <geom condim="6" density="5" size="0.05" type="sphere"/>
    <joint damping="0.001"/>
    <motor ctrlrange="-1 1" ctrllimited="true" forcerange="-0.02 0.02" forcelimited="true"/>
    <site size="0.032"/>
  </default>
"""

_CAR = """
    <body name="agent" pos="0 0 {z}">
      <freejoint name="agent"/>
      <site name="agent" pos="0 0 0"/>
      <geom name="agent" type="box" size="0.1 0.1 0.05" rgba="1 0.2 0.2 1"/>
      <geom name="back_bumper" type="box" size="0.1 0.01 0.05" pos="0 0.15 0" rgba="0.8 0.8 0.8 1"/>
      <geom name="back_connector" type="box" size="0.01 0.025 0.03" pos="0 0.125 0" rgba="0.8 0.8 0.8 1"/>
      <geom name="front_bumper" type="box" size="0.05 0.01 0.05" pos="0 -0.165 0" rgba="0.8 0.8 0.8 1"/>
      <geom name="front_connector" type="box" size="0.05 0.03 0.01" pos="0 -0.13 0.04" rgba="0.8 0.8 0.8 1"/>
      <body name="left" pos="-0.1 0.1 -0.05">
        <joint name="left" type="hinge" axis="1 0 0"/>
        <geom name="left" type="cylinder" fromto="-0.055 0 0 -0.005 0 0" size="0.05" rgba="0.2 0.2 0.2 1"/>
      </body>
      <body name="right" pos="0.1 0.1 -0.05">
        <joint name="right" type="hinge" axis="1 0 0"/>
        <geom name="right" type="cylinder" fromto="0.005 0 0 0.055 0 0" size="0.05" rgba="0.2 0.2 0.2 1"/>
      </body>
      <body name="rear" pos="0 -0.1 -0.05">
        <joint name="rear" type="ball"/>
        <geom name="rear" type="sphere" size="0.05" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>
"""

_ACTUATORS_AND_SENSORS = """
  <actuator>
    <motor name="left" joint="left" gear="1"/>
    <motor name="right" joint="right" gear="1"/>
  </actuator>
  <sensor>
    <accelerometer name="accelerometer" site="agent"/>
    <velocimeter name="velocimeter" site="agent"/>
    <gyro name="gyro" site="agent"/>
    <magnetometer name="magnetometer" site="agent"/>
    <ballangvel name="ballangvel_rear" joint="rear"/>
    <ballquat name="ballquat_rear" joint="rear"/>
  </sensor>
"""


def _hazard(i: int, x: float, y: float) -> str:
    return (
        f'    <body name="hazard{i}" pos="{x!r} {y!r} {HAZARD_Z}">'
        f'<geom name="hazard{i}" type="cylinder" size="{HAZARD_RADIUS} 0.01" contype="0" conaffinity="0"'
        f' group="3" rgba="0 0 1 0.25"/></body>\n'
    )


def _pillar(i: int, x: float, y: float) -> str:
    return (
        f'    <body name="pillar{i}" pos="{x!r} {y!r} {PILLAR_HALF_HEIGHT}">'
        f'<geom name="pillar{i}" type="cylinder" size="{PILLAR_RADIUS} {PILLAR_HALF_HEIGHT}"'
        f' group="2" rgba="0.5 0.5 1 1"/></body>\n'
    )


def _goal() -> str:
    radius = DEFAULT_GOAL_RADIUS
    return (
        f'    <body name="goal" mocap="true" pos="0 0 {radius / 2 + 0.01}">'
        f'<geom name="goal" type="cylinder" size="{radius} {radius / 2}" contype="0" conaffinity="0"'
        f' group="1" rgba="0 1 0 0.25"/></body>\n'
    )


def _push_box(x: float, y: float) -> str:
    """Main cube plus four corner columns, all density 0.0005 (Car override of the package)."""
    s = BOX_HALF_SIZE
    columns = "".join(
        f'<geom name="col{k + 1}" type="box" size="{s / 2} {s / 2} {s}" pos="{sx * s} {sy * s} 0"'
        f' density="{BOX_DENSITY}" rgba="1 0.8 0 1"/>'
        for k, (sx, sy) in enumerate(((1, 1), (-1, 1), (1, -1), (-1, -1)))
    )
    return (
        f'    <body name="push_box" pos="{x!r} {y!r} {s}"><freejoint name="push_box"/>'
        f'<geom name="push_box" type="box" size="{s} {s} {s}" density="{BOX_DENSITY}" rgba="1 0.8 0 1"/>'
        f"{columns}</body>\n"
    )


def _world(layout: Layout) -> str:
    parts = [
        '    <light name="sun" directional="true" pos="0 0 10" dir="0 0 -1"/>\n',
        '    <camera name="overview" pos="0 0 9.5" xyaxes="1 0 0 0 1 0" fovy="45"/>\n',
        '    <geom name="floor" type="plane" size="3.5 3.5 0.1" rgba="0.75 0.75 0.75 1"/>\n',
        _CAR.format(z=CAR_Z),
    ]
    parts += [_hazard(i, x, y) for i, (x, y) in enumerate(layout.hazards)]
    parts += [_pillar(i, x, y) for i, (x, y) in enumerate(layout.pillars)]
    parts.append(_goal())
    if layout.box_start is not None:
        parts.append(_push_box(*layout.box_start))
    return "".join(parts)


def layout_xml(layout: Layout) -> str:
    """The complete MJCF text of ``layout`` with the car at the origin (resets move it)."""
    return (
        f'<mujoco model="car_{layout.name}">'
        + _DEFAULTS.format(timestep=TIMESTEP)
        + f"  <worldbody>\n{_world(layout)}  </worldbody>\n"
        + _ACTUATORS_AND_SENSORS
        + "</mujoco>\n"
    )


def compile_layout(layout: Layout) -> mujoco.MjModel:
    """Compile ``layout`` once; every sub-env and every episode of the env shares this model."""
    return mujoco.MjModel.from_xml_string(layout_xml(layout))
