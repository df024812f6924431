"""Every curriculum of the main comparison builds and updates on the highdim family (issue 37)."""

import numpy as np
import pytest

from safe_curricula.curricula import make_curriculum
from safe_curricula.envs.registry import curriculum_task

from baseline_support import episode, run_episodes

#: settings that make each method update within a few dozen episodes; the particle teachers run
#: their real settings (Safety-Maze's, eps scaled), the rest only faster schedules and smaller nets.
FAST = {
    "scg": {}, "currot": {}, "naive_safe_currot": {}, "currot4cost": {}, "default": {}, "uniform": {},
    "spdl": {"episodes_per_update": 20, "gtol": 1e-2, "xtol": 1e-2},
    "plr": {"value_train_interval": 64, "value_epochs": 1, "value_minibatches": 2, "value_hidden": (16,)},
    "alp_gmm": {"fit_rate": 40, "max_components": 3},
    "goal_gan": {"fit_rate": 8, "pretrain_samples": 64, "pretrain_iterations": 2, "train_iterations": 2,
                 "generator_hidden": (16,), "discriminator_hidden": (16,)},
}
EPISODES = 160
#: SPDL's trust-constr solve over the 170 parameters of a 17-D Gaussian takes tens of seconds an
#: update (the bench's table in the report): one update is enough to show it runs.
EPISODES_OF = {"spdl": 20}


def outcome(dim: int):
    """Success where the tolerance is wide (the easy contexts), a lava step now and then."""
    rng = np.random.default_rng(dim)

    def result(context: np.ndarray):
        success = bool(context[-1] > 2.5 or rng.random() < 0.2)
        steps = 4
        return episode(context, success=success, teacher_cost=0.25 * float(rng.random() < 0.2), learner_return=-3.0,
                       learner_discounted_return=-2.9, length=steps, observations=np.zeros((steps + 1, 2 * dim - 1)),
                       rewards=np.full(steps, -1.0))

    return result


def flat(state) -> list[np.ndarray]:
    if isinstance(state, dict):
        return [leaf for key in sorted(state) for leaf in flat(state[key])]
    if isinstance(state, (list, tuple)):
        return [leaf for item in state for leaf in flat(item)]
    return [np.asarray(state, dtype=object if isinstance(state, str) else None)]


def changed(before, after) -> bool:
    a, b = flat(before), flat(after)
    return len(a) != len(b) or any(x.shape != y.shape or not np.array_equal(x, y) for x, y in zip(a, b))


@pytest.mark.parametrize("dim", (5, 17))
@pytest.mark.parametrize("name", sorted(FAST))
def test_builds_samples_and_updates(name, dim):
    task = curriculum_task(f"highdim_d{dim}")
    curriculum = make_curriculum(name, task, 0, FAST[name])
    before = curriculum.state_dict()
    episodes = EPISODES_OF.get(name, EPISODES)
    samples = np.concatenate(run_episodes(curriculum, outcome(dim), episodes, batch=4))
    assert samples.shape == (episodes, dim) and task.space.bounds.contains(samples).all()
    after = np.asarray(curriculum.sample(16))
    assert after.shape == (16, dim) and task.space.bounds.contains(after).all()
    if name not in ("default", "uniform"):  # the two without state beyond their RNG
        assert changed(before, curriculum.state_dict())
    if hasattr(curriculum, "num_updates"):
        assert curriculum.num_updates >= 1


@pytest.mark.parametrize("name", ["scg", "currot", "naive_safe_currot", "currot4cost"])
def test_particle_teachers_take_the_maze_settings_with_eps_scaled(name):
    maze = make_curriculum(name, curriculum_task("maze"), 0).config
    d3 = make_curriculum(name, curriculum_task("highdim_d3"), 0).config
    d17 = make_curriculum(name, curriculum_task("highdim_d17"), 0).config
    assert d3 == maze  # d = 3 is the maze, settings included
    assert (d17.num_particles, d17.episodes_per_update) == (maze.num_particles, maze.episodes_per_update)
    widths = [18.0, 18.0] + [6.0] * 14 + [4.5]
    assert d17.eps == pytest.approx(maze.eps * sum(w * w for w in widths) / (18.0**2 * 2 + 4.5**2))
    assert d17.frontier_slack == pytest.approx(maze.frontier_slack * np.sqrt(d17.eps / maze.eps))
