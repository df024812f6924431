"""The snapshot record file: round trips, torn tails, damage, both layouts, the legacy migration; the finished logs' archive."""

import gzip
import zipfile

import numpy as np
import pytest

from safe_curricula.errors import SnapshotError
from safe_curricula.experiment import packed, snapshots
from safe_curricula.experiment.grid import last_env_steps
from safe_curricula.experiment.io import (
    LOG_BUNDLE,
    bundle_logs,
    finished_logs,
    log_exists,
    log_path,
    logged_rows,
    read_log,
    read_log_text,
)


def payload(iteration: int) -> bytes:
    rng = np.random.default_rng(iteration)
    return snapshots.encode({"trace_context": rng.normal(size=(iteration, 3)), "trace_success": rng.random(iteration) > 0.5,
                             "trace_length": np.arange(iteration)})


def write(path, iterations):
    for iteration in iterations:
        snapshots.append(path, iteration, payload(iteration))
    return path


@pytest.fixture
def file(tmp_path):
    return write(tmp_path / snapshots.FILENAME, [5, 10, 15])


def test_records_round_trip_byte_for_byte(file):
    assert snapshots.read_records(file) == {i: payload(i) for i in (5, 10, 15)}
    assert snapshots.count(file) == 3
    assert snapshots.decode(payload(10), "x")["trace_length"].tolist() == list(range(10))
    snapshots.truncate(file, 1)
    assert list(snapshots.read_records(file)) == [5] and file.stat().st_size == len(payload(5)) + 24
    snapshots.truncate(file, 0)
    assert file.read_bytes() == b""


def test_equal_arrays_give_equal_bytes():
    assert payload(7) == payload(7)


@pytest.mark.parametrize("tear", [
    lambda record: record[:10],                                   # half a header
    lambda record: record[:-1],                                   # the payload cut short
    lambda record: record[:24] + bytes(len(record) - 24),         # full length, zeros instead of the payload
])
def test_a_torn_last_record_is_ignored_and_cut_off_by_the_next_append(tmp_path, file, tear):
    intact = file.read_bytes()
    record = write(tmp_path / "other", [20]).read_bytes()
    file.write_bytes(intact + tear(record))
    assert list(snapshots.read_records(file)) == [5, 10, 15] and snapshots.count(file) == 3
    snapshots.append(file, 20, payload(20))
    assert file.read_bytes() == intact + record


@pytest.mark.parametrize("where", ["payload", "magic"])
def test_damage_in_the_middle_is_a_one_line_error_naming_the_file(file, where):
    data = bytearray(file.read_bytes())
    data[24 + len(payload(5)) + (30 if where == "payload" else 0)] ^= 0xFF  # inside record 2
    file.write_bytes(bytes(data))
    for read in (snapshots.scan, snapshots.read_records, snapshots.count):
        with pytest.raises(SnapshotError, match=f"^'{file}' is corrupt: its record 2 .* is damaged, but a good record follows"):
            read(file)
    with pytest.raises(SnapshotError, match="is corrupt"):
        snapshots.append(file, 20, payload(20))


def test_iterations_must_increase(file):
    with pytest.raises(SnapshotError, match="cannot append the snapshot of iteration 15 .* ends at iteration 15"):
        snapshots.append(file, 15, payload(15))


def test_truncating_to_more_records_than_the_file_holds_is_refused(file):
    with pytest.raises(SnapshotError, match=f"'{file}' holds 3 snapshots, fewer than the 4 its checkpoint counts"):
        snapshots.truncate(file, 4)


def test_a_missing_file_holds_no_snapshots(tmp_path):
    assert snapshots.run_snapshots(tmp_path) == {} and snapshots.count(tmp_path / snapshots.FILENAME) == 0
    snapshots.truncate(tmp_path / snapshots.FILENAME, 0)
    assert not (tmp_path / snapshots.FILENAME).exists()


def legacy_run(run_dir, iterations):
    folder = run_dir / snapshots.LEGACY_DIR
    folder.mkdir(parents=True)
    for iteration in iterations:
        (folder / f"iteration-{iteration:04d}.npz").write_bytes(payload(iteration))
    return run_dir


def test_both_layouts_read_alike(tmp_path):
    legacy = legacy_run(tmp_path / "legacy", [5, 10])
    compact = tmp_path / "compact"
    compact.mkdir()
    write(compact / snapshots.FILENAME, [5, 10])
    for run_dir in (legacy, compact):
        found = snapshots.run_snapshots(run_dir)
        assert list(found) == [5, 10] and found[10].read_bytes() == payload(10)
        np.testing.assert_array_equal(found[5].arrays()["trace_context"], snapshots.decode(payload(5), "")["trace_context"])
    assert snapshots.run_snapshots(legacy)[5].name == "curriculum/iteration-0005.npz"
    assert snapshots.run_snapshots(compact)[5].name == "curriculum.snapshots (iteration 5)"


