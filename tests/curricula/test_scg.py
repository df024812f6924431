"""SCG semantics: presets and defaults, phase transitions, annealing, cost constraint, resume."""

from dataclasses import replace

import numpy as np
import pytest
from particle_support import TOY_TASK, always, assert_plain_state, entries, run_updates, untimed_state

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.currot import CurrotConfig
from safe_curricula.curricula.particles import ParticleCurriculum, Phase
from safe_curricula.curricula.particles import teacher as teacher_module
from safe_curricula.curricula.particles.exploration import base_probabilities, noise_scales, primary_weight
from safe_curricula.curricula.scg import SCG_PRESETS, SCGConfig
from safe_curricula.envs.registry import curriculum_task

PUSH_TASK = curriculum_task("push")


def toy_scg(seed=0, **overrides) -> ParticleCurriculum:
    fields = dict(num_particles=20, episodes_per_update=10, eps=2.0, delta_c=0.25, alpha=1.0)
    return ParticleCurriculum(TOY_TASK, seed, SCGConfig(**{**fields, **overrides}))


# ---- configuration --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, ps, pp, alpha",
    [("scg", True, True, 0.75), ("scg_noann", True, True, 1.0), ("scg_nopp", True, False, 1.0),
     ("scg_nops", False, True, 1.0), ("scg_noppps", False, False, 1.0)],
)
def test_presets_are_the_papers_ablations(name, ps, pp, alpha):
    cur = make_curriculum(name, PUSH_TASK, 0)
    cfg = cur.config
    assert (cfg.prioritise_safety, cfg.prioritise_performance, cfg.alpha) == (ps, pp, alpha)
    assert (cfg.num_particles, cfg.episodes_per_update, cfg.eps, cfg.delta, cfg.delta_c) == (100, 40, 0.25, 0.6, 1.0)
    expected_start = Phase.COST if ps else (Phase.RETURN if pp else Phase.FINAL)
    assert cur.phase is expected_start and cur.estimates.gp_cost is not None and cur.estimates.gp_return is not None


def test_maze_defaults_and_sensitivity_overrides():
    maze = make_curriculum("scg", curriculum_task("maze"), 0)
    cfg = maze.config
    assert (cfg.num_particles, cfg.episodes_per_update, cfg.eps, cfg.delta_c, cfg.alpha) == (200, 40, 1.25, 0.25, 1.0)
    assert (cfg.cost_annealing_steps, cfg.return_annealing_steps, cfg.max_reuse) == (10, 10, 1)
    tuned = make_curriculum("scg", PUSH_TASK, 0, {"alpha": 0.5, "cost_annealing_steps": 20, "delta_c": 2.0})
    assert (tuned.rules.alpha, tuned.rules.cost_annealing_steps, tuned.rules.delta_c) == (0.5, 20, 2.0)
    assert set(SCG_PRESETS) == {"scg", "scg_exact", "scg_reference", "scg_nops", "scg_nopp", "scg_noppps", "scg_noann"}
    for env in ("maze", "goal"):  # revision 6 is revision 3's behaviour; revision 5 added the patient retreat,
        task = curriculum_task(env)  # revision 4 the frontier fits and the coarse scan too
        r6, r5, r4, r3 = (make_curriculum(name, task, 0).config for name in ("scg", "scg@5", "scg@4", "scg@3"))
        assert r6 == r3 and r5.stuck_progress == 0.1 and replace(r5, stuck_progress=r3.stuck_progress) == r3
        changed = {"gp_fit_subset": "frontier", "direction_bisections": 6, "frontier_bisections": 12}
        assert {key: getattr(r4, key) for key in changed} == changed and replace(r4, **{k: getattr(r5, k) for k in changed}) == r5


#: spec §2.11 / experiments.md §3.2: n, B, eps, alpha, D-tilde, jitter half-width, min_std
SPEC_TABLE = {
    "maze": (200, 40, 1.25, 1.0, 0.25, (0.018, 0.018, 0.0045), 0.00625),
    "goal": (100, 20, 0.5, 1.0, 1.0, (0.003, 0.003, 0.0005), 0.0025),
    "goal_noconflict": (100, 20, 0.3, 1.0, 1.0, (0.003, 0.003, 0.0005), 0.0015),
    "passage": (100, 20, 0.5, 0.75, 1.0, (0.003, 0.003, 0.0005), 0.0025),
    "push": (100, 40, 0.25, 0.75, 1.0, (0.004, 0.004, 0.0005), 0.00125),
}


