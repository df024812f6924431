"""Time one Safety-Maze training run on one core (threads pinned to 1).

Reports wall time, steps/s, the time spent in the env, in acting, in updates, in the curriculum and
in evaluation, and the peak resident memory. Usage:

    python benchmarks/bench_maze_run.py [--total-steps 2000000] [--num-envs 8] [--curriculum default]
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
import resource  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from safe_curricula.experiment.config import resolve_config  # noqa: E402
from safe_curricula.experiment.train import train  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--total-steps", type=int, default=2_000_000)
    parser.add_argument("--num-envs", type=int, default=None, help="default: the env preset's")
    parser.add_argument("--curriculum", default="default")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", default=None, help="keep the run here (default: a temp dir)")
    args = parser.parse_args()
    overrides = {"curriculum": args.curriculum, "seed": args.seed, "total_steps": args.total_steps}
    if args.num_envs:
        overrides["num_envs"] = args.num_envs
    cfg = resolve_config({}, overrides)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        _, summary = train(cfg, Path(args.out or tmp), progress=True)
        wall = time.perf_counter() - start
    timers = summary["time_breakdown_s"]
    report = {
        "curriculum": args.curriculum,
        "total_steps": args.total_steps,
        "num_envs": cfg.num_envs,
        "wall_s": round(wall, 1),
        "steps_per_s": round(args.total_steps / wall),
        "time_s": {k: round(v, 1) for k, v in timers.items()},
        "other_s (loop, logging, compile)": round(wall - sum(timers.values()), 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "final_success": summary["final_success"],
        "final_cost": summary["final_cost"],
        "cv_regret": summary["cv_regret"],
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
