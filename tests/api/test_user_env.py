"""A user's env by ``module:factory``: trained, checkpointed and resumed bit-exactly like a built-in one;
every way of getting it wrong is one line from the CLI."""

import csv
import io
import os
import subprocess
import sys
import textwrap

import pytest
from api_support import write_dist_info

from safe_curricula import EnvSpec, train
from safe_curricula.cli import main
from safe_curricula.experiment.io import log_exists, read_log

MODULE = textwrap.dedent('''
    import gymnasium as gym
    import numpy as np
    from safe_curricula import Box, ContextSpace, CurriculumTask, EnvSpec

    class Slide(gym.Env):
        """Move a point from 0 to the context's goal on a line; cost 1 per step beyond 1.0."""
        observation_space = gym.spaces.Box(-2.0, 2.0, shape=(1,))
        action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,))

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.goal, self.tolerance = options["context"]
            self.x = self.np_random.uniform(-0.1, 0.1)
            return np.array([self.x], dtype=np.float32), {}

        def step(self, action):
            self.x = float(np.clip(self.x + 0.2 * float(action[0]), -2.0, 2.0))
            success = abs(self.x - self.goal) < self.tolerance
            info = {"cost": float(self.x > 1.0), "success": success}
            return np.array([self.x], dtype=np.float32), -abs(self.x - self.goal), success, False, info

    TASK = CurriculumTask(space=ContextSpace(("goal", "tolerance"), Box((-1.5, 0.05), (1.5, 0.5))),
                          target=Box((1.2, 0.05), (1.5, 0.1)), horizon=20)

    def make_spec():
        return EnvSpec.from_env("slide", Slide, TASK, observe_context=True)

    class SlideToGoal(Slide):
        """Slide with a one-dimensional context: the goal alone, the tolerance fixed."""

        def reset(self, *, seed=None, options=None):
            return super().reset(seed=seed, options={"context": (*options["context"], 0.1)})

    LINE = CurriculumTask(space=ContextSpace(("goal",), Box((-1.5,), (1.5,))), target=Box((1.2,), (1.5,)), horizon=20)

    def make_line_spec():
        return EnvSpec.from_env("slide_to_goal", SlideToGoal, LINE, observe_context=True)

    not_a_spec = {"name": "slide"}

    def broken():
        raise RuntimeError("no simulator licence")
''')

