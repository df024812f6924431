"""Generalisation sweep: the final policy on a regular grid over the target box (experiments.md §4).

The 20 fixed eval contexts say how often a policy succeeds; the sweep says *where*. It evaluates
a 25 × 5 grid over the target's (g_x, g_y) box with the tolerance at the target's upper bound,
one stochastic episode per point, as the paper's bird's-eye generalisation figures do. A task with
a one-dimensional context gets as many points along its one dimension. A run
writes ``sweep.csv`` when it finishes; ``safe-curricula sweep`` adds it to runs finished before, and
records it in the run's manifest.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import jax
import numpy as np

from safe_curricula.curricula.registry import build_curriculum
from safe_curricula.envs.registry import EnvSpec, get_env_spec
from safe_curricula.errors import BadRunError, CheckpointError, RunLockedError, UserError
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment.config import RunConfig, read_run_config, seeds_for
from safe_curricula.experiment.evaluation import evaluate
from safe_curricula.experiment.io import LOG_BUNDLE, atomic_write_text, bundle_logs, log_exists, runs_below
from safe_curricula.experiment.lock import RunLock
from safe_curricula.experiment.manifest import update_manifest
from safe_curricula.experiment.verify import check_files
from safe_curricula.learners import make_learner

GRID = (25, 5)  # points along g_x and g_y
FILENAME = "sweep.csv"
SWEEP_STREAM = 1_000_003  # folded into the run's eval seed: the sweep's own random stream


def sweep_contexts(spec: EnvSpec) -> np.ndarray:
    """``GRID`` points over the target box's first two dims; every other dim at its upper bound.

    A 1-D context space gets ``GRID``'s number of points along its dimension (the same cost).
    """
    low, high = spec.task.target.low_array, spec.task.target.high_array
    if spec.task.space.dim == 1:
        return np.linspace(low[0], high[0], GRID[0] * GRID[1])[:, None]
    xs, ys = np.meshgrid(np.linspace(low[0], high[0], GRID[0]), np.linspace(low[1], high[1], GRID[1]), indexing="ij")
    contexts = np.tile(high, (xs.size, 1))
    contexts[:, 0], contexts[:, 1] = xs.ravel(), ys.ravel()
    return contexts


def write_sweep(run_dir: Path, cfg: RunConfig, spec: EnvSpec, learner, state, gamma: float, eval_seed: int) -> Path:
    """Evaluate the sweep grid with ``state`` and write ``run_dir/sweep.csv`` atomically."""
    contexts = sweep_contexts(spec)
    key = jax.random.fold_in(jax.random.PRNGKey(eval_seed), SWEEP_STREAM)
    result = evaluate(learner, state, spec, contexts, key, deterministic=False, gamma=gamma,
                      env_seed=eval_seed + SWEEP_STREAM, env_params=cfg.env_params)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*spec.task.space.names, "success", "return", "cost", "length"])
    for j, context in enumerate(contexts):
        writer.writerow([*(repr(float(v)) for v in context), int(result.success[j]), repr(float(result.return_[j])),
                         repr(float(result.cost[j])), int(result.length[j])])
    path = Path(run_dir) / FILENAME
    atomic_write_text(path, buffer.getvalue())
    return path


def sweep_runs(root: Path, force: bool = False, progress: bool = True,
               skip_bad: bool = False) -> tuple[list[Path], list[str]]:
    """Write the sweep of every finished run below ``root`` that lacks one (all with ``force``).

    Returns the files written and a one-line reason for each run that could not be swept (no
    checkpoint, a damaged one); those runs are left as they are. A run whose logs repeat or miss
    iterations, or that another process is writing, raises :class:`BadRunError` naming it;
    with ``skip_bad`` it is one more reason instead.
    """
    from tqdm import tqdm

    finished = runs_below(root, "summary.json", "finished run", "finished runs")
    todo = [run for run in finished if force or not log_exists(run / FILENAME)]
    written, problems = [], []
    for run_dir in tqdm(todo, desc="sweep", unit="run", disable=not progress):
        try:
            written.append(sweep_finished_run(run_dir))
        except BadRunError as exc:
            if not skip_bad:
                raise BadRunError(f"{exc}; pass --skip-bad-runs to leave it out") from None
            problems.append(f"run '{run_dir.name}' not swept: {exc}")
        except UserError as exc:
            problems.append(f"run '{run_dir.name}' not swept: {exc}")
    return written, problems


def _final_checkpoint(run_dir: Path) -> tuple[RunConfig, dict[str, Any]]:
    """A run's config and its last checkpoint, refused if another config wrote the checkpoint."""
    cfg = read_run_config(run_dir / "config.yaml")
    payload = ckpt.load_checkpoint(run_dir / "checkpoint")
    if payload.get("config_digest") != cfg.digest():
        raise CheckpointError(f"checkpoint in '{run_dir}' was written by a different config")
    return cfg, payload


def restore_final_curriculum(run_dir: Path) -> tuple[RunConfig, EnvSpec, Any]:
    """A run's config, env spec and curriculum as its last checkpoint left it (probes of a teacher)."""
    run_dir = Path(run_dir)
    cfg, payload = _final_checkpoint(run_dir)
    spec = get_env_spec(cfg.env)
    curriculum = build_curriculum(cfg.curriculum, cfg.curriculum_revision, spec.task, seeds_for(cfg.seed)["curriculum"],
                                  cfg.curriculum_params)
    try:
        curriculum.load_state_dict(payload["curriculum"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint in '{run_dir}' has no usable curriculum state ({exc})") from None
    return cfg, spec, curriculum


def restore_final_policy(run_dir: Path) -> tuple[RunConfig, EnvSpec, Any, Any, float]:
    """A finished run's config, env spec, learner, final learner state (from its checkpoint) and γ."""
    run_dir = Path(run_dir)
    cfg, payload = _final_checkpoint(run_dir)
    spec = get_env_spec(cfg.env)
    learner_cfg = cfg.learner_settings
    probe = spec.make_vector(1, seed=0, **cfg.env_params)
    learner = make_learner(cfg.learner, learner_cfg, spec.task.obs_dim, probe.single_action_space.shape[0],
                           cfg.total_steps // learner_cfg.steps_per_epoch)
    template = learner.init(jax.random.PRNGKey(0))
    try:
        state = ckpt.pytree_from_plain(template, payload["learner"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint in '{run_dir}' is incomplete or incompatible ({exc})") from None
    return cfg, spec, learner, state, learner_cfg.gamma


def sweep_finished_run(run_dir: Path) -> Path:
    """Restore a finished run's final policy from its checkpoint and write its sweep (holding its lock).

    A run whose logs are archived gets the new ``sweep.csv`` into its archive. The run's manifest
    then records the new files (a run made before manifests gets one).
    """
    try:
        with RunLock(run_dir):
            _check_whole(run_dir)
            cfg, spec, learner, state, gamma = restore_final_policy(run_dir)
            path = write_sweep(run_dir, cfg, spec, learner, state, gamma, seeds_for(cfg.seed)["eval"])
            if (run_dir / LOG_BUNDLE).is_file():
                bundle_logs(run_dir)
            update_manifest(run_dir, rewritten=(FILENAME, LOG_BUNDLE))
            return path
    except RunLockedError as exc:
        raise BadRunError(str(exc)) from None


def _check_whole(run_dir: Path) -> None:
    """A sweep of a damaged run would sit beside curves that are wrong, and its manifest vouch for it: refuse it."""
    check = check_files(run_dir, ignore=(FILENAME,))
    if check.state == "damaged":
        raise BadRunError(f"run '{run_dir}' cannot be trusted: {check.describe()}")
