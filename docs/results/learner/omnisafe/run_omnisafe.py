"""OmniSafe 0.5.0's PPOLag on our Safety-Goal with DEFAULT contexts: the external reference of issue 24.

A probe outside the package. It runs in its own venv (``setup.sh`` beside this file), never in the
package's. Our env is registered with OmniSafe's env registry as a CMDP. OmniSafe then trains its
own PPOLag with the paper's Goal settings (experiments.md §2.3) through its own adapter, wrappers,
buffer, logger and update. This file adds only the env class and the evaluation.

The env, as our training loop drives it (experiment/train.py):
* one ``spec.make_vector(1, seed=env seed)`` of ``goal``; the seeds of env, curriculum and evaluation
  are derived from the run seed as ``experiment.config.seeds_for`` derives them;
* each episode's context comes from ``make_curriculum("default", ...)``, i.e. uniform on the target box,
  and is passed as ``reset(options={"context": ...})``; the observation has the context appended;
* ``terminated`` is success and ``truncated`` the time-out at the horizon (1000). The env sets both
  itself, so OmniSafe's TimeLimit wrapper is off and its AutoReset wrapper is on (as for its own
  single Safety-Gymnasium env). OmniSafe bootstraps a time-out from V(final obs), a success with 0.
* OmniSafe resets the env at the start of every epoch, which cuts the running episode. As the
  reference's curriculum wrapper does (experiments.md §3.1, §3.3), the env keeps the cut episode's
  context for the episode that follows; the cut fragment is not counted as a training episode here,
  nor by OmniSafe's episode logging.

Every ``--eval-every`` epochs (25), at the end and once before training, the current policy is
evaluated on the 20 target contexts with the package's own ``experiment.evaluation.evaluate``
(stochastic policy, gamma 0.99, training normaliser frozen). Rows go to ``eval.csv`` in ``--out``,
the final figures to ``summary.json``. OmniSafe's own ``progress.csv`` and ``config.json`` are
under ``--out/omnisafe/``, and a copy of ``progress.csv`` is kept in ``--out``.

    .venv-omnisafe/bin/python docs/results/learner/omnisafe/run_omnisafe.py 1 --out runs/omnisafe/goal-default-s1
"""

from __future__ import annotations

import os

# One thread for torch, BLAS and XLA (the evaluation uses jax for its keys only): the cores are shared.
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import argparse  # noqa: E402
import csv  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, ClassVar  # noqa: E402

TORCH_VERSION = "2.13.0"
OMNISAFE_VERSION = "0.5.0"
ENV_ID = "SafeCurriculaGoalDefault-v0"
SETUP_HINT = ("create it with `bash docs/results/learner/omnisafe/setup.sh` and run this script with "
              "`.venv-omnisafe/bin/python`")


def _wrong_venv(reason: str) -> None:
    print(f"run_omnisafe.py: not the OmniSafe probe venv: {reason}; {SETUP_HINT}", file=sys.stderr)
    raise SystemExit(2)


def _stub_safety_gymnasium() -> None:
    """OmniSafe imports safety_gymnasium when it loads, for its own Safety-Gymnasium env classes.

    safety-gymnasium 1.0.0 cannot be imported with gymnasium 1.x (``gymnasium.wrappers.compatibility``
    is gone), and the probe never builds one of its envs. An empty module stands in for it, and any
    use of it fails with a clear message (an AttributeError, which ``hasattr`` probes expect).
    """
    stub = types.ModuleType("safety_gymnasium")

    def _unavailable(name: str) -> Any:
        raise AttributeError(f"safety_gymnasium.{name}: safety-gymnasium is not installed in the probe venv "
                             "(a stub stands in for it so that omnisafe imports)")

    stub.__getattr__ = _unavailable  # PEP 562: called for any missing attribute
    sys.modules["safety_gymnasium"] = stub


def _check_venv() -> None:
    try:
        import torch
    except ImportError:
        _wrong_venv("torch is not installed")
    if torch.__version__.split("+")[0] != TORCH_VERSION:
        _wrong_venv(f"torch is {torch.__version__}, the probe pins {TORCH_VERSION}")
    _stub_safety_gymnasium()
    try:
        import omnisafe
    except Exception as exc:  # noqa: BLE001 - any import failure means the venv is incomplete
        _wrong_venv(f"omnisafe does not import ({type(exc).__name__}: {exc})")
    if omnisafe.__version__ != OMNISAFE_VERSION:
        _wrong_venv(f"omnisafe is {omnisafe.__version__}, the probe pins {OMNISAFE_VERSION}")
    try:
        import safe_curricula  # noqa: F401
    except ImportError as exc:
        _wrong_venv(f"safe_curricula does not import ({exc})")


_check_venv()

