"""The highdim_main study: four methods at four context dimensions, seeds 1-5, one env per run entry."""

from safe_curricula.experiment.grid_status import format_status, grid_status
from safe_curricula.experiment.studies import load_study

METHODS = ("scg", "currot", "naive_safe_currot", "default")
DIMS = (3, 5, 9, 17)


def test_highdim_main_is_four_methods_at_four_dimensions_on_five_seeds():
    study = load_study("highdim_main")
    assert len(study.runs) == 80
    assert {(r.env, r.curriculum) for r in study.runs} == {(f"highdim_d{d}", m) for d in DIMS for m in METHODS}
    assert {r.seed for r in study.runs} == {1, 2, 3, 4, 5}
    assert all(r.total_steps == 2_000_000 and r.num_envs == 16 for r in study.runs)  # the maze's budget


def test_its_status_has_one_row_per_env_and_method(tmp_path):
    study = load_study("highdim_main", seeds=[1])
    text = format_status(grid_status(list(study.runs), tmp_path))
    rows = [line.split()[:2] for line in text.splitlines() if line.startswith("highdim_d")]
    assert rows == [[f"highdim_d{d}:", m] for d in DIMS for m in METHODS]
