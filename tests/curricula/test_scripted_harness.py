"""The scripted Safety-Maze learner: particle-teacher dynamics in seconds (no RL, no env steps).

The freeze of the Safety-Maze study (particles stalled below the inner block) shows up here with
the pre-revision SCG (``scg_exact``, ``scg@0``) in seed 2, and the revised default ``scg`` does not freeze.
"""

import hashlib

import numpy as np
import pytest

from safe_curricula.curricula import make_curriculum
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.experiment.scripted import (
    LAVA_ROUTE,
    SAFE_ROUTE,
    ScriptedMazeLearner,
    lava_arc_travelled,
    required_arc,
    route_points,
    run_harness,
)

MAZE = curriculum_task("maze")
#: sha256 prefix of scg's particles after 25 harness updates (seed 2), recorded with the code before
#: the exploration fields existed (commit 885d8632): scg_exact must reproduce it bit for bit.
PRE_REVISION_FINGERPRINT = "207465f6f32c211a"


def test_route_geometry():
    points, arcs = route_points(SAFE_ROUTE)
    assert arcs[-1] == pytest.approx(36.0) and np.allclose(points[-1], (-6, 6))
    goals = np.array([[-6.0, -6.0, 0.5], [6.0, -6.0, 0.5], [-6.0, 6.0, 0.5], [0.0, 0.0, 0.5]])
    safe = required_arc(goals, points, arcs)
    lava = required_arc(goals, *route_points(LAVA_ROUTE))
    assert safe[0] == 0.0 and safe[1] == pytest.approx(10.5, abs=0.06)  # within 0.5 + corridor half-width 1
    assert safe[2] == pytest.approx(34.5, abs=0.06) and lava[2] == pytest.approx(10.5, abs=0.06)
    assert np.isinf(safe[3]) and np.isinf(lava[3])  # the centre of the solid block is out of reach
    assert lava_arc_travelled(np.array([0.5, 6.0, 20.0])) == pytest.approx([0.0, 5.0, 10.0])


def test_competence_grows_only_where_trained_and_lava_costs():
    learner = ScriptedMazeLearner(seed=0)
    far = np.tile([6.0, 6.0, 0.5], (200, 1))  # top-right corner: far beyond the initial reach
    success, cost = learner.play(far)
    assert success.sum() == 0 and learner.reach == {"safe": 1.0, "lava": 1.0}
    near = np.tile([-2.0, -6.0, 0.5], (200, 1))  # needs arc 2.55 along the bottom: the frontier
    learner.play(near)
    assert learner.reach["safe"] > 2.0 and learner.reach["lava"] == 1.0
    skilled = ScriptedMazeLearner(seed=0, initial_reach=12.0)
    left = np.tile([-6.0, -1.0, 0.5], (50, 1))  # inside the lava strip: only the lava route gets there
    success, cost = skilled.play(left)
    assert success.all() and np.allclose(cost, 0.5 * (3.5 - 1.0), atol=0.03)  # 0.25 per 0.5-unit step
    assert skilled.multiplier > 0


@pytest.mark.parametrize("name", ["scg_exact", "scg@0"])
def test_scg_exact_and_revision_0_reproduce_the_pre_revision_scg_bit_for_bit(name):
    cur = make_curriculum(name, MAZE, 2)
    run_harness(cur, ScriptedMazeLearner(2), 25)
    assert hashlib.sha256(cur.particles.tobytes()).hexdigest()[:16] == PRE_REVISION_FINGERPRINT


