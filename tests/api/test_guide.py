"""The guide's own curriculum (docs/guide.md §3) runs as written and resumes from its state."""

import re
from pathlib import Path

import numpy as np

from safe_curricula import Box, ContextSpace, CurriculumTask, EpisodeResult, make_curriculum

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guide.md"


def test_the_guide_s_curriculum_registers_samples_learns_and_round_trips():
    section = GUIDE.read_text().split("## 3. Add your own curriculum")[1].split("## 4.")[0]
    [code] = [block for block in re.findall(r"```python\n(.*?)```", section, re.S) if "register_curriculum(" in block]
    exec(compile(code, str(GUIDE), "exec"), {})
    task = CurriculumTask(space=ContextSpace(("x", "y"), Box((0.0, 0.0), (4.0, 4.0))), target=Box((3.0, 3.0), (4.0, 4.0)))
    curriculum = make_curriculum("near_target", task, seed=0, params={"width": 0.5})
    for context in curriculum.sample(10):
        curriculum.observe(EpisodeResult(context=context, learner_return=0.0, learner_cost=0.0, success=True))
    twin = make_curriculum("near_target", task, seed=1, params={"width": 0.5})
    twin.load_state_dict(curriculum.state_dict())
    np.testing.assert_array_equal(twin.sample(3), curriculum.sample(3))
    assert np.all(task.space.bounds.contains(curriculum.sample(50)))
