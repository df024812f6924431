"""Metrics recomputed from a hand-written run equal the hand-computed numbers."""

import json

import numpy as np
import pytest
from analysis_support import EXPECTED, STEPS, write_run

from safe_curricula.analysis.load import load_run
from safe_curricula.analysis.metrics import (
    cumulative_regret,
    curriculum_contexts,
    eval_regret,
    final_metrics,
    per_iteration_regret,
    reference_regret,
    run_curves,
    summary_mismatches,
)


@pytest.fixture
def run(tmp_path):
    return load_run(write_run(tmp_path))


def test_cv_regret_every_iteration_skips_iterations_without_episodes(run):
    regret = per_iteration_regret(run)
    assert list(regret.index) == [100, 200, 300, 400]
    np.testing.assert_allclose(regret.to_numpy(), [1.0, 1.0, 1.5, 3.5])


def test_reference_estimator_weights_each_saved_block_by_its_episodes(run):
    regret = reference_regret(run)
    assert list(regret.index) == [200, 400]
    np.testing.assert_allclose(regret.to_numpy(), [1.0, 1.0 + 6.5 / 4])


def test_eval_regret_leaves_out_the_untrained_policy(run):
    np.testing.assert_allclose(eval_regret(run).to_numpy(), [0.0, 0.25, 0.25])


def test_final_values_come_from_the_last_stochastic_evaluation(run):
    final = final_metrics(run)
    for key, value in EXPECTED.items():
        assert final[key] == pytest.approx(value), key
    assert final["deterministic_success"] == pytest.approx(0.75)
    assert summary_mismatches(run, final) == []


def test_curves_are_indexed_by_env_steps(run):
    curves = run_curves(run)
    assert list(curves["success"].index) == [0, 2 * STEPS, 4 * STEPS]
    np.testing.assert_allclose(curves["cost"].to_numpy(), [9.0, 0.25, 0.0])


def test_threshold_and_nan_in_cumulative_regret():
    np.testing.assert_allclose(cumulative_regret([0.5, np.nan, 2.0, 0.0], threshold=1.0), [0.0, 0.0, 1.0, 1.0])


def test_a_summary_that_disagrees_with_its_logs_is_named(tmp_path):
    path = write_run(tmp_path)
    summary = json.loads((path / "summary.json").read_text())
    (path / "summary.json").write_text(json.dumps({**summary, "cv_regret": 99.0}))
    run = load_run(path)
    [problem] = summary_mismatches(run, final_metrics(run))
    assert path.name in problem and "cv_regret" in problem and "99" in problem


def test_progression_prefers_particles_and_falls_back_to_training_contexts(tmp_path):
    with_particles = load_run(write_run(tmp_path / "a"))
    source, snapshots = curriculum_contexts(with_particles, [2, 4])
    assert source == "particles" and [s.env_steps for s in snapshots] == [200, 400]
    assert snapshots[0].contexts.shape == (20, 3)
    source, snapshots = curriculum_contexts(load_run(write_run(tmp_path / "b", particles=False)), [4])
    assert source == "training contexts" and snapshots[0].contexts.shape == (30, 3)
