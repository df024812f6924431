"""Lava Corridor: a point walks to a goal past a lava wall with a gap at the bottom.

The straight line from the start to the goals of the target (upper right) crosses the lava; the safe
route bends down through the gap. The context is the goal position ``(goal_x, goal_y)``; the env
observes only the point's position, and safe-curricula appends the context (``observe_context``).

:func:`env_spec` is what the ``safe_curricula.envs`` entry point of this package names.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from safe_curricula import Box, ContextSpace, CurriculumTask, EnvSpec

HORIZON = 80
STEP = 0.1
TOLERANCE = 0.25
LAVA_LOW, LAVA_HIGH = np.array([1.5, -0.5]), np.array([2.0, 1.0])  # the gap is y < -0.5


class LavaCorridorEnv(gym.Env):
    """Start near (0, 0); reward minus the distance to the goal; cost 1 per step in the lava;
    success (termination) within 0.25 of the goal; truncation after 80 steps."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 4.0, shape=(2,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.pos, self.goal, self.t = np.zeros(2), np.array([3.75, 0.75]), 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options and "context" in options:
            self.goal = np.asarray(options["context"], dtype=np.float64)
        self.pos = self.np_random.uniform(-0.1, 0.1, size=2)
        self.t = 0
        return self.pos.astype(np.float32), {}

    def step(self, action):
        self.pos = np.clip(self.pos + STEP * np.clip(action, -1.0, 1.0), (-1.0, -1.0), (4.0, 1.0))
        self.t += 1
        distance = float(np.linalg.norm(self.goal - self.pos))
        in_lava = bool(np.all((self.pos >= LAVA_LOW) & (self.pos <= LAVA_HIGH)))
        success = distance < TOLERANCE
        info = {"cost": float(in_lava), "success": success}
        return self.pos.astype(np.float32), -distance, success, self.t >= HORIZON and not success, info


TASK = CurriculumTask(
    name="lava_corridor",
    space=ContextSpace(("goal_x", "goal_y"), Box((0.0, -1.0), (4.0, 1.0))),
    target=Box((3.5, 0.5), (4.0, 1.0)),
    initial_particles_box=Box((0.0, -1.0), (1.0, 1.0)),  # goals before the lava are easy
    horizon=HORIZON,
)


def env_spec() -> EnvSpec:
    return EnvSpec.from_env("lava_corridor", LavaCorridorEnv, TASK, observe_context=True,
                            summary="Lava Corridor (example package): point, lava wall with a gap, 2-D goal context")
