"""The Ray backend on a real local cluster, isolated in a network namespace with only loopback."""

import csv
import io
import json
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from netns_support import needs_namespace, run_loopback_only
from verify_support import log_text

pytest.importorskip("ray", reason="the Ray backend needs the [ray] extra")

DRIVER = Path(__file__).with_name("ray_driver.py")

pytestmark = needs_namespace


def run_driver(study: Path, out: Path, *flags: str) -> dict:
    result = run_loopback_only([sys.executable, str(DRIVER), str(study), str(out), *flags])
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def iterations(run_dir: Path) -> list[int]:
    return [int(row["iteration"]) for row in csv.DictReader(io.StringIO(log_text(run_dir / "metrics.csv")))]


def test_ray_grid_survives_a_killed_worker_without_losing_or_duplicating_runs(tiny_study, tmp_path):
    study = tiny_study("ray", ["default", "uniform", "currot"], total_steps=3200)
    out = tmp_path / "runs"
    outcome = run_driver(study, out, "--kill-one-worker")
    assert outcome["node_ip"] == "127.0.0.1"
    assert outcome["gcs_address"].startswith("127.0.0.1:")
    assert outcome["killed"], "no worker was killed; the fault path was not exercised"
    assert set(outcome["status"].values()) == {"complete"}, outcome["errors"]
    runs = sorted(p.parent for p in out.glob("*/summary.json"))
    assert len(runs) == 3
    for run_dir in runs:
        assert iterations(run_dir) == [1, 2, 3, 4]  # every iteration exactly once, none lost
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["env_steps"] == 3200
    assert json.loads((out / "grid.json").read_text()).keys() == outcome["status"].keys()


def test_two_ray_drivers_on_one_output_directory_train_each_run_once(tiny_study, tmp_path):
    # two drivers, each with its own Ray cluster, on one shared directory; the second starts its
    # grid while the first holds a run's lock
    study = tiny_study("two", ["default", "uniform"], total_steps=2400)
    out = tmp_path / "runs"
    with ThreadPoolExecutor(2) as pool:
        first = pool.submit(run_driver, study, out)
        second = pool.submit(run_driver, study, out, "--after-lock")
        outcomes = first.result(), second.result()
    for outcome in outcomes:
        assert "failed" not in outcome["status"].values(), outcome["errors"]
    elsewhere = outcomes[1]["elsewhere"]
    # the run the first driver wrote is still being written there, or it finished while the second ran
    assert elsewhere or outcomes[1]["finished_elsewhere"], "the second driver found no run being written"
    for name, message in elsewhere.items():
        assert outcomes[1]["status"][name] == "elsewhere" and f"run '{out / name}' is being written by pid" in message
    runs = sorted(p.parent for p in out.glob("*/summary.json"))
    assert len(runs) == 2
    for run_dir in runs:
        assert iterations(run_dir) == [1, 2, 3]  # trained by one driver only: no iteration twice