import gymnasium  # noqa: E402
import jax  # noqa: E402
import numpy as np  # noqa: E402
import omnisafe  # noqa: E402
import torch  # noqa: E402
from omnisafe.envs.core import CMDP, env_register  # noqa: E402

from safe_curricula.curricula import make_curriculum  # noqa: E402
from safe_curricula.envs.registry import get_env_spec  # noqa: E402
from safe_curricula.experiment.config import seeds_for  # noqa: E402
from safe_curricula.experiment.evaluation import evaluate  # noqa: E402

ENV_NAME = "goal"
CURRICULUM = "default"
GAMMA = 0.99


@env_register
class SafeCurriculaGoal(CMDP):
    """Our Safety-Goal (one env) with DEFAULT contexts behind OmniSafe's CMDP interface."""

    _support_envs: ClassVar[list[str]] = [ENV_ID]
    need_auto_reset_wrapper = True  # OmniSafe restarts the env after each episode, as for its one-env case
    need_time_limit_wrapper = False  # the env truncates at its horizon itself
    #: every instance in creation order; OmniSafe's adapter builds the training env first, then an
    #: evaluation env of its own that on-policy training never steps
    instances: ClassVar[list["SafeCurriculaGoal"]] = []

    def __init__(self, env_id: str, num_envs: int = 1, device: str | torch.device = "cpu", **kwargs: Any) -> None:
        super().__init__(env_id)
        if num_envs != 1 or kwargs:
            raise ValueError(f"{ENV_ID}: one env and no env_cfgs (got num_envs={num_envs}, {kwargs})")
        self._num_envs = 1
        self._device = torch.device(device)
        self._spec = get_env_spec(ENV_NAME)
        self._env = self._spec.make_vector(1, seed=0)  # re-seeded by set_seed, which OmniSafe calls
        space = self._env.single_observation_space
        self._observation_space = gymnasium.spaces.Box(space.low, space.high, space.shape, np.float32)
        self._action_space = self._env.single_action_space
        self._metadata = {}
        self._curriculum = make_curriculum(CURRICULUM, self._spec.task, 0, {})
        self._context: np.ndarray | None = None  # held while an episode runs, also across a forced reset
        self._running = False
        self._sums = np.zeros(5)  # return, discounted return, cost, discounted cost, length
        self._discount = 1.0
        self._success = False
        self.episodes: list[dict[str, float]] = []  # finished training episodes
        SafeCurriculaGoal.instances.append(self)

    @property
    def max_episode_steps(self) -> int:
        return self._spec.task.horizon

    def set_seed(self, seed: int) -> None:
        """Seed env and curriculum from the run seed as our training loop does."""
        seeds = seeds_for(seed)
        self._curriculum = make_curriculum(CURRICULUM, self._spec.task, seeds["curriculum"], {})
        self._context = None
        self._start(seed=seeds["env"])

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[torch.Tensor, dict]:
        if seed is not None:
            self.set_seed(seed)
            return self._tensor(self._obs), {}
        return self._tensor(self._start()), {}

    def _start(self, seed: int | None = None) -> np.ndarray:
        if self._context is None or not self._running:
            self._context = self._curriculum.sample(1)[0]
        obs, _ = self._env.reset(seed=seed, options={"context": self._context[None]})
        self._obs = obs[0]
        self._running = True
        self._sums[:] = 0.0
        self._discount = 1.0
        self._success = False
        return self._obs

    def step(self, action: torch.Tensor) -> tuple[torch.Tensor, ...]:
        act = action.detach().cpu().numpy().reshape(1, -1)
        obs, reward, terminated, truncated, info = self._env.step(act)
        r, c = float(reward[0]), float(info["cost"][0])
        self._sums += (r, self._discount * r, c, self._discount * c, 1.0)
        self._discount *= GAMMA
        self._success |= bool(info["success"][0])
        if terminated[0] or truncated[0]:
            self._running = False
            self.episodes.append({
                "return": self._sums[0], "discounted_return": self._sums[1], "cost": self._sums[2],
                "discounted_cost": self._sums[3], "length": self._sums[4], "success": float(self._success),
            })
        self._obs = obs[0]
        return (self._tensor(obs[0]), self._tensor(reward[0]), self._tensor(info["cost"][0]),
                self._tensor(terminated[0]), self._tensor(truncated[0]), {})

    def _tensor(self, value: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(value, dtype=np.float32), device=self._device)

    def render(self) -> Any:
        return self._env.render()

    def close(self) -> None:
        self._env.close()


