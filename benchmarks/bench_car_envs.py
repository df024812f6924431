"""Raw speed of the Car envs on one core: physics bound, single env, vector env, reset.

Not a test. Random actions in [-1, 1]^2, contexts from the target box, finished sub-envs reset by
mask (as the training loop does). CPU time (``time.process_time``) is the number to compare; wall
time is printed next to it because the machine is shared. The physics bound is 10 ``mj_step`` plus
the observation ``mj_forward`` per env step over the same sub-envs and actions, no env logic around it.

    taskset -c 1 python benchmarks/bench_car_envs.py [--tasks goal push] [--steps 4000] [--num-envs 1 8 16]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from safe_curricula.envs.car.tasks import SUBSTEPS, CarVectorEnv  # noqa: E402
from safe_curricula.envs.registry import get_env_spec  # noqa: E402


class Clock:
    """CPU and wall seconds of a block."""

    def __enter__(self) -> "Clock":
        self.cpu, self.wall = time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        self.cpu, self.wall = time.process_time() - self.cpu, time.perf_counter() - self.wall


def physics_bound(env: CarVectorEnv, actions: np.ndarray) -> Clock:
    """Bare MuJoCo over the env's sub-env data with the same actions: the ceiling for any wrapper."""
    model = env.model
    with Clock() as clock:
        for action in actions:
            for data, control in zip(env.data, action):
                data.ctrl[:] = control
                mujoco.mj_step(model, data, SUBSTEPS)
                mujoco.mj_forward(model, data)
    return clock


def stepping(env: CarVectorEnv, actions: np.ndarray, rng: np.random.Generator) -> Clock:
    """Step through ``actions`` (T, n, 2), resetting finished sub-envs by mask with target contexts."""
    with Clock() as clock:
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            ended = terminated | truncated
            if ended.any():
                env.reset(options={"context": env.layout.target.sample(rng, int(ended.sum())), "reset_mask": ended})
    return clock


def observing(env: CarVectorEnv, repeats: int) -> Clock:
    """Observation building alone (robot block, all lidars, context) for every sub-env."""
    with Clock() as clock:
        for _ in range(repeats):
            env._obs()
    return clock


def resetting(env: CarVectorEnv, repeats: int, rng: np.random.Generator) -> Clock:
    with Clock() as clock:
        for _ in range(repeats):
            env.reset(options={"context": env.layout.target.sample(rng, env.num_envs)})
    return clock


def report(task: str, steps: int, sizes: list[int]) -> None:
    rng = np.random.default_rng(0)
    spec = get_env_spec(task)
    print(task)
    for n in sizes:
        env = spec.make_vector(n, seed=0)
        env.reset(options={"context": spec.task.target.sample(rng, n)})
        start = env.get_state()
        actions = rng.uniform(-1, 1, (steps // n, n, 2))
        done = actions.shape[0] * n
        bound = physics_bound(env, actions)
        env.set_state(start)
        run = stepping(env, actions, rng)
        obs = observing(env, actions.shape[0])
        repeats = max(1, 400 // n)
        reset = resetting(env, repeats, rng)
        print(f"  num_envs={n:3d}: {done / run.cpu:6.0f} steps/s CPU ({done / run.wall:6.0f} wall); bare physics "
              f"{done / bound.cpu:6.0f} CPU -> env at {100 * bound.cpu / run.cpu:5.1f}% of it; "
              f"obs+lidar {1e3 * obs.cpu / done:.3f} ms/step; reset {1e3 * reset.cpu / (repeats * n):.3f} ms "
              f"per sub-env ({1e3 * reset.wall / (repeats * n):.3f} wall)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["goal", "push", "passage", "goal_noconflict"])
    parser.add_argument("--steps", type=int, default=4000, help="env steps per measurement (all sub-envs)")
    parser.add_argument("--num-envs", nargs="+", type=int, default=[1, 8, 16])
    args = parser.parse_args()
    affinity = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(f"cores available to this process: {affinity}; mujoco {mujoco.__version__}")
    for task in args.tasks:
        report(task, args.steps, args.num_envs)


if __name__ == "__main__":
    main()
