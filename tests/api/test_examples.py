"""Every example in examples/ runs, at a tiny budget, the way its docstring or README says."""

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from api_support import write_dist_info
from netns_support import needs_namespace, run_loopback_only

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
CLI = [sys.executable, "-m", "safe_curricula.cli"]
TINY = ["total_steps=2000", "steps_per_iteration=1000", "learner.steps_per_epoch=1000", "learner.update_iters=1",
        "learner.hidden_sizes=[8]", "eval_every=1", "eval_deterministic=false"]


def run(args, cwd, env=None):
    result = subprocess.run(args, cwd=cwd, env={**os.environ, **(env or {})}, capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def test_own_env_trains_with_scg(tmp_path):
    args = [sys.executable, str(EXAMPLES / "own_env_scg.py"), "--total-steps", "2000", "--out", str(tmp_path)]
    out = run(args, tmp_path)
    assert "run directory:" in out and '"final_success"' in out
    [run_dir] = tmp_path.iterdir()
    assert run_dir.name.startswith("hazard_reach-scg-ppo_lag-s1-")
    assert {"summary.json", "logs.zip", "checkpoint"} <= {p.name for p in run_dir.iterdir()}


def test_own_loop_learns_with_the_curriculum_only(tmp_path):
    out = run([sys.executable, str(EXAMPLES / "own_loop.py"), "--episodes", "400"], tmp_path)
    assert "episodes   208: success" in out and "scg: target success" in out


def install(package: Path, target: Path) -> None:
    """The package's sources and a dist-info with the entry points of its ``pyproject.toml``."""
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    for source in (package / "src").iterdir():
        shutil.copytree(source, target / source.name)
    write_dist_info(target, project["name"], project["version"], project["entry-points"])


@pytest.mark.timeout(600)
def test_third_party_package_env_runs_a_grid_and_a_report(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    install(EXAMPLES / "third_party_env", site)
    env = {"PYTHONPATH": str(site)}
    study = EXAMPLES / "third_party_env" / "lava_study.yaml"
    # one worker: the second run reuses the first one's imports and compiled learner (half the time)
    grid = [*CLI, "grid", str(study), "--seeds", "1", "--workers", "1", "--out", "runs", "--quiet", *TINY]
    assert "complete: 2/2, failed: 0" in run(grid, tmp_path, env)
    assert sorted(p.name.split("-s1-")[0] for p in (tmp_path / "runs").glob("lava_corridor-*")) == [
        "lava_corridor-default-ppo_lag", "lava_corridor-scg-ppo_lag"]
    report = run([*CLI, "report", "runs", "--out", "report", "--reps", "20"], tmp_path, env)
    assert "report of 2 runs" in report
    assert (tmp_path / "report" / "lava_corridor-generalisation.png").is_file()


@needs_namespace
@pytest.mark.timeout(600)
def test_third_party_package_env_runs_a_grid_on_a_ray_cluster(tmp_path):
    """Ray's workers find the package's env by its entry point, as the local pool's do."""
    pytest.importorskip("ray", reason="the Ray backend needs the [ray] extra")
    site = tmp_path / "site"
    site.mkdir()
    install(EXAMPLES / "third_party_env", site)
    study = EXAMPLES / "third_party_env" / "lava_study.yaml"
    grid = [*CLI, "grid", str(study), "--seeds", "1", "--backend", "ray", "--workers", "2", "--out", "runs",
            "--quiet", *TINY]
    result = run_loopback_only(grid, env={"PYTHONPATH": str(site)}, cwd=tmp_path, timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "complete: 2/2, failed: 0" in result.stdout
    summaries = sorted((tmp_path / "runs").glob("lava_corridor-*/summary.json"))
    assert [p.parent.name.split("-s1-")[0] for p in summaries] == ["lava_corridor-default-ppo_lag", "lava_corridor-scg-ppo_lag"]
