"""The public API, imported from the top level only: renaming or dropping a public name fails here."""

import numpy as np
import pytest

import safe_curricula
from safe_curricula import (Box, ContextSpace, Curriculum, CurriculumTask, EpisodeResult, curriculum_names,
                            get_env_spec, make_curriculum, register_curriculum)

PUBLIC = {
    "Box", "ContextSpace", "Curriculum", "CurriculumTask", "CurriculumWrapper", "EnvContractError", "EnvSpec",
    "EpisodeResult", "VectorCurriculumWrapper", "curriculum_names", "get_env_spec", "make_curriculum",
    "register_curriculum", "register_env", "train",
}

SPACE = ContextSpace(("distance", "tolerance"), Box((0.0, 0.1), (8.0, 1.1)))
TARGET = Box((7.0, 0.1), (8.0, 0.2))


def test_the_public_names_are_exactly_these_and_all_resolve():
    assert set(safe_curricula.__all__) == PUBLIC
    for name in PUBLIC:
        assert getattr(safe_curricula, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'make_curiculum'"):
        safe_curricula.make_curiculum  # noqa: B018 - a typo is an AttributeError, not a silent None


def test_a_task_from_a_context_box_and_a_target_box_alone_derives_the_rest():
    task = CurriculumTask(space=SPACE, target=TARGET)
    assert task.initial_particles_box == SPACE.bounds  # particles start everywhere
    assert task.initial_gaussian_mean == pytest.approx((4.0, 0.6))  # centre of the initial box
    assert task.initial_gaussian_std == pytest.approx((2.0, 0.25))  # a quarter of the context box's width
    assert (task.name, task.obs_dim, task.horizon, task.gamma) == ("custom", None, 1000, 0.99)


@pytest.mark.parametrize("fields, message", [
    ({"target": Box((7.0, 0.1), (9.0, 0.2))}, "must be a box inside the context space"),
    ({"target": Box((7.0,), (8.0,))}, "must be a box inside the context space"),
    ({"space": ContextSpace(("a", "b"), Box((0.0, 1.0), (1.0, 1.0)))}, "positive width in every dimension"),
    ({"initial_gaussian_std": (1.0,)}, "must have 2 values"),
])
def test_a_task_that_does_not_fit_its_box_is_refused(fields, message):
    with pytest.raises(ValueError, match=message):
        CurriculumTask(**{"space": SPACE, "target": TARGET, **fields})


def test_an_episode_result_from_context_return_cost_and_success_alone():
    episode = EpisodeResult(context=[7.5, 0.15], learner_return=-12.0, learner_cost=2.0, success=True)
    assert episode.context.tolist() == [7.5, 0.15]
    assert (episode.teacher_return, episode.teacher_cost) == (1.0, 2.0)  # success indicator, the cost
    assert (episode.learner_discounted_return, episode.learner_discounted_cost) == (-12.0, 2.0)
    assert (episode.length, episode.truncated) == (0, False)


def test_particle_teachers_on_a_user_task_scale_with_the_box_and_built_in_envs_keep_the_paper_values():
    scg = make_curriculum("scg", CurriculumTask(space=SPACE, target=TARGET), seed=0).config
    assert scg.eps == pytest.approx((8.0**2 + 1.0**2) / 128)  # RMS step of 1/8 of the box diagonal
    assert (scg.num_particles, scg.episodes_per_update, scg.delta_c, scg.alpha) == (100, 20, 1.0, 0.75)
    wide = CurriculumTask(space=ContextSpace(tuple("abcdefg"), Box((0.0,) * 7, (1.0,) * 7)), target=Box((0.9,) * 7, (1.0,) * 7))
    assert make_curriculum("currot", wide, seed=0).config.num_particles == 300
    push = make_curriculum("scg", get_env_spec("push").task, seed=0).config
    assert (push.eps, push.num_particles, push.episodes_per_update, push.alpha) == (0.25, 100, 40, 0.75)
    assert make_curriculum("scg", get_env_spec("maze").task, seed=0).config.eps == 1.25


def test_every_curriculum_runs_on_a_user_task():
    task = CurriculumTask(space=SPACE, target=TARGET, obs_dim=4)
    for name in curriculum_names():
        params = {"context": [7.5, 0.15]} if name == "fixed" else {}
        curriculum = make_curriculum(name, task, seed=0, params=params)
        contexts = curriculum.sample(5)
        assert contexts.shape == (5, 2) and np.all(SPACE.bounds.contains(contexts)), name
        curriculum.observe(EpisodeResult(context=contexts[0], learner_return=-1.0, learner_cost=0.0, success=False,
                                         observations=np.zeros((3, 4)), rewards=np.zeros(2), length=2))


def test_plr_without_an_observation_size_says_what_it_needs():
    with pytest.raises(Exception, match="needs the task.s obs_dim"):
        make_curriculum("plr", CurriculumTask(space=SPACE, target=TARGET), seed=0)


def test_a_registered_curriculum_is_made_by_name():
    @register_curriculum("api_test_corner", "always the target's low corner")
    def build(task, seed, params):
        return Corner(task, seed)

    class Corner(Curriculum):
        def sample(self, n):
            return np.tile(self.task.target.low_array, (n, 1))

    assert "api_test_corner" in curriculum_names()
    corner = make_curriculum("api_test_corner", CurriculumTask(space=SPACE, target=TARGET), seed=0)
    assert corner.sample(2).tolist() == [[7.0, 0.1], [7.0, 0.1]]
