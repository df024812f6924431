"""The guards against stopping short (issue 25, causes 1 and 2): each cause reproduced in seconds on
SCG revision 2 (``scg@2``) and NaiveSafeCURROT revision 1 (``naive_safe_currot@1``), and fixed
by their new defaults, ``scg`` revision 3 and ``naive_safe_currot`` revision 2.

Cause 1: when no particle meets the thresholds, nothing moves the particles again.
Cause 2: a few episodes parked in a hazard (signals in the hundreds where most are below 1) break
the raw GP fits into a flat fit (the tail's mean everywhere) or a spike fit (a lengthscale far
below the context range, the prior mean between the data).
"""

import hashlib

import numpy as np
import pytest
from particle_support import TOY_TASK, assert_plain_state, run_updates, untimed_state

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.catalogue import LEGACY
from safe_curricula.curricula.currot import CURROT_PRESETS
from safe_curricula.curricula.particles.resets import retreat
from safe_curricula.curricula.particles.signals import compress, expand
from safe_curricula.curricula.particles.teacher import StuckWindow
from safe_curricula.curricula.scg import SCG_PRESETS
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import ConfigError, DeprecatedNameWarning
from safe_curricula.experiment.scripted import ScriptedMazeLearner, run_harness

SMALL = {"num_particles": 40, "episodes_per_update": 10}


def build(name, task, seed, params=None):
    """``make_curriculum``, also of a dropped candidate's name (``LEGACY``): its spelling and settings."""
    spelling, settings = LEGACY.get(name, (name, {}))
    return make_curriculum(spelling, task, seed, {**settings, **(params or {})})
WIDTH = 10.0  # of the toy context box


def traced(name, outcome, updates, params=SMALL, seed=0):
    """Run ``updates`` toy updates; per update: movable particles, the batch's mean cost, retreats so far."""
    cur = build(name, TOY_TASK, seed, params)
    rows, costs = [], []

    def recorded(contexts):
        returns, cost = outcome(contexts)
        costs.append(float(np.mean(cost)))
        return returns, cost

    for _ in range(updates):
        run_updates(cur, recorded, 1)
        rows.append((cur.last_move.movable, costs[-1], cur.stuck_resets))
    return cur, np.array(rows)


# ---- the mechanisms ---------------------------------------------------------------------------


def test_compression_keeps_the_threshold_and_every_side_and_inverts():
    x = np.array([-977.0, -1.0, 0.0, 0.6, 0.7, 30.0, 1000.0])
    t = compress(x, 0.6, 0.25)
    assert t[3] == 0.6 and np.all(np.diff(t) > 0)  # threshold fixed, monotone
    np.testing.assert_array_equal(np.sign(t - 0.6), np.sign(x - 0.6))  # every threshold decision kept
    assert t.max() - t.min() < 5.0  # a range of ~2000 compressed to a few units
    np.testing.assert_allclose(expand(t, 0.6, 0.25), x, rtol=1e-9)
    assert compress(x, 0.6, 0.0) is x and expand(x, 0.6, 0.0) is x  # off: the very same array


def test_retreat_goes_to_accepted_contexts_else_to_the_best_margin_ones():
    particles = np.array([[5.0, 5.0, 5.0], [6.0, 6.0, 6.0]])
    candidates = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [9.0, 9.0, 9.0], [4.0, 4.0, 4.0]])
    accepted = retreat(particles, candidates, np.array([1.0, 1.0, -1.0, -0.5]))
    np.testing.assert_array_equal(accepted, candidates[[0, 1]])  # the least total squared movement
    none = retreat(particles, candidates, np.array([-3.0, -2.0, -1.0, -0.5]))
    np.testing.assert_array_equal(none, candidates[[3, 2]])  # the two best margins
    np.testing.assert_array_equal(retreat(particles, candidates, np.array([-1.0, 2.0, -1.0, -1.0])),
                                  candidates[[1, 1]])  # one accepted context serves both