def test_migration_moves_every_file_byte_for_byte_and_only_once(tmp_path):
    run_dir = legacy_run(tmp_path, [5, 10, 15])
    (run_dir / snapshots.LEGACY_DIR / ".iteration-0020.npz.x1.tmp").write_bytes(b"half")  # an interrupted save
    assert snapshots.migrate(run_dir) == 3
    assert not (run_dir / snapshots.LEGACY_DIR).exists()
    assert (run_dir / snapshots.FILENAME).read_bytes() == write(tmp_path / "direct", [5, 10, 15]).read_bytes()
    assert snapshots.migrate(run_dir) == 0


def test_a_migration_stopped_before_it_deleted_a_file_finishes_without_duplicates(tmp_path):
    run_dir = legacy_run(tmp_path, [5, 10, 15])
    write(run_dir / snapshots.FILENAME, [5])  # moved, but its file not yet deleted
    assert list(snapshots.run_snapshots(run_dir)) == [5, 10, 15]
    assert snapshots.migrate(run_dir) == 3
    assert list(snapshots.read_records(run_dir / snapshots.FILENAME)) == [5, 10, 15]


def test_a_migration_keeps_both_when_a_record_and_its_file_differ(tmp_path):
    run_dir = legacy_run(tmp_path, [5, 10])
    snapshots.append(run_dir / snapshots.FILENAME, 5, payload(6))
    with pytest.raises(SnapshotError, match="iteration-0005.npz' and its record in .* hold different arrays; both are kept"):
        snapshots.migrate(run_dir)
    assert sorted(p.name for p in (run_dir / snapshots.LEGACY_DIR).iterdir()) == ["iteration-0005.npz", "iteration-0010.npz"]


def test_a_damaged_legacy_file_stops_the_migration_before_it_writes(tmp_path):
    run_dir = legacy_run(tmp_path, [5, 10])
    (run_dir / snapshots.LEGACY_DIR / "iteration-0010.npz").write_bytes(b"not a zip")
    with pytest.raises(SnapshotError, match=r"^cannot read curriculum/iteration-0010.npz \("):
        snapshots.migrate(run_dir)
    assert not (run_dir / snapshots.FILENAME).exists()


def test_the_logs_archive_is_deterministic_and_reads_as_the_plain_logs(tmp_path):
    text = b"iteration,mode\r\n0,stochastic\r\n"
    archives = []
    for name in ("a", "b"):
        path = tmp_path / name / "eval_contexts.csv"
        path.parent.mkdir()
        path.write_bytes(text)
        (path.parent / "eval.csv").write_bytes(b"iteration\r\n0\r\n")
        assert read_log(path) == text and log_path(path) == path
        assert bundle_logs(path.parent) == 2 and bundle_logs(path.parent) == 0  # the second has nothing to move
        archives.append(path.parent / LOG_BUNDLE)
        assert not path.exists() and log_path(path) == archives[-1] and read_log(path) == text
        assert log_exists(path) and not log_exists(path.parent / "sweep.csv")
        with pytest.raises(FileNotFoundError, match="sweep.csv is not in"):
            read_log(path.parent / "sweep.csv")
    assert archives[0].read_bytes() == archives[1].read_bytes()
    with zipfile.ZipFile(archives[0]) as archive:
        assert archive.namelist() == ["eval.csv", "eval_contexts.csv"]  # FINISHED_LOGS order


def test_a_plain_log_replaces_its_archived_copy_and_a_gzipped_one_moves_in(tmp_path):
    """``sweep`` writes a new sweep.csv beside the archive; runs of the former layout kept two logs gzipped."""
    (tmp_path / "sweep.csv").write_bytes(b"old\n")
    (tmp_path / "metrics.csv.gz").write_bytes(gzip.compress(b"iteration\n1\n", mtime=0))
    assert read_log(tmp_path / "metrics.csv") == b"iteration\n1\n"
    assert bundle_logs(tmp_path) == 2 and finished_logs(tmp_path) == [tmp_path / LOG_BUNDLE]
    (tmp_path / "sweep.csv").write_bytes(b"new\n")
    assert bundle_logs(tmp_path) == 1
    assert read_log(tmp_path / "sweep.csv") == b"new\n" and read_log(tmp_path / "metrics.csv") == b"iteration\n1\n"