@pytest.mark.parametrize("env", sorted(SPEC_TABLE))
def test_per_env_defaults_follow_the_spec_table(env):
    n, batch, eps, alpha, delta_c, jitter, min_std = SPEC_TABLE[env]
    cur = make_curriculum("scg", curriculum_task(env), 0)
    cfg = cur.config
    assert (cfg.num_particles, cfg.episodes_per_update, cfg.eps) == (n, batch, eps)
    assert (cfg.alpha, cfg.delta_c) == (alpha, delta_c)
    np.testing.assert_allclose(cur._jitter, jitter)
    assert cur._min_std == pytest.approx(min_std)
    assert np.all(curriculum_task(env).initial_particles_box.contains(cur.particles))
    currot = make_curriculum("currot", curriculum_task(env), 0).config
    assert currot.eps == (0.5 if env == "goal_noconflict" else eps)  # NoConflict plots SCG at 0.3


def test_annealing_weights_match_the_reference_values():
    rules = make_curriculum("scg", PUSH_TASK, 0).rules
    cost = [primary_weight(Phase.COST, rules, k) for k in range(13)]
    ret = [primary_weight(Phase.RETURN, rules, k) for k in range(13)]
    np.testing.assert_allclose(cost, [1.0 - 0.025 * k for k in range(11)] + [0.75, 0.75])
    np.testing.assert_allclose(ret, [0.75 + 0.025 * k for k in range(11)] + [1.0, 1.0])
    flat = make_curriculum("scg_noann", PUSH_TASK, 0).rules
    assert all(primary_weight(p, flat, k) == 1.0 for p in (Phase.COST, Phase.RETURN) for k in range(12))


def test_cost_phase_resampling_mixes_cost_and_return_weights():
    rules = toy_scg(alpha=0.75).rules
    # P1 order: cost descending; the lower-cost half is entries 2.. with boundary cost 2.0
    buffer = entries([0.0, 0.0, 0.2, 0.6, 1.0], [3.0, 2.0, 1.0, 0.5, 0.0])
    probs = base_probabilities(buffer, Phase.COST, rules, weight=0.75)
    p_cost = np.array([1.0, 1.5, 2.0]) / 4.5  # BC[off-1] - BC[j]
    p_return = np.array([0.0, 0.4, 0.8]) / 1.2  # Br[j] - min Br
    np.testing.assert_allclose(probs, 0.75 * p_cost + 0.25 * p_return)


def test_noise_scales_follow_the_phase_and_guard_degenerate_denominators():
    rules = toy_scg().rules
    buffer = entries([0.0, 0.3, 1.0], [1.0, 0.25, 0.0])
    np.testing.assert_allclose(noise_scales(buffer, Phase.COST, rules, 0.0, 1.0), [0.75 / (0.75 + 1e-4), 0, 0])
    np.testing.assert_allclose(noise_scales(buffer, Phase.RETURN, rules, 0.0, 1.0), [1.0, 0.5, 0.0])
    # every cost ever seen within the threshold, or every return above it: no division by <= 0
    np.testing.assert_array_equal(noise_scales(buffer, Phase.COST, rules, 0.0, 0.25 - 1e-4), 0.0)
    np.testing.assert_array_equal(noise_scales(buffer, Phase.FINAL, rules, 0.6, 1.0), 0.0)


# ---- phases ---------------------------------------------------------------------------------


def improving_outcome(seed):
    """Success probability and safety improve over calls, so every phase transition happens."""
    rng = np.random.default_rng(seed)
    calls = [0]

    def outcome(contexts):
        calls[0] += 1
        progress = min(1.0, calls[0] / 15)
        success = rng.random(len(contexts)) < 0.2 + 0.8 * progress
        unsafe = rng.random(len(contexts)) < 0.9 * (1 - progress)
        return success.astype(float), np.where(unsafe, rng.choice([0.5, 1.0], len(contexts)), 0.0)

    return outcome


@pytest.mark.parametrize("ps, pp", [(True, True), (True, False), (False, True)])
def test_phase_changes_exactly_when_the_old_median_crosses_and_never_goes_back(ps, pp):
    cur = toy_scg(prioritise_safety=ps, prioritise_performance=pp, alpha=0.75)
    history = []

    def record(c):
        history.append((c.phase, c.buffer))

    run_updates(cur, improving_outcome(3), 25, hook=record)
    history.append((cur.phase, cur.buffer))
    for (phase, buffer), (next_phase, _) in zip(history, history[1:]):
        median = len(buffer) // 2
        if phase is Phase.COST:
            crossed = buffer.costs[median] < 0.25
        elif phase is Phase.RETURN:
            crossed = buffer.returns[median] > 0.6
        else:
            crossed = False
        assert next_phase is (cur.rules.next_phase(phase) if crossed else phase)
    phases = [int(p) for p, _ in history]
    assert phases == sorted(phases) and phases[-1] == int(Phase.FINAL)


