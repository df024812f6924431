"""The experiment loop: wires env, curriculum and learner; evaluates, logs and checkpoints.

Per step the learner acts on all sub-envs at once; every finished episode is reported to the
curriculum in the order episodes finish and its sub-env restarts with a freshly sampled context
(event-driven teacher, experiments.md §3). Episodes run on across epoch boundaries and are
bootstrapped at the cut, so the teacher never sees a cut episode (reference defect §3.3 fixed).
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax
import numpy as np
from tqdm import tqdm

from safe_curricula.curricula.registry import make_curriculum, spelling
from safe_curricula.envs.registry import get_env_spec
from safe_curricula.errors import CheckpointError, RunWarning, UserError
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment import run_dir as run_dir_lifecycle
from safe_curricula.experiment import packed, snapshots
from safe_curricula.experiment.config import RunConfig, seeds_for
from safe_curricula.experiment.episodes import EpisodeTracker, episode_result
from safe_curricula.experiment.evaluation import EvalResult, evaluate
from safe_curricula.experiment.install import current_install, differences
from safe_curricula.experiment.io import CsvLog, atomic_write_text, bundle_logs
from safe_curricula.experiment.numerics import first_nonfinite_array, first_nonfinite_leaf, first_nonfinite_metric, stop_if
from safe_curricula.experiment.sweep import write_sweep
from safe_curricula.learners import make_learner
from safe_curricula.learners.rollout import RolloutBuffer, successor_values

TRACE_FIELDS = ("return", "discounted_return", "cost", "discounted_cost", "teacher_return", "teacher_cost", "length", "success")
TIMERS = ("env", "act", "update", "curriculum", "eval", "io")


@dataclass
class LoopState:
    """Counters and accumulators of the loop; all of it goes into the checkpoint."""

    epoch: int = 0
    env_steps: int = 0
    iteration: int = 0
    episodes: int = 0
    iteration_episodes: list = field(default_factory=list)  # finished in the current iteration
    trace: list = field(default_factory=list)  # finished since the last teacher snapshot
    regret_per_iteration: float = 0.0
    regret_reference: float = 0.0
    regret_eval: float = 0.0
    last_learner_metrics: dict = field(default_factory=dict)
    last_eval: dict = field(default_factory=dict)  # mode -> summary of the latest evaluation
    timers: dict = field(default_factory=lambda: dict.fromkeys(TIMERS, 0.0))
    wall_time: float = 0.0
    #: per sub-env, the length at which its first episode is cut (``stagger_starts``; 0 = no cut
    #: pending); empty once every sub-env's first episode has ended
    first_episode_cut: list = field(default_factory=list)
    #: the installs the run trained on (:mod:`safe_curricula.experiment.install`), in order: one,
    #: unless it was resumed on another install; None for the part trained before runs kept them
    installs: list = field(default_factory=list)


class Trainer:
    def __init__(self, cfg: RunConfig, run_dir: Path, progress: bool = True) -> None:
        self.cfg = cfg
        self.run_dir = run_dir
        self.progress = progress
        self.spec = get_env_spec(cfg.env)
        self.seeds = seeds_for(cfg.seed)
        self.learner_cfg = cfg.learner_settings
        self.epoch_steps = self.learner_cfg.steps_per_epoch
        self.total_epochs = cfg.total_steps // self.epoch_steps
        self.epochs_per_iteration = cfg.steps_per_iteration // self.epoch_steps
        self.env = self.spec.make_vector(cfg.num_envs, seed=self.seeds["env"], **cfg.env_params)
        self.curriculum = make_curriculum(spelling(cfg.curriculum, cfg.curriculum_revision), self.spec.task,
                                          self.seeds["curriculum"], cfg.curriculum_params)
        act_dim = self.env.single_action_space.shape[0]
        self.learner = make_learner(cfg.learner, self.learner_cfg, self.spec.task.obs_dim, act_dim, self.total_epochs)
        self.learner_state = self.learner.init(jax.random.PRNGKey(self.seeds["learner"]))
        self.tracker = EpisodeTracker(cfg.num_envs, self.learner_cfg.gamma, self.curriculum.needs_trajectories)
        self.eval_contexts = self.spec.eval_contexts()
        self.install = current_install()
        self.loop = LoopState(installs=[self.install])
        if self.learner_cfg.stagger_starts:
            self.loop.first_episode_cut = staggered_cuts(cfg.num_envs, self.spec.task.horizon)
        self.contexts = self.curriculum.sample(cfg.num_envs)
        self.obs, _ = self.env.reset(options={"context": self.contexts})
        self.tracker.start(self.obs, np.ones(cfg.num_envs, dtype=bool))
        self.metrics_log = CsvLog(run_dir / "metrics.csv")
        self.eval_log = CsvLog(run_dir / "eval.csv")
        self.eval_context_log = CsvLog(run_dir / "eval_contexts.csv")
        self.tensorboard = _tensorboard_writer(run_dir) if cfg.tensorboard else None

    # ------------------------------------------------------------------ public
    def run(self, stop_after_iteration: int | None = None) -> dict[str, Any] | None:
        """Train to the end and write ``summary.json`` (returned).

        ``stop_after_iteration`` stops early, as an interruption would, and returns None; the run
        continues from its last checkpoint with ``train(..., resume=True)``.
        """
        if self.loop.iteration == 0 and self.loop.env_steps == 0:
            self._evaluate()
        bar = tqdm(total=self.cfg.total_steps, initial=self.loop.env_steps, unit="step", unit_scale=True,
                   disable=not self.progress, desc=self.cfg.run_name(), dynamic_ncols=True)
        start = time.perf_counter() - self.loop.wall_time
        while self.loop.epoch < self.total_epochs:
            self._epoch()
            self.loop.wall_time = time.perf_counter() - start
            bar.update(self.epoch_steps)
            if self.loop.epoch % self.epochs_per_iteration == 0:
                self._end_iteration(bar)
                if self.loop.iteration == stop_after_iteration:
                    bar.close()
                    return None
        bar.close()
        tick = time.perf_counter()
        write_sweep(self.run_dir, self.cfg, self.spec, self.learner, self.learner_state, self.learner_cfg.gamma,
                    self.seeds["eval"])
        self.loop.timers["eval"] += time.perf_counter() - tick
        summary = self._write_summary()
        # nothing appends to a finished run's logs any more: they go into one archive, its snapshots
        # into one packed file
        bundle_logs(self.run_dir)
        snapshots.pack(self.run_dir, packed.task_bounds(self.spec.task))
        return summary

    # ------------------------------------------------------------------ rollout
    def _epoch(self) -> None:
        steps = self.epoch_steps // self.cfg.num_envs
        n = self.cfg.num_envs
        buf = RolloutBuffer.allocate(steps, n, self.spec.task.obs_dim, self.env.single_action_space.shape[0])
        truncated_values = np.zeros((2, steps, n), dtype=np.float32)
        terminated_all = np.zeros((steps, n), dtype=bool)
        costs_finished: list[float] = []
        timers = self.loop.timers
        for t in range(steps):
            tick = time.perf_counter()
            self.learner_state, out = self.learner.act(self.learner_state, self.obs)
            action, log_prob, reward_value, cost_value, norm_obs = out
            tock = time.perf_counter()
            next_obs, reward, terminated, truncated, info = self.env.step(action)
            self.tracker.step(next_obs, reward, info)
            cut = self._first_episode_cut(terminated)
            truncated = truncated | cut
            timers["act"] += tock - tick
            timers["env"] += time.perf_counter() - tock
            buf.obs[t], buf.actions[t], buf.log_probs[t] = norm_obs, action, log_prob
            buf.rewards[t], buf.costs[t] = reward, info["cost"]
            buf.reward_values[t], buf.cost_values[t] = reward_value, cost_value
            ended = terminated | truncated
            buf.episode_ends[t], terminated_all[t] = ended, terminated
            if truncated.any():
                truncated_values[:, t] = np.asarray(self.learner.values(self.learner_state, next_obs))
            if ended.any():
                next_obs = self._restart(ended, truncated, cut, costs_finished)
            self.obs = next_obs
        self.loop.env_steps += self.epoch_steps
        self._fill_bootstrap(buf, truncated_values, terminated_all)
        tick = time.perf_counter()
        self.learner_state, metrics = self.learner.update(self.learner_state, buf, costs_finished)
        timers["update"] += time.perf_counter() - tick
        self._stop_if(first_nonfinite_metric(metrics) or first_nonfinite_leaf(self.learner_state),
                      self.loop.iteration + 1, self.loop.epoch + 1)
        self.loop.last_learner_metrics = metrics
        self.loop.epoch += 1

    def _stop_if(self, found: tuple[str, float] | None, iteration: int, epoch: int) -> None:
        """Stop the run at a NaN or inf found in ``iteration`` (before it is logged or checkpointed)."""
        checkpoint = (iteration - 1) // self.cfg.eval_every * self.cfg.eval_every
        stop_if(found, self.cfg.run_name(), iteration, epoch, checkpoint)

    def _fill_bootstrap(self, buf: RolloutBuffer, truncated_values: np.ndarray, terminated: np.ndarray) -> None:
        last_r, last_c = (np.asarray(v) for v in self.learner.values(self.learner_state, self.obs))
        buf.next_reward_value[:] = successor_values(buf.reward_values, last_r, truncated_values[0], buf.episode_ends, terminated)
        buf.next_cost_value[:] = successor_values(buf.cost_values, last_c, truncated_values[1], buf.episode_ends, terminated)

    def _first_episode_cut(self, terminated: np.ndarray) -> np.ndarray:
        """The sub-envs whose first episode is cut short now to stagger the sub-envs (``stagger_starts``)."""
        if not self.loop.first_episode_cut:
            return np.zeros_like(terminated)
        cuts = np.asarray(self.loop.first_episode_cut)
        return (cuts > 0) & (self.tracker.length >= cuts) & ~terminated

    def _restart(self, ended: np.ndarray, truncated: np.ndarray, cut: np.ndarray, costs_finished: list[float]) -> np.ndarray:
        """Report finished episodes in order, sample each a new context, reset those sub-envs.

        A first episode ``cut`` short to stagger the sub-envs is a fragment, not an episode: it is
        not reported, so the curriculum, J_c and the episode statistics see whole episodes only.
        """
        tick = time.perf_counter()
        new_contexts = []
        for i in np.flatnonzero(ended):
            record = self.tracker.pop(i)
            if self.loop.first_episode_cut:
                self._first_episode_ended(i)
            if cut[i]:
                new_contexts.append(self.curriculum.sample(1)[0])
                continue
            record["context"] = self.contexts[i].copy()
            record["truncated"] = bool(truncated[i])
            self.curriculum.observe(episode_result(record))
            costs_finished.append(record["cost"])
            self.loop.iteration_episodes.append(_trace_row(record))
            self.loop.episodes += 1
            new_contexts.append(self.curriculum.sample(1)[0])
        self.contexts[ended] = np.stack(new_contexts)
        self._stop_if(first_nonfinite_array({"sampled context": self.contexts[ended]}, "curriculum"),
                      self.loop.iteration + 1, self.loop.epoch + 1)
        self.loop.timers["curriculum"] += time.perf_counter() - tick
        tick = time.perf_counter()
        obs, _ = self.env.reset(options={"context": self.contexts[ended], "reset_mask": ended})
        self.tracker.start(obs, ended)
        self.loop.timers["env"] += time.perf_counter() - tick
        return obs

    def _first_episode_ended(self, i: int) -> None:
        cuts = self.loop.first_episode_cut
        cuts[i] = 0
        if not any(cuts):
            self.loop.first_episode_cut = []

    # ------------------------------------------------------------------ iteration bookkeeping
    def _end_iteration(self, bar: tqdm) -> None:
        loop = self.loop
        loop.iteration += 1
        diagnostics = self.curriculum.diagnostics()
        self._stop_if(first_nonfinite_array(diagnostics, "curriculum"), loop.iteration, loop.epoch)
        episodes = loop.iteration_episodes
        stats = _episode_stats(episodes)
        if episodes:
            loop.regret_per_iteration += max(0.0, stats["discounted_cost"])
        loop.trace.extend(episodes)
        loop.iteration_episodes = []
        snapshot = loop.iteration % self.cfg.eval_every == 0 or loop.epoch == self.total_epochs
        if snapshot and loop.trace:
            loop.regret_reference += max(0.0, _episode_stats(loop.trace)["discounted_cost"])
        row = {
            "iteration": loop.iteration,
            "env_steps": loop.env_steps,
            "epoch": loop.epoch,
            "episodes": len(episodes),
            **{f"train_{k}": v for k, v in stats.items()},
            "cv_regret": loop.regret_per_iteration,
            "cv_regret_reference": loop.regret_reference,
            **{f"learner_{k}": v for k, v in loop.last_learner_metrics.items()},
            **{f"curriculum_{k}": v for k, v in _scalars(diagnostics).items()},
            "wall_time": loop.wall_time,
            "steps_per_s": loop.env_steps / max(loop.wall_time, 1e-9),
        }
        self.metrics_log.write(row)
        self._tensorboard(row, "train")
        bar.set_postfix(success=f"{stats['success']:.2f}", cost=f"{stats['cost']:.2f}",
                        lam=f"{loop.last_learner_metrics.get('lagrange_multiplier', 0):.3f}", refresh=False)
        if snapshot:
            self._evaluate()
            self._save_snapshot(diagnostics)
            self._save_checkpoint()

    def _evaluate(self) -> None:
        tick = time.perf_counter()
        modes = [("stochastic", False)] + ([("deterministic", True)] if self.cfg.eval_deterministic else [])
        for mode, deterministic in modes:
            key = jax.random.fold_in(jax.random.PRNGKey(self.seeds["eval"]), self.loop.iteration)
            result = evaluate(self.learner, self.learner_state, self.spec, self.eval_contexts, key, deterministic,
                              self.learner_cfg.gamma, env_seed=self.seeds["eval"] + self.loop.iteration,
                              env_params=self.cfg.env_params)
            summary = result.summary()
            self.loop.last_eval[mode] = summary
            if mode == "stochastic" and self.loop.iteration > 0:
                self.loop.regret_eval += max(0.0, summary["cost"])
            row = {"iteration": self.loop.iteration, "env_steps": self.loop.env_steps, "mode": mode, **summary,
                   "cv_regret_eval": self.loop.regret_eval}
            self.eval_log.write(row)
            self._tensorboard({k: v for k, v in row.items() if k != "mode"}, f"eval_{mode}")
            self._log_eval_contexts(result, mode)
        self.loop.timers["eval"] += time.perf_counter() - tick

    def _log_eval_contexts(self, result: EvalResult, mode: str) -> None:
        names = self.spec.task.space.names
        for j in range(len(result.contexts)):
            self.eval_context_log.write({
                "iteration": self.loop.iteration, "mode": mode, "context_index": j,
                **{name: float(result.contexts[j, d]) for d, name in enumerate(names)},
                "target": bool(self.spec.task.target.contains(result.contexts[j])[0]),
                "return": float(result.return_[j]), "cost": float(result.cost[j]),
                "success": bool(result.success[j]), "length": int(result.length[j]),
            })

    def _save_snapshot(self, diagnostics: dict[str, Any]) -> None:
        """Teacher diagnostics (particles, ...) and the training-episode trace since the last one,
        appended to ``curriculum.snapshots`` (on disk before the checkpoint that counts it)."""
        tick = time.perf_counter()
        arrays = {f"trace_{name}": np.asarray([row[name] for row in self.loop.trace]) for name in TRACE_FIELDS}
        arrays["trace_context"] = np.asarray([row["context"] for row in self.loop.trace]).reshape(-1, self.spec.task.space.dim)
        for name, value in diagnostics.items():
            if isinstance(value, np.ndarray):
                arrays[f"curriculum_{name}"] = value
        snapshots.append(self.run_dir / snapshots.FILENAME, self.loop.iteration, snapshots.encode(arrays))
        self.loop.trace = []
        self.loop.timers["io"] += time.perf_counter() - tick

    # ------------------------------------------------------------------ checkpoint / resume
    def _save_checkpoint(self) -> None:
        tick = time.perf_counter()
        loop = {k: v for k, v in vars(self.loop).items()}
        payload = {
            "config_digest": self.cfg.digest(),
            "learner": ckpt.pytree_to_plain(self.learner_state),
            "curriculum": self.curriculum.state_dict(),
            "env": self.env.get_state(),
            "tracker": self.tracker.state_dict(),
            "contexts": self.contexts,
            "obs": self.obs,
            "loop": loop,
            "logs": {"metrics": self.metrics_log.rows, "eval": self.eval_log.rows, "eval_contexts": self.eval_context_log.rows,
                     "snapshots": snapshots.count(self.run_dir / snapshots.FILENAME)},
        }
        ckpt.save_checkpoint(self.run_dir / "checkpoint", payload)
        self.loop.timers["io"] += time.perf_counter() - tick

    def restore(self) -> None:
        payload = ckpt.load_checkpoint(self.run_dir / "checkpoint")
        if payload.get("config_digest") != self.cfg.digest():
            raise CheckpointError(f"checkpoint in '{self.run_dir}' was written by a different config")
        try:
            self.learner_state = ckpt.pytree_from_plain(self.learner_state, payload["learner"])
            self.curriculum.load_state_dict(payload["curriculum"])
            self.env.set_state(payload["env"])
            self.tracker.load_state_dict(payload["tracker"])
            self.contexts = np.asarray(payload["contexts"]).copy()
            self.obs = np.asarray(payload["obs"]).copy()
            self.loop = LoopState(**payload["loop"])
            if "installs" not in payload["loop"]:
                self.loop.installs = [None]  # a checkpoint from before installs were kept
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"checkpoint in '{self.run_dir}' is incomplete or incompatible ({exc})") from None
        self._note_install()
        self.metrics_log.truncate(payload["logs"]["metrics"])
        self.eval_log.truncate(payload["logs"]["eval"])
        self.eval_context_log.truncate(payload["logs"]["eval_contexts"])
        self._restore_snapshots(payload["logs"].get("snapshots"))

    def _note_install(self) -> None:
        """Add this install to the resumed run's, and warn where it differs from the one before: the
        run then is not the run its config and seed train in one go on either install."""
        before = self.loop.installs[-1] if self.loop.installs else None
        if before == self.install:
            return
        if before is not None:
            changed = ", ".join(differences(before, self.install))
            warnings.warn(f"run '{self.run_dir.name}' was started on another install ({changed}); it goes on, "
                          f"but will not equal a run trained in one go on either", RunWarning, stacklevel=2)
        self.loop.installs.append(self.install)

    def _restore_snapshots(self, recorded: int | None) -> None:
        """Cut the snapshot file back to the checkpoint, as the CSV logs are cut.

        A checkpoint of the legacy layout counts no records. Its run's ``.npz`` snapshots are moved
        into the file first; those up to the checkpoint's iteration are the ones it counts, as
        every snapshot is followed by a checkpoint in the same iteration.
        """
        path = self.run_dir / snapshots.FILENAME
        snapshots.migrate(self.run_dir)
        if recorded is None:
            recorded = sum(1 for record in snapshots.scan(path) if record.iteration <= self.loop.iteration)
        snapshots.truncate(path, recorded)

    # ------------------------------------------------------------------ outputs
    def _write_summary(self) -> dict[str, Any]:
        loop = self.loop
        final = {mode: {k: result[k] for k in ("success", "return", "cost", "undiscounted_cost")}
                 for mode, result in loop.last_eval.items()}
        summary = {
            "run": self.cfg.run_name(),
            "env": self.cfg.env,
            "curriculum": self.cfg.curriculum,
            "learner": self.cfg.learner,
            "seed": self.cfg.seed,
            "env_steps": loop.env_steps,
            "episodes": loop.episodes,
            "final_success": final["stochastic"]["success"],
            "final_return": final["stochastic"]["return"],
            "final_cost": final["stochastic"]["cost"],
            "cv_regret": loop.regret_per_iteration,
            "cv_regret_reference": loop.regret_reference,
            "cv_regret_eval": loop.regret_eval,
            "final_eval": final,
            "final_lagrange_multiplier": loop.last_learner_metrics.get("lagrange_multiplier"),
            "wall_time_s": loop.wall_time,
            "steps_per_s": loop.env_steps / max(loop.wall_time, 1e-9),
            "time_breakdown_s": dict(loop.timers),
            "installs": loop.installs,
        }
        atomic_write_text(self.run_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
        return summary

    def _tensorboard(self, row: dict[str, Any], prefix: str) -> None:
        if self.tensorboard is None:
            return
        for key, value in row.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                self.tensorboard.add_scalar(f"{prefix}/{key}", value, self.loop.env_steps)
        self.tensorboard.flush()


def train(cfg: RunConfig, out: Path, resume: bool = False, progress: bool = True) -> tuple[Path, dict[str, Any]]:
    """Train one run in ``out/<run name>``; with ``resume`` continue from its checkpoint.

    The run directory's lifecycle (its lock, finished and lost runs, the config check) is
    :mod:`safe_curricula.experiment.run_dir`; this fills it.
    """
    run_dir = Path(out) / cfg.run_name()
    with run_dir_lifecycle.locked(run_dir):
        begin = run_dir_lifecycle.start(cfg, run_dir, resume)
        if begin.summary is not None:
            return run_dir, begin.summary
        trainer = Trainer(cfg, run_dir, progress=progress)
        if begin.resume:
            trainer.restore()
        summary = trainer.run()
        run_dir_lifecycle.finish(run_dir)
        return run_dir, summary


def staggered_cuts(num_envs: int, horizon: int) -> list[int]:
    """First-episode lengths that spread ``num_envs`` sub-envs evenly over the phases of an episode.

    Sub-env i starts i/N of a horizon into its first episode: its first episode is cut after
    ``horizon - round(i * horizon / N)`` steps (0 = not cut, for sub-env 0). From then on the
    sub-envs' episodes end at different steps, as the episodes of one env in a row do.
    """
    return [horizon - round(i * horizon / num_envs) if i else 0 for i in range(num_envs)]


def _trace_row(record: dict[str, Any]) -> dict[str, Any]:
    return {name: record[name] for name in (*TRACE_FIELDS, "context")}


def _episode_stats(rows: list[dict[str, Any]]) -> dict[str, float]:
    if not rows:
        return {name: float("nan") for name in TRACE_FIELDS}
    return {name: float(np.mean([row[name] for row in rows])) for name in TRACE_FIELDS}


def _scalars(diagnostics: dict[str, Any]) -> dict[str, float]:
    return {k: float(v) for k, v in diagnostics.items() if isinstance(v, (int, float, np.integer, np.floating, bool))}


def _tensorboard_writer(run_dir: Path):
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        raise UserError("tensorboard=true needs the extra: pip install 'safe-curricula[tensorboard]'") from None
    return SummaryWriter(str(run_dir / "tensorboard"))