def test_a_torn_archive_reads_as_no_rows_and_its_reader_names_it(tmp_path):
    (tmp_path / "metrics.csv").write_bytes(b"iteration,env_steps\r\n1,800\r\n")
    bundle_logs(tmp_path)
    archive = tmp_path / LOG_BUNDLE
    archive.write_bytes(archive.read_bytes()[:-30])
    assert logged_rows(tmp_path / "metrics.csv") == 0 and last_env_steps(tmp_path / "metrics.csv") == 0
    with pytest.raises(ValueError, match=r"^cannot read metrics.csv in logs.zip \("):
        read_log_text(tmp_path / "metrics.csv", ValueError)


def test_a_log_counts_its_rows_and_last_steps_wherever_it_is_kept(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_bytes(b"iteration,env_steps\r\n1,800\r\n2,1600\r\n")
    assert logged_rows(path) == 2 and last_env_steps(path) == 1600
    bundle_logs(tmp_path)
    assert logged_rows(path) == 2 and last_env_steps(path) == 1600
    assert logged_rows(tmp_path / "absent.csv") == 0 and last_env_steps(tmp_path / "absent.csv") == 0


def run_arrays(iteration: int) -> dict:
    """One snapshot as the train loop saves it: trace fields (kept and not) and curriculum arrays."""
    rng = np.random.default_rng(iteration)
    episodes = iteration % 4  # the second snapshot has no episode
    return {"trace_return": rng.normal(size=episodes), "trace_discounted_cost": rng.random(episodes),
            "trace_success": rng.random(episodes) > 0.5, "trace_context": rng.normal(size=(episodes, 3)),
            "curriculum_particles": rng.normal(size=(7, 3)), "curriculum_temperature": np.asarray(rng.random())}


@pytest.fixture
def finished(tmp_path):
    """A finished run's record file of three snapshots, and what each holds."""
    saved = {i: run_arrays(i) for i in (5, 8, 15)}
    for iteration, arrays in saved.items():
        snapshots.append(tmp_path / snapshots.FILENAME, iteration, snapshots.encode(arrays))
    return tmp_path, saved


def test_packing_keeps_what_the_figures_read_at_the_documented_precision(finished):
    run_dir, saved = finished
    assert snapshots.pack(run_dir) == 3
    assert sorted(p.name for p in run_dir.iterdir()) == [packed.FILENAME]
    found = snapshots.run_snapshots(run_dir)
    assert list(found) == [5, 8, 15] and found[5].name == "curriculum.npz (iteration 5)"
    for iteration, original in saved.items():
        arrays = found[iteration].arrays()
        assert list(arrays) == ["trace_discounted_cost", "trace_success", "trace_context", "curriculum_particles",
                                "curriculum_temperature"]  # trace_return is not kept
        assert all(a.dtype == np.float64 for name, a in arrays.items() if name != "trace_success")
        assert np.array_equal(arrays["trace_success"], original["trace_success"])
        assert np.array_equal(arrays["curriculum_particles"], original["curriculum_particles"].astype(np.float32))
        assert np.array_equal(arrays["trace_context"], original["trace_context"].astype(np.float16))
        assert arrays["trace_context"].shape == original["trace_context"].shape
        assert arrays["curriculum_temperature"].shape == (1,)  # a 0-d array is kept as one row
    assert snapshots.pack(run_dir) == 0  # nothing left to pack


#: two context dimensions with the target box [0, 1] x [2, 3] in the space [-4, 4] x [0, 8]
BOUNDS = np.array([[0.0, 2.0], [1.0, 3.0], [-4.0, 0.0], [4.0, 8.0]])


def test_particles_are_kept_at_half_precision_on_their_side_of_every_bound(tmp_path):
    near = np.array([[1.0001, 2.0], [0.9999, 3.0002], [-1e-5, 2.9999], [0.3712, 7.99999]])  # beside or on a bound
    rest = np.random.default_rng(1).uniform([-4, 0], [4, 8], size=(2000, 2))
    particles = np.concatenate([near, rest])
    for name, bounds in (("half", BOUNDS), ("single", None)):
        packed.write(tmp_path / name, {3: packed.packed_form({"curriculum_particles": particles}, bounds)})
    single = particles.astype(np.float32)
    read = packed.PackedSnapshots(tmp_path / "half").arrays(3)["curriculum_particles"]
    assert np.array_equal(packed.PackedSnapshots(tmp_path / "single").arrays(3)["curriculum_particles"], single)
    for bound in BOUNDS:  # every comparison with a bound answers as on the float32 particles
        assert np.array_equal(np.sign(read - bound), np.sign(single.astype(np.float64) - bound))
    beside = [(0, 0), (1, 0), (1, 1), (2, 1), (3, 1)]  # half precision would put these on a bound
    assert all(read[i] == single[i] for i in beside) and read[2, 0] != single[2, 0] and read[3, 0] != single[3, 0]
    assert np.allclose(read, single, rtol=2**-11, atol=2**-24) and not np.array_equal(read[4:], single[4:])
    assert (tmp_path / "half").stat().st_size < 0.6 * (tmp_path / "single").stat().st_size


def test_exceptions_that_do_not_fit_their_array_are_a_one_line_error(tmp_path):
    particles = np.concatenate([[[1.0001, 2.5]], np.random.default_rng(3).uniform([-4, 0], [4, 8], size=(100, 2))])
    packed.write(tmp_path / packed.FILENAME, {3: packed.packed_form({"curriculum_particles": particles}, BOUNDS)})
    with np.load(tmp_path / packed.FILENAME) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["curriculum_particles.exact_at"] = np.full_like(arrays["curriculum_particles.exact_at"], 10_000)
    np.savez_compressed(tmp_path / packed.FILENAME, **arrays)
    with pytest.raises(SnapshotError, match="is corrupt: the exceptions of 'curriculum_particles' do not fit it"):
        packed.PackedSnapshots(tmp_path / packed.FILENAME).arrays(3)


def test_repacking_rounds_particles_once_and_leaves_a_file_without_them_as_it_is(tmp_path):
    particles = np.random.default_rng(2).uniform([-4, 0], [4, 8], size=(500, 2)).astype(np.float32)
    first = {packed.ITERATIONS: np.array([3, 6], dtype=np.int32), "curriculum_particles": np.concatenate([particles] * 2),
             "curriculum_particles.rows": np.array([500, 500], dtype=np.int32)}
    np.savez_compressed(tmp_path / packed.FILENAME, **first)  # packing 1: no "packing" entry, float32 particles
    assert packed.PackedSnapshots(tmp_path / packed.FILENAME).packing == 1
    assert snapshots.repack(tmp_path, BOUNDS)
    store = packed.PackedSnapshots(tmp_path / packed.FILENAME)
    assert store.packing == packed.PACKING and store.iterations == [3, 6]
    assert np.array_equal(store.arrays(6)["curriculum_particles"], packed.half_within_bounds(particles, BOUNDS))
    repacked = (tmp_path / packed.FILENAME).read_bytes()
    assert not snapshots.repack(tmp_path, BOUNDS) and (tmp_path / packed.FILENAME).read_bytes() == repacked
    without = {packed.ITERATIONS: first[packed.ITERATIONS], "trace_success": np.array([True, False]),
               "trace_success.rows": np.array([1, 1], dtype=np.int32)}
    np.savez_compressed(tmp_path / packed.FILENAME, **without)
    kept = (tmp_path / packed.FILENAME).read_bytes()
    assert not snapshots.repack(tmp_path, BOUNDS) and (tmp_path / packed.FILENAME).read_bytes() == kept


def test_a_packing_stopped_before_it_deleted_the_records_is_finished_by_the_next(finished):
    run_dir, _ = finished
    kept = (run_dir / snapshots.FILENAME).read_bytes()
    snapshots.pack(run_dir)
    packed_bytes = (run_dir / packed.FILENAME).read_bytes()
    (run_dir / snapshots.FILENAME).write_bytes(kept)  # as if stopped after the packed file was written
    assert snapshots.pack(run_dir) == 3
    assert not (run_dir / snapshots.FILENAME).exists() and (run_dir / packed.FILENAME).read_bytes() == packed_bytes


def test_a_packing_stopped_by_code_without_the_bounds_is_finished_with_them(finished):
    run_dir, saved = finished
    packed.write(run_dir / packed.FILENAME, {i: packed.packed_form(arrays) for i, arrays in saved.items()})
    first = (run_dir / packed.FILENAME).read_bytes()  # float32 particles, beside the records it was packed from
    assert snapshots.pack(run_dir, BOUNDS[:, :1].repeat(3, axis=1)) == 3
    assert not (run_dir / snapshots.FILENAME).exists() and (run_dir / packed.FILENAME).read_bytes() == first


def test_a_packed_file_that_differs_from_the_records_keeps_them(finished):
    run_dir, saved = finished
    packed.write(run_dir / packed.FILENAME, {5: packed.packed_form(saved[5])})  # iterations 8 and 15 missing
    with pytest.raises(SnapshotError, match="does not hold iteration 8 .* the unpacked snapshots are kept"):
        snapshots.pack(run_dir)
    assert (run_dir / snapshots.FILENAME).read_bytes() and snapshots.count(run_dir / snapshots.FILENAME) == 3


def test_a_damaged_packed_file_is_named(finished):
    run_dir, _ = finished
    snapshots.pack(run_dir)
    (run_dir / packed.FILENAME).write_bytes(b"not a zip file")
    with pytest.raises(SnapshotError, match=r"cannot read '.*curriculum.npz'"):
        snapshots.run_snapshots(run_dir)
