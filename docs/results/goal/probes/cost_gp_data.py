"""What a particle teacher's cost GP was fitted on at the end of a run, and whether a robust fit would differ.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Usage: python docs/results/goal/probes/cost_gp_data.py RUN_DIR   (a run directory that still has its checkpoint)

Safety-Goal's teacher cost is the episode's number of steps inside a hazard (0-1000), so a few
episodes that end parked in a hazard dominate the mean the GP estimates. The probe prints the
costs the GP was fitted on (the fail buffer and the success buffer, as ``_fit_estimates`` joins
them), the GP's prediction there, and fresh fits on the same contexts with the costs as they are
and clipped at 10 and 3 (D~ = 1): if even clipped costs give predictions above D~ everywhere, the
freeze is the learner's, not an artefact of heavy tails.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from safe_curricula.curricula.gp import ExactGP
from safe_curricula.experiment.sweep import restore_final_curriculum

CLIPS = (None, 10.0, 3.0)
REFITS = 3  # fit() takes a few Adam steps from the current hyper-parameters; a fresh GP needs several


def main(run_dir: Path) -> None:
    cfg, spec, teacher = restore_final_curriculum(run_dir)
    estimates = getattr(teacher, "estimates", None)  # a particle teacher's GP estimates
    if estimates is None or estimates.gp_cost is None:
        sys.exit(f"{cfg.curriculum} has no cost GP")
    data = teacher.failures.concat(teacher.buffer.real())
    costs, contexts = data.costs, data.contexts
    threshold = teacher.rules.delta_c
    print(f"fitted on {len(costs)} episodes: cost mean {costs.mean():.1f}, median {np.median(costs):.1f}, "
          f"share above D~={threshold:g}: {(costs > threshold).mean():.2f}, max {costs.max():.0f}")
    print(f"the run's cost GP: {estimates.gp_cost.hyperparameters}; prediction at those contexts, median "
          f"{np.median(estimates.gp_cost.predict(contexts)):.2f}")
    successes = teacher.buffer.real().contexts
    for clip in CLIPS:
        gp = ExactGP(options=estimates.gp_cost.options)
        targets = costs if clip is None else np.minimum(costs, clip)
        for _ in range(REFITS):
            gp.fit(contexts, targets)
        predicted = gp.predict(contexts)
        print(f"fresh fit, costs {'as they are' if clip is None else f'clipped at {clip:g}'}: prediction median "
              f"{np.median(predicted):.2f}, share <= D~ {(predicted <= threshold).mean():.2f}; at the success "
              f"buffer median {np.median(gp.predict(successes)):.2f}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__.splitlines()[2])
    main(Path(sys.argv[1]))
