import textwrap

import pytest

TINY = {"total_steps": 2400, "steps_per_iteration": 800, "eval_every": 1, "num_envs": 4,
        "eval_deterministic": False, "learner_params": {"steps_per_epoch": 800, "update_iters": 2}}


def write_study(path, curricula, seeds=(1,), total_steps=2400):
    overrides = dict(TINY, total_steps=total_steps)
    path.write_text(textwrap.dedent(f"""\
        description: tiny test grid
        env: maze
        seeds: {list(seeds)}
        curricula: {list(curricula)}
        overrides: {overrides}
        """))
    return path


@pytest.fixture
def tiny_study(tmp_path):
    return lambda name, curricula, **kw: write_study(tmp_path / f"{name}.yaml", curricula, **kw)
