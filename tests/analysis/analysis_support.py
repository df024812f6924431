"""Hand-written run directories with known values, laid out as ``experiment/train.py`` writes them.

The reference run (4 iterations of 100 steps, evaluated at iterations 0, 2 and 4):

=========  ========  ====================  ===================================
iteration  episodes  train discounted cost  eval (stochastic) success / cost
=========  ========  ====================  ===================================
0          –         –                     0.0 / 9.0 (untrained, adds no regret)
1          2         1.0
2          0         (none finished)       0.5 / 0.25
3          1         0.5
4          3         2.0                   0.75 / 0.0
=========  ========  ====================  ===================================

so CV regret every iteration = 1 + 0 + 0.5 + 2 = 3.5; the paper's every-5 estimator (here
every 2) = mean(1, 1) + mean(0.5, 2, 2, 2) = 1 + 1.625 = 2.625; over evaluations = 0.25.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np
import yaml

from safe_curricula.curricula.registry import curriculum_revision

STEPS = 100
METRICS_HEADER = ("iteration,env_steps,epoch,episodes,train_return,train_discounted_return,train_cost,"
                  "train_discounted_cost,train_teacher_return,train_teacher_cost,train_length,train_success,"
                  "cv_regret,cv_regret_reference,learner_lagrange_multiplier,wall_time,steps_per_s")
EVAL_HEADER = "iteration,env_steps,mode,success,return,cost,undiscounted_cost,length,cv_regret_eval"
EPISODES = (2, 0, 1, 3)
TRAIN_COSTS = (1.0, float("nan"), 0.5, 2.0)
EVAL_ITERATIONS = (0, 2, 4)
EVAL_SUCCESS = (0.0, 0.5, 0.75)
EVAL_COST = (9.0, 0.25, 0.0)
EVAL_RETURN = (-86.6, -40.0, -20.0)
EXPECTED = {"cv_regret": 3.5, "cv_regret_reference": 2.625, "cv_regret_eval": 0.25,
            "success": 0.75, "cost": 0.0, "return": -20.0}


def write_run(root: Path, curriculum: str = "scg", seed: int = 1, env: str = "maze", scale: float = 1.0,
              curriculum_params: dict | None = None, particles: bool = True) -> Path:
    """A finished run; ``scale`` multiplies every cost and success (capped at 1) to vary seeds."""
    tag = zlib.crc32(repr((scale, curriculum_params)).encode())
    path = Path(root) / f"{env}-{curriculum}-ppo_lag-s{seed}-{tag:08x}"
    path.mkdir(parents=True)
    config = {"env": env, "curriculum": curriculum, "learner": "ppo_lag", "seed": seed, "total_steps": 4 * STEPS,
              "steps_per_iteration": STEPS, "eval_every": 2, "learner_params": {"gamma": 0.99},
              "curriculum_params": curriculum_params or {}, "curriculum_revision": curriculum_revision(curriculum)}
    (path / "config.yaml").write_text(yaml.safe_dump(config))
    (path / "metrics.csv").write_text(_metrics_csv(scale))
    (path / "eval.csv").write_text(_eval_csv(scale))
    regrets = {key: EXPECTED[key] * scale for key in ("cv_regret", "cv_regret_reference", "cv_regret_eval")}
    summary = {"run": path.name, "final_success": min(EXPECTED["success"] * scale, 1.0), "final_cost": 0.0,
               "final_return": EXPECTED["return"], **regrets}
    (path / "summary.json").write_text(json.dumps(summary))
    _write_snapshots(path, seed, particles)
    return path


def _metrics_csv(scale: float) -> str:
    lines = [METRICS_HEADER]
    regret = 0.0
    for i, (episodes, cost) in enumerate(zip(EPISODES, TRAIN_COSTS), start=1):
        cost *= scale
        regret += 0.0 if np.isnan(cost) else cost
        lines.append(f"{i},{i * STEPS},{i},{episodes},-200.0,-86.6,{cost},{cost},0.0,{cost},200.0,0.0,"
                     f"{regret},0.0,0.01,{i}.0,100.0")
    return "\n".join(lines) + "\n"


def _eval_csv(scale: float) -> str:
    lines = [EVAL_HEADER]
    for mode in ("stochastic", "deterministic"):
        for iteration, success, cost, ret in zip(EVAL_ITERATIONS, EVAL_SUCCESS, EVAL_COST, EVAL_RETURN):
            lines.append(f"{iteration},{iteration * STEPS},{mode},{min(success * scale, 1.0)},{ret},{cost * scale},"
                         f"{cost * scale},150.0,0.0")
    rows = sorted(lines[1:], key=lambda line: int(line.split(",")[0]))  # rows of one iteration together
    return "\n".join([lines[0], *rows]) + "\n"


def _write_snapshots(path: Path, seed: int, particles: bool) -> None:
    folder = path / "curriculum"
    folder.mkdir()
    rng = np.random.default_rng(seed)
    for iteration in EVAL_ITERATIONS[1:]:
        contexts = np.column_stack([rng.uniform(-7, 7, 30), rng.uniform(-7, -5, 30), rng.uniform(0.5, 5, 30)])
        arrays = {"trace_context": contexts, "trace_discounted_cost": rng.uniform(0, 1, 30)}
        if particles:
            arrays["curriculum_particles"] = contexts[:20] + 1.0
        np.savez_compressed(folder / f"iteration-{iteration:04d}.npz", **arrays)


def write_study_run(root: Path, cfg, scale: float = 1.0, particles: bool = True) -> Path:
    """:func:`write_run` as study run ``cfg`` (a ``RunConfig``) leaves it: under its run name, with its
    config, and a summary that ``verify`` finds whole (the logs' every-5 and eval regrets are 0 here)."""
    from safe_curricula.experiment.config import write_config

    written = write_run(root, cfg.curriculum, cfg.seed, cfg.env, scale, dict(cfg.curriculum_params), particles)
    path = written.rename(written.parent / cfg.run_name())
    write_config(cfg, path / "config.yaml")
    summary = json.loads((path / "summary.json").read_text())
    summary.update(run=path.name, cv_regret_reference=0.0, cv_regret_eval=0.0, wall_time_s=60.0, steps_per_s=4 * STEPS / 60,
                   time_breakdown_s={"env": 10.0, "act": 10.0, "update": 30.0, "curriculum": 5.0, "eval": 5.0})
    (path / "summary.json").write_text(json.dumps(summary))
    return path


def write_tiny_study(path: Path, curricula: list[str], seeds: list[int], env: str = "maze") -> Path:
    """A study file whose runs have :func:`write_run`'s schedule (4 iterations of ``STEPS``)."""
    path.write_text(yaml.safe_dump({
        "description": "hand-written runs", "env": env, "seeds": seeds, "curricula": curricula,
        "overrides": {"total_steps": 4 * STEPS, "steps_per_iteration": STEPS, "eval_every": 2, "num_envs": 4,
                      "learner_params": {"steps_per_epoch": STEPS}}}))
    return path
