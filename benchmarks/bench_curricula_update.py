"""Time particle-curriculum updates (Safety-Maze settings: 200 particles, 3-D contexts; any env by ``--env``).

Not a test. Each curriculum is first driven to its steady state — full success buffer (200) and
full fail buffer (200), so both GPs train on 400 points, final phase — and then timed over
``--updates`` consecutive updates, each on a fresh batch of the same outcome model. Consecutive
updates (not one update repeated) so that a teacher whose cost varies between updates (its
frontier scans grow with the number of movable particles) is timed as it runs: the median is the
typical update, the mean the amortised one. Several curricula are timed in the same run, one
after the other, so their figures are comparable on a shared machine. A profile of the first
curriculum's updates shows where the time goes.

    python benchmarks/bench_curricula_update.py [--curricula scg,scg_guarded] [--updates 30] [--num-particles 200]
        [--set gp_fit_points=100 ...]   # config overrides, applied to every curriculum timed

``--dims 3,5,9,17,33`` times the curricula on the Safety-Maze family ``highdim_d<d>`` at each context
dimension instead, at each of ``--num-particles 200,1000``, and prints one table row per curriculum,
dimension and particle count: the median CPU and wall time of an update, the peak memory the updates
allocate (tracemalloc, measured on extra updates after the timed ones, so that tracing does not
slow the timed ones), and the teacher's own stage clock (``StageClock``) per stage, its largest
stage named. The steady state needs full success and fail buffers, i.e. 2n episodes that met and
missed the thresholds, so the outcome model fails half the episodes there (it changes which
episodes the GPs see, not the size of any step). It is also the harder case for the path
searches: with the return estimates near the threshold everywhere, most paths meet a frontier
that must be refined, where at the maze bench's 0.8 (``--success-rate 0.8``) most run free.

    python benchmarks/bench_curricula_update.py --dims 3,5,9,17,33 --num-particles 200,1000 \
        --curricula scg,currot,naive_safe_currot

``--replay RUN_DIR`` times the state of a real run instead: each curriculum is fed, in order, the
training episodes (context, teacher return and cost) of a finished run's snapshots, on that run's
env and seed, and every update is timed, with the teacher's own stage clock
(``curriculum_time_<stage>_s``) split per stage. The GPs then see the run's training sets, and at
every snapshot (5 iterations) the particles are put back where the run's were, so that the path
searches start from the run's state rather than drifting off on the replaying teacher's own
(left alone, the replay's scans were 10-20x the run's). A replay of the run's own curriculum is so
close to, not equal to, the run's teacher. When the run logged its teacher's stage clock, its own
per-update times are printed beside the replay's.

    python benchmarks/bench_curricula_update.py --replay docs/results/scg_r3/maze_runs/maze-scg-ppo_lag-s1-5ede0a69 \
        --curricula scg,scg_gated [--updates 200]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
import tracemalloc

import numpy as np

from pathlib import Path

from safe_curricula.analysis.load import load_run
from safe_curricula.analysis.teacher_time import per_update_times
from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.base import EpisodeResult
from safe_curricula.curricula.particles import Entries, ParticleCurriculum
from safe_curricula.curricula.particles.teacher import STAGES as TEACHER_STAGES
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import UserError
from safe_curricula.experiment.config import parse_overrides

#: (file name, function) pairs whose cumulative time is reported in the breakdown.
STAGES = {
    "ExactGP.fit (every GP: Adam steps + conditioning)": ("gp.py", "fit"),
    "  of which Cholesky factorisations": ("gp.py", "_cholesky"),
    "  of which triangular inverses (for K^-1)": ("gp.py", "_triangular_inverse"),
    "  of which kernel matrices (exp)": ("gp.py", "unit_kernel"),
    "ExactGP.predict (thresholds + path frontiers)": ("gp.py", "predict"),
    "interpolate (frontier search + water-filling)": ("interpolation.py", "interpolate"),
    "ot_displacement (reset + target matching)": ("ot.py", "ot_displacement"),
    "assign_sources (P3 buffer assignment)": ("ot.py", "assign_sources"),
    "_noisy_sources": ("teacher.py", "_noisy_sources"),
}


def outcome(contexts: np.ndarray, rng: np.random.Generator, success_rate: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Mostly successful and safe, with enough failures to keep the fail buffer full."""
    success = rng.random(len(contexts)) < success_rate
    cost = np.where(rng.random(len(contexts)) < 0.1, 0.5, 0.0)
    return success.astype(float), cost


def episode(context: np.ndarray, ret: float, cost: float) -> EpisodeResult:
    return EpisodeResult(context=context, success=bool(ret), teacher_return=float(ret), teacher_cost=float(cost),
                         learner_return=0.0, learner_cost=0.0, length=1)


