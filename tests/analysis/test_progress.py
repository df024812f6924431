"""The particle freeze test, on synthetic records and on a committed Safety-Maze run."""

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


def test_a_committed_scg_run_of_today_did_not_freeze_and_ends_in_the_target_box():
    """maze_main's SCG seed 1 (made as scg_guarded_mean). The committed runs that froze (learner
    revision 0, scg@0) left the tree with the SCG-freeze finding (commit 8a650f21); the harness test
    ``test_the_freeze_of_scg_exact_is_for_good_and_the_default_reaches_the_target`` freezes one."""
    run = next(RUNS.glob("maze-scg_guarded_mean-ppo_lag-s1-*"))
    moving = run_progress(run, curriculum_task("maze").target)
    assert not moving.froze() and moving.in_target[-1] == 1.0
    assert moving.w2[-1] < 0.05 * moving.w2[0]