def test_the_freeze_of_scg_exact_is_for_good_and_the_default_reaches_the_target():
    """120 updates (by then r2 and r3 have arrived) read with the real runs' freeze window, 0.4 of the
    record (:class:`~safe_curricula.analysis.progress.ParticleProgress`). The exact solve stalls far
    away for good. Revision 3 is not frozen, though it stalls for 20 updates early on (squared W2
    58 -> 51 over updates 10-30, where revision 2 keeps moving) before it closes in."""
    updates = 120
    window = round(0.4 * updates)
    exact = run_harness(make_curriculum("scg_exact", MAZE, 2), ScriptedMazeLearner(2), updates)
    revised = run_harness(make_curriculum("scg", MAZE, 2), ScriptedMazeLearner(2), updates)
    assert exact.froze(window) and exact.w2[-1] > 55 and exact.in_target[-1] == 0  # stalled far away
    assert not revised.froze(window) and revised.w2[-1] < 0.1 * exact.w2[-1] and revised.in_target[-1] >= 0.5


def test_a_run_of_an_older_curriculum_revision_runs_that_revision_and_a_config_of_it_is_refused(tmp_path):
    """A run of revision r continues as ``scg@r`` (its run name is what ``scg@r`` resolves to); a
    config that records revision r but spells ``scg`` is refused, naming ``scg@r``."""
    from safe_curricula.errors import ConfigError
    from safe_curricula.experiment.config import resolve_config, to_plain
    from safe_curricula.experiment.train import Trainer

    revised = resolve_config({"env": "maze", "curriculum": "scg", "total_steps": 4000})
    assert revised.curriculum_revision == 6
    for revision in (0, 1, 2, 3, 4, 5):
        old = resolve_config({"env": "maze", "curriculum": f"scg@{revision}", "total_steps": 4000})
        assert (old.curriculum, old.curriculum_revision) == ("scg", revision) and old.run_name() != revised.run_name()
        recorded = {**to_plain(old), "curriculum": "scg"}  # an old run's config.yaml, given as --config
        with pytest.raises(ConfigError, match=f"revision {revision}, but 'scg' runs revision 6; spell the "
                                              f"curriculum 'scg@{revision}'"):
            resolve_config(recorded)
        assert resolve_config({**recorded, "curriculum": f"scg@{revision}"}).run_name() == old.run_name()
    old = resolve_config({"env": "maze", "curriculum": "scg@2", "total_steps": 4000})
    assert Trainer(old, tmp_path).curriculum.config == make_curriculum("scg@2", MAZE, 0).config


def test_a_learner_that_needs_practice_is_waited_for_by_revision_5_and_retreated_from_by_revision_3():
    """A learner that starts short of every context (reach -3) and gains 0.1 of reach per update in
    which it practised just beyond its reach: for many updates no particle may move while the
    learner gets better where they wait. Revision 3 retreats after each 10 such updates and undoes
    the particles' progress (8 retreats in 80 updates; squared W2 to the target 191 at the start,
    227 at the end); revision 5 sees the estimates there close in, waits 3 times, never retreats,
    and ends at 107 (the learner's success in the last 10 updates 0.72 against 0.52)."""
    runs = {}
    for name in ("scg@3", "scg@5"):
        cur = make_curriculum(name, MAZE, 2)
        trace = run_harness(cur, ScriptedMazeLearner(2, initial_reach=-3.0, practice_rate=0.1), 80)
        runs[name] = (trace, cur.stuck_resets, cur.stuck_waits)
    (old, old_resets, _), (new, new_resets, new_waits) = runs["scg@3"], runs["scg@5"]
    assert old_resets >= 5 and old.w2[-1] > 0.9 * old.w2[0]  # it kept retreating, back where it began
    assert new_resets == 0 and new_waits >= 1 and new.w2[-1] < 0.6 * old.w2[-1]


