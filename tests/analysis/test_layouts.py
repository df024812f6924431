"""Every reader of a run's snapshots and eval contexts reads the legacy layout and the compact one alike."""

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from analysis_support import write_run
from layout_support import to_legacy_layout

from safe_curricula.analysis.load import load_run, load_runs, read_eval_contexts
from safe_curricula.analysis.progress import run_progress
from safe_curricula.analysis.report import build_report
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.experiment import packed, snapshots
from safe_curricula.experiment.compact import compact_runs

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"


def both_layouts(source: Path, parent: Path) -> tuple[Path, Path]:
    """Copies of a finished run in the legacy layout (``parent/legacy``) and compacted (``parent/compact``),
    whatever its own. Both hold the packed (rounded) arrays, so that what differs is only the layout."""
    legacy = Path(shutil.copytree(source, parent / "legacy" / source.name, ignore=shutil.ignore_patterns("checkpoint")))
    compact_runs(legacy)
    to_legacy_layout(legacy)
    compact = Path(shutil.copytree(legacy, parent / "compact" / source.name))
    compact_runs(compact)
    assert (legacy / snapshots.LEGACY_DIR).is_dir() and not (legacy / snapshots.FILENAME).exists()
    assert (compact / packed.FILENAME).is_file() and not (compact / snapshots.LEGACY_DIR).exists()
    assert not (compact / snapshots.FILENAME).exists()
    return legacy, compact


def probe(name: str):
    """A maze probe script as a module."""
    spec = importlib.util.spec_from_file_location(name, RESULTS / "maze" / "probes" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_run_loads_the_same_snapshots_and_eval_contexts_from_both_layouts(train_tiny, tmp_path):
    legacy, compact = (load_run(path) for path in both_layouts(train_tiny(3), tmp_path))
    assert (legacy.path / "eval_contexts.csv").is_file() and (compact.path / "logs.zip").is_file()
    assert list(legacy.snapshots) == list(compact.snapshots) == [1, 2]
    for iteration in (1, 2):
        a, b = legacy.snapshots[iteration].arrays(), compact.snapshots[iteration].arrays()
        assert list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a)
    table = read_eval_contexts(compact.path)
    pd.testing.assert_frame_equal(read_eval_contexts(legacy.path), table)
    assert len(table) == 3 * 20 and set(table["iteration"]) == {0, 1, 2}


def test_the_report_is_the_same_from_both_layouts(tmp_path):
    for curriculum, seed in (("scg", 1), ("scg", 2), ("default", 1)):
        source = write_run(tmp_path / "written", curriculum, seed, scale=seed, particles=curriculum != "default")
        both_layouts(source, tmp_path)
    reports = [build_report(tmp_path / layout, tmp_path / f"report-{layout}", reps=50) for layout in ("legacy", "compact")]
    assert reports[0].warnings == reports[1].warnings == []
    assert reports[0].markdown.read_text() == reports[1].markdown.read_text()
    figures = [{path.name: path.read_bytes() for path in report.figures} for report in reports]
    assert "maze-progression.png" in figures[0] and figures[0] == figures[1]


def test_a_damaged_snapshot_file_is_named_and_its_run_skipped(tmp_path):
    _, compact = both_layouts(write_run(tmp_path / "written", "scg", 1), tmp_path)
    write_run(tmp_path / "compact", "scg", 2)
    file = compact / packed.FILENAME
    data = bytearray(file.read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside a compressed array
    file.write_bytes(bytes(data))
    [reason] = load_runs(tmp_path / "compact").skipped
    assert reason.startswith(f"run '{compact.name}' skipped: cannot read '{file}'"), reason


def test_particle_progress_and_the_maze_probe_read_both_layouts(tmp_path):
    source = next((RESULTS / "maze" / "runs").glob("maze-scg_guarded_mean-ppo_lag-s1-*"))  # maze_main's SCG seed 1
    legacy, compact = both_layouts(source, tmp_path)
    target = curriculum_task("maze").target
    a, b = run_progress(legacy, target), run_progress(compact, target)
    assert len(a.iterations) == 100 and all(np.array_equal(x, y) for x, y in zip(vars(a).values(), vars(b).values()))
    shares = probe("shortcut_cost_by_region").cost_shares
    assert shares(legacy, 150) == shares(compact, 150)


def test_regret_by_goal_reads_both_layouts(tmp_path):
    for curriculum in ("default", "currot"):
        both_layouts(next((RESULTS / "goal" / "runs").glob(f"goal-{curriculum}-ppo_lag-s1-*")), tmp_path)
    code = "import sys; from safe_curricula.cli import main; sys.exit(main(sys.argv[1:]))"
    outputs = [subprocess.run([sys.executable, "-c", code, "regret-by-goal", str(tmp_path / layout)],
                              capture_output=True, text=True, cwd=ROOT, timeout=600) for layout in ("legacy", "compact")]
    assert [o.returncode for o in outputs] == [0, 0], outputs[1].stderr[-2000:]
    assert outputs[0].stdout == outputs[1].stdout and "| DEF | 1 |" in outputs[0].stdout
