"""A run interrupted and resumed equals the uninterrupted run, metric for metric."""

import csv
import json

import numpy as np
import pytest

from safe_curricula.errors import CheckpointError, UserError
from safe_curricula.experiment.config import resolve_config
from safe_curricula.experiment.train import Trainer, train

NONDETERMINISTIC = {"wall_time", "steps_per_s"}


def small_config(curriculum="uniform"):
    return resolve_config({}, {
        "curriculum": curriculum, "seed": 3, "num_envs": 4, "total_steps": 3200,
        "steps_per_iteration": 800, "eval_every": 2,
        "learner_params": {"steps_per_epoch": 800, "update_iters": 3},
    })


def read_rows(path):
    rows = list(csv.DictReader(path.open()))
    return [{k: v for k, v in row.items() if k not in NONDETERMINISTIC} for row in rows]


def comparable_summary(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "steps_per_s", "time_breakdown_s")}


def test_interrupted_and_resumed_run_equals_the_uninterrupted_run(tmp_path):
    cfg = small_config()
    full_dir, _ = train(cfg, tmp_path / "full", progress=False)

    parted = tmp_path / "parted"
    run_dir = parted / cfg.run_name()
    run_dir.mkdir(parents=True)
    trainer = Trainer(cfg, run_dir, progress=False)
    # stop after iteration 3: the checkpoint is from iteration 2, so iteration 3's rows must be dropped
    assert trainer.run(stop_after_iteration=3) is None
    assert len(read_rows(run_dir / "metrics.csv")) == 3
    (run_dir / "config.yaml").write_text((full_dir / "config.yaml").read_text())
    resumed_dir, _ = train(cfg, parted, resume=True, progress=False)

    for name in ("metrics.csv", "eval.csv", "eval_contexts.csv", "sweep.csv"):
        assert read_rows(resumed_dir / name) == read_rows(full_dir / name), name
    assert comparable_summary(resumed_dir) == comparable_summary(full_dir)
    for snapshot in sorted((full_dir / "curriculum").glob("*.npz")):
        a, b = np.load(snapshot), np.load(resumed_dir / "curriculum" / snapshot.name)
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key])


def test_finished_work_is_never_overwritten(tmp_path):
    cfg = small_config("default")
    run_dir, summary = train(cfg, tmp_path, progress=False)
    with pytest.raises(UserError, match="already complete"):
        train(cfg, tmp_path, progress=False)
    again_dir, again = train(cfg, tmp_path, resume=True, progress=False)
    assert again == summary and again_dir == run_dir


def test_corrupt_checkpoint_is_refused_with_a_clear_error(tmp_path):
    cfg = small_config("default")
    run_dir = tmp_path / cfg.run_name()
    run_dir.mkdir()
    Trainer(cfg, run_dir, progress=False).run(stop_after_iteration=2)
    (run_dir / "config.yaml").write_text("")  # overwritten below by a valid one
    from safe_curricula.experiment.config import write_config

    write_config(cfg, run_dir / "config.yaml")
    state = run_dir / "checkpoint" / "state.msgpack"
    data = bytearray(state.read_bytes())
    data[-10] ^= 0xFF
    state.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="corrupt"):
        train(cfg, tmp_path, resume=True, progress=False)
    with pytest.raises(UserError, match="--resume"):
        train(cfg, tmp_path, progress=False)
