"""One tiny real training run: its TensorBoard events match the CSV logs, and the report's
recomputed metrics agree with the train loop's own summary (the analysis reads what train writes)."""

import json
import struct

import pytest
from tensorboardX.proto import event_pb2

from safe_curricula.analysis.load import load_run, read_table
from safe_curricula.analysis.metrics import final_metrics, summary_mismatches
from safe_curricula.analysis.report import build_report


@pytest.fixture(scope="module")
def run_dir(train_tiny):
    return train_tiny(1, "--tensorboard")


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


def test_event_files_hold_the_logged_scalars(run_dir):
    [events] = (run_dir / "tensorboard").iterdir()
    scalars = read_scalars(events)
    metrics = read_table(run_dir / "metrics.csv", ["env_steps", "cv_regret"])
    logged = [(int(s), pytest.approx(c, rel=1e-6)) for s, c in zip(metrics["env_steps"], metrics["cv_regret"])]
    assert scalars["train/cv_regret"] == logged
    assert {"eval_stochastic/success", "eval_stochastic/cost"} <= set(scalars)


def test_recomputed_metrics_agree_with_the_train_loop(run_dir, tmp_path):
    run = load_run(run_dir)
    final = final_metrics(run)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert final["cv_regret_reference"] == pytest.approx(summary["cv_regret_reference"])
    assert summary_mismatches(run, final) == []
    report = build_report(run_dir.parent, tmp_path, reps=20)
    assert report.warnings == [] and report.num_runs == 1
