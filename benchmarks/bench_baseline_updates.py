"""Time the update cost of the baseline curricula (SPDL, PLR, ALP-GMM, GoalGAN) on one CPU core.

Not a test. Each curriculum is driven with synthetic Safety-Maze episodes up to the episode that
triggers its expensive step; that state is snapshotted and the triggering ``observe`` is timed
repeatedly after restoring the snapshot, so every repeat times the same work. The cheap per-episode
``observe`` and per-context ``sample`` costs are reported alongside.

    python benchmarks/bench_baseline_updates.py [--repeats 10] [--core 0]
"""

from __future__ import annotations

import os

# One core, one thread: set before numpy / jax are imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"

import argparse  # noqa: E402
import time  # noqa: E402
from typing import Callable  # noqa: E402

import numpy as np  # noqa: E402

from safe_curricula.curricula import curriculum_names, make_curriculum  # noqa: E402
from safe_curricula.curricula.base import Curriculum, EpisodeResult  # noqa: E402
from safe_curricula.envs.registry import curriculum_task  # noqa: E402

TASK = curriculum_task("maze")
HORIZON = 200


def maze_episode(context: np.ndarray, rng: np.random.Generator) -> EpisodeResult:
    """Success more likely for large tolerances; a full trajectory so PLR can be fed too."""
    success = bool(rng.random() < min(1.0, context[2] / 4.0))
    length = int(rng.integers(20, HORIZON)) if success else HORIZON
    positions = np.cumsum(rng.normal(scale=0.3, size=(length + 1, 2)), axis=0) - 6.0
    observations = np.concatenate([positions, np.tile(context, (length + 1, 1))], axis=1)
    discounted = -(1 - 0.99**length) / 0.01
    return EpisodeResult(context=context, success=success, learner_return=-float(length), learner_cost=0.0,
                         learner_discounted_return=discounted, length=length, truncated=not success,
                         observations=observations, rewards=-np.ones(length))


def drive_until(curriculum: Curriculum, rng: np.random.Generator, fingerprint: Callable[[Curriculum], int],
                limit: int = 100_000) -> EpisodeResult:
    """Observe episodes until the *next* one would trigger the expensive step; return that episode."""
    before = fingerprint(curriculum)
    for _ in range(limit):
        context = curriculum.sample(1)[0]
        episode = maze_episode(context, rng)
        state = curriculum.state_dict()
        curriculum.observe(episode)
        if fingerprint(curriculum) != before:
            curriculum.load_state_dict(state)
            return episode
    raise RuntimeError("the expensive step was never triggered")


def time_observe(curriculum: Curriculum, episode: EpisodeResult, repeats: int) -> np.ndarray:
    """Seconds per ``observe(episode)`` from the same restored state (first call = warm-up/compile)."""
    state = curriculum.state_dict()
    times = []
    for _ in range(repeats + 1):
        curriculum.load_state_dict(state)
        start = time.perf_counter()
        curriculum.observe(episode)
        times.append(time.perf_counter() - start)
    curriculum.load_state_dict(state)
    return np.asarray(times[1:])


def time_sample(curriculum: Curriculum, count: int = 200) -> float:
    state = curriculum.state_dict()
    curriculum.sample(1)
    start = time.perf_counter()
    for _ in range(count):
        curriculum.sample(1)
    elapsed = (time.perf_counter() - start) / count
    curriculum.load_state_dict(state)
    return elapsed


Fingerprint = Callable[[Curriculum], int]

#: method -> (expensive step, a counter that changes exactly when that step ran)
CASES: dict[str, tuple[str, Fingerprint]] = {
    "spdl": ("KL-trust-region update (B = 40)", lambda c: c.num_updates),
    "plr": ("value-net training (10 x 32 minibatches, >= 2048 steps)", lambda c: c.value_trainings),
    "alp_gmm": ("GMM fits, K = 2..10, AIC (200 x 4)", lambda c: c.episodes // c.config.fit_rate),
    "goal_gan": ("GAN training (250 outer iterations)", lambda c: c.fits),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--core", type=int, default=0)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    curriculum_names()  # import every method (jax, POT, sklearn) before anything is timed
    print(f"one core (cpu {args.core}), one thread; median / max over {args.repeats} repeats;")
    print("construction includes jax's first compiles (GoalGAN: 500 pre-training iterations)\n")
    print(f"{'method':9} {'expensive step':58} {'median':>9} {'max':>9} {'observe':>9} {'sample':>9}")
    for name, (label, fingerprint) in CASES.items():
        rng = np.random.default_rng(0)
        start = time.perf_counter()
        curriculum = make_curriculum(name, TASK, seed=0)
        build = time.perf_counter() - start
        for _ in range(2):  # steady state: the expensive step has already run (and compiled) twice
            curriculum.observe(drive_until(curriculum, rng, fingerprint))
        plain = time_observe(curriculum, maze_episode(curriculum.sample(1)[0], rng), args.repeats)
        per_sample = time_sample(curriculum)
        expensive = time_observe(curriculum, drive_until(curriculum, rng, fingerprint), args.repeats)
        print(f"{name:9} {label:58} {_ms(np.median(expensive))} {_ms(expensive.max())} "
              f"{_ms(np.median(plain))} {_ms(per_sample)}   (construction {build:.2f} s)")


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:7.2f}ms"


if __name__ == "__main__":
    main()
