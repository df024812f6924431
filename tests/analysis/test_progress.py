"""The particle freeze test, on synthetic records and on two committed Safety-Maze runs."""

from pathlib import Path

import numpy as np

from safe_curricula.analysis.progress import froze, run_progress, squared_w2
from safe_curricula.envs.registry import curriculum_task

RUNS = Path(__file__).resolve().parents[2] / "docs" / "results" / "maze" / "runs"


def test_squared_w2_of_a_shifted_cloud_is_the_squared_shift():
    cloud = np.random.default_rng(0).normal(size=(50, 3))
    assert squared_w2(cloud, cloud) == 0.0
    assert squared_w2(cloud, cloud + np.array([3.0, 0.0, 4.0])) <= 25.0 + 1e-9


def test_a_stall_anywhere_outside_the_target_is_a_freeze():
    falling = np.linspace(100.0, 1.0, 50)
    assert not froze(falling, np.zeros(50), window=20)
    stalled = np.concatenate([np.linspace(100, 60, 10), np.full(30, 60.0), np.linspace(60, 1, 10)])
    assert froze(stalled, np.zeros(50), window=20)  # stuck for 30 records, then escaped: still froze
    assert not froze(stalled, np.ones(50), window=20)  # parked in the target box is not a freeze
    assert not froze(stalled, np.zeros(50), window=60)  # shorter than the window


def test_committed_runs_scg_seed_3_froze_and_seed_1_did_not():
    target = curriculum_task("maze").target
    study = [run for run in RUNS.glob("maze-scg-ppo_lag-s*") if "learner_revision" not in (run / "config.yaml").read_text()]
    frozen, moving = (run_progress(next(r for r in study if f"-s{s}-" in r.name), target) for s in (3, 1))
    assert frozen.froze() and frozen.in_target[-1] == 0.0
    assert not moving.froze() and moving.in_target[-1] == 1.0
