"""``safe-curricula compact``: a legacy run becomes what the train loop writes now, once, and never under a live writer."""

import re
import shutil

import numpy as np
import pytest
from layout_support import to_gzipped_logs, to_legacy_layout, to_plain_logs

from safe_curricula.cli import main
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.experiment import manifest, packed, snapshots
from safe_curricula.experiment.compact import REPACK_BACKUP, compact_runs
from safe_curricula.experiment.lock import RunLock
from safe_curricula.experiment.manifest import check_manifest, write_manifest

CHECKPOINT = "checkpoint/state.msgpack"


@pytest.fixture(scope="module")
def trained(train_tiny):
    """Two finished runs in today's layout (snapshots of iterations 1 and 2)."""
    return [train_tiny(seed) for seed in (1, 2)]


def legacy_study(runs, root):
    """Copies of ``runs`` under ``root`` in the legacy layout (their checkpoints included)."""
    copies = [shutil.copytree(run, root / run.name) for run in runs]
    for copy in copies:
        to_legacy_layout(copy)
    return copies


def contents(run_dir):
    return {str(path.relative_to(run_dir)): path.read_bytes() for path in sorted(run_dir.rglob("*")) if path.is_file()}


def test_compact_gives_the_files_the_train_loop_writes_now_and_a_second_pass_changes_nothing(tmp_path, trained, capsys):
    study = tmp_path / "study"
    copies = legacy_study(trained, study)
    checkpoints = [contents(copy).pop(CHECKPOINT) for copy in copies]
    assert len(contents(copies[0])) == 9  # 6 files, 2 snapshots, the checkpoint
    assert main(["compact", str(study)]) == 0
    out = capsys.readouterr().out  # per run: 2 snapshots and 4 plain logs become the packed file, the archive, a manifest
    assert re.fullmatch(rf"{study}: 18 files, [\d.]+ MB -> 12 files, [\d.]+ MB; 4 snapshots moved into "
                        r"curriculum.snapshots, 8 logs moved into logs.zip, 2 runs' snapshots packed into "
                        r"curriculum.npz, 0 repacked\n", out), out
    for copy, run, checkpoint in zip(copies, trained, checkpoints):
        now, then = contents(copy), contents(run)
        assert now.pop(CHECKPOINT) == checkpoint  # the legacy checkpoint is kept: a resume counts records by iteration
        then.pop(CHECKPOINT)
        assert now == then
    compacted = [contents(copy) for copy in copies]
    assert main(["compact", str(study)]) == 0
    assert ("0 snapshots moved into curriculum.snapshots, 0 logs moved into logs.zip, 0 runs' snapshots packed"
            in capsys.readouterr().out)
    assert [contents(copy) for copy in copies] == compacted


def test_a_run_with_gzipped_logs_gets_the_archive_the_train_loop_writes_now(tmp_path, trained, capsys):
    run_dir = shutil.copytree(trained[0], tmp_path / "study" / trained[0].name)
    to_gzipped_logs(run_dir)
    write_manifest(run_dir)  # as a run finished before its logs were archived
    assert main(["compact", str(tmp_path / "study")]) == 0
    assert "4 logs moved into logs.zip, 0 runs' snapshots packed" in capsys.readouterr().out
    assert contents(run_dir) == contents(trained[0])


def test_a_run_another_process_holds_is_left_alone_and_the_exit_status_is_1(tmp_path, trained, capsys):
    busy, free = legacy_study(trained, tmp_path / "study")
    before = contents(busy)
    with RunLock(busy):
        assert main(["compact", str(tmp_path / "study")]) == 1
        assert contents(busy) == {**before, "run.lock": (busy / "run.lock").read_bytes()}
    out, err = capsys.readouterr()
    assert re.fullmatch(rf"safe-curricula: warning: run '{busy.name}' left as it is: run '{busy}' is being written "
                        r"by pid \d+ on .*; wait for it to finish or stop it\n", err), err
    assert "2 snapshots moved" in out and not (free / snapshots.LEGACY_DIR).exists()