def steady_state(name: str, seed: int, params: dict, env: str = "maze",
                 success_rate: float = 0.8) -> tuple[ParticleCurriculum, np.random.Generator]:
    cur = make_curriculum(name, curriculum_task(env), seed, params)
    rng = np.random.default_rng(seed)
    while len(cur.buffer) < cur.config.num_particles or len(cur.failures) < cur.config.num_particles:
        next_batch(cur, rng, observe=True, success_rate=success_rate)
    return cur, rng


def next_batch(cur: ParticleCurriculum, rng: np.random.Generator, observe: bool = False,
               success_rate: float = 0.8) -> Entries:
    """One update's worth of episodes from the outcome model (observed one by one if ``observe``)."""
    contexts = cur.sample(cur.config.episodes_per_update)
    returns, costs = outcome(contexts, rng, success_rate)
    if observe:
        for c, r, k in zip(contexts, returns, costs):
            cur.observe(episode(c, r, k))
    return Entries(contexts, returns, costs)


def time_updates(cur: ParticleCurriculum, rng: np.random.Generator, updates: int,
                 success_rate: float = 0.8) -> tuple[np.ndarray, np.ndarray]:
    """Wall-clock and process CPU times (ms) of consecutive updates; CPU time is less distorted by
    other load on the machine."""
    wall, cpu = [], []
    for _ in range(updates):
        batch = next_batch(cur, rng, success_rate=success_rate)
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        cur.update(batch)
        wall.append(time.perf_counter() - start_wall)
        cpu.append(time.process_time() - start_cpu)
    return np.array(wall) * 1e3, np.array(cpu) * 1e3


def breakdown(cur: ParticleCurriculum, rng: np.random.Generator, updates: int) -> dict[str, float]:
    profile = cProfile.Profile()
    for _ in range(updates):
        batch = next_batch(cur, rng)
        profile.runcall(cur.update, batch)
    stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
    per_function: dict[tuple[str, str], float] = {}
    for (path, _, func), (_, _, _, cumulative, _) in stats.items():
        key = (os.path.basename(path), func)
        per_function[key] = per_function.get(key, 0.0) + cumulative
    total = per_function.get(("teacher.py", "update"), 0.0)
    rows = {label: 1e3 * per_function.get(key, 0.0) / updates for label, key in STAGES.items()}
    rows["total (profiled, includes profiler overhead)"] = 1e3 * total / updates
    return rows


def replay(name: str, run_dir: Path, params: dict, updates: int) -> dict[str, np.ndarray]:
    """Feed a finished run's training episodes to a fresh ``name`` on the run's env and seed; per update:
    wall time (ms), each stage's time (ms), the GP training-set size and the margin points."""
    run = load_run(run_dir)
    cur = make_curriculum(name, curriculum_task(run.env), int(run.config["seed"]), params)
    rows: list[dict[str, float]] = []
    inner = cur.update

    def timed_update(batch: Entries) -> None:
        before, start = cur.clock.state_dict(), time.perf_counter()
        inner(batch)
        after = cur.clock.state_dict()
        stage_ms = 1e3 * (after["stage_seconds"] - before["stage_seconds"])
        rows.append({"update": 1e3 * (time.perf_counter() - start), **dict(zip(TEACHER_STAGES, stage_ms)),
                     "training points": len(cur.failures) + len(cur.buffer.real()),
                     "margin points": after["margin_points"] - before["margin_points"]})

    cur.update = timed_update  # type: ignore[method-assign]
    for snapshot in run.snapshots.values():
        arrays = snapshot.arrays()
        for context, ret, cost in zip(arrays["trace_context"], arrays["trace_teacher_return"], arrays["trace_teacher_cost"]):
            cur.observe(EpisodeResult(context=context, success=bool(ret > 0), learner_return=0.0, learner_cost=float(cost),
                                      teacher_return=float(ret), teacher_cost=float(cost)))
            if len(rows) == updates:
                break
        if len(rows) == updates:
            break
        if "curriculum_particles" in arrays and len(arrays["curriculum_particles"]) == len(cur.particles):
            cur.particles = arrays["curriculum_particles"].copy()  # back onto the run's own particles
    return {key: np.array([row[key] for row in rows]) for key in rows[0]}


def print_replay(names: list[str], run_dir: Path, overrides: dict, updates: int) -> None:
    own = per_update_times(load_run(run_dir))
    if own is not None:
        cells = ", ".join(f"{stage} {np.median(times):.1f}" for stage, times in own.items() if stage != "update")
        print(f"{run_dir.name} itself: {len(own['update'])} iterations with updates; median ms per update: "
              f"update {np.median(own['update']):.1f}, {cells}")
    for name in names:
        found = replay(name, run_dir, overrides, updates)
        stages = ", ".join(f"{stage} {np.median(found[stage]):.1f}" for stage in TEACHER_STAGES)
        print(f"{name} replaying {run_dir.name}: {len(found['update'])} updates; wall {describe(found['update'])}; "
              f"median ms per stage: {stages}; median training points {np.median(found['training points']):.0f}, "
              f"margin points {np.median(found['margin points']):.0f}; load average {os.getloadavg()[0]:.2f}")


