"""Time one particle-curriculum update (SCG, Safety-Maze settings: 200 particles, 3-D contexts).

Not a test. The curriculum is first driven to its steady state — full success buffer (200) and full
fail buffer (200), so both GPs train on 400 points, final phase, every particle movable — and then
the same update (same state, same batch) is timed repeatedly after restoring the state. A profile
of one update shows where the time goes.

    python benchmarks/bench_curricula_update.py [--curriculum scg] [--repeats 30] [--num-particles 200]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time

import numpy as np

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.base import EpisodeResult
from safe_curricula.curricula.particles import Entries, ParticleCurriculum
from safe_curricula.envs.registry import curriculum_task

#: functions whose cumulative time is reported in the breakdown.
STAGES = {
    "ExactGP.fit (every GP: 5 Adam steps + conditioning)": "fit",
    "  of which Cholesky factorisations": "_cholesky",
    "  of which triangular inverses (for K^-1)": "_triangular_inverse",
    "  of which kernel matrices (exp)": "unit_kernel",
    "ExactGP.predict (thresholds + path frontiers)": "predict",
    "interpolate (frontier search + water-filling)": "interpolate",
    "ot_displacement (reset + target matching)": "ot_displacement",
    "assign_sources (P3 buffer assignment)": "assign_sources",
    "_noisy_sources": "_noisy_sources",
}


def outcome(contexts: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Mostly successful and safe, with enough failures to keep the fail buffer full."""
    success = rng.random(len(contexts)) < 0.8
    cost = np.where(rng.random(len(contexts)) < 0.1, 0.5, 0.0)
    return success.astype(float), cost


def episode(context: np.ndarray, ret: float, cost: float) -> EpisodeResult:
    return EpisodeResult(context=context, success=bool(ret), teacher_return=float(ret), teacher_cost=float(cost),
                         learner_return=0.0, learner_cost=0.0, length=1)


def steady_state(name: str, seed: int, params: dict) -> tuple[ParticleCurriculum, Entries]:
    cur = make_curriculum(name, curriculum_task("maze"), seed, params)
    rng = np.random.default_rng(seed)
    batch_size = cur.config.episodes_per_update
    while len(cur.buffer) < cur.config.num_particles or len(cur.failures) < cur.config.num_particles:
        contexts = cur.sample(batch_size)
        for c, r, k in zip(contexts, *outcome(contexts, rng)):
            cur.observe(episode(c, r, k))
    contexts = cur.sample(batch_size)
    returns, costs = outcome(contexts, rng)
    return cur, Entries(contexts, returns, costs)


def time_updates(cur: ParticleCurriculum, batch: Entries, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and process CPU times (ms); CPU time is less distorted by other load on the machine."""
    state = cur.state_dict()
    wall, cpu = [], []
    for _ in range(repeats):
        cur.load_state_dict(state)
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        cur.update(batch)
        wall.append(time.perf_counter() - start_wall)
        cpu.append(time.process_time() - start_cpu)
    cur.load_state_dict(state)
    return np.array(wall) * 1e3, np.array(cpu) * 1e3


def breakdown(cur: ParticleCurriculum, batch: Entries, repeats: int) -> dict[str, float]:
    state = cur.state_dict()
    profile = cProfile.Profile()
    for _ in range(repeats):
        cur.load_state_dict(state)
        profile.runcall(cur.update, batch)
    stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
    per_function: dict[str, float] = {}
    for (_, _, func), (_, _, _, cumulative, _) in stats.items():
        per_function[func] = per_function.get(func, 0.0) + cumulative
    total = per_function.get("update", 0.0)
    rows = {label: 1e3 * per_function.get(func, 0.0) / repeats for label, func in STAGES.items()}
    rows["total (profiled, includes profiler overhead)"] = 1e3 * total / repeats
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curriculum", default="scg")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-particles", type=int, default=200, help="100 = the Car tasks' setting")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core, as the target says
    cur, batch = steady_state(args.curriculum, args.seed, {"num_particles": args.num_particles})
    diag = cur.diagnostics()
    print(f"{args.curriculum}: {cur.config.num_particles} particles, phase {diag['phase']}, "
          f"buffer {diag['buffer_size']}, fail buffer {diag['fail_buffer_size']}")
    wall, cpu = time_updates(cur, batch, args.repeats)
    print(f"update over {args.repeats} repeats: wall median {np.median(wall):.1f} ms "
          f"(min {np.min(wall):.1f}, p10 {np.percentile(wall, 10):.1f}, p90 {np.percentile(wall, 90):.1f}), "
          f"CPU median {np.median(cpu):.1f} ms; load average {os.getloadavg()[0]:.2f}")
    for label, ms in breakdown(cur, batch, max(3, args.repeats // 5)).items():
        print(f"  {label:<48s} {ms:7.1f} ms")


if __name__ == "__main__":
    main()
