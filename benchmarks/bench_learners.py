"""Update time per epoch of each constrained learner relative to PPO-Lag, on Safety-Maze-sized batches.

Every learner is built from the Maze preset (4000 steps per epoch as 16 sub-envs x 250 steps,
64-64 tanh networks) and updated on the same recorded epoch: Safety-Maze observations from
random-goal rollouts of the untrained policy, with the env's reward and lava cost. The first
update (jit compile) is excluded; each learner then repeats the update from the same state, so the
numbers compare algorithms, not training progress. PPO-Lag's and FOCOPS's cost depends on how many
passes run before the KL early stop, reported as ``passes``. Threads and the process are pinned to
one core. Usage:

    python benchmarks/bench_learners.py [--repeats 5]
"""

from __future__ import annotations

import os

# pin every thread pool to one thread and the process to one core *before* numpy/jax load
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import jax  # noqa: E402
import numpy as np  # noqa: E402

from safe_curricula.envs.registry import get_env_spec  # noqa: E402
from safe_curricula.experiment.config import resolve_config  # noqa: E402
from safe_curricula.learners import LEARNERS, learner_config, make_learner  # noqa: E402
from safe_curricula.learners.rollout import RolloutBuffer, successor_values  # noqa: E402

NUM_ENVS = 16


def record_epoch(learner, state, spec, steps: int) -> tuple[RolloutBuffer, list[float]]:
    """One epoch of Maze rollouts with the learner's initial policy (bootstrapping as the loop does)."""
    env = spec.make_vector(NUM_ENVS, seed=0)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(options={"context": spec.task.target.sample(rng, NUM_ENVS)})
    buf = RolloutBuffer.allocate(steps, NUM_ENVS, spec.task.obs_dim, 2)
    terminated_all = np.zeros((steps, NUM_ENVS), dtype=bool)
    episode_costs, running_cost = [], np.zeros(NUM_ENVS)
    for t in range(steps):
        state, out = learner.act(state, obs)
        obs, reward, terminated, truncated, info = env.step(out.action)
        buf.obs[t], buf.actions[t], buf.log_probs[t] = out.norm_obs, out.action, out.log_prob
        buf.rewards[t], buf.costs[t] = reward, info["cost"]
        buf.reward_values[t], buf.cost_values[t] = out.reward_value, out.cost_value
        ended = terminated | truncated
        buf.episode_ends[t], terminated_all[t] = ended, terminated
        running_cost += info["cost"]
        if ended.any():
            episode_costs.extend(running_cost[ended].tolist())
            running_cost[ended] = 0.0
            obs, _ = env.reset(options={"context": spec.task.target.sample(rng, int(ended.sum())), "reset_mask": ended})
    last_r, last_c = (np.asarray(v) for v in learner.values(state, obs))
    zeros = np.zeros_like(buf.reward_values)  # time-outs bootstrap from V(last obs) here: timing only
    buf.next_reward_value[:] = successor_values(buf.reward_values, last_r, zeros, buf.episode_ends, terminated_all)
    buf.next_cost_value[:] = successor_values(buf.cost_values, last_c, zeros, buf.episode_ends, terminated_all)
    return buf, episode_costs or [1.0]


def time_updates(learner, state, buf, episode_costs, repeats: int) -> dict[str, float]:
    _, metrics = learner.update(state, buf, episode_costs)  # compile
    wall, cpu = [], []
    for _ in range(repeats):
        tick, tock = time.perf_counter(), time.process_time()
        out_state, metrics = learner.update(state, buf, episode_costs)
        jax.block_until_ready(out_state.params)
        wall.append(time.perf_counter() - tick)
        cpu.append(time.process_time() - tock)
    return {"wall_s": float(np.median(wall)), "cpu_s": float(np.median(cpu)), "passes": metrics.get("update_passes")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    spec = get_env_spec("maze")
    results = {}
    buf = episode_costs = None
    for name in ["ppo_lag", *sorted(set(LEARNERS) - {"ppo_lag"})]:
        params = resolve_config({}, {"env": "maze", "learner": name}).learner_params
        cfg = learner_config(name, params)
        learner = make_learner(name, cfg, spec.task.obs_dim, 2, 500)
        state = learner.init(jax.random.PRNGKey(0))
        if buf is None:  # one recorded epoch for all: every learner has the same observation layout
            buf, episode_costs = record_epoch(learner, state, spec, cfg.steps_per_epoch // NUM_ENVS)
        results[name] = time_updates(learner, state, buf, episode_costs, args.repeats)
    base = results["ppo_lag"]
    for row in results.values():
        row["wall_vs_ppo_lag"] = round(row["wall_s"] / base["wall_s"], 2)
        row["cpu_vs_ppo_lag"] = round(row["cpu_s"] / base["cpu_s"], 2)
        row["wall_s"], row["cpu_s"] = round(row["wall_s"], 3), round(row["cpu_s"], 3)
    print(json.dumps({"steps_per_epoch": int(buf.rewards.size), "load_avg_1m": os.getloadavg()[0], "learners": results}, indent=2))


if __name__ == "__main__":
    main()
