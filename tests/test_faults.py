"""Faults in a run: a full disk at a checkpoint or at a CSV write, a read-only run directory, a NaN.

Each is one line naming what failed, with exit status 2; no partial checkpoint and no summary is
left, and the run resumed once the cause is gone equals the uninterrupted run. The disk faults are
real (a small tmpfs filled up or remounted read-only); only the moment they strike is chosen by
wrapping a function of the run, as is the NaN.
"""

import os
import re

import jax.numpy as jnp
import numpy as np
import pytest
from fault_support import SMALL_RUN, disk, leftovers, reference  # noqa: F401 - fixtures
from test_resume import assert_same_run

from safe_curricula.cli import main
from safe_curricula.curricula.gp import ExactGP
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment import snapshots
from safe_curricula.experiment.io import CsvLog
from safe_curricula.experiment.train import Trainer
from safe_curricula.learners.base import ActorCriticLearner

PAGE = os.sysconf("SC_PAGE_SIZE")
RESUME_HINT = "; once fixed, add --resume to the same command"


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def assert_stopped_cleanly(run_dir, checkpoint_iteration):
    """No torn checkpoint, no summary, no lock; the checkpoint on disk is the last good one (checksum verified)."""
    assert leftovers(run_dir) == []
    assert not (run_dir / "summary.json").exists() and not (run_dir / "run.lock").exists()
    assert ckpt.load_checkpoint(run_dir / "checkpoint")["loop"]["iteration"] == checkpoint_iteration


def resume_equals_reference(out, reference):
    assert main([*SMALL_RUN, "--out", str(out), "--resume"]) == 0
    assert_same_run(out / reference.name, reference)


def test_a_full_disk_at_a_checkpoint(disk, reference, monkeypatch, capsys):
    save = ckpt.save_checkpoint
    calls = []

    def fill_before_the_second(directory, payload):
        calls.append(directory)
        if len(calls) == 2:
            disk.fill()
        save(directory, payload)

    monkeypatch.setattr(ckpt, "save_checkpoint", fill_before_the_second)
    assert main([*SMALL_RUN, "--out", str(disk.path)]) == 2
    run_dir = disk.path / reference.name
    assert error_line(capsys) == (f"safe-curricula: error: cannot write '{run_dir}/checkpoint/state.msgpack': "
                                  f"No space left on device{RESUME_HINT}")
    assert_stopped_cleanly(run_dir, checkpoint_iteration=2)
    monkeypatch.undo()
    disk.free()
    resume_equals_reference(disk.path, reference)


def test_a_full_disk_at_a_csv_write(disk, reference, monkeypatch, capsys):
    save, append = Trainer._save_checkpoint, CsvLog._append
    checkpointed = []

    def save_and_note(self):
        save(self)
        checkpointed.append(self.loop.iteration)

    def fill_before_a_new_page(self, line):
        # tmpfs allocates whole pages: only a row reaching into a new page can fail, so the disk fills just
        # before the first such row after the first checkpoint
        if checkpointed and not disk.filler.exists() and self.path.stat().st_size % PAGE + len(line.encode()) > PAGE:
            disk.fill()
        append(self, line)

    monkeypatch.setattr(Trainer, "_save_checkpoint", save_and_note)
    monkeypatch.setattr(CsvLog, "_append", fill_before_a_new_page)
    assert main([*SMALL_RUN, "--out", str(disk.path)]) == 2
    run_dir = disk.path / reference.name
    message = error_line(capsys)
    assert re.fullmatch(rf"safe-curricula: error: cannot write '{run_dir}/\w+\.csv': No space left on device"
                        f"{re.escape(RESUME_HINT)}", message), message
    assert_stopped_cleanly(run_dir, checkpoint_iteration=2)
    monkeypatch.undo()
    disk.free()
    resume_equals_reference(disk.path, reference)


def test_a_full_disk_at_a_snapshot_tears_it_and_resume_cuts_the_torn_tail(disk, reference, monkeypatch, capsys):
    append = snapshots.append

    def fill_before_the_second(path, iteration, payload):
        if snapshots.count(path):
            disk.fill()
        return append(path, iteration, payload)

    monkeypatch.setattr(snapshots, "append", fill_before_the_second)
    assert main([*SMALL_RUN, "--out", str(disk.path)]) == 2
    run_dir = disk.path / reference.name
    file = run_dir / snapshots.FILENAME
    assert error_line(capsys) == (f"safe-curricula: error: cannot write '{file}': No space left on device{RESUME_HINT}")
    assert_stopped_cleanly(run_dir, checkpoint_iteration=2)
    [record] = snapshots.scan(file)
    assert file.stat().st_size > record.end  # the second record reached into a page the disk did not have
    monkeypatch.undo()
    disk.free()
    resume_equals_reference(disk.path, reference)