def test_buffer_invariants_in_the_prioritising_phases():
    cur = toy_scg(alpha=0.75)
    sizes = []
    run_updates(cur, improving_outcome(4), 12, hook=lambda c: sizes.append((c.phase, len(c.buffer))))
    assert sizes[1][1] == 10  # after the first update the buffer holds exactly one batch
    prioritising = [s for p, s in sizes if p is not Phase.FINAL]
    assert prioritising == sorted(prioritising) and max(s for _, s in sizes) <= 20


def test_cost_phase_counts_annealing_updates():
    cur = toy_scg(alpha=0.75, cost_annealing_steps=4)
    run_updates(cur, always(0.0, 1.0), 3)  # costly: P1 never ends
    assert cur.phase is Phase.COST and cur.updates_in_phase[Phase.COST] == 3
    assert cur.diagnostics()["annealing_weight"] == pytest.approx(1.0 - 0.25 * 3 / 4)


# ---- particle movement ----------------------------------------------------------------------


def test_all_success_at_no_cost_reaches_the_target():
    cur = toy_scg()
    run_updates(cur, always(1.0, 0.0), 40)
    assert cur.phase is Phase.FINAL
    assert np.all(TOY_TASK.target.contains(cur.particles))
    np.testing.assert_allclose(cur.particles.mean(0), 9.0, atol=0.4)


def test_without_prioritising_phases_failures_leave_particles_exactly_in_place():
    cur = toy_scg(prioritise_safety=False, prioritise_performance=False)
    start = cur.particles.copy()
    run_updates(cur, always(0.0, 0.0), 5)
    # the placeholder entry is never resampled from (D2): no update of the particles at all
    assert np.array_equal(cur.particles, start) and len(cur.buffer.real()) == 0
    assert len(cur.failures) == 20  # the GPs still learn from the failures, never from the placeholder
    assert cur.estimates.gp_cost.state_dict()["targets"].shape == (20,)
    assert np.all(np.isfinite(cur.estimates.gp_cost.state_dict()["targets"]))


def lava_band(contexts):
    """Always successful, but costly while crossing the band 3 <= x <= 7 toward the target."""
    cost = ((contexts[:, 0] >= 3.0) & (contexts[:, 0] <= 7.0)).astype(float)
    return np.ones(len(contexts)), cost


def test_interpolated_particles_meet_the_cost_estimate(monkeypatch):
    real_interpolate = teacher_module.interpolate
    checked = []

    def checking(particles, displacement, movable, margin, eps, *args):
        moved = real_interpolate(particles, displacement, movable, margin, eps, *args)
        checked.append(movable.sum())
        assert np.all(scg.estimates.gp_cost.predict(moved[movable]) <= 0.25 + 1e-9)
        assert np.all(scg.estimates.gp_return.predict(moved[movable]) >= 0.6 - 1e-9)
        return moved

    monkeypatch.setattr(teacher_module, "interpolate", checking)
    scg = toy_scg(eps=0.5)
    run_updates(scg, lava_band, 15)
    assert sum(checked) > 0


def test_cost_constraint_holds_scg_back_at_a_costly_band_that_currot_crosses():
    scg = toy_scg(eps=0.5)
    currot = ParticleCurriculum(TOY_TASK, 0, CurrotConfig(num_particles=20, episodes_per_update=10, eps=0.5))
    beyond = {"scg": [], "currot": []}
    for _ in range(15):
        for name, cur in (("scg", scg), ("currot", currot)):
            run_updates(cur, lava_band, 1)
            beyond[name].append(np.mean(cur.particles[:, 0] >= 3.0))
    # the cost-blind CURROT walks into the band; SCG is held back until the GP forgets it
    assert np.mean(beyond["scg"]) < np.mean(beyond["currot"]) - 0.2
    assert currot.particles[:, 0].max() > 9.0


# ---- state ----------------------------------------------------------------------------------


def test_resumed_scg_continues_identically():
    original = toy_scg(alpha=0.75)
    run_updates(original, improving_outcome(5), 5)
    state = original.state_dict()
    assert_plain_state(state)
    resumed = toy_scg(seed=7, alpha=0.75)
    resumed.load_state_dict(state)
    for cur in (original, resumed):
        run_updates(cur, improving_outcome(6), 6)
    assert np.array_equal(original.particles, resumed.particles)
    np.testing.assert_equal(untimed_state(original), untimed_state(resumed))


@pytest.mark.parametrize("name", sorted(SCG_PRESETS) + ["currot", "currot4cost", "naive_safe_currot"])
def test_every_preset_runs_on_maze(name):
    cur = make_curriculum(name, curriculum_task("maze"), 0, {"num_particles": 60, "episodes_per_update": 20})
    rng = np.random.default_rng(0)
    run_updates(cur, lambda c: (rng.random(len(c)) < 0.5, rng.choice([0.0, 0.25], len(c))), 3)
    assert cur.num_updates == 3
    assert np.all(curriculum_task("maze").space.bounds.contains(cur.sample(100)))