def test_a_damaged_snapshot_is_named_and_its_run_left_as_it_is(tmp_path, trained, capsys):
    damaged, free = legacy_study(trained, tmp_path / "study")
    (damaged / "curriculum" / "iteration-0002.npz").write_bytes(b"not a zip")
    before = contents(damaged)
    assert main(["compact", str(tmp_path / "study")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"safe-curricula: warning: run '{damaged.name}' left as it is: cannot read "
                          "curriculum/iteration-0002.npz (") and len(err.splitlines()) == 1
    assert contents(damaged) == before and not (free / snapshots.LEGACY_DIR).exists()


def test_a_run_that_differs_from_its_manifest_is_left_as_it_is_and_stays_damaged(tmp_path, trained, capsys):
    run_dir = shutil.copytree(trained[0], tmp_path / "study" / trained[0].name)
    to_plain_logs(run_dir)
    write_manifest(run_dir)  # as a run finished before its logs were archived
    plain = (run_dir / "metrics.csv").read_text()
    header, first, *rest = plain.splitlines(keepends=True)
    cells = first.split(",")
    cells[header.split(",").index("cv_regret")] = "0.0"  # an edit no iteration or summary check sees
    (run_dir / "metrics.csv").write_text("".join([header, ",".join(cells), *rest]))
    before = contents(run_dir)
    assert main(["compact", str(tmp_path / "study")]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"safe-curricula: warning: run '{run_dir.name}' left as it is: its files differ from its "
                          "manifest (metrics.csv differs from the manifest") and len(err.splitlines()) == 1
    assert contents(run_dir) == before and check_manifest(run_dir)


def test_every_runs_directory_is_reported_and_a_bad_one_is_one_line(tmp_path, trained, capsys):
    for name in ("a", "b"):
        legacy_study(trained[:1], tmp_path / name)
    assert main(["compact", str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert [line.split(":")[0] for line in capsys.readouterr().out.splitlines()] == [str(tmp_path / "a"), str(tmp_path / "b")]
    assert main(["compact", str(tmp_path / "missing")]) == 2
    assert capsys.readouterr().err == f"safe-curricula: error: runs directory '{tmp_path / 'missing'}' does not exist or is not a directory\n"
    (tmp_path / "empty").mkdir()
    assert main(["compact", str(tmp_path / "empty")]) == 2
    assert "no run directories under" in capsys.readouterr().err


def as_first_packing(run_dir, particles):
    """``run_dir``'s packed file as packing 1 wrote it (no ``packing`` entry, float32 particles), with
    ``particles`` (float32) in each snapshot, and a manifest that records it so."""
    path = run_dir / packed.FILENAME
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files if name != packed.PACKING_KEY}
    iterations = len(arrays[packed.ITERATIONS])
    arrays["curriculum_particles"] = np.concatenate([particles] * iterations)
    arrays["curriculum_particles.rows"] = np.full(iterations, len(particles), dtype=np.int32)
    np.savez_compressed(path, **arrays)
    write_manifest(run_dir)


def test_a_packed_file_of_the_first_packing_is_repacked_once_and_stays_whole(tmp_path, trained, capsys):
    run_dir = shutil.copytree(trained[0], tmp_path / "study" / trained[0].name)
    particles = np.random.default_rng(0).uniform(-4, 4, size=(2000, 3)).astype(np.float32)
    as_first_packing(run_dir, particles)
    before = (run_dir / packed.FILENAME).stat().st_size
    assert main(["compact", str(tmp_path / "study")]) == 0
    assert capsys.readouterr().out.endswith("0 runs' snapshots packed into curriculum.npz, 1 repacked\n")
    assert not check_manifest(run_dir) and (run_dir / packed.FILENAME).stat().st_size < 0.75 * before
    store = packed.PackedSnapshots(run_dir / packed.FILENAME)
    assert store.packing == packed.PACKING
    bounds = packed.task_bounds(curriculum_task("maze"))
    assert np.array_equal(store.arrays(store.iterations[0])["curriculum_particles"],
                          packed.half_within_bounds(particles, bounds))
    repacked = contents(run_dir)
    assert main(["compact", str(tmp_path / "study")]) == 0
    assert capsys.readouterr().out.endswith(", 0 repacked\n") and contents(run_dir) == repacked


def test_a_compaction_stopped_between_a_repack_and_the_manifest_is_undone_by_the_next(tmp_path, trained, capsys,
                                                                                      monkeypatch):
    run_dir = shutil.copytree(trained[0], tmp_path / "study" / trained[0].name)
    as_first_packing(run_dir, np.random.default_rng(1).uniform(-4, 4, size=(500, 3)).astype(np.float32))
    before = contents(run_dir)

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt  # as if the process ended after the repack

    monkeypatch.setattr(manifest, "update_manifest", stopped)
    with pytest.raises(KeyboardInterrupt):
        compact_runs(tmp_path / "study")
    assert check_manifest(run_dir) and (run_dir / REPACK_BACKUP).is_file()  # the new file, the old manifest
    monkeypatch.undo()
    assert main(["compact", str(tmp_path / "study")]) == 0
    assert capsys.readouterr().out.endswith(", 1 repacked\n")
    assert not check_manifest(run_dir) and not (run_dir / REPACK_BACKUP).exists()
    assert contents(run_dir) != before


def test_a_backup_left_after_the_manifest_took_the_repacked_file_is_removed(tmp_path, trained, capsys):
    run_dir = shutil.copytree(trained[0], tmp_path / "study" / trained[0].name)
    as_first_packing(run_dir, np.random.default_rng(2).uniform(-4, 4, size=(500, 3)).astype(np.float32))
    old = (run_dir / packed.FILENAME).read_bytes()
    assert main(["compact", str(tmp_path / "study")]) == 0
    repacked = contents(run_dir)
    (run_dir / REPACK_BACKUP).write_bytes(old)  # as if stopped after the manifest, before the backup went
    assert main(["compact", str(tmp_path / "study")]) == 0
    assert contents(run_dir) == repacked and not (run_dir / REPACK_BACKUP).exists()