SMALL = {"seed": 2, "num_envs": 2, "total_steps": 2400, "steps_per_iteration": 400, "eval_every": 2,
         "learner_params": {"steps_per_epoch": 400, "update_iters": 1, "hidden_sizes": [8]}}


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """``user_envs_<n>.py`` in a fresh current directory (found there as ``python -m`` would)."""
    name = f"user_envs_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{name}.py").write_text(MODULE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", list(sys.path))
    return name


def rows(path):
    """A log's rows without wall-clock columns (the loop's and the teacher's stage clock)."""
    return [{k: v for k, v in row.items() if k not in ("wall_time", "steps_per_s") and not k.startswith("curriculum_time_")}
            for row in csv.DictReader(io.StringIO(read_log(path).decode()))]


def test_a_user_env_trains_with_scg_and_resumes_bit_exactly(user_module, tmp_path):
    from safe_curricula.experiment.config import resolve_config
    from safe_curricula.experiment.train import Trainer

    env = f"{user_module}:make_spec"
    full_dir, summary = train(env, "scg", out=tmp_path / "full", progress=False, **SMALL)
    assert full_dir.name.startswith(f"{user_module}_make_spec-scg-ppo_lag-s2-")  # a file-safe run name
    assert summary["env_steps"] == 2400 and log_exists(full_dir / "sweep.csv")

    cfg = resolve_config(overrides={"env": env, "curriculum": "scg", **SMALL})
    run_dir = tmp_path / "parted" / cfg.run_name()
    run_dir.mkdir(parents=True)
    (run_dir / "config.yaml").write_text((full_dir / "config.yaml").read_text())
    assert Trainer(cfg, run_dir, progress=False).run(stop_after_iteration=3) is None  # checkpoint of iteration 2
    resumed_dir, _ = train(env, "scg", out=tmp_path / "parted", resume=True, progress=False, **SMALL)
    for name in ("metrics.csv", "eval.csv", "sweep.csv"):
        assert rows(resumed_dir / name) == rows(full_dir / name), name


@pytest.mark.parametrize("env, message", [
    ("no_such_module:make", "env 'no_such_module:make': cannot import module 'no_such_module'"),
    ("{module}:missing", "env '{module}:missing': module '{module}' has no attribute 'missing'"),
    ("{module}:not_a_spec", "env '{module}:not_a_spec' gave a dict, not an EnvSpec (build one with EnvSpec.from_env)"),
    ("{module}:broken", "env '{module}:broken' failed: RuntimeError: no simulator licence"),
    ("no_such_env", "unknown env 'no_such_env' (known: goal,"),
])
def test_a_bad_user_env_is_one_line_naming_it(user_module, tmp_path, capsys, env, message):
    env, message = env.format(module=user_module), message.format(module=user_module)
    assert main(["train", "--env", env, "--quiet", "--out", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_the_cli_finds_a_module_factory_env_in_the_current_directory(user_module, tmp_path):
    args = ["train", "--env", f"{user_module}:make_spec", "--curriculum", "default", "--quiet", "--out", "runs",
            "--total-steps", "800", "steps_per_iteration=400", "learner.steps_per_epoch=400", "num_envs=2",
            "learner.update_iters=1", "learner.hidden_sizes=[8]", "eval_deterministic=false"]
    result = subprocess.run([sys.executable, "-m", "safe_curricula.cli", *args], cwd=tmp_path, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"run directory: runs/{user_module}_make_spec-default-ppo_lag-s0-" in result.stdout


def test_an_env_spec_from_an_env_with_the_wrong_spaces_is_refused():
    import gymnasium as gym

    from safe_curricula import Box, ContextSpace, CurriculumTask, EnvContractError

    class Pixels(gym.Env):
        observation_space = gym.spaces.Box(0, 255, shape=(8, 8, 3))
        action_space = gym.spaces.Discrete(4)

    task = CurriculumTask(space=ContextSpace(("a", "b"), Box((0.0, 0.0), (1.0, 1.0))), target=Box((0.5, 0.5), (1.0, 1.0)))
    with pytest.raises(EnvContractError, match="the learner needs a flat Box observation space"):
        EnvSpec.from_env("pixels", Pixels, task)


def test_a_one_dimensional_context_trains_sweeps_and_reports(user_module, tmp_path):
    """A single difficulty knob is a common context: the sweep runs along it and the report draws it as curves."""
    from safe_curricula.analysis.report import build_report

    env = f"{user_module}:make_line_spec"
    for curriculum in ("scg", "spdl"):
        run_dir, summary = train(env, curriculum, out=tmp_path / "runs", progress=False, **SMALL)
        assert summary["env_steps"] == 2400
    sweep = list(csv.DictReader(io.StringIO(read_log(run_dir / "sweep.csv").decode())))
    goals = [float(row["goal"]) for row in sweep]
    assert len(goals) == 125 and goals[0] == 1.2 and goals[-1] == 1.5 and list(sweep[0]) == ["goal", "success",
                                                                                             "return", "cost", "length"]
    report = build_report(tmp_path / "runs", tmp_path / "report", reps=20)
    assert report.num_runs == 2
    generalisation = [path for path in report.figures if path.name.endswith("-generalisation.png")]
    assert len(generalisation) == 1 and generalisation[0].stat().st_size > 10_000


PLUGIN = textwrap.dedent('''
    import numpy as np
    from safe_curricula import Curriculum, register_curriculum

    class TargetCorner(Curriculum):
        def sample(self, n):
            return np.tile(self.task.target.low_array, (n, 1))

    @register_curriculum("target_corner", "the target box's low corner (a plugin)")
    def build(task, seed, params):
        return TargetCorner(task, seed)
''')


def test_an_installed_package_s_curriculum_is_known_by_entry_point(tmp_path):
    (tmp_path / "corner_curricula.py").write_text(PLUGIN)
    write_dist_info(tmp_path, "corner-curricula", "1.0", {"safe_curricula.curricula": {"target_corner": "corner_curricula"}})
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    probe = ("from safe_curricula import *; task = CurriculumTask(space=ContextSpace(('a', 'b'), Box((0, 0), (2, 2))), "
             "target=Box((1, 1), (2, 2))); print('target_corner' in curriculum_names(), "
             "make_curriculum('target_corner', task, 0).sample(1).tolist())")
    made = subprocess.run([sys.executable, "-c", probe], env=env, cwd=tmp_path.parent, capture_output=True, text=True)
    assert made.stdout.strip() == "True [[1.0, 1.0]]", made.stderr