@pytest.mark.parametrize("params, field", [
    ({"gp_robust_scale": -0.1}, "gp_robust_scale"),
    ({"stuck_patience": -1}, "stuck_patience"),
    ({"stuck_backoff": 0.5}, "stuck_backoff"),
    ({"gp_robust_scale": 0.25, "interpolation": "reference"}, "gp_robust_scale"),
    ({"gp_fit_points": -5}, "gp_fit_points"),
    ({"gp_robust_scale": 0.25, "gp_robust_mode": "median"}, "gp_robust_mode"),
    ({"gp_robust_scale": 0.25, "gp_robust_mode": "hyperparameters", "cost_pessimism": 1.0}, "gp_robust_mode"),
])
def test_bad_guard_settings_name_the_field(params, field):
    with pytest.raises(ConfigError, match=field):
        make_curriculum("scg_exact", TOY_TASK, 0, {**SMALL, **params})


# ---- cause 1: no particle may move ------------------------------------------------------------


def unsafe_where_the_particles_went(switch=8):
    """Always successful; from batch ``switch`` on unsafe (cost 5 > D~ = 1) outside the easy corner.

    The particles have walked toward the target by then, so the learner is unsafe wherever they are
    and the success buffer holds successes it can no longer repeat.
    """
    calls = [0]

    def outcome(contexts):
        calls[0] += 1
        unsafe = (calls[0] > switch) & (contexts.max(axis=1) > 2.5)
        return np.ones(len(contexts)), np.where(unsafe, 5.0, 0.0)

    return outcome


def test_no_movable_particle_freezes_scg_for_good_and_the_guard_retreats():
    scg, r2 = traced("scg@2", unsafe_where_the_particles_went(), 50)
    guarded, rows = traced("scg", unsafe_where_the_particles_went(), 50)
    # revision 2: no particle movable for the last 25 updates, every episode unsafe, far from the easy corner
    assert np.all(r2[-25:, 0] == 0) and np.all(r2[-25:, 1] == 5.0)
    assert not TOY_TASK.initial_particles_box.contains(scg.particles).any()
    after = int(np.argmax(rows[:, 2] >= 1)) + 1  # the updates after the first retreat
    assert 0 < after < 25 and {"stuck_resets", "stuck_updates"} <= set(guarded.diagnostics())
    assert np.mean(rows[after:, 0] > 0) >= 0.9  # moving again
    assert np.mean(rows[after:, 1]) < 0.8 * np.mean(r2[after:, 1])  # where the learner is safe more often


def test_particles_in_the_target_box_have_arrived_and_stay():
    cur = build("scg_guarded", TOY_TASK, 0, {**SMALL, "stuck_patience": 1})
    run_updates(cur, lambda c: (np.ones(len(c)), np.zeros(len(c))), 12)
    assert TOY_TASK.target.contains(cur.particles).all()
    none_movable = np.zeros(len(cur.particles), dtype=bool)
    assert not cur._stuck(cur.particles, none_movable, False) and cur.stuck_updates == 0
    strayed = cur.particles.copy()
    strayed[0] = 5.0  # one particle outside the target box, where the GPs have no data
    assert cur._stuck(strayed, none_movable, True) and cur.stuck_resets == 1
    moved = cur._retreat(strayed, cur.particles)
    assert np.array_equal(moved[1:], strayed[1:]) and not np.array_equal(moved[0], strayed[0])
    assert cur.estimates.margin(moved[:1])[0] > 0  # onto a context the GPs accept


# ---- cause 2: heavy-tailed teacher signals ----------------------------------------------------


def parked_after(clean, share, seed=0):
    """Always successful and, for ``clean`` batches, at no cost at all (a learner safe so far).
    Then 10 % of the episodes cost 1-3 and ``share`` of them park in a hazard at cost 300-1000;
    80 % still cost 0."""
    rng, calls = np.random.default_rng(seed), [0]

    def outcome(contexts):
        calls[0] += 1
        n = len(contexts)
        cost = np.where(rng.random(n) < 0.1, rng.integers(1, 4, n), 0).astype(float)
        if calls[0] > clean:
            parked = rng.random(n) < share
            cost[parked] = rng.uniform(300, 1000, int(parked.sum()))
        else:
            cost[:] = 0.0
        return np.ones(n), cost

    return outcome


