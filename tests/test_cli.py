"""The command line: one-line errors with exit status 2, list, and a tiny end-to-end train."""

import json
import shutil
import subprocess
import sys

import pytest
from verify_support import log_lines

from safe_curricula.cli import main

SMALL = ["--total-steps", "1600", "--num-envs", "4", "steps_per_iteration=800", "eval_every=1",
         "learner.steps_per_epoch=800", "learner.update_iters=2", "--quiet"]


@pytest.mark.parametrize("argv, fragment", [
    (["train", "--env", "nope"], "unknown env 'nope'"),
    (["train", "--curriculum", "nope"], "unknown curriculum 'nope'"),
    (["train", "--learner", "nope"], "unknown learner 'nope'"),
    (["train", "learner.clip_ratio=2"], "learner.clip_ratio"),
    (["train", "learner.no_such_field=1"], "unknown config key 'learner.no_such_field'"),
    (["train", "no_such_field=1"], "unknown config key 'no_such_field'"),
    (["train", "num_envs=many"], "'num_envs' must be int"),
    (["train", "--seed", "-3"], "'seed' must be >= 0"),
    (["train", "--num-envs", "7"], "divisible by num_envs"),
    (["train", "curriculum.context=[0,6]", "--curriculum", "fixed"], "curriculum.context"),
    (["train", "--curriculum", "default", "curriculum.alpha=1"], "takes no parameters"),
    (["train", "env.no_such_option=1"], "does not take env_params ['no_such_option']"),
])
def test_bad_input_is_one_line_with_exit_status_2(argv, fragment, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert not any(tmp_path.iterdir())  # nothing written


def test_malformed_and_missing_config_files(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("learner_params: [1,\n")
    assert main(["train", "--config", str(bad)]) == 2
    assert "malformed YAML" in capsys.readouterr().err
    assert main(["train", "--config", str(tmp_path / "missing.yaml")]) == 2
    assert "cannot read config file" in capsys.readouterr().err
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    assert main(["train", "--config", str(listing)]) == 2
    assert "must contain a mapping" in capsys.readouterr().err


def test_train_then_resume_a_finished_run_and_refuse_to_overwrite(capsys, tmp_path):
    argv = ["train", "--env", "maze", "--curriculum", "uniform", "--seed", "2", "--out", str(tmp_path), *SMALL]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "run directory:" in out
    run_dir = next(tmp_path.iterdir())
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["env_steps"] == 1600 and 0.0 <= summary["final_success"] <= 1.0
    assert main(argv) == 2
    assert "already complete" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0


def test_a_run_killed_before_its_first_checkpoint_restarts_on_resume(capsys, tmp_path):
    # killed during the first snapshot's evaluation: its metrics row is written, the checkpoint is not
    argv = ["train", "--curriculum", "default", "--out", str(tmp_path), *SMALL]
    assert main(argv) == 0
    run_dir = next(tmp_path.iterdir())
    finished = log_lines(run_dir / "metrics.csv")
    (run_dir / "summary.json").unlink()
    shutil.rmtree(run_dir / "checkpoint")
    (run_dir / "logs.zip").unlink()  # as it was before the finish: plain, and only iteration 1 (eval_every=1)
    (run_dir / "metrics.csv").write_text("".join(finished[:2]))
    assert main([*argv, "--resume"]) == 0
    restarted = log_lines(run_dir / "metrics.csv")
    assert [row.split(",")[0] for row in restarted] == [row.split(",")[0] for row in finished]


def test_missing_checkpoint_on_resume_of_a_partial_run(capsys, tmp_path):
    argv = ["train", "--curriculum", "default", "--out", str(tmp_path), *SMALL]
    assert main(argv) == 0
    run_dir = next(tmp_path.iterdir())
    (run_dir / "summary.json").unlink()
    (run_dir / "checkpoint" / "state.msgpack").unlink()
    assert main([*argv, "--resume"]) == 2
    assert "checkpoint is missing" in capsys.readouterr().err


def test_list_names_envs_curricula_learners_and_presets(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for word in ("maze", "default", "uniform", "ppo_lag", "presets"):
        assert word in out


def test_console_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "safe_curricula.cli", "train", "--env", "x"],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 2
    assert result.stderr.strip().startswith("safe-curricula: error: unknown env 'x' (known: ")


def test_tensorboard_event_files_when_asked(tmp_path):
    pytest.importorskip("tensorboardX", reason="needs the [tensorboard] extra")
    argv = ["train", "--curriculum", "default", "--out", str(tmp_path), "--tensorboard", *SMALL]
    assert main(argv) == 0
    events = list(tmp_path.glob("*/tensorboard/events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
