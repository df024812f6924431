"""``grid --status``: each run's state read from its directory, as a method x seed table, without running anything."""

import shutil

from verify_support import finished_run

from safe_curricula.experiment.grid_status import format_status, grid_status
from safe_curricula.experiment.lock import RunLock
from safe_curricula.experiment.studies import load_study

METRICS = "iteration,env_steps\n1,800\n2,1600\n"


def test_each_state_of_a_run_directory_is_told_apart(tiny_study, tmp_path):
    # 2 curricula x 3 seeds, 3200 steps each; the directories are laid out by hand, one per state
    study = load_study(str(tiny_study("status", ["default", "uniform"], seeds=(1, 2, 3), total_steps=3200)))
    out = tmp_path / "runs"
    configs = {(cfg.curriculum, cfg.seed): cfg for cfg in study.runs}
    runs = {key: out / cfg.run_name() for key, cfg in configs.items()}
    for run_dir in runs.values():
        run_dir.mkdir(parents=True)
    finished_run(configs["default", 1], out, wall_time_s=120.0)
    finished_run(configs["default", 2], out, wall_time_s=240.0)
    (runs["default", 3] / "metrics.csv").write_text(METRICS)  # logged half its budget, no checkpoint
    for seed in (1, 2):  # logged half, checkpointed; the second one's last attempt crashed
        (runs["uniform", seed] / "metrics.csv").write_text(METRICS)
        (runs["uniform", seed] / "checkpoint").mkdir()
        (runs["uniform", seed] / "checkpoint" / "state.msgpack").write_bytes(b"x")
    (runs["uniform", 2] / "error.txt").write_text("Traceback ...\nNumericError: NaN in the actor loss\n")
    runs["uniform", 3].rmdir()

    with RunLock(runs["default", 3]):  # this process writes it now
        statuses = {(s.cfg.curriculum, s.cfg.seed): s for s in grid_status(list(study.runs), out)}
        text = format_status(list(statuses.values()))
    assert {key: s.state for key, s in statuses.items()} == {
        ("default", 1): "complete", ("default", 2): "complete", ("default", 3): "running",
        ("uniform", 1): "interrupted", ("uniform", 2): "failed", ("uniform", 3): "not started",
    }
    lines = text.splitlines()
    assert lines[0].split() == ["method", "s1", "s2", "s3"]
    assert lines[1].split() == ["default", "done", "2m", "done", "4m", "run", "50%"]
    assert lines[2].split() == ["uniform", "stop", "50%", "FAIL", "-"]
    assert "complete: 2, running: 1, interrupted: 1, failed: 1, not started: 1 (of 6)" in text
    assert "NumericError: NaN in the actor loss" in text and f"pid {__import__('os').getpid()}" in text
    # left: 1600 + 1600 (the halves still to go) + 2 x 3200 (a failed run counts in full, as whether it can
    # resume is known only when it is retried; the unstarted one) = 9600 steps, at the median pace of 3200 / 120 and 3200 / 240 s = 20 steps/s
    assert "left: 4 runs, 0.01M env steps, about 0.1 core-hours at the finished runs' median 20 steps/s" in text

    # once the writer is gone, a run stopped without its checkpoint is flagged: the grid would refuse it
    again = {(s.cfg.curriculum, s.cfg.seed): s for s in grid_status(list(study.runs), out)}
    assert again["default", 3].state == "no checkpoint"
    assert "lost 50%" in format_status(list(again.values()))
    assert "--restart-lost trains it again" in format_status(list(again.values()))


def test_restart_lost_retrains_a_run_stopped_without_its_checkpoint(tiny_study, tmp_path, capsys):
    from safe_curricula.cli import main

    study_file = str(tiny_study("lost", ["default"], total_steps=1600))
    out = tmp_path / "runs"
    grid = ["grid", study_file, "--out", str(out), "--workers", "1", "--quiet"]
    assert main(grid) == 0
    (run_dir,) = [p for p in out.iterdir() if p.is_dir()]
    # as in a fresh clone of a repository that commits runs without checkpoints (stopped part-way: no summary, no
    # manifest; a finished run without its summary is damaged instead)
    (run_dir / "summary.json").unlink()
    (run_dir / "manifest.json").unlink()
    shutil.rmtree(run_dir / "checkpoint")
    assert main([*grid, "--max-retries", "0"]) == 1
    refused = capsys.readouterr().out
    assert "checkpoint is missing" in refused and "--restart-lost" in refused
    assert main([*grid, "--status"]) == 0
    assert "lost 100%" in capsys.readouterr().out
    assert main([*grid, "--restart-lost"]) == 0
    printed = capsys.readouterr().out
    assert f"deleted {out / run_dir.name}" in printed and "complete: 1/1" in printed
    assert (run_dir / "summary.json").exists() and not (run_dir / "error.txt").exists()
