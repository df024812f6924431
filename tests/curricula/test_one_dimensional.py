"""Every curriculum mechanism works on a one-dimensional context (a single difficulty knob).

The teacher here succeeds below a frontier that moves up by 0.3 per round, and every context above
1.0 costs, so each curriculum sees successes, failures and costs along the line. What is checked
is what a user needs: samples of shape (n, 1) inside the space after every round of updates, and a
state that round-trips to the same next samples.
"""

import numpy as np
import pytest

from safe_curricula import Box, ContextSpace, CurriculumTask, make_curriculum
from safe_curricula.curricula.base import EpisodeResult

TASK = CurriculumTask(space=ContextSpace(("goal",), Box((-1.5,), (1.5,))), target=Box((1.2,), (1.5,)), horizon=20,
                      obs_dim=2)
MECHANISMS = ["scg", "currot", "naive_safe_currot", "currot4cost", "spdl", "plr", "alp_gmm", "goal_gan", "default",
              "uniform"]


def episodes(contexts: np.ndarray, frontier: float) -> list[EpisodeResult]:
    return [EpisodeResult(context=c, success=bool(c[0] < frontier), learner_return=float(c[0] < frontier),
                          learner_cost=3.0 * float(c[0] > 1.0), length=20, observations=np.zeros((21, 2)),
                          rewards=np.zeros(20)) for c in contexts]


@pytest.mark.parametrize("name", MECHANISMS)
def test_a_curriculum_samples_learns_and_restores_on_a_line(name):
    curriculum = make_curriculum(name, TASK, seed=3)
    for round_ in range(12):
        contexts = curriculum.sample(40)
        assert contexts.shape == (40, 1) and np.all((contexts >= -1.5) & (contexts <= 1.5))
        for episode in episodes(contexts, frontier=-0.5 + 0.3 * round_):
            curriculum.observe(episode)
    restored = make_curriculum(name, TASK, seed=99)
    restored.load_state_dict(curriculum.state_dict())
    np.testing.assert_array_equal(restored.sample(16), curriculum.sample(16))