def test_a_read_only_run_directory(disk, reference, monkeypatch, capsys):
    save = Trainer._save_checkpoint

    def save_then_interrupt(self):
        save(self)
        raise KeyboardInterrupt

    monkeypatch.setattr(Trainer, "_save_checkpoint", save_then_interrupt)
    assert main([*SMALL_RUN, "--out", str(disk.path)]) == 130
    monkeypatch.undo()
    capsys.readouterr()
    run_dir = disk.path / reference.name
    files = {path: path.read_bytes() for path in run_dir.rglob("*") if path.is_file()}
    disk.read_only()
    try:
        assert main([*SMALL_RUN, "--out", str(disk.path), "--resume"]) == 2
        assert error_line(capsys) == (f"safe-curricula: error: cannot write '{run_dir}/run.lock': "
                                      f"Read-only file system{RESUME_HINT}")
    finally:
        disk.read_only(False)
    assert {path: path.read_bytes() for path in run_dir.rglob("*") if path.is_file()} == files
    resume_equals_reference(disk.path, reference)


def poison_loss(state, metrics):
    return state, {**metrics, "actor_loss": float("nan")}


def poison_parameter(state, metrics):
    return state.replace(params=state.params.at[3].set(jnp.nan)), metrics


def poison_multiplier(state, metrics):
    return state.replace(multiplier=jnp.full_like(state.multiplier, jnp.inf)), metrics


@pytest.mark.parametrize("poison, quantity", [
    (poison_loss, "learner actor_loss is nan"),
    (poison_parameter, "learner state .params is nan"),
    (poison_multiplier, "learner state .multiplier is inf"),
])
def test_a_nan_in_the_learner_stops_the_run_at_once(poison, quantity, tmp_path, reference, monkeypatch, capsys):
    update = ActorCriticLearner.update
    epochs = []

    def poisoned_fifth_update(self, state, rollout, costs):
        epochs.append(1)
        state, metrics = update(self, state, rollout, costs)
        return poison(state, metrics) if len(epochs) == 5 else (state, metrics)

    monkeypatch.setattr(ActorCriticLearner, "update", poisoned_fifth_update)
    assert main([*SMALL_RUN, "--out", str(tmp_path)]) == 2
    run_dir = tmp_path / reference.name
    # epoch 5 is the first of iteration 3 (two epochs per iteration); the checkpoint is iteration 2's
    assert error_line(capsys) == (f"safe-curricula: error: run '{reference.name}': {quantity} at iteration 3, epoch 5; "
                                  f"stopped, its checkpoint of iteration 2 is kept")
    assert len(epochs) == 5, "the run went on after the NaN"
    assert_stopped_cleanly(run_dir, checkpoint_iteration=2)
    monkeypatch.undo()
    resume_equals_reference(tmp_path, reference)


def test_a_nan_in_the_curriculum_gp_stops_the_run(tmp_path, monkeypatch, capsys):
    fit = ExactGP.fit

    def degenerate_fit(self, inputs, targets, **options):  # options: fit_targets (scg revision 3)
        fit(self, inputs, targets, **options)
        self.raw = np.full_like(self.raw, np.nan)

    monkeypatch.setattr(ExactGP, "fit", degenerate_fit)
    argv = [*SMALL_RUN, "--curriculum", "scg", "curriculum.num_particles=10", "curriculum.episodes_per_update=5"]
    assert main([*argv, "--out", str(tmp_path)]) == 2
    message = error_line(capsys)
    assert re.fullmatch(r"safe-curricula: error: run '.*': curriculum gp_\w+_hyperparameters is nan at iteration \d+, "
                        r"epoch \d+; stopped, (its checkpoint of iteration \d+ is kept|before its first checkpoint)",
                        message), message
    [run_dir] = tmp_path.iterdir()
    assert not (run_dir / "summary.json").exists() and leftovers(run_dir) == []


def test_an_output_path_that_is_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "taken").write_text("")
    assert main([*SMALL_RUN, "--out", str(tmp_path / "taken")]) == 2
    assert re.fullmatch(rf"safe-curricula: error: cannot write '{tmp_path}/taken/maze-\S+': Not a directory"
                        f"{re.escape(RESUME_HINT)}", error_line(capsys))


def test_an_os_error_nobody_expected_is_still_one_line(monkeypatch, capsys):
    def broken(args):
        raise OSError(5, "Input/output error", "/some/file")

    monkeypatch.setattr("safe_curricula.cli._list", broken)
    assert main(["list"]) == 2
    assert error_line(capsys) == "safe-curricula: error: '/some/file': Input/output error"
