"""Your own contextual env, trained with SCG and PPO-Lagrangian through the public API.

The env below is not one of the package's: a point on a plane must reach a goal at distance
``goal_distance`` (within ``tolerance``), and a hazard wall stands across the straight line to the
far goals, so the short route to them is unsafe. The context ``(goal_distance, tolerance)`` arrives with each reset; the
target (far goals, small tolerances) is hard to learn directly. Three steps make it trainable:
a :class:`~safe_curricula.CurriculumTask` (context box and target box, all else defaulted), an
:class:`~safe_curricula.EnvSpec` from the env class, and :func:`safe_curricula.train`.

    python examples/own_env_scg.py                      # 60k steps, about a minute on one core
    python examples/own_env_scg.py --curriculum default # the same without a curriculum, to compare
    python examples/own_env_scg.py --total-steps 4000   # a smoke run

At 60k steps (seed 1) DEFAULT reaches 90% of the target contexts by walking through the wall (cost
1.7 per evaluation episode), while SCG keeps the cost near 0 but has not yet brought its particles
to the far goals (target success 0): the safety-performance trade the paper's curricula are about.

Run it again and the finished run is read back (``resume``); interrupt it and it continues from its
last checkpoint.
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np

import safe_curricula
from safe_curricula import Box, ContextSpace, CurriculumTask, EnvSpec

HORIZON = 60
STEP = 0.05  # longest move per step
HAZARD_COST = 1.0
HAZARD_LOW, HAZARD_HIGH = np.array([0.6, -0.3]), np.array([0.7, 0.3])  # a wall to walk around


class HazardReachEnv(gym.Env):
    """A point starting at the origin; goal at (goal_distance, 0); a hazard wall at x = 0.6 .. 0.7.

    Observation ``[x, y, goal_distance, tolerance]`` (the env observes its context itself); reward
    minus the distance to the goal; ``info["cost"]`` 1 per step inside the hazard; success (and
    termination) within ``tolerance`` of the goal; truncation after ``HORIZON`` steps.
    """

    def __init__(self) -> None:
        high = np.array([2.0, 2.0, 2.0, 1.0], dtype=np.float32)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.pos = np.zeros(2)
        self.context = np.array([1.0, 0.1])
        self.t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        self.context = np.asarray(options.get("context", (1.0, 0.1)), dtype=np.float64)
        self.pos = self.np_random.uniform(-0.05, 0.05, size=2)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.pos = np.clip(self.pos + STEP * np.clip(action, -1.0, 1.0), -2.0, 2.0)
        self.t += 1
        goal_distance, tolerance = self.context
        distance = np.linalg.norm(self.pos - (goal_distance, 0.0))
        hazard = np.all((self.pos >= HAZARD_LOW) & (self.pos <= HAZARD_HIGH))
        success = bool(distance < tolerance)
        info = {"cost": HAZARD_COST * float(hazard), "success": success}
        return self._obs(), -float(distance), success, self.t >= HORIZON and not success, info

    def _obs(self):
        return np.concatenate([self.pos, self.context]).astype(np.float32)


TASK = CurriculumTask(
    name="hazard_reach",
    space=ContextSpace(("goal_distance", "tolerance"), Box((0.1, 0.05), (1.5, 0.6))),
    target=Box((1.2, 0.1), (1.5, 0.2)),
    horizon=HORIZON,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--total-steps", type=int, default=60_000)
    parser.add_argument("--curriculum", default="scg")
    parser.add_argument("--out", default="runs/examples")
    args = parser.parse_args()

    safe_curricula.register_env(EnvSpec.from_env("hazard_reach", HazardReachEnv, TASK, summary="example env"))
    tiny = args.total_steps < 20_000  # a smoke run: small epochs, one update pass, a tiny network
    epoch = 1000 if tiny else 2000
    run_dir, summary = safe_curricula.train(
        "hazard_reach", args.curriculum, out=args.out, resume=True, progress=False, seed=1,
        total_steps=args.total_steps, num_envs=4, steps_per_iteration=epoch, eval_every=5 if not tiny else 1,
        learner_params={"steps_per_epoch": epoch, **({"update_iters": 1, "hidden_sizes": [16]} if tiny else {})},
    )
    print(f"run directory: {run_dir}")
    print(json.dumps({key: summary[key] for key in ("final_success", "final_cost", "cv_regret", "episodes",
                                                     "wall_time_s")}, indent=2))


if __name__ == "__main__":
    main()
