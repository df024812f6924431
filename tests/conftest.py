import pytest

from safe_curricula.cli import main

#: A finished Safety-Maze run in seconds: two iterations of 800 steps, evaluated after each.
TINY_TRAIN = ["train", "--env", "maze", "--curriculum", "default", "--total-steps", "1600", "--num-envs", "4",
              "steps_per_iteration=800", "eval_every=1", "learner.steps_per_epoch=800", "learner.update_iters=1",
              "learner.hidden_sizes=[8]", "eval_deterministic=false", "--quiet"]


@pytest.fixture(scope="module")
def train_tiny(tmp_path_factory):
    """``train_tiny(seed, *extra_args)``: the run directory of a tiny finished run through the CLI."""
    def train(seed, *extra):
        out = tmp_path_factory.mktemp("runs")
        assert main([*TINY_TRAIN, "--seed", str(seed), *extra, "--out", str(out)]) == 0
        [run_dir] = out.iterdir()
        return run_dir
    return train
