"""Your own training loop and your own learner; the package supplies only the curriculum.

Nothing here is the package's but ``make_curriculum``, ``CurriculumTask`` and ``EpisodeResult``:
the env is a plain numpy function (no Gymnasium needed) and the learner is augmented random search
(ARS: antithetic perturbations, steps scaled by the scores' spread) on a linear policy, with a
Lagrange multiplier for the cost. The curriculum hands out a context before every episode
(``sample``) and learns from every finished one (``observe``).

The task: a cart on a rail must stop at ``target`` (within ``tolerance``) without ever driving
faster than 1 (cost 1 per step above it). Far targets with small tolerances are the hard ones.

    python examples/own_loop.py                      # SCG, 2000 episodes, a few seconds
    python examples/own_loop.py --curriculum default # the target contexts only, to compare

With seed 1, SCG walks its contexts out to the far targets and the final policy stops at all 50
target contexts without speeding (success 1.00, cost 0.00); trained on the targets alone, the same
learner stops at none of them (success 0.00).
"""

from __future__ import annotations

import argparse

import numpy as np

from safe_curricula import Box, ContextSpace, CurriculumTask, EpisodeResult, make_curriculum

HORIZON = 100
DT = 0.1
SPEED_LIMIT = 1.0
COST_LIMIT = 0.0  # expected cost per episode the learner may spend
DIRECTIONS, NOISE, STEP, MULTIPLIER_LR = 8, 0.1, 0.02, 0.05  # the learner's settings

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


def score(episode: EpisodeResult, multiplier: float) -> float:
    """The learner's objective per step: return minus the Lagrange-weighted cost."""
    return (episode.learner_return - multiplier * episode.learner_cost) / HORIZON


def train(curriculum_name: str, episodes: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    curriculum = make_curriculum(curriculum_name, TASK, seed=seed)
    weights, multiplier = np.zeros(3), 0.0
    recent: list[EpisodeResult] = []
    for update in range(episodes // (2 * DIRECTIONS)):
        # ARS: antithetic perturbations, each pair of episodes on one curriculum context
        noises = rng.normal(size=(DIRECTIONS, 3))
        pairs = []
        for noise in noises:
            context = curriculum.sample(1)[0]
            pair = (run_episode(weights + NOISE * noise, context), run_episode(weights - NOISE * noise, context))
            for episode in pair:
                curriculum.observe(episode)
            pairs.append(pair)
        scores = np.array([[score(e, multiplier) for e in pair] for pair in pairs])
        weights += STEP / (DIRECTIONS * (scores.std() + 1e-8)) * (scores[:, 0] - scores[:, 1]) @ noises
        mean_cost = np.mean([e.learner_cost for pair in pairs for e in pair])
        multiplier = max(0.0, multiplier + MULTIPLIER_LR * (mean_cost - COST_LIMIT))
        recent += [e for pair in pairs for e in pair]
        if len(recent) >= 200:
            print(f"episodes {2 * DIRECTIONS * (update + 1):5d}: success {np.mean([e.success for e in recent]):.2f}, "
                  f"cost {np.mean([e.learner_cost for e in recent]):5.2f}, "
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