#: the outcome model's success rate in the --dims table (half the episodes fail: see the docstring)
SCALING_SUCCESS_RATE = 0.5


def scaling_row(name: str, dim: int, particles: int, updates: int, seed: int, overrides: dict,
                success_rate: float = SCALING_SUCCESS_RATE) -> str:
    """One row of the ``--dims`` table: ``name`` at its steady state on ``highdim_d<dim>``."""
    cur, rng = steady_state(name, seed, {"num_particles": particles, **overrides}, f"highdim_d{dim}", success_rate)
    before = cur.clock.state_dict()["stage_seconds"]
    wall, cpu = time_updates(cur, rng, updates, success_rate)
    stage_ms = 1e3 * (cur.clock.state_dict()["stage_seconds"] - before) / updates
    tracemalloc.start()
    time_updates(cur, rng, max(2, updates // 5), success_rate)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    stages = " ".join(f"{stage} {ms:6.1f}" for stage, ms in zip(TEACHER_STAGES, stage_ms))
    top = TEACHER_STAGES[int(np.argmax(stage_ms))]
    return (f"| {name:<18s} | {dim:>3d} | {particles:>5d} | {np.median(cpu):8.1f} | {np.median(wall):8.1f} | "
            f"{peak:7.1f} | {top:<7s} | {stages} |")


def print_scaling(names: list[str], dims: list[int], particle_counts: list[int], updates: int, seed: int,
                  overrides: dict, success_rate: float) -> None:
    print(f"| curriculum | d | particles | CPU ms (median) | wall ms (median) | peak MiB | largest stage | "
          f"stage clock ms per update ({' '.join(TEACHER_STAGES)}) |")
    print("|---|---|---|---|---|---|---|---|")
    for particles in particle_counts:
        for dim in dims:
            for name in names:
                print(scaling_row(name, dim, particles, updates, seed, overrides, success_rate), flush=True)
    print(f"{updates} consecutive updates each after the steady state, success rate {success_rate}; "
          f"load average {os.getloadavg()[0]:.2f}")


def integers(text: str) -> list[int]:
    return [int(part) for part in text.split(",") if part.strip()]


def describe(times: np.ndarray) -> str:
    return (f"median {np.median(times):.1f} ms, mean {np.mean(times):.1f} "
            f"(min {np.min(times):.1f}, p90 {np.percentile(times, 90):.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curricula", default="scg", help="comma-separated particle curricula, timed in turn")
    parser.add_argument("--updates", type=int, help="updates timed (default: 30; with --replay, all of the run's)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--num-particles", type=integers, default=[200],
                        help="100 = the Car tasks' setting; a comma-separated list with --dims")
    parser.add_argument("--env", default="maze", help="the env whose task the curricula are built for")
    parser.add_argument("--dims", type=integers, metavar="D,D,...",
                        help="time the Safety-Maze family highdim_d<D> at these context dimensions (a table)")
    parser.add_argument("--success-rate", type=float, default=SCALING_SUCCESS_RATE,
                        help="the outcome model's success rate in the --dims table (0.8 = the maze bench's)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a curriculum config override (YAML value), e.g. gp_fit_points=100; repeatable")
    parser.add_argument("--replay", type=Path, metavar="RUN_DIR",
                        help="time the updates of a finished run's episodes instead of the synthetic steady state")
    args = parser.parse_args()
    try:
        overrides = parse_overrides(args.set)  # the CLI's key=value parser (YAML values)
    except UserError as exc:
        raise SystemExit(f"--set: {exc}") from None
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core, as the target says
    names = [name.strip() for name in args.curricula.split(",") if name.strip()]
    if args.replay is not None:
        try:
            print_replay(names, args.replay, overrides, args.updates or -1)
        except UserError as exc:
            raise SystemExit(f"--replay: {exc}") from None
        return
    args.updates = args.updates or 30
    if args.dims:
        print_scaling(names, args.dims, args.num_particles, args.updates, args.seed, overrides, args.success_rate)
        return
    for index, name in enumerate(names):
        cur, rng = steady_state(name, args.seed, {"num_particles": args.num_particles[0], **overrides}, args.env)
        diag = cur.diagnostics()
        wall, cpu = time_updates(cur, rng, args.updates)
        print(f"{name}: {cur.config.num_particles} particles, phase {diag['phase']}, buffer {diag['buffer_size']}, "
              f"fail buffer {diag['fail_buffer_size']}; {args.updates} consecutive updates: CPU {describe(cpu)}; "
              f"wall {describe(wall)}; load average {os.getloadavg()[0]:.2f}")
        if index == 0:
            for label, ms in breakdown(cur, rng, max(3, args.updates // 5)).items():
                print(f"  {label:<48s} {ms:7.1f} ms")


if __name__ == "__main__":
    main()
