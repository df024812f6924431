"""`safe-curricula diagnose`: a run whose particles stalled outside the target is reported as stopped
short, one whose particles reached it is not; bad input is a one-line error with exit status 2."""

from dataclasses import replace
from pathlib import Path

import numpy as np
from analysis_support import EVAL_ITERATIONS, write_run

from safe_curricula.analysis.diagnose import StopShort, diagnose
from safe_curricula.analysis.load import load_run
from safe_curricula.cli import main

#: the maze's target box is x in [-7, 7], y in [5, 7], tolerance in [0.5, 1]
INSIDE = np.array([0.0, 6.0, 0.75])
FAR = np.array([0.0, -6.0, 3.0])
#: a GP fit that explains its data (signal variance over noise) and one that explains nothing
FIT, FLAT = np.array([2.0, 1.0, 0.01]), np.array([2.0, 1e-6, 1e-3])


def set_particles(run: Path, centres: list[np.ndarray], gp: np.ndarray = FIT) -> None:
    """The run's snapshots rewritten with 20 particles around each centre, one snapshot each."""
    rng = np.random.default_rng(0)
    for iteration, centre in zip(EVAL_ITERATIONS[1:], centres):
        particles = centre + rng.uniform(-0.05, 0.05, (20, 3))
        np.savez_compressed(run / "curriculum" / f"iteration-{iteration:04d}.npz", curriculum_particles=particles,
                            curriculum_gp_return_hyperparameters=gp, curriculum_gp_cost_hyperparameters=FIT)


def stalled_and_healthy(root: Path) -> tuple[Path, Path]:
    stalled, healthy = write_run(root, "scg", 1), write_run(root, "scg", 2)
    set_particles(stalled, [FAR, FAR], gp=FLAT)
    set_particles(healthy, [FAR, INSIDE])
    return stalled, healthy


def test_a_stalled_run_stopped_short_and_a_healthy_one_did_not(tmp_path):
    stalled, healthy = (diagnose(load_run(path)) for path in stalled_and_healthy(tmp_path))
    assert stalled.stop.stops == ("froze", "outside 20/20") and stalled.stop.in_target == 0.0
    assert healthy.stop.stops == () and healthy.stop.in_target == 1.0
    assert healthy.stop.w2 < stalled.stop.w2
    assert [fit.healthy for fit in stalled.gp] == [False, True] and all(fit.healthy for fit in healthy.gp)


def test_no_movable_particle_for_long_is_stopping_short():
    reading = StopShort(froze=False, unmovable=60, outside=(0, 0), particles=20, w2=0.1, in_target=1.0)
    assert reading.stops == ("unmovable 60",)
    assert replace(reading, unmovable=49, outside=(3, 0)).stops == ()  # arrived at the end


def test_a_curriculum_without_particles_has_nothing_to_stop(tmp_path):
    found = diagnose(load_run(write_run(tmp_path, "uniform", 1, particles=False)))
    assert found.stop is None and found.gp == ()
    assert found.cells(("stopped", "distance", "gp"))[3:] == ["-", "-", "-"]


def test_diagnose_command_names_the_run_that_stopped_short(tmp_path, capsys):
    stalled, healthy = stalled_and_healthy(tmp_path / "runs")
    assert main(["diagnose", str(tmp_path / "runs"), "--fields", "stopped"]) == 0
    out = capsys.readouterr().out
    assert f"| {stalled.name} | scg | 1 | yes: froze, outside 20/20 |" in out
    assert f"| {healthy.name} | scg | 2 | no |" in out
    assert out.rstrip().endswith(f"1 of 2 runs stopped short: {stalled.name}")


def test_diagnose_refuses_a_path_that_is_no_run_and_an_unknown_field(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["diagnose", str(tmp_path / "empty")]) == 2
    assert main(["diagnose", str(write_run(tmp_path, "scg", 1)), "--fields", "stopped,colour"]) == 2
    errors = capsys.readouterr().err.splitlines()
    assert errors == [f"safe-curricula: error: no run directories under '{tmp_path / 'empty'}' (a run directory "
                      "holds config.yaml and metrics.csv)",
                      "safe-curricula: error: unknown field 'colour' (diagnose reports: stopped, distance, gp, "
                      "stuck, time)"]