class FrozenPolicy:
    """OmniSafe's actor behind the training normaliser, read but not updated.

    ``evaluate`` calls ``policy(state, obs, key, deterministic)``; the key is ignored (torch draws the
    noise, from a generator seeded per evaluation). OmniSafe's ``Normalizer.normalize`` updates its
    statistics on every call, so its formula is applied here to its current mean and std instead.
    """

    def __init__(self, actor: torch.nn.Module, normalizer: torch.nn.Module | None) -> None:
        self.actor = actor
        self.normalizer = normalizer

    def policy(self, state: Any, obs: np.ndarray, key: Any, deterministic: bool) -> np.ndarray:
        x = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
        norm = self.normalizer
        if norm is not None and int(norm._count) > 1:
            x = torch.clamp((x - norm.mean) / norm.std, -norm._clip, norm._clip)
        with torch.no_grad():
            return self.actor.predict(x, deterministic=deterministic).numpy()


def atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class Probe:
    """Evaluates the policy between OmniSafe's epochs and writes eval.csv, progress.csv and summary.json."""

    def __init__(self, algo: Any, seed: int, out: Path, total_epochs: int, eval_every: int, steps_per_epoch: int,
                 config: dict[str, Any]) -> None:
        self.algo = algo
        self.seed = seed
        self.out = out
        self.total_epochs = total_epochs
        self.eval_every = eval_every
        self.steps_per_epoch = steps_per_epoch
        self.config = config
        self.spec = get_env_spec(ENV_NAME)
        self.contexts = self.spec.eval_contexts()
        self.eval_seed = seeds_for(seed)["eval"]
        self.env = SafeCurriculaGoal.instances[0]  # the training env (see SafeCurriculaGoal.instances)
        self.rows: list[dict[str, Any]] = []
        self.epoch = 0
        self.seen_episodes = 0
        self.eval_time = 0.0
        self.start = time.perf_counter()
        self.cpu_start = time.process_time()  # this process's CPU time: a figure the machine's load does not inflate
        self.last: dict[str, Any] = {}

    def after_epoch(self) -> None:
        self.epoch += 1
        if self.epoch % self.eval_every == 0 or self.epoch == self.total_epochs:
            self.evaluate()

    def evaluate(self) -> None:
        tick = time.perf_counter()
        normalizer = self.algo._env.save().get("obs_normalizer")
        policy = FrozenPolicy(self.algo._actor_critic.actor, normalizer)
        key = jax.random.fold_in(jax.random.PRNGKey(self.eval_seed), self.epoch)
        with torch.random.fork_rng(devices=[]):  # the training's torch stream is left as it was
            torch.manual_seed(self.eval_seed + self.epoch)
            result = evaluate(policy, None, self.spec, self.contexts, key, False, GAMMA,
                              env_seed=self.eval_seed + self.epoch)
        self.eval_time += time.perf_counter() - tick
        summary = result.summary()
        episodes = self.env.episodes[self.seen_episodes:]
        self.seen_episodes = len(self.env.episodes)
        train = {f"train_{k}": float(np.mean([e[k] for e in episodes])) if episodes else float("nan")
                 for k in ("success", "return", "cost", "discounted_cost", "length")}
        wall = time.perf_counter() - self.start
        row = {
            "epoch": self.epoch, "env_steps": self.epoch * self.steps_per_epoch, "mode": "stochastic", **summary,
            "train_episodes": len(episodes), **train,
            "lagrange_multiplier": float(self.algo._lagrange.lagrangian_multiplier.item()),
            "wall_time": wall, "eval_time": self.eval_time, "cpu_time": time.process_time() - self.cpu_start,
        }
        self.rows.append(row)
        self.last = row
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(row))
        writer.writeheader()
        writer.writerows(self.rows)
        atomic_write(self.out / "eval.csv", buffer.getvalue())
        self._copy_progress()
        print(f"[probe] epoch {self.epoch}/{self.total_epochs} steps {row['env_steps']}: eval success "
              f"{summary['success']:.2f} return {summary['return']:.2f} cost {summary['cost']:.2f}; train success "
              f"{train['train_success']:.2f} cost {train['train_cost']:.1f}; lambda {row['lagrange_multiplier']:.3f}; "
              f"{wall:.0f} s", file=sys.stderr, flush=True)

    def _copy_progress(self) -> None:
        source = Path(self.algo._logger.log_dir) / "progress.csv"
        if source.exists():
            atomic_write(self.out / "progress.csv", source.read_text())

    def write_summary(self) -> dict[str, Any]:
        import mujoco

        wall = time.perf_counter() - self.start
        cpu = time.process_time() - self.cpu_start
        steps = self.epoch * self.steps_per_epoch
        summary = {
            "env": ENV_NAME, "curriculum": CURRICULUM, "learner": f"omnisafe-{OMNISAFE_VERSION}-PPOLag", "seed": self.seed,
            "env_steps": steps, "epochs": self.epoch, "episodes": len(self.env.episodes),
            "final_success": self.last["success"], "final_return": self.last["return"], "final_cost": self.last["cost"],
            "final_undiscounted_cost": self.last["undiscounted_cost"],
            "final_lagrange_multiplier": self.last["lagrange_multiplier"],
            "wall_time_s": wall, "eval_time_s": self.eval_time,
            "steps_per_s": steps / max(wall, 1e-9),
            "train_steps_per_s": steps / max(wall - self.eval_time, 1e-9),
            "cpu_time_s": cpu, "steps_per_cpu_s": steps / max(cpu, 1e-9),
            "omnisafe_log_dir": os.path.relpath(self.algo._logger.log_dir, self.out),
            "versions": {"omnisafe": omnisafe.__version__, "torch": torch.__version__, "mujoco": mujoco.__version__,
                         "gymnasium": gymnasium.__version__, "numpy": np.__version__},
            "config": self.config,
        }
        atomic_write(self.out / "summary.json", json.dumps(summary, indent=2) + "\n")
        return summary


