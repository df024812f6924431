"""CURROT family semantics: buffer phases, final-phase updates, particle movement, resume."""

import numpy as np
import pytest
from particle_support import TOY_TASK, always, assert_plain_state, entries, episode, run_updates, untimed_state

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.currot import CurrotConfig
from safe_curricula.curricula.particles import Entries, ParticleCurriculum, Phase, SignalRules
from safe_curricula.curricula.particles import teacher as teacher_module
from safe_curricula.curricula.particles.buffers import final_update, median_admission
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.errors import ConfigError

RETURN_RULES = SignalRules(delta=0.6, delta_c=None, priority_phases=(Phase.RETURN,))
COST_RULES = SignalRules(delta=None, delta_c=0.25, priority_phases=(Phase.COST,))


def toy(constrain="return", **overrides) -> ParticleCurriculum:
    fields = dict(num_particles=20, episodes_per_update=10, eps=2.0, constrain=constrain)
    return ParticleCurriculum(TOY_TASK, 0, CurrotConfig(**{**fields, **overrides}))


# ---- median admission (P2 rule; P1 is its mirror image) -------------------------------------


def test_first_batch_replaces_the_dummy():
    result = median_admission(Entries.dummy(3), entries([0, 1, 0], [0, 0, 0]), Phase.RETURN, RETURN_RULES, 10)
    assert len(result.buffer) == 3 and np.all(np.isfinite(result.buffer.returns))
    assert not result.failed.any() and not result.phase_done


def test_admission_keeps_entries_at_least_the_median_and_never_shrinks():
    buffer = entries([0.0, 0.1, 0.2, 0.3, 0.4], [0] * 5)  # median 0.2
    batch = entries([0.2, 0.5, 0.1], [0] * 3)
    result = median_admission(buffer, batch, Phase.RETURN, RETURN_RULES, 10)
    # accepted 0.2 and 0.5 (>= median), dropped the two lowest old entries
    np.testing.assert_array_equal(result.buffer.returns, [0.2, 0.2, 0.3, 0.4, 0.5])
    np.testing.assert_array_equal(result.failed, [False, False, True])


def test_admission_truncates_to_capacity_and_reports_the_cut_batch_entries():
    buffer = entries([0.0, 0.0, 0.9, 0.9], [0] * 4)  # median 0.9
    batch = entries([0.9, 1.0, 0.95, 0.92], [0] * 4)
    result = median_admission(buffer, batch, Phase.RETURN, RETURN_RULES, 4)
    np.testing.assert_array_equal(result.buffer.returns, [0.9, 0.92, 0.95, 1.0])
    assert len(result.buffer) == 4
    # candidate: 4 batch + old[3:] = [0.9 (old)]; the stable sort keeps batch 0.9 first, so it is cut
    np.testing.assert_array_equal(result.failed, [True, False, False, False])


@pytest.mark.parametrize("median, done", [(0.6, False), (0.61, True), (1.0, True), (0.0, False)])
def test_return_phase_ends_exactly_when_the_old_median_exceeds_delta(median, done):
    buffer = entries([0.0, 0.0, median, 1.0, 1.0], [0] * 5)
    result = median_admission(buffer, entries([0.0], [0.0]), Phase.RETURN, RETURN_RULES, 10)
    assert result.phase_done is done


@pytest.mark.parametrize("median, done", [(0.25, False), (0.2, True), (0.0, True), (1.0, False)])
def test_cost_phase_ends_exactly_when_the_old_median_is_below_delta_c(median, done):
    buffer = entries([0] * 5, [2.0, 1.0, median, 0.0, 0.0])
    result = median_admission(buffer, entries([0.0], [5.0]), Phase.COST, COST_RULES, 10)
    assert result.phase_done is done
    assert np.all(np.diff(result.buffer.costs) <= 0)  # P1 order: cost descending


# ---- final phase --------------------------------------------------------------------------


def test_final_phase_without_successes_leaves_the_buffer_unchanged():
    buffer = entries([1.0, 1.0], [0, 0])
    result = final_update(buffer, entries([0.0, 0.5], [0, 0]), np.zeros((2, 3)), RETURN_RULES, 4, 1)
    assert result.buffer is buffer and result.failed.all()


