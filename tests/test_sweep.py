"""The generalisation sweep: its grid over the target box, written by every finished run, and
recomputed identically from the final checkpoint by ``safe-curricula sweep``."""

import csv
import io
import shutil

import numpy as np
import pytest
from layout_support import to_plain_logs

from safe_curricula.cli import main
from safe_curricula.envs.registry import get_env_spec
from safe_curricula.errors import CheckpointError
from safe_curricula.experiment import checkpoint as ckpt
from safe_curricula.experiment.io import log_exists, read_log
from safe_curricula.experiment.sweep import GRID, restore_final_curriculum, sweep_contexts
from safe_curricula.experiment.verify import check_run


@pytest.fixture(scope="module")
def run_dir(train_tiny):
    return train_tiny(2)


def test_grid_spans_the_target_box_at_its_upper_tolerance():
    target = get_env_spec("maze").task.target
    contexts = sweep_contexts(get_env_spec("maze"))
    assert contexts.shape == (GRID[0] * GRID[1], 3)
    assert sorted(np.unique(contexts[:, 0])) == pytest.approx(np.linspace(-7, 7, 25))
    assert sorted(np.unique(contexts[:, 1])) == pytest.approx(np.linspace(5, 7, 5))
    assert np.all(contexts[:, 2] == target.high[2]) and target.contains(contexts).all()


def test_a_finished_run_has_its_sweep(run_dir):
    rows = list(csv.DictReader(io.StringIO(read_log(run_dir / "sweep.csv").decode())))
    assert len(rows) == 125
    assert set(rows[0]) == {"goal_x", "goal_y", "tolerance", "success", "return", "cost", "length"}
    assert all(row["success"] in ("0", "1") and 1 <= int(row["length"]) <= 200 for row in rows)


def test_the_command_recomputes_the_same_sweep_from_the_checkpoint(run_dir, tmp_path, capsys):
    written = read_log(run_dir / "sweep.csv")
    assert main(["sweep", str(run_dir.parent), "--quiet"]) == 0  # already swept: nothing to do
    assert "for 0 runs" in capsys.readouterr().out
    copy = shutil.copytree(run_dir, tmp_path / "runs" / run_dir.name)
    assert main(["sweep", str(copy.parent), "--quiet", "--force"]) == 0  # into the run's logs.zip and manifest
    assert read_log(copy / "sweep.csv") == written and not (copy / "sweep.csv").exists()
    assert check_run(copy).state == "ok"
    to_plain_logs(copy)  # as a run finished before the sweep existed: plain logs, no manifest
    (copy / "sweep.csv").unlink()
    assert main(["sweep", str(copy.parent), "--quiet"]) == 0
    assert (copy / "sweep.csv").read_bytes() == written


def test_a_run_without_checkpoint_is_named_and_left_alone(tmp_path, run_dir, capsys):
    copy = shutil.copytree(run_dir, tmp_path / run_dir.name, ignore=shutil.ignore_patterns("checkpoint"))
    to_plain_logs(copy)
    (copy / "sweep.csv").unlink()
    assert main(["sweep", str(tmp_path), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert run_dir.name in err and "not swept" in err and not log_exists(copy / "sweep.csv")


def test_a_missing_directory_is_one_line(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_runs_final_teacher_is_restored_from_its_checkpoint(train_tiny, tmp_path):
    """What the probes of a finished run's teacher stand on: the curriculum exactly as it ended."""
    scg_dir = train_tiny(3, "--curriculum", "scg")
    cfg, spec, teacher = restore_final_curriculum(scg_dir)
    saved = ckpt.load_checkpoint(scg_dir / "checkpoint")["curriculum"]
    assert cfg.curriculum == "scg" and spec.name == "maze"
    np.testing.assert_array_equal(teacher.particles, saved["particles"])
    _, _, again = restore_final_curriculum(scg_dir)
    np.testing.assert_array_equal(teacher.sample(8), again.sample(8))
    other = tmp_path / scg_dir.name
    shutil.copytree(scg_dir, other)
    (other / "config.yaml").write_text((other / "config.yaml").read_text().replace("seed: 3", "seed: 4"))
    with pytest.raises(CheckpointError, match="written by a different config"):
        restore_final_curriculum(other)
