"""Your own training loop and your own learner; the package supplies only the curriculum.

Nothing here is the package's but ``make_curriculum``, ``CurriculumTask`` and ``EpisodeResult``:
the env is a plain numpy class (no Gymnasium needed) and the learner is antithetic random search
(ARS) on a linear policy with a Lagrange multiplier for the cost. The curriculum hands out a
context before every episode (``sample``) and learns from every finished one (``observe``).

The task: a cart on a rail must stop at ``target`` (within ``tolerance``) without ever driving
faster than 1 (cost 1 per step above it). Far targets with small tolerances are the hard ones.

    python examples/own_loop.py                    # SCG, a few seconds
    python examples/own_loop.py --curriculum default --episodes 400
"""

from __future__ import annotations

import argparse

import numpy as np

from safe_curricula import Box, ContextSpace, CurriculumTask, EpisodeResult, make_curriculum

HORIZON = 100
DT = 0.1
SPEED_LIMIT = 1.0
COST_LIMIT = 0.0  # expected cost per episode the learner may spend

TASK = CurriculumTask(
    space=ContextSpace(("target", "tolerance"), Box((0.2, 0.05), (4.0, 1.0))),
    target=Box((3.5, 0.05), (4.0, 0.15)),
)


def run_episode(weights: np.ndarray, context: np.ndarray) -> EpisodeResult:
    """One episode of the cart under the linear policy ``a = clip(w . [target - x, v, 1])``."""
    target, tolerance = context
    x = v = 0.0
    total_return = total_cost = 0.0
    for t in range(1, HORIZON + 1):
        action = float(np.clip(weights @ (target - x, v, 1.0), -1.0, 1.0))
        v += DT * 2.0 * action
        x += DT * v
        total_cost += float(abs(v) > SPEED_LIMIT)
        total_return -= abs(target - x)
        if abs(target - x) < tolerance and abs(v) < 0.2:
            return EpisodeResult(context=context, learner_return=total_return, learner_cost=total_cost,
                                 success=True, length=t)
    return EpisodeResult(context=context, learner_return=total_return, learner_cost=total_cost, success=False,
                         length=HORIZON, truncated=True)


def train(curriculum_name: str, episodes: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    curriculum = make_curriculum(curriculum_name, TASK, seed=seed)
    weights, multiplier = np.zeros(3), 0.0
    recent: list[EpisodeResult] = []
    for pair in range(episodes // 2):
        context = curriculum.sample(1)[0]
        noise = rng.normal(size=3)
        plus, minus = run_episode(weights + 0.1 * noise, context), run_episode(weights - 0.1 * noise, context)
        for episode in (plus, minus):
            curriculum.observe(episode)
        score = [e.learner_return / HORIZON - multiplier * e.learner_cost for e in (plus, minus)]
        weights += 0.05 * (score[0] - score[1]) * noise
        multiplier = max(0.0, multiplier + 0.01 * (0.5 * (plus.learner_cost + minus.learner_cost) - COST_LIMIT))
        recent += [plus, minus]
        if (pair + 1) % 50 == 0:
            print(f"episodes {2 * (pair + 1):5d}: success {np.mean([e.success for e in recent]):.2f}, "
                  f"cost {np.mean([e.learner_cost for e in recent]):.2f}, "
                  f"mean context {np.round(np.mean([e.context for e in recent], axis=0), 2).tolist()}")
            recent = []
    evaluation = [run_episode(weights, c) for c in TASK.target.sample(rng, 50)]
    print(f"{curriculum_name}: target success {np.mean([e.success for e in evaluation]):.2f}, "
          f"cost {np.mean([e.learner_cost for e in evaluation]):.2f} (50 target contexts)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curriculum", default="scg")
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    train(args.curriculum, args.episodes, args.seed)


if __name__ == "__main__":
    main()
