"""`--tensorboard` writes event files whose scalars match the CSV logs (the `tensorboard` extra)."""

import struct

import pytest
from tensorboardX.proto import event_pb2

from safe_curricula.analysis.load import read_table
from safe_curricula.cli import main

TINY = ["train", "--env", "maze", "--curriculum", "default", "--seed", "1", "--total-steps", "1600", "--num-envs", "4",
        "steps_per_iteration=800", "eval_every=1", "learner.steps_per_epoch=800", "learner.update_iters=1",
        "learner.hidden_sizes=[8]", "eval_deterministic=false", "--quiet", "--tensorboard"]


def read_scalars(path):
    """Scalars of a TensorBoard event file (TFRecord framing: length, crc, payload, crc)."""
    data, position, scalars = path.read_bytes(), 0, {}
    while position < len(data):
        (length,) = struct.unpack("<Q", data[position:position + 8])
        event = event_pb2.Event.FromString(data[position + 12:position + 12 + length])
        position += 16 + length
        for value in event.summary.value:
            scalars.setdefault(value.tag, []).append((event.step, value.simple_value))
    return scalars


def test_event_files_hold_the_logged_scalars(tmp_path, capsys):
    assert main([*TINY, "--out", str(tmp_path)]) == 0
    [run_dir] = tmp_path.iterdir()
    [events] = (run_dir / "tensorboard").iterdir()
    scalars = read_scalars(events)
    metrics = read_table(run_dir / "metrics.csv", ["env_steps", "cv_regret"])
    logged = [(int(s), pytest.approx(c, rel=1e-6)) for s, c in zip(metrics["env_steps"], metrics["cv_regret"])]
    assert scalars["train/cv_regret"] == logged
    assert {"eval_stochastic/success", "eval_stochastic/cost"} <= set(scalars)
