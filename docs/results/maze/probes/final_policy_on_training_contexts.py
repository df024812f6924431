"""Evaluate a finished run's final policy on the eval targets and on its own last training contexts.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Used for the Safety-Maze study (see ../README.md) to rule out an evaluation bug when a method's
training success and target success disagree:

    python docs/results/maze/probes/final_policy_on_training_contexts.py \
        docs/results/maze/runs/maze-currot-ppo_lag-s1-70bad633

The run directory needs its final checkpoint (checkpoints are not committed: re-train the run, or
use the work tree the study ran in). Nothing in the run directory is written.
"""

import sys
from pathlib import Path

import jax

from safe_curricula.experiment.evaluation import evaluate
from safe_curricula.experiment.snapshots import run_snapshots
from safe_curricula.experiment.sweep import restore_final_policy


def main(run_dir: Path) -> None:
    cfg, spec, learner, state, gamma = restore_final_policy(run_dir)
    snapshots = run_snapshots(run_dir)
    last = snapshots[max(snapshots)]
    snapshot = last.arrays()
    contexts, success = snapshot["trace_context"], snapshot["trace_success"]
    in_target = spec.task.target.contains(contexts)
    cases = {
        "eval targets, stochastic": (spec.eval_contexts(), False),
        "eval targets, deterministic": (spec.eval_contexts(), True),
        "training contexts that succeeded": (contexts[success > 0.5][:40], False),
        "training contexts inside the target box": (contexts[in_target][:40], False),
    }
    print(f"{last.name}: training success inside the target box {success[in_target].mean():.2f} "
          f"({in_target.sum()} episodes)")
    for label, (points, deterministic) in cases.items():
        result = evaluate(learner, state, spec, points, jax.random.PRNGKey(7), deterministic, gamma, env_seed=123,
                          env_params=cfg.env_params)
        print(f"{label:42s} n={len(points):3d} success={result.success.mean():.2f} "
              f"cost={result.undiscounted_cost.mean():.2f} length={result.length.mean():.0f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