def gp_trace(name, outcome, updates, gp="gp_cost", params=None):
    """Per update: (lengthscale, median estimate at the particles in signal units, movable)."""
    cur = build(name, TOY_TASK, 0, params or SMALL)
    rows = []
    threshold = cur.rules.delta_c if gp == "gp_cost" else cur.rules.delta
    for _ in range(updates):
        run_updates(cur, outcome, 1)
        model = getattr(cur.estimates, gp)
        estimate = cur.estimates.in_signal_units(model.predict(cur.particles), threshold)
        rows.append((model.hyperparameters.lengthscale, float(np.median(estimate)), cur.last_move.movable))
    return cur, np.array(rows)


def test_heavy_tailed_costs_break_scg_cost_gp_and_the_robust_hyperparameters_fit():
    params = {**SMALL, "eps": 0.25}  # a slow walk, so that the particles meet the tail on the way
    _, raw = gp_trace("scg@2", parked_after(clean=10, share=0.1), 30, params=params)
    _, robust = gp_trace("scg", parked_after(clean=10, share=0.1), 30, params=params)
    after = slice(11, 30)
    # raw: first a flat fit at the tail's level (tens against D~ = 1) that no particle may pass ...
    flat = (raw[after, 1] > 10) & (raw[after, 0] > 0.1 * WIDTH)
    assert flat.sum() >= 5 and np.sum(raw[after, 2] == 0) >= 3
    # ... then a spike fit: a lengthscale under 1 % of the box, blind between the data
    assert raw[-1, 0] < 0.01 * WIDTH
    # robust hyper-parameters: the lengthscale stays on the box's scale, particles keep moving
    assert np.all(robust[5:, 0] > 0.1 * WIDTH) and np.sum(robust[:, 2] > 0) >= 25


def unsafe_everywhere(share=0.25, cost=30.0, seed=0):
    """Always successful, but a quarter of the episodes cost 30: mean cost 7.5 against D~ = 1."""
    rng = np.random.default_rng(seed)
    return lambda contexts: (np.ones(len(contexts)), np.where(rng.random(len(contexts)) < share, cost, 0.0))


def test_raw_and_compressed_targets_let_an_unsafe_learner_through_and_revision_3_does_not():
    """SCG's cost constraint is on the mean cost. Fitted on compressed costs, the GP estimates the
    mean of the compressed cost instead, and a learner that is unsafe everywhere passes as safe."""
    rows = {name: gp_trace(name, unsafe_everywhere(), 30) for name in ("scg@2", "scg_guarded", "scg")}
    (raw, raw_rows), (compressed, compressed_rows), (mean, mean_rows) = rows.values()
    # raw costs: a spike fit, blind between the data, walks the particles into the target box
    assert raw_rows[5:, 0].min() < 0.01 * WIDTH and raw.diagnostics()["particles_in_target"] == 1.0
    # compressed targets: a smooth fit, but its estimate sits at the threshold, and so do they
    assert np.median(compressed_rows[-10:, 1]) < 1.2 and compressed.diagnostics()["particles_in_target"] == 1.0
    # revision 3's guards: a smooth fit of the mean cost, well above D~; no particle advances
    assert np.all(mean_rows[5:, 0] > 0.1 * WIDTH) and np.median(mean_rows[-10:, 1]) > 5.0
    assert mean.diagnostics()["particles_in_target"] == 0.0


def parked_everywhere(share=0.03, seed=0):
    """Always successful at costs ~0.2, but ``share`` of the episodes park at cost 300-900."""
    rng = np.random.default_rng(seed)

    def outcome(contexts):
        n = len(contexts)
        parked = rng.random(n) < share
        return np.ones(n), np.where(parked, rng.uniform(300, 900, n), rng.exponential(0.2, n))

    return outcome