def test_full_clean_buffer_is_reassigned_optimally_and_keeps_n_entries():
    rng = np.random.default_rng(0)
    buffer = entries(np.ones(4), np.zeros(4), rng.uniform(size=(4, 3)))
    targets = rng.uniform(size=(4, 3)) + 5.0
    batch = entries([1.0, 0.0, 1.0], [0, 0, 0], targets[:3] + 0.01)  # two successes right at targets
    result = final_update(buffer, batch, targets, RETURN_RULES, 4, 1)
    assert len(result.buffer) == 4
    # both near-target successes are selected; the unsuccessful one is failed
    assert any(np.allclose(row, targets[0] + 0.01) for row in result.buffer.contexts)
    assert any(np.allclose(row, targets[2] + 0.01) for row in result.buffer.contexts)
    np.testing.assert_array_equal(result.failed, [False, True, False])


def test_replacement_removes_only_bad_entries_worst_cost_excess_first():
    rules = SignalRules(delta=0.6, delta_c=0.25, priority_phases=())
    # safe success, unsafe high-return entry, safe failure; one new success
    buffer = entries([1.0, 1.0, 0.0], [0.0, 5.0, 0.0])
    result = final_update(buffer, entries([1.0], [0.0], [[9, 9, 9]]), np.zeros((5, 3)), rules, 5, 1)
    np.testing.assert_array_equal(result.buffer.returns, [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(result.buffer.costs, [0.0, 0.0, 0.0])  # the unsafe one left (D4)


def test_currot4cost_replacement_removes_the_highest_cost_entries():
    buffer = entries([0, 0, 0], [3.0, 2.0, 0.0])
    result = final_update(buffer, entries([0.0], [0.0]), np.zeros((5, 3)), COST_RULES, 5, 1)
    np.testing.assert_array_equal(np.sort(result.buffer.costs), [0.0, 0.0, 2.0])  # D6 fixed


def test_successes_cut_by_truncation_are_reported_failed():
    result = final_update(Entries.dummy(3), entries(np.ones(5), np.zeros(5)), np.zeros((4, 3)), RETURN_RULES, 4, 1)
    assert len(result.buffer) == 4
    np.testing.assert_array_equal(result.failed, [False] * 4 + [True])  # D7 fixed


# ---- whole curriculum ---------------------------------------------------------------------


def test_samples_are_jittered_particles_inside_the_box():
    cur = toy()
    samples = cur.sample(500)
    nearest = np.min(np.abs(samples[:, None, :] - cur.particles[None]).max(-1), axis=1)
    assert np.all(nearest <= 1e-3 * 10 + 1e-12)
    assert np.all(TOY_TASK.space.bounds.contains(samples))


@pytest.mark.parametrize("constrain", ["return", "cost"])
def test_all_success_at_no_cost_moves_particles_onto_the_target(constrain):
    cur = toy(constrain)
    run_updates(cur, always(1.0, 0.0), 40)
    assert cur.phase is Phase.FINAL
    assert np.all(TOY_TASK.target.contains(cur.particles))
    np.testing.assert_allclose(cur.particles.mean(0), 9.0, atol=0.4)
    assert np.all(cur.particles.std(0) > 0.3)  # spread over the target, not collapsed


def test_every_update_respects_the_step_budget():
    cur = toy(eps=0.5)
    steps = []

    def record(c):
        steps.append(c.particles.copy())

    run_updates(cur, always(1.0, 0.0), 12, hook=record)
    for before, after in zip(steps[2:], steps[3:]):
        # in the final phase all particles are satisfied: no reset, only the budgeted move
        assert 0.5 * np.mean(np.sum((after - before) ** 2, axis=1)) <= 0.5 + 1e-9


def test_all_failures_never_move_particles_toward_the_target(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("interpolation must not run when nothing succeeds")

    monkeypatch.setattr(teacher_module, "interpolate", forbidden)
    cur = toy()
    run_updates(cur, always(0.0, 0.0), 10)
    assert cur.phase is Phase.RETURN
    assert not np.any(TOY_TASK.target.contains(cur.particles))


def test_naive_safe_currot_counts_a_costly_success_as_failure():
    cur = make_curriculum("naive_safe_currot", curriculum_task("maze"), 0)
    for _ in range(cur.config.episodes_per_update):
        cur.observe(episode(np.zeros(3), 1.0, 0.5))
    np.testing.assert_array_equal(cur.buffer.returns, 0.5)  # R - 1.0 * C


def test_presets_and_per_env_defaults():
    maze = curriculum_task("maze")
    cur = make_curriculum("currot", maze, 0)
    assert (cur.config.num_particles, cur.config.episodes_per_update, cur.config.eps) == (200, 40, 1.25)
    assert cur.rules.delta == 0.6 and cur.rules.delta_c is None and cur.estimates.gp_cost is None
    cost = make_curriculum("currot4cost", maze, 0)
    assert cost.rules.delta is None and cost.rules.delta_c == 0.25 and cost.phase is Phase.COST
    assert make_curriculum("currot", maze, 0, {"eps": 0.3}).config.eps == 0.3
    with pytest.raises(ConfigError, match="eps"):
        make_curriculum("currot", maze, 0, {"eps": -1})
    with pytest.raises(ConfigError, match="cost_penalty"):
        make_curriculum("currot4cost", maze, 0, {"cost_penalty": 1.0})
    # a task without a per-env preset (a user's) gets defaults scaled to its box (task_defaults.py)
    toy_default = make_curriculum("currot", TOY_TASK, 0).config
    assert toy_default.eps == pytest.approx(3 * 10.0**2 / 128)


def test_diagnostics_expose_phase_thresholds_fill_and_particles():
    cur = toy()
    run_updates(cur, always(1.0, 0.0), 2)
    info = cur.diagnostics()
    assert info["phase"] == int(Phase.FINAL) and info["delta"] == 0.6
    assert info["buffer_fill"] == pytest.approx(len(cur.buffer) / 20)
    assert isinstance(info["particles"], np.ndarray) and info["particles"].shape == (20, 3)
    hp = cur.estimates.gp_return.hyperparameters
    np.testing.assert_array_equal(info["gp_return_hyperparameters"], [hp.lengthscale, hp.outputscale, hp.noise])
    assert "gp_cost_hyperparameters" not in info  # CURROT has no cost GP
    arrays = {"particles", "gp_return_hyperparameters"}
    assert all(np.isscalar(v) for k, v in info.items() if k not in arrays)


@pytest.mark.parametrize("constrain", ["return", "cost"])
def test_scalar_diagnostics_keep_their_columns_through_all_phases(constrain):
    cur = toy(constrain)
    columns = {k for k, v in cur.diagnostics().items() if np.isscalar(v)}
    run_updates(cur, always(1.0, 0.0), 3)
    assert cur.phase is Phase.FINAL
    assert {k for k, v in cur.diagnostics().items() if np.isscalar(v)} == columns


def mixed_outcome(seed):
    rng = np.random.default_rng(seed)

    def outcome(contexts):
        success = rng.random(len(contexts)) < 0.7
        cost = rng.choice([0.0, 0.25, 0.5], size=len(contexts), p=[0.6, 0.2, 0.2])
        return success.astype(float), cost

    return outcome


@pytest.mark.parametrize("constrain", ["return", "cost"])
def test_resumed_curriculum_continues_identically(tmp_path, constrain):
    from safe_curricula.experiment.checkpoint import load_checkpoint, save_checkpoint

    original = toy(constrain)
    run_updates(original, mixed_outcome(1), 4)
    original.observe(episode(np.ones(3), 1.0, 0.0))  # a half-filled batch is part of the state
    state = original.state_dict()
    assert_plain_state(state)
    save_checkpoint(tmp_path, {"curriculum": state})
    resumed = toy(constrain, eps=2.0)
    resumed.rng = np.random.default_rng(999)
    resumed.load_state_dict(load_checkpoint(tmp_path)["curriculum"])
    for cur in (original, resumed):
        run_updates(cur, mixed_outcome(2), 4)
    assert np.array_equal(original.particles, resumed.particles)
    assert np.array_equal(original.sample(50), resumed.sample(50))
    np.testing.assert_equal(untimed_state(original), untimed_state(resumed))


def test_sinkhorn_displacements_also_reach_the_target():
    cur = toy(sinkhorn_reg=1.0)
    run_updates(cur, always(1.0, 0.0), 30)
    assert np.mean(TOY_TASK.target.contains(cur.particles)) > 0.9
