"""A run interrupted and resumed equals the uninterrupted run, metric for metric and snapshot file byte for byte."""

import csv
import io
import json
import shutil

import pytest
from layout_support import to_legacy_layout

from safe_curricula.cli import main
from safe_curricula.errors import CheckpointError, RunWarning, SnapshotError, UserError
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment import install, packed, snapshots
from safe_curricula.experiment import train as train_module
from safe_curricula.experiment.config import resolve_config, write_config
from safe_curricula.experiment.io import read_log
from safe_curricula.experiment.train import Trainer, train

NONDETERMINISTIC = {"wall_time", "steps_per_s"}
LOGS = ("metrics.csv", "eval.csv", "eval_contexts.csv", "sweep.csv")
#: what a finished run keeps (beside its git-ignored checkpoint/)
FINISHED_FILES = ["config.yaml", "curriculum.npz", "logs.zip", "manifest.json", "summary.json"]


def small_config(curriculum="uniform"):
    return resolve_config({}, {
        "curriculum": curriculum, "seed": 3, "num_envs": 4, "total_steps": 3200,
        "steps_per_iteration": 800, "eval_every": 2,
        "learner_params": {"steps_per_epoch": 800, "update_iters": 3},
    })


def read_rows(path):
    """A CSV log's rows without wall-clock columns, wherever the log is kept (a finished run's logs.zip)."""
    rows = list(csv.DictReader(io.StringIO(read_log(path).decode())))
    return [{k: v for k, v in row.items() if k not in NONDETERMINISTIC} for row in rows]


def comparable_summary(run_dir):
    summary = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "steps_per_s", "time_breakdown_s")}


def assert_same_run(run_dir, reference):
    """Logs and summary equal apart from wall-clock timings; snapshots and the timing-free logs byte for byte."""
    for name in LOGS:
        assert read_rows(run_dir / name) == read_rows(reference / name), name
    assert comparable_summary(run_dir) == comparable_summary(reference)
    assert (run_dir / packed.FILENAME).read_bytes() == (reference / packed.FILENAME).read_bytes()
    assert read_log(run_dir / "eval_contexts.csv") == read_log(reference / "eval_contexts.csv")
    assert sorted(path.name for path in run_dir.iterdir()) == sorted(path.name for path in reference.iterdir())


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    run_dir, _ = train(small_config(), tmp_path_factory.mktemp("full"), progress=False)
    return run_dir


def interrupted_run(out):
    """The run stopped after iteration 3: its checkpoint (and last snapshot) is from iteration 2."""
    cfg = small_config()
    run_dir = out / cfg.run_name()
    run_dir.mkdir(parents=True)
    assert Trainer(cfg, run_dir, progress=False).run(stop_after_iteration=3) is None
    write_config(cfg, run_dir / "config.yaml")
    assert len(read_rows(run_dir / "metrics.csv")) == 3 and snapshots.count(run_dir / snapshots.FILENAME) == 1
    return run_dir


def test_a_finished_run_keeps_five_files_and_its_checkpoint(full_run):
    assert sorted(path.name for path in full_run.iterdir()) == sorted([*FINISHED_FILES, "checkpoint"])
    assert list(snapshots.run_snapshots(full_run)) == [2, 4]


def test_interrupted_and_resumed_run_equals_the_uninterrupted_run(tmp_path, full_run):
    interrupted_run(tmp_path)
    resumed_dir, _ = train(small_config(), tmp_path, resume=True, progress=False)
    assert_same_run(resumed_dir, full_run)


def test_a_run_records_the_install_it_trained_on(full_run):
    recorded = json.loads((full_run / "summary.json").read_text())["installs"]
    assert recorded == [install.current_install()]
    assert recorded[0]["packages"]["jax"] and recorded[0]["packages"]["numpy"]


def test_a_run_resumed_on_another_install_says_so_and_records_both(tmp_path, monkeypatch):
    interrupted_run(tmp_path)
    before = install.current_install()
    after = {**before, "packages": {**before["packages"], "jax": "0.0.1"}}
    monkeypatch.setattr(train_module, "current_install", lambda: after)
    with pytest.warns(RunWarning, match=rf"started on another install \(jax {before['packages']['jax']} -> 0.0.1\)"):
        run_dir, summary = train(small_config(), tmp_path, resume=True, progress=False)
    assert summary["installs"] == [before, after]


def test_a_run_resumed_from_a_checkpoint_older_than_the_installs_records_the_first_part_as_unknown(tmp_path):
    run_dir = interrupted_run(tmp_path)
    payload = ckpt.load_checkpoint(run_dir / "checkpoint")
    del payload["loop"]["installs"]
    ckpt.save_checkpoint(run_dir / "checkpoint", payload)
    _, summary = train(small_config(), tmp_path, resume=True, progress=False)
    assert summary["installs"] == [None, install.current_install()]


def test_a_finished_run_without_its_summary_is_refused_not_continued_into_new_logs(tmp_path, full_run):
    run_dir = shutil.copytree(full_run, tmp_path / full_run.name)
    (run_dir / "summary.json").unlink()
    with pytest.raises(CheckpointError, match=r"it finished \(logs.zip\) but its summary.json is missing; "
                                              "restore it, or delete the directory to retrain"):
        train(small_config(), tmp_path, resume=True, progress=False)
    assert (run_dir / "logs.zip").exists() and not (run_dir / "metrics.csv").exists()


def test_resume_cuts_snapshots_after_the_checkpoint_and_a_torn_tail(tmp_path, full_run):
    file = interrupted_run(tmp_path) / snapshots.FILENAME
    snapshots.append(file, 4, b"written after the checkpoint, before a crash")
    with file.open("ab") as handle:
        handle.write(snapshots.MAGIC[:5])  # and the next append torn
    resumed_dir, _ = train(small_config(), tmp_path, resume=True, progress=False)
    assert_same_run(resumed_dir, full_run)


@pytest.mark.parametrize("compact_first", [False, True], ids=["migrated-on-resume", "compacted-then-resumed"])
def test_a_run_checkpointed_in_the_legacy_layout_resumes_bit_exactly(tmp_path, full_run, capsys, compact_first):
    run_dir = interrupted_run(tmp_path)
    to_legacy_layout(run_dir)
    legacy = run_dir / snapshots.LEGACY_DIR
    shutil.copy(legacy / "iteration-0002.npz", legacy / "iteration-0004.npz")  # saved, then a crash before its checkpoint
    if compact_first:  # an unfinished run that nobody writes is compacted; its checkpoint still counts no records
        assert main(["compact", str(tmp_path)]) == 0
        assert "2 snapshots moved" in capsys.readouterr().out and not legacy.exists()
    resumed_dir, _ = train(small_config(), tmp_path, resume=True, progress=False)
    assert_same_run(resumed_dir, full_run)


def test_a_snapshot_file_shorter_than_its_checkpoint_is_refused(tmp_path):
    run_dir = interrupted_run(tmp_path)
    (run_dir / snapshots.FILENAME).unlink()
    with pytest.raises(SnapshotError, match="holds 0 snapshots, fewer than the 1 its checkpoint counts"):
        train(small_config(), tmp_path, resume=True, progress=False)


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
    write_config(cfg, run_dir / "config.yaml")
    state = run_dir / "checkpoint" / "state.msgpack"
    data = bytearray(state.read_bytes())
    data[-10] ^= 0xFF
    state.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="corrupt"):
        train(cfg, tmp_path, resume=True, progress=False)
    with pytest.raises(UserError, match="--resume"):
        train(cfg, tmp_path, progress=False)