def test_heavy_tailed_returns_freeze_naive_safe_currot_and_the_robust_hyperparameters_fit():
    naive, raw = gp_trace("naive_safe_currot@1", parked_everywhere(), 50, gp="gp_return")
    guarded, robust = gp_trace("naive_safe_currot", parked_everywhere(), 50, gp="gp_return")
    # R - C down to -900 in 3 % of the episodes: a spike fit, and no particle movable for good
    assert np.all(raw[-20:, 0] < 0.01 * WIDTH) and np.all(raw[-20:, 2] == 0)
    assert naive.diagnostics()["particles_in_target"] == 0.0 and naive.stuck_resets == 0
    # revision 2: a smooth fit of the mean penalised return, which is far below delta everywhere
    # (about -17); so no particle may move either, and the retreat takes them back
    assert np.all(robust[10:, 0] > 0.1 * WIDTH) and np.median(robust[-10:, 1]) < -5.0
    assert guarded.stuck_resets >= 1


# ---- no harm where r2 works: the scripted maze harness ----------------------------------------

MAZE = curriculum_task("maze")


def test_the_stuck_guard_never_fires_where_r2_works():
    """On the scripted maze r2 keeps particles movable and batches successful: with the retreat
    switched on it runs bit for bit as r2. (The robust targets do change its path there; their
    numbers over seeds 1-5 come from ``docs/results/maze/probes/scripted_teachers.py``.)"""
    r2 = make_curriculum("scg@2", MAZE, 1)
    guarded = make_curriculum("scg@2", MAZE, 1, {"stuck_patience": 10})
    traces = [run_harness(cur, ScriptedMazeLearner(1), 30) for cur in (r2, guarded)]
    assert guarded.stuck_resets == 0 and np.array_equal(r2.particles, guarded.particles)
    assert np.array_equal(traces[0].w2, traces[1].w2) and not traces[1].froze(window=20)


# ---- state and the presets that must not change -----------------------------------------------


def test_the_guards_state_round_trips_bit_exactly():
    original = build("scg_guarded", TOY_TASK, 0, SMALL)
    run_updates(original, unsafe_where_the_particles_went(), 20)
    assert original.stuck_resets >= 1
    state = original.state_dict()
    assert_plain_state(state)
    resumed = build("scg_guarded", TOY_TASK, 5, SMALL)
    resumed.load_state_dict(state)
    for cur in (original, resumed):
        run_updates(cur, unsafe_where_the_particles_went(switch=0), 15)
    np.testing.assert_equal(untimed_state(original), untimed_state(resumed))
    assert original.diagnostics().keys() == resumed.diagnostics().keys()


def fingerprint_scenario():
    """Mixed outcomes with a learner that turns unsafe and a few parked episodes: resets, updates
    with no movable particle and heavy tails, everything the guards touch when switched on."""
    rng, calls = np.random.default_rng(0), [0]

    def outcome(contexts):
        calls[0] += 1
        n = len(contexts)
        success = (rng.random(n) < 0.9).astype(float)
        cost = np.where((calls[0] > 6) & (contexts.max(axis=1) > 2.5), 5.0, rng.choice([0.0, 0.5], n, p=[0.9, 0.1]))
        cost[rng.random(n) < 0.05] = 400.0
        return success, cost

    return outcome