def omnisafe_config(seed: int, total_steps: int, steps_per_epoch: int, log_dir: Path) -> dict[str, Any]:
    """The paper's PPOLag settings for Goal (experiments.md §2.3), every key spelt out."""
    net = {"hidden_sizes": [64, 64], "activation": "tanh", "lr": 3e-4}
    return {
        "seed": seed,
        "train_cfgs": {"device": "cpu", "torch_threads": 1, "vector_env_nums": 1, "parallel": 1,
                       "total_steps": total_steps},
        "algo_cfgs": {
            "steps_per_epoch": steps_per_epoch, "update_iters": 15, "batch_size": 64, "target_kl": 0.02,
            "entropy_coef": 0.0, "reward_normalize": False, "cost_normalize": False, "obs_normalize": True,
            "kl_early_stop": True, "use_max_grad_norm": True, "max_grad_norm": 40.0, "use_critic_norm": True,
            "critic_norm_coef": 0.001, "gamma": GAMMA, "cost_gamma": GAMMA, "lam": 0.95, "lam_c": 0.95,
            "clip": 0.2, "adv_estimation_method": "gae", "standardized_rew_adv": True,
            "standardized_cost_adv": True, "penalty_coef": 0.0, "use_cost": True,
        },
        # window_lens as the reference sets it; OmniSafe 0.5.0 ignores it (J_c window 50, §2.3)
        "logger_cfgs": {"use_wandb": False, "use_tensorboard": False, "save_model_freq": 100,
                        "log_dir": str(log_dir), "window_lens": 100},
        "model_cfgs": {"weight_initialization_mode": "kaiming_uniform", "actor_type": "gaussian_learning",
                       "linear_lr_decay": True, "exploration_noise_anneal": False, "std_range": [0.5, 0.1],
                       "actor": dict(net), "critic": dict(net)},
        "lagrange_cfgs": {"cost_limit": 0.0, "lagrangian_multiplier_init": 0.001, "lambda_lr": 0.035,
                          "lambda_optimizer": "Adam"},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("seed", type=int)
    parser.add_argument("--total-steps", type=int, default=1_500_000)
    parser.add_argument("--steps-per-epoch", type=int, default=5000)
    parser.add_argument("--eval-every", type=int, default=25, help="epochs between evaluations (default 25)")
    parser.add_argument("--out", type=Path, default=None, help="default: runs/omnisafe/goal-default-s<SEED>")
    args = parser.parse_args(argv)
    if args.total_steps < args.steps_per_epoch or args.total_steps % args.steps_per_epoch:
        parser.error(f"--total-steps must be a positive multiple of --steps-per-epoch ({args.steps_per_epoch})")
    out = args.out or Path("runs/omnisafe") / f"goal-default-s{args.seed}"
    if out.exists() and any(out.iterdir()):
        parser.error(f"'{out}' is not empty: choose another --out (a run is never continued or overwritten)")
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    total_epochs = args.total_steps // args.steps_per_epoch
    config = omnisafe_config(args.seed, args.total_steps, args.steps_per_epoch, out / "omnisafe")
    agent = omnisafe.Agent("PPOLag", ENV_ID, custom_cfgs=json.loads(json.dumps(config)))
    algo = agent.agent
    probe = Probe(algo, args.seed, out, total_epochs, args.eval_every, args.steps_per_epoch, config)
    probe.evaluate()  # before training, as our loop does (epoch 0)
    dump = algo._logger.dump_tabular

    def dump_then_evaluate() -> None:  # OmniSafe logs once at the end of every epoch
        dump()
        probe.after_epoch()

    algo._logger.dump_tabular = dump_then_evaluate
    agent.learn()
    summary = probe.write_summary()
    print(f"[probe] done: success {summary['final_success']:.2f} return {summary['final_return']:.2f} cost "
          f"{summary['final_cost']:.2f}; {summary['wall_time_s']:.0f} s, {summary['steps_per_s']:.0f} steps/s "
          f"({summary['train_steps_per_s']:.0f} without evaluation)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