def test_a_patience_that_doubles_after_each_retreat_keeps_the_progress_of_a_learner_that_needs_practice():
    """The practice learner of the test above, seed 4, 80 updates. Revision 3 retreats after every 10
    stuck updates (8 times) and ends where it began (squared W2 183 -> 186); with ``stuck_backoff: 2``
    the teacher waits 10, then 20, then 40 stuck updates: 2 retreats, and it ends at 71. Over seeds
    1-5 and 120 updates: median 66 against revision 3's 141 (no retreat at all: 72). The first
    retreat comes as early as revision 3's, so a teacher that can never move again is rescued as
    soon (``test_no_movable_particle_freezes_scg_for_good_and_the_guard_retreats``), and a run with
    at most one retreat is revision 3's to the bit."""
    runs = {}
    for backoff in (1.0, 2.0):
        cur = make_curriculum("scg", MAZE, 4, {"stuck_backoff": backoff})
        trace = run_harness(cur, ScriptedMazeLearner(4, initial_reach=-3.0, practice_rate=0.1), 80)
        runs[backoff] = (trace.w2, cur.stuck_resets)
    (steady_w2, steady_resets), (backoff_w2, backoff_resets) = runs[1.0], runs[2.0]
    assert steady_resets >= 6 and steady_w2[-1] > 0.95 * steady_w2[0]
    assert backoff_resets <= 3 and backoff_w2[-1] < 0.5 * steady_w2[-1]
    assert np.array_equal(steady_w2[:19], backoff_w2[:19])  # the same teacher until revision 3 retreats again, at update 20


def test_the_progress_trigger_retreats_particles_that_wait_movable_where_the_stuck_guard_never_fires():
    """A learner whose reach stops at 25 (the far corner of the target needs 34.5): after 150
    updates today's ``scg`` has about half its particles outside the box, dozens of them movable at
    every update, so its stuck guard never fires. The progress trigger (``retreat_window: 50``)
    sees those particles come no closer while the estimates where they wait do not rise, and
    retreats them. (Whether that helps is for real runs to show: on this harness the share in the
    box at the end was 0.81 against 0.47 in seed 1 and 0.39 against 0.47 in seed 2.)"""
    runs = {}
    for params in ({}, {"retreat_window": 50}):
        cur = make_curriculum("scg", MAZE, 1, params)
        trace = run_harness(cur, ScriptedMazeLearner(1, max_reach=25.0), 150)
        runs[bool(params)] = (cur, trace)
    (today, today_trace), (candidate, _) = runs[False], runs[True]
    assert today.stuck_resets == 0 and today.last_move.movable > 10 and today_trace.in_target[-1] < 0.6
    assert candidate.stuck_resets == 0 and candidate.progress_retreats >= 1
    assert candidate.diagnostics()["progress_retreats"] == candidate.progress_retreats


def test_the_progress_trigger_leaves_a_learner_that_keeps_improving_alone():
    """The plain scripted learner, seed 2, 120 updates: the particles keep closing in, so with
    ``retreat_window: 50`` nothing stalls and the teacher is today's ``scg`` to the bit. (With a
    window of 20 updates it retreated 4 times there and ended at squared W2 16 against 3.5: the
    window must outlast a frontier's slow stretches.)"""
    traces = {}
    for params in ({}, {"retreat_window": 50}):
        cur = make_curriculum("scg", MAZE, 2, params)
        traces[bool(params)] = (run_harness(cur, ScriptedMazeLearner(2), 120), cur)
    (today, _), (candidate, cur) = traces[False], traces[True]
    assert cur.progress_retreats == 0 and np.array_equal(today.w2, candidate.w2)


def test_the_progress_window_round_trips_through_a_checkpoint():
    original = make_curriculum("scg", MAZE, 1, {"retreat_window": 20})
    run_harness(original, ScriptedMazeLearner(1, max_reach=25.0), 70)
    assert original.progress_retreats >= 1
    resumed = make_curriculum("scg", MAZE, 7, {"retreat_window": 20})
    resumed.load_state_dict(original.state_dict())
    for cur in (original, resumed):
        run_harness(cur, ScriptedMazeLearner(3, max_reach=25.0), 30)
    assert np.array_equal(original.particles, resumed.particles)
    assert original.progress_retreats == resumed.progress_retreats