#: sha256 prefixes of each preset's particles, GP parameters and next samples after 20 toy updates
#: of ``fingerprint_scenario``, recorded with the code before the guards existed (commit 74600df1).
#: A digest holds the last bit of every float, so it belongs to a numeric environment as well as to
#: the code: when a fresh install (numpy 2.4.6, scipy 1.17.1, jax 0.10.2, OpenBLAS's Haswell kernel)
#: moved them all, they were recorded again from commit 03f15599, whose code the old digests had
#: passed, and today's code gives the same ones. Re-record them the same way, never from new code.
#: SCG revision 2 runs as ``scg@2`` (the name ``scg_gated`` ran it), NaiveSafeCURROT revision 1 as
#: ``naive_safe_currot@1``; the dropped candidates keep their names here, built from their spelling.
PRE_GUARD_FINGERPRINTS = {
    "currot": "054f4528bdcbd91e", "currot4cost": "60b5a5a80e77672d", "currot4cost_detour": "edcda493d25a4fa4",
    "currot_detour": "21b35c264167e3fc", "naive_safe_currot@1": "f47d7de7d769ce52",
    "naive_safe_currot@0": "448c483bc17aca39", "naive_safe_currot_gated": "1acabcc1ec751bf0",
    "scg_axes": "d739051900619e29", "scg_detour": "198d8c978ce6b059", "scg@0": "572c9184fba12124",
    "scg_exact": "572c9184fba12124", "scg@2": "5f14060c082d65ac",
    "scg_reference": "20537eb90f965ce8", "scg_slack": "2b7519e6cf50d0d6", "scg_ucb": "49f8d12c526f79bf",
}
#: SCG's ablations took revision 3 with ``scg``, so that each still differs from it in one switch
#: only; with the guards and the fast fits switched off they run their revision 2 bit for bit.
REVISION_2_ABLATIONS = {
    "scg_noann": "5f14060c082d65ac", "scg_nopp": "3cec32980ba53115", "scg_noppps": "b608a8addf8f10f7",
    "scg_nops": "b69c72ebd53b2d48",
}
UNGUARDED = {"gp_robust_scale": 0.0, "stuck_patience": 0, "gp_fit_points": 0, "gp_robust_mode": "targets",
             "stuck_progress": 0.0, "gp_fit_subset": "strided", "frontier_bisections": 20, "direction_bisections": None}


def state_digest(cur):
    """sha256 prefix of the particles, the GP parameters and the next samples after the scenario."""
    run_updates(cur, fingerprint_scenario(), 20)
    digest = hashlib.sha256(cur.particles.tobytes())
    for gp in (cur.estimates.gp_return, cur.estimates.gp_cost):
        if gp is not None:
            digest.update(gp.raw.tobytes())
    digest.update(cur.sample(5).tobytes())
    return digest.hexdigest()[:16]


def fingerprint(name, params=None):
    cur = build(name, TOY_TASK, 3, {"num_particles": 30, "episodes_per_update": 10, "eps": 1.0, **(params or {})})
    found = state_digest(cur)
    assert not {"stuck_resets", "stuck_updates"} & set(cur.diagnostics())  # their metrics columns too
    return found


@pytest.mark.parametrize("name", sorted(PRE_GUARD_FINGERPRINTS))
def test_every_existing_preset_is_unchanged_bit_for_bit(name):
    assert fingerprint(name) == PRE_GUARD_FINGERPRINTS[name]


@pytest.mark.parametrize("name", sorted(REVISION_2_ABLATIONS))
def test_the_ablations_run_revision_2_with_the_guards_off(name):
    assert fingerprint(name, UNGUARDED) == REVISION_2_ABLATIONS[name]


def test_the_guarded_presets_are_their_base_plus_the_guards():
    """SCG revision 3 also takes the fast fits (GP hyper-parameter steps on 100 points). Its guards
    and NaiveSafeCURROT's, and the opt-in CURROT ones, compress only what the hyper-parameter steps
    see; scg_guarded and naive_safe_currot_guarded compress the GP targets (the loosened form)."""
    pairs = {"scg": ("scg@2", 100), "scg@3": ("scg@2", 100), "scg_guarded": ("scg@2", 100), "scg@4": ("scg@2", 100),
             "scg@5": ("scg@2", 100), "naive_safe_currot": ("naive_safe_currot@1", 0),
             "naive_safe_currot@3": ("naive_safe_currot@1", 0),
             "naive_safe_currot_guarded": ("naive_safe_currot@1", 0),
             "naive_safe_currot@2": ("naive_safe_currot@1", 0),
             "currot_guarded": ("currot", 0), "currot4cost_guarded": ("currot4cost", 0)}
    presets = set(PRE_GUARD_FINGERPRINTS) | set(REVISION_2_ABLATIONS) | set(pairs)
    assert presets >= set(CURROT_PRESETS) | set(SCG_PRESETS)
    for guarded, (base, fit_points) in pairs.items():
        for env in ("maze", "goal"):
            config, reference = (build(n, curriculum_task(env), 0).config for n in (guarded, base))
            assert (config.gp_robust_scale, config.stuck_patience, config.gp_fit_points) == (0.25, 10, fit_points)
            targets = guarded in ("scg_guarded", "naive_safe_currot_guarded")
            assert config.gp_robust_mode == ("targets" if targets else "hyperparameters")
            assert config.__class__(**{**vars(config), **UNGUARDED}) == reference
            patient = guarded in ("scg@5", "scg@4", "naive_safe_currot@3")  # left out again by SCG r6, NSCRT r4
            assert config.stuck_progress == (0.1 if patient else 0.0)
            assert (config.gp_fit_subset, config.direction_bisections) == (
                ("frontier", 6) if guarded == "scg@4" else ("strided", None))


