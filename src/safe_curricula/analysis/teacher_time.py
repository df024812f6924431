"""Where a real run's teacher time went: per-update times from the stage clock it logged.

A particle teacher logs its cumulative wall time per update stage (``curriculum_time_<stage>_s``)
and its update count (``curriculum_num_updates``) every iteration (its ``StageClock``). An
iteration's growth of both gives its updates' mean time per stage; over the iterations that had
an update, their median is the typical update of the run, in the run's own state and under the
run's own load. That is the figure the teacher's speed target is about, and the one a bench must
reproduce to be trusted.
"""

from __future__ import annotations

import re

import numpy as np

from safe_curricula.analysis.load import Run

UPDATES_COLUMN = "curriculum_num_updates"
STAGE_COLUMN = re.compile(r"curriculum_time_(\w+)_s")


def per_update_times(run: Run) -> dict[str, np.ndarray] | None:
    """Per iteration with updates: mean ms per update in total (``"update"``) and per stage.

    None for a run whose teacher logged no stage clock (not a particle teacher, or a run older
    than the clock).
    """
    stages = {match.group(1): column for column in run.metrics.columns if (match := STAGE_COLUMN.fullmatch(column))}
    if not stages or UPDATES_COLUMN not in run.metrics:
        return None
    updates = np.diff(run.metrics[UPDATES_COLUMN].to_numpy(dtype=float), prepend=0.0)
    had = updates > 0
    times = {stage: 1e3 * np.diff(run.metrics[column].to_numpy(dtype=float), prepend=0.0)[had] / updates[had]
             for stage, column in stages.items()}
    return {"update": np.sum(list(times.values()), axis=0), **times}


def mean_update_ms(run: Run) -> float:
    """The run's curriculum time over its teacher updates (the loop's timer: sampling and observing too).

    Works for runs older than the stage clock too, which is why earlier revisions are compared by it.
    """
    return 1e3 * run.summary["time_breakdown_s"]["curriculum"] / float(run.metrics[UPDATES_COLUMN].iloc[-1])


def margin_points(run: Run) -> np.ndarray:
    """Per iteration with updates: the mean number of contexts the teacher's estimates were asked about per update."""
    updates = np.diff(run.metrics[UPDATES_COLUMN].to_numpy(dtype=float), prepend=0.0)
    had = updates > 0
    return np.diff(run.metrics["curriculum_margin_points"].to_numpy(dtype=float), prepend=0.0)[had] / updates[had]