# ---- issue 36: a retreat only when the learner is stuck (revisions 4, 5), frontier fits (revision 4) -----


def test_a_stuck_window_counts_as_improving_when_the_estimates_there_come_closer_or_accept_more():
    contexts = np.array([[1.0], [2.0], [3.0]])
    window = StuckWindow.opened(contexts, lambda x: -x[:, 0])  # shortfalls 1, 2, 3: mean 2, none accepted
    assert (window.shortfall, window.accepted) == (2.0, 0)
    assert window.improved(lambda x: -0.8 * x[:, 0], 0.1)  # mean shortfall 1.6: shrank by 20 %
    assert not window.improved(lambda x: -0.95 * x[:, 0], 0.1)  # by 5 %: no
    assert window.improved(lambda x: np.array([0.0, -5.0, -5.0]), 0.1)  # one accepted now, though further off
    assert not StuckWindow.opened(contexts[:0], lambda x: -x[:, 0]).improved(lambda x: x[:, 0], 0.1)


@pytest.mark.parametrize("name, retreats_while_improving",
                         [("scg@3", True), ("scg@4", False), ("scg@5", False), ("scg", True)])
def test_revision_5_waits_while_the_learner_improves_where_revision_3_retreats(name, retreats_while_improving):
    """Ten stuck updates (nothing movable, particles outside the box) under estimates that rise at the
    particles update by update: revision 3 (``scg@3``) retreats and undoes the particles'
    progress; revisions 4 and 5 see the shortfall shrink and wait. Revision 6 (``scg``) is revision
    3's behaviour again. Under estimates that stay put all retreat."""
    improving, flat = (make_curriculum(name, TOY_TASK, 0, SMALL) for _ in range(2))
    for cur in (improving, flat):
        cur.particles = np.full_like(cur.particles, 5.0)  # all outside the target box, nothing movable
    rising = iter([-1.0, -0.7])  # asked where the window opens, then at its end: the learner closed in
    improving.estimates = StubEstimates(lambda: next(rising))
    flat.estimates = StubEstimates(lambda: -1.0)
    none = np.zeros(len(improving.particles), dtype=bool)
    patience = improving.config.stuck_patience
    assert patience == 10
    assert [improving._stuck(improving.particles, none, True) for _ in range(patience)][-1] == retreats_while_improving
    assert improving.stuck_resets == int(retreats_while_improving)
    assert improving.stuck_waits == int(not retreats_while_improving)
    assert [flat._stuck(flat.particles, none, True) for _ in range(patience)] == [False] * (patience - 1) + [True]


class StubEstimates:
    """Estimates whose margin is the same everywhere, the value ``level()`` gives at each call."""

    def __init__(self, level):
        self.level = level

    def margin(self, points):
        return np.full(len(points), self.level())


def test_frontier_fits_take_the_points_where_the_last_estimate_is_nearest_the_threshold():
    contexts = np.linspace(0.0, 10.0, 30)[:, None] * np.ones((1, 3))
    success = (contexts[:, 0] < 5.0).astype(float)  # the frontier at 5
    cur = make_curriculum("scg@2", TOY_TASK, 0, {**SMALL, "gp_fit_points": 10, "gp_fit_subset": "frontier"})
    estimates = cur.estimates
    assert estimates._frontier_subset(estimates.gp_return, contexts, 0.6) is None  # no estimate yet: the stride
    estimates.gp_return.fit(contexts, success)
    chosen = estimates._frontier_subset(estimates.gp_return, contexts, 0.6)
    assert len(chosen) == 10 and np.all(np.diff(chosen) > 0)
    assert 4 <= success[chosen].sum() <= 6  # both sides of the estimate's frontier, half each
    assert np.sum(np.abs(contexts[chosen, 0] - 5.0) < 2.5) >= 8  # around it (the ends shrink toward the prior)
    strided = make_curriculum("scg@2", TOY_TASK, 0, {**SMALL, "gp_fit_points": 10}).estimates
    assert strided._frontier_subset(estimates.gp_return, contexts, 0.6) is None


#: sha256 prefixes as in ``fingerprint``, on 80 particles so that the GPs train on more than the 100
#: points their hyper-parameter steps take (the frontier subsets run). SCG revision 4 (now
#: ``scg@4``) and NaiveSafeCURROT revision 3 as their evidence runs ran them (commit
#: 4df9bf96, when revision 4 was ``scg``), SCG revision 5 and its NoPS as they were introduced (no
#: retreat comes due here, so revision 5 matches revision 3, as revision 6 does by its settings):
#: savings that keep results bit for bit must keep these.
FINGERPRINTS_80 = {"scg@4": "f38f810469916208", "naive_safe_currot@3": "86d6a0eaf3717d5c",
                   "scg@5": "a1a9bff12a96d55c", "scg": "a1a9bff12a96d55c", "scg@3": "a1a9bff12a96d55c",
                   "scg_nops": "07eddc1347526ead"}


def test_scg_at_2_reproduces_revision_2_bit_for_bit_as_scg_gated_did():
    """``scg@2`` is SCG revision 2: the fingerprint recorded before the guards existed, which the
    preset ``scg_gated`` reproduced; the old name still builds it, with a deprecation warning."""
    assert fingerprint("scg@2") == PRE_GUARD_FINGERPRINTS["scg@2"] == "5f14060c082d65ac"
    with pytest.warns(DeprecatedNameWarning, match="'scg_gated' is deprecated.*spell it scg@2"):
        legacy = make_curriculum("scg_gated", TOY_TASK, 3, {"num_particles": 30, "episodes_per_update": 10, "eps": 1.0})
    assert state_digest(legacy) == "5f14060c082d65ac"


@pytest.mark.parametrize("name", sorted(FINGERPRINTS_80))
def test_revisions_4_and_5_are_unchanged_bit_for_bit(name):
    cur = make_curriculum(name, TOY_TASK, 3, {"num_particles": 80, "episodes_per_update": 20, "eps": 1.0})
    assert state_digest(cur) == FINGERPRINTS_80[name]


@pytest.mark.parametrize("name", ["scg", "scg_nops", "naive_safe_currot"])
def test_the_sign_margin_agrees_with_the_margin_on_every_comparison_with_zero(name):
    """The scans ask the return GP only where the cost GP accepts: the signs must be the margin's,
    anywhere in the context space, and so must the values where it is >= 0 (to round-off: a GP
    mean over fewer rows is a matrix-vector product of another shape, which may round otherwise)."""
    cur = make_curriculum(name, TOY_TASK, 3, {"num_particles": 80, "episodes_per_update": 20, "eps": 1.0})
    run_updates(cur, fingerprint_scenario(), 20)
    points = np.random.default_rng(1).uniform(0.0, WIDTH, (4000, 3))
    exact = cur.estimates.margin(points)
    second = cur.estimates.gp_return  # asked after the cost GP, where there is one
    asked, predict = [], second.predict
    second.predict = lambda x, sq_dist=None: asked.append(len(x)) or predict(x, sq_dist)
    signed = cur.estimates.sign_margin(points)
    two_gps = cur.estimates.gp_cost is not None  # NaiveSafeCURROT has one GP, of R - C
    assert 0 < asked[0] < len(points) if two_gps else asked == [len(points)]
    for compare in (np.less, np.greater, np.greater_equal):
        assert np.array_equal(compare(exact, 0.0), compare(signed, 0.0))
    accepted = exact >= 0.0
    assert np.allclose(exact[accepted], signed[accepted], rtol=1e-12, atol=0) and 0 < accepted.sum() < len(points)
